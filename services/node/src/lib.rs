//! What every pipeline process does the same way: flags shared by all of them, the
//! configuration file, logging, the exit report.
//!
//! The configuration file is one TOML file for the whole pipeline; each process reads its
//! own sections (`[transport]` for all, `[camera]`, `[detector]`, ... for one) and ignores
//! the others. `deploy/graspline.toml` documents every key with its default.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use graspline_transport::TransportConfig;

/// Flags every process takes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CommonArgs {
    /// The pipeline's TOML configuration (default: built-in defaults).
    #[arg(long, env = "GRASPLINE_CONFIG")]
    pub config: Option<PathBuf>,
    /// Overrides `[transport] instance`: processes of one pipeline share it.
    #[arg(long, env = "GRASPLINE_INSTANCE")]
    pub instance: Option<String>,
    /// Overrides `[transport] root_dir`.
    #[arg(long, env = "GRASPLINE_IOX2_ROOT")]
    pub iox2_root: Option<String>,
    /// Write this process's counters (and histograms) as JSON here at exit.
    #[arg(long)]
    pub stats_out: Option<PathBuf>,
    /// Check this process's configuration (file and flags) and exit: 0 and nothing printed
    /// when it is usable, 1 and every problem otherwise. `graspline run` asks every stage
    /// this before it starts any.
    #[arg(long)]
    pub check_config: bool,
}

impl CommonArgs {
    /// Writes `stats` as JSON to `--stats-out`, where one was given.
    pub fn write_stats(&self, stats: &impl Serialize) -> Result<(), StatsError> {
        match &self.stats_out {
            Some(path) => write_json(path, stats).map_err(|source| StatsError {
                path: path.clone(),
                source,
            }),
            None => Ok(()),
        }
    }
}

/// `--stats-out` could not be written.
#[derive(Debug, thiserror::Error)]
#[error("writing {}", path.display())]
pub struct StatsError {
    path: PathBuf,
    #[source]
    source: std::io::Error,
}

/// Why the configuration could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    #[error("reading {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Parse {
        path: PathBuf,
        source: toml::de::Error,
    },
    #[error(
        "{}unknown section(s) {}: the pipeline reads {}",
        in_file(Some(path)),
        unknown.join(", "),
        SECTIONS.join(", ")
    )]
    UnknownSections { path: PathBuf, unknown: Vec<String> },
    #[error("{}section [{section}]: {reason}", in_file(path.as_deref()))]
    Section {
        /// `None`: the built-in defaults with the command line's overrides.
        path: Option<PathBuf>,
        section: String,
        reason: String,
    },
}

/// Every section of the pipeline's configuration file; anything else is a typo.
pub const SECTIONS: [&str; 9] = [
    "transport",
    "camera",
    "sim_camera",
    "detector",
    "detector_node",
    "estimator",
    "robot",
    "arm",
    "recorder",
];

fn in_file(path: Option<&Path>) -> String {
    path.map(|p| format!("{}: ", p.display()))
        .unwrap_or_default()
}

/// The parsed file (empty without `--config`).
#[derive(Debug, Clone, Default)]
pub struct ConfigFile {
    path: Option<PathBuf>,
    table: toml::Table,
}

impl ConfigFile {
    pub fn load(path: Option<&Path>) -> Result<Self, ConfigError> {
        let Some(path) = path else {
            return Ok(Self::default());
        };
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.into(),
            source,
        })?;
        let table = text
            .parse::<toml::Table>()
            .map_err(|source| ConfigError::Parse {
                path: path.into(),
                source,
            })?;
        let unknown: Vec<String> = table
            .keys()
            .filter(|k| !SECTIONS.contains(&k.as_str()))
            .map(|k| format!("[{k}]"))
            .collect();
        if !unknown.is_empty() {
            return Err(ConfigError::UnknownSections {
                path: path.into(),
                unknown,
            });
        }
        Ok(Self {
            path: Some(path.into()),
            table,
        })
    }

    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// Section `name`, with defaults for what it does not set (all of it when absent).
    pub fn section<T: DeserializeOwned + Default>(&self, name: &str) -> Result<T, ConfigError> {
        match self.table.get(name) {
            None => Ok(T::default()),
            Some(v) => v
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Section {
                    path: self.path.clone(),
                    section: name.into(),
                    reason: e.message().to_string(),
                }),
        }
    }

    /// `[transport]` with the command-line overrides applied.
    pub fn transport(&self, args: &CommonArgs) -> Result<TransportConfig, ConfigError> {
        let mut t: TransportConfig = self.section("transport")?;
        if let Some(i) = &args.instance {
            t.instance = i.clone();
        }
        if let Some(r) = &args.iox2_root {
            t.root_dir = r.clone();
        }
        t.validate().map_err(|e| ConfigError::Section {
            path: self.path.clone(),
            section: "transport".into(),
            reason: e.to_string(),
        })?;
        Ok(t)
    }
}

