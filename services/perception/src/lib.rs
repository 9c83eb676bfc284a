//! Depth image + 2-D drill box → grasp pose for the arm.
//!
//! Two methods share one entry point, [`GraspEstimator::estimate`]:
//! - [`Method::Paper`] reproduces the paper as written (level camera, pass-through filter,
//!   slices, k-means into battery / handle / chuck, handle centroid, chuck PCA);
//! - [`Method::Robust`] (default) fits the support plane, isolates the drill from clutter,
//!   splits it at the grip from its width profile and undoes the one-sided view: the grip
//!   centre from half-ellipse sections, the chuck direction from the drill's mirror plane
//!   (free space, then reflections landing on the visible mirror image), cross-sections
//!   and the top ridge, the sign from the nearer, fully seen end.
//!
//! Frames: everything is in the camera optical frame (REP 103: x right, y down, z forward),
//! metres and radians. The floor is `n·p + d = 0` with the unit normal `n` pointing up, to
//! the camera's side (so `d` > 0 is the camera's height above it).
//!
//! [`GraspEstimator::estimate_traced`] gives the same result plus what it looked at, point by
//! point, for debugging tools; it is built after the estimate, which does no extra work for it.
//!
//! The crate is pure: no I/O, no logging, no threads. [`GraspEstimator::new`] sizes every
//! buffer, so `estimate` does not allocate once the first frame of a size has been seen.

mod cloud;
mod confidence;
mod config;
mod error;
mod frame;
mod kmeans;
pub mod metrics;
mod paper;
mod pca;
mod plane;
mod refusal;
mod robust;
mod shift_worker;
mod stability;
mod trace;

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};
use shared_types::CameraIntrinsics;

pub use config::{EstimatorConfig, Method, PaperConfig, RobustConfig};
pub use error::{EstimateError, FitRefusal, MAX_FALLBACKS};
pub use refusal::{Refusal, Stage};
pub use trace::{EstimateTrace, PointRole, TracedPlane, TracedPoint};

/// A registered depth image: `depth[v * width + u]` in raw units of
/// `intrinsics.depth_scale_m`; 0 means no return.
#[derive(Debug, Clone, Copy)]
pub struct DepthImage<'a> {
    pub depth: &'a [u16],
    pub intrinsics: &'a CameraIntrinsics,
}

/// A detector box in pixels, `(x0, y0)` top-left to `(x1, y1)` bottom-right (xyxy, pixel
/// centres at integer coordinates). It may be loose and may stick out of the image: it is
/// clipped.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PixelBox {
    pub x0: f32,
    pub y0: f32,
    pub x1: f32,
    pub y1: f32,
}

/// How the drill rests on its support.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Posture {
    /// On its battery, chuck roughly parallel to the floor, grip vertical.
    Standing,
    /// On its side: chuck and grip both roughly parallel to the floor.
    Lying,
}

/// A grasp for the drill in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspEstimate {
    /// The grasp frame expressed in the camera optical frame: origin = grip centre;
    /// x = chuck direction projected onto the support plane; z = support normal (up);
    /// y = z × x.
    pub camera_from_grasp: Isometry3<f64>,
    /// Grip centre in the camera optical frame, metres (= origin of `camera_from_grasp`).
    pub position_m: Point3<f64>,
    /// Estimated 3-D chuck direction (motor body → chuck tip) in the camera optical frame.
    pub chuck_axis: Unit<Vector3<f64>>,
    /// Support-plane normal (up, toward the camera side) in the camera optical frame.
    pub floor_normal: Unit<Vector3<f64>>,
    /// `d` of the support plane `n·p + d = 0` in the camera frame: the camera's height above it.
    pub floor_offset_m: f64,
    pub posture: Posture,
    /// 0..1. Robust method: the estimated probability that the pose is within 2 cm and
    /// 10 deg of the truth, calibrated from [`Evidence`] (see `confidence.rs`); paper
    /// method: how well its k-means parts and point count held up (not a probability).
    pub confidence: f64,
    /// Drill points the estimate was computed from.
    pub points_used: usize,
    /// What the confidence was made from (robust method only).
    pub evidence: Option<Evidence>,
}

/// Which fit of the robust method produced a pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitPath {
    Standing,
    /// Standing, with the grip hidden behind the body and placed from the battery.
    StandingHiddenGrip,
    /// The lying fit on the drill's component.
    Lying,
    /// Lying, on the component joined with the pieces beside it.
    LyingJoined,
    /// Lying, with the grip hidden between two strips.
    LyingHiddenGrip,
}

