//! Randomized procedural drills: dimensions around the nominal ones, kept consistent, and
//! colour schemes like real cordless drills' (a saturated housing colour with black or
//! dark-grey plastics and a grey or black chuck).

use rand::Rng;

use super::{DrillKind, DrillParams};

/// Housing colours seen on real drills (sRGB): red, orange, yellow, green, blue, teal, grey.
const HOUSINGS: [[u8; 3]; 7] = [
    [200, 30, 35],
    [230, 115, 25],
    [235, 195, 30],
    [45, 140, 60],
    [30, 85, 175],
    [0, 140, 150],
    [110, 110, 115],
];

fn jitter(rgb: [u8; 3], amount: i16, rng: &mut impl Rng) -> [u8; 3] {
    rgb.map(|c| (c as i16 + rng.random_range(-amount..=amount)).clamp(0, 255) as u8)
}

fn grey(lo: u8, hi: u8, rng: &mut impl Rng) -> [u8; 3] {
    let g = rng.random_range(lo..=hi);
    // A slight blue cast, like most black ABS under indoor light.
    [g, g, g.saturating_add(3)]
}

fn randomize_colors(p: &mut DrillParams, rng: &mut impl Rng) {
    let housing = jitter(HOUSINGS[rng.random_range(0..HOUSINGS.len())], 18, rng);
    let dark = grey(18, 60, rng);
    p.housing_rgb = housing;
    p.grip_rgb = dark;
    p.battery_rgb = if rng.random_bool(0.5) {
        jitter(dark, 6, rng)
    } else {
        jitter(housing, 8, rng)
    };
    p.trigger_rgb = if rng.random_bool(0.6) {
        jitter(dark, 6, rng)
    } else {
        housing
    };
    p.collar_rgb = if rng.random_bool(0.5) {
        grey(140, 190, rng)
    } else {
        jitter(dark, 6, rng)
    };
    p.chuck_rgb = if rng.random_bool(0.6) {
        grey(20, 45, rng)
    } else {
        grey(90, 150, rng)
    };
}

impl DrillParams {
    /// The nominal drill of `kind` (`Mesh` counts as type A) with every dimension scaled by
    /// 0.8..1.2, grip rake 0..15°, chuck pitch 0..3° tip-up and a random colour scheme, then
    /// adjusted so the parts still join (grip over the battery and under the body, trigger
    /// under the body, chuck narrower than the collar narrower than the body).
    pub fn random(kind: DrillKind, rng: &mut impl Rng) -> Self {
        let mut p = Self::nominal(kind);
        for v in [
            &mut p.battery_length_m,
            &mut p.battery_width_m,
            &mut p.battery_height_m,
            &mut p.grip_center_x_m,
            &mut p.grip_depth_m,
            &mut p.grip_width_m,
            &mut p.grip_height_m,
            &mut p.trigger_length_m,
            &mut p.trigger_height_m,
            &mut p.trigger_width_m,
            &mut p.body_radius_m,
            &mut p.body_back_x_m,
            &mut p.body_front_x_m,
            &mut p.collar_radius_m,
            &mut p.collar_length_m,
            &mut p.chuck_radius_m,
            &mut p.chuck_tip_radius_m,
            &mut p.chuck_length_m,
            &mut p.side_handle_length_m,
            &mut p.side_handle_radius_m,
        ] {
            *v *= rng.random_range(0.8f32..=1.2);
        }
        p.grip_rake_rad = rng.random_range(0f32..=15f32.to_radians());
        p.chuck_pitch_rad = rng.random_range(0f32..=3f32.to_radians());
        randomize_colors(&mut p, rng);
        p.make_consistent();
        p
    }

    fn make_consistent(&mut self) {
        let r = self.body_radius_m;
        self.collar_radius_m = self.collar_radius_m.min(0.9 * r);
        self.chuck_radius_m = self.chuck_radius_m.min(0.85 * self.collar_radius_m);
        self.chuck_tip_radius_m = self.chuck_tip_radius_m.min(self.chuck_radius_m);
        self.grip_width_m = self
            .grip_width_m
            .min(0.85 * self.battery_width_m.min(2.0 * r));
        self.grip_depth_m = self.grip_depth_m.min(0.7 * self.battery_length_m);
        self.side_handle_radius_m = self.side_handle_radius_m.min(0.6 * r);
        // Grip foot inside the battery top, with a margin.
        let a = 0.5 * self.grip_depth_m;
        let half_rise = 0.5 * self.grip_height_m * self.grip_rake_rad.tan();
        let reach = 0.5 * self.battery_length_m - a - 0.004;
        // max/min rather than clamp: clamp panics if a degenerate battery inverts the range.
        self.grip_center_x_m = self
            .grip_center_x_m
            .max(half_rise - reach)
            .min(half_rise + reach);
        // Grip top and trigger under the body.
        let top_x = self.grip_x_at(self.body_axis_z());
        self.body_back_x_m = self.body_back_x_m.min(top_x - a - 0.010);
        let trigger_front = self.grip_x_at(self.body_bottom_z()) + a + self.trigger_length_m;
        self.body_front_x_m = self.body_front_x_m.max(trigger_front + 0.008);
    }
}
