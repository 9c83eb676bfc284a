//! Property-based fuzzing of the model-output decoders ([`decode`]) and of [`nms::finish`] on
//! arbitrary `f32` tensors: NaN, infinities, huge and negative values, lengths that fit no
//! layout. Whatever a model returns, the detector must not panic, and what it reports must be
//! what [`Detection`] promises: boxes finite, non-empty and clipped to the frame
//! (`[-0.5, W - 0.5]`), scores in `0..=1` and at least the threshold, the configured class.
//!
//! Cases per property: `PROPTEST_CASES` (`scripts/fuzz.sh` runs 1,000,000), else 5,000.

use graspline_detection::decode::{self, Filter};
use graspline_detection::letterbox::Letterbox;
use graspline_detection::{Detection, iou, nms};
use proptest::prelude::*;

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5_000);
    ProptestConfig::with_cases(cases)
}

/// One tensor element: coordinates, scores, class ids, and the values that break arithmetic.
fn value() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -50f32..700.0,
        3 => 0f32..=1.0,
        1 => (0u32..4).prop_map(|c| c as f32),
        1 => prop::sample::select(vec![
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            1.0,
            1.000_000_1,
            -1e-7,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            1e-45,
            u32::MAX as f32,
            4.5,
        ]),
        1 => any::<f32>(),
    ]
}

fn tensor(max_len: usize) -> impl Strategy<Value = Vec<f32>> {
    prop::collection::vec(value(), 0..max_len)
}

fn filter() -> impl Strategy<Value = Filter> {
    (
        prop_oneof![
            6 => 0f32..=1.0,
            1 => prop::sample::select(vec![0.0, 1.0, -1.0, 2.0, f32::NAN, f32::NEG_INFINITY, f32::INFINITY]),
        ],
        prop_oneof![
            2 => Just(None),
            3 => Just(Some(0u32)),
            1 => (0u32..3).prop_map(Some),
            1 => any::<u32>().prop_map(Some),
        ],
    )
        .prop_map(|(score_threshold, class_id)| Filter {
            score_threshold,
            class_id,
        })
}

/// Class counts a model's static shape can give (`signature::check` derives C from an `i64`
/// dimension, so at most `i64::MAX - 5`).
fn num_classes() -> impl Strategy<Value = usize> {
    prop_oneof![
        8 => 0usize..6,
        1 => prop::sample::select(vec![80usize, 1000, i64::MAX as usize - 5]),
    ]
}

/// What every decoder promises for each candidate it returns.
fn check_candidates(out: &[Detection], f: &Filter) -> Result<(), TestCaseError> {
    for d in out {
        prop_assert!((0.0..=1.0).contains(&d.score), "score {:?}", d);
        prop_assert!(d.score >= f.score_threshold, "{:?} under {:?}", d, f);
        prop_assert!(
            f.class_id.is_none_or(|c| c == d.class_id),
            "{:?} {:?}",
            d,
            f
        );
    }
    Ok(())
}

/// What `finish` promises for the final list.
fn check_final(
    out: &[Detection],
    lb: &Letterbox,
    nms_iou: f32,
    max_candidates: usize,
) -> Result<(), TestCaseError> {
    let [w, h] = lb.source_px.map(|v| v as f32);
    prop_assert!(out.len() <= max_candidates);
    for d in out {
        let [x0, y0, x1, y1] = d.bbox;
        prop_assert!(d.bbox.iter().all(|v| v.is_finite()), "{:?}", d);
        prop_assert!(
            -0.5 <= x0 && x0 < x1 && x1 <= w - 0.5,
            "{:?} in {}x{}",
            d,
            w,
            h
        );
        prop_assert!(
            -0.5 <= y0 && y0 < y1 && y1 <= h - 0.5,
            "{:?} in {}x{}",
            d,
            w,
            h
        );
    }
    for (i, a) in out.iter().enumerate() {
        for b in &out[i + 1..] {
            // Best first.
            prop_assert!(
                a.score.total_cmp(&b.score).is_ge(),
                "{:?} before {:?}",
                a,
                b
            );
            // No same-class pair overlaps more than NMS allows.
            if a.class_id == b.class_id {
                // (A NaN threshold suppresses nothing.)
                let overlap = iou(&a.bbox, &b.bbox);
                prop_assert!(
                    nms_iou.is_nan() || overlap <= nms_iou,
                    "{:?} and {:?}",
                    a,
                    b
                );
            }
        }
    }
    Ok(())
}

