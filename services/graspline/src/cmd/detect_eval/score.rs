//! Scoring detections against ground truth: pure, so it is tested without a model.

use std::collections::{BTreeMap, BTreeSet};

use graspline_detection::{Detection, iou};
use serde::Serialize;
use serde_json::{Map, Value};

/// A detection matches the drill at this IoU or more (the usual PASCAL VOC / COCO AP50 rule).
pub const MATCH_IOU: f64 = 0.5;

/// One frame's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameScore {
    /// The top-scored detection (the box the grasp stage would use) matches the drill with a
    /// score at or above the threshold.
    pub detected: bool,
    /// IoU of the top-scored detection with the drill (`None`: no drill or no detection).
    pub iou: Option<f64>,
    /// Score of the top-scored detection.
    pub score: Option<f64>,
    /// Detections (at or above the threshold) that do not match the drill; every detection on
    /// a drill-free frame.
    pub false_positives: usize,
}

/// Scores one frame's reported boxes (best first, as the detector returned them, with their
/// IoU against the drill's labelled box): what `evaluate` keeps per frame, and what the
/// threshold sweep reads again at other thresholds, so the two cannot part.
pub fn score_boxes(boxes: &[ReportedBox], threshold: f32) -> FrameScore {
    let t = f64::from(threshold);
    let kept = || boxes.iter().filter(|b| b.score >= t);
    let top = kept().next();
    FrameScore {
        detected: top.is_some_and(|b| !off_drill(b)),
        iou: top.and_then(|b| b.iou),
        score: top.map(|b| b.score),
        false_positives: kept().filter(|b| off_drill(b)).count(),
    }
}

/// One evaluated frame, as written to the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct Pattern {
    /// The drill's name, `none` on a drill-free frame.
    pub drill: String,
    #[serde(flatten)]
    pub params: Map<String, Value>,
    pub detected: bool,
    pub iou: Option<f64>,
    pub score: Option<f64>,
    pub false_positives: usize,
    /// Every box the model returned at or above the report's floor score, best first.
    pub boxes: Vec<ReportedBox>,
    pub detect_ms: f64,
}

/// One box the model returned.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportedBox {
    pub xyxy_px: [f32; 4],
    pub score: f64,
    /// IoU with the drill's labelled box (`None` on a drill-free frame).
    pub iou: Option<f64>,
}

/// The detections as the report lists them.
pub fn reported_boxes(truth: Option<[f64; 4]>, dets: &[Detection]) -> Vec<ReportedBox> {
    let gt = truth.map(|b| b.map(|v| v as f32));
    dets.iter()
        .map(|d| ReportedBox {
            xyxy_px: d.bbox,
            score: f64::from(d.score),
            iou: gt.map(|g| f64::from(iou(&d.bbox, &g))),
        })
        .collect()
}

impl Pattern {
    pub fn has_drill(&self) -> bool {
        self.drill != NO_DRILL
    }
}

pub const NO_DRILL: &str = "none";

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DrillStats {
    pub detected: usize,
    pub total: usize,
    /// Mean IoU of the detected frames.
    pub mean_iou: Option<f64>,
    /// Lowest score among the detected frames: the margin above the threshold.
    pub min_score: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub frames: usize,
    pub drill_frames: usize,
    pub empty_frames: usize,
    pub detected: usize,
    /// Detected drill frames / drill frames.
    pub recall: f64,
    pub mean_iou: Option<f64>,
    pub min_score: Option<f64>,
    pub false_positives: usize,
    /// False positives over all frames, drill-free ones included.
    pub false_positives_per_frame: f64,
    /// Drill-free frames with at least one detection.
    pub empty_frames_with_detection: usize,
    pub detect_ms_median: Option<f64>,
    pub detect_ms_p95: Option<f64>,
    pub per_drill: BTreeMap<String, DrillStats>,
    /// The highest score of a box that does not match the drill (any box on a drill-free
    /// frame), over every frame and whatever the threshold: how far a non-drill object got.
    pub max_score_off_drill: Option<f64>,
    /// Recall and false positives read again at each of [`SWEEP_THRESHOLDS`] from the
    /// reported boxes, so that one run shows what another threshold would give.
    pub by_threshold: Vec<AtThreshold>,
}

