//! Recordings of the pipeline: MCAP files that Foxglove and Rerun open without plugins.
//!
//! A robot team's first question after a missed grasp is what the camera saw, what each
//! stage decided and when. A recording keeps all of it, on these channels:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/camera/color/image_raw` | `foxglove.RawImage` (`rgb8`) | the colour image |
//! | `/camera/depth/image_raw` | `foxglove.RawImage` (`16UC1`) | depth in the camera's raw units: millimetres when `depth_scale_m` is 0.001 (`/graspline/frame` says) |
//! | `/camera/color/camera_info` | `foxglove.CameraCalibration` | the intrinsics (no distortion) |
//! | `/camera/color/annotations` | `foxglove.ImageAnnotations` | every detection box with its score, the grasp point and a 5 cm chuck arrow |
//! | `/tf` | `foxglove.FrameTransform` | `base_link` → `camera_color_optical_frame` (the mount) and `camera_color_optical_frame` → `grasp` (each OK pose) |
//! | `/graspline/grasp` | `foxglove.PoseInFrame` | `camera_from_grasp`, in `camera_color_optical_frame` |
//! | `/graspline/grasp_base` | `foxglove.PoseInFrame` | `base_from_grasp`, in `base_link` |
//! | `/graspline/frame` | JSON `graspline.Frame` | frame id, capture and publish times, intrinsics, ground truth |
//! | `/graspline/detections` | JSON `graspline.Detections` | the detector's message as sent |
//! | `/graspline/pose` | JSON `graspline.Pose` | the estimator's message: status, refusal, confidence, both poses |
//! | `/graspline/stage_times` | JSON `graspline.StageTimes` | the per-stage timestamps of every pose, so latency can be recomputed from the file |
//!
//! Frames follow REP 103: `camera_color_optical_frame` is x right, y down, z forward; the
//! grasp frame's origin is the grip centre, x the chuck direction on the support plane, z
//! the support normal (up). Every message's `log_time` is its frame's capture time on the
//! wall clock (the pipeline's `CLOCK_MONOTONIC` capture time plus the offset kept in the
//! file's `graspline` metadata), so Foxglove lines images, boxes and poses up by frame;
//! `publish_time` is when the stage sent it. The JSON channels keep the monotonic times
//! as the pipeline saw them.
//!
//! The message types and their schemas are Foxglove's (`foxglove` crate, without its
//! default features); the file is written with the `mcap` crate's own writer, which lets the
//! recorder set both times of every message and choose the compression. [`RecordingWriter`]
//! writes, [`Recording`] reads back (replay, `graspline convert`). With the `live` feature
//! (the recorder's), [`RecordingWriter::live`] serves the same channels to Foxglove over its
//! WebSocket protocol instead of a file (`foxglove`'s `live_visualization`: tokio threads).

mod encode;
#[cfg(feature = "live")]
mod live;
mod reader;
mod records;
mod writer;

pub use encode::{BASE_FRAME, CAMERA_FRAME, GRASP_FRAME};
pub use reader::{ChannelSummary, RecordedFrame, Recording};
pub use records::{
    DetectionsRecord, FrameRecord, Pose3Record, PoseRecord, StageTimesRecord, TruthRecord,
};
pub use writer::{Compression, RecordingWriter, WriterStats};

/// Topics of a recording.
pub mod topic {
    pub const COLOR: &str = "/camera/color/image_raw";
    pub const DEPTH: &str = "/camera/depth/image_raw";
    pub const CALIBRATION: &str = "/camera/color/camera_info";
    pub const ANNOTATIONS: &str = "/camera/color/annotations";
    pub const TF: &str = "/tf";
    pub const GRASP: &str = "/graspline/grasp";
    pub const GRASP_BASE: &str = "/graspline/grasp_base";
    pub const FRAME: &str = "/graspline/frame";
    pub const DETECTIONS: &str = "/graspline/detections";
    pub const POSE: &str = "/graspline/pose";
    pub const STAGE_TIMES: &str = "/graspline/stage_times";
}

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    #[error("{path}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    #[error("encoding {topic}: {reason}")]
    Encode { topic: &'static str, reason: String },
    #[error("{path}: {reason}")]
    Malformed {
        path: std::path::PathBuf,
        reason: String,
    },
    #[error("live view: {0}")]
    Live(String),
}
