//! Every named threshold of the robust method, once, grouped by the stage that uses it.
//!
//! Each says its unit (in its name: `_m` metres, `_rad` radians, `_cos` the cosine of an
//! angle, `_frac` a share; plain numbers are ratios or counts) and what it guards against.
//! [`crate::RobustConfig`] holds what a deployment may change (the camera's noise and
//! range, sampling budgets, the segmentation grid); what is here are properties of drills
//! and of the method.
//!
//! How the values were chosen: on simulated scenes of the paper protocol and random seeds
//! (the comments give the measurements where they were recorded), before the tuning
//! discipline of the crate README separated development seeds from held-out ones; the
//! figures published since are on held-out seeds. A new rule or a changed value enters
//! with its effect on both sets in its commit message.
//!
//! Numbers still written inline in the stages are local geometry (a half, a bin centre) or
//! are listed as not yet moved here in the closing notes.

// Box samples, support plane, drill cloud and grip check (mod.rs)

/// Box samples within this fraction of the box's size from its centre, each way, are its
/// middle (the middle 40 %): the detector centres its box on the drill, clutter enters at
/// the edges.
pub(crate) const CENTRAL_HALF_FRAC: f32 = 0.2;

/// The bottom quarter of the box, in its middle column, is where the drill meets its
/// support (standing: the battery's base; lying: its near side on the floor).
pub(crate) const FOOT_FRAC: f32 = 0.25;

/// A box clipping the drill (`grow.rs`): the object in its middle is followed at most this
/// fraction of the box's width / height beyond each edge, ...
pub(crate) const GROW_WINDOW_FRAC: f64 = 1.5;
/// ... on a grid of about this many samples over that window, ...
pub(crate) const GROW_WINDOW_SAMPLES: usize = 6000;
/// ... from sample to sample within `edge_jump_rel` of the depth, or this, whichever is
/// more (the depth noise of a near surface) ...
pub(crate) const GROW_JUMP_MIN_M: f32 = 0.01;
/// ... and an edge moves out where at least this many of the object's samples lie beyond
/// it (fewer are a speck of the depth camera's edge noise).
pub(crate) const GROW_MIN_BEYOND: usize = 4;

/// A support plane needs this many inliers among the plane samples.
pub(crate) const MIN_PLANE_INLIERS: usize = 30;

/// The steep search (`steep_plane_tilt_deg`) runs when the first plane holds less than this
/// share of the plane samples, and replaces it when it holds this many times its inliers: a
/// table seen from above fills the band, a slanted face of clutter does not. Chosen on the
/// development set (random seeds 0-9, and seeds 0-1 with the camera looking down 45-80 deg).
pub(crate) const STEEP_RETRY_BELOW_FRAC: f64 = 0.5;
pub(crate) const STEEP_INLIER_GAIN: f64 = 1.5;
/// ... and when fewer than 1 / this of its inliers' number of samples lie clearly below it.
pub(crate) const STEEP_MAX_BELOW_DIV: usize = 20;

/// Fewer object points above the plane than this, or than 1 / `MIN_OBJECT_DIV` of the box
/// samples, is nothing standing on it (a box over empty floor).
pub(crate) const MIN_OBJECT_POINTS: usize = 30;
pub(crate) const MIN_OBJECT_DIV: usize = 100;

/// More than 1 / `HIDDEN_DIV` of the middle of the box in front of the kept component: the
/// drill is hidden behind something.
pub(crate) const HIDDEN_DIV: usize = 5;

/// The free-space test allows this much more than the plane's inlier tolerance, and this
/// many times its growth with range: it looks through the drill's own edges.
pub(crate) const FREE_SPACE_EXTRA_TOL_M: f64 = 0.005;
pub(crate) const FREE_SPACE_TOL_GAIN: f64 = 2.0;

/// A profile slice spans at least this many sample rows, or the grip's narrowest slice
/// is just the sparsest one.
pub(crate) const MIN_SLICE_ROWS: f64 = 3.0;

/// Confidence evidence, each term mapped to 0..1 (`evidence` in mod.rs): the floor term
/// from a plane-inlier share of `FLOOR_FRAC_ZERO` (0) to that plus `FLOOR_FRAC_SPAN` (1);
/// the point term full at `POINTS_FULL_MULT` times `min_points`; the part term from
/// `MIN_PART_CONTRAST` (0) to that plus `CONTRAST_SPAN` (1).
pub(crate) const FLOOR_FRAC_ZERO: f64 = 0.1;
pub(crate) const FLOOR_FRAC_SPAN: f64 = 0.3;
pub(crate) const POINTS_FULL_MULT: f64 = 4.0;
pub(crate) const CONTRAST_SPAN: f64 = 0.7;

