//! Alone in its own test binary (its own process), because ort loads the runtime library once
//! per process: a file that exists but is not ONNX Runtime must fail cleanly and leave the
//! process able to load the real library afterwards.

mod common;

use common::{fixture, require_runtime};
use graspline_detection::{AdapterKind, DetectorConfig, LoadError, OrtDetector, runtime};

#[test]
fn bogus_library_then_the_real_one() {
    require_runtime();
    let dir = tempfile::tempdir().unwrap();
    let bogus = dir.path().join("libonnxruntime.so.1.32.0");
    std::fs::write(&bogus, b"not a shared library").unwrap();
    let mut cfg = DetectorConfig::new(fixture("graspline.onnx"), AdapterKind::Graspline);
    cfg.runtime_library = Some(bogus.clone());
    let err = OrtDetector::new(cfg.clone()).unwrap_err();
    assert!(matches!(err, LoadError::RuntimeLoad { .. }), "{err:?}");
    assert!(err.to_string().contains(&*bogus.to_string_lossy()));
    assert!(runtime::loaded_from().is_none());

    cfg.runtime_library = None;
    OrtDetector::new(cfg).expect("the real runtime still loads");
    assert!(runtime::loaded_from().is_some());
}