impl FitPath {
    /// The posture the fit was made for.
    pub fn posture(self) -> Posture {
        match self {
            Self::Standing | Self::StandingHiddenGrip => Posture::Standing,
            Self::Lying | Self::LyingJoined | Self::LyingHiddenGrip => Posture::Lying,
        }
    }
}

/// The robust method's evidence for a pose, each term in 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evidence {
    /// Share of the floor samples on the support plane.
    pub floor: f64,
    /// Drill points against four times the minimum.
    pub points: f64,
    /// Width contrast of the grip against its neighbours.
    pub parts: f64,
    /// Support of the chuck axis and its sign.
    pub axis: f64,
    /// How clearly the chuck end was told from the other.
    pub sign_margin: f64,
    pub path: FitPath,
    /// The grip centre's range beyond the camera's minimum range (`min_range_m`), metres:
    /// near it, an end of the drill may be cut off.
    pub beyond_min_range_m: f64,
    /// Whether the pose held when the box was grown and shrunk by
    /// `RobustConfig::box_shift_px` (true when that check is off); see `stability.rs`.
    #[serde(default = "stable_default")]
    pub box_shift_stable: bool,
    /// Lying fits: the round sections of the body that the chuck direction rests on, over
    /// a body seen in full (at most 1); 1 for a standing drill.
    #[serde(default = "full_default")]
    pub lying_body: f64,
    /// Elevation of the camera's ray to the grip centre over the support plane, radians
    /// (0 seen level, pi/2 from straight above): seen steeply, the body hides the grip
    /// below it.
    #[serde(default)]
    pub view_elevation_rad: f64,
    /// How far the drill's cloud reaches ahead of the grip centre along the chuck axis,
    /// metres (1 cm bins, within the axis strip): where the chuck's tip is, seen from the
    /// grip. Far beyond any drill's, the grip was placed behind the real one or the cloud
    /// runs on into something else ([`crate::confidence`] caps such a pose). 0 when unknown.
    #[serde(default)]
    pub chuck_reach_m: f64,
    /// Whether the pose was fitted on a cloud that a fallback reshaped after every fit
    /// refused the drill's component: a body seen lifted kept the battery under it
    /// (`robust/touching.rs`), or clutter was cut off slice by slice
    /// (`robust/slice_gaps.rs`). Seen steeply from above, such a pose is capped
    /// ([`crate::confidence`]).
    #[serde(default)]
    pub cloud_reshaped: bool,
    /// The box the pose was fitted in, `[u0, v0, u1, v1)` pixels, where the box as given
    /// clipped the drill and every fit in it refused (`RobustConfig::grow_box`); `None`
    /// when the pose was fitted in the box as given.
    #[serde(default)]
    pub grown_box_px: Option<[u32; 4]>,
}

impl Evidence {
    /// Why the confidence was capped below the arm's default threshold whatever the fit
    /// said, or `None`: `box_shift_unstable` (the pose moved when the box grew or shrank),
    /// `chuck_sign_undecided` (the ends told apart by too small a margin) or
    /// `chuck_tip_beyond_drill` ([`Self::chuck_reach_m`] past any drill's) or
    /// `reshaped_seen_from_above` ([`Self::cloud_reshaped`] with the grip seen more than 44
    /// deg from above). The first that applies, in that order.
    pub fn cap(&self) -> Option<&'static str> {
        confidence::cap(self)
    }

    /// [`Self::grown_box_px`] as a box (pixel centres at integers, edges inclusive), the
    /// one that clips back to the same pixels.
    pub fn grown_box(&self) -> Option<PixelBox> {
        self.grown_box_px.map(|[u0, v0, u1, v1]| PixelBox {
            x0: u0 as f32,
            y0: v0 as f32,
            x1: (u1 - 1) as f32,
            y1: (v1 - 1) as f32,
        })
    }
}

fn stable_default() -> bool {
    true
}

fn full_default() -> f64 {
    1.0
}

impl GraspEstimate {
    /// The grasp frame in the robot base frame, given the camera's pose in that frame.
    pub fn base_from_grasp(&self, base_from_camera: &Isometry3<f64>) -> Isometry3<f64> {
        base_from_camera * self.camera_from_grasp
    }
}

/// Turns depth + box into a grasp; owns every buffer so estimates do not allocate.
#[derive(Debug)]
pub struct GraspEstimator {
    cfg: EstimatorConfig,
    paper: paper::PaperBuffers,
    robust: robust::RobustBuffers,
    /// The box-shift check's second thread (`RobustConfig::box_shift_parallel`).
    shift_worker: Option<shift_worker::ShiftWorker>,
}

