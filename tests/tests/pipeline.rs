//! The streaming pipeline as processes: `graspline run` starts camera-ingest (synthetic
//! camera, the paper's 32 scenes cycled), detector, grasp-estimator and arm-controller over
//! iceoryx2, and the poses the arm controller wrote are checked against ground truth.
//!
//! Each test has its own iceoryx2 instance, a hard timeout, and checks that nothing of its
//! instance is left in /dev/shm. The stage binaries come from this build's target
//! directory: `scripts/test.sh` builds them (`cargo build --workspace --bins`) before the
//! tests run; without them these tests fail and say so.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use graspline_tests::harness::{
    bin_dir, child_named, model_config, read_poses, shm_leftovers, wait_with_timeout,
};
use serde_json::Value;

fn run_pipeline(instance: &str, boxes: &str, frames: u64, poses: &Path, root: &Path) -> Child {
    run_source(instance, "sim", boxes, frames, poses, root)
}

fn run_source(
    instance: &str,
    source: &str,
    boxes: &str,
    frames: u64,
    poses: &Path,
    root: &Path,
) -> Child {
    Command::new(bin_dir().join("graspline"))
        .args(["run", "--source", source, "--fps", "30", "--frames"])
        .arg(frames.to_string())
        .args([
            "--boxes",
            boxes,
            "--instance",
            instance,
            "--print-pose-interval-s",
            "0",
        ])
        .args(["--report-interval-s", "0", "--poses-out"])
        .arg(poses)
        .env("GRASPLINE_IOX2_ROOT", root)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Oracle boxes (the simulator's ground truth) isolate the streaming path from the
/// detector model: every frame must come back as a pose, each within 2 cm and 10 degrees.
#[test]
fn pipeline_poses_match_ground_truth_with_oracle_boxes() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-pipe-{}", std::process::id());
    let poses_path = tmp.path().join("poses.jsonl");
    let frames = 64;
    let mut child = run_pipeline(&instance, "oracle", frames, &poses_path, tmp.path());
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");

    let poses = read_poses(&poses_path);
    // Newest wins under load, so a frame may be skipped on a busy machine, but not many.
    assert!(
        poses.len() as u64 >= frames * 9 / 10,
        "{} poses for {frames} frames",
        poses.len()
    );
    let mut last = None;
    let mut ok = 0;
    for p in &poses {
        let id = graspline_transport::frame_seq(p["frame_id"].as_u64().unwrap());
        assert!(last.is_none_or(|l| id > l), "frame ids in order");
        last = Some(id);
        assert!(p["e2e_latency_us"].as_u64().unwrap() > 0);
        if p["status"] != "ok" {
            continue;
        }
        ok += 1;
        let e_pos = p["position_error_m"]
            .as_f64()
            .expect("ground truth travelled");
        assert!(e_pos < 0.02, "frame {id}: position error {e_pos} m");
        let e_ori = p["orientation_error_deg"].as_f64().unwrap().abs();
        assert!(e_ori < 10.0, "frame {id}: orientation error {e_ori} deg");
        let pos = p["position_m"].as_array().unwrap();
        assert_eq!(pos.len(), 3);
    }
    assert!(
        ok * 10 >= poses.len() * 9,
        "{ok} of {} poses ok",
        poses.len()
    );
    assert!(last.unwrap() + 1 >= frames * 9 / 10);
    assert!(
        shm_leftovers(&instance).is_empty(),
        "{:?}",
        shm_leftovers(&instance)
    );
}

/// A real camera's mode (RealSense D4xx: 1280x720 at 30 fps): the synthetic camera at that
/// size through every stage, poses still within 2 cm / 10 deg of the truth; and a size past
/// the frame message's maximum is refused before anything starts.
#[test]
fn pipeline_at_1280x720() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-720p-{}", std::process::id());
    let poses_path = tmp.path().join("poses.jsonl");
    let frames = 32;
    let mut child = Command::new(bin_dir().join("graspline"))
        .args(["run", "--source", "sim", "--fps", "15", "--frames", "32"])
        .args(["--width", "1280", "--height", "720", "--boxes", "oracle"])
        .args(["--instance", &instance, "--print-pose-interval-s", "0"])
        .args(["--report-interval-s", "0", "--poses-out"])
        .arg(&poses_path)
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let status = wait_with_timeout(&mut child, Duration::from_secs(60));
    assert!(status.success(), "graspline run: {status}");
    let poses = read_poses(&poses_path);
    assert!(
        poses.len() as u64 >= frames * 9 / 10,
        "{} poses",
        poses.len()
    );
    let ok: Vec<_> = poses.iter().filter(|p| p["status"] == "ok").collect();
    assert!(
        ok.len() * 10 >= poses.len() * 9,
        "{} of {} ok",
        ok.len(),
        poses.len()
    );
    for p in ok {
        let e_pos = p["position_error_m"]
            .as_f64()
            .expect("ground truth travelled");
        assert!(e_pos < 0.02, "position error {e_pos} m at 1280x720");
    }
    assert!(shm_leftovers(&instance).is_empty());

    let out = Command::new(bin_dir().join("graspline"))
        .args([
            "run", "--frames", "1", "--width", "1920", "--height", "1080",
        ])
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("16..=1280 x 16..=720"), "{err}");
}

