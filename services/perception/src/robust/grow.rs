//! A detector's box that clips the drill, grown to the object it cuts through.
//!
//! On real frames the detector's box is often shifted or partial: it boxes a lying drill's
//! motor and chuck alone, or sits high on a standing drill with its battery cut off. Every
//! fit then sees a piece of a drill and refuses. The object is still there in the depth
//! image: this follows it from the middle of the box across the box's edges, over samples
//! that stand on the support plane and are depth-continuous with their neighbours, and
//! moves out each edge the object crosses, by at most `GROW_WINDOW_FRAC` of the box.
//! [`super::estimate`] runs it only where a fit on the box as given refused, so no pose
//! made on the box as given changes.

use super::BoxMiddle;
use super::tuning::{GROW_JUMP_MIN_M, GROW_MIN_BEYOND, GROW_WINDOW_FRAC, GROW_WINDOW_SAMPLES};
use crate::DepthImage;
use crate::RobustConfig;
use crate::cloud::{Deprojector, PixelRect, stride_for};
use crate::frame::PlaneBasis;

/// Reused storage of the search.
#[derive(Debug)]
pub(crate) struct Grower {
    /// Depth (metres) of each grid sample standing on the plane, 0 for any other.
    z_m: Vec<f32>,
    seen: Vec<bool>,
    queue: Vec<u32>,
}

impl Grower {
    pub fn new(capacity: usize) -> Self {
        Self {
            z_m: Vec::with_capacity(capacity),
            seen: Vec::with_capacity(capacity),
            queue: Vec::with_capacity(capacity),
        }
    }

