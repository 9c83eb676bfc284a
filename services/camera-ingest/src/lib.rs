//! `camera-ingest`: the one writer of the frame service.
//!
//! Each frame is written exactly once, straight into a loaned shared-memory sample
//! ([`Ingest::step`]: `loan` → write the planes in place → `send`, counting frames that reached
//! no subscriber), and then read in place by every later stage. A simulated or labelled
//! frame's ground truth travels in its header.
//!
//! Sources ([`SourceSpec`]):
//! - `sim`: the synthetic camera, which is the reference driver `sim-camera` (beside this
//!   executable) run through the driver protocol below: camera-ingest carries no simulator.
//!   It reads its scenes from the configuration's `[sim_camera]` section.
//! - `dir:PATH`: a frame directory (`graspline sim --out`), decoded frame by frame at `fps`.
//! - `driver:CMD`: an external camera driver process, started here with `sh -c CMD`; it
//!   publishes raw frames on the driver service (see [`driver`] for the protocol) and
//!   camera-ingest republishes each one, so the rest of the pipeline never depends on the
//!   driver's process. `sim-camera` is the reference driver.

pub mod driver;
mod source;

use std::time::{Duration, Instant};

use graspline_transport::{
    FramePublisher, Node, Tick, TransportConfig, TransportError, clock, drain, service, wait_tick,
    waitset,
};
use serde::{Deserialize, Serialize};
use shared_types::CameraIntrinsics;
use shared_types::messages::{FrameError, FrameLayout, FrameTruth, RgbdFrame};

pub use source::{SourceError, SourceSpec, TimedSource};

/// The `[camera]` section of the configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// `sim`, `dir:PATH` or `driver:CMD` (see [`SourceSpec`]).
    pub source: String,
    /// Frames per second of a `dir:` source (a driver, `sim` included, sets its own rate;
    /// it gets this value in `$GRASPLINE_FPS`).
    pub fps: f64,
    /// Replay a frame directory from the start when it ends (otherwise stop).
    pub dir_loop: bool,
    /// The camera's calibration, replacing the intrinsics a source reports (e.g. a driver
    /// that only knows the factory values). Its width and height must match the frames.
    pub intrinsics: Option<CameraIntrinsics>,
    /// Before the first frame, wait up to this long for `expect_subscribers` frame
    /// subscribers, so that no frame goes to nobody. 0: don't.
    pub wait_for_subscribers_s: f64,
    /// Frame subscribers to wait for: 2 (detector, grasp estimator); `graspline run
    /// --record` asks for 3 (and the recorder). At most `[transport] frame_subscribers`.
    pub expect_subscribers: usize,
    /// Speed of an `mcap:` replay against its recorded rate (2 = twice as fast).
    pub replay_speed: f64,
    /// A driver frame whose `capture_time_ns` is further than this from camera-ingest's own
    /// `CLOCK_MONOTONIC` when it arrives (older, or in the future) is refused and counted
    /// (`bad_capture_time`): a driver stamping another clock would otherwise make every
    /// pose look fresh, or stale, downstream.
    pub max_capture_skew_ms: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            source: "sim".into(),
            fps: 30.0,
            dir_loop: true,
            intrinsics: None,
            wait_for_subscribers_s: 5.0,
            expect_subscribers: 2,
            replay_speed: 1.0,
            max_capture_skew_ms: 500.0,
        }
    }
}

impl CameraConfig {
    /// Every problem of the section at once.
    pub fn validate(&self) -> Result<(), String> {
        let mut p = Vec::new();
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            p.push(format!(
                "fps = {}: frames per second in (0, 1000]",
                self.fps
            ));
        }
        let w = self.wait_for_subscribers_s;
        if !(w.is_finite() && (0.0..=60.0).contains(&w)) {
            p.push(format!("wait_for_subscribers_s = {w}: seconds in [0, 60]"));
        }
        let k = self.max_capture_skew_ms;
        if !(k.is_finite() && k > 0.0 && k <= 60_000.0) {
            p.push(format!(
                "max_capture_skew_ms = {k}: milliseconds in (0, 60000]"
            ));
        }
        if let Err(e) = self.source.parse::<SourceSpec>() {
            p.push(e);
        }
        if !(1..=16).contains(&self.expect_subscribers) {
            p.push(format!(
                "expect_subscribers = {}: 1..=16 (and at most [transport] frame_subscribers)",
                self.expect_subscribers
            ));
        }
        let r = self.replay_speed;
        if !(r.is_finite() && r > 0.0 && r <= 100.0) {
            p.push(format!("replay_speed = {r}: a factor in (0, 100]"));
        }
        if let Some(k) = &self.intrinsics
            && let Err(e) = k.validate()
        {
            p.push(format!("intrinsics: {}", e.0));
        }
        match p.is_empty() {
            true => Ok(()),
            false => Err(format!("[camera] {}", p.join("; "))),
        }
    }
}

