//! `recorder`: keeps what the pipeline saw and decided, in an MCAP file.
//!
//! It subscribes to frames, detections and poses like any other stage and never publishes,
//! so the pipeline runs the same with it or without it:
//! - **It never holds the camera up.** A frame sample is copied out of shared memory into
//!   a buffer of a fixed pool and released at once; encoding, compression and the disk are
//!   a writer thread's business, behind a bounded queue. When the pool is empty (the disk
//!   or the compressor is behind) the frame is not recorded and counted
//!   (`frames_dropped`): the camera's samples are never kept waiting for the disk.
//! - **Decimation** (`[recorder] every`): only frames whose id is a multiple of it are
//!   kept; every detection and pose is (they are small).
//! - **Compression** (`[recorder] compression`): zstd level 1 by default (about 2x on depth
//!   at about 200 MB/s here), lz4 or none; see `graspline_recording::Compression`.
//!
//! - **Black box** (`[recorder] ring_s`, see [`ring`]): only the last seconds are kept, in
//!   memory, and written on SIGUSR1 or (`record_on_refusal`) on a refused or unconfident
//!   pose.
//!
//! - **Live view** (`--view ADDR`): the same channels served over the Foxglove WebSocket
//!   protocol on a loopback address, beside the file or instead of it; every recorded item
//!   goes to it as it comes (the black box's ring is the file's).
//!
//! The file's channels and frames are documented in `graspline_recording`.

mod ring;

use std::path::Path;
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, TryRecvError, bounded};
use graspline_recording::{Compression, RecordingWriter, WriterStats};
use graspline_transport::{
    CallbackProgression, FrameSubscriber, MsgSubscriber, Node, TransportError, clock, drain,
    service, waitset,
};
use serde::{Deserialize, Serialize};
use shared_types::messages::{Detections, GraspPose, Pose3, RgbdFrame};

/// The `[recorder]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderConfig {
    /// Record every this-many-th frame (by frame id); detections and poses are all kept.
    pub every: u64,
    /// `zstd` (level 1), `zstd:LEVEL`, `lz4` or `none`.
    pub compression: String,
    /// Frames that may wait for the writer thread (each a frame-sized buffer, allocated once).
    pub queue_frames: usize,
    /// Run the recorder under `SCHED_IDLE` (both threads): it gets a core only when no
    /// pipeline stage wants one. Without it, three processes wake on each frame on a
    /// 2-core machine and the recorder's copy delays the detector's start (frame hop p50
    /// 157 -> 426 us, e2e p50 +1.0 ms measured here).
    pub idle_priority: bool,
    /// Black-box mode: keep only the last this-many seconds in memory and write them when
    /// asked (SIGUSR1, or a refused pose with `record_on_refusal`); 0 writes everything.
    pub ring_s: f64,
    /// Frames the black box holds at most (each a frame-sized buffer: 300 VGA frames are
    /// 460 MB), whatever `ring_s` says.
    pub ring_max_frames: usize,
    /// In black-box mode, write the ring when a pose is refused or below
    /// `refusal_min_confidence` (the arm's `min_confidence`).
    pub record_on_refusal: bool,
    pub refusal_min_confidence: f64,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            every: 1,
            compression: "zstd".into(),
            queue_frames: 8,
            idle_priority: true,
            ring_s: 0.0,
            ring_max_frames: 300,
            record_on_refusal: false,
            refusal_min_confidence: 0.5,
        }
    }
}

impl RecorderConfig {
    pub fn validate(&self) -> Result<Compression, String> {
        let mut p = Vec::new();
        if self.every == 0 {
            p.push("every = 0: record every N-th frame with N >= 1".to_string());
        }
        if !(1..=256).contains(&self.queue_frames) {
            p.push(format!("queue_frames = {}: use 1..=256", self.queue_frames));
        }
        if !(self.ring_s.is_finite() && (0.0..=600.0).contains(&self.ring_s)) {
            p.push(format!("ring_s = {}: seconds in [0, 600]", self.ring_s));
        }
        if !(1..=10_000).contains(&self.ring_max_frames) {
            p.push(format!(
                "ring_max_frames = {}: use 1..=10000",
                self.ring_max_frames
            ));
        }
        if self.record_on_refusal && self.ring_s == 0.0 {
            p.push(
                "record_on_refusal needs ring_s > 0 (without a ring every pose is recorded)".into(),
            );
        }
        let m = self.refusal_min_confidence;
        if !(m.is_finite() && (0.0..=1.0).contains(&m)) {
            p.push(format!(
                "refusal_min_confidence = {m}: a confidence in [0, 1]"
            ));
        }
        let c = self.compression.parse::<Compression>();
        if let Err(e) = &c {
            p.push(e.clone());
        }
        match (p.is_empty(), c) {
            (true, Ok(c)) => Ok(c),
            _ => Err(format!("[recorder] {}", p.join("; "))),
        }
    }
}