fn letterbox() -> impl Strategy<Value = Letterbox> {
    let source = || prop_oneof![6 => 1u32..=1280, 1 => Just(0u32), 1 => any::<u32>()];
    // The input tensor size is checked to be non-empty when the model is loaded.
    let input = || prop_oneof![6 => 1u32..=640, 1 => Just(1u32), 1 => 1u32..=1 << 16];
    let common = prop::sample::select(vec![[640, 480], [1280, 720], [320, 240], [640, 640]]);
    (
        prop_oneof![2 => common.clone(), 1 => [source(), source()]],
        prop_oneof![2 => common, 1 => [input(), input()]],
    )
        .prop_map(|(s, i)| Letterbox::fit(s, i))
}

fn nms_iou() -> impl Strategy<Value = f32> {
    prop_oneof![
        6 => 0f32..=1.0,
        1 => prop::sample::select(vec![0.0, 1.0, -1.0, f32::NAN, f32::INFINITY]),
    ]
}

fn max_candidates() -> impl Strategy<Value = usize> {
    prop_oneof![4 => Just(1000usize), 2 => 0usize..8, 1 => Just(usize::MAX)]
}

#[derive(Debug, Clone)]
enum Output {
    Graspline(Vec<f32>),
    YoloV5(Vec<f32>, usize),
    YoloV8(Vec<f32>, usize),
    FasterRcnn(Vec<f32>, Vec<i64>, Vec<f32>),
}

fn label() -> impl Strategy<Value = i64> {
    prop_oneof![
        6 => 0i64..4,
        1 => prop::sample::select(vec![-1i64, i64::MIN, i64::MAX, u32::MAX as i64, u32::MAX as i64 + 1]),
        1 => any::<i64>(),
    ]
}

/// `boxes`, `labels`, `scores`: mostly of consistent counts (as the backend checks), not always.
fn faster_rcnn_tensors() -> impl Strategy<Value = (Vec<f32>, Vec<i64>, Vec<f32>)> {
    (0usize..20).prop_flat_map(|n| {
        let len = move || prop_oneof![4 => Just(n), 1 => 0usize..24];
        (len(), len(), len()).prop_flat_map(|(b, l, s)| {
            (
                prop::collection::vec(value(), b * 4..=b * 4 + 3),
                prop::collection::vec(label(), l),
                prop::collection::vec(value(), s),
            )
        })
    })
}

/// Mostly a value of the kind a field holds, now and then anything.
fn field(kind: impl Strategy<Value = f32> + 'static) -> BoxedStrategy<f32> {
    prop_oneof![9 => kind, 1 => value()].boxed()
}

fn coord() -> BoxedStrategy<f32> {
    field(-20f32..400.0)
}

fn score() -> BoxedStrategy<f32> {
    field(0f32..=1.0)
}

/// A head's rows of `4 + extra` values each, box first, close to what a model returns.
fn rows(
    n: std::ops::Range<usize>,
    extra: impl Fn() -> Vec<BoxedStrategy<f32>> + 'static,
    xywh: bool,
) -> impl Strategy<Value = Vec<Vec<f32>>> {
    let row = move || {
        let size = || field(0f32..300.0);
        (
            [coord(), coord(), size(), size()].prop_map(move |[x, y, w, h]| {
                if xywh {
                    [x, y, w, h]
                } else {
                    [x - w / 2.0, y - h / 2.0, x + w / 2.0, y + h / 2.0]
                }
            }),
            extra(),
        )
            .prop_map(|(b, e)| b.into_iter().chain(e).collect::<Vec<_>>())
    };
    prop::collection::vec(row(), n)
}

/// Model outputs of plausible shape and values, with a share of garbage in every field.
fn plausible_output() -> impl Strategy<Value = Output> {
    let class = || field((0u32..3).prop_map(|c| c as f32));
    prop_oneof![
        rows(0..12, move || vec![score(), class()], false)
            .prop_map(|r| Output::Graspline(r.concat())),
        (0usize..4).prop_flat_map(|c| {
            rows(0..12, move || vec![score(); c + 1], true)
                .prop_map(move |r| Output::YoloV5(r.concat(), c))
        }),
        (0usize..4).prop_flat_map(|c| {
            rows(0..12, move || vec![score(); c], true).prop_map(move |r| {
                // Column-major: one column per anchor.
                let attrs = 4 + c;
                let t = (0..attrs)
                    .flat_map(|a| r.iter().map(move |row| row[a]))
                    .collect();
                Output::YoloV8(t, c)
            })
        }),
        (
            rows(0..12, Vec::new, false),
            prop::collection::vec(label(), 12),
            prop::collection::vec(score(), 12),
        )
            .prop_map(|(b, mut l, mut s)| {
                l.truncate(b.len());
                s.truncate(b.len());
                Output::FasterRcnn(b.concat(), l, s)
            }),
    ]
}

