//! Depth camera models: from the renderer's exact depth to the 16-bit image a camera sends.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

use crate::render::{PixelClass, Renderer};

/// How rendered depth becomes measured depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseModel {
    /// Exact depth, rounded to the depth unit, out to 10 m (the far clip of Gazebo's depth
    /// camera): the paper's ideal camera.
    #[default]
    Ideal,
    /// Kinect-like structured light: axial noise sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m,
    /// disparity quantised to 1/8 pixel, no return at depth edges and at grazing angles,
    /// nothing nearer than 0.4 m or beyond 4.5 m.
    StructuredLight,
    /// Intel RealSense D4xx-like active IR stereo (D435, 50 mm baseline): 0.08 px RMS
    /// disparity noise quantised to 1/32 px (so depth error grows with z^2), no depth where
    /// the right imager cannot see (a band left of every foreground edge, and the image's
    /// left border), flying pixels at depth edges, holes on dark surfaces, at grazing angles
    /// and in small speckle blobs, nothing nearer than 0.28 m or beyond 6 m.
    ActiveStereo,
}

impl FromStr for NoiseModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ideal" => Ok(Self::Ideal),
            "structured-light" => Ok(Self::StructuredLight),
            "active-stereo" => Ok(Self::ActiveStereo),
            other => Err(format!(
                "unknown noise model {other:?} (expected ideal, structured-light or active-stereo)"
            )),
        }
    }
}

impl NoiseModel {
    pub fn name(&self) -> &'static str {
        match self {
            Self::Ideal => "ideal",
            Self::StructuredLight => "structured-light",
            Self::ActiveStereo => "active-stereo",
        }
    }
}

/// An ideal camera still has a far clip plane; without one, floor seen near the horizon
/// would saturate the 16-bit image at 65 m instead of reading as no return.
pub const IDEAL_MAX_RANGE_M: f32 = 10.0;

/// Parameters of the structured-light model, after the Kinect v1 figures (Khoshelham and
/// Elberink 2012; Nguyen et al. 2012).
mod kinect {
    /// Projector-camera baseline times focal length, metres x pixels: disparity = BF / z.
    pub const BASELINE_M: f32 = 0.075;
    pub const DISPARITY_STEP_PX: f32 = 1.0 / 8.0;
    pub const MIN_RANGE_M: f32 = 0.4;
    pub const MAX_RANGE_M: f32 = 4.5;
    /// A neighbour this much nearer, relative to depth, marks a depth edge (occlusion shadow).
    pub const EDGE_JUMP_REL: f32 = 0.03;
    pub const EDGE_DROP_PROB: f64 = 0.7;
    /// Below this |cos| of incidence the return starts to vanish, and is gone at GRAZING_COS_GONE.
    pub const GRAZING_COS_START: f32 = 0.35;
    pub const GRAZING_COS_GONE: f32 = 0.12;
    /// Dropouts anywhere (specular spots, IR interference).
    pub const RANDOM_DROP_PROB: f64 = 0.003;
}

