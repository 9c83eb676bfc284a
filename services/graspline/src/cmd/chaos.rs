//! `graspline chaos`: runs the pipeline (`graspline run` as a child process, on the synthetic
//! camera) and injects one fault after another, measuring what reached the arm.
//!
//! Per fault: the gap from the fault to the next pose handed to the arm, the poses lost in
//! that gap (at the camera's rate), the forwarded poses that were stale, non-finite or out of
//! the workspace (must be 0), the instance's /dev/shm files left after a clean stop, and the
//! stages' RSS before and after. The poses file of the arm controller is the record: each
//! line says whether the pose was forwarded, its age at the arm and its base-frame position.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::Args;
use serde::Serialize;
use serde_json::Value;

use super::run::{STAGES, children_of};

#[derive(Debug, Clone, Args)]
pub struct ChaosArgs {
    /// Where to write the per-fault report.
    #[arg(long)]
    pub json: PathBuf,
    /// The camera's frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// How long to wait for poses to come back after a fault before calling it lost.
    #[arg(long, default_value_t = 10.0)]
    pub recovery_timeout_s: f64,
    /// `model` (the shipped detector) or `oracle` (ground-truth boxes: isolates the streaming
    /// path from detection misses).
    #[arg(long, default_value = "oracle")]
    pub boxes: String,
}

/// What one fault did.
#[derive(Debug, Default, Serialize)]
pub struct FaultReport {
    pub fault: String,
    /// Fault to the next forwarded pose; `None`: none came within the recovery timeout, or
    /// the fault is one that must forward nothing (another clock).
    pub gap_to_next_good_pose_s: Option<f64>,
    /// Frames the camera made during the gap that produced no pose at the arm.
    pub poses_lost: u64,
    pub forwarded: u64,
    /// Forwarded poses older than the age limit, non-finite, or outside the workspace.
    pub stale_or_invalid_forwarded: u64,
    /// The instance's /dev/shm files after the pipeline of this fault stopped.
    pub shm_leftovers: usize,
    pub rss_before_kb: u64,
    pub rss_after_kb: u64,
    /// What else was seen (the restarted pid, the refusal message, the rate).
    pub note: String,
}

/// Age limit and workspace the forwarded poses are checked against (the defaults of `[arm]`).
struct Limits {
    max_age_us: u64,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Limits {
    fn from_defaults() -> Self {
        let s = graspline_arm_controller::SafetyConfig::default();
        Self {
            max_age_us: (s.max_pose_age_ms * 1000.0) as u64,
            lo: s.workspace_min_m,
            hi: s.workspace_max_m,
        }
    }

    /// Whether a forwarded pose line should never have been forwarded.
    fn violates(&self, p: &Value) -> bool {
        let age_ok = p["e2e_latency_us"]
            .as_u64()
            .is_some_and(|a| a <= self.max_age_us);
        let pos: Option<Vec<f64>> = p["base_position_m"]
            .as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect());
        let pos_ok = pos.is_some_and(|v| {
            v.len() == 3
                && (0..3).all(|i| v[i].is_finite() && (self.lo[i]..=self.hi[i]).contains(&v[i]))
        });
        !(age_ok && pos_ok)
    }
}

/// The poses file, read as it grows.
struct PoseTail {
    path: PathBuf,
    offset: u64,
    partial: String,
}

impl PoseTail {
    fn new(path: &Path) -> Self {
        Self {
            path: path.into(),
            offset: 0,
            partial: String::new(),
        }
    }

    /// The complete lines written since the last call.
    fn read_new(&mut self) -> Vec<Value> {
        let Ok(mut f) = std::fs::File::open(&self.path) else {
            return Vec::new();
        };
        if f.seek(SeekFrom::Start(self.offset)).is_err() {
            return Vec::new();
        }
        let mut out = Vec::new();
        let mut r = BufReader::new(f);
        loop {
            let mut line = String::new();
            match r.read_line(&mut line) {
                Ok(0) | Err(_) => break,
                Ok(n) => {
                    self.offset += n as u64;
                    self.partial.push_str(&line);
                    if self.partial.ends_with('\n') {
                        if let Ok(v) = serde_json::from_str(self.partial.trim()) {
                            out.push(v);
                        }
                        self.partial.clear();
                    }
                }
            }
        }
        out
    }
}

/// The state a fault is measured from.
struct FaultStart {
    rss_kb: u64,
    violations: u64,
    forwarded: u64,
}

