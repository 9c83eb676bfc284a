//! Cross-sections of the body across a candidate chuck direction: an algebraic circle
//! per section, and the robust line through the section centres.

use super::tuning::{
    CONSENSUS_COARSE_STEP, CONSENSUS_FINE_STEP, CONSENSUS_MAX_SLOPE, CONSENSUS_MIN_TOL_M,
    CONSENSUS_REACH, MIN_SECTIONS_SPAN_M, RESIDUAL_FLOOR_M, RESIDUAL_FLOOR_PER_SIGMA,
    SECTION_NOISE_FLOOR_M, TUKEY_C,
};

/// The 1 cm cross-section of the line through `g` along `d` that `p` falls in, with its
/// lateral offset from the line; `None` outside the section grid or its strip. Shared by
/// the sections' circles and the top ridge.
pub(crate) fn section_bin(
    p: &super::PlanePt,
    g: nalgebra::Vector2<f64>,
    d: nalgebra::Vector2<f64>,
) -> Option<(usize, f64)> {
    use super::tuning::{SECTION_BIN_M, SECTION_BINS, SECTION_HALF_WIDTH_M, SECTION_T0_M};
    let q = nalgebra::Vector2::new(p.x as f64 - g.x, p.y as f64 - g.y);
    let (t, e) = (q.dot(&d), d.x * q.y - d.y * q.x);
    let b = (t - SECTION_T0_M) / SECTION_BIN_M;
    (e.abs() <= SECTION_HALF_WIDTH_M && (0.0..SECTION_BINS as f64).contains(&b))
        .then_some((b as usize, e))
}

/// The centre of one cross-section across a candidate chuck line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Centre {
    /// Along the line from the grip, metres.
    pub t_m: f64,
    /// The centre's lateral offset from the line, metres.
    pub lateral_m: f64,
    pub weight: f64,
    /// In the chuck region, whose sections are true circles.
    pub in_chuck: bool,
    /// The centre's height above the support plane (NaN for an end face seen head-on).
    pub height_m: f64,
}

/// The lines `lateral = alpha + beta t` through the section centres, one intercept per part
/// and one slope, with the slope's standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SectionLine {
    pub alpha_chuck_m: f64,
    pub alpha_housing_m: f64,
    pub beta: f64,
    pub beta_se: f64,
}

/// Running sums of the algebraic (Kasa) circle fit of one section, in (lateral, height).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Kasa {
    pub n: f64,
    pub sx: f64,
    pub sy: f64,
    sxx: f64,
    syy: f64,
    sxy: f64,
    sxz: f64,
    syz: f64,
    sz: f64,
    szz: f64,
}

impl Kasa {
    pub fn add(&mut self, x: f64, y: f64) {
        let z = x * x + y * y;
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.syy += y * y;
        self.sxy += x * y;
        self.sxz += x * z;
        self.syz += y * z;
        self.sz += z;
        self.szz += z * z;
    }

    /// Algebraic circle fit: (centre x, centre y, radius, rms geometric residual).
    pub fn solve(&self) -> Option<(f64, f64, f64, f64)> {
        let m = nalgebra::Matrix3::new(
            self.sxx, self.sxy, self.sx, self.sxy, self.syy, self.sy, self.sx, self.sy, self.n,
        );
        let rhs = -nalgebra::Vector3::new(self.sxz, self.syz, self.sz);
        let sol = m.lu().solve(&rhs)?;
        let (a, b, c) = (sol.x, sol.y, sol.z);
        let (cx, cy) = (-a / 2.0, -b / 2.0);
        let r2 = cx * cx + cy * cy - c;
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        let r = r2.sqrt();
        let res = self.szz
            + a * a * self.sxx
            + b * b * self.syy
            + c * c * self.n
            + 2.0 * (a * self.sxz + b * self.syz + c * self.sz)
            + 2.0 * (a * b * self.sxy + a * c * self.sx + b * c * self.sy);
        let rms = (res.max(0.0) / self.n).sqrt() / (2.0 * r);
        Some((cx, cy, r, rms))
    }
}

