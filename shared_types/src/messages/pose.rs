use std::fmt;

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::{LAYOUT_VERSION, Pose3};

/// Bytes of [`GraspPose::failure_reason`].
pub const REASON_LEN: usize = 40;

/// When each stage touched a frame (`CLOCK_MONOTONIC` ns, 0 = not reached). The stamps
/// travel with the frame's messages, so the arm controller can split the end-to-end latency
/// into stages without clocks of its own.
#[repr(C)]
#[derive(Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("graspline.StageStamps.v1")]
pub struct StageStamps {
    /// The camera exposed the frame.
    pub capture_ns: u64,
    /// `camera-ingest` handed the written sample to iceoryx2.
    pub ingest_sent_ns: u64,
    /// `detector` had the frame sample in hand.
    pub detector_received_ns: u64,
    /// `detector` handed its detections to iceoryx2.
    pub detector_sent_ns: u64,
    /// `grasp-estimator` had the frame sample in hand.
    pub estimator_frame_ns: u64,
    /// `grasp-estimator` had the frame's detections in hand.
    pub estimator_detections_ns: u64,
    /// `grasp-estimator` handed the pose to iceoryx2.
    pub estimator_sent_ns: u64,
}

impl fmt::Debug for StageStamps {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rel = |t: u64| {
            if t == 0 || self.capture_ns == 0 {
                None
            } else {
                Some(t.saturating_sub(self.capture_ns) / 1000)
            }
        };
        f.debug_struct("StageStamps (us after capture)")
            .field("capture_ns", &self.capture_ns)
            .field("ingest_sent", &rel(self.ingest_sent_ns))
            .field("detector_received", &rel(self.detector_received_ns))
            .field("detector_sent", &rel(self.detector_sent_ns))
            .field("estimator_frame", &rel(self.estimator_frame_ns))
            .field("estimator_detections", &rel(self.estimator_detections_ns))
            .field("estimator_sent", &rel(self.estimator_sent_ns))
            .finish()
    }
}

/// Outcome of one frame at the grasp estimator.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("graspline.PoseStatus.v1")]
pub struct PoseStatus(pub u32);

impl PoseStatus {
    /// A grasp: the pose fields are meaningful.
    pub const OK: Self = Self(0);
    /// The detector found no drill in the frame.
    pub const NO_DETECTION: Self = Self(1);
    /// The estimator refused the box (`failure_reason` says why, e.g. `no_support_plane`).
    pub const ESTIMATE_FAILED: Self = Self(2);
    /// The frame message could not be read (`failure_reason` says why).
    pub const BAD_FRAME: Self = Self(3);

    pub fn name(self) -> &'static str {
        match self {
            Self::OK => "ok",
            Self::NO_DETECTION => "no_detection",
            Self::ESTIMATE_FAILED => "estimate_failed",
            Self::BAD_FRAME => "bad_frame",
            _ => "unknown",
        }
    }
}

impl fmt::Debug for PoseStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The grasp for one frame.
///
/// The grasp frame: origin = grip centre; x = chuck direction projected onto the support
/// plane; z = support normal (up); y = z × x.
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
#[type_name("graspline.GraspPose.v2")]
pub struct GraspPose {
    pub layout_version: u32,
    pub status: PoseStatus,
    pub frame_id: u64,
    /// ASCII, NUL-padded: the estimator's reason code when `status` is not OK; on an OK pose,
    /// empty, or the rule that capped its confidence below the arm's threshold whatever the
    /// fit said (`box_shift_unstable`, `chuck_sign_undecided`, `chuck_tip_beyond_drill`).
    pub failure_reason: [u8; REASON_LEN],
    /// The grasp in the camera optical frame.
    pub camera_from_grasp: Pose3,
    /// The grasp in the robot base frame (`base_from_camera * camera_from_grasp`).
    pub base_from_grasp: Pose3,
    /// Estimated 3-D chuck direction (motor body → chuck tip), camera optical frame.
    pub chuck_axis_camera: [f32; 3],
    /// Support-plane normal (up), camera optical frame.
    pub floor_normal_camera: [f32; 3],
    /// 0..1, the estimator's confidence.
    pub confidence: f32,
    /// Score of the detector box the grasp came from.
    pub detection_score: f32,
    /// Evaluation only, never control: the grasp's position error against the ground truth
    /// the frame came with (a simulator's, or a frame directory's label), equation (1) of the
    /// paper; NaN when the frame had none or the pose is not OK.
    pub truth_position_error_m: f32,
    /// Evaluation only: the floor-plane chuck angle against that ground truth, degrees,
    /// equation (2) of the paper; NaN as above.
    pub truth_orientation_error_deg: f32,
    pub stamps: StageStamps,
}

impl GraspPose {
    /// A pose message for `frame_id` with the given status and nothing estimated.
    pub fn failed(frame_id: u64, status: PoseStatus, reason: &str, stamps: StageStamps) -> Self {
        let mut p = Self {
            layout_version: LAYOUT_VERSION,
            status,
            frame_id,
            failure_reason: [0; REASON_LEN],
            camera_from_grasp: Pose3::IDENTITY,
            base_from_grasp: Pose3::IDENTITY,
            chuck_axis_camera: [0.0; 3],
            floor_normal_camera: [0.0; 3],
            confidence: 0.0,
            detection_score: 0.0,
            truth_position_error_m: f32::NAN,
            truth_orientation_error_deg: f32::NAN,
            stamps,
        };
        p.set_reason(reason);
        p
    }

    /// Stores `reason`, cut to [`REASON_LEN`] bytes at a character boundary.
    pub fn set_reason(&mut self, reason: &str) {
        self.failure_reason = [0; REASON_LEN];
        let mut n = reason.len().min(REASON_LEN);
        while !reason.is_char_boundary(n) {
            n -= 1;
        }
        self.failure_reason[..n].copy_from_slice(&reason.as_bytes()[..n]);
    }

    pub fn reason(&self) -> &str {
        let end = self
            .failure_reason
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(REASON_LEN);
        std::str::from_utf8(&self.failure_reason[..end]).unwrap_or("<not utf-8>")
    }

    pub fn position_m(&self) -> [f32; 3] {
        self.camera_from_grasp.translation_m
    }

    /// `(position m, orientation deg)` against the frame's ground truth, when it was scored.
    pub fn truth_errors(&self) -> Option<(f64, f64)> {
        (self.truth_position_error_m.is_finite()).then_some((
            f64::from(self.truth_position_error_m),
            f64::from(self.truth_orientation_error_deg),
        ))
    }
}

impl fmt::Debug for GraspPose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = f.debug_struct("GraspPose");
        s.field("frame_id", &self.frame_id)
            .field("status", &self.status);
        if self.status == PoseStatus::OK {
            s.field("camera_from_grasp", &self.camera_from_grasp)
                .field("base_from_grasp", &self.base_from_grasp)
                .field("chuck_axis_camera", &self.chuck_axis_camera)
                .field("confidence", &self.confidence);
        } else {
            s.field("failure_reason", &self.reason());
        }
        s.finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reason_round_trips_and_is_cut() {
        let mut p = GraspPose::failed(
            9,
            PoseStatus::ESTIMATE_FAILED,
            "no_support_plane",
            StageStamps::default(),
        );
        assert_eq!(p.reason(), "no_support_plane");
        p.set_reason(&"é".repeat(30));
        assert_eq!(p.reason().len(), 40);
        let dbg = format!("{p:?}");
        assert!(dbg.contains("estimate_failed"), "{dbg}");
    }
}
