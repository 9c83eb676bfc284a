//! `graspline run`: the streaming pipeline, its four processes started and supervised here.
//!
//! The stage binaries (`camera-ingest`, `detector`, `grasp-estimator`, `arm-controller`) are
//! found next to the `graspline` executable. They start consumers first (arm-controller,
//! grasp-estimator, detector, then camera-ingest), so no first message goes to nobody; a
//! stage that dies is restarted (dead iceoryx2 nodes cleaned first) unless it crash-loops;
//! SIGINT / SIGTERM or the end of `--frames` stops them in pipeline order, and the
//! instance's iceoryx2 files are removed at the end.

use std::ffi::OsString;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use graspline_node::ConfigFile;
use graspline_transport::iceoryx2::node::NodeState;
use graspline_transport::{Ipc, Node, TransportConfig};

/// Where the detector's boxes come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Boxes {
    /// The trained model when its file exists, otherwise (synthetic camera only) oracle
    /// boxes, announced on screen.
    Auto,
    /// The trained detector model (ONNX Runtime).
    Model,
    /// The simulator's ground-truth boxes: only with the synthetic camera.
    Oracle,
}

#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// `sim` (synthetic camera), `dir:PATH` (frame directory), `mcap:FILE` (a recording,
    /// replayed) or `driver:CMD` (a camera driver process; see deploy/README.md). Default:
    /// `[camera] source` or `sim`.
    #[arg(long)]
    pub source: Option<String>,
    /// Frames per second of the sim and dir sources.
    #[arg(long)]
    pub fps: Option<f64>,
    #[command(flatten)]
    pub size: SimSizeArgs,
    /// Stop after this many frames (default: until Ctrl-C).
    #[arg(long)]
    pub frames: Option<u64>,
    /// Write every received pose as a JSON line.
    #[arg(long)]
    pub poses_out: Option<PathBuf>,
    /// The pipeline's configuration (deploy/graspline.toml documents every key).
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "auto")]
    pub boxes: Boxes,
    /// iceoryx2 instance (default: `[transport] instance`); pipelines with different
    /// instances do not see each other.
    #[arg(long)]
    pub instance: Option<String>,
    /// Where the stage binaries are (default: next to this executable).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Seconds between latency tables (default: `[arm] report_interval_s`).
    #[arg(long)]
    pub report_interval_s: Option<f64>,
    /// Seconds between pose lines on screen (0: none).
    #[arg(long, default_value_t = 1.0)]
    pub print_pose_interval_s: f64,
    /// Record frames, detections and poses to this MCAP file (a fifth process, `recorder`;
    /// `[recorder]` configures it). Open it in Foxglove or Rerun; replay it with
    /// `--source mcap:FILE`.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Record every N-th frame only (overrides `[recorder] every`).
    #[arg(long, value_name = "N", requires = "record")]
    pub record_every: Option<u64>,
    /// Black box: keep only the last S seconds in memory, written to the file on SIGUSR1 to
    /// the recorder or, with --record-on-refusal, on a refused or unconfident pose.
    #[arg(long, value_name = "S", requires = "record")]
    pub record_ring_s: Option<f64>,
    #[arg(long, requires = "record_ring_s")]
    pub record_on_refusal: bool,
    /// Serve the recording's channels live over the Foxglove WebSocket protocol (Foxglove:
    /// Open connection → Foxglove WebSocket → ws://127.0.0.1:8765), loopback only, with or
    /// without --record. Off by default.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub view: Option<std::net::SocketAddr>,
    /// Replay an `mcap:` source this many times faster than recorded (overrides
    /// `[camera] replay_speed`).
    #[arg(long)]
    pub replay_speed: Option<f64>,
}

/// The four stages, in start order.
pub const STAGES: [&str; 4] = [
    "arm-controller",
    "grasp-estimator",
    "detector",
    "camera-ingest",
];

