//! The pose safety gate: the last check before a pose reaches the arm.
//!
//! Every pose the arm controller would forward passes [`SafetyGate::check`], a pure
//! function of the pose, the time it arrived and the configuration. It refuses, with one
//! [`Refusal`] per rule, any pose that is not a grasp, not finite, not a rotation, outside
//! the workspace, not confident enough, or not fresh on the pipeline's one clock
//! (`CLOCK_MONOTONIC`). The arm holds position on every refusal.
//!
//! Age is only meaningful when capture and arrival are stamped on the same clock. A capture
//! stamp after the arrival (a driver stamping `CLOCK_REALTIME`, whose epoch is 1970, reads as
//! decades in the future on the monotonic clock) is refused as [`Refusal::CaptureInFuture`]
//! rather than taken as age 0.

use serde::{Deserialize, Serialize};
use shared_types::messages::{GraspPose, Pose3, PoseStatus};

/// The checks' settings (part of the `[arm]` section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// A pose whose frame was captured longer ago than this is never forwarded.
    pub max_pose_age_ms: f64,
    /// Poses below this confidence (0..1) are never forwarded.
    pub min_confidence: f64,
    /// The box, in the robot base frame, that a grasp position must lie in: `[x, y, z]`
    /// minimum and maximum, metres. Set it to the arm's reach on the robot.
    pub workspace_min_m: [f64; 3],
    pub workspace_max_m: [f64; 3],
}

impl Default for SafetyConfig {
    /// Reach of the default camera set-up (0.22 m above the base, looking along +x): the
    /// paper's and the simulator's scenes lie 0.4-1.5 m ahead on the floor.
    fn default() -> Self {
        Self {
            max_pose_age_ms: 100.0,
            min_confidence: 0.5,
            workspace_min_m: [0.1, -1.5, -0.5],
            workspace_max_m: [2.0, 1.5, 1.5],
        }
    }
}

/// Why a configuration is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SafetyConfigError(String);

impl SafetyConfigError {
    pub fn new(problems: String) -> Self {
        Self(problems)
    }
}

impl SafetyConfig {
    /// Every problem at once, so one run shows them all.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        let mut problems = Vec::new();
        if !(self.max_pose_age_ms.is_finite()
            && self.max_pose_age_ms > 0.0
            && self.max_pose_age_ms <= 10_000.0)
        {
            problems.push(format!(
                "[arm] max_pose_age_ms = {}: use a number in (0, 10000]",
                self.max_pose_age_ms
            ));
        }
        if !(0.0..=1.0).contains(&self.min_confidence) {
            problems.push(format!(
                "[arm] min_confidence = {}: use a number in [0, 1]",
                self.min_confidence
            ));
        }
        let (lo, hi) = (self.workspace_min_m, self.workspace_max_m);
        if !(0..3).all(|i| lo[i].is_finite() && hi[i].is_finite() && lo[i] < hi[i]) {
            problems.push(format!(
                "[arm] workspace_min_m = {lo:?}, workspace_max_m = {hi:?}: finite, and min < max on every axis"
            ));
        }
        match problems.is_empty() {
            true => Ok(()),
            false => Err(SafetyConfigError(problems.join("; "))),
        }
    }
}

/// One rule of the gate; [`Refusal::name`] is what the stats and the poses file say.
/// `Refusal as usize` is its index in [`Refusal::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum Refusal {
    /// No detection, estimate failed, bad frame: there is no grasp to forward.
    NotAGrasp = 0,
    /// The pose carries no capture time.
    NoCaptureTime,
    /// Captured after it arrived: the capture stamp is on another clock.
    CaptureInFuture,
    /// Captured longer ago than `max_pose_age_ms`.
    Stale,
    /// A position, rotation or confidence is NaN or infinite.
    NotFinite,
    /// A rotation quaternion is not of unit length.
    NotARotation,
    /// The grasp lies outside the workspace box (base frame).
    OutOfWorkspace,
    /// Confidence below `min_confidence`.
    LowConfidence,
    /// A newer pose arrived in the same batch.
    Superseded,
}

impl Refusal {
    pub const ALL: [Refusal; 9] = [
        Self::NotAGrasp,
        Self::NoCaptureTime,
        Self::CaptureInFuture,
        Self::Stale,
        Self::NotFinite,
        Self::NotARotation,
        Self::OutOfWorkspace,
        Self::LowConfidence,
        Self::Superseded,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::NotAGrasp => "not_a_grasp",
            Self::NoCaptureTime => "no_capture_time",
            Self::CaptureInFuture => "capture_in_future",
            Self::Stale => "stale",
            Self::NotFinite => "not_finite",
            Self::NotARotation => "not_a_rotation",
            Self::OutOfWorkspace => "out_of_workspace",
            Self::LowConfidence => "low_confidence",
            Self::Superseded => "superseded",
        }
    }
}

/// How far from 1 a quaternion's norm may be (f32 storage rounds a unit one by ~1e-7).
const UNIT_TOLERANCE: f32 = 1e-3;

/// The gate.
#[derive(Debug, Clone)]
pub struct SafetyGate {
    cfg: SafetyConfig,
}

impl SafetyGate {
    pub fn new(cfg: SafetyConfig) -> Result<Self, SafetyConfigError> {
        cfg.validate()?;
        Ok(Self { cfg })
    }

