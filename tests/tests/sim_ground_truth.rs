//! The simulator's ground truth agrees with what it rendered.

use std::sync::Arc;

use graspline_framedir::{FrameDir, FrameDirWriter};
use graspline_sim::drill::{DrillSpec, default_drills_dir, find_mesh_drills};
use graspline_sim::scenario::{self, RandomOptions, RandomScenes};
use graspline_sim::scene::PlacedDrill;
use graspline_sim::{CameraPose, NoiseModel, Posture, Scene, SimFrame, Simulator};
use nalgebra::{Point3, Vector3};
use shared_types::CameraIntrinsics;

fn k() -> CameraIntrinsics {
    CameraIntrinsics::default()
}

/// The product's mesh drills (data/drills); their absence fails the test.
fn mesh_drills() -> Vec<DrillSpec> {
    let dir = default_drills_dir();
    let found = find_mesh_drills(&dir).unwrap_or_else(|e| {
        panic!("the mesh drills ship in data/drills (or set GRASPLINE_DRILLS_DIR): {e}")
    });
    assert!(!found.is_empty(), "no */drill.toml under {}", dir.display());
    found.into_iter().map(DrillSpec::File).collect()
}

/// Distance from `p` to triangle (a, b, c) (Ericson, Real-Time Collision Detection, 5.1.5).
fn point_triangle_distance(p: Point3<f64>, a: Point3<f64>, b: Point3<f64>, c: Point3<f64>) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (p - a).norm();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (p - b).norm();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (p - (a + ab * (d1 / (d1 - d3)))).norm();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (p - c).norm();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (p - (a + ac * (d2 / (d2 - d6)))).norm();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + (c - b) * w)).norm();
    }
    let denom = 1.0 / (va + vb + vc);
    (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm()
}

/// Deprojects every `step`-th drill pixel of an ideal frame and measures its distance to the
/// drill's surface.
fn max_surface_distance_m(scene: &Scene, step: usize) -> (f64, usize) {
    let mut sim = Simulator::new(k());
    let frame = sim.render(scene);
    let drill = scene.drill.as_ref().unwrap();
    let camera_from_drill = scene.camera.world_from_camera().inverse() * drill.world_from_drill;
    let verts: Vec<Point3<f64>> = drill
        .model
        .mesh
        .positions
        .iter()
        .map(|p| camera_from_drill * p.cast::<f64>())
        .collect();
    let classes = sim.renderer().classes();
    let mut worst = 0.0f64;
    let mut n = 0;
    for (i, _) in classes
        .iter()
        .enumerate()
        .filter(|(_, c)| **c == graspline_sim::render::PixelClass::Drill)
        .step_by(step)
    {
        let d = frame.image.depth[i];
        assert!(d > 0, "ideal depth has a value on every drill pixel");
        let (u, v) = ((i % 640) as f64, (i / 640) as f64);
        let p = Point3::from(k().deproject(u, v, d as f64 * 0.001));
        let dist = drill
            .model
            .mesh
            .triangles
            .iter()
            .map(|t| {
                point_triangle_distance(
                    p,
                    verts[t[0] as usize],
                    verts[t[1] as usize],
                    verts[t[2] as usize],
                )
            })
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(dist);
        n += 1;
    }
    (worst, n)
}

#[test]
fn drill_pixels_deproject_onto_the_rendered_surface() {
    let mut specs = vec![DrillSpec::A, DrillSpec::B];
    specs.extend(mesh_drills());
    for spec in &specs {
        let scenes = scenario::paper(std::slice::from_ref(spec), NoiseModel::Ideal, k()).unwrap();
        for scene in [&scenes[1], &scenes[10]] {
            let step = if matches!(spec, DrillSpec::File(_)) {
                97
            } else {
                23
            };
            let (worst, n) = max_surface_distance_m(scene, step);
            assert!(n > 20, "{spec:?}: only {n} drill pixels checked");
            // Depth is rounded to whole millimetres, so up to 0.5 mm along the ray.
            assert!(
                worst <= 0.001,
                "{spec:?}: a drill pixel lies {:.2} mm off the surface",
                worst * 1e3
            );
        }
    }
}

fn project(frame: &SimFrame, p: [f64; 3]) -> [f64; 2] {
    frame.intrinsics.project(p).expect("in front of the camera")
}

#[test]
fn projected_grip_centre_lies_inside_the_box() {
    let mut sim = Simulator::new(k());
    let mut scenes = scenario::paper(&[], NoiseModel::Ideal, k()).unwrap();
    let random = RandomScenes::new(RandomOptions {
        seed: 7,
        ..RandomOptions::default()
    })
    .unwrap();
    scenes.extend((0..40).map(|i| random.scene(i).unwrap()));
    for (i, scene) in scenes.iter().enumerate() {
        let f = sim.render(scene);
        let d = f
            .truth
            .drill
            .as_ref()
            .unwrap_or_else(|| panic!("scene {i} has its drill in view"));
        let [u, v] = project(&f, d.grasp.expect("simulated truth has a grasp").position_m);
        let [x0, y0, x1, y1] = d.bbox_xyxy;
        assert!(
            x0 <= u && u <= x1 && y0 <= v && v <= y1,
            "scene {i}: grip ({u:.1}, {v:.1}) outside {:?}",
            d.bbox_xyxy
        );
        assert!(
            d.visible_fraction > 0.3 && d.visible_fraction <= 1.0,
            "scene {i}: visible {}",
            d.visible_fraction
        );
        let n = Vector3::from(f.truth.floor_normal);
        assert!((n.norm() - 1.0).abs() < 1e-9);
        // The grip is above the floor by less than the drill is tall.
        let height = n.dot(&Vector3::from(
            d.grasp.expect("simulated truth has a grasp").position_m,
        )) + f.truth.floor_offset_m;
        assert!(
            (0.01..0.25).contains(&height),
            "scene {i}: grip {height:.3} m above the floor"
        );
    }
}

