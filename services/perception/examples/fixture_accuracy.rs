//! Both methods over the analytic fixture cases of tests/robust_method.rs, printed instead
//! of asserted: `cargo run --release -p graspline-perception --example fixture_accuracy`
#[path = "../tests/support/raycast.rs"]
mod raycast;

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, Method, metrics};
use raycast::{DrillSpec, Prim, Scene, render};

fn cases() -> Vec<(String, Scene, f32)> {
    let mut v = Vec::new();
    for (n, d) in [("A", DrillSpec::A), ("B", DrillSpec::B)] {
        for dist in [0.6, 0.8] {
            for yaw in (0..8).map(|i| 45.0 * i as f64) {
                v.push((
                    format!("paper {n} {dist} {yaw}"),
                    Scene::paper(d, dist, yaw),
                    0.0,
                ));
            }
        }
        for yaw in [30.0, 160.0, 250.0] {
            v.push((format!("loose {n} {yaw}"), Scene::paper(d, 0.7, yaw), 0.1));
        }
        for &(h, dist, yaw, roll) in &[
            (0.5, 0.6, 20.0, 3.0),
            (0.9, 1.0, 110.0, -4.0),
            (1.2, 1.3, 200.0, 5.0),
            (0.7, 0.5, 290.0, -2.0),
            (0.35, 1.2, 340.0, 0.0),
            (1.0, 0.8, 65.0, 4.0),
        ] {
            let sc = Scene {
                camera_height_m: h,
                pitch_down_deg: None,
                roll_deg: roll,
                ..Scene::paper(d, dist, yaw)
            };
            v.push((format!("tilted {n} h {h} d {dist} yaw {yaw}"), sc, 0.05));
        }
        for yaw in [10.0, 80.0, 150.0, 230.0, 300.0] {
            let sc = Scene {
                camera_height_m: 0.8,
                pitch_down_deg: None,
                lying: true,
                ..Scene::paper(d, 0.8, yaw)
            };
            v.push((format!("lying {n} {yaw}"), sc, 0.05));
        }
        for yaw in [0.0, 135.0, 270.0] {
            let sc = Scene {
                camera_height_m: 0.6,
                pitch_down_deg: None,
                distractors: vec![
                    Prim::cuboid([0.85, -0.27, 0.06], [0.05, 0.04, 0.06]),
                    Prim::cylinder([1.05, 0.12, 0.1], 'z', 0.04, 0.1),
                ],
                ..Scene::paper(d, 0.85, yaw)
            };
            v.push((format!("distractors {n} {yaw}"), sc, 0.1));
        }
        for (i, yaw) in [15.0, 100.0, 190.0, 280.0].into_iter().enumerate() {
            let sc = Scene {
                camera_height_m: 0.7,
                pitch_down_deg: None,
                noise_seed: Some(i as u64),
                ..Scene::paper(d, 1.1, yaw)
            };
            v.push((format!("noise {n} {yaw}"), sc, 0.05));
        }
    }
    v
}

fn main() {
    let method: Method = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or_default();
    let mut est = GraspEstimator::new(EstimatorConfig {
        method,
        ..Default::default()
    });
    for (name, sc, grow) in cases() {
        let f = render(&sc);
        let d = DepthImage {
            depth: &f.depth,
            intrinsics: &f.intrinsics,
        };
        match est.estimate(&d, f.loose_bbox(grow)) {
            Ok(g) => println!(
                "{name:<36} pos {:6.1} mm  ori {:6.2} deg  {:?} conf {:.2}",
                1000.0 * metrics::position_error_m(&g.position_m, &f.grip_center),
                metrics::orientation_error_deg(&g.chuck_axis, &f.chuck_axis, &f.floor_normal),
                g.posture,
                g.confidence
            ),
            Err(e) => println!("{name:<36} ERROR {}", e.reason()),
        }
    }
}
