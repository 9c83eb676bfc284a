//! The robust method, as [`estimate`] runs it:
//!
//! ```text
//!  depth + box (camera frame)
//!      │ sample_box ........ box samples, the middle 40 % flagged        NoValidDepth
//!      ▼
//!  support_plane ......... RANSAC over normals within max_plane_tilt_deg  NoSupportPlane
//!      │                   of the camera's up, the lowest plane preferred
//!      │                   unless the drill's foot stands on a higher one
//!      │                   (a table); steep views: again within
//!      │                   steep_plane_tilt_deg
//!      ▼
//!  drill_cloud ........... points above the plane, in plane coordinates   NoObjectAbovePlane,
//!      │                   (PlanePt); the drill's component on a floor    TooFewDrillPoints,
//!      │                   grid, chosen again among nearer points         DrillNotFrontmost
//!      ▼
//!  posture_cue ........... 80th / 50th percentile heights
//!      ▼
//!  fit_parts ──standing──▶ standing::fit: part split (profile), grip      PartSplit, GripCentre,
//!      │                   centre, chuck direction (mirror, sections,     ChuckDirection and
//!      │                   ridge), sign                                   ChuckSign rules
//!      │   └─ refused, low enough ─▶ lying (below)
//!      └────lying─────────▶ lying::fit ─▶ joined pieces (lying_join) ─▶  each refusal kept:
//!                           hidden grip (lying_gap)                       FallbacksRefused
//!      │ refused: again without the clutter touching the drill (touching;
//!      │   a body seen lifted keeps the battery under it)
//!      │ no grip band anywhere: standing, grip hidden behind the body     HiddenStanding*
//!      │   (standing_hidden: placed from the battery's top)
//!      │ still refused: again without clutter a gap parts from the drill
//!      │   in its height slices (slice_gaps)
//!      │ still refused: every stage again in the box grown to the object
//!      │   it clips (grow: the box edges the object crosses moved out)
//!      ▼
//!  grasp_in_camera ....... grasp frame back in the camera frame           ChuckAxisVertical,
//!                          at the depth of the box's middle               GripBehindBox
//!      ▼
//!  evidence + confidence . floor, points, parts, axis, sign margin, fit
//!                          path, view elevation -> calibrated
//!                          P(within 2 cm / 10 deg); capped at 0.4 when
//!                          the chuck sign was undecided
//! ```
//!
//! Every refusal names its rule ([`crate::Refusal`]); a rule is decided in one place.
//! Internally points are in plane coordinates ([`PlanePt`]: x lateral, y forward away from
//! the camera, z height above the support), converted back to the camera frame at the end.

mod axis;
mod grow;
mod lying;
mod lying_gap;
mod lying_join;
mod lying_sign;
mod mirror;
mod pieces;
mod profile;
mod ridge;
mod sections;
mod segment;
mod slice_gaps;
mod standing;
mod standing_grip;
mod standing_hidden;
mod stats;
mod symmetry;
mod touching;
pub(crate) mod trace;
mod tuning;

use nalgebra::{Point3, Unit, Vector2, Vector3};
use rand::SeedableRng;
use rand_pcg::Pcg32;

use crate::cloud::{PixelRect, for_each_point, for_each_point_off_edges, stride_for};
use crate::frame::{PlaneBasis, grasp_frame};
use crate::plane::{Plane, PlaneParams, fit_support_plane, inliers_among};
use crate::{
    DepthImage, EstimateError, Evidence, FitPath, GraspEstimate, Posture, Refusal, RobustConfig,
};
use profile::Profile;
use segment::Segmenter;
use touching::Removed;
use tuning::{
    CENTRAL_HALF_FRAC, CONTRAST_SPAN, FLOOR_FRAC_SPAN, FLOOR_FRAC_ZERO, FOOT_FRAC,
    FREE_SPACE_EXTRA_TOL_M, FREE_SPACE_TOL_GAIN, FRONT_GAP_M, GROW_WINDOW_SAMPLES, HIDDEN_DIV,
    MAX_GRIP_BEHIND_BOX_M, MAX_GRIP_OFFSET_M, MIN_OBJECT_DIV, MIN_OBJECT_POINTS, MIN_PART_CONTRAST,
    MIN_PLANE_INLIERS, MIN_SLICE_ROWS, NEAR_QUANTILE_DIV, POINTS_FULL_MULT, RETRY_DIV,
    STEEP_INLIER_GAIN, STEEP_MAX_BELOW_DIV, STEEP_RETRY_BELOW_FRAC, TOUCH_MERGE_M, TOUCH_MIN_SHARE,
    TOUCH_VOXEL_M,
};

/// A point in support-plane coordinates: x lateral, y forward (away from the camera), z
/// height above the plane, metres. Its own type, so that a camera-frame point (a plain
/// `Vector3<f32>`, x right, y down, z forward) cannot be passed where one is expected.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub(crate) struct PlanePt(pub Vector3<f32>);

