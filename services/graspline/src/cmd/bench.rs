//! `graspline bench`: the whole pipeline on pre-rendered synthetic frames, then two
//! transport baselines moving the same frames between two processes at the same rate:
//! iceoryx2 (loan, write, send, event wake-up) and a Unix-domain stream socket (copy in,
//! copy out). Also the memcpy time of one frame, CPU and peak RSS per process (from /proc),
//! and the idle CPU of each stage once the frames stop.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use graspline_node::{ConfigFile, Percentiles};
use graspline_sim_camera::{SimFrames, SimOptions};
use graspline_transport::{
    CallbackProgression, Node, TransportConfig, clock, drain, service, waitset,
};
use hdrhistogram::Histogram;
use serde::Serialize;
use serde_json::{Value, json};
use shared_types::messages::{FrameLayout, RgbdFrame};

use super::run::{self, Boxes, Outcome, PipelinePlan, StdoutMode};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PeerKind {
    Uds,
    Iox,
}

#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    #[command(flatten)]
    pub size: run::SimSizeArgs,
    /// Seconds of streaming through the pipeline.
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// Where to write the results.
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "auto")]
    pub boxes: Boxes,
    /// Seconds of each transport baseline (default: min(seconds, 10)).
    #[arg(long)]
    pub baseline_seconds: Option<f64>,
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where the stage binaries are (default: next to this executable).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Internal: run as the receiving side of a transport baseline.
    /// Draw the latency per stage (and, with --record, its CDFs and latency over time from
    /// the recording) as SVGs into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Run the recorder too (`graspline run --record`), and report its file size, disk
    /// throughput, compression and dropped frames: compare with a run without.
    #[arg(long)]
    pub record: bool,
    #[arg(long, value_enum, hide = true)]
    pub peer: Option<PeerKind>,
    #[arg(long, hide = true)]
    pub peer_addr: Option<String>,
    #[arg(long, hide = true)]
    pub peer_out: Option<PathBuf>,
}

/// /proc figures of one process.
#[derive(Debug, Clone, Copy, Default)]
struct ProcSample {
    cpu_ticks: u64,
    hwm_kb: u64,
}

fn proc_sample(pid: u32) -> Option<ProcSample> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // After the command: state is field 3 of stat(5), so utime (14) and stime (15) are 11 and 12 here.
    let utime: u64 = f.get(11)?.parse().ok()?;
    let stime: u64 = f.get(12)?.parse().ok()?;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let hwm_kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap_or(0);
    Some(ProcSample {
        cpu_ticks: utime + stime,
        hwm_kb,
    })
}

fn clk_tck() -> f64 {
    // SAFETY: sysconf has no preconditions.
    (unsafe { libc::sysconf(libc::_SC_CLK_TCK) }).max(1) as f64
}

fn pct(h: &Histogram<u64>) -> Percentiles {
    Percentiles::of(h)
}

fn hist() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000, 3).expect("valid bounds")
}

