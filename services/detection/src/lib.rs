//! Drill detection on RGB frames: the camera's RGB8 frame in, drill boxes in frame pixels out.
//!
//! The crate is a pure core plus a thin ONNX Runtime layer:
//!
//! ```text
//!  RgbView (RGB8, any stride)
//!     │ preprocess::Preprocessor::fill   letterbox + /255 into a reused NCHW f32 tensor, one pass
//!     ▼
//!  ort Session::run                      (OrtDetector, the only part that needs the runtime)
//!     │ decode::{graspline, yolo_v5, yolo_v8, faster_rcnn}   per AdapterKind, score + class filter
//!     ▼
//!  nms::finish                           undo letterbox, clip, sort, per-class NMS
//!     ▼
//!  &[Detection]  (source pixels, best first)
//! ```
//!
//! [`OracleDetector`] is the other [`Detector`]: the simulator's ground-truth box, for tests
//! and demos without a model (it refuses frames that carry no simulator truth).
//!
//! Everything but [`OrtDetector`] is pure and unit-tested without a runtime. The runtime library
//! is loaded at run time (see [`runtime`] for where it is looked for); `scripts/setup.sh`
//! installs it.
//!
//! The product's model contract ([`AdapterKind::Graspline`]): input `images` float32
//! `[1, 3, 240, 320]`, RGB, `pixel / 255`, the frame letterboxed to 320x240 keeping its aspect
//! (640x480 is an exact half: no padding; otherwise centred, padded with 114/255); output
//! `detections` float32 `[1, N, 6]`, rows `x0, y0, x1, y1, score, class_id` in input-tensor
//! pixels (pixel-edge convention: the tensor spans `[0, 320]`), score after the sigmoid, class
//! 0 = drill. [`Detection::bbox`] comes back in the ground truth's convention instead, pixel
//! centres at integers (see [`letterbox`]).

mod config;
pub mod decode;
mod detection;
mod error;
mod frame;
pub mod letterbox;
pub mod nms;
mod oracle;
mod ort_backend;
pub mod preprocess;
pub mod runtime;
pub mod signature;

pub use config::{AdapterKind, DetectorConfig};
pub use detection::{Detection, area, iou};
pub use error::{DetectError, LoadError};
pub use frame::{RgbView, SimulatorTruth};
pub use oracle::OracleDetector;
pub use ort_backend::OrtDetector;

/// Something that finds drills in a frame.
pub trait Detector {
    /// Detections in `frame`, best first. The slice is the detector's own buffer, reused by the
    /// next call.
    fn detect(&mut self, frame: &RgbView) -> Result<&[Detection], DetectError>;
}
