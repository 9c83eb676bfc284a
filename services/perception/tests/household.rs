//! The household set (`RandomOptions::household`): the rich look, clutter that may touch
//! and hide the drill, tables, steep views, lying drills, and an active-stereo camera whose
//! depth has flying pixels at edges. Labelled boxes.
mod sim_scenes;

use graspline_perception::{EstimatorConfig, GraspEstimator, RobustConfig, metrics};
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
/// 25 posed within 2 cm / 10 deg with edge pixels left out, 19 with every pixel kept (23 and
/// 14 before the slice-gap fallback, 22 and 13 before a body seen lifted kept its battery,
/// 19 and 9 before clutter against the drill was split off).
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

/// The estimator without the touching-clutter split.
fn without_split() -> EstimatorConfig {
    EstimatorConfig {
        robust: RobustConfig {
            split_touching: false,
            ..RobustConfig::default()
        },
        ..EstimatorConfig::default()
    }
}

/// Clutter set against the drill (`RobustConfig::split_touching`): where the part fit
/// refuses the component the floor grid joined, the fit again on the drill's piece in
/// space poses more of these scenes, and no more of them confidently wrong. On these 40
/// scenes: 25 within 2 cm / 10 deg with it (23 before the slice-gap fallback, 22 before a
/// body seen lifted kept its battery), 19 without, 1 confident gross error each.
#[test]
fn clutter_against_the_drill_is_split_off() {
    let off = without_split();
    let with = good_of(dev_scenes(), SCENES, EstimatorConfig::default());
    let without = good_of(dev_scenes(), SCENES, off.clone());
    let (_, gross_with) = confident_of(dev_scenes(), SCENES, EstimatorConfig::default());
    let (_, gross_without) = confident_of(dev_scenes(), SCENES, off);
    eprintln!(
        "household seed 0: {with} good with the split ({gross_with} confident gross), \
         {without} without ({gross_without})"
    );
    assert!(with > without, "{with} with, {without} without");
    assert!(
        gross_with <= gross_without,
        "{gross_with} with, {gross_without} without"
    );
}

/// A standing fit can hold with clutter still attached: a can against the back of the grip
/// pulls the grip centre toward it. Three development scenes of seed 0 where that fit held
/// 2.4-5.5 cm off (49.6, 54.6, 24.3 mm); split, each is within 2 cm (2.0, 3.5, 3.3 mm).
#[test]
fn a_standing_fit_with_clutter_attached_is_split_too() {
    let off = without_split();
    let scenes = sim_scenes::scenes(dev_scenes());
    let mut with = GraspEstimator::new(EstimatorConfig::default());
    let mut without = GraspEstimator::new(off);
    for i in [89, 293, 342] {
        let error_m = |est: &mut GraspEstimator| {
            let (r, truth, _) = sim_scenes::estimate_scene(&scenes, i, est);
            let g = r.unwrap_or_else(|e| panic!("scene {i} refused: {e}"));
            metrics::position_error_m(&g.position_m, &nalgebra::Point3::from(truth.position_m))
        };
        let (a, b) = (error_m(&mut with), error_m(&mut without));
        eprintln!("scene {i}: {:.1} mm split, {:.1} mm not", a * 1e3, b * 1e3);
        assert!(a <= 0.02 && b > 0.02, "scene {i}: {a} m split, {b} m not");
    }
}

/// Seen from above, the body hides the grip and is a piece of its own, lifted off the
/// floor, while clutter stands against the battery under it (`touching.rs`): the battery
/// is the piece under the body and stays, the clutter goes. Scenes 42, 114 and 287 were
/// refused (`grip_not_narrower`), and without the split still are; they are posed within
/// 2 cm / 10 deg now (at 0.4: seen from more than 44 deg above, their confidence is capped,
/// `confidence::RESHAPED_MAX_ELEVATION_RAD`; they were at 0.93, 0.73 and 0.92 before it).
#[test]
fn a_body_seen_lifted_keeps_its_battery_and_loses_the_clutter() {
    let scenes = sim_scenes::scenes(dev_scenes());
    let mut with = GraspEstimator::new(EstimatorConfig::default());
    let mut without = GraspEstimator::new(without_split());
    for i in [42, 114, 287] {
        sim_scenes::posed_well(&scenes, i, &mut with);
        let (r, ..) = sim_scenes::estimate_scene(&scenes, i, &mut without);
        assert!(r.is_err(), "scene {i} posed without the split: {r:?}");
    }
}

/// Clutter touching the drill somewhere (so the voxel split keeps it) but apart from it
/// by a gap in most height slices (`slice_gaps.rs`, the last fallback): scene 180, a can
/// behind the grip 3.5-4.5 cm back, and scenes 314 and 478 were refused
/// (`grip_not_narrower`) before it, and are posed within 2 cm / 10 deg at confidence >= 0.5.
#[test]
fn clutter_a_gap_parts_from_the_drill_in_its_slices_goes() {
    let scenes = sim_scenes::scenes(dev_scenes());
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for i in [180, 314, 478] {
        let g = sim_scenes::posed_well(&scenes, i, &mut est);
        assert!(g.confidence >= 0.5, "scene {i}: {}", g.confidence);
    }
}