impl PlanePt {
    #[cfg(test)]
    pub fn new(x: f32, y: f32, z: f32) -> Self {
        Self(Vector3::new(x, y, z))
    }
}

impl std::ops::Deref for PlanePt {
    type Target = Vector3<f32>;
    fn deref(&self) -> &Vector3<f32> {
        &self.0
    }
}

/// What a posture-specific fit found, in plane coordinates.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PartFit {
    pub grip: Vector3<f64>,
    /// Unit chuck direction.
    pub axis: Vector3<f64>,
    /// Neighbour-to-grip width ratio of the part profile.
    pub contrast: f64,
    /// 0..1 support of the axis and its sign.
    pub axis_evidence: f64,
    /// 0..1 how clearly the chuck end was told from the other.
    pub sign_margin: f64,
    pub path: FitPath,
    /// 0..1 how much of a lying drill's body the direction rests on (1 when standing).
    pub lying_body: f64,
}

/// Reused storage of the robust method.
#[derive(Debug)]
pub(crate) struct RobustBuffers {
    plane_pts: Vec<Vector3<f32>>,
    mask: Vec<bool>,
    box_pts: Vec<Vector3<f32>>,
    central: Vec<bool>,
    /// Box samples in the middle of the box's width and its bottom: where the drill meets
    /// its support.
    foot_pts: Vec<Vector3<f32>>,
    objects: Vec<PlanePt>,
    objects_central: Vec<bool>,
    /// All the objects, before the drill's component is chosen.
    objects_all: Vec<PlanePt>,
    heights: Vec<f32>,
    central_fwd: Vec<f32>,
    segmenter: Segmenter,
    /// The middle-of-box flags of `objects` once the drill's component is chosen: a copy,
    /// since the lying fit's join runs the segmenter again and overwrites its own.
    drill_central: Vec<bool>,
    touching: touching::TouchSplit,
    slice_gaps: slice_gaps::SliceGaps,
    standing: standing::StandingBuffers,
    /// The support plane of the last [`estimate_in`], if it found one.
    support_basis: Option<PlaneBasis>,
    grower: grow::Grower,
}

impl RobustBuffers {
    pub fn new(cfg: &RobustConfig) -> Self {
        // Strided sampling overshoots its target by at most one row and column.
        let n = 2 * cfg.max_box_samples + 1024;
        let m = 2 * cfg.max_band_samples + 1024;
        Self {
            plane_pts: Vec::with_capacity(n + m),
            mask: Vec::with_capacity(n + m),
            box_pts: Vec::with_capacity(n),
            central: Vec::with_capacity(n),
            foot_pts: Vec::with_capacity(n),
            objects: Vec::with_capacity(n),
            objects_central: Vec::with_capacity(n),
            objects_all: Vec::with_capacity(n),
            heights: Vec::with_capacity(n),
            central_fwd: Vec::with_capacity(n),
            segmenter: Segmenter::new(n),
            drill_central: Vec::with_capacity(n),
            touching: touching::TouchSplit::new(n),
            slice_gaps: slice_gaps::SliceGaps::new(n),
            standing: standing::StandingBuffers {
                profile: Box::new(Profile::new()),
                grip: Box::new(Profile::new()),
                body: Vec::with_capacity(n),
                lower: Vec::with_capacity(n),
                spans: Vec::with_capacity(n),
            },
            support_basis: None,
            grower: grow::Grower::new(2 * GROW_WINDOW_SAMPLES + 1024),
        }
    }
}

/// The robust method on the box `rect`, and where every fit in it refused after a support
/// plane was found, on the box grown to the object it clips ([`grow`]; the first refusal
/// stays the reported one, the grown box's rules beside it).
pub(crate) fn estimate(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    rect: &PixelRect,
) -> Result<GraspEstimate, EstimateError> {
    let e = match estimate_in(cfg, buf, depth, rect) {
        Ok(g) => return Ok(g),
        Err(e) => e,
    };
    let grown = match buf.support_basis {
        Some(basis) if cfg.grow_box => buf.grower.grown(cfg, depth, rect, &basis),
        _ => None,
    };
    let Some(grown) = grown else {
        return Err(e);
    };
    match estimate_in(cfg, buf, depth, &grown) {
        Ok(mut g) => {
            if let Some(ev) = &mut g.evidence {
                ev.grown_box_px = Some([grown.u0, grown.v0, grown.u1, grown.v1].map(|c| c as u32));
            }
            Ok(g)
        }
        Err(l) => Err(e.then(l)),
    }
}

