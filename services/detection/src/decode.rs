//! Raw model outputs → candidate detections in input-tensor pixels, one function per output
//! layout. Each applies the score threshold and class filter while reading, so the thousands of
//! background anchors of a YOLO head never reach NMS.

use crate::detection::Detection;

/// What every decoder keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filter {
    pub score_threshold: f32,
    /// `Some(id)`: only this class; `None`: every class.
    pub class_id: Option<u32>,
}

impl Filter {
    #[inline]
    fn keeps(&self, score: f32, class_id: u32) -> bool {
        // `>=` so that a threshold of 0.8 keeps a score of exactly 0.8; NaN scores fail. A
        // score outside 0..=1 is no probability (a head exported without its sigmoid, or
        // garbage): not a detection, whatever the threshold.
        (0.0..=1.0).contains(&score)
            && score >= self.score_threshold
            && self.class_id.is_none_or(|c| c == class_id)
    }
}

fn xywh_to_xyxy(cx: f32, cy: f32, w: f32, h: f32) -> [f32; 4] {
    [cx - 0.5 * w, cy - 0.5 * h, cx + 0.5 * w, cy + 0.5 * h]
}

/// Index and value of the largest score (first on ties); `None` for no classes.
fn argmax(scores: impl Iterator<Item = f32>) -> Option<(u32, f32)> {
    scores.enumerate().fold(None, |best, (i, s)| match best {
        Some((_, b)) if b >= s => best,
        _ => Some((i as u32, s)),
    })
}

/// The product's model: rows of `x0, y0, x1, y1, score, class_id`.
pub fn graspline(rows: &[f32], filter: &Filter, out: &mut Vec<Detection>) {
    for r in rows.chunks_exact(6) {
        // The class id travels as a float; anything not a small non-negative integer is junk.
        let c = r[5];
        if !(c >= 0.0 && c < u32::MAX as f32) {
            continue;
        }
        let class_id = c.round() as u32;
        if filter.keeps(r[4], class_id) {
            out.push(Detection {
                bbox: [r[0], r[1], r[2], r[3]],
                score: r[4],
                class_id,
            });
        }
    }
}

/// YOLOv5 head, `[N, 5 + C]` row-major: `cx, cy, w, h, objectness, class scores`. The class is
/// the best-scoring one; the score is objectness × that class score.
pub fn yolo_v5(data: &[f32], num_classes: usize, filter: &Filter, out: &mut Vec<Detection>) {
    for r in data.chunks_exact(5 + num_classes) {
        let obj = r[4];
        // Cheap early reject: the product cannot beat the objectness (NaN rejects too).
        if obj.is_nan() || obj < filter.score_threshold {
            continue;
        }
        let Some((class_id, cls)) = argmax(r[5..].iter().copied()) else {
            continue;
        };
        let score = obj * cls;
        if filter.keeps(score, class_id) {
            out.push(Detection {
                bbox: xywh_to_xyxy(r[0], r[1], r[2], r[3]),
                score,
                class_id,
            });
        }
    }
}

/// YOLOv8 head, `[4 + C, N]` row-major (one column per anchor): `cx, cy, w, h, class scores`.
pub fn yolo_v8(data: &[f32], num_classes: usize, filter: &Filter, out: &mut Vec<Detection>) {
    let rows = 4 + num_classes;
    if !data.len().is_multiple_of(rows) {
        return;
    }
    let n = data.len() / rows;
    let at = |row: usize, i: usize| data[row * n + i];
    for i in 0..n {
        // Strided reads (stride N), but only C of them per anchor; far cheaper than transposing.
        let Some((class_id, score)) = argmax((4..rows).map(|row| at(row, i))) else {
            continue;
        };
        if filter.keeps(score, class_id) {
            out.push(Detection {
                bbox: xywh_to_xyxy(at(0, i), at(1, i), at(2, i), at(3, i)),
                score,
                class_id,
            });
        }
    }
}