/// The lines e = alpha_part + beta t through the section centres: the chuck's sections and the motor housing's each get their
/// own intercept, because a housing that is not round puts its half-disc centres a
/// constant few millimetres off the axis, which would tilt a single line by degrees;
/// the housing still lends its length to the slope. The chuck counts double; the grip
/// (t = e = 0) joins the housing with weight `anchor`. Tukey reweighting drops sections a
/// side handle or a trigger cuts through. `None` if the sections span too little.
///
/// With `consensus` (seen from the side), the line the most sections agree with to the
/// depth noise is tried as well: there a clamp ring or a collar shifts a run of four or
/// five neighbouring half-disc centres together by 4-7 mm, which Tukey weights scaled to
/// the noise model keep and least squares follows by 2°. It replaces the first line only
/// close to it, so that it cannot take the sections of a wrong coarse line elsewhere.
pub(crate) fn robust_line(
    centres: &[Centre],
    anchor: f64,
    sigma_m: f64,
    consensus: bool,
) -> Option<SectionLine> {
    type C = Centre;
    // Weighted least squares for (alpha_chuck, alpha_housing, beta).
    let fit = |weight: &dyn Fn(&C) -> f64| -> Option<[f64; 3]> {
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut v = nalgebra::Vector3::<f64>::zeros();
        let mut add = |x: nalgebra::Vector3<f64>, e: f64, w: f64| {
            m += x * x.transpose() * w;
            v += x * (e * w);
        };
        add(nalgebra::Vector3::new(0.0, 1.0, 0.0), 0.0, anchor);
        let (mut tc, mut th) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        for c in centres {
            let w = weight(c);
            if w <= 0.0 {
                continue;
            }
            let x = if c.in_chuck {
                nalgebra::Vector3::new(1.0, 0.0, c.t_m)
            } else {
                nalgebra::Vector3::new(0.0, 1.0, c.t_m)
            };
            add(x, c.lateral_m, w);
            let r = if c.in_chuck { &mut tc } else { &mut th };
            *r = (r.0.min(c.t_m), r.1.max(c.t_m));
        }
        // A part without sections keeps its intercept out of the system.
        for i in 0..2 {
            if m[(i, i)] == 0.0 {
                m[(i, i)] = 1.0;
            }
        }
        let span = (tc.1 - tc.0).max(0.0).max((th.1 - th.0).max(0.0));
        if span < MIN_SECTIONS_SPAN_M && anchor == 0.0 {
            return None;
        }
        let sol = m.lu().solve(&v)?;
        Some([sol.x, sol.y, sol.z])
    };
    let irls = |mut p: [f64; 3], scale: f64| -> Option<[f64; 3]> {
        for _ in 0..3 {
            p = fit(&|c: &C| tukey_weight(c, &p, scale))?;
        }
        Some(p)
    };
    // Residual scale: sub-millimetre for clean sections, more with depth noise.
    let mut scale = TUKEY_C * (SECTION_NOISE_FLOOR_M + sigma_m);
    let mut p = irls(fit(&base_weight)?, scale)?;
    if consensus && anchor == 0.0 {
        let tol_m = sigma_m.max(CONSENSUS_MIN_TOL_M);
        // Polished with a scale tight enough to keep the shifted run out.
        if let Some(q) = consensus_line(centres, tol_m).and_then(|q| irls(q, 2.0 * tol_m))
            && (q[2] - p[2]).abs() < CONSENSUS_REACH
        {
            (p, scale) = (q, 2.0 * tol_m);
        }
    }
    // Standard error of the slope from the final weighted residuals: a loose slope is
    // noise (few sections over a short stretch), not a direction.
    let (mut sw, mut st, mut stt, mut sr2, mut n) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for c in centres {
        let wi = tukey_weight(c, &p, scale);
        if wi > 0.0 {
            let r = residual(c, &p);
            sw += wi;
            st += wi * c.t_m;
            stt += wi * c.t_m * c.t_m;
            sr2 += wi * r * r;
            n += 1.0;
        }
    }
    let var_t = stt - st * st / sw.max(1e-12);
    let dof = (n - 3.0).max(1.0);
    let s_res = (sr2 / sw.max(1e-12) * n / dof)
        .sqrt()
        .max(RESIDUAL_FLOOR_PER_SIGMA * sigma_m + RESIDUAL_FLOOR_M);
    let se_beta = s_res / (var_t / sw.max(1e-12) * n).max(1e-12).sqrt();
    Some(SectionLine {
        alpha_chuck_m: p[0],
        alpha_housing_m: p[1],
        beta: p[2],
        beta_se: se_beta,
    })
}

/// A section's weight before reweighting: the chuck's sections are true circles and
/// count double.
fn base_weight(c: &Centre) -> f64 {
    if c.in_chuck { 2.0 * c.weight } else { c.weight }
}

/// Lateral offset of a section centre from the line (alpha_chuck, alpha_housing, beta).
fn residual(c: &Centre, p: &[f64; 3]) -> f64 {
    c.lateral_m - if c.in_chuck { p[0] } else { p[1] } - p[2] * c.t_m
}

/// [`base_weight`] times Tukey's biweight of the residual at `scale`.
fn tukey_weight(c: &Centre, p: &[f64; 3], scale: f64) -> f64 {
    let r = residual(c, p) / scale;
    base_weight(c) * (1.0 - r * r).max(0.0).powi(2)
}

