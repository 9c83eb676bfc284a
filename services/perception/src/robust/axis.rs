//! The chuck axis of a standing drill from the points above the grip (motor body, chuck,
//! side handle if any), in plane coordinates (x lateral, y forward, z height).
//!
//! 1. Search (with [`super::symmetry`], driven from [`super::standing`]): the axis passes
//!    over the grip (both lie in the drill's mirror plane), so only lines through the grip
//!    centre are tried, scored by the body points in a strip along them. A side handle
//!    sticks out sideways *ahead of* the grip, so a line through the grip along it leaves
//!    most handle points outside the strip (the paper's PCA has no such anchor and is
//!    pulled by 20-80°).
//! 2. Sign: the chuck reaches far from the grip (12-16 cm), the back of the motor housing
//!    only 5-7 cm. If points are seen on both sides the longer reach is the chuck; seen on
//!    one side only (looking along the axis), a long reach is the chuck coming toward the
//!    camera and a short one the back of the housing.
//! 3. Refinement: circles fitted to cross-sections perpendicular to the axis have their
//!    centres on it whatever side the camera sees (the visible half of a round section
//!    fixes its centre; the centroid of visible points does not, and a tapering chuck
//!    would tilt a PCA line by several degrees).

use nalgebra::Vector2;

use super::PlanePt;
use super::sections::{Centre, Kasa, robust_line, section_bin};
use super::tuning::{
    AXIAL_VIEW_COS, BOTH_SIDES_MARGIN_SCALE_M, BOTH_SIDES_PCT, CHUCK_SEEN_SECTIONS,
    CHUCK_SEEN_SPAN_M, FAR_LONGER_M, GRIP_ANCHOR_WEIGHT, MANY_SECTIONS, MAX_CORRECTION_RAD,
    MAX_SLOPE_ERROR, MIN_SECTION_POINTS, NEAR_TIP_EXTRA_M, ROUND_RADIUS_AGREE, ROUND_RMS_M,
    ROUND_RMS_PER_RADIUS, SECTION_RADIUS_M, SIDE_VIEW_COS, SIGN_ALONG_VIEW_COS,
    SIGN_MARGIN_SCALE_M, SIGN_SIDE_M,
};
use super::tuning::{REACH_BIN_M, REACH_FROM_M};
use super::tuning::{SECTION_BIN_M as BIN_M, SECTION_BINS as BINS, SECTION_T0_M as T0};
use crate::Refusal;

/// How many of `pts` (every `stride`-th, scaled back) lie in the strip through `g`
/// along `d`, each weighted 1 - (offset / half width)^2.
pub(crate) fn strip_score(
    pts: &[PlanePt],
    stride: usize,
    g: Vector2<f64>,
    d: Vector2<f64>,
    half_width_m: f64,
) -> f64 {
    let inv_w2 = 1.0 / (half_width_m * half_width_m);
    let mut score = 0.0;
    for p in pts.iter().step_by(stride.max(1)) {
        let (dx, dy) = (p.x as f64 - g.x, p.y as f64 - g.y);
        let e = d.x * dy - d.y * dx;
        score += (1.0 - e * e * inv_w2).max(0.0);
    }
    score * stride.max(1) as f64
}

/// 1 cm histogram of along-axis offsets from the grip (±40 cm), so that a stray point does
/// not set how far the body reaches.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReachHist([u32; REACH_BINS]);

/// Reaches along the axis are binned from `REACH_FROM_M` in `REACH_BIN_M` steps: ±40 cm
/// around the grip holds any drill.
const REACH_BINS: usize = 80;

impl Default for ReachHist {
    fn default() -> Self {
        Self([0; REACH_BINS])
    }
}

impl ReachHist {
    #[inline]
    pub fn add(&mut self, t_m: f64) {
        // No `floor`: truncation is the same on the range kept, and a library call less.
        let b = (t_m - REACH_FROM_M) / REACH_BIN_M;
        if (0.0..REACH_BINS as f64).contains(&b) {
            self.0[b as usize] += 1;
        }
    }

    /// Outer edges (metres, highest then lowest) of the outermost bins holding two points
    /// or more; `None` if none does.
    pub fn edges(&self) -> Option<(f64, f64)> {
        let occupied = |i: &usize| self.0[*i] >= 2;
        let hi = (0..REACH_BINS).rev().find(occupied)?;
        let lo = (0..REACH_BINS).find(occupied)?;
        Some((
            (hi + 1) as f64 * REACH_BIN_M + REACH_FROM_M,
            lo as f64 * REACH_BIN_M + REACH_FROM_M,
        ))
    }
}

