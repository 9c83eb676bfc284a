//! The `graspline` command as a user runs it.

use std::process::Command;

use graspline_framedir::FrameDir;

fn graspline() -> Command {
    Command::new(env!("CARGO_BIN_EXE_graspline"))
}

#[test]
fn sim_writes_a_frame_directory_with_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    let status = graspline()
        .args([
            "sim",
            "--scenario",
            "random",
            "--seed",
            "4",
            "--count",
            "3",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let frames = FrameDir::open(&out).unwrap();
    assert_eq!(frames.indices(), &[0, 1, 2]);
    let (_, gt) = frames.read(2).unwrap();
    let gt = gt.expect("sim writes ground truth");
    assert_eq!(gt.params["scenario"], "random");
    assert_eq!(gt.params["noise"], "structured-light");
}

#[test]
fn sim_paper_scenario_for_one_drill_has_sixteen_patterns() {
    let dir = tempfile::tempdir().unwrap();
    let status = graspline()
        .args(["sim", "--scenario", "paper", "--drill", "b", "--out"])
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(status.success());
    let frames = FrameDir::open(dir.path()).unwrap();
    assert_eq!(frames.len(), 16);
    let (_, gt) = frames.read(0).unwrap();
    assert_eq!(gt.unwrap().drill.unwrap().name, "b");
}

#[test]
fn a_missing_drill_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = graspline()
        .args(["sim", "--drill", "/nonexistent/drill.toml", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("/nonexistent/drill.toml"),
        "stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
}

#[test]
fn preview_writes_a_png() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sheet.png");
    let status = graspline()
        .args(["sim", "--preview"])
        .arg(&path)
        .status()
        .unwrap();
    assert!(status.success());
    let img = image::open(&path).unwrap();
    assert!(img.width() > 600 && img.height() > 200);
}
