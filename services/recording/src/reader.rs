//! Reading a recording back: its frames bit for bit (replay, `graspline convert`), its
//! poses and a summary of its channels.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::path::{Path, PathBuf};

use foxglove::messages::RawImage;
use prost::Message as _;
use serde::de::DeserializeOwned;

use crate::records::{FrameRecord, PoseRecord};
use crate::{RecordingError, topic};

/// One frame of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFrame {
    pub record: FrameRecord,
    pub rgb: Vec<u8>,
    pub depth: Vec<u16>,
}

/// A channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ChannelSummary {
    pub schema: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub messages: u64,
}

/// An MCAP recording, memory-mapped.
pub struct Recording {
    path: PathBuf,
    map: memmap2::Mmap,
}

impl Recording {
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_owned(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        // SAFETY: the file is only read; a writer truncating it under us would be a fault of
        // the caller's (recordings are written once, then read).
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
        Ok(Self {
            path: path.to_owned(),
            map,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn malformed(&self, reason: impl Into<String>) -> RecordingError {
        RecordingError::Malformed {
            path: self.path.clone(),
            reason: reason.into(),
        }
    }

    /// Every channel by topic, from the file's summary.
    pub fn channels(&self) -> Result<BTreeMap<String, ChannelSummary>, RecordingError> {
        let summary = mcap::Summary::read(&self.map)?
            .ok_or_else(|| self.malformed("no summary: the recording was not finished"))?;
        let counts = summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        Ok(summary
            .channels
            .values()
            .map(|c| {
                let (schema, schema_encoding) = c
                    .schema
                    .as_ref()
                    .map_or((String::new(), String::new()), |s| {
                        (s.name.clone(), s.encoding.clone())
                    });
                (
                    c.topic.clone(),
                    ChannelSummary {
                        schema,
                        schema_encoding,
                        message_encoding: c.message_encoding.clone(),
                        messages: counts.get(&c.id).copied().unwrap_or(0),
                    },
                )
            })
            .collect())
    }

    /// The first and last `log_time` in the file (ns), from its summary. Every message is
    /// stamped with its frame's capture time, so this is the span of the frames.
    pub fn log_time_span_ns(&self) -> Result<(u64, u64), RecordingError> {
        let summary = mcap::Summary::read(&self.map)?
            .ok_or_else(|| self.malformed("no summary: the recording was not finished"))?;
        let s = summary
            .stats
            .ok_or_else(|| self.malformed("no statistics in the summary"))?;
        Ok((s.message_start_time, s.message_end_time))
    }

    /// The offset of the pipeline's monotonic clock to the wall clock the file's
    /// `log_time`s are on.
    pub fn wall_offset_ns(&self) -> Result<i64, RecordingError> {
        let summary =
            mcap::Summary::read(&self.map)?.ok_or_else(|| self.malformed("no summary"))?;
        for idx in &summary.metadata_indexes {
            if idx.name == "graspline" {
                let m = mcap::read::metadata(&self.map, idx)?;
                if let Some(v) = m.metadata.get("wall_offset_ns") {
                    return v
                        .parse()
                        .map_err(|_| self.malformed(format!("wall_offset_ns {v:?}")));
                }
            }
        }
        Err(self.malformed("no graspline metadata"))
    }

    /// The JSON records of one `/graspline/*` topic, in file order.
    pub fn records<T: DeserializeOwned>(&self, topic: &str) -> Result<Vec<T>, RecordingError> {
        let mut out = Vec::new();
        for m in mcap::MessageStream::new(&self.map)? {
            let m = m?;
            if m.channel.topic == topic {
                out.push(
                    serde_json::from_slice(&m.data).map_err(|e| {
                        self.malformed(format!("{topic} message {}: {e}", m.sequence))
                    })?,
                );
            }
        }
        Ok(out)
    }

    /// Every pose the recording holds.
    pub fn poses(&self) -> Result<Vec<PoseRecord>, RecordingError> {
        self.records(topic::POSE)
    }

    /// The frames in file order, each as soon as its header and both planes are read.
    pub fn frames(
        &self,
    ) -> Result<impl Iterator<Item = Result<RecordedFrame, RecordingError>> + '_, RecordingError>
    {
        let stream = mcap::MessageStream::new(&self.map)?;
        // Parts of frames seen so far, by log time (a frame's three messages share it).
        let mut parts: HashMap<u64, Parts> = HashMap::new();
        Ok(stream.filter_map(move |m| {
            let m = match m {
                Ok(m) => m,
                Err(e) => return Some(Err(e.into())),
            };
            let topic = m.channel.topic.as_str();
            if ![topic::FRAME, topic::COLOR, topic::DEPTH].contains(&topic) {
                return None;
            }
            let p = parts.entry(m.log_time).or_default();
            let step = match topic {
                t if t == topic::FRAME => serde_json::from_slice(&m.data)
                    .map(|r| p.record = Some(r))
                    .map_err(|e| self.malformed(format!("frame header {}: {e}", m.sequence))),
                t => RawImage::decode(&m.data[..])
                    .map(|img| {
                        if t == topic::COLOR {
                            p.colour = Some(img)
                        } else {
                            p.depth = Some(img)
                        }
                    })
                    .map_err(|e| self.malformed(format!("{t} message {}: {e}", m.sequence))),
            };
            if let Err(e) = step {
                return Some(Err(e));
            }
            if p.record.is_none() || p.colour.is_none() || p.depth.is_none() {
                return None;
            }
            let p = parts.remove(&m.log_time).expect("just seen");
            Some(self.assemble(p))
        }))
    }

    fn assemble(&self, p: Parts) -> Result<RecordedFrame, RecordingError> {
        let (record, colour, depth) = (p.record.unwrap(), p.colour.unwrap(), p.depth.unwrap());
        let k = &record.intrinsics;
        let n = k.width as usize * k.height as usize;
        let id = record.frame_id;
        if colour.encoding != "rgb8" || colour.data.len() != 3 * n {
            return Err(self.malformed(format!(
                "frame {id}: colour {} of {} bytes for {}x{}",
                colour.encoding,
                colour.data.len(),
                k.width,
                k.height
            )));
        }
        if depth.encoding != "16UC1" || depth.data.len() != 2 * n {
            return Err(self.malformed(format!(
                "frame {id}: depth {} of {} bytes for {}x{}",
                depth.encoding,
                depth.data.len(),
                k.width,
                k.height
            )));
        }
        let depth = depth
            .data
            .chunks_exact(2)
            .map(|b| u16::from_le_bytes([b[0], b[1]]))
            .collect();
        Ok(RecordedFrame {
            record,
            rgb: colour.data.to_vec(),
            depth,
        })
    }
}

#[derive(Default)]
struct Parts {
    record: Option<FrameRecord>,
    colour: Option<RawImage>,
    depth: Option<RawImage>,
}