/// How far `pts` reach ahead of the grip `g` along the signed chuck direction `d` (plane
/// x-y), among those within `half_width_m` of the axis: the outer edge of the farthest
/// 1 cm bin holding two points or more; 0 if there is none ahead.
pub(crate) fn chuck_reach_m(
    pts: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    half_width_m: f64,
) -> f64 {
    let mut hist = ReachHist::default();
    for p in pts {
        let q = Vector2::new(p.x as f64 - g.x, p.y as f64 - g.y);
        if (d.x * q.y - d.y * q.x).abs() <= half_width_m {
            hist.add(q.dot(&d));
        }
    }
    hist.edges().map_or(0.0, |(ahead, _)| ahead.max(0.0))
}

/// Chooses the sign of `d` so that it points from the grip toward the chuck.
/// Returns the signed direction and a 0..1 margin of the decision, or why the ends cannot
/// tell.
///
/// The end of the body nearer the camera is always in view, while the far end hides
/// behind the body (the chuck is thinner than the housing it sits on): seen within 60° of
/// the axis, only the near end's reach is trusted. From the side both ends are in view and
/// the longer reach is the chuck.
///
/// Seen along the axis with both ends reaching as far as a chuck, within 2 cm of each
/// other, nothing tells: [`Refusal::BothEndsChuckLong`].
///
/// With `near_cut`, the camera's minimum range cut the near end off: its reach is then a
/// lower bound like the far one's. Either end reaching as far as only a chuck does decides;
/// two short ends do not ([`Refusal::NearEndCut`]: a back cut short, or a chuck; at 0.45 m, chucks
/// toward the camera were taken for backs this way).
pub(crate) fn resolve_sign(
    pts: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    view: Vector2<f64>,
    half_width_m: f64,
    tip_reach_m: f64,
    near_cut: bool,
) -> Result<(Vector2<f64>, f64), Refusal> {
    let mut hist = ReachHist::default();
    let (mut n_pos, mut n_neg, mut n) = (0usize, 0usize, 0usize);
    for p in pts {
        let q = Vector2::new(p.x as f64 - g.x, p.y as f64 - g.y);
        let t = q.dot(&d);
        let e = d.x * q.y - d.y * q.x;
        if e.abs() > half_width_m {
            continue;
        }
        n += 1;
        n_pos += (t > SIGN_SIDE_M) as usize;
        n_neg += (t < -SIGN_SIDE_M) as usize;
        hist.add(t);
    }
    let (hi, lo) = hist.edges().unwrap_or((0.0, 0.0));
    let (e_pos, e_neg) = (hi.max(0.0), (-lo).max(0.0));
    let along_view = d.dot(&view);
    let (positive, margin) = if along_view.abs() > SIGN_ALONG_VIEW_COS {
        // +d leads away from the camera when it has a positive component along the view.
        let near_is_pos = along_view < 0.0;
        let (near, far) = if near_is_pos {
            (e_pos, e_neg)
        } else {
            (e_neg, e_pos)
        };
        // The far reach is a lower bound (occlusion only shortens it): clearly longer
        // than the near one, it is the chuck. Otherwise the near end decides alone, with a
        // threshold raised by the histogram's rounding (up to a bin) and the depth noise
        // on an end face seen head-on.
        let near_tip_m = tip_reach_m + NEAR_TIP_EXTRA_M;
        if far >= near + FAR_LONGER_M {
            (
                !near_is_pos,
                (far - near - 0.5 * FAR_LONGER_M) / SIGN_MARGIN_SCALE_M,
            )
        } else if near_cut {
            if near >= near_tip_m {
                (near_is_pos, (near - near_tip_m) / SIGN_MARGIN_SCALE_M)
            } else if far >= near_tip_m {
                (!near_is_pos, (far - near_tip_m) / SIGN_MARGIN_SCALE_M)
            } else {
                return Err(Refusal::NearEndCut);
            }
        } else {
            let chuck_near = near >= near_tip_m;
            // The far reach can only look shorter than it is: as long as a chuck too, one
            // of the two ends is not what it seems (the grip misplaced; from 1.1 m up, a
            // back 13 cm from a grip 3 cm off was taken for the chuck).
            if chuck_near && far >= near_tip_m {
                return Err(Refusal::BothEndsChuckLong);
            }
            (
                near_is_pos == chuck_near,
                (near - near_tip_m).abs() / SIGN_MARGIN_SCALE_M,
            )
        }
    } else if n_pos * 100 >= BOTH_SIDES_PCT * n && n_neg * 100 >= BOTH_SIDES_PCT * n {
        (
            e_pos >= e_neg,
            (e_pos - e_neg).abs() / BOTH_SIDES_MARGIN_SCALE_M,
        )
    } else {
        let on_pos = n_pos >= n_neg;
        let e = if on_pos { e_pos } else { e_neg };
        let chuck_seen = e >= tip_reach_m;
        (
            on_pos == chuck_seen,
            (e - tip_reach_m).abs() / SIGN_MARGIN_SCALE_M,
        )
    };
    Ok((if positive { d } else { -d }, margin.min(1.0)))
}