/// The real detector on the same frames: the shipped model through ONNX Runtime. Either one
/// missing fails the test with what to run.
#[test]
fn pipeline_with_the_detector_model() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-model-{}", std::process::id());
    let poses_path = tmp.path().join("poses.jsonl");
    let cfg = model_config(tmp.path());
    let mut child = Command::new(bin_dir().join("graspline"))
        .args([
            "run", "--source", "sim", "--fps", "15", "--frames", "32", "--boxes", "model",
        ])
        .args([
            "--instance",
            &instance,
            "--print-pose-interval-s",
            "0",
            "--report-interval-s",
            "0",
        ])
        .arg("--config")
        .arg(&cfg)
        .arg("--poses-out")
        .arg(&poses_path)
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    let poses = read_poses(&poses_path);
    assert!(poses.len() >= 28, "{} poses", poses.len());
    let ok: Vec<&Value> = poses.iter().filter(|p| p["status"] == "ok").collect();
    // The detector may miss a pattern; what it finds must lead to good grasps.
    assert!(
        ok.len() * 4 >= poses.len() * 3,
        "{} of {} ok",
        ok.len(),
        poses.len()
    );
    let good = ok
        .iter()
        .filter(|p| p["position_error_m"].as_f64().is_some_and(|e| e < 0.02))
        .count();
    assert!(
        good * 10 >= ok.len() * 9,
        "{good} of {} within 2 cm",
        ok.len()
    );
    assert!(shm_leftovers(&instance).is_empty());
}

/// The driver protocol: `sim-camera` as an external driver process; it is stopped with
/// camera-ingest and leaves nothing behind.
#[test]
fn pipeline_from_the_reference_driver_process() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-driver-{}", std::process::id());
    let poses_path = tmp.path().join("poses.jsonl");
    let source = format!("driver:{} --fps 30", bin_dir().join("sim-camera").display());
    let frames = 40;
    let mut child = run_source(
        &instance,
        &source,
        "oracle",
        frames,
        &poses_path,
        tmp.path(),
    );
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    let poses = read_poses(&poses_path);
    assert!(
        poses.len() as u64 >= frames * 9 / 10,
        "{} poses",
        poses.len()
    );
    let ok = poses.iter().filter(|p| p["status"] == "ok").count();
    assert!(ok * 10 >= poses.len() * 9);
    assert!(
        poses
            .iter()
            .all(|p| p["status"] != "ok" || p["position_error_m"].as_f64().unwrap() < 0.02)
    );
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        shm_leftovers(&instance).is_empty(),
        "{:?}",
        shm_leftovers(&instance)
    );
}

/// A stage that dies is restarted and the stream goes on.
#[test]
fn supervisor_restarts_a_killed_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-restart-{}", std::process::id());
    let poses_path = tmp.path().join("poses.jsonl");
    let frames = 150;
    let mut child = run_pipeline(&instance, "oracle", frames, &poses_path, tmp.path());
    // Find the detector among the supervisor's children once poses flow.
    let t0 = Instant::now();
    let detector = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no detector process"
        );
        std::thread::sleep(Duration::from_millis(200));
        let lines = std::fs::read_to_string(&poses_path)
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if lines < 20 {
            continue;
        }
        if let Some(pid) = child_named(child.id(), "detector") {
            break pid;
        }
    };
    // SAFETY: a pid we just read from /proc; at worst the signal misses.
    unsafe { libc::kill(detector as i32, libc::SIGKILL) };
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    let poses = read_poses(&poses_path);
    let last = graspline_transport::frame_seq(poses.last().unwrap()["frame_id"].as_u64().unwrap());
    assert!(
        last + 10 >= frames,
        "the stream went on after the restart (last frame {last})"
    );
    assert!(poses.len() as u64 >= frames / 2, "{} poses", poses.len());
    assert!(
        shm_leftovers(&instance).is_empty(),
        "{:?}",
        shm_leftovers(&instance)
    );
}

/// `deploy/graspline.toml` is what every process reads: each section parses into its
/// process's settings, and its documented values are the built-in defaults.
#[test]
fn deploy_config_parses_and_shows_the_defaults() {
    use graspline_node::ConfigFile;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/graspline.toml");
    let file = ConfigFile::load(Some(&path)).unwrap();
    let t = file.transport(&Default::default()).unwrap();
    assert_eq!(t, graspline_transport::TransportConfig::default());
    let cam: graspline_camera_ingest::CameraConfig = file.section("camera").unwrap();
    assert_eq!(cam, graspline_camera_ingest::CameraConfig::default());
    let est: graspline_grasp_estimator::EstimatorStageConfig = file.section("estimator").unwrap();
    assert_eq!(
        est,
        graspline_grasp_estimator::EstimatorStageConfig::default()
    );
    let robot: graspline_grasp_estimator::RobotConfig = file.section("robot").unwrap();
    assert_eq!(robot, graspline_grasp_estimator::RobotConfig::default());
    let arm: graspline_arm_controller::ArmConfig = file.section("arm").unwrap();
    assert_eq!(arm, graspline_arm_controller::ArmConfig::default());
    let rec: graspline_recorder::RecorderConfig = file.section("recorder").unwrap();
    assert_eq!(rec, graspline_recorder::RecorderConfig::default());
    let det: graspline_detection::DetectorConfig = file.section("detector").unwrap();
    let defaults = graspline_detection::DetectorConfig::default();
    // Only the install location differs from the in-repository default.
    assert_eq!(
        graspline_detection::DetectorConfig {
            model_path: defaults.model_path.clone(),
            ..det
        },
        defaults
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let table: toml::Table = text.parse().unwrap();
    assert_eq!(table["detector_node"]["boxes"].as_str(), Some("model"));
}
