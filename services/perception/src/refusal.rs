//! One code per rule that refuses a frame, and the stage it belongs to.
//!
//! [`crate::EstimateError`] says *what kind* of failure it was (its `reason()` codes are the
//! stable ones the pipeline's pose messages carry); [`Refusal`] says *which rule* refused,
//! so `graspline eval` can count frames per rule and per stage. A rule lives in one place in
//! the code: search for its variant.

use std::fmt;

use serde::Serialize;

/// The stages of an estimate, in pipeline order.
#[non_exhaustive]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Intrinsics, depth image and box.
    Input,
    SupportPlane,
    /// The drill's points picked out of what stands on the plane.
    DrillCloud,
    /// Battery / grip / body split along the drill's profile.
    PartSplit,
    GripCentre,
    ChuckDirection,
    /// Which end of the axis is the chuck.
    ChuckSign,
    GraspFrame,
}

impl Stage {
    pub fn code(self) -> &'static str {
        match self {
            Self::Input => "input",
            Self::SupportPlane => "support_plane",
            Self::DrillCloud => "drill_cloud",
            Self::PartSplit => "part_split",
            Self::GripCentre => "grip_centre",
            Self::ChuckDirection => "chuck_direction",
            Self::ChuckSign => "chuck_sign",
            Self::GraspFrame => "grasp_frame",
        }
    }
}

