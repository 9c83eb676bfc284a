//! Property-based fuzzing of the configuration file: [`ConfigFile::load`],
//! [`ConfigFile::section`] and [`ConfigFile::transport`] on arbitrary TOML text, with the real
//! section types of this process: [`TransportConfig`] (`[transport]`), [`DetectorConfig`]
//! (`[detector]`) and [`NodeConfig`] (`[detector_node]`).
//!
//! Text is random, or generated as TOML (tables with known and unknown keys, values of the
//! right and of every wrong type, dotted keys, arrays of tables, duplicates) and then
//! sometimes garbled. The properties: no panic; `load` fails exactly when the text is not a
//! TOML document; a section deserializes exactly when a hand-written reading of its schema
//! says so (unknown keys refused, types and ranges checked); `transport()` returns only a
//! validated configuration with the overrides applied.
//!
//! Cases per property: `PROPTEST_CASES` (`scripts/fuzz.sh` runs 1,000,000), else 5,000.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use graspline_detection::DetectorConfig;
use graspline_detector::NodeConfig;
use graspline_node::{CommonArgs, ConfigError, ConfigFile};
use graspline_transport::TransportConfig;
use proptest::prelude::*;
use toml::Value;

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5_000);
    ProptestConfig::with_cases(cases)
}

// --- The schemas, read by hand ------------------------------------------------------------

#[derive(Clone, Copy)]
enum Kind {
    Str,
    /// An integer of `0..=max`.
    Int(i64),
    Bool,
    /// `f32`: TOML floats and integers.
    Float,
    /// One of these strings.
    OneOf(&'static [&'static str]),
    /// `[u32; 2]`.
    Pair,
    Strings,
}

const TRANSPORT: &[(&str, Kind)] = &[
    ("instance", Kind::Str),
    ("root_dir", Kind::Str),
    ("frame_subscribers", Kind::Int(i64::MAX)),
    ("frame_max_borrowed", Kind::Int(i64::MAX)),
    ("frame_loans", Kind::Int(i64::MAX)),
    ("message_buffer", Kind::Int(i64::MAX)),
];

const ADAPTERS: &[&str] = &["graspline", "yolo_v5", "yolo_v8", "torchvision_faster_rcnn"];

const DETECTOR: &[(&str, Kind)] = &[
    ("model_path", Kind::Str),
    ("adapter", Kind::OneOf(ADAPTERS)),
    ("runtime_library", Kind::Str),
    ("input_name", Kind::Str),
    ("input_size_px", Kind::Pair),
    ("input_batch_dim", Kind::Bool),
    ("output_names", Kind::Strings),
    ("score_threshold", Kind::Float),
    ("nms_iou", Kind::Float),
    ("drill_class_id", Kind::Int(u32::MAX as i64)),
    ("intra_op_threads", Kind::Int(i64::MAX)),
    ("intra_op_spinning", Kind::Bool),
    ("max_candidates", Kind::Int(i64::MAX)),
];

const NODE: &[(&str, Kind)] = &[("boxes", Kind::OneOf(&["model", "oracle"]))];

fn fits(kind: Kind, v: &Value) -> bool {
    let u32_int = |v: &Value| {
        v.as_integer()
            .is_some_and(|i| (0..=u32::MAX as i64).contains(&i))
    };
    match kind {
        // toml hands a datetime to a string field as its text.
        Kind::Str => v.is_str() || v.is_datetime(),
        Kind::Int(max) => v.as_integer().is_some_and(|i| (0..=max).contains(&i)),
        Kind::Bool => v.is_bool(),
        Kind::Float => v.is_float() || v.is_integer(),
        Kind::OneOf(names) => v.as_str().is_some_and(|s| names.contains(&s)),
        Kind::Pair => v
            .as_array()
            .is_some_and(|a| a.len() == 2 && a.iter().all(u32_int)),
        Kind::Strings => v
            .as_array()
            .is_some_and(|a| a.iter().all(|v| v.is_str() || v.is_datetime())),
    }
}

