//! Clutter standing against the drill: the floor grid of [`super::segment`] joins every
//! object whose footprint touches the drill's, so a can beside the battery or a box in
//! front of it widens the drill's profile until no grip band stands out. In the space
//! above the support, most such neighbours are still apart from the drill (a can's top is
//! below the body that overhangs it; a prop set 5 mm off the battery leaves a gap a voxel
//! grid sees). The drill's component is split into its 3-D connected pieces; the piece
//! the middle of the box sees most is the drill, pieces lifted off the floor near it (a
//! chuck face seen end-on, the body above a hidden grip) stay with it, and the other
//! pieces standing on the floor are the clutter and go.
//!
//! Seen from above, the body often hides the grip and is a piece of its own, lifted: the
//! middle of the box sees it most. Where the part fit refused the component, the piece on
//! the floor most of whose points lie under the body's footprint is then taken for the
//! battery and kept with it (development household seeds 0-1, labelled boxes: 753 -> 777
//! of 999 posed, 7 confident gross poses either way). Where a fit held, nothing is split
//! then: on random seeds 0-9 that moved held poses and reversed one.
//!
//! [`super::estimate`] tries it where the part fit refused the whole component, and where a
//! standing fit held but the pieces that would go hold at least `TOUCH_MIN_SHARE` of the
//! points (the grip centre pulled toward the clutter; the specks beside any drill stay).
//! A lying fit is never split: a drill whose own visible surface breaks into pieces on
//! the floor (its battery and body with the grip hidden) keeps its first reading.

use super::PlanePt;
use super::pieces::Pieces;

const NONE: u32 = u32::MAX;

/// Reused voxel storage.
#[derive(Debug)]
pub(crate) struct TouchSplit {
    /// Per voxel: `NONE` if empty, else its component label (`OCCUPIED` before labelling).
    voxels: Vec<u32>,
    /// Voxels along lateral, forward, height.
    dims: [usize; 3],
    voxel_of: Vec<u32>,
    stack: Vec<u32>,
    pieces: Pieces,
    /// Per piece: its points under a lifted body's footprint ([`Self::foot_under`]).
    under: Vec<u32>,
}

/// What [`TouchSplit::split`] took off the drill's component.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Removed {
    /// Nothing: one piece, too small a share apart, or a lifted drill piece with nothing
    /// under it (or not allowed to keep it).
    Nothing,
    /// The pieces standing on the floor apart from the drill's.
    Apart,
    /// The pieces around a lifted body, the one under it kept as its battery.
    AroundLiftedBody,
}

impl Removed {
    /// Whether any point went.
    pub fn any(self) -> bool {
        self != Removed::Nothing
    }
}

const OCCUPIED: u32 = u32::MAX - 1;
/// A grid past this (2 MB; 80 x 80 x 80 voxels, 40 cm each way at 5 mm) is not a drill's
/// component: no split.
const MAX_VOXELS: usize = 1 << 19;

/// What the split needs to know of the grid.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SplitParams {
    /// Voxel side, metres.
    pub cell_m: f32,
    /// A piece whose lowest point is above this is lifted off the floor.
    pub floating_m: f32,
    /// Lifted pieces within this many cells of the drill's piece join it.
    pub merge_cells: i32,
    /// Nothing is removed unless the pieces that go hold at least this share of the points.
    pub min_share: f32,
    /// Whether a drill's piece lifted off the floor (its body, the grip hidden under it)
    /// keeps the piece under it ([`TouchSplit::foot_under`]) and drops the rest; otherwise
    /// nothing is split then.
    pub lifted_body: bool,
}

impl TouchSplit {
    /// Storage for up to `max_points` points, reserved once: the fallback allocates nothing.
    pub fn new(max_points: usize) -> Self {
        Self {
            voxels: Vec::with_capacity(MAX_VOXELS),
            dims: [0; 3],
            voxel_of: Vec::with_capacity(max_points),
            stack: Vec::with_capacity(max_points),
            pieces: Pieces::with_capacity(max_points),
            under: Vec::with_capacity(max_points),
        }
    }

