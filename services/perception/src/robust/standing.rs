//! A drill standing on its battery: grip band from the height profile, chuck axis from the
//! body above it, grip centre from the visible half of the grip's cross-sections
//! ([`super::standing_grip`]).
//!
//! The chuck direction, in order: a coarse mirror plane through the grip from free space
//! ([`super::symmetry`]); cross-sections across it ([`super::axis::refine`]); the top ridge
//! ([`super::ridge`]), fused with them or, when long and far from them, chosen by how
//! much of the body runs along it; the fine mirror plane by agreement
//! ([`super::mirror`]), weighted by the view and its support, or chosen outright from the
//! coarse line when the sections followed a side handle away; the sign last
//! ([`super::axis::resolve_sign`]); a line the body runs across is refused.

use nalgebra::{Vector2, Vector3};

use super::axis::{AxisFit, CameraGeometry, refine, resolve_sign, strip_score};
use super::mirror::{NEAR, WIDE, fit_plane};
use super::profile::{Band, MAX_SLICES, Profile, find_band, find_band_in};
use super::ridge::{RidgeFit, fuse};
use super::standing_grip::{GripShape, grip_centre, grip_centre_cut};
use super::standing_hidden::HiddenBand;
use super::symmetry::FreeSpace;
use super::tuning::{
    ACROSS_EXCESS_M, ALT_COS, ALT_MARGIN, ALT_STRIP_SHARE, AXIAL_FINE_NARROW_DEG,
    AXIAL_FINE_WIDE_DEG, BODY_REF_ABOVE_BAND_M, COARSE_DIRECTION, CONTRAST, END_ON_VIEW_COS,
    FAR_COS, FINE_DIRECTION, FULL_EVIDENCE_SECTIONS, GRIP_BEHIND_BATTERY_M, HIDDEN_ELEVATION_RAD,
    HIDDEN_MAX_BATTERY_WIDTH_M, HIDDEN_MAX_FOOT_FRAC, HIDDEN_MIN_BATTERY_LENGTH_M,
    HIDDEN_MIN_END_ON_COS, HIDDEN_MIN_TOP_POINTS, LOW_CORE, MAX_END_FACE_ALONG_M,
    MAX_END_ON_WIDTH_M, MAX_GRIP_FOOT_FRAC, MAX_MIRROR_WEIGHT, MIN_ALT_HITS, MIN_BODY_ALONG_M,
    MIN_BODY_POINTS, MIN_PART_CONTRAST, MIN_SLICE_POINTS, MIRROR_FROM_VIEW_COS,
    MIRROR_RAMP_VIEW_COS, MIRROR_SUPPORT_FROM_HITS, MIRROR_SUPPORT_RAMP_HITS, MIRROR_TAU_M,
    NEAR_CUT_MARGIN_M, NEAR_CUT_POINTS, NO_PLANE_HITS, OBLIQUE_PROBE_SECTIONS,
    OBLIQUE_PROBE_VIEW_COS, RIDGE_FLOOR, RIDGE_FLOOR_LIMB, RIDGE_FLOOR_SIDE_ON,
    RIDGE_LIMB_ABOVE_TOP_M, SIDE_VIEW_COS, STRIP_GAIN, UNREFINED_FINE_DEG,
};
use super::{PartFit, PlanePt};
use crate::{EstimateError, Refusal, RobustConfig};

/// Reused storage of the standing fit.
#[derive(Debug)]
pub(crate) struct StandingBuffers {
    pub profile: Box<Profile>,
    pub grip: Box<Profile>,
    pub body: Vec<PlanePt>,
    pub lower: Vec<PlanePt>,
    /// Scratch for [`span_m`] and the hidden-grip fit's strip lengths.
    pub spans: Vec<f32>,
}