/// Result of [`refine`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisFit {
    /// Signed horizontal direction (unit, plane x-y).
    pub dir: Vector2<f64>,
    /// Tip-up angle of the chuck over the floor, radians (0 if the chuck was not seen).
    pub tilt_rad: f64,
    /// Cross-sections whose circle fit was accepted.
    pub sections: usize,
    /// Whether the last pass corrected the direction from the sections.
    pub refined: bool,
}

/// Where the camera is and how densely it samples, for the sections' half-disc model.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CameraGeometry {
    /// Camera height above the support plane (its foot is the plane origin).
    pub height_m: f64,
    /// Distance between samples per metre of range.
    pub spacing_per_m: f64,
    /// Depth noise (one sigma) expected at the drill's range.
    pub depth_sigma_m: f64,
}

/// Refines the signed direction `d` from the centres of 1 cm cross-sections across it
/// (two passes), through the grip `g`. `h_ref` is a height near the body (conditioning
/// only); looking (nearly) along the axis, flat end faces stand in for missing arcs.
pub(crate) fn refine(
    pts: &[PlanePt],
    g: Vector2<f64>,
    mut d: Vector2<f64>,
    h_ref: f64,
    chuck_length_m: f64,
    view: Vector2<f64>,
    camera: &CameraGeometry,
) -> AxisFit {
    let mut tilt = 0.0;
    let mut sections = 0;
    let mut refined = false;
    for _ in 0..2 {
        refined = false;
        let (centres, nc, n_round) =
            section_centres(pts, g, d, h_ref, chuck_length_m, view, camera);
        sections = n_round;
        let centres = &centres[..nc];
        let chuck_iter = || centres.iter().filter(|c| c.in_chuck);
        let n_chuck = chuck_iter().count();
        let chuck_span = chuck_iter()
            .map(|c| c.t_m)
            .fold(f64::NEG_INFINITY, f64::max)
            - chuck_iter().map(|c| c.t_m).fold(f64::INFINITY, f64::min);
        // The chuck's sections are true circles (the ground truth's axis is fitted to
        // them), the motor housing's only roughly round; but a line through the chuck
        // alone is short and noisy. All sections count, the chuck's double, and the grip
        // anchor (as good as the grip estimate) only while the chuck is not well seen.
        let chuck_seen = n_chuck >= CHUCK_SEEN_SECTIONS && chuck_span >= CHUCK_SEEN_SPAN_M;
        let anchor = if chuck_seen { 0.0 } else { GRIP_ANCHOR_WEIGHT };
        let side_on = view.dot(&d).abs() < SIDE_VIEW_COS;
        let line = robust_line(centres, anchor, camera.depth_sigma_m, side_on);
        let mut chuck = [(0.0, 0.0); BINS];
        let mut k = 0;
        for c in chuck_iter() {
            chuck[k] = (c.t_m, c.height_m);
            k += 1;
        }
        let n_chuck = k;
        if let Some(line) = line.filter(|l| l.beta_se < MAX_SLOPE_ERROR) {
            let delta = line.beta.atan();
            // Seen from the side the search is loose and many sections correct it; a large
            // correction from a few sections is a side handle's: keep the direction.
            if delta.abs() > MAX_CORRECTION_RAD && sections < MANY_SECTIONS {
                break;
            }
            refined = true;
            d = super::rotate(d, delta).normalize();
        }
        tilt = fit_tilt(&chuck[..n_chuck]);
    }
    AxisFit {
        dir: d,
        tilt_rad: tilt,
        sections,
        refined,
    }
}

