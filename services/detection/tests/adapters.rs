//! Each output adapter on its fixture model (fixtures/make_fixtures.py) through the real ONNX
//! Runtime. Every fixture returns fixed boxes except one score, which is the mean of the
//! input's R plane: two frame colours, one above and one below the 0.8 threshold, check the
//! input path (name, layout, channel order, /255, letterbox pad) end to end.

mod common;

use common::{
    assert_close, fixture, graspline_fixture_detector, require_runtime, summary, uniform,
};
use graspline_detection::{AdapterKind, Detector, DetectorConfig, OrtDetector, RgbView};

fn run(cfg: DetectorConfig, w: u32, h: u32, r: u8) -> Vec<([f32; 4], f32)> {
    let mut det = OrtDetector::new(cfg).expect("fixture loads");
    let frame = uniform(w, h, [r, 17, 250]);
    let found = det.detect(&RgbView::packed(&frame, w, h)).expect("detect");
    assert!(found.iter().all(|d| d.class_id == 0));
    summary(found)
}

#[test]
fn graspline_contract() {
    require_runtime();
    let cfg = || DetectorConfig::new(fixture("graspline.onnx"), AdapterKind::Graspline);
    let det = OrtDetector::new(cfg()).unwrap();
    assert_eq!(det.input_px(), [320, 240]);
    // 640x480 → 320x240 is a plain 0.5 scale. R = 230: row 0 scores 230/255 and suppresses
    // row 1 (IoU 0.91); row 2 is class 1, row 4 under 0.8; row 3 is clipped at the right edge, x = 639.5.
    // Source boxes have pixel centres at integers: tensor edge u is source 2u - 0.5.
    assert_close(
        &run(cfg(), 640, 480, 230),
        &[
            ([79.5, 59.5, 239.5, 299.5], 0.902),
            ([499.5, 39.5, 639.5, 119.5], 0.81),
        ],
    );
    // R = 100: row 0 falls under the threshold, so row 1 survives NMS.
    assert_close(
        &run(cfg(), 640, 480, 100),
        &[
            ([87.5, 63.5, 243.5, 299.5], 0.85),
            ([499.5, 39.5, 639.5, 119.5], 0.81),
        ],
    );
    // 800x600 → scale 0.4, the bilinear path; boxes scale by 2.5.
    assert_close(
        &run(cfg(), 800, 600, 230)[..1],
        &[([99.5, 74.5, 299.5, 374.5], 0.902)],
    );
    // 1280x960 → the 4x4 box filter.
    assert_close(
        &run(cfg(), 1280, 960, 230)[..1],
        &[([159.5, 119.5, 479.5, 599.5], 0.902)],
    );
}

#[test]
fn graspline_threshold_and_class_are_configurable() {
    require_runtime();
    let mut cfg = DetectorConfig::new(fixture("graspline.onnx"), AdapterKind::Graspline);
    cfg.score_threshold = 0.9;
    assert_eq!(run(cfg.clone(), 640, 480, 230).len(), 1);
    cfg.drill_class_id = Some(1);
    let mut det = OrtDetector::new(cfg).unwrap();
    let frame = uniform(640, 480, [230, 0, 0]);
    let found = det.detect(&RgbView::packed(&frame, 640, 480)).unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].class_id, 1);
    assert_eq!(found[0].bbox, [399.5, 199.5, 519.5, 399.5]);
}

#[test]
fn yolo_v5_head() {
    require_runtime();
    let cfg = || DetectorConfig::new(fixture("yolo_v5.onnx"), AdapterKind::YoloV5);
    // 640x480 into 640x640: 80 px of 114-grey above and below, so the R mean is
    // (480 R + 160 × 114) / 640 / 255. R = 255: 0.8618 ≥ 0.8, anchor 0 kept and anchor 1
    // (IoU 0.90 with it) suppressed; anchor 3 = 0.97 × 0.90, clipped at x = 640.
    assert_close(
        &run(cfg(), 640, 480, 255),
        &[
            ([549.5, 399.5, 639.5, 439.5], 0.873),
            ([269.5, 139.5, 369.5, 339.5], 0.8618),
        ],
    );
    // R = 200: mean 0.70, anchor 0 dropped, anchor 1 = 0.90 × 0.92 survives.
    assert_close(
        &run(cfg(), 640, 480, 200),
        &[
            ([549.5, 399.5, 639.5, 439.5], 0.873),
            ([274.5, 139.5, 374.5, 339.5], 0.828),
        ],
    );
}

#[test]
fn yolo_v8_head() {
    require_runtime();
    let cfg = || DetectorConfig::new(fixture("yolo_v8.onnx"), AdapterKind::YoloV8);
    // Same letterbox and R means as the YOLOv5 test.
    assert_close(
        &run(cfg(), 640, 480, 255),
        &[
            ([269.5, 139.5, 369.5, 339.5], 0.8618),
            ([549.5, 399.5, 639.5, 439.5], 0.83),
        ],
    );
    assert_close(
        &run(cfg(), 640, 480, 200),
        &[
            ([274.5, 139.5, 374.5, 339.5], 0.85),
            ([549.5, 399.5, 639.5, 439.5], 0.83),
        ],
    );
}

#[test]
fn torchvision_faster_rcnn() {
    require_runtime();
    let cfg = || {
        let mut c = DetectorConfig::new(
            fixture("faster_rcnn.onnx"),
            AdapterKind::TorchvisionFasterRcnn,
        );
        // The usual torchvision export: [3, H, W], dynamic size, fed at the camera's size.
        c.input_batch_dim = false;
        c.input_size_px = Some([640, 480]);
        c
    };
    assert_close(
        &run(cfg(), 640, 480, 230),
        &[
            ([99.5, 49.5, 299.5, 399.5], 0.902),
            ([599.5, 9.5, 639.5, 89.5], 0.9),
        ],
    );
    assert_close(
        &run(cfg(), 640, 480, 100),
        &[
            ([599.5, 9.5, 639.5, 89.5], 0.9),
            ([109.5, 59.5, 304.5, 399.5], 0.84),
        ],
    );
}

#[test]
fn buffers_are_reused_across_frames_and_sizes() {
    require_runtime();
    let mut det = graspline_fixture_detector();
    let a = uniform(640, 480, [230, 0, 0]);
    let b = uniform(320, 240, [100, 0, 0]);
    for _ in 0..3 {
        assert_eq!(det.detect(&RgbView::packed(&a, 640, 480)).unwrap().len(), 2);
        let small = det.detect(&RgbView::packed(&b, 320, 240)).unwrap();
        assert_eq!(small[0].bbox, [43.5, 31.5, 121.5, 149.5]);
    }
}
