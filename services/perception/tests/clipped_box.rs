//! A box that clips the drill, as a detector's box on a real frame often does (a lying
//! drill's motor and chuck boxed alone, a standing drill's battery cut off): every fit in
//! the box refuses, and the estimate is made in the box grown to the object it clips.

mod sim_scenes;

use graspline_perception::{EstimatorConfig, GraspEstimator};
use graspline_sim::scenario::RandomOptions;

/// `b` with 30 % of its size cut off one side (0 left, 1 top, 2 right, 3 bottom), as
/// `graspline eval --box-cut-frac 0.3` cuts it (that is the binary crate's `BoxJitter`,
/// which this crate's tests cannot depend on).
fn cut(b: [f32; 4], side: usize) -> [f32; 4] {
    let mut c = b;
    let size = if side.is_multiple_of(2) {
        b[2] - b[0]
    } else {
        b[3] - b[1]
    };
    c[side] += if side < 2 { 0.3 * size } else { -0.3 * size };
    c
}

#[test]
fn a_drill_clipped_by_its_box_is_posed_from_the_box_grown_to_it() {
    // Development random seed 0 (`--lying 0.2`): two standing drills, the battery and the
    // housing's top cut off, and two lying ones, cut at the battery and at the chuck.
    let scenes = sim_scenes::scenes(RandomOptions {
        seed: 0,
        lying_probability: 0.2,
        ..Default::default()
    });
    let mut grown = GraspEstimator::new(EstimatorConfig::default());
    let mut as_given = {
        let mut cfg = EstimatorConfig::default();
        cfg.robust.grow_box = false;
        GraspEstimator::new(cfg)
    };
    for (i, side) in [(12, 3), (16, 1), (5, 3), (72, 2)] {
        let (r, _, _) =
            sim_scenes::estimate_scene_boxed(&scenes, i, &mut as_given, |b| cut(b, side));
        assert!(
            r.is_err(),
            "scene {i}: posed in the clipped box itself: {r:?}"
        );
        let g = sim_scenes::posed_well_boxed(&scenes, i, &mut grown, |b| cut(b, side));
        assert!(g.confidence >= 0.5, "scene {i}");
        let e = g.evidence.expect("robust evidence");
        assert!(e.grown_box_px.is_some(), "scene {i}: not grown");
    }
}
