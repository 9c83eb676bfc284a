use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use graspline_framedir::FrameDir;
use graspline_recording::{RecordedFrame, Recording};
use shared_types::CameraIntrinsics;
use shared_types::messages::{FrameTruth, MAX_HEIGHT, MAX_WIDTH};

use crate::CameraConfig;

/// Where frames come from: `sim`, `dir:PATH`, `mcap:FILE` or `driver:CMD`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceSpec {
    /// The synthetic camera: the `sim-camera` driver beside this executable (camera-ingest
    /// itself carries no simulator).
    Sim,
    Dir(PathBuf),
    /// A recording (`graspline run --record`), replayed at its recorded rate times
    /// `[camera] replay_speed`, frame for frame as recorded.
    Mcap(PathBuf),
    Driver(String),
}

impl SourceSpec {
    /// Whether frames carry simulator ground truth (the only case where oracle boxes are
    /// allowed). A driver may be `sim-camera`, which sends ground truth too.
    pub fn is_simulated(&self) -> bool {
        match self {
            Self::Sim => true,
            Self::Dir(_) | Self::Mcap(_) => false,
            Self::Driver(cmd) => cmd
                .split_whitespace()
                .next()
                .is_some_and(|p| p.ends_with("sim-camera")),
        }
    }
}

impl FromStr for SourceSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "sim" {
            Ok(Self::Sim)
        } else if let Some(p) = s.strip_prefix("dir:").filter(|p| !p.is_empty()) {
            Ok(Self::Dir(p.into()))
        } else if let Some(p) = s.strip_prefix("mcap:").filter(|p| !p.is_empty()) {
            Ok(Self::Mcap(p.into()))
        } else if let Some(c) = s.strip_prefix("driver:").filter(|c| !c.trim().is_empty()) {
            Ok(Self::Driver(c.into()))
        } else {
            Err(format!(
                "source {s:?}: expected `sim`, `dir:PATH`, `mcap:FILE` or `driver:CMD`"
            ))
        }
    }
}

impl fmt::Display for SourceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim => f.write_str("sim"),
            Self::Dir(p) => write!(f, "dir:{}", p.display()),
            Self::Mcap(p) => write!(f, "mcap:{}", p.display()),
            Self::Driver(c) => write!(f, "driver:{c}"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SourceError {
    #[error("frame directory: {0}")]
    Dir(#[from] graspline_framedir::FrameDirError),
    #[error("frame directory {0} has no frames")]
    EmptyDir(PathBuf),
    #[error("a driver source (and `sim`, the sim-camera driver) is not paced by camera-ingest")]
    NotTimed,
    #[error("recording: {0}")]
    Recording(#[from] graspline_recording::RecordingError),
    #[error("recording {0} has no frames")]
    EmptyRecording(PathBuf),
    /// Frames larger than the frame service carries (every reader would refuse them).
    #[error(
        "frame directory {dir}: frames of {width}x{height} are outside the frame service's \
         1..={MAX_WIDTH}x1..={MAX_HEIGHT}"
    )]
    FrameSize {
        dir: PathBuf,
        width: u32,
        height: u32,
    },
}

/// A borrowed frame from a timed source.
pub struct SourceFrame<'a> {
    pub seq: u64,
    pub rgb: &'a [u8],
    pub depth: &'a [u16],
    pub truth: FrameTruth,
}

/// A source that camera-ingest paces itself (`dir:`, `mcap:`).
pub enum TimedSource {
    Dir {
        dir: FrameDir,
        looped: bool,
        pos: usize,
        seq: u64,
        rgb: Vec<u8>,
        depth: Vec<u16>,
    },
    /// Decoded ahead by a reader thread (a recording is one memory-mapped file: its
    /// frames iterator borrows it, so the thread owns both).
    Mcap {
        frames:
            crossbeam_channel::Receiver<Result<RecordedFrame, graspline_recording::RecordingError>>,
        count: usize,
        recorded_fps: f64,
        intrinsics: CameraIntrinsics,
        /// The frame lent out last; at open, the first one (read for the intrinsics), not
        /// yet sent while `first_pending`.
        current: Option<RecordedFrame>,
        first_pending: bool,
    },
}

/// Frames the reader thread of an `mcap:` source decodes ahead.
const MCAP_READ_AHEAD: usize = 2;