impl GraspEstimator {
    /// Validates nothing and allocates the buffers for `cfg.buffer_pixels`-pixel frames.
    pub fn new(cfg: EstimatorConfig) -> Self {
        let paper = match cfg.method {
            Method::Paper => paper::PaperBuffers::with_capacity(cfg.buffer_pixels),
            Method::Robust => paper::PaperBuffers::with_capacity(0),
        };
        let robust = robust::RobustBuffers::new(&cfg.robust);
        let r = &cfg.robust;
        let shift_worker = (cfg.method == Method::Robust
            && r.box_shift_px > 0.0
            && r.box_shift_parallel
            && std::thread::available_parallelism().is_ok_and(|n| n.get() > 1))
        .then(|| shift_worker::ShiftWorker::spawn(r))
        .flatten();
        Self {
            cfg,
            paper,
            robust,
            shift_worker,
        }
    }

    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    /// Estimates the grasp of the drill inside `bbox`.
    ///
    /// Errors instead of guessing: bad input (wrong depth length, empty / NaN box, box
    /// outside the image), no depth, no floor, nothing on the floor, parts not separable.
    pub fn estimate(
        &mut self,
        depth: &DepthImage,
        bbox: PixelBox,
    ) -> Result<GraspEstimate, EstimateError> {
        cloud::validate(depth)?;
        let rect = cloud::clip_box(&bbox, depth.intrinsics)?;
        match self.cfg.method {
            Method::Paper => paper::estimate(&self.cfg.paper, &mut self.paper, depth, &rect),
            Method::Robust => {
                let mut g = robust::estimate(&self.cfg.robust, &mut self.robust, depth, &rect)?;
                let worker = self.shift_worker.as_ref();
                stability::check(
                    &self.cfg.robust,
                    &mut self.robust,
                    worker,
                    depth,
                    &bbox,
                    &mut g,
                );
                Ok(g)
            }
        }
    }

    /// [`estimate`](Self::estimate), and what it looked at: every box sample with the role
    /// the estimate gave it (support plane, drill by part, other), for a person debugging a
    /// frame (`graspline inspect`), not for the pipeline.
    ///
    /// The result is `estimate`'s own: this calls it unchanged, then builds the trace from
    /// its buffers and by redoing its support plane and standing part split (deterministic,
    /// so the same ones); `estimate` itself does no extra work for this. The trace
    /// allocates. Robust method: the roles are the estimate's (parts by the standing grip
    /// band; a lying drill's points are [`PointRole::Drill`], its fits split it along the
    /// floor, not by height). Paper method: the box samples with no roles
    /// ([`PointRole::Other`]) and no plane: the paper's cut and clusters are not kept.
    pub fn estimate_traced(
        &mut self,
        depth: &DepthImage,
        bbox: PixelBox,
    ) -> (Result<GraspEstimate, EstimateError>, EstimateTrace) {
        let checked =
            cloud::validate(depth).and_then(|()| cloud::clip_box(&bbox, depth.intrinsics));
        let result = self.estimate(depth, bbox);
        let Ok(rect) = checked else {
            // Refused at the door: no samples were taken (the buffers hold another frame's).
            return (result, EstimateTrace::default());
        };
        let trace = match self.cfg.method {
            Method::Robust => {
                // The box-shift check and the grown box leave other estimates in the
                // buffers: redo the one in the box the result was fitted in (a refusal's is
                // the box as given).
                let grown = result.as_ref().ok().and_then(|g| g.evidence?.grown_box());
                let rect = grown
                    .and_then(|b| cloud::clip_box(&b, depth.intrinsics).ok())
                    .unwrap_or(rect);
                let _ = robust::estimate_in(&self.cfg.robust, &mut self.robust, depth, &rect);
                robust::trace::trace(&self.cfg.robust, &mut self.robust, depth, &rect, &result)
            }
            Method::Paper => {
                let stride = cloud::stride_for(rect.area(), self.cfg.robust.max_box_samples);
                let mut points = Vec::new();
                cloud::for_each_point(depth, &rect, stride, |_, _, p| {
                    points.push(TracedPoint {
                        position_m: p,
                        role: PointRole::Other,
                    });
                });
                EstimateTrace {
                    points,
                    ..EstimateTrace::default()
                }
            }
        };
        (result, trace)
    }
}
