//! The coarse mirror search can take the vertical plane across the drill for its mirror
//! plane, and the cross-sections along that line then cannot leave it: these random
//! scenes came out 88° and 112° off at normal confidence. Off the axis the body must span
//! its length along the chuck line; here it does not, and the frame is refused.

use graspline_perception::metrics;
use graspline_perception::{DepthImage, EstimateError, EstimatorConfig, GraspEstimator, PixelBox};
use graspline_sim::{Simulator, scenario};
use nalgebra::Vector3;

/// (seed, frame index, drill): a procedural A seen from the side at 0.9 m, and the DFKI mesh
/// 1.4 m away, far to the side of the image, seen nearly end-on.
const CASES: [(u64, usize, &str); 2] = [(5, 66, "a"), (11, 72, "dfki_power_drill_with_grip")];

#[test]
fn the_plane_across_the_drill_is_refused_not_returned() {
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for (seed, index, drill) in CASES {
        let scenes = scenario::RandomScenes::new(scenario::RandomOptions {
            seed,
            ..Default::default()
        })
        .expect("random scenes (the mesh drills must be in ../shared/data/drills)");
        let scene = scenes.scene(index).expect("scene");
        let f = Simulator::new(scene.intrinsics).render(&scene);
        let truth = f.truth.drill.as_ref().expect("a drill in view");
        assert_eq!(
            truth.name, drill,
            "seed {seed} frame {index} is another scene now"
        );
        let b = truth.bbox_xyxy.map(|v| v as f32);
        let r = est.estimate(
            &DepthImage {
                depth: &f.image.depth,
                intrinsics: &scene.intrinsics,
            },
            PixelBox {
                x0: b[0],
                y0: b[1],
                x1: b[2],
                y1: b[3],
            },
        );
        match r {
            Err(EstimateError::OrientationUndetermined { .. }) => {}
            Ok(g) => {
                let ori = metrics::orientation_error_deg(
                    &g.chuck_axis,
                    &Vector3::from(truth.chuck_axis),
                    &Vector3::from(f.truth.floor_normal),
                );
                assert!(ori < 20.0, "seed {seed} frame {index}: {ori:.1} deg off");
            }
            Err(e) => panic!("seed {seed} frame {index}: refused for another reason: {e}"),
        }
    }
}