/// Whether a section of `schema` deserializes from `v`; `None` where the schema does not say
/// (serde's derive also reads a struct from an array, field by field: only checked for
/// arrays of plain values, whose reading is clear).
fn accepts(schema: &[(&str, Kind)], v: &Value) -> Option<bool> {
    match v {
        Value::Table(t) => Some(t.iter().all(|(k, v)| {
            schema
                .iter()
                .find(|(name, _)| name == k)
                .is_some_and(|(_, kind)| fits(*kind, v))
        })),
        Value::Array(a) if a.iter().all(|v| !v.is_array() && !v.is_table()) => Some(
            a.len() <= schema.len()
                && a.iter().zip(schema).all(|(v, (_, kind))| {
                    !matches!(kind, Kind::Pair | Kind::Strings) && fits(*kind, v)
                }),
        ),
        Value::Array(_) => None,
        _ => Some(false),
    }
}

// --- TOML text ----------------------------------------------------------------------------

const SECTIONS: &[&str] = &["transport", "detector", "detector_node", "camera", "x"];

fn keys_of(section: &str) -> Vec<&'static str> {
    let schema: &[(&str, Kind)] = match section {
        "transport" => TRANSPORT,
        "detector" => DETECTOR,
        "detector_node" => NODE,
        _ => &[],
    };
    let mut keys: Vec<&'static str> = schema.iter().map(|(k, _)| *k).collect();
    keys.extend(["treshold", "boxes", "instance", "fps"]);
    keys
}

fn string_text() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => "[a-z0-9_/.-]{0,20}".prop_map(|s| format!("\"{s}\"")),
        2 => "[a-z0-9_/.-]{0,20}".prop_map(|s| format!("'{s}'")),
        1 => prop::sample::select(ADAPTERS.to_vec()).prop_map(|s| format!("\"{s}\"")),
        1 => prop::sample::select(vec!["model", "oracle", "Model"]).prop_map(|s| format!("\"{s}\"")),
        2 => any::<String>().prop_map(|s| Value::String(s).to_string()),
        1 => prop::sample::select(vec![
            r#""\u00e9\t\n""#, r#""\uD800""#, r#""\x41""#, "\"\"\"multi\nline\"\"\"", "'''lit\n'''",
            "\"unterminated", r#""\U0010FFFF""#, r#""\U00110000""#,
        ])
        .prop_map(String::from),
    ]
}

fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (0i64..20).prop_map(|v| v.to_string()),
        2 => any::<i64>().prop_map(|v| v.to_string()),
        3 => (-2f64..2.0).prop_map(|v| format!("{v:?}")),
        1 => any::<f64>().prop_map(|v| Value::Float(v).to_string()),
        2 => prop::sample::select(vec![
            "nan", "+nan", "-nan", "inf", "+inf", "-inf", "1e400", "-1e400", "0x10", "0o17",
            "0b101", "1_000", "+5", "-0", "007", "9223372036854775808", "-9223372036854775808",
            "4294967295", "4294967296", "1.", ".5", "1e", "1__0", "0xFFFFFFFFFFFFFFFF", "3.4e39",
        ])
        .prop_map(String::from),
    ]
}

fn leaf_text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => number_text(),
        3 => string_text(),
        1 => prop::sample::select(vec![
            "true", "false", "True", "1979-05-27T07:32:00Z", "1979-05-27", "07:32:00",
            "1979-05-27T07:32:00.999999-07:00",
        ])
        .prop_map(String::from),
    ]
}

fn value_text() -> impl Strategy<Value = String> {
    leaf_text().prop_recursive(3, 24, 5, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(("[a-z_]{1,8}", inner), 0..4).prop_map(|kv| {
                let body: Vec<String> = kv.into_iter().map(|(k, v)| format!("{k} = {v}")).collect();
                format!("{{ {} }}", body.join(", "))
            }),
        ]
    })
}

