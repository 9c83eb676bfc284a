//! Shared by the integration tests: fixture paths, test frames, and the runtime check.

#![allow(dead_code)] // each test binary uses a different part

use std::path::PathBuf;

use graspline_detection::{AdapterKind, Detection, DetectorConfig, OrtDetector, runtime};

pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

/// Fails the test, saying what to run, when the ONNX Runtime library is not installed:
/// these tests check the runtime path, so they never pass without it.
#[track_caller]
pub fn require_runtime() {
    if let Err(e) = runtime::locate(None) {
        panic!("{e}");
    }
}

/// The detector on the project-format fixture model (two boxes whatever the frame).
pub fn graspline_fixture_detector() -> OrtDetector {
    OrtDetector::new(DetectorConfig::new(
        fixture("graspline.onnx"),
        AdapterKind::Graspline,
    ))
    .expect("the graspline fixture loads")
}

/// A `w`x`h` frame of one colour.
pub fn uniform(w: u32, h: u32, rgb: [u8; 3]) -> Vec<u8> {
    rgb.repeat((w * h) as usize)
}

/// `(bbox, score)` of each detection.
pub fn summary(d: &[Detection]) -> Vec<([f32; 4], f32)> {
    d.iter().map(|d| (d.bbox, d.score)).collect()
}

/// Boxes to 0.01 px; scores to 1e-3, because ONNX Runtime's float32 ReduceMean over a few
/// hundred thousand pixels is itself only good to a few 1e-4.
#[track_caller]
pub fn assert_close(got: &[([f32; 4], f32)], want: &[([f32; 4], f32)]) {
    let ok = got.len() == want.len()
        && got.iter().zip(want).all(|((gb, gs), (wb, ws))| {
            (gs - ws).abs() < 1e-3 && gb.iter().zip(wb).all(|(g, w)| (g - w).abs() < 1e-2)
        });
    assert!(ok, "got {got:?}\nwant {want:?}");
}
