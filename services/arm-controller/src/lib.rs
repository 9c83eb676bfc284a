//! `arm-controller`: the end of the pipeline.
//!
//! It receives every grasp pose, records the latency of each stage and end to end
//! (capture → pose received here) in HdrHistograms, prints a percentile table every few
//! seconds and at exit, optionally appends each pose as a flushed JSON line, and hands the
//! newest pose to the arm only when the [`SafetyGate`] passes it: a grasp, finite, a proper
//! rotation, inside the workspace, confident enough, and fresh on the pipeline's one clock.
//! Every refusal is counted by its reason; the arm holds position.
//!
//! The arm's motion interface is not part of this repository: [`Controller::forward`] is
//! where it plugs in (today it logs the command at `debug`).

pub mod gate;
pub mod latency;

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;
use std::time::Duration;

use graspline_transport::{
    CallbackProgression, MsgSubscriber, Node, SeqTracker, TransportError, clock, drain, service,
    waitset,
};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use shared_types::messages::{GraspPose, PoseStatus};

pub use gate::{Refusal, SafetyConfig, SafetyConfigError, SafetyGate};
pub use graspline_node::Percentiles;
pub use latency::{Latencies, STAGES, durations};

/// The `[arm]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmConfig {
    /// A pose whose frame was captured longer ago than this is never forwarded.
    pub max_pose_age_ms: f64,
    /// Poses below this confidence (0..1) are never forwarded.
    pub min_confidence: f64,
    /// The box, in the robot base frame, a grasp position must lie in (metres): the arm's
    /// reach. The default suits the default camera mount (`[robot]`); set it on the robot.
    pub workspace_min_m: [f64; 3],
    pub workspace_max_m: [f64; 3],
    /// Seconds between two latency tables on stdout (0: only at exit).
    pub report_interval_s: f64,
    /// Seconds between two pose lines on stdout (0: none).
    pub print_pose_interval_s: f64,
}

impl Default for ArmConfig {
    fn default() -> Self {
        let s = SafetyConfig::default();
        Self {
            max_pose_age_ms: s.max_pose_age_ms,
            min_confidence: s.min_confidence,
            workspace_min_m: s.workspace_min_m,
            workspace_max_m: s.workspace_max_m,
            report_interval_s: 5.0,
            print_pose_interval_s: 0.0,
        }
    }
}

impl ArmConfig {
    pub fn safety(&self) -> SafetyConfig {
        SafetyConfig {
            max_pose_age_ms: self.max_pose_age_ms,
            min_confidence: self.min_confidence,
            workspace_min_m: self.workspace_min_m,
            workspace_max_m: self.workspace_max_m,
        }
    }

    /// Every problem of the section at once.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        let mut problems = Vec::new();
        if let Err(e) = self.safety().validate() {
            problems.push(e.to_string());
        }
        for (name, v) in [
            ("report_interval_s", self.report_interval_s),
            ("print_pose_interval_s", self.print_pose_interval_s),
        ] {
            if !(v.is_finite() && (0.0..=86_400.0).contains(&v)) {
                problems.push(format!(
                    "[arm] {name} = {v}: use a number of seconds in [0, 86400]"
                ));
            }
        }
        match problems.is_empty() {
            true => Ok(()),
            false => Err(SafetyConfigError::new(problems.join("; "))),
        }
    }
}

/// Counters and summaries written at exit.
#[derive(Debug, Default, Clone, Serialize, Deserialize)]
pub struct ArmStats {
    pub poses_received: u64,
    pub poses_ok: u64,
    /// Poses handed to the arm.
    pub forwarded: u64,
    /// Poses not handed to the arm, by [`Refusal::name`] (every reason listed, 0 included).
    pub refused: BTreeMap<String, u64>,
    /// Gaps in the frame ids of received poses (frames that produced no pose here).
    pub skipped: u64,
    /// Errors of OK poses against the frames' ground truth (simulated or labelled frames),
    /// micrometres and millidegrees.
    pub position_error_um: Percentiles,
    pub orientation_error_mdeg: Percentiles,
    pub stages_us: BTreeMap<String, Percentiles>,
}

/// One line of the poses file.
#[derive(Serialize)]
struct PoseLine<'a> {
    frame_id: u64,
    /// `CLOCK_MONOTONIC` ns of the frame's exposure.
    capture_ns: u64,
    status: &'a str,
    position_m: Option<[f32; 3]>,
    base_position_m: Option<[f32; 3]>,
    chuck_axis: Option<[f32; 3]>,
    confidence: f32,
    e2e_latency_us: Option<u64>,
    forwarded: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    refused: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    failure_reason: Option<&'a str>,
    /// An OK pose whose confidence the estimator capped: the rule that did.
    #[serde(skip_serializing_if = "Option::is_none")]
    capped: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    position_error_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    orientation_error_deg: Option<Option<f64>>,
}

