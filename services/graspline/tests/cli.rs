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
    assert!(p[1]["truth"].is_null());
    assert_eq!(
        p[0]["truth"]["grasp_position_m"].as_array().unwrap().len(),
        3
    );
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
    // The summary counts the poses whose confidence a rule capped, each of which names it.
    let named = p
        .as_array()
        .unwrap()
        .iter()
        .filter(|q| q["estimate"]["capped"].is_string())
        .count() as u64;
    let counted: u64 = s["capped"]
        .as_object()
        .unwrap()
        .values()
        .map(|n| n.as_u64().unwrap())
        .sum();
    assert_eq!(named, counted, "{}", s["capped"]);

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

/// `graspline inspect` on two simulated frames with their labelled boxes: an overlay per
/// frame, the box's points as a PLY, and a summary with a pose or a refusal per frame.
#[test]
fn inspect_writes_overlays_point_clouds_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    sim(&["--scenario", "random", "--count", "2"], &frames);
    let out_dir = dir.path().join("inspect");
    let out = graspline()
        .args(["inspect", "--boxes", "oracle", "--frames"])
        .arg(&frames)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let input = FrameDir::open(&frames).unwrap();
    for i in 0..2 {
        let (image, _) = input.read(i).unwrap();
        let png = image::open(out_dir.join(format!("{i:06}.png")))
            .unwrap()
            .to_rgb8();
        assert_eq!((png.width(), png.height()), (image.width, image.height));
        let changed = png
            .as_raw()
            .chunks(3)
            .zip(image.rgb.chunks(3))
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed > 500, "frame {i}: {changed} pixels drawn");

        let ply = std::fs::read_to_string(out_dir.join(format!("{i:06}.ply"))).unwrap();
        let (header, body) = ply.split_once("end_header\n").expect("a PLY header");
        assert!(header.starts_with("ply\nformat ascii 1.0\n"), "{header}");
        let declared: usize = header
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .expect("a vertex count")
            .parse()
            .unwrap();
        let rows: Vec<&str> = body.lines().collect();
        assert_eq!(rows.len(), declared, "frame {i}");
        assert!(declared > 100, "frame {i}: {declared} points");
        for row in &rows {
            let fields: Vec<&str> = row.split(' ').collect();
            assert_eq!(fields.len(), 7, "{row}");
            let z: f32 = fields[2].parse().unwrap();
            assert!(z > 0.0, "{row}");
            let role: u8 = fields[6].parse().unwrap();
            assert!(role < 6, "{row}");
        }
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("summary.json")).unwrap()).unwrap();
    let frames_out = summary["frames"].as_array().unwrap();
    assert_eq!(frames_out.len(), 2);
    for f in frames_out {
        let run = &f["runs"][0];
        assert_eq!(run["boxes"], "oracle");
        assert_eq!(run["box_iou"], 1.0);
        let posed = run["estimate"]["position_m"].is_array();
        let refused = run["refusal"]["code"].is_string();
        assert!(posed != refused, "{run}");
        if posed {
            assert!(run["errors"]["position_error_m"].is_number(), "{run}");
        }
    }
}

#[test]
fn inspect_of_a_missing_directory_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-frames");
    let out = graspline()
        .args(["inspect", "--boxes", "oracle", "--frames"])
        .arg(&missing)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("no-such-frames") && stderr.contains("does not exist"),
        "stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    assert!(!dir.path().join("out").exists());
}
