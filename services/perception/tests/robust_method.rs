//! The robust method on the analytic fixture: the paper's patterns, tilted cameras, loose
//! boxes, side handle, a lying drill, distractors and depth noise.
mod support;

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, Posture, metrics};
use support::raycast::{DrillSpec, Frame, Prim, Scene, render};

struct Check {
    pos_m: f64,
    ori_deg: f64,
}

fn run(est: &mut GraspEstimator, f: &Frame, grow: f32, posture: Posture, tol: &Check, what: &str) {
    let g = est
        .estimate(
            &DepthImage {
                depth: &f.depth,
                intrinsics: &f.intrinsics,
            },
            f.loose_bbox(grow),
        )
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    let pos = metrics::position_error_m(&g.position_m, &f.grip_center);
    let ori = metrics::orientation_error_deg(&g.chuck_axis, &f.chuck_axis, &f.floor_normal);
    assert!(
        pos <= tol.pos_m,
        "{what}: position error {:.1} mm",
        pos * 1e3
    );
    assert!(ori <= tol.ori_deg, "{what}: orientation error {ori:.2} deg");
    assert_eq!(g.posture, posture, "{what}");
    let floor = metrics::orientation_error_3d_deg(&g.floor_normal, &f.floor_normal);
    assert!(floor < 1.0, "{what}: floor normal off by {floor:.2} deg");
    assert!(
        (g.floor_offset_m - f.floor_offset_m).abs() < 0.01,
        "{what}: floor offset"
    );
    assert!(
        (0.3..=1.0).contains(&g.confidence),
        "{what}: confidence {}",
        g.confidence
    );
    // The grasp frame: origin at the grip, z up, x along the chuck's floor projection.
    let r = g.camera_from_grasp.rotation;
    assert!((g.camera_from_grasp.translation.vector - g.position_m.coords).norm() < 1e-12);
    assert!((r * nalgebra::Vector3::z() - g.floor_normal.into_inner()).norm() < 1e-9);
    assert!((r * nalgebra::Vector3::x()).dot(&g.chuck_axis) > 0.0);
}

const PAPER: Check = Check {
    pos_m: 0.01,
    ori_deg: 2.5,
};

#[test]
fn paper_patterns_all_yaws_both_drills() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    for (name, drill) in [("A", DrillSpec::A), ("B", DrillSpec::B)] {
        for dist in [0.6, 0.8] {
            for yaw in (0..8).map(|i| 45.0 * i as f64) {
                let f = render(&Scene::paper(drill, dist, yaw));
                run(
                    &mut est,
                    &f,
                    0.0,
                    Posture::Standing,
                    &PAPER,
                    &format!("{name} {dist} {yaw}"),
                );
            }
        }
    }
}

#[test]
fn far_better_than_the_paper_method() {
    let mut robust = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let mut paper = GraspEstimator::new(EstimatorConfig {
        method: graspline_perception::Method::Paper,
        ..Default::default()
    });
    let (mut worst_robust, mut best_paper, mut worst_paper_ori) = (0.0f64, f64::INFINITY, 0.0f64);
    for yaw in (0..8).map(|i| 45.0 * i as f64) {
        let f = render(&Scene::paper(DrillSpec::B, 0.8, yaw));
        let img = DepthImage {
            depth: &f.depth,
            intrinsics: &f.intrinsics,
        };
        let r = robust.estimate(&img, f.bbox).expect("robust");
        let p = paper.estimate(&img, f.bbox).expect("paper");
        worst_robust = worst_robust.max(metrics::position_error_m(&r.position_m, &f.grip_center));
        best_paper = best_paper.min(metrics::position_error_m(&p.position_m, &f.grip_center));
        worst_paper_ori = worst_paper_ori.max(metrics::orientation_error_deg(
            &p.chuck_axis,
            &f.chuck_axis,
            &f.floor_normal,
        ));
    }
    assert!(
        worst_robust < 0.5 * best_paper,
        "robust {worst_robust} vs paper {best_paper}"
    );
    assert!(worst_paper_ori > 20.0);
}

#[test]
fn loose_detector_box() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let tol = Check {
        pos_m: 0.01,
        ori_deg: 4.0,
    };
    for (drill, yaw) in [
        (DrillSpec::A, 30.0),
        (DrillSpec::A, 160.0),
        (DrillSpec::A, 250.0),
        (DrillSpec::B, 160.0),
        (DrillSpec::B, 250.0),
    ] {
        let f = render(&Scene::paper(drill, 0.7, yaw));
        run(
            &mut est,
            &f,
            0.1,
            Posture::Standing,
            &tol,
            &format!("loose box yaw {yaw}"),
        );
    }
}

const TILTED: [(f64, f64, f64, f64); 6] = [
    (0.5, 0.6, 20.0, 3.0),
    (0.9, 1.0, 110.0, -4.0),
    (1.2, 1.3, 200.0, 5.0),
    (0.7, 0.5, 290.0, -2.0),
    (0.35, 1.2, 340.0, 0.0),
    (1.0, 0.8, 65.0, 4.0),
];

fn tilted(drill: DrillSpec, (h, d, yaw, roll): (f64, f64, f64, f64)) -> Frame {
    render(&Scene {
        camera_height_m: h,
        pitch_down_deg: None,
        roll_deg: roll,
        ..Scene::paper(drill, d, yaw)
    })
}