/// The centres of the body's 1 cm cross-sections across `d` through `g`, in order along
/// it, and how many were round (the others, looking along the axis, are end faces).
fn section_centres(
    pts: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    h_ref: f64,
    chuck_length_m: f64,
    view: Vector2<f64>,
    camera: &CameraGeometry,
) -> ([Centre; BINS], usize, usize) {
    let mut fits = [Kasa::default(); BINS];
    let mut e_sum = [0.0f64; BINS];
    let section = |p: &PlanePt| section_bin(p, g, d).map(|(b, e)| (b, e, p.z as f64 - h_ref));
    for p in pts {
        if let Some((b, e, h)) = section(p) {
            fits[b].add(e, h);
            e_sum[b] += e;
        }
    }
    // Each section's centre from the half-disc model: the direction to the camera in
    // the section's plane, the radius from the extent across it (the silhouette), and
    // the visible points' mean sitting pi/4 of the radius toward the camera. Sturdier
    // than the algebraic circle's centre, whose radius a not-quite-round half arc
    // leaves loose.
    let e_cam = -(d.x * g.y - d.y * g.x);
    let h_cam = camera.height_m - h_ref;
    let mut toward = [Vector2::zeros(); BINS];
    let mut across = [(f64::INFINITY, f64::NEG_INFINITY); BINS];
    for (i, f) in fits.iter().enumerate() {
        if f.n >= MIN_SECTION_POINTS {
            let (me, mh) = (f.sx / f.n, f.sy / f.n);
            toward[i] = Vector2::new(e_cam - me, h_cam - mh)
                .try_normalize(1e-9)
                .unwrap_or(Vector2::x());
        }
    }
    for p in pts {
        if let Some((b, e, h)) = section(p) {
            let u = toward[b].y * e - toward[b].x * h;
            across[b] = (across[b].0.min(u), across[b].1.max(u));
        }
    }
    let half_disc = |i: usize| {
        let f = &fits[i];
        let r = 0.5 * (across[i].1 - across[i].0) + 0.5 * camera.spacing_per_m * g.norm();
        let c =
            Vector2::new(f.sx / f.n, f.sy / f.n) - toward[i] * (std::f64::consts::FRAC_PI_4 * r);
        (c.x, c.y, r)
    };
    let axial = view.dot(&d).abs() > AXIAL_VIEW_COS;
    let last_bin = (0..BINS).rev().find(|&i| fits[i].n >= MIN_SECTION_POINTS);
    let chuck_from = last_bin.map_or(f64::INFINITY, |lb| {
        T0 + (lb as f64 + 1.0) * BIN_M - chuck_length_m
    });
    let mut centres = [Centre::default(); BINS];
    let mut nc = 0;
    let mut sections = 0;
    for (i, f) in fits.iter().enumerate() {
        if f.n < MIN_SECTION_POINTS {
            continue;
        }
        let t = T0 + (i as f64 + 0.5) * BIN_M;
        // The algebraic circle only vouches that the section is round.
        let (cx, cy, r) = half_disc(i);
        let noise = 2.0 * camera.depth_sigma_m;
        let circle = f.solve();
        let round = circle.is_some_and(|(_, _, rk, rms)| {
            SECTION_RADIUS_M.contains(&r)
                && rms < ROUND_RMS_M + ROUND_RMS_PER_RADIUS * rk + noise
                && (rk - r).abs() < ROUND_RADIUS_AGREE * r + ROUND_RMS_M + noise
        });
        centres[nc] = match round {
            true => {
                sections += 1;
                // The chuck tapers: seen obliquely, more or less than half of a section
                // shows, which shifts the half-disc centre; the algebraic circle is
                // exact on a round section whatever arc shows.
                let in_chuck = t >= chuck_from;
                let kasa = circle.filter(|_| in_chuck);
                let (cx, cy) = kasa.map_or((cx, cy), |(kx, ky, _, _)| (kx, ky));
                Centre {
                    t_m: t,
                    lateral_m: cx,
                    weight: 1.0,
                    in_chuck,
                    height_m: cy + h_ref,
                }
            }
            // An end face seen head-on is symmetric about the axis: use its middle.
            false if axial => Centre {
                t_m: t,
                lateral_m: e_sum[i] / f.n,
                weight: 0.5,
                in_chuck: false,
                height_m: f64::NAN,
            },
            false => continue,
        };
        nc += 1;
    }
    (centres, nc, sections)
}

