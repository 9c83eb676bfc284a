//! Why an estimate was refused. A refused frame is always better than a wrong pose: the arm
//! acts on what we return.

use thiserror::Error;

/// Why [`crate::GraspEstimator::estimate`] gave no pose.
///
/// [`EstimateError::reason`] is a stable snake_case code for logs and JSON outputs; the
/// `Display` text is for humans and may change.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EstimateError {
    /// The depth slice does not hold `width * height` values of the intrinsics.
    #[error("depth image has {found} values, the intrinsics say {expected} (width * height)")]
    DepthSizeMismatch { found: usize, expected: usize },
    /// The intrinsics cannot deproject (zero size, non-positive or non-finite focal length or scale).
    #[error("camera intrinsics are unusable: {what}")]
    InvalidIntrinsics { what: &'static str },
    /// The box has a non-finite coordinate or no area (x1 <= x0 or y1 <= y0).
    #[error("bounding box is empty or not finite")]
    EmptyBox,
    /// The box does not overlap the image at all.
    #[error("bounding box ({x0}, {y0})-({x1}, {y1}) lies outside the {width}x{height} image")]
    BoxOutsideImage {
        x0: f32,
        y0: f32,
        x1: f32,
        y1: f32,
        width: u32,
        height: u32,
    },
    /// Every depth pixel inside the box is 0 (no return).
    #[error("no valid depth inside the box")]
    NoValidDepth,
    /// Too few points survived a stage to estimate anything reliable.
    #[error("too few points: found {found}, need {needed}")]
    TooFewPoints { found: usize, needed: usize },
    /// No plane with a roughly upward normal was found below the object.
    #[error("no support plane found")]
    NoSupportPlane,
    /// The box holds nothing standing above the support plane (e.g. a box over empty floor).
    #[error("nothing above the support plane inside the box")]
    NoObjectAbovePlane,
    /// The cloud could not be split into battery / grip / body.
    #[error("drill parts not separable: {why}")]
    PartsNotSeparable { why: &'static str },
    /// The chuck direction could not be determined.
    #[error("chuck direction undetermined: {why}")]
    OrientationUndetermined { why: &'static str },
}

impl EstimateError {
    /// Stable snake_case code of the failure, for JSON outputs and metrics.
    pub fn reason(&self) -> &'static str {
        match self {
            Self::DepthSizeMismatch { .. } => "depth_size_mismatch",
            Self::InvalidIntrinsics { .. } => "invalid_intrinsics",
            Self::EmptyBox => "empty_box",
            Self::BoxOutsideImage { .. } => "box_outside_image",
            Self::NoValidDepth => "no_valid_depth",
            Self::TooFewPoints { .. } => "too_few_points",
            Self::NoSupportPlane => "no_support_plane",
            Self::NoObjectAbovePlane => "no_object_above_plane",
            Self::PartsNotSeparable { .. } => "parts_not_separable",
            Self::OrientationUndetermined { .. } => "orientation_undetermined",
        }
    }
}
