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
    /// Exact depth, rounded to the depth unit: the paper's ideal Gazebo camera.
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
                *o = to_units(z, scale);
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