/// One stage's command line.
#[derive(Debug, Clone)]
pub struct StageSpec {
    pub name: &'static str,
    pub program: PathBuf,
    pub args: Vec<OsString>,
    /// Set in its environment (and so in a driver process it starts).
    pub env: Vec<(&'static str, String)>,
    /// Its stdout goes to ours (the arm controller's table and poses); others are silent.
    pub stdout: StdoutMode,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StdoutMode {
    Inherit,
    Null,
    Piped,
}

struct Running {
    spec: StageSpec,
    child: Child,
    restarts: Vec<Instant>,
    /// Exited on its own with success (camera-ingest at the end of `--frames`).
    finished: bool,
}

/// Starts, watches and stops the stage processes of one pipeline instance.
pub struct Supervisor {
    node: Node,
    transport: TransportConfig,
    running: Vec<Running>,
}

/// What the supervisor loop ended with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// SIGINT / SIGTERM.
    Interrupted,
    /// The arm controller received the last frame's pose (`--frames`).
    Finished,
    /// The source ended and the last poses drained.
    SourceEnded,
}

const MAX_RESTARTS: usize = 5;
const RESTART_WINDOW: Duration = Duration::from_secs(30);

impl Supervisor {
    /// Refuses to start when the instance has live nodes; cleans dead ones.
    pub fn new(transport: &TransportConfig) -> anyhow::Result<Self> {
        let config = transport.iceoryx_config()?;
        let mut alive = Vec::new();
        let mut dead = 0;
        let _ = graspline_transport::iceoryx2::node::Node::<Ipc>::list(&config, |state| {
            match state {
                NodeState::Alive(_) => alive.push(()),
                NodeState::Dead(_) => dead += 1,
                _ => {}
            }
            graspline_transport::CallbackProgression::Continue
        });
        if !alive.is_empty() {
            bail!(
                "iceoryx2 instance {:?} is in use by {} live node(s): another pipeline runs; stop it or pass --instance",
                transport.instance,
                alive.len()
            );
        }
        let node = Node::new(transport, "supervisor")?;
        // Orphans of a stage (a camera driver started through a wrapper, whose parent died
        // with camera-ingest) become our children instead of init's, so we can stop them.
        // SAFETY: prctl with an integer argument has no memory effects.
        unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1) };
        let (cleaned, failed) = node.cleanup_dead_nodes();
        if dead > 0 || cleaned > 0 {
            tracing::info!(
                dead,
                cleaned,
                failed,
                "cleaned up dead iceoryx2 nodes of earlier runs"
            );
        }
        Ok(Self {
            node,
            transport: transport.clone(),
            running: Vec::new(),
        })
    }

    fn spawn(spec: &StageSpec) -> anyhow::Result<Child> {
        let mut c = Command::new(&spec.program);
        c.args(&spec.args)
            .envs(spec.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(match spec.stdout {
                StdoutMode::Inherit => Stdio::inherit(),
                StdoutMode::Null => Stdio::null(),
                StdoutMode::Piped => Stdio::piped(),
            });
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            c.pre_exec(|| {
                // A stage never outlives its supervisor.
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        c.spawn()
            .with_context(|| format!("starting {} ({})", spec.name, spec.program.display()))
    }

    /// Starts a stage; returns its stdout when piped.
    pub fn start(&mut self, spec: StageSpec) -> anyhow::Result<Option<std::process::ChildStdout>> {
        let mut child = Self::spawn(&spec)?;
        tracing::info!(stage = spec.name, pid = child.id(), "started");
        let out = child.stdout.take();
        self.running.push(Running {
            spec,
            child,
            restarts: Vec::new(),
            finished: false,
        });
        Ok(out)
    }

    pub fn pids(&self) -> Vec<(&'static str, u32)> {
        self.running
            .iter()
            .map(|r| (r.spec.name, r.child.id()))
            .collect()
    }

    fn find(&mut self, name: &str) -> Option<&mut Running> {
        self.running.iter_mut().find(|r| r.spec.name == name)
    }

    /// Whether `name` has exited (and with what).
    pub fn exited(&mut self, name: &str) -> Option<ExitStatus> {
        self.find(name)?.child.try_wait().ok().flatten()
    }

    /// Watches the stages until a stop condition; restarts a stage that died.
    /// `poll` is called about every 100 ms (progress, sampling).
    pub fn supervise(
        &mut self,
        frames_mode: bool,
        mut poll: impl FnMut(&mut Self),
    ) -> anyhow::Result<Outcome> {
        let mut drain_until: Option<Instant> = None;
        let mut orphans_checked = Instant::now();
        loop {
            if self.node.termination_requested(Duration::from_millis(100)) {
                return Ok(Outcome::Interrupted);
            }
            poll(self);
            if orphans_checked.elapsed() >= Duration::from_millis(500) {
                orphans_checked = Instant::now();
                let stages: Vec<u32> = self.running.iter().map(|r| r.child.id()).collect();
                stop_orphans(&stages);
            }
            if let Some(t) = drain_until
                && Instant::now() >= t
            {
                return Ok(Outcome::SourceEnded);
            }
            for i in 0..self.running.len() {
                let r = &mut self.running[i];
                if r.finished {
                    continue;
                }
                let Some(status) = r.child.try_wait().ok().flatten() else {
                    continue;
                };
                let name = r.spec.name;
                if self.node.termination_requested(Duration::ZERO) {
                    // Ctrl-C reached the stages too (one process group): not a crash.
                    return Ok(Outcome::Interrupted);
                }
                if status.success() && name == "arm-controller" && frames_mode {
                    r.finished = true;
                    return Ok(Outcome::Finished);
                }
                if status.success() && name == "camera-ingest" {
                    // End of --frames or of the source: give the last poses time to arrive.
                    r.finished = true;
                    tracing::info!("camera-ingest finished; draining");
                    drain_until = Some(Instant::now() + Duration::from_secs(3));
                    continue;
                }
                let now = Instant::now();
                r.restarts
                    .retain(|t| now.duration_since(*t) < RESTART_WINDOW);
                if r.restarts.len() >= MAX_RESTARTS {
                    bail!(
                        "{name} keeps dying ({status}, {MAX_RESTARTS} restarts in {}s): giving up",
                        RESTART_WINDOW.as_secs()
                    );
                }
                tracing::warn!(stage = name, %status, "stage died; restarting");
                let backoff = Duration::from_millis(200 * (1 + r.restarts.len() as u64));
                let stages: Vec<u32> = self.running.iter().map(|r| r.child.id()).collect();
                stop_orphans(&stages);
                let (cleaned, _) = self.node.cleanup_dead_nodes();
                tracing::info!(cleaned, "dead iceoryx2 nodes cleaned");
                std::thread::sleep(backoff);
                let r = &mut self.running[i];
                r.child = Self::spawn(&r.spec)?;
                r.restarts.push(now);
            }
        }
    }

    /// Stops the stages in pipeline order (source first, arm controller last), SIGTERM then
    /// SIGKILL after `grace`; returns each one's exit status.
    pub fn stop_all(&mut self, grace: Duration) -> Vec<(&'static str, Option<ExitStatus>)> {
        let mut out = Vec::new();
        for r in self.running.iter_mut().rev() {
            let status = stop_child(&mut r.child, grace);
            out.push((r.spec.name, status));
        }
        self.running.clear();
        stop_orphans(&[]);
        out
    }

    /// Removes what iceoryx2 leaves of this instance once every node is gone: the
    /// global-management file in /dev/shm and the empty record directories.
    pub fn finish(self) {
        let transport = self.transport;
        drop(self.node);
        remove_instance_files(&transport);
    }
}

/// Kills and reaps every child of this process that is not one of `stages`: the orphans
/// re-parented to us as subreaper (see [`Supervisor::new`]), with their process groups.
pub fn stop_orphans(stages: &[u32]) {
    let me = std::process::id();
    for pid in children_of(me) {
        if stages.contains(&pid) {
            continue;
        }
        tracing::warn!(pid, "stopping an orphan of a stage (a driver's child?)");
        // SAFETY: a child of ours (so not yet reaped); its group may or may not exist.
        unsafe {
            libc::kill(-(pid as i32), libc::SIGKILL);
            libc::kill(pid as i32, libc::SIGKILL);
            libc::waitpid(pid as i32, std::ptr::null_mut(), 0);
        }
    }
}

/// Pids whose parent is `parent`, from /proc.
pub fn children_of(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // `pid (comm) state ppid ...`; comm may hold spaces and parentheses.
        let ppid = stat
            .rfind(')')
            .and_then(|c| stat[c + 2..].split_whitespace().nth(1))
            .and_then(|v| v.parse::<u32>().ok());
        if ppid == Some(parent) {
            out.push(pid);
        }
    }
    out
}

/// Sleeps up to `wait`; whether SIGINT / SIGTERM arrived. An interrupted sleep (SIGCONT,
/// a debugger) is not a stop.
/// SIGTERM, wait up to `grace`, then SIGKILL.
pub fn stop_child(child: &mut Child, grace: Duration) -> Option<ExitStatus> {
    if let Ok(Some(s)) = child.try_wait() {
        return Some(s);
    }
    // SAFETY: our own child, not reaped yet.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let t0 = Instant::now();
    while t0.elapsed() < grace {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    tracing::warn!(pid = child.id(), "did not stop in time: SIGKILL");
    let _ = child.kill();
    child.wait().ok()
}

/// Deletes the instance's leftover iceoryx2 files when no node of it is alive.
pub fn remove_instance_files(transport: &TransportConfig) {
    let Ok(config) = transport.iceoryx_config() else {
        return;
    };
    let mut nodes = 0;
    let _ = graspline_transport::iceoryx2::node::Node::<Ipc>::list(&config, |_| {
        nodes += 1;
        graspline_transport::CallbackProgression::Continue
    });
    if nodes > 0 {
        tracing::debug!(nodes, "instance still has nodes; its files stay");
        return;
    }
    for f in transport.management_files() {
        let _ = std::fs::remove_file(f);
    }
    let dir = PathBuf::from(transport.instance_dir());
    for sub in ["services", "nodes"] {
        let _ = std::fs::remove_dir(dir.join(sub));
    }
    let _ = std::fs::remove_dir(&dir);
}

/// The directory of the stage binaries.
pub fn bin_dir(explicit: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(d) = explicit {
        return Ok(d.into());
    }
    let exe = std::env::current_exe().context("locating the graspline executable")?;
    Ok(exe
        .parent()
        .context("the graspline executable has no directory")?
        .to_path_buf())
}

/// Resolves `--boxes auto` and refuses oracle boxes for non-simulated sources.
pub fn resolve_boxes(
    boxes: Boxes,
    source: &str,
    file: &ConfigFile,
) -> anyhow::Result<&'static str> {
    // A driver command that runs sim-camera (directly or through a wrapper) is simulated;
    // this is only an early, friendly refusal: the detector itself gives oracle boxes only
    // for frames that carry simulator ground truth.
    let simulated = source == "sim"
        || source
            .strip_prefix("driver:")
            .is_some_and(|c| c.contains("sim-camera"));
    let model_path: PathBuf = file
        .section::<toml::Table>("detector")?
        .get("model_path")
        .and_then(|v| v.as_str())
        .map(PathBuf::from)
        .unwrap_or_else(super::detect_eval::default_model_path);
    match boxes {
        Boxes::Model => Ok("model"),
        Boxes::Oracle if simulated => Ok("oracle"),
        Boxes::Oracle => bail!(
            "--boxes oracle takes the simulator's ground truth: only for `--source sim` (or the sim-camera driver)"
        ),
        Boxes::Auto if model_path.is_file() => Ok("model"),
        Boxes::Auto if simulated => {
            eprintln!(
                "note: no detector model at {} -- using ORACLE boxes (the simulator's ground truth) instead; --boxes model forces the model",
                model_path.display()
            );
            Ok("oracle")
        }
        Boxes::Auto => bail!(
            "no detector model at {} (set [detector] model_path); oracle boxes need the synthetic camera",
            model_path.display()
        ),
    }
}

/// Everything that decides the four command lines.
pub struct PipelinePlan {
    pub transport: TransportConfig,
    pub source: String,
    pub boxes: &'static str,
    pub fps: Option<f64>,
    pub frames: Option<u64>,
    pub config: Option<PathBuf>,
    pub bin_dir: PathBuf,
    pub poses_out: Option<PathBuf>,
    /// `--stats-out` files go here as `<stage>.json`.
    pub stats_dir: Option<PathBuf>,
    pub report_interval_s: Option<f64>,
    pub print_pose_interval_s: f64,
    pub arm_stdout: StdoutMode,
    /// Whether the arm controller stops by itself after `frames` poses.
    pub arm_stops_at_frames: bool,
    /// A recorder stage writing this file, recording every N-th frame when given.
    pub record: Option<(PathBuf, Option<u64>)>,
    /// The recorder's black box: seconds kept, and whether a refused pose writes them.
    pub record_ring: Option<(f64, bool)>,
    /// The recorder's live view (`--view`).
    pub view: Option<std::net::SocketAddr>,
    /// `--replay-speed` of an `mcap:` source.
    pub replay_speed: Option<f64>,
    /// The synthetic camera's image size (`--width`, `--height`), over `[sim_camera]`.
    pub sim_size: Option<SimSize>,
}

/// `--width` / `--height` of the synthetic camera: a real camera's modes (RealSense D4xx
/// streams 848x480 at 90 fps, 1280x720 at 30 fps) up to the frame message's maximum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::Args)]
pub struct SimSizeArgs {
    /// Image width of the synthetic camera (16..=1280; default `[sim_camera] width`, 640).
    #[arg(long, requires = "height")]
    pub width: Option<u32>,
    /// Image height of the synthetic camera (16..=720).
    #[arg(long, requires = "width")]
    pub height: Option<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimSize {
    pub width: u32,
    pub height: u32,
}

impl SimSizeArgs {
    /// The size asked for, checked against the frame message's maximum and the source.
    pub fn resolve(&self, source: &str) -> anyhow::Result<Option<SimSize>> {
        let (Some(width), Some(height)) = (self.width, self.height) else {
            return Ok(None);
        };
        let (mw, mh) = (
            shared_types::messages::MAX_WIDTH,
            shared_types::messages::MAX_HEIGHT,
        );
        if !((16..=mw).contains(&width) && (16..=mh).contains(&height)) {
            bail!(
                "--width {width} --height {height}: 16..={mw} x 16..={mh} (the frame messages' maximum)"
            );
        }
        if source != "sim" {
            bail!(
                "--width/--height size the synthetic camera: only with --source sim (a recording, frame directory or driver has its own size)"
            );
        }
        Ok(Some(SimSize { width, height }))
    }
}

impl PipelinePlan {
    pub fn specs(&self) -> anyhow::Result<Vec<StageSpec>> {
        let mut specs = Vec::new();
        // The recorder starts first and so stops last: it keeps the last poses too.
        let recorder = (self.record.is_some() || self.view.is_some()).then_some("recorder");
        for name in recorder.into_iter().chain(STAGES) {
            let program = self.bin_dir.join(name);
            if !program.is_file() {
                bail!(
                    "{} not found: build the stage binaries (cargo build --release) or pass --bin-dir",
                    program.display()
                );
            }
            let mut args: Vec<OsString> = vec![
                "--instance".into(),
                self.transport.instance.clone().into(),
                "--iox2-root".into(),
                self.transport.root_dir.clone().into(),
            ];
            if let Some(c) = &self.config {
                args.extend(["--config".into(), c.clone().into_os_string()]);
            }
            if let Some(d) = &self.stats_dir {
                args.extend([
                    "--stats-out".into(),
                    d.join(format!("{name}.json")).into_os_string(),
                ]);
            }
            let mut stdout = StdoutMode::Null;
            let mut env = Vec::new();
            match name {
                "camera-ingest" => {
                    if let Some(z) = self.sim_size {
                        env.push(("GRASPLINE_SIM_WIDTH", z.width.to_string()));
                        env.push(("GRASPLINE_SIM_HEIGHT", z.height.to_string()));
                    }
                    args.extend(["--source".into(), self.source.clone().into()]);
                    if let Some(f) = self.fps {
                        args.extend(["--fps".into(), f.to_string().into()]);
                    }
                    if let Some(n) = self.frames {
                        args.extend(["--frames".into(), n.to_string().into()]);
                    }
                    if recorder.is_some() {
                        args.extend(["--expect-subscribers".into(), "3".into()]);
                    }
                    if let Some(r) = self.replay_speed {
                        args.extend(["--replay-speed".into(), r.to_string().into()]);
                    }
                }
                "detector" => args.extend(["--boxes".into(), self.boxes.into()]),
                "recorder" => {
                    if let Some((out, every)) = &self.record {
                        args.extend(["--out".into(), out.clone().into_os_string()]);
                        if let Some(n) = every {
                            args.extend(["--every".into(), n.to_string().into()]);
                        }
                    }
                    if let Some(a) = self.view {
                        args.extend(["--view".into(), a.to_string().into()]);
                    }
                    if let Some((ring_s, on_refusal)) = self.record_ring {
                        args.extend(["--ring-s".into(), ring_s.to_string().into()]);
                        if on_refusal {
                            args.push("--record-on-refusal".into());
                        }
                    }
                }
                "arm-controller" => {
                    stdout = self.arm_stdout;
                    if let Some(p) = &self.poses_out {
                        args.extend(["--poses-out".into(), p.clone().into_os_string()]);
                    }
                    if let (Some(n), true) = (self.frames, self.arm_stops_at_frames) {
                        args.extend(["--frames".into(), n.to_string().into()]);
                    }
                    if let Some(r) = self.report_interval_s {
                        args.extend(["--report-interval-s".into(), r.to_string().into()]);
                    }
                    args.extend([
                        "--print-pose-interval-s".into(),
                        self.print_pose_interval_s.to_string().into(),
                    ]);
                }
                _ => {}
            }
            specs.push(StageSpec {
                name,
                program,
                args,
                env,
                stdout,
            });
        }
        Ok(specs)
    }
}

/// Asks every stage to check its configuration (`--check-config`) with the arguments it
/// will get; one error listing every stage's problems, before any stage starts.
pub fn check_configs(specs: &[StageSpec]) -> anyhow::Result<()> {
    let mut problems = Vec::new();
    for spec in specs {
        let out = Command::new(&spec.program)
            .args(&spec.args)
            .envs(spec.env.iter().map(|(k, v)| (k, v)))
            .arg("--check-config")
            .env("RUST_LOG", "error")
            .env("NO_COLOR", "1")
            .stdin(Stdio::null())
            .output()
            .with_context(|| format!("starting {} ({})", spec.name, spec.program.display()))?;
        if !out.status.success() {
            let text = String::from_utf8_lossy(&out.stderr);
            // Each line is a log event: keep its message, not its timestamp and target.
            let why: Vec<&str> = text
                .lines()
                .map(graspline_node::log_message)
                .filter(|l| !l.is_empty())
                .collect();
            problems.push(format!("{}: {}", spec.name, why.join(" / ")));
        }
    }
    if problems.is_empty() {
        return Ok(());
    }
    bail!(
        "the configuration is not usable; nothing was started:\n  {}",
        problems.join("\n  ")
    )
}

/// Starts the stages of `plan` in order; returns the supervisor and the arm's stdout when piped.
pub fn start_pipeline(
    plan: &PipelinePlan,
) -> anyhow::Result<(Supervisor, Option<std::process::ChildStdout>)> {
    let specs = plan.specs()?;
    check_configs(&specs)?;
    let mut sup = Supervisor::new(&plan.transport)?;
    if let Some(p) = &plan.poses_out {
        // A new run starts a new file; the arm controller only ever appends, so a restart
        // of it mid-run keeps what was written.
        std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?;
    }
    let mut arm_out = None;
    for spec in specs {
        let is_arm = spec.name == "arm-controller";
        let out = sup.start(spec)?;
        if is_arm {
            arm_out = out;
        }
        // Each one creates its subscribers before the next creates the publishers.
        std::thread::sleep(Duration::from_millis(150));
    }
    Ok((sup, arm_out))
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.config.as_deref())?;
    let common = graspline_node::CommonArgs {
        instance: args.instance.clone(),
        iox2_root: std::env::var("GRASPLINE_IOX2_ROOT").ok(),
        ..Default::default()
    };
    let transport = file.transport(&common)?;
    let source = match &args.source {
        Some(s) => s.clone(),
        None => file
            .section::<toml::Table>("camera")?
            .get("source")
            .and_then(|v| v.as_str())
            .unwrap_or("sim")
            .to_string(),
    };
    let boxes = resolve_boxes(args.boxes, &source, &file)?;
    if let Some(f) = args.fps
        && !(f.is_finite() && f > 0.0 && f <= 1000.0)
    {
        bail!("--fps {f}: frames per second in (0, 1000]");
    }
    let plan = PipelinePlan {
        transport,
        source: source.clone(),
        boxes,
        fps: args.fps,
        frames: args.frames,
        config: args.config.clone(),
        bin_dir: bin_dir(args.bin_dir.as_deref())?,
        poses_out: args.poses_out.clone(),
        stats_dir: None,
        report_interval_s: args.report_interval_s,
        print_pose_interval_s: args.print_pose_interval_s,
        arm_stdout: StdoutMode::Inherit,
        arm_stops_at_frames: true,
        record: args.record.clone().map(|p| (p, args.record_every)),
        record_ring: args.record_ring_s.map(|s| (s, args.record_on_refusal)),
        view: args.view,
        replay_speed: args.replay_speed,
        sim_size: args.size.resolve(&source)?,
    };
    eprintln!(
        "graspline run: source {source}, boxes {boxes}, instance {} (Ctrl-C stops)",
        plan.transport.instance
    );
    let (mut sup, _) = start_pipeline(&plan)?;
    let outcome = sup.supervise(args.frames.is_some(), |_| {});
    let statuses = sup.stop_all(Duration::from_secs(3));
    sup.finish();
    let outcome = outcome?;
    tracing::info!(?outcome, "pipeline stopped");
    let failed: Vec<_> = statuses
        .iter()
        .filter(|(_, s)| !s.is_some_and(|s| s.success() || s.signal().is_some()))
        .map(|(n, s)| format!("{n} ({s:?})"))
        .collect();
    if !failed.is_empty() && outcome != Outcome::Interrupted {
        bail!("stages failed: {}", failed.join(", "));
    }
    Ok(())
}

use std::os::unix::process::ExitStatusExt as _;