/// The robust method on the box as given, stage by stage; each stage's refusal ends it
/// (the posture fit has its fallbacks inside [`fit_parts`]).
pub(crate) fn estimate_in(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    rect: &PixelRect,
) -> Result<GraspEstimate, EstimateError> {
    buf.support_basis = None;
    let samples = sample_box(cfg, buf, depth, rect)?;
    let support = support_plane(cfg, buf, depth, rect)?;
    buf.support_basis = Some(support.basis);
    drill_cloud(cfg, buf, &support.basis)?;
    let fit = |buf: &mut RobustBuffers| {
        let cue = posture_cue(cfg, &buf.objects, &mut buf.heights);
        fit_parts(cfg, buf, depth, &support, samples.stride, cue)
    };
    // Clutter against the drill: the fit again without the pieces standing apart from it
    // in space ([`touching`]), where the part fit refused the component, or where a
    // standing fit held but a sizeable piece stands apart (its grip centre pulled toward
    // the clutter). A lying drill is left as it is: its body and battery may lie apart
    // on the floor, the grip between them hidden.
    let n_found = buf.objects.len();
    let fitted = match fit(buf) {
        Ok(parts)
            if cfg.split_touching
                && parts.fit.path == FitPath::Standing
                && without_touching(cfg, buf, TOUCH_MIN_SHARE, false).any()
                && enough_left(cfg, buf) =>
        {
            match fit(buf) {
                Ok(apart) => Fitted::on(apart, buf, false),
                Err(_) => Fitted::in_view(parts, n_found),
            }
        }
        Ok(parts) => Fitted::in_view(parts, n_found),
        Err(e) => refit(cfg, buf, e, fit, |buf: &mut RobustBuffers| {
            hidden_grip(cfg, buf, depth, &support, samples.stride)
        })?,
    };
    finish(cfg, buf, &support, fitted)
}

/// Stage 5 with its fallbacks: the parts, the number of points in the cloud they were
/// fitted on, and whether a fallback reshaped that cloud in a way the fits in view never
/// saw ([`crate::Evidence::cloud_reshaped`]).
struct Fitted {
    parts: Parts,
    cloud_points: usize,
    reshaped: bool,
}

impl Fitted {
    /// `parts` fitted on the drill's cloud as found, of `cloud_points` points.
    fn in_view(parts: Parts, cloud_points: usize) -> Self {
        Self {
            parts,
            cloud_points,
            reshaped: false,
        }
    }

    /// `parts` fitted on the cloud now in `buf.objects`.
    fn on(parts: Parts, buf: &RobustBuffers, reshaped: bool) -> Self {
        Self {
            parts,
            cloud_points: buf.objects.len(),
            reshaped,
        }
    }
}

/// The fallbacks after every fit in view refused with `e`, in order: again without the
/// clutter touching the drill, then, where no fit found a grip band, a standing drill whose
/// grip the body hides, then again without clutter a gap parts from the drill in its
/// height slices. Earlier, the hidden grip would take frames that the fits before it
/// pose well (clutter split off leaves gaps in the profile too). A lifted body that kept
/// its battery, and the slice cut, reshape the cloud ([`Fitted::reshaped`]).
fn refit(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    e: EstimateError,
    mut fit: impl FnMut(&mut RobustBuffers) -> Result<Parts, EstimateError>,
    hidden: impl FnOnce(&mut RobustBuffers) -> Option<Result<Parts, EstimateError>>,
) -> Result<Fitted, EstimateError> {
    let removed = if cfg.split_touching {
        without_touching(cfg, buf, 0.0, true)
    } else {
        Removed::Nothing
    };
    let reshaped = removed == Removed::AroundLiftedBody;
    let e = if removed.any() && enough_left(cfg, buf) {
        match fit(buf) {
            Ok(parts) => return Ok(Fitted::on(parts, buf, reshaped)),
            Err(l) => e.then(l),
        }
    } else {
        e
    };
    if e.rule().stage() != crate::Stage::PartSplit {
        return Err(e);
    }
    let e = match hidden(buf) {
        Some(Ok(parts)) => return Ok(Fitted::on(parts, buf, reshaped)),
        Some(Err(h)) => e.then(h),
        None => e,
    };
    // Last, as it reshapes the cloud every later stage reads: clutter that touches the
    // drill somewhere but stands apart from it at most heights ([`slice_gaps`]).
    if cfg.split_touching && buf.slice_gaps.apart(&mut buf.objects) && enough_left(cfg, buf) {
        return match fit(buf) {
            Ok(parts) => Ok(Fitted::on(parts, buf, true)),
            Err(l) => Err(e.then(l)),
        };
    }
    Err(e)
}

