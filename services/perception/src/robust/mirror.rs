//! The drill's mirror plane to a fraction of a degree, by agreement.
//!
//! [`super::symmetry`] finds the plane roughly from free space alone: reflections that land
//! where the camera sees through. Near the right plane that test goes flat (a wrong plane
//! by a degree or two still sends most reflections behind the drill), but the reflections
//! that land on the *visible* mirror image of their point pin it down: seen off the side, a
//! drill shows the front and top of both halves, and a reflection 10 cm from the grip
//! moves 3.5 mm per degree. So the plane (angle and lateral offset) is the one whose
//! reflections most often land on the observed surface, less those that land in free
//! space.
//!
//! The section and ridge fits lean with the visible half of a body that is not quite round
//! (1-7° seen obliquely on the mesh drills); this fit leans much less, the other way (toward
//! the line of sight, up to 3° where only end faces agree), and it is strongest exactly
//! there. Seen from the side, most reflections land on the hidden far side and it has
//! little to say: the caller weighs it by its number of agreeing reflections and the view,
//! and never gives it the whole say (`MAX_MIRROR_WEIGHT` in `standing.rs`).

use nalgebra::Vector2;

use super::PlanePt;
use super::symmetry::{FreeSpace, Sample};
use super::tuning::{MAX_HALF_WIDTH_M, SELF_MIRROR_M};

/// Result of [`fit_plane`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct MirrorFit {
    /// Direction of the plane (the input's sign).
    pub dir: Vector2<f64>,
    /// Lateral shift of the plane from the input point, along the input's normal.
    pub offset_m: f64,
    /// Reflections that landed on the observed surface (scaled to all points).
    pub hits: usize,
    /// Agreement: hits (each up to 1) less reflections into free space.
    pub score: f64,
}

/// The steps of a [`fit_plane`] search, coarse to fine: (half range and step of the angle
/// in degrees, of the offset in metres, every how many sample points). Each grid is
/// centred on the best of the one before.
pub(crate) type Grids = [(f64, f64, f64, f64, usize)];

/// Within ±7.5° and ±6 mm of the input. The first grid on a quarter of the sample finds the
/// peak, about a millimetre wide in offset and a few degrees in angle; the second, on all
/// of it, places it. A wider tolerance would not widen the peak but bias it (reflections
/// just behind the visible surface would count as on it).
pub(crate) const NEAR: &Grids = &[(7.5, 1.5, 0.006, 0.001, 4), (1.0, 0.5, 0.001, 0.0005, 1)];

/// Within ±51°: every 3° and 2 mm on an eighth of the sample, then narrowing to the steps
/// of [`NEAR`]. For when no plane agrees near the candidate lines; about as costly as one
/// near search more.
pub(crate) const WIDE: &Grids = &[
    (51.0, 3.0, 0.006, 0.002, 8),
    (3.0, 1.5, 0.002, 0.001, 4),
    (1.0, 0.5, 0.001, 0.0005, 1),
];

/// At most this many points take part in a mirror fit.
const SAMPLE: usize = 512;

/// The mirror plane near the vertical plane through `g` (plane coordinates) along `d`,
/// searched over `grids`; `tau_m` is how near the observed surface a reflection must land
/// to agree. `d`'s sign is kept.
pub(crate) fn fit_plane(
    fs: &FreeSpace,
    pts: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    tau_m: f64,
    grids: &Grids,
) -> MirrorFit {
    let full = Sample::new(fs, pts, pts.len().div_ceil(SAMPLE));
    // Offsets are along the first direction's normal, so that the grids share them.
    let n0 = Vector2::new(-d.y, d.x);
    let mut best = MirrorFit {
        dir: d,
        offset_m: 0.0,
        hits: 0,
        score: f64::NEG_INFINITY,
    };
    for &(half_deg, step_deg, half_m, step_m, every) in grids {
        let centre = best;
        let a0 = centre.dir.y.atan2(centre.dir.x);
        let na = (half_deg / step_deg).round() as i32;
        let no = (half_m / step_m).round() as i32;
        // Every `every`-th point of the sample, itself a sample: contiguous for `reflect`.
        let sparse;
        let sample = if every <= 1 {
            &full
        } else {
            sparse = Sample::new(fs, pts, every * full.stride);
            &sparse
        };
        let scale = sample.stride as f64;
        best.score = f64::NEG_INFINITY;
        for i in -na..=na {
            let th = a0 + (i as f64 * step_deg).to_radians();
            let dir = Vector2::new(th.cos(), th.sin());
            for j in -no..=no {
                let offset_m = centre.offset_m + j as f64 * step_m;
                let (score, hits) = agreement(sample, fs, g + n0 * offset_m, dir, tau_m);
                if score * scale > best.score {
                    best = MirrorFit {
                        dir,
                        offset_m,
                        hits: (hits as f64 * scale) as usize,
                        score: score * scale,
                    };
                }
            }
        }
    }
    best
}

/// Agreement of the points of `sample` with the vertical plane through `c`
/// along `d`: reflections that land within `tau_m` of the observed surface score up to 1,
/// those in space the camera sees through -1, those hidden behind a surface nothing.
/// Also returns how many agreed.
fn agreement(
    sample: &Sample,
    fs: &FreeSpace,
    c: Vector2<f64>,
    d: Vector2<f64>,
    tau_m: f64,
) -> (f64, usize) {
    let depth_scale = fs.k.depth_scale_m as f32;
    let tau = tau_m as f32;
    let (inv_tau2, free) = (1.0 / (tau * tau), tau + fs.tol_m as f32);
    let (mut score, mut hits) = (0.0f32, 0usize);
    let off = SELF_MIRROR_M..=MAX_HALF_WIDTH_M;
    sample.reflect(fs, c, d, off, |z, raw| {
        if raw == 0 {
            return;
        }
        let res = raw as f32 * depth_scale - z;
        if res.abs() <= tau {
            score += 1.0 - res * res * inv_tau2;
            hits += 1;
        } else if res > free {
            score -= 1.0;
        }
    });
    (score as f64, hits)
}
