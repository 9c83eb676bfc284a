//! A recording reads back as written: every channel with its schema and count, frames bit
//! for bit, poses field for field.

use graspline_recording::{Compression, PoseRecord, Recording, RecordingWriter, topic};
use shared_types::CameraIntrinsics;
use shared_types::messages::{
    BoxSource, Detection, Detections, FrameTruth, GraspPose, LAYOUT_VERSION, Pose3, PoseStatus,
    RgbdFrame, StageStamps,
};

fn frame(i: u64, k: CameraIntrinsics) -> (RgbdFrame, Vec<u8>, Vec<u16>) {
    let mut h = RgbdFrame::new(k);
    h.frame_id = 100 + i;
    h.source_seq = i;
    h.capture_time_ns = 1_000_000_000 + i * 33_333_333;
    h.publish_time_ns = h.capture_time_ns + 500_000;
    if i == 1 {
        h.truth = FrameTruth {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            frame_id: h.frame_id,
            has_drill: 1,
            simulated: 1,
            bbox_xyxy_px: [1.0, 2.0, 3.0, 4.0],
            grasp_position_m: [0.1, -0.2, 0.9],
            chuck_axis: [1.0, 0.0, 0.0],
            floor_normal: [0.0, -1.0, 0.0],
            floor_offset_m: 0.5,
            has_grasp: 1,
            _reserved: 0,
        };
    }
    let n = (k.width * k.height) as usize;
    let rgb = (0..3 * n).map(|j| (j as u64 * 7 + i) as u8).collect();
    let depth = (0..n).map(|j| (j as u64 * 131 + i * 17) as u16).collect();
    (h, rgb, depth)
}

fn stamps(capture_ns: u64) -> StageStamps {
    StageStamps {
        capture_ns,
        ingest_sent_ns: capture_ns + 1,
        detector_received_ns: capture_ns + 2,
        detector_sent_ns: capture_ns + 3,
        estimator_frame_ns: capture_ns + 4,
        estimator_detections_ns: capture_ns + 5,
        estimator_sent_ns: capture_ns + 6,
    }
}

#[test]
fn every_channel_reads_back_and_frames_are_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let k = CameraIntrinsics {
        width: 64,
        height: 48,
        ..CameraIntrinsics::default()
    };
    for compression in [
        Compression::None,
        Compression::Lz4,
        Compression::Zstd { level: 1 },
    ] {
        let path = dir.path().join(format!("{compression:?}.mcap"));
        let mut w =
            RecordingWriter::create(&path, compression, 5_000_000_000, Pose3::IDENTITY).unwrap();
        let mut written = Vec::new();
        let mut poses = Vec::new();
        for i in 0..3 {
            let (h, rgb, depth) = frame(i, k);
            w.frame(&h, &rgb, &depth).unwrap();
            let mut d = Detections::new(h.frame_id, BoxSource::MODEL, stamps(h.capture_time_ns));
            d.boxes[0] = Detection {
                bbox_xyxy_px: [10.0, 10.0, 30.0, 40.0],
                score: 0.9,
                class_id: 0,
            };
            d.count = 1;
            w.detections(&d).unwrap();
            let status = if i == 2 {
                PoseStatus::ESTIMATE_FAILED
            } else {
                PoseStatus::OK
            };
            let mut p = GraspPose::failed(
                h.frame_id,
                status,
                if i == 2 { "no_support_plane" } else { "" },
                stamps(h.capture_time_ns),
            );
            p.camera_from_grasp.translation_m = [0.0, 0.1, 0.8 + i as f32 * 0.01];
            p.confidence = 0.7;
            w.pose(&p, h.capture_time_ns + 7).unwrap();
            written.push((h, rgb, depth));
            poses.push(PoseRecord::from(&p));
        }
        let stats = w.finish().unwrap();
        assert_eq!((stats.frames, stats.detections, stats.poses), (3, 3, 3));

        let r = Recording::open(&path).unwrap();
        let ch = r.channels().unwrap();
        let count = |t: &str| ch.get(t).map(|c| (c.schema.as_str(), c.messages));
        assert_eq!(count(topic::COLOR), Some(("foxglove.RawImage", 3)));
        assert_eq!(count(topic::DEPTH), Some(("foxglove.RawImage", 3)));
        assert_eq!(
            count(topic::CALIBRATION),
            Some(("foxglove.CameraCalibration", 1))
        );
        assert_eq!(
            count(topic::ANNOTATIONS),
            Some(("foxglove.ImageAnnotations", 3))
        );
        // The mount once, then each of the two OK grasps.
        assert_eq!(count(topic::TF), Some(("foxglove.FrameTransform", 3)));
        assert_eq!(count(topic::GRASP), Some(("foxglove.PoseInFrame", 2)));
        assert_eq!(count(topic::GRASP_BASE), Some(("foxglove.PoseInFrame", 2)));
        assert_eq!(count(topic::FRAME), Some(("graspline.Frame", 3)));
        assert_eq!(count(topic::DETECTIONS), Some(("graspline.Detections", 3)));
        assert_eq!(count(topic::POSE), Some(("graspline.Pose", 3)));
        assert_eq!(count(topic::STAGE_TIMES), Some(("graspline.StageTimes", 3)));
        assert_eq!(ch[topic::FRAME].schema_encoding, "jsonschema");
        assert_eq!(ch[topic::COLOR].message_encoding, "protobuf");
        assert_eq!(r.wall_offset_ns().unwrap(), 5_000_000_000);

        let frames: Vec<_> = r.frames().unwrap().collect::<Result<_, _>>().unwrap();
        assert_eq!(frames.len(), 3);
        for (f, (h, rgb, depth)) in frames.iter().zip(&written) {
            assert_eq!(f.record.frame_id, h.frame_id);
            assert_eq!(f.record.capture_time_ns, h.capture_time_ns);
            assert_eq!(&f.rgb, rgb, "{compression:?}");
            assert_eq!(&f.depth, depth, "{compression:?}");
            let truth = f.record.truth.map(|t| t.to_truth(h.frame_id));
            assert_eq!(truth, (h.truth.valid != 0).then_some(h.truth));
        }
        assert_eq!(r.poses().unwrap(), poses);
    }
}

#[test]
fn an_unfinished_or_foreign_file_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("junk.mcap");
    std::fs::write(&path, b"not an mcap file at all").unwrap();
    let r = Recording::open(&path).unwrap();
    assert!(r.channels().is_err());
    assert!(r.frames().is_err() || r.frames().unwrap().any(|f| f.is_err()));
    assert!(Recording::open(&dir.path().join("missing.mcap")).is_err());
}
