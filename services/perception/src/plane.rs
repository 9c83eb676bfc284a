//! Support-plane estimation: RANSAC restricted to roughly upward normals, least-squares
//! refinement, and a preference for the lowest plane (a box top or the drill's own flank
//! is a plane too, but the drill stands on the one below everything).

use nalgebra::Vector3;
use rand::Rng;
use rand_pcg::Pcg32;

use crate::pca::pca3;

/// `normal · p + offset_m = 0`, unit normal toward the camera's side (up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Plane {
    pub normal: Vector3<f64>,
    pub offset_m: f64,
}

impl Plane {
    /// Signed height of `p` above the plane (positive on the camera's side).
    #[inline]
    pub fn height(&self, p: &Vector3<f32>) -> f64 {
        self.normal.dot(&p.cast::<f64>()) + self.offset_m
    }

    /// The plane through three points, oriented toward the camera (origin); `None` if
    /// degenerate or through the camera.
    fn through(a: &Vector3<f32>, b: &Vector3<f32>, c: &Vector3<f32>) -> Option<Self> {
        let (a, b, c) = (a.cast::<f64>(), b.cast::<f64>(), c.cast::<f64>());
        let n = (b - a).cross(&(c - a));
        let len = n.norm();
        // Also catches NaN from degenerate input.
        if len.is_nan() || len <= 1e-9 {
            return None;
        }
        Self::oriented(n / len, &a)
    }

    fn oriented(n: Vector3<f64>, on: &Vector3<f64>) -> Option<Self> {
        let d = -n.dot(on);
        if d.abs() < 1e-6 {
            return None;
        }
        let s = d.signum();
        Some(Self {
            normal: n * s,
            offset_m: d * s,
        })
    }
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct PlaneParams {
    pub iterations: usize,
    pub tol_m: f64,
    pub tol_per_m2: f64,
    /// cos of the largest allowed angle between the normal and the camera's up (-y).
    pub min_up_cos: f64,
}

impl PlaneParams {
    #[inline]
    fn tol(&self, p: &Vector3<f32>) -> f64 {
        let z = p.z as f64;
        self.tol_m + self.tol_per_m2 * z * z
    }
}

/// Result of [`fit_support_plane`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct SupportFit {
    pub plane: Plane,
    pub inliers: usize,
    /// Points clearly below the plane: should be ~0 for the real support.
    pub below: usize,
}

/// Finds the support plane among `points`; those in `floor_hint` are likely on it, and
/// every other hypothesis is drawn from them alone, for when the floor is a small part of
/// the rest (far away, with a low camera, most of the floor returns nothing).
/// `foot` are points where the object meets its support (the bottom of the box's middle
/// column): a plane they do not reach below is the one it stands on, however much lies
/// under it (a table, with the room's floor beyond its edge), and a plane they do not come
/// down to is below the support (that floor, seen beside and behind the object). Empty: no
/// such tests.
/// `mask` is scratch (one flag per point).
pub(crate) fn fit_support_plane(
    points: &[Vector3<f32>],
    floor_hint: std::ops::Range<usize>,
    foot: &[Vector3<f32>],
    params: &PlaneParams,
    rng: &mut Pcg32,
    mask: &mut Vec<bool>,
) -> Option<SupportFit> {
    mask.clear();
    mask.resize(points.len(), true);
    // Too few foot points to count on are no information (the tests below would always
    // say "not touching, not below").
    let foot = if foot.len() < FOOT_MIN { &[][..] } else { foot };
    let mut fit = ransac(points, mask, floor_hint.clone(), params, rng)?;
    // A plane with a lot of data under it is a box top or a flank: look below it, twice
    // at most (floor under a box under a drill is as deep as scenes get). `mask` holds the
    // points below the current plane throughout.
    fit.below = mark_below(points, &fit.plane, params, mask);
    for _ in 0..2 {
        if fit.below < 30 || fit.below * 6 < fit.inliers {
            break;
        }
        match ransac(points, mask, floor_hint.clone(), params, rng) {
            Some(lower) if lower.inliers >= 30 => {
                // Unless the object stands on this plane, and the one below is a table's
                // height down or out of its reach: a table, with the room's floor beyond
                // its edge.
                let on_table = !foot.is_empty()
                    && !reaches_below(foot, &fit.plane, params)
                    && (!touches(foot, &lower.plane, params)
                        || rise_m(foot, &fit.plane, &lower.plane) >= MIN_TABLE_RISE_M);
                if on_table {
                    break;
                }
                fit = lower;
                fit.below = mark_below(points, &fit.plane, params, mask);
            }
            _ => break,
        }
    }
    // The object floating high above the plane found: that is the floor beyond a table's
    // edge, and the table top the object stands on lies above it.
    if !foot.is_empty() && !touches(foot, &fit.plane, params) {
        for (p, m) in points.iter().zip(mask.iter_mut()) {
            *m = fit.plane.height(p) > 3.0 * params.tol(p);
        }
        if let Some(mut upper) = ransac(points, mask, floor_hint, params, rng)
            && upper.inliers >= 30
            && touches(foot, &upper.plane, params)
            && !reaches_below(foot, &upper.plane, params)
        {
            upper.below = mark_below(points, &upper.plane, params, mask);
            fit = upper;
        }
    }
    Some(fit)
}