/// A value for `key`: mostly of its type, else of any.
fn value_for(key: &'static str) -> BoxedStrategy<String> {
    let kind = TRANSPORT
        .iter()
        .chain(DETECTOR)
        .chain(NODE)
        .find(|(k, _)| *k == key)
        .map(|(_, kind)| *kind);
    let typed = match kind {
        Some(Kind::Str) => string_text().boxed(),
        Some(Kind::Int(_)) => number_text().boxed(),
        Some(Kind::Bool) => prop::sample::select(vec!["true", "false"])
            .prop_map(String::from)
            .boxed(),
        Some(Kind::Float) => number_text().boxed(),
        Some(Kind::OneOf(names)) => prop_oneof![
            3 => prop::sample::select(names.to_vec()).prop_map(|s| format!("\"{s}\"")),
            1 => string_text(),
        ]
        .boxed(),
        Some(Kind::Pair) => prop::collection::vec(number_text(), 0..4)
            .prop_map(|v| format!("[{}]", v.join(", ")))
            .boxed(),
        Some(Kind::Strings) => prop::collection::vec(string_text(), 0..3)
            .prop_map(|v| format!("[{}]", v.join(", ")))
            .boxed(),
        None => value_text().boxed(),
    };
    prop_oneof![5 => typed, 1 => value_text()].boxed()
}

/// `(key, line)`: mostly a known key with a value mostly of its type.
fn key_line(section: &'static str) -> impl Strategy<Value = (String, String)> {
    let known =
        move || prop::sample::select(keys_of(section)).prop_flat_map(|k| (Just(k), value_for(k)));
    prop_oneof![
        8 => known().prop_map(|(k, v)| (k.to_string(), format!("{k} = {v}"))),
        1 => known().prop_map(|(k, v)| (k.to_string(), format!("\"{k}\" = {v}"))),
        1 => ("[a-z_]{1,10}", value_text()).prop_map(|(k, v)| (k.clone(), format!("{k} = {v}"))),
        1 => ("[a-z_]{1,6}", "[a-z_]{1,6}", value_text())
            .prop_map(|(a, b, v)| (a.clone(), format!("{a}.{b} = {v}"))),
    ]
}

/// Key lines of one table, mostly without duplicate keys (which TOML refuses).
fn key_lines(section: &'static str) -> impl Strategy<Value = Vec<String>> {
    (
        prop::collection::vec(key_line(section), 0..6),
        any::<bool>(),
    )
        .prop_map(|(lines, dedup)| {
            let mut seen = std::collections::HashSet::new();
            lines
                .into_iter()
                .filter(|(k, _)| !dedup || seen.insert(k.clone()))
                .map(|(_, line)| line)
                .collect()
        })
}

fn header_line(section: &'static str) -> impl Strategy<Value = String> {
    prop_oneof![
        12 => Just(format!("[{section}]")),
        1 => Just(format!("[ {section} ]")),
        1 => Just(format!("[[{section}]]")),
        1 => "[a-z]{1,5}".prop_map(move |s| format!("[{section}.{s}]")),
        1 => Just(format!("[\"{section}\"]")),
    ]
}

fn table_text(section: &'static str) -> impl Strategy<Value = String> {
    (header_line(section), key_lines(section))
        .prop_map(|(h, lines)| format!("{h}\n{}\n", lines.join("\n")))
}

/// A document: perhaps a top-level line (a dotted section key, an inline section), then
/// tables, mostly each section once (TOML refuses a table defined twice).
fn document() -> impl Strategy<Value = String> {
    let top = prop_oneof![
        3 => prop::sample::select(SECTIONS.to_vec())
            .prop_flat_map(|s| (Just(s), key_line(s)))
            .prop_map(|(s, (_, line))| format!("{s}.{line}")),
        1 => prop::sample::select(SECTIONS.to_vec())
            .prop_flat_map(|s| (Just(s), key_lines(s)))
            .prop_map(|(s, lines)| format!("{s} = {{ {} }}", lines.join(", "))),
        1 => (prop::sample::select(SECTIONS.to_vec()), value_text())
            .prop_map(|(s, v)| format!("{s} = {v}")),
        1 => Just("# a comment".to_string()),
    ];
    let sections = prop_oneof![
        6 => prop::sample::subsequence(SECTIONS.to_vec(), 0..=4).prop_shuffle(),
        1 => prop::collection::vec(prop::sample::select(SECTIONS.to_vec()), 0..4),
    ];
    (
        prop::option::weighted(0.3, top),
        sections.prop_flat_map(|names| names.into_iter().map(table_text).collect::<Vec<_>>()),
    )
        .prop_map(|(top, tables)| format!("{}\n{}", top.unwrap_or_default(), tables.concat()))
}