/// Stages 6 and 7 on the parts fitted: the grasp frame in the camera frame, checked against
/// the box, and its evidence and confidence.
fn finish(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    support: &Support,
    fitted: Fitted,
) -> Result<GraspEstimate, EstimateError> {
    let Fitted {
        parts,
        cloud_points,
        reshaped,
    } = fitted;
    let grasp = grasp_in_camera(&support.basis, &parts.fit)?;
    grip_at_box_depth(buf, &grasp.position)?;
    let evidence = evidence(
        cfg,
        support,
        &buf.objects,
        cloud_points,
        reshaped,
        &parts.fit,
        &grasp,
    );
    Ok(GraspEstimate {
        camera_from_grasp: grasp.camera_from_grasp,
        position_m: grasp.position,
        chuck_axis: grasp.chuck,
        floor_normal: grasp.up,
        floor_offset_m: support.plane.offset_m,
        posture: parts.fit.path.posture(),
        confidence: crate::confidence::calibrated(&evidence),
        points_used: parts.points_used,
        evidence: Some(evidence),
    })
}

/// Stage 1's output: the box samples are in `buf.box_pts` (camera frame), flagged in
/// `buf.central` when in the middle of the box.
struct BoxSamples {
    /// Pixel stride of the sampling.
    stride: usize,
}

/// The middle of a box: within `CENTRAL_HALF_FRAC` of its size from its centre, each way.
pub(crate) struct BoxMiddle {
    cu: f32,
    cv: f32,
    hu: f32,
    hv: f32,
}

impl BoxMiddle {
    pub fn of(rect: &PixelRect) -> Self {
        Self {
            cu: (rect.u0 + rect.u1) as f32 * 0.5,
            cv: (rect.v0 + rect.v1) as f32 * 0.5,
            hu: rect.width() as f32 * CENTRAL_HALF_FRAC,
            hv: rect.height() as f32 * CENTRAL_HALF_FRAC,
        }
    }

    /// Whether pixel column `u` is in the middle of the box's width.
    pub fn in_column(&self, u: usize) -> bool {
        (u as f32 - self.cu).abs() <= self.hu
    }

    /// Whether pixel row `v` is in the middle of the box's height.
    pub fn in_row(&self, v: usize) -> bool {
        (v as f32 - self.cv).abs() <= self.hv
    }
}

/// Stage 1: box samples, flagged when in the middle 40 % of the box (the detector centres
/// its box on the drill; clutter enters at the edges).
fn sample_box(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    rect: &PixelRect,
) -> Result<BoxSamples, EstimateError> {
    let stride = stride_for(rect.area(), cfg.max_box_samples);
    let middle = BoxMiddle::of(rect);
    buf.box_pts.clear();
    buf.central.clear();
    buf.foot_pts.clear();
    let foot_from_v = rect.v1 as f32 - rect.height() as f32 * FOOT_FRAC;
    for_each_point_off_edges(depth, rect, stride, cfg.edge_jump_rel as f32, |u, v, p| {
        buf.box_pts.push(p);
        let in_column = middle.in_column(u);
        buf.central.push(in_column && middle.in_row(v));
        if in_column && v as f32 >= foot_from_v {
            buf.foot_pts.push(p);
        }
    });
    if buf.box_pts.is_empty() {
        return Err(EstimateError::NoValidDepth);
    }
    Ok(BoxSamples { stride })
}

/// Stage 2's output.
struct Support {
    plane: Plane,
    basis: PlaneBasis,
    /// Share of the plane samples that are its inliers.
    inlier_frac: f64,
}