/// The thresholds `Summary::by_threshold` reads the boxes at (all above the report's floor
/// score, so each is exact).
pub const SWEEP_THRESHOLDS: [f32; 5] = [0.5, 0.6, 0.7, 0.8, 0.9];

/// The summary's figures at one threshold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AtThreshold {
    pub threshold: f32,
    /// Drill frames whose top box at or above the threshold matches the drill.
    pub detected: usize,
    pub recall: f64,
    pub false_positives_per_frame: f64,
    pub empty_frames_with_detection: usize,
}

fn off_drill(b: &ReportedBox) -> bool {
    b.iou.is_none_or(|v| v < MATCH_IOU)
}

/// [`score_boxes`] on every frame's reported boxes at `threshold`.
fn at_threshold(patterns: &[Pattern], threshold: f32) -> AtThreshold {
    let (mut detected, mut drill_frames, mut fp, mut empty_hit) = (0, 0, 0, 0);
    for p in patterns {
        let s = score_boxes(&p.boxes, threshold);
        fp += s.false_positives;
        if p.has_drill() {
            drill_frames += 1;
            detected += s.detected as usize;
        } else {
            empty_hit += (s.false_positives > 0) as usize;
        }
    }
    AtThreshold {
        threshold,
        detected,
        recall: ratio(detected, drill_frames),
        false_positives_per_frame: ratio(fp, patterns.len()),
        empty_frames_with_detection: empty_hit,
    }
}

fn ratio(n: usize, d: usize) -> f64 {
    if d > 0 { n as f64 / d as f64 } else { 0.0 }
}

fn stats<'a>(it: impl Iterator<Item = &'a Pattern>) -> DrillStats {
    let mut s = DrillStats::default();
    let mut iou_sum = 0.0;
    for p in it {
        s.total += 1;
        if p.detected {
            s.detected += 1;
            iou_sum += p.iou.unwrap_or(0.0);
            let score = p.score.unwrap_or(0.0);
            s.min_score = Some(s.min_score.map_or(score, |m: f64| m.min(score)));
        }
    }
    s.mean_iou = (s.detected > 0).then(|| iou_sum / s.detected as f64);
    s
}

