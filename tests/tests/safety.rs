//! What an adversarial integrator tried against the pipeline, as tests: each one got a
//! stale, non-finite or foreign pose through, or took a stage down, before the safety gate,
//! the validation at the door, one writer per stream and signal-proof stages.
//!
//! Each test runs its own instance with a hard deadline and checks /dev/shm afterwards.

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use graspline_tests::harness::{
    bin_dir, child_named, read_poses, remove_management_segment, shm_leftovers, wait_with_timeout,
};
use serde_json::Value;

fn graspline_run(instance: &str, root: &Path, poses: &Path, extra: &[&str]) -> Command {
    let boxes = if extra.contains(&"--boxes") {
        &[][..]
    } else {
        &["--boxes", "oracle"][..]
    };
    let mut c = Command::new(bin_dir().join("graspline"));
    c.args(["run", "--instance", instance])
        .args(boxes)
        .args(["--print-pose-interval-s", "0", "--report-interval-s", "0"])
        .arg("--poses-out")
        .arg(poses)
        .args(extra)
        .env("GRASPLINE_IOX2_ROOT", root)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null());
    c
}

/// A pipeline of its own instance (`tag-<pid>`) under a scratch root, once `n` poses arrived:
/// the scratch directory (keep it alive), the instance, the poses file, the supervisor.
fn start_flowing(
    tag: &str,
    extra: &[&str],
    n: usize,
) -> (tempfile::TempDir, String, std::path::PathBuf, Child) {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("{tag}-{}", std::process::id());
    let poses = tmp.path().join("poses.jsonl");
    let child = graspline_run(&instance, tmp.path(), &poses, extra)
        .spawn()
        .unwrap();
    wait_for_poses(&poses, n, Duration::from_secs(30));
    (tmp, instance, poses, child)
}

/// Waits until the poses file has `n` lines.
fn wait_for_poses(path: &Path, n: usize, deadline: Duration) {
    let t0 = Instant::now();
    while std::fs::read_to_string(path).map_or(0, |s| s.lines().count()) < n {
        assert!(
            t0.elapsed() < deadline,
            "fewer than {n} poses after {deadline:?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn seq(p: &Value) -> u64 {
    graspline_transport::frame_seq(p["frame_id"].as_u64().unwrap())
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: a pid of our own pipeline read from /proc; at worst the signal misses.
    unsafe { libc::kill(pid as i32, sig) };
}

fn stop_with_sigint(child: &mut Child) -> std::process::ExitStatus {
    signal(child.id(), libc::SIGINT);
    wait_with_timeout(child, Duration::from_secs(20))
}

/// SIGSTOP then SIGCONT (what a debugger or strace attaching does) used to end the detector,
/// the grasp estimator and the arm controller with status 0.
#[test]
fn a_stopped_and_continued_stage_keeps_running() {
    let frames = 150;
    let (_tmp, instance, poses, mut child) = start_flowing("t-cont", &["--frames", "150"], 30);
    let stages = ["detector", "grasp-estimator", "arm-controller"];
    let pids: Vec<u32> = stages
        .iter()
        .map(|s| child_named(child.id(), s).unwrap_or_else(|| panic!("no {s}")))
        .collect();
    for &pid in &pids {
        signal(pid, libc::SIGSTOP);
    }
    std::thread::sleep(Duration::from_millis(700));
    for &pid in &pids {
        signal(pid, libc::SIGCONT);
    }
    std::thread::sleep(Duration::from_millis(500));
    for (s, &pid) in stages.iter().zip(&pids) {
        assert_eq!(
            child_named(child.id(), s),
            Some(pid),
            "{s} exited after SIGCONT (and was restarted)"
        );
    }
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    let p = read_poses(&poses);
    let last = seq(p.last().unwrap());
    assert!(last + 10 >= frames, "the stream stopped at frame {last}");
    assert!(shm_leftovers(&instance).is_empty());
}

/// A driver stamping CLOCK_REALTIME made every pose look 0 ms old: frames 1 s old were
/// forwarded. Now camera-ingest refuses its frames and the gate would refuse their poses.
#[test]
fn a_driver_on_another_clock_gets_no_pose_forwarded() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-clock-{}", std::process::id());
    let poses = tmp.path().join("poses.jsonl");
    let source = format!(
        "driver:{} --capture-clock realtime",
        bin_dir().join("sim-camera").display()
    );
    let mut child = graspline_run(&instance, tmp.path(), &poses, &["--source", &source])
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(8));
    let status = stop_with_sigint(&mut child);
    assert!(status.success(), "graspline run: {status}");
    let p = read_poses(&poses);
    let forwarded = p.iter().filter(|p| p["forwarded"] == true).count();
    assert_eq!(
        forwarded, 0,
        "{forwarded} poses from another clock forwarded"
    );
    std::thread::sleep(Duration::from_millis(300));
    assert!(shm_leftovers(&instance).is_empty());

    // And it is because the frames were refused for their clock, not because none came.
    let cfg = tmp.path().join("graspline.toml");
    std::fs::write(&cfg, "[camera]\nwait_for_subscribers_s = 0.0\n").unwrap();
    let stats = tmp.path().join("ingest.json");
    let mut ingest = Command::new(bin_dir().join("camera-ingest"))
        .args([
            "--instance",
            &format!("{instance}-alone"),
            "--source",
            &source,
        ])
        .arg("--config")
        .arg(&cfg)
        .arg("--stats-out")
        .arg(&stats)
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("RUST_LOG", "error")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(5));
    signal(ingest.id(), libc::SIGTERM);
    let status = wait_with_timeout(&mut ingest, Duration::from_secs(10));
    assert!(status.success(), "camera-ingest: {status}");
    let s: Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert!(s["bad_capture_time"].as_u64().unwrap() > 10, "{s}");
    assert_eq!(s["frames_sent"], 0, "{s}");
    remove_management_segment(&format!("{instance}-alone"));
}

