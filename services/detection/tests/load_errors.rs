//! Every way loading can fail gives a `LoadError` that says what to do, never a panic.

mod common;

use common::{fixture, graspline_fixture_detector, require_runtime, uniform};
use graspline_detection::{
    AdapterKind, DetectError, Detector, DetectorConfig, LoadError, OrtDetector, RgbView,
};

#[test]
fn missing_runtime_names_the_path_and_the_fix() {
    // Runs with or without an installed runtime: the file check comes before ort is touched.
    let mut cfg = DetectorConfig::new(fixture("graspline.onnx"), AdapterKind::Graspline);
    cfg.runtime_library = Some("/nonexistent/libonnxruntime.so.1.32.0".into());
    let err = OrtDetector::new(cfg).unwrap_err();
    assert!(matches!(err, LoadError::RuntimeMissing { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("/nonexistent/libonnxruntime.so.1.32.0"),
        "{msg}"
    );
    assert!(
        msg.contains("scripts/setup.sh") && msg.contains("ORT_DYLIB_PATH"),
        "{msg}"
    );
}

#[test]
fn missing_model_file() {
    require_runtime();
    let cfg = DetectorConfig::new(fixture("no_such_model.onnx"), AdapterKind::Graspline);
    let err = OrtDetector::new(cfg).unwrap_err();
    assert!(matches!(err, LoadError::ModelMissing { .. }), "{err:?}");
    assert!(err.to_string().contains("no_such_model.onnx"));
}

#[test]
fn corrupt_model_file() {
    require_runtime();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("corrupt.onnx");
    std::fs::write(&path, b"this is not a protobuf").unwrap();
    let err = OrtDetector::new(DetectorConfig::new(&path, AdapterKind::Graspline)).unwrap_err();
    assert!(matches!(err, LoadError::ModelInvalid { .. }), "{err:?}");
    assert!(err.to_string().contains("corrupt.onnx"));
}

#[test]
fn yolo_v8_model_with_the_graspline_adapter() {
    require_runtime();
    let cfg = DetectorConfig::new(fixture("yolo_v8.onnx"), AdapterKind::Graspline);
    let err = OrtDetector::new(cfg).unwrap_err();
    let LoadError::SignatureMismatch { problem, found, .. } = &err else {
        panic!("{err:?}");
    };
    assert!(
        problem.contains("no output named `detections`"),
        "{problem}"
    );
    assert_eq!(
        found,
        "inputs: images float32[1, 3, 640, 640]; outputs: output0 float32[1, 6, 32]"
    );
    let msg = err.to_string();
    assert!(msg.contains("expected: Graspline"), "{msg}");
}

#[test]
fn graspline_model_with_yolo_adapters() {
    require_runtime();
    // Not YoloV5: a one-class YOLOv5 head, [1, N, 6], has the very shape of the Graspline
    // output, so only the output name tells them apart and YoloV5 takes any single output.
    for adapter in [AdapterKind::YoloV8, AdapterKind::TorchvisionFasterRcnn] {
        let err =
            OrtDetector::new(DetectorConfig::new(fixture("graspline.onnx"), adapter)).unwrap_err();
        assert!(
            matches!(err, LoadError::SignatureMismatch { .. }),
            "{adapter:?}: {err:?}"
        );
    }
}

#[test]
fn bad_frame_is_an_error_not_a_panic() {
    require_runtime();
    let mut det = graspline_fixture_detector();
    let short = uniform(640, 479, [0, 0, 0]);
    let err = det.detect(&RgbView::packed(&short, 640, 480)).unwrap_err();
    assert!(matches!(err, DetectError::BadFrame { .. }), "{err:?}");
}