#[test]
fn tilted_and_rolled_cameras() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let tol = Check {
        pos_m: 0.012,
        ori_deg: 5.0,
    };
    for drill in [DrillSpec::A, DrillSpec::B] {
        for case in TILTED {
            if drill == DrillSpec::B && case.2 == 200.0 {
                continue; // known limitation, see below
            }
            run(
                &mut est,
                &tilted(drill, case),
                0.05,
                Posture::Standing,
                &tol,
                &format!("{case:?}"),
            );
        }
    }
}

fn lying(drill: DrillSpec, yaw: f64) -> Frame {
    render(&Scene {
        camera_height_m: 0.8,
        pitch_down_deg: None,
        lying: true,
        ..Scene::paper(drill, 0.8, yaw)
    })
}

#[test]
fn lying_drill() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let tol = Check {
        pos_m: 0.01,
        ori_deg: 4.0,
    };
    for (drill, yaw) in [
        (DrillSpec::A, 10.0),
        (DrillSpec::A, 150.0),
        (DrillSpec::A, 230.0),
        (DrillSpec::A, 300.0),
        (DrillSpec::B, 150.0),
        (DrillSpec::B, 300.0),
    ] {
        run(
            &mut est,
            &lying(drill, yaw),
            0.05,
            Posture::Lying,
            &tol,
            &format!("lying yaw {yaw}"),
        );
    }
}

#[test]
fn distractors_next_to_the_drill() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    for drill in [DrillSpec::A, DrillSpec::B] {
        for yaw in [0.0, 135.0, 270.0] {
            let sc = Scene {
                camera_height_m: 0.6,
                pitch_down_deg: None,
                distractors: vec![
                    // a box 8 cm beyond the reach of the chuck, a can behind the drill
                    Prim::cuboid([0.85, -0.27, 0.06], [0.05, 0.04, 0.06]),
                    Prim::cylinder([1.05, 0.12, 0.1], 'z', 0.04, 0.1),
                ],
                ..Scene::paper(drill, 0.85, yaw)
            };
            run(
                &mut est,
                &render(&sc),
                0.1,
                Posture::Standing,
                &PAPER,
                &format!("distractors yaw {yaw}"),
            );
        }
    }
}

#[test]
fn gaussian_depth_noise() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let tol = Check {
        pos_m: 0.012,
        ori_deg: 2.5,
    };
    for drill in [DrillSpec::A, DrillSpec::B] {
        for (i, yaw) in [15.0, 100.0, 190.0, 280.0].into_iter().enumerate() {
            let sc = Scene {
                camera_height_m: 0.7,
                pitch_down_deg: None,
                noise_seed: Some(i as u64),
                ..Scene::paper(drill, 1.1, yaw)
            };
            run(
                &mut est,
                &render(&sc),
                0.05,
                Posture::Standing,
                &tol,
                &format!("noise yaw {yaw}"),
            );
        }
    }
}

/// Cases the robust method still gets wrong or refuses (run with `--ignored`): the side
/// handle pulls the cross-section refinement when the box is loose or the camera high,
/// and a lying drill seen end-on shows no grip band (refused); lying type B at yaw 10 comes
/// out 9° off (its side handle pulls the refinement), no longer reversed.
#[test]
#[ignore = "known limitations of the robust method"]
fn known_limitations() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    let tol = Check {
        pos_m: 0.01,
        ori_deg: 4.0,
    };
    run(
        &mut est,
        &render(&Scene::paper(DrillSpec::B, 0.7, 30.0)),
        0.1,
        Posture::Standing,
        &tol,
        "loose B 30",
    );
    run(
        &mut est,
        &tilted(DrillSpec::B, TILTED[2]),
        0.05,
        Posture::Standing,
        &tol,
        "tilted B 200",
    );
    for (drill, yaw) in [
        (DrillSpec::A, 80.0),
        (DrillSpec::B, 10.0),
        (DrillSpec::B, 80.0),
        (DrillSpec::B, 230.0),
    ] {
        run(
            &mut est,
            &lying(drill, yaw),
            0.05,
            Posture::Lying,
            &tol,
            &format!("lying {yaw}"),
        );
    }
}

/// A tall box behind the drill fills the middle of the detector box through the gap under
/// the body: whatever is kept, the estimate must be the drill's or an error, never the
/// background's grip.
#[test]
fn background_through_the_gaps_is_never_the_drill() {
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    for drill in [DrillSpec::A, DrillSpec::B] {
        for yaw in [90.0, 270.0] {
            let sc = Scene {
                camera_height_m: 0.35,
                pitch_down_deg: None,
                distractors: vec![Prim::cuboid([1.15, 0.0, 0.2], [0.08, 0.3, 0.2])],
                ..Scene::paper(drill, 0.8, yaw)
            };
            let f = render(&sc);
            let img = DepthImage {
                depth: &f.depth,
                intrinsics: &f.intrinsics,
            };
            if let Ok(g) = est.estimate(&img, f.loose_bbox(0.05)) {
                let pos = metrics::position_error_m(&g.position_m, &f.grip_center);
                let ori =
                    metrics::orientation_error_deg(&g.chuck_axis, &f.chuck_axis, &f.floor_normal);
                assert!(pos < 0.02 && ori < 10.0, "yaw {yaw}: {pos} m, {ori} deg");
            }
        }
    }
}