/// Voxel side of the fallback that takes clutter standing against the drill off its
/// component ([`super::touching`]): finer than the floor grid, since props are set
/// -5..10 mm from the drill. Chosen on household seed 0 (development, 200 frames, labelled
/// boxes) among 15 / 7.5 / 5 mm: 67.5 / 72.0 / 74.0 % posed against 63.5 % without the
/// fallback, the poses at confidence >= 0.5 from 67 to 70 / 76 / 78, the ones more than
/// 5 cm or 20 deg off at 3 throughout (a grid of 64 cells then, cropping to 32 cm at 5 mm;
/// it spans the component's bounds since).
pub(crate) const TOUCH_VOXEL_M: f32 = 0.005;
/// ... and the pieces lifted off the floor within this of the drill's piece stay with it.
/// With the 5 mm voxels, on the same set: 0 / 3 / 6 / 9 cm gave 74.5 / 73.5 / 73.0 / 71.5 %
/// posed, 78 / 79 / 75 / 74 poses at confidence >= 0.5 (differences of a few frames).
pub(crate) const TOUCH_MERGE_M: f32 = 0.03;
/// A standing fit that succeeded is tried again without the pieces apart from the drill
/// only where they hold at least this share of its component: clutter set against the
/// grip pulls the grip centre toward it by centimetres, while the specks a depth camera
/// leaves on the floor beside any drill only jitter it. Chosen on development sets
/// (labelled boxes): with any piece, the paper set's worst orientation went from 1.93 to
/// 2.86 deg and 35 of its 80 poses moved; at 5 %, 3 moved (all nearer the truth), and
/// household seed 0 (500 frames) kept its gain (poses at confidence >= 0.5 201 -> 204,
/// within 2 cm / 10 deg 0.811 -> 0.853, more than 5 cm or 20 deg off 9 -> 6); at 15 %,
/// 198 / 0.848 / 6.
pub(crate) const TOUCH_MIN_SHARE: f32 = 0.05;

/// The last fallback ([`super::slice_gaps`]): clutter touching the drill is cut off where a
/// horizontal slice this high shows it this far from the drill's points. The can behind a
/// grip that kept household seed 0 frame 180 (development) from its grip band stood 3.5-4.5
/// cm behind it; a drill's own parts within one slice are closer than 2 cm.
pub(crate) const SLICE_GAP_HEIGHT_M: f32 = 0.01;
pub(crate) const SLICE_GAP_M: f32 = 0.02;

/// How far in front of the kept component a point counts as another object before it.
pub(crate) const FRONT_GAP_M: f32 = 0.03;

/// The component is chosen again among the nearer points when more than 1 / `RETRY_DIV`
/// of the middle of the box lies in front of it.
pub(crate) const RETRY_DIV: usize = 20;

/// Most the grip centre may lie from the nearest drill point, horizontally: it is inside
/// the grip, whose visible surface is at most a grip's depth (~5 cm) away.
pub(crate) const MAX_GRIP_OFFSET_M: f32 = 0.04;

/// The grip centre may lie this far behind the near quarter (1 / `NEAR_QUANTILE_DIV`) of
/// the depths in the box's middle, which are the drill's (what lies behind shows through
/// its gaps, beside the grip, and can be most of the middle): a drill seen end-on shows its
/// chuck or its back ~10-15 cm in front of the grip; 0.7-1.1 m behind it (table scenes)
/// the fit is on what lies behind the drill.
pub(crate) const MAX_GRIP_BEHIND_BOX_M: f64 = 0.25;
pub(crate) const NEAR_QUANTILE_DIV: usize = 4;

// Part split (profile.rs)

/// An object spanning fewer slices than this is too short to hold three parts.
pub(crate) const MIN_OBJECT_SLICES: usize = 8;

/// Walking out of the grip core, a slice wider than `GROW_WIDTH_MULT` times the core that
/// reaches past it on both sides by `GROW_OUT_FRAC` of the core's width has left the grip.
pub(crate) const GROW_OUT_FRAC: f32 = 0.2;
pub(crate) const GROW_WIDTH_MULT: f32 = 1.5;

/// The least width contrast (the grip's neighbours over the grip) that makes a grip band,
/// standing or lying; less is refused as no grip. Also the zero of the confidence's part
/// term. (It was written out as 1.3 in four places.)
pub(crate) const MIN_PART_CONTRAST: f64 = 1.3;

// Standing fit (standing.rs)

/// The body above the grip band needs this many points for the direction search.
pub(crate) const MIN_BODY_POINTS: usize = 20;

/// Fine direction searches, (half width, step) in degrees: seen along the axis, ±10° by 1°
/// then ±1° by 0.25° around the coarse line; where the sections did not refine it, ±3° by
/// 0.25°.
pub(crate) const AXIAL_FINE_WIDE_DEG: (f64, f64) = (10.0, 1.0);
pub(crate) const AXIAL_FINE_NARROW_DEG: (f64, f64) = (1.0, 0.25);
pub(crate) const UNREFINED_FINE_DEG: (f64, f64) = (3.0, 0.25);

/// Grip centre (standing_grip.rs): the per-slice centres' robust mean scale; the handle's
/// front line is fitted over this lower share of the band, and points this far in front of
/// it are the trigger.
pub(crate) const GRIP_CENTRE_SCALE_M: f64 = 0.01;
pub(crate) const FRONT_FIT_FRAC: f32 = 0.45;
pub(crate) const TRIGGER_CUT_MARGIN_M: f64 = 0.003;

