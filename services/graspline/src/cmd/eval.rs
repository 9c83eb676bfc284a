//! `graspline eval`: grasp accuracy by the paper's equations, on a scenario set or a frame
//! directory, printed in the layout of the paper's Tables 3-6 beside its numbers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use graspline_detection::{Detection, Detector, OrtDetector, RgbView};
use graspline_framedir::{GraspTruth, GroundTruth, RgbdImage};
use graspline_perception::{
    DepthImage, EstimateError, EstimatorConfig, GraspEstimate, GraspEstimator, Method, PixelBox,
    metrics,
};
use graspline_sim::{NoiseModel, Simulator};
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use serde_json::{Map, Value};
use shared_types::CameraIntrinsics;

use super::detect_eval::DetectorArgs;
use super::sim::{LabelledFrames, ScenarioArgs, SceneSource};
use super::tables::{self, PaperTables};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BoxSource {
    /// The ground-truth box of the visible drill: isolates the point-cloud stage.
    Oracle,
    /// The project's trained detector's top-scored box (--model, default the committed
    /// services/detection/models/drill_detector_int8.onnx); a frame without one is a miss.
    Detector,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub scenes: ScenarioArgs,
    /// Evaluate the frames of this frame directory (it must have gt/) instead of a scenario set.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    #[arg(long, default_value = "robust")]
    pub method: Method,
    /// Where the drill box comes from (the product uses its detector; oracle isolates the
    /// point-cloud stage).
    #[arg(long, value_enum, default_value = "detector")]
    pub boxes: BoxSource,
    /// Where to write the per-pattern results and the summary.
    #[arg(long)]
    pub json: PathBuf,
    /// The paper's tables (default: the repository's data/paper/paper_tables.json).
    #[arg(long)]
    pub paper_tables: Option<PathBuf>,
    /// The detector used by --boxes detector.
    #[command(flatten)]
    pub detector: DetectorArgs,
    /// Draw the error distributions and the reliability curve (SVG) into this directory
    /// (`graspline plot` draws the same from the JSON report later).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Move each edge of every box by a random amount within +-this many pixels (the same
    /// moves for the same frames on every run): how much the pose depends on the box.
    #[arg(long, default_value_t = 0.0, value_parser = non_negative_px)]
    pub box_jitter_px: f32,
    /// Another set of box moves (repeat a small set of frames under several).
    #[arg(long, default_value_t = 0)]
    pub box_jitter_seed: u64,
    /// Cut one side of every box (the side drawn per frame, from the jitter seed) by this
    /// fraction of the box's size across it, before any jitter: a detector's box that clips
    /// the drill, as on real frames.
    #[arg(long, default_value_t = 0.0, value_parser = cut_fraction)]
    pub box_cut_frac: f32,
}

fn cut_fraction(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.0..0.9).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a fraction in [0, 0.9)")),
    }
}

fn non_negative_px(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?}: give a number of pixels >= 0")),
    }
}

/// The splitmix64 finalizer.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Reproducible box-edge moves: frame `i`'s edges move by amounts drawn from `i` and the
/// seed alone.
#[derive(Debug, Clone, Copy, Default)]
pub struct BoxJitter {
    pub px: f32,
    pub seed: u64,
    /// Fraction of the box cut off one side (`EvalArgs::box_cut_frac`).
    pub cut_frac: f32,
}