/// Stage 2: the support plane, from the box and a band beside and below it.
fn support_plane(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    rect: &PixelRect,
) -> Result<Support, EstimateError> {
    let k = depth.intrinsics;
    buf.plane_pts.clear();
    let step = (buf.box_pts.len() / cfg.max_band_samples.max(1)).max(1);
    buf.plane_pts.extend(buf.box_pts.iter().step_by(step));
    let (w, h) = (k.width as usize, k.height as usize);
    let side = (rect.width() as f64 * cfg.band_side_frac) as usize;
    let below = (rect.height() as f64 * cfg.band_below_frac) as usize;
    let band = PixelRect {
        u0: rect.u0.saturating_sub(side),
        v0: rect.v0,
        u1: (rect.u1 + side).min(w),
        v1: (rect.v1 + below).min(h),
    };
    let band_stride = stride_for(band.area() - rect.area(), cfg.max_band_samples);
    let beside = PixelRect {
        v1: rect.v1,
        ..band
    };
    for_each_point(depth, &beside, band_stride, |u, _, p| {
        if u < rect.u0 || u >= rect.u1 {
            buf.plane_pts.push(p);
        }
    });
    // Below the box is mostly the floor in front of the drill: RANSAC draws from it too.
    let below_from = buf.plane_pts.len();
    let below = PixelRect {
        v0: rect.v1,
        ..band
    };
    for_each_point(depth, &below, band_stride, |_, _, p| buf.plane_pts.push(p));
    let params = |tilt_deg: f64| PlaneParams {
        iterations: cfg.plane_iterations,
        tol_m: cfg.plane_tol_m,
        tol_per_m2: cfg.plane_tol_per_m2,
        min_up_cos: tilt_deg.to_radians().cos(),
    };
    let mut rng = Pcg32::seed_from_u64(cfg.seed);
    let hint = below_from..buf.plane_pts.len();
    let mut fit = |tilt_deg: f64, rng: &mut Pcg32| {
        fit_support_plane(
            &buf.plane_pts,
            hint.clone(),
            &buf.foot_pts,
            &params(tilt_deg),
            rng,
            &mut buf.mask,
        )
        .filter(|f| f.inliers >= MIN_PLANE_INLIERS)
    };
    let mut support = fit(cfg.max_plane_tilt_deg, &mut rng);
    let samples = buf.plane_pts.len().max(1) as f64;
    let explains_little = support
        .as_ref()
        .is_none_or(|s| (s.inliers as f64) < STEEP_RETRY_BELOW_FRAC * samples);
    if cfg.steep_plane_tilt_deg > cfg.max_plane_tilt_deg
        && explains_little
        && let Some(steep) = fit(cfg.steep_plane_tilt_deg, &mut rng)
    {
        let gain = support
            .as_ref()
            .map_or(f64::INFINITY, |s| steep.inliers as f64 / s.inliers as f64);
        // A table under the drill has next to nothing below it; a slanted face of the drill
        // or of clutter has the floor behind it. And it is what the rows below the box see:
        // a slanted surface far behind the drill that outnumbers a grazing floor is not.
        let clear_below = steep.below * STEEP_MAX_BELOW_DIV < steep.inliers;
        let under = &buf.plane_pts[hint.clone()];
        let p50 = params(cfg.max_plane_tilt_deg);
        let under_box = support.as_ref().is_none_or(|s| {
            inliers_among(under, &steep.plane, &p50) >= inliers_among(under, &s.plane, &p50)
        });
        if gain >= STEEP_INLIER_GAIN && clear_below && under_box {
            support = Some(steep);
        }
    }
    let support = support.ok_or(EstimateError::NoSupportPlane)?;
    let plane = support.plane;
    let basis =
        PlaneBasis::new(&plane.normal, plane.offset_m).ok_or(EstimateError::NoSupportPlane)?;
    Ok(Support {
        plane,
        basis,
        inlier_frac: support.inliers as f64 / buf.plane_pts.len().max(1) as f64,
    })
}

/// Stage 3: the drill's points, in plane coordinates, left in `buf.objects` (with every
/// object before the component was chosen in `buf.objects_all`).
fn drill_cloud(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    basis: &PlaneBasis,
) -> Result<(), EstimateError> {
    // Objects: box points above the noise margin and below any drill's height.
    buf.objects.clear();
    buf.objects_central.clear();
    for (p, &c) in buf.box_pts.iter().zip(&buf.central) {
        let q = basis.coords(&p.cast::<f64>());
        let z = p.z as f64;
        let margin = cfg.min_height_m + cfg.min_height_per_m2 * z * z;
        if q.z > margin && q.z < cfg.max_height_m {
            buf.objects.push(PlanePt(q.cast::<f32>()));
            buf.objects_central.push(c);
        }
    }
    if buf.objects.len() < MIN_OBJECT_POINTS.max(buf.box_pts.len() / MIN_OBJECT_DIV) {
        return Err(EstimateError::NoObjectAbovePlane);
    }

    // The drill's component.
    let seed = central_seed(&buf.objects, &buf.objects_central, &mut buf.heights);
    buf.central_fwd.clear();
    buf.central_fwd.extend(
        buf.objects
            .iter()
            .zip(&buf.objects_central)
            .filter(|(_, c)| **c)
            .map(|(p, _)| p.y),
    );
    let merge_cells = merge_cells(cfg);
    buf.objects_all.clear();
    buf.objects_all.extend_from_slice(&buf.objects);
    buf.segmenter.keep_drill(
        &mut buf.objects,
        &buf.objects_central,
        seed,
        cfg.grid_cell_m as f32,
        cfg.floating_m as f32,
        merge_cells,
    );

    // The detector boxes the front-most object: if more than a few of the points in the
    // middle of the box are nearer the camera than the component kept, that component is
    // likely the background seen through a gap in the drill (beside the grip of a drill
    // seen end-on, under the body) that outvoted it: choose again among the nearer points
    // only. Whatever is kept must then have at most 20 % of the middle in front of it, or
    // the drill is hidden.
    let nearer_than = |pts: &[PlanePt], fwd: &[f32]| {
        let front_m = pts.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        fwd.iter().filter(|&&y| y < front_m - FRONT_GAP_M).count()
    };
    if nearer_than(&buf.objects, &buf.central_fwd) * RETRY_DIV > buf.central_fwd.len() {
        let front_m = buf
            .objects
            .iter()
            .map(|p| p.y)
            .fold(f32::INFINITY, f32::min);
        buf.objects.clear();
        buf.objects.extend_from_slice(&buf.objects_all);
        for (p, c) in buf.objects.iter().zip(buf.objects_central.iter_mut()) {
            *c = *c && p.y < front_m - FRONT_GAP_M;
        }
        let seed = central_seed(&buf.objects, &buf.objects_central, &mut buf.heights);
        buf.segmenter.keep_drill(
            &mut buf.objects,
            &buf.objects_central,
            seed,
            cfg.grid_cell_m as f32,
            cfg.floating_m as f32,
            merge_cells,
        );
    }
    let pts = &buf.objects;
    if pts.len() < cfg.min_points {
        return Err(EstimateError::TooFewPoints {
            found: pts.len(),
            needed: cfg.min_points,
            rule: Refusal::TooFewDrillPoints,
        });
    }
    if nearer_than(pts, &buf.central_fwd) * HIDDEN_DIV > buf.central_fwd.len() {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::DrillNotFrontmost,
        });
    }
    buf.drill_central.clear();
    buf.drill_central
        .extend_from_slice(&buf.segmenter.kept_central);
    Ok(())
}

