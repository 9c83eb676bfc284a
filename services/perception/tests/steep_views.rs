//! A camera looking down steeply at the table (a robot's head or arm camera, 60-80 deg):
//! the table's normal is then past the first support-plane search's cone, and the steep
//! search must find it. With the first search alone most of these frames were refused or
//! posed on a wrong plane: on these 20 frames 2 were right with the first search alone, 16
//! with the steep one.

use graspline_perception::metrics;
use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, PixelBox};
use graspline_sim::{Simulator, scenario};
use nalgebra::{Point3, Vector3};

#[test]
fn a_table_seen_steeply_from_above_is_found() {
    let scenes = scenario::RandomScenes::new(scenario::RandomOptions {
        seed: 3,
        pitch_down_deg: (60.0, 80.0),
        ..Default::default()
    })
    .expect("random scenes (the mesh drills ship in data/drills)");
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    let (n, mut good) = (20, 0);
    for i in 0..n {
        let scene = scenes.scene(i).expect("scene");
        let f = Simulator::new(scene.intrinsics).render(&scene);
        let d = f.truth.drill.as_ref().expect("a drill in view");
        let truth = d.grasp.expect("simulated truth has a grasp");
        let [x0, y0, x1, y1] = d.bbox_xyxy.map(|v| v as f32);
        let depth = DepthImage {
            depth: &f.image.depth,
            intrinsics: &scene.intrinsics,
        };
        if let Ok(g) = est.estimate(&depth, PixelBox { x0, y0, x1, y1 }) {
            let pos = metrics::position_error_m(&g.position_m, &Point3::from(truth.position_m));
            let ori = metrics::orientation_error_deg(
                &g.chuck_axis,
                &Vector3::from(truth.chuck_axis),
                &Vector3::from(f.truth.floor_normal),
            );
            good += usize::from(pos <= 0.02 && ori <= 10.0);
        }
    }
    assert!(
        good >= 14,
        "{good} of {n} steep views posed within 2 cm / 10 deg"
    );
}
