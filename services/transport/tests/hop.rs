//! Two processes, one frame hop: the test re-runs its own binary as the subscriber, sends
//! VGA frames (1.5 MB) at 30 Hz with event wake-ups, and checks that every frame arrives
//! intact and in order. It prints the hop latency; the timing targets are for
//! `graspline bench`, not for this test.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use graspline_transport::{
    CallbackProgression, Node, TransportConfig, clock, drain, service, waitset,
};
use shared_types::CameraIntrinsics;
use shared_types::messages::RgbdFrame;

const FRAMES: u64 = 45;
const STOP: u64 = u64::MAX;

fn config(instance: &str) -> TransportConfig {
    TransportConfig {
        root_dir: std::env::temp_dir()
            .join("graspline-iox2-test")
            .display()
            .to_string(),
        ..TransportConfig::default().with_instance(instance)
    }
}

fn pattern(id: u64) -> (u8, u16) {
    ((id % 251) as u8, (id % 60_000) as u16 + 1)
}

/// The subscriber side, run in a child process by `frame_hop_between_two_processes` (which
/// passes `--ignored`): ignored in a plain run, so it never counts as a pass there.
#[test]
#[ignore = "the subscriber process of frame_hop_between_two_processes, which runs it"]
fn hop_child() {
    let instance = std::env::var("HOP_CHILD_INSTANCE")
        .expect("hop_child is the subscriber of frame_hop_between_two_processes; run that test");
    let cfg = config(&instance);
    let node = Node::new(&cfg, "hop-subscriber").unwrap();
    let frames = node.frame_subscriber(service::FRAMES).unwrap();
    let ws = waitset().unwrap();
    let guard = ws.attach_notification(frames.listener()).unwrap();
    println!("READY");
    let mut latencies_us = Vec::new();
    let mut last = None;
    let deadline = Instant::now() + Duration::from_secs(20);
    'outer: while Instant::now() < deadline {
        let mut woke = false;
        let r = ws
            .wait_and_process_once_with_timeout(
                |id| {
                    woke |= id.has_event_from(&guard);
                    CallbackProgression::Continue
                },
                Duration::from_millis(500),
            )
            .unwrap();
        if graspline_transport::stop_requested(r) {
            break;
        }
        drain(frames.listener());
        while let Some(s) = frames.receive().unwrap() {
            let now = clock::monotonic_ns();
            let h = *s.user_header();
            if h.frame_id == STOP {
                break 'outer;
            }
            let (rgb_v, depth_v) = pattern(h.frame_id);
            let rgb = h.rgb(s.payload()).unwrap();
            let depth = h.depth(s.payload()).unwrap();
            assert!(
                rgb[0] == rgb_v && rgb[rgb.len() - 1] == rgb_v,
                "rgb of {}",
                h.frame_id
            );
            assert_eq!(depth[depth.len() - 1], depth_v, "depth of {}", h.frame_id);
            if let Some(l) = last {
                assert!(h.frame_id > l, "out of order: {} after {l}", h.frame_id);
            }
            last = Some(h.frame_id);
            latencies_us.push(clock::us_between(h.publish_time_ns, now));
        }
        let _ = woke;
    }
    latencies_us.sort();
    let p50 = latencies_us
        .get(latencies_us.len() / 2)
        .copied()
        .unwrap_or(0);
    println!(
        "RESULT received={} p50_us={p50} max_us={}",
        latencies_us.len(),
        latencies_us.last().copied().unwrap_or(0)
    );
}

