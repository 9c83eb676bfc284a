//! The driver protocol: how a depth-camera driver process hands frames to camera-ingest.
//!
//! camera-ingest starts the driver with `sh -c "exec CMD"` (so `CMD` may carry arguments), in
//! its own process group, with this
//! environment:
//!
//! | variable | meaning |
//! |---|---|
//! | `GRASPLINE_INSTANCE` | the iceoryx2 instance: file prefix `gl_<instance>_` |
//! | `GRASPLINE_IOX2_ROOT` | iceoryx2 root directory; the instance's records are in `<root>/<instance>/` |
//! | `GRASPLINE_DRIVER_SERVICE` | `graspline/driver/frames` |
//! | `GRASPLINE_FPS` | the configured frame rate (a hint) |
//! | `GRASPLINE_CONFIG` | the pipeline's TOML file, when there is one |
//!
//! The driver opens (or creates) the publish-subscribe service `GRASPLINE_DRIVER_SERVICE`
//! with payload `[u8]` (type name `u8`), user header `graspline.RgbdFrame.v2`
//! ([`RgbdFrame`], `#[repr(C)]`), payload alignment 64, history 0, subscriber buffer 1,
//! 1 subscriber, 1 borrowed sample, exactly 1 publisher (the driver), safe overflow, and the attribute
//! `graspline.layout = 2`; and the event service of the same name. For each frame it loans
//! a slice of [`FrameLayout::for_size`] bytes, fills the header (`layout_version`,
//! `rgb_format = 1` (RGB8), `depth_format = 2` (depth16), `source_seq` = its own counter,
//! `capture_time_ns` = exposure time on `CLOCK_MONOTONIC`, intrinsics, plane offsets and
//! lengths, `truth.valid = 0` unless it is a simulator), writes RGB8 at offset 0 and
//! depth16 at the next 64-byte boundary, sends, and notifies the event service. Drivers in
//! C, C++ or Python do this with iceoryx2's bindings; `sim-camera` is the reference in Rust.
//!
//! camera-ingest validates each header, copies the frame once into its own frame service
//! (taking the newest if the driver got ahead, and counting the rest), and republishes it
//! under its own `frame_id`. The driver lives as long as camera-ingest: its process group
//! gets SIGTERM when camera-ingest stops, and `PR_SET_PDEATHSIG` if camera-ingest dies; when the driver exits,
//! camera-ingest exits with an error (the supervisor then restarts both).
//!
//! [`FrameLayout::for_size`]: shared_types::messages::FrameLayout::for_size

use std::os::unix::process::CommandExt;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use anyhow::Context;
use graspline_transport::{CallbackProgression, Node, TransportError, service, waitset};
use shared_types::messages::{FrameLayout, RgbdFrame};

use crate::{
    FrameInput, Ingest, IngestStats, Planes, RunOptions, StepError, drain_listener, log_summary,
};

/// A running driver process; stopped when dropped.
pub struct DriverProcess {
    child: Child,
}

impl DriverProcess {
    pub fn spawn(cmd: &str, opts: &RunOptions) -> std::io::Result<Self> {
        let mut c = Command::new("sh");
        // `exec`: the driver replaces the shell, so signals and PR_SET_PDEATHSIG reach it;
        // its own process group: stopping it also stops whatever it started.
        c.arg("-c")
            .arg(format!("exec {cmd}"))
            .process_group(0)
            .env("GRASPLINE_INSTANCE", &opts.transport.instance)
            .env("GRASPLINE_IOX2_ROOT", &opts.transport.root_dir)
            .env("GRASPLINE_DRIVER_SERVICE", service::DRIVER_FRAMES)
            .env("GRASPLINE_FPS", opts.camera.fps.to_string());
        if let Some(p) = &opts.config_path {
            c.env("GRASPLINE_CONFIG", p);
        } else {
            c.env_remove("GRASPLINE_CONFIG");
        }
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            c.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        Ok(Self { child: c.spawn()? })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// `Some(status)` once the driver has exited.
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// SIGTERM, then SIGKILL after `grace`.
    pub fn stop(&mut self, grace: Duration) {
        // The whole group, even when its leader has exited already: a wrapper's children
        // (`sh -c 'drv & wait'`) would otherwise keep the camera and the driver service.
        // SAFETY: the group our child leads (it may be gone: ESRCH is harmless).
        unsafe { libc::kill(-(self.child.id() as i32), libc::SIGTERM) };
        let t0 = Instant::now();
        while t0.elapsed() < grace && self.exited().is_none() {
            std::thread::sleep(Duration::from_millis(10));
        }
        // Whatever of the group is left, leader or not.
        // SAFETY: as above.
        unsafe { libc::kill(-(self.child.id() as i32), libc::SIGKILL) };
        let _ = self.child.wait();
    }
}

impl Drop for DriverProcess {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(2));
    }
}

