//! `graspline run --record`: a fifth process writes what the pipeline saw and decided to an
//! MCAP file; it reads back with an independent reader (the `mcap` crate's, through
//! graspline-recording) with every channel's schema and count, and replaying it
//! (`--source mcap:FILE`) gives the recorded poses again, bit for bit.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use graspline_recording::{Recording, topic};
use graspline_tests::harness::{
    bin_dir, model_config, read_poses, shm_leftovers, wait_with_timeout,
};
use serde_json::Value;

fn graspline(instance: &str, root: &Path, cfg: &Path, args: &[&str]) -> std::process::ExitStatus {
    let mut child = Command::new(bin_dir().join("graspline"))
        .arg("run")
        .args(args)
        .args(["--boxes", "model", "--instance", instance])
        .args(["--print-pose-interval-s", "0", "--report-interval-s", "0"])
        .arg("--config")
        .arg(cfg)
        .env("GRASPLINE_IOX2_ROOT", root)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    wait_with_timeout(&mut child, Duration::from_secs(60))
}

/// What a pose must keep through a replay.
fn key(p: &Value) -> String {
    [
        "status",
        "position_m",
        "chuck_axis",
        "confidence",
        "failure_reason",
        "position_error_m",
    ]
    .iter()
    .map(|k| p.get(*k).map_or("-".into(), Value::to_string))
    .collect::<Vec<_>>()
    .join(" ")
}

#[test]
fn a_recording_reads_back_and_replays_to_the_same_poses() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = model_config(tmp.path());
    let mcap = tmp.path().join("run.mcap");
    let (recorded, replayed) = (tmp.path().join("rec.jsonl"), tmp.path().join("rep.jsonl"));
    let frames = 40u64;
    let instance = format!("t-rec-{}", std::process::id());
    let s = graspline(
        &instance,
        tmp.path(),
        &cfg,
        &[
            "--source",
            "sim",
            "--fps",
            "15",
            "--frames",
            &frames.to_string(),
            "--record",
            mcap.to_str().unwrap(),
            "--poses-out",
            recorded.to_str().unwrap(),
        ],
    );
    assert!(s.success(), "graspline run --record: {s}");
    assert!(shm_leftovers(&instance).is_empty());

    let rec = Recording::open(&mcap).unwrap();
    let ch = rec.channels().unwrap();
    let count = |t: &str| ch.get(t).map_or(0, |c| c.messages);
    let schema = |t: &str| ch.get(t).map_or("", |c| c.schema.as_str()).to_string();
    let n = count(topic::FRAME);
    // At 15 fps nothing should be lost; allow a busy machine one frame.
    assert!(n + 1 >= frames, "{n} frames recorded of {frames}");
    assert_eq!(count(topic::COLOR), n);
    assert_eq!(count(topic::DEPTH), n);
    assert_eq!(count(topic::CALIBRATION), 1);
    let poses = count(topic::POSE);
    assert!(poses + 1 >= frames, "{poses} poses recorded");
    assert_eq!(count(topic::STAGE_TIMES), poses);
    assert_eq!(count(topic::ANNOTATIONS), poses);
    assert!(count(topic::DETECTIONS) + 1 >= frames);
    for (t, s) in [
        (topic::COLOR, "foxglove.RawImage"),
        (topic::DEPTH, "foxglove.RawImage"),
        (topic::CALIBRATION, "foxglove.CameraCalibration"),
        (topic::ANNOTATIONS, "foxglove.ImageAnnotations"),
        (topic::TF, "foxglove.FrameTransform"),
        (topic::GRASP, "foxglove.PoseInFrame"),
        (topic::GRASP_BASE, "foxglove.PoseInFrame"),
        (topic::FRAME, "graspline.Frame"),
        (topic::DETECTIONS, "graspline.Detections"),
        (topic::POSE, "graspline.Pose"),
        (topic::STAGE_TIMES, "graspline.StageTimes"),
    ] {
        assert_eq!(schema(t), s, "{t}");
    }
    let ok = rec
        .poses()
        .unwrap()
        .iter()
        .filter(|p| p.status == "ok")
        .count() as u64;
    assert_eq!(count(topic::GRASP), ok);

    let instance = format!("t-rep-{}", std::process::id());
    let mcap_source = format!("mcap:{}", mcap.display());
    let s = graspline(
        &instance,
        tmp.path(),
        &cfg,
        &[
            "--source",
            &mcap_source,
            "--poses-out",
            replayed.to_str().unwrap(),
        ],
    );
    assert!(s.success(), "graspline run --source mcap: {s}");
    assert!(shm_leftovers(&instance).is_empty());
    let (a, b) = (read_poses(&recorded), read_poses(&replayed));
    assert!(
        b.len() as u64 + 2 >= n,
        "{} poses replayed of {n} frames",
        b.len()
    );
    // Every replayed pose is one of the recorded ones, field for field (frame ids and times
    // are the replay's own).
    let recorded_keys: std::collections::HashSet<String> = a.iter().map(key).collect();
    let missing: Vec<String> = b
        .iter()
        .map(key)
        .filter(|k| !recorded_keys.contains(k))
        .collect();
    assert!(
        missing.is_empty(),
        "replayed poses not recorded: {missing:?}"
    );
    assert!(b.iter().filter(|p| p["status"] == "ok").count() as u64 + 2 >= ok);
}

