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
    /// The first refusal, then those of the fallbacks tried after it (in order). Kept
    /// inline, without allocating: a refused frame is as common as a posed one.
    #[error("{first}{}", fallback_text(fallbacks))]
    FallbacksRefused {
        first: FitRefusal,
        fallbacks: [Option<FitRefusal>; MAX_FALLBACKS],
    },
}

/// Most fallbacks one chain keeps: standing -> lying -> joined pieces -> hidden grip.
pub const MAX_FALLBACKS: usize = 3;

/// A refusal by one of the posture fits, as a fallback chain keeps it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FitRefusal {
    TooFewPoints {
        found: usize,
        needed: usize,
        rule: Refusal,
    },
    PartsNotSeparable {
        rule: Refusal,
    },
    OrientationUndetermined {
        rule: Refusal,
    },
}

impl FitRefusal {
    /// The fit refusals `e` holds: itself, or its chain.
    fn all_of(e: &EstimateError) -> impl Iterator<Item = FitRefusal> + '_ {
        let (first, rest): (Option<FitRefusal>, &[Option<FitRefusal>]) = match e {
            EstimateError::TooFewPoints {
                found,
                needed,
                rule,
            } => (
                Some(Self::TooFewPoints {
                    found: *found,
                    needed: *needed,
                    rule: *rule,
                }),
                &[],
            ),
            EstimateError::PartsNotSeparable { rule } => {
                (Some(Self::PartsNotSeparable { rule: *rule }), &[])
            }
            EstimateError::OrientationUndetermined { rule } => {
                (Some(Self::OrientationUndetermined { rule: *rule }), &[])
            }
            EstimateError::FallbacksRefused { first, fallbacks } => (Some(*first), fallbacks),
            _ => (None, &[]),
        };
        first.into_iter().chain(rest.iter().flatten().copied())
    }

    fn error(self) -> EstimateError {
        match self {
            Self::TooFewPoints {
                found,
                needed,
                rule,
            } => EstimateError::TooFewPoints {
                found,
                needed,
                rule,
            },
            Self::PartsNotSeparable { rule } => EstimateError::PartsNotSeparable { rule },
            Self::OrientationUndetermined { rule } => {
                EstimateError::OrientationUndetermined { rule }
            }
        }
    }
}

impl std::fmt::Display for FitRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error().fmt(f)
    }
}

fn fallback_text(fallbacks: &[Option<FitRefusal>]) -> String {
    fallbacks
        .iter()
        .flatten()
        .map(|e| format!("; then {e}"))
        .collect()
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
            Self::FallbacksRefused { first, .. } => first.error().reason(),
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
            Self::FallbacksRefused { first, .. } => first.error().rule(),
        }
    }

    /// Every rule that refused, the first one first, then each fallback's.
    pub fn rules(&self) -> Vec<Refusal> {
        match self {
            Self::FallbacksRefused { .. } => {
                FitRefusal::all_of(self).map(|f| f.error().rule()).collect()
            }
            e => vec![e.rule()],
        }
    }

    /// This refusal, followed by those of a fallback tried after it (itself a chain, or
    /// one refusal): the first one stays the reported reason, the fallbacks' are kept
    /// beside it, up to [`MAX_FALLBACKS`]. Only the posture fits chain: any other error is
    /// returned as it is.
    pub fn then(self, fallback: EstimateError) -> Self {
        let Some(first) = FitRefusal::all_of(&self).next() else {
            return self;
        };
        let mut fallbacks = [None; MAX_FALLBACKS];
        let kept = FitRefusal::all_of(&self)
            .skip(1)
            .chain(FitRefusal::all_of(&fallback));
        for (slot, f) in fallbacks.iter_mut().zip(kept) {
            *slot = Some(f);
        }
        Self::FallbacksRefused { first, fallbacks }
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