/// Checks a driver frame's header and plane layout: [`RgbdFrame::validate`], and the planes
/// where [`FrameLayout::for_size`] puts them in a payload of exactly that size.
pub fn check_driver_frame(h: &RgbdFrame, payload_len: usize) -> Result<(), String> {
    let l = h.validate(payload_len).map_err(|e| e.to_string())?;
    let canonical = FrameLayout::for_size(h.width(), h.height());
    if l.rgb_offset_bytes != canonical.rgb_offset_bytes
        || l.depth_offset_bytes != canonical.depth_offset_bytes
        || payload_len != canonical.total_bytes
    {
        return Err(format!(
            "planes not in the canonical layout (depth at {} of {payload_len} bytes, expected {} of {})",
            l.depth_offset_bytes, canonical.depth_offset_bytes, canonical.total_bytes
        ));
    }
    Ok(())
}

/// How far a capture stamp may lie after its arrival: on one clock, never; this covers the
/// two stamps being read on different cores.
const MAX_CAPTURE_AHEAD_NS: u64 = 1_000_000;

/// Whether a capture stamp is on camera-ingest's clock: not after `now_ns` (beyond 1 ms), and
/// not more than `max_skew_ms` before it. A clock running ahead is refused however little:
/// its poses would reach the arm looking younger than they are.
pub fn check_capture_time(capture_ns: u64, now_ns: u64, max_skew_ms: f64) -> Result<(), String> {
    if capture_ns == 0 {
        return Err("no capture time".into());
    }
    if capture_ns > now_ns.saturating_add(MAX_CAPTURE_AHEAD_NS) {
        return Err(format!(
            "capture time {capture_ns} ns is {:.1} ms after its arrival on this host's CLOCK_MONOTONIC: stamp frames on CLOCK_MONOTONIC",
            (capture_ns - now_ns) as f64 / 1e6
        ));
    }
    let age_ms = now_ns.saturating_sub(capture_ns) as f64 / 1e6;
    if age_ms > max_skew_ms {
        return Err(format!(
            "capture time {capture_ns} ns is {age_ms:.0} ms before its arrival (limit {max_skew_ms} ms): a stalled driver, or another clock; stamp frames on CLOCK_MONOTONIC"
        ));
    }
    Ok(())
}