/// Free space (symmetry.rs): a mirrored point nearer the camera than this is behind it.
pub(crate) const MIN_MIRROR_DEPTH_M: f32 = 0.05;

/// Where the grip band is looked for again when the first search fails or lands too high:
/// the battery tops of all our drills lie at 15-45 % of the height, and seen from above the
/// grip under the body's overhang is sparse (1 / 4 of a typical slice).
pub(crate) const LOW_CORE: super::profile::CoreSearch = super::profile::CoreSearch {
    from: 0.15,
    to: 0.45,
    sparse_div: 4,
    grow_rule: true,
};

/// The lying fit's grip band on the drill's own component: no "1.5 x the core on both
/// sides" rule (`CoreSearch::grow_rule`). Lying, the grip's extent along the chuck varies
/// 2x over its length (narrow at the trigger, wide at its foot), and the rule ended the band
/// where the grip widens, moving its centre toward the battery (a real YCB-Video frame: 3
/// cm, flagged by the box-shift check). Development, `--lying 1` seeds 0 and 11 (300 each,
/// labelled boxes): orientation p95 12.1 -> 11.2 and 11.4 -> 10.9 deg, share within 2 cm /
/// 10 deg at >= 0.5 0.882 -> 0.884 and 0.899 -> 0.920, confident gross 2 -> 1 and 0 -> 1;
/// household seeds 0-1 258 poses at >= 0.5 both ways. Pieces joined from the floor grid
/// keep the rule ([`super::profile::CoreSearch::DEFAULT`]): read there without it, a band
/// lands on the far part (tests/lying_split.rs).
pub(crate) const LYING_CORE: super::profile::CoreSearch = super::profile::CoreSearch {
    grow_rule: false,
    ..super::profile::CoreSearch::DEFAULT
};

/// One pass of the standing fit's direction search through the grip.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DirectionSearch {
    pub step_rad: f64,
    pub steps: usize,
    /// Body points sampled per direction (each costs a depth look-up).
    pub samples: usize,
}

/// 4° over the half turn on a sparse sample, then 1° around the best on more points: it
/// only has to land within reach of the refinement, and it is the costliest step.
pub(crate) const COARSE_DIRECTION: DirectionSearch = DirectionSearch {
    step_rad: 4f64.to_radians(),
    steps: 45,
    samples: 160,
};
pub(crate) const FINE_DIRECTION: DirectionSearch = DirectionSearch {
    step_rad: 1f64.to_radians(),
    steps: 9,
    samples: 300,
};

/// The body's sections are referred to this height above the grip band's top.
pub(crate) const BODY_REF_ABOVE_BAND_M: f64 = 0.04;

/// The sections' share of the axis evidence is full at this many round sections.
pub(crate) const FULL_EVIDENCE_SECTIONS: f64 = 6.0;

/// The top ridge's slope error floor (tan): a camera below the body's top (within
/// `RIDGE_LIMB_ABOVE_TOP_M` above it) sees the crest only as a limb that leans with the
/// body's radius, trust it less (`RIDGE_FLOOR_LIMB`); seen square to the axis that lean
/// is all in depth, while the sections' line is taken by consensus: less still
/// (`RIDGE_FLOOR_SIDE_ON`).
pub(crate) const RIDGE_FLOOR: f64 = 0.01;
pub(crate) const RIDGE_FLOOR_LIMB: f64 = 0.02;
pub(crate) const RIDGE_FLOOR_SIDE_ON: f64 = 0.04;
pub(crate) const RIDGE_LIMB_ABOVE_TOP_M: f64 = 0.05;

/// The body runs across the chuck line (refused) when, seen off the axis (|cos| of the
/// view to it below `END_ON_VIEW_COS`), it spans less than `MIN_BODY_ALONG_M` along the
/// line and more than that plus `ACROSS_EXCESS_M` across: off the axis the body shows its
/// length, 16 cm or more on every drill we have. Seen along the axis, it shows its end face:
/// less than `MAX_END_FACE_ALONG_M` along and wider than [`MAX_END_ON_WIDTH_M`] is a drill
/// seen from the side whose length runs across the line.
pub(crate) const END_ON_VIEW_COS: f64 = 0.7;
pub(crate) const MIN_BODY_ALONG_M: f64 = 0.12;
pub(crate) const ACROSS_EXCESS_M: f64 = 0.04;
pub(crate) const MAX_END_FACE_ALONG_M: f64 = 0.06;

/// Highest battery top (grip band foot) accepted, as a fraction of the drill's height:
/// 0.18-0.35 on the meshes, up to 0.45 on the randomised procedural drills.
pub(crate) const MAX_GRIP_FOOT_FRAC: f64 = 0.48;