#[derive(Debug, Clone)]
enum Edit {
    Set(prop::sample::Index, u8),
    Delete(prop::sample::Index),
    Insert(prop::sample::Index, u8),
}

fn garble(mut b: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        match e {
            Edit::Insert(i, x) => b.insert(i.index(b.len() + 1), *x),
            _ if b.is_empty() => {}
            Edit::Set(i, x) => {
                let i = i.index(b.len());
                b[i] = *x;
            }
            Edit::Delete(i) => {
                b.remove(i.index(b.len()));
            }
        }
    }
    b
}

fn text() -> impl Strategy<Value = Vec<u8>> {
    let index = any::<prop::sample::Index>;
    let edit = prop_oneof![
        (
            index(),
            prop_oneof![any::<u8>(), prop::sample::select(b"[]=\"'{},.#\n".to_vec())]
        )
            .prop_map(|(i, b)| Edit::Set(i, b)),
        index().prop_map(Edit::Delete),
        (index(), prop::sample::select(b"[]=\"'{},.#\n\\".to_vec()))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
    ];
    prop_oneof![
        6 => document().prop_map(String::into_bytes),
        2 => (document(), prop::collection::vec(edit, 1..4))
            .prop_map(|(d, e)| garble(d.into_bytes(), &e)),
        1 => any::<String>().prop_map(String::into_bytes),
        1 => prop::collection::vec(any::<u8>(), 0..64),
        // Deep nesting, closed or not: the parser must refuse or build it (and the section
        // readers walk it) without exhausting the stack.
        1 => (
            1usize..2000,
            prop::sample::select(vec!["[", "{ a = ", "[{ a = ", "a."]),
            prop::sample::select(vec!["transport", "detector_node", "x"]),
            any::<bool>(),
        )
            .prop_map(|(n, open, section, closed)| {
                let close = match open {
                    "[" => "]",
                    "{ a = " => " }",
                    "[{ a = " => " }]",
                    _ => "",
                };
                let text = if open == "a." {
                    format!("{section}.{}b = 1", open.repeat(n))
                } else {
                    let tail = if closed { close.repeat(n) } else { String::new() };
                    format!("{section} = {}1{tail}", open.repeat(n))
                };
                text.into_bytes()
            }),
    ]
}

// --- The checks ---------------------------------------------------------------------------

thread_local! {
    static FILE: RefCell<Option<(tempfile::TempDir, PathBuf)>> = const { RefCell::new(None) };
}

/// A file per test thread, rewritten by every case (in RAM where `/dev/shm` exists).
fn with_file<T>(bytes: &[u8], f: impl FnOnce(&Path) -> T) -> T {
    FILE.with(|cell| {
        let mut cell = cell.borrow_mut();
        let (_, path) = cell.get_or_insert_with(|| {
            let shm = Path::new("/dev/shm");
            let dir = if std::env::var_os("TMPDIR").is_none() && shm.is_dir() {
                tempfile::tempdir_in(shm).or_else(|_| tempfile::tempdir())
            } else {
                tempfile::tempdir()
            }
            .unwrap();
            let path = dir.path().join("graspline.toml");
            (dir, path)
        });
        std::fs::write(&*path, bytes).unwrap();
        f(path)
    })
}

fn check_section<T>(
    file: &ConfigFile,
    table: &toml::Table,
    name: &str,
    schema: &[(&str, Kind)],
) -> Result<Option<T>, TestCaseError>
where
    T: serde::de::DeserializeOwned + Default + PartialEq + std::fmt::Debug,
{
    let got = file.section::<T>(name);
    match (table.get(name), &got) {
        (None, Ok(t)) => prop_assert_eq!(t, &T::default()),
        (None, Err(e)) => return Err(TestCaseError::fail(format!("absent [{name}]: {e}"))),
        (Some(v), _) => {
            if let Some(ok) = accepts(schema, v) {
                prop_assert_eq!(got.is_ok(), ok, "[{}] = {:?}: {:?}", name, v, got);
            }
        }
    }
    match got {
        Ok(t) => Ok(Some(t)),
        Err(e) => {
            prop_assert!(
                matches!(&e, ConfigError::Section { section, .. } if section == name),
                "{:?}",
                e
            );
            prop_assert!(e.to_string().contains(name));
            Ok(None)
        }
    }
}

