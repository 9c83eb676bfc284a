//! One fixture frame, for debugging: fixture_one A|B dist yaw [lying]
#[path = "../tests/support/raycast.rs"]
mod raycast;

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, metrics};
use raycast::{DrillSpec, Scene, render};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let drill = if a[1] == "B" {
        DrillSpec::B
    } else {
        DrillSpec::A
    };
    let mut sc = Scene::paper(drill, a[2].parse().unwrap(), a[3].parse().unwrap());
    if a.len() > 4 {
        sc.camera_height_m = a[4].parse().unwrap();
        sc.pitch_down_deg = None;
    }
    if a.len() > 5 && a[5] == "lying" {
        sc.lying = true;
    }
    if a.len() > 5 && a[5] == "distractors" {
        sc.distractors = vec![
            raycast::Prim::cuboid([0.85, -0.27, 0.06], [0.05, 0.04, 0.06]),
            raycast::Prim::cylinder([1.05, 0.12, 0.1], 'z', 0.04, 0.1),
        ];
    }
    let f = render(&sc);
    let mn = f.depth.iter().filter(|d| **d > 0).min().unwrap();
    let idx = f.depth.iter().position(|d| d == mn).unwrap();
    println!(
        "min depth {mn} at ({}, {}) bbox {:?}",
        idx % 640,
        idx / 640,
        f.bbox
    );
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    let d = DepthImage {
        depth: &f.depth,
        intrinsics: &f.intrinsics,
    };
    let grow: f32 = std::env::var("GROW")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.0);
    let g = est.estimate(&d, f.loose_bbox(grow));
    println!(
        "truth grip {:.4?} axis {:.3?}",
        f.grip_center.coords.as_slice(),
        f.chuck_axis.as_slice()
    );
    match g {
        Ok(g) => println!(
            "est grip {:.4?} axis {:.3?} pos {:.1} mm ori {:.2} deg {:?} conf {:.2}",
            g.position_m.coords.as_slice(),
            g.chuck_axis.as_slice(),
            1000.0 * metrics::position_error_m(&g.position_m, &f.grip_center),
            metrics::orientation_error_deg(&g.chuck_axis, &f.chuck_axis, &f.floor_normal),
            g.posture,
            g.confidence
        ),
        Err(e) => println!("ERR {e}"),
    }
}
#[allow(dead_code)]
fn _unused() {}