/// The mirror plane's largest share of the final direction. Seen obliquely, it leans
/// toward the line of sight (where only end faces agree, and on Gazebo's battery, which is
/// not quite symmetric: 1.3-3° there) and the sections and ridge lean away from it (1-7°):
/// a quarter left to them cancels part of both. Paper set, orientation max: Gazebo 2.99 ->
/// 1.93°, DFKI 1.66 -> 1.39°; random p95 lower on all nine seeds. 0.7-0.8 keep both under
/// 2°; at 0.6 DFKI's sections tell (2.22°), at 0.85 Gazebo's mirror (2.17°).
pub(crate) const MAX_MIRROR_WEIGHT: f64 = 0.75;

/// The fine mirror plane takes over from the sections as the view along the axis (|cos|)
/// goes from `MIRROR_FROM_VIEW_COS` to that plus `MIRROR_RAMP_VIEW_COS`, and as the
/// reflections that agree go from `MIRROR_SUPPORT_FROM_HITS` to that plus
/// `MIRROR_SUPPORT_RAMP_HITS`.
pub(crate) const MIRROR_FROM_VIEW_COS: f64 = 0.3;
pub(crate) const MIRROR_RAMP_VIEW_COS: f64 = 0.3;
pub(crate) const MIRROR_SUPPORT_FROM_HITS: f64 = 40.0;
pub(crate) const MIRROR_SUPPORT_RAMP_HITS: f64 = 60.0;

/// An alternative line (the coarse one, or the wide search's) replaces the sections' when
/// at least this many reflections agree with it and the body fills at least this share
/// of its strip compared with the sections' line.
pub(crate) const MIN_ALT_HITS: usize = 100;
pub(crate) const ALT_STRIP_SHARE: f64 = 0.8;

/// An "axial" view whose probe refinement found at least this many round sections with
/// the line further than acos(`OBLIQUE_PROBE_VIEW_COS`) from the view was an oblique one
/// (the coarse search can be 20-30° off).
pub(crate) const OBLIQUE_PROBE_SECTIONS: usize = 15;
pub(crate) const OBLIQUE_PROBE_VIEW_COS: f64 = 0.82;

/// How near the observed surface a reflection must land to agree: depth is quantised to
/// a millimetre and a reflection lands up to a pixel off its partner. Not widened for
/// depth noise: on the random set (structured light) a window of 3 mm + 1-2 sigma did no
/// better there and biased the ideal-depth paper set by up to 2°.
pub(crate) const MIRROR_TAU_M: f64 = 0.003;

/// This many body points within this of the camera's minimum range are a face cut off
/// there (depth noise and disparity steps put the cut within 3 mm; a drill's end that
/// stops short of the range by a centimetre has none).
pub(crate) const NEAR_CUT_POINTS: usize = 20;

pub(crate) const NEAR_CUT_MARGIN_M: f64 = 0.005;

/// Directions farther apart than this (cos 8°) are alternatives, not estimates to average.
pub(crate) const FAR_COS: f64 = 0.990;

/// A ridge replaces the sections' line when this much more of the body lies along it.
pub(crate) const STRIP_GAIN: f64 = 1.1;

/// The coarse line is tried again for the mirror plane when the final one is farther
/// from it than the fine fit reaches (cos 7.5°)...
pub(crate) const ALT_COS: f64 = 0.9914;

/// ... and wins by this much agreement.
pub(crate) const ALT_MARGIN: f64 = 50.0;

/// Fewer agreeing reflections than this (scaled to all points) is no plane: 24 at most
/// where the wide search then found nothing on the random sets, 276 where it did.
pub(crate) const NO_PLANE_HITS: usize = 20;

/// Widest body seen end-on along the chuck line (see [`super::standing::fit`]).
pub(crate) const MAX_END_ON_WIDTH_M: f64 = 0.185;

// Standing, grip hidden (standing_hidden.rs)

/// A height slice with fewer points than this is empty (stray points at the parts' edges).
pub(crate) const MIN_SLICE_POINTS: u32 = 3;

/// An empty band of the height profile this long is a grip hidden behind the body: 4-11 cm
/// on the 13 development frames that showed one (random seeds 0-9); the grip is 8-9 cm
/// tall, and sparse grip slices leave gaps of 2 cm or less.
pub(crate) const HIDDEN_BAND_M: std::ops::RangeInclusive<f32> = 0.04..=0.12;

/// The parts below and above the band are each at least this tall (battery 5-9 cm, body in
/// view 5-9 cm on those frames).
pub(crate) const HIDDEN_MIN_PART_M: f32 = 0.04;

/// The band starts at most this far up the drill: the visible foot of the grip can sit a
/// little above the battery top ([`MAX_GRIP_FOOT_FRAC`]), 0.34-0.48 on those frames.
pub(crate) const HIDDEN_MAX_FOOT_FRAC: f64 = 0.55;

/// The battery's top is read from the points this far below the band: its front face
/// alone would put the middle at its front edge.
pub(crate) const HIDDEN_BATTERY_TOP_M: f32 = 0.03;

/// Points the battery's top needs for its middle to be measured.
pub(crate) const HIDDEN_MIN_TOP_POINTS: usize = 20;

/// ... and its length along the chuck: batteries are 10-14 cm long ...
pub(crate) const HIDDEN_MIN_BATTERY_LENGTH_M: f64 = 0.08;
/// ... and 6-9 cm wide.
pub(crate) const HIDDEN_MAX_BATTERY_WIDTH_M: f64 = 0.09;