/// The standing fit: part split -> grip centre -> chuck line -> sign, each a step below.
pub(crate) fn fit(
    cfg: &RobustConfig,
    pts: &[PlanePt],
    fs: &FreeSpace,
    slice_m: f32,
    spacing_per_m: f64,
    bufs: &mut StandingBuffers,
) -> Result<PartFit, EstimateError> {
    let StandingBuffers {
        profile,
        grip,
        body,
        lower,
        spans,
    } = bufs;
    let (view, lat) = view_axes(pts);
    let (band, fallback) = split_parts(cfg, pts, view, lat, slice_m, profile)?;
    let shape = GripShape {
        aspect: cfg.grip_aspect,
        spacing_per_m,
        drop_slivers: fallback,
    };
    let g0 = grip_centre(profile, &band, view, lat, None, &shape).ok_or(
        EstimateError::TooFewPoints {
            found: 0,
            needed: 4,
            rule: Refusal::NoGripCentre,
        },
    )?;
    let top_m = split_body(pts, band.lo, band.hi, MAX_GRIP_FOOT_FRAC, body, lower)?;
    let ctx = AxisContext::new(cfg, fs, body, lower, view, band.hi, g0, spacing_per_m);
    let line = chuck_line(&ctx, pts, g0, top_m, |d| {
        grip_centre_cut(pts, &band, view, lat, d, g0, &shape, grip).unwrap_or(g0)
    });
    // The evidence is the margin of the sign that was kept, the final line's: the coarse
    // line's margin, taken before, was nil on 21 standing poses of the development set of
    // which 4 were reversed, while 7 of the 11 whose final margin is nil were (random seeds
    // 0-9, 5,000 frames, detector boxes).
    let (dir, sign_margin) = chuck_sign(&ctx, &line, spans)?;
    let (g, fit) = (line.grip, line.fit);
    let (c, s) = (fit.tilt_rad.cos(), fit.tilt_rad.sin());
    Ok(PartFit {
        grip: Vector3::new(g.x, g.y, 0.5 * (band.lo + band.hi) as f64),
        axis: Vector3::new(dir.x * c, dir.y * c, s),
        contrast: band.contrast() as f64,
        axis_evidence: (0.5 * line.strip_frac
            + 0.5 * (fit.sections as f64 / FULL_EVIDENCE_SECTIONS).min(1.0))
            * (0.5 + 0.5 * sign_margin)
            * (0.5 + 0.5 * line.agreement),
        sign_margin,
        path: crate::FitPath::Standing,
        lying_body: 1.0,
    })
}

/// The standing fit for a grip hidden behind the body ([`super::standing_hidden`]): where
/// the part split finds no grip band and the height profile is empty where the grip would
/// be; `None` where it is not (the fit in view is then the one to report).
pub(crate) fn fit_hidden_grip(
    cfg: &RobustConfig,
    pts: &[PlanePt],
    fs: &FreeSpace,
    slice_m: f32,
    spacing_per_m: f64,
    bufs: &mut StandingBuffers,
) -> Option<Result<PartFit, EstimateError>> {
    let (view, lat) = view_axes(pts);
    split_parts(cfg, pts, view, lat, slice_m, &mut bufs.profile).err()?;
    let parts = HiddenParts {
        band: HiddenBand::find(&bufs.profile)?,
        view,
        spacing_per_m,
    };
    Some(fit_hidden(cfg, pts, fs, &parts, bufs))
}

/// What the hidden-grip fit starts from.
struct HiddenParts {
    band: HiddenBand,
    view: Vector2<f64>,
    spacing_per_m: f64,
}

