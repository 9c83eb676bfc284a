//! Why a detection after an idle gap costs more than one back to back, and what each cure
//! costs: runs the shipped detector on a 640x480 frame `FRAMES` times with a gap between
//! inferences (as a camera at a given rate leaves), under several keep-warm strategies, and
//! prints per strategy the inference p50 / p90 and the process CPU per frame (getrusage),
//! so latency and CPU can be traded with the numbers side by side.
//!
//! cargo run --release -p graspline-detection --example cadence -- [GAP_MS] [FRAMES] [NAME] [MODEL]
//!
//! Strategies (each also with ONNX Runtime's own spinning where it says `ort-spin`):
//! - `back-to-back`: no gap, the floor;
//! - `plain`: sleep, infer (the product before);
//! - `ort-spin`: ORT's intra-op threads spin between parallel sections (and through the
//!   gap); `in-run`: only inside a run (`spin_stops_after_run`);
//! - `spin W`: the calling thread sleeps until W ms before the frame is due, then busy-waits;
//! - `spin-all W`: as `spin W` with every core spinning (a spinner thread per other core);
//! - `dma`: /dev/cpu_dma_latency held at 0 us (PM QoS), where the process may open it;
//! - `one-thread`: one intra-op thread (no pool wake-up at all);
//! - `warm-up W`: a throw-away inference W ms before the frame is due.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use graspline_detection::{AdapterKind, Detector, DetectorConfig, OrtDetector, RgbView};

fn cpu_s() -> f64 {
    let mut u = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage writes a rusage into the pointer it is given.
    unsafe { libc::getrusage(libc::RUSAGE_SELF, u.as_mut_ptr()) };
    // SAFETY: zero-initialised and filled by getrusage.
    let u = unsafe { u.assume_init() };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

struct Strategy {
    name: String,
    spin_ms: f64,
    spin_all: bool,
    ort_spin: bool,
    /// ORT spins inside a run only (`spin_stops_after_run`).
    stop: bool,
    /// `spin_ms` is instead a period in microseconds: a thread (per core with `spin_all`)
    /// wakes that often, all the time, and does nothing.
    tick: bool,
    threads: usize,
    dma: bool,
    gap: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let gap_ms: f64 = args.next().map_or(Ok(33.3), |s| s.parse())?;
    let frames: usize = args.next().map_or(Ok(300), |s| s.parse())?;
    // Only the strategies whose name contains this.
    let only = args.next().unwrap_or_default();
    let model = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/drill_detector.onnx")
    });
    let (w, h) = (640u32, 480u32);
    let frame: Vec<u8> = (0..w * h * 3)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
        .collect();
    let view = RgbView::packed(&frame, w, h);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let s = |name: &str, spin_ms, spin_all, ort_spin, threads, dma, gap| Strategy {
        name: name.into(),
        spin_ms,
        spin_all,
        ort_spin,
        stop: name.contains("in-run"),
        tick: name.starts_with("tick"),
        threads,
        dma,
        gap,
    };
    let strategies = [
        s("back-to-back", 0.0, false, false, 2, false, false),
        s("plain", 0.0, false, false, 2, false, true),
        s("one-thread", 0.0, false, false, 1, false, true),
        s(
            "one-thread back-to-back",
            0.0,
            false,
            false,
            1,
            false,
            false,
        ),
        s("ort-spin", 0.0, false, true, 2, false, true),
        s("ort-spin in-run", 0.0, false, true, 2, false, true),
        s(
            "ort-spin in-run back-to-back",
            0.0,
            false,
            true,
            2,
            false,
            false,
        ),
        s("dma", 0.0, false, false, 2, true, true),
        s("spin 1", 1.0, false, false, 2, false, true),
        s("spin 2", 2.0, false, false, 2, false, true),
        s("spin-all 1", 1.0, true, false, 2, false, true),
        s("spin-all 2", 2.0, true, false, 2, false, true),
        s("spin-all 1 + ort-spin", 1.0, true, true, 2, false, true),
        s("spin-all 5", 5.0, true, false, 2, false, true),
        s("spin-all 15", 15.0, true, false, 2, false, true),
        s("spin-all whole gap", 1e9, true, false, 2, false, true),
        s("warm-up 8", -8.0, false, false, 2, false, true),
        s("warm-up 6", -6.0, false, false, 2, false, true),
        s("warm-up 5", -5.0, false, false, 2, false, true),
        s("warm-up 6 one-thread", -6.0, false, false, 1, false, true),
        s("warm-up 8 one-thread", -8.0, false, false, 1, false, true),
        s("tick 1000us", 1000.0, false, false, 2, false, true),
        s("tick 300us", 300.0, false, false, 2, false, true),
        s("tick 100us", 100.0, false, false, 2, false, true),
        s("tick-all 300us", 300.0, true, false, 2, false, true),
        s("plain (again)", 0.0, false, false, 2, false, true),
    ];
    println!(
        "gap {gap_ms} ms, {frames} frames each, {cores} cores; CPU: {}",
        std::fs::read_to_string("/proc/cpuinfo")
            .unwrap_or_default()
            .lines()
            .find(|l| l.starts_with("model name"))
            .unwrap_or("?")
    );
    println!(
        "{:<24} {:>8} {:>8} {:>14} {:>14}",
        "strategy", "p50 ms", "p90 ms", "CPU ms/frame", "CPU % of core"
    );
    let chosen: Vec<&Strategy> = strategies
        .iter()
        .filter(|s| s.name.contains(&only))
        .collect();
    // Rounds, each strategy in turn: this VM's neighbours come and go, and interleaving
    // spreads that over every strategy alike.
    let rounds = 4;
    let mut results: Vec<Round> = vec![(Vec::new(), 0.0, 0.0); chosen.len()];
    for _ in 0..rounds {
        for (st, acc) in chosen.iter().zip(results.iter_mut()) {
            let Some((lat, cpu, wall)) = round(st, &model, &view, gap_ms, frames / rounds, cores)?
            else {
                continue;
            };
            acc.0.extend(lat);
            acc.1 += cpu;
            acc.2 += wall;
        }
    }
    for (st, (lat, cpu, wall)) in chosen.iter().zip(results.iter_mut()) {
        if lat.is_empty() {
            continue;
        }
        let n = lat.len() as f64;
        println!(
            "{:<24} {:>8.2} {:>8.2} {:>14.2} {:>14.1}",
            st.name,
            pct(lat, 0.5),
            pct(lat, 0.9),
            *cpu / n * 1e3,
            *cpu / *wall * 100.0
        );
    }
    Ok(())
}

