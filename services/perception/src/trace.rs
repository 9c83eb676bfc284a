//! What an estimate looked at, point by point, for tools that show it to a person
//! (`graspline inspect`): [`crate::GraspEstimator::estimate_traced`].
//!
//! The trace is built *after* the estimate, from what the estimate left in the estimator's
//! buffers and by redoing two of its steps (the support plane and the standing part split)
//! on the same inputs with the same functions, so it shows what the estimate decided
//! without adding anything to [`crate::GraspEstimator::estimate`]. It allocates; the
//! estimate it wraps does not.

use nalgebra::{Unit, Vector3};
use serde::Serialize;

/// What the estimator took a box sample for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointRole {
    /// An inlier of the support plane (the floor or table the drill stands on).
    SupportPlane,
    /// Drill, below the grip band of the standing part split.
    Battery,
    /// Drill, in the grip band.
    Grip,
    /// Drill, above the grip band: motor body and chuck.
    Body,
    /// The drill's points where no part split by height applies: a lying drill (its fits
    /// split along the floor, not by height), a standing fit that refused before or at its
    /// split, or a standing frame posed by the lying fallback.
    Drill,
    /// Anything else in the box: clutter, the background, objects on the plane that are not
    /// the drill's component, noise near the plane; every sample when the estimate stopped
    /// before the support plane.
    Other,
}

/// One box sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracedPoint {
    /// Camera optical frame (x right, y down, z forward), metres.
    pub position_m: Vector3<f32>,
    pub role: PointRole,
}

/// The support plane `normal · p + offset_m = 0` the robust method found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracedPlane {
    /// Unit, pointing up (to the camera's side).
    pub normal: Unit<Vector3<f64>>,
    pub offset_m: f64,
}

/// What [`crate::GraspEstimator::estimate_traced`] returns beside the estimate.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EstimateTrace {
    /// The box samples the estimate used (strided as it sampled them: about
    /// `robust.max_box_samples`), with their roles. Empty when the input was refused
    /// (bad intrinsics, empty box, ...).
    pub points: Vec<TracedPoint>,
    /// Robust method, when a support plane was found.
    pub support_plane: Option<TracedPlane>,
    /// The standing part split's grip band, heights above the support plane in metres
    /// `(low, high)`: battery below, body above. Only where the standing fit ran and the
    /// split succeeded (and, for a pose, the pose came from the standing fit); for a pose
    /// of the hidden-grip fit, the empty band it placed the grip in.
    pub grip_band_m: Option<(f64, f64)>,
}
