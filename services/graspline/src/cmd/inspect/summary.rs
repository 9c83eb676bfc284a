//! What `summary.json` holds, and the one line per frame on standard output.

use std::collections::BTreeMap;

use graspline_perception::EstimateError;
use serde::Serialize;

use crate::cmd::detect_eval::score::ReportedBox;
use crate::cmd::eval::{EstimateOut, PoseErrors};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    Model,
    Oracle,
}

impl Source {
    pub fn name(self) -> &'static str {
        match self {
            Self::Model => "model",
            Self::Oracle => "oracle",
        }
    }
}

#[derive(Debug, Serialize)]
pub struct Report<'a> {
    pub frames_dir: String,
    pub method: String,
    pub boxes: &'static [Source],
    /// The model and its threshold (`null` with --boxes oracle).
    pub model: Option<String>,
    pub threshold: Option<f32>,
    pub frames: &'a [FrameSummary],
}

#[derive(Debug, Serialize)]
pub struct FrameSummary {
    pub index: usize,
    pub png: String,
    /// The drill the truth names (`null`: no truth, or a drill-free one).
    pub drill: Option<String>,
    pub has_truth: bool,
    pub has_grasp_truth: bool,
    pub truth_box_xyxy_px: Option<[f64; 4]>,
    /// Detector boxes scored >= 0.05, best first, with their IoU with the labelled box.
    pub boxes: Vec<BoxOut>,
    /// Why there are no detector boxes though the detector ran.
    pub detector_error: Option<String>,
    /// One per box source.
    pub runs: Vec<Run>,
}

#[derive(Debug, Serialize)]
pub struct BoxOut {
    #[serde(flatten)]
    pub b: ReportedBox,
    /// At or above the detector threshold.
    pub kept: bool,
}

#[derive(Debug, Serialize)]
pub struct Run {
    pub boxes: Source,
    /// The box given to the estimator; `null`: none ("no box").
    pub box_xyxy_px: Option<[f32; 4]>,
    pub box_score: Option<f64>,
    pub box_iou: Option<f64>,
    /// `posed`, `refused` or `no_box`.
    pub outcome: &'static str,
    /// Why there was no box.
    pub no_box: Option<String>,
    pub estimate: Option<EstimateOut>,
    pub refusal: Option<RefusalOut>,
    /// Against the truth's grasp, when it has one.
    pub errors: Option<PoseErrors>,
    pub ply: Option<String>,
    /// The PLY's points per role.
    pub points: BTreeMap<&'static str, usize>,
}

#[derive(Debug, Serialize)]
pub struct RefusalOut {
    /// `EstimateError::reason`: the stable code the pipeline's pose messages carry.
    pub code: &'static str,
    /// Every rule that refused (`Refusal::code`), the first one first.
    pub rules: Vec<&'static str>,
    pub stage: &'static str,
    pub detail: String,
}

impl RefusalOut {
    pub fn of(e: &EstimateError) -> Self {
        Self {
            code: e.reason(),
            rules: e.rules().into_iter().map(|r| r.code()).collect(),
            stage: e.rule().stage().code(),
            detail: e.to_string(),
        }
    }
}

/// ` (capped: RULE)` where a rule capped the pose's confidence (`Evidence::cap`), else nothing.
pub fn capped_note(capped: Option<&str>) -> String {
    capped.map_or(String::new(), |c| format!(" (capped: {c})"))
}

/// The frame on one line of standard output.
pub fn one_line(s: &FrameSummary) -> String {
    let runs: Vec<String> = s
        .runs
        .iter()
        .map(|r| {
            let what = match (&r.estimate, &r.refusal) {
                (Some(e), _) => format!(
                    "posed, confidence {:.2}{}{}",
                    e.confidence,
                    capped_note(e.capped),
                    r.errors.map_or(String::new(), |e| format!(
                        ", {:.1} cm / {:.1} deg off",
                        e.position_error_m * 100.0,
                        e.orientation_error_deg
                    ))
                ),
                (None, Some(f)) => {
                    format!("refused: {}", f.rules.first().copied().unwrap_or(f.code))
                }
                (None, None) => "no box".into(),
            };
            format!("{}: {what}", r.boxes.name())
        })
        .collect();
    format!("frame {:>6}  {}", s.index, runs.join("; "))
}