/// Counters written at exit (`--stats-out`).
#[derive(Debug, Default, Clone, Serialize)]
pub struct IngestStats {
    pub frames_sent: u64,
    /// Frames whose `send` reached no subscriber.
    pub undelivered: u64,
    /// Frames a source could not produce (unreadable file, ...).
    pub source_errors: u64,
    /// Driver frames replaced by a newer one before camera-ingest took them.
    pub driver_frames_skipped: u64,
    /// Driver frames refused (layout version, size, planes, intrinsics).
    pub bad_driver_frames: u64,
    /// Driver frames refused because their capture time is not on this clock (see
    /// `max_capture_skew_ms`).
    pub bad_capture_time: u64,
}

/// Why a frame could not be published.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The frame's header or planes do not match its size.
    #[error("bad frame: {0}")]
    Frame(#[from] FrameError),
    /// The frame's size differs from the one the publisher was created for.
    #[error("frame size {width}x{height} differs from the stream's {stream_width}x{stream_height}")]
    SizeChanged {
        width: u32,
        height: u32,
        stream_width: u32,
        stream_height: u32,
    },
}

/// The planes of one frame.
pub enum Planes<'a> {
    /// Separate RGB8 and depth16 buffers (simulator, frame directory).
    Separate { rgb: &'a [u8], depth: &'a [u16] },
    /// A whole payload in [`shared_types::messages::FrameLayout`] order (a driver's sample).
    Payload(&'a [u8]),
}

/// One frame as a source hands it over.
pub struct FrameInput<'a> {
    pub intrinsics: CameraIntrinsics,
    pub capture_time_ns: u64,
    pub source_seq: u64,
    pub truth: FrameTruth,
    pub planes: Planes<'a>,
}

/// How [`Ingest::wait_for_subscribers`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waited {
    Ready,
    TimedOut,
    /// SIGINT / SIGTERM arrived: stop.
    Stop,
}

/// What one step did.
#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    pub frame_id: u64,
    pub delivered: usize,
}

/// The stage: owns the frame publisher.
pub struct Ingest {
    calibration: Option<CameraIntrinsics>,
    frames: FramePublisher,
    size: (u32, u32),
    ids: graspline_transport::FrameIds,
    pub stats: IngestStats,
}

impl Ingest {
    /// Creates the publishers for frames of `intrinsics`' size (all shared memory is mapped
    /// here). `calibration`, when given, replaces every frame's intrinsics.
    pub fn new(
        node: &Node,
        intrinsics: &CameraIntrinsics,
        calibration: Option<CameraIntrinsics>,
    ) -> Result<Self, TransportError> {
        if let Some(c) = calibration {
            c.validate()
                .map_err(|e| TransportError::Config(format!("[camera] intrinsics: {e}")))?;
        }
        if let Some(c) = calibration
            && (c.width, c.height) != (intrinsics.width, intrinsics.height)
        {
            return Err(TransportError::Config(format!(
                "[camera] intrinsics are for {}x{} but the source delivers {}x{}",
                c.width, c.height, intrinsics.width, intrinsics.height
            )));
        }
        let frames = node.frame_publisher(service::FRAMES, intrinsics.width, intrinsics.height)?;
        tracing::info!(
            width = intrinsics.width,
            height = intrinsics.height,
            frame_bytes = frames.max_bytes(),
            shm_bytes = node
                .config()
                .frame_segment_bytes(intrinsics.width, intrinsics.height),
            "frame service ready"
        );
        Ok(Self {
            calibration,
            frames,
            size: (intrinsics.width, intrinsics.height),
            ids: graspline_transport::FrameIds::new(clock::monotonic_ns()),
            stats: IngestStats::default(),
        })
    }