/// The stage.
pub struct Controller {
    cfg: ArmConfig,
    gate: SafetyGate,
    latencies: Latencies,
    seq: SeqTracker,
    poses_out: Option<File>,
    line: Vec<u8>,
    /// Refusals by `Refusal as usize`; `stats.refused` is filled from it for reports.
    refused: [u64; Refusal::ALL.len()],
    last_print_ns: u64,
    position_error_um: Histogram<u64>,
    orientation_error_mdeg: Histogram<u64>,
    pub stats: ArmStats,
}

/// What became of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Handed to the arm.
    Forwarded,
    /// Not handed to the arm, and why.
    Refused(Refusal),
}

/// Why the stage could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    #[error(transparent)]
    Config(#[from] SafetyConfigError),
    #[error("opening the poses file {}: {source}", path.display())]
    PosesFile {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
}

fn histogram() -> Histogram<u64> {
    // 1 unit to 10^9 units (1 km, 1000 degrees) at 3 significant digits; allocated once.
    Histogram::new_with_bounds(1, 1_000_000_000, 3).expect("valid histogram bounds")
}

impl Controller {
    /// `poses_out` is opened for appending: a restarted arm controller adds to the file its
    /// predecessor wrote, and every line is written whole and flushed as the pose arrives.
    pub fn new(cfg: &ArmConfig, poses_out: Option<&Path>) -> Result<Self, ControllerError> {
        cfg.validate()?;
        let gate = SafetyGate::new(cfg.safety())?;
        let poses_out = match poses_out {
            Some(p) => Some(
                OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .map_err(|source| ControllerError::PosesFile {
                        path: p.into(),
                        source,
                    })?,
            ),
            None => None,
        };
        let stats = ArmStats::default();
        Ok(Self {
            cfg: cfg.clone(),
            gate,
            latencies: Latencies::new(),
            seq: SeqTracker::default(),
            poses_out,
            line: Vec::with_capacity(512),
            refused: [0; Refusal::ALL.len()],
            last_print_ns: 0,
            position_error_um: histogram(),
            orientation_error_mdeg: histogram(),
            stats,
        })
    }

    pub fn latencies(&self) -> &Latencies {
        &self.latencies
    }

    /// Records one pose received at `received_ns`; `newest` says whether it is the newest
    /// of the batch just received (only that one may be forwarded).
    pub fn on_pose(
        &mut self,
        p: &GraspPose,
        received_ns: u64,
        newest: bool,
    ) -> std::io::Result<Verdict> {
        let span = tracing::info_span!("frame", id = p.frame_id);
        let _entered = span.enter();
        self.stats.poses_received += 1;
        self.stats.skipped += self.seq.observe(p.frame_id);
        self.latencies.record(&p.stamps, received_ns);
        let ok = p.status == PoseStatus::OK;
        self.stats.poses_ok += u64::from(ok);
        let verdict = match self.gate.check(p, received_ns) {
            Ok(()) if newest => {
                self.forward(p);
                Verdict::Forwarded
            }
            Ok(()) => Verdict::Refused(Refusal::Superseded),
            Err(r) => Verdict::Refused(r),
        };
        if let Verdict::Refused(r) = verdict {
            self.refused[r as usize] += 1;
            if r != Refusal::NotAGrasp {
                tracing::debug!(reason = r.name(), capped = p.reason(), "pose not forwarded");
            }
        }
        // Scored by the grasp estimator against the frame's ground truth (simulated or
        // labelled frames only); evaluation, never part of the verdict above.
        let errors = p.truth_errors().filter(|_| ok);
        if let Some((e_pos, e_ori)) = errors {
            let _ = self
                .position_error_um
                .record((e_pos * 1e6).round().max(1.0) as u64);
            if e_ori.is_finite() {
                let _ = self
                    .orientation_error_mdeg
                    .record((e_ori.abs() * 1e3).round().max(1.0) as u64);
            }
        }
        let e2e_us = clock::elapsed_ns(p.stamps.capture_ns, received_ns).map(|n| n / 1000);
        if let Some(f) = &mut self.poses_out {
            let line = PoseLine {
                frame_id: p.frame_id,
                capture_ns: p.stamps.capture_ns,
                status: p.status.name(),
                position_m: ok.then(|| p.position_m()),
                base_position_m: ok.then_some(p.base_from_grasp.translation_m),
                chuck_axis: ok.then_some(p.chuck_axis_camera),
                confidence: p.confidence,
                e2e_latency_us: e2e_us,
                forwarded: verdict == Verdict::Forwarded,
                refused: match verdict {
                    Verdict::Refused(r) => Some(r.name()),
                    Verdict::Forwarded => None,
                },
                failure_reason: (!ok).then(|| p.reason()),
                capped: Some(p.reason()).filter(|r| ok && !r.is_empty()),
                position_error_m: errors.map(|e| e.0),
                orientation_error_deg: errors.map(|e| Some(e.1).filter(|v| v.is_finite())),
            };
            // One write per line on an O_APPEND file: a crash loses at most the pose being
            // written, never what was written before.
            self.line.clear();
            serde_json::to_writer(&mut self.line, &line)?;
            self.line.push(b'\n');
            f.write_all(&self.line)?;
        }
        if self.cfg.print_pose_interval_s > 0.0
            && received_ns.saturating_sub(self.last_print_ns) as f64
                >= self.cfg.print_pose_interval_s * 1e9
        {
            self.last_print_ns = received_ns;
            println!("{}", pose_line(p, e2e_us, errors, verdict));
        }
        Ok(verdict)
    }

    /// Hands a fresh, valid pose to the arm. The motion interface plugs in here.
    fn forward(&mut self, p: &GraspPose) {
        self.stats.forwarded += 1;
        tracing::debug!(
            base_from_grasp = ?p.base_from_grasp,
            confidence = p.confidence,
            "grasp forwarded to the arm"
        );
    }

    /// The counters plus the percentiles of every stage and of the errors.
    pub fn summary(&self) -> ArmStats {
        let mut s = self.stats.clone();
        s.refused = self.refused_by_name();
        s.position_error_um = Percentiles::of(&self.position_error_um);
        s.orientation_error_mdeg = Percentiles::of(&self.orientation_error_mdeg);
        s.stages_us = self
            .latencies
            .all()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        s
    }

    /// Every refusal reason with its count (0 included).
    pub fn refused_by_name(&self) -> BTreeMap<String, u64> {
        Refusal::ALL
            .iter()
            .map(|&r| (r.name().to_string(), self.refused[r as usize]))
            .collect()
    }

    pub fn report(&self) -> String {
        let s = &self.stats;
        let refused: Vec<String> = self
            .refused_by_name()
            .iter()
            .filter(|(k, v)| **v > 0 && k.as_str() != Refusal::NotAGrasp.name())
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        format!(
            "poses {} (ok {}), forwarded {}, refused: {}, skipped {}\n{}",
            s.poses_received,
            s.poses_ok,
            s.forwarded,
            if refused.is_empty() {
                "none".into()
            } else {
                refused.join(", ")
            },
            s.skipped,
            self.latencies.table()
        )
    }
}

fn pose_line(
    p: &GraspPose,
    e2e_us: Option<u64>,
    errors: Option<(f64, f64)>,
    verdict: Verdict,
) -> String {
    let e2e = match e2e_us {
        Some(us) => format!("e2e {:.1} ms", us as f64 / 1000.0),
        None => "e2e unknown (capture time on another clock)".into(),
    };
    if p.status != PoseStatus::OK {
        return format!(
            "frame {:>6}: {} ({}), {e2e}",
            p.frame_id,
            p.status.name(),
            p.reason(),
        );
    }
    let [x, y, z] = p.position_m();
    let [ax, ay, az] = p.chuck_axis_camera;
    let b = p.base_from_grasp.translation_m;
    let mut s = format!(
        "frame {:>6}: grasp at ({x:+.3}, {y:+.3}, {z:+.3}) m camera, ({:+.3}, {:+.3}, {:+.3}) m base, chuck ({ax:+.2}, {ay:+.2}, {az:+.2}), confidence {:.2}, {e2e}",
        p.frame_id, b[0], b[1], b[2], p.confidence,
    );
    if let Verdict::Refused(r) = verdict {
        s += &format!(", NOT FORWARDED ({})", r.name());
    }
    if let Some((e_pos, e_ori)) = errors {
        s += &format!(" [error {:.1} mm, {e_ori:.1} deg]", e_pos * 1000.0);
    }
    s
}

/// Options of [`run`] beyond the configuration file.
pub struct RunOptions<'a> {
    pub poses_out: Option<&'a Path>,
    /// Stop once the pose of frame `frames - 1` (or that many poses) arrived.
    pub frames: Option<u64>,
}

