//! The household set (`RandomOptions::household`): the rich look, clutter that may touch
//! and hide the drill, tables, steep views, lying drills, and an active-stereo camera whose
//! depth has flying pixels at edges. Labelled boxes.
mod sim_scenes;

use graspline_perception::EstimatorConfig;
use graspline_sim::scenario::RandomOptions;
use sim_scenes::good_of;

/// Development seed 0, first 40 scenes.
const SCENES: usize = 40;

/// Leaving depth-edge pixels out of the box samples (`RobustConfig::edge_jump_rel`): the
/// flying pixels at the drill's silhouette no longer widen its profile. On these 40 scenes:
/// 19 posed within 2 cm / 10 deg with edge pixels left out, 9 with every pixel kept.
#[test]
fn depth_edge_pixels_are_left_out_on_active_stereo_frames() {
    let opts = || RandomOptions {
        seed: 0,
        ..RandomOptions::household()
    };
    let with = good_of(opts(), SCENES, EstimatorConfig::default());
    let without = good_of(opts(), SCENES, EstimatorConfig::ideal_camera());
    eprintln!("household seed 0: {with} good with edge pixels left out, {without} without");
    assert!(
        with >= MIN_GOOD,
        "{with} of {SCENES} posed within 2 cm / 10 deg"
    );
    assert!(with >= without + MIN_GAIN, "{with} with, {without} without");
}

const MIN_GOOD: usize = 17;
const MIN_GAIN: usize = 6;