/// The line (alpha_chuck, alpha_housing, beta) that the most section centres lie within
/// `tol_m` of: slopes scanned coarsely over ±0.1 and then finely, each scored by the
/// heaviest 2 `tol_m` window of residuals per part (weighted by [`base_weight`]) and that
/// window's mean as the part's intercept.
fn consensus_line(centres: &[Centre], tol_m: f64) -> Option<[f64; 3]> {
    const MAX: usize = 64;
    if centres.len() < 4 || centres.len() > MAX {
        return None;
    }
    let score = |beta: f64| -> (f64, [f64; 2]) {
        let mut total = 0.0;
        let mut alpha = [0.0; 2];
        for (k, chuck) in [true, false].into_iter().enumerate() {
            let mut r = [(0.0f64, 0.0f64); MAX];
            let mut n = 0;
            for c in centres.iter().filter(|c| c.in_chuck == chuck) {
                r[n] = (c.lateral_m - beta * c.t_m, base_weight(c));
                n += 1;
            }
            if n == 0 {
                continue;
            }
            let r = &mut r[..n];
            r.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let (mut best, mut window) = (0.0, (0, 0));
            let (mut j, mut w) = (0, 0.0);
            for i in 0..n {
                while j < n && r[j].0 - r[i].0 <= 2.0 * tol_m {
                    w += r[j].1;
                    j += 1;
                }
                if w > best {
                    (best, window) = (w, (i, j));
                }
                w -= r[i].1;
            }
            let (sw, swr) = r[window.0..window.1]
                .iter()
                .fold((0.0, 0.0), |(a, b), x| (a + x.1, b + x.1 * x.0));
            alpha[k] = swr / sw.max(1e-12);
            // A smooth score, so that the fine scan has a peak rather than a plateau.
            total += r
                .iter()
                .map(|x| x.1 * (1.0 - ((x.0 - alpha[k]) / tol_m).powi(2)).max(0.0))
                .sum::<f64>();
        }
        (total, alpha)
    };
    let mut best = (f64::NEG_INFINITY, [0.0; 2], 0.0);
    let mut scan = |from: f64, step: f64, steps: usize| {
        for i in 0..=steps {
            let beta = from + i as f64 * step;
            let (sc, alpha) = score(beta);
            if sc > best.0 {
                best = (sc, alpha, beta);
            }
        }
        best.2
    };
    let coarse = scan(-CONSENSUS_MAX_SLOPE, CONSENSUS_COARSE_STEP, 20);
    scan(coarse - CONSENSUS_COARSE_STEP, CONSENSUS_FINE_STEP, 10);
    (best.0 > 0.0).then_some([best.1[0], best.1[1], best.2])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A side view's sections along a line of slope `beta`: the housing's, four of them
    /// shifted 5 mm by a clamp ring, then the chuck's with its own intercept. A small
    /// deterministic ripple stands in for the depth noise.
    fn side_view(beta: f64) -> Vec<Centre> {
        let ripple = |i: usize| 0.0002 * [1.0, -1.0, 0.5, -0.5, 0.0][i % 5];
        (0..23)
            .map(|i| {
                let t = -0.07 + 0.01 * i as f64;
                let (alpha, chuck) = if t < 0.095 {
                    (0.003, false)
                } else {
                    (-0.001, true)
                };
                let clamp = if (0.055..0.095).contains(&t) {
                    -0.005
                } else {
                    0.0
                };
                Centre {
                    t_m: t,
                    lateral_m: alpha + beta * t + clamp + ripple(i),
                    weight: 1.0,
                    in_chuck: chuck,
                    height_m: 0.2,
                }
            })
            .collect()
    }

    #[test]
    fn consensus_keeps_a_clamp_ring_out_of_the_side_view_line() {
        let beta = 0.02;
        let c = side_view(beta);
        let plain = robust_line(&c, 0.0, 0.002, false).unwrap();
        let cons = robust_line(&c, 0.0, 0.002, true).unwrap();
        // The shifted run pulls the noise-scaled Tukey fit by over half a degree...
        assert!((plain.beta - beta).abs() > 0.01, "{plain:?}");
        // ... and the consensus line stays on the others.
        assert!((cons.beta - beta).abs() < 0.002, "{cons:?}");
        assert!((cons.alpha_chuck_m + 0.001).abs() < 0.0005);
        assert!((cons.alpha_housing_m - 0.003).abs() < 0.0005);
    }

    #[test]
    fn consensus_leaves_clean_sections_alone() {
        let c: Vec<Centre> = side_view(-0.03)
            .into_iter()
            .map(|mut c| {
                if (0.055..0.095).contains(&c.t_m) {
                    c.lateral_m += 0.005;
                }
                c
            })
            .collect();
        let plain = robust_line(&c, 0.0, 0.002, false).unwrap();
        let cons = robust_line(&c, 0.0, 0.002, true).unwrap();
        assert!((plain.beta + 0.03).abs() < 0.002, "{plain:?}");
        assert!(
            (cons.beta - plain.beta).abs() < 0.001,
            "{cons:?} vs {plain:?}"
        );
    }
}