/// The grip is hidden only seen within 55 deg of an end ...
pub(crate) const HIDDEN_MIN_END_ON_COS: f64 = 0.57;
/// ... and from 15-44 deg above the floor at the grip: level, an empty band is something
/// else's doing (tried before the split of touching clutter, which poses them well, grips
/// placed from the battery at 3-13 deg were 8-10 cm and 90 deg off on random seed 2); from
/// higher up the body hides the battery's top as well (household
/// seeds 0-1, labelled boxes: 45-67 deg, 4-16 cm off, half of them reversed). The grips
/// placed well were seen from 33-41 deg (random seeds 0-9, detector boxes).
pub(crate) const HIDDEN_ELEVATION_RAD: std::ops::RangeInclusive<f64> =
    (15.0 * std::f64::consts::PI / 180.0)..=(44.0 * std::f64::consts::PI / 180.0);

/// The grip centre sits this far up the empty band: the band's top is the lowest body
/// point in view, above the body's underside, and the ground truth's grip centre lies a
/// little below the middle of the battery-to-body span (its trigger is cut off). 0.15-0.42
/// on the 11 development frames, median 0.35.
pub(crate) const HIDDEN_GRIP_HEIGHT_FRAC: f32 = 0.35;

// Chuck axis and sign (axis.rs)

/// The reach histogram's first edge and bin width along the axis.
pub(crate) const REACH_FROM_M: f64 = -0.4;
pub(crate) const REACH_BIN_M: f64 = 0.01;

/// `resolve_sign`: body points more than this along the line from the grip are on one
/// side or the other.
pub(crate) const SIGN_SIDE_M: f64 = 0.02;
/// Looking within acos(this) of the line, the near and far ends' reaches decide the sign;
/// otherwise the ends' reaches against `tip_reach_m`, or each other.
pub(crate) const SIGN_ALONG_VIEW_COS: f64 = 0.5;
/// The near end's reach must pass `tip_reach_m` by this to be the chuck: the reach
/// histogram rounds by up to a bin, and an end face seen head-on carries depth noise.
pub(crate) const NEAR_TIP_EXTRA_M: f64 = 0.015;
/// The far reach (a lower bound: occlusion only shortens it) this much longer than the
/// near one is the chuck's.
pub(crate) const FAR_LONGER_M: f64 = 0.02;
/// A sign's margin is 1 at this much reach beyond its threshold.
pub(crate) const SIGN_MARGIN_SCALE_M: f64 = 0.03;
/// Seen from the side with at least this percentage of the strip's points on each side of
/// the grip, the longer reach is the chuck's, with margin 1 at `BOTH_SIDES_MARGIN_SCALE_M`
/// of difference.
pub(crate) const BOTH_SIDES_PCT: usize = 15;
pub(crate) const BOTH_SIDES_MARGIN_SCALE_M: f64 = 0.05;

pub(crate) const MAX_CORRECTION_RAD: f64 = 0.2;

/// Seen within this of square to the axis (|cos| of the view to it, 17°), the sections
/// are the only evidence of the direction (the mirror plane has nothing to compare), and
/// their line is also taken by consensus (see [`super::sections::robust_line`]).
pub(crate) const SIDE_VIEW_COS: f64 = 0.3;

/// Standard error of the section line's slope (tan of the angle) above which it is noise.
pub(crate) const MAX_SLOPE_ERROR: f64 = 0.07;

// Cross-sections (sections.rs, `axis::section_centres`)

/// Body points within this of the candidate line, laterally, make its cross-sections (for
/// the circles and for the top ridge).
pub(crate) const SECTION_HALF_WIDTH_M: f64 = 0.06;
/// A section needs this many points to be fitted.
pub(crate) const MIN_SECTION_POINTS: f64 = 8.0;
/// Looking within acos(this) of the line, a section that is not round is an end face seen
/// head-on, and its middle stands in for the centre.
pub(crate) const AXIAL_VIEW_COS: f64 = 0.9;
/// A round section: its half-disc radius in this range (a drill's chuck to its motor
/// housing), the algebraic circle's rms residual below `ROUND_RMS_M` plus
/// `ROUND_RMS_PER_RADIUS` of its radius plus twice the depth noise, and the two radii
/// within `ROUND_RADIUS_AGREE` of each other (plus the same allowances).
pub(crate) const SECTION_RADIUS_M: std::ops::Range<f64> = 0.008..0.07;
pub(crate) const ROUND_RMS_M: f64 = 0.002;
pub(crate) const ROUND_RMS_PER_RADIUS: f64 = 0.08;
pub(crate) const ROUND_RADIUS_AGREE: f64 = 0.3;
/// The chuck is well seen with this many round sections over this length; until then the
/// grip anchors the line with weight `GRIP_ANCHOR_WEIGHT`.
pub(crate) const CHUCK_SEEN_SECTIONS: usize = 4;
pub(crate) const CHUCK_SEEN_SPAN_M: f64 = 0.03;
pub(crate) const GRIP_ANCHOR_WEIGHT: f64 = 2.0;
/// A correction larger than `MAX_CORRECTION_RAD` is taken only from this many round
/// sections or more (fewer: a side handle's).
pub(crate) const MANY_SECTIONS: usize = 5;

