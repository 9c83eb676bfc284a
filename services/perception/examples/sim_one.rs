//! One sim frame, for debugging: `sim_one DRILL DIST YAW` (paper scenario; DRILL = a, b or
//! a drill.toml path) or `sim_one random INDEX` (the random set of `graspline eval`: env
//! SEED, default 7, and LYING, the lying probability, default 0).
use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, PixelBox, metrics};
use graspline_sim::drill::DrillSpec;
use graspline_sim::{NoiseModel, Simulator, scenario};
use nalgebra::{Point3, Vector3};
use shared_types::CameraIntrinsics;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let k = CameraIntrinsics::default();
    let scene = if a[1] == "random" {
        let env = |k: &str| std::env::var(k).ok().and_then(|s| s.parse().ok());
        let rs = scenario::RandomScenes::new(scenario::RandomOptions {
            seed: env("SEED").unwrap_or(7.0) as u64,
            lying_probability: env("LYING").unwrap_or(0.0),
            ..Default::default()
        })
        .unwrap();
        rs.scene(a[2].parse().unwrap()).unwrap()
    } else {
        let spec: DrillSpec = a[1].parse().unwrap();
        let (dist, yaw): (f64, f64) = (a[2].parse().unwrap(), a[3].parse().unwrap());
        let scenes = scenario::paper(&[spec], NoiseModel::Ideal, k).unwrap();
        scenes
            .into_iter()
            .find(|s| {
                s.params["distance_m"].as_f64() == Some(dist)
                    && s.params["yaw_deg"].as_f64() == Some(yaw)
            })
            .unwrap()
    };
    let f = Simulator::new(k).render(&scene);
    let d = f.truth.drill.as_ref().unwrap();
    let b = d.bbox_xyxy.map(|v| v as f32);
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    let img = DepthImage {
        depth: &f.image.depth,
        intrinsics: &k,
    };
    let bb = PixelBox {
        x0: b[0],
        y0: b[1],
        x1: b[2],
        y1: b[3],
    };
    for _ in 0..std::env::var("REPEAT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
    {
        let _ = est.estimate(&img, bb);
    }
    let r = est.estimate(
        &DepthImage {
            depth: &f.image.depth,
            intrinsics: &k,
        },
        PixelBox {
            x0: b[0],
            y0: b[1],
            x1: b[2],
            y1: b[3],
        },
    );
    println!(
        "TRUTH ang {:.1}",
        d.grasp.expect("simulated truth has a grasp").chuck_axis[2]
            .atan2(d.grasp.expect("simulated truth has a grasp").chuck_axis[0])
            .to_degrees()
    );
    println!(
        "truth grip {:.4?} axis {:.3?} n {:.3?}",
        d.grasp.expect("simulated truth has a grasp").position_m,
        d.grasp.expect("simulated truth has a grasp").chuck_axis,
        f.truth.floor_normal
    );
    match r {
        Ok(g) => println!(
            "est   grip {:.4?} axis {:.3?} pos {:.1} mm ori {:.2} deg 3d {:.2} {:?} conf {:.2}",
            g.position_m.coords.as_slice(),
            g.chuck_axis.as_slice(),
            1e3 * metrics::position_error_m(
                &g.position_m,
                &Point3::from(d.grasp.expect("simulated truth has a grasp").position_m)
            ),
            metrics::orientation_error_deg(
                &g.chuck_axis,
                &Vector3::from(d.grasp.expect("simulated truth has a grasp").chuck_axis),
                &Vector3::from(f.truth.floor_normal)
            ),
            metrics::orientation_error_3d_deg(
                &g.chuck_axis,
                &Vector3::from(d.grasp.expect("simulated truth has a grasp").chuck_axis)
            ),
            g.posture,
            g.confidence
        ),
        Err(e) => println!("ERR {e}"),
    }
    // The truth's chuck direction as an angle in the support plane's frame (lateral along
    // the camera's x, forward away from it), as the robust method's debug output gives it.
    let up = -Vector3::from(f.truth.floor_normal).normalize();
    let up = if up.y > 0.0 { -up } else { up };
    let lateral = (Vector3::x() - up * up.x).normalize();
    let forward = up.cross(&lateral);
    let t = Vector3::from(d.grasp.expect("simulated truth has a grasp").chuck_axis);
    println!(
        "truth plane angle {:.1} deg",
        t.dot(&forward).atan2(t.dot(&lateral)).to_degrees()
    );
}