impl BoxJitter {
    pub fn apply(&self, b: [f32; 4], frame: usize) -> [f32; 4] {
        let b = self.cut(b, frame);
        if self.px <= 0.0 {
            return b;
        }
        // Each edge's move is the splitmix64 finalizer of (seed, frame, edge): independent
        // across edges and frames, with no RNG state to thread through.
        let key = mix(self.seed ^ mix(frame as u64));
        std::array::from_fn(|i| {
            let x = mix(key ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let unit = (x >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
            b[i] + self.px * (2.0 * unit as f32 - 1.0)
        })
    }
}

impl BoxJitter {
    /// `b` with the side drawn for `frame` (0 left, 1 top, 2 right, 3 bottom) moved in by
    /// `cut_frac` of the box's size across it.
    fn cut(&self, mut b: [f32; 4], frame: usize) -> [f32; 4] {
        if self.cut_frac <= 0.0 {
            return b;
        }
        let side = (mix(self.seed ^ mix(frame as u64) ^ 0xC07) % 4) as usize;
        let size = if side.is_multiple_of(2) {
            b[2] - b[0]
        } else {
            b[3] - b[1]
        };
        let d = self.cut_frac * size;
        b[side] += if side < 2 { d } else { -d };
        b
    }
}

/// The detector's top-scored box on `image`, `None` when it returned none; a detector
/// failure is logged and is `Err`.
fn top_detection(det: &mut OrtDetector, image: &RgbdImage) -> Result<Option<Detection>, ()> {
    match det.detect(&RgbView::packed(&image.rgb, image.width, image.height)) {
        Ok(dets) => Ok(dets.first().copied()),
        Err(e) => {
            tracing::warn!(error = %e, "detector failed on a frame");
            Err(())
        }
    }
}

/// The estimator on `image`'s depth in the box `[x0, y0, x1, y1]` (source pixels).
fn estimate_boxed(
    estimator: &mut GraspEstimator,
    k: &CameraIntrinsics,
    image: &RgbdImage,
    [x0, y0, x1, y1]: [f32; 4],
) -> Result<GraspEstimate, EstimateError> {
    let depth = DepthImage {
        depth: &image.depth,
        intrinsics: k,
    };
    estimator.estimate(&depth, PixelBox { x0, y0, x1, y1 })
}

/// The estimator on the detector's top box of a frame with no drill (`None`: no box, or the
/// detector failed).
fn false_box(
    estimator: &mut GraspEstimator,
    k: &CameraIntrinsics,
    image: &RgbdImage,
    det: &mut OrtDetector,
) -> Option<FalseBox> {
    let best = top_detection(det, image).ok()??;
    let r = estimate_boxed(estimator, k, image, best.bbox);
    Some(FalseBox {
        box_xyxy_px: best.bbox,
        score: best.score,
        confidence: r.as_ref().ok().map(|g| g.confidence),
        refusal: r.err().map(|e| e.reason()),
    })
}

/// One evaluated frame, as written to the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct Pattern {
    pub drill: String,
    #[serde(flatten)]
    pub params: Map<String, Value>,
    pub detected: bool,
    pub estimated: bool,
    pub position_error_m: Option<f64>,
    pub orientation_error_deg: Option<f64>,
    pub orientation_error_3d_deg: Option<f64>,
    pub confidence: Option<f64>,
    /// The refusal code (`EstimateError::reason`), or why no estimate was tried.
    pub failure: Option<String>,
    /// The refusal in words, with the rule of each fallback that refused.
    pub failure_detail: Option<String>,
    /// The rules that refused (`Refusal::code`), the first one first, then each fallback's.
    pub refusals: Vec<&'static str>,
    /// The pipeline stage of the first refusal (`Stage::code`).
    pub refusal_stage: Option<&'static str>,
    /// The box the estimator was given (detector's or ground truth), pixels.
    pub box_xyxy_px: Option<[f32; 4]>,
    /// That box's IoU with the labelled box (1 for the labelled box itself): a detector box
    /// on the wrong object shows here, not as a pose error on a box-only frame.
    pub box_iou: Option<f64>,
    /// Whether the frame's truth has a grasp (a box-only frame is scored on posed / refused).
    pub has_grasp_truth: bool,
    /// What the estimator returned, in the camera optical frame.
    pub estimate: Option<EstimateOut>,
    /// The frame's grasp truth, in the camera optical frame, so that an error can be split
    /// into its directions (height over the floor, along the chuck, across it).
    pub truth: Option<TruthOut>,
    /// A frame with no drill, detector boxes: what the estimator made of the detector's top
    /// box, if it returned one (a pose here is a pose of something that is not a drill).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub without_drill: Option<FalseBox>,
}

/// The detector's top box on a frame with no drill, and the estimator's answer to it.
#[derive(Debug, Clone, Serialize)]
pub struct FalseBox {
    pub box_xyxy_px: [f32; 4],
    pub score: f32,
    /// The pose's confidence, or `None` when the estimator refused the box.
    pub confidence: Option<f64>,
    /// The refusal code, when it refused.
    pub refusal: Option<&'static str>,
}

/// A frame's grasp truth, in the camera optical frame (REP 103).
#[derive(Debug, Clone, Serialize)]
pub struct TruthOut {
    pub grasp_position_m: [f64; 3],
    pub chuck_axis: [f64; 3],
    pub floor_normal: [f64; 3],
}

impl Pattern {
    /// A frame of `drill` not evaluated yet.
    pub fn empty(drill: &str) -> Self {
        Self {
            drill: drill.into(),
            params: Map::new(),
            detected: false,
            estimated: false,
            position_error_m: None,
            orientation_error_deg: None,
            orientation_error_3d_deg: None,
            confidence: None,
            failure: None,
            failure_detail: None,
            refusals: Vec::new(),
            refusal_stage: None,
            box_xyxy_px: None,
            box_iou: None,
            has_grasp_truth: false,
            estimate: None,
            truth: None,
            without_drill: None,
        }
    }
}

/// A returned pose, in the camera optical frame (REP 103: x right, y down, z forward).
#[derive(Debug, Clone, Serialize)]
pub struct EstimateOut {
    pub position_m: [f64; 3],
    pub chuck_axis: [f64; 3],
    pub floor_normal: [f64; 3],
    pub posture: graspline_perception::Posture,
    pub confidence: f64,
    pub points_used: usize,
    /// What the confidence was made from (robust method).
    pub evidence: Option<graspline_perception::Evidence>,
    /// The rule that capped the confidence below the arm's threshold whatever the fit said
    /// (`Evidence::cap`), if one did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capped: Option<&'static str>,
}

impl EstimateOut {
    pub fn of(est: &GraspEstimate) -> Self {
        Self {
            position_m: est.position_m.coords.into(),
            chuck_axis: est.chuck_axis.into_inner().into(),
            floor_normal: est.floor_normal.into_inner().into(),
            posture: est.posture,
            confidence: est.confidence,
            points_used: est.points_used,
            evidence: est.evidence,
            capped: est.evidence.and_then(|e| e.cap()),
        }
    }
}

/// A pose's errors against its frame's grasp truth, by the paper's equations.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PoseErrors {
    pub position_error_m: f64,
    /// The chuck direction's error about the floor normal (the paper's).
    pub orientation_error_deg: f64,
    pub orientation_error_3d_deg: f64,
}

