//! Writing a recording.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::messages::{
    CameraCalibration, FrameTransform, ImageAnnotations, PoseInFrame, RawImage,
};
use mcap::records::MessageHeader;
use serde::Serialize;
use shared_types::CameraIntrinsics;
use shared_types::messages::{Detections, GraspPose, LAYOUT_VERSION, Pose3, PoseStatus, RgbdFrame};

use crate::encode::{self, BASE_FRAME, CAMERA_FRAME, GRASP_FRAME};
use crate::records::{
    ARRAY, DetectionsRecord, FrameRecord, INTEGER, NUMBER, NUMBER_OR_NULL, OBJECT, OBJECT_OR_NULL,
    PoseRecord, STRING, StageTimesRecord, schema_json,
};
use crate::{RecordingError, topic};

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    None,
    /// Fast, weak on noisy depth.
    Lz4,
    /// zstd at `level` (1 fast; 3 the library default); compressed in the writing thread.
    Zstd {
        level: u32,
    },
}

impl std::str::FromStr for Compression {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Self::None),
            "lz4" => Ok(Self::Lz4),
            "zstd" => Ok(Self::Zstd { level: 1 }),
            _ => match s.strip_prefix("zstd:").and_then(|l| l.parse().ok()) {
                Some(level @ 1..=19) => Ok(Self::Zstd { level }),
                _ => Err(format!(
                    "compression {s:?}: none, lz4, zstd (level 1) or zstd:LEVEL (1-19)"
                )),
            },
        }
    }
}

/// What a writer wrote.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct WriterStats {
    pub frames: u64,
    pub detections: u64,
    pub poses: u64,
    pub messages: u64,
    /// Uncompressed message bytes.
    pub message_bytes: u64,
}

struct Channels {
    colour: u16,
    depth: u16,
    calibration: u16,
    annotations: u16,
    tf: u16,
    grasp: u16,
    grasp_base: u16,
    frame: u16,
    detections: u16,
    pose: u16,
    stage_times: u16,
}

/// Where the messages go.
enum Target {
    File(Box<mcap::Writer<BufWriter<File>>>),
    #[cfg(feature = "live")]
    Live(crate::live::LiveTarget),
}

impl Target {
    /// Adds a channel; its id is what `write` takes.
    fn add_channel(
        &mut self,
        topic: &str,
        (schema, schema_encoding, schema_data): (&str, &str, &[u8]),
        message_encoding: &str,
    ) -> Result<u16, RecordingError> {
        match self {
            Self::File(w) => {
                let id = w.add_schema(schema, schema_encoding, schema_data)?;
                Ok(w.add_channel(id, topic, message_encoding, &BTreeMap::new())?)
            }
            #[cfg(feature = "live")]
            Self::Live(l) => l.add_channel(
                topic,
                foxglove::Schema::new(schema, schema_encoding, schema_data.to_vec()),
                message_encoding,
            ),
        }
    }
}

/// Writes a recording, to a file ([`create`](Self::create); [`finish`](Self::finish) must
/// be called for the file's index) or, with the `live` feature, to Foxglove clients over
/// WebSocket ([`live`](Self::live)).
pub struct RecordingWriter {
    target: Target,
    path: PathBuf,
    ch: Channels,
    seq: u32,
    buf: Vec<u8>,
    /// Wall clock minus `CLOCK_MONOTONIC`, added to the pipeline's times for `log_time`.
    wall_offset_ns: i64,
    base_from_camera: Pose3,
    /// Intrinsics last written to the calibration channel.
    calibrated: Option<CameraIntrinsics>,
    /// The newest detections, kept for the annotations of their pose.
    recent: Vec<Detections>,
    pub stats: WriterStats,
}

const RECENT_DETECTIONS: usize = 8;