/// torchvision detection models: `boxes [N, 4]` xyxy, `labels [N]`, `scores [N]`.
pub fn faster_rcnn(
    boxes: &[f32],
    labels: &[i64],
    scores: &[f32],
    filter: &Filter,
    out: &mut Vec<Detection>,
) {
    for ((b, &label), &score) in boxes.chunks_exact(4).zip(labels).zip(scores) {
        let Ok(class_id) = u32::try_from(label) else {
            continue;
        };
        if filter.keeps(score, class_id) {
            out.push(Detection {
                bbox: [b[0], b[1], b[2], b[3]],
                score,
                class_id,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DRILL: Filter = Filter {
        score_threshold: 0.5,
        class_id: Some(0),
    };

    #[test]
    fn graspline_rows_filter_score_and_class() {
        let rows = [
            1.0,
            2.0,
            3.0,
            4.0,
            0.9,
            0.0, // kept
            1.0,
            2.0,
            3.0,
            4.0,
            0.4,
            0.0, // low score
            1.0,
            2.0,
            3.0,
            4.0,
            0.9,
            1.0, // other class
            1.0,
            2.0,
            3.0,
            4.0,
            0.9,
            -1.0, // junk class
            1.0,
            2.0,
            3.0,
            4.0,
            f32::NAN,
            0.0, // junk score
        ];
        let mut out = Vec::new();
        graspline(&rows, &DRILL, &mut out);
        assert_eq!(
            out,
            [Detection {
                bbox: [1.0, 2.0, 3.0, 4.0],
                score: 0.9,
                class_id: 0
            }]
        );
    }

    #[test]
    fn scores_outside_0_to_1_are_dropped() {
        // Found by tests/fuzz_decode.rs: a score of 2.0 (or -1 under a threshold of -1)
        // came out as a detection, though `Detection::score` is 0..1.
        let any = Filter {
            score_threshold: -1.0,
            class_id: None,
        };
        let rows = [
            1.0,
            2.0,
            3.0,
            4.0,
            2.0,
            0.0, //
            1.0,
            2.0,
            3.0,
            4.0,
            -1.0,
            0.0, //
            1.0,
            2.0,
            3.0,
            4.0,
            f32::INFINITY,
            0.0, //
            1.0,
            2.0,
            3.0,
            4.0,
            1.0,
            0.0, // kept
        ];
        let mut out = Vec::new();
        graspline(&rows, &any, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].score, 1.0);
        // YOLOv5: objectness 4 x class score 0.5 is no probability either.
        out.clear();
        yolo_v5(&[10.0, 10.0, 4.0, 2.0, 4.0, 0.5], 1, &DRILL, &mut out);
        assert!(out.is_empty());
        out.clear();
        faster_rcnn(&[0.0, 0.0, 5.0, 5.0], &[0], &[1.5], &DRILL, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn yolo_v5_multiplies_objectness_and_picks_best_class() {
        // 2 classes; the first row's best class is 1 (dropped by the class filter).
        let data = [
            10.0, 10.0, 4.0, 2.0, 0.9, 0.2, 0.8, //
            20.0, 20.0, 4.0, 2.0, 0.9, 0.7, 0.1, //
            30.0, 30.0, 4.0, 2.0, 0.3, 1.0, 0.0, // objectness below threshold
        ];
        let mut out = Vec::new();
        yolo_v5(&data, 2, &DRILL, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].bbox, [18.0, 19.0, 22.0, 21.0]);
        assert!((out[0].score - 0.63).abs() < 1e-6);
    }

    #[test]
    fn yolo_v8_reads_columns() {
        // [4 + 2, 3]: three anchors.
        let data = [
            10.0, 20.0, 30.0, // cx
            10.0, 20.0, 30.0, // cy
            2.0, 4.0, 6.0, // w
            2.0, 4.0, 6.0, // h
            0.9, 0.1, 0.6, // class 0
            0.1, 0.95, 0.7, // class 1
        ];
        let mut out = Vec::new();
        yolo_v8(
            &data,
            2,
            &Filter {
                score_threshold: 0.5,
                class_id: None,
            },
            &mut out,
        );
        let got: Vec<_> = out.iter().map(|d| (d.class_id, d.bbox)).collect();
        assert_eq!(
            got,
            [
                (0, [9.0, 9.0, 11.0, 11.0]),
                (1, [18.0, 18.0, 22.0, 22.0]),
                (1, [27.0, 27.0, 33.0, 33.0])
            ]
        );
    }

    #[test]
    fn faster_rcnn_triplets() {
        let boxes = [0.0, 0.0, 5.0, 5.0, 1.0, 1.0, 2.0, 2.0];
        let mut out = Vec::new();
        faster_rcnn(&boxes, &[0, -3], &[0.9, 0.99], &DRILL, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].bbox, [0.0, 0.0, 5.0, 5.0]);
    }
}
