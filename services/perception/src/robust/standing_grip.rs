//! The grip centre of a standing drill from the visible half of its cross-sections, and
//! again with the trigger cut away once the chuck direction is known.

use nalgebra::Vector2;

use super::PlanePt;
use super::profile::{Band, MAX_SLICES, Profile};
use super::tuning::{FRONT_FIT_FRAC, GRIP_CENTRE_SCALE_M, TRIGGER_CUT_MARGIN_M};

/// Centre of the grip's cross-sections (plane x-y), averaged over the slices inside the
/// band, each corrected for the camera seeing only its near half.
///
/// A section is modelled as an ellipse with semi-axes a (along the chuck) = `aspect` × b.
/// Pixels sample the visible half uniformly across the view, so the visible points'
/// lateral mean is the centre's and their depth mean lies π/4 of the half-chord along the
/// view in front of it. The lateral half-extent W gives b once the angle to the axis is
/// known; without an axis the section is taken as round.
pub(super) fn grip_centre(
    profile: &Profile,
    band: &Band,
    view: Vector2<f64>,
    lat: Vector2<f64>,
    axis: Option<Vector2<f64>>,
    shape: &GripShape,
) -> Option<Vector2<f64>> {
    let (cos_phi, sin_phi, k) = match axis {
        Some(d) => {
            let c = view.dot(&d);
            (c, (1.0 - c * c).max(0.0).sqrt(), shape.aspect)
        }
        None => (1.0, 0.0, 1.0),
    };
    let mut centres = [(Vector2::zeros(), 0.0); MAX_SLICES];
    let mut n = 0usize;
    let widest = profile.slices[band.first..=band.last]
        .iter()
        .filter(|s| s.count >= 4)
        .map(|s| s.s_max - s.s_min)
        .fold(0.0f32, f32::max);
    let floor = if shape.drop_slivers {
        0.5 * widest
    } else {
        0.0
    };
    for s in &profile.slices[band.first..=band.last] {
        if s.count < 4 || s.s_max - s.s_min < floor {
            continue;
        }
        // The outermost samples sit up to a sample spacing inside the silhouette.
        let w = 0.5 * (s.s_max - s.s_min) as f64 + 0.5 * shape.spacing_per_m * s.mean_r();
        let b = w / (k * k * sin_phi * sin_phi + cos_phi * cos_phi).sqrt();
        let a = k * b;
        let rho = 1.0 / (cos_phi * cos_phi / (a * a) + sin_phi * sin_phi / (b * b)).sqrt();
        let rc = s.mean_r() + std::f64::consts::FRAC_PI_4 * rho;
        centres[n] = (lat * s.mean_s() + view * rc, s.count as f64);
        n += 1;
    }
    robust_mean(&centres[..n], GRIP_CENTRE_SCALE_M)
}

/// How the grip's cross-section is modelled and sampled.
#[derive(Debug, Clone, Copy)]
pub(super) struct GripShape {
    /// Depth along the chuck over width across it.
    pub aspect: f64,
    /// Lateral distance between samples per metre of range (stride / focal length).
    pub spacing_per_m: f64,
    /// Leave out slices much narrower than the band's widest: with the band found by the
    /// fallback search the grip is mostly hidden under the body, and a slice seen only as
    /// a sliver has its lateral mean off the centre.
    pub drop_slivers: bool,
}

/// Weighted mean of the centres within `gate_m` of the component-wise median: the slices
/// at the band's ends can hold a piece of the body or battery instead of grip, and sparse
/// slices (partly hidden) are less sure.
fn robust_mean(c: &[(Vector2<f64>, f64)], gate_m: f64) -> Option<Vector2<f64>> {
    if c.is_empty() {
        return None;
    }
    let mut xs = [0.0f64; MAX_SLICES];
    let mut ys = [0.0f64; MAX_SLICES];
    for (i, (v, _)) in c.iter().enumerate() {
        xs[i] = v.x;
        ys[i] = v.y;
    }
    let n = c.len();
    let med = Vector2::new(
        super::stats::median(&mut xs[..n]),
        super::stats::median(&mut ys[..n]),
    );
    let (sum, w) = c
        .iter()
        .filter(|(v, _)| (v - med).norm() <= gate_m)
        .fold((Vector2::zeros(), 0.0), |(s, w), (v, k)| {
            (s + v * *k, w + k)
        });
    Some(if w > 0.0 { sum / w } else { med })
}

/// [`grip_centre`] with the axis known and the trigger removed the way the ground truth
/// removes it: the grip's front edge (along the chuck) is followed over the lower part of
/// the band, where there is no trigger, and everything in front of its extrapolation is
/// cut. Where the front is hidden (seen from behind) the visible front is the silhouette
/// in every slice and nothing is cut.
#[allow(clippy::too_many_arguments)]
pub(super) fn grip_centre_cut(
    pts: &[PlanePt],
    band: &Band,
    view: Vector2<f64>,
    lat: Vector2<f64>,
    d: Vector2<f64>,
    g0: Vector2<f64>,
    shape: &GripShape,
    grip: &mut Profile,
) -> Option<Vector2<f64>> {
    let slice = (band.hi - band.lo) / (band.last + 1 - band.first) as f32;
    let (lo, hi) = (band.lo + 0.5 * slice, band.hi - 0.5 * slice);
    let n_sl = band.last + 1 - band.first;
    let mut front = [f32::NEG_INFINITY; MAX_SLICES];
    let along = |p: &PlanePt| ((p.x as f64 - g0.x) * d.x + (p.y as f64 - g0.y) * d.y) as f32;
    // z >= lo: truncation is the floor.
    let idx = |z: f32| (((z - lo) / slice) as isize).clamp(0, n_sl as isize - 1) as usize;
    for p in pts.iter().filter(|p| p.z >= lo && p.z < hi) {
        let i = idx(p.z);
        front[i] = front[i].max(along(p));
    }
    // Front line t = a + b z over the lower part of the band.
    let n_fit = ((n_sl as f32 * FRONT_FIT_FRAC) as usize).max(3).min(n_sl);
    let (mut n, mut sz, mut st, mut szz, mut szt) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for (i, &f) in front[..n_fit].iter().enumerate() {
        if f.is_finite() {
            let z = (lo + (i as f32 + 0.5) * slice) as f64;
            n += 1.0;
            sz += z;
            st += f as f64;
            szz += z * z;
            szt += z * f as f64;
        }
    }
    let var = szz - sz * sz / n.max(1.0);
    let cut = (n >= 3.0 && var > 1e-9).then(|| {
        let b = (szt - sz * st / n) / var;
        ((st - b * sz) / n, b)
    });
    grip.reset(lo, slice);
    for p in pts.iter().filter(|p| p.z >= lo && p.z < hi) {
        if let Some((a, b)) = cut
            && along(p) as f64 > a + b * p.z as f64 + TRIGGER_CUT_MARGIN_M
        {
            continue;
        }
        let q = Vector2::new(p.x as f64, p.y as f64);
        grip.add(p.z, q.dot(&lat) as f32, q.dot(&view) as f32);
    }
    let whole = Band {
        first: 0,
        last: grip.len.max(1) - 1,
        ..*band
    };
    grip_centre(grip, &whole, view, lat, Some(d), shape)
}
