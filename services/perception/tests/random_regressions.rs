//! Random scenes the robust method once got far wrong at normal confidence. Each must now
//! be right, or refused as undetermined; never a confident wrong pose.

use graspline_perception::metrics;
use graspline_perception::{
    DepthImage, EstimateError, EstimatorConfig, FitPath, GraspEstimator, PixelBox, PointRole,
};
use graspline_sim::{Simulator, scenario};
use nalgebra::Vector3;

struct Case {
    seed: u64,
    index: usize,
    drill: &'static str,
    /// Largest orientation error accepted, degrees.
    ori_deg: f64,
    /// Whether refusing the frame (orientation undetermined) passes too.
    may_refuse: bool,
}

const CASES: [Case; 9] = [
    // The coarse mirror search took the plane across the drill and the sections could not
    // leave it (88° and 112° off): the body does not run along that line, so refuse.
    // A procedural A seen from the side at 0.9 m; the DFKI mesh 1.4 m away, far to the
    // side of the image, seen nearly end-on.
    Case {
        seed: 5,
        index: 66,
        drill: "a",
        ori_deg: 20.0,
        may_refuse: true,
    },
    Case {
        seed: 11,
        index: 72,
        drill: "dfki_power_drill_with_grip",
        ori_deg: 20.0,
        may_refuse: true,
    },
    // Type B seen obliquely: its side handle took the coarse search 25° off and the
    // sections another 20° (45° and 34° off); no reflection agreed near either line, and
    // the wide mirror search finds the drill's plane.
    Case {
        seed: 23,
        index: 98,
        drill: "b",
        ori_deg: 5.0,
        may_refuse: false,
    },
    Case {
        seed: 4,
        index: 7,
        drill: "b",
        ori_deg: 5.0,
        may_refuse: false,
    },
    // 0.44-0.46 m away, the chuck toward the camera comes nearer than its 0.4 m minimum
    // range and is cut off there; the short near end was taken for the back of the housing
    // (178-180° off). Both ends short and the near one cut: refuse.
    Case {
        seed: 2,
        index: 217,
        drill: "a",
        ori_deg: 20.0,
        may_refuse: true,
    },
    Case {
        seed: 1,
        index: 269,
        drill: "ycb_035_power_drill",
        ori_deg: 20.0,
        may_refuse: true,
    },
    // A type B 1.3 m away seen from the side, read as seen along its axis (91° and 92°
    // off): the body spans 21-23 cm across the line, wider than any end face. Refuse.
    Case {
        seed: 23,
        index: 43,
        drill: "b",
        ori_deg: 20.0,
        may_refuse: true,
    },
    Case {
        seed: 4,
        index: 4,
        drill: "b",
        ori_deg: 20.0,
        may_refuse: true,
    },
    // A type B seen along its axis from 1.1 m up, its grip placed 3 cm toward the back:
    // the back then reached 13 cm, as far as a chuck, and was taken for it (180° off)
    // although the far end reached 14 cm. Both ends chuck-long: refuse.
    Case {
        seed: 23,
        index: 463,
        drill: "b",
        ori_deg: 20.0,
        may_refuse: true,
    },
];

/// Scene `index` of `opts` rendered and estimated from its labelled box: the pose's
/// floor-plane orientation error in degrees, or the refusal. Checks the scene still holds
/// drill `drill`.
fn orientation_error_deg(
    est: &mut GraspEstimator,
    opts: scenario::RandomOptions,
    index: usize,
    drill: &str,
) -> Result<f64, EstimateError> {
    let what = format!("seed {} frame {index}", opts.seed);
    let scenes = scenario::RandomScenes::new(opts)
        .expect("random scenes (the mesh drills ship in data/drills)");
    let scene = scenes.scene(index).expect("scene");
    let f = Simulator::new(scene.intrinsics).render(&scene);
    let truth = f.truth.drill.as_ref().expect("a drill in view");
    assert_eq!(truth.name, drill, "{what} is another scene now");
    let [x0, y0, x1, y1] = truth.bbox_xyxy.map(|v| v as f32);
    let depth = DepthImage {
        depth: &f.image.depth,
        intrinsics: &scene.intrinsics,
    };
    let g = est.estimate(&depth, PixelBox { x0, y0, x1, y1 })?;
    Ok(metrics::orientation_error_deg(
        &g.chuck_axis,
        &Vector3::from(truth.grasp.expect("simulated truth has a grasp").chuck_axis),
        &Vector3::from(f.truth.floor_normal),
    ))
}