    /// Whether `p`, arrived at `received_ns` (`CLOCK_MONOTONIC`), may go to the arm.
    pub fn check(&self, p: &GraspPose, received_ns: u64) -> Result<(), Refusal> {
        if p.status != PoseStatus::OK {
            return Err(Refusal::NotAGrasp);
        }
        let capture = p.stamps.capture_ns;
        if capture == 0 {
            return Err(Refusal::NoCaptureTime);
        }
        let Some(age_ns) = graspline_transport::clock::elapsed_ns(capture, received_ns) else {
            return Err(Refusal::CaptureInFuture);
        };
        if age_ns as f64 / 1e6 > self.cfg.max_pose_age_ms {
            return Err(Refusal::Stale);
        }
        let poses = [&p.camera_from_grasp, &p.base_from_grasp];
        let finite = poses.iter().all(|q| finite_pose(q))
            && p.confidence.is_finite()
            && p.chuck_axis_camera.iter().all(|v| v.is_finite());
        if !finite {
            return Err(Refusal::NotFinite);
        }
        if !poses.iter().all(|q| unit_rotation(q)) {
            return Err(Refusal::NotARotation);
        }
        let t = p.base_from_grasp.translation_m;
        let (lo, hi) = (self.cfg.workspace_min_m, self.cfg.workspace_max_m);
        if !(0..3).all(|i| (lo[i]..=hi[i]).contains(&f64::from(t[i]))) {
            return Err(Refusal::OutOfWorkspace);
        }
        if f64::from(p.confidence) < self.cfg.min_confidence {
            return Err(Refusal::LowConfidence);
        }
        Ok(())
    }
}

fn finite_pose(p: &Pose3) -> bool {
    p.translation_m
        .iter()
        .chain(&p.rotation_xyzw)
        .all(|v| v.is_finite())
}

fn unit_rotation(p: &Pose3) -> bool {
    let n2: f32 = p.rotation_xyzw.iter().map(|v| v * v).sum();
    (n2.sqrt() - 1.0).abs() <= UNIT_TOLERANCE
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::StageStamps;

    const NOW: u64 = 5_000_000_000_000;

    /// A pose the gate forwards: 1 m ahead on the floor, fresh, confident.
    fn good() -> GraspPose {
        let stamps = StageStamps {
            capture_ns: NOW - 20_000_000,
            ..StageStamps::default()
        };
        let mut p = GraspPose::failed(7, PoseStatus::OK, "", stamps);
        p.camera_from_grasp.translation_m = [0.0, 0.2, 1.0];
        p.base_from_grasp.translation_m = [1.0, 0.0, 0.0];
        p.chuck_axis_camera = [1.0, 0.0, 0.0];
        p.confidence = 0.9;
        p
    }

    fn gate() -> SafetyGate {
        SafetyGate::new(SafetyConfig::default()).unwrap()
    }

    #[test]
    fn all_lists_every_reason_at_its_index() {
        for (i, r) in Refusal::ALL.iter().enumerate() {
            assert_eq!(*r as usize, i, "{r:?}");
        }
    }

    #[test]
    fn a_fresh_finite_confident_pose_in_the_workspace_passes() {
        assert_eq!(gate().check(&good(), NOW), Ok(()));
    }

    #[test]
    fn each_rule_refuses_with_its_own_reason() {
        let g = gate();
        type Spoil = fn(&mut GraspPose);
        let cases: [(Refusal, Spoil); 8] = [
            (Refusal::NotAGrasp, |p| {
                p.status = PoseStatus::ESTIMATE_FAILED
            }),
            (Refusal::NoCaptureTime, |p| p.stamps.capture_ns = 0),
            // A driver that stamps CLOCK_REALTIME: 2026 in ns since 1970.
            (Refusal::CaptureInFuture, |p| {
                p.stamps.capture_ns = 1_797_000_000_000_000_000
            }),
            (Refusal::Stale, |p| {
                p.stamps.capture_ns = NOW - 1_000_000_000
            }),
            (Refusal::NotFinite, |p| {
                p.base_from_grasp.translation_m = [f32::NAN; 3]
            }),
            (Refusal::NotARotation, |p| {
                p.base_from_grasp.rotation_xyzw = [0.0; 4]
            }),
            (Refusal::OutOfWorkspace, |p| {
                p.base_from_grasp.translation_m = [3.5, 0.0, 0.0]
            }),
            (Refusal::LowConfidence, |p| p.confidence = 0.3),
        ];
        for (want, spoil) in cases {
            let mut p = good();
            spoil(&mut p);
            assert_eq!(g.check(&p, NOW), Err(want), "{want:?}");
        }
        let mut p = good();
        p.confidence = f32::NAN;
        assert_eq!(g.check(&p, NOW), Err(Refusal::NotFinite));
        p = good();
        p.camera_from_grasp.rotation_xyzw = [0.0, 0.0, 0.0, 2.0];
        assert_eq!(g.check(&p, NOW), Err(Refusal::NotARotation));
    }

    #[test]
    fn a_configuration_that_would_open_the_gate_is_refused() {
        for spoil in [
            |c: &mut SafetyConfig| c.max_pose_age_ms = f64::NAN,
            |c: &mut SafetyConfig| c.max_pose_age_ms = 0.0,
            |c: &mut SafetyConfig| c.max_pose_age_ms = f64::INFINITY,
            |c: &mut SafetyConfig| c.min_confidence = f64::NAN,
            |c: &mut SafetyConfig| c.min_confidence = -0.1,
            |c: &mut SafetyConfig| c.workspace_min_m[0] = f64::NAN,
            |c: &mut SafetyConfig| c.workspace_max_m = c.workspace_min_m,
        ] {
            let mut c = SafetyConfig::default();
            spoil(&mut c);
            assert!(SafetyGate::new(c.clone()).is_err(), "{c:?}");
        }
        let c = SafetyConfig {
            max_pose_age_ms: f64::NAN,
            min_confidence: 2.0,
            ..SafetyConfig::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(
            e.contains("max_pose_age_ms") && e.contains("min_confidence"),
            "{e}"
        );
    }
}