/// Counters written at exit.
#[derive(Debug, Default, Clone, Serialize)]
pub struct RecorderStats {
    pub frames_received: u64,
    /// Frames the recorder never saw (gaps in the frame ids): it runs at idle priority, so
    /// on a saturated machine the camera's newer frames replace ones it had not taken yet.
    pub frames_missed: u64,
    pub frames_recorded: u64,
    /// Left out by `every`.
    pub frames_decimated: u64,
    /// Not recorded because the writer was behind (its queue full).
    pub frames_dropped: u64,
    pub detections: u64,
    pub poses: u64,
    /// Detections and poses not recorded because the writer's queue was full.
    pub messages_dropped: u64,
    /// Black-box mode: times the ring was written (SIGUSR1 or a refused pose).
    pub ring_writes: u64,
    pub writer: WriterStats,
    pub file_bytes: u64,
    /// The first write error, after which nothing more was written.
    pub write_error: Option<String>,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecorderError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("{0}")]
    Config(String),
    #[error(transparent)]
    Recording(#[from] graspline_recording::RecordingError),
}

/// A frame copied out of shared memory.
pub(crate) struct FrameBuf {
    header: RgbdFrame,
    rgb: Vec<u8>,
    depth: Vec<u16>,
}

pub(crate) enum Item {
    Frame(FrameBuf),
    Detections(Detections),
    Pose(GraspPose, u64),
    /// Write the black box now (SIGUSR1).
    Flush,
}

/// Where the recorder writes: a file, a live view, or both.
pub struct Outputs<'a> {
    pub file: Option<&'a Path>,
    pub view: Option<std::net::SocketAddr>,
}

/// Writes `item` to `w` unless an earlier write failed; the first failure is kept.
fn write_item(w: &mut RecordingWriter, item: &Item, error: &mut Option<String>) {
    let r = match (&*error, item) {
        (Some(_), _) | (_, Item::Flush) => Ok(()),
        (None, Item::Frame(f)) => w.frame(&f.header, &f.rgb, &f.depth),
        (None, Item::Detections(d)) => w.detections(d),
        (None, Item::Pose(p, t)) => w.pose(p, *t),
    };
    if let Err(e) = r {
        tracing::error!("recording stopped: {e}");
        *error = Some(e.to_string());
    }
}

/// The writer thread: writes items until the channel closes (in black-box mode, keeps them
/// in the ring and writes it when asked), hands frame buffers back; a live view gets every
/// item at once. Returns the file writer's figures, the first error and how many times the
/// ring was written.
fn write_loop(
    mut file: Option<RecordingWriter>,
    mut live: Option<RecordingWriter>,
    items: Receiver<Item>,
    free: Sender<FrameBuf>,
    cfg: &RecorderConfig,
) -> (WriterStats, Option<String>, u64) {
    let mut error: Option<String> = None;
    // A viewer that cannot be served is logged, not a reason to stop the file.
    let mut live_error: Option<String> = None;
    let mut ring = (cfg.ring_s > 0.0).then(|| ring::Ring::new(cfg.ring_s, cfg.ring_max_frames));
    let (mut evicted, mut ring_writes) = (Vec::new(), 0u64);
    let write = |w: &mut Option<RecordingWriter>, item: Item, error: &mut Option<String>| {
        if let Some(w) = w {
            write_item(w, &item, error);
        }
        if let Item::Frame(f) = item {
            let _ = free.try_send(f);
        }
    };
    for item in items {
        if let Some(l) = &mut live {
            write_item(l, &item, &mut live_error);
        }
        let Some(ring) = &mut ring else {
            write(&mut file, item, &mut error);
            continue;
        };
        let flush = match &item {
            Item::Flush => true,
            Item::Pose(p, _) => {
                cfg.record_on_refusal && ring::worth_keeping(p, cfg.refusal_min_confidence)
            }
            _ => false,
        };
        if !matches!(item, Item::Flush) {
            ring.push(item, &mut evicted);
            for e in evicted.drain(..) {
                if let Item::Frame(f) = e {
                    let _ = free.try_send(f);
                }
            }
        }
        if flush && ring.len() > 0 {
            tracing::info!(items = ring.len(), "writing the black box");
            ring_writes += 1;
            for kept in ring.drain() {
                write(&mut file, kept, &mut error);
            }
        }
    }
    if let Some(l) = live {
        let _ = l.finish();
    }
    let Some(w) = file else {
        return (WriterStats::default(), None, ring_writes);
    };
    let stats = w.stats;
    if error.is_none()
        && let Err(e) = w.finish()
    {
        tracing::error!("finishing the recording: {e}");
        error = Some(e.to_string());
    }
    (stats, error, ring_writes)
}

