//! Box-crop to pose on one VGA frame, per method. Target (issue 3): <= 1 ms median, one core.

use criterion::{Criterion, criterion_group, criterion_main};
use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, Method, PixelBox};
use graspline_sim::drill::DrillSpec;
use graspline_sim::scenario::{self, RandomOptions, RandomScenes};
use graspline_sim::{NoiseModel, SimFrame, Simulator};
use shared_types::CameraIntrinsics;

fn frames() -> Vec<(&'static str, SimFrame)> {
    let k = CameraIntrinsics::default();
    let mut sim = Simulator::new(k);
    let paper = scenario::paper(&[DrillSpec::A, DrillSpec::B], NoiseModel::Ideal, k)
        .expect("procedural drills build");
    let random = RandomScenes::new(RandomOptions {
        seed: 1,
        ..RandomOptions::default()
    })
    .expect("random set");
    vec![
        ("paper A 0.6 m yaw 45", sim.render(&paper[1])),
        ("paper B 0.6 m yaw 45", sim.render(&paper[17])),
        (
            "random, structured light",
            sim.render(&random.scene(0).expect("scene")),
        ),
    ]
}

fn bbox(f: &SimFrame) -> PixelBox {
    let [x0, y0, x1, y1] = f
        .truth
        .drill
        .as_ref()
        .expect("drill in view")
        .bbox_xyxy
        .map(|v| v as f32);
    PixelBox { x0, y0, x1, y1 }
}

fn estimate(c: &mut Criterion) {
    let frames = frames();
    for method in [Method::Robust, Method::Paper] {
        let mut est = GraspEstimator::new(EstimatorConfig {
            method,
            ..EstimatorConfig::default()
        });
        for (name, f) in &frames {
            let depth = DepthImage {
                depth: &f.image.depth,
                intrinsics: &f.intrinsics,
            };
            let b = bbox(f);
            c.bench_function(&format!("estimate {method:?}: {name}"), |bench| {
                bench.iter(|| est.estimate(&depth, b).is_ok())
            });
        }
    }
}

criterion_group!(benches, estimate);
criterion_main!(benches);
