//! `arm-controller`: the end of the pipeline.
//!
//! It receives every grasp pose, records the latency of each stage and end to end
//! (capture → pose received here) in HdrHistograms, prints a percentile table every few
//! seconds and at exit, optionally writes each pose as a JSON line, and hands the newest
//! valid pose to the arm, but never one older than `max_pose_age_ms`: a stale pose is
//! counted and dropped (the arm holds position).
//!
//! The arm's motion interface is not part of this repository: [`Controller::forward`] is
//! where it plugs in (today it logs the command at `debug`).

pub mod latency;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Duration;

use graspline_transport::{
    CallbackProgression, MsgSubscriber, Node, SeqTracker, TransportError, WaitSetRunResult, clock,
    drain, service, waitset,
};
use serde::{Deserialize, Serialize};
use serde_json::json;
use shared_types::messages::{GraspPose, PoseStatus};

pub use graspline_node::Percentiles;
pub use latency::{Latencies, STAGES};

/// The `[arm]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmConfig {
    /// A pose whose frame was captured longer ago than this is never forwarded.
    pub max_pose_age_ms: f64,
    /// Seconds between two latency tables on stdout (0: only at exit).
    pub report_interval_s: f64,
    /// Seconds between two pose lines on stdout (0: none).
    pub print_pose_interval_s: f64,
}

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            max_pose_age_ms: 100.0,
            report_interval_s: 5.0,
            print_pose_interval_s: 0.0,
        }
    }
}

/// Counters and histograms written at exit.
#[derive(Debug, Default, Clone, Serialize, Deserialize)]
pub struct ArmStats {
    pub poses_received: u64,
    pub poses_ok: u64,
    /// Poses handed to the arm.
    pub forwarded: u64,
    /// OK poses refused for their age.
    pub stale: u64,
    /// Gaps in the frame ids of received poses (frames that produced no pose here).
    pub skipped: u64,
    pub position_error_m: Vec<f64>,
    pub orientation_error_deg: Vec<f64>,
    pub stages_us: std::collections::BTreeMap<String, Percentiles>,
}

/// The stage.
pub struct Controller {
    cfg: ArmConfig,
    latencies: Latencies,
    seq: SeqTracker,
    poses_out: Option<BufWriter<File>>,
    last_print_ns: u64,
    pub stats: ArmStats,
}

/// What became of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Handed to the arm.
    Forwarded,
    /// Valid but too old.
    Stale,
    /// Not a grasp (no detection, estimate failed, bad frame).
    NotAGrasp,
}