fn run_with_config(instance: &str, root: &Path, toml: &str) -> Output {
    let cfg = root.join("graspline.toml");
    std::fs::write(&cfg, toml).unwrap();
    let poses = root.join("poses.jsonl");
    let mut c = graspline_run(instance, root, &poses, &["--frames", "10"]);
    c.arg("--config").arg(&cfg).stderr(Stdio::piped());
    let child = c.spawn().unwrap();
    let t0 = Instant::now();
    let out = child.wait_with_output().unwrap();
    assert!(
        t0.elapsed() < Duration::from_secs(20),
        "took {:?}",
        t0.elapsed()
    );
    out
}

/// NaN or zero extrinsics, a principal point outside the image, a NaN age limit, a typo'd
/// section and a NaN frame rate each got through to the arm or crashed a stage. Now the whole
/// configuration is checked before any stage starts, and every problem is named at once.
#[test]
fn a_bad_configuration_is_refused_before_any_stage_starts() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-cfg-{}", std::process::id());
    let out = run_with_config(
        &instance,
        tmp.path(),
        r#"
[camera]
fps = nan
[camera.intrinsics]
width = 640
height = 480
fx = 525.0
fy = 525.0
cx = 3195.0
cy = 239.5
depth_scale_m = 0.001
[robot]
base_from_camera = { translation_m = [0.0, nan, 0.22], rotation_xyzw = [0.0, 0.0, 0.0, 0.0] }
[arm]
max_pose_age_ms = nan
"#,
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    for what in [
        "nothing was started",
        "fps = NaN",
        "cx = 3195",
        "rotation_xyzw",
        "translation_m",
        "max_pose_age_ms",
    ] {
        assert!(err.contains(what), "{what:?} not in:\n{err}");
    }
    assert!(shm_leftovers(&instance).is_empty());

    let refused = |toml: &str, what: &str| {
        let out = run_with_config(&instance, tmp.path(), toml);
        assert!(!out.status.success(), "accepted:\n{toml}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(what), "{what:?} not in:\n{err}");
    };
    refused("[camra]\nfps = 30.0\n", "unknown section(s) [camra]");
    // The synthetic camera's own section is checked too, through camera-ingest.
    refused(
        "[sim_camera]\nframes = 0\n",
        "sim-camera: [sim_camera] frames = 0",
    );
    refused("[detector]\nscore_threshold = 2.0\n", "score_threshold = 2");
    refused(
        "[estimator.perception.robust]\nplane_tol_m = nan\nmerge_gap = 0.1\n",
        "merge_gap",
    );
    refused(
        "[estimator.perception.robust]\nplane_tol_m = nan\n",
        "perception.robust.plane_tol_m = NaN",
    );

    // The command line gets the same checks: `--fps=-5` failed inside camera-ingest.
    for fps in ["-5", "nan", "0"] {
        let out = Command::new(bin_dir().join("graspline"))
            .args(["run", &format!("--fps={fps}"), "--frames", "10"])
            .args(["--instance", &instance])
            .output()
            .unwrap();
        assert!(!out.status.success(), "--fps={fps} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("frames per second in (0, 1000]"), "{err}");
        assert!(!err.contains("camera-ingest"), "refused by a stage: {err}");
    }
    assert!(shm_leftovers(&instance).is_empty());
}

/// A second camera-ingest on a live instance was accepted: poses of two cameras were mixed,
/// with colliding frame ids. Now it is refused, and the ids of the pipeline stay one stream.
#[test]
fn a_second_camera_on_a_live_instance_is_refused() {
    let (tmp, instance, poses, mut child) = start_flowing("t-dup", &["--frames", "150"], 20);
    let second = Command::new(bin_dir().join("camera-ingest"))
        .args(["--instance", &instance, "--source", "sim", "--frames", "50"])
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(!second.status.success(), "a second camera-ingest ran");
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("already has its 1 reader"), "{err}");
    // A second camera of another kind (a frame directory): the frame stream admits one writer.
    let dir = tmp.path().join("frames");
    let sim = Command::new(bin_dir().join("graspline"))
        .args(["sim", "--scenario", "paper", "--count", "2", "--out"])
        .arg(&dir)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(sim.success());
    let third = Command::new(bin_dir().join("camera-ingest"))
        .args(["--instance", &instance, "--frames", "50", "--source"])
        .arg(format!("dir:{}", dir.display()))
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(
        !third.status.success(),
        "a frame-directory camera-ingest ran"
    );
    let err = String::from_utf8_lossy(&third.stderr);
    assert!(err.contains("already has its writer"), "{err}");
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    let p = read_poses(&poses);
    let ids: Vec<u64> = p.iter().map(|p| p["frame_id"].as_u64().unwrap()).collect();
    assert!(
        ids.windows(2).all(|w| w[1] > w[0]),
        "frame ids not one stream"
    );
    let epochs: std::collections::BTreeSet<u64> = ids
        .iter()
        .map(|&i| graspline_transport::frame_epoch(i))
        .collect();
    assert_eq!(epochs.len(), 1, "poses from two cameras");
    assert!(shm_leftovers(&instance).is_empty());
}

/// A restarted arm controller truncated the poses file (frames 0-260 erased in one run).
#[test]
fn the_poses_file_survives_an_arm_controller_restart() {
    let (_tmp, instance, poses, mut child) = start_flowing("t-log", &["--frames", "150"], 30);
    let arm = child_named(child.id(), "arm-controller").expect("arm-controller");
    signal(arm, libc::SIGKILL);
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    let p = read_poses(&poses);
    assert!(
        seq(&p[0]) < 10,
        "the file lost its start (first frame {})",
        seq(&p[0])
    );
    assert!(
        seq(p.last().unwrap()) + 10 >= 150,
        "no poses after the restart"
    );
    assert!(p.len() >= 100, "{} poses", p.len());
    assert!(shm_leftovers(&instance).is_empty());
}

/// Processes named `name` that belong to `instance` (by their environment).
fn processes_of(instance: &str, name: &str) -> Vec<u32> {
    let needle = format!("GRASPLINE_INSTANCE={instance}");
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let comm = std::fs::read_to_string(format!("/proc/{pid}/comm")).unwrap_or_default();
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        let env = String::from_utf8_lossy(&env);
        if comm.trim() == name && env.split('\0').any(|v| v == needle) {
            out.push(pid);
        }
    }
    out
}