pub fn summarize(patterns: &[Pattern]) -> Summary {
    let names: BTreeSet<&str> = patterns
        .iter()
        .filter(|p| p.has_drill())
        .map(|p| p.drill.as_str())
        .collect();
    let per_drill = names
        .into_iter()
        .map(|name| {
            let s = stats(patterns.iter().filter(|p| p.drill == name));
            (name.to_string(), s)
        })
        .collect();
    let all = stats(patterns.iter().filter(|p| p.has_drill()));
    let false_positives: usize = patterns.iter().map(|p| p.false_positives).sum();
    let empty: Vec<&Pattern> = patterns.iter().filter(|p| !p.has_drill()).collect();
    let mut ms: Vec<f64> = patterns.iter().map(|p| p.detect_ms).collect();
    ms.sort_by(f64::total_cmp);
    Summary {
        frames: patterns.len(),
        drill_frames: all.total,
        empty_frames: empty.len(),
        detected: all.detected,
        recall: ratio(all.detected, all.total),
        mean_iou: all.mean_iou,
        min_score: all.min_score,
        false_positives,
        false_positives_per_frame: ratio(false_positives, patterns.len()),
        empty_frames_with_detection: empty.iter().filter(|p| p.false_positives > 0).count(),
        detect_ms_median: crate::cmd::eval::percentile(&ms, 0.5),
        detect_ms_p95: crate::cmd::eval::percentile(&ms, 0.95),
        per_drill,
        max_score_off_drill: patterns
            .iter()
            .flat_map(|p| p.boxes.iter().filter(|b| off_drill(b)))
            .map(|b| b.score)
            .max_by(f64::total_cmp),
        by_threshold: SWEEP_THRESHOLDS
            .iter()
            .map(|&t| at_threshold(patterns, t))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(bbox: [f32; 4], score: f32) -> Detection {
        Detection {
            bbox,
            score,
            class_id: 0,
        }
    }

    const GT: [f64; 4] = [100.0, 100.0, 200.0, 200.0];

    /// The detector's answer (best first) scored against the labelled box (`None`: a
    /// drill-free frame), as `evaluate` scores it.
    fn score_frame(truth: Option<[f64; 4]>, dets: &[Detection], threshold: f32) -> FrameScore {
        score_boxes(&reported_boxes(truth, dets), threshold)
    }

    #[test]
    fn top_detection_on_the_drill_is_a_hit() {
        let d = [
            det([105.0, 100.0, 205.0, 200.0], 0.95), // IoU 0.905
            det([400.0, 10.0, 450.0, 60.0], 0.9),    // a distractor
        ];
        let s = score_frame(Some(GT), &d, 0.8);
        assert!(s.detected);
        assert!((s.iou.unwrap() - 95.0 / 105.0).abs() < 1e-6);
        assert_eq!(s.score, Some(0.949999988079071));
        assert_eq!(s.false_positives, 1);
    }

    #[test]
    fn a_distractor_scored_above_the_drill_is_a_miss() {
        let d = [
            det([400.0, 10.0, 450.0, 60.0], 0.97),
            det([100.0, 100.0, 200.0, 200.0], 0.9),
        ];
        let s = score_frame(Some(GT), &d, 0.8);
        assert!(!s.detected);
        assert_eq!(s.iou, Some(0.0));
        assert_eq!(s.false_positives, 1);
    }

    #[test]
    fn threshold_and_iou_rules() {
        // Below the threshold: ignored entirely.
        let s = score_frame(Some(GT), &[det([100.0, 100.0, 200.0, 200.0], 0.79)], 0.8);
        assert_eq!((s.detected, s.iou, s.false_positives), (false, None, 0));
        // IoU just under 0.5: a miss and a false positive.
        let s = score_frame(Some(GT), &[det([100.0, 100.0, 149.0, 200.0], 0.9)], 0.8);
        assert!(!s.detected);
        assert_eq!(s.false_positives, 1);
        // Exactly 0.5 counts.
        let s = score_frame(Some(GT), &[det([100.0, 100.0, 150.0, 200.0], 0.9)], 0.8);
        assert!(s.detected);
    }

    #[test]
    fn every_detection_on_a_drill_free_frame_is_false() {
        let d = [
            det([0.0, 0.0, 10.0, 10.0], 0.9),
            det([20.0, 0.0, 30.0, 10.0], 0.85),
        ];
        let s = score_frame(None, &d, 0.8);
        assert_eq!((s.detected, s.false_positives), (false, 2));
        assert_eq!(score_frame(None, &[], 0.8).false_positives, 0);
    }

    #[test]
    fn every_box_is_reported_with_its_overlap() {
        let d = [
            det([100.0, 100.0, 200.0, 200.0], 0.6),
            det([400.0, 10.0, 450.0, 60.0], 0.1),
        ];
        let r = reported_boxes(Some(GT), &d);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].iou, r[1].iou), (Some(1.0), Some(0.0)));
        assert!((r[0].score - 0.6).abs() < 1e-6);
        assert_eq!(reported_boxes(None, &d)[1].iou, None);
        // Below the threshold they are reported but do not count as a detection.
        assert!(!score_frame(Some(GT), &d, 0.8).detected);
    }

    fn pattern(drill: &str, detected: bool, iou: f64, score: f64, fp: usize) -> Pattern {
        Pattern {
            drill: drill.into(),
            params: Map::new(),
            detected,
            iou: Some(iou),
            score: Some(score),
            false_positives: fp,
            boxes: Vec::new(),
            detect_ms: 5.0,
        }
    }

    #[test]
    fn summary_per_drill_and_overall() {
        let p = [
            pattern("a", true, 0.9, 0.95, 0),
            pattern("a", true, 0.7, 0.85, 1),
            pattern("b", false, 0.1, 0.9, 1),
            pattern(NO_DRILL, false, 0.0, 0.9, 2),
            pattern(NO_DRILL, false, 0.0, 0.0, 0),
        ];
        let s = summarize(&p);
        assert_eq!((s.frames, s.drill_frames, s.empty_frames), (5, 3, 2));
        assert!((s.recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.mean_iou.unwrap() - 0.8).abs() < 1e-12);
        assert_eq!(s.min_score, Some(0.85));
        assert_eq!(s.false_positives, 4);
        assert!((s.false_positives_per_frame - 0.8).abs() < 1e-12);
        assert_eq!(s.empty_frames_with_detection, 1);
        assert_eq!(s.per_drill["a"].detected, 2);
        assert_eq!(
            s.per_drill["b"],
            DrillStats {
                detected: 0,
                total: 1,
                mean_iou: None,
                min_score: None
            }
        );
        assert!(!s.per_drill.contains_key(NO_DRILL));
    }

    fn boxed(drill: &str, boxes: &[(f64, Option<f64>)]) -> Pattern {
        let boxes: Vec<ReportedBox> = boxes
            .iter()
            .map(|&(score, iou)| ReportedBox {
                xyxy_px: [0.0; 4],
                score,
                iou,
            })
            .collect();
        let (iou, score) = boxes
            .first()
            .map_or((0.0, 0.0), |b| (b.iou.unwrap_or(0.0), b.score));
        Pattern {
            boxes,
            ..pattern(drill, false, iou, score, 0)
        }
    }

    #[test]
    fn the_sweep_reads_the_reported_boxes_at_each_threshold() {
        let p = [
            // The drill at 0.65 over a box off it at 0.55: a hit up to 0.65, none above.
            boxed("a", &[(0.65, Some(0.8)), (0.55, Some(0.1))]),
            // A box off the drill scored above the drill's own: a miss at any threshold.
            boxed("a", &[(0.75, Some(0.2)), (0.72, Some(0.9))]),
            boxed(NO_DRILL, &[(0.85, None)]),
            boxed(NO_DRILL, &[]),
        ];
        assert!(
            SWEEP_THRESHOLDS
                .iter()
                .all(|&t| t >= super::super::REPORT_MIN_SCORE)
        );
        let s = summarize(&p);
        let at = |t: f32| s.by_threshold.iter().find(|a| a.threshold == t).unwrap();
        assert_eq!(at(0.5).detected, 1);
        assert!((at(0.5).false_positives_per_frame - 3.0 / 4.0).abs() < 1e-12);
        assert_eq!(
            (at(0.6).detected, at(0.7).detected, at(0.8).detected),
            (1, 0, 0)
        );
        assert!((at(0.8).false_positives_per_frame - 1.0 / 4.0).abs() < 1e-12);
        assert_eq!(at(0.8).empty_frames_with_detection, 1);
        assert_eq!(at(0.9).empty_frames_with_detection, 0);
        assert!((at(0.6).recall - 0.5).abs() < 1e-12);
        assert_eq!(s.max_score_off_drill, Some(0.85));
    }

    #[test]
    fn the_sweep_at_the_run_threshold_is_the_run_itself() {
        // A frame's own score and the sweep's reading of its boxes must agree.
        let dets = [
            det([400.0, 10.0, 450.0, 60.0], 0.83),
            det([100.0, 100.0, 200.0, 200.0], 0.81),
        ];
        for t in SWEEP_THRESHOLDS {
            let s = score_frame(Some(GT), &dets, t);
            let p = Pattern {
                boxes: reported_boxes(Some(GT), &dets),
                ..pattern("a", s.detected, 0.0, 0.0, s.false_positives)
            };
            let a = &summarize(std::slice::from_ref(&p)).by_threshold;
            let a = a.iter().find(|a| a.threshold == t).unwrap();
            assert_eq!(a.detected, s.detected as usize, "at {t}");
            assert!((a.false_positives_per_frame - s.false_positives as f64).abs() < 1e-12);
        }
    }
}