pub(crate) fn run(node: &Node, opts: &RunOptions, cmd: &str) -> anyhow::Result<IngestStats> {
    let frames_in = node.frame_subscriber(service::DRIVER_FRAMES)?;
    let mut driver =
        DriverProcess::spawn(cmd, opts).with_context(|| format!("starting driver `{cmd}`"))?;
    tracing::info!(pid = driver.pid(), cmd, "driver started");
    let ws = waitset()?;
    // systemd's watchdog (Type=notify): the loop wakes at least this often to ping.
    let mut watchdog = graspline_node::Watchdog::from_env();
    let _watchdog_wake = watchdog.attach(&ws)?;
    let wake = |e: graspline_transport::iceoryx2::waitset::WaitSetAttachmentError| {
        TransportError::WaitSet(e.to_string())
    };
    let frame_guard = ws.attach_notification(frames_in.listener()).map_err(wake)?;
    let health = ws
        .attach_interval(Duration::from_millis(250))
        .map_err(wake)?;
    let mut ingest: Option<Ingest> = None;
    let mut stats_before = IngestStats::default();
    let mut driver_seq = graspline_transport::SeqTracker::default();
    // A driver that never publishes is said so every 5 s, not left silent.
    let mut last_frame = Instant::now();
    let mut silence_warning = Duration::from_secs(5);
    watchdog.ready();
    let result = loop {
        watchdog.tick();
        let sent = ingest.as_ref().map_or(0, |i| i.stats.frames_sent);
        if opts.max_frames.is_some_and(|n| sent >= n) {
            break Ok(());
        }
        let (mut frame_event, mut tick) = (false, false);
        let r = ws
            .wait_and_process_once(|id| {
                frame_event |= id.has_event_from(&frame_guard);
                tick |= id.has_event_from(&health);
                CallbackProgression::Continue
            })
            .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        if graspline_transport::stop_requested(r) {
            break Ok(());
        }
        if tick && let Some(status) = driver.exited() {
            break Err(anyhow::anyhow!("driver `{cmd}` exited ({status})"));
        }
        if tick && last_frame.elapsed() >= silence_warning {
            tracing::warn!(
                seconds = last_frame.elapsed().as_secs(),
                "driver `{cmd}` has published no frame"
            );
            silence_warning += Duration::from_secs(5);
        }
        if !frame_event {
            continue;
        }
        drain_listener(frames_in.listener());
        // Newest wins; frames the driver got ahead by show up as gaps in `source_seq`.
        let Some((sample, _)) = frames_in.receive_newest()? else {
            continue;
        };
        let mut h = *sample.user_header();
        // The configured calibration replaces what the driver reports (often factory values,
        // or none) before the frame is checked, when it is for this frame size.
        if let Some(c) = opts.camera.intrinsics
            && (c.width, c.height) == (h.width(), h.height())
        {
            h.intrinsics = c;
        }
        last_frame = Instant::now();
        silence_warning = Duration::from_secs(5);
        driver_seq.observe(h.source_seq);
        if let Err(why) = check_driver_frame(&h, sample.payload().len()) {
            stats_before.bad_driver_frames += 1;
            if stats_before.bad_driver_frames.is_power_of_two() {
                tracing::warn!(
                    count = stats_before.bad_driver_frames,
                    "driver frame refused: {why}"
                );
            }
            continue;
        }
        if ingest.is_none() {
            // The frame service is sized by the first frame: a VGA driver maps VGA samples.
            let i = Ingest::new(node, &h.intrinsics, opts.camera.intrinsics)?;
            let waited = if opts.camera.wait_for_subscribers_s > 0.0 {
                i.wait_for_subscribers(
                    node,
                    &mut watchdog,
                    opts.camera.expect_subscribers,
                    Duration::from_secs_f64(opts.camera.wait_for_subscribers_s),
                )
            } else {
                crate::Waited::Ready
            };
            ingest = Some(i);
            if waited == crate::Waited::Stop {
                break Ok(());
            }
            tracing::info!(
                width = h.width(),
                height = h.height(),
                "streaming driver frames"
            );
            // Frames the driver sent while we waited are stale: take the next one.
            continue;
        }
        let now = graspline_transport::clock::monotonic_ns();
        if let Err(why) =
            check_capture_time(h.capture_time_ns, now, opts.camera.max_capture_skew_ms)
        {
            stats_before.bad_capture_time += 1;
            if stats_before.bad_capture_time.is_power_of_two() {
                tracing::warn!(
                    count = stats_before.bad_capture_time,
                    "driver frame refused: {why}"
                );
            }
            continue;
        }
        let i = ingest.as_mut().expect("created above");
        let input = FrameInput {
            intrinsics: h.intrinsics,
            capture_time_ns: h.capture_time_ns,
            source_seq: h.source_seq,
            truth: h.truth,
            planes: Planes::Payload(sample.payload()),
        };
        match i.step(input) {
            Ok(_) => {}
            Err(StepError::Transport(e)) => break Err(e.into()),
            // The frame service is sized for the first frame: a new size needs a new one.
            // Exiting lets the supervisor (or systemd) restart camera-ingest, which sizes it
            // for the frames the driver sends now.
            Err(e @ StepError::SizeChanged { .. }) => {
                break Err(anyhow::anyhow!(
                    "{e}: restarting to resize the frame stream"
                ));
            }
            Err(e) => {
                stats_before.bad_driver_frames += 1;
                tracing::warn!("driver frame refused: {e}");
            }
        }
    };
    driver.stop(Duration::from_secs(2));
    let mut stats = ingest.map(|i| i.stats).unwrap_or_default();
    stats.driver_frames_skipped = driver_seq.skipped;
    stats.bad_driver_frames = stats_before.bad_driver_frames;
    stats.bad_capture_time = stats_before.bad_capture_time;
    log_summary(&stats);
    result.map(|()| stats)
}

#[cfg(test)]
mod tests {
    use super::check_capture_time;

    #[test]
    fn a_capture_stamp_from_another_clock_is_refused() {
        let now = 5_000_000_000_000; // 5000 s after boot
        assert!(check_capture_time(now - 30_000_000, now, 500.0).is_ok());
        // CLOCK_REALTIME: decades ahead of the monotonic clock.
        let e = check_capture_time(1_797_000_000_000_000_000, now, 500.0).unwrap_err();
        assert!(e.contains("CLOCK_MONOTONIC"), "{e}");
        assert!(check_capture_time(now - 2_000_000_000, now, 500.0).is_err());
        // A clock 300 ms ahead: a pose held up 300 ms would look fresh at the arm.
        assert!(check_capture_time(now + 300_000_000, now, 500.0).is_err());
        assert!(check_capture_time(now + 500_000, now, 500.0).is_ok());
        assert!(check_capture_time(0, now, 500.0).is_err());
    }
}
