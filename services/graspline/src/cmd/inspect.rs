//! `graspline inspect`: what the detector and the estimator made of each frame of a frame
//! directory, as pictures a person can look at. Per frame, in `--out`:
//!
//! * `NNNNNN.png`: the colour image with every detector box scored at least 0.05 (below the
//!   threshold thin and dim, kept ones bold, each with its score), the labelled box
//!   ("truth"), the estimated grip centre (cross in a circle) with an 8 cm arrow along the
//!   chuck axis, the true grasp the same way in the truth's colour when there is one, and a
//!   line per box source: posture and confidence, the refusal code and its reason, or
//!   "no box";
//! * `NNNNNN.ply`: the points of the box the estimate used, coloured by the role the
//!   estimator gave them ([`ply::ROLES`]; `--boxes both`: the oracle box's in
//!   `NNNNNN-oracle.ply`); none when there was no box;
//! * `summary.json`: per frame the boxes (score, IoU with the labelled box), the box used,
//!   the pose or the refusal, and the errors against the truth's grasp.
//!
//! The roles come from [`GraspEstimator::estimate_traced`], which returns exactly
//! `estimate`'s result. Robust method: support-plane inliers, the drill's points split into
//! body / grip / battery by the standing fit's own grip band, the drill's points unsplit for
//! a lying drill (its fits split it along the floor, not by height: no band to show), the
//! rest grey. Paper method: every point grey (its cut and clusters are not exposed).
//!
//! No part is guessed from the pose: a lying drill's points stay "part unknown" rather than
//! being split by a rule the estimator did not use.
//!
//! Frames need no ground truth: a frame without it, or with a box-only truth, is shown with
//! what it has. `--boxes oracle` needs no model (and draws no detector boxes).
//!
//! Drawing ([`draw`]): `font8x8`'s bitmap font for the text, and the few shapes (lines,
//! boxes, crosses, circles, arrows) by hand; `imageproc` would need a TrueType font file
//! for its text and brings a second `nalgebra`, `rand` and more into the build.

mod draw;
mod overlay;
mod ply;
mod summary;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use graspline_detection::{Detection, Detector, OrtDetector, RgbView};
use graspline_framedir::{FrameDir, GroundTruth, RgbdImage};
use graspline_perception::{
    DepthImage, EstimatorConfig, GraspEstimator, Method, PixelBox, Posture, TracedPoint,
};
use shared_types::CameraIntrinsics;

use super::detect_eval::score::reported_boxes;
use super::detect_eval::{DetectorArgs, REPORT_MIN_SCORE};
use super::eval::{EstimateOut, PoseErrors};
use overlay::{Drawn, Overlay};
use summary::{BoxOut, FrameSummary, RefusalOut, Report, Run, Source, one_line};

/// Where the box the estimator is given comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InspectBoxes {
    /// The detector's top box at or above --threshold (`eval --boxes detector`).
    #[value(alias = "detector")]
    Model,
    /// The frame's labelled box; needs no model.
    Oracle,
    /// Both, one estimate each: how much of a failure is the detector's.
    Both,
}

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The frame directory (services/framedir; ground truth optional per frame).
    #[arg(long)]
    pub frames: PathBuf,
    /// Where to write NNNNNN.png, NNNNNN.ply and summary.json (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Only this frame (repeat for several); default every frame.
    #[arg(long = "index", value_name = "N")]
    pub indices: Vec<usize>,
    #[arg(long, value_enum, default_value = "model")]
    pub boxes: InspectBoxes,
    #[arg(long, default_value = "robust")]
    pub method: Method,
    /// The detector used by --boxes model|both.
    #[command(flatten)]
    pub detector: DetectorArgs,
}

fn sources(boxes: InspectBoxes) -> &'static [Source] {
    match boxes {
        InspectBoxes::Model => &[Source::Model],
        InspectBoxes::Oracle => &[Source::Oracle],
        InspectBoxes::Both => &[Source::Model, Source::Oracle],
    }
}

pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let frames = open_frames(&args.frames)?;
    let indices = selected(&frames, &args.indices)?;
    let uses_model = args.boxes != InspectBoxes::Oracle;
    // Boxes below the threshold are drawn too (a near miss says more than "no box"); the
    // estimate takes the top one at or above it, as `eval` does.
    let mut detector = if uses_model {
        Some(
            args.detector
                .load_with_threshold(args.detector.threshold.min(REPORT_MIN_SCORE))?,
        )
    } else {
        None
    };
    let mut estimator = GraspEstimator::new(EstimatorConfig {
        method: args.method,
        ..EstimatorConfig::default()
    });
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output directory {}", args.out.display()))?;
    let mut ctx = FrameContext {
        k: *frames.intrinsics(),
        out: &args.out,
        sources: sources(args.boxes),
        threshold: args.detector.threshold,
        method: args.method,
        estimator: &mut estimator,
        detector: detector.as_mut(),
    };
    let mut summaries = Vec::with_capacity(indices.len());
    for &i in &indices {
        let (image, truth) = frames
            .read(i)
            .with_context(|| format!("reading frame {i} of {}", args.frames.display()))?;
        let s = ctx.inspect(i, &image, truth.as_ref())?;
        println!("{}", one_line(&s));
        summaries.push(s);
    }
    let report = Report {
        frames_dir: args.frames.display().to_string(),
        method: format!("{:?}", args.method).to_lowercase(),
        boxes: sources(args.boxes),
        model: detector
            .as_ref()
            .map(|d| d.config().model_path.display().to_string()),
        threshold: uses_model.then_some(args.detector.threshold),
        frames: &summaries,
    };
    let path = args.out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    println!(
        "wrote {} frame(s) to {}",
        summaries.len(),
        args.out.display()
    );
    Ok(())
}

/// Opens the frame directory, saying plainly when it is not there (the reader's own error
/// would name `camera.json`).
fn open_frames(dir: &Path) -> anyhow::Result<FrameDir> {
    if !dir.is_dir() {
        bail!(
            "frame directory {} does not exist (or is not a directory)",
            dir.display()
        );
    }
    FrameDir::open(dir).with_context(|| format!("opening frame directory {}", dir.display()))
}

/// The frames to inspect: `--index` values in the order given (each once), else all.
fn selected(frames: &FrameDir, wanted: &[usize]) -> anyhow::Result<Vec<usize>> {
    let have = frames.indices();
    if wanted.is_empty() {
        return Ok(have.to_vec());
    }
    let mut out: Vec<usize> = Vec::with_capacity(wanted.len());
    for &i in wanted {
        if have.binary_search(&i).is_err() {
            let (first, last) = (have[0], have[have.len() - 1]);
            bail!(
                "frame {i} is not in {} ({} frames, indices {first}..={last})",
                frames.dir().display(),
                have.len()
            );
        }
        if !out.contains(&i) {
            out.push(i);
        }
    }
    Ok(out)
}

/// What every frame's inspection shares.
struct FrameContext<'a> {
    k: CameraIntrinsics,
    out: &'a Path,
    sources: &'static [Source],
    threshold: f32,
    method: Method,
    estimator: &'a mut GraspEstimator,
    detector: Option<&'a mut OrtDetector>,
}