/// The standing fit with the grip hidden ([`super::standing_hidden`]): the body above the
/// empty band gives the chuck line as in full view, the battery below it the grip, placed
/// behind the battery's middle, which way depending on the sign; the sign is read from the
/// battery's middle and kept only where the grip it places reads the same.
fn fit_hidden(
    cfg: &RobustConfig,
    pts: &[PlanePt],
    fs: &FreeSpace,
    parts: &HiddenParts,
    bufs: &mut StandingBuffers,
) -> Result<PartFit, EstimateError> {
    let StandingBuffers {
        body, lower, spans, ..
    } = bufs;
    let (hidden, view) = (&parts.band, parts.view);
    let no_top = EstimateError::TooFewPoints {
        found: 0,
        needed: HIDDEN_MIN_TOP_POINTS,
        rule: Refusal::HiddenStandingNoBatteryTop,
    };
    let g0 = hidden
        .battery_top(pts, view, spans)
        .ok_or(no_top.clone())?
        .middle();
    let top_m = split_body(pts, hidden.lo, hidden.hi, HIDDEN_MAX_FOOT_FRAC, body, lower)?;
    let ctx = AxisContext::new(
        cfg,
        fs,
        body,
        lower,
        view,
        hidden.hi,
        g0,
        parts.spacing_per_m,
    );
    let line = chuck_line(&ctx, pts, g0, top_m, |d| {
        hidden.place(pts, d, spans).unwrap_or(g0)
    });
    // The sign from the battery's middle, where the grip is placed from: a grip placed
    // with either sign moves the reaches by twice its offset, and the reaches then agree
    // with whichever sign placed it (on 7 of 8 development frames both did). Kept only if
    // the grip it places agrees.
    let top = hidden
        .battery_top(pts, line.dir, spans)
        .ok_or(no_top.clone())?;
    // A battery top seen only in part (the body over it) puts its middle where the part
    // seen ends: 1.6-2.4 cm long along the chuck on the development frames whose grips were
    // then 2.4-3.5 cm off, 9-15 cm where they were within 1.7 cm. One wider than a battery
    // holds clutter beside it (a can's top: 9.2-10.4 cm wide, 5.8 cm off on household seed 0;
    // 5.9-8.8 cm on the random frames posed well).
    if top.length_m() < HIDDEN_MIN_BATTERY_LENGTH_M || top.width_m() > HIDDEN_MAX_BATTERY_WIDTH_M {
        return Err(no_top);
    }
    let middle = top.middle();
    let (dir, _) = chuck_sign(
        &ctx,
        &ChuckLine {
            grip: middle,
            ..line
        },
        spans,
    )?;
    let g = middle - dir * GRIP_BEHIND_BATTERY_M;
    let (again, sign_margin) = chuck_sign(&ctx, &ChuckLine { grip: g, ..line }, spans)?;
    if again.dot(&dir) <= 0.0 {
        return Err(EstimateError::OrientationUndetermined {
            rule: Refusal::HiddenStandingNoChuckEnd,
        });
    }
    // The body hides the grip only from in front of an end and from above: seen from the
    // side or level, an empty band is something else's doing (see `HIDDEN_ELEVATION_RAD`).
    let height_m = hidden.grip_height_m();
    let elevation_rad = (ctx.cam.height_m - height_m).atan2(g.norm());
    if view.dot(&dir).abs() < HIDDEN_MIN_END_ON_COS
        || !HIDDEN_ELEVATION_RAD.contains(&elevation_rad)
    {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::HiddenStandingNotFromAbove,
        });
    }
    let fit = line.fit;
    let (c, s) = (fit.tilt_rad.cos(), fit.tilt_rad.sin());
    Ok(PartFit {
        grip: Vector3::new(g.x, g.y, height_m),
        axis: Vector3::new(dir.x * c, dir.y * c, s),
        contrast: CONTRAST,
        axis_evidence: (0.5 * line.strip_frac
            + 0.5 * (fit.sections as f64 / FULL_EVIDENCE_SECTIONS).min(1.0))
            * (0.5 + 0.5 * sign_margin)
            * (0.5 + 0.5 * line.agreement),
        sign_margin,
        path: crate::FitPath::StandingHiddenGrip,
        lying_body: 1.0,
    })
}

/// Horizontal viewing direction (from the camera's foot, the plane origin) and lateral.
fn view_axes(pts: &[PlanePt]) -> (Vector2<f64>, Vector2<f64>) {
    let view = super::centroid_xy(pts)
        .try_normalize(1e-9)
        .unwrap_or(Vector2::y());
    (view, Vector2::new(view.y, -view.x))
}

