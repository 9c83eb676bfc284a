//! A lying drill seen from low, split on the floor grid: the part in front (battery or
//! body) hides the grip's foot and the other part's, so what is seen of them stands apart
//! from it. When the drill is not found in the part kept alone, the pieces lifted off the
//! floor beside it are joined, and the fit on them is kept only where they are placed as a
//! hidden part would be.

use nalgebra::{Vector2, Vector3};

use super::PlanePt;
use super::profile::CoreSearch;
use super::tuning::{
    GRIP_BETWEEN, GRIP_MIN_POINTS, GRIP_NEAR_M, GRIP_RADIUS_M, JOIN_ALONG_MAX, JOIN_MIN_FRAC,
    LYING_CORE, MAX_LYING_SPAN_M,
};
use crate::{EstimateError, Refusal};

/// What [`fit_lying`] works with: the objects before the component was chosen (joined
/// pieces are gathered there), their flags, the grid and settings.
pub(super) struct LyingJoin<'a> {
    pub all: &'a mut Vec<PlanePt>,
    pub flags: &'a mut Vec<bool>,
    pub segmenter: &'a mut super::segment::Segmenter,
    pub slice_m: f32,
    pub jump_m: f32,
    pub cell_m: f32,
    pub foot_m: f32,
    pub merge_cells: i32,
    /// The chuck's length along the body (`RobustConfig::chuck_length_m`).
    pub chuck_length_m: f64,
}

/// The lying fit on the drill's component `pts`, or, where that fails, on it joined with
/// the pieces beside it, or, last, as two strips with the grip hidden between them
/// ([`super::lying_gap`]); also the number of points used.
pub(super) fn fit_lying(
    pts: &[PlanePt],
    j: &mut LyingJoin,
    b: &mut super::standing::StandingBuffers,
    cam: &super::axis::CameraGeometry,
) -> Result<(super::PartFit, usize), EstimateError> {
    let (slice_m, jump_m, chuck_m) = (j.slice_m, j.jump_m, j.chuck_length_m);
    // The lying fit on some points, its grip checked against their footprint.
    let mut fit_on = |pts: &[PlanePt], core: CoreSearch| {
        super::lying::fit(
            pts,
            core,
            slice_m,
            jump_m,
            &mut b.profile,
            &mut b.body,
            cam,
            chuck_m,
        )
        .and_then(|f| super::check_footprint(pts, &f.grip).map(|_| f))
    };
    let first = fit_on(pts, LYING_CORE);
    let e = match first {
        Ok(f) => return Ok((f, pts.len())),
        Err(e) => e,
    };
    // Seen from low the battery (or the body) in front hides the grip's foot, and what is
    // seen of the rest stands apart on the floor grid: join the pieces lifted off the floor
    // next to the part kept.
    flag_subsequence(j.all, pts, j.flags);
    let n = pts.len().max(1) as f32;
    let seed = pts
        .iter()
        .fold([0.0f32; 2], |a, p| [a[0] + p.x, a[1] + p.y]);
    let seed = [seed[0] / n, seed[1] / n];
    j.segmenter
        .keep_drill(j.all, j.flags, seed, j.cell_m, j.foot_m, j.merge_cells);
    let joined = &j.all;
    let grew = joined.len() > pts.len() && drill_sized(joined);
    let mut e = e;
    if grew {
        let f = fit_on(joined, CoreSearch::DEFAULT);
        match f {
            Ok(f)
                if joined_behind_across(pts, joined, &f.axis)
                    && grip_on_joined(pts, joined, &f.grip)
                    && grip_between(pts, joined, &f.grip) =>
            {
                let f = super::PartFit {
                    path: crate::FitPath::LyingJoined,
                    ..f
                };
                return Ok((f, joined.len()));
            }
            Ok(_) => {
                e = e.then(EstimateError::PartsNotSeparable {
                    rule: Refusal::JoinedPiecesMisplaced,
                })
            }
            Err(joined_e) => e = e.then(joined_e),
        }
    }
    // Last, the grip hidden altogether: two strips with a gap between them.
    let cloud: &[PlanePt] = if grew { joined } else { pts };
    super::lying_gap::fit(
        cloud,
        slice_m,
        &mut b.profile,
        &mut b.body,
        &mut b.spans,
        cam,
        chuck_m,
    )
    .map(|f| (f, cloud.len()))
    .map_err(|gap| e.then(gap))
}

/// Sets `flags[i]` where `all[i]` is one of `sub`, an order-kept subsequence of `all`.
pub(super) fn flag_subsequence(all: &[PlanePt], sub: &[PlanePt], flags: &mut Vec<bool>) {
    flags.clear();
    let mut k = 0;
    for p in all {
        let hit = k < sub.len() && sub[k] == *p;
        k += hit as usize;
        flags.push(hit);
    }
}

/// Centroids (floor plane) of `kept` and of the pieces `joined` adds to it; `None` where
/// the pieces add fewer than `JOIN_MIN_FRAC` of the kept points.
fn centroids(kept: &[PlanePt], joined: &[PlanePt]) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let sum = |v: &[PlanePt]| {
        v.iter()
            .fold(Vector3::<f64>::zeros(), |a, p| a + p.cast::<f64>())
    };
    let (n0, n1) = (kept.len() as f64, joined.len() as f64);
    if n0 == 0.0 || n1 - n0 < JOIN_MIN_FRAC * n0 {
        return None;
    }
    let (s0, s1) = (sum(kept), sum(joined));
    Some(((s0 / n0).xy(), ((s1 - s0) / (n1 - n0)).xy()))
}

