//! The `detector` process: frames in (read in place from shared memory), boxes out.
//!
//! Box sources ([`BoxMode`]), both a [`Detector`] of `graspline-detection`:
//! - `model` (the default, the product): the trained ONNX model through [`OrtDetector`].
//! - `oracle`: the simulator's ground-truth box of the drill, score 1 ([`OracleDetector`]).
//!   Clearly labelled in every message (`source = oracle`) and refused for frames without
//!   *simulator* ground truth, so it can only run on the synthetic camera: tests and demos
//!   where the model or the ONNX Runtime library is not available.

use graspline_detection::{
    Detector, DetectorConfig, LoadError, OracleDetector, OrtDetector, RgbView, SimulatorTruth,
};
use graspline_transport::{
    CallbackProgression, FrameSample, FrameSubscriber, MsgPublisher, Node, SeqTracker,
    TransportError, clock, drain, service, waitset,
};
use serde::{Deserialize, Serialize};
use shared_types::messages::{BoxSource, Detection, Detections, RgbdFrame, StageStamps};
use std::time::Duration;

/// Where the boxes come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum BoxMode {
    /// The trained detector model.
    #[default]
    Model,
    /// Ground-truth boxes of the synthetic camera (tests/demos without a model).
    Oracle,
}

/// The `[detector_node]` section (the model itself is configured in `[detector]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeConfig {
    pub boxes: BoxMode,
}

/// Counters written at exit.
#[derive(Debug, Default, Clone, Serialize)]
pub struct NodeStats {
    pub frames_received: u64,
    /// Frames replaced by a newer one before the detector took them (gaps in `frame_id`).
    pub frames_skipped: u64,
    pub detections_sent: u64,
    /// Frames with no box.
    pub empty: u64,
    /// Frames the detector could not process (counted and skipped).
    pub errors: u64,
    /// Detections whose `send` reached no subscriber.
    pub undelivered: u64,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    #[error("bad frame: {0}")]
    Frame(#[from] shared_types::messages::FrameError),
    #[error(transparent)]
    Detect(#[from] graspline_detection::DetectError),
}

/// The stage.
pub struct DetectorNode {
    detector: Box<dyn Detector>,
    source: BoxSource,
    pub stats: NodeStats,
}

impl DetectorNode {
    /// Loads the model (model mode); all buffers are allocated here.
    pub fn new(node_cfg: &NodeConfig, det_cfg: &DetectorConfig) -> Result<Self, LoadError> {
        let (detector, source): (Box<dyn Detector>, _) = match node_cfg.boxes {
            BoxMode::Model => (
                Box::new(OrtDetector::new(det_cfg.clone())?),
                BoxSource::MODEL,
            ),
            BoxMode::Oracle => {
                tracing::warn!(
                    "ORACLE BOXES: detections are the simulator's ground truth, not a model"
                );
                (Box::new(OracleDetector::new()), BoxSource::ORACLE)
            }
        };
        Ok(Self {
            detector,
            source,
            stats: NodeStats::default(),
        })
    }

    pub fn source(&self) -> BoxSource {
        self.source
    }

    /// Finds the drill boxes of one frame into `out` (best first).
    pub fn step(
        &mut self,
        frame: &RgbdFrame,
        payload: &[u8],
        out: &mut Detections,
    ) -> Result<(), StepError> {
        let rgb = frame.rgb(payload)?;
        let t = &frame.truth;
        let truth = match (t.valid != 0 && t.simulated != 0, t.has_drill != 0) {
            (false, _) => SimulatorTruth::Unknown,
            (true, false) => SimulatorTruth::NoDrill,
            (true, true) => SimulatorTruth::Drill(t.bbox_xyxy_px),
        };
        let view = RgbView::packed(rgb, frame.width(), frame.height()).with_truth(truth);
        for d in self.detector.detect(&view)? {
            if !out.push(Detection {
                bbox_xyxy_px: d.bbox,
                score: d.score,
                class_id: d.class_id,
            }) {
                break;
            }
        }
        Ok(())
    }
}

/// Runs the stage until SIGINT / SIGTERM.
pub fn run(node: &Node, stage: &mut DetectorNode) -> Result<(), TransportError> {
    let frames: FrameSubscriber = node.frame_subscriber(service::FRAMES)?;
    let detections: MsgPublisher<Detections> = node.publisher(service::DETECTIONS)?;
    let ws = waitset()?;
    // systemd's watchdog (Type=notify): the loop wakes at least this often to ping.
    let mut watchdog = graspline_node::Watchdog::from_env();
    let _watchdog_wake = watchdog.attach(&ws)?;
    let _guard = ws
        .attach_notification(frames.listener())
        .map_err(|e| TransportError::WaitSet(e.to_string()))?;
    let mut seq = SeqTracker::default();
    tracing::info!(boxes = stage.source().name(), "detector ready");
    watchdog.ready();
    // The frame taken while the previous one's detections were being sent.
    let mut next: Option<FrameSample> = None;
    loop {
        watchdog.tick();
        // With a frame in hand the wait only looks for a stop; otherwise it sleeps.
        let r = match next.is_some() {
            true => ws.wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                Duration::ZERO,
            ),
            false => ws.wait_and_process_once(|_| CallbackProgression::Continue),
        }
        .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        if graspline_transport::stop_requested(r) {
            break;
        }
        drain(frames.listener());
        // Newest wins: a frame that was overwritten while we worked shows up as a gap.
        let sample = match next.take() {
            Some(s) => s,
            None => match frames.receive_newest()? {
                Some((s, _)) => s,
                None => continue,
            },
        };
        let received_ns = clock::monotonic_ns();
        let h = sample.user_header();
        let span = tracing::info_span!("frame", id = h.frame_id);
        let _entered = span.enter();
        stage.stats.frames_received += 1;
        stage.stats.frames_skipped += seq.observe(h.frame_id);
        let stamps = StageStamps {
            capture_ns: h.capture_time_ns,
            ingest_sent_ns: h.publish_time_ns,
            detector_received_ns: received_ns,
            ..StageStamps::default()
        };
        let mut out = Detections::new(h.frame_id, stage.source(), stamps);
        if let Err(e) = stage.step(h, sample.payload(), &mut out) {
            stage.stats.errors += 1;
            if stage.stats.errors.is_power_of_two() {
                tracing::warn!(count = stage.stats.errors, "frame not detected: {e}");
            }
            // An empty message still lets the estimator release the frame.
            out.count = 0;
        }
        drop(sample);
        // Take the next frame before sending, and say which one it is: the estimator then
        // keeps exactly that frame while it waits (see grasp-estimator's `held`).
        next = frames.receive_newest()?.map(|(s, _)| s);
        if let Some(n) = &next {
            out.next_frame_id = n.user_header().frame_id;
        }
        stage.stats.empty += u64::from(out.count == 0);
        tracing::debug!(boxes = out.count, "detections");
        out.stamps.detector_sent_ns = clock::monotonic_ns();
        if detections.send(&out)? == 0 {
            stage.stats.undelivered += 1;
        }
        stage.stats.detections_sent += 1;
    }
    let s = &stage.stats;
    tracing::info!(
        frames = s.frames_received,
        skipped = s.frames_skipped,
        empty = s.empty,
        errors = s.errors,
        "detector stopped"
    );
    Ok(())
}
