//! Where the parts of a procedural drill go: the primitives, in build order.

use nalgebra::{Point3, Unit, Vector3};

use super::DrillParams;
use super::procedural::Rgb;

/// How far parts reach into their neighbours so the union has no cracks.
const OVERLAP_M: f32 = 0.003;
/// Battery split: lower share is the pack (`battery_rgb`), the rest the housing-coloured foot.
const PACK_SHARE: f32 = 0.6;

pub(super) enum Part {
    Box(Point3<f32>, Point3<f32>, Rgb),
    Frustum {
        base: Point3<f32>,
        axis: Vector3<f32>,
        r0: f32,
        r1: f32,
        rgb: Rgb,
    },
    Ellipse {
        base: Point3<f32>,
        axis: Vector3<f32>,
        a: f32,
        b: f32,
        rgb: Rgb,
    },
}

impl DrillParams {
    pub(super) fn body_bottom_z(&self) -> f32 {
        self.battery_height_m + self.grip_height_m
    }

    pub(super) fn body_axis_z(&self) -> f32 {
        self.body_bottom_z() + self.body_radius_m
    }

    /// Grip cross-section centre x at height `z`.
    pub(super) fn grip_x_at(&self, z: f32) -> f32 {
        let mid_z = self.battery_height_m + 0.5 * self.grip_height_m;
        self.grip_center_x_m + (z - mid_z) * self.grip_rake_rad.tan()
    }

    pub(super) fn chuck_pivot(&self) -> Point3<f32> {
        Point3::new(self.body_front_x_m, 0.0, self.body_axis_z())
    }

    pub(super) fn chuck_axis(&self) -> Unit<Vector3<f32>> {
        let (s, c) = self.chuck_pitch_rad.sin_cos();
        Unit::try_new(Vector3::new(c, 0.0, s), 1e-9).unwrap_or(Vector3::x_axis())
    }

    /// Rings along a round part so its side quads come out about square.
    pub(super) fn stacks(&self, part: &Part) -> u32 {
        let (len, circumference) = match part {
            Part::Box(..) => return 1,
            Part::Frustum { axis, r0, r1, .. } => (axis.norm(), std::f32::consts::PI * (r0 + r1)),
            Part::Ellipse { axis, a, b, .. } => (
                axis.norm(),
                std::f32::consts::TAU * (0.5 * (a * a + b * b)).sqrt(),
            ),
        };
        let n = self.segments.clamp(3, 16_384);
        // NaN or negative ratios cast to 0 and are clamped up to 1.
        ((len * n as f32 / circumference).round() as u32).clamp(1, n)
    }

    pub(super) fn parts(&self) -> Vec<Part> {
        let (half_l, half_w) = (0.5 * self.battery_length_m, 0.5 * self.battery_width_m);
        let bat_h = self.battery_height_m;
        let pack_top = PACK_SHARE * bat_h;
        let mut parts = vec![
            Part::Box(
                Point3::new(-half_l, -half_w, 0.0),
                Point3::new(half_l, half_w, pack_top),
                self.battery_rgb,
            ),
            Part::Box(
                Point3::new(
                    -0.96 * half_l,
                    -0.96 * half_w,
                    pack_top - OVERLAP_M.min(pack_top),
                ),
                Point3::new(0.96 * half_l, 0.96 * half_w, bat_h),
                self.housing_rgb,
            ),
        ];

        // Grip from inside the battery to the body axis, so both joints are buried.
        let (a, b) = (0.5 * self.grip_depth_m, 0.5 * self.grip_width_m);
        let z0 = bat_h - OVERLAP_M.min(0.5 * bat_h);
        let z1 = self.body_axis_z();
        let base = Point3::new(self.grip_x_at(z0), 0.0, z0);
        let top = Point3::new(self.grip_x_at(z1), 0.0, z1);
        parts.push(Part::Ellipse {
            base,
            axis: top - base,
            a,
            b,
            rgb: self.grip_rgb,
        });

        // Trigger: reaches back into the grip at its lowest point (the grip front recedes
        // downward by the rake) and up into the body.
        let zb = self.body_bottom_z();
        let trigger_lo_z = zb - self.trigger_height_m;
        let hw = 0.5 * self.trigger_width_m;
        parts.push(Part::Box(
            Point3::new(self.grip_x_at(trigger_lo_z) + a - 0.004, -hw, trigger_lo_z),
            Point3::new(
                self.grip_x_at(zb) + a + self.trigger_length_m,
                hw,
                zb + 0.006,
            ),
            self.trigger_rgb,
        ));

        let r = self.body_radius_m;
        let zc = self.body_axis_z();
        let body_len = self.body_front_x_m - self.body_back_x_m;
        parts.push(Part::Frustum {
            base: Point3::new(self.body_back_x_m, 0.0, zc),
            axis: Vector3::x() * body_len,
            r0: r,
            r1: r,
            rgb: self.housing_rgb,
        });

        let pivot = self.chuck_pivot();
        let d = *self.chuck_axis();
        let (cr, cl) = (self.collar_radius_m, self.collar_length_m);
        parts.push(Part::Frustum {
            base: pivot - d * OVERLAP_M,
            axis: d * (cl + OVERLAP_M),
            r0: cr,
            r1: cr,
            rgb: self.collar_rgb,
        });
        parts.push(Part::Frustum {
            base: pivot + d * (cl - OVERLAP_M),
            axis: d * (self.chuck_length_m + OVERLAP_M),
            r0: self.chuck_radius_m,
            r1: self.chuck_tip_radius_m,
            rgb: self.chuck_rgb,
        });

        if self.side_handle {
            let hr = self.side_handle_radius_m;
            let ring_r = r + 0.004;
            let ring_len = 1.5 * hr;
            let ring_back = self.body_front_x_m - OVERLAP_M - ring_len;
            parts.push(Part::Frustum {
                base: Point3::new(ring_back, 0.0, zc),
                axis: Vector3::x() * ring_len,
                r0: ring_r,
                r1: ring_r,
                rgb: self.collar_rgb,
            });
            let hx = ring_back + 0.5 * ring_len;
            let grip_y0 = ring_r + 0.002;
            let stem_r = 0.6 * hr;
            parts.push(Part::Frustum {
                base: Point3::new(hx, 0.0, zc),
                axis: Vector3::y() * (grip_y0 + OVERLAP_M),
                r0: stem_r,
                r1: stem_r,
                rgb: self.grip_rgb,
            });
            parts.push(Part::Frustum {
                base: Point3::new(hx, grip_y0, zc),
                axis: Vector3::y() * self.side_handle_length_m,
                r0: hr,
                r1: hr,
                rgb: self.grip_rgb,
            });
        }
        parts
    }
}