/// How many of `points` lie on `plane` (within the inlier tolerance).
pub(crate) fn inliers_among(points: &[Vector3<f32>], plane: &Plane, params: &PlaneParams) -> usize {
    points
        .iter()
        .filter(|p| plane.height(p).abs() <= params.tol(p))
        .count()
}

/// Flags the points clearly below `plane` in `mask`; returns how many.
fn mark_below(
    points: &[Vector3<f32>],
    plane: &Plane,
    params: &PlaneParams,
    mask: &mut [bool],
) -> usize {
    let mut below = 0usize;
    for (p, m) in points.iter().zip(mask.iter_mut()) {
        *m = plane.height(p) < -3.0 * params.tol(p);
        below += *m as usize;
    }
    below
}

/// How far `upper` lies above `lower` where the object's foot is, metres.
fn rise_m(foot: &[Vector3<f32>], upper: &Plane, lower: &Plane) -> f64 {
    let sum: f64 = foot.iter().map(|p| lower.height(p) - upper.height(p)).sum();
    sum / foot.len().max(1) as f64
}

fn enough(n: usize, foot: &[Vector3<f32>]) -> bool {
    n >= FOOT_MIN.max(foot.len() / FOOT_DIV)
}

/// Whether the object's foot goes on below `plane` (it is not what the object stands on).
fn reaches_below(foot: &[Vector3<f32>], plane: &Plane, params: &PlaneParams) -> bool {
    let under = foot
        .iter()
        .filter(|p| plane.height(p) < -3.0 * params.tol(p))
        .count();
    enough(under, foot)
}

/// Whether the object's foot comes down to `plane` (its base, or the support around it).
fn touches(foot: &[Vector3<f32>], plane: &Plane, params: &PlaneParams) -> bool {
    let near = foot
        .iter()
        .filter(|p| plane.height(p).abs() < 3.0 * params.tol(p) + FOOT_TOUCH_M)
        .count();
    enough(near, foot)
}

/// The object's foot reaches below a plane when at least this many of its points, and 1 /
/// `FOOT_DIV` of them, lie clearly under it (a drill beside a box top: its lower part; a
/// drill on a table: none, or a few of the table's front face).
const FOOT_MIN: usize = 10;
const FOOT_DIV: usize = 20;
/// It touches a plane when as many lie within this of it (beyond the inlier tolerance):
/// its base, or the support seen beside it.
const FOOT_TOUCH_M: f64 = 0.03;
/// A table stands at least this high over the floor (a coffee table 0.3-0.45 m, a desk
/// 0.7-0.75 m); a box top beside a drill, or the drill's own flank, is lower.
const MIN_TABLE_RISE_M: f64 = 0.2;