/// Set by SIGUSR1: write the black box.
static FLUSH_REQUESTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// SIGUSR1 writes the black box instead of ending the process (its default). iceoryx2
/// installs handlers of its own for SIGUSR1 when it waits, so a handler would not last: the
/// signal is blocked in this thread (and so in every thread started after) and taken by a
/// thread of its own with `sigwait`, which sets a flag the loop reads on its next wake-up.
fn take_sigusr1() -> std::io::Result<()> {
    // SAFETY: a zeroed sigset_t initialised by sigemptyset; pthread_sigmask and sigwait get
    // valid pointers to it.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGUSR1);
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc != 0 {
            return Err(std::io::Error::from_raw_os_error(rc));
        }
        std::thread::Builder::new()
            .name("sigusr1".into())
            .spawn(move || {
                loop {
                    let mut sig = 0;
                    if libc::sigwait(&set, &mut sig) == 0 && sig == libc::SIGUSR1 {
                        FLUSH_REQUESTED.store(true, std::sync::atomic::Ordering::SeqCst);
                    }
                }
            })?;
    }
    Ok(())
}

/// Puts this thread (and the threads it starts) under `SCHED_IDLE`; logs when the kernel
/// refuses (the recorder then runs at normal priority).
fn set_idle_priority() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: a valid sched_param for this thread (pid 0); no memory is shared.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) };
    if rc != 0 {
        tracing::warn!(
            "SCHED_IDLE refused ({}); recording at normal priority",
            std::io::Error::last_os_error()
        );
    }
}

