//! `graspline convert`: a recording to a frame directory and back, so that recordings feed
//! `eval`, `detect-eval` and `inspect`, and frame directories open in Foxglove.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use graspline_framedir::{
    DrillTruth, FrameDir, FrameDirWriter, GraspTruth, GroundTruth, RgbdImage,
};
use graspline_recording::{Compression, Recording, RecordingWriter, TruthRecord};
use shared_types::messages::{Pose3, RgbdFrame};

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// A recording (`.mcap`) or a frame directory.
    pub input: PathBuf,
    /// Write the recording's frames into this frame directory (with their ground truth or
    /// label where the recording has one).
    #[arg(long, conflicts_with = "mcap", required_unless_present = "mcap")]
    pub frames: Option<PathBuf>,
    /// Write the frame directory's frames into this recording.
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// Frame rate the recording's capture times are spaced at (a frame directory has none).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// zstd, zstd:LEVEL, lz4 or none.
    #[arg(long, default_value = "zstd")]
    pub compression: String,
}

pub fn run(args: &ConvertArgs) -> anyhow::Result<()> {
    match (&args.frames, &args.mcap) {
        (Some(out), None) => to_frames(&args.input, out),
        (None, Some(out)) => to_mcap(args, out),
        _ => bail!("give --frames DIR (from a recording) or --mcap FILE (from a frame directory)"),
    }
}

/// A recording's truth as a frame directory's ground truth. A recording keeps what the
/// pipeline carries (box, grasp, chuck axis, floor), not the drill's name or how much of it
/// was visible: those are written as "recorded" and 1.0, and `params` says so.
fn ground_truth(t: &TruthRecord) -> GroundTruth {
    let mut params = serde_json::Map::new();
    params.insert("source".into(), "recording".into());
    GroundTruth {
        floor_normal: t.floor_normal,
        floor_offset_m: t.floor_offset_m,
        drill: t.has_drill.then(|| DrillTruth {
            name: "recorded".into(),
            bbox_xyxy: t.bbox_xyxy_px.map(f64::from),
            grasp: t.has_grasp.then_some(GraspTruth {
                position_m: t.grasp_position_m,
                chuck_axis: t.chuck_axis,
            }),
            visible_fraction: 1.0,
        }),
        params,
    }
}

fn to_frames(input: &Path, out: &Path) -> anyhow::Result<()> {
    let rec = Recording::open(input).with_context(|| format!("opening {}", input.display()))?;
    let mut writer: Option<FrameDirWriter> = None;
    let mut n = 0;
    for f in rec.frames()? {
        let f = f.with_context(|| format!("reading {}", input.display()))?;
        let k = f.record.intrinsics;
        let w = match &mut writer {
            Some(w) => w,
            None => writer.insert(
                FrameDirWriter::create(out, &k)
                    .with_context(|| format!("creating {}", out.display()))?,
            ),
        };
        if *w.intrinsics() != k {
            bail!(
                "frame {}: intrinsics change mid-recording; a frame directory has one camera",
                f.record.frame_id
            );
        }
        let image = RgbdImage::new(k.width, k.height, f.rgb, f.depth)?;
        let gt = f.record.truth.as_ref().map(ground_truth);
        w.write(n, &image, gt.as_ref())
            .with_context(|| format!("writing frame {n}"))?;
        n += 1;
    }
    if n == 0 {
        bail!("{} holds no frames", input.display());
    }
    eprintln!("wrote {n} frames to {}", out.display());
    Ok(())
}

fn to_mcap(args: &ConvertArgs, out: &Path) -> anyhow::Result<()> {
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        bail!("--fps {}: frames per second in (0, 1000]", args.fps);
    }
    let compression: Compression = args.compression.parse().map_err(anyhow::Error::msg)?;
    let dir =
        FrameDir::open(&args.input).with_context(|| format!("opening {}", args.input.display()))?;
    let k = *dir.intrinsics();
    // Capture times start at 1 s (0 means "no stamp"), on no machine's clock: the file's
    // wall offset is 0.
    let period_ns = (1e9 / args.fps) as u64;
    let mut w = RecordingWriter::create(out, compression, 0, Pose3::IDENTITY)?;
    for (n, &index) in dir.indices().iter().enumerate() {
        let (image, gt) = dir
            .read(index)
            .with_context(|| format!("reading frame {index}"))?;
        let mut h = RgbdFrame::new(k);
        h.frame_id = n as u64;
        h.source_seq = index as u64;
        h.capture_time_ns = 1_000_000_000 + n as u64 * period_ns;
        h.publish_time_ns = h.capture_time_ns;
        if let Some(gt) = &gt {
            h.truth = gt.to_message(false);
            h.truth.frame_id = h.frame_id;
        }
        w.frame(&h, &image.rgb, &image.depth)?;
    }
    let stats = w.finish()?;
    eprintln!("wrote {} frames to {}", stats.frames, out.display());
    Ok(())
}
