//! `grasp-estimator`: frames + detections → grasp poses.
//!
//! A frame sample is received as soon as camera-ingest publishes it and is *held* (still in
//! shared memory, borrowed from iceoryx2) until the detector's message for the same
//! `frame_id` arrives; then the depth plane is read in place by
//! [`graspline_perception::GraspEstimator`] and the sample is released. At most
//! `held_frames` are held: when a newer frame arrives with the list full, the oldest (the
//! one being detected) and the newest (the one to be detected next) stay and the ones
//! between are released and counted, so a camera faster than the detector costs skipped
//! frames, not unmatched ones. Detections for a frame that is no longer held are counted too.
//!
//! Every detection message yields one pose message (status `ok`, `no_detection`,
//! `estimate_failed` or `bad_frame`), so the arm controller sees each frame's outcome.

pub mod held;

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, PixelBox, metrics};
use graspline_transport::{
    CallbackProgression, FrameSample, FrameSubscriber, MsgPublisher, MsgSubscriber, Node,
    SeqTracker, TransportError, clock, drain, service, waitset,
};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use shared_types::messages::{Detections, GraspPose, Pose3, PoseStatus, RgbdFrame};

/// A rigid transform in the configuration file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformConfig {
    pub translation_m: [f64; 3],
    /// Unit quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

impl TransformConfig {
    /// A finite translation and a unit quaternion (within 1e-3): a zero or NaN quaternion
    /// would turn every grasp into NaN, a scaled one would scale it.
    pub fn validate(&self) -> Result<(), String> {
        let q = self.rotation_xyzw;
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut p = Vec::new();
        if !self.translation_m.iter().all(|v| v.is_finite()) {
            p.push(format!(
                "translation_m = {:?} is not finite",
                self.translation_m
            ));
        }
        if !(norm.is_finite() && (norm - 1.0).abs() <= 1e-3) {
            p.push(format!("rotation_xyzw = {q:?} has norm {norm}, not 1"));
        }
        match p.is_empty() {
            true => Ok(()),
            false => Err(p.join("; ")),
        }
    }

    pub fn to_isometry(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.rotation_xyzw;
        let [tx, ty, tz] = self.translation_m;
        Isometry3::from_parts(
            Translation3::new(tx, ty, tz),
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
        )
    }
}

/// The `[robot]` section: where the camera is on the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// The camera optical frame in the robot base frame (`p_base = base_from_camera * p_camera`).
    pub base_from_camera: TransformConfig,
}

impl Default for RobotConfig {
    /// A camera 0.22 m above the base origin looking along the base's +x (base: x forward,
    /// y left, z up; optical: x right, y down, z forward).
    fn default() -> Self {
        Self {
            base_from_camera: TransformConfig {
                translation_m: [0.0, 0.0, 0.22],
                rotation_xyzw: [-0.5, 0.5, -0.5, 0.5],
            },
        }
    }
}

impl RobotConfig {
    pub fn validate(&self) -> Result<(), String> {
        self.base_from_camera
            .validate()
            .map_err(|e| format!("[robot] base_from_camera: {e}"))
    }
}

/// The `[estimator]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorStageConfig {
    /// Frames held while their detections are awaited (each one is a borrowed 1.5 MB sample;
    /// must stay below `[transport] frame_max_borrowed`).
    pub held_frames: usize,
    /// The detector class that is a drill.
    pub drill_class_id: u32,
    /// Boxes scoring below this are ignored (the detector has its own threshold too).
    pub min_detection_score: f32,
    /// The point-cloud method and its tuning (`[estimator.perception]`).
    pub perception: EstimatorConfig,
}

impl Default for EstimatorStageConfig {
    fn default() -> Self {
        Self {
            held_frames: 2,
            drill_class_id: 0,
            min_detection_score: 0.0,
            perception: EstimatorConfig::default(),
        }
    }
}

impl EstimatorStageConfig {
    /// The section against the transport it runs on (held frames are borrowed samples).
    pub fn validate(&self, transport: &graspline_transport::TransportConfig) -> Result<(), String> {
        let mut p = Vec::new();
        if self.held_frames < 2 {
            p.push(format!(
                "held_frames = {}: at least 2 (the frame being detected and the next)",
                self.held_frames
            ));
        }
        if self.held_frames + 1 > transport.frame_max_borrowed {
            p.push(format!(
                "held_frames = {} needs [transport] frame_max_borrowed >= {}",
                self.held_frames,
                self.held_frames + 1
            ));
        }
        let s = self.min_detection_score;
        if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
            p.push(format!("min_detection_score = {s}: a score in [0, 1]"));
        }
        p.extend(
            self.perception
                .validate()
                .into_iter()
                .map(|e| format!("perception.{e}")),
        );
        match p.is_empty() {
            true => Ok(()),
            false => Err(format!("[estimator] {}", p.join("; "))),
        }
    }
}