impl PoseErrors {
    /// `floor_normal`: the truth's, the plane the paper's orientation error is measured in.
    pub fn of(est: &GraspEstimate, grasp: &GraspTruth, floor_normal: [f64; 3]) -> Self {
        let truth_axis = Vector3::from(grasp.chuck_axis);
        Self {
            position_error_m: metrics::position_error_m(
                &est.position_m,
                &Point3::from(grasp.position_m),
            ),
            orientation_error_deg: metrics::orientation_error_deg(
                &est.chuck_axis,
                &truth_axis,
                &Vector3::from(floor_normal),
            ),
            orientation_error_3d_deg: metrics::orientation_error_3d_deg(
                &est.chuck_axis,
                &truth_axis,
            ),
        }
    }
}

#[derive(Debug, Serialize)]
struct Stats {
    mean: Option<f64>,
    p95: Option<f64>,
    max: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Summary {
    count: usize,
    success_rate: f64,
    /// Frames posed and refused (a frame with no box, or no drill, is neither).
    posed: usize,
    refused: usize,
    /// Frames whose truth has a grasp: the pose errors below are over those.
    with_grasp_truth: usize,
    /// Refused frames per first rule, per stage of it, and per rule anywhere in the chain
    /// of fallbacks.
    refusals: RefusalSummary,
    /// Poses per rule that capped their confidence (`Evidence::cap`).
    capped: BTreeMap<&'static str, usize>,
    /// Per confidence bin: poses and their share within 2 cm / 10 deg.
    reliability: super::reliability::Reliability,
    position_error_m: Stats,
    orientation_error_deg: Stats,
    orientation_error_3d_deg: Stats,
    /// Frames with no drill (`--drill-free`, detector boxes): how many, how many had a box,
    /// and how many of those boxes the estimator posed, at any confidence and at >= 0.5.
    without_drill: WithoutDrill,
}

#[derive(Debug, Default, Serialize, PartialEq)]
struct WithoutDrill {
    frames: usize,
    boxed: usize,
    posed: usize,
    posed_at_0_5: usize,
}

#[derive(Debug, Default, Serialize)]
struct RefusalSummary {
    by_code: BTreeMap<&'static str, usize>,
    by_stage: BTreeMap<&'static str, usize>,
    in_chain: BTreeMap<&'static str, usize>,
}

impl RefusalSummary {
    fn of(patterns: &[Pattern]) -> Self {
        let mut s = Self::default();
        for p in patterns {
            if let Some(first) = p.refusals.first() {
                *s.by_code.entry(first).or_default() += 1;
            }
            if let Some(stage) = p.refusal_stage {
                *s.by_stage.entry(stage).or_default() += 1;
            }
            let mut seen: Vec<&str> = p.refusals.clone();
            seen.sort_unstable();
            seen.dedup();
            for r in seen {
                *s.in_chain.entry(r).or_default() += 1;
            }
        }
        s
    }
}

#[derive(Debug, Serialize)]
struct Report<'a> {
    method: &'a str,
    scenario: String,
    boxes: &'a str,
    patterns: &'a [Pattern],
    summary: Summary,
}

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let mut detector = match args.boxes {
        BoxSource::Detector => Some(args.detector.load()?),
        BoxSource::Oracle => None,
    };
    // A simulated ideal camera has no mixed depth at edges: the drill keeps its silhouette.
    let ideal = args.frames.is_none() && args.scenes.noise_model() == NoiseModel::Ideal;
    let mut estimator = GraspEstimator::new(EstimatorConfig {
        method: args.method,
        ..if ideal {
            EstimatorConfig::ideal_camera()
        } else {
            EstimatorConfig::default()
        }
    });
    let jitter = BoxJitter {
        px: args.box_jitter_px,
        seed: args.box_jitter_seed,
        cut_frac: args.box_cut_frac,
    };
    if args.frames.is_some() {
        args.scenes.refuse_random_only("a frame directory")?;
    }
    let (patterns, scenario) = match &args.frames {
        Some(dir) => (
            eval_frame_dir(dir, &mut estimator, detector.as_mut(), jitter)?,
            format!("frames:{}", dir.display()),
        ),
        None => {
            let k = args.scenes.intrinsics()?;
            let source = SceneSource::new(&args.scenes, k)?;
            let mut sim = Simulator::new(k);
            let mut out = Vec::with_capacity(source.len());
            for i in 0..source.len() {
                let frame = sim.render(&source.get(i)?);
                out.push(evaluate(
                    &mut estimator,
                    &frame.intrinsics,
                    &frame.image,
                    &frame.truth,
                    detector.as_mut(),
                    jitter,
                    i,
                ));
                if (i + 1) % 100 == 0 {
                    eprintln!("evaluated {}/{}", i + 1, source.len());
                }
            }
            (out, format!("{:?}", args.scenes.scenario).to_lowercase())
        }
    };
    let method_name = format!("{:?}", args.method).to_lowercase();
    let method = method_name.as_str();
    let boxes = match args.boxes {
        BoxSource::Oracle => "oracle",
        BoxSource::Detector => "detector",
    };
    let paper_path = args
        .paper_tables
        .clone()
        .unwrap_or_else(tables::default_path);
    let paper = match PaperTables::load(&paper_path) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("note: the paper's tables are not shown ({e:#})");
            None
        }
    };
    print!("{}", tables::render(&patterns, paper.as_ref(), method));
    let summary = summarize(&patterns);
    println!(
        "{method}: {} patterns, {:.1} % estimated; position error mean {} / p95 {} / max {} m; orientation error mean {} / p95 {} / max {} deg (3-D: p95 {} deg)",
        summary.count,
        100.0 * summary.success_rate,
        fmt(summary.position_error_m.mean, 4),
        fmt(summary.position_error_m.p95, 4),
        fmt(summary.position_error_m.max, 4),
        fmt(summary.orientation_error_deg.mean, 2),
        fmt(summary.orientation_error_deg.p95, 2),
        fmt(summary.orientation_error_deg.max, 2),
        fmt(summary.orientation_error_3d_deg.p95, 2),
    );
    if summary.with_grasp_truth < summary.count {
        println!(
            "{} of {} frames have grasp truth (the errors above are over those); posed {}, refused {}",
            summary.with_grasp_truth, summary.count, summary.posed, summary.refused
        );
    }
    if args.frames.is_some() {
        print_frames(&patterns);
    }
    let w = &summary.without_drill;
    if w.frames > 0 && args.boxes == BoxSource::Detector {
        println!(
            "frames without a drill: {}; the detector boxed something on {}, the estimator posed {} of those ({} at confidence >= 0.5)",
            w.frames, w.boxed, w.posed, w.posed_at_0_5
        );
    }
    print_counts("refused, by first rule", &summary.refusals.by_code);
    print_counts(
        "posed with the confidence capped (at most 0.4)",
        &summary.capped,
    );
    super::reliability::print(&summary.reliability);
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let samples: Vec<_> = patterns
            .iter()
            .filter_map(super::reliability::Sample::of)
            .collect();
        let title = format!("{scenario} / {method} / {boxes} boxes");
        match super::eval_plot::draw(&samples, &title, dir) {
            Ok(files) => files.iter().for_each(|f| println!("wrote {}", f.display())),
            // A set with no grasp truth (box-only frames) still gets its report.
            Err(e) => eprintln!("note: no plots: {e:#}"),
        }
    }
    let report = Report {
        method,
        scenario,
        boxes,
        patterns: &patterns,
        summary,
    };
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(&args.json, json).with_context(|| format!("writing {}", args.json.display()))?;
    Ok(())
}

