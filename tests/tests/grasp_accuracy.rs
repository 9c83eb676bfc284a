//! The robust method on the paper's protocol for every drill we have, rendered by the
//! simulator (ideal depth, ground-truth boxes): no pattern may fail, and the errors must
//! stay where they are measured now, so that a change that makes them worse fails here.
//! The targets, 1 cm and 2° for every drill, are the loosest bounds.

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, PixelBox, metrics};
use graspline_sim::drill::{DrillSpec, default_drills_dir, find_mesh_drills};
use graspline_sim::{NoiseModel, Simulator, scenario};
use nalgebra::{Point3, Vector3};
use shared_types::CameraIntrinsics;

/// (drill name, position max in m, orientation mean and max in degrees). Measured when the
/// mirror plane's share was capped at 0.75: orientation max (mean) A 0.52° (0.21), B 1.04°
/// (0.37), DFKI 1.39° (0.57), Gazebo 1.93° (0.67), YCB 1.55° (0.51); positions within 5.8,
/// 5.2, 5.4, 9.8 and 9.3 mm.
const BOUNDS: [(&str, f64, f64, f64); 5] = [
    ("A", 0.006, 0.3, 1.0),
    ("B", 0.006, 0.5, 1.5),
    ("dfki_power_drill_with_grip", 0.008, 0.8, 2.0),
    ("gazebo_cordless_drill", 0.010, 1.0, 2.0),
    ("ycb_035_power_drill", 0.010, 0.8, 2.0),
];

#[test]
fn paper_protocol_every_drill() {
    let k = CameraIntrinsics::default();
    let mut drills = vec![
        ("A".to_string(), DrillSpec::A),
        ("B".to_string(), DrillSpec::B),
    ];
    let dir = default_drills_dir();
    let found = find_mesh_drills(&dir).unwrap_or_else(|e| {
        panic!("the mesh drills ship in data/drills (or set GRASPLINE_DRILLS_DIR): {e}")
    });
    for p in found {
        let name = p
            .parent()
            .and_then(|d| d.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        drills.push((name, DrillSpec::File(p)));
    }
    // Every drill of BOUNDS is evaluated: a missing mesh is a failure, not a smaller test.
    let names: Vec<&str> = drills.iter().map(|(n, _)| n.as_str()).collect();
    for (name, ..) in BOUNDS {
        assert!(
            names.contains(&name),
            "drill {name} missing under {}",
            dir.display()
        );
    }
    let mut sim = Simulator::new(k);
    // The paper's ideal camera: no mixed depth at edges, every box pixel kept.
    let mut est = GraspEstimator::new(EstimatorConfig::ideal_camera());
    for (name, spec) in drills {
        let (_, pos_max, ori_mean, ori_max) = *BOUNDS
            .iter()
            .find(|b| b.0 == name)
            .unwrap_or_else(|| panic!("no bounds for drill {name}: add them"));
        let scenes = scenario::paper(&[spec], NoiseModel::Ideal, k).expect("paper scenes");
        let mut errs = Vec::new();
        for s in &scenes {
            let f = sim.render(s);
            let t = f.truth.drill.as_ref().expect("drill in view");
            let truth = t.grasp.expect("simulated truth has a grasp");
            let [x0, y0, x1, y1] = t.bbox_xyxy.map(|v| v as f32);
            let depth = DepthImage {
                depth: &f.image.depth,
                intrinsics: &k,
            };
            let what = format!("{name} {:?}", s.params);
            let g = est
                .estimate(&depth, PixelBox { x0, y0, x1, y1 })
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            let pos = metrics::position_error_m(&g.position_m, &Point3::from(truth.position_m));
            let ori = metrics::orientation_error_deg(
                &g.chuck_axis,
                &Vector3::from(truth.chuck_axis),
                &Vector3::from(f.truth.floor_normal),
            );
            assert!(pos <= pos_max, "{what}: position error {:.1} mm", pos * 1e3);
            assert!(ori <= ori_max, "{what}: orientation error {ori:.2} deg");
            errs.push(ori);
        }
        assert_eq!(errs.len(), 16, "{name}");
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        assert!(mean <= ori_mean, "{name}: orientation mean {mean:.2} deg");
    }
}
