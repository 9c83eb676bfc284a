//! The chuck direction from the top ridge of the motor body and chuck.
//!
//! A standing drill is mirror-symmetric about the vertical plane through its chuck axis,
//! so the highest point of every vertical section across the axis lies in that plane: on
//! the top line of the round chuck and housing, in the middle of a flat block's top. The
//! side handle (clamped below the body's top) and the trigger never reach it. Seen along
//! the axis, where cross-sections are end faces and say little, the ridge runs away from
//! the camera and its lateral position is what a depth camera measures best (image x).
//! Where only a near edge of a flat top is visible, that edge is still parallel to the
//! axis: a constant offset, not a slope.

use nalgebra::Vector2;

use super::PlanePt;
use super::axis::AxisFit;
use super::stats::median;

/// Combines the section (or mirror) direction with the ridge's (`floor`: the ridge's model
/// error as a slope, added to its standard error). Where they agree within
/// the ridge's error the two are averaged by their expected errors; where they disagree
/// the ridge wins only when it is long and tight (the sections and the mirror test
/// are pulled by a side handle or a block, the ridge by a top that is mostly hidden).
/// Also returns 0..1, how well they agree (1 when no ridge was found: nothing to say).
pub(crate) fn fuse(fit: &AxisFit, ridge: Option<&RidgeFit>, floor: f64) -> (Vector2<f64>, f64) {
    let Some(r) = ridge.filter(|r| r.inliers >= MIN_RIDGE_INLIERS) else {
        return (fit.dir, 1.0);
    };
    let delta = (fit.dir.x * r.dir.y - fit.dir.y * r.dir.x).atan2(fit.dir.dot(&r.dir));
    // Expected slope errors (tan): the ridge's own standard error plus a model floor;
    // the sections' from their scatter over the paper set, the mirror test's coarser.
    let w_ridge = 1.0 / (r.slope_se.powi(2) + floor * floor);
    let fit_err = if fit.sections == 0 {
        MIRROR_SLOPE_ERROR
    } else {
        SECTIONS_SLOPE_ERROR
    };
    let w_fit = 1.0 / (fit_err * fit_err);
    let agreement = (-(delta.to_degrees() / AGREEMENT_SCALE_DEG).powi(2)).exp();
    if delta.abs() > MAX_FUSE_DEG.to_radians() {
        return (if r.is_tight() { r.dir } else { fit.dir }, agreement);
    }
    let d = super::rotate(fit.dir, delta * w_ridge / (w_ridge + w_fit));
    (d, agreement)
}

/// Result of [`ridge`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct RidgeFit {
    /// Signed horizontal direction (the input's sign).
    pub dir: Vector2<f64>,
    /// Sections whose top points agree with the line.
    pub inliers: usize,
    /// Length of the ridge covered by them, metres.
    pub span_m: f64,
    /// Standard error of the slope (tan of the correction).
    pub slope_se: f64,
}

impl RidgeFit {
    /// Long and tight enough to overrule the sections: a top that is mostly hidden does
    /// not make one.
    pub fn is_tight(&self) -> bool {
        self.is_long() && self.slope_se <= TIGHT_RIDGE_SLOPE_SE
    }

    /// Long enough to be the drill's top line rather than a piece of it.
    pub fn is_long(&self) -> bool {
        self.inliers >= LONG_RIDGE_INLIERS
            && self.span_m >= LONG_RIDGE_SPAN_M
            && self.slope_se <= LONG_RIDGE_SLOPE_SE
    }
}

