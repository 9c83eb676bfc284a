//! Renderer throughput: one 640x480 frame of a ~20k-triangle drill on a floor.
//! Target (issue 2): at least 200 frames/s on one core, i.e. <= 5 ms per frame.

use criterion::{Criterion, criterion_group, criterion_main};
use graspline_benches::{drill_with_triangles, paper_scene};
use graspline_sim::drill::{DrillSpec, default_drills_dir, find_mesh_drills};
use graspline_sim::{NoiseModel, Simulator};

fn render(c: &mut Criterion) {
    let model = drill_with_triangles(20_000);
    let triangles = model.mesh.triangle_count();
    let mut scene = paper_scene(model);
    let mut sim = Simulator::new(scene.intrinsics);
    c.bench_function(
        &format!("rasterize 640x480, floor + {triangles}-triangle drill"),
        |b| b.iter(|| sim.rasterize(&scene)),
    );
    c.bench_function("render + ideal depth + ground truth", |b| {
        b.iter(|| sim.render(&scene))
    });
    scene.noise = NoiseModel::StructuredLight;
    c.bench_function("render + structured-light depth + ground truth", |b| {
        b.iter(|| sim.render(&scene))
    });

    if let Some(path) = find_mesh_drills(&default_drills_dir())
        .ok()
        .and_then(|v| v.into_iter().find(|p| p.to_string_lossy().contains("dfki")))
    {
        let model = DrillSpec::File(path)
            .nominal()
            .expect("shared mesh drill loads");
        let triangles = model.mesh.triangle_count();
        let scene = paper_scene(model);
        c.bench_function(
            &format!("rasterize 640x480, floor + textured {triangles}-triangle mesh drill"),
            |b| b.iter(|| sim.rasterize(&scene)),
        );
    }
}

criterion_group!(benches, render);
criterion_main!(benches);
