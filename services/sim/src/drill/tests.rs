use std::path::{Path, PathBuf};

use nalgebra::Point3;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::*;
use crate::primitives::{signed_volume, topology_defects};

fn check_procedural(model: &DrillModel, p: &DrillParams) {
    let m = &model.mesh;
    assert_eq!(
        topology_defects(m),
        0,
        "every part must be a closed, consistently wound shell"
    );
    assert!(signed_volume(m) > 0.0);
    assert_eq!(m.triangle_count(), p.triangle_count());
    assert_eq!(m.colors.len(), m.positions.len());
    let (lo, hi) = m.bounds().unwrap();
    assert_eq!((lo, hi), (model.bbox_min_m, model.bbox_max_m));
    assert!(lo.z.abs() < 1e-5, "lowest point z = {}", lo.z);

    // Battery footprint: XY bounds of everything at or below the battery top.
    let bat_top = p.battery_height_m + 1e-6;
    let base: Vec<_> = m.positions.iter().filter(|q| q.z <= bat_top).collect();
    let (bx0, bx1) = base
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), q| (a.min(q.x), b.max(q.x)));
    let (by0, by1) = base
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), q| (a.min(q.y), b.max(q.y)));
    assert!(
        (bx0 + bx1).abs() < 2e-3 && (by0 + by1).abs() < 2e-3,
        "footprint off centre"
    );

    // The chuck's front face is the front of the drill.
    let tip = model.chuck_tip_m;
    let face_slack = p.chuck_tip_radius_m * p.chuck_pitch_rad.sin() + 1e-5;
    assert!(
        tip.x >= hi.x - face_slack,
        "tip x {} < max x {}",
        tip.x,
        hi.x
    );
    assert!((model.chuck_axis.x - p.chuck_pitch_rad.cos()).abs() < 1e-6);

    // Grip centre: in the grip band, below the body, within the grip's cross-section.
    let g = model.grip_center_m;
    let body_bottom = p.battery_height_m + p.grip_height_m;
    assert!(g.z > p.battery_height_m && g.z < body_bottom);
    assert!(g.z + p.body_radius_m < tip.z);
    assert!(g.y.abs() < 1e-6 && (g.x - p.grip_center_x_m).abs() < 1e-6);
    let near: Vec<_> = m
        .positions
        .iter()
        .filter(|q| (q.z - g.z).abs() < 0.01 && q.x < g.x + 0.04 && q.x > g.x - 0.04)
        .collect();
    assert!(near.iter().any(|q| q.x > g.x) && near.iter().any(|q| q.x < g.x));

    // Side handle toward +Y only, and only for type B.
    let half_w = (0.5 * p.battery_width_m).max(p.body_radius_m + 0.005);
    assert!(lo.y > -half_w - 1e-4, "nothing sticks out toward -Y");
    if p.side_handle {
        assert_eq!(model.kind, DrillKind::TypeB);
        assert!(hi.y > p.body_radius_m + 0.8 * p.side_handle_length_m);
    } else {
        assert_eq!(model.kind, DrillKind::TypeA);
        assert!(
            (hi.y + lo.y).abs() < 1e-5,
            "type A is symmetric about the mid-plane"
        );
    }
}

#[test]
fn nominal_drills_are_well_formed() {
    for p in [DrillParams::type_a(), DrillParams::type_b()] {
        let model = p.build();
        let (lo, hi) = (model.bbox_min_m, model.bbox_max_m);
        println!(
            "{}: {} triangles, grip centre {:?}, tip {:?}, bbox {:?}..{:?}",
            model.name,
            model.mesh.triangle_count(),
            model.grip_center_m,
            model.chuck_tip_m,
            lo,
            hi
        );
        assert!((0.22..=0.26).contains(&hi.z), "height {}", hi.z);
        assert!(
            (0.20..=0.24).contains(&(hi.x - lo.x)),
            "length {}",
            hi.x - lo.x
        );
        check_procedural(&model, &p);
    }
}

