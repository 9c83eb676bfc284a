//! The JSON records of a recording's `/graspline/*` channels: the pipeline's messages as
//! they were, in a form any tool reads. Each has a JSON schema (`schema_json`) written into
//! the file, so Foxglove shows the fields by name.

use serde::{Deserialize, Serialize};
use shared_types::CameraIntrinsics;
use shared_types::messages::{
    Detections, FrameTruth, GraspPose, LAYOUT_VERSION, Pose3, RgbdFrame, StageStamps,
};

/// `/graspline/frame`: one camera frame's header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    pub frame_id: u64,
    pub source_seq: u64,
    /// `CLOCK_MONOTONIC` of the pipeline that recorded it.
    pub capture_time_ns: u64,
    pub publish_time_ns: u64,
    /// Serialized as the frame directory's `camera.json` fields.
    pub intrinsics: CameraIntrinsics,
    /// Simulator ground truth or a frame directory's label; `None` for a real camera.
    pub truth: Option<TruthRecord>,
}

/// [`FrameTruth`] field by field (camera optical frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthRecord {
    pub has_drill: bool,
    pub simulated: bool,
    pub bbox_xyxy_px: [f32; 4],
    pub has_grasp: bool,
    pub grasp_position_m: [f64; 3],
    pub chuck_axis: [f64; 3],
    pub floor_normal: [f64; 3],
    pub floor_offset_m: f64,
}

impl TruthRecord {
    pub fn from_truth(t: &FrameTruth) -> Option<Self> {
        (t.valid != 0).then_some(Self {
            has_drill: t.has_drill != 0,
            simulated: t.simulated != 0,
            bbox_xyxy_px: t.bbox_xyxy_px,
            has_grasp: t.has_grasp != 0,
            grasp_position_m: t.grasp_position_m,
            chuck_axis: t.chuck_axis,
            floor_normal: t.floor_normal,
            floor_offset_m: t.floor_offset_m,
        })
    }

    /// The frame header's truth for `frame_id`.
    pub fn to_truth(&self, frame_id: u64) -> FrameTruth {
        FrameTruth {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            frame_id,
            has_drill: self.has_drill.into(),
            simulated: self.simulated.into(),
            bbox_xyxy_px: self.bbox_xyxy_px,
            grasp_position_m: self.grasp_position_m,
            chuck_axis: self.chuck_axis,
            floor_normal: self.floor_normal,
            floor_offset_m: self.floor_offset_m,
            has_grasp: self.has_grasp.into(),
            _reserved: 0,
        }
    }
}

impl FrameRecord {
    pub fn from_header(h: &RgbdFrame) -> Self {
        Self {
            frame_id: h.frame_id,
            source_seq: h.source_seq,
            capture_time_ns: h.capture_time_ns,
            publish_time_ns: h.publish_time_ns,
            intrinsics: h.intrinsics,
            truth: TruthRecord::from_truth(&h.truth),
        }
    }
}

/// `/graspline/detections`: the detector's message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionsRecord {
    pub frame_id: u64,
    /// `model` or `oracle`.
    pub source: String,
    pub boxes: Vec<BoxRecord>,
    pub detector_received_ns: u64,
    pub detector_sent_ns: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxRecord {
    pub bbox_xyxy_px: [f32; 4],
    pub score: f32,
    pub class_id: u32,
}