fn open_mcap(path: &std::path::Path) -> Result<TimedSource, SourceError> {
    let rec = Recording::open(path)?;
    let count = rec
        .channels()?
        .get(graspline_recording::topic::FRAME)
        .map_or(0, |c| c.messages as usize);
    let (start_ns, end_ns) = rec.log_time_span_ns()?;
    let span_s = end_ns.saturating_sub(start_ns) as f64 * 1e-9;
    // One frame, or frames without times: 30 fps.
    let recorded_fps = if count > 1 && span_s > 0.0 {
        (count - 1) as f64 / span_s
    } else {
        30.0
    };
    let (tx, rx) = crossbeam_channel::bounded(MCAP_READ_AHEAD);
    std::thread::Builder::new()
        .name("mcap-reader".into())
        .spawn(move || {
            let frames = match rec.frames() {
                Ok(f) => f,
                Err(e) => {
                    let _ = tx.send(Err(e));
                    return;
                }
            };
            for f in frames {
                if tx.send(f).is_err() {
                    return;
                }
            }
        })
        .map_err(|e| {
            SourceError::Recording(graspline_recording::RecordingError::Io {
                path: path.to_owned(),
                source: e,
            })
        })?;
    // The first frame gives the intrinsics (the reader thread's first pass is the only one).
    let first = match rx.recv() {
        Ok(f) => f?,
        Err(_) => return Err(SourceError::EmptyRecording(path.to_owned())),
    };
    let k = first.record.intrinsics;
    if !(1..=MAX_WIDTH).contains(&k.width) || !(1..=MAX_HEIGHT).contains(&k.height) {
        return Err(SourceError::FrameSize {
            dir: path.to_owned(),
            width: k.width,
            height: k.height,
        });
    }
    Ok(TimedSource::Mcap {
        frames: rx,
        count,
        recorded_fps,
        intrinsics: k,
        current: Some(first),
        first_pending: true,
    })
}

impl TimedSource {
    pub fn open(spec: &SourceSpec, cfg: &CameraConfig) -> Result<Self, SourceError> {
        match spec {
            SourceSpec::Dir(p) => {
                let dir = FrameDir::open(p)?;
                if dir.is_empty() {
                    return Err(SourceError::EmptyDir(p.clone()));
                }
                // camera.json may claim any size: refuse the directory rather than each
                // frame, before a size beyond memory overflows the frame layout arithmetic.
                let (width, height) = (dir.intrinsics().width, dir.intrinsics().height);
                if !(1..=MAX_WIDTH).contains(&width) || !(1..=MAX_HEIGHT).contains(&height) {
                    return Err(SourceError::FrameSize {
                        dir: p.clone(),
                        width,
                        height,
                    });
                }
                Ok(Self::Dir {
                    dir,
                    looped: cfg.dir_loop,
                    pos: 0,
                    seq: 0,
                    rgb: Vec::new(),
                    depth: Vec::new(),
                })
            }
            SourceSpec::Mcap(p) => open_mcap(p),
            SourceSpec::Sim | SourceSpec::Driver(_) => Err(SourceError::NotTimed),
        }
    }

    /// Frames in one pass of the source.
    pub fn frames_per_pass(&self) -> usize {
        match self {
            Self::Dir { dir, .. } => dir.len(),
            Self::Mcap { count, .. } => *count,
        }
    }

    pub fn intrinsics(&self) -> CameraIntrinsics {
        match self {
            Self::Dir { dir, .. } => *dir.intrinsics(),
            Self::Mcap { intrinsics, .. } => *intrinsics,
        }
    }

    /// The rate frames are sent at: `[camera] fps` for a directory; a recording's own rate
    /// times `replay_speed` (at most 1000 fps).
    pub fn fps(&self, cfg: &CameraConfig) -> f64 {
        match self {
            Self::Dir { .. } => cfg.fps,
            Self::Mcap { recorded_fps, .. } => (recorded_fps * cfg.replay_speed).min(1000.0),
        }
    }