fn check(bytes: &[u8], args: &CommonArgs) -> Result<(), TestCaseError> {
    with_file(bytes, |path| {
        let loaded = ConfigFile::load(Some(path));
        let reference = std::str::from_utf8(bytes)
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok());
        let (file, table) = match (loaded, reference) {
            (Ok(f), Some(t)) => (f, t),
            (Err(ConfigError::Read { .. }), None) if std::str::from_utf8(bytes).is_err() => {
                return Ok(());
            }
            (Err(e @ ConfigError::Parse { .. }), None) => {
                prop_assert!(e.to_string().contains(&*path.to_string_lossy()));
                return Ok(());
            }
            // A section the pipeline does not read is a typo, refused at load, naming it.
            (Err(e @ ConfigError::UnknownSections { .. }), Some(t)) => {
                let unknown: Vec<&String> = t
                    .keys()
                    .filter(|k| !graspline_node::SECTIONS.contains(&k.as_str()))
                    .collect();
                prop_assert!(
                    !unknown.is_empty(),
                    "{:?} refused, but every section is known",
                    e
                );
                for k in unknown {
                    prop_assert!(e.to_string().contains(&format!("[{k}]")), "{}", e);
                }
                return Ok(());
            }
            (got, reference) => {
                return Err(TestCaseError::fail(format!(
                    "load {got:?}, toml {reference:?}"
                )));
            }
        };
        prop_assert_eq!(file.path(), Some(path));
        prop_assert!(
            table
                .keys()
                .all(|k| graspline_node::SECTIONS.contains(&k.as_str())),
            "an unknown section was accepted: {:?}",
            table.keys().collect::<Vec<_>>()
        );
        let transport: Option<TransportConfig> =
            check_section(&file, &table, "transport", TRANSPORT)?;
        check_section::<DetectorConfig>(&file, &table, "detector", DETECTOR)?;
        check_section::<NodeConfig>(&file, &table, "detector_node", NODE)?;
        // Any other section reads as a table or fails cleanly.
        let _ = file.section::<toml::Table>("camera");

        let t = file.transport(args);
        let expected = transport.map(|mut t| {
            if let Some(i) = &args.instance {
                t.instance = i.clone();
            }
            if let Some(r) = &args.iox2_root {
                t.root_dir = r.clone();
            }
            t
        });
        match (&t, expected) {
            (Ok(t), Some(e)) => {
                prop_assert_eq!(t, &e);
                prop_assert!(t.validate().is_ok());
            }
            (Err(_), Some(e)) => prop_assert!(e.validate().is_err(), "{:?} refused", e),
            (Err(_), None) => {}
            (Ok(t), None) => prop_assert!(false, "transport() gave {:?} for a bad section", t),
        }
        Ok(())
    })
}

fn args() -> impl Strategy<Value = CommonArgs> {
    let name = || {
        prop::option::of(prop_oneof![
            3 => "[a-z0-9_-]{1,20}",
            1 => any::<String>(),
        ])
    };
    let root = || prop::option::of(prop_oneof![3 => "/[a-z/]{0,30}", 1 => any::<String>()]);
    prop_oneof![
        3 => Just(CommonArgs::default()),
        1 => (name(), root()).prop_map(|(instance, iox2_root)| CommonArgs {
            instance,
            iox2_root,
            ..CommonArgs::default()
        }),
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn configuration_files_load_or_fail_cleanly(bytes in text(), a in args()) {
        check(&bytes, &a)?;
    }
}

#[test]
fn no_file_means_defaults() {
    let file = ConfigFile::load(None).unwrap();
    assert_eq!(file.path(), None);
    assert_eq!(
        file.transport(&CommonArgs::default()).unwrap(),
        TransportConfig::default()
    );
    assert_eq!(
        file.section::<DetectorConfig>("detector").unwrap(),
        DetectorConfig::default()
    );
}