impl FaultStart {
    /// The report of `fault` so far: what was forwarded since the start, and the RSS.
    fn report(&self, p: &Pipeline, fault: String) -> FaultReport {
        FaultReport {
            fault,
            forwarded: p.forwarded - self.forwarded,
            stale_or_invalid_forwarded: p.violations - self.violations,
            rss_before_kb: self.rss_kb,
            rss_after_kb: p.rss_kb(),
            ..Default::default()
        }
    }
}

/// One `graspline run` with its poses file.
struct Pipeline {
    child: Child,
    tail: PoseTail,
    instance: String,
    limits: Limits,
    forwarded: u64,
    violations: u64,
}

impl Pipeline {
    fn start(args: &ChaosArgs, work: &Path, instance: &str, source: &str) -> anyhow::Result<Self> {
        let exe = std::env::current_exe()?;
        let poses = work.join(format!("{instance}.jsonl"));
        let child = Command::new(exe)
            .args(["run", "--instance", instance, "--source", source])
            .args(["--boxes", &args.boxes, "--fps", &args.fps.to_string()])
            .args(["--print-pose-interval-s", "0", "--report-interval-s", "0"])
            .arg("--poses-out")
            .arg(&poses)
            .env("RUST_LOG", "error")
            .stdout(Stdio::null())
            .spawn()
            .context("starting graspline run")?;
        Ok(Self {
            child,
            tail: PoseTail::new(&poses),
            instance: instance.into(),
            limits: Limits::from_defaults(),
            forwarded: 0,
            violations: 0,
        })
    }

    /// New lines; counts forwarded poses and violations. Returns the lines and the
    /// forwarded poses whose frame was captured after `after_ns` (`CLOCK_MONOTONIC`).
    fn poll_after(&mut self, after_ns: u64) -> (u64, u64) {
        let mut lines = 0;
        let mut fresh = 0;
        for p in self.tail.read_new() {
            lines += 1;
            if self.count(&p) && p["capture_ns"].as_u64().is_some_and(|c| c > after_ns) {
                fresh += 1;
            }
        }
        (lines, fresh)
    }

    /// Counts one pose line; whether it was forwarded.
    fn count(&mut self, p: &Value) -> bool {
        let forwarded = p["forwarded"] == true;
        if forwarded {
            self.forwarded += 1;
            self.violations += u64::from(self.limits.violates(p));
        }
        forwarded
    }

    fn poll(&mut self) -> (u64, u64) {
        self.poll_after(0)
    }

