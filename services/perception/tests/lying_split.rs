//! A lying drill seen from low (camera 0.2-0.3 m up): the part in front, battery or body,
//! hides the grip's foot and the other part's, so the floor grid splits the drill and the
//! part kept alone shows no grip band. The pieces beside it are joined, and the fit on
//! them is kept only where they lie as a hidden part would; failing that, the drill is
//! read as two strips with the grip hidden between them.
mod sim_scenes;
mod support;

use graspline_perception::{
    DepthImage, EstimateError, EstimatorConfig, FitPath, GraspEstimate, GraspEstimator, Posture,
    metrics,
};
use graspline_sim::scenario::RandomOptions;
use support::raycast::{DrillSpec, Frame, Scene, render};

fn low(drill: DrillSpec, h: f64, dist: f64, yaw: f64) -> Frame {
    render(&Scene {
        camera_height_m: h,
        pitch_down_deg: None,
        lying: true,
        ..Scene::paper(drill, dist, yaw)
    })
}

fn estimate(est: &mut GraspEstimator, f: &Frame) -> Result<GraspEstimate, EstimateError> {
    est.estimate(
        &DepthImage {
            depth: &f.depth,
            intrinsics: &f.intrinsics,
        },
        f.loose_bbox(0.05),
    )
}

fn errors(g: &GraspEstimate, f: &Frame) -> (f64, f64) {
    (
        metrics::position_error_m(&g.position_m, &f.grip_center),
        metrics::orientation_error_deg(&g.chuck_axis, &f.chuck_axis, &f.floor_normal),
    )
}

/// Frames refused before the join (no grip band, or too short a body), now found.
#[test]
fn split_drill_is_joined() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    for (name, drill, h, dist, yaw) in [
        ("A", DrillSpec::A, 0.3, 0.7, 240.0),
        ("A", DrillSpec::A, 0.3, 0.7, 270.0),
        ("A", DrillSpec::A, 0.3, 1.0, 330.0),
        ("B", DrillSpec::B, 0.2, 0.7, 210.0),
        ("B", DrillSpec::B, 0.2, 1.0, 345.0),
        ("B", DrillSpec::B, 0.3, 0.7, 255.0),
        ("B", DrillSpec::B, 0.3, 1.0, 255.0),
    ] {
        let f = low(drill, h, dist, yaw);
        let what = format!("{name} h {h} d {dist} yaw {yaw}");
        let g = estimate(&mut est, &f).unwrap_or_else(|e| panic!("{what}: {e}"));
        let (pos, ori) = errors(&g, &f);
        assert!(pos < 0.012, "{what}: position error {:.1} mm", pos * 1e3);
        assert!(ori < 3.0, "{what}: orientation error {ori:.2} deg");
        assert_eq!(g.posture, Posture::Lying, "{what}");
    }
}

/// Joined fits that read the band on the far part (grip 6-7 cm off, one reversed) before
/// the grip had to lie between the parts: now refused, or placed from the battery with the
/// grip hidden (`robust/lying_gap.rs`), which must then be right.
#[test]
fn joined_grip_on_the_far_part_is_refused() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let mut placed = 0;
    for (name, drill, h, dist, yaw) in [
        ("A", DrillSpec::A, 0.2, 0.7, 75.0),
        ("A", DrillSpec::A, 0.2, 1.0, 255.0),
        ("B", DrillSpec::B, 0.2, 1.0, 60.0),
        ("B", DrillSpec::B, 0.3, 1.0, 60.0),
        ("B", DrillSpec::B, 0.3, 1.0, 240.0),
    ] {
        let f = low(drill, h, dist, yaw);
        if let Ok(g) = estimate(&mut est, &f) {
            let (pos, ori) = errors(&g, &f);
            let what = format!("{name} h {h} d {dist} yaw {yaw}");
            assert!(pos < 0.025, "{what}: position error {:.1} mm", pos * 1e3);
            assert!(ori < 3.0, "{what}: orientation error {ori:.2} deg");
            placed += 1;
        }
    }
    // Two of them show body and battery as two clean strips (17-19 mm, under 2 deg); a
    // third, whose body reaches as far from the battery both ways, is told by its narrower
    // chuck (4 mm, 0.5 deg, at a confidence under the arm's threshold).
    assert_eq!(placed, 3, "frames placed with the grip hidden");
}

/// Development `--lying 1` seed 0 scenes 106, 262 and 306 (types B, A and B, seen from 22,
/// 28 and 44 deg above, the grip hidden between body and battery): the body reaches
/// as far from the battery both ways, so both chuck signs agreed with themselves and the
/// frames were refused (`hidden_grip_no_chuck_end`). The chuck, narrower across than the
/// housing's back, tells them now: 0.9, 0.6 and 1.2 cm and 3, 1 and 2 deg off (at 0.47,
/// 0.40 and 0.24: a tie broken is not acted on unless the rest of the evidence is strong).
#[test]
fn a_hidden_grip_s_tie_is_broken_by_the_narrower_chuck() {
    let scenes = sim_scenes::scenes(RandomOptions {
        seed: 0,
        lying_probability: 1.0,
        ..Default::default()
    });
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for i in [106, 262, 306] {
        let g = sim_scenes::posed_well(&scenes, i, &mut est);
        let path = g.evidence.map(|e| e.path);
        assert_eq!(path, Some(FitPath::LyingHiddenGrip), "scene {i}");
    }
}
