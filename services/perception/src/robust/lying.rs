//! A drill lying on its side: seen from above it is its side view pressed onto the floor —
//! body and battery are two strips parallel to the chuck, joined by the grip across them.
//!
//! Along the grip axis the extent along the chuck is long at the body, long at the
//! battery and short at the grip: the direction that shows that band most clearly is the
//! chuck's (across it the profile has no narrow middle). The body's cross-sections across
//! the chuck are circles lying or standing, so the same circle fits as for a standing
//! drill then refine the direction; where they are few (a short body seen), the long axis
//! of the body's footprint does, since a raked grip leaves the band's direction off the
//! chuck by its rake. The chuck's end of the body is told from the motor
//! housing's back by [`super::lying_sign`]; the grip centre seen from low is moved back by
//! the half of the grip the camera cannot see.

use nalgebra::{Vector2, Vector3};

use super::axis::{CameraGeometry, refine};
use super::lying_sign::chuck_sign;
use super::profile::{Band, CoreSearch, MAX_SLICES, Profile, find_band_in};
use super::stats::median;
use super::tuning::MIN_PART_CONTRAST;
use super::tuning::{
    LIKE_LENGTHS, LYING_BODY_MIN_ELONGATION, LYING_COARSE_STEP_RAD, LYING_COARSE_STEPS,
    LYING_FEW_SECTIONS, LYING_FINE_STEP_RAD, LYING_FINE_STEPS, LYING_FULL_BODY_SECTIONS,
    LYING_GRIP_HEIGHT_M, LYING_MIN_BODY_POINTS, SIDE_HANDLE_RISE_M, SPARSE_CORE_DIV,
    VISIBLE_HALF_BIAS_AT_45_M, VISIBLE_HALF_BIAS_MAX_M,
};
use super::{PartFit, PlanePt, centroid_xy};
use crate::{EstimateError, Refusal};

/// `core`: how the grip band is searched ([`super::tuning::LYING_CORE`] on the drill's own
/// component); a sparse core is tried as well.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit(
    pts: &[PlanePt],
    mut core: CoreSearch,
    slice_m: f32,
    jump_m: f32,
    profile: &mut Profile,
    body: &mut Vec<PlanePt>,
    cam: &CameraGeometry,
    chuck_length_m: f64,
) -> Result<PartFit, EstimateError> {
    let centre = centroid_xy(pts);
    let view = centre.try_normalize(1e-9).unwrap_or(Vector2::y());
    // Coarse 6° search for the clearest grip band, then 1° around it. Seen from low, the
    // grip behind the part in front shows only a few points: if no band is found, its
    // core may be sparse.
    let mut best = (0.0, 0.0f32);
    for sparse_div in [core.sparse_div, SPARSE_CORE_DIV] {
        core.sparse_div = sparse_div;
        for i in 0..LYING_COARSE_STEPS {
            let th = i as f64 * LYING_COARSE_STEP_RAD;
            let c = band_contrast(pts, core, centre, th, slice_m, jump_m, profile);
            if c > best.1 {
                best = (th, c);
            }
        }
        if best.1 > 0.0 {
            break;
        }
    }
    if best.1 == 0.0 {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::LyingNoGripBand,
        });
    }
    let coarse = best.0;
    for i in -LYING_FINE_STEPS..=LYING_FINE_STEPS {
        let th = coarse + i as f64 * LYING_FINE_STEP_RAD;
        let c = band_contrast(pts, core, centre, th, slice_m, jump_m, profile);
        if c > best.1 {
            best = (th, c);
        }
    }
    let d = Vector2::new(best.0.cos(), best.0.sin());
    let (band, body_above) = profile_along(pts, core, centre, d, slice_m, jump_m, profile)?;

    // Refine the direction on the body's circular sections, through the body's centroid.
    collect_body(pts, centre, d, &band, body_above, body);
    if body.len() < LYING_MIN_BODY_POINTS {
        return Err(EstimateError::TooFewPoints {
            found: body.len(),
            needed: LYING_MIN_BODY_POINTS,
            rule: Refusal::LyingTooFewBodyPoints,
        });
    }
    let (d, sections) = refined_on_body(body, d, view, cam, chuck_length_m);
    let (band, body_above) = profile_along(pts, core, centre, d, slice_m, jump_m, profile)?;
    let grip = grip_centre(profile, &band, body_above, centre, d)?;
    collect_body(pts, centre, d, &band, body_above, body);
    let g = grip.xy();
    let view = g.try_normalize(1e-9).unwrap_or(Vector2::y());
    let (dir, margin) = chuck_sign(body, g, d, view, 2.0 * grip.z).ok_or(
        EstimateError::OrientationUndetermined {
            rule: Refusal::LyingNoChuckEnd,
        },
    )?;
    let g = g + view * visible_half_bias_m(cam.height_m - grip.z, g.norm());
    Ok(PartFit {
        grip: Vector3::new(g.x, g.y, grip.z),
        axis: Vector3::new(dir.x, dir.y, 0.0),
        contrast: band.contrast() as f64,
        axis_evidence: 0.5 + 0.5 * margin,
        sign_margin: margin,
        path: crate::FitPath::Lying,
        lying_body: body_support(sections),
    })
}