/// Parameters of the active-stereo model, after the Intel RealSense D435. Sources:
/// [DS] Intel RealSense D400 Series Product Family Datasheet; [WP] Grunnet-Jepsen et al.,
/// "Tuning depth cameras for best performance" (Intel white paper); [K17] Keselman et al.,
/// "Intel RealSense Stereoscopic Depth Cameras", CVPR Workshops 2017. Values marked
/// "chosen" are ours, picked to look plausible, not measured.
mod d4xx {
    /// Distance between the left and right IR imagers: 50 mm on the D435 [DS] (55 mm on
    /// the D415 [DS]). Disparity in pixels is fx * BASELINE_M / z.
    pub const BASELINE_M: f32 = 0.050;
    /// Minimum depth of the D435 at its full 1280x720 depth resolution, ~0.28 m [DS]. The
    /// matcher searches a fixed disparity range, so nearer surfaces give no depth.
    pub const MIN_Z_M: f32 = 0.28;
    /// Beyond this no depth is reported (chosen: [DS] gives no hard limit, ~10 m "varies
    /// with calibration, scene and lighting"; 6 m keeps the far floor near the horizon,
    /// where the z^2 error is tens of centimetres, as no return).
    pub const MAX_RANGE_M: f32 = 6.0;
    /// RMS of the disparity (subpixel) error on a well textured frontal target, ~0.08 px
    /// typical [WP], which gives the depth RMS error z^2 * SUBPIXEL_RMS_PX / (fx * B) [WP]
    /// (3 mm at 1 m for fx = 525 px, inside the [DS] "< 2 % at 2 m").
    pub const SUBPIXEL_RMS_PX: f32 = 0.08;
    /// Disparity resolution of the D4 ASIC (chosen: we believe it reports disparity in
    /// 1/32 px units, as librealsense's 32x disparity scale suggests, but did not find it
    /// stated in [DS], [WP] or [K17]).
    pub const DISPARITY_STEP_PX: f32 = 1.0 / 32.0;
    /// A 4-neighbour nearer or farther than this, relative to the nearer depth, marks a
    /// depth edge, where the matching window straddles foreground and background (chosen).
    pub const EDGE_JUMP_REL: f32 = 0.05;
    /// Chance that an edge pixel is matched to a depth between foreground and background
    /// (a "flying pixel", [K17] and [WP] discuss these edge artefacts; value chosen).
    pub const FLYING_PROB: f64 = 0.5;
    /// Dark (low IR albedo) surfaces return too little projector pattern to match: below
    /// this luminance (0-255, from the colour image as a proxy for IR albedo) holes start,
    /// reaching DARK_DROP_MAX_PROB at black (both chosen). At 0.5 the household set's drill
    /// boxes kept a median 88 % of their depth (5th percentile 67 %), less than the 91-99 %
    /// measured on real D4xx and Kinect frames of drills (issue 14); at 0.15, 93 % (74 %).
    pub const DARK_LUMA_START: f32 = 40.0;
    pub const DARK_DROP_MAX_PROB: f32 = 0.15;
    /// Below this |cos| of incidence the return starts to vanish, and is gone at
    /// GRAZING_COS_GONE (chosen; lower than the Kinect's, since the projector pattern only
    /// adds texture and the passive stereo still matches slanted surfaces).
    pub const GRAZING_COS_START: f32 = 0.25;
    pub const GRAZING_COS_GONE: f32 = 0.08;
    /// Chance per pixel that a speckle hole (a failed match, a specular glint) starts there;
    /// each is a SPECKLE_MIN_PX to SPECKLE_MAX_PX square blob (chosen).
    pub const SPECKLE_SEED_PROB: f64 = 0.001;
    pub const SPECKLE_MIN_PX: usize = 2;
    pub const SPECKLE_MAX_PX: usize = 3;
}

/// Writes the renderer's depth into `out` as raw units of `depth_scale_m` (0 = no return).
pub fn depth_image(renderer: &Renderer, model: NoiseModel, rng: &mut impl Rng, out: &mut Vec<u16>) {
    let k = *renderer.intrinsics();
    let scale = k.depth_scale_m as f32;
    let depth = renderer.depth_m();
    out.clear();
    out.resize(depth.len(), 0);
    match model {
        NoiseModel::Ideal => {
            for (o, &z) in out.iter_mut().zip(depth) {
                *o = if z <= IDEAL_MAX_RANGE_M {
                    to_units(z, scale)
                } else {
                    0
                };
            }
        }
        NoiseModel::StructuredLight => {
            structured_light(renderer, rng, out, scale, k.fx as f32, k.width as usize);
        }
        NoiseModel::ActiveStereo => {
            active_stereo(renderer, rng, out, scale, k.fx as f32, k.width as usize);
        }
    }
}