/// The grip band [`fit`]'s part split finds on `pts` or, with `hidden`, the empty band
/// [`fit_hidden_grip`] placed the grip in, as (bottom, top) heights, for [`super::trace`]:
/// the same computation on the same points, so the same band.
pub(super) fn grip_band(
    cfg: &RobustConfig,
    pts: &[PlanePt],
    slice_m: f32,
    profile: &mut Profile,
    hidden: bool,
) -> Option<(f32, f32)> {
    let (view, lat) = view_axes(pts);
    let split = split_parts(cfg, pts, view, lat, slice_m, profile);
    if hidden {
        split.err()?;
        HiddenBand::find(profile).map(|b| (b.lo, b.hi))
    } else {
        split.ok().map(|(b, _)| (b.lo, b.hi))
    }
}

/// Part split: the height profile of the drill (slices up the support normal) and the
/// grip band in it; with whether the fallback search found it.
fn split_parts(
    cfg: &RobustConfig,
    pts: &[PlanePt],
    view: Vector2<f64>,
    lat: Vector2<f64>,
    slice_m: f32,
    profile: &mut Profile,
) -> Result<(Band, bool), EstimateError> {
    profile.reset(0.0, slice_m);
    for p in pts {
        let q = Vector2::new(p.x as f64, p.y as f64);
        profile.add(p.z, q.dot(&lat) as f32, q.dot(&view) as f32);
    }
    // Width = the larger of the lateral and depth extents: one of them is long for the
    // battery and the body from any side, and both are short for the grip.
    let mut width = [f32::NAN; MAX_SLICES];
    for (w, s) in width.iter_mut().zip(&profile.slices[..profile.len]) {
        if s.count >= MIN_SLICE_POINTS {
            *w = (s.s_max - s.s_min).max(s.r_max - s.r_min);
        }
    }
    band_of(profile, &width[..profile.len], cfg.band_jump_m as f32, pts)
}

/// The body (above the grip band `lo..hi`) and what is below its top into `body` and
/// `lower`; the body's top height. Refuses a body too sparse to fit, and a band starting
/// higher than `max_foot_frac` of the drill's height.
fn split_body(
    pts: &[PlanePt],
    lo: f32,
    hi: f32,
    max_foot_frac: f64,
    body: &mut Vec<PlanePt>,
    lower: &mut Vec<PlanePt>,
) -> Result<f64, EstimateError> {
    body.clear();
    body.extend(pts.iter().filter(|p| p.z > hi).copied());
    lower.clear();
    lower.extend(pts.iter().filter(|p| p.z <= hi).copied());
    if body.len() < MIN_BODY_POINTS {
        return Err(EstimateError::TooFewPoints {
            found: body.len(),
            needed: MIN_BODY_POINTS,
            rule: Refusal::TooFewBodyPoints,
        });
    }
    // The ground truth's grip starts at the battery top, below 45 % of the drill's height
    // on every drill we know; a band starting higher is a narrow piece of the body (a
    // motor housing seen end-on) and everything derived from it would be wrong.
    let top_m = body.iter().map(|p| p.z).fold(f32::NEG_INFINITY, f32::max) as f64;
    if lo as f64 > max_foot_frac * top_m {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::GripBandTooHigh,
        });
    }
    Ok(top_m)
}

/// The chuck line through the corrected grip, unsigned in principle (the coarse sign
/// rides along), with the evidence for it.
#[derive(Clone, Copy)]
struct ChuckLine {
    grip: Vector2<f64>,
    dir: Vector2<f64>,
    fit: AxisFit,
    /// Coarse search: the body's share in the line's strip.
    strip_frac: f64,
    /// How well the top ridge agreed with the sections.
    agreement: f64,
}

