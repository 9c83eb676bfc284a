//! Synthetic frames for the streaming pipeline.
//!
//! [`SimFrames`] renders a scenario set once (the paper's patterns or seeded random scenes)
//! and keeps the frames in memory, so that cycling them costs nothing but the copy into
//! shared memory: the benchmark measures the pipeline, not the renderer.
//!
//! The `sim-camera` binary is the reference driver of the driver protocol (see
//! [`graspline_transport::service::DRIVER_FRAMES`] and `deploy/README.md`): it publishes
//! these frames as a real camera driver would.

use std::time::Instant;

use graspline_sim::scenario::{self, RandomOptions, RandomScenes};
use graspline_sim::{NoiseModel, Simulator};
use serde::{Deserialize, Serialize};
use shared_types::CameraIntrinsics;
use shared_types::messages::FrameTruth;

/// Which scenes to render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// The paper's 32 patterns (drills A and B, 0.6 / 0.8 m, 8 yaws), ideal depth.
    #[default]
    Paper,
    /// Seeded random scenes with structured-light noise.
    Random,
}

/// What [`SimFrames::render`] renders: the `[sim_camera]` section of the pipeline's
/// configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimOptions {
    pub scenario: Scenario,
    /// Frames to render (the paper set has 32; fewer takes the first ones).
    pub frames: usize,
    /// Seed of the random set.
    pub seed: u64,
    /// Image size; the focal length scales with the width (the VGA camera's field of view).
    pub width: u32,
    pub height: u32,
}

impl SimOptions {
    /// The pinhole camera of these options: VGA's horizontal field of view at `width`.
    pub fn intrinsics(&self) -> CameraIntrinsics {
        let vga = CameraIntrinsics::default();
        let f = vga.fx * f64::from(self.width) / f64::from(vga.width);
        CameraIntrinsics {
            width: self.width,
            height: self.height,
            fx: f,
            fy: f,
            cx: (f64::from(self.width) - 1.0) / 2.0,
            cy: (f64::from(self.height) - 1.0) / 2.0,
            ..vga
        }
    }
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            scenario: Scenario::Paper,
            frames: 32,
            seed: 0,
            width: 640,
            height: 480,
        }
    }
}

/// One rendered frame, ready to be copied into a sample.
pub struct PreparedFrame {
    pub rgb: Vec<u8>,
    pub depth: Vec<u16>,
    /// `frame_id` is filled in by the publisher.
    pub truth: FrameTruth,
}

/// Pre-rendered frames of one camera.
pub struct SimFrames {
    pub intrinsics: CameraIntrinsics,
    pub frames: Vec<PreparedFrame>,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimFramesError {
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
    #[error("no frames to render (frames = 0)")]
    Empty,
    #[error("{0}")]
    Camera(shared_types::IntrinsicsError),
}

impl SimFrames {
    pub fn render(opts: &SimOptions) -> Result<Self, SimFramesError> {
        if opts.frames == 0 {
            return Err(SimFramesError::Empty);
        }
        let k = opts.intrinsics();
        k.validate().map_err(SimFramesError::Camera)?;
        let t0 = Instant::now();
        let scenes = match opts.scenario {
            Scenario::Paper => {
                let mut s = scenario::paper(&[], NoiseModel::Ideal, k)?;
                s.truncate(opts.frames);
                s
            }
            Scenario::Random => {
                let set = RandomScenes::new(RandomOptions {
                    seed: opts.seed,
                    intrinsics: k,
                    ..RandomOptions::default()
                })?;
                (0..opts.frames)
                    .map(|i| set.scene(i))
                    .collect::<Result<Vec<_>, _>>()?
            }
        };
        let mut sim = Simulator::new(k);
        let frames = scenes
            .iter()
            .map(|scene| {
                let f = sim.render(scene);
                PreparedFrame {
                    truth: f.truth.to_message(true),
                    rgb: f.image.rgb,
                    depth: f.image.depth,
                }
            })
            .collect();
        tracing::info!(
            frames = scenes.len(),
            scenario = ?opts.scenario,
            ms = t0.elapsed().as_millis() as u64,
            "rendered synthetic frames"
        );
        Ok(Self {
            intrinsics: k,
            frames,
        })
    }
}

/// The reference driver: publishes pre-rendered frames on the driver service at `fps`
/// until SIGINT / SIGTERM or `max_frames`.
pub mod driver {
    use std::time::Duration;

    use graspline_transport::{
        Node, Tick, TransportConfig, TransportError, clock, service, wait_tick, waitset,
    };
    use shared_types::messages::RgbdFrame;

    use super::SimFrames;

    /// Counters written at exit.
    #[derive(Debug, Default, Clone, serde::Serialize)]
    pub struct DriverStats {
        pub frames_sent: u64,
        /// Frames that reached no subscriber (camera-ingest not connected yet).
        pub undelivered: u64,
    }

    /// The clock a driver stamps `capture_time_ns` with.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
    pub enum CaptureClock {
        /// `CLOCK_MONOTONIC`, as the driver protocol asks.
        #[default]
        Monotonic,
        /// `CLOCK_REALTIME`: a misbehaving driver, to test that the pipeline refuses it.
        Realtime,
    }

    fn realtime_ns() -> u64 {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64)
    }

    pub fn run(
        transport: &TransportConfig,
        frames: &SimFrames,
        fps: f64,
        max_frames: Option<u64>,
        capture_clock: CaptureClock,
    ) -> Result<DriverStats, TransportError> {
        let node = Node::new(transport, "sim-camera")?;
        let k = frames.intrinsics;
        let publisher = node.frame_publisher(service::DRIVER_FRAMES, k.width, k.height)?;
        let ws = waitset()?;
        let period = Duration::from_secs_f64(1.0 / fps.max(0.1));
        let tick = ws
            .attach_interval(period)
            .map_err(|e| TransportError::WaitSet(e.to_string()))?;
        let mut stats = DriverStats::default();
        let mut header = RgbdFrame::new(k);
        tracing::info!(fps, frames = frames.frames.len(), "sim-camera publishing");
        loop {
            if max_frames.is_some_and(|n| stats.frames_sent >= n) {
                break;
            }
            match wait_tick(&ws, &tick)? {
                Tick::Stop => break,
                Tick::Other => continue,
                Tick::Due => {}
            }
            let seq = stats.frames_sent;
            let f = &frames.frames[(seq % frames.frames.len() as u64) as usize];
            header.source_seq = seq;
            header.frame_id = seq;
            header.capture_time_ns = match capture_clock {
                CaptureClock::Monotonic => clock::monotonic_ns(),
                CaptureClock::Realtime => realtime_ns(),
            };
            header.truth = f.truth;
            header.truth.frame_id = seq;
            let mut loan = publisher.loan(&header)?;
            loan.write_planes(&f.rgb, &f.depth);
            if publisher.send(loan)? == 0 {
                stats.undelivered += 1;
            }
            stats.frames_sent += 1;
        }
        tracing::info!(
            sent = stats.frames_sent,
            undelivered = stats.undelivered,
            "sim-camera stopped"
        );
        Ok(stats)
    }
}