/// A driver started through a wrapper was orphaned when camera-ingest was killed, and kept
/// running (with a real camera it would keep holding the device).
#[test]
fn a_driver_behind_a_wrapper_does_not_outlive_camera_ingest() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-orph-{}", std::process::id());
    let poses = tmp.path().join("poses.jsonl");
    let source = format!(
        "driver:sh -c '{} --fps 30 & wait'",
        bin_dir().join("sim-camera").display()
    );
    // A wrapped driver is not known to be the simulator: the model's boxes, not the oracle.
    let mut child = graspline_run(
        &instance,
        tmp.path(),
        &poses,
        &["--source", &source, "--boxes", "model"],
    )
    .spawn()
    .unwrap();
    wait_for_poses(&poses, 20, Duration::from_secs(30));
    let before = processes_of(&instance, "sim-camera");
    assert_eq!(before.len(), 1, "{before:?}");
    let ingest = child_named(child.id(), "camera-ingest").expect("camera-ingest");
    signal(ingest, libc::SIGKILL);
    // The old driver goes; a new ingest starts a new one and poses flow again.
    let n = read_poses(&poses).len();
    wait_for_poses(&poses, n + 20, Duration::from_secs(30));
    let after = processes_of(&instance, "sim-camera");
    assert_eq!(after.len(), 1, "drivers now {after:?}, before {before:?}");
    assert_ne!(after, before, "the old driver still runs");
    let status = stop_with_sigint(&mut child);
    assert!(status.success(), "graspline run: {status}");
    std::thread::sleep(Duration::from_millis(300));
    assert!(processes_of(&instance, "sim-camera").is_empty());
    assert!(shm_leftovers(&instance).is_empty());
}

