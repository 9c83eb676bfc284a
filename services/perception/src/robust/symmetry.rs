//! The drill's mirror plane from free-space evidence.
//!
//! Apart from a side handle, a drill is mirror-symmetric about the vertical plane through
//! its chuck axis and grip. Reflect the visible points across a candidate plane: for the
//! true plane every reflection lands on the drill — on its hidden far side or on its
//! visible mirror image — so the depth image never shows a surface *behind* a reflected
//! point. For a wrong plane, reflections of the battery, body and chuck land in space the
//! camera sees through. This is strongest exactly where strip and PCA fits are weak:
//! looking along the axis, or when a side handle makes a second elongated part. It is
//! blind to one wrong plane: looking along the axis, the mirror across it sends every
//! point behind the drill, where nothing can be checked; the caller pairs it with a score
//! that the axis runs through the body.

use nalgebra::{Vector2, Vector3};
use shared_types::CameraIntrinsics;

use super::PlanePt;
use super::tuning::MIN_MIRROR_DEPTH_M;
use crate::frame::PlaneBasis;

/// Looks reflected points up in the depth image.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FreeSpace<'a> {
    pub depth: &'a [u16],
    pub k: &'a CameraIntrinsics,
    pub basis: &'a PlaneBasis,
    /// A surface this much behind a reflected point proves the point is not there.
    pub tol_m: f64,
    pub tol_per_m2: f64,
    /// Cost of a reflection onto a pixel without depth: open space beyond range, or one of
    /// the dropouts a structured-light camera has at edges and grazing angles.
    pub no_return: f64,
}

impl FreeSpace<'_> {
    /// Best plane direction (unsigned, angle in [start, start + steps * step)) by
    /// violations of reflecting about `sample` of `pts` (scaled to all points) minus
    /// `bonus(d)`; returns it and its cost. A violation is a reflection the camera sees
    /// past (1) or onto a pixel without depth (`no_return`).
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &self,
        pts: &[PlanePt],
        g: Vector2<f64>,
        start: f64,
        step: f64,
        steps: usize,
        sample: usize,
        bonus: impl Fn(Vector2<f64>) -> f64,
    ) -> (Vector2<f64>, f64) {
        let sample = Sample::new(self, pts, (pts.len() / sample.max(1)).max(1));
        let scale = sample.stride as f64;
        let (tol, tol_per_m2) = (self.tol_m as f32, self.tol_per_m2 as f32);
        let (no_return, depth_scale) = (self.no_return as f32, self.k.depth_scale_m as f32);
        let mut best = (Vector2::x(), f64::INFINITY);
        for i in 0..steps {
            let th = start + i as f64 * step;
            let d = Vector2::new(th.cos(), th.sin());
            let mut violations = 0.0f32;
            // A point on the plane is its own reflection and proves nothing.
            sample.reflect(self, g, d, tol..=f32::INFINITY, |z, raw| {
                violations += match raw {
                    0 => no_return,
                    _ if raw as f32 * depth_scale > z + tol + tol_per_m2 * z * z => 1.0,
                    _ => 0.0,
                };
            });
            let cost = violations as f64 * scale - bonus(d);
            if cost < best.1 {
                best = (d, cost);
            }
        }
        best
    }
}

/// At most this many points take part in a reflection test.
pub(crate) const MAX_SAMPLE: usize = 1024;

/// Points in plane (x, y) and camera coordinates, in f32 and one array per coordinate:
/// reflection tests run tens of thousands of times per frame, and [`Sample::reflect`]'s
/// arithmetic runs in SIMD lanes only over contiguous coordinates.
pub(crate) struct Sample {
    px: [f32; MAX_SAMPLE],
    py: [f32; MAX_SAMPLE],
    cx: [f32; MAX_SAMPLE],
    cy: [f32; MAX_SAMPLE],
    cz: [f32; MAX_SAMPLE],
    len: usize,
    /// Of the input points, every `stride`-th is here.
    pub stride: usize,
}

/// A reflection that missed the image or the offset range, in [`Sample::reflect`]'s
/// pixel indices.
const MISSED: u32 = u32::MAX;