/// A stage's `main`: logging set up first, then `main_run`; an error is logged with its
/// causes (`{:#}`) and gives exit status 1.
pub fn run_main<E: std::fmt::Display>(
    main_run: impl FnOnce() -> Result<(), E>,
) -> std::process::ExitCode {
    init_tracing();
    match main_run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Logs to stderr; `RUST_LOG` sets the level (default `info`: start, stop and periodic
/// summaries only; per-frame events are `debug` and `trace`). iceoryx2's own log goes
/// through `tracing` too.
pub fn init_tracing() {
    init_tracing_with_default("info");
}

/// [`init_tracing`] with another level when `RUST_LOG` is unset (the `graspline` command
/// shows only warnings by default).
pub fn init_tracing_with_default(level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// The message of one line a stage logged through [`run_main`] (its error), without the
/// timestamp, level and target before it: what a supervisor shows of a stage's refusal.
pub fn log_message(line: &str) -> &str {
    line.split_once("graspline_node: ")
        .map_or(line, |(_, m)| m)
        .trim()
}

/// Writes `value` as pretty JSON to `path` (atomically: a reader never sees half a file).
pub fn write_json(path: &Path, value: &impl Serialize) -> std::io::Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_vec_pretty(value)?)?;
    std::fs::rename(&tmp, path)
}

/// Percentiles of one latency histogram, microseconds, as stats files and the latency table
/// report them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50: u64,
    pub p90: u64,
    pub p99: u64,
    pub p999: u64,
    pub max: u64,
}

impl Percentiles {
    pub fn of(h: &hdrhistogram::Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        Self {
            count: h.len(),
            p50: h.value_at_quantile(0.50),
            p90: h.value_at_quantile(0.90),
            p99: h.value_at_quantile(0.99),
            p999: h.value_at_quantile(0.999),
            max: h.max(),
        }
    }
}

/// systemd's service watchdog (`Type=notify`, `WatchdogSec=`): `READY=1` once the stage is
/// set up, then `WATCHDOG=1` at least twice per watchdog period from the stage's own loop, so
/// a stage whose loop hangs is killed and restarted. Without systemd (no `NOTIFY_SOCKET`)
/// every call is a no-op.
#[derive(Debug, Clone)]
pub struct Watchdog {
    period: Option<std::time::Duration>,
    last_ping: std::time::Instant,
}

impl Watchdog {
    pub fn from_env() -> Self {
        Self {
            period: sd_notify::watchdog_enabled().map(|d| d / 2),
            last_ping: std::time::Instant::now(),
        }
    }

    /// Wakes the stage's WaitSet at least once a period, so it pings while idle. Keep the
    /// guard for as long as the loop runs.
    pub fn attach<'ws>(
        &self,
        ws: &'ws graspline_transport::WaitSet<graspline_transport::Ipc>,
    ) -> Result<
        Option<
            graspline_transport::iceoryx2::waitset::WaitSetGuard<
                'ws,
                'static,
                graspline_transport::Ipc,
            >,
        >,
        graspline_transport::TransportError,
    > {
        self.period
            .map(|p| ws.attach_interval(p))
            .transpose()
            .map_err(|e| graspline_transport::TransportError::WaitSet(e.to_string()))
    }

    /// The stage is ready: its ports exist and it is about to enter its loop.
    pub fn ready(&self) {
        if let Err(e) = sd_notify::notify(&[sd_notify::NotifyState::Ready]) {
            tracing::warn!("sd_notify READY: {e}");
        }
    }

    /// Called on every pass of the stage's loop; pings when half a period has gone by.
    pub fn tick(&mut self) {
        let Some(period) = self.period else { return };
        if self.last_ping.elapsed() >= period / 2 {
            self.last_ping = std::time::Instant::now();
            let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
        }
    }
}