fn structured_light(
    renderer: &Renderer,
    rng: &mut impl Rng,
    out: &mut [u16],
    scale: f32,
    fx: f32,
    width: usize,
) {
    use kinect::*;
    let depth = renderer.depth_m();
    let cos_inc = renderer.cos_incidence();
    let classes = renderer.classes();
    let bf = BASELINE_M * fx;
    let height = depth.len() / width;
    for v in 0..height {
        for u in 0..width {
            let i = v * width + u;
            let z = depth[i];
            if !z.is_finite()
                || classes[i] == PixelClass::Empty
                || !(MIN_RANGE_M..=MAX_RANGE_M).contains(&z)
            {
                continue;
            }
            if rng.random_bool(RANDOM_DROP_PROB) {
                continue;
            }
            if grazing_drop(cos_inc[i], GRAZING_COS_START, GRAZING_COS_GONE, rng) {
                continue;
            }
            // The projector sits to one side, so the far side of a depth edge is shadowed.
            let is_edge = [(0isize, -1isize), (0, 1), (-1, 0), (1, 0), (-2, 0), (2, 0)]
                .iter()
                .any(|&(dv, du)| {
                    let (nv, nu) = (v as isize + dv, u as isize + du);
                    if nv < 0 || nu < 0 || nv >= height as isize || nu >= width as isize {
                        return false;
                    }
                    let zn = depth[nv as usize * width + nu as usize];
                    zn.is_finite() && zn < z * (1.0 - EDGE_JUMP_REL)
                });
            if is_edge && rng.random_bool(EDGE_DROP_PROB) {
                continue;
            }
            let sigma = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
            let noisy = z + sigma * rng.sample::<f32, _>(StandardNormal);
            let disparity = (bf / noisy / DISPARITY_STEP_PX).round() * DISPARITY_STEP_PX;
            if disparity <= 0.0 {
                continue;
            }
            out[i] = to_units(bf / disparity, scale);
        }
    }
}

/// The D4xx model (see [`d4xx`]); `out` is zeroed, `width` is the image width.
fn active_stereo(
    renderer: &Renderer,
    rng: &mut impl Rng,
    out: &mut [u16],
    scale: f32,
    fx: f32,
    width: usize,
) {
    use d4xx::*;
    let depth = renderer.depth_m();
    let cos_inc = renderer.cos_incidence();
    let classes = renderer.classes();
    let rgb = renderer.rgb();
    // Disparity in pixels is bf / z.
    let bf = BASELINE_M * fx;
    let (min_disparity_px, max_disparity_px) = (bf / MAX_RANGE_M, bf / MIN_Z_M);
    // Depth in image units is bf_units_px / disparity.
    let bf_units_px = bf / scale;
    let height = depth.len() / width;
    // One row of "the right imager cannot see this pixel" flags, reused for every row.
    let mut hidden = vec![false; width];
    for v in 0..height {
        let row = &depth[v * width..(v + 1) * width];
        hide_from_right_imager(row, bf, &mut hidden);
        for (u, &hidden_from_right) in hidden.iter().enumerate() {
            let i = v * width + u;
            let z = depth[i];
            if !z.is_finite() || classes[i] == PixelClass::Empty || hidden_from_right {
                continue;
            }
            // Too dark for the projected pattern to show: luminance (Rec. 601) 0-255.
            let luma = 0.299 * rgb[3 * i] as f32
                + 0.587 * rgb[3 * i + 1] as f32
                + 0.114 * rgb[3 * i + 2] as f32;
            if luma < DARK_LUMA_START {
                let p_drop = DARK_DROP_MAX_PROB * (DARK_LUMA_START - luma) / DARK_LUMA_START;
                if rng.random_bool(p_drop.clamp(0.0, 1.0) as f64) {
                    continue;
                }
            }
            if grazing_drop(cos_inc[i], GRAZING_COS_START, GRAZING_COS_GONE, rng) {
                continue;
            }
            // Flying pixel: the matching window straddles an edge and settles between the
            // two sides. The 4-neighbour that differs most gives the other side; missing
            // neighbours (image border, no surface) count as the pixel itself, which keeps
            // this loop free of bounds branches.
            let (mut z_near, mut z_far) = (z, z);
            for j in [
                i - (u > 0) as usize,
                i + (u + 1 < width) as usize,
                i - width * (v > 0) as usize,
                i + width * (v + 1 < height) as usize,
            ] {
                let zn = if depth[j].is_finite() { depth[j] } else { z };
                z_near = z_near.min(zn);
                z_far = z_far.max(zn);
            }
            let z_other = if z - z_near > z_far - z {
                z_near
            } else {
                z_far
            };
            let mut z_matched = z;
            if (z_other - z).abs() > EDGE_JUMP_REL * z.min(z_other) && rng.random_bool(FLYING_PROB)
            {
                z_matched = z + rng.random::<f32>() * (z_other - z);
            }
            // Axial noise lives in disparity, so depth error grows with z^2.
            let noisy_px = bf / z_matched + SUBPIXEL_RMS_PX * rng.sample::<f32, _>(StandardNormal);
            // Round to the nearest step (a cast, not f32::round, which is a libm call here;
            // it differs only below zero, where there is no return anyway).
            let measured_px =
                (noisy_px / DISPARITY_STEP_PX + 0.5) as i32 as f32 * DISPARITY_STEP_PX;
            // The matcher's disparity search range sets the near limit; the far one is ours.
            if !(min_disparity_px..=max_disparity_px).contains(&measured_px) {
                continue;
            }
            // to_units(bf / measured_px, scale), with one division and no libm round: the
            // depth is positive and finite here, and `as` saturates at u16::MAX.
            out[i] = (bf_units_px / measured_px + 0.5) as u16;
        }
    }
    speckle_holes(rng, out, width, height);
}

