//! Which connected pieces of a labelled cloud are the drill: shared by the floor grid
//! ([`super::segment`]) and the voxel split of clutter set against it ([`super::touching`]).
//!
//! The drill's piece is the one the middle of the box sees most (ties: the larger); pieces
//! lifted off the floor within a few cells of it (a chuck face seen end-on, the body above
//! a hidden grip) stay with it.

/// Per-piece statistics, storage reserved once.
#[derive(Debug)]
pub(crate) struct Pieces {
    votes: Vec<u32>,
    sizes: Vec<u32>,
    low: Vec<f32>,
    /// Footprint bounds in cells: x min, y min, x max, y max.
    extent: Vec<[i32; 4]>,
    keep: Vec<bool>,
}

impl Pieces {
    pub fn with_capacity(max_pieces: usize) -> Self {
        Self {
            votes: Vec::with_capacity(max_pieces),
            sizes: Vec::with_capacity(max_pieces),
            low: Vec::with_capacity(max_pieces),
            extent: Vec::with_capacity(max_pieces),
            keep: Vec::with_capacity(max_pieces),
        }
    }

    /// Empties the statistics of `n` pieces.
    pub fn reset(&mut self, n: usize) {
        self.votes.clear();
        self.votes.resize(n, 0);
        self.sizes.clear();
        self.sizes.resize(n, 0);
        self.low.clear();
        self.low.resize(n, f32::INFINITY);
        self.extent.clear();
        self.extent
            .resize(n, [i32::MAX, i32::MAX, i32::MIN, i32::MIN]);
        self.keep.clear();
        self.keep.resize(n, false);
    }

    /// A point of piece `l` at height `z` in footprint cell (`x`, `y`), in the middle of
    /// the box or not.
    #[inline]
    pub fn add(&mut self, l: usize, central: bool, z: f32, x: i32, y: i32) {
        self.sizes[l] += 1;
        self.votes[l] += central as u32;
        self.low[l] = self.low[l].min(z);
        let e = &mut self.extent[l];
        *e = [e[0].min(x), e[1].min(y), e[2].max(x), e[3].max(y)];
    }

    /// The drill's piece: most votes, then most points (`None` without pieces).
    pub fn best(&self) -> Option<usize> {
        (0..self.sizes.len()).max_by_key(|&l| (self.votes[l], self.sizes[l]))
    }

    /// Lowest point of piece `l`.
    pub fn low(&self, l: usize) -> f32 {
        self.low[l]
    }

    /// Marks `best`, `also` (if any) and the pieces lifted above `floating_m` within
    /// `merge_cells` of `best`'s footprint as kept; returns how many points the other
    /// pieces hold.
    pub fn keep_around(
        &mut self,
        best: usize,
        also: Option<usize>,
        floating_m: f32,
        merge_cells: i32,
    ) -> usize {
        let main = self.extent[best];
        let mut gone = 0;
        for l in 0..self.sizes.len() {
            let e = self.extent[l];
            let gap = (e[0] - main[2])
                .max(main[0] - e[2])
                .max(e[1] - main[3])
                .max(main[1] - e[3]);
            self.keep[l] =
                l == best || also == Some(l) || (self.low[l] > floating_m && gap <= merge_cells);
            if !self.keep[l] {
                gone += self.sizes[l] as usize;
            }
        }
        gone
    }

    /// Footprint bounds of piece `l` in cells: x min, y min, x max, y max.
    pub fn extent(&self, l: usize) -> [i32; 4] {
        self.extent[l]
    }

    /// Points in piece `l`.
    pub fn size(&self, l: usize) -> usize {
        self.sizes[l] as usize
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.sizes.len()
    }

    /// Whether piece `l` was kept by the last [`Self::keep_around`].
    #[inline]
    pub fn kept(&self, l: usize) -> bool {
        self.keep[l]
    }
}