    /// Keeps in `points` only the drill's piece and the lifted pieces near it; `central[i]`
    /// says whether point i's pixel is in the middle of the box. Returns what was removed.
    /// Where the drill's piece does not reach the floor (the grip's foot hidden: what stands
    /// on the floor may be the drill's own), `points` are left as they were, unless
    /// `lifted_body` and a piece on the floor lies under it: that piece stays too.
    pub fn split(
        &mut self,
        points: &mut Vec<PlanePt>,
        central: &[bool],
        p: &SplitParams,
    ) -> Removed {
        // The grid spans the points' bounds (a standing drill: ~60 x 60 x 50 voxels).
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for q in points.iter() {
            for a in 0..3 {
                lo[a] = lo[a].min(q[a]);
                hi[a] = hi[a].max(q[a]);
            }
        }
        // One empty voxel of padding on every side: the flood fill needs no bounds checks.
        let dim = |a: usize| ((hi[a] - lo[a]) / p.cell_m) as usize + 3;
        let dims = [dim(0), dim(1), dim(2)];
        if points.is_empty() || dims.iter().product::<usize>() > MAX_VOXELS {
            return Removed::Nothing;
        }
        self.dims = dims;
        self.voxels.clear();
        self.voxels.resize(dims[0] * dims[1] * dims[2], NONE);
        self.voxel_of.clear();
        for q in points.iter() {
            // Non-negative by construction: truncation is `floor`.
            let g = |a: usize| (((q[a] - lo[a]) / p.cell_m) as usize).min(dims[a] - 3) + 1;
            let v = (g(2) * dims[1] + g(1)) * dims[0] + g(0);
            self.voxels[v] = OCCUPIED;
            self.voxel_of.push(v as u32);
        }
        let n = self.label();
        if n < 2 {
            return Removed::Nothing;
        }
        self.pieces.reset(n);
        for ((&v, &c), q) in self.voxel_of.iter().zip(central).zip(points.iter()) {
            let (x, y) = self.cell_xy(v);
            self.pieces
                .add(self.voxels[v as usize] as usize, c, q.z, x, y);
        }
        let Some(best) = self.pieces.best() else {
            return Removed::Nothing;
        };
        let foot = if self.pieces.low(best) <= p.floating_m {
            None
        } else if p.lifted_body
            && let Some(f) = self.foot_under(best, p.floating_m)
        {
            Some(f)
        } else {
            return Removed::Nothing;
        };
        let gone = self
            .pieces
            .keep_around(best, foot, p.floating_m, p.merge_cells);
        let before = points.len();
        if gone == 0 || (gone as f32) < p.min_share * before as f32 {
            return Removed::Nothing;
        }
        let mut k = 0;
        for i in 0..before {
            let v = self.voxel_of[i];
            if self.pieces.kept(self.voxels[v as usize] as usize) {
                points[k] = points[i];
                k += 1;
            }
        }
        points.truncate(k);
        match (k < before, foot) {
            (false, _) => Removed::Nothing,
            (true, None) => Removed::Apart,
            (true, Some(_)) => Removed::AroundLiftedBody,
        }
    }

    /// Footprint cell (lateral, forward) of voxel `v`.
    #[inline]
    fn cell_xy(&self, v: u32) -> (i32, i32) {
        let (v, [gx, gy, _]) = (v as usize, self.dims);
        ((v % gx) as i32, (v / gx % gy) as i32)
    }

    /// The drill's body seen lifted (`best` lowest above `floating_m`: the grip hidden under
    /// it): the piece standing on the floor under it is its battery, the one with the
    /// most points under the body's footprint (at least half of its own).
    fn foot_under(&mut self, best: usize, floating_m: f32) -> Option<usize> {
        let e = self.pieces.extent(best);
        let n = self.pieces.len();
        self.under.clear();
        self.under.resize(n, 0);
        for &v in &self.voxel_of {
            let (x, y) = self.cell_xy(v);
            if x >= e[0] && x <= e[2] && y >= e[1] && y <= e[3] {
                self.under[self.voxels[v as usize] as usize] += 1;
            }
        }
        let (pieces, under) = (&self.pieces, &self.under);
        (0..n)
            .filter(|&l| l != best && pieces.low(l) <= floating_m)
            .filter(|&l| 2 * under[l] as usize >= pieces.size(l))
            .max_by_key(|&l| under[l])
    }