/// Marks the pixels of one row (true depth `row`, metres) that the right imager cannot see;
/// `bf` is baseline times focal length (m px), so disparity is bf / z pixels.
///
/// The D4xx reports depth in the left imager's frame with the right imager BASELINE_M to
/// its right (+x, u increasing). A point seen at left-image column u with disparity d(u)
/// lands at column u - d(u) in the right image. So it is out of the right image when
/// u - d(u) < -0.5 (the band at the image's left border), and it is hidden when a pixel
/// u' > u to its right lands at or beyond it, u' - d(u') <= u - d(u): that pixel then has
/// d(u') >= d(u) + (u' - u) > d(u), it is nearer, and blocks the right imager's ray. This
/// is the band of width fx B (1/z_fg - 1/z_bg) just left of a foreground object's left
/// edge. With reach(u) = d(u) - u, u is hidden iff max over u' > u of reach(u') >= reach(u):
/// one right-to-left sweep. Pixels with no surface have disparity 0 and never hide anything.
fn hide_from_right_imager(row: &[f32], bf: f32, hidden: &mut [bool]) {
    let mut max_reach_px = f32::NEG_INFINITY;
    for (u, (&z, h)) in row.iter().zip(hidden.iter_mut()).enumerate().rev() {
        let d = if z.is_finite() && z > 0.0 {
            bf / z
        } else {
            0.0
        };
        let reach_px = d - u as f32;
        *h = max_reach_px >= reach_px || u as f32 - d < -0.5;
        max_reach_px = max_reach_px.max(reach_px);
    }
}

/// Knocks small square holes into `out` at random seeds, with probability
/// SPECKLE_SEED_PROB per pixel, drawing the gaps between seeds (geometric) rather than one
/// Bernoulli per pixel.
fn speckle_holes(rng: &mut impl Rng, out: &mut [u16], width: usize, height: usize) {
    use d4xx::*;
    let log_keep = (1.0 - SPECKLE_SEED_PROB).ln();
    let mut i = 0usize;
    loop {
        // Pixels before the next seed: floor(ln U / ln(1 - p)), U uniform in (0, 1].
        let gap = ((1.0 - rng.random::<f64>()).ln() / log_keep).floor();
        if gap >= (out.len() - i) as f64 {
            return;
        }
        i += gap as usize;
        let (v0, u0) = (i / width, i % width);
        let size = rng.random_range(SPECKLE_MIN_PX..=SPECKLE_MAX_PX);
        for v in v0..(v0 + size).min(height) {
            out[v * width + u0..v * width + (u0 + size).min(width)].fill(0);
        }
        i += 1;
    }
}