/// The iceoryx2 management segment of an instance was world-writable: any local user could
/// overwrite it and keep a restarted stage from starting. Every file of a running instance
/// is now owner-only.
#[test]
fn an_instances_shared_memory_is_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let (tmp, instance, _poses, mut child) = start_flowing("t-perm", &["--frames", "120"], 20);
    let files = shm_leftovers(&instance);
    assert!(
        files.iter().any(|f| f.ends_with(".global_mgmt")),
        "{files:?}"
    );
    for f in &files {
        let mode = std::fs::metadata(Path::new("/dev/shm").join(f))
            .map(|m| m.permissions().mode() & 0o777)
            .unwrap_or(0);
        assert_eq!(mode & 0o077, 0, "/dev/shm/{f} has mode {mode:o}");
    }
    let dir = tmp.path().join(&instance);
    let mode = std::fs::metadata(&dir).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700, "{} has mode {mode:o}", dir.display());
    let status = wait_with_timeout(&mut child, Duration::from_secs(50));
    assert!(status.success(), "graspline run: {status}");
    assert!(shm_leftovers(&instance).is_empty());
}

/// Under systemd (Type=notify, WatchdogSec) a stage says READY=1, then pings WATCHDOG=1 from
/// its loop even while no message arrives, so only a hung loop is restarted.
#[test]
fn an_idle_stage_tells_systemd_it_is_ready_and_alive() {
    use std::os::unix::net::UnixDatagram;
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-wd-{}", std::process::id());
    let sock_path = tmp.path().join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut stage = Command::new(bin_dir().join("detector"))
        .args(["--instance", &instance, "--boxes", "oracle"])
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("NOTIFY_SOCKET", &sock_path)
        .env("WATCHDOG_USEC", "400000")
        .env("RUST_LOG", "error")
        .spawn()
        .unwrap();
    let mut got = Vec::new();
    let t0 = Instant::now();
    let mut buf = [0u8; 256];
    while got
        .iter()
        .filter(|m: &&String| m.contains("WATCHDOG=1"))
        .count()
        < 3
    {
        assert!(t0.elapsed() < Duration::from_secs(5), "only {got:?}");
        let n = sock.recv(&mut buf).expect("a notification");
        got.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    assert!(got[0].contains("READY=1"), "{got:?}");
    signal(stage.id(), libc::SIGTERM);
    let status = wait_with_timeout(&mut stage, Duration::from_secs(10));
    assert!(status.success(), "detector: {status}");
    remove_management_segment(&instance);
}

/// A frame directory of only unreadable frames warned 30 times a second, forever. Now
/// camera-ingest stops with an error once a whole pass gave nothing.
#[test]
fn a_directory_of_only_bad_frames_is_an_error_not_a_flood() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("frames");
    for sub in ["rgb", "depth"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let k = shared_types::CameraIntrinsics::default();
    std::fs::write(dir.join("camera.json"), serde_json::to_vec(&k).unwrap()).unwrap();
    for i in 0..3 {
        std::fs::write(dir.join(format!("rgb/{i:06}.png")), b"not a png").unwrap();
        std::fs::write(dir.join(format!("depth/{i:06}.png")), b"not a png").unwrap();
    }
    let cfg = tmp.path().join("graspline.toml");
    std::fs::write(
        &cfg,
        "[camera]\nwait_for_subscribers_s = 0.0\nfps = 100.0\n",
    )
    .unwrap();
    let t0 = Instant::now();
    let instance = format!("t-bad-{}", std::process::id());
    let out = Command::new(bin_dir().join("camera-ingest"))
        .args(["--instance", &instance])
        .arg("--config")
        .arg(&cfg)
        .arg("--source")
        .arg(format!("dir:{}", dir.display()))
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("none of its 3 frames"), "{err}");
    assert!(err.matches("WARN").count() <= 4, "{err}");
    remove_management_segment(&instance);
}

