//! Peak memory of a process that loads the detector and runs 100 detections on a 640x480 frame:
//! prints VmHWM (peak resident set) and VmRSS from /proc/self/status at each stage.
//!
//! cargo run --release -p graspline-detection --example rss -- [MODEL.onnx] [ADAPTER]
//! (default: the committed services/detection/models/drill_detector.onnx, graspline adapter;
//! the runtime is found as the library finds it: $ORT_DYLIB_PATH or third_party/).

use std::path::PathBuf;
use std::time::Instant;

use graspline_detection::{AdapterKind, Detector, DetectorConfig, OrtDetector, RgbView};

const FRAMES: usize = 100;

fn status_kib(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn report(stage: &str) {
    let mib = |k| status_kib(k).map_or("?".into(), |v| format!("{:.1}", v as f64 / 1024.0));
    println!(
        "{stage:<22} VmRSS {:>7} MiB   VmHWM {:>7} MiB",
        mib("VmRSS:"),
        mib("VmHWM:")
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let model = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/drill_detector.onnx")
    });
    let adapter = match args.next().as_deref() {
        None | Some("graspline") => AdapterKind::Graspline,
        Some("yolo_v5") => AdapterKind::YoloV5,
        Some("yolo_v8") => AdapterKind::YoloV8,
        Some(other) => return Err(format!("unknown adapter {other}").into()),
    };
    report("start");
    let mut det = OrtDetector::new(DetectorConfig::new(&model, adapter))?;
    report("model loaded");
    // A textured frame, so that no stage can take a shortcut on constant input.
    let (w, h) = (640u32, 480u32);
    let frame: Vec<u8> = (0..w * h * 3)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
        .collect();
    let view = RgbView::packed(&frame, w, h);
    let t0 = Instant::now();
    let mut found = 0;
    for _ in 0..FRAMES {
        found += det.detect(&view)?.len();
    }
    let ms = t0.elapsed().as_secs_f64() * 1e3 / FRAMES as f64;
    report(&format!("after {FRAMES} detections"));
    println!(
        "model {}: {ms:.2} ms/detection (mean), {found} detections in total",
        model.display()
    );
    Ok(())
}