/// Chuck direction: coarse mirror search, sections through the grip corrected for the
/// view (`grip_with`), the top ridge, then the fine mirror plane.
fn chuck_line(
    ctx: &AxisContext,
    pts: &[PlanePt],
    g0: Vector2<f64>,
    top_m: f64,
    grip_with: impl FnMut(Vector2<f64>) -> Vector2<f64>,
) -> ChuckLine {
    let (view, cam, body) = (ctx.view, ctx.cam, ctx.body);
    let (d1, strip_frac) = ctx.coarse(g0);
    // The grip correction depends on the view angle to the axis: once the axis is known,
    // redo it with the trigger cut; then the axis through the corrected grip.
    let (g, fit) = ctx.direction(g0, d1, grip_with);
    let ridge = super::ridge::ridge(body, g, fit.dir, cam.depth_sigma_m);
    // A camera below the body's top sees its crest only as a limb, which leans toward it
    // by an amount that follows the body's radius: trust the ridge less. Seen square to
    // the axis that lean is all in depth, the one coordinate the direction is read from
    // there, while the sections' line is taken by consensus: less still.
    let ridge_floor = if view.dot(&fit.dir).abs() < SIDE_VIEW_COS {
        RIDGE_FLOOR_SIDE_ON
    } else if cam.height_m < top_m + RIDGE_LIMB_ABOVE_TOP_M {
        RIDGE_FLOOR_LIMB
    } else {
        RIDGE_FLOOR
    };
    let (mut fused, agreement) = fuse(&fit, ridge.as_ref(), ridge_floor);
    // A long ridge far from the sections, though not tight enough to overrule them on its
    // own: the line the body runs along decides (seen from the side, the coarse search
    // can take the plane across the drill, which the sections then cannot leave).
    if let Some(r) = ridge.filter(|r| r.is_long() && r.dir.dot(&fused).abs() < FAR_COS)
        && ctx.strip(g, r.dir) > STRIP_GAIN * ctx.strip(g, fused)
    {
        fused = aligned(r.dir, fused);
    }
    let dir = ctx.mirror_direction(pts, g, d1, fused, ridge.as_ref());
    ChuckLine {
        grip: g,
        dir,
        fit,
        strip_frac,
        agreement,
    }
}

/// Chuck sign on the final line, and the check that the body runs along it.
fn chuck_sign(
    ctx: &AxisContext,
    line: &ChuckLine,
    spans: &mut Vec<f32>,
) -> Result<(Vector2<f64>, f64), EstimateError> {
    let (cfg, body, view, g) = (ctx.cfg, ctx.body, ctx.view, line.grip);
    // The coarse line can be tens of degrees off; its sign is judged again on the final
    // line, whose view angle decides which end is the trustworthy near one.
    let half_w = cfg.axis_strip_half_width_m;
    let (signed, margin) = resolve_sign(
        body,
        g,
        line.dir,
        view,
        half_w,
        cfg.tip_reach_m,
        ctx.near_cut,
    )
    .map_err(|rule| EstimateError::OrientationUndetermined { rule })?;
    let dir = aligned(line.dir, signed);
    // Off the axis, the body shows its length along it: 16 cm or more on every drill we
    // have. A line along which it spans less than 12 cm, and more across, is the plane
    // across the drill, which the coarse search can take from the side (and from afar,
    // end-on, that plane too sends every reflection behind the drill). Along the line, the
    // body shows its end face: 5-7 cm wide, 17 cm at most with a side handle (random
    // sets); far wider, it is a drill seen from the side whose length runs across it.
    let along = span_m(body, g, dir, spans);
    let across = |spans: &mut Vec<f32>| span_m(body, g, Vector2::new(-dir.y, dir.x), spans);
    let runs_across = if view.dot(&dir).abs() < END_ON_VIEW_COS {
        along < MIN_BODY_ALONG_M && across(spans) > along + ACROSS_EXCESS_M
    } else {
        along < MAX_END_FACE_ALONG_M && across(spans) > MAX_END_ON_WIDTH_M
    };
    if runs_across {
        return Err(EstimateError::OrientationUndetermined {
            rule: Refusal::BodyAcrossChuckLine,
        });
    }
    Ok((dir, margin))
}