/// A driver whose first frames were 320x240 and then VGA had every later frame refused,
/// forever. Now camera-ingest restarts, sized for the new frames, and the stream goes on.
#[test]
fn a_change_of_frame_size_restarts_the_stream_at_the_new_size() {
    let tmp = tempfile::tempdir().unwrap();
    let instance = format!("t-size-{}", std::process::id());
    let poses = tmp.path().join("poses.jsonl");
    let sim = bin_dir().join("sim-camera");
    let marker = tmp.path().join("switched");
    // The first start of the driver sends 30 small frames, then becomes a VGA camera.
    let source = format!(
        "driver:sh -c 'if [ ! -e {m} ]; then touch {m}; {s} --width 320 --height 240 --frames 30; fi; exec {s}'",
        m = marker.display(),
        s = sim.display()
    );
    let mut child = graspline_run(
        &instance,
        tmp.path(),
        &poses,
        &["--source", &source, "--boxes", "model"],
    )
    .spawn()
    .unwrap();
    let t0 = Instant::now();
    let epochs = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(40),
            "no stream at the new size"
        );
        std::thread::sleep(Duration::from_millis(300));
        let p = read_poses(&poses);
        let mut by_epoch = std::collections::BTreeMap::<u64, usize>::new();
        for l in &p {
            *by_epoch
                .entry(graspline_transport::frame_epoch(
                    l["frame_id"].as_u64().unwrap(),
                ))
                .or_default() += 1;
        }
        if by_epoch.len() >= 2 && by_epoch.values().last().is_some_and(|&n| n >= 30) {
            break by_epoch;
        }
    };
    let status = stop_with_sigint(&mut child);
    assert!(status.success(), "graspline run: {status}");
    assert!(epochs.len() >= 2, "{epochs:?}");
    std::thread::sleep(Duration::from_millis(300));
    assert!(shm_leftovers(&instance).is_empty());
}

/// SIGTERM while camera-ingest waited for its subscribers was slept through: it was killed
/// with its shared memory mapped. And a driver that never publishes was silent.
#[test]
fn camera_ingest_stops_at_once_in_its_start_up_wait_and_reports_a_silent_driver() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("graspline.toml");
    std::fs::write(&cfg, "[camera]\nwait_for_subscribers_s = 30.0\n").unwrap();
    // A frame directory of two frames, and nobody subscribed: ingest waits up to 30 s.
    let dir = tmp.path().join("frames");
    let sim = Command::new(bin_dir().join("graspline"))
        .args(["sim", "--scenario", "paper", "--count", "2", "--out"])
        .arg(&dir)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(sim.success());
    let instance = format!("t-wait-{}", std::process::id());
    let mut ingest = Command::new(bin_dir().join("camera-ingest"))
        .args(["--instance", &instance, "--source"])
        .arg(format!("dir:{}", dir.display()))
        .arg("--config")
        .arg(&cfg)
        .env("GRASPLINE_IOX2_ROOT", tmp.path())
        .env("RUST_LOG", "error")
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal(ingest.id(), libc::SIGTERM);
    let t0 = Instant::now();
    let status = wait_with_timeout(&mut ingest, Duration::from_secs(10));
    assert!(status.success(), "camera-ingest: {status}");
    assert!(
        t0.elapsed() < Duration::from_secs(2),
        "took {:?}",
        t0.elapsed()
    );
    assert!(shm_leftovers(&instance).is_empty() || only_management(&instance));

    let out = {
        let mut c = Command::new(bin_dir().join("camera-ingest"))
            .args([
                "--instance",
                &format!("{instance}-d"),
                "--source",
                "driver:sleep 30",
            ])
            .env("GRASPLINE_IOX2_ROOT", tmp.path())
            .env("NO_COLOR", "1")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(6500));
        signal(c.id(), libc::SIGTERM);
        let t0 = Instant::now();
        while c.try_wait().unwrap().is_none() {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "ingest did not stop"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        c.wait_with_output().unwrap()
    };
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("has published no frame"), "{err}");
    remove_management_segment(&instance);
    remove_management_segment(&format!("{instance}-d"));
}

/// Whether all that is left of `instance` in /dev/shm is its management segment (removed by
/// `graspline run` at its end, or by the next process of the instance).
fn only_management(instance: &str) -> bool {
    shm_leftovers(instance)
        .iter()
        .all(|f| f.ends_with(".global_mgmt"))
}