#[test]
fn random_drills_are_well_formed_and_reproducible() {
    for kind in [DrillKind::TypeA, DrillKind::TypeB] {
        let mut rng = Pcg64::seed_from_u64(7);
        for _ in 0..40 {
            let p = DrillParams::random(kind, &mut rng);
            check_procedural(&p.build(), &p);
        }
        let a = DrillParams::random(kind, &mut Pcg64::seed_from_u64(42));
        let b = DrillParams::random(kind, &mut Pcg64::seed_from_u64(42));
        let c = DrillParams::random(kind, &mut Pcg64::seed_from_u64(43));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.build().mesh, b.build().mesh);
    }
}

#[test]
fn target_triangle_count() {
    for target in [2_000, 20_000, 60_000] {
        let p = DrillParams::type_a().with_target_triangles(target);
        let n = p.build().mesh.triangle_count();
        assert!(n.abs_diff(target) * 20 < target, "{n} for target {target}");
    }
    assert_eq!(DrillParams::type_b().with_target_triangles(0).segments, 3);
}

#[test]
fn spec_parsing_and_loading() {
    assert_eq!("A".parse::<DrillSpec>(), Ok(DrillSpec::A));
    assert_eq!(" b ".parse::<DrillSpec>(), Ok(DrillSpec::B));
    assert_eq!(
        "x/drill.toml".parse::<DrillSpec>(),
        Ok(DrillSpec::File("x/drill.toml".into()))
    );
    assert!("".parse::<DrillSpec>().is_err());
    assert_eq!(DrillSpec::B.to_string(), "b");
    assert!(DrillSpec::A.nominal().unwrap().mesh.triangle_count() > 0);
    let r1 = DrillSpec::B
        .randomized(&mut Pcg64::seed_from_u64(1))
        .unwrap();
    let r2 = DrillSpec::B
        .randomized(&mut Pcg64::seed_from_u64(1))
        .unwrap();
    assert_eq!(r1.mesh, r2.mesh);
    assert!(r1.side_handle);
    let missing = DrillSpec::File("/nonexistent/drill.toml".into())
        .nominal()
        .unwrap_err();
    assert!(
        missing.to_string().contains("/nonexistent/drill.toml"),
        "{missing}"
    );
}

/// The product's mesh drills; their absence fails the test (they ship in data/drills).
fn mesh_drills() -> Vec<PathBuf> {
    let dir = default_drills_dir();
    let found = find_mesh_drills(&dir).unwrap_or_else(|e| {
        panic!("the mesh drills ship in data/drills (or set GRASPLINE_DRILLS_DIR): {e}")
    });
    assert!(!found.is_empty(), "no */drill.toml under {}", dir.display());
    found
}

fn toml_bbox(path: &Path) -> (Point3<f32>, Point3<f32>) {
    let m = load_drill_toml_with(path, MeshSource::Ply).unwrap();
    (m.bbox_min_m, m.bbox_max_m)
}

fn assert_bounds_near(mesh: &crate::mesh::Mesh, bbox: (Point3<f32>, Point3<f32>), tol: f32) {
    let (lo, hi) = mesh.bounds().unwrap();
    assert!(
        (lo - bbox.0).amax() < tol && (hi - bbox.1).amax() < tol,
        "{lo:?}..{hi:?} vs {bbox:?}"
    );
}