#[test]
fn once_far_wrong_now_right_or_refused() {
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for c in CASES {
        let what = format!("seed {} frame {}", c.seed, c.index);
        let opts = scenario::RandomOptions {
            seed: c.seed,
            ..Default::default()
        };
        match orientation_error_deg(&mut est, opts, c.index, c.drill) {
            // A chain of refusals reports its first rule's reason.
            Err(e) if c.may_refuse && e.reason() == "orientation_undetermined" => {}
            Ok(ori) => assert!(ori < c.ori_deg, "{what}: {ori:.1} deg off"),
            Err(e) => panic!("{what}: refused: {e}"),
        }
    }
}

/// Lying drills whose direction the body's sections left 18-106 deg off (19.5, 105.6 and
/// 18.1 deg; random seed 0, `--lying 1`): they rested on fewer than 12 round sections, and
/// the long axis of the body's footprint (`LYING_FEW_SECTIONS`) puts them within 3.2 deg.
#[test]
fn lying_bodies_seen_short_take_their_footprint_axis() {
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for index in [105, 151, 232] {
        let opts = scenario::RandomOptions {
            seed: 0,
            lying_probability: 1.0,
            ..Default::default()
        };
        let ori = orientation_error_deg(&mut est, opts, index, "b")
            .unwrap_or_else(|e| panic!("frame {index} refused: {e}"));
        assert!(ori < 5.0, "frame {index}: {ori:.1} deg off");
    }
}

/// Standing drills seen from in front of the chuck and 30-40 deg above, their grip hidden
/// behind the body (random seeds 2, 5 and 8 at `--lying 0.2`): once refused as
/// `grip_not_narrower`, the height profile being empty between battery and body; the grip
/// placed from the battery's top puts them within 1 cm and 1 deg.
#[test]
fn grips_hidden_behind_the_body_are_placed_from_the_battery() {
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for (seed, index) in [(2, 7), (2, 72), (5, 383), (8, 337)] {
        let what = format!("seed {seed} frame {index}");
        let opts = scenario::RandomOptions {
            seed,
            lying_probability: 0.2,
            ..Default::default()
        };
        let scenes = scenario::RandomScenes::new(opts).expect("random scenes");
        let scene = scenes.scene(index).expect("scene");
        let f = Simulator::new(scene.intrinsics).render(&scene);
        let truth = f.truth.drill.as_ref().expect("a drill in view");
        assert_eq!(truth.name, "b", "{what} is another scene now");
        let grasp = truth.grasp.expect("simulated truth has a grasp");
        let [x0, y0, x1, y1] = truth.bbox_xyxy.map(|v| v as f32);
        let depth = DepthImage {
            depth: &f.image.depth,
            intrinsics: &scene.intrinsics,
        };
        let g = est
            .estimate(&depth, PixelBox { x0, y0, x1, y1 })
            .unwrap_or_else(|e| panic!("{what}: refused: {e}"));
        let path = g.evidence.map(|e| e.path);
        assert_eq!(path, Some(FitPath::StandingHiddenGrip), "{what}");
        let pos_m = (g.position_m.coords - Vector3::from(grasp.position_m)).norm();
        let ori = metrics::orientation_error_deg(
            &g.chuck_axis,
            &Vector3::from(grasp.chuck_axis),
            &Vector3::from(f.truth.floor_normal),
        );
        assert!(
            pos_m < 0.015 && ori < 2.0,
            "{what}: {pos_m:.3} m, {ori:.1} deg off"
        );
        // `graspline inspect` shows the empty band the grip was placed in, the battery
        // below it and the body above.
        let (traced, trace) = est.estimate_traced(&depth, PixelBox { x0, y0, x1, y1 });
        assert_eq!(traced.ok(), Some(g), "{what}");
        let (lo, hi) = trace.grip_band_m.expect("the hidden band");
        assert!(hi - lo >= 0.04, "{what}: band {lo:.3}-{hi:.3} m");
        for role in [PointRole::Battery, PointRole::Body] {
            assert!(
                trace.points.iter().any(|p| p.role == role),
                "{what}: no {role:?} point"
            );
        }
    }
}