/// Whether the pieces joined to `kept` are what a hidden part shows: a tenth of its points
/// or more, farther from the camera (their foot hidden behind the kept part) and across the
/// chuck `axis` from it, as body and battery are; a piece ahead or behind along the axis,
/// or in front, means the parts were misread or another object was joined.
pub(super) fn joined_behind_across(
    kept: &[PlanePt],
    joined: &[PlanePt],
    axis: &Vector3<f64>,
) -> bool {
    let Some((c0, added)) = centroids(kept, joined) else {
        return false;
    };
    let delta = added - c0;
    added.norm() > c0.norm() && delta.dot(&axis.xy()).abs() < JOIN_ALONG_MAX * delta.norm()
}

/// Whether the grip centre `g` lies between the kept part and the joined pieces: the grip
/// joins battery and body, so it sits part of the way from the kept part's centroid to the
/// pieces' (which hold the grip and the other part). Where it is at or beyond the pieces'
/// centroid the band was read on the far part (simulated: 0.42-0.79 when within 3 cm of
/// the truth, 0.80-1.07 when 3-7 cm off or reversed).
pub(super) fn grip_between(kept: &[PlanePt], joined: &[PlanePt], g: &Vector3<f64>) -> bool {
    let Some((c0, added)) = centroids(kept, joined) else {
        return false;
    };
    let delta = added - c0;
    let frac = (g.xy() - c0).dot(&delta) / delta.norm_squared().max(1e-12);
    GRIP_BETWEEN.contains(&frac)
}

/// Whether the grip centre `g` lies under the joined pieces' visible grip: a point
/// within `GRIP_NEAR_M` of it horizontally, at least `GRIP_MIN_POINTS` within
/// `GRIP_RADIUS_M`, most of them from the joined pieces. The part kept alone showed no
/// grip, so the grip is what joining revealed; a centre in a void between the pieces, or
/// on the kept part, is a band read from the gap between them.
pub(super) fn grip_on_joined(kept: &[PlanePt], joined: &[PlanePt], g: &Vector3<f64>) -> bool {
    let g = g.cast::<f32>();
    let r2 = |p: &&PlanePt| (p.x - g.x).powi(2) + (p.y - g.y).powi(2);
    let near = joined.iter().map(|p| r2(&p)).fold(f32::INFINITY, f32::min);
    let within = |v: &[PlanePt]| v.iter().filter(|p| r2(p) < GRIP_RADIUS_M.powi(2)).count();
    let (all, on_kept) = (within(joined), within(kept));
    near.sqrt() <= GRIP_NEAR_M && all >= GRIP_MIN_POINTS && 2 * on_kept < all
}

/// Whether a joined cloud still fits within a drill's footprint (its diagonal under
/// `MAX_LYING_SPAN_M`): beyond that a neighbouring object was joined.
pub(super) fn drill_sized(pts: &[PlanePt]) -> bool {
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in pts {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    (hi[0] - lo[0]).hypot(hi[1] - lo[1]) < MAX_LYING_SPAN_M
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strip(x0: f32, y0: f32, n: usize) -> Vec<PlanePt> {
        (0..n)
            .map(|i| {
                PlanePt::new(
                    x0 + 0.004 * (i % 50) as f32,
                    y0 + 0.004 * (i / 50) as f32,
                    0.05,
                )
            })
            .collect()
    }

    #[test]
    fn joins_only_a_hidden_part_across_the_axis() {
        // Battery strip in front at 0.6 m, body strip 8 cm behind it, chuck along x.
        let kept = strip(0.0, 0.6, 500);
        let mut joined = kept.clone();
        joined.extend(strip(0.0, 0.68, 200));
        let x = Vector3::x();
        assert!(joined_behind_across(&kept, &joined, &x));
        // Along the axis instead, or in front, or too few: refused.
        assert!(!joined_behind_across(&kept, &joined, &Vector3::y()));
        let mut front = kept.clone();
        front.extend(strip(0.0, 0.52, 200));
        assert!(!joined_behind_across(&kept, &front, &x));
        let mut few = kept.clone();
        few.extend(strip(0.0, 0.68, 20));
        assert!(!joined_behind_across(&kept, &few, &x));
        assert!(drill_sized(&joined));
        // The grip on the joined strip, not on the kept one nor between them.
        assert!(grip_on_joined(
            &kept,
            &joined,
            &Vector3::new(0.05, 0.69, 0.04)
        ));
        assert!(!grip_on_joined(
            &kept,
            &joined,
            &Vector3::new(0.05, 0.62, 0.04)
        ));
        assert!(!grip_on_joined(
            &kept,
            &joined,
            &Vector3::new(0.05, 0.75, 0.04)
        ));
        assert!(!drill_sized(&[
            PlanePt::new(0.0, 0.0, 0.0),
            PlanePt::new(0.4, 0.2, 0.0)
        ]));
    }

    #[test]
    fn flags_the_kept_subsequence() {
        let all = strip(0.0, 0.6, 10);
        let sub = [all[2], all[5], all[6]];
        let mut flags = Vec::new();
        flag_subsequence(&all, &sub, &mut flags);
        let hit: Vec<usize> = (0..10).filter(|&i| flags[i]).collect();
        assert_eq!(hit, [2, 5, 6]);
    }
}