/// Cross-sections across a candidate chuck line are 1 cm bins along it, from 16 cm behind
/// the grip to 32 cm ahead. Shared by the sections' circles ([`super::axis::refine`]) and
/// the top ridge ([`super::ridge`]), which had their own copies.
pub(crate) const SECTION_BINS: usize = 48;

pub(crate) const SECTION_BIN_M: f64 = 0.01;

pub(crate) const SECTION_T0_M: f64 = -0.16;

/// How far (in slope, about 3°) the consensus line may lie from the least-squares one.
pub(crate) const CONSENSUS_REACH: f64 = 0.05;

/// Tukey's biweight constant (95 % efficiency under Gaussian residuals), times the
/// residual scale: sub-millimetre for clean sections (`SECTION_NOISE_FLOOR_M`), more with
/// depth noise.
pub(crate) const TUKEY_C: f64 = 4.685;
pub(crate) const SECTION_NOISE_FLOOR_M: f64 = 0.0015;
/// Sections spanning less than this along the line, with no grip anchor, give no line.
pub(crate) const MIN_SECTIONS_SPAN_M: f64 = 0.02;
/// The slope's standard error uses a residual of at least this share of the depth noise
/// plus `RESIDUAL_FLOOR_M`, so that a few sections that happen to align do not look exact.
pub(crate) const RESIDUAL_FLOOR_PER_SIGMA: f64 = 0.3;
pub(crate) const RESIDUAL_FLOOR_M: f64 = 0.0003;
/// The consensus line: sections within max(depth noise, this) agree; slopes scanned over
/// ±`CONSENSUS_MAX_SLOPE` in steps of `CONSENSUS_COARSE_STEP`, then of `CONSENSUS_FINE_STEP`
/// around the best.
pub(crate) const CONSENSUS_MIN_TOL_M: f64 = 0.001;
pub(crate) const CONSENSUS_MAX_SLOPE: f64 = 0.1;
pub(crate) const CONSENSUS_COARSE_STEP: f64 = 0.01;
pub(crate) const CONSENSUS_FINE_STEP: f64 = 0.002;

// Top ridge (ridge.rs)

/// A ridge line needs this many sections and this spread of their positions along the
/// axis (m²) to have a slope; its residual is at least this (a perfect fit of 4 sections
/// would claim an exact slope).
pub(crate) const MIN_RIDGE_SECTIONS: f64 = 4.0;
pub(crate) const MIN_RIDGE_SPREAD_M2: f64 = 1e-5;
pub(crate) const RIDGE_RESIDUAL_FLOOR_M: f64 = 0.0005;

/// A section's crest needs this many top points; its parabola must curve down at least this
/// much (a round top of radius r curves -1/(2r): -10 /m and stronger for r < 5 cm), else the
/// middle of its extent stands in.
pub(crate) const MIN_CREST_POINTS: f64 = 4.0;
pub(crate) const MAX_CREST_CURVATURE_PER_M: f64 = -8.0;

/// `fuse`: a ridge of fewer agreeing sections than this says nothing.
pub(crate) const MIN_RIDGE_INLIERS: usize = 8;
/// Expected slope errors (tan) of the direction the ridge is fused with: the sections'
/// from their scatter over the paper set, the mirror test's coarser.
pub(crate) const SECTIONS_SLOPE_ERROR: f64 = 0.02;
pub(crate) const MIRROR_SLOPE_ERROR: f64 = 0.04;
/// The agreement term falls off as a Gaussian of the angle to the ridge with this scale;
/// beyond `MAX_FUSE_DEG` the two are alternatives, not estimates to average.
pub(crate) const AGREEMENT_SCALE_DEG: f64 = 4.0;
pub(crate) const MAX_FUSE_DEG: f64 = 8.0;
/// A long ridge: this many agreeing sections over this length, with a slope error below
/// `LONG_RIDGE_SLOPE_SE`; a tight one, below `TIGHT_RIDGE_SLOPE_SE`, overrules the sections.
pub(crate) const LONG_RIDGE_INLIERS: usize = 12;
pub(crate) const LONG_RIDGE_SPAN_M: f64 = 0.1;
pub(crate) const LONG_RIDGE_SLOPE_SE: f64 = 0.05;
pub(crate) const TIGHT_RIDGE_SLOPE_SE: f64 = 0.02;
/// A section's crest is fitted on its points within this (plus twice the depth noise) of
/// its highest one.
pub(crate) const CREST_BAND_M: f64 = 0.004;
/// Theil-Sen slopes only over pairs of sections at least this far apart.
pub(crate) const THEIL_SEN_MIN_DT_M: f64 = 0.02;
/// Least squares only on crests within this (plus twice the depth noise) of the Theil-Sen
/// line.
pub(crate) const RIDGE_GATE_M: f64 = 0.003;