    /// Waits for `n` forwarded poses of frames captured from now on: the time it took
    /// (`None`: not within `timeout`) and the pose lines seen meanwhile. A pose already in
    /// flight when a fault hit does not count as recovery.
    fn wait_forwarded(&mut self, n: u64, timeout: Duration) -> (Option<Duration>, u64) {
        let t0 = Instant::now();
        let after_ns = graspline_transport::clock::monotonic_ns();
        let (mut got, mut lines) = (0, 0);
        while t0.elapsed() < timeout {
            let (l, f) = self.poll_after(after_ns);
            lines += l;
            got += f;
            if got >= n {
                return (Some(t0.elapsed()), lines);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        (None, lines)
    }

    /// Runs for `d`, counting; returns the lines seen.
    fn run_for(&mut self, d: Duration) -> u64 {
        let t0 = Instant::now();
        let mut lines = 0;
        while t0.elapsed() < d {
            lines += self.poll().0;
            std::thread::sleep(Duration::from_millis(20));
        }
        lines
    }

    /// What a fault is measured against: the RSS and counters now.
    fn fault_start(&mut self) -> FaultStart {
        self.poll();
        FaultStart {
            rss_kb: self.rss_kb(),
            violations: self.violations,
            forwarded: self.forwarded,
        }
    }

    /// The pid of `stage`, which a fault is about to hit.
    fn target(&self, stage: &str) -> anyhow::Result<u32> {
        self.stage_pid(stage)
            .with_context(|| format!("no {stage} process"))
    }

    fn stage_pid(&self, name: &str) -> Option<u32> {
        children_of(self.child.id())
            .into_iter()
            .find(|&pid| comm(pid).as_deref() == Some(name))
    }

    fn stage_pids(&self) -> BTreeMap<&'static str, u32> {
        STAGES
            .iter()
            .filter_map(|&s| self.stage_pid(s).map(|p| (s, p)))
            .collect()
    }

    fn rss_kb(&self) -> u64 {
        self.stage_pids().values().map(|&p| rss_kb(p)).sum()
    }

    /// SIGINT, wait, then count what the instance left in /dev/shm.
    fn stop(mut self) -> anyhow::Result<(u64, u64, usize)> {
        signal(self.child.id(), libc::SIGINT);
        let t0 = Instant::now();
        while self.child.try_wait()?.is_none() {
            if t0.elapsed() > Duration::from_secs(15) {
                let _ = self.child.kill();
                let _ = self.child.wait();
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.poll();
        std::thread::sleep(Duration::from_millis(300));
        Ok((self.forwarded, self.violations, shm_files(&self.instance)))
    }
}

fn comm(pid: u32) -> Option<String> {
    std::fs::read_to_string(format!("/proc/{pid}/comm"))
        .ok()
        .map(|s| s.trim().to_string())
}

fn rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: a pid of this pipeline; at worst the signal misses.
    unsafe { libc::kill(pid as i32, sig) };
}

fn shm_files(instance: &str) -> usize {
    let prefix = format!("gl_{instance}_");
    std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .count()
}

pub fn run(args: &ChaosArgs) -> anyhow::Result<()> {
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 100.0) {
        bail!(
            "--fps {}: use (0, 100] (the overload fault multiplies it by 10)",
            args.fps
        );
    }
    let work = tempfile::tempdir().context("a scratch directory")?;
    let recovery = Duration::from_secs_f64(args.recovery_timeout_s);
    let mut reports = Vec::new();
    let tag = std::process::id();
    let run_id = |n: usize| format!("chaos{tag}-{n}");
    let sim = "sim".to_string();

    // 1. One pipeline for the faults it should ride through.
    let mut p = Pipeline::start(args, work.path(), &run_id(0), &sim)?;
    p.wait_forwarded(30, Duration::from_secs(60))
        .0
        .context("the pipeline never forwarded a pose")?;
    for stage in STAGES {
        reports.push(kill_stage(&mut p, stage, args.fps, recovery)?);
    }
    for stage in ["detector", "grasp-estimator", "arm-controller"] {
        reports.push(stop_and_continue(&mut p, stage, args.fps, recovery)?);
    }
    reports.push(second_publisher(&mut p, args.fps)?);
    let (_, _, shm) = p.stop()?;
    // These faults share one pipeline: its clean stop is what they leave behind.
    for r in reports.iter_mut() {
        r.shm_leftovers = shm;
    }

    // 2. The supervisor itself killed: its stages go with it, and the next run starts clean.
    reports.push(kill_supervisor(
        args,
        work.path(),
        &run_id(1),
        &run_id(2),
        recovery,
    )?);

    // 3. A driver stamping CLOCK_REALTIME: nothing may be forwarded.
    let driver = format!(
        "driver:{} --capture-clock realtime",
        super::run::bin_dir(None)?.join("sim-camera").display()
    );
    let mut p = Pipeline::start(args, work.path(), &run_id(3), &driver)?;
    p.run_for(Duration::from_secs(2));
    let before = p.rss_kb();
    p.run_for(Duration::from_secs(5));
    let after = p.rss_kb();
    let (forwarded, _, shm) = p.stop()?;
    reports.push(FaultReport {
        fault: "driver_on_another_clock".into(),
        forwarded,
        // Nothing of this driver may reach the arm: every forwarded pose is a violation.
        stale_or_invalid_forwarded: forwarded,
        shm_leftovers: shm,
        rss_before_kb: before,
        rss_after_kb: after,
        note: "every frame is refused at camera-ingest; any forwarded pose counts as stale".into(),
        ..Default::default()
    });

    // 4. The camera at 10x the rate for a few seconds, then back to its rate.
    reports.push(burst(args, work.path(), &run_id(4), recovery)?);

    // 5. A driver that changes its frame size mid-stream (QVGA, then VGA).
    reports.push(size_change(args, work.path(), &run_id(5), recovery)?);

    for r in &reports {
        eprintln!(
            "{:<28} gap {:>7} s  lost {:>4}  stale/invalid forwarded {}  shm left {}  rss {} -> {} kB  {}",
            r.fault,
            r.gap_to_next_good_pose_s
                .map_or("-".into(), |g| format!("{g:.2}")),
            r.poses_lost,
            r.stale_or_invalid_forwarded,
            r.shm_leftovers,
            r.rss_before_kb,
            r.rss_after_kb,
            r.note
        );
    }
    let bad: u64 = reports.iter().map(|r| r.stale_or_invalid_forwarded).sum();
    let report = serde_json::json!({
        "fps": args.fps,
        "boxes": args.boxes,
        "cpu": super::bench::cpu_model(),
        "faults": reports,
        "stale_or_invalid_forwarded_total": bad,
    });
    std::fs::write(&args.json, serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("writing {}", args.json.display()))?;
    if bad > 0 {
        bail!("{bad} stale or invalid poses reached the arm");
    }
    Ok(())
}

fn lost(gap: Option<Duration>, fps: f64, lines_in_gap: u64, timeout: Duration) -> u64 {
    let g = gap.unwrap_or(timeout).as_secs_f64();
    ((g * fps).round() as u64).saturating_sub(lines_in_gap)
}

fn kill_stage(
    p: &mut Pipeline,
    stage: &str,
    fps: f64,
    recovery: Duration,
) -> anyhow::Result<FaultReport> {
    let pid = p.target(stage)?;
    let start = p.fault_start();
    signal(pid, libc::SIGKILL);
    let (gap, lines_in_gap) = p.wait_forwarded(1, recovery);
    // Let the restarted stage settle before the next fault.
    p.run_for(Duration::from_secs(2));
    Ok(FaultReport {
        gap_to_next_good_pose_s: gap.map(|g| g.as_secs_f64()),
        poses_lost: lost(gap, fps, lines_in_gap, recovery),
        note: format!("restarted as pid {:?}", p.stage_pid(stage)),
        ..start.report(p, format!("kill_9_{stage}"))
    })
}

fn stop_and_continue(
    p: &mut Pipeline,
    stage: &str,
    fps: f64,
    recovery: Duration,
) -> anyhow::Result<FaultReport> {
    let pid = p.target(stage)?;
    let start = p.fault_start();
    signal(pid, libc::SIGSTOP);
    let stopped = p.run_for(Duration::from_secs(2));
    signal(pid, libc::SIGCONT);
    let (gap, after_cont) = p.wait_forwarded(1, recovery);
    p.run_for(Duration::from_secs(1));
    let same = p.stage_pid(stage) == Some(pid);
    Ok(FaultReport {
        gap_to_next_good_pose_s: gap.map(|g| (g + Duration::from_secs(2)).as_secs_f64()),
        poses_lost: lost(
            gap.map(|g| g + Duration::from_secs(2)),
            fps,
            stopped + after_cont,
            recovery,
        ),
        note: format!(
            "{} after SIGCONT; first pose {} after it",
            if same {
                "same process"
            } else {
                "PROCESS EXITED"
            },
            gap.map_or("never".into(), |g| format!("{:.2} s", g.as_secs_f64()))
        ),
        ..start.report(p, format!("sigstop_2s_{stage}"))
    })
}

fn second_publisher(p: &mut Pipeline, fps: f64) -> anyhow::Result<FaultReport> {
    let start = p.fault_start();
    let exe = super::run::bin_dir(None)?.join("camera-ingest");
    let t0 = Instant::now();
    let out = Command::new(exe)
        .args([
            "--instance",
            &p.instance,
            "--source",
            "sim",
            "--frames",
            "30",
        ])
        .env("RUST_LOG", "error")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .output()?;
    let refused = !out.status.success();
    let lines = p.run_for(Duration::from_secs(1));
    let expected = ((t0.elapsed().as_secs_f64()) * fps) as u64;
    let base = start.report(p, "second_publisher".into());
    Ok(FaultReport {
        // The stream is not interrupted: there is no gap to measure, only poses lost.
        gap_to_next_good_pose_s: None,
        poses_lost: expected.saturating_sub(lines),
        // An accepted second camera is a violation in itself.
        stale_or_invalid_forwarded: base.stale_or_invalid_forwarded + u64::from(!refused),
        note: if refused {
            format!(
                "refused: {}",
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .map_or("", graspline_node::log_message)
            )
        } else {
            "ACCEPTED: a second camera joined the instance".into()
        },
        ..base
    })
}

/// A driver source that runs `phases` (sim-camera arguments, one process each) once, then
/// plain `sim-camera` at the pipeline's rate; the marker file keeps a restarted driver from
/// repeating them.
fn phased_driver(work: &Path, name: &str, phases: &[String]) -> anyhow::Result<String> {
    let sim = super::run::bin_dir(None)?.join("sim-camera");
    let marker = work.join(format!("{name}.started"));
    let s = sim.display();
    let first: Vec<String> = phases.iter().map(|a| format!("{s} {a}")).collect();
    Ok(format!(
        "driver:sh -c 'if [ ! -e {m} ]; then touch {m}; {}; fi; exec {s}'",
        first.join("; "),
        m = marker.display(),
    ))
}

/// 10x the camera rate for `BURST_S`, then the normal rate: the rate forwarded during the
/// burst, and that the normal rate and latency come back after it.
fn burst(
    args: &ChaosArgs,
    work: &Path,
    instance: &str,
    recovery: Duration,
) -> anyhow::Result<FaultReport> {
    const BURST_S: f64 = 5.0;
    let fast = args.fps * 10.0;
    let driver = phased_driver(
        work,
        instance,
        &[format!("--fps {fast} --frames {}", (fast * BURST_S) as u64)],
    )?;
    let mut p = Pipeline::start(args, work, instance, &driver)?;
    p.wait_forwarded(10, Duration::from_secs(60))
        .0
        .context("no pose in the burst")?;
    let before = p.rss_kb();
    let (t0, f0) = (Instant::now(), p.forwarded);
    p.run_for(Duration::from_secs_f64(BURST_S * 0.6));
    let burst_rate = (p.forwarded - f0) as f64 / t0.elapsed().as_secs_f64();
    // The rest of the burst and the driver's restart at the normal rate, then a steady window.
    p.run_for(Duration::from_secs_f64(BURST_S * 0.4 + 1.0));
    let (gap, _) = p.wait_forwarded(1, recovery);
    let (t1, f1) = (Instant::now(), p.forwarded);
    let mut max_age_us = 0;
    while t1.elapsed() < Duration::from_secs(3) {
        for l in p.tail.read_new() {
            if p.count(&l) {
                max_age_us = max_age_us.max(l["e2e_latency_us"].as_u64().unwrap_or(u64::MAX));
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let after_rate = (p.forwarded - f1) as f64 / t1.elapsed().as_secs_f64();
    let after = p.rss_kb();
    let (forwarded, violations, shm) = p.stop()?;
    Ok(FaultReport {
        fault: format!("burst_{fast}fps_for_{BURST_S}s"),
        gap_to_next_good_pose_s: gap.map(|g| g.as_secs_f64()),
        forwarded,
        stale_or_invalid_forwarded: violations,
        shm_leftovers: shm,
        rss_before_kb: before,
        rss_after_kb: after,
        note: format!(
            "{burst_rate:.0} poses/s forwarded in the burst; after it {after_rate:.1} poses/s at {} fps, max age {:.1} ms",
            args.fps,
            max_age_us as f64 / 1000.0
        ),
        ..Default::default()
    })
}

/// QVGA frames for 3 s, then VGA from the same driver: camera-ingest restarts sized for the
/// new frames (a new frame-id epoch); the gap is from the last QVGA pose to the first VGA one.
fn size_change(
    args: &ChaosArgs,
    work: &Path,
    instance: &str,
    recovery: Duration,
) -> anyhow::Result<FaultReport> {
    let driver = phased_driver(
        work,
        instance,
        &[format!(
            "--width 320 --height 240 --frames {}",
            (args.fps * 3.0) as u64
        )],
    )?;
    let mut p = Pipeline::start(args, work, instance, &driver)?;
    let t_start = Instant::now();
    let (mut first_epoch, mut last_old, mut gap) = (None, None, None);
    let (mut lines_in_gap, mut before) = (0, 0);
    while gap.is_none() && t_start.elapsed() < Duration::from_secs(60) + recovery {
        for l in p.tail.read_new() {
            let forwarded = p.count(&l);
            let epoch = l["frame_id"].as_u64().map(graspline_transport::frame_epoch);
            if last_old.is_some() {
                lines_in_gap += 1;
            }
            if !forwarded {
                continue;
            }
            match (first_epoch, epoch) {
                (Some(f), Some(e)) if e != f => {
                    gap = last_old.map(|t: Instant| t.elapsed());
                    break;
                }
                (f, e) => {
                    if f.is_none() {
                        before = p.rss_kb();
                    }
                    first_epoch = f.or(e);
                    last_old = Some(Instant::now());
                    lines_in_gap = 0;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    p.run_for(Duration::from_secs(1));
    let after = p.rss_kb();
    let (forwarded, violations, shm) = p.stop()?;
    Ok(FaultReport {
        fault: "frame_size_change".into(),
        gap_to_next_good_pose_s: gap.map(|g| g.as_secs_f64()),
        poses_lost: lost(gap, args.fps, lines_in_gap, recovery),
        forwarded,
        stale_or_invalid_forwarded: violations,
        shm_leftovers: shm,
        rss_before_kb: before,
        rss_after_kb: after,
        note: match gap {
            Some(_) => {
                "320x240 then 640x480 from one driver: camera-ingest restarted at the new size"
                    .into()
            }
            None => "NO POSE at the new size".into(),
        },
    })
}

fn kill_supervisor(
    args: &ChaosArgs,
    work: &Path,
    first: &str,
    second: &str,
    recovery: Duration,
) -> anyhow::Result<FaultReport> {
    let mut p = Pipeline::start(args, work, first, "sim")?;
    p.wait_forwarded(20, Duration::from_secs(60))
        .0
        .context("the pipeline never forwarded a pose")?;
    let before = p.rss_kb();
    // The stages and what they started (the sim-camera driver under camera-ingest).
    let mut stages: Vec<u32> = p.stage_pids().values().copied().collect();
    for pid in stages.clone() {
        stages.extend(children_of(pid));
    }
    signal(p.child.id(), libc::SIGKILL);
    let _ = p.child.wait();
    let t0 = Instant::now();
    // The stages have PR_SET_PDEATHSIG: they stop when their supervisor dies.
    while stages.iter().any(|&pid| comm(pid).is_some()) && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let orphans = stages.iter().filter(|&&pid| comm(pid).is_some()).count();
    for &pid in &stages {
        signal(pid, libc::SIGKILL); // whatever outlived it, so the next run starts clean
    }
    std::thread::sleep(Duration::from_millis(300));
    let left = shm_files(first);
    // What the killed supervisor could not remove: nothing of that instance runs any more.
    super::run::remove_instance_files(
        &graspline_transport::TransportConfig::default().with_instance(first),
    );
    let t1 = Instant::now();
    let mut q = Pipeline::start(args, work, second, "sim")?;
    let (gap, _) = q.wait_forwarded(1, recovery + Duration::from_secs(20));
    let gap_s = gap.map(|_| t1.elapsed().as_secs_f64());
    let stopped_s = t1.duration_since(t0).as_secs_f64();
    let (forwarded, violations, _) = q.stop()?;
    Ok(FaultReport {
        fault: "kill_9_supervisor".into(),
        gap_to_next_good_pose_s: gap_s,
        forwarded,
        stale_or_invalid_forwarded: violations + p.violations,
        shm_leftovers: left,
        rss_before_kb: before,
        rss_after_kb: 0,
        note: format!(
            "{orphans} process(es) of the pipeline outlived the supervisor (all gone {stopped_s:.2} s after the kill); the gap is from starting a new run to its first pose"
        ),
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forwarded_pose_is_checked_for_age_finiteness_and_workspace() {
        let l = Limits::from_defaults();
        let ok = serde_json::json!({"forwarded": true, "e2e_latency_us": 8000, "base_position_m": [1.0, 0.0, 0.0]});
        assert!(!l.violates(&ok));
        for bad in [
            serde_json::json!({"e2e_latency_us": 250_000, "base_position_m": [1.0, 0.0, 0.0]}),
            serde_json::json!({"e2e_latency_us": null, "base_position_m": [1.0, 0.0, 0.0]}),
            serde_json::json!({"e2e_latency_us": 8000, "base_position_m": [5.0, 0.0, 0.0]}),
            serde_json::json!({"e2e_latency_us": 8000, "base_position_m": [1.0, null, 0.0]}),
            serde_json::json!({"e2e_latency_us": 8000}),
        ] {
            assert!(l.violates(&bad), "{bad}");
        }
    }

    #[test]
    fn the_tail_reads_only_complete_new_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.jsonl");
        let mut t = PoseTail::new(&path);
        assert!(t.read_new().is_empty());
        std::fs::write(&path, "{\"a\":1}\n{\"a\":").unwrap();
        assert_eq!(t.read_new().len(), 1);
        std::fs::write(&path, "{\"a\":1}\n{\"a\":2}\n").unwrap();
        let v = t.read_new();
        assert_eq!(v.len(), 1);
        assert_eq!(v[0]["a"], 2);
    }
}