/// A pose fitted on a cloud a fallback reshaped, with the grip seen more than 44 deg from
/// above, is capped (`confidence::RESHAPED_MAX_ELEVATION_RAD`): development random seed 0
/// with the camera 45-80 deg down (not household), scenes 18 and 277, refused before the
/// two fallbacks, were then posed 5.6 and 5.3 cm off at 0.82 and 0.91 (the grip under the
/// body placed from what the fallback kept).
#[test]
fn a_reshaped_cloud_seen_from_above_is_not_confident() {
    let steep = RandomOptions {
        seed: 0,
        pitch_down_deg: (45.0, 80.0),
        ..RandomOptions::default()
    };
    let scenes = sim_scenes::scenes(steep);
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for i in [18, 277] {
        let (r, truth, floor) = sim_scenes::estimate_scene(&scenes, i, &mut est);
        let g = r.unwrap_or_else(|e| panic!("scene {i} refused: {e}"));
        let e = g.evidence.expect("the robust method's evidence");
        let (error_m, _) = sim_scenes::errors(&g, &truth, &floor);
        eprintln!(
            "scene {i}: {:.1} cm off, {:.0} deg up, confidence {:.2}",
            error_m * 100.0,
            e.view_elevation_rad.to_degrees(),
            g.confidence
        );
        assert!(e.cloud_reshaped, "scene {i}");
        assert_eq!(e.cap(), Some("reshaped_seen_from_above"), "scene {i}");
        assert!(g.confidence < 0.5, "scene {i}: {}", g.confidence);
    }
}

/// A chuck tip further ahead of the grip than any drill's (`Evidence::chuck_reach_m` over
/// 19.5 cm, `confidence.rs`) caps the confidence below the arm's threshold. Scenes 255 and
/// 295, standing drills seen 56 and 69 deg from above with the grip hidden under the body,
/// were posed 5.2 and 8.7 cm behind their grips at 0.82 and 0.81: their tips reach 21 and
/// 26 cm. Scene 89 (2 mm off) reaches as a drill does and keeps its confidence.
#[test]
fn a_chuck_tip_beyond_any_drills_is_not_confident() {
    let scenes = sim_scenes::scenes(dev_scenes());
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    for (i, gross) in [(255, true), (295, true), (89, false)] {
        let (r, truth, _) = sim_scenes::estimate_scene(&scenes, i, &mut est);
        let g = r.unwrap_or_else(|e| panic!("scene {i} refused: {e}"));
        let reach_m = g
            .evidence
            .expect("the robust method's evidence")
            .chuck_reach_m;
        let error_m =
            metrics::position_error_m(&g.position_m, &nalgebra::Point3::from(truth.position_m));
        eprintln!(
            "scene {i}: {:.1} cm off, tip {:.0} cm ahead, confidence {:.2}",
            error_m * 100.0,
            reach_m * 100.0,
            g.confidence
        );
        assert_eq!(error_m > 0.05, gross, "scene {i}: {error_m} m off");
        assert_eq!(reach_m > 0.195, gross, "scene {i}: tip {reach_m} m ahead");
        assert_eq!(g.confidence < 0.5, gross, "scene {i}: {}", g.confidence);
    }
}

/// A pose that moves or is refused when the box grows or shrinks by 4 px is not confident
/// (`RobustConfig::box_shift_px`, `stability.rs`). On these 40 scenes: 23 poses at
/// confidence >= 0.5 with the check, 1 of them grossly off (> 5 cm or 20 deg); 31 without
/// it, 3 gross (with / without: 22 / 30 before the slice-gap fallback, 22 / 29 before a
/// body seen lifted kept its battery; 32 without it before reshaped clouds seen from above
/// were capped). Before the chuck-reach cap (`confidence.rs`), which takes some of the same
/// poses, it was 25 with 2 gross and 33 with 5. (It was 1 and 4 before a lying drill seen
/// short took its body's footprint axis, `LYING_FEW_SECTIONS`: scene 9, a lying drill seen
/// end-on beside a can, went from 0.3 to 21 deg off at confidence 0.67. That rule took the
/// held-out random set's confident gross poses from 22 to 12 in 5,000 frames; the cap
/// records the trade.)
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

const MAX_GROSS_CHECKED: usize = 2;
const MIN_GROSS_CAUGHT: usize = 2;

/// The box-shift check's two estimates on a second thread (`box_shift_parallel`, the
/// default) give what they give one after the other: the same pose, confidence and
/// evidence, or the same refusal, on every scene, unstable ones included.
#[test]
fn the_box_shift_check_on_two_threads_is_the_check_on_one() {
    let scenes = sim_scenes::scenes(dev_scenes());
    let sequential = EstimatorConfig {
        robust: RobustConfig {
            box_shift_parallel: false,
            ..RobustConfig::default()
        },
        ..EstimatorConfig::default()
    };
    let mut one = GraspEstimator::new(sequential);
    let mut two = GraspEstimator::new(EstimatorConfig::default());
    let mut unstable = 0;
    for i in 0..20 {
        let (a, ..) = sim_scenes::estimate_scene(&scenes, i, &mut one);
        let (b, ..) = sim_scenes::estimate_scene(&scenes, i, &mut two);
        match (&a, &b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a, b, "scene {i}");
                unstable += usize::from(a.evidence.is_some_and(|e| !e.box_shift_stable));
            }
            (Err(a), Err(b)) => assert_eq!(a.reason(), b.reason(), "scene {i}"),
            _ => panic!("scene {i}: {a:?} on one thread, {b:?} on two"),
        }
    }
    assert!(unstable > 0, "no scene tested the unstable path");
}
