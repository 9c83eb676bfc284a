//! Cross-sections of the body across a candidate chuck direction: an algebraic circle
//! per section, and the robust line through the section centres.

/// A section centre: (t along the axis, lateral centre e, weight, in the chuck region,
/// centre height).
pub(crate) type Centre = (f64, f64, f64, bool, f64);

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

/// (alpha_chuck, alpha_housing, beta, standard error of beta) of the lines
/// e = alpha_part + beta t through the section centres: the chuck's sections and the motor housing's each get their
/// own intercept, because a housing that is not round puts its half-disc centres a
/// constant few millimetres off the axis, which would tilt a single line by degrees;
/// the housing still lends its length to the slope. The chuck counts double; the grip
/// (t = e = 0) joins the housing with weight `anchor`. Tukey reweighting drops sections a
/// side handle or a trigger cuts through. `None` if the sections span too little.
pub(crate) fn robust_line(centres: &[Centre], anchor: f64, sigma_m: f64) -> Option<[f64; 4]> {
    type C = Centre;
    let base = |c: &C| if c.3 { 2.0 * c.2 } else { c.2 };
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
            let x = if c.3 {
                nalgebra::Vector3::new(1.0, 0.0, c.0)
            } else {
                nalgebra::Vector3::new(0.0, 1.0, c.0)
            };
            add(x, c.1, w);
            let r = if c.3 { &mut tc } else { &mut th };
            *r = (r.0.min(c.0), r.1.max(c.0));
        }
        // A part without sections keeps its intercept out of the system.
        for i in 0..2 {
            if m[(i, i)] == 0.0 {
                m[(i, i)] = 1.0;
            }
        }
        let span = (tc.1 - tc.0).max(0.0).max((th.1 - th.0).max(0.0));
        if span < 0.02 && anchor == 0.0 {
            return None;
        }
        let sol = m.lu().solve(&v)?;
        Some([sol.x, sol.y, sol.z])
    };
    let mut p = fit(&base)?;
    // Residual scale: sub-millimetre for clean sections, more with depth noise.
    let scale = 4.685 * (0.0015 + sigma_m);
    for _ in 0..3 {
        let w = |c: &C| {
            let r = (c.1 - if c.3 { p[0] } else { p[1] } - p[2] * c.0) / scale;
            base(c) * (1.0 - r * r).max(0.0).powi(2)
        };
        p = fit(&w)?;
    }
    // Standard error of the slope from the final weighted residuals: a loose slope is
    // noise (few sections over a short stretch), not a direction.
    let w = |c: &C| {
        let r = (c.1 - if c.3 { p[0] } else { p[1] } - p[2] * c.0) / scale;
        base(c) * (1.0 - r * r).max(0.0).powi(2)
    };
    let (mut sw, mut st, mut stt, mut sr2, mut n) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for c in centres {
        let wi = w(c);
        if wi > 0.0 {
            let r = c.1 - if c.3 { p[0] } else { p[1] } - p[2] * c.0;
            sw += wi;
            st += wi * c.0;
            stt += wi * c.0 * c.0;
            sr2 += wi * r * r;
            n += 1.0;
        }
    }
    let var_t = stt - st * st / sw.max(1e-12);
    let dof = (n - 3.0).max(1.0);
    let s_res = (sr2 / sw.max(1e-12) * n / dof)
        .sqrt()
        .max(0.3 * sigma_m + 0.0003);
    let se_beta = s_res / (var_t / sw.max(1e-12) * n).max(1e-12).sqrt();
    Some([p[0], p[1], p[2], se_beta])
}
