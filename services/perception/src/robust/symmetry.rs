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

use super::Pt;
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
    /// 1 when the camera sees past plane-frame point `q`, `no_return` when it sees nothing
    /// at its pixel, 0 when `q` is on or behind a surface.
    #[inline]
    fn violation(&self, q: &Vector3<f64>) -> f64 {
        let p = self.basis.point(q);
        if p.z < 0.05 {
            return 0.0;
        }
        // Rounding by truncation after the bounds check (`round` is a library call on
        // baseline x86-64).
        let u = self.k.fx * p.x / p.z + self.k.cx + 0.5;
        let v = self.k.fy * p.y / p.z + self.k.cy + 0.5;
        if !(u >= 0.0 && v >= 0.0 && u < self.k.width as f64 && v < self.k.height as f64) {
            return 0.0;
        }
        let raw = self.depth[v as usize * self.k.width as usize + u as usize];
        if raw == 0 {
            return self.no_return;
        }
        let z_obs = raw as f64 * self.k.depth_scale_m;
        let tol = self.tol_m + self.tol_per_m2 * p.z * p.z;
        if z_obs > p.z + tol { 1.0 } else { 0.0 }
    }

    /// Violations of reflecting `pts` (every `stride`-th) across the vertical plane
    /// through `g` along `d`.
    pub fn score(&self, pts: &[Pt], stride: usize, g: Vector2<f64>, d: Vector2<f64>) -> f64 {
        let n = Vector2::new(-d.y, d.x);
        let mut s = 0.0;
        for p in pts.iter().step_by(stride.max(1)) {
            let q = Vector2::new(p.x as f64, p.y as f64);
            let off = (q - g).dot(&n);
            // A point on the plane is its own reflection and proves nothing.
            if off.abs() < self.tol_m {
                continue;
            }
            let r = q - n * (2.0 * off);
            s += self.violation(&Vector3::new(r.x, r.y, p.z as f64));
        }
        s
    }

    /// Best plane direction (unsigned, angle in [start, start + steps * step)) by
    /// violations (scaled to all points) minus `bonus(d)`; returns it and its cost.
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &self,
        pts: &[Pt],
        g: Vector2<f64>,
        start: f64,
        step: f64,
        steps: usize,
        sample: usize,
        bonus: impl Fn(Vector2<f64>) -> f64,
    ) -> (Vector2<f64>, f64) {
        let stride = (pts.len() / sample.max(1)).max(1);
        let mut best = (Vector2::x(), f64::INFINITY);
        for i in 0..steps {
            let th = start + i as f64 * step;
            let d = Vector2::new(th.cos(), th.sin());
            let cost = self.score(pts, stride, g, d) * stride as f64 - bonus(d);
            if cost < best.1 {
                best = (d, cost);
            }
        }
        best
    }
}
