//! Procedural cordless drills built from overlapping closed primitives.
//!
//! Layout (canonical drill frame, see the module docs of `drill`): a two-tier battery block
//! on z = 0 centred at x = y = 0; an elliptic hand grip from the battery top to the motor
//! body's underside whose horizontal cross-section slides toward +X with height (the rake of
//! a pistol grip), so its caps stay flat; a trigger box ahead of the grip's top; a horizontal
//! motor body cylinder along +X; a clutch collar and a tapered chuck on the (optionally
//! pitched) chuck axis; for type B a side-handle clamp ring just behind the chuck with a
//! handle toward +Y.
//!
//! Because every grip cross-section is the same ellipse, the centroid of the grip volume in
//! the band [battery top, body underside] is exactly the cross-section centre at mid-height:
//! that is the ground-truth grip centre, matching the definition used for the real meshes
//! (the trigger, in front of the grip, is excluded there too).
//!
//! Tessellation: every round part has `segments` sides and is split along its length into
//! roughly square quads, so the triangle count grows about quadratically: type A has
//! ≈ 4.8·s² triangles, type B (long side handle) ≈ 8.7·s², s = `segments` ≥ 16; the nominal
//! s = 32 gives 5 028 (A) and 9 060 (B).
//! [`DrillParams::triangle_count`] gives the exact number without building;
//! [`DrillParams::with_target_triangles`] picks `segments` for a wanted count.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::layout::Part;
use super::{DrillKind, DrillModel};
use crate::mesh::Mesh;
use crate::primitives::{cuboid, elliptic_cylinder_stacked, frustum_stacked};

pub(super) type Rgb = [u8; 3];

/// Dimensions (metres, radians) and colours of a procedural drill. `build` uses the values as
/// given; [`DrillParams::random`] only returns mutually consistent ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrillParams {
    /// Battery block extent along X, Y, Z; centred on x = y = 0, standing on z = 0.
    pub battery_length_m: f32,
    pub battery_width_m: f32,
    pub battery_height_m: f32,
    /// x of the grip cross-section centre at mid-height (the ground-truth grip centre's x).
    pub grip_center_x_m: f32,
    /// Front-to-back (X) and side-to-side (Y) extent of the elliptic grip cross-section.
    pub grip_depth_m: f32,
    pub grip_width_m: f32,
    /// Battery top to motor body underside.
    pub grip_height_m: f32,
    /// Lean of the grip from vertical, top toward +X (pistol-grip rake).
    pub grip_rake_rad: f32,
    /// Trigger: how far it sticks out ahead of the grip's front, its height below the body,
    /// its width.
    pub trigger_length_m: f32,
    pub trigger_height_m: f32,
    pub trigger_width_m: f32,
    pub body_radius_m: f32,
    pub body_back_x_m: f32,
    pub body_front_x_m: f32,
    pub collar_radius_m: f32,
    pub collar_length_m: f32,
    /// Chuck radius at its base and at its front face, and its length along the chuck axis.
    pub chuck_radius_m: f32,
    pub chuck_tip_radius_m: f32,
    pub chuck_length_m: f32,
    /// Chuck axis pitch about the body's front centre, + = tip up.
    pub chuck_pitch_rad: f32,
    pub side_handle: bool,
    pub side_handle_length_m: f32,
    pub side_handle_radius_m: f32,
    pub housing_rgb: Rgb,
    /// Hand grip and side handle.
    pub grip_rgb: Rgb,
    pub battery_rgb: Rgb,
    pub trigger_rgb: Rgb,
    /// Clutch collar and side-handle clamp ring.
    pub collar_rgb: Rgb,
    pub chuck_rgb: Rgb,
    /// Sides of every round part (clamped to 3..=16384 by the primitives).
    pub segments: u32,
}

impl DrillParams {
    /// Plain orange/black drill, about 0.224 m tall and 0.213 m long.
    pub fn type_a() -> Self {
        Self {
            battery_length_m: 0.112,
            battery_width_m: 0.080,
            battery_height_m: 0.072,
            grip_center_x_m: -0.020,
            grip_depth_m: 0.048,
            grip_width_m: 0.034,
            grip_height_m: 0.088,
            grip_rake_rad: 6f32.to_radians(),
            trigger_length_m: 0.016,
            trigger_height_m: 0.026,
            trigger_width_m: 0.012,
            body_radius_m: 0.032,
            body_back_x_m: -0.088,
            body_front_x_m: 0.045,
            collar_radius_m: 0.027,
            collar_length_m: 0.020,
            chuck_radius_m: 0.019,
            chuck_tip_radius_m: 0.015,
            chuck_length_m: 0.060,
            chuck_pitch_rad: 0.0,
            side_handle: false,
            side_handle_length_m: 0.110,
            side_handle_radius_m: 0.015,
            housing_rgb: [226, 112, 24],
            grip_rgb: [32, 32, 34],
            battery_rgb: [28, 28, 30],
            trigger_rgb: [40, 40, 42],
            collar_rgb: [60, 60, 64],
            chuck_rgb: [120, 122, 128],
            segments: 32,
        }
    }