impl Sample {
    /// Every `stride`-th of `pts` (raised so that at most [`MAX_SAMPLE`] are kept).
    pub fn new(fs: &FreeSpace, pts: &[PlanePt], stride: usize) -> Self {
        let stride = stride.max(pts.len().div_ceil(MAX_SAMPLE)).max(1);
        let mut s = Self {
            px: [0.0; MAX_SAMPLE],
            py: [0.0; MAX_SAMPLE],
            cx: [0.0; MAX_SAMPLE],
            cy: [0.0; MAX_SAMPLE],
            cz: [0.0; MAX_SAMPLE],
            len: 0,
            stride,
        };
        for p in pts.iter().step_by(stride) {
            let c = fs.basis.point(&p.cast::<f64>()).cast::<f32>();
            let i = s.len;
            (s.px[i], s.py[i]) = (p.x, p.y);
            (s.cx[i], s.cy[i], s.cz[i]) = (c.x, c.y, c.z);
            s.len += 1;
        }
        s
    }

    /// Reflects every point whose distance from the vertical plane through `c` along `d`
    /// is in `off_m`, and calls `visit(reflection's depth, raw depth at its pixel)` for
    /// those that land in the image in front of the camera, in the sample's order.
    ///
    /// Two passes: the first, branch-free, projects every reflection to a pixel index (or
    /// [`MISSED`]) and vectorises; the second looks the depth up. Interleaved, the
    /// unpredictable range and image checks cost more than the arithmetic.
    #[inline]
    pub fn reflect(
        &self,
        fs: &FreeSpace,
        c: Vector2<f64>,
        d: Vector2<f64>,
        off_m: std::ops::RangeInclusive<f32>,
        mut visit: impl FnMut(f32, u16),
    ) {
        let k = fs.k;
        let (fx, fy, kx, ky) = (k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32);
        let (w, h) = (k.width, k.height);
        let n = Vector2::new(-d.y, d.x);
        // A reflection moves a point along the plane's normal, in the camera frame too.
        let nc = fs
            .basis
            .direction(&Vector3::new(n.x, n.y, 0.0))
            .cast::<f32>();
        let (n, c) = (n.cast::<f32>(), c.cast::<f32>());
        let (lo, hi) = (*off_m.start(), *off_m.end());
        let (wf, hf) = (w as f32, h as f32);
        // In chunks, so that the passes' buffers stay small and in L1.
        const CHUNK: usize = 64;
        let (mut zs, mut pixel) = ([0.0f32; CHUNK], [MISSED; CHUNK]);
        for from in (0..self.len).step_by(CHUNK) {
            let to = (from + CHUNK).min(self.len);
            let (px, py) = (&self.px[from..to], &self.py[from..to]);
            let (cx, cy, cz) = (&self.cx[from..to], &self.cy[from..to], &self.cz[from..to]);
            for i in 0..to - from {
                let o = (px[i] - c.x) * n.x + (py[i] - c.y) * n.y;
                let a = o.abs();
                let z = cz[i] - 2.0 * o * nc.z;
                // Rounded by truncation after the bounds check: `f32::round` is a library
                // call on baseline x86-64.
                let inv_z = 1.0 / z;
                let u = fx * (cx[i] - 2.0 * o * nc.x) * inv_z + kx + 0.5;
                let v = fy * (cy[i] - 2.0 * o * nc.y) * inv_z + ky + 0.5;
                let hit = !(a < lo || a > hi)
                    & (z >= MIN_MIRROR_DEPTH_M)
                    & (u >= 0.0)
                    & (v >= 0.0)
                    & (u < wf)
                    & (v < hf);
                zs[i] = z;
                // `as` saturates, which does not vectorise; a miss converts zeros instead.
                let (u, v) = if hit { (u, v) } else { (0.0, 0.0) };
                // SAFETY: finite and in [0, w) x [0, h) (a NaN fails the checks), or zero.
                let (ui, vi) =
                    unsafe { (u.to_int_unchecked::<i32>(), v.to_int_unchecked::<i32>()) };
                pixel[i] = if hit {
                    vi as u32 * w + ui as u32
                } else {
                    MISSED
                };
            }
            for (&z, &p) in zs[..to - from].iter().zip(&pixel[..to - from]) {
                if p != MISSED {
                    visit(z, fs.depth[p as usize]);
                }
            }
        }
    }
}