// Mirror plane (mirror.rs)

/// Points this near a candidate plane take no part in its test: they are their own
/// reflections whatever its angle.
pub(crate) const SELF_MIRROR_M: f32 = 0.01;

/// Nor do points farther from it than half the widest drill (a battery, up to 9.6 cm): a
/// side handle, or clutter joined to the drill, has no mirror image.
pub(crate) const MAX_HALF_WIDTH_M: f32 = 0.05;

// Lying fit (lying.rs)

/// The grip band's direction: 30 steps of 6° over the half turn, then ±5 steps of 1°.
pub(crate) const LYING_COARSE_STEPS: usize = 30;
pub(crate) const LYING_COARSE_STEP_RAD: f64 = 6f64.to_radians();
pub(crate) const LYING_FINE_STEPS: i32 = 5;
pub(crate) const LYING_FINE_STEP_RAD: f64 = 1f64.to_radians();

/// The body beyond the grip band needs this many points for its sections.
pub(crate) const LYING_MIN_BODY_POINTS: usize = 20;

/// Round 1 cm sections of a lying drill's body that count as a body seen in full (the
/// confidence's `Evidence::lying_body` is their number over this, at most 1). Chosen on
/// the development set (random seed 0, `--lying 1`, 300 frames, labelled boxes): poses
/// whose direction rested on 17 or more sections were within 2 cm / 10 deg 90 % of the
/// time, on 14-16 81 %, on 8-13 44-59 % (most of the lying poses 20-30 deg off, the
/// Gazebo drill's short body seen end-on among them).
pub(crate) const LYING_FULL_BODY_SECTIONS: usize = 16;

/// A lying drill's direction starts across its clearest grip band, which for a raked grip
/// (the Gazebo drill's, 20 deg off square to the chuck) is off by the rake; the body's
/// sections then turn it onto the chuck. Where they could not (no refinement) or rested on
/// fewer than this many round sections, the long axis of the body's footprint is taken
/// instead if the footprint is at least `LYING_BODY_MIN_ELONGATION` times longer than wide
/// (principal axes). Measured on development sets (labelled boxes, `--lying 1`, 300 frames
/// each): random seed 0 orientation p95 16.8 -> 12.3 deg, Gazebo poses over 20 deg off 7 ->
/// 2, confident gross 5 -> 2; seed 11 p95 11.9 -> 11.5 deg, gross 1 -> 0; household seed 0
/// (500) one lying pose next to clutter 0.3 -> 21 deg (gross 6 -> 7); random seed 0 (500,
/// `--lying 0.2`) two poses moved, both nearer. Elongation 2.5 / 3 / 4 on random seed 0:
/// p95 12.3 / 12.3 / 13.7 deg, gross 2 / 2 / 4; the section count was not varied.
pub(crate) const LYING_FEW_SECTIONS: usize = 12;
pub(crate) const LYING_BODY_MIN_ELONGATION: f64 = 3.0;

/// Only the grip's near half is seen, the more so the lower the view: the visible points'
/// centre lies toward the camera from the true one by this over the tangent of the
/// elevation, at most `VISIBLE_HALF_BIAS_MAX_M` (fitted on the simulated drills: 5 mm at
/// 45°, 16 mm at 17° and below).
pub(crate) const VISIBLE_HALF_BIAS_AT_45_M: f64 = 0.005;
pub(crate) const VISIBLE_HALF_BIAS_MAX_M: f64 = 0.016;

/// The lying grip's height when no battery slice shows its top: half of a 7 cm thick
/// battery (the grip axis lies at half the battery's thickness).
pub(crate) const LYING_GRIP_HEIGHT_M: f64 = 0.035;

/// The parts on either side of the lying grip band are "as long as each other" when the
/// ratio of their widths along the chuck lies here; then only a side handle standing up
/// from the body, at least `SIDE_HANDLE_RISE_M` higher than the battery, tells them apart.
pub(crate) const LIKE_LENGTHS: std::ops::Range<f32> = 0.87..1.15;
pub(crate) const SIDE_HANDLE_RISE_M: f32 = 0.02;

/// A grip core slice may hold as few as 1 / this of the typical slice's points, where no
/// band is found otherwise.
pub(crate) const SPARSE_CORE_DIV: u32 = 8;

// Lying, joined pieces (lying_join.rs)

/// Range of `lying_join::grip_between`'s fraction accepted.
pub(crate) const GRIP_BETWEEN: std::ops::Range<f64> = 0.3..0.8;

/// Most the grip centre may lie from the nearest joined point (its visible top is above it).
pub(crate) const GRIP_NEAR_M: f32 = 0.008;

/// Radius of the grip's neighbourhood and the least points in it.
pub(crate) const GRIP_RADIUS_M: f32 = 0.02;

pub(crate) const GRIP_MIN_POINTS: usize = 8;

/// Least share of the kept part's point count the joined pieces must add.
pub(crate) const JOIN_MIN_FRAC: f64 = 0.1;

/// Most the offset of the joined pieces may point along the chuck (cos 60°).
pub(crate) const JOIN_ALONG_MAX: f64 = 0.5;