impl Controller {
    pub fn new(cfg: &ArmConfig, poses_out: Option<&Path>) -> std::io::Result<Self> {
        let poses_out = match poses_out {
            Some(p) => Some(BufWriter::new(File::create(p)?)),
            None => None,
        };
        Ok(Self {
            cfg: cfg.clone(),
            latencies: Latencies::new(),
            seq: SeqTracker::default(),
            poses_out,
            last_print_ns: 0,
            stats: ArmStats::default(),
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
        let age_ms = clock::us_between(p.stamps.capture_ns, received_ns) as f64 / 1000.0;
        let ok = p.status == PoseStatus::OK;
        self.stats.poses_ok += u64::from(ok);
        let verdict = if !ok {
            Verdict::NotAGrasp
        } else if p.stamps.capture_ns == 0 || age_ms > self.cfg.max_pose_age_ms {
            self.stats.stale += 1;
            tracing::debug!(age_ms, "stale pose not forwarded");
            Verdict::Stale
        } else if newest {
            self.forward(p);
            Verdict::Forwarded
        } else {
            // A newer pose came in the same batch; it supersedes this one.
            Verdict::Stale
        };
        // Scored by the grasp estimator against the frame's ground truth (simulated or
        // labelled frames only); evaluation, never part of the verdict above.
        let errors = p.truth_errors().filter(|_| ok);
        if let Some((e_pos, e_ori)) = errors {
            self.stats.position_error_m.push(e_pos);
            self.stats.orientation_error_deg.push(e_ori);
        }
        let e2e_us = clock::us_between(p.stamps.capture_ns, received_ns);
        if let Some(w) = &mut self.poses_out {
            let mut line = json!({
                "frame_id": p.frame_id,
                "status": p.status.name(),
                "position_m": ok.then(|| p.position_m()),
                "chuck_axis": ok.then_some(p.chuck_axis_camera),
                "confidence": p.confidence,
                "e2e_latency_us": e2e_us,
                "forwarded": verdict == Verdict::Forwarded,
            });
            if !ok {
                line["failure_reason"] = p.reason().into();
            }
            if let Some((e_pos, e_ori)) = errors {
                line["position_error_m"] = e_pos.into();
                line["orientation_error_deg"] = if e_ori.is_finite() {
                    e_ori.into()
                } else {
                    serde_json::Value::Null
                };
            }
            serde_json::to_writer(&mut *w, &line)?;
            w.write_all(b"\n")?;
        }
        if self.cfg.print_pose_interval_s > 0.0
            && received_ns.saturating_sub(self.last_print_ns) as f64
                >= self.cfg.print_pose_interval_s * 1e9
        {
            self.last_print_ns = received_ns;
            println!("{}", pose_line(p, e2e_us, errors));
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

    pub fn flush(&mut self) -> std::io::Result<()> {
        if let Some(w) = &mut self.poses_out {
            w.flush()?;
        }
        Ok(())
    }

    /// The counters plus the percentiles of every stage.
    pub fn summary(&self) -> ArmStats {
        let mut s = self.stats.clone();
        s.stages_us = self
            .latencies
            .all()
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        s
    }

    pub fn report(&self) -> String {
        let s = &self.stats;
        format!(
            "poses {} (ok {}), forwarded {}, stale {}, skipped {}\n{}",
            s.poses_received,
            s.poses_ok,
            s.forwarded,
            s.stale,
            s.skipped,
            self.latencies.table()
        )
    }
}

fn pose_line(p: &GraspPose, e2e_us: u64, errors: Option<(f64, f64)>) -> String {
    if p.status != PoseStatus::OK {
        return format!(
            "frame {:>6}: {} ({}), e2e {:.1} ms",
            p.frame_id,
            p.status.name(),
            p.reason(),
            e2e_us as f64 / 1000.0
        );
    }
    let [x, y, z] = p.position_m();
    let [ax, ay, az] = p.chuck_axis_camera;
    let b = p.base_from_grasp.translation_m;
    let mut s = format!(
        "frame {:>6}: grasp at ({x:+.3}, {y:+.3}, {z:+.3}) m camera, ({:+.3}, {:+.3}, {:+.3}) m base, chuck ({ax:+.2}, {ay:+.2}, {az:+.2}), confidence {:.2}, e2e {:.1} ms",
        p.frame_id,
        b[0],
        b[1],
        b[2],
        p.confidence,
        e2e_us as f64 / 1000.0
    );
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
        "arm-controller ready"
    );
    let mut batch: Vec<GraspPose> = Vec::with_capacity(node.config().message_buffer + 1);
    'run: loop {
        let mut tick = false;
        let r = ws
            .wait_and_process_once(|id| {
                tick |= report.as_ref().is_some_and(|g| id.has_event_from(g));
                CallbackProgression::Continue
            })
            .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        if matches!(
            r,
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
        ) {
            break;
        }
        drain(poses.listener());
        batch.clear();
        while let Some(p) = poses.receive()? {
            batch.push(p);
        }
        let now = clock::monotonic_ns();
        let n = batch.len();
        for (i, p) in batch.iter().enumerate() {
            ctl.on_pose(p, now, i + 1 == n)?;
            if let Some(frames) = opts.frames
                && (p.frame_id + 1 >= frames || ctl.stats.poses_received >= frames)
            {
                break 'run;
            }
        }
        if tick {
            ctl.flush()?;
            println!("{}", ctl.report());
        }
    }
    ctl.flush()?;
    println!("{}", ctl.report());
    tracing::info!(
        poses = ctl.stats.poses_received,
        forwarded = ctl.stats.forwarded,
        stale = ctl.stats.stale,
        skipped = ctl.stats.skipped,
        "arm-controller stopped"
    );
    Ok(ctl.summary())
}
