//! A lying drill whose grip the camera cannot see.
//!
//! Seen from 15-45° above the floor, the part in front (battery or body, 6-9 cm high)
//! hides the grip lying behind it, and the grip is lower than both: the floor view shows
//! two parallel strips, body and battery, with a gap where the grip is, empty or holding
//! a few of its points. Across the strips that gap is widest; the body is the longer
//! strip. The grip is not measured, so its centre is placed from the battery, which it
//! meets a fixed distance behind the battery's middle on every drill we know. Which way is
//! behind is the chuck sign's question: where the body reaches as far from the battery
//! both ways, the end that is narrower across (the chuck) answers it
//! ([`super::lying_sign::narrower_end`]).

use nalgebra::{Vector2, Vector3};

use super::axis::CameraGeometry;
use super::lying::{body_support, fill_across, refined_on_body, rel};
use super::lying_sign::{chuck_sign, narrower_end, tie_margin};
use super::profile::{MAX_SLICES, Profile};
use super::tuning::{
    BODY_OVER_BATTERY, CONTRAST, GAP_COARSE_STEP_DEG, GAP_COARSE_STEPS, GAP_FINE_STEP_DEG,
    GAP_FINE_STEPS, GAP_M, GRIP_BEHIND_BATTERY_M, MAX_TURN_COS, MIN_BODY_FRAC, MIN_PART_FRAC,
    MIN_PART_SLICES, NARROW_M, PART_M,
};
use super::{PartFit, PlanePt, centroid_xy, trimmed_range};
use crate::{EstimateError, Refusal};

/// The two strips and the gap between them, across direction `d` (the chuck's).
#[derive(Debug, Clone, Copy)]
struct Split {
    d: Vector2<f64>,
    /// Gap limits along `d`'s normal, from the centroid.
    lo_m: f64,
    hi_m: f64,
}

impl Split {
    fn gap_m(&self) -> f64 {
        self.hi_m - self.lo_m
    }
}

pub(crate) fn fit(
    pts: &[PlanePt],
    slice_m: f32,
    profile: &mut Profile,
    body: &mut Vec<PlanePt>,
    scratch: &mut Vec<f32>,
    cam: &CameraGeometry,
    chuck_length_m: f64,
) -> Result<PartFit, EstimateError> {
    let n = pts.len() as f64;
    let centre = centroid_xy(pts);
    // Widest gap over directions: 3°, then 0.5° around the best.
    let mut best: Option<Split> = None;
    let mut consider = |th: f64, best: &mut Option<Split>| {
        let s = split(pts, centre, th, slice_m, profile);
        if let Some(s) = s
            && best.is_none_or(|b| s.gap_m() > b.gap_m())
        {
            *best = Some(s);
        }
    };
    for i in 0..GAP_COARSE_STEPS {
        consider((i as f64 * GAP_COARSE_STEP_DEG).to_radians(), &mut best);
    }
    let coarse = best.map(|b| b.d.y.atan2(b.d.x)).ok_or(not_split())?;
    for i in -GAP_FINE_STEPS..=GAP_FINE_STEPS {
        consider(
            coarse + (i as f64 * GAP_FINE_STEP_DEG).to_radians(),
            &mut best,
        );
    }
    let s = best.ok_or(not_split())?;
    if !GAP_M.contains(&s.gap_m()) {
        return Err(not_split());
    }
    let m = Vector2::new(-s.d.y, s.d.x);
    let across = |p: &PlanePt| rel(p, centre).dot(&m);
    let below = Part::of(
        pts.iter().filter(|p| across(p) < s.lo_m),
        centre,
        s.d,
        scratch,
    );
    let above = Part::of(
        pts.iter().filter(|p| across(p) > s.hi_m),
        centre,
        s.d,
        scratch,
    );
    let (Some(below), Some(above)) = (below, above) else {
        return Err(not_split());
    };
    if (below.n.min(above.n) as f64) < MIN_PART_FRAC * n {
        return Err(not_split());
    }
    let body_above = if above.length_m > BODY_OVER_BATTERY * below.length_m {
        true
    } else if below.length_m > BODY_OVER_BATTERY * above.length_m {
        false
    } else {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::HiddenGripBodyLikeBattery,
        });
    };
    let (battery, body_part) = if body_above {
        (below, above)
    } else {
        (above, below)
    };
    if (body_part.n as f64) < MIN_BODY_FRAC * n {
        return Err(not_split());
    }

    body.clear();
    body.extend(pts.iter().filter(|p| {
        let u = across(p);
        if body_above { u > s.hi_m } else { u < s.lo_m }
    }));

    // The direction refined on the body's sections, as for a lying drill in full view.
    let view = centre.try_normalize(1e-9).unwrap_or(Vector2::y());
    let (d, sections) = refined_on_body(body, s.d, view, cam, chuck_length_m);
    // The gap is widest within a few degrees of the strips' normal (at most 8° off on the
    // simulated drills); sections that turn the line further followed something else.
    if d.dot(&s.d).abs() < MAX_TURN_COS {
        return Err(not_split());
    }

    // The grip spans the gap, at half the battery's thickness (the drill rests on its side).
    let gap_mid = centre + m * (0.5 * (s.lo_m + s.hi_m));
    let at_battery = gap_mid + d * (battery.mid_m - (gap_mid - centre).dot(&d));
    let height = 0.5 * battery.top_m;
    // The grip sits behind the battery's middle, which way depends on the sign: take the
    // sign that agrees with itself from the grip it places.
    let mut chosen: Option<(Vector2<f64>, f64)> = None;
    let mut consistent = 0;
    for s in [d, -d] {
        let g = at_battery - s * GRIP_BEHIND_BATTERY_M;
        let g_view = g.try_normalize(1e-9).unwrap_or(Vector2::y());
        if let Some((dir, margin)) = chuck_sign(body, g, d, g_view, 2.0 * height)
            && dir.dot(&s) > 0.0
        {
            consistent += 1;
            chosen = Some((dir, margin));
        }
    }
    // Both signs can agree with themselves: the body then reaches as far from the
    // battery's middle both ways, and the reach cannot tell; a chuck clearly narrower than
    // the housing's back can, at a margin that leaves the pose below the arm's threshold
    // unless the rest of the evidence is strong.
    if consistent == 2 {
        chosen = narrower_end(body, d).map(|(dir, ratio)| (dir, tie_margin(ratio)));
    }
    let (dir, margin) = chosen.ok_or(EstimateError::OrientationUndetermined {
        rule: Refusal::HiddenGripNoChuckEnd,
    })?;
    let g = at_battery - dir * GRIP_BEHIND_BATTERY_M;
    Ok(PartFit {
        grip: Vector3::new(g.x, g.y, height),
        axis: Vector3::new(dir.x, dir.y, 0.0),
        contrast: CONTRAST,
        axis_evidence: 0.5 + 0.5 * margin,
        sign_margin: margin,
        path: crate::FitPath::LyingHiddenGrip,
        lying_body: body_support(sections),
    })
}