/// One line per frame of a recorded set (those are few, and each is looked at).
fn print_frames(patterns: &[Pattern]) {
    println!("frame  drill                 box IoU  outcome");
    for (i, p) in patterns.iter().enumerate() {
        let outcome = if p.estimated {
            match (p.position_error_m, p.orientation_error_deg) {
                (Some(pos), Some(ori)) => format!(
                    "posed, confidence {}, {:.1} cm / {ori:.1} deg off",
                    fmt(p.confidence, 2),
                    pos * 100.0
                ),
                _ => format!("posed, confidence {}", fmt(p.confidence, 2)),
            }
        } else if !p.detected {
            format!("no box: {}", p.failure.as_deref().unwrap_or("-"))
        } else {
            format!(
                "refused: {}",
                p.refusals
                    .first()
                    .copied()
                    .or(p.failure.as_deref())
                    .unwrap_or("-")
            )
        };
        println!(
            "{:>5}  {:<20}  {:>7}  {outcome}",
            p.params
                .get("index")
                .map_or_else(|| i.to_string(), |v| v.to_string()),
            p.drill,
            fmt(p.box_iou, 2)
        );
    }
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

fn eval_frame_dir(
    dir: &Path,
    estimator: &mut GraspEstimator,
    mut detector: Option<&mut OrtDetector>,
    jitter: BoxJitter,
) -> anyhow::Result<Vec<Pattern>> {
    let frames = LabelledFrames::open(dir, "eval")?;
    let k = frames.intrinsics();
    let mut out = Vec::with_capacity(frames.indices().len());
    for &i in frames.indices() {
        let (image, truth) = frames.read(i)?;
        out.push(evaluate(
            estimator,
            &k,
            &image,
            &truth,
            detector.as_deref_mut(),
            jitter,
            i,
        ));
    }
    Ok(out)
}

/// Runs the estimator on one frame and scores it against its ground truth; the drill box comes
/// from `detector` if given (its top-scored detection), else from the ground truth, and is
/// then moved by `jitter` (frame number `frame`).
pub fn evaluate(
    estimator: &mut GraspEstimator,
    k: &CameraIntrinsics,
    image: &RgbdImage,
    truth: &GroundTruth,
    detector: Option<&mut OrtDetector>,
    jitter: BoxJitter,
    frame: usize,
) -> Pattern {
    let mut p = Pattern::empty(
        &truth
            .drill
            .as_ref()
            .map_or_else(|| "none".into(), |d| d.name.clone()),
    );
    p.params = truth.params.clone();
    let Some(d) = &truth.drill else {
        p.failure = Some("no_drill_in_ground_truth".into());
        p.without_drill = detector.and_then(|det| false_box(estimator, k, image, det));
        return p;
    };
    p.truth = d.grasp.as_ref().map(|g| TruthOut {
        grasp_position_m: g.position_m,
        chuck_axis: g.chuck_axis,
        floor_normal: truth.floor_normal,
    });
    p.has_grasp_truth = p.truth.is_some();
    let [x0, y0, x1, y1] = match detector {
        None => d.bbox_xyxy.map(|v| v as f32),
        Some(det) => match top_detection(det, image) {
            Ok(Some(best)) => best.bbox,
            Ok(None) => {
                p.failure = Some("not_detected".into());
                return p;
            }
            Err(()) => {
                p.failure = Some("detector_error".into());
                return p;
            }
        },
    };
    p.detected = true;
    let [x0, y0, x1, y1] = jitter.apply([x0, y0, x1, y1], frame);
    p.box_xyxy_px = Some([x0, y0, x1, y1]);
    p.box_iou = Some(f64::from(graspline_detection::iou(
        &[x0, y0, x1, y1],
        &d.bbox_xyxy.map(|v| v as f32),
    )));
    match estimate_boxed(estimator, k, image, [x0, y0, x1, y1]) {
        Ok(est) => {
            p.estimated = true;
            p.confidence = Some(est.confidence);
            p.estimate = Some(EstimateOut::of(&est));
            if let Some(g) = &d.grasp {
                let e = PoseErrors::of(&est, g, truth.floor_normal);
                p.position_error_m = Some(e.position_error_m);
                p.orientation_error_deg = Some(e.orientation_error_deg);
                p.orientation_error_3d_deg = Some(e.orientation_error_3d_deg);
            }
        }
        Err(e) => {
            p.failure = Some(e.reason().to_string());
            p.failure_detail = Some(e.to_string());
            p.refusals = e.rules().into_iter().map(|r| r.code()).collect();
            p.refusal_stage = Some(e.rule().stage().code());
        }
    }
    p
}

fn summarize(patterns: &[Pattern]) -> Summary {
    let stats = |f: fn(&Pattern) -> Option<f64>| {
        let mut v: Vec<f64> = patterns.iter().filter_map(f).collect();
        v.sort_by(f64::total_cmp);
        Stats {
            mean: (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64),
            p95: percentile(&v, 0.95),
            max: v.last().copied(),
        }
    };
    let ok = patterns.iter().filter(|p| p.estimated).count();
    Summary {
        count: patterns.len(),
        success_rate: if patterns.is_empty() {
            0.0
        } else {
            ok as f64 / patterns.len() as f64
        },
        posed: ok,
        refused: patterns
            .iter()
            .filter(|p| p.detected && !p.estimated)
            .count(),
        with_grasp_truth: patterns.iter().filter(|p| p.has_grasp_truth).count(),
        refusals: RefusalSummary::of(patterns),
        capped: patterns
            .iter()
            .filter_map(|p| p.estimate.as_ref()?.capped)
            .fold(BTreeMap::new(), |mut m, c| {
                *m.entry(c).or_default() += 1;
                m
            }),
        reliability: super::reliability::table(patterns),
        position_error_m: stats(|p| p.position_error_m),
        orientation_error_deg: stats(|p| p.orientation_error_deg),
        orientation_error_3d_deg: stats(|p| p.orientation_error_3d_deg),
        without_drill: without_drill(patterns),
    }
}

fn without_drill(patterns: &[Pattern]) -> WithoutDrill {
    let free = patterns
        .iter()
        .filter(|p| p.failure.as_deref() == Some("no_drill_in_ground_truth"));
    let mut w = WithoutDrill::default();
    for p in free {
        w.frames += 1;
        let Some(b) = &p.without_drill else { continue };
        w.boxed += 1;
        if let Some(c) = b.confidence {
            w.posed += 1;
            w.posed_at_0_5 += usize::from(c >= 0.5);
        }
    }
    w
}

/// `what: code n, code n, ...` on one line; nothing when there are none.
fn print_counts(what: &str, counts: &BTreeMap<&'static str, usize>) {
    if counts.is_empty() {
        return;
    }
    let list: Vec<String> = counts.iter().map(|(c, n)| format!("{c} {n}")).collect();
    println!("{what}: {}", list.join(", "));
}

/// Nearest-rank percentile of sorted values.
pub fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    Some(sorted[rank - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_jitter_is_bounded_reproducible_and_per_frame() {
        let b = [100.0, 50.0, 200.0, 150.0];
        assert_eq!(BoxJitter::default().apply(b, 3), b);
        let j = BoxJitter {
            px: 6.0,
            ..Default::default()
        };
        let mut moved = 0;
        for frame in 0..200 {
            let m = j.apply(b, frame);
            assert_eq!(m, j.apply(b, frame));
            for (a, o) in m.iter().zip(&b) {
                assert!((a - o).abs() <= 6.0);
                moved += usize::from((a - o).abs() > 3.0);
            }
        }
        // Uniform on +-6 px: about half the moves are over 3 px.
        assert!((300..500).contains(&moved), "{moved}");
        assert_ne!(j.apply(b, 0), j.apply(b, 1));
        // No edge repeats a neighbouring frame's move of another edge.
        let d = |f: usize| {
            j.apply(b, f)
                .iter()
                .zip(&b)
                .map(|(m, o)| m - o)
                .collect::<Vec<_>>()
        };
        let (f0, f1) = (d(10), d(11));
        assert!(f0.iter().all(|x| !f1.contains(x)), "{f0:?} {f1:?}");
        assert_ne!(j.apply(b, 0), BoxJitter { seed: 1, ..j }.apply(b, 0));
    }

    #[test]
    fn poses_of_boxes_on_frames_without_a_drill_are_counted() {
        let free = |b: Option<(Option<f64>, Option<&'static str>)>| Pattern {
            failure: Some("no_drill_in_ground_truth".into()),
            without_drill: b.map(|(confidence, refusal)| FalseBox {
                box_xyxy_px: [0.0, 0.0, 10.0, 10.0],
                score: 0.9,
                confidence,
                refusal,
            }),
            ..Pattern::empty("none")
        };
        let drill = Pattern {
            detected: true,
            estimated: true,
            confidence: Some(0.9),
            ..Pattern::empty("a")
        };
        let patterns = [
            free(None),
            free(Some((None, Some("parts_not_separable")))),
            free(Some((Some(0.3), None))),
            free(Some((Some(0.7), None))),
            drill,
        ];
        assert_eq!(
            without_drill(&patterns),
            WithoutDrill {
                frames: 4,
                boxed: 3,
                posed: 2,
                posed_at_0_5: 1,
            }
        );
    }

    #[test]
    fn box_cut_takes_the_fraction_off_one_side_and_every_side_comes_up() {
        let b = [100.0, 50.0, 200.0, 250.0];
        let cut = BoxJitter {
            cut_frac: 0.3,
            ..Default::default()
        };
        let mut sides = [0; 4];
        for frame in 0..100 {
            let c = cut.apply(b, frame);
            let moved: Vec<usize> = (0..4).filter(|&i| c[i] != b[i]).collect();
            assert_eq!(moved.len(), 1, "{c:?}");
            let i = moved[0];
            let expected = [b[0] + 30.0, b[1] + 60.0, b[2] - 30.0, b[3] - 60.0][i];
            assert_eq!(c[i], expected);
            sides[i] += 1;
        }
        assert!(sides.iter().all(|&n| n > 10), "{sides:?}");
    }
}
