//! The on-disk format, through the public API and by looking at the files themselves.

use std::fs;
use std::path::Path;

use graspline_framedir::{
    CameraIntrinsics, DrillTruth, FrameDir, FrameDirError, FrameDirWriter, GraspTruth, GroundTruth,
    RgbdImage,
};
use serde_json::{Value, json};

// Odd sizes catch row-stride mistakes; small keeps the tests fast.
const W: u32 = 37;
const H: u32 = 23;

fn intrinsics() -> CameraIntrinsics {
    CameraIntrinsics {
        width: W,
        height: H,
        fx: 30.5,
        fy: 31.25,
        cx: 18.0,
        cy: 11.0,
        depth_scale_m: 0.000_25,
    }
}

/// Noisy pixels (they defeat PNG filters, so any byte-order slip shows) plus the depth
/// extremes in the first pixels.
fn image(seed: u32) -> RgbdImage {
    let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state
    };
    let rgb = (0..W * H * 3).map(|_| next() as u8).collect();
    let mut depth: Vec<u16> = (0..W * H).map(|_| next() as u16).collect();
    depth[..6].copy_from_slice(&[0, 65535, 1, 255, 256, 65534]);
    RgbdImage::new(W, H, rgb, depth).unwrap()
}

fn truth() -> GroundTruth {
    let params = json!({"distance_m": 1.1, "yaw_deg": 45.0, "camera_height_m": 0.8,
                        "pitch_deg": -20.0, "label": "far", "lights": [1, 2]});
    GroundTruth {
        floor_normal: [0.0, -0.939_692_620_785_908_4, -0.342_020_143_325_668_7],
        floor_offset_m: 0.8,
        drill: Some(DrillTruth {
            name: "cordless_a".into(),
            bbox_xyxy: [3.0, 4.5, 30.0, 20.25],
            grasp: Some(GraspTruth {
                position_m: [0.012_345_678_9, 0.1 + 0.2, 1.1],
                chuck_axis: [0.6, 0.0, -0.8],
            }),
            visible_fraction: 0.875,
        }),
        params: params.as_object().unwrap().clone(),
    }
}

fn read_json(path: &Path) -> Value {
    serde_json::from_slice(&fs::read(path).unwrap()).unwrap()
}

fn sorted_keys(value: &Value) -> Vec<&str> {
    let mut keys: Vec<&str> = value
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort_unstable();
    keys
}

/// (bit depth, PNG colour type) from the IHDR chunk, as an outside tool would see them.
fn png_format(path: &Path) -> (u8, u8) {
    let bytes = fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&bytes[12..16], b"IHDR");
    (bytes[24], bytes[25])
}

#[test]
fn frames_read_back_bit_exact_with_and_without_ground_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("nested/run");
    let mut writer = FrameDirWriter::create(&dir, &intrinsics()).unwrap();
    let floor_only = GroundTruth {
        drill: None,
        ..truth()
    };
    writer.write(10, &image(10), Some(&truth())).unwrap();
    writer.write(0, &image(0), None).unwrap();
    writer.write(2, &image(2), Some(&floor_only)).unwrap();

    let frames = FrameDir::open(&dir).unwrap();
    assert_eq!(frames.intrinsics(), &intrinsics());
    assert_eq!(frames.indices(), [0, 2, 10]);
    assert_eq!(frames.len(), 3);
    assert!(!frames.is_empty());
    for (index, gt) in [(0, None), (2, Some(floor_only)), (10, Some(truth()))] {
        let (read, read_gt) = frames.read(index).unwrap();
        let written = image(index as u32);
        assert!(read.rgb == written.rgb, "rgb of frame {index}");
        assert!(read.depth == written.depth, "depth of frame {index}");
        assert_eq!(read, written);
        assert_eq!(read_gt, gt, "gt of frame {index}");
    }
}

