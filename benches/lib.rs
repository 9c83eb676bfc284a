//! Shared set-up for the benchmarks: the scenes they render.

use std::sync::Arc;

use graspline_sim::drill::{DrillKind, DrillModel, DrillParams};
use graspline_sim::scenario::PAPER_CAMERA_HEIGHT_M;
use graspline_sim::scene::PlacedDrill;
use graspline_sim::{CameraPose, Posture, Scene};
use shared_types::CameraIntrinsics;

/// A procedural type-A drill tessellated to about `triangles` triangles.
pub fn drill_with_triangles(triangles: usize) -> DrillModel {
    DrillParams::nominal(DrillKind::TypeA)
        .with_target_triangles(triangles)
        .build()
}

/// The paper's view: level camera 0.22 m up, grip 0.6 m ahead, yaw 45 deg, on a floor.
pub fn paper_scene(model: DrillModel) -> Scene {
    let mut scene = Scene::new(
        CameraIntrinsics::default(),
        CameraPose::level(PAPER_CAMERA_HEIGHT_M),
    );
    scene.drill = Some(PlacedDrill::on_floor(
        Arc::new(model),
        Posture::Standing,
        [0.0, 0.6],
        45f64.to_radians(),
    ));
    scene
}