/// Stage 3 again, for the fallback: removes from the drill's component the pieces that
/// stand on the floor apart from it in space, at least `min_share` of the component, and
/// says what went. Below that share nothing is removed. Whether enough points are left to
/// fit again is [`enough_left`]'s to say.
fn without_touching(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    min_share: f32,
    lifted_body: bool,
) -> Removed {
    let params = touching::SplitParams {
        cell_m: TOUCH_VOXEL_M,
        floating_m: cfg.floating_m as f32,
        merge_cells: (TOUCH_MERGE_M / TOUCH_VOXEL_M).ceil() as i32,
        min_share,
        lifted_body,
    };
    buf.touching
        .split(&mut buf.objects, &buf.drill_central, &params)
}

/// Whether a fallback that removed points left enough of the drill's cloud to fit again.
fn enough_left(cfg: &RobustConfig, buf: &RobustBuffers) -> bool {
    buf.objects.len() >= cfg.min_points
}

fn merge_cells(cfg: &RobustConfig) -> i32 {
    (cfg.merge_gap_m / cfg.grid_cell_m).ceil() as i32
}

/// Stage 4: the posture the drill's heights suggest, and the percentiles it came from.
#[derive(Debug, Clone, Copy)]
struct PostureCue {
    posture: Posture,
    h80_m: f64,
    h50_m: f64,
}

/// A lying drill is as high as it is thick (~8 cm), a standing one ~20 cm.
fn posture_cue(cfg: &RobustConfig, pts: &[PlanePt], heights: &mut Vec<f32>) -> PostureCue {
    heights.clear();
    heights.extend(pts.iter().map(|p| p.z));
    let i80 = heights.len() * 4 / 5;
    let h80_m = stats::nth(heights, i80) as f64;
    let h50_m = stats::median(heights) as f64;
    let posture = if h80_m < cfg.lying_height_m {
        Posture::Lying
    } else {
        Posture::Standing
    };
    PostureCue {
        posture,
        h80_m,
        h50_m,
    }
}

/// Stage 5's output: the part fit (its path says the posture) and the points it used.
struct Parts {
    fit: PartFit,
    points_used: usize,
}

/// Stage 5: the posture's fit (part split, grip centre, chuck direction and sign), with
/// the fallbacks: standing -> lying where the heights allow it; lying -> joined pieces ->
/// hidden grip (in [`lying_join::fit_lying`]).
/// The free-space test and the sampling scales the part fits share.
struct FitGeometry<'a> {
    fs: symmetry::FreeSpace<'a>,
    z_med_m: f64,
    slice_m: f64,
    spacing_per_m: f64,
}

fn fit_geometry<'a>(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &'a DepthImage,
    support: &'a Support,
    stride: usize,
) -> FitGeometry<'a> {
    let k = depth.intrinsics;
    let fs = symmetry::FreeSpace {
        depth: depth.depth,
        k,
        basis: &support.basis,
        tol_m: cfg.plane_tol_m + FREE_SPACE_EXTRA_TOL_M,
        tol_per_m2: FREE_SPACE_TOL_GAIN * cfg.plane_tol_per_m2,
        no_return: cfg.mirror_no_return,
    };
    let z_med_m = median_depth(&buf.box_pts, &mut buf.heights);
    FitGeometry {
        fs,
        z_med_m,
        slice_m: profile_slice_m(cfg, stride, z_med_m, k.fy),
        spacing_per_m: stride as f64 / k.fx,
    }
}

