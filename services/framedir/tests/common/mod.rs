//! Shared by the fuzz harnesses of this crate: the case count and generators of JSON-ish text.

use graspline_framedir::CameraIntrinsics;
use proptest::prelude::*;

/// The keys of a `gt/*.json` file, in the groups the generators draw them in (the scene's
/// parameters are free-form: two stand in for them).
pub const GT_KEYS: &[&[&str]] = &[
    &["floor_normal", "floor_offset_m"],
    &DRILL_KEYS,
    &["distance_m", "yaw_deg"],
];
/// The keys of its `drill` object.
pub const DRILL_KEYS: [&str; 5] = [
    "drill",
    "bbox_xyxy",
    "grasp_position_m",
    "chuck_axis",
    "visible_fraction",
];

/// Intrinsics that `CameraIntrinsics::validate` accepts for the size (90° field of view,
/// centred, millimetre depth): without them the readers' accepting paths are never reached,
/// random floats almost never pass. (Only the frame-directory harness reads cameras.)
#[allow(dead_code)]
pub fn plausible(width: u32, height: u32) -> CameraIntrinsics {
    let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
    CameraIntrinsics {
        width,
        height,
        fx: w,
        fy: w,
        cx: (w - 1.0) / 2.0,
        cy: (h - 1.0) / 2.0,
        depth_scale_m: 0.001,
    }
}

/// `PROPTEST_CASES` when set (`scripts/fuzz.sh` sets 1,000,000), else `default` so that
/// `cargo test` stays fast.
pub fn config(default: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default);
    ProptestConfig::with_cases(cases)
}

/// A JSON number as text: ordinary, extreme, out of range (`1e400`), and now and then not
/// JSON at all (`NaN`, `Infinity`, `0x10`, `01`, `.5`), which fails the whole document.
pub fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        40 => (-1e3f64..1e3).prop_map(|v| v.to_string()),
        10 => any::<f64>()
            .prop_map(|v| if v.is_finite() { format!("{v:e}") } else { "-0.0".into() }),
        10 => any::<i64>().prop_map(|v| v.to_string()),
        5 => any::<u64>().prop_map(|v| v.to_string()),
        10 => prop::sample::select(vec![
            "0", "-0", "1", "-1", "0.5", "1e-400", "18446744073709551616",
            "-9223372036854775809", "4294967296", "1.7976931348623157e308",
            "2.2250738585072014e-308", "5e-324", "1E+2", "-0.0e-0",
        ])
        .prop_map(String::from),
        1 => prop::sample::select(vec![
            "1e400", "-1e400", "NaN", "Infinity", "-Infinity", "nan", "inf", "0x10", "01", ".5",
            "5.", "1e", "--1", "+1",
        ])
        .prop_map(String::from),
    ]
}

/// A JSON string literal, now and then with escapes JSON forbids or lone surrogates.
pub fn string_text() -> impl Strategy<Value = String> {
    prop_oneof![
        20 => "[a-z_]{0,12}".prop_map(|s| format!("\"{s}\"")),
        10 => any::<String>().prop_map(|s| serde_json::to_string(&s).unwrap()),
        1 => prop::sample::select(vec![
            r#""\ud800""#, r#""\udc00\ud800""#, r#""\u00""#, r#""\x41""#, "\"\n\"", "\"",
            r#""\""#, "'single'",
        ])
        .prop_map(String::from),
        1 => prop::sample::select(vec![r#""\u0000""#, r#""\ud83d\ude00""#, r#""é""#])
            .prop_map(String::from),
    ]
}

pub fn leaf_text() -> impl Strategy<Value = String> {
    prop_oneof![
        40 => number_text(),
        20 => string_text(),
        10 => prop::sample::select(vec!["true", "false", "null"]).prop_map(String::from),
        1 => prop::sample::select(vec!["True", "nul", ""]).prop_map(String::from),
    ]
}

/// Any JSON-ish value: leaves, arrays and objects nested a few levels.
pub fn value_text() -> impl Strategy<Value = String> {
    leaf_text().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(|v| format!("[{}]", v.join(","))),
            prop::collection::vec((key_text(), inner), 0..6).prop_map(|kv| {
                let body: Vec<String> = kv.into_iter().map(|(k, v)| format!("{k}:{v}")).collect();
                format!("{{{}}}", body.join(","))
            }),
        ]
    })
}

/// Object keys: mostly the names a reader looks for (`known`), sometimes other ones.
pub fn key_text() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(KNOWN_KEYS.to_vec()).prop_map(|k| format!("\"{k}\"")),
        1 => string_text(),
    ]
}

/// The keys of `camera.json` and of the ground truth.
pub const KNOWN_KEYS: &[&str] = &[
    "width",
    "height",
    "fx",
    "fy",
    "cx",
    "cy",
    "depth_scale_m",
    "floor_normal",
    "floor_offset_m",
    "drill",
    "bbox_xyxy",
    "grasp_position_m",
    "chuck_axis",
    "visible_fraction",
    "distance_m",
    "yaw_deg",
];