/// The points beyond the grip band on the body's side of it, for grip axis `d`'s normal.
fn collect_body(
    pts: &[PlanePt],
    centre: Vector2<f64>,
    d: Vector2<f64>,
    band: &Band,
    body_above: bool,
    body: &mut Vec<PlanePt>,
) {
    let m = Vector2::new(-d.y, d.x);
    body.clear();
    body.extend(pts.iter().filter(|p| {
        let u = rel(p, centre).dot(&m) as f32;
        if body_above { u > band.hi } else { u < band.lo }
    }));
}

/// How far the visible points' grip centre lies toward the camera from the true one: only
/// the grip's near half is seen, the more so the lower the view (fitted on the simulated
/// drills: 5 mm at 45°, 16 mm at 17° and below).
fn visible_half_bias_m(camera_above_m: f64, range_m: f64) -> f64 {
    let tan_elevation = (camera_above_m / range_m.max(1e-3)).max(1e-3);
    (VISIBLE_HALF_BIAS_AT_45_M / tan_elevation).min(VISIBLE_HALF_BIAS_MAX_M)
}

/// Grip centre (plane coordinates) from the final profile along the grip axis, before the
/// correction for the view.
fn grip_centre(
    profile: &Profile,
    band: &Band,
    body_above: bool,
    centre: Vector2<f64>,
    d: Vector2<f64>,
) -> Result<Vector3<f64>, EstimateError> {
    let m = Vector2::new(-d.y, d.x);
    let slices = &profile.slices[..profile.len];
    let battery = if body_above {
        &slices[..band.first.saturating_sub(1)]
    } else {
        &slices[(band.last + 2).min(slices.len())..]
    };
    // Grip centre along the chuck: median of the slice mid-extents (the trigger only
    // widens a few slices at the body end).
    let mut mids = [0.0f32; MAX_SLICES];
    let mut k = 0;
    for s in &slices[band.first..=band.last] {
        if s.count >= 3 {
            mids[k] = 0.5 * (s.s_min + s.s_max);
            k += 1;
        }
    }
    if k == 0 {
        return Err(EstimateError::TooFewPoints {
            found: 0,
            needed: 3,
            rule: Refusal::LyingNoGripCentre,
        });
    }
    let t_c = median(&mut mids[..k]) as f64;
    // The drill rests on its side, symmetric about its mid-plane: the grip axis is at half
    // the battery's thickness.
    let mut tops = [0.0f32; MAX_SLICES];
    let mut k = 0;
    for s in battery.iter().filter(|s| s.count >= 3) {
        tops[k] = s.r_max;
        k += 1;
    }
    let height = if k > 0 {
        0.5 * median(&mut tops[..k]) as f64
    } else {
        LYING_GRIP_HEIGHT_M
    };
    let u_c = 0.5 * (band.lo + band.hi) as f64;
    let g = centre + d * t_c + m * u_c;
    Ok(Vector3::new(g.x, g.y, height))
}

