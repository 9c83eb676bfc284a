//! The zero-copy messages of the streaming pipeline.
//!
//! Every payload is `#[repr(C)]`, [`ZeroCopySend`] and has a versioned `type_name`, so two
//! binaries built from different checkouts either agree on a type or refuse to connect. The
//! services also carry the attribute `graspline.layout = LAYOUT_VERSION` (checked when a
//! process opens a service), and every message repeats [`LAYOUT_VERSION`] in its first field
//! so that a reader can refuse a message from a writer that bypassed the check (a C driver,
//! say).
//!
//! | service | payload | written by |
//! |---|---|---|
//! | `…/driver/frames` | `[u8]` with user header [`RgbdFrame`] | the camera driver process (`sim-camera`, or a real one) |
//! | `…/frames` | `[u8]` with user header [`RgbdFrame`] | `camera-ingest` |
//! | `…/detections` | [`Detections`] | `detector` |
//! | `…/poses` | [`GraspPose`] | `grasp-estimator` |
//!
//! Ground truth ([`FrameTruth`], simulated sources and labelled frame directories only)
//! travels once, in the frame's header; the grasp estimator scores its pose against it and
//! the pose carries only the two errors.
//!
//! Times are `CLOCK_MONOTONIC` nanoseconds (`*_ns`), lengths metres (`*_m`), pixel
//! coordinates `*_px` with pixel centres at integer coordinates. Rotations are unit
//! quaternions stored `[x, y, z, w]` (`rotation_xyzw`); [`Pose3`] converts to and from
//! nalgebra's `Isometry3`.

mod detections;
mod frame;
mod geometry;
mod pose;

pub use detections::{BoxSource, Detection, Detections, MAX_DETECTIONS, NO_FRAME};
pub use frame::{
    FrameError, FrameLayout, FrameTruth, MAX_HEIGHT, MAX_WIDTH, PixelFormat, RgbdFrame,
};
pub use geometry::Pose3;
pub use pose::{GraspPose, PoseStatus, REASON_LEN, StageStamps};

/// Bumped whenever any message of this module changes its layout or meaning. Together with
/// the `.vN` suffix of the type names it keeps old and new processes apart.
pub const LAYOUT_VERSION: u32 = 2;

/// The service attribute that carries [`LAYOUT_VERSION`].
pub const LAYOUT_ATTRIBUTE: &str = "graspline.layout";

/// Re-exported so that users of the derive need no iceoryx2 dependency of their own.
pub use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