/// Fewest active hinted points worth drawing hypotheses from alone.
const MIN_HINT: usize = 30;

/// Most points a RANSAC hypothesis is scored on (about 340 are picked: 120 hypotheses on
/// them cost what 80 did on 500).
const SCORE_SAMPLE: usize = 1024;

/// RANSAC over the points whose `mask` is set, then least-squares refinement.
fn ransac(
    points: &[Vector3<f32>],
    mask: &[bool],
    hint: std::ops::Range<usize>,
    params: &PlaneParams,
    rng: &mut Pcg32,
) -> Option<SupportFit> {
    let n = points.len();
    let active = mask.iter().filter(|m| **m).count();
    if active < 3 {
        return None;
    }
    // Score hypotheses on a sparse subset, gathered once (walking every point for each
    // hypothesis cost more than the scoring); refinement uses everything.
    let score_step = (active / 340).max(1);
    // One array per coordinate, in f64 as `Plane::height` computes: the scoring loop then
    // runs in SIMD lanes.
    let mut subset = [[0.0f64; SCORE_SAMPLE]; 4];
    let mut m = 0;
    for (p, _) in points
        .iter()
        .zip(mask)
        .filter(|(_, m)| **m)
        .step_by(score_step)
    {
        if m == SCORE_SAMPLE {
            break;
        }
        let q = p.cast::<f64>();
        (subset[0][m], subset[1][m], subset[2][m]) = (q.x, q.y, q.z);
        subset[3][m] = params.tol(p);
        m += 1;
    }
    let [xs, ys, zs, tols] = subset.each_ref().map(|a| &a[..m]);
    let mut best: Option<(Plane, usize)> = None;
    let hint = hint.start.min(n)..hint.end.min(n);
    let use_hint = mask[hint.clone()].iter().filter(|m| **m).count() >= MIN_HINT;
    let pick = |rng: &mut Pcg32, from: std::ops::Range<usize>| loop {
        let i = rng.random_range(from.clone());
        if mask[i] {
            return i;
        }
    };
    for it in 0..params.iterations {
        let from = if use_hint && it % 2 == 1 {
            hint.clone()
        } else {
            0..n
        };
        let (i, j, k) = (
            pick(rng, from.clone()),
            pick(rng, from.clone()),
            pick(rng, from),
        );
        if i == j || j == k || i == k {
            continue;
        }
        let Some(pl) = Plane::through(&points[i], &points[j], &points[k]) else {
            continue;
        };
        if -pl.normal.y < params.min_up_cos {
            continue;
        }
        // `Plane::height`, term by term in nalgebra's order.
        let (n, off) = (pl.normal, pl.offset_m);
        let mut score = 0usize;
        for i in 0..m {
            let h = n.x * xs[i] + n.y * ys[i] + n.z * zs[i] + off;
            score += (h.abs() < tols[i]) as usize;
        }
        if best.is_none_or(|(_, s)| score > s) {
            best = Some((pl, score));
        }
    }
    let (mut plane, _) = best?;
    let mut inliers = 0;
    for _ in 0..2 {
        let inl = points
            .iter()
            .zip(mask)
            .filter(|(p, m)| **m && plane.height(p).abs() < params.tol(p))
            .map(|(p, _)| p);
        let pca = pca3(inl.clone())?;
        inliers = inl.count();
        let refined = Plane::oriented(pca.axes[2], &pca.mean)?;
        if -refined.normal.y < params.min_up_cos {
            break;
        }
        plane = refined;
    }
    Some(SupportFit {
        plane,
        inliers,
        below: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A level camera over a floor grid at `floor_y` (y down) and a smaller top at `top_y`.
    fn floor_and_top(floor_y: f32, top_y: f32) -> Vec<Vector3<f32>> {
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let x = -0.4 + i as f32 * 0.02;
                let z = 0.8 + j as f32 * 0.02;
                pts.push(Vector3::new(x, floor_y, z));
                if i < 30 && j < 30 {
                    pts.push(Vector3::new(x * 0.5, top_y, z));
                }
            }
        }
        pts
    }

    #[test]
    fn finds_floor_under_box_top() {
        // Level camera 0.5 m above the floor (y = +0.5 down), a box top at y = 0.3.
        let pts = floor_and_top(0.5, 0.3);
        let params = PlaneParams {
            iterations: 80,
            tol_m: 0.005,
            tol_per_m2: 0.0,
            min_up_cos: 0.64,
        };
        let mut rng = Pcg32::seed_from_u64(1);
        let fit = fit_support_plane(&pts, 0..0, &[], &params, &mut rng, &mut Vec::new()).unwrap();
        assert!((fit.plane.normal - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-6);
        assert!((fit.plane.offset_m - 0.5).abs() < 1e-6);
    }

    /// An object standing on the table top is on the table (though the floor beyond it has
    /// more points); one standing on the floor beside it is on the floor.
    #[test]
    fn the_plane_the_object_stands_on_is_the_support() {
        // The floor 0.8 m under the camera, a table top 0.4 m above it.
        let pts = floor_and_top(0.8, 0.4);
        let column = |bottom_y: f32| -> Vec<Vector3<f32>> {
            (0..100)
                .map(|k| Vector3::new(0.0, bottom_y - 0.2 * k as f32 / 100.0, 1.0))
                .collect()
        };
        let params = PlaneParams {
            iterations: 80,
            tol_m: 0.005,
            tol_per_m2: 0.0,
            min_up_cos: 0.64,
        };
        for (bottom_y, support_y) in [(0.4, 0.4), (0.8, 0.8)] {
            let mut rng = Pcg32::seed_from_u64(1);
            let fit = fit_support_plane(
                &pts,
                0..0,
                &column(bottom_y),
                &params,
                &mut rng,
                &mut Vec::new(),
            )
            .unwrap();
            assert!(
                (fit.plane.offset_m - support_y).abs() < 1e-6,
                "object down to y = {bottom_y}: {:?}",
                fit.plane
            );
        }
    }

    /// Far away with a low camera, the floor is a tenth of the points among clutter: three
    /// random points are all on it once in a thousand draws. Drawn from the rows below the
    /// box (the hint), it is found whatever the seed.
    #[test]
    fn finds_a_sparse_floor_from_the_hint() {
        let mut pts = Vec::new();
        let mut r = Pcg32::seed_from_u64(7);
        for _ in 0..2000 {
            // Clutter: a cloud in front of the floor, nowhere planar.
            pts.push(Vector3::new(
                r.random_range(-0.3..0.3),
                r.random_range(-0.2..0.3),
                r.random_range(1.2..1.6),
            ));
        }
        let hint_from = pts.len();
        for i in 0..200 {
            let x = -0.3 + 0.6 * (i % 20) as f32 / 20.0;
            let z = 1.2 + 0.4 * (i / 20) as f32 / 10.0;
            pts.push(Vector3::new(x, 0.35, z));
        }
        let params = PlaneParams {
            iterations: 120,
            tol_m: 0.005,
            tol_per_m2: 0.0,
            min_up_cos: 0.64,
        };
        for seed in 0..10 {
            let mut rng = Pcg32::seed_from_u64(seed);
            let fit = fit_support_plane(
                &pts,
                hint_from..pts.len(),
                &[],
                &params,
                &mut rng,
                &mut Vec::new(),
            )
            .unwrap();
            assert!(
                (fit.plane.normal - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-3,
                "seed {seed}: {:?}",
                fit.plane
            );
            assert!((fit.plane.offset_m - 0.35).abs() < 1e-3, "seed {seed}");
        }
    }
}