#[test]
fn paper_scenario_follows_its_yaw_and_distance_conventions() {
    let mut sim = Simulator::new(k());
    let scenes = scenario::paper(&[DrillSpec::A], NoiseModel::Ideal, k()).unwrap();
    assert_eq!(scenes.len(), 16);
    for scene in &scenes {
        let f = sim.render(scene);
        let d = f.truth.drill.as_ref().unwrap();
        let yaw = f.truth.params["yaw_deg"].as_f64().unwrap().to_radians();
        let distance = f.truth.params["distance_m"].as_f64().unwrap();
        // Level camera: forward is +z, right is +x; the grip is straight ahead on the axis line.
        let g = d.grasp.expect("simulated truth has a grasp").position_m;
        assert!(
            (g[2] - distance).abs() < 1e-9 && g[0].abs() < 1e-9,
            "grip at {g:?}"
        );
        assert!((f.truth.floor_offset_m - 0.22).abs() < 1e-12);
        assert!(
            (Vector3::from(f.truth.floor_normal) - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12
        );
        // yaw 0 = chuck to the right (+x), yaw 90 = away from the camera (+z).
        let a = Vector3::from(d.grasp.expect("simulated truth has a grasp").chuck_axis);
        let horizontal = Vector3::new(a.x, 0.0, a.z).normalize();
        let expected = Vector3::new(yaw.cos(), 0.0, yaw.sin());
        assert!(
            horizontal.dot(&expected) > 0.9999,
            "yaw {:.0}: chuck {a:?}",
            yaw.to_degrees()
        );
    }
}

#[test]
fn lying_drill_rests_on_the_floor_with_its_chuck_level() {
    let mut sim = Simulator::new(k());
    let model = Arc::new(DrillSpec::B.nominal().unwrap());
    let mut scene = Scene::new(
        k(),
        CameraPose {
            height_m: 0.7,
            pitch_down_rad: 35f64.to_radians(),
            roll_rad: 0.0,
        },
    );
    scene.drill = Some(PlacedDrill::on_floor(
        model,
        Posture::Lying,
        [0.0, 0.8],
        30f64.to_radians(),
    ));
    let f = sim.render(&scene);
    let d = f.truth.drill.unwrap();
    let n = Vector3::from(f.truth.floor_normal);
    assert!(
        Vector3::from(d.grasp.expect("simulated truth has a grasp").chuck_axis)
            .dot(&n)
            .abs()
            < 1e-6,
        "chuck parallel to the floor"
    );
    let lowest = scene
        .drill
        .as_ref()
        .unwrap()
        .corners_world()
        .iter()
        .map(|c| c.z)
        .fold(f64::INFINITY, f64::min);
    assert!(lowest.abs() < 0.05, "bounding box reaches the floor");
    assert_eq!(f.truth.params["posture"], "lying");
}

#[test]
fn frames_round_trip_through_a_frame_directory_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let mut sim = Simulator::new(k());
    let random = RandomScenes::new(RandomOptions {
        seed: 3,
        ..RandomOptions::default()
    })
    .unwrap();
    let frames: Vec<SimFrame> = (0..3)
        .map(|i| sim.render(&random.scene(i).unwrap()))
        .collect();
    let mut w = FrameDirWriter::create(dir.path(), &k()).unwrap();
    for (i, f) in frames.iter().enumerate() {
        w.write(i, &f.image, Some(&f.truth)).unwrap();
    }
    let r = FrameDir::open(dir.path()).unwrap();
    assert_eq!(r.intrinsics(), &k());
    assert_eq!(r.len(), 3);
    for (i, f) in frames.iter().enumerate() {
        let (image, truth) = r.read(i).unwrap();
        assert!(
            image == f.image,
            "frame {i}: pixels differ after the round trip"
        );
        assert_eq!(
            truth.as_ref(),
            Some(&f.truth),
            "frame {i}: ground truth differs"
        );
    }
}

#[test]
fn scenes_are_reproducible_from_their_seed() {
    let a = RandomScenes::new(RandomOptions {
        seed: 11,
        ..RandomOptions::default()
    })
    .unwrap();
    let b = RandomScenes::new(RandomOptions {
        seed: 11,
        ..RandomOptions::default()
    })
    .unwrap();
    let mut sim = Simulator::new(k());
    for i in [0, 5] {
        let fa = sim.render(&a.scene(i).unwrap());
        let fb = sim.render(&b.scene(i).unwrap());
        assert!(
            fa.image == fb.image && fa.truth == fb.truth,
            "scene {i} differs between two runs"
        );
    }
    let other = RandomScenes::new(RandomOptions {
        seed: 12,
        ..RandomOptions::default()
    })
    .unwrap();
    assert!(sim.render(&other.scene(0).unwrap()).image != sim.render(&a.scene(0).unwrap()).image);
}