/// Runs the stage until SIGINT / SIGTERM or `opts.frames`.
pub fn run(node: &Node, cfg: &ArmConfig, opts: &RunOptions<'_>) -> anyhow::Result<ArmStats> {
    let mut ctl = Controller::new(cfg, opts.poses_out)?;
    let poses: MsgSubscriber<GraspPose> = node.subscriber(service::POSES)?;
    let ws = waitset()?;
    // systemd's watchdog (Type=notify): the loop wakes at least this often to ping.
    let mut watchdog = graspline_node::Watchdog::from_env();
    let _watchdog_wake = watchdog.attach(&ws)?;
    let attach = |e: graspline_transport::iceoryx2::waitset::WaitSetAttachmentError| {
        TransportError::WaitSet(e.to_string())
    };
    let _g_poses = ws.attach_notification(poses.listener()).map_err(attach)?;
    let report = (cfg.report_interval_s > 0.0)
        .then(|| ws.attach_interval(Duration::from_secs_f64(cfg.report_interval_s)))
        .transpose()
        .map_err(attach)?;
    tracing::info!(
        max_pose_age_ms = cfg.max_pose_age_ms,
        min_confidence = cfg.min_confidence,
        workspace_min_m = ?cfg.workspace_min_m,
        workspace_max_m = ?cfg.workspace_max_m,
        "arm-controller ready"
    );
    let mut batch: Vec<GraspPose> = Vec::with_capacity(node.config().message_buffer + 1);
    watchdog.ready();
    'run: loop {
        watchdog.tick();
        let mut tick = false;
        let r = ws
            .wait_and_process_once(|id| {
                tick |= report.as_ref().is_some_and(|g| id.has_event_from(g));
                CallbackProgression::Continue
            })
            .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        if graspline_transport::stop_requested(r) {
            break;
        }
        drain(poses.listener());
        batch.clear();
        while let Some(p) = poses.receive()? {
            batch.push(p);
        }
        let n = batch.len();
        for (i, p) in batch.iter().enumerate() {
            // Each pose's age is read just before its check: the logging of the poses before
            // it (a slow disk, a journal applying backpressure) must not make it look younger.
            ctl.on_pose(p, clock::monotonic_ns(), i + 1 == n)?;
            if let Some(frames) = opts.frames
                && (graspline_transport::frame_seq(p.frame_id) + 1 >= frames
                    || ctl.stats.poses_received >= frames)
            {
                break 'run;
            }
        }
        if tick {
            println!("{}", ctl.report());
        }
    }
    println!("{}", ctl.report());
    tracing::info!(
        poses = ctl.stats.poses_received,
        forwarded = ctl.stats.forwarded,
        refused = ?ctl.refused_by_name(),
        skipped = ctl.stats.skipped,
        "arm-controller stopped"
    );
    Ok(ctl.summary())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::StageStamps;

    /// An OK pose whose confidence the estimator capped, as `grasp-estimator` sends it: the
    /// arm refuses it for low confidence and its `--poses-out` line names the cap.
    #[test]
    fn a_capped_pose_is_refused_and_its_line_names_the_cap() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("poses.jsonl");
        let cfg = ArmConfig::default();
        let mut ctl = Controller::new(&cfg, Some(&path)).unwrap();
        let received_ns = 10_000_000_000;
        let stamps = StageStamps {
            capture_ns: received_ns - 5_000_000,
            ..StageStamps::default()
        };
        let middle = |i: usize| ((cfg.workspace_min_m[i] + cfg.workspace_max_m[i]) / 2.0) as f32;
        let pose = |reason: &str, confidence: f32| {
            let mut p = GraspPose::failed(7, PoseStatus::OK, reason, stamps);
            p.base_from_grasp.translation_m = [middle(0), middle(1), middle(2)];
            p.confidence = confidence;
            p
        };
        let capped = ctl
            .on_pose(&pose("chuck_tip_beyond_drill", 0.4), received_ns, true)
            .unwrap();
        assert_eq!(capped, Verdict::Refused(Refusal::LowConfidence));
        let plain = ctl.on_pose(&pose("", 0.9), received_ns, true).unwrap();
        assert_eq!(plain, Verdict::Forwarded);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines[0]["capped"], "chuck_tip_beyond_drill");
        assert_eq!(lines[0]["refused"], "low_confidence");
        assert!(lines[0].get("failure_reason").is_none());
        assert!(lines[1].get("capped").is_none(), "{}", lines[1]);
    }
}