macro_rules! refusals {
    ($( $(#[$doc:meta])* $name:ident => ($code:literal, $stage:ident, $text:literal), )+) => {
        /// The rule that refused a frame.
        #[non_exhaustive]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum Refusal {
            $( $(#[$doc])* $name, )+
        }

        impl Refusal {
            /// Every rule, for tables and tests.
            pub const ALL: &'static [Refusal] = &[$(Self::$name),+];

            /// Stable snake_case code.
            pub fn code(self) -> &'static str {
                match self { $(Self::$name => $code,)+ }
            }

            pub fn stage(self) -> Stage {
                match self { $(Self::$name => Stage::$stage,)+ }
            }

            /// The rule in words.
            pub fn text(self) -> &'static str {
                match self { $(Self::$name => $text,)+ }
            }
        }
    };
}

refusals! {
    DepthSizeMismatch => ("depth_size_mismatch", Input, "depth image size differs from the intrinsics"),
    InvalidIntrinsics => ("invalid_intrinsics", Input, "camera intrinsics are unusable"),
    EmptyBox => ("empty_box", Input, "bounding box is empty or not finite"),
    BoxOutsideImage => ("box_outside_image", Input, "bounding box lies outside the image"),
    NoValidDepth => ("no_valid_depth", Input, "no valid depth inside the box"),
    /// RANSAC found no plane within the tilt limit, with enough inliers, below the box.
    NoSupportPlane => ("no_support_plane", SupportPlane, "no support plane found"),
    NoObjectAbovePlane => ("no_object_above_plane", DrillCloud, "nothing above the support plane inside the box"),
    TooFewDrillPoints => ("too_few_drill_points", DrillCloud, "too few points in the drill's component"),
    /// More than a fifth of the middle of the box lies in front of the component kept.
    DrillNotFrontmost => ("drill_not_frontmost", DrillCloud, "drill not the front object in the box"),
    EmptyProfile => ("empty_profile", PartSplit, "empty profile"),
    ObjectTooShort => ("object_too_short", PartSplit, "object too short"),
    NoGripCore => ("no_grip_core", PartSplit, "no grip core"),
    GripNotNarrower => ("grip_not_narrower", PartSplit, "grip not narrower than battery and body"),
    GripBandAtEnd => ("grip_band_at_end", PartSplit, "grip band reaches the end of the object"),
    GripBandTooShort => ("grip_band_too_short", PartSplit, "grip band too short"),
    GripBandTooHigh => ("grip_band_too_high", PartSplit, "grip band too high on the drill"),
    LyingNoGripBand => ("lying_no_grip_band", PartSplit, "lying drill: no grip band in any direction"),
    LyingBodyLikeBattery => ("lying_body_like_battery", PartSplit, "lying drill: body and battery look alike"),
    /// The joined pieces' fit put the grip or the hidden part where it cannot be.
    JoinedPiecesMisplaced => ("joined_pieces_misplaced", PartSplit, "lying drill, pieces joined: the fit does not place them as a hidden part"),
    HiddenGripNotSplit => ("hidden_grip_not_split", PartSplit, "lying drill: no grip band in any direction"),
    HiddenGripBodyLikeBattery => ("hidden_grip_body_like_battery", PartSplit, "lying drill, grip hidden: body and battery look alike"),
    NoGripCentre => ("no_grip_centre", GripCentre, "no grip section to centre on"),
    HiddenStandingNoBatteryTop => ("hidden_standing_no_battery_top", GripCentre, "standing drill, grip hidden: too little of the battery's top to place it from"),
    TooFewBodyPoints => ("too_few_body_points", GripCentre, "too few body points above the grip"),
    LyingTooFewBodyPoints => ("lying_too_few_body_points", GripCentre, "lying drill: too few body points"),
    LyingNoGripCentre => ("lying_no_grip_centre", GripCentre, "lying drill: no grip section to centre on"),
    /// The grip centre is more than 4 cm from every drill point, or above the drill.
    GripOffDrill => ("grip_off_drill", GripCentre, "grip centre off the drill"),
    BodyAcrossChuckLine => ("body_across_chuck_line", ChuckDirection, "the body runs across the chuck line"),
    NearEndCut => ("near_end_cut", ChuckSign, "the end toward the camera is cut off by its minimum range"),
    BothEndsChuckLong => ("both_ends_chuck_long", ChuckSign, "seen along the axis, both ends reach as far as a chuck"),
    LyingNoChuckEnd => ("lying_no_chuck_end", ChuckSign, "lying drill: body too short, or neither end looks like the chuck"),
    HiddenGripNoChuckEnd => ("hidden_grip_no_chuck_end", ChuckSign, "lying drill, grip hidden: neither end of the body looks like the chuck"),
    /// Its empty band seen from the side or level, where the body cannot hide the grip.
    HiddenStandingNotFromAbove => ("hidden_standing_not_from_above", PartSplit, "standing drill: empty band not seen from above an end, where the body could hide the grip"),
    HiddenStandingNoChuckEnd => ("hidden_standing_no_chuck_end", ChuckSign, "standing drill, grip hidden: the chuck end read from the battery's middle and from the grip placed behind it disagree"),
    ChuckAxisVertical => ("chuck_axis_vertical", GraspFrame, "chuck axis normal to the floor"),
    /// The grip centre is more than 25 cm behind the near quarter of the box's middle.
    GripBehindBox => ("grip_behind_box", GripCentre, "grip centre far behind what the box's middle sees"),
    PaperTooFewPoints => ("paper_too_few_points", DrillCloud, "too few points above the pass-through cut"),
    PaperTooFewSlices => ("paper_too_few_slices", PartSplit, "fewer than three occupied slices"),
    PaperEmptyCluster => ("paper_empty_cluster", PartSplit, "k-means left a part without slices"),
    PaperTooFewChuckPoints => ("paper_too_few_chuck_points", ChuckDirection, "too few chuck points for PCA"),
    PaperChuckVertical => ("paper_chuck_vertical", ChuckDirection, "chuck eigenvector is vertical"),
    PaperChuckNotHorizontal => ("paper_chuck_not_horizontal", GraspFrame, "chuck direction has no horizontal component"),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.text())
    }
}

impl Serialize for Refusal {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.code())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_snake_case() {
        let mut seen = std::collections::HashSet::new();
        for r in Refusal::ALL {
            let c = r.code();
            assert!(seen.insert(c), "{c} twice");
            assert!(
                c.chars().all(|ch| ch.is_ascii_lowercase() || ch == '_'),
                "{c}"
            );
        }
    }
}