/// A value that is right for `key` most of the time, and wrong in every other way too.
pub fn value_for(key: &str) -> BoxedStrategy<String> {
    let numbers = |n: usize| {
        prop_oneof![
            6 => prop::collection::vec(number_text(), n).prop_map(|v| format!("[{}]", v.join(","))),
            1 => prop::collection::vec(number_text(), 0..n + 2).prop_map(|v| format!("[{}]", v.join(","))),
            1 => value_text(),
        ]
        .boxed()
    };
    match key {
        "width" | "height" => prop_oneof![
            4 => (0u32..=9).prop_map(|v| v.to_string()),
            1 => number_text(),
            1 => value_text(),
        ]
        .boxed(),
        "floor_normal" | "grasp_position_m" | "chuck_axis" => numbers(3),
        "bbox_xyxy" => numbers(4),
        "drill" => prop_oneof![3 => string_text(), 1 => value_text()].boxed(),
        _ => prop_oneof![
            4 => number_text(),
            1 => value_text(),
        ]
        .boxed(),
    }
}

/// An object with groups of keys, each group present whole (mostly), absent, or in part,
/// each key with a mostly plausible value, in any order, plus sometimes an unknown key (or a
/// duplicate of a known one).
pub fn object_text(groups: &'static [&'static [&'static str]]) -> impl Strategy<Value = String> {
    let group = |keys: &'static [&'static str]| {
        let values: Vec<_> = keys.iter().map(|&k| value_for(k)).collect();
        (
            prop_oneof![6 => Just(0u8), 1 => Just(1u8), 1 => Just(2u8)],
            values,
            prop::collection::vec(any::<bool>(), keys.len()),
        )
            .prop_map(move |(mode, values, keep)| {
                keys.iter()
                    .zip(values)
                    .zip(keep)
                    .filter(|(_, keep)| mode == 0 || (mode == 2 && *keep))
                    .map(|((k, v), _)| format!("\"{k}\":{v}"))
                    .collect::<Vec<_>>()
            })
    };
    (
        groups.iter().map(|g| group(g)).collect::<Vec<_>>(),
        prop_oneof![
            3 => Just(Vec::new()),
            1 => prop::collection::vec((key_text(), value_text()), 1..3),
        ],
        any::<prop::sample::Index>(),
    )
        .prop_map(|(groups, extra, rot)| {
            let mut items: Vec<String> = groups.into_iter().flatten().collect();
            items.extend(extra.into_iter().map(|(k, v)| format!("{k}:{v}")));
            if !items.is_empty() {
                let r = rot.index(items.len());
                items.rotate_left(r);
            }
            format!("{{{}}}", items.join(",\n  "))
        })
}

/// Garbles text or bytes a little: byte overwrites, deletions, insertions, truncation.
#[derive(Debug, Clone)]
pub enum Edit {
    Set(prop::sample::Index, u8),
    Delete(prop::sample::Index),
    Insert(prop::sample::Index, u8),
    Truncate(prop::sample::Index),
}

pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        3 => (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        1 => any::<prop::sample::Index>().prop_map(Edit::Delete),
        2 => (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        1 => any::<prop::sample::Index>().prop_map(Edit::Truncate),
    ];
    prop_oneof![
        4 => Just(Vec::new()),
        1 => prop::collection::vec(edit, 1..4),
    ]
}

pub fn apply(bytes: &mut Vec<u8>, edits: &[Edit]) {
    for e in edits {
        if bytes.is_empty() {
            if let Edit::Insert(_, b) = e {
                bytes.push(*b);
            }
            continue;
        }
        match e {
            Edit::Set(i, b) => {
                let i = i.index(bytes.len());
                bytes[i] = *b;
            }
            Edit::Delete(i) => {
                bytes.remove(i.index(bytes.len()));
            }
            Edit::Insert(i, b) => bytes.insert(i.index(bytes.len() + 1), *b),
            Edit::Truncate(i) => bytes.truncate(i.index(bytes.len())),
        }
    }
}

/// JSON-ish bytes for a file whose reader expects an object with `groups` of keys: structured (often
/// valid), garbled, any value, deeply nested, or any bytes.
pub fn file_bytes(groups: &'static [&'static [&'static str]]) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        6 => (object_text(groups), edits()).prop_map(|(t, e)| {
            let mut b = t.into_bytes();
            apply(&mut b, &e);
            b
        }),
        1 => value_text().prop_map(String::into_bytes),
        1 => (1usize..600, prop::sample::select(vec!["[", "{\"a\":", "[{\"drill\":"]))
            .prop_map(|(n, open)| open.repeat(n).into_bytes()),
        1 => any::<String>().prop_map(String::into_bytes),
        1 => prop::collection::vec(any::<u8>(), 0..64),
    ]
}
