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
}

impl FromStr for NoiseModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ideal" => Ok(Self::Ideal),
            "structured-light" => Ok(Self::StructuredLight),
            other => Err(format!(
                "unknown noise model {other:?} (expected ideal or structured-light)"
            )),
        }
    }
}

impl NoiseModel {
    pub fn name(&self) -> &'static str {
        match self {
            Self::Ideal => "ideal",
            Self::StructuredLight => "structured-light",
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
            let c = cos_inc[i];
            if c < GRAZING_COS_START {
                let p_drop = ((GRAZING_COS_START - c) / (GRAZING_COS_START - GRAZING_COS_GONE))
                    .clamp(0.0, 1.0);
                if rng.random_bool(p_drop as f64) {
                    continue;
                }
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
}