    /// `rect` with each edge that the object in its middle crosses moved out to the
    /// object's extent there, or `None` where the object stays inside the box, none stands
    /// in its middle, or it runs on to the edge of the search (clutter, a wall): then
    /// nothing says where it ends.
    pub fn grown(
        &mut self,
        cfg: &RobustConfig,
        depth: &DepthImage,
        rect: &PixelRect,
        basis: &PlaneBasis,
    ) -> Option<PixelRect> {
        let k = depth.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let du = (rect.width() as f64 * GROW_WINDOW_FRAC) as usize;
        let dv = (rect.height() as f64 * GROW_WINDOW_FRAC) as usize;
        let win = PixelRect {
            u0: rect.u0.saturating_sub(du),
            v0: rect.v0.saturating_sub(dv),
            u1: (rect.u1 + du).min(w),
            v1: (rect.v1 + dv).min(h),
        };
        let s = stride_for(win.area(), GROW_WINDOW_SAMPLES);
        let (gw, gh) = (win.width().div_ceil(s), win.height().div_ceil(s));
        let pixel = |i: usize| (win.u0 + (i % gw) * s, win.v0 + (i / gw) * s);

        let dp = Deprojector::new(k);
        self.z_m.clear();
        for gv in 0..gh {
            let v = win.v0 + gv * s;
            let row = &depth.depth[v * w..(v + 1) * w];
            self.z_m.extend((0..gw).map(|gu| {
                let u = win.u0 + gu * s;
                let raw = row[u];
                if raw == 0 {
                    return 0.0;
                }
                let p = dp.point(u, v, raw);
                let z = p.z as f64;
                let height_m = basis.coords(&p.cast::<f64>()).z;
                let margin_m = cfg.min_height_m + cfg.min_height_per_m2 * z * z;
                if height_m > margin_m && height_m < cfg.max_height_m {
                    p.z
                } else {
                    0.0
                }
            }));
        }

        // Seeds: what stands on the plane in the middle of the box, as the fits' seed.
        let middle = BoxMiddle::of(rect);
        self.seen.clear();
        self.seen.resize(self.z_m.len(), false);
        self.queue.clear();
        for i in 0..self.z_m.len() {
            let (u, v) = pixel(i);
            if middle.in_column(u) && middle.in_row(v) && self.z_m[i] > 0.0 {
                self.seen[i] = true;
                self.queue.push(i as u32);
            }
        }
        if self.queue.is_empty() {
            return None;
        }

        // Across the box's edges, over samples within a depth step of each other: a
        // silhouette edge (the drill against what is behind it) parts them.
        let jump_rel = cfg.edge_jump_rel as f32;
        let mut head = 0;
        while head < self.queue.len() {
            let i = self.queue[head] as usize;
            head += 1;
            let z = self.z_m[i];
            let tol = (jump_rel * z).max(GROW_JUMP_MIN_M);
            let (gu, gv) = (i % gw, i / gw);
            let neighbours = [
                (gu > 0).then(|| i - 1),
                (gu + 1 < gw).then(|| i + 1),
                (gv > 0).then(|| i - gw),
                (gv + 1 < gh).then(|| i + gw),
            ];
            for n in neighbours.into_iter().flatten() {
                if !self.seen[n] && self.z_m[n] > 0.0 && (self.z_m[n] - z).abs() <= tol {
                    self.seen[n] = true;
                    self.queue.push(n as u32);
                }
            }
        }

        // The object's extent, and how many of its samples lie beyond each edge.
        let (mut lo_u, mut lo_v, mut hi_u, mut hi_v) = (usize::MAX, usize::MAX, 0, 0);
        let mut beyond = [0usize; 4];
        for &i in &self.queue {
            let (u, v) = pixel(i as usize);
            let (gu, gv) = (i as usize % gw, i as usize / gw);
            // Reaching the search's own edge (not the image's) it runs on past it.
            let at_window_edge = (gu == 0 && win.u0 > 0)
                || (gv == 0 && win.v0 > 0)
                || (gu + 1 == gw && win.u1 < w)
                || (gv + 1 == gh && win.v1 < h);
            if at_window_edge {
                return None;
            }
            (lo_u, lo_v, hi_u, hi_v) = (lo_u.min(u), lo_v.min(v), hi_u.max(u), hi_v.max(v));
            beyond[0] += (u < rect.u0) as usize;
            beyond[1] += (v < rect.v0) as usize;
            beyond[2] += (u >= rect.u1) as usize;
            beyond[3] += (v >= rect.v1) as usize;
        }
        let crosses = beyond.map(|n| n >= GROW_MIN_BEYOND);
        if !crosses.iter().any(|&c| c) {
            return None;
        }
        // One stride past the last sample seen: the object's edge lies between samples.
        Some(PixelRect {
            u0: if crosses[0] {
                lo_u.saturating_sub(s)
            } else {
                rect.u0
            },
            v0: if crosses[1] {
                lo_v.saturating_sub(s)
            } else {
                rect.v0
            },
            u1: if crosses[2] {
                (hi_u + s + 1).min(w)
            } else {
                rect.u1
            },
            v1: if crosses[3] {
                (hi_v + s + 1).min(h)
            } else {
                rect.v1
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use shared_types::CameraIntrinsics;

    /// Camera 0.5 m over a floor, looking level; a block 1.5 m ahead, 16 cm wide and 30
    /// cm tall, standing on the floor. Returns the depth and the block's pixel rectangle.
    fn scene(k: &CameraIntrinsics) -> (Vec<u16>, PixelRect) {
        let (h_m, z_m, half_w_m, top_m) = (0.5, 1.5, 0.08, 0.3);
        let (w, h) = (k.width as usize, k.height as usize);
        let mut d = vec![0u16; w * h];
        let u_of = |x: f64| (k.cx + x * k.fx / z_m) as usize;
        let v_of = |y: f64| (k.cy + y * k.fy / z_m) as usize;
        let block = PixelRect {
            u0: u_of(-half_w_m),
            u1: u_of(half_w_m),
            v0: v_of(h_m - top_m),
            v1: v_of(h_m),
        };
        for v in 0..h {
            for u in 0..w {
                let inside = (block.u0..block.u1).contains(&u) && (block.v0..block.v1).contains(&v);
                let z = if inside {
                    z_m
                } else if v as f64 > k.cy + 1.0 {
                    // The floor: the ray through (u, v) meets y = h_m.
                    h_m * k.fy / (v as f64 - k.cy)
                } else {
                    continue;
                };
                d[v * w + u] = (z / k.depth_scale_m) as u16;
            }
        }
        (d, block)
    }

    fn grown(rect: PixelRect) -> (Option<PixelRect>, PixelRect) {
        let k = CameraIntrinsics::default();
        let (d, block) = scene(&k);
        let depth = DepthImage {
            depth: &d,
            intrinsics: &k,
        };
        let basis = PlaneBasis::new(&Vector3::new(0.0, -1.0, 0.0), 0.5).unwrap();
        let mut g = Grower::new(2 * GROW_WINDOW_SAMPLES + 1024);
        let cfg = RobustConfig::default();
        (g.grown(&cfg, &depth, &rect, &basis), block)
    }

    #[test]
    fn a_box_over_the_top_of_an_object_grows_down_to_its_foot() {
        let k = CameraIntrinsics::default();
        let (_, block) = scene(&k);
        let top = PixelRect {
            v1: block.v0 + block.height() / 2,
            ..block
        };
        let (g, block) = grown(top);
        let g = g.expect("grown");
        // Only the cut edge moves, out to the foot: within a few rows of it (the lowest
        // centimetre is taken for the floor, the grid's stride rounds).
        assert_eq!((g.u0, g.v0, g.u1), (top.u0, top.v0, top.u1));
        assert!(g.v1.abs_diff(block.v1) <= 6, "{g:?} {block:?}");
    }

    #[test]
    fn a_box_around_the_whole_object_or_beside_it_stays_as_it_is() {
        let k = CameraIntrinsics::default();
        let (_, block) = scene(&k);
        let around = PixelRect {
            u0: block.u0 - 8,
            v0: block.v0 - 8,
            u1: block.u1 + 8,
            v1: block.v1 + 8,
        };
        assert_eq!(grown(around).0, None);
        // Over the floor beside it: nothing stands in its middle.
        let beside = PixelRect {
            u0: block.u1 + 40,
            u1: block.u1 + 120,
            ..around
        };
        assert_eq!(grown(beside).0, None);
    }
}