/// Counters written at exit.
#[derive(Debug, Default, Clone, Serialize)]
pub struct EstimatorStats {
    pub frames_received: u64,
    /// Frames replaced by a newer one before this stage took them (gaps in `frame_id`).
    pub frames_skipped: u64,
    /// Held frames released because no detections came for them in time.
    pub frames_unmatched: u64,
    pub detections_received: u64,
    /// Detections older than a newer one waiting (newest wins).
    pub detections_skipped: u64,
    /// Detections whose frame was no longer held.
    pub detections_without_frame: u64,
    pub poses_sent: u64,
    pub poses_ok: u64,
    /// Poses whose `send` reached no subscriber.
    pub poses_undelivered: u64,
}

/// The stage.
pub struct Estimator {
    cfg: EstimatorStageConfig,
    estimator: GraspEstimator,
    base_from_camera: Isometry3<f64>,
    held: held::HeldFrames<(FrameSample, u64)>,
    frame_seq: SeqTracker,
    pub stats: EstimatorStats,
}

impl Estimator {
    /// Sizes every buffer (the estimator's for `perception.buffer_pixels`, the held list).
    pub fn new(cfg: &EstimatorStageConfig, robot: &RobotConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            estimator: GraspEstimator::new(cfg.perception.clone()),
            base_from_camera: robot.base_from_camera.to_isometry(),
            held: held::HeldFrames::new(cfg.held_frames),
            frame_seq: SeqTracker::default(),
            stats: EstimatorStats::default(),
        }
    }

    /// Holds a newly received frame (releasing the middle ones when the list is full).
    pub fn on_frame(&mut self, sample: FrameSample, received_ns: u64) {
        let id = sample.user_header().frame_id;
        self.stats.frames_received += 1;
        self.stats.frames_skipped += self.frame_seq.observe(id);
        let released = self.held.push(id, (sample, received_ns));
        self.stats.frames_unmatched += released.unmatched;
    }

    /// Whether frame `id` is held.
    pub fn holds(&self, id: u64) -> bool {
        self.held.contains(id)
    }

    /// Joins `d` with its held frame and estimates; `None` when the frame is gone.
    pub fn on_detections(&mut self, d: &Detections, received_ns: u64) -> Option<GraspPose> {
        self.stats.detections_received += 1;
        let (held, released) = self.held.take(d.frame_id, d.next_frame());
        self.stats.frames_unmatched += released.unmatched;
        let Some((sample, frame_ns)) = held else {
            self.stats.detections_without_frame += 1;
            return None;
        };
        let mut pose = self.step(sample.user_header(), sample.payload(), d);
        pose.stamps.estimator_frame_ns = frame_ns;
        pose.stamps.estimator_detections_ns = received_ns;
        // `sample` drops here: the frame goes back to camera-ingest's pool.
        Some(pose)
    }

    /// The per-frame work: pick the drill box, read depth in place, estimate, express the
    /// grasp in the camera and base frames.
    pub fn step(&mut self, frame: &RgbdFrame, payload: &[u8], d: &Detections) -> GraspPose {
        let span = tracing::info_span!("frame", id = frame.frame_id);
        let _entered = span.enter();
        let stamps = d.stamps;
        let depth = match frame.depth(payload) {
            Ok(depth) => depth,
            Err(e) => {
                tracing::debug!("bad frame: {e}");
                return GraspPose::failed(
                    frame.frame_id,
                    PoseStatus::BAD_FRAME,
                    "bad_frame",
                    stamps,
                );
            }
        };
        let Some(best) = d
            .best(self.cfg.drill_class_id)
            .filter(|b| b.score >= self.cfg.min_detection_score)
        else {
            return GraspPose::failed(
                frame.frame_id,
                PoseStatus::NO_DETECTION,
                "no_detection",
                stamps,
            );
        };
        let [x0, y0, x1, y1] = best.bbox_xyxy_px;
        let image = DepthImage {
            depth,
            intrinsics: &frame.intrinsics,
        };
        match self.estimator.estimate(&image, PixelBox { x0, y0, x1, y1 }) {
            Ok(est) => {
                let base_from_grasp = self.base_from_camera * est.camera_from_grasp;
                // A capped confidence says why, so that the arm's refusal has a reason.
                let capped = est.evidence.and_then(|e| e.cap()).unwrap_or("");
                let mut pose = GraspPose::failed(frame.frame_id, PoseStatus::OK, capped, stamps);
                pose.camera_from_grasp = Pose3::from(&est.camera_from_grasp);
                pose.base_from_grasp = Pose3::from(&base_from_grasp);
                pose.chuck_axis_camera = est.chuck_axis.into_inner().map(|v| v as f32).into();
                pose.floor_normal_camera = est.floor_normal.into_inner().map(|v| v as f32).into();
                pose.confidence = est.confidence as f32;
                pose.detection_score = best.score;
                let t = &frame.truth;
                if t.valid != 0 && t.has_drill != 0 && t.has_grasp != 0 {
                    let p = est.camera_from_grasp.translation.vector;
                    pose.truth_position_error_m = metrics::position_error_m(
                        &Point3::from(p),
                        &Point3::from(t.grasp_position_m),
                    ) as f32;
                    pose.truth_orientation_error_deg = metrics::orientation_error_deg(
                        &est.chuck_axis,
                        &Vector3::from(t.chuck_axis),
                        &Vector3::from(t.floor_normal),
                    ) as f32;
                }
                tracing::debug!(confidence = est.confidence, capped, "grasp");
                pose
            }
            Err(e) => {
                tracing::debug!(reason = e.reason(), "no grasp");
                let mut pose = GraspPose::failed(
                    frame.frame_id,
                    PoseStatus::ESTIMATE_FAILED,
                    e.reason(),
                    stamps,
                );
                pose.detection_score = best.score;
                pose
            }
        }
    }
}