    /// Flood fill over occupied 26-neighbours, started from the occupied voxels only (the
    /// grid is mostly empty); returns the number of components.
    fn label(&mut self) -> usize {
        let [gx, gy, _] = self.dims.map(|d| d as isize);
        let mut steps = [0isize; 26];
        let mut k = 0;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if (dx, dy, dz) != (0, 0, 0) {
                        steps[k] = (dz * gy + dy) * gx + dx;
                        k += 1;
                    }
                }
            }
        }
        let mut next = 0u32;
        for i in 0..self.voxel_of.len() {
            let start = self.voxel_of[i] as usize;
            if self.voxels[start] != OCCUPIED {
                continue;
            }
            self.voxels[start] = next;
            self.stack.clear();
            self.stack.push(start as u32);
            while let Some(v) = self.stack.pop() {
                for s in steps {
                    // In the grid: occupied voxels are never on its padded border.
                    let ni = (v as isize + s) as usize;
                    if self.voxels[ni] == OCCUPIED {
                        self.voxels[ni] = next;
                        self.stack.push(ni as u32);
                    }
                }
            }
            next += 1;
        }
        next as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SplitParams {
        SplitParams {
            cell_m: 0.015,
            floating_m: 0.05,
            merge_cells: 6,
            min_share: 0.0,
            lifted_body: true,
        }
    }

    /// A column (the drill) from the floor to 25 cm, a can 3.5 cm beside it to 10 cm (its
    /// footprint cells touch the column's on a 1.5 cm grid once noise spreads them), and
    /// a piece lifted 12 cm off the floor 4 cm in front (a chuck face).
    fn scene() -> (Vec<PlanePt>, Vec<bool>) {
        let (mut pts, mut central) = (Vec::new(), Vec::new());
        for k in 0..50 {
            let z = 0.005 * k as f32;
            for i in 0..4 {
                pts.push(PlanePt::new(0.01 * i as f32, 1.0, z));
                central.push(true);
            }
            if z < 0.10 {
                for i in 0..4 {
                    pts.push(PlanePt::new(0.065 + 0.01 * i as f32, 1.0, z));
                    central.push(false);
                }
            }
            if (0.12..0.16).contains(&z) {
                pts.push(PlanePt::new(0.01, 0.955, z));
                central.push(true);
            }
        }
        (pts, central)
    }

    #[test]
    fn removes_a_touching_can_and_keeps_a_lifted_piece() {
        let (mut pts, central) = scene();
        let lifted = pts.iter().filter(|p| p.y < 0.99).count();
        assert!(
            TouchSplit::new(1000)
                .split(&mut pts, &central, &params())
                .any()
        );
        assert!(pts.iter().all(|p| p.x < 0.04), "the can is gone");
        assert_eq!(pts.iter().filter(|p| p.y < 0.99).count(), lifted);
        assert_eq!(pts.len(), 200 + lifted);
    }

    #[test]
    fn keeps_everything_when_the_drill_piece_is_lifted() {
        let (pts, mut central) = scene();
        // Only the lifted piece in the middle of the box.
        for (c, p) in central.iter_mut().zip(&pts) {
            *c = p.y < 0.99;
        }
        let mut kept = pts.clone();
        assert!(
            !TouchSplit::new(1000)
                .split(&mut kept, &central, &params())
                .any()
        );
        assert_eq!(kept, pts);
    }

    /// Seen from above, the body (in the middle of the box) hides the grip: it is a piece
    /// of its own, lifted 15 cm, over the battery; a can stands on the floor beside both.
    #[test]
    fn a_lifted_body_keeps_the_battery_under_it_and_drops_the_can() {
        let (mut pts, mut central) = (Vec::new(), Vec::new());
        let mut put = |x: f32, z: f32, c: bool| {
            pts.push(PlanePt::new(x, 1.0, z));
            central.push(c);
        };
        for k in 0..16 {
            let z = 0.005 * k as f32;
            for i in 0..4 {
                put(0.01 * i as f32, z, false); // battery
                put(0.20 + 0.01 * i as f32, z, false); // can
            }
        }
        for k in 0..10 {
            for i in 0..14 {
                put(-0.02 + 0.01 * i as f32, 0.15 + 0.005 * k as f32, true); // body
            }
        }
        let can = pts.iter().filter(|p| p.x >= 0.15).count();
        let before = pts.len();
        assert!(
            TouchSplit::new(1000)
                .split(&mut pts, &central, &params())
                .any()
        );
        assert!(pts.iter().all(|p| p.x < 0.15), "the can is gone");
        assert_eq!(pts.len(), before - can, "battery and body stay");
    }

    #[test]
    fn keeps_everything_when_what_would_go_is_too_small_a_share() {
        let (pts, central) = scene();
        let can = pts.iter().filter(|p| p.x >= 0.04).count();
        let share = can as f32 / pts.len() as f32;
        let mut kept = pts.clone();
        let p = SplitParams {
            min_share: share + 0.01,
            ..params()
        };
        assert!(!TouchSplit::new(1000).split(&mut kept, &central, &p).any());
        assert_eq!(kept, pts);
        let p = SplitParams {
            min_share: share - 0.01,
            ..params()
        };
        assert!(TouchSplit::new(1000).split(&mut kept, &central, &p).any());
        assert_eq!(kept.len(), pts.len() - can);
    }
}