/// The grip band; where the first search fails or lands too high on the drill (seen from
/// above, the grip under the body's overhang is sparse and a narrow piece of the body can
/// look like it), search again for a core where the battery tops are on all our drills,
/// 15-45 % of the height, accepting sparser slices.
fn band_of(
    profile: &Profile,
    width: &[f32],
    jump_m: f32,
    pts: &[PlanePt],
) -> Result<(Band, bool), EstimateError> {
    let top = pts.iter().map(|p| p.z).fold(f32::NEG_INFINITY, f32::max);
    let first = find_band(profile, width, MIN_PART_CONTRAST as f32, jump_m);
    if let Ok(b) = first
        && (b.lo as f64) <= MAX_GRIP_FOOT_FRAC * top as f64
    {
        return first.map(|b| (b, false));
    }
    find_band_in(profile, width, MIN_PART_CONTRAST as f32, jump_m, LOW_CORE)
        .map(|b| (b, true))
        .or(first.map(|b| (b, false)))
}

/// What the chuck-direction stages share.
struct AxisContext<'a> {
    cfg: &'a RobustConfig,
    fs: &'a FreeSpace<'a>,
    body: &'a [PlanePt],
    lower: &'a [PlanePt],
    /// The body's end toward the camera may be cut off by its minimum range.
    near_cut: bool,
    view: Vector2<f64>,
    h_ref: f64,
    cam: CameraGeometry,
}