fn output() -> impl Strategy<Value = Output> {
    prop_oneof![
        8 => plausible_output(),
        1 => tensor(100).prop_map(Output::Graspline),
        1 => (tensor(100), num_classes()).prop_map(|(d, c)| Output::YoloV5(d, c)),
        1 => (tensor(100), num_classes()).prop_map(|(d, c)| Output::YoloV8(d, c)),
        1 => faster_rcnn_tensors().prop_map(|(b, l, s)| Output::FasterRcnn(b, l, s)),
    ]
}

fn decode_output(o: &Output, f: &Filter, out: &mut Vec<Detection>) {
    match o {
        Output::Graspline(d) => decode::graspline(d, f, out),
        Output::YoloV5(d, c) => decode::yolo_v5(d, *c, f, out),
        Output::YoloV8(d, c) => decode::yolo_v8(d, *c, f, out),
        Output::FasterRcnn(b, l, s) => decode::faster_rcnn(b, l, s, f, out),
    }
}

fn detection() -> impl Strategy<Value = Detection> {
    (
        [value(), value(), value(), value()],
        value(),
        prop_oneof![4 => 0u32..3, 1 => any::<u32>()],
    )
        .prop_map(|(bbox, score, class_id)| Detection {
            bbox,
            score,
            class_id,
        })
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn graspline_rows(rows in tensor(100), f in filter()) {
        let mut out = Vec::new();
        decode::graspline(&rows, &f, &mut out);
        prop_assert!(out.len() <= rows.len() / 6);
        check_candidates(&out, &f)?;
        // Boxes and scores are the model's own numbers, from whole rows, in order.
        let mut rest = rows.chunks_exact(6);
        for d in &out {
            let found = rest.by_ref().any(|r| {
                r[..4].iter().zip(&d.bbox).all(|(a, b)| a.to_bits() == b.to_bits())
                    && r[4].to_bits() == d.score.to_bits()
            });
            prop_assert!(found, "{:?} is not a row of {:?}", d, rows);
        }
    }

    #[test]
    fn yolo_heads(data in tensor(120), c in num_classes(), f in filter(), v8 in any::<bool>()) {
        let mut out = Vec::new();
        if v8 {
            decode::yolo_v8(&data, c, &f, &mut out);
            if !data.len().is_multiple_of(4 + c) {
                prop_assert!(out.is_empty());
            }
            prop_assert!(out.len() <= data.len() / (4 + c));
        } else {
            decode::yolo_v5(&data, c, &f, &mut out);
            prop_assert!(out.len() <= data.len() / (5 + c));
        }
        check_candidates(&out, &f)?;
        for d in &out {
            prop_assert!((d.class_id as usize) < c);
        }
    }

    #[test]
    fn faster_rcnn_triplets((boxes, labels, scores) in faster_rcnn_tensors(), f in filter()) {
        let mut out = Vec::new();
        decode::faster_rcnn(&boxes, &labels, &scores, &f, &mut out);
        prop_assert!(out.len() <= (boxes.len() / 4).min(labels.len()).min(scores.len()));
        check_candidates(&out, &f)?;
    }

    #[test]
    fn finish_clips_sorts_and_suppresses(
        mut candidates in prop::collection::vec(detection(), 0..40),
        lb in letterbox(),
        nms in nms_iou(),
        max in max_candidates(),
    ) {
        let mut out = vec![Detection { bbox: [0.0; 4], score: 0.5, class_id: 9 }];
        nms::finish(&mut candidates, &lb, nms, max, &mut out);
        prop_assert!(candidates.is_empty());
        check_final(&out, &lb, nms, max)?;
    }

    #[test]
    fn model_output_to_final_detections(
        o in output(),
        f in filter(),
        lb in letterbox(),
        nms in nms_iou(),
        max in max_candidates(),
    ) {
        let mut candidates = Vec::new();
        decode_output(&o, &f, &mut candidates);
        check_candidates(&candidates, &f)?;
        let mut out = Vec::new();
        nms::finish(&mut candidates, &lb, nms, max, &mut out);
        check_final(&out, &lb, nms, max)?;
        check_candidates(&out, &f)?;
    }
}