/// Estimates the pose of `d`'s frame and sends it.
fn publish(
    stage: &mut Estimator,
    poses: &MsgPublisher<GraspPose>,
    d: &Detections,
) -> Result<(), TransportError> {
    if let Some(mut pose) = stage.on_detections(d, clock::monotonic_ns()) {
        pose.stamps.estimator_sent_ns = clock::monotonic_ns();
        let delivered = poses.send(&pose)?;
        stage.stats.poses_sent += 1;
        stage.stats.poses_ok += u64::from(pose.status == PoseStatus::OK);
        if delivered == 0 {
            stage.stats.poses_undelivered += 1;
        }
    }
    Ok(())
}

/// Runs the stage until SIGINT / SIGTERM.
pub fn run(
    node: &Node,
    cfg: &EstimatorStageConfig,
    robot: &RobotConfig,
) -> Result<EstimatorStats, TransportError> {
    let problems: Vec<String> = [cfg.validate(node.config()), robot.validate()]
        .into_iter()
        .filter_map(Result::err)
        .collect();
    if !problems.is_empty() {
        return Err(TransportError::Config(problems.join("; ")));
    }
    let mut stage = Estimator::new(cfg, robot);
    // Subscribers first, so no publisher's first message is missed; then the publisher.
    let frames: FrameSubscriber = node.frame_subscriber(service::FRAMES)?;
    let detections: MsgSubscriber<Detections> = node.subscriber(service::DETECTIONS)?;
    let poses: MsgPublisher<GraspPose> = node.publisher(service::POSES)?;
    let ws = waitset()?;
    // systemd's watchdog (Type=notify): the loop wakes at least this often to ping.
    let mut watchdog = graspline_node::Watchdog::from_env();
    let _watchdog_wake = watchdog.attach(&ws)?;
    let attach = |e: graspline_transport::iceoryx2::waitset::WaitSetAttachmentError| {
        TransportError::WaitSet(e.to_string())
    };
    let g_frames = ws.attach_notification(frames.listener()).map_err(attach)?;
    let g_det = ws
        .attach_notification(detections.listener())
        .map_err(attach)?;
    tracing::info!(held_frames = cfg.held_frames, method = %cfg.perception.method, "grasp-estimator ready");
    watchdog.ready();
    loop {
        watchdog.tick();
        let r = ws
            .wait_and_process_once(|id| {
                let _ = id.has_event_from(&g_frames) || id.has_event_from(&g_det);
                CallbackProgression::Continue
            })
            .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        if graspline_transport::stop_requested(r) {
            break;
        }
        drain(frames.listener());
        drain(detections.listener());
        let (mut newest, mut waiting) = (None, 0u64);
        while let Some(d) = detections.receive()? {
            newest = Some(d);
            waiting += 1;
        }
        if waiting > 1 {
            // Newest wins: older waiting detections are skipped (their frames are released);
            // `on_detections` counts the newest one as received.
            stage.stats.detections_skipped += waiting - 1;
            stage.stats.detections_received += waiting - 1;
        }
        // Detections whose frame is held go first: the frames that came meanwhile could
        // otherwise push out the very frame they are for. Detections for a frame not held
        // yet (frame and detections arrived in one wake-up) go after the frames.
        let mut pending = newest;
        if let Some(d) = pending.take_if(|d| stage.holds(d.frame_id)) {
            publish(&mut stage, &poses, &d)?;
        }
        while let Some(s) = frames.receive()? {
            stage.on_frame(s, clock::monotonic_ns());
        }
        if let Some(d) = pending {
            publish(&mut stage, &poses, &d)?;
        }
    }
    let s = &stage.stats;
    tracing::info!(
        frames = s.frames_received,
        frames_skipped = s.frames_skipped,
        frames_unmatched = s.frames_unmatched,
        detections_skipped = s.detections_skipped,
        poses = s.poses_sent,
        ok = s.poses_ok,
        "grasp-estimator stopped"
    );
    Ok(stage.stats.clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};

    #[test]
    fn default_extrinsics_map_optical_axes_to_base_axes() {
        let t = RobotConfig::default().base_from_camera.to_isometry();
        // Optical z (forward) → base x; optical x (right) → base -y; optical y (down) → base -z.
        assert!((t.rotation * Vector3::z() - Vector3::x()).norm() < 1e-9);
        assert!((t.rotation * Vector3::x() + Vector3::y()).norm() < 1e-9);
        assert!((t.rotation * Vector3::y() + Vector3::z()).norm() < 1e-9);
        let p = t * Point3::new(0.0, 0.22, 1.0);
        assert!((p - Point3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
    }
}