    /// Red/black drill with a DRC-style side handle toward +Y, about 0.240 m tall and
    /// 0.230 m long.
    pub fn type_b() -> Self {
        Self {
            battery_length_m: 0.128,
            battery_width_m: 0.080,
            battery_height_m: 0.086,
            grip_center_x_m: -0.024,
            grip_depth_m: 0.050,
            grip_width_m: 0.036,
            grip_height_m: 0.086,
            grip_rake_rad: 11f32.to_radians(),
            trigger_length_m: 0.018,
            trigger_height_m: 0.030,
            trigger_width_m: 0.012,
            body_radius_m: 0.034,
            body_back_x_m: -0.094,
            body_front_x_m: 0.060,
            collar_radius_m: 0.029,
            collar_length_m: 0.018,
            chuck_radius_m: 0.020,
            chuck_tip_radius_m: 0.013,
            chuck_length_m: 0.058,
            side_handle: true,
            housing_rgb: [180, 24, 30],
            grip_rgb: [30, 30, 32],
            battery_rgb: [176, 26, 32],
            trigger_rgb: [36, 36, 38],
            collar_rgb: [175, 175, 180],
            chuck_rgb: [30, 30, 32],
            ..Self::type_a()
        }
    }

    /// Nominal parameters of `kind` (`Mesh` counts as type A).
    pub fn nominal(kind: DrillKind) -> Self {
        match kind {
            DrillKind::TypeB => Self::type_b(),
            DrillKind::TypeA | DrillKind::Mesh => Self::type_a(),
        }
    }

    /// Chooses `segments` so that the drill has about `target` triangles (closest match;
    /// the count is exact, see [`Self::triangle_count`]).
    pub fn with_target_triangles(mut self, target: usize) -> Self {
        let count = |s: u32| {
            Self {
                segments: s,
                ..self.clone()
            }
            .triangle_count()
        };
        let (mut lo, mut hi) = (3u32, 4096u32);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if count(mid) < target {
                lo = mid + 1
            } else {
                hi = mid
            }
        }
        let below = lo.saturating_sub(1).max(3);
        self.segments = if target.abs_diff(count(below)) < target.abs_diff(count(lo)) {
            below
        } else {
            lo
        };
        self
    }

    /// Exact triangle count of [`Self::build`]'s mesh.
    pub fn triangle_count(&self) -> usize {
        let n = self.segments.clamp(3, 16_384) as usize;
        self.parts()
            .iter()
            .map(|p| match p {
                Part::Box(..) => 12,
                _ => 2 * n * self.stacks(p) as usize + 2 * n,
            })
            .sum()
    }

    pub fn build(&self) -> DrillModel {
        let mut mesh = Mesh::default();
        for part in self.parts() {
            let stacks = self.stacks(&part);
            let m = match part {
                Part::Box(lo, hi, rgb) => cuboid(lo, hi, rgb),
                Part::Frustum {
                    base,
                    axis,
                    r0,
                    r1,
                    rgb,
                } => frustum_stacked(base, axis, r0, r1, self.segments, stacks, rgb),
                Part::Ellipse {
                    base,
                    axis,
                    a,
                    b,
                    rgb,
                } => elliptic_cylinder_stacked(
                    base,
                    axis,
                    a,
                    b,
                    Vector3::x(),
                    self.segments,
                    stacks,
                    rgb,
                ),
            };
            mesh.append(&m);
        }
        let (bbox_min_m, bbox_max_m) = mesh
            .bounds()
            .unwrap_or((Point3::origin(), Point3::origin()));
        let (name, kind) = if self.side_handle {
            ("b", DrillKind::TypeB)
        } else {
            ("a", DrillKind::TypeA)
        };
        DrillModel {
            name: name.to_owned(),
            kind,
            mesh,
            grip_center_m: Point3::new(
                self.grip_center_x_m,
                0.0,
                self.battery_height_m + 0.5 * self.grip_height_m,
            ),
            chuck_axis: self.chuck_axis(),
            chuck_tip_m: self.chuck_pivot()
                + *self.chuck_axis() * (self.collar_length_m + self.chuck_length_m),
            bbox_min_m,
            bbox_max_m,
            side_handle: self.side_handle,
        }
    }
}