#[test]
fn files_are_named_and_laid_out_as_specified() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut writer = FrameDirWriter::create(dir, &intrinsics()).unwrap();
    let floor_only = GroundTruth {
        drill: None,
        ..truth()
    };
    writer.write(7, &image(7), Some(&truth())).unwrap();
    writer
        .write(1_234_567, &image(8), Some(&floor_only))
        .unwrap();

    let camera = read_json(&dir.join("camera.json"));
    assert_eq!(
        camera,
        json!({"width": W, "height": H, "fx": 30.5, "fy": 31.25, "cx": 18.0, "cy": 11.0,
               "depth_scale_m": 0.000_25})
    );

    assert_eq!(png_format(&dir.join("rgb/000007.png")), (8, 2));
    assert_eq!(png_format(&dir.join("depth/000007.png")), (16, 0));
    assert!(dir.join("depth/1234567.png").is_file());
    let depth_png = image::open(dir.join("depth/000007.png")).unwrap();
    assert_eq!(depth_png.into_luma16().into_raw(), image(7).depth);

    let text = fs::read_to_string(dir.join("gt/000007.json")).unwrap();
    assert!(
        text.contains("\n  \"floor_normal\""),
        "pretty-printed:\n{text}"
    );
    let gt: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        sorted_keys(&gt),
        [
            "bbox_xyxy",
            "camera_height_m",
            "chuck_axis",
            "distance_m",
            "drill",
            "floor_normal",
            "floor_offset_m",
            "grasp_position_m",
            "label",
            "lights",
            "pitch_deg",
            "visible_fraction",
            "yaw_deg",
        ]
    );
    assert_eq!(gt["drill"], "cordless_a");
    assert_eq!(gt["bbox_xyxy"], json!([3.0, 4.5, 30.0, 20.25]));
    assert_eq!(gt["grasp_position_m"][1], json!(0.1 + 0.2));
    assert_eq!(gt["chuck_axis"], json!([0.6, 0.0, -0.8]));
    assert_eq!(gt["visible_fraction"], json!(0.875));
    assert_eq!(gt["floor_offset_m"], json!(0.8));
    assert_eq!(gt["label"], "far");

    let gt = read_json(&dir.join("gt/1234567.json"));
    assert_eq!(
        sorted_keys(&gt),
        [
            "camera_height_m",
            "distance_m",
            "floor_normal",
            "floor_offset_m",
            "label",
            "lights",
            "pitch_deg",
            "yaw_deg",
        ]
    );

    let mut names: Vec<_> = fs::read_dir(dir.join("rgb"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["000007.png", "1234567.png"],
        "no temporary files left"
    );
    assert_eq!(FrameDir::open(dir).unwrap().indices(), [7, 1_234_567]);
}

#[test]
fn hand_written_ground_truth_is_read() {
    let tmp = tempfile::tempdir().unwrap();
    let mut writer = FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    writer.write(0, &image(0), None).unwrap();
    fs::write(
        tmp.path().join("gt/000000.json"),
        r#"{"floor_normal":[0,-1,0],"floor_offset_m":1,"distance_m":2,"drill":"x",
            "bbox_xyxy":[1,2,3,4],"grasp_position_m":[0,0,1],"chuck_axis":[1,0,0],
            "visible_fraction":1}"#,
    )
    .unwrap();
    let (_, gt) = FrameDir::open(tmp.path()).unwrap().read(0).unwrap();
    let gt = gt.unwrap();
    assert_eq!(gt.drill.unwrap().bbox_xyxy, [1.0, 2.0, 3.0, 4.0]);
    assert_eq!(Value::Object(gt.params), json!({"distance_m": 2}));
}

#[test]
fn rewriting_a_frame_without_ground_truth_removes_the_old_one() {
    let tmp = tempfile::tempdir().unwrap();
    let mut writer = FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    writer.write(3, &image(1), Some(&truth())).unwrap();
    writer.write(3, &image(2), None).unwrap();
    let (read, gt) = FrameDir::open(tmp.path()).unwrap().read(3).unwrap();
    assert_eq!((read, gt), (image(2), None));
}

