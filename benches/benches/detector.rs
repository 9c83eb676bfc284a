//! Detector step on one 640x480 rendered frame: pre-processing + inference + post-processing,
//! ONNX Runtime with 2 intra-op threads (the robot's budget). Uses the committed models (the
//! INT8 default and the float one it was made from), or the
//! Graspline-signature test fixture (a constant graph, so only pre/post-processing and runtime
//! overhead are measured) while no model is committed.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use graspline_benches::{drill_with_triangles, paper_scene};
use graspline_detection::letterbox::Letterbox;
use graspline_detection::preprocess::Preprocessor;
use graspline_detection::{AdapterKind, Detector, DetectorConfig, OrtDetector, RgbView};
use graspline_sim::Simulator;

fn model_paths() -> Vec<(PathBuf, &'static str)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../services/detection");
    let models: Vec<_> = [
        ("models/drill_detector_int8.onnx", "int8 model"),
        ("models/drill_detector.onnx", "float model"),
    ]
    .into_iter()
    .map(|(p, what)| (root.join(p), what))
    .filter(|(p, _)| p.is_file())
    .collect();
    if models.is_empty() {
        eprintln!(
            "note: no model under {}; benchmarking the Graspline fixture (pre/post-processing and runtime overhead only)",
            root.display()
        );
        return vec![(root.join("fixtures/graspline.onnx"), "fixture")];
    }
    models
}

fn detector(c: &mut Criterion) {
    let scene = paper_scene(drill_with_triangles(20_000));
    let frame = Simulator::new(scene.intrinsics).render(&scene);
    let img = &frame.image;
    let view = RgbView::packed(&img.rgb, img.width, img.height);

    let lb = Letterbox::fit([img.width, img.height], [320, 240]);
    let mut pre = Preprocessor::default();
    let mut tensor = vec![0f32; 3 * 320 * 240];
    c.bench_function("detector pre-process 640x480 -> 320x240", |b| {
        b.iter(|| pre.fill(&view, &lb, &mut tensor))
    });

    for (path, what) in model_paths() {
        let mut cfg = DetectorConfig::new(&path, AdapterKind::Graspline);
        cfg.intra_op_threads = 2;
        let mut det = match OrtDetector::new(cfg) {
            Ok(d) => d,
            Err(e) => {
                eprintln!("note: detector benchmark skipped: {e}");
                return;
            }
        };
        c.bench_function(
            &format!("detect 640x480 ({what}, 2 intra-op threads): pre + inference + post"),
            |b| b.iter(|| det.detect(&view).expect("detect").len()),
        );
    }
}

criterion_group!(benches, detector);
criterion_main!(benches);