impl<'a> AxisContext<'a> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        cfg: &'a RobustConfig,
        fs: &'a FreeSpace<'a>,
        body: &'a [PlanePt],
        lower: &'a [PlanePt],
        view: Vector2<f64>,
        band_hi_m: f32,
        g0: Vector2<f64>,
        spacing_per_m: f64,
    ) -> Self {
        let range_m = g0.norm().hypot(fs.basis.origin.norm());
        let cam = CameraGeometry {
            height_m: fs.basis.origin.norm(),
            spacing_per_m,
            depth_sigma_m: cfg.depth_sigma_m(range_m),
        };
        // A face of the body at the camera's minimum range is where the range cut it off.
        let at_min_range = body
            .iter()
            .filter(|p| fs.basis.point(&p.cast::<f64>()).z < cfg.min_range_m + NEAR_CUT_MARGIN_M)
            .count();
        Self {
            cfg,
            fs,
            body,
            lower,
            near_cut: at_min_range >= NEAR_CUT_POINTS,
            view,
            h_ref: band_hi_m as f64 + BODY_REF_ABOVE_BAND_M,
            cam,
        }
    }

    /// Strip score of the body along `d` through `g` (sparse sample).
    fn strip(&self, g: Vector2<f64>, d: Vector2<f64>) -> f64 {
        let stride = (self.body.len() / 160).max(1);
        strip_score(self.body, stride, g, d, self.cfg.axis_strip_half_width_m)
    }

    /// Mirror-plane search over `steps` angles from `start`: free space of the mirrored
    /// battery and grip (no side handle down there) against the body in the strip.
    fn search(
        &self,
        g: Vector2<f64>,
        start: f64,
        step: f64,
        steps: usize,
        sample: usize,
    ) -> Vector2<f64> {
        let w = self.cfg.strip_weight;
        self.fs
            .search(self.lower, g, start, step, steps, sample, |d| {
                w * self.strip(g, d)
            })
            .0
    }

    /// Coarse signed direction through the grip `g0` and the body's share in its strip.
    /// 4° on a sparse sample, then 1° around the best: it only has to
    /// land within reach of the refinement, and it is the costliest step (a depth look-up
    /// per point).
    fn coarse(&self, g0: Vector2<f64>) -> (Vector2<f64>, f64) {
        let (coarse, fine) = (COARSE_DIRECTION, FINE_DIRECTION);
        let d = self.search(g0, 0.0, coarse.step_rad, coarse.steps, coarse.samples);
        let from = angle(d) - coarse.step_rad;
        let d = self.search(g0, from, fine.step_rad, fine.steps, fine.samples);
        let strip_frac = (self.strip(g0, d) / self.body.len() as f64).clamp(0.0, 1.0);
        let half_w = self.cfg.axis_strip_half_width_m;
        // Undecided here, the final line's sign decides (or refuses).
        let d = resolve_sign(
            self.body,
            g0,
            d,
            self.view,
            half_w,
            self.cfg.tip_reach_m,
            self.near_cut,
        )
        .map_or(d, |(signed, _)| signed);
        (d, strip_frac)
    }

    /// The final direction from the fused one: the fine mirror plane, weighted by the
    /// view and its support, or chosen outright from the coarse line `d1`.
    ///
    /// Seen off the side, the sections and the ridge lean with the visible half of a body
    /// that is not quite round; the mirror plane much less (see [`super::mirror`]). From the
    /// side it has little to compare, and on the random set it is then worse than the
    /// sections: it takes over from 0.3 to 0.6 of the view along the axis, once 40 to 100
    /// reflections agree, up to [`MAX_MIRROR_WEIGHT`], and is not fitted where its weight
    /// would be nil.
    ///
    /// The sections can follow a side handle tens of degrees away from the coarse line,
    /// beyond the fine fit's reach: then the mirror plane decides between them, from the
    /// coarse line too, if the body still runs along it, unless a long tight ridge backs
    /// the sections (the plane across the drill, seen from the side, can agree as well).
    fn mirror_direction(
        &self,
        pts: &[PlanePt],
        g: Vector2<f64>,
        d1: Vector2<f64>,
        fused: Vector2<f64>,
        ridge: Option<&RidgeFit>,
    ) -> Vector2<f64> {
        let obliqueness = ((self.view.dot(&fused).abs() - MIRROR_FROM_VIEW_COS)
            / MIRROR_RAMP_VIEW_COS)
            .clamp(0.0, 1.0);
        let ridge_backs = ridge.is_some_and(|r| r.is_tight() && r.dir.dot(&fused).abs() > ALT_COS);
        let try_alt = fused.dot(&d1).abs() < ALT_COS && !ridge_backs;
        let mirror = (obliqueness > 0.0 || try_alt)
            .then(|| fit_plane(self.fs, pts, g, fused, MIRROR_TAU_M, NEAR));
        if try_alt {
            let alt = fit_plane(self.fs, pts, g, d1, MIRROR_TAU_M, NEAR);
            let to_beat = mirror.map_or(0.0, |m| m.score.max(0.0)) + ALT_MARGIN;
            if alt.hits >= MIN_ALT_HITS
                && alt.score > to_beat
                && self.strip(g, alt.dir) >= ALT_STRIP_SHARE * self.strip(g, fused)
            {
                // Tens of degrees apart, the two are alternatives, not estimates to average.
                return aligned(alt.dir, fused);
            }
            // No reflection agrees near either line: from the side that is expected, but
            // seen obliquely it means both lines are far off (a side handle took the coarse
            // search and the sections further still). A plane that many reflections agree
            // with, along which the body still runs, is then the drill's.
            if alt.hits < NO_PLANE_HITS && mirror.is_none_or(|m| m.hits < NO_PLANE_HITS) {
                let wide = fit_plane(self.fs, pts, g, d1, MIRROR_TAU_M, WIDE);
                if wide.hits >= MIN_ALT_HITS
                    && wide.score > ALT_MARGIN
                    && self.strip(g, wide.dir) >= ALT_STRIP_SHARE * self.strip(g, fused)
                {
                    return aligned(wide.dir, fused);
                }
            }
        }
        match mirror.filter(|m| m.score > 0.0) {
            Some(m) => {
                let support = ((m.hits as f64 - MIRROR_SUPPORT_FROM_HITS)
                    / MIRROR_SUPPORT_RAMP_HITS)
                    .clamp(0.0, 1.0);
                slerp(fused, m.dir, MAX_MIRROR_WEIGHT * obliqueness * support)
            }
            None => fused,
        }
    }

    /// Fine mirror search ±`half_deg` around `around`, signed like `sign`.
    fn fine(
        &self,
        g: Vector2<f64>,
        around: Vector2<f64>,
        half_deg: f64,
        step_deg: f64,
        sign: Vector2<f64>,
    ) -> Vector2<f64> {
        let steps = (2.0 * half_deg / step_deg).round() as usize + 1;
        let d = self.search(
            g,
            angle(around) - half_deg.to_radians(),
            step_deg.to_radians(),
            steps,
            300,
        );
        aligned(d, sign)
    }

    /// Final direction and grip from the coarse `d1`. Seen from near the axis, sections
    /// are end faces and rings that say little about the direction while the mirror test
    /// is at its sharpest: search it finely. Otherwise the cross-sections decide (the
    /// coarse search is loose from the side).
    fn direction(
        &self,
        g0: Vector2<f64>,
        d1: Vector2<f64>,
        mut grip_with: impl FnMut(Vector2<f64>) -> Vector2<f64>,
    ) -> (Vector2<f64>, AxisFit) {
        let refine_at = |g, d| {
            refine(
                self.body,
                g,
                d,
                self.h_ref,
                self.cfg.chuck_length_m,
                self.view,
                &self.cam,
            )
        };
        let mut axial = self.view.dot(&d1).abs() > self.cfg.axial_view_cos;
        if axial {
            // The coarse search can be 20-30° off: an "axial" view whose sections clearly
            // say otherwise (many of them, far from end-on) was an oblique one.
            let probe = refine_at(g0, d1);
            axial = !(probe.refined
                && probe.sections >= OBLIQUE_PROBE_SECTIONS
                && self.view.dot(&probe.dir).abs() < OBLIQUE_PROBE_VIEW_COS);
        }
        if axial {
            let (wide, narrow) = (AXIAL_FINE_WIDE_DEG, AXIAL_FINE_NARROW_DEG);
            let d = self.fine(g0, d1, wide.0, wide.1, d1);
            let g = grip_with(d);
            let d = self.fine(g, d, narrow.0, narrow.1, d1);
            return (
                g,
                AxisFit {
                    dir: d,
                    tilt_rad: 0.0,
                    sections: 0,
                    refined: false,
                },
            );
        }
        let fit1 = refine_at(g0, d1);
        let g = grip_with(fit1.dir);
        let mut fit2 = refine_at(g, fit1.dir);
        if !fit2.refined {
            let (half, step) = UNREFINED_FINE_DEG;
            fit2.dir = self.fine(g, fit2.dir, half, step, d1);
        }
        (g, fit2)
    }
}

/// Extent of `pts` along `d` from the 2nd to the 98th percentile.
fn span_m(pts: &[PlanePt], g: Vector2<f64>, d: Vector2<f64>, scratch: &mut Vec<f32>) -> f64 {
    scratch.clear();
    let (gx, gy, dx, dy) = (g.x as f32, g.y as f32, d.x as f32, d.y as f32);
    scratch.extend(pts.iter().map(|p| (p.x - gx) * dx + (p.y - gy) * dy));
    super::trimmed_range(scratch).map_or(0.0, |(lo, hi)| (hi - lo) as f64)
}

/// `d` signed to point the way of `like`.
fn aligned(d: Vector2<f64>, like: Vector2<f64>) -> Vector2<f64> {
    if d.dot(&like) >= 0.0 { d } else { -d }
}

/// The unit direction a fraction `w` of the way from `a` to `b` (taken in `a`'s sign).
fn slerp(a: Vector2<f64>, b: Vector2<f64>, w: f64) -> Vector2<f64> {
    let b = aligned(b, a);
    let delta = (a.x * b.y - a.y * b.x).atan2(a.dot(&b)) * w;
    super::rotate(a, delta)
}

fn angle(d: Vector2<f64>) -> f64 {
    d.y.atan2(d.x)
}