impl RecordingWriter {
    /// Creates `path`. `wall_offset_ns` maps the pipeline's monotonic times to the wall
    /// clock; `base_from_camera` is the camera mount written to `/tf`.
    pub fn create(
        path: &Path,
        compression: Compression,
        wall_offset_ns: i64,
        base_from_camera: Pose3,
    ) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_owned(),
            source,
        };
        let file = File::create(path).map_err(io)?;
        let (c, level) = match compression {
            Compression::None => (None, 0),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::Zstd { level } => (Some(mcap::Compression::Zstd), level),
        };
        let w = mcap::WriteOptions::new()
            .compression(c)
            .compression_level(level)
            // One thread: the recorder process has one writer thread and leaves the other
            // core to the pipeline.
            .compression_threads(0)
            .chunk_size(Some(4 << 20))
            .profile("")
            .library(concat!("graspline ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))?;
        Self::new(
            Target::File(Box::new(w)),
            path.to_owned(),
            wall_offset_ns,
            base_from_camera,
        )
    }

    /// Serves the recording's channels live on `addr` (a loopback address; port 0 picks
    /// one, [`path`](Self::path) says which) over the Foxglove WebSocket protocol.
    #[cfg(feature = "live")]
    pub fn live(
        addr: std::net::SocketAddr,
        wall_offset_ns: i64,
        base_from_camera: Pose3,
    ) -> Result<Self, RecordingError> {
        let l = crate::live::LiveTarget::start(addr)?;
        let url = PathBuf::from(format!("ws://{}", l.addr()));
        Self::new(Target::Live(l), url, wall_offset_ns, base_from_camera)
    }

    fn new(
        mut target: Target,
        path: PathBuf,
        wall_offset_ns: i64,
        base_from_camera: Pose3,
    ) -> Result<Self, RecordingError> {
        let w = &mut target;
        let fox = |w: &mut Target, t: &str, s: Option<foxglove::Schema>, enc: String| {
            let s = s.expect("well-known types have a schema");
            w.add_channel(t, (&s.name, &s.encoding, &s.data), &enc)
        };
        let json = |w: &mut Target, t: &str, name: &str, fields: &[(&str, &str)]| {
            let schema = schema_json(name, fields);
            w.add_channel(t, (name, "jsonschema", schema.as_bytes()), "json")
        };
        let raw = (RawImage::get_schema(), RawImage::get_message_encoding());
        let pose = (
            PoseInFrame::get_schema(),
            PoseInFrame::get_message_encoding(),
        );
        let ch = Channels {
            colour: fox(w, topic::COLOR, raw.0.clone(), raw.1.clone())?,
            depth: fox(w, topic::DEPTH, raw.0, raw.1)?,
            calibration: fox(
                w,
                topic::CALIBRATION,
                CameraCalibration::get_schema(),
                CameraCalibration::get_message_encoding(),
            )?,
            annotations: fox(
                w,
                topic::ANNOTATIONS,
                ImageAnnotations::get_schema(),
                ImageAnnotations::get_message_encoding(),
            )?,
            tf: fox(
                w,
                topic::TF,
                FrameTransform::get_schema(),
                FrameTransform::get_message_encoding(),
            )?,
            grasp: fox(w, topic::GRASP, pose.0.clone(), pose.1.clone())?,
            grasp_base: fox(w, topic::GRASP_BASE, pose.0, pose.1)?,
            frame: json(
                w,
                topic::FRAME,
                "graspline.Frame",
                &[
                    ("frame_id", INTEGER),
                    ("source_seq", INTEGER),
                    ("capture_time_ns", INTEGER),
                    ("publish_time_ns", INTEGER),
                    ("intrinsics", OBJECT),
                    ("truth", OBJECT_OR_NULL),
                ],
            )?,
            detections: json(
                w,
                topic::DETECTIONS,
                "graspline.Detections",
                &[
                    ("frame_id", INTEGER),
                    ("source", STRING),
                    ("boxes", ARRAY),
                    ("detector_received_ns", INTEGER),
                    ("detector_sent_ns", INTEGER),
                ],
            )?,
            pose: json(
                w,
                topic::POSE,
                "graspline.Pose",
                &[
                    ("frame_id", INTEGER),
                    ("status", STRING),
                    ("reason", STRING),
                    ("confidence", NUMBER),
                    ("detection_score", NUMBER),
                    ("camera_from_grasp", OBJECT),
                    ("base_from_grasp", OBJECT),
                    ("chuck_axis_camera", ARRAY),
                    ("floor_normal_camera", ARRAY),
                    ("truth_position_error_m", NUMBER_OR_NULL),
                    ("truth_orientation_error_deg", NUMBER_OR_NULL),
                ],
            )?,
            stage_times: json(
                w,
                topic::STAGE_TIMES,
                "graspline.StageTimes",
                &[
                    ("frame_id", INTEGER),
                    ("capture_ns", INTEGER),
                    ("ingest_sent_ns", INTEGER),
                    ("detector_received_ns", INTEGER),
                    ("detector_sent_ns", INTEGER),
                    ("estimator_frame_ns", INTEGER),
                    ("estimator_detections_ns", INTEGER),
                    ("estimator_sent_ns", INTEGER),
                    ("recorder_received_ns", INTEGER),
                ],
            )?,
        };
        let meta = BTreeMap::from([
            ("wall_offset_ns".to_string(), wall_offset_ns.to_string()),
            ("layout_version".to_string(), LAYOUT_VERSION.to_string()),
            ("camera_frame".to_string(), CAMERA_FRAME.to_string()),
            ("base_frame".to_string(), BASE_FRAME.to_string()),
        ]);
        // Only a file has metadata (without the `live` feature, only files exist).
        #[allow(irrefutable_let_patterns)]
        if let Target::File(w) = &mut target {
            w.write_metadata(&mcap::records::Metadata {
                name: "graspline".into(),
                metadata: meta,
            })?;
        }
        Ok(Self {
            target,
            path,
            ch,
            seq: 0,
            buf: Vec::new(),
            wall_offset_ns,
            base_from_camera,
            calibrated: None,
            recent: Vec::with_capacity(RECENT_DETECTIONS),
            stats: WriterStats::default(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn wall(&self, monotonic_ns: u64) -> u64 {
        monotonic_ns.saturating_add_signed(self.wall_offset_ns)
    }

    /// Encodes one message into the reused buffer with `encode` and writes it.
    fn put(
        &mut self,
        channel: u16,
        topic: &'static str,
        (log_ns, publish_ns): (u64, u64),
        encode: impl FnOnce(&mut Vec<u8>) -> Result<(), String>,
    ) -> Result<(), RecordingError> {
        #[cfg(feature = "live")]
        if let Target::Live(l) = &self.target
            && !l.wanted(channel)
        {
            return Ok(());
        }
        self.buf.clear();
        encode(&mut self.buf).map_err(|reason| RecordingError::Encode { topic, reason })?;
        self.seq = self.seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time: self.wall(log_ns),
            publish_time: self.wall(publish_ns),
        };
        match &mut self.target {
            Target::File(w) => w.write_to_known_channel(&header, &self.buf)?,
            #[cfg(feature = "live")]
            Target::Live(l) => l.write(channel, header.log_time, &self.buf),
        }
        self.stats.messages += 1;
        self.stats.message_bytes += self.buf.len() as u64;
        Ok(())
    }

    /// A Foxglove message (protobuf).
    fn put_fox<T: Encode>(
        &mut self,
        channel: u16,
        topic: &'static str,
        log_ns: u64,
        publish_ns: u64,
        msg: &T,
    ) -> Result<(), RecordingError> {
        self.put(channel, topic, (log_ns, publish_ns), |b| {
            msg.encode(b).map_err(|e| e.to_string())
        })
    }

    /// A `/graspline/*` record (JSON).
    fn put_json<T: Serialize>(
        &mut self,
        channel: u16,
        topic: &'static str,
        log_ns: u64,
        publish_ns: u64,
        msg: &T,
    ) -> Result<(), RecordingError> {
        self.put(channel, topic, (log_ns, publish_ns), |b| {
            serde_json::to_writer(b, msg).map_err(|e| e.to_string())
        })
    }

    /// One camera frame: its header, colour and depth planes; the calibration and the
    /// camera mount when the intrinsics are new.
    pub fn frame(
        &mut self,
        h: &RgbdFrame,
        rgb: &[u8],
        depth: &[u16],
    ) -> Result<(), RecordingError> {
        let (t, pubt) = (h.capture_time_ns, h.publish_time_ns);
        let k = h.intrinsics;
        self.put_json(
            self.ch.frame,
            topic::FRAME,
            t,
            pubt,
            &FrameRecord::from_header(h),
        )?;
        let wall = self.wall(t);
        self.put_fox(
            self.ch.colour,
            topic::COLOR,
            t,
            pubt,
            &encode::colour_image(wall, &k, rgb),
        )?;
        self.put_fox(
            self.ch.depth,
            topic::DEPTH,
            t,
            pubt,
            &encode::depth_image(wall, &k, depth),
        )?;
        if self.calibrated != Some(k) {
            self.calibrated = Some(k);
            self.put_fox(
                self.ch.calibration,
                topic::CALIBRATION,
                t,
                pubt,
                &encode::calibration(wall, &k),
            )?;
            let mount = encode::transform(wall, BASE_FRAME, CAMERA_FRAME, &self.base_from_camera);
            self.put_fox(self.ch.tf, topic::TF, t, pubt, &mount)?;
        }
        self.stats.frames += 1;
        Ok(())
    }

    /// The detector's message (its boxes are drawn with the frame's pose).
    pub fn detections(&mut self, d: &Detections) -> Result<(), RecordingError> {
        let (t, pubt) = (d.stamps.capture_ns, d.stamps.detector_sent_ns);
        self.put_json(
            self.ch.detections,
            topic::DETECTIONS,
            t,
            pubt,
            &DetectionsRecord::from(d),
        )?;
        if self.recent.len() == RECENT_DETECTIONS {
            self.recent.remove(0);
        }
        self.recent.push(*d);
        self.stats.detections += 1;
        Ok(())
    }

    /// The estimator's message: its record and stage times, the image annotations of its
    /// frame, and for an OK pose the grasp in both frames and as a transform.
    pub fn pose(&mut self, p: &GraspPose, received_ns: u64) -> Result<(), RecordingError> {
        let (t, pubt) = (p.stamps.capture_ns, p.stamps.estimator_sent_ns);
        self.put_json(self.ch.pose, topic::POSE, t, pubt, &PoseRecord::from(p))?;
        let times = StageTimesRecord::new(p.frame_id, &p.stamps, received_ns);
        self.put_json(self.ch.stage_times, topic::STAGE_TIMES, t, pubt, &times)?;
        let wall = self.wall(t);
        let d = self
            .recent
            .iter()
            .rev()
            .find(|d| d.frame_id == p.frame_id)
            .copied();
        if let Some(k) = self.calibrated {
            let a = encode::annotations(wall, &k, d.as_ref(), Some(p));
            self.put_fox(self.ch.annotations, topic::ANNOTATIONS, t, pubt, &a)?;
        }
        if p.status == PoseStatus::OK {
            let g = &p.camera_from_grasp;
            self.put_fox(
                self.ch.grasp,
                topic::GRASP,
                t,
                pubt,
                &encode::pose_in_frame(wall, CAMERA_FRAME, g),
            )?;
            let b = encode::pose_in_frame(wall, BASE_FRAME, &p.base_from_grasp);
            self.put_fox(self.ch.grasp_base, topic::GRASP_BASE, t, pubt, &b)?;
            self.put_fox(
                self.ch.tf,
                topic::TF,
                t,
                pubt,
                &encode::transform(wall, CAMERA_FRAME, GRASP_FRAME, g),
            )?;
        }
        self.stats.poses += 1;
        Ok(())
    }

    /// Writes the summary and index and flushes the file (stops a live view's server).
    pub fn finish(mut self) -> Result<WriterStats, RecordingError> {
        match &mut self.target {
            Target::File(w) => {
                w.finish()?;
            }
            #[cfg(feature = "live")]
            Target::Live(l) => l.stop(),
        }
        Ok(self.stats)
    }
}