/// Longest diagonal of a lying drill's footprint (the longest drills are ~30 cm long and
/// ~25 cm from chuck to battery's base).
pub(crate) const MAX_LYING_SPAN_M: f32 = 0.42;

// Lying, grip hidden (lying_gap.rs)

/// The gap's direction: 60 steps of 3° over the half turn, then ±6 steps of 0.5°.
pub(crate) const GAP_COARSE_STEPS: usize = 60;
pub(crate) const GAP_COARSE_STEP_DEG: f64 = 3.0;
pub(crate) const GAP_FINE_STEPS: i32 = 6;
pub(crate) const GAP_FINE_STEP_DEG: f64 = 0.5;

/// The grip meets the battery this far behind the battery's middle, along the chuck:
/// 1.9-2.4 cm on the meshes and the procedural drills.
pub(crate) const GRIP_BEHIND_BATTERY_M: f64 = 0.022;

/// Gap between the strips accepted: a grip is 8-9 cm long, and the strips' near edges
/// hide or add a little of it.
pub(crate) const GAP_M: std::ops::RangeInclusive<f64> = 0.03..=0.12;

/// Along the chuck, a slice of the gap is narrower than this (a grip, trigger included,
/// is 4-6 cm deep) or empty; a slice of a strip is wider than [`PART_M`] (batteries are
/// 10-14 cm long, bodies 15-25 cm).
pub(crate) const NARROW_M: f32 = 0.07;

pub(crate) const PART_M: f32 = 0.08;

/// Each strip shows at least this many part-wide slices.
pub(crate) const MIN_PART_SLICES: usize = 3;

/// Each strip holds at least this share of the points, and the body (the longer, larger
/// part) this one: 34-76 % where the fit was right; 13 % was only the body's top seen over
/// the battery, whose ends then gave the wrong sign.
pub(crate) const MIN_PART_FRAC: f64 = 0.12;

pub(crate) const MIN_BODY_FRAC: f64 = 0.25;

/// The body is at least this much longer along the chuck than the battery (15-25 cm
/// against 10-14 cm; 1.44-2.1 seen on the simulated drills, 1.27 where the split was
/// 30° off).
pub(crate) const BODY_OVER_BATTERY: f64 = 1.4;

/// The sections may turn the split's direction by at most this (cos 15°).
pub(crate) const MAX_TURN_COS: f64 = 0.966;

/// Neighbour-to-grip contrast reported: the grip was not measured, so the parts'
/// confidence is halved.
pub(crate) const CONTRAST: f64 = 1.65;

// Lying, chuck end (lying_sign.rs)

/// The end test's band is at least this thick; its margin is full at this difference of
/// reach between the ends (seen from the side or from the near end), or this distance of
/// the near end's reach from a chuck's.
pub(crate) const MIN_THICKNESS_M: f64 = 0.01;
pub(crate) const FULL_MARGIN_REACH_M: f64 = 0.05;
pub(crate) const FULL_MARGIN_NEAR_M: f64 = 0.02;

/// Length of the end taken for its thickness.
pub(crate) const END_M: f64 = 0.02;

/// The longer reach is the chuck's only when longer by this much.
pub(crate) const REACH_MARGIN_M: f64 = 0.02;

/// A near end reaching this far from the grip is the chuck's (its tip is 11-16 cm ahead of
/// the grip, the housing's back at most 10 cm behind it, within the 1 cm bins).
pub(crate) const NEAR_CHUCK_MIN_M: f64 = 0.105;

/// An end this many times as high as the drill is thick is a side handle standing up from
/// the body: it sits ahead of the grip, on the chuck's side.
pub(crate) const TALL_END: f64 = 1.3;

/// A body shorter than this along the axis (grip to both ends) is not a drill's: its
/// housing and chuck span 15-25 cm; a shorter one is a misread of the parts (or another
/// object), and even with its far end hidden a drill shows more.
pub(crate) const MIN_BODY_M: f64 = 0.14;

/// The window, in from each end of a lying drill's body along the chuck, over which
/// [`super::lying_sign::narrower_end`] measures the body's width across (metres from the
/// end: the rounded back's apex lies in the first 2 cm, the chuck is 4-6 cm long), the
/// points it needs there, and how many times wider the wider end must be. The ratio was
/// read on development `--lying 1` seed 0 (labelled boxes, the plain lying fit's poses):
/// at 1.4 the narrower end was the chuck 174 times in 184, at 1.6 124 in 130, at 2.0 66 in
/// 69. A tie broken at the ratio gets a nil sign margin (capped below the arm's threshold),
/// at twice it a full one ([`super::lying_sign::tie_margin`]).
pub(crate) const NARROW_END_WINDOW_M: (f64, f64) = (0.02, 0.05);
pub(crate) const MIN_END_POINTS: usize = 5;
pub(crate) const NARROW_END_RATIO: f64 = 1.6;

/// |cos| of the angle between the view and the axis above which the far end may hide.
pub(crate) const ALONG_VIEW: f64 = 0.5;