use super::tuning::{
    AGREEMENT_SCALE_DEG, CREST_BAND_M, LONG_RIDGE_INLIERS, LONG_RIDGE_SLOPE_SE, LONG_RIDGE_SPAN_M,
    MAX_CREST_CURVATURE_PER_M, MAX_FUSE_DEG, MIN_CREST_POINTS, MIN_RIDGE_INLIERS,
    MIN_RIDGE_SECTIONS, MIN_RIDGE_SPREAD_M2, MIRROR_SLOPE_ERROR, RIDGE_GATE_M,
    RIDGE_RESIDUAL_FLOOR_M, SECTIONS_SLOPE_ERROR, THEIL_SEN_MIN_DT_M, TIGHT_RIDGE_SLOPE_SE,
};
use super::tuning::{SECTION_BIN_M as BIN_M, SECTION_BINS as BINS, SECTION_T0_M as T0};

/// Refines the direction `d` through grip `g` from the top points of 1 cm sections of
/// `pts` (the points above the grip); `sigma_m` is the depth noise at the drill's range.
/// `None` when too few sections show a ridge.
pub(crate) fn ridge(
    pts: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    sigma_m: f64,
) -> Option<RidgeFit> {
    let mut d = d;
    let mut out = None;
    for _ in 0..2 {
        let fit = ridge_once(pts, g, d, sigma_m)?;
        let delta = fit.0.atan();
        d = super::rotate(d, delta).normalize();
        out = Some(RidgeFit {
            dir: d,
            inliers: fit.1,
            span_m: fit.2,
            slope_se: fit.3,
        });
    }
    out
}

