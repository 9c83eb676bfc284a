//! The `graspline` command as a user runs it.

use std::process::Command;

use graspline_framedir::FrameDir;

fn graspline() -> Command {
    Command::new(env!("CARGO_BIN_EXE_graspline"))
}

/// `graspline sim ARGS --out OUT`, which must succeed.
fn sim(args: &[&str], out: &std::path::Path) {
    let status = graspline()
        .arg("sim")
        .args(args)
        .arg("--out")
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success(), "graspline sim {args:?}");
}

#[test]
fn sim_writes_a_frame_directory_with_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frames");
    sim(
        &["--scenario", "random", "--seed", "4", "--count", "3"],
        &out,
    );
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
    sim(&["--scenario", "paper", "--drill", "b"], dir.path());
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

/// A recorded frame may be labelled with its drill's box only: eval then scores it on posed /
/// refused and reports no pose error for it.
#[test]
fn eval_scores_box_only_frames_on_posed_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    sim(
        &["--scenario", "paper", "--drill", "a", "--count", "3"],
        &frames,
    );
    // Frame 1 loses its grasp truth.
    let gt_path = frames.join("gt/000001.json");
    let mut gt: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&gt_path).unwrap()).unwrap();
    let obj = gt.as_object_mut().unwrap();
    obj.remove("grasp_position_m").unwrap();
    obj.remove("chuck_axis").unwrap();
    std::fs::write(&gt_path, serde_json::to_vec_pretty(&gt).unwrap()).unwrap();

    let json = dir.path().join("eval.json");
    let out = graspline()
        .args(["eval", "--boxes", "oracle", "--frames"])
        .arg(&frames)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("2 of 3 frames have grasp truth"),
        "{stdout}"
    );
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let p = &report["patterns"];
    assert_eq!(p[1]["has_grasp_truth"], false);
    assert!(p[1]["position_error_m"].is_null());
    assert_eq!(p[1]["box_iou"], 1.0);
    assert_eq!(p[0]["has_grasp_truth"], true);
    let s = &report["summary"];
    assert_eq!(s["with_grasp_truth"], 2);
    assert_eq!(
        s["posed"].as_u64().unwrap() + s["refused"].as_u64().unwrap(),
        3
    );
    // The paper's drill A at these distances is posed with its true box.
    assert_eq!(p[1]["estimated"], true, "{stdout}");

    // One grasp key without the other is a labelling mistake, not a box-only frame.
    let obj = gt.as_object_mut().unwrap();
    obj.insert("chuck_axis".into(), serde_json::json!([1.0, 0.0, 0.0]));
    std::fs::write(&gt_path, serde_json::to_vec_pretty(&gt).unwrap()).unwrap();
    let out = graspline()
        .args(["eval", "--boxes", "oracle", "--frames"])
        .arg(&frames)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("without"), "{stderr}");
}
