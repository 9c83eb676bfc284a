use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use graspline_framedir::FrameDir;
use shared_types::CameraIntrinsics;
use shared_types::messages::FrameTruth;

use crate::CameraConfig;

/// Where frames come from: `sim`, `dir:PATH` or `driver:CMD`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceSpec {
    /// The synthetic camera: the `sim-camera` driver beside this executable (camera-ingest
    /// itself carries no simulator).
    Sim,
    Dir(PathBuf),
    Driver(String),
}

impl SourceSpec {
    /// Whether frames carry simulator ground truth (the only case where oracle boxes are
    /// allowed). A driver may be `sim-camera`, which sends ground truth too.
    pub fn is_simulated(&self) -> bool {
        match self {
            Self::Sim => true,
            Self::Dir(_) => false,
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
        } else if let Some(c) = s.strip_prefix("driver:").filter(|c| !c.trim().is_empty()) {
            Ok(Self::Driver(c.into()))
        } else {
            Err(format!(
                "source {s:?}: expected `sim`, `dir:PATH` or `driver:CMD`"
            ))
        }
    }
}

impl fmt::Display for SourceSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim => f.write_str("sim"),
            Self::Dir(p) => write!(f, "dir:{}", p.display()),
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
}

/// A borrowed frame from a timed source.
pub struct SourceFrame<'a> {
    pub seq: u64,
    pub rgb: &'a [u8],
    pub depth: &'a [u16],
    pub truth: FrameTruth,
}

/// A source that camera-ingest paces itself (`dir:`).
pub enum TimedSource {
    Dir {
        dir: FrameDir,
        looped: bool,
        pos: usize,
        seq: u64,
        rgb: Vec<u8>,
        depth: Vec<u16>,
    },
}

impl TimedSource {
    pub fn open(spec: &SourceSpec, cfg: &CameraConfig) -> Result<Self, SourceError> {
        match spec {
            SourceSpec::Dir(p) => {
                let dir = FrameDir::open(p)?;
                if dir.is_empty() {
                    return Err(SourceError::EmptyDir(p.clone()));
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
            SourceSpec::Sim | SourceSpec::Driver(_) => Err(SourceError::NotTimed),
        }
    }

    /// Frames in one pass of the source.
    pub fn frames_per_pass(&self) -> usize {
        match self {
            Self::Dir { dir, .. } => dir.len(),
        }
    }

    pub fn intrinsics(&self) -> CameraIntrinsics {
        match self {
            Self::Dir { dir, .. } => *dir.intrinsics(),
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
        assert!("dir:".parse::<SourceSpec>().is_err());
        assert!("camera".parse::<SourceSpec>().is_err());
    }
}
