//! Support planes of real rooms, on random scenes with labelled boxes.
//!
//! A camera looking down steeply at the table (a robot's head or arm camera, 60-80 deg):
//! the table's normal is then past the first support-plane search's cone, and the steep
//! search must find it. With the first search alone most of these frames were refused or
//! posed on a wrong plane: on these 20 frames 2 were right with the first search alone, 16
//! with the steep one.
//!
//! A drill on a table, the room's floor beyond its edges: the support is the table top the
//! drill stands on, not the lower floor.

use graspline_framedir::GraspTruth;
use graspline_perception::metrics;
use graspline_perception::{
    DepthImage, EstimateError, EstimatorConfig, GraspEstimate, GraspEstimator, PixelBox,
};
use graspline_sim::{Simulator, scenario};
use nalgebra::{Point3, Vector3};

/// Scene `i` rendered, its labelled box estimated: the result, the grasp truth and the
/// floor normal (camera frame).
fn estimate_scene(
    scenes: &scenario::RandomScenes,
    i: usize,
    est: &mut GraspEstimator,
) -> (
    Result<GraspEstimate, EstimateError>,
    GraspTruth,
    Vector3<f64>,
) {
    let scene = scenes.scene(i).expect("scene");
    let f = Simulator::new(scene.intrinsics).render(&scene);
    let d = f.truth.drill.as_ref().expect("a drill in view");
    let truth = d.grasp.expect("simulated truth has a grasp");
    let [x0, y0, x1, y1] = d.bbox_xyxy.map(|v| v as f32);
    let depth = DepthImage {
        depth: &f.image.depth,
        intrinsics: &scene.intrinsics,
    };
    let r = est.estimate(&depth, PixelBox { x0, y0, x1, y1 });
    (r, truth, Vector3::from(f.truth.floor_normal))
}

fn scenes(opts: scenario::RandomOptions) -> scenario::RandomScenes {
    scenario::RandomScenes::new(opts).expect("random scenes (the mesh drills ship in data/drills)")
}

/// How many of the first `n` scenes are posed within 2 cm / 10 deg.
fn good_of(opts: scenario::RandomOptions, n: usize) -> usize {
    let scenes = scenes(opts);
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    let mut good = 0;
    for i in 0..n {
        if let (Ok(g), truth, floor) = estimate_scene(&scenes, i, &mut est) {
            let pos = metrics::position_error_m(&g.position_m, &Point3::from(truth.position_m));
            let ori = metrics::orientation_error_deg(
                &g.chuck_axis,
                &Vector3::from(truth.chuck_axis),
                &floor,
            );
            good += usize::from(pos <= 0.02 && ori <= 10.0);
        }
    }
    good
}

#[test]
fn a_table_seen_steeply_from_above_is_found() {
    let opts = scenario::RandomOptions {
        seed: 3,
        pitch_down_deg: (60.0, 80.0),
        ..Default::default()
    };
    let good = good_of(opts, 20);
    assert!(
        good >= 14,
        "{good} of 20 steep views posed within 2 cm / 10 deg"
    );
}

#[test]
fn a_drill_on_a_table_stands_on_the_table_not_the_floor_beyond() {
    let opts = scenario::RandomOptions {
        seed: 3,
        table_probability: 1.0,
        ..Default::default()
    };
    let good = good_of(opts, 40);
    assert!(
        good >= MIN_ON_TABLE,
        "{good} of 40 drills on tables posed within 2 cm / 10 deg"
    );
}

/// 39 with the foot tests of the support search, 31 without.
const MIN_ON_TABLE: usize = 36;

/// A drill on a table at the wall, the camera 16 cm above the table: the fit once took what
/// lies behind the drill and posed it 0.48 m off at confidence 0.95. It must be refused or
/// right.
#[test]
fn a_pose_is_never_on_what_lies_behind_the_drill() {
    let scenes = scenes(scenario::RandomOptions {
        seed: 0,
        lying_probability: 0.2,
        table_probability: 1.0,
        ..Default::default()
    });
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    match estimate_scene(&scenes, 494, &mut est) {
        (Ok(g), truth, _) => {
            let pos = metrics::position_error_m(&g.position_m, &Point3::from(truth.position_m));
            assert!(pos < 0.05, "posed {pos:.3} m off");
        }
        (Err(e), _, _) => assert_eq!(
            e.rule(),
            graspline_perception::Refusal::GripBehindBox,
            "{e}"
        ),
    }
}