/// Slope of section-centre height over the chuck length, as an angle; 0 if too few.
fn fit_tilt(centres: &[(f64, f64)]) -> f64 {
    if centres.len() < 3 {
        return 0.0;
    }
    let n = centres.len() as f64;
    let (st, sh) = centres
        .iter()
        .fold((0.0, 0.0), |a, c| (a.0 + c.0, a.1 + c.1));
    let (mt, mh) = (st / n, sh / n);
    let (mut stt, mut sth) = (0.0, 0.0);
    for (t, h) in centres {
        stt += (t - mt) * (t - mt);
        sth += (t - mt) * (h - mh);
    }
    if stt < 4e-4 {
        return 0.0;
    }
    (sth / stt).atan().clamp(-0.5, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seen from behind and above: a dense back face 7.5 cm behind the grip, and the top
    /// of the body running away from the camera, its chuck hidden behind the housing so
    /// that it seems to end as near as the back. The far side is the chuck.
    #[test]
    fn sign_from_behind_trusts_the_near_end() {
        let mut pts = Vec::new();
        for i in 0..300 {
            // Back face, with depth noise along the view.
            let t = -0.075 - 0.004 * ((i % 7) as f32 - 3.0) / 3.0;
            pts.push(PlanePt::new(0.01 * ((i % 5) as f32 - 2.0), t, 0.2));
        }
        for i in 0..80 {
            pts.push(PlanePt::new(0.0, -0.06 + 0.15 * i as f32 / 80.0, 0.23));
        }
        let (g, view) = (Vector2::zeros(), Vector2::y());
        // +y leads away from the camera; either starting sign must end pointing away.
        for d in [Vector2::y(), -Vector2::y()] {
            let (s, _) = resolve_sign(&pts, g, d, view, 0.045, 0.095, false).unwrap();
            assert!(s.y > 0.9, "from {d:?}: {s:?}");
        }
        // Seen from the front, the chuck's end comes toward the camera, reaching far, and
        // the back of the housing 7 cm the other way.
        let flipped: Vec<PlanePt> = pts
            .iter()
            .map(|p| PlanePt::new(p.x, if p.y < 0.0 { -1.9 } else { -0.8 } * p.y, p.z))
            .collect();
        let (s, _) = resolve_sign(&flipped, g, Vector2::y(), -view, 0.045, 0.095, false).unwrap();
        assert!(s.y > 0.9, "{s:?}");
    }

    /// Seen along the axis, a near end as long as a chuck and a far end as long (within
    /// 2 cm) cannot both be: refused, whatever the starting sign.
    #[test]
    fn sign_with_both_ends_chuck_long_is_refused() {
        // Near end 12.5 cm from the grip, far end 13 cm.
        let mut pts = Vec::new();
        for i in 0..=200 {
            let t = -0.125 + 0.255 * i as f32 / 200.0;
            pts.push(PlanePt::new(0.0, t, 0.23));
        }
        let (g, view) = (Vector2::zeros(), Vector2::y());
        for d in [Vector2::y(), -Vector2::y()] {
            let r = resolve_sign(&pts, g, d, view, 0.045, 0.095, false);
            assert!(matches!(r, Err(Refusal::BothEndsChuckLong)), "{r:?}");
        }
        // With the far end 4 cm longer, it is the chuck.
        let longer: Vec<PlanePt> = pts
            .iter()
            .map(|p| PlanePt::new(p.x, if p.y > 0.0 { 1.3 } else { 1.0 } * p.y, p.z))
            .collect();
        let (s, _) = resolve_sign(&longer, g, Vector2::y(), view, 0.045, 0.095, false).unwrap();
        assert!(s.y > 0.9, "{s:?}");
    }

    /// The same view from behind, with the near end cut off by the camera's minimum range
    /// 6 cm from the grip: that short end no longer says it is the back, and nothing else
    /// tells. Cut 12 cm from the grip, only a chuck reaches that far.
    #[test]
    fn sign_with_the_near_end_cut_off() {
        let body = |cut_m: f32| {
            let mut pts = Vec::new();
            for i in 0..300 {
                pts.push(PlanePt::new(0.01 * ((i % 5) as f32 - 2.0), -cut_m, 0.2));
            }
            for i in 0..80 {
                pts.push(PlanePt::new(0.0, -cut_m + 0.13 * i as f32 / 80.0, 0.23));
            }
            pts
        };
        let (g, view) = (Vector2::zeros(), Vector2::y());
        let short = body(0.06);
        let r = resolve_sign(&short, g, Vector2::y(), view, 0.045, 0.095, true);
        assert!(matches!(r, Err(Refusal::NearEndCut)), "{r:?}");
        assert!(resolve_sign(&short, g, Vector2::y(), view, 0.045, 0.095, false).is_ok());
        let long = body(0.12);
        let (s, _) = resolve_sign(&long, g, Vector2::y(), view, 0.045, 0.095, true).unwrap();
        assert!(s.y < -0.9, "the near end is the chuck: {s:?}");
    }
}
