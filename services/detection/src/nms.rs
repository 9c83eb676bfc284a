//! Back to the source frame, then greedy per-class non-maximum suppression.

use crate::detection::{Detection, area, iou};
use crate::letterbox::Letterbox;

/// Turns decoded candidates (tensor pixels) into the final list (source pixels, best first):
/// undo the letterbox, clip, drop boxes left empty by clipping, keep the best
/// `max_candidates`, then suppress same-class boxes overlapping a better one by more than
/// `nms_iou`. `candidates` is consumed as scratch; `out` is cleared first.
pub fn finish(
    candidates: &mut Vec<Detection>,
    letterbox: &Letterbox,
    nms_iou: f32,
    max_candidates: usize,
    out: &mut Vec<Detection>,
) {
    out.clear();
    candidates.retain_mut(|d| {
        d.bbox = letterbox.to_source(d.bbox);
        area(&d.bbox) > 0.0
    });
    // Descending score; equal scores keep the model's order (stable sort) so runs repeat.
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    candidates.truncate(max_candidates);
    for d in candidates.drain(..) {
        let suppressed = out
            .iter()
            .any(|k| k.class_id == d.class_id && iou(&k.bbox, &d.bbox) > nms_iou);
        if !suppressed {
            out.push(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(bbox: [f32; 4], score: f32, class_id: u32) -> Detection {
        Detection {
            bbox,
            score,
            class_id,
        }
    }

    #[test]
    fn suppresses_overlaps_of_the_same_class_only() {
        let lb = Letterbox::fit([100, 100], [100, 100]);
        let mut c = vec![
            det([0.0, 0.0, 10.0, 10.0], 0.8, 0),
            det([1.0, 0.0, 11.0, 10.0], 0.9, 0), // overlaps the first at IoU 0.82
            det([1.0, 0.0, 11.0, 10.0], 0.85, 1), // same place, other class: kept
            det([50.0, 50.0, 60.0, 60.0], 0.7, 0),
            det([200.0, 200.0, 210.0, 210.0], 0.99, 0), // outside the frame: dropped
        ];
        let mut out = Vec::new();
        finish(&mut c, &lb, 0.5, 100, &mut out);
        let scores: Vec<f32> = out.iter().map(|d| d.score).collect();
        assert_eq!(scores, [0.9, 0.85, 0.7]);
        assert!(c.is_empty());
    }

    #[test]
    fn maps_back_to_source_and_caps_candidates() {
        let lb = Letterbox::fit([640, 480], [320, 240]);
        let mut c = vec![
            det([10.0, 10.0, 20.0, 20.0], 0.9, 0),
            det([100.0, 100.0, 120.0, 120.0], 0.8, 0),
        ];
        let mut out = Vec::new();
        finish(&mut c, &lb, 0.5, 1, &mut out);
        assert_eq!(out, [det([19.5, 19.5, 39.5, 39.5], 0.9, 0)]);
    }
}