/// Profile along the grip axis (perpendicular to `d`), width = extent along `d`, and its
/// grip band; also whether the body (longer along the chuck than the battery) is on the
/// far side of the band.
fn profile_along(
    pts: &[PlanePt],
    core: CoreSearch,
    centre: Vector2<f64>,
    d: Vector2<f64>,
    slice_m: f32,
    jump_m: f32,
    profile: &mut Profile,
) -> Result<(Band, bool), EstimateError> {
    fill_across(pts, centre, d, slice_m, profile);
    let mut width = [f32::NAN; MAX_SLICES];
    for (w, s) in width.iter_mut().zip(&profile.slices[..profile.len]) {
        if s.count >= 3 {
            *w = s.s_max - s.s_min;
        }
    }
    let band = find_band_in(
        profile,
        &width[..profile.len],
        MIN_PART_CONTRAST as f32,
        jump_m,
        core,
    )?;
    let ratio = band.above_width / band.below_width;
    if !LIKE_LENGTHS.contains(&ratio) {
        return Ok((band, ratio > 1.0));
    }
    // As long as each other: a side handle sticks up from the body of a drill lying on
    // its side (it rests on the side without one).
    let top = |r: &[super::profile::Slice]| {
        r.iter()
            .filter(|s| s.count >= 3)
            .map(|s| s.r_max)
            .fold(0.0f32, f32::max)
    };
    let slices = &profile.slices[..profile.len];
    let (below, above) = (top(&slices[..band.first]), top(&slices[band.last + 1..]));
    if (above - below).abs() < SIDE_HANDLE_RISE_M {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::LyingBodyLikeBattery,
        });
    }
    Ok((band, above > below))
}

/// How clearly the profile across direction `theta` shows a grip band (0 = none).
fn band_contrast(
    pts: &[PlanePt],
    core: CoreSearch,
    centre: Vector2<f64>,
    theta: f64,
    slice_m: f32,
    jump_m: f32,
    profile: &mut Profile,
) -> f32 {
    let d = Vector2::new(theta.cos(), theta.sin());
    match profile_along(pts, core, centre, d, slice_m, jump_m, profile) {
        Ok((band, _)) => band.contrast(),
        Err(_) => 0.0,
    }
}

/// Profile across `d` (slices along its normal, from the lowest point), each slice's
/// extent along `d` and height: the view of the drill both lying fits read.
pub(super) fn fill_across(
    pts: &[PlanePt],
    centre: Vector2<f64>,
    d: Vector2<f64>,
    slice_m: f32,
    profile: &mut Profile,
) {
    let m = Vector2::new(-d.y, d.x);
    let u_min = pts
        .iter()
        .map(|p| rel(p, centre).dot(&m))
        .fold(f64::INFINITY, f64::min);
    profile.reset(u_min as f32 - slice_m, slice_m);
    for p in pts {
        let q = rel(p, centre);
        profile.add(q.dot(&m) as f32, q.dot(&d) as f32, p.z);
    }
}

/// `d` refined on the circular cross-sections of the lying drill's body, through the
/// body's centroid (`d` itself where they do not refine it), and how many round sections
/// the body showed.
pub(super) fn refined_on_body(
    body: &[PlanePt],
    d: Vector2<f64>,
    view: Vector2<f64>,
    cam: &CameraGeometry,
    chuck_length_m: f64,
) -> (Vector2<f64>, usize) {
    let h_ref = body.iter().map(|p| p.z as f64).sum::<f64>() / body.len() as f64;
    let fit = refine(body, centroid_xy(body), d, h_ref, chuck_length_m, view, cam);
    if (!fit.refined || fit.sections < LYING_FEW_SECTIONS)
        && let Some(long) = footprint_long_axis(body)
    {
        return (if long.dot(&d) < 0.0 { -long } else { long }, fit.sections);
    }
    (if fit.refined { fit.dir } else { d }, fit.sections)
}

/// The long principal axis of the body's footprint on the floor, where it is at least
/// `LYING_BODY_MIN_ELONGATION` times longer than wide (standard deviations).
fn footprint_long_axis(body: &[PlanePt]) -> Option<Vector2<f64>> {
    let c = centroid_xy(body);
    let cov = body.iter().fold(nalgebra::Matrix2::zeros(), |m, p| {
        let q = Vector2::new(p.x as f64 - c.x, p.y as f64 - c.y);
        m + q * q.transpose()
    });
    let eig = nalgebra::SymmetricEigen::new(cov);
    let (major, minor) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let (l1, l2) = (eig.eigenvalues[major], eig.eigenvalues[minor].max(1e-12));
    (l1 > LYING_BODY_MIN_ELONGATION.powi(2) * l2)
        .then(|| eig.eigenvectors.column(major).into_owned().normalize())
}

/// The share of a body seen in full that `sections` round sections are (0..1): a short
/// run of sections leaves the direction loose.
pub(super) fn body_support(sections: usize) -> f64 {
    (sections as f64 / LYING_FULL_BODY_SECTIONS as f64).min(1.0)
}

#[inline]
pub(super) fn rel(p: &PlanePt, c: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(p.x as f64 - c.x, p.y as f64 - c.y)
}
