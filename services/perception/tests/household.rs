//! The household set (`RandomOptions::household`): the rich look, clutter that may touch
//! and hide the drill, tables, steep views, lying drills, and an active-stereo camera whose
//! depth has flying pixels at edges. Labelled boxes.
mod sim_scenes;

use graspline_perception::{EstimatorConfig, RobustConfig};
use graspline_sim::scenario::RandomOptions;
use sim_scenes::{confident_of, good_of};

/// Development seed 0, first 40 scenes.
const SCENES: usize = 40;

fn dev_scenes() -> RandomOptions {
    RandomOptions {
        seed: 0,
        ..RandomOptions::household()
    }
}

/// Leaving depth-edge pixels out of the box samples (`RobustConfig::edge_jump_rel`): the
/// flying pixels at the drill's silhouette no longer widen its profile. On these 40 scenes:
/// 19 posed within 2 cm / 10 deg with edge pixels left out, 9 with every pixel kept.
#[test]
fn depth_edge_pixels_are_left_out_on_active_stereo_frames() {
    let with = good_of(dev_scenes(), SCENES, EstimatorConfig::default());
    let without = good_of(dev_scenes(), SCENES, EstimatorConfig::ideal_camera());
    eprintln!("household seed 0: {with} good with edge pixels left out, {without} without");
    assert!(
        with >= MIN_GOOD,
        "{with} of {SCENES} posed within 2 cm / 10 deg"
    );
    assert!(with >= without + MIN_GAIN, "{with} with, {without} without");
}

const MIN_GOOD: usize = 17;
const MIN_GAIN: usize = 6;

/// A pose that moves or is refused when the box grows or shrinks by 4 px is not confident
/// (`RobustConfig::box_shift_px`, `stability.rs`). On these 40 scenes: 21 poses at
/// confidence >= 0.5 with the check, 1 of them grossly off (> 5 cm or 20 deg); 29 without
/// it, 4 gross.
#[test]
fn poses_that_move_with_the_box_are_not_confident() {
    let (on, on_gross) = confident_of(dev_scenes(), SCENES, EstimatorConfig::default());
    let off_cfg = EstimatorConfig {
        robust: RobustConfig {
            box_shift_px: 0.0,
            ..RobustConfig::default()
        },
        ..EstimatorConfig::default()
    };
    let (off, off_gross) = confident_of(dev_scenes(), SCENES, off_cfg);
    eprintln!(
        "household seed 0: {on} confident ({on_gross} gross) with the check, {off} ({off_gross}) without"
    );
    assert!(
        on_gross <= MAX_GROSS_CHECKED,
        "{on_gross} of {on} confident poses gross"
    );
    assert!(
        off_gross >= on_gross + MIN_GROSS_CAUGHT,
        "{off_gross} without, {on_gross} with"
    );
}

const MAX_GROSS_CHECKED: usize = 1;
const MIN_GROSS_CAUGHT: usize = 3;
