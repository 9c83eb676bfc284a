//! Clutter against the drill that the voxel split ([`super::touching`]) cannot part, because
//! it touches the drill somewhere (a can behind the grip, its rim against the body), is
//! still apart from it at most heights: in a horizontal slice of the drill's component, a
//! gap of a few centimetres runs between the grip and the can. The component is cut into
//! slices; in each, the points are joined where they lie within [`SLICE_GAP_M`] of each
//! other, and only the group holding the point nearest the component's middle (its median
//! in the floor plane) stays.
//!
//! [`super::estimate`] tries it last, where every other fit refused at the part split:
//! it changes the cloud every later stage reads, and a side handle standing off the body is
//! cut away with the clutter.

use super::PlanePt;
use super::stats::median;
use super::tuning::{SLICE_GAP_HEIGHT_M, SLICE_GAP_M};

/// Reused storage: the points' order by slice and x, a union-find forest over it, and
/// scratch for the medians.
#[derive(Debug)]
pub(crate) struct SliceGaps {
    order: Vec<u32>,
    slice: Vec<i32>,
    parent: Vec<u32>,
    keep: Vec<bool>,
    scratch: Vec<f32>,
}

impl SliceGaps {
    /// Storage for up to `max_points` points, reserved once.
    pub fn new(max_points: usize) -> Self {
        Self {
            order: Vec::with_capacity(max_points),
            slice: Vec::with_capacity(max_points),
            parent: Vec::with_capacity(max_points),
            keep: Vec::with_capacity(max_points),
            scratch: Vec::with_capacity(max_points),
        }
    }

    /// Keeps in `points` the group of each slice nearest the middle; returns whether any
    /// point went.
    pub fn apart(&mut self, points: &mut Vec<PlanePt>) -> bool {
        let n = points.len();
        if n == 0 {
            return false;
        }
        let mid = |axis: usize, scratch: &mut Vec<f32>| {
            scratch.clear();
            scratch.extend(points.iter().map(|p| p[axis]));
            median(scratch)
        };
        let (mx, my) = (mid(0, &mut self.scratch), mid(1, &mut self.scratch));
        self.slice.clear();
        self.slice.extend(
            points
                .iter()
                .map(|p| (p.z / SLICE_GAP_HEIGHT_M).floor() as i32),
        );
        self.order.clear();
        self.order.extend(0..n as u32);
        let (slice, pts) = (&self.slice, &points[..]);
        self.order.sort_unstable_by(|&a, &b| {
            let (a, b) = (a as usize, b as usize);
            slice[a].cmp(&slice[b]).then(pts[a].x.total_cmp(&pts[b].x))
        });
        self.parent.clear();
        self.parent.extend(0..n as u32);
        self.keep.clear();
        self.keep.resize(n, false);
        let mut start = 0;
        while start < n {
            let s = self.slice[self.order[start] as usize];
            let end = (start..n)
                .find(|&k| self.slice[self.order[k] as usize] != s)
                .unwrap_or(n);
            self.keep_nearest_group(points, start..end, mx, my);
            start = end;
        }
        let before = points.len();
        let mut k = 0;
        for i in 0..before {
            if self.keep[i] {
                points[k] = points[i];
                k += 1;
            }
        }
        points.truncate(k);
        k < before
    }

    /// One slice (`run` of `order`, sorted by x): joins points within the gap of each
    /// other (a sweep along x), then marks the group of the point nearest (`mx`, `my`).
    fn keep_nearest_group(
        &mut self,
        points: &[PlanePt],
        run: std::ops::Range<usize>,
        mx: f32,
        my: f32,
    ) {
        for a in run.clone() {
            let pa = points[self.order[a] as usize];
            for b in a + 1..run.end {
                let pb = points[self.order[b] as usize];
                if pb.x - pa.x > SLICE_GAP_M {
                    break;
                }
                if (pb.y - pa.y).abs() <= SLICE_GAP_M {
                    self.union(a, b);
                }
            }
        }
        let d2 = |k: usize| {
            let p = points[self.order[k] as usize];
            (p.x - mx).powi(2) + (p.y - my).powi(2)
        };
        let Some(near) = run.clone().min_by(|&a, &b| d2(a).total_cmp(&d2(b))) else {
            return;
        };
        let root = self.find(near);
        for k in run {
            if self.find(k) == root {
                self.keep[self.order[k] as usize] = true;
            }
        }
    }

    /// Union-find over positions in `order`, with path halving.
    fn find(&mut self, mut k: usize) -> usize {
        while self.parent[k] as usize != k {
            let up = self.parent[self.parent[k] as usize];
            self.parent[k] = up;
            k = up as usize;
        }
        k
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb)] = ra.min(rb) as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A drill's column from the floor to 25 cm; a can 3.5 cm behind it from 5 to 15 cm,
    /// joined to the column by one point at 5 cm (so a voxel split would not part them).
    fn scene() -> Vec<PlanePt> {
        let mut pts = Vec::new();
        for k in 0..50 {
            let z = 0.0025 + 0.005 * k as f32;
            for i in 0..4 {
                pts.push(PlanePt::new(0.01 * i as f32, 1.0, z));
                pts.push(PlanePt::new(0.01 * i as f32, 1.015, z));
            }
            if (0.05..0.15).contains(&z) {
                for i in 0..4 {
                    pts.push(PlanePt::new(0.01 * i as f32, 1.05 + 0.005 * i as f32, z));
                }
            }
            if (0.05..0.055).contains(&z) {
                pts.push(PlanePt::new(0.015, 1.032, z));
            }
        }
        pts
    }

    #[test]
    fn a_can_behind_the_grip_goes_and_the_drill_stays() {
        let mut pts = scene();
        let bridged = |p: &PlanePt| (0.05..0.06).contains(&p.z);
        let kept = pts.iter().filter(|p| p.y < 1.02 || bridged(p)).count();
        assert!(SliceGaps::new(1000).apart(&mut pts));
        // In the slice of the bridge (5-6 cm) the can stays with the drill; above it, it goes.
        assert!(
            pts.iter().all(|p| p.y < 1.02 || bridged(p)),
            "the can is gone"
        );
        assert_eq!(pts.len(), kept);
    }

    #[test]
    fn a_drill_alone_keeps_every_point() {
        let mut pts: Vec<_> = scene().into_iter().filter(|p| p.y < 1.02).collect();
        let before = pts.clone();
        assert!(!SliceGaps::new(1000).apart(&mut pts));
        assert_eq!(pts, before);
    }
}