impl From<&Detections> for DetectionsRecord {
    fn from(d: &Detections) -> Self {
        Self {
            frame_id: d.frame_id,
            source: d.source.name().into(),
            boxes: d
                .boxes()
                .iter()
                .map(|b| BoxRecord {
                    bbox_xyxy_px: b.bbox_xyxy_px,
                    score: b.score,
                    class_id: b.class_id,
                })
                .collect(),
            detector_received_ns: d.stamps.detector_received_ns,
            detector_sent_ns: d.stamps.detector_sent_ns,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose3Record {
    pub translation_m: [f32; 3],
    pub rotation_xyzw: [f32; 4],
}

impl From<&Pose3> for Pose3Record {
    fn from(p: &Pose3) -> Self {
        Self {
            translation_m: p.translation_m,
            rotation_xyzw: p.rotation_xyzw,
        }
    }
}

/// `/graspline/pose`: the estimator's message for one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    pub frame_id: u64,
    /// `ok`, `no_detection`, `estimate_failed` or `bad_frame`.
    pub status: String,
    /// The refusal code when not `ok`; on an `ok` pose, empty or the rule that capped its
    /// confidence below the arm's threshold (`chuck_tip_beyond_drill`, ...).
    pub reason: String,
    pub confidence: f32,
    pub detection_score: f32,
    /// Camera optical frame.
    pub camera_from_grasp: Pose3Record,
    /// Robot base frame.
    pub base_from_grasp: Pose3Record,
    pub chuck_axis_camera: [f32; 3],
    pub floor_normal_camera: [f32; 3],
    /// Against the frame's ground truth; `None` without one (JSON has no NaN).
    pub truth_position_error_m: Option<f32>,
    pub truth_orientation_error_deg: Option<f32>,
}

impl From<&GraspPose> for PoseRecord {
    fn from(p: &GraspPose) -> Self {
        let finite = |v: f32| v.is_finite().then_some(v);
        Self {
            frame_id: p.frame_id,
            status: p.status.name().into(),
            reason: p.reason().into(),
            confidence: p.confidence,
            detection_score: p.detection_score,
            camera_from_grasp: (&p.camera_from_grasp).into(),
            base_from_grasp: (&p.base_from_grasp).into(),
            chuck_axis_camera: p.chuck_axis_camera,
            floor_normal_camera: p.floor_normal_camera,
            truth_position_error_m: finite(p.truth_position_error_m),
            truth_orientation_error_deg: finite(p.truth_orientation_error_deg),
        }
    }
}

/// `/graspline/stage_times`: every timestamp a pose carried, plus when the recorder got
/// it; all `CLOCK_MONOTONIC` nanoseconds (0 = the stage did not stamp it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StageTimesRecord {
    pub frame_id: u64,
    pub capture_ns: u64,
    pub ingest_sent_ns: u64,
    pub detector_received_ns: u64,
    pub detector_sent_ns: u64,
    pub estimator_frame_ns: u64,
    pub estimator_detections_ns: u64,
    pub estimator_sent_ns: u64,
    pub recorder_received_ns: u64,
}

impl StageTimesRecord {
    pub fn new(frame_id: u64, s: &StageStamps, recorder_received_ns: u64) -> Self {
        Self {
            frame_id,
            capture_ns: s.capture_ns,
            ingest_sent_ns: s.ingest_sent_ns,
            detector_received_ns: s.detector_received_ns,
            detector_sent_ns: s.detector_sent_ns,
            estimator_frame_ns: s.estimator_frame_ns,
            estimator_detections_ns: s.estimator_detections_ns,
            estimator_sent_ns: s.estimator_sent_ns,
            recorder_received_ns,
        }
    }

    /// The stamps as the pose carried them (the inverse of [`new`](Self::new)).
    pub fn stamps(&self) -> StageStamps {
        StageStamps {
            capture_ns: self.capture_ns,
            ingest_sent_ns: self.ingest_sent_ns,
            detector_received_ns: self.detector_received_ns,
            detector_sent_ns: self.detector_sent_ns,
            estimator_frame_ns: self.estimator_frame_ns,
            estimator_detections_ns: self.estimator_detections_ns,
            estimator_sent_ns: self.estimator_sent_ns,
        }
    }
}

/// The JSON schemas of the records (draft 2020-12, fields only: enough for a viewer to
/// name them).
pub(crate) fn schema_json(name: &str, fields: &[(&str, &str)]) -> String {
    let props: Vec<String> = fields
        .iter()
        .map(|(f, t)| format!("\"{f}\":{{\"type\":{t}}}"))
        .collect();
    format!(
        "{{\"$schema\":\"https://json-schema.org/draft/2020-12/schema\",\"title\":\"{name}\",\"type\":\"object\",\"properties\":{{{}}}}}",
        props.join(",")
    )
}

pub(crate) const NUMBER: &str = "\"number\"";
pub(crate) const INTEGER: &str = "\"integer\"";
pub(crate) const STRING: &str = "\"string\"";
pub(crate) const OBJECT: &str = "\"object\"";
pub(crate) const ARRAY: &str = "\"array\"";
pub(crate) const OBJECT_OR_NULL: &str = "[\"object\",\"null\"]";
pub(crate) const NUMBER_OR_NULL: &str = "[\"number\",\"null\"]";
