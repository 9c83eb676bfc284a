//! Property-based fuzzing of the ground-truth decoder: [`GroundTruth`] through serde_json from
//! arbitrary bytes and strings, and from JSON that is nearly right (wrong types, wrong array
//! lengths, missing or duplicated keys, numbers out of range, `NaN`, deep nesting).
//!
//! The decoder is checked against an independent reading of the format (see the crate docs):
//! the floor keys are required, the drill keys come together or not at all (except the two
//! grasp keys, which may both be left out: a box-only label), every other
//! key is kept as a parameter; what it accepts writes and reads back unchanged.
//!
//! Cases per property: `PROPTEST_CASES` (`scripts/fuzz.sh` runs 1,000,000), else 5,000.

mod common;

use graspline_framedir::{DrillTruth, GraspTruth, GroundTruth};
use proptest::prelude::*;
use serde_json::{Map, Value};

use common::{DRILL_KEYS, GT_KEYS};

fn numbers<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array()?;
    if a.len() != N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64()?;
    }
    Some(out)
}

/// What the format says `bytes` hold, read by hand from a generic JSON value.
fn model(bytes: &[u8]) -> Option<GroundTruth> {
    let Value::Object(mut m) = serde_json::from_slice::<Value>(bytes).ok()? else {
        return None;
    };
    let floor_normal = numbers::<3>(&m.remove("floor_normal")?)?;
    let floor_offset_m = m.remove("floor_offset_m")?.as_f64()?;
    let present: Vec<Option<Value>> = DRILL_KEYS.iter().map(|k| m.remove(*k)).collect();
    let drill = if present.iter().all(Option::is_none) {
        None
    } else {
        let [Some(name), Some(bbox), grasp, axis, Some(vis)] =
            <[Option<Value>; 5]>::try_from(present).ok()?
        else {
            return None;
        };
        let grasp = match (grasp, axis) {
            (None, None) => None,
            (Some(grasp), Some(axis)) => Some(GraspTruth {
                position_m: numbers::<3>(&grasp)?,
                chuck_axis: numbers::<3>(&axis)?,
            }),
            _ => return None,
        };
        Some(DrillTruth {
            name: name.as_str()?.to_owned(),
            bbox_xyxy: numbers::<4>(&bbox)?,
            grasp,
            visible_fraction: vis.as_f64()?,
        })
    };
    Some(GroundTruth {
        floor_normal,
        floor_offset_m,
        drill,
        params: m,
    })
}

fn check(bytes: &[u8]) -> Result<(), TestCaseError> {
    let got = serde_json::from_slice::<GroundTruth>(bytes);
    if let Ok(text) = std::str::from_utf8(bytes) {
        // The &str reader is a different code path of serde_json; it must agree.
        let from_str = serde_json::from_str::<GroundTruth>(text);
        prop_assert_eq!(from_str.as_ref().ok(), got.as_ref().ok());
    }
    let expected = model(bytes);
    let gt = match (got, expected) {
        (Ok(gt), Some(m)) => {
            prop_assert_eq!(&gt, &m);
            gt
        }
        (Err(e), None) => {
            prop_assert!(!e.to_string().is_empty());
            return Ok(());
        }
        (got, expected) => {
            return Err(TestCaseError::fail(format!(
                "decoder {got:?}, format {expected:?}, input {:?}",
                String::from_utf8_lossy(bytes)
            )));
        }
    };
    // JSON numbers are finite, so whatever was accepted writes and reads back unchanged.
    let text = serde_json::to_string_pretty(&gt).unwrap();
    let back: GroundTruth = serde_json::from_str(&text).unwrap();
    prop_assert_eq!(&back, &gt);
    for simulated in [false, true] {
        let t = gt.to_message(simulated);
        prop_assert_eq!(t.valid, 1);
        prop_assert_eq!(t.has_drill, u32::from(gt.drill.is_some()));
        let grasp = gt.drill.as_ref().and_then(|d| d.grasp);
        prop_assert_eq!(t.has_grasp, u32::from(grasp.is_some()));
        if let Some(g) = grasp {
            prop_assert_eq!(t.grasp_position_m, g.position_m);
        }
        prop_assert_eq!(t.floor_normal, gt.floor_normal);
    }
    Ok(())
}

/// A structurally plausible ground truth with only its numbers drawn at random: a large share
/// of these are accepted, which exercises the accepting paths.
fn plausible() -> impl Strategy<Value = Vec<u8>> {
    let f = || {
        prop_oneof![
            -1e6f64..1e6,
            any::<f64>().prop_map(|v| if v.is_finite() { v } else { 0.5 }),
        ]
    };
    (
        [f(), f(), f()],
        f(),
        prop::option::of((
            "[a-z_]{0,8}",
            [f(), f(), f(), f()],
            prop::option::of(([f(), f(), f()], [f(), f(), f()])),
            f(),
        )),
        prop::collection::btree_map("[a-z_]{1,6}", -10i32..10, 0..3),
    )
        .prop_map(|(normal, offset, drill, params)| {
            let mut m = Map::new();
            m.insert("floor_normal".into(), normal.to_vec().into());
            m.insert("floor_offset_m".into(), offset.into());
            if let Some((name, bbox, grasp, vis)) = drill {
                m.insert("drill".into(), name.into());
                m.insert("bbox_xyxy".into(), bbox.to_vec().into());
                if let Some((grasp, axis)) = grasp {
                    m.insert("grasp_position_m".into(), grasp.to_vec().into());
                    m.insert("chuck_axis".into(), axis.to_vec().into());
                }
                m.insert("visible_fraction".into(), vis.into());
            }
            for (k, v) in params {
                m.entry(k).or_insert(v.into());
            }
            serde_json::to_vec_pretty(&Value::Object(m)).unwrap()
        })
}

proptest! {
    #![proptest_config(common::config(5_000))]

    #[test]
    fn ground_truth_json_decodes_as_the_format_says(bytes in common::file_bytes(GT_KEYS)) {
        check(&bytes)?;
    }

    #[test]
    fn plausible_ground_truth_round_trips(
        (bytes, edits) in (plausible(), common::edits())
    ) {
        let mut bytes = bytes;
        check(&bytes)?;
        common::apply(&mut bytes, &edits);
        check(&bytes)?;
    }

    #[test]
    fn any_bytes_or_text_are_refused_or_decoded(
        bytes in prop_oneof![
            prop::collection::vec(any::<u8>(), 0..256),
            any::<String>().prop_map(String::into_bytes),
        ]
    ) {
        check(&bytes)?;
    }
}