/// memcpy of one frame: warm (the same buffers again and again) p50, and cold (a fresh
/// destination each time, as a new sample would be) p50, microseconds.
fn memcpy_frame_us(bytes: usize) -> (f64, f64) {
    let src = vec![7u8; bytes];
    let mut dst = vec![0u8; bytes];
    let mut warm = Vec::new();
    for _ in 0..200 {
        let t = Instant::now();
        dst.copy_from_slice(std::hint::black_box(&src));
        warm.push(t.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(&dst);
    }
    // Cold: rotate over buffers larger than the last-level cache.
    let mut pool: Vec<Vec<u8>> = (0..24).map(|_| vec![1u8; bytes]).collect();
    let mut cold = Vec::new();
    for i in 0..120 {
        let t = Instant::now();
        pool[i % 24].copy_from_slice(std::hint::black_box(&src));
        cold.push(t.elapsed().as_secs_f64() * 1e6);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (med(&mut warm), med(&mut cold))
}

/// The receiving side of a baseline; prints nothing, writes percentiles to `out`.
fn run_peer(kind: PeerKind, addr: &str, out: &Path) -> anyhow::Result<()> {
    let mut h = hist();
    match kind {
        PeerKind::Uds => {
            let mut s = UnixStream::connect(addr).with_context(|| format!("connecting {addr}"))?;
            let mut header = [0u8; 16];
            let mut buf = Vec::new();
            loop {
                s.read_exact(&mut header)?;
                let sent_ns = u64::from_ne_bytes(header[..8].try_into().expect("8 bytes"));
                let len = u64::from_ne_bytes(header[8..].try_into().expect("8 bytes")) as usize;
                if len == 0 {
                    break;
                }
                buf.resize(len, 0);
                s.read_exact(&mut buf)?;
                h.saturating_record(clock::us_between(sent_ns, clock::monotonic_ns()).max(1));
            }
        }
        PeerKind::Iox => {
            let t = TransportConfig::default().with_instance(addr);
            let node = Node::new(&t, "bench-peer")?;
            let frames = node.frame_subscriber(service::FRAMES)?;
            let ws = waitset()?;
            let _g = ws
                .attach_notification(frames.listener())
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            println!("READY");
            std::io::stdout().flush()?;
            'outer: loop {
                let r = ws
                    .wait_and_process_once_with_timeout(
                        |_| CallbackProgression::Continue,
                        Duration::from_secs(30),
                    )
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                if graspline_transport::stop_requested(r) {
                    break;
                }
                drain(frames.listener());
                while let Some(sample) = frames.receive()? {
                    let now = clock::monotonic_ns();
                    let hd = sample.user_header();
                    if hd.frame_id == u64::MAX {
                        break 'outer;
                    }
                    // Touch the planes as a consumer would find them (no copy).
                    std::hint::black_box(hd.depth(sample.payload())?.first());
                    h.saturating_record(clock::us_between(hd.publish_time_ns, now).max(1));
                }
            }
        }
    }
    std::fs::write(out, serde_json::to_vec(&pct(&h))?)?;
    Ok(())
}

fn read_peer(out: &Path) -> anyhow::Result<Percentiles> {
    let text =
        std::fs::read_to_string(out).with_context(|| format!("reading {}", out.display()))?;
    Ok(serde_json::from_str(&text)?)
}

/// Spawns this executable as a baseline peer.
fn spawn_peer(kind: &str, addr: &str, out: &Path) -> anyhow::Result<std::process::Child> {
    let exe = std::env::current_exe()?;
    Command::new(exe)
        .args(["bench", "--peer", kind, "--peer-addr", addr, "--peer-out"])
        .arg(out)
        .stdout(Stdio::piped())
        .spawn()
        .context("starting the baseline peer")
}

/// The frames as one contiguous payload each (what a copy transport moves).
fn payloads(frames: &SimFrames) -> Vec<Vec<u8>> {
    let k = frames.intrinsics;
    let l = FrameLayout::for_size(k.width, k.height);
    frames
        .frames
        .iter()
        .map(|f| {
            let mut p = vec![0u8; l.total_bytes];
            p[..l.rgb_len_bytes].copy_from_slice(&f.rgb);
            for (i, d) in f.depth.iter().enumerate() {
                let o = l.depth_offset_bytes + 2 * i;
                p[o..o + 2].copy_from_slice(&d.to_ne_bytes());
            }
            p
        })
        .collect()
}

fn paced(
    fps: f64,
    seconds: f64,
    mut send: impl FnMut(u64) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let period = Duration::from_secs_f64(1.0 / fps);
    let n = (fps * seconds).round() as u64;
    let t0 = Instant::now();
    for i in 0..n {
        let due = t0 + period * i as u32;
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        send(i)?;
    }
    Ok(())
}

fn uds_baseline(
    frames: &SimFrames,
    fps: f64,
    seconds: f64,
    dir: &Path,
) -> anyhow::Result<Percentiles> {
    let sock = dir.join("uds.sock");
    let out = dir.join("uds.json");
    let listener = UnixListener::bind(&sock)?;
    let mut peer = spawn_peer("uds", &sock.display().to_string(), &out)?;
    let (mut s, _) = listener.accept()?;
    let bufs = payloads(frames);
    paced(fps, seconds, |i| {
        let p = &bufs[(i % bufs.len() as u64) as usize];
        let mut header = [0u8; 16];
        header[..8].copy_from_slice(&clock::monotonic_ns().to_ne_bytes());
        header[8..].copy_from_slice(&(p.len() as u64).to_ne_bytes());
        s.write_all(&header)?;
        s.write_all(p)?;
        Ok(())
    })?;
    s.write_all(&[0u8; 16])?;
    if !peer.wait()?.success() {
        bail!("the UDS baseline peer failed");
    }
    let _ = std::fs::remove_file(&sock);
    read_peer(&out)
}

fn iox_baseline(
    frames: &SimFrames,
    fps: f64,
    seconds: f64,
    dir: &Path,
) -> anyhow::Result<Percentiles> {
    let instance = format!("bench-hop-{}", std::process::id());
    let t = TransportConfig::default().with_instance(&instance);
    let out = dir.join("iox.json");
    let node = Node::new(&t, "bench-publisher")?;
    let k = frames.intrinsics;
    let publisher = node.frame_publisher(service::FRAMES, k.width, k.height)?;
    let mut peer = spawn_peer("iox", &instance, &out)?;
    let mut lines = BufReader::new(peer.stdout.take().context("peer stdout")?).lines();
    for line in lines.by_ref() {
        if line?.contains("READY") {
            break;
        }
    }
    let mut header = RgbdFrame::new(k);
    paced(fps, seconds, |i| {
        let f = &frames.frames[(i % frames.frames.len() as u64) as usize];
        header.frame_id = i;
        header.capture_time_ns = clock::monotonic_ns();
        let mut loan = publisher.loan(&header)?;
        loan.write_planes(&f.rgb, &f.depth);
        publisher.send(loan)?;
        Ok(())
    })?;
    header.frame_id = u64::MAX;
    let mut loan = publisher.loan(&header)?;
    loan.write_planes(&frames.frames[0].rgb, &frames.frames[0].depth);
    publisher.send(loan)?;
    if !peer.wait()?.success() {
        bail!("the iceoryx2 baseline peer failed");
    }
    drop(publisher);
    drop(node);
    run::remove_instance_files(&t);
    read_peer(&out)
}

fn stats_of(dir: &Path, stage: &str) -> Value {
    std::fs::read_to_string(dir.join(format!("{stage}.json")))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null)
}

