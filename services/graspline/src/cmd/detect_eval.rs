//! `graspline detect-eval`: the drill detector alone, against the ground-truth boxes of a
//! scenario set (plus drill-free scenes for false positives) or of a frame directory.

pub(crate) mod score;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use graspline_detection::{AdapterKind, Detector, DetectorConfig, OrtDetector, RgbView};
use graspline_framedir::{GroundTruth, RgbdImage};
use graspline_sim::scenario::{RandomOptions, RandomScenes};
use graspline_sim::{NoiseModel, Simulator};
use serde::Serialize;
use shared_types::CameraIntrinsics;

use super::sim::{LabelledFrames, ScenarioArgs, ScenarioKind, SceneSource};
use score::{MATCH_IOU, Pattern, Summary, score_boxes, summarize};

/// Offset of the drill-free scenes' seed from `--seed`, so they are not the drill scenes with
/// the drill removed, and stay clear of the detector's training seeds (1001-3001, 7).
const EMPTY_SEED_OFFSET: u64 = 9000;

/// Every box the model scores at least this is written to the report (and drawn by
/// `inspect`).
pub(crate) const REPORT_MIN_SCORE: f32 = 0.05;

/// `--empty` when not given, for the random scenario.
const DEFAULT_EMPTY_RANDOM: usize = 200;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AdapterArg {
    /// The product's model (`detections` [1, N, 6]).
    Graspline,
    YoloV5,
    YoloV8,
    TorchvisionFasterRcnn,
}

impl From<AdapterArg> for AdapterKind {
    fn from(a: AdapterArg) -> Self {
        match a {
            AdapterArg::Graspline => Self::Graspline,
            AdapterArg::YoloV5 => Self::YoloV5,
            AdapterArg::YoloV8 => Self::YoloV8,
            AdapterArg::TorchvisionFasterRcnn => Self::TorchvisionFasterRcnn,
        }
    }
}

#[derive(Debug, Args)]
pub struct DetectEvalArgs {
    #[command(flatten)]
    pub scenes: ScenarioArgs,
    /// Evaluate the frames of this frame directory (it must have gt/) instead of a scenario set.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Drill-free scenes added for the false-positive rate (default: 200 for --scenario random,
    /// else 0).
    #[arg(long)]
    pub empty: Option<usize>,
    /// Where to write the per-frame results and the summary.
    #[arg(long)]
    pub json: PathBuf,
    #[command(flatten)]
    pub detector: DetectorArgs,
}

/// Which model to load and how; shared with `eval --boxes detector`.
#[derive(Debug, Args)]
pub struct DetectorArgs {
    /// The ONNX model (default: the shipped services/detection/models/drill_detector_int8.onnx).
    #[arg(long)]
    pub model: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "graspline")]
    pub adapter: AdapterArg,
    /// Minimum detection score.
    #[arg(long, default_value_t = 0.8)]
    pub threshold: f32,
    /// ONNX Runtime intra-op threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

impl DetectorArgs {
    pub fn load(&self) -> anyhow::Result<OrtDetector> {
        self.load_with_threshold(self.threshold)
    }

    /// The detector returning every box scored at or above `threshold`.
    pub fn load_with_threshold(&self, threshold: f32) -> anyhow::Result<OrtDetector> {
        let mut cfg = DetectorConfig::new(
            self.model.clone().unwrap_or_else(default_model_path),
            self.adapter.into(),
        );
        cfg.score_threshold = threshold;
        cfg.intra_op_threads = self.threads;
        let path = cfg.model_path.clone();
        OrtDetector::new(cfg).with_context(|| format!("loading the detector {}", path.display()))
    }
}

/// The shipped model, found from any working directory (see `graspline-assets`).
pub fn default_model_path() -> PathBuf {
    graspline_assets::default_path(graspline_assets::Asset::DetectorModel)
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    scenario: String,
    model: String,
    threshold: f32,
    match_iou: f64,
    patterns: &'a [Pattern],
    summary: Summary,
}

pub fn run(args: &DetectEvalArgs) -> anyhow::Result<()> {
    // Boxes below the threshold are reported too (a near miss on a real frame says more than
    // "missed"); they are scored at the threshold.
    let mut det = args
        .detector
        .load_with_threshold(args.detector.threshold.min(REPORT_MIN_SCORE))?;
    let threshold = args.detector.threshold;
    let mut patterns = Vec::new();
    let scenario = match &args.frames {
        Some(dir) => {
            args.scenes.refuse_random_only("a frame directory")?;
            if args.empty.is_some() {
                bail!(
                    "--empty renders drill-free scenes; with --frames the directory's own frames are used"
                );
            }
            eval_frame_dir(dir, &mut det, threshold, &mut patterns)?;
            format!("frames:{}", dir.display())
        }
        None => {
            let k = args.scenes.intrinsics()?;
            let mut sim = Simulator::new(k);
            let source = SceneSource::new(&args.scenes, k)?;
            let empty = args.empty.unwrap_or(match args.scenes.scenario {
                ScenarioKind::Random | ScenarioKind::Household => DEFAULT_EMPTY_RANDOM,
                _ => 0,
            });
            let n = source.len() + empty;
            for i in 0..source.len() {
                let frame = sim.render(&source.get(i)?);
                patterns.push(evaluate(&mut det, &frame.image, &frame.truth, threshold)?);
                progress(patterns.len(), n);
            }
            if empty > 0 {
                let scenes = RandomScenes::new(empty_options(&args.scenes, k)?)?;
                for i in 0..empty {
                    let frame = sim.render(&scenes.scene(i)?);
                    patterns.push(evaluate(&mut det, &frame.image, &frame.truth, threshold)?);
                    progress(patterns.len(), n);
                }
            }
            let name = format!("{:?}", args.scenes.scenario).to_lowercase();
            if empty > 0 {
                format!("{name} + {empty} drill-free")
            } else {
                name
            }
        }
    };
    let summary = summarize(&patterns);
    print!("{}", render_table(&summary));
    let report = Report {
        scenario,
        model: det.config().model_path.display().to_string(),
        threshold,
        match_iou: MATCH_IOU,
        patterns: &patterns,
        summary,
    };
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(&args.json, json).with_context(|| format!("writing {}", args.json.display()))?;
    Ok(())
}

