use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};
use serde::{Deserialize, Serialize};
use shared_types::messages::FrameLayout;

use crate::TransportError;

/// Service names, relative to the instance (`graspline/<name>` in iceoryx2 terms).
pub mod service {
    /// Raw frames from the camera driver process to `camera-ingest` (the driver protocol).
    pub const DRIVER_FRAMES: &str = "graspline/driver/frames";
    /// Frames published by `camera-ingest`.
    pub const FRAMES: &str = "graspline/frames";
    /// Ground truth of simulated frames, published by `camera-ingest`.
    pub const TRUTH: &str = "graspline/truth";
    /// Detector boxes per frame.
    pub const DETECTIONS: &str = "graspline/detections";
    /// Grasp poses per frame.
    pub const POSES: &str = "graspline/poses";
}

/// The `[transport]` section of the pipeline's configuration file. Every process of one
/// pipeline must use the same values (the supervisor passes one file to all of them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportConfig {
    /// Separates pipelines on one machine: it names the iceoryx2 root directory and the
    /// prefix of every file in /dev/shm. `[a-z0-9_-]`, at most 32 characters.
    pub instance: String,
    /// Where iceoryx2 keeps its node and service records (one subdirectory per instance).
    /// Must be shared by all processes: no systemd `PrivateTmp` when it is under /tmp.
    pub root_dir: String,
    /// Subscribers a frame service admits (detector + grasp estimator). Each one costs
    /// `frame_bytes * (1 + frame_max_borrowed)` of shared memory per publisher.
    pub frame_subscribers: usize,
    /// Frame samples one subscriber may hold at once. The grasp estimator holds a frame
    /// until its detections arrive; 3 lets it hold two while receiving a third.
    pub frame_max_borrowed: usize,
    /// Frame samples a publisher may have loaned at once.
    pub frame_loans: usize,
    /// Buffer of the small-message subscribers (detections, poses, truth).
    pub message_buffer: usize,
}

impl Default for TransportConfig {
    fn default() -> Self {
        Self {
            instance: "graspline".into(),
            root_dir: "/tmp/graspline-iox2".into(),
            frame_subscribers: 2,
            frame_max_borrowed: 3,
            frame_loans: 1,
            message_buffer: 4,
        }
    }
}

impl TransportConfig {
    /// The same settings under another instance name (tests give each test its own).
    pub fn with_instance(&self, instance: &str) -> Self {
        Self {
            instance: instance.into(),
            ..self.clone()
        }
    }

    pub fn validate(&self) -> Result<(), TransportError> {
        let ok = !self.instance.is_empty()
            && self.instance.len() <= 32
            && self
                .instance
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-');
        if !ok {
            return Err(TransportError::Config(format!(
                "instance {:?}: use 1-32 characters of [a-z0-9_-]",
                self.instance
            )));
        }
        if !self.root_dir.starts_with('/') {
            return Err(TransportError::Config(format!(
                "root_dir {:?} must be an absolute path",
                self.root_dir
            )));
        }
        let counts = [
            ("frame_subscribers", self.frame_subscribers),
            ("frame_max_borrowed", self.frame_max_borrowed),
            ("frame_loans", self.frame_loans),
            ("message_buffer", self.message_buffer),
        ];
        if let Some((name, v)) = counts.iter().find(|(_, v)| !(1..=16).contains(v)) {
            return Err(TransportError::Config(format!("{name} = {v}: use 1..=16")));
        }
        Ok(())
    }

    /// The directory that holds this instance's iceoryx2 records.
    pub fn instance_dir(&self) -> String {
        format!("{}/{}/", self.root_dir.trim_end_matches('/'), self.instance)
    }

    /// The explicit iceoryx2 configuration of this instance (no config file is read).
    pub fn iceoryx_config(&self) -> Result<Config, TransportError> {
        self.validate()?;
        let mut c = Config::default();
        let bad = |what: &str, e: &dyn std::fmt::Debug| {
            TransportError::Config(format!("{what} is not usable by iceoryx2: {e:?}"))
        };
        let prefix = format!("gl_{}_", self.instance);
        c.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| bad("prefix", &e))?;
        let root = self.instance_dir();
        c.global
            .set_root_path(&Path::new(root.as_bytes()).map_err(|e| bad("root_dir", &e))?);
        // Dead nodes (a killed stage) are cleaned when a node is created or a service opened.
        c.global.node.cleanup_dead_nodes_on_creation = true;
        c.global.node.cleanup_dead_nodes_on_destruction = true;
        c.global.service.cleanup_dead_nodes_on_open = true;
        Ok(c)
    }

    /// Shared memory one frame publisher maps for frames of `width` x `height`, in bytes:
    /// frame size x (subscribers x (buffer + borrowed) + history + loans).
    pub fn frame_segment_bytes(&self, width: u32, height: u32) -> usize {
        let frame = FrameLayout::for_size(width, height).total_bytes;
        frame * (self.frame_subscribers * (1 + self.frame_max_borrowed) + self.frame_loans)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fit_a_small_dev_shm() {
        let c = TransportConfig::default();
        c.validate().unwrap();
        // Two frame publishers (driver + ingest) for VGA stay well under a 64 MB /dev/shm.
        assert!(2 * c.frame_segment_bytes(640, 480) < 32 << 20);
        assert!(c.with_instance("Bad Name").validate().is_err());
        let ic = c.with_instance("t_1").iceoryx_config().unwrap();
        assert_eq!(ic.global.prefix.as_bytes(), b"gl_t_1_");
    }
}