/// The standing fit with the grip hidden ([`standing::fit_hidden_grip`]) on the drill's
/// cloud; `None` for a lying drill or a profile that does not show a hidden grip.
fn hidden_grip(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    support: &Support,
    stride: usize,
) -> Option<Result<Parts, EstimateError>> {
    let cue = posture_cue(cfg, &buf.objects, &mut buf.heights);
    if cue.posture != Posture::Standing {
        return None;
    }
    let geo = fit_geometry(cfg, buf, depth, support, stride);
    let pts = &buf.objects;
    let fit = standing::fit_hidden_grip(
        cfg,
        pts,
        &geo.fs,
        geo.slice_m as f32,
        geo.spacing_per_m,
        &mut buf.standing,
    )?;
    Some(fit.and_then(|fit| {
        check_footprint(pts, &fit.grip)?;
        Ok(Parts {
            fit,
            points_used: pts.len(),
        })
    }))
}

fn fit_parts(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    support: &Support,
    stride: usize,
    cue: PostureCue,
) -> Result<Parts, EstimateError> {
    let FitGeometry {
        fs,
        z_med_m: z_med,
        slice_m,
        spacing_per_m,
    } = fit_geometry(cfg, buf, depth, support, stride);
    let pts = &buf.objects;
    let cam = axis::CameraGeometry {
        height_m: support.plane.offset_m,
        spacing_per_m,
        depth_sigma_m: cfg.depth_sigma_m(z_med),
    };
    let mut join = lying_join::LyingJoin {
        all: &mut buf.objects_all,
        flags: &mut buf.objects_central,
        segmenter: &mut buf.segmenter,
        slice_m: slice_m as f32,
        jump_m: cfg.band_jump_m as f32,
        cell_m: cfg.grid_cell_m as f32,
        foot_m: cfg.lying_hidden_foot_m as f32,
        merge_cells: merge_cells(cfg),
        chuck_length_m: cfg.chuck_length_m,
    };
    let lying = |join: &mut lying_join::LyingJoin, standing: &mut standing::StandingBuffers| {
        lying_join::fit_lying(pts, join, standing, &cam)
            .map(|(fit, points_used)| Parts { fit, points_used })
    };
    match cue.posture {
        Posture::Lying => lying(&mut join, &mut buf.standing),
        Posture::Standing => {
            let standing = standing::fit(
                cfg,
                pts,
                &fs,
                slice_m as f32,
                spacing_per_m,
                &mut buf.standing,
            );
            match standing {
                Ok(fit) => {
                    check_footprint(pts, &fit.grip)?;
                    Ok(Parts {
                        fit,
                        points_used: pts.len(),
                    })
                }
                // A lying drill's side handle stands up from the body and lifts the 80th
                // percentile to a standing drill's, not the median (6-7 cm); a standing
                // drill seen in part has a median that low only with its 80th percentile
                // at 16 cm or more. Only where the standing fit fails: standing results
                // stay.
                Err(e)
                    if cue.h80_m < cfg.lying_handle_h80_m && cue.h50_m < cfg.lying_handle_h50_m =>
                {
                    lying(&mut join, &mut buf.standing).map_err(|l| e.then(l))
                }
                Err(e) => Err(e),
            }
        }
    }
}

/// Height of a profile slice: slices must hold a few sample rows, or the grip's narrowest
/// slice is just the sparsest one. Shared with [`trace`], which redoes the standing split.
fn profile_slice_m(cfg: &RobustConfig, stride: usize, z_med_m: f64, fy: f64) -> f64 {
    cfg.profile_slice_m
        .max(MIN_SLICE_ROWS * stride as f64 * z_med_m / fy)
}

/// Stage 6's output, in the camera optical frame.
struct Grasp {
    camera_from_grasp: nalgebra::Isometry3<f64>,
    position: Point3<f64>,
    chuck: Unit<Vector3<f64>>,
    up: Unit<Vector3<f64>>,
}

/// The detector boxes the drill in front: a grip centre far behind the near part of what the
/// middle of the box sees is on something behind the drill (a wall, the floor beyond a
/// table's edge, seen through the drill's gaps) that the part fit took for it.
fn grip_at_box_depth(buf: &mut RobustBuffers, grip: &Point3<f64>) -> Result<(), EstimateError> {
    buf.heights.clear();
    buf.heights.extend(
        buf.box_pts
            .iter()
            .zip(&buf.central)
            .filter(|(_, c)| **c)
            .map(|(p, _)| p.z),
    );
    if buf.heights.is_empty() {
        return Ok(());
    }
    let i = buf.heights.len() / NEAR_QUANTILE_DIV;
    let near_z = stats::nth(&mut buf.heights, i) as f64;
    if grip.z > near_z + MAX_GRIP_BEHIND_BOX_M {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::GripBehindBox,
        });
    }
    Ok(())
}

