//! Types every graspline process agrees on.
//!
//! Frames follow ROS REP 103: the camera optical frame has x right, y down, z forward.
//! Lengths are metres unless a name says otherwise.
//!
//! [`messages`] holds the zero-copy payloads that travel between the streaming processes.

mod camera;
pub mod messages;

pub use camera::{CameraIntrinsics, IntrinsicsError};
pub use messages::{
    Detection, Detections, FrameLayout, FrameTruth, GraspPose, LAYOUT_VERSION, PixelFormat, Pose3,
    PoseStatus, RgbdFrame, StageStamps,
};