#[test]
fn the_products_mesh_drills_load() {
    let paths = mesh_drills();
    let names: Vec<_> = paths
        .iter()
        .map(|p| p.parent().unwrap().file_name().unwrap().to_owned())
        .collect();
    assert_eq!(
        names,
        [
            "dfki_power_drill_with_grip",
            "gazebo_cordless_drill",
            "ycb_035_power_drill"
        ]
    );
    for (path, (tris, handle)) in paths
        .iter()
        .zip([(38442, false), (1126, true), (16384, false)])
    {
        let t0 = std::time::Instant::now();
        let m = load_drill_toml(path).unwrap();
        println!(
            "{}: {} triangles in {:?}",
            m.name,
            m.mesh.triangle_count(),
            t0.elapsed()
        );
        assert_eq!(m.kind, DrillKind::Mesh);
        assert_eq!(m.mesh.triangle_count(), tris);
        assert_eq!(m.side_handle, handle);
        let tex = m.mesh.texture.as_ref().expect("texture");
        assert_eq!(tex.rgb.len(), 3 * (tex.width * tex.height) as usize);
        assert_eq!(m.mesh.uvs.len(), m.mesh.positions.len());
        assert_eq!(m.mesh.colors.len(), m.mesh.positions.len());
        assert_bounds_near(&m.mesh, (m.bbox_min_m, m.bbox_max_m), 1e-3);
        assert!((m.chuck_axis.norm() - 1.0).abs() < 1e-6 && m.chuck_axis.x > 0.98);
        assert!(m.grip_center_m.z > 0.05 && m.grip_center_m.x < 0.0);

        let ply = load_drill_toml_with(path, MeshSource::Ply).unwrap();
        assert!(ply.mesh.texture.is_none() && ply.mesh.uvs.is_empty());
        assert_eq!(ply.mesh.triangle_count(), tris);
        assert_eq!(ply.mesh.bounds(), m.mesh.bounds());
    }
}

#[test]
fn falls_back_to_ply_and_reports_bad_files() {
    let paths = mesh_drills();
    let gazebo = paths
        .iter()
        .find(|p| p.to_string_lossy().contains("gazebo"))
        .unwrap();
    let src = gazebo.parent().unwrap();
    // A scratch copy without the OBJ: the loader must use the PLY.
    let tmp = tempfile::tempdir().unwrap();
    std::fs::copy(gazebo, tmp.path().join("drill.toml")).unwrap();
    std::fs::copy(src.join("drill.ply"), tmp.path().join("drill.ply")).unwrap();
    let m = load_drill_toml(&tmp.path().join("drill.toml")).unwrap();
    assert!(m.mesh.texture.is_none());
    assert_eq!(m.mesh.triangle_count(), 1126);
    assert_bounds_near(&m.mesh, toml_bbox(gazebo), 1e-3);
    let toml = tmp.path().join("drill.toml");
    assert!(matches!(
        load_drill_toml_with(&toml, MeshSource::Obj),
        Err(DrillLoadError::Obj { .. })
    ));
    // OBJ present but its texture missing: still the PLY.
    std::fs::copy(src.join("drill.obj"), tmp.path().join("drill.obj")).unwrap();
    assert!(load_drill_toml(&toml).unwrap().mesh.texture.is_none());
    let err = load_drill_toml_with(&toml, MeshSource::Obj).unwrap_err();
    assert!(
        matches!(err, DrillLoadError::Io { .. }) && err.to_string().contains("drill.png"),
        "{err}"
    );

    // Garbage everywhere: errors, never panics, and they name the file.
    std::fs::write(tmp.path().join("drill.obj"), "v 1 2\nf 1 2 9\n").unwrap();
    std::fs::write(tmp.path().join("drill.png"), b"not a png").unwrap();
    std::fs::write(
        tmp.path().join("drill.ply"),
        b"ply\nformat ascii 1.0\nend_header\n",
    )
    .unwrap();
    let err = load_drill_toml(&tmp.path().join("drill.toml")).unwrap_err();
    assert!(matches!(err, DrillLoadError::NoUsableMesh { .. }), "{err}");
    assert!(err.to_string().contains("drill.ply"), "{err}");
    std::fs::write(tmp.path().join("bad.toml"), "name = 3\n").unwrap();
    let err = load_drill_toml(&tmp.path().join("bad.toml")).unwrap_err();
    assert!(matches!(err, DrillLoadError::Toml { .. }) && err.to_string().contains("bad.toml"));
}

#[test]
fn load_error_is_send_sync() {
    fn check<T: Send + Sync + std::error::Error + 'static>() {}
    check::<DrillLoadError>();
}