    /// Waits up to `timeout` until `count` subscribers are registered on the frame service,
    /// then a little longer for them to connect, pinging the watchdog meanwhile. Returns
    /// [`Waited::Stop`] on SIGINT / SIGTERM: iceoryx2 hands a termination request out once,
    /// so the caller must stop then, not wait for its next wait to see it.
    pub fn wait_for_subscribers(
        &self,
        node: &Node,
        watchdog: &mut graspline_node::Watchdog,
        count: usize,
        timeout: Duration,
    ) -> Waited {
        let t0 = Instant::now();
        let mut settle = None;
        loop {
            watchdog.tick();
            if node.termination_requested(Duration::from_millis(20)) {
                return Waited::Stop;
            }
            match settle {
                // They connect when the notifier-created event wakes them.
                Some(t) if Instant::now() >= t => return Waited::Ready,
                Some(_) => continue,
                None => {}
            }
            if self.frames.subscriber_count() >= count {
                settle = Some(Instant::now() + Duration::from_millis(150));
            } else if t0.elapsed() >= timeout {
                tracing::warn!(
                    have = self.frames.subscriber_count(),
                    want = count,
                    "starting without all frame subscribers"
                );
                return Waited::TimedOut;
            }
        }
    }

    /// Publishes one frame: loan, write both planes in place, send, notify.
    pub fn step(&mut self, input: FrameInput<'_>) -> Result<StepReport, StepError> {
        let mut k = input.intrinsics;
        if (k.width, k.height) != self.size {
            return Err(StepError::SizeChanged {
                width: k.width,
                height: k.height,
                stream_width: self.size.0,
                stream_height: self.size.1,
            });
        }
        if let Some(c) = self.calibration {
            k = c;
        }
        // The planes are checked before the frame takes an id, so a refused frame is not
        // counted downstream as one that was skipped.
        let l = FrameLayout::for_size(k.width, k.height);
        let (payload_bytes, planes_fit) = match &input.planes {
            Planes::Separate { rgb, depth } => (
                rgb.len() + depth.len() * 2,
                rgb.len() == l.rgb_len_bytes && depth.len() * 2 == l.depth_len_bytes,
            ),
            Planes::Payload(p) => (p.len(), p.len() == l.total_bytes),
        };
        if !planes_fit {
            return Err(StepError::Frame(FrameError::Planes { payload_bytes }));
        }
        let frame_id = self.ids.next(clock::monotonic_ns());
        let span = tracing::info_span!("frame", id = frame_id);
        let _entered = span.enter();
        let mut header = RgbdFrame::new(k);
        header.frame_id = frame_id;
        header.source_seq = input.source_seq;
        header.capture_time_ns = input.capture_time_ns;
        header.truth = input.truth;
        header.truth.frame_id = frame_id;
        let mut loan = self.frames.loan(&header)?;
        match input.planes {
            Planes::Separate { rgb, depth } => loan.write_planes(rgb, depth),
            Planes::Payload(p) => loan.write_payload(p),
        }
        let delivered = self.frames.send(loan)?;
        self.stats.frames_sent += 1;
        if delivered == 0 {
            self.stats.undelivered += 1;
        }
        tracing::trace!(delivered, "frame sent");
        Ok(StepReport {
            frame_id,
            delivered,
        })
    }
}

/// Everything `run` needs.
pub struct RunOptions {
    pub transport: TransportConfig,
    pub camera: CameraConfig,
    pub source: SourceSpec,
    /// Stop after this many frames.
    pub max_frames: Option<u64>,
    /// Passed to a driver process (`$GRASPLINE_CONFIG`).
    pub config_path: Option<std::path::PathBuf>,
}