fn not_split() -> EstimateError {
    EstimateError::PartsNotSeparable {
        rule: Refusal::HiddenGripNotSplit,
    }
}

/// The widest run of narrow or empty slices across direction `theta` with a part-wide
/// strip on both sides; `None` if there is none.
fn split(
    pts: &[PlanePt],
    centre: Vector2<f64>,
    theta: f64,
    slice_m: f32,
    profile: &mut Profile,
) -> Option<Split> {
    let d = Vector2::new(theta.cos(), theta.sin());
    fill_across(pts, centre, d, slice_m, profile);
    let len = profile.len.min(MAX_SLICES);
    // A slice with a stray point or two is empty: noise at the strips' edges.
    let width = |i: usize| {
        let s = &profile.slices[i];
        if s.count >= 3 { s.s_max - s.s_min } else { 0.0 }
    };
    let narrow = |i: usize| width(i) < NARROW_M;
    // Part-wide slices before each index.
    let mut before = [0usize; MAX_SLICES + 1];
    for i in 0..len {
        before[i + 1] = before[i] + (width(i) > PART_M) as usize;
    }
    let total = before[len];
    let (mut run, mut best) = (0usize, (0usize, 0usize));
    for i in 0..len {
        if narrow(i) {
            run += 1;
            let start = i + 1 - run;
            let left = before[start];
            let right = total - before[i + 1];
            if run > best.1 && left >= MIN_PART_SLICES && right >= MIN_PART_SLICES {
                best = (start, run);
            }
        } else {
            run = 0;
        }
    }
    (best.1 > 0).then(|| Split {
        d,
        lo_m: (profile.origin + best.0 as f32 * slice_m) as f64,
        hi_m: (profile.origin + (best.0 + best.1) as f32 * slice_m) as f64,
    })
}

/// One strip: its point count, length along the chuck (2nd-98th percentile), the middle of
/// that length (from the centroid) and its top height.
#[derive(Debug, Clone, Copy)]
struct Part {
    n: usize,
    length_m: f64,
    mid_m: f64,
    top_m: f64,
}

