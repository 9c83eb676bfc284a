//! Why an estimate was refused. A refused frame is always better than a wrong pose: the arm
//! acts on what we return.

use thiserror::Error;

use crate::Refusal;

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
    TooFewPoints {
        found: usize,
        needed: usize,
        rule: Refusal,
    },
    /// No plane with a roughly upward normal was found below the object.
    #[error("no support plane found")]
    NoSupportPlane,
    /// The box holds nothing standing above the support plane (e.g. a box over empty floor).
    #[error("nothing above the support plane inside the box")]
    NoObjectAbovePlane,
    /// The cloud could not be split into battery / grip / body.
    #[error("drill parts not separable: {rule}")]
    PartsNotSeparable { rule: Refusal },
    /// The chuck direction could not be determined.
    #[error("chuck direction undetermined: {rule}")]
    OrientationUndetermined { rule: Refusal },
    /// The first refusal, then those of the fallbacks tried after it (in order).
    #[error("{first}{}", fallback_text(fallbacks))]
    FallbacksRefused {
        first: Box<EstimateError>,
        fallbacks: Vec<EstimateError>,
    },
}

fn fallback_text(fallbacks: &[EstimateError]) -> String {
    fallbacks.iter().map(|e| format!("; then {e}")).collect()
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
            Self::FallbacksRefused { first, .. } => first.reason(),
        }
    }

    /// The rule that refused first.
    pub fn rule(&self) -> Refusal {
        match self {
            Self::DepthSizeMismatch { .. } => Refusal::DepthSizeMismatch,
            Self::InvalidIntrinsics { .. } => Refusal::InvalidIntrinsics,
            Self::EmptyBox => Refusal::EmptyBox,
            Self::BoxOutsideImage { .. } => Refusal::BoxOutsideImage,
            Self::NoValidDepth => Refusal::NoValidDepth,
            Self::NoSupportPlane => Refusal::NoSupportPlane,
            Self::NoObjectAbovePlane => Refusal::NoObjectAbovePlane,
            Self::TooFewPoints { rule, .. }
            | Self::PartsNotSeparable { rule }
            | Self::OrientationUndetermined { rule } => *rule,
            Self::FallbacksRefused { first, .. } => first.rule(),
        }
    }

    /// Every rule that refused, the first one first, then each fallback's.
    pub fn rules(&self) -> Vec<Refusal> {
        match self {
            Self::FallbacksRefused { first, fallbacks } => std::iter::once(first.as_ref())
                .chain(fallbacks)
                .flat_map(|e| e.rules())
                .collect(),
            e => vec![e.rule()],
        }
    }

    /// This refusal, followed by that of a fallback tried after it: the first one stays
    /// the reported reason, the fallback's is kept beside it.
    pub fn then(self, fallback: EstimateError) -> Self {
        match self {
            Self::FallbacksRefused {
                first,
                mut fallbacks,
            } => {
                fallbacks.push(fallback);
                Self::FallbacksRefused { first, fallbacks }
            }
            first => Self::FallbacksRefused {
                first: Box::new(first),
                fallbacks: vec![fallback],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chain_reports_the_first_reason_and_every_rule() {
        let e = EstimateError::PartsNotSeparable {
            rule: Refusal::GripBandTooHigh,
        }
        .then(EstimateError::PartsNotSeparable {
            rule: Refusal::LyingNoGripBand,
        })
        .then(EstimateError::OrientationUndetermined {
            rule: Refusal::HiddenGripNoChuckEnd,
        });
        assert_eq!(e.reason(), "parts_not_separable");
        assert_eq!(e.rule(), Refusal::GripBandTooHigh);
        assert_eq!(
            e.rules(),
            [
                Refusal::GripBandTooHigh,
                Refusal::LyingNoGripBand,
                Refusal::HiddenGripNoChuckEnd
            ]
        );
        assert_eq!(
            e.to_string(),
            "drill parts not separable: grip band too high on the drill; then drill parts not \
             separable: lying drill: no grip band in any direction; then chuck direction \
             undetermined: lying drill, grip hidden: neither end of the body looks like the chuck"
        );
    }
}