/// Runs camera-ingest until SIGINT / SIGTERM, the end of the source, or `max_frames`.
pub fn run(opts: &RunOptions) -> anyhow::Result<IngestStats> {
    let node = Node::new(&opts.transport, "camera-ingest")?;
    match &opts.source {
        SourceSpec::Driver(cmd) => driver::run(&node, opts, cmd),
        SourceSpec::Sim => {
            let exe = graspline_assets::sibling_binary("sim-camera")?;
            driver::run(&node, opts, &shell_quote(&exe.to_string_lossy()))
        }
        timed => {
            let mut src = TimedSource::open(timed, &opts.camera)?;
            run_timed(&node, opts, &mut src)
        }
    }
}

fn run_timed(node: &Node, opts: &RunOptions, src: &mut TimedSource) -> anyhow::Result<IngestStats> {
    let k = src.intrinsics();
    let mut ingest = Ingest::new(node, &k, opts.camera.intrinsics)?;
    let ws = waitset()?;
    // systemd's watchdog (Type=notify): the loop wakes at least this often to ping.
    let mut watchdog = graspline_node::Watchdog::from_env();
    let _watchdog_wake = watchdog.attach(&ws)?;
    let fps = src.fps(&opts.camera);
    let tick = ws
        .attach_interval(Duration::from_secs_f64(1.0 / fps))
        .map_err(|e| TransportError::WaitSet(e.to_string()))?;

    if opts.camera.wait_for_subscribers_s > 0.0
        && ingest.wait_for_subscribers(
            node,
            &mut watchdog,
            opts.camera.expect_subscribers,
            Duration::from_secs_f64(opts.camera.wait_for_subscribers_s),
        ) == Waited::Stop
    {
        log_summary(&ingest.stats);
        return Ok(ingest.stats.clone());
    }
    tracing::info!(source = %opts.source, fps, "streaming");
    // Frames in a row that could not be published.
    let mut failing = 0usize;
    watchdog.ready();
    loop {
        watchdog.tick();
        if opts
            .max_frames
            .is_some_and(|n| ingest.stats.frames_sent >= n)
        {
            break;
        }
        match wait_tick(&ws, &tick)? {
            Tick::Stop => break,
            Tick::Other => continue,
            Tick::Due => {}
        }
        match src.next_frame() {
            Ok(Some(f)) => {
                let input = FrameInput {
                    intrinsics: k,
                    capture_time_ns: clock::monotonic_ns(),
                    source_seq: f.seq,
                    truth: f.truth,
                    planes: Planes::Separate {
                        rgb: f.rgb,
                        depth: f.depth,
                    },
                };
                match ingest.step(input) {
                    Ok(_) => failing = 0,
                    Err(StepError::Transport(e)) => return Err(e.into()),
                    Err(e) => {
                        failing += 1;
                        ingest.stats.source_errors += 1;
                        if ingest.stats.source_errors.is_power_of_two() {
                            tracing::warn!(
                                count = ingest.stats.source_errors,
                                "frame dropped: {e}"
                            );
                        }
                    }
                }
            }
            Ok(None) => {
                tracing::info!("source ended");
                break;
            }
            Err(e) => {
                failing += 1;
                ingest.stats.source_errors += 1;
                if ingest.stats.source_errors.is_power_of_two() {
                    tracing::warn!(count = ingest.stats.source_errors, "source: {e}");
                }
            }
        }
        // A whole pass of a looped directory without one good frame will never get better.
        if failing >= src.frames_per_pass().max(1) {
            anyhow::bail!(
                "{}: none of its {} frames could be published ({} errors)",
                opts.source,
                src.frames_per_pass(),
                ingest.stats.source_errors
            );
        }
    }
    log_summary(&ingest.stats);
    Ok(ingest.stats.clone())
}

fn log_summary(s: &IngestStats) {
    tracing::info!(
        sent = s.frames_sent,
        undelivered = s.undelivered,
        source_errors = s.source_errors,
        driver_skipped = s.driver_frames_skipped,
        bad_driver_frames = s.bad_driver_frames,
        bad_capture_time = s.bad_capture_time,
        "camera-ingest stopped"
    );
}

/// `s` as one word for `sh -c`.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// Used by the driver loop.
pub(crate) fn drain_listener(l: &graspline_transport::Listener<graspline_transport::Ipc>) {
    drain(l);
}