/// Stage 6: the grasp frame, back in the camera frame.
fn grasp_in_camera(basis: &PlaneBasis, fit: &PartFit) -> Result<Grasp, EstimateError> {
    let up = Unit::new_unchecked(basis.up);
    let position = Point3::from(basis.point(&fit.grip));
    let chuck = Unit::new_normalize(basis.direction(&fit.axis));
    let camera_from_grasp =
        grasp_frame(&position, &chuck, &up).ok_or(EstimateError::OrientationUndetermined {
            rule: Refusal::ChuckAxisVertical,
        })?;
    Ok(Grasp {
        camera_from_grasp,
        position,
        chuck,
        up,
    })
}

/// How much the stages agreed with their models: floor support, point count, part
/// contrast and axis evidence, each in 0..1, and their geometric mean.
fn evidence(
    cfg: &RobustConfig,
    support: &Support,
    drill: &[PlanePt],
    drill_points: usize,
    cloud_reshaped: bool,
    fit: &PartFit,
    grasp: &Grasp,
) -> Evidence {
    let range_m = grasp.position.coords.norm();
    let sin_elevation = (grasp.position.coords.dot(&grasp.up) / range_m.max(1e-9)).abs();
    let floor = ((support.inlier_frac - FLOOR_FRAC_ZERO) / FLOOR_FRAC_SPAN).clamp(0.0, 1.0);
    let points = (drill_points as f64 / (POINTS_FULL_MULT * cfg.min_points as f64)).min(1.0);
    let parts = ((fit.contrast - MIN_PART_CONTRAST) / CONTRAST_SPAN).clamp(0.0, 1.0);
    Evidence {
        floor,
        points,
        parts,
        axis: fit.axis_evidence,
        sign_margin: fit.sign_margin,
        path: fit.path,
        lying_body: fit.lying_body,
        beyond_min_range_m: range_m - cfg.min_range_m,
        box_shift_stable: true,
        view_elevation_rad: sin_elevation.min(1.0).asin(),
        chuck_reach_m: axis::chuck_reach_m(
            drill,
            fit.grip.xy(),
            fit.axis.xy().try_normalize(1e-9).unwrap_or_else(Vector2::x),
            cfg.axis_strip_half_width_m,
        ),
        cloud_reshaped,
        grown_box_px: None,
    }
}

/// Refuses a grip centre that is not on the drill: a fit that went wrong somewhere (a
/// wrong posture, a part taken for another) lands it off the cloud, and the arm would
/// reach into empty space.
fn check_footprint(pts: &[PlanePt], grip: &Vector3<f64>) -> Result<(), EstimateError> {
    let g = grip.cast::<f32>();
    let top = pts.iter().map(|p| p.z).fold(0.0f32, f32::max);
    let near = pts
        .iter()
        .map(|p| (p.x - g.x).powi(2) + (p.y - g.y).powi(2))
        .fold(f32::INFINITY, f32::min)
        .sqrt();
    if near > MAX_GRIP_OFFSET_M || !(0.0..=top).contains(&g.z) {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::GripOffDrill,
        });
    }
    Ok(())
}

/// Median (lateral, forward) of the points in the middle of the box (all if none are).
fn central_seed(pts: &[PlanePt], central: &[bool], scratch: &mut Vec<f32>) -> [f32; 2] {
    let any = central.iter().any(|c| *c);
    let mut coord = |axis: usize| {
        scratch.clear();
        scratch.extend(
            pts.iter()
                .zip(central)
                .filter(|(_, c)| **c || !any)
                .map(|(p, _)| p[axis]),
        );
        stats::median(scratch)
    };
    [coord(0), coord(1)]
}

/// `d` turned by `angle_rad` about the plane's up (counter-clockwise seen from above).
pub(crate) fn rotate(d: nalgebra::Vector2<f64>, angle_rad: f64) -> nalgebra::Vector2<f64> {
    nalgebra::UnitComplex::new(angle_rad) * d
}

/// Mean floor-plane position of `pts` (not empty).
fn centroid_xy(pts: &[PlanePt]) -> nalgebra::Vector2<f64> {
    pts.iter().fold(nalgebra::Vector2::zeros(), |a, p| {
        a + nalgebra::Vector2::new(p.x as f64, p.y as f64)
    }) / pts.len() as f64
}

/// The 2nd and 98th percentiles of `v` (reordered), so that a stray point or two at the
/// box's edge does not set an extent; `None` if empty.
fn trimmed_range(v: &mut [f32]) -> Option<(f32, f32)> {
    let n = v.len();
    if n == 0 {
        return None;
    }
    let (lo_i, hi_i) = (n / 50, n - 1 - n / 50);
    Some((stats::nth(v, lo_i), stats::nth(v, hi_i)))
}

/// Median depth of the box samples (uses `scratch`).
fn median_depth(pts: &[Vector3<f32>], scratch: &mut Vec<f32>) -> f64 {
    scratch.clear();
    scratch.extend(pts.iter().map(|p| p.z));
    stats::median(scratch) as f64
}