impl FrameContext<'_> {
    fn inspect(
        &mut self,
        index: usize,
        image: &RgbdImage,
        truth: Option<&GroundTruth>,
    ) -> anyhow::Result<FrameSummary> {
        let drill = truth.and_then(|t| t.drill.as_ref());
        let truth_box = drill.map(|d| d.bbox_xyxy);
        let (dets, detector_error) = match self.detector.as_deref_mut() {
            None => (Vec::new(), None),
            Some(det) => {
                match det.detect(&RgbView::packed(&image.rgb, image.width, image.height)) {
                    Ok(d) => (d.to_vec(), None),
                    Err(e) => {
                        tracing::warn!(frame = index, error = %e, "detector failed on a frame");
                        (Vec::new(), Some(e.to_string()))
                    }
                }
            }
        };
        let boxes: Vec<BoxOut> = reported_boxes(truth_box, &dets)
            .into_iter()
            .map(|b| BoxOut {
                kept: b.score >= f64::from(self.threshold),
                b,
            })
            .collect();
        let mut runs = Vec::new();
        let mut drawn = Vec::new();
        for (n, &source) in self.sources.iter().enumerate() {
            let ply_name = if n == 0 {
                format!("{index:06}.ply")
            } else {
                format!("{index:06}-{}.ply", source.name())
            };
            let (run, d) = self.estimate(index, source, image, truth, &dets, &ply_name)?;
            runs.push(run);
            drawn.push(d);
        }
        let png = format!("{index:06}.png");
        let style = Overlay {
            k: self.k,
            threshold: self.threshold,
            detector_ran: self.detector.is_some(),
        };
        let canvas = style.draw(image, truth, &dets, &drawn);
        let path = self.out.join(&png);
        image::save_buffer(
            &path,
            &canvas.rgb,
            canvas.width,
            canvas.height,
            image::ExtendedColorType::Rgb8,
        )
        .with_context(|| format!("writing {}", path.display()))?;
        tracing::info!(frame = index, png = %path.display(), "inspected");
        Ok(FrameSummary {
            index,
            png,
            drill: drill.map(|d| d.name.clone()),
            has_truth: truth.is_some(),
            has_grasp_truth: drill.is_some_and(|d| d.grasp.is_some()),
            truth_box_xyxy_px: truth_box,
            boxes,
            detector_error,
            runs,
        })
    }

    /// The estimate from `source`'s box, its PLY, and the line the overlay shows for it.
    fn estimate(
        &mut self,
        index: usize,
        source: Source,
        image: &RgbdImage,
        truth: Option<&GroundTruth>,
        dets: &[Detection],
        ply_name: &str,
    ) -> anyhow::Result<(Run, Drawn)> {
        let drill = truth.and_then(|t| t.drill.as_ref());
        let chosen: Result<([f32; 4], Option<f64>), String> = match source {
            Source::Model => dets
                .iter()
                .find(|d| d.score >= self.threshold)
                .map(|d| (d.bbox, Some(f64::from(d.score))))
                .ok_or_else(|| match dets.first() {
                    Some(best) => format!(
                        "best box scored {:.2} < threshold {}",
                        best.score, self.threshold
                    ),
                    None => format!("no box scored >= {REPORT_MIN_SCORE}"),
                }),
            Source::Oracle => drill
                .map(|d| (d.bbox_xyxy.map(|v| v as f32), None))
                .ok_or_else(|| "the frame has no labelled box".to_owned()),
        };
        let mut run = Run {
            boxes: source,
            box_xyxy_px: None,
            box_score: None,
            box_iou: None,
            outcome: "no_box",
            no_box: None,
            estimate: None,
            refusal: None,
            errors: None,
            ply: None,
            points: BTreeMap::new(),
        };
        let label = source.name();
        let (bbox, score) = match chosen {
            Ok(c) => c,
            Err(why) => {
                let line = format!("{label}: no box ({why})");
                run.no_box = Some(why);
                return Ok((
                    run,
                    Drawn {
                        source: source.name(),
                        estimate: None,
                        line,
                    },
                ));
            }
        };
        run.box_xyxy_px = Some(bbox);
        run.box_score = score;
        run.box_iou = drill.map(|d| {
            f64::from(graspline_detection::iou(
                &bbox,
                &d.bbox_xyxy.map(|v| v as f32),
            ))
        });
        let depth = DepthImage {
            depth: &image.depth,
            intrinsics: &self.k,
        };
        let [x0, y0, x1, y1] = bbox;
        let (result, trace) = self
            .estimator
            .estimate_traced(&depth, PixelBox { x0, y0, x1, y1 });
        if !trace.points.is_empty() {
            let method = format!("{:?}", self.method).to_lowercase();
            let comment = format!("graspline inspect: frame {index}, {label} box, {method} method");
            let path = self.out.join(ply_name);
            ply::write(&path, &trace.points, &comment)?;
            run.ply = Some(ply_name.to_owned());
            run.points = count_roles(&trace.points);
        }
        let line = match &result {
            Ok(est) => {
                run.outcome = "posed";
                run.estimate = Some(EstimateOut::of(est));
                run.errors = truth.and_then(|t| {
                    let g = t.drill.as_ref()?.grasp.as_ref()?;
                    Some(PoseErrors::of(est, g, t.floor_normal))
                });
                let off = run.errors.map_or(String::new(), |e| {
                    format!(
                        ", {:.1} cm / {:.1} deg off",
                        e.position_error_m * 100.0,
                        e.orientation_error_deg
                    )
                });
                let posture = match est.posture {
                    Posture::Standing => "standing",
                    Posture::Lying => "lying",
                };
                // Why the arm would not act on it, whatever the fit said.
                let capped = summary::capped_note(est.evidence.and_then(|e| e.cap()));
                let grown = est
                    .evidence
                    .and_then(|e| e.grown_box_px)
                    .map_or(String::new(), |b| {
                        format!(" (in the box grown to the object it clipped: {b:?})")
                    });
                format!(
                    "{label}: {posture}, confidence {:.2}{capped}{grown}{off}",
                    est.confidence
                )
            }
            Err(e) => {
                run.outcome = "refused";
                let r = RefusalOut::of(e);
                let line = format!(
                    "{label}: refused {} ({}): {}",
                    r.code,
                    r.rules.join(", "),
                    r.detail
                );
                run.refusal = Some(r);
                line
            }
        };
        Ok((
            run,
            Drawn {
                source: source.name(),
                estimate: result.ok(),
                line,
            },
        ))
    }
}

fn count_roles(points: &[TracedPoint]) -> BTreeMap<&'static str, usize> {
    let mut m = BTreeMap::new();
    for p in points {
        *m.entry(ply::role_name(p.role)).or_default() += 1;
    }
    m
}