/// The black box (`--record-ring-s S --record-on-refusal`): frames stay in memory and reach
/// the file only around a refused pose. Drill-free frames give nothing but refusals
/// (`no_detection`), so their seconds are written; the counts say how many.
#[test]
fn the_black_box_writes_the_seconds_before_a_refusal() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = model_config(tmp.path());
    let frames_dir = tmp.path().join("empty");
    let s = Command::new(bin_dir().join("graspline"))
        .args([
            "sim",
            "--scenario",
            "random",
            "--seed",
            "3",
            "--count",
            "12",
            "--drill-free",
            "1",
        ])
        .arg("--out")
        .arg(&frames_dir)
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(s.success());
    let mcap = tmp.path().join("bb.mcap");
    let instance = format!("t-bb-{}", std::process::id());
    let source = format!("dir:{}", frames_dir.display());
    let s = graspline(
        &instance,
        tmp.path(),
        &cfg,
        &[
            "--source",
            &source,
            "--fps",
            "15",
            "--frames",
            "24",
            "--record",
            mcap.to_str().unwrap(),
            "--record-ring-s",
            "0.5",
            "--record-on-refusal",
        ],
    );
    assert!(s.success(), "graspline run --record-ring-s: {s}");
    assert!(shm_leftovers(&instance).is_empty());
    let rec = Recording::open(&mcap).unwrap();
    let poses = rec.poses().unwrap();
    assert!(!poses.is_empty(), "refusals were written");
    assert!(
        poses.iter().all(|p| p.status != "ok"),
        "only refusals in a drill-free scene"
    );
    let frames = rec.channels().unwrap()[topic::FRAME].messages;
    assert!(frames > 0, "the frames before each refusal were written");
}

/// `graspline run --view`: while the pipeline runs, a plain Foxglove WebSocket client (the
/// protocol Foxglove Studio speaks) sees the recording's channels and receives the poses it
/// subscribes to, live, without any file.
#[test]
fn a_live_view_serves_the_poses_to_a_foxglove_client() {
    use tungstenite::client::IntoClientRequest;
    use tungstenite::{Message, WebSocket};

    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-view-{}", std::process::id());
    // A free port now; the recorder binds it a moment later.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let mut child = Command::new(bin_dir().join("graspline"))
        .args(["run", "--source", "sim", "--fps", "15", "--frames", "120"])
        .args([
            "--boxes",
            "oracle",
            "--instance",
            &instance,
            "--view",
            &addr,
        ])
        .args(["--print-pose-interval-s", "0", "--report-interval-s", "0"])
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let connect = || -> Option<WebSocket<std::net::TcpStream>> {
        let stream = std::net::TcpStream::connect(&addr).ok()?;
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let mut req = format!("ws://{addr}").into_client_request().unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        tungstenite::client(req, stream).ok().map(|(ws, _)| ws)
    };
    let t0 = std::time::Instant::now();
    let mut ws = loop {
        if let Some(ws) = connect() {
            break ws;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no live view on {addr}"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut pose_channel = None;
    while pose_channel.is_none() {
        let Message::Text(t) = ws.read().expect("advertisements") else {
            continue;
        };
        let v: Value = serde_json::from_str(&t).unwrap();
        if v["op"] == "advertise" {
            pose_channel = v["channels"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["topic"] == topic::POSE)
                .map(|c| c["id"].clone());
        }
    }
    let sub = serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": pose_channel}]});
    ws.send(Message::Text(sub.to_string().into())).unwrap();
    let mut frames = Vec::new();
    while frames.len() < 5 {
        if let Message::Binary(b) = ws.read().expect("poses while the pipeline runs") {
            assert_eq!(b[0], 1, "message data");
            let rec: Value = serde_json::from_slice(&b[13..]).unwrap();
            frames.push(rec["frame_id"].as_u64().unwrap());
        }
    }
    assert!(frames.windows(2).all(|w| w[0] < w[1]), "{frames:?}");
    drop(ws);
    let status = wait_with_timeout(&mut child, Duration::from_secs(40));
    assert!(status.success(), "graspline run --view: {status}");
    assert!(shm_leftovers(&instance).is_empty());
}