fn u(v: &Value, key: &str) -> u64 {
    v.get(key).and_then(Value::as_u64).unwrap_or(0)
}

#[derive(Serialize)]
struct PercentilesOut {
    p50: u64,
    p90: u64,
    p99: u64,
    p999: u64,
    max: u64,
    count: u64,
}

fn out(p: &Percentiles) -> PercentilesOut {
    PercentilesOut {
        p50: p.p50,
        p90: p.p90,
        p99: p.p99,
        p999: p.p999,
        max: p.max,
        count: p.count,
    }
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    if let Some(kind) = args.peer {
        let addr = args
            .peer_addr
            .as_deref()
            .context("--peer needs --peer-addr")?;
        let out = args
            .peer_out
            .as_deref()
            .context("--peer needs --peer-out")?;
        return run_peer(kind, addr, out);
    }
    let json_path = args.json.clone().context("--json OUT is required")?;
    if std::env::var_os("RUST_LOG").is_none() {
        // The stages' start/stop lines would interleave with the progress line.
        // SAFETY: no other thread runs yet.
        unsafe { std::env::set_var("RUST_LOG", "warn") };
    }
    let file = ConfigFile::load(args.config.as_deref())?;
    let instance = format!("bench-{}", std::process::id());
    let common = graspline_node::CommonArgs {
        instance: Some(instance.clone()),
        iox2_root: std::env::var("GRASPLINE_IOX2_ROOT").ok(),
        ..Default::default()
    };
    let transport = file.transport(&common)?;
    let boxes = run::resolve_boxes(args.boxes, "sim", &file)?;
    let work = std::env::temp_dir().join(format!("graspline-bench-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let frames_total = (args.fps * args.seconds).round() as u64;

    let sim_size = args.size.resolve("sim")?;
    // The frames of the baselines and the back-to-back run: the camera's size, the paper set.
    let sim_opts = SimOptions {
        width: sim_size.map_or(640, |z| z.width),
        height: sim_size.map_or(480, |z| z.height),
        ..SimOptions::default()
    };
    let k = sim_opts.intrinsics();
    let frame_bytes = FrameLayout::for_size(k.width, k.height).total_bytes;
    let (memcpy_warm, memcpy_cold) = memcpy_frame_us(frame_bytes);

    // 1. The pipeline.
    let plan = PipelinePlan {
        transport: transport.clone(),
        source: "sim".into(),
        boxes,
        fps: Some(args.fps),
        frames: Some(frames_total),
        config: args.config.clone(),
        bin_dir: run::bin_dir(args.bin_dir.as_deref())?,
        poses_out: None,
        stats_dir: Some(work.clone()),
        report_interval_s: Some(1.0),
        print_pose_interval_s: 0.0,
        arm_stdout: StdoutMode::Piped,
        arm_stops_at_frames: false,
        record: args.record.then(|| (work.join("bench.mcap"), None)),
        record_ring: None,
        view: None,
        replay_speed: None,
        sim_size,
    };
    eprintln!(
        "bench: {} fps for {} s ({frames_total} frames), boxes {boxes}, instance {instance}",
        args.fps, args.seconds
    );
    let (mut sup, arm_out) = run::start_pipeline(&plan)?;
    let poses_seen = Arc::new(AtomicU64::new(0));
    if let Some(out) = arm_out {
        let seen = poses_seen.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if let Some(n) = line
                    .strip_prefix("poses ")
                    .and_then(|r| r.split_whitespace().next())
                    .and_then(|n| n.parse().ok())
                {
                    seen.store(n, Ordering::Relaxed);
                }
            }
        });
    }
    let pids = sup.pids();
    let tck = clk_tck();
    let mut last: BTreeMap<&'static str, ProcSample> = BTreeMap::new();
    let mut stream_start: Option<(Instant, BTreeMap<&'static str, ProcSample>)> = None;
    let mut stream_end: Option<(Instant, BTreeMap<&'static str, ProcSample>)> = None;
    let mut idle_start: Option<(Instant, BTreeMap<&'static str, ProcSample>)> = None;
    let mut idle_end: Option<(Instant, BTreeMap<&'static str, ProcSample>)> = None;
    let mut last_progress = Instant::now();
    let t_start = Instant::now();
    let outcome = sup.supervise(true, |s| {
        let now = Instant::now();
        for (name, pid) in &pids {
            // An exited (zombie) process has no VmHWM: keep its last figures.
            if let Some(p) = proc_sample(*pid).filter(|p| p.hwm_kb > 0) {
                last.insert(name, p);
            }
        }
        let ingest_done = s.exited("camera-ingest").is_some();
        if stream_start.is_none() && poses_seen.load(Ordering::Relaxed) > 0 {
            stream_start = Some((now, last.clone()));
        }
        if ingest_done && stream_end.is_none() {
            stream_end = Some((now, last.clone()));
        }
        if let Some((t_end, _)) = &stream_end {
            let since = now.duration_since(*t_end);
            if idle_start.is_none() && since >= Duration::from_millis(800) {
                idle_start = Some((now, last.clone()));
            }
            if idle_end.is_none() && since >= Duration::from_millis(2800) {
                idle_end = Some((now, last.clone()));
            }
        }
        if now.duration_since(last_progress) >= Duration::from_secs(1) {
            last_progress = now;
            eprint!(
                "\rbench: {:5.1} s, poses {:>6} / {frames_total}   ",
                t_start.elapsed().as_secs_f64(),
                poses_seen.load(Ordering::Relaxed)
            );
        }
    });
    eprintln!();
    // The arm controller's peak RSS and CPU before it exits.
    for (name, pid) in &pids {
        if let Some(p) = proc_sample(*pid).filter(|p| p.hwm_kb > 0) {
            last.insert(name, p);
        }
    }
    let final_samples = last.clone();
    let statuses = sup.stop_all(Duration::from_secs(3));
    sup.finish();
    match outcome? {
        Outcome::SourceEnded | Outcome::Finished => {}
        Outcome::Interrupted => bail!("interrupted"),
    }
    for (name, status) in &statuses {
        if !status.is_some_and(|s| s.success()) {
            eprintln!("warning: {name} ended with {status:?}");
        }
    }

    let cpu = |a: &Option<(Instant, BTreeMap<&'static str, ProcSample>)>,
               b: &Option<(Instant, BTreeMap<&'static str, ProcSample>)>| {
        let mut m = BTreeMap::new();
        if let (Some((ta, sa)), Some((tb, sb))) = (a, b) {
            let wall = tb.duration_since(*ta).as_secs_f64().max(1e-3);
            for (name, pb) in sb {
                if let Some(pa) = sa.get(name) {
                    let v = (pb.cpu_ticks.saturating_sub(pa.cpu_ticks)) as f64 / tck / wall * 100.0;
                    m.insert(name.to_string(), (v * 10.0).round() / 10.0);
                }
            }
        }
        m
    };
    let mut cpu_pct = cpu(&stream_start, &stream_end);
    // The pipeline's four stages together (issue 16 holds them to 60 % of one core); the
    // recorder, when running, is its own line.
    let four: f64 = cpu_pct
        .iter()
        .filter(|(n, _)| n.as_str() != "recorder")
        .map(|(_, v)| v)
        .sum();
    cpu_pct.insert("total_four_stages".into(), (four * 10.0).round() / 10.0);
    let mut idle_cpu_pct = cpu(&idle_start, &idle_end);
    idle_cpu_pct.remove("camera-ingest");
    let mut rss_mb: BTreeMap<String, f64> = final_samples
        .iter()
        .map(|(n, p)| {
            (
                n.to_string(),
                (p.hwm_kb as f64 / 1024.0 * 10.0).round() / 10.0,
            )
        })
        .collect();
    let total: f64 = rss_mb.values().sum();
    rss_mb.insert("total".into(), (total * 10.0).round() / 10.0);

    let arm = stats_of(&work, "arm-controller");
    let ingest = stats_of(&work, "camera-ingest");
    let det = stats_of(&work, "detector");
    let est = stats_of(&work, "grasp-estimator");
    let stages: BTreeMap<String, Percentiles> = arm
        .get("stages_us")
        .cloned()
        .and_then(|v| serde_json::from_value(v).ok())
        .unwrap_or_default();
    let frames_sent = u(&ingest, "frames_sent");
    let poses_received = u(&arm, "poses_received");
    let skipped_by_stage = json!({
        "camera-ingest_undelivered": u(&ingest, "undelivered"),
        "detector": u(&det, "frames_skipped"),
        "grasp-estimator_frames": u(&est, "frames_skipped"),
        "grasp-estimator_unmatched": u(&est, "frames_unmatched"),
        "grasp-estimator_detections": u(&est, "detections_skipped"),
        "arm-controller": u(&arm, "skipped"),
    });
    // Throughput while the camera streamed: under overload the detector sets the pace, so
    // poses per detection says how much of the slowest stage's work reaches the arm.
    let stream_s = match (&stream_start, &stream_end) {
        (Some((a, _)), Some((b, _))) => b.duration_since(*a).as_secs_f64().max(1e-3),
        _ => 0.0,
    };
    let detections_sent = u(&det, "detections_sent");
    let per_s = |n: u64| match stream_s > 0.0 {
        true => (n as f64 / stream_s * 10.0).round() / 10.0,
        false => 0.0,
    };
    let throughput = json!({
        "stream_seconds": (stream_s * 100.0).round() / 100.0,
        "frames_per_s": per_s(frames_sent),
        "detections_per_s": per_s(detections_sent),
        "poses_per_s": per_s(poses_received),
        "poses_per_detection": match detections_sent {
            0 => 0.0,
            n => (poses_received as f64 / n as f64 * 1000.0).round() / 1000.0,
        },
    });
    let recording = args.record.then(|| {
        let r = stats_of(&work, "recorder");
        let file_bytes = u(&r, "file_bytes");
        let message_bytes = r["writer"]["message_bytes"].as_u64().unwrap_or(0);
        let mb = |b: u64| (b as f64 / 1e6 * 10.0).round() / 10.0;
        json!({
            "frames_recorded": u(&r, "frames_recorded"),
            "frames_dropped": u(&r, "frames_dropped"),
            "messages_dropped": u(&r, "messages_dropped"),
            "file_mb": mb(file_bytes),
            "uncompressed_mb": mb(message_bytes),
            "compression_ratio": match file_bytes {
                0 => 0.0,
                f => (message_bytes as f64 / f as f64 * 100.0).round() / 100.0,
            },
            "file_mb_per_minute": match stream_s > 0.0 {
                true => (file_bytes as f64 / 1e6 / stream_s * 60.0 * 10.0).round() / 10.0,
                false => 0.0,
            },
            "disk_mb_per_s": match stream_s > 0.0 {
                true => (file_bytes as f64 / 1e6 / stream_s * 100.0).round() / 100.0,
                false => 0.0,
            },
            "write_error": r.get("write_error").cloned().unwrap_or_default(),
        })
    });
    let pos_err: Percentiles = arm
        .get("position_error_um")
        .cloned()
        .and_then(|v| serde_json::from_value(v).ok())
        .unwrap_or_default();

    // 2. The transport baselines, same frames, same rate, nothing else running.
    let base_s = args.baseline_seconds.unwrap_or(args.seconds.min(10.0));
    eprintln!("bench: transport baselines, {base_s} s each");
    let sim = SimFrames::render(&sim_opts)?;
    let iox = iox_baseline(&sim, args.fps, base_s, &work)?;
    let uds = uds_baseline(&sim, args.fps, base_s, &work)?;
    // 3. The same model on the same frames back to back, in this process: the floor the
    // detect stage is held to (issue 16's cadence penalty).
    let back_to_back = match boxes {
        "model" => Some(detect_back_to_back(&file, &sim)?),
        _ => None,
    };
    let detect_p50 = stages.get("detect").map_or(0, |p| p.p50);
    let cadence = back_to_back.as_ref().map(|b| {
        json!({
            "back_to_back_us": out(b),
            "pipeline_detect_p50_us": detect_p50,
            "penalty": match b.p50 {
                0 => 0.0,
                p => (detect_p50 as f64 / p as f64 * 100.0).round() / 100.0,
            },
        })
    });

    let e2e = stages.get("e2e").copied().unwrap_or_default();
    let stages_out: BTreeMap<&String, PercentilesOut> = stages
        .iter()
        .filter(|(k, _)| k.as_str() != "e2e")
        .map(|(k, v)| (k, out(v)))
        .collect();
    let report = json!({
        "cpu": cpu_model(),
        "fps": args.fps,
        "image_px": [k.width, k.height],
        "seconds": args.seconds,
        "boxes": boxes,
        "frame_bytes": frame_bytes,
        "frames_sent": frames_sent,
        "poses_received": poses_received,
        "poses_ok": u(&arm, "poses_ok"),
        "skipped": frames_sent.saturating_sub(poses_received),
        "skipped_by_stage": skipped_by_stage,
        "throughput": throughput,
        "refused": arm.get("refused").cloned().unwrap_or_default(),
        "e2e_us": out(&e2e),
        "stages_us": stages_out,
        "transport_us": {
            "iceoryx2": out(&iox),
            "uds_copy": out(&uds),
            "iceoryx2_in_pipeline": out(&stages.get("frame_hop").copied().unwrap_or_default()),
        },
        "transport_p50_ratio_uds_over_iceoryx2": if iox.p50 > 0 { uds.p50 as f64 / iox.p50 as f64 } else { 0.0 },
        "memcpy_frame_us": (memcpy_warm * 10.0).round() / 10.0,
        "memcpy_frame_cold_us": (memcpy_cold * 10.0).round() / 10.0,
        "cpu_pct": cpu_pct,
        "idle_cpu_pct": idle_cpu_pct,
        "rss_mb": rss_mb,
        "recording": recording,
        "detect_cadence": cadence,
        "position_error_m": {
            "count": pos_err.count,
            "p50": pos_err.p50 as f64 / 1e6,
            "max": pos_err.max as f64 / 1e6,
        },
    });
    std::fs::write(&json_path, serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("writing {}", json_path.display()))?;
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut drawn = vec![super::plot::from_bench(&report, dir)?];
        if args.record {
            drawn.extend(super::plot::from_recording(&work.join("bench.mcap"), dir)?);
        }
        for d in drawn {
            println!("plot: {}", d.display());
        }
    }
    let _ = std::fs::remove_dir_all(&work);
    println!(
        "frames sent {frames_sent}, poses received {poses_received}, skipped {}",
        frames_sent.saturating_sub(poses_received)
    );
    println!(
        "throughput: {}",
        serde_json::to_string(&report["throughput"])?
    );
    println!(
        "e2e us: p50 {} p90 {} p99 {} p99.9 {} max {}",
        e2e.p50, e2e.p90, e2e.p99, e2e.p999, e2e.max
    );
    println!(
        "transport hop ({:.1} MB frame) p50 us: iceoryx2 {} vs UDS copy {} ({:.1}x); memcpy {:.0} us warm / {:.0} us cold",
        frame_bytes as f64 / 1e6,
        iox.p50,
        uds.p50,
        if iox.p50 > 0 {
            uds.p50 as f64 / iox.p50 as f64
        } else {
            0.0
        },
        memcpy_warm,
        memcpy_cold
    );
    if let Some(c) = &report.get("detect_cadence").filter(|c| !c.is_null()) {
        println!(
            "detect stage p50 {} us in the pipeline vs {} us back to back: cadence penalty {}x",
            c["pipeline_detect_p50_us"], c["back_to_back_us"]["p50"], c["penalty"]
        );
    }
    println!("rss MB: {}", serde_json::to_string(&report["rss_mb"])?);
    if args.record {
        println!(
            "recording: {}",
            serde_json::to_string(&report["recording"])?
        );
    }
    println!(
        "cpu %: {} ; idle cpu %: {}",
        serde_json::to_string(&report["cpu_pct"])?,
        serde_json::to_string(&report["idle_cpu_pct"])?
    );
    let c = &report["cpu"];
    println!(
        "cpu: {} ({} cores; {})",
        c["model"].as_str().unwrap_or("?"),
        c["cores"],
        c["simd"]
            .as_array()
            .map(|v| v
                .iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join(" "))
            .unwrap_or_default()
    );
    println!("wrote {}", json_path.display());
    Ok(())
}

/// The configured detector (`[detector]`) on `frames`, one inference straight after another.
fn detect_back_to_back(file: &ConfigFile, frames: &SimFrames) -> anyhow::Result<Percentiles> {
    use graspline_detection::{Detector, DetectorConfig, OrtDetector, RgbView};
    let cfg: DetectorConfig = file.section("detector")?;
    let mut det = OrtDetector::new(cfg).context("loading the detector for the back-to-back run")?;
    let k = frames.intrinsics;
    let mut h = hist();
    for i in 0..220 {
        let f = &frames.frames[i % frames.frames.len()];
        let view = RgbView::packed(&f.rgb, k.width, k.height);
        let t = Instant::now();
        std::hint::black_box(det.detect(&view)?);
        // The first 20 load the caches and ORT's arena.
        if i >= 20 {
            h.record(t.elapsed().as_micros().max(1) as u64)?;
        }
    }
    Ok(pct(&h))
}

/// The CPU this ran on and its SIMD flags, for every figure (`/proc/cpuinfo`): the detector
/// runs about 2x slower without AVX-512.
pub fn cpu_model() -> serde_json::Value {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        info.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
            .unwrap_or_default()
    };
    let flags = field("flags");
    let simd: Vec<&str> = flags
        .split_whitespace()
        .filter(|f| {
            [
                "sse4_2",
                "avx",
                "avx2",
                "fma",
                "avx512f",
                "avx512bw",
                "avx512vl",
                "avx512_vnni",
                "avx_vnni",
            ]
            .contains(f)
        })
        .collect();
    serde_json::json!({
        "model": field("model name"),
        "cores": std::thread::available_parallelism().map_or(0, |n| n.get()),
        "simd": simd,
    })
}