#[test]
fn stray_files_are_ignored() {
    let tmp = tempfile::tempdir().unwrap();
    let mut writer = FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    writer.write(1, &image(1), None).unwrap();
    for stray in [
        "rgb/000002.png.tmp",
        "rgb/notes.txt",
        "rgb/0000003.png",
        "depth/000009.png",
    ] {
        fs::write(tmp.path().join(stray), b"junk").unwrap();
    }
    fs::create_dir(tmp.path().join("rgb/sub")).unwrap();
    assert_eq!(FrameDir::open(tmp.path()).unwrap().indices(), [1]);
}

// ---- errors ----

fn assert_names(err: &FrameDirError, path: &str) {
    let message = err.to_string();
    assert!(message.contains(path), "{message:?} should name {path}");
}

fn one_frame_dir() -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    let mut writer = FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    writer.write(0, &image(0), Some(&truth())).unwrap();
    tmp
}

#[test]
fn missing_camera_json_is_an_io_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let err = FrameDir::open(tmp.path()).unwrap_err();
    assert!(
        matches!(&err, FrameDirError::Io { source, .. }
        if source.kind() == std::io::ErrorKind::NotFound),
        "{err:?}"
    );
    assert_names(&err, "camera.json");
}

#[test]
fn bad_camera_json_is_rejected() {
    let tmp = one_frame_dir();
    fs::write(tmp.path().join("camera.json"), r#"{"width": 4}"#).unwrap();
    let err = FrameDir::open(tmp.path()).unwrap_err();
    assert!(matches!(err, FrameDirError::Json { .. }), "{err:?}");
    assert_names(&err, "camera.json");

    let zero_scale = CameraIntrinsics {
        depth_scale_m: 0.0,
        ..intrinsics()
    };
    fs::write(
        tmp.path().join("camera.json"),
        serde_json::to_vec(&zero_scale).unwrap(),
    )
    .unwrap();
    let err = FrameDir::open(tmp.path()).unwrap_err();
    assert!(
        matches!(err, FrameDirError::InvalidIntrinsics { .. }),
        "{err:?}"
    );
    assert_names(&err, "camera.json");

    let empty = tempfile::tempdir().unwrap();
    let err = FrameDirWriter::create(empty.path(), &zero_scale).unwrap_err();
    assert!(
        matches!(err, FrameDirError::InvalidIntrinsics { .. }),
        "{err:?}"
    );
    assert!(!empty.path().join("rgb").exists(), "nothing created");
}

#[test]
fn directory_without_frames_is_empty() {
    let tmp = tempfile::tempdir().unwrap();
    FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    let err = FrameDir::open(tmp.path()).unwrap_err();
    assert!(matches!(err, FrameDirError::Empty { .. }), "{err:?}");
}

#[test]
fn missing_depth_file_is_named() {
    let tmp = one_frame_dir();
    fs::remove_file(tmp.path().join("depth/000000.png")).unwrap();
    let err = FrameDir::open(tmp.path()).unwrap_err();
    assert!(
        matches!(err, FrameDirError::MissingDepth { index: 0, .. }),
        "{err:?}"
    );
    assert_names(&err, "depth/000000.png");
}

#[test]
fn eight_bit_depth_is_rejected() {
    let tmp = one_frame_dir();
    let path = tmp.path().join("depth/000000.png");
    let gray = vec![7u8; (W * H) as usize];
    image::save_buffer(&path, &gray, W, H, image::ExtendedColorType::L8).unwrap();
    let err = FrameDir::open(tmp.path()).unwrap().read(0).unwrap_err();
    assert!(
        matches!(
            err,
            FrameDirError::WrongPixelFormat {
                found: "8-bit grayscale",
                ..
            }
        ),
        "{err:?}"
    );
    assert_names(&err, "depth/000000.png");
    assert!(err.to_string().contains("16-bit grayscale"), "{err}");
}

#[test]
fn rgba_colour_image_is_rejected() {
    let tmp = one_frame_dir();
    let path = tmp.path().join("rgb/000000.png");
    let rgba = vec![7u8; (W * H * 4) as usize];
    image::save_buffer(&path, &rgba, W, H, image::ExtendedColorType::Rgba8).unwrap();
    let err = FrameDir::open(tmp.path()).unwrap().read(0).unwrap_err();
    assert!(
        matches!(err, FrameDirError::WrongPixelFormat { .. }),
        "{err:?}"
    );
    assert_names(&err, "rgb/000000.png");
}

#[test]
fn depth_of_another_size_is_rejected() {
    let tmp = one_frame_dir();
    let path = tmp.path().join("depth/000000.png");
    let depth = vec![7u8; (W * (H + 1) * 2) as usize];
    image::save_buffer(&path, &depth, W, H + 1, image::ExtendedColorType::L16).unwrap();
    let err = FrameDir::open(tmp.path()).unwrap().read(0).unwrap_err();
    assert!(
        matches!(
            err,
            FrameDirError::SizeMismatch { found_width: W, found_height, expected_height: H, .. }
                if found_height == H + 1
        ),
        "{err:?}"
    );
    assert_names(&err, "depth/000000.png");
}

#[test]
fn writing_an_image_of_the_wrong_size_fails_before_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let mut writer = FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    let small = RgbdImage::new(
        W - 1,
        H,
        vec![0; ((W - 1) * H * 3) as usize],
        vec![0; ((W - 1) * H) as usize],
    )
    .unwrap();
    let err = writer.write(0, &small, None).unwrap_err();
    assert!(matches!(err, FrameDirError::SizeMismatch { .. }), "{err:?}");
    assert_names(&err, "rgb/000000.png");

    let mut tampered = image(0);
    tampered.depth.pop();
    let err = writer.write(0, &tampered, None).unwrap_err();
    assert!(
        matches!(
            err,
            FrameDirError::BufferLength {
                buffer: "depth",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(!tmp.path().join("depth/000000.png").exists());
}

#[test]
fn unwritable_ground_truth_fails_before_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let mut writer = FrameDirWriter::create(tmp.path(), &intrinsics()).unwrap();
    let mut clash = truth();
    clash.params.insert("floor_normal".into(), json!(0));
    let err = writer.write(0, &image(0), Some(&clash)).unwrap_err();
    assert!(
        matches!(err, FrameDirError::InvalidGroundTruth { .. }),
        "{err:?}"
    );
    assert_names(&err, "gt/000000.json");
    let mut nan = truth();
    nan.floor_offset_m = f64::NAN;
    assert!(writer.write(0, &image(0), Some(&nan)).is_err());
    assert!(!tmp.path().join("depth/000000.png").exists());
}

#[test]
fn corrupt_files_are_errors_naming_them() {
    let tmp = one_frame_dir();
    let frames = FrameDir::open(tmp.path()).unwrap();

    fs::write(
        tmp.path().join("gt/000000.json"),
        "{\"floor_normal\": [0, 1",
    )
    .unwrap();
    let err = frames.read(0).unwrap_err();
    assert!(matches!(err, FrameDirError::Json { .. }), "{err:?}");
    assert_names(&err, "gt/000000.json");

    let depth = tmp.path().join("depth/000000.png");
    let bytes = fs::read(&depth).unwrap();
    fs::write(&depth, &bytes[..bytes.len() / 2]).unwrap();
    let err = frames.read(0).unwrap_err();
    assert!(matches!(err, FrameDirError::Png { .. }), "{err:?}");
    assert_names(&err, "depth/000000.png");

    fs::write(tmp.path().join("rgb/000000.png"), b"not a png").unwrap();
    let err = frames.read(0).unwrap_err();
    assert!(matches!(err, FrameDirError::Png { .. }), "{err:?}");
    assert_names(&err, "rgb/000000.png");

    let err = frames.read(5).unwrap_err();
    assert!(matches!(err, FrameDirError::Io { .. }), "{err:?}");
    assert_names(&err, "rgb/000005.png");
}
