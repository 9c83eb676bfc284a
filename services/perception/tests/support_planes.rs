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

mod sim_scenes;

use graspline_perception::{EstimatorConfig, GraspEstimator, metrics};
use graspline_sim::scenario;
use nalgebra::Point3;
use sim_scenes::{estimate_scene, good_of, scenes};

#[test]
fn a_table_seen_steeply_from_above_is_found() {
    let opts = scenario::RandomOptions {
        seed: 3,
        pitch_down_deg: (60.0, 80.0),
        ..Default::default()
    };
    let good = good_of(opts, 20, EstimatorConfig::default());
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
    let good = good_of(opts, 40, EstimatorConfig::default());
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
        // Refused: by `grip_behind_box` before depth-edge pixels were left out of the box
        // samples, by the part split since.
        (Err(_), _, _) => {}
    }
}