impl Part {
    /// Uses `scratch`.
    fn of<'a>(
        pts: impl Iterator<Item = &'a PlanePt> + Clone,
        centre: Vector2<f64>,
        d: Vector2<f64>,
        scratch: &mut Vec<f32>,
    ) -> Option<Self> {
        scratch.clear();
        scratch.extend(pts.clone().map(|p| rel(p, centre).dot(&d) as f32));
        let n = scratch.len();
        if n < 10 {
            return None;
        }
        let (lo, hi) = trimmed_range(scratch)?;
        scratch.clear();
        scratch.extend(pts.map(|p| p.z));
        let (_, top) = trimmed_range(scratch)?;
        Some(Self {
            n,
            length_m: hi as f64 - lo as f64,
            mid_m: 0.5 * (lo as f64 + hi as f64),
            top_m: top as f64,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seen from the side (camera at the origin, 0.6 m up): a body strip 22 cm long along
    /// x (chuck toward +x, 15 cm ahead of the grip at x = 0), 6 cm across, and a battery
    /// strip 12 cm long whose middle is 2.2 cm ahead of the grip; the grip between them is
    /// hidden, leaving a 9 cm gap.
    fn strips(battery_m: f32) -> Vec<PlanePt> {
        strips_with(battery_m, -0.07, 0.15, 0.06)
    }

    /// As [`strips`], the body from `back_m` to `front_m` along x, its last 5 cm ahead
    /// `chuck_across_m` across instead of 6 cm.
    fn strips_with(battery_m: f32, back_m: f32, front_m: f32, chuck_across_m: f32) -> Vec<PlanePt> {
        let mut pts = Vec::new();
        let mut grid = |x0: f32, x1: f32, y0: f32, y1: f32, z: f32| {
            let mut x = x0;
            while x <= x1 {
                let mut y = y0;
                while y <= y1 {
                    pts.push(PlanePt::new(x, y, z));
                    y += 0.004;
                }
                x += 0.004;
            }
        };
        let chuck_from = front_m - 0.05;
        grid(back_m, chuck_from, 0.60, 0.66, 0.06);
        let (y0, y1) = (0.63 - 0.5 * chuck_across_m, 0.63 + 0.5 * chuck_across_m);
        grid(chuck_from + 0.004, front_m, y0, y1, 0.06);
        let half = 0.5 * battery_m;
        grid(0.022 - half, 0.022 + half, 0.75, 0.83, 0.08);
        pts
    }

    fn camera() -> CameraGeometry {
        CameraGeometry {
            height_m: 0.6,
            spacing_per_m: 0.002,
            depth_sigma_m: 0.001,
        }
    }

    fn fit_strips(battery_m: f32) -> Result<PartFit, EstimateError> {
        fit_points(&strips(battery_m))
    }

    fn fit_points(pts: &[PlanePt]) -> Result<PartFit, EstimateError> {
        let (mut profile, mut body, mut scratch) = (Profile::new(), Vec::new(), Vec::new());
        fit(
            pts,
            0.005,
            &mut profile,
            &mut body,
            &mut scratch,
            &camera(),
            crate::RobustConfig::default().chuck_length_m,
        )
    }

    #[test]
    fn hidden_grip_is_placed_from_the_battery() {
        let f = fit_strips(0.12).unwrap();
        assert!(f.axis.x > 0.99, "chuck toward +x: {:?}", f.axis);
        assert!(f.grip.x.abs() < 0.005, "along the chuck: {:?}", f.grip);
        assert!((f.grip.y - 0.705).abs() < 0.01, "in the gap: {:?}", f.grip);
        assert!(
            (f.grip.z - 0.04).abs() < 0.005,
            "half the battery: {:?}",
            f.grip
        );
    }

    #[test]
    fn a_body_reaching_as_far_both_ways_is_told_by_its_narrower_chuck() {
        // The body's ends 14 cm from the battery's middle both ways: either sign places a
        // grip from which its own end reaches furthest, so the reach cannot tell.
        let pts = strips_with(0.12, 0.022 - 0.14, 0.022 + 0.14, 0.06);
        let r = fit_points(&pts);
        assert!(
            matches!(r, Err(EstimateError::OrientationUndetermined { .. })),
            "{r:?}"
        );
        // With a chuck 3.2 cm across the narrower end decides, at a reduced margin.
        let pts = strips_with(0.12, 0.022 - 0.14, 0.022 + 0.14, 0.032);
        let f = fit_points(&pts).unwrap();
        assert!(f.axis.x > 0.99, "chuck toward +x: {:?}", f.axis);
        assert!(f.sign_margin < 0.5, "{}", f.sign_margin);
    }

    #[test]
    fn strips_alike_are_refused() {
        let r = fit_strips(0.2);
        assert!(
            matches!(r, Err(EstimateError::PartsNotSeparable { .. })),
            "{r:?}"
        );
    }
}