    /// The next frame; `None` at the end of a directory that is not looped.
    pub fn next_frame(&mut self) -> Result<Option<SourceFrame<'_>>, SourceError> {
        match self {
            Self::Dir {
                dir,
                looped,
                pos,
                seq,
                rgb,
                depth,
            } => {
                if *pos >= dir.len() {
                    if !*looped {
                        return Ok(None);
                    }
                    *pos = 0;
                }
                let index = dir.indices()[*pos];
                *pos += 1;
                let s = *seq;
                *seq += 1;
                let (image, gt) = dir.read(index)?;
                // Reuse the buffers' allocations from the previous frame.
                *rgb = image.rgb;
                *depth = image.depth;
                // Ground truth of a frame directory is a label, not simulator truth: it is
                // carried for the error report, but oracle boxes stay refused for `dir:`.
                let truth = gt
                    .as_ref()
                    .map_or(FrameTruth::NONE, |gt| gt.to_message(false));
                Ok(Some(SourceFrame {
                    seq: s,
                    rgb,
                    depth,
                    truth,
                }))
            }
            Self::Mcap {
                frames,
                intrinsics,
                current,
                first_pending,
                ..
            } => {
                let f = match (std::mem::take(first_pending), current.take()) {
                    (true, Some(f)) => f,
                    _ => match frames.recv() {
                        Ok(f) => f?,
                        Err(_) => return Ok(None),
                    },
                };
                if f.record.intrinsics != *intrinsics {
                    return Err(SourceError::Recording(
                        graspline_recording::RecordingError::Malformed {
                            path: "mcap source".into(),
                            reason: format!(
                                "frame {} has other intrinsics than the first frame",
                                f.record.frame_id
                            ),
                        },
                    ));
                }
                let f = current.insert(f);
                // A recording's truth is carried for the error report; like a directory's
                // label it never allows oracle boxes.
                let truth = f.record.truth.map_or(FrameTruth::NONE, |t| {
                    let mut m = t.to_truth(0);
                    m.simulated = 0;
                    m
                });
                Ok(Some(SourceFrame {
                    seq: f.record.source_seq,
                    rgb: &f.rgb,
                    depth: &f.depth,
                    truth,
                }))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_three_sources() {
        assert_eq!("sim".parse::<SourceSpec>().unwrap(), SourceSpec::Sim);
        assert_eq!(
            "dir:out/paper".parse::<SourceSpec>().unwrap(),
            SourceSpec::Dir("out/paper".into())
        );
        let d: SourceSpec = "driver:/opt/bin/sim-camera --fps 15".parse().unwrap();
        assert!(d.is_simulated());
        assert_eq!(d.to_string(), "driver:/opt/bin/sim-camera --fps 15");
        assert!(
            !"driver:realsense-driver"
                .parse::<SourceSpec>()
                .unwrap()
                .is_simulated()
        );
        let m: SourceSpec = "mcap:run.mcap".parse().unwrap();
        assert_eq!(m, SourceSpec::Mcap("run.mcap".into()));
        assert!(!m.is_simulated(), "a replay never allows oracle boxes");
        assert_eq!(m.to_string(), "mcap:run.mcap");
        assert!("mcap:".parse::<SourceSpec>().is_err());
        assert!("dir:".parse::<SourceSpec>().is_err());
        assert!("camera".parse::<SourceSpec>().is_err());
    }

    #[test]
    fn a_missing_or_foreign_recording_is_refused_with_its_path() {
        let dir = tempfile::tempdir().unwrap();
        let junk = dir.path().join("junk.mcap");
        std::fs::write(&junk, b"not a recording").unwrap();
        for p in [dir.path().join("missing.mcap"), junk] {
            let r = TimedSource::open(&SourceSpec::Mcap(p.clone()), &CameraConfig::default());
            let Err(e) = r else {
                panic!("{} opened", p.display())
            };
            assert!(e.to_string().contains("recording"), "{e}");
        }
    }

    #[test]
    fn a_directory_of_frames_too_large_for_the_frame_service_is_refused() {
        // A camera.json of 2^31 x 2^31 would overflow FrameLayout::for_size (a panic in debug
        // builds) when camera-ingest sizes its frame service: the frame directory's intrinsics
        // check refuses it now; one just over the message maximum is refused here.
        for (width, height, refused) in [
            (1u32 << 31, 1u32 << 31, true),
            (MAX_WIDTH + 1, MAX_HEIGHT, true),
            (MAX_WIDTH, MAX_HEIGHT, false),
        ] {
            let dir = tempfile::tempdir().unwrap();
            let camera = format!(
                r#"{{"width": {width}, "height": {height}, "fx": 500.0, "fy": 500.0,
                     "cx": 1.0, "cy": 1.0, "depth_scale_m": 0.001}}"#
            );
            std::fs::write(dir.path().join("camera.json"), camera).unwrap();
            for sub in ["rgb", "depth"] {
                std::fs::create_dir(dir.path().join(sub)).unwrap();
                std::fs::write(dir.path().join(sub).join("000000.png"), b"").unwrap();
            }
            let spec = SourceSpec::Dir(dir.path().into());
            let r = TimedSource::open(&spec, &CameraConfig::default());
            assert_eq!(
                matches!(r, Err(SourceError::FrameSize { .. } | SourceError::Dir(_))),
                refused,
                "{width}x{height}"
            );
        }
    }
}