/// Records until SIGINT / SIGTERM into `out`, with the camera mount `base_from_camera`.
pub fn run(
    node: &Node,
    cfg: &RecorderConfig,
    out: Outputs,
    base_from_camera: Pose3,
) -> Result<RecorderStats, RecorderError> {
    let compression = cfg.validate().map_err(RecorderError::Config)?;
    if out.file.is_none() && out.view.is_none() {
        return Err(RecorderError::Config(
            "nothing to write to: give --out FILE.mcap, --view ADDR or both".into(),
        ));
    }
    // Before the view's server starts its threads, so that they run at idle priority too.
    if cfg.idle_priority {
        set_idle_priority();
    }
    let wall_offset_ns = clock::wall_minus_monotonic_ns();
    let writer = out
        .file
        .map(|f| RecordingWriter::create(f, compression, wall_offset_ns, base_from_camera))
        .transpose()?;
    let live = out
        .view
        .map(|a| RecordingWriter::live(a, wall_offset_ns, base_from_camera))
        .transpose()?;
    if let Some(l) = &live {
        tracing::info!(url = %l.path().display(), "live view: connect Foxglove to this URL");
    }
    let frames: FrameSubscriber = node.frame_subscriber(service::FRAMES)?;
    let detections: MsgSubscriber<Detections> = node.subscriber(service::DETECTIONS)?;
    let poses: MsgSubscriber<GraspPose> = node.subscriber(service::POSES)?;
    // Frames and small messages share one queue, so the file keeps their arrival order;
    // its length bounds the frames waiting (the pool), the rest is headroom for the small.
    let (tx, rx) = bounded::<Item>(cfg.queue_frames * 4);
    // The black box holds its frames' buffers too.
    let pool = cfg.queue_frames
        + if cfg.ring_s > 0.0 {
            cfg.ring_max_frames
        } else {
            0
        };
    let (free_tx, free_rx) = bounded::<FrameBuf>(pool);
    let mut allocated = 0usize;
    let writer_cfg = cfg.clone();
    // Before any thread starts, so that all of them have SIGUSR1 blocked.
    take_sigusr1().map_err(|e| RecorderError::Config(format!("SIGUSR1: {e}")))?;
    let thread = std::thread::Builder::new()
        .name("mcap-writer".into())
        .spawn(move || write_loop(writer, live, rx, free_tx, &writer_cfg))
        .map_err(|e| RecorderError::Config(format!("starting the writer thread: {e}")))?;
    let mut stats = RecorderStats::default();
    let mut seq = graspline_transport::SeqTracker::default();
    let ws = waitset()?;
    let mut watchdog = graspline_node::Watchdog::from_env();
    let _watchdog_wake = watchdog.attach(&ws)?;
    let attach = |e: graspline_transport::iceoryx2::waitset::WaitSetAttachmentError| {
        TransportError::WaitSet(e.to_string())
    };
    let _g_frames = ws.attach_notification(frames.listener()).map_err(attach)?;
    let _g_det = ws
        .attach_notification(detections.listener())
        .map_err(attach)?;
    let _g_poses = ws.attach_notification(poses.listener()).map_err(attach)?;
    let shown = out
        .file
        .map_or_else(String::new, |f| f.display().to_string());
    tracing::info!(out = %shown, every = cfg.every, compression = %cfg.compression, ring_s = cfg.ring_s, "recorder ready");
    watchdog.ready();
    let mut take = |stats: &mut RecorderStats| -> Result<(), TransportError> {
        while let Some(s) = frames.receive()? {
            stats.frames_received += 1;
            let h = *s.user_header();
            stats.frames_missed += seq.observe(h.frame_id);
            if h.frame_id % cfg.every != 0 {
                stats.frames_decimated += 1;
                continue;
            }
            let (Ok(rgb), Ok(depth)) = (h.rgb(s.payload()), h.depth(s.payload())) else {
                // A malformed frame: the estimator reports it; nothing to keep.
                continue;
            };
            let buf = match free_rx.try_recv() {
                Ok(b) => Some(b),
                Err(TryRecvError::Empty) if allocated < pool => {
                    allocated += 1;
                    Some(FrameBuf {
                        header: h,
                        rgb: Vec::new(),
                        depth: Vec::new(),
                    })
                }
                Err(_) => None,
            };
            let Some(mut b) = buf else {
                stats.frames_dropped += 1;
                continue;
            };
            b.header = h;
            b.rgb.clear();
            b.rgb.extend_from_slice(rgb);
            b.depth.clear();
            b.depth.extend_from_slice(depth);
            drop(s);
            match tx.try_send(Item::Frame(b)) {
                Ok(()) => stats.frames_recorded += 1,
                Err(_) => stats.frames_dropped += 1,
            }
        }
        while let Some(d) = detections.receive()? {
            stats.detections += 1;
            if tx.try_send(Item::Detections(d)).is_err() {
                stats.messages_dropped += 1;
            }
        }
        while let Some(p) = poses.receive()? {
            stats.poses += 1;
            if tx.try_send(Item::Pose(p, clock::monotonic_ns())).is_err() {
                stats.messages_dropped += 1;
            }
        }
        Ok(())
    };
    loop {
        watchdog.tick();
        let r = ws
            .wait_and_process_once(|_| CallbackProgression::Continue)
            .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        drain(frames.listener());
        drain(detections.listener());
        drain(poses.listener());
        take(&mut stats)?;
        if FLUSH_REQUESTED.load(std::sync::atomic::Ordering::SeqCst)
            && tx.try_send(Item::Flush).is_ok()
        {
            tracing::info!("SIGUSR1: black box requested");
            FLUSH_REQUESTED.store(false, std::sync::atomic::Ordering::SeqCst);
        }
        if graspline_transport::stop_requested(r) {
            break;
        }
    }
    // What arrived while stopping goes in too; then the writer finishes the file.
    std::thread::sleep(Duration::from_millis(20));
    take(&mut stats)?;
    // `take` borrows `tx`; its last use ends the borrow, and the writer sees the end.
    drop(tx);
    let (writer, error, ring_writes) = thread.join().unwrap_or_else(|_| {
        (
            WriterStats::default(),
            Some("the writer thread panicked".into()),
            0,
        )
    });
    stats.writer = writer;
    stats.write_error = error;
    stats.ring_writes = ring_writes;
    stats.file_bytes = out
        .file
        .and_then(|f| std::fs::metadata(f).ok())
        .map_or(0, |m| m.len());
    tracing::info!(
        frames = stats.frames_recorded,
        missed = stats.frames_missed,
        dropped = stats.frames_dropped,
        poses = stats.poses,
        mb = stats.file_bytes as f64 / 1e6,
        "recorder stopped"
    );
    Ok(stats)
}
