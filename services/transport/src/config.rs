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
    /// Detector boxes per frame.
    pub const DETECTIONS: &str = "graspline/detections";
    /// Grasp poses per frame.
    pub const POSES: &str = "graspline/poses";
}

/// `sun_path` holds 108 bytes with the terminating NUL.
const MAX_SOCKET_PATH_BYTES: usize = 107;

/// The `[transport]` section of the pipeline's configuration file. Every process of one
/// pipeline must use the same values (the supervisor passes one file to all of them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportConfig {
    /// Separates pipelines on one machine: it names the iceoryx2 root directory and the
    /// prefix of every file in /dev/shm. `[a-z0-9_-]`, at most 32 characters, and short
    /// enough that `<root_dir>/<instance>/gl_<instance>_<39 digits>.event` fits a Unix
    /// socket path (107 bytes): 18 characters under the default root_dir.
    pub instance: String,
    /// Where iceoryx2 keeps its node and service records (one subdirectory per instance).
    /// Must be shared by all processes: no systemd `PrivateTmp` when it is under /tmp.
    pub root_dir: String,
    /// Subscribers a frame service admits (detector + grasp estimator + a recorder). Each one costs
    /// `frame_bytes * (1 + frame_max_borrowed)` of shared memory per publisher.
    pub frame_subscribers: usize,
    /// Frame samples one subscriber may hold at once. The grasp estimator holds a frame
    /// until its detections arrive; 3 lets it hold two while receiving a third.
    pub frame_max_borrowed: usize,
    /// Frame samples a publisher may have loaned at once.
    pub frame_loans: usize,
    /// Buffer of the small-message subscribers (detections, poses).
    pub message_buffer: usize,
}

impl Default for TransportConfig {
    fn default() -> Self {
        Self {
            instance: "graspline".into(),
            root_dir: "/tmp/graspline-iox2".into(),
            frame_subscribers: 3,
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
        let socket = self.longest_socket_path_bytes();
        if socket > MAX_SOCKET_PATH_BYTES {
            let room = (MAX_SOCKET_PATH_BYTES + 2 * self.instance.len()).saturating_sub(socket);
            return Err(TransportError::Config(format!(
                "instance {:?} under root_dir {:?}: iceoryx2's event sockets \
                 (<root_dir>/<instance>/gl_<instance>_<id>.event) would need {socket} bytes, \
                 over the {MAX_SOCKET_PATH_BYTES} a Unix socket path allows; \
                 use an instance of at most {} characters here, or a shorter root_dir",
                self.instance,
                self.root_dir,
                room / 2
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

    /// The longest path of an iceoryx2 event socket of this instance:
    /// `<root_dir>/<instance>/gl_<instance>_<id>.event`, the id a `u128` in decimal (at most
    /// 39 digits; iceoryx2 0.10's naming scheme).
    pub fn longest_socket_path_bytes(&self) -> usize {
        self.instance_dir().len() + format!("gl_{}_", self.instance).len() + 39 + ".event".len()
    }

    /// This instance's iceoryx2 management segments in /dev/shm (the one file iceoryx2
    /// creates world-writable, and the one it leaves when the last node is gone).
    pub fn management_files(&self) -> Vec<std::path::PathBuf> {
        let prefix = format!("gl_{}_", self.instance);
        std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| {
                let n = e.file_name();
                let n = n.to_string_lossy();
                n.starts_with(&prefix) && n.ends_with(".global_mgmt")
            })
            .map(|e| e.path())
            .collect()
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
    /// frame size x (subscribers x (queue + borrowed) + loans), the queue being
    /// [`crate::FRAME_BUFFER`] frames.
    pub fn frame_segment_bytes(&self, width: u32, height: u32) -> usize {
        let frame = FrameLayout::for_size(width, height).total_bytes;
        frame
            * (self.frame_subscribers * (crate::ports::FRAME_BUFFER + self.frame_max_borrowed)
                + self.frame_loans)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fit_a_small_dev_shm() {
        let c = TransportConfig::default();
        c.validate().unwrap();
        // Both frame publishers for VGA (ingest, sized here, and a driver's, which has one
        // subscriber, a buffer of one and one borrowed: 3 frames) stay well under a 64 MB
        // /dev/shm (Docker's default): 24.6 + 4.6 MB.
        let frame = FrameLayout::for_size(640, 480).total_bytes;
        assert!(c.frame_segment_bytes(640, 480) + 3 * frame < 40 << 20);
        assert!(c.with_instance("Bad Name").validate().is_err());
        let ic = c.with_instance("t_1").iceoryx_config().unwrap();
        assert_eq!(ic.global.prefix.as_bytes(), b"gl_t_1_");
    }

    #[test]
    fn an_instance_too_long_for_a_socket_path_is_refused_naming_the_limit() {
        let c = TransportConfig::default();
        // /tmp/graspline-iox2/ + 2 x instance + 49 bytes of name: 18 fits, 19 does not.
        c.with_instance(&"a".repeat(18)).validate().unwrap();
        let e = c.with_instance(&"a".repeat(19)).validate().unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("at most 18 characters") && msg.contains("107"),
            "{msg}"
        );
        // A shorter root leaves room for a longer name.
        let short = TransportConfig {
            root_dir: "/r".into(),
            ..c.with_instance(&"a".repeat(26))
        };
        short.validate().unwrap();
    }
}