fn progress(done: usize, total: usize) {
    if done.is_multiple_of(200) {
        eprintln!("detected {done}/{total}");
    }
}

/// The random scenario's options with every scene drill-free (the household set's own,
/// for the household set).
fn empty_options(args: &ScenarioArgs, k: CameraIntrinsics) -> anyhow::Result<RandomOptions> {
    if args.scenario == ScenarioKind::Household {
        return Ok(RandomOptions {
            seed: args.seed.wrapping_add(EMPTY_SEED_OFFSET),
            empty_probability: 1.0,
            ..args.random_options(k)?
        });
    }
    Ok(RandomOptions {
        seed: args.seed.wrapping_add(EMPTY_SEED_OFFSET),
        intrinsics: k,
        drills: args.drill_specs()?,
        mesh_drills_dir: Some(args.drills_dir()),
        noise: args.noise.unwrap_or(NoiseModel::StructuredLight),
        empty_probability: 1.0,
        pitch_down_deg: args
            .pitch_deg
            .unwrap_or(RandomOptions::default().pitch_down_deg),
        table_probability: args.table.unwrap_or(0.0),
        ..RandomOptions::default()
    })
}

fn eval_frame_dir(
    dir: &Path,
    det: &mut OrtDetector,
    threshold: f32,
    out: &mut Vec<Pattern>,
) -> anyhow::Result<()> {
    let frames = LabelledFrames::open(dir, "detect-eval")?;
    for &i in frames.indices() {
        let (image, truth) = frames.read(i)?;
        out.push(evaluate(det, &image, &truth, threshold)?);
        progress(out.len(), frames.indices().len());
    }
    Ok(())
}

/// Runs the detector on one frame and scores it. A frame the detector rejects is an error:
/// in an evaluation it means a broken set-up, not a miss.
fn evaluate(
    det: &mut OrtDetector,
    image: &RgbdImage,
    truth: &GroundTruth,
    threshold: f32,
) -> anyhow::Result<Pattern> {
    let t0 = Instant::now();
    let dets = det.detect(&RgbView::packed(&image.rgb, image.width, image.height))?;
    let detect_ms = t0.elapsed().as_secs_f64() * 1e3;
    let boxes = score::reported_boxes(truth.drill.as_ref().map(|d| d.bbox_xyxy), dets);
    let s = score_boxes(&boxes, threshold);
    Ok(Pattern {
        drill: truth
            .drill
            .as_ref()
            .map_or_else(|| score::NO_DRILL.into(), |d| d.name.clone()),
        params: truth.params.clone(),
        detected: s.detected,
        iou: s.iou,
        score: s.score,
        false_positives: s.false_positives,
        boxes,
        detect_ms,
    })
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// The per-drill table and the summary line.
fn render_table(s: &Summary) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let w = s
        .per_drill
        .keys()
        .map(String::len)
        .max()
        .unwrap_or(5)
        .max(5);
    let _ = writeln!(
        t,
        "{:<w$}  {:>10}  {:>8}  {:>9}",
        "drill", "detected", "mean IoU", "min score"
    );
    for (name, d) in &s.per_drill {
        let _ = writeln!(
            t,
            "{name:<w$}  {:>10}  {:>8}  {:>9}",
            format!("{}/{}", d.detected, d.total),
            fmt(d.mean_iou, 3),
            fmt(d.min_score, 3)
        );
    }
    let _ = writeln!(
        t,
        "recall {:.1} % ({}/{}), mean IoU {}, min score {}; false positives {:.3}/frame ({} on {} frames; {} of {} drill-free frames with a detection); detect median {} ms, p95 {} ms (decoding every box down to score 0.05; `cargo bench --bench detector` times the product's 0.8)",
        100.0 * s.recall,
        s.detected,
        s.drill_frames,
        fmt(s.mean_iou, 3),
        fmt(s.min_score, 3),
        s.false_positives_per_frame,
        s.false_positives,
        s.frames,
        s.empty_frames_with_detection,
        s.empty_frames,
        fmt(s.detect_ms_median, 2),
        fmt(s.detect_ms_p95, 2),
    );
    let sweep: Vec<String> = s
        .by_threshold
        .iter()
        .map(|a| {
            format!(
                "{:.1}: recall {:.1} %, {:.3} false/frame, {} drill-free frames boxed",
                a.threshold,
                100.0 * a.recall,
                a.false_positives_per_frame,
                a.empty_frames_with_detection
            )
        })
        .collect();
    let _ = writeln!(
        t,
        "at other thresholds: {}; highest score on a box off the drill {}",
        sweep.join("; "),
        fmt(s.max_score_off_drill, 3)
    );
    t
}