/// Latencies (ms), CPU seconds, wall seconds.
type Round = (Vec<f64>, f64, f64);

/// One round of `frames` inferences under `st` on a freshly loaded detector (an ORT session
/// that spins would otherwise keep spinning through the other strategies' rounds).
/// Returns the latencies (ms), the CPU seconds and the wall seconds, or `None` when the
/// strategy cannot run here.
fn round(
    st: &Strategy,
    model: &std::path::Path,
    view: &RgbView<'_>,
    gap_ms: f64,
    frames: usize,
    cores: usize,
) -> Result<Option<Round>, Box<dyn std::error::Error>> {
    let mut cfg = DetectorConfig::new(model, AdapterKind::Graspline);
    cfg.intra_op_threads = st.threads;
    cfg.intra_op_spinning = st.ort_spin;
    cfg.spin_stops_after_run = st.stop;
    let mut det = OrtDetector::new(cfg)?;
    for _ in 0..20 {
        det.detect(view)?;
    }
    let _dma = if st.dma {
        use std::io::Write;
        match std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/cpu_dma_latency")
        {
            Ok(mut f) => {
                f.write_all(&0i32.to_ne_bytes())?;
                Some(f)
            }
            Err(e) => {
                println!("{:<24} /dev/cpu_dma_latency: {e}", st.name);
                return Ok(None);
            }
        }
    } else {
        None
    };
    let spinning = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let tickers: Vec<_> = (0..match (st.tick, st.spin_all) {
        (false, _) => 0,
        (true, false) => 1,
        (true, true) => cores,
    })
        .map(|_| {
            let stop = stop.clone();
            let period = Duration::from_secs_f64(st.spin_ms * 1e-6);
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(period);
                }
            })
        })
        .collect();
    let spinners: Vec<_> = (1..if st.spin_all && !st.tick { cores } else { 1 })
        .map(|_| {
            let (spinning, stop) = (spinning.clone(), stop.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    if spinning.load(Ordering::Relaxed) {
                        std::hint::spin_loop();
                    } else {
                        std::thread::sleep(Duration::from_micros(200));
                    }
                }
            })
        })
        .collect();
    let period = Duration::from_secs_f64(gap_ms / 1000.0);
    let spin_ms = if st.tick { 0.0 } else { st.spin_ms };
    let spin = Duration::from_secs_f64(spin_ms.max(0.0).min(gap_ms) / 1000.0);
    let warm_up = Duration::from_secs_f64((-st.spin_ms).max(0.0) / 1000.0);
    let mut lat = Vec::with_capacity(frames);
    let c0 = cpu_s();
    let t0 = Instant::now();
    let mut due = Instant::now() + period;
    for _ in 0..frames {
        if st.gap && !warm_up.is_zero() {
            if let Some(sleep) = (due - warm_up).checked_duration_since(Instant::now()) {
                std::thread::sleep(sleep);
            }
            std::hint::black_box(det.detect(view)?);
        }
        if st.gap {
            if let Some(sleep) = (due - spin).checked_duration_since(Instant::now()) {
                std::thread::sleep(sleep);
            }
            spinning.store(spin_ms > 0.0, Ordering::Relaxed);
            while Instant::now() < due {
                std::hint::spin_loop();
            }
            spinning.store(false, Ordering::Relaxed);
        }
        let t = Instant::now();
        std::hint::black_box(det.detect(view)?);
        lat.push(t.elapsed().as_secs_f64() * 1e3);
        due += period;
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_s() - c0;
    stop.store(true, Ordering::Relaxed);
    for s in spinners.into_iter().chain(tickers) {
        let _ = s.join();
    }
    Ok(Some((lat, cpu, wall)))
}
