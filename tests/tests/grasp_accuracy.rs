//! The robust method on the paper's protocol for every drill we have, rendered by the
//! simulator (ideal depth, ground-truth boxes): no pattern may fail, and the errors must
//! stay where they are measured now, so that a change that makes them worse fails here.
//! The target is 2° for every drill; Gazebo (a side view at 0.8 m and two oblique
//! ones) is still above it, and its bound says so.

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, PixelBox, metrics};
use graspline_sim::drill::{DrillSpec, find_mesh_drills, shared_drills_dir};
use graspline_sim::{NoiseModel, Simulator, scenario};
use nalgebra::{Point3, Vector3};
use shared_types::CameraIntrinsics;

/// (drill name, position max in m, orientation mean and max in degrees). Measured when the
/// side-view sections were taken by consensus and the ridge trusted less there: A 0.57°
/// max, B 1.04°, DFKI 1.66°, Gazebo 2.99°, YCB 1.55°; all positions within 9.8 mm.
const BOUNDS: [(&str, f64, f64, f64); 5] = [
    ("A", 0.006, 0.4, 1.0),
    ("B", 0.006, 0.4, 1.5),
    ("dfki_power_drill_with_grip", 0.008, 1.0, 2.0),
    ("gazebo_cordless_drill", 0.011, 1.6, 3.3),
    ("ycb_035_power_drill", 0.011, 1.0, 2.0),
];

#[test]
fn paper_protocol_every_drill() {
    let k = CameraIntrinsics::default();
    let mut drills = vec![
        ("A".to_string(), DrillSpec::A),
        ("B".to_string(), DrillSpec::B),
    ];
    let dir = shared_drills_dir();
    for p in find_mesh_drills(&dir).unwrap_or_default() {
        let name = p
            .parent()
            .and_then(|d| d.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        drills.push((name, DrillSpec::File(p)));
    }
    if drills.len() == 2 {
        eprintln!(
            "note: no mesh drills under {}; procedural drills only",
            dir.display()
        );
    }
    let mut sim = Simulator::new(k);
    let mut est = GraspEstimator::new(EstimatorConfig::default());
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
            let [x0, y0, x1, y1] = t.bbox_xyxy.map(|v| v as f32);
            let depth = DepthImage {
                depth: &f.image.depth,
                intrinsics: &k,
            };
            let what = format!("{name} {:?}", s.params);
            let g = est
                .estimate(&depth, PixelBox { x0, y0, x1, y1 })
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            let pos = metrics::position_error_m(&g.position_m, &Point3::from(t.grasp_position_m));
            let ori = metrics::orientation_error_deg(
                &g.chuck_axis,
                &Vector3::from(t.chuck_axis),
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