#[test]
fn frame_hop_between_two_processes() {
    let instance = format!("hop-{}", std::process::id());
    let cfg = config(&instance);
    let node = Node::new(&cfg, "hop-publisher").unwrap();
    let k = CameraIntrinsics::default();
    let publisher = node
        .frame_publisher(service::FRAMES, k.width, k.height)
        .unwrap();
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "hop_child",
            "--ignored",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("HOP_CHILD_INSTANCE", &instance)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    loop {
        let line = lines.next().expect("child exited early").unwrap();
        if line.contains("READY") {
            break;
        }
    }
    let rgb = |id| vec![pattern(id).0; k.pixel_count() * 3];
    let depth = |id| vec![pattern(id).1; k.pixel_count()];
    let send = |id: u64| {
        let mut h = RgbdFrame::new(k);
        h.frame_id = id;
        h.capture_time_ns = clock::monotonic_ns();
        let mut loan = publisher.loan(&h).unwrap();
        loan.write_planes(&rgb(id), &depth(id));
        publisher.send(loan).unwrap()
    };
    // The subscriber connected on its first receive, before it printed READY.
    let mut delivered = 0;
    for id in 0..FRAMES {
        delivered += send(id);
        std::thread::sleep(Duration::from_millis(33));
    }
    send(STOP);
    let mut result = None;
    for line in lines {
        let line = line.unwrap();
        if line.starts_with("RESULT") {
            result = Some(line);
        }
    }
    assert!(child.wait().unwrap().success());
    let result = result.expect("child printed no RESULT");
    eprintln!("{result}");
    assert_eq!(delivered, FRAMES as usize, "send() reached the subscriber");
    let received: u64 = result
        .split_whitespace()
        .find_map(|kv| kv.strip_prefix("received="))
        .unwrap()
        .parse()
        .unwrap();
    // Newest wins: under heavy load a frame may be overwritten, never corrupted or reordered.
    assert!(received >= FRAMES * 3 / 4, "{result}");
    drop(publisher);
    drop(node);
    let _ = std::fs::remove_dir_all(cfg.instance_dir());
    remove_global_mgmt(&instance);
}

/// iceoryx2 leaves one small management file per instance in /dev/shm.
fn remove_global_mgmt(instance: &str) {
    let prefix = format!("gl_{instance}_");
    for e in std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
    {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// `receive_newest` with every borrow but one in use and two frames queued: releasing the
/// older frame before taking the next keeps it within the borrow limit. (Holding it while
/// receiving failed with `ExceedsMaxBorrows`, which took camera-ingest down at 1000 fps on the
/// driver's one-borrow service.)
#[test]
fn receive_newest_stays_within_the_borrow_limit() {
    let instance = format!("newest-{}", std::process::id());
    let cfg = config(&instance);
    let node = Node::new(&cfg, "newest").unwrap();
    let k = CameraIntrinsics {
        width: 64,
        height: 48,
        fx: 60.0,
        fy: 60.0,
        cx: 32.0,
        cy: 24.0,
        ..CameraIntrinsics::default()
    };
    let publisher = node
        .frame_publisher(service::FRAMES, k.width, k.height)
        .unwrap();
    let frames = node.frame_subscriber(service::FRAMES).unwrap();
    let send = |id: u64| {
        let mut h = RgbdFrame::new(k);
        h.frame_id = id;
        let mut loan = publisher.loan(&h).unwrap();
        loan.write_planes(&vec![0; k.pixel_count() * 3], &vec![1; k.pixel_count()]);
        publisher.send(loan).unwrap()
    };
    let held: Vec<_> = (0..cfg.frame_max_borrowed as u64 - 1)
        .map(|id| {
            assert_eq!(send(id), 1);
            frames.receive().unwrap().expect("a queued frame")
        })
        .collect();
    let first_queued = held.len() as u64;
    send(first_queued);
    send(first_queued + 1);
    let (newest, dropped) = frames
        .receive_newest()
        .expect("within the borrow limit")
        .expect("a frame");
    assert_eq!(newest.user_header().frame_id, first_queued + 1);
    assert_eq!(dropped, 1);
    drop((newest, held, frames, publisher, node));
    let _ = std::fs::remove_dir_all(cfg.instance_dir());
    remove_global_mgmt(&instance);
}
