//! Random scenes rendered by the simulator and estimated from their labelled boxes.

// Each test file that includes this module uses only some of it.
#![allow(dead_code)]

use graspline_framedir::GraspTruth;
use graspline_perception::metrics;
use graspline_perception::{
    DepthImage, EstimateError, EstimatorConfig, GraspEstimate, GraspEstimator, PixelBox,
};
use graspline_sim::{Simulator, scenario};
use nalgebra::{Point3, Vector3};

/// Scene `i` rendered, its labelled box estimated: the result, the grasp truth and the
/// floor normal (camera frame).
pub fn estimate_scene(
    scenes: &scenario::RandomScenes,
    i: usize,
    est: &mut GraspEstimator,
) -> (
    Result<GraspEstimate, EstimateError>,
    GraspTruth,
    Vector3<f64>,
) {
    estimate_scene_boxed(scenes, i, est, |b| b)
}

/// [`estimate_scene`] in the labelled box as `boxed` changes it (`[x0, y0, x1, y1]`).
pub fn estimate_scene_boxed(
    scenes: &scenario::RandomScenes,
    i: usize,
    est: &mut GraspEstimator,
    boxed: impl FnOnce([f32; 4]) -> [f32; 4],
) -> (
    Result<GraspEstimate, EstimateError>,
    GraspTruth,
    Vector3<f64>,
) {
    let scene = scenes.scene(i).expect("scene");
    let f = Simulator::new(scene.intrinsics).render(&scene);
    let d = f.truth.drill.as_ref().expect("a drill in view");
    let truth = d.grasp.expect("simulated truth has a grasp");
    let [x0, y0, x1, y1] = boxed(d.bbox_xyxy.map(|v| v as f32));
    let depth = DepthImage {
        depth: &f.image.depth,
        intrinsics: &scene.intrinsics,
    };
    let r = est.estimate(&depth, PixelBox { x0, y0, x1, y1 });
    (r, truth, Vector3::from(f.truth.floor_normal))
}

/// Scene `i` estimated and asserted posed within 2 cm / 10 deg.
pub fn posed_well(
    scenes: &scenario::RandomScenes,
    i: usize,
    est: &mut GraspEstimator,
) -> GraspEstimate {
    posed_well_boxed(scenes, i, est, |b| b)
}

/// [`posed_well`] in the labelled box as `boxed` changes it.
pub fn posed_well_boxed(
    scenes: &scenario::RandomScenes,
    i: usize,
    est: &mut GraspEstimator,
    boxed: impl FnOnce([f32; 4]) -> [f32; 4],
) -> GraspEstimate {
    let (r, truth, floor) = estimate_scene_boxed(scenes, i, est, boxed);
    let g = r.unwrap_or_else(|e| panic!("scene {i} refused: {e}"));
    let (error_m, error_deg) = errors(&g, &truth, &floor);
    eprintln!(
        "scene {i}: {:.1} cm, {error_deg:.1} deg off, confidence {:.2}",
        error_m * 100.0,
        g.confidence
    );
    assert!(error_m <= 0.02 && error_deg <= 10.0, "scene {i}");
    g
}

pub fn scenes(opts: scenario::RandomOptions) -> scenario::RandomScenes {
    scenario::RandomScenes::new(opts).expect("random scenes (the mesh drills ship in data/drills)")
}

/// How far `g` is from `truth`: position (metres) and the chuck direction in the floor
/// plane (normal `floor`, degrees), the paper's measures.
pub fn errors(g: &GraspEstimate, truth: &GraspTruth, floor: &Vector3<f64>) -> (f64, f64) {
    let pos = metrics::position_error_m(&g.position_m, &Point3::from(truth.position_m));
    let ori =
        metrics::orientation_error_deg(&g.chuck_axis, &Vector3::from(truth.chuck_axis), floor);
    (pos, ori)
}

/// How many of the first `n` scenes are posed within 2 cm / 10 deg.
pub fn good_of(opts: scenario::RandomOptions, n: usize, cfg: EstimatorConfig) -> usize {
    let scenes = scenes(opts);
    let mut est = GraspEstimator::new(cfg);
    let mut good = 0;
    for i in 0..n {
        if let (Ok(g), truth, floor) = estimate_scene(&scenes, i, &mut est) {
            let (pos, ori) = errors(&g, &truth, &floor);
            good += usize::from(pos <= 0.02 && ori <= 10.0);
        }
    }
    good
}

/// Of the first `n` scenes: the poses at confidence >= 0.5, and how many of them are more
/// than 5 cm or 20 deg off.
pub fn confident_of(
    opts: scenario::RandomOptions,
    n: usize,
    cfg: EstimatorConfig,
) -> (usize, usize) {
    let scenes = scenes(opts);
    let mut est = GraspEstimator::new(cfg);
    let (mut confident, mut gross) = (0, 0);
    for i in 0..n {
        if let (Ok(g), truth, floor) = estimate_scene(&scenes, i, &mut est)
            && g.confidence >= 0.5
        {
            let (pos, ori) = errors(&g, &truth, &floor);
            confident += 1;
            gross += usize::from(pos > 0.05 || ori > 20.0);
        }
    }
    (confident, gross)
}
