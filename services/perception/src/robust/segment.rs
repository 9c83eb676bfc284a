//! Isolating the drill: connected components of an occupancy grid in the support plane.
//!
//! Everything above the floor inside the box is projected onto the plane; objects whose
//! footprints do not touch are separate components. The projection of a connected surface
//! is connected, so the drill itself is never split (a 3-D grid would cut it at depth
//! jumps such as chuck face vs. body seen from the front). The drill is the component with
//! most points in the middle of the detector box.

use super::PlanePt;
use super::pieces::Pieces;

/// Grid side in cells (64 × 1.5 cm ≈ 1 m, far more than a drill).
pub(crate) const GRID: usize = 64;
const NONE: u32 = u32::MAX;

#[derive(Debug, Clone, Copy)]
struct Cell {
    count: u32,
    label: u32,
}

const EMPTY: Cell = Cell {
    count: 0,
    label: NONE,
};

/// Reused grid storage.
#[derive(Debug)]
pub(crate) struct Segmenter {
    cells: Vec<Cell>,
    stack: Vec<u32>,
    pieces: Pieces,
    cell_of: Vec<u32>,
    /// The middle-of-box flags of the points the last [`Self::keep_drill`] kept, in order.
    pub kept_central: Vec<bool>,
}

impl Segmenter {
    pub fn new(max_points: usize) -> Self {
        Self {
            cells: vec![EMPTY; GRID * GRID],
            stack: Vec::with_capacity(GRID * GRID),
            pieces: Pieces::with_capacity(GRID * GRID),
            cell_of: Vec::with_capacity(max_points),
            kept_central: Vec::with_capacity(max_points),
        }
    }

    /// Keeps in `points` (plane coordinates: lateral, forward, height) only the drill's
    /// component; `central[i]` says whether point i's pixel is in the middle of the box.
    /// `seed` is the (lateral, forward) the grid is centred on. Components whose lowest
    /// point is above `floating_m` and whose cells come within `merge_cells` of the
    /// chosen one are merged into it. Returns the number of components found.
    pub fn keep_drill(
        &mut self,
        points: &mut Vec<PlanePt>,
        central: &[bool],
        seed: [f32; 2],
        cell_m: f32,
        floating_m: f32,
        merge_cells: i32,
    ) -> usize {
        self.cells.fill(EMPTY);
        self.cell_of.clear();
        let half = (GRID / 2) as f32;
        for p in points.iter() {
            // Truncation equals `floor` on the range kept, without its library call.
            let gx = (p.x - seed[0]) / cell_m + half;
            let gy = (p.y - seed[1]) / cell_m + half;
            if gx < 0.0 || gy < 0.0 || gx >= GRID as f32 || gy >= GRID as f32 {
                self.cell_of.push(NONE);
                continue;
            }
            let c = gy as usize * GRID + gx as usize;
            let cell = &mut self.cells[c];
            cell.count += 1;
            self.cell_of.push(c as u32);
        }
        let n_labels = self.label_components();
        self.pieces.reset(n_labels);
        for ((&c, &ctr), p) in self.cell_of.iter().zip(central).zip(points.iter()) {
            if c != NONE {
                let l = self.cells[c as usize].label as usize;
                let (x, y) = ((c as usize % GRID) as i32, (c as usize / GRID) as i32);
                self.pieces.add(l, ctr, p.z, x, y);
            }
        }
        let Some(best) = self.pieces.best() else {
            points.clear();
            self.kept_central.clear();
            return 0;
        };
        self.pieces.keep_around(best, None, floating_m, merge_cells);
        let mut k = 0;
        self.kept_central.clear();
        for i in 0..points.len() {
            let c = self.cell_of[i];
            if c != NONE && self.pieces.kept(self.cells[c as usize].label as usize) {
                points[k] = points[i];
                self.kept_central.push(central[i]);
                k += 1;
            }
        }
        points.truncate(k);
        n_labels
    }

    /// Flood fill over occupied 8-neighbours.
    fn label_components(&mut self) -> usize {
        let mut next = 0u32;
        for start in 0..GRID * GRID {
            if self.cells[start].count == 0 || self.cells[start].label != NONE {
                continue;
            }
            self.cells[start].label = next;
            self.stack.clear();
            self.stack.push(start as u32);
            while let Some(c) = self.stack.pop() {
                let (cx, cy) = ((c as usize) % GRID, (c as usize) / GRID);
                for dy in -1i32..=1 {
                    for dx in -1i32..=1 {
                        let (nx, ny) = (cx as i32 + dx, cy as i32 + dy);
                        if (dx == 0 && dy == 0)
                            || nx < 0
                            || ny < 0
                            || nx >= GRID as i32
                            || ny >= GRID as i32
                        {
                            continue;
                        }
                        let ni = ny as usize * GRID + nx as usize;
                        let nb = &mut self.cells[ni];
                        if nb.count == 0 || nb.label != NONE {
                            continue;
                        }
                        nb.label = next;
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

    #[test]
    fn keeps_central_component() {
        let mut pts = Vec::new();
        let mut central = Vec::new();
        for i in 0..20 {
            for j in 0..5 {
                // drill-like blob around (0, 1)
                pts.push(PlanePt::new(i as f32 * 0.004, 1.0 + j as f32 * 0.004, 0.1));
                central.push(true);
                // distractor 20 cm to the right
                pts.push(PlanePt::new(0.2 + i as f32 * 0.004, 1.0, 0.05));
                central.push(false);
            }
        }
        let mut seg = Segmenter::new(1000);
        // a floating piece 6 cm in front of the drill (a chuck face seen head-on)
        for i in 0..5 {
            pts.push(PlanePt::new(0.03 + i as f32 * 0.004, 0.93, 0.2));
            central.push(true);
        }
        let n = seg.keep_drill(&mut pts, &central, [0.04, 1.0], 0.015, 0.05, 6);
        assert_eq!(n, 3);
        assert_eq!(pts.len(), 105);
        assert!(pts.iter().all(|p| p.x < 0.1));
    }
}
