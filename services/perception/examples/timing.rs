//! Release timing of the robust method per estimate on paper-scenario sim frames (one core).
//! `cargo run --release -p graspline-perception --example timing`
use std::time::Instant;

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, Method, PixelBox};
use graspline_sim::drill::{DrillSpec, default_drills_dir, find_mesh_drills};
use graspline_sim::scenario::{self, RandomOptions, RandomScenes};
use graspline_sim::{NoiseModel, Simulator};
use shared_types::CameraIntrinsics;

fn main() {
    let k = CameraIntrinsics::default();
    let mut sim = Simulator::new(k);
    let mut frames = Vec::new();
    let mut drills = vec![DrillSpec::A, DrillSpec::B];
    drills.extend(
        find_mesh_drills(&default_drills_dir())
            .unwrap()
            .into_iter()
            .map(DrillSpec::File),
    );
    for s in scenario::paper(&drills, NoiseModel::Ideal, k).unwrap() {
        frames.push(sim.render(&s));
    }
    let rs = RandomScenes::new(RandomOptions {
        seed: 7,
        ..Default::default()
    })
    .unwrap();
    for i in 0..100 {
        frames.push(sim.render(&rs.scene(i).unwrap()));
    }
    // The robust method with and without its box-shift check, which re-estimates twice.
    let mut unchecked = EstimatorConfig::default();
    unchecked.robust.box_shift_px = 0.0;
    let configs = [
        ("robust", EstimatorConfig::default()),
        ("robust, no box-shift check", unchecked),
        (
            "paper",
            EstimatorConfig {
                method: Method::Paper,
                ..Default::default()
            },
        ),
    ];
    for (name, cfg) in configs {
        let mut est = GraspEstimator::new(cfg);
        let mut t = Vec::new();
        for f in &frames {
            let Some(d) = f.truth.drill.as_ref() else {
                continue;
            };
            let b = d.bbox_xyxy.map(|v| v as f32);
            let bbox = PixelBox {
                x0: b[0],
                y0: b[1],
                x1: b[2],
                y1: b[3],
            };
            let img = DepthImage {
                depth: &f.image.depth,
                intrinsics: &k,
            };
            let _ = est.estimate(&img, bbox); // warm
            let t0 = Instant::now();
            for _ in 0..5 {
                let _ = std::hint::black_box(est.estimate(&img, bbox));
            }
            t.push(t0.elapsed().as_secs_f64() * 1e3 / 5.0);
        }
        t.sort_by(f64::total_cmp);
        println!(
            "{name}: {} frames, ms per estimate: median {:.3} p90 {:.3} max {:.3}",
            t.len(),
            t[t.len() / 2],
            t[t.len() * 9 / 10],
            t[t.len() - 1]
        );
    }
}