/// Whether a return seen at `cos` of incidence is lost: never above `start`, always below
/// `gone`, a linearly rising chance between (one draw from `rng` below `start`).
#[inline]
fn grazing_drop(cos: f32, start: f32, gone: f32, rng: &mut impl Rng) -> bool {
    if cos >= start {
        return false;
    }
    let p_drop = ((start - cos) / (start - gone)).clamp(0.0, 1.0);
    rng.random_bool(p_drop as f64)
}

#[inline]
fn to_units(z_m: f32, scale_m: f32) -> u16 {
    if !z_m.is_finite() || z_m <= 0.0 {
        return 0;
    }
    (z_m / scale_m).round().min(u16::MAX as f32) as u16
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraPose;
    use crate::scene::{Scene, Simulator, Wall};
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use shared_types::CameraIntrinsics;

    /// A level camera facing a wall 1 m ahead: the centre of the image is a frontal surface.
    fn wall_scene(noise: NoiseModel) -> Scene {
        let mut scene = Scene::new(CameraIntrinsics::default(), CameraPose::level(1.0));
        scene.walls.push(Wall {
            normal_world: Vector3::y(),
            distance_m: 1.0,
            rgb: [200, 200, 200],
            alt_rgb: [180, 180, 180],
            tile_m: 0.3,
        });
        scene.noise = noise;
        scene
    }

    fn centre_depths_m(frame: &crate::scene::SimFrame) -> Vec<f64> {
        let w = frame.image.width as usize;
        (200..280)
            .flat_map(|v| (280..360).map(move |u| v * w + u))
            .map(|i| frame.image.depth[i] as f64 * 1e-3)
            .collect()
    }

    #[test]
    fn ideal_depth_is_exact_to_the_millimetre() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let f = sim.render(&wall_scene(NoiseModel::Ideal));
        assert!(
            centre_depths_m(&f)
                .iter()
                .all(|&z| (z - 1.0).abs() < 0.0005)
        );
    }

    #[test]
    fn structured_light_noise_has_the_kinect_spread_and_dropouts() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let f = sim.render(&wall_scene(NoiseModel::StructuredLight));
        let all = centre_depths_m(&f);
        let valid: Vec<f64> = all.iter().copied().filter(|&z| z > 0.0).collect();
        let dropped = 1.0 - valid.len() as f64 / all.len() as f64;
        assert!(
            dropped < 0.02,
            "a frontal wall keeps its returns, {dropped:.3} dropped"
        );
        let mean = valid.iter().sum::<f64>() / valid.len() as f64;
        let sd =
            (valid.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / valid.len() as f64).sqrt();
        // sigma(1 m) = 1.88 mm axial, plus ~0.9 mm from 1/8 px disparity steps of 3.2 mm.
        assert!((mean - 1.0).abs() < 0.001, "mean {mean}");
        assert!((0.0015..0.0035).contains(&sd), "sd {sd}");
        // Quantised: far fewer distinct values than pixels.
        let mut distinct: Vec<u16> = f
            .image
            .depth
            .iter()
            .copied()
            .filter(|&d| (950..1050).contains(&d))
            .collect();
        distinct.sort_unstable();
        distinct.dedup();
        assert!(
            distinct.len() < 50,
            "{} distinct depths near 1 m",
            distinct.len()
        );
    }

    #[test]
    fn grazing_floor_far_away_loses_its_returns() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let scene = Scene::new(CameraIntrinsics::default(), CameraPose::level(0.22));
        sim.rasterize(&scene);
        let mut out = Vec::new();
        depth_image(
            sim.renderer(),
            NoiseModel::StructuredLight,
            &mut rand_pcg::Pcg64::seed_from_u64(1),
            &mut out,
        );
        // Just below the horizon the floor is seen at a grazing angle and beyond range.
        let row = 245 * 640;
        assert!(out[row..row + 640].iter().all(|&d| d == 0));
        // The near floor at the bottom of the image mostly returns.
        let bottom = 479 * 640;
        assert!(out[bottom..bottom + 640].iter().filter(|&&d| d > 0).count() > 500);
    }

    fn mean_sd(values: &[f64]) -> (f64, f64) {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n;
        (mean, var.sqrt())
    }

    /// Valid centre depths (m) of a frontal wall `distance_m` ahead, and the dropped share.
    fn active_stereo_wall(distance_m: f64, rgb: [u8; 3]) -> (Vec<f64>, f64) {
        let mut scene = wall_scene(NoiseModel::ActiveStereo);
        scene.walls[0].distance_m = distance_m;
        scene.walls[0].rgb = rgb;
        scene.walls[0].alt_rgb = rgb;
        let f = Simulator::new(CameraIntrinsics::default()).render(&scene);
        let all = centre_depths_m(&f);
        let valid: Vec<f64> = all.iter().copied().filter(|&z| z > 0.0).collect();
        let dropped = 1.0 - valid.len() as f64 / all.len() as f64;
        (valid, dropped)
    }

    #[test]
    fn active_stereo_names_round_trip() {
        assert_eq!(
            "active-stereo".parse::<NoiseModel>(),
            Ok(NoiseModel::ActiveStereo)
        );
        assert_eq!(NoiseModel::ActiveStereo.name(), "active-stereo");
        assert_eq!(
            serde_json::to_string(&NoiseModel::ActiveStereo).unwrap(),
            "\"active-stereo\""
        );
        assert!(
            "kinect"
                .parse::<NoiseModel>()
                .unwrap_err()
                .contains("active-stereo")
        );
    }

    #[test]
    fn active_stereo_wall_at_1m_has_the_d4xx_spread() {
        let (valid, dropped) = active_stereo_wall(1.0, [200, 200, 200]);
        assert!(dropped < 0.05, "{dropped:.3} of a frontal wall dropped");
        let (mean, sd) = mean_sd(&valid);
        assert!((mean - 1.0).abs() < 0.002, "mean {mean}");
        // sigma_z = z^2 * 0.08 px / (525 px * 0.05 m) = 3.05 mm; 1/32 px steps (1.19 mm at
        // 1 m) and millimetre rounding add ~0.3 mm in quadrature: 3.08 mm expected.
        let k = CameraIntrinsics::default();
        let sigma_m = 1.0 * 0.08 / (k.fx * 0.05);
        assert!((sigma_m - 0.00305).abs() < 0.00001, "sigma {sigma_m}");
        assert!((0.9 * sigma_m..1.12 * sigma_m).contains(&sd), "sd {sd}");
    }

    #[test]
    fn active_stereo_noise_grows_with_depth_squared() {
        let (near, _) = active_stereo_wall(1.0, [200, 200, 200]);
        let (far, dropped) = active_stereo_wall(2.0, [200, 200, 200]);
        assert!(dropped < 0.05, "{dropped:.3} dropped at 2 m");
        let (mean, sd_far) = mean_sd(&far);
        assert!((mean - 2.0).abs() < 0.003, "mean {mean}");
        let ratio = sd_far / mean_sd(&near).1;
        assert!((2.5..6.0).contains(&ratio), "sd(2 m) / sd(1 m) = {ratio}");
        // Within the datasheet's "< 2 % at 2 m".
        assert!(sd_far < 0.02 * 2.0, "sd {sd_far}");
    }

    #[test]
    fn active_stereo_sees_nothing_nearer_than_min_z() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let mut scene = wall_scene(NoiseModel::ActiveStereo);
        scene.walls[0].distance_m = 0.2;
        assert!(sim.render(&scene).image.depth.iter().all(|&d| d == 0));
        // Just beyond min-Z the wall returns, and never nearer than 0.28 m.
        scene.walls[0].distance_m = 0.3;
        let f = sim.render(&scene);
        assert!(f.image.depth.iter().all(|&d| d == 0 || d >= 280));
        let centre = centre_depths_m(&f);
        assert!(centre.iter().filter(|&&z| z > 0.0).count() as f64 > 0.9 * centre.len() as f64);
    }

    #[test]
    fn active_stereo_far_floor_reads_zero_and_left_border_is_blind() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let scene = Scene::new(CameraIntrinsics::default(), CameraPose::level(0.22));
        sim.rasterize(&scene);
        let mut out = Vec::new();
        depth_image(
            sim.renderer(),
            NoiseModel::ActiveStereo,
            &mut rand_pcg::Pcg64::seed_from_u64(1),
            &mut out,
        );
        // Just below the horizon the floor is 21 m away, beyond range.
        let row = 245 * 640;
        assert!(out[row..row + 640].iter().all(|&d| d == 0));
        // The bottom row sees the floor 0.48 m away: its leftmost fx B / z = 54 px are out
        // of the right imager's view, the rest mostly returns.
        let bottom = &out[479 * 640..480 * 640];
        assert!(bottom[..50].iter().all(|&d| d == 0));
        assert!(bottom.iter().filter(|&&d| d > 0).count() > 500);
    }

    /// A 0.2 m wide box 0.9 m ahead (its front face frontal) in front of a wall at 2 m.
    fn box_before_wall(seed: u64) -> Scene {
        let mut scene = wall_scene(NoiseModel::ActiveStereo);
        scene.walls[0].distance_m = 2.0;
        scene.distractors.push(crate::primitives::cuboid(
            nalgebra::Point3::new(-0.1, 0.9, 0.8),
            nalgebra::Point3::new(0.1, 1.0, 1.2),
            [200, 200, 200],
        ));
        scene.noise_seed = seed;
        scene
    }

    #[test]
    fn active_stereo_shadow_band_is_left_of_the_foreground() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let f = sim.render(&box_before_wall(5));
        let classes = sim.renderer().classes();
        let k = CameraIntrinsics::default();
        let expected_px = k.fx * 0.05 * (1.0 / 0.9 - 1.0 / 2.0);
        assert!((expected_px - 16.04).abs() < 0.01);
        let (mut left_bands, mut right_valid, mut right_total) = (Vec::new(), 0, 0);
        for v in 200..280 {
            let row = v * 640;
            let is_box = |u: usize| classes[row + u] == PixelClass::Distractor;
            let first = (0..640).find(|&u| is_box(u)).expect("box in view");
            let last = (0..640).rev().find(|&u| is_box(u)).unwrap();
            // The run of missing wall pixels just left of the box.
            let band = (0..first)
                .rev()
                .take_while(|&u| f.image.depth[row + u] == 0)
                .inspect(|&u| assert_eq!(classes[row + u], PixelClass::Wall))
                .count();
            left_bands.push(band);
            // Right of the box the right imager sees the wall.
            for u in last + 1..last + 1 + 2 * expected_px as usize {
                right_total += 1;
                right_valid += (f.image.depth[row + u] > 0) as usize;
            }
        }
        left_bands.sort_unstable();
        let median = left_bands[left_bands.len() / 2] as f64;
        assert!(
            (median - expected_px).abs() <= 1.0,
            "band {median} px, expected {expected_px:.1}"
        );
        assert!(
            right_valid as f64 > 0.95 * right_total as f64,
            "{right_valid} of {right_total} valid right of the box"
        );
    }

    #[test]
    fn active_stereo_edges_have_flying_pixels() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let f = sim.render(&box_before_wall(5));
        let classes = sim.renderer().classes();
        let (mut edge, mut flying, mut inside_between) = (0, 0, 0);
        for v in 200..280 {
            let row = v * 640;
            let last = (0..640)
                .rev()
                .find(|&u| classes[row + u] == PixelClass::Distractor)
                .unwrap();
            let between = |u: usize| (950..1900).contains(&f.image.depth[row + u]);
            // The box's last column and the wall's first one straddle the right edge.
            for u in [last, last + 1] {
                edge += 1;
                flying += between(u) as usize;
            }
            inside_between += (last + 3..last + 30).filter(|&u| between(u)).count();
            inside_between += (last - 30..last - 2).filter(|&u| between(u)).count();
        }
        let share = flying as f64 / edge as f64;
        assert!(
            (0.3..0.7).contains(&share),
            "{share:.2} of edge pixels flying"
        );
        assert_eq!(
            inside_between, 0,
            "depths between the sides only at the edge"
        );
    }

    #[test]
    fn active_stereo_dark_surfaces_have_more_holes() {
        let (_, bright) = active_stereo_wall(1.0, [200, 200, 200]);
        let (_, dark) = active_stereo_wall(1.0, [15, 15, 15]);
        assert!(dark > bright + 0.05, "dark {dark:.3}, bright {bright:.3}");
    }

    #[test]
    fn active_stereo_speckle_holes_come_in_blobs() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let f = sim.render(&wall_scene(NoiseModel::ActiveStereo));
        // Over the frontal wall (right of the 26 px blind border) every hole is a speckle:
        // an isolated missing pixel would be a single-pixel dropout.
        let d = &f.image.depth;
        let (mut holes, mut isolated) = (0, 0);
        for v in 1..479 {
            for u in 40..639 {
                let i = v * 640 + u;
                if d[i] == 0 {
                    holes += 1;
                    let n = [i - 1, i + 1, i - 640, i + 640];
                    isolated += n.iter().all(|&j| d[j] > 0) as usize;
                }
            }
        }
        assert!(holes > 0, "some speckle holes");
        assert_eq!(isolated, 0);
    }

    #[test]
    fn active_stereo_is_deterministic_given_the_seed() {
        let mut sim = Simulator::new(CameraIntrinsics::default());
        let a = sim.render(&box_before_wall(11)).image.depth;
        let b = sim.render(&box_before_wall(11)).image.depth;
        let c = sim.render(&box_before_wall(12)).image.depth;
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn shadow_sweep_matches_the_brute_force_definition() {
        // Random rows of steps, with no-surface runs. Depths are powers of two and bf = 32,
        // so every disparity is an integer and exact ties (the band's last pixel) are tested.
        // Brute force, straight from the geometry: u is hidden iff some nearer u' > u has
        // bf (1/z' - 1/z) >= u' - u, or u lands left of the right image, u - bf/z < -0.5.
        let (bf, n) = (32.0f32, 200usize);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut hidden = vec![false; n];
        let mut bands = 0;
        for _ in 0..100 {
            let mut row = Vec::with_capacity(n);
            while row.len() < n {
                let z = match rng.random_range(0..8) {
                    0 => f32::INFINITY,
                    k => 2f32.powi(k - 3),
                };
                let run = rng.random_range(1..40);
                row.extend(std::iter::repeat_n(z, run));
            }
            row.truncate(n);
            hide_from_right_imager(&row, bf, &mut hidden);
            let inv = |u: usize| {
                if row[u].is_finite() {
                    1.0 / row[u] as f64
                } else {
                    0.0
                }
            };
            for u in 0..n {
                let shadowed = (u + 1..n)
                    .any(|w| row[w] < row[u] && bf as f64 * (inv(w) - inv(u)) >= (w - u) as f64);
                let off_image = (u as f64) - bf as f64 * inv(u) < -0.5;
                assert_eq!(hidden[u], shadowed || off_image, "u {u} of {row:?}");
                bands += (shadowed && !off_image) as usize;
            }
        }
        assert!(bands > 1000, "only {bands} shadowed pixels tested");
    }
}