/// (slope, inliers, span, slope standard error) of the line through the section tops.
fn ridge_once(
    pts: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    sigma_m: f64,
) -> Option<(f64, usize, f64, f64)> {
    let section = |p: &PlanePt| super::sections::section_bin(p, g, d);
    // Second-highest point per section, so that one noisy sample does not set the top.
    let mut top = [(f32::NEG_INFINITY, f32::NEG_INFINITY); BINS];
    for p in pts {
        if let Some((b, _)) = section(p) {
            let t = &mut top[b];
            if p.z > t.0 {
                *t = (p.z, t.0);
            } else if p.z > t.1 {
                t.1 = p.z;
            }
        }
    }
    // The top of each section: a parabola through the points near its highest one has its
    // vertex on the crest however much of either flank is hidden; a flat top (a block)
    // has none, and the middle of its visible extent stands in.
    let band = (CREST_BAND_M + 2.0 * sigma_m) as f32;
    let mut tops = [TopSums::default(); BINS];
    for p in pts {
        if let Some((b, e)) = section(p)
            && p.z >= top[b].1 - band
        {
            tops[b].add(e, (p.z - top[b].1) as f64);
        }
    }
    let mut c = [(0.0f64, 0.0f64); BINS];
    let mut n = 0;
    for (i, s) in tops.iter().enumerate() {
        if let Some(e) = s.crest() {
            c[n] = (T0 + (i as f64 + 0.5) * BIN_M, e);
            n += 1;
        }
    }
    let c = &c[..n];
    if n < 4 {
        return None;
    }
    // Theil-Sen over pairs at least 2 cm apart: half the sections may be a block's or a
    // partly seen top without moving the median slope.
    let mut slopes = [0.0f64; BINS * (BINS - 1) / 2];
    let mut k = 0;
    for i in 0..n {
        for j in i + 1..n {
            let dt = c[j].0 - c[i].0;
            if dt >= THEIL_SEN_MIN_DT_M {
                slopes[k] = (c[j].1 - c[i].1) / dt;
                k += 1;
            }
        }
    }
    if k < 3 {
        return None;
    }
    let b0 = median(&mut slopes[..k]);
    let mut res = [0.0f64; BINS];
    for (r, p) in res.iter_mut().zip(c) {
        *r = p.1 - b0 * p.0;
    }
    let a0 = median(&mut res[..n]);
    // Least squares on the sections near the Theil-Sen line.
    let gate = RIDGE_GATE_M + 2.0 * sigma_m;
    let (mut sw, mut st, mut se, mut stt, mut ste) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    let (mut t_min, mut t_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in c.iter().filter(|p| (p.1 - a0 - b0 * p.0).abs() <= gate) {
        sw += 1.0;
        st += p.0;
        se += p.1;
        stt += p.0 * p.0;
        ste += p.0 * p.1;
        t_min = t_min.min(p.0);
        t_max = t_max.max(p.0);
    }
    let var_t = stt - st * st / sw.max(1.0);
    if sw < MIN_RIDGE_SECTIONS || var_t < MIN_RIDGE_SPREAD_M2 {
        return None;
    }
    let b = (ste - st * se / sw) / var_t;
    let a = (se - b * st) / sw;
    let mut sr2 = 0.0;
    for p in c.iter().filter(|p| (p.1 - a0 - b0 * p.0).abs() <= gate) {
        sr2 += (p.1 - a - b * p.0).powi(2);
    }
    let s_res = (sr2 / (sw - 2.0).max(1.0))
        .sqrt()
        .max(RIDGE_RESIDUAL_FLOOR_M);
    Some((b, sw as usize, t_max - t_min, s_res / var_t.sqrt()))
}

/// Least-squares parabola z = a + b e + c e^2 through a section's top points.
#[derive(Debug, Clone, Copy)]
struct TopSums {
    n: f64,
    e: [f64; 5],
    ze: [f64; 3],
    e_min: f64,
    e_max: f64,
}

impl Default for TopSums {
    fn default() -> Self {
        Self {
            n: 0.0,
            e: [0.0; 5],
            ze: [0.0; 3],
            e_min: f64::INFINITY,
            e_max: f64::NEG_INFINITY,
        }
    }
}

impl TopSums {
    fn add(&mut self, e: f64, z: f64) {
        self.n += 1.0;
        let mut p = 1.0;
        for k in 0..5 {
            self.e[k] += p;
            if k < 3 {
                self.ze[k] += z * p;
            }
            p *= e;
        }
        self.e_min = self.e_min.min(e);
        self.e_max = self.e_max.max(e);
    }

    /// Lateral position of the crest, `None` with too few points.
    fn crest(&self) -> Option<f64> {
        if self.n < MIN_CREST_POINTS {
            return None;
        }
        let mid = 0.5 * (self.e_min + self.e_max);
        let s = &self.e;
        let m = nalgebra::Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
        let rhs = nalgebra::Vector3::new(self.ze[0], self.ze[1], self.ze[2]);
        match m.lu().solve(&rhs) {
            Some(p) if p.z < MAX_CREST_CURVATURE_PER_M => {
                Some((-p.y / (2.0 * p.z)).clamp(self.e_min, self.e_max))
            }
            _ => Some(mid),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Top half of a horizontal cylinder (r = 3 cm, 20 cm long) along 30°, sampled only on
    /// the flank toward -lateral plus a little past the crest: the ridge is still found.
    #[test]
    fn ridge_of_a_partly_seen_cylinder() {
        let th = 30f64.to_radians();
        let (d, n) = (
            Vector2::new(th.cos(), th.sin()),
            Vector2::new(-th.sin(), th.cos()),
        );
        let mut pts = Vec::new();
        for i in 0..60 {
            for j in 0..25 {
                let t = -0.05 + i as f64 * 0.2 / 60.0;
                let a = -1.4 + j as f64 * 1.7 / 25.0; // angle from the crest
                let (e, z) = (0.03 * a.sin(), 0.2 + 0.03 * a.cos());
                let q = d * t + n * e;
                pts.push(PlanePt::new(q.x as f32, q.y as f32, z as f32));
            }
        }
        let start = Vector2::new((th + 0.1).cos(), (th + 0.1).sin());
        let r = ridge(&pts, Vector2::zeros(), start, 0.0).expect("ridge");
        assert!(r.dir.dot(&d) > 0.0);
        let err = (d.x * r.dir.y - d.y * r.dir.x).atan2(d.dot(&r.dir));
        assert!(err.abs().to_degrees() < 0.5, "{}", err.to_degrees());
        assert!(r.inliers >= 15 && r.span_m > 0.15);
    }
}
