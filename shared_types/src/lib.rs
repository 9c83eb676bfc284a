//! Types every graspline process agrees on.
//!
//! Frames follow ROS REP 103: the camera optical frame has x right, y down, z forward.
//! Lengths are metres unless a name says otherwise.

mod camera;

pub use camera::CameraIntrinsics;
