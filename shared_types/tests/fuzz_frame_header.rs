//! Property-based fuzzing of the frame header decoder: [`RgbdFrame::validate`],
//! [`RgbdFrame::rgb`] and [`RgbdFrame::depth`] on headers a driver process (any language, any
//! bug) may have written, against payloads of any length.
//!
//! Cases per property: `PROPTEST_CASES` (`scripts/fuzz.sh` runs 1,000,000), else
//! [`DEFAULT_CASES`] so that `cargo test` stays fast.

use proptest::prelude::*;
use shared_types::CameraIntrinsics;
use shared_types::messages::{
    FrameError, FrameLayout, FrameTruth, LAYOUT_VERSION, MAX_HEIGHT, MAX_WIDTH, PixelFormat,
    RgbdFrame,
};

const DEFAULT_CASES: u32 = 10_000;

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    ProptestConfig::with_cases(cases)
}

/// Widths and heights: mostly tiny (so that real payloads can be built), the limits and
/// their neighbours, and anything.
fn dim() -> impl Strategy<Value = u32> {
    prop_oneof![
        6 => 1u32..=8,
        2 => 0u32..=MAX_WIDTH + 2,
        1 => prop::sample::select(vec![0, MAX_HEIGHT, MAX_HEIGHT + 1, MAX_WIDTH, MAX_WIDTH + 1, u32::MAX]),
        1 => any::<u32>(),
    ]
}

/// Intrinsics are not part of the plane check, but they travel with it: NaN, inf, anything.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
        ]),
        -1e4f64..1e4,
    ]
}

fn u32_field(good: u32) -> impl Strategy<Value = u32> {
    prop_oneof![8 => Just(good), 1 => 0u32..4, 1 => any::<u32>()]
}

/// A plane offset or length near the canonical `c`, or overflowing, or anything.
fn plane_field(c: usize) -> impl Strategy<Value = u64> {
    let c = c as u64;
    prop_oneof![
        6 => Just(c),
        3 => (-130i64..=130).prop_map(move |d| c.wrapping_add_signed(d)),
        1 => (0u64..=300).prop_map(|d| u64::MAX - d),
        1 => (0u64..=300).prop_map(|d| (1u64 << 63) - d),
        1 => any::<u64>(),
    ]
}

/// A header whose every field may be off; mostly close enough to the canonical one that a
/// good share of cases gets past the cheap checks.
fn header() -> impl Strategy<Value = RgbdFrame> {
    header_of_size(dim(), dim())
}

/// As [`header`], with sizes of up to 9x9 (the payload of which the test can allocate).
fn tiny_header() -> impl Strategy<Value = RgbdFrame> {
    let tiny = || prop_oneof![8 => 1u32..=8, 1 => Just(0u32), 1 => Just(9u32)];
    header_of_size(tiny(), tiny())
}

/// `[fx, fy, cx, cy, depth_scale_m]` that `CameraIntrinsics::validate` accepts for the size.
fn plausible(width: u32, height: u32) -> [f64; 5] {
    let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
    [w, w, (w - 1.0) / 2.0, (h - 1.0) / 2.0, 0.001]
}

fn header_of_size(
    width: impl Strategy<Value = u32>,
    height: impl Strategy<Value = u32>,
) -> impl Strategy<Value = RgbdFrame> {
    (width, height)
        .prop_flat_map(|(width, height)| {
            // The canonical layout of an absurd size overflows; fall back to a small one.
            let l = if width <= MAX_WIDTH && height <= MAX_HEIGHT {
                FrameLayout::for_size(width, height)
            } else {
                FrameLayout::for_size(8, 8)
            };
            (
                (
                    u32_field(LAYOUT_VERSION),
                    u32_field(PixelFormat::RGB8.0),
                    u32_field(PixelFormat::DEPTH16.0),
                    any::<[u64; 4]>(),
                ),
                (
                    Just(width),
                    Just(height),
                    // Mostly a plausible camera for the size, so the plane checks behind the
                    // intrinsics check are reached; otherwise arbitrary floats.
                    prop_oneof![
                        3 => Just(plausible(width, height)),
                        1 => [float(), float(), float(), float(), float()],
                    ],
                ),
                (
                    plane_field(l.rgb_offset_bytes),
                    plane_field(l.rgb_len_bytes),
                    plane_field(l.depth_offset_bytes),
                    plane_field(l.depth_len_bytes),
                ),
                (any::<u32>(), any::<[f32; 4]>(), any::<[f64; 4]>()),
            )
        })
        .prop_map(|(ids, size, planes, truth)| {
            let (layout_version, rgb, depth, [frame_id, source_seq, capture, publish]) = ids;
            let (width, height, [fx, fy, cx, cy, depth_scale_m]) = size;
            let (rgb_offset_bytes, rgb_len_bytes, depth_offset_bytes, depth_len_bytes) = planes;
            let (valid, bbox, [a, b, c, d]) = truth;
            // Not `RgbdFrame::new(k)`: a writer's constructor, it expects a sane size.
            RgbdFrame {
                layout_version,
                rgb_format: PixelFormat(rgb),
                depth_format: PixelFormat(depth),
                _reserved: 0,
                frame_id,
                source_seq,
                capture_time_ns: capture,
                publish_time_ns: publish,
                intrinsics: CameraIntrinsics {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    depth_scale_m,
                },
                rgb_offset_bytes,
                rgb_len_bytes,
                depth_offset_bytes,
                depth_len_bytes,
                truth: FrameTruth {
                    valid,
                    has_drill: valid,
                    bbox_xyxy_px: bbox,
                    grasp_position_m: [a, b, c],
                    floor_offset_m: d,
                    ..FrameTruth::NONE
                },
            }
        })
}

/// A header as raw bytes: every bit pattern is a valid `RgbdFrame` (only integers and floats,
/// no padding), as a driver in C may write it. Half the cases flip bytes of a valid header.
fn raw_header() -> impl Strategy<Value = RgbdFrame> {
    const N: usize = std::mem::size_of::<RgbdFrame>();
    let from_bytes = |bytes: Vec<u8>| {
        assert_eq!(bytes.len(), N);
        // SAFETY: N bytes are read; RgbdFrame holds only u32/u64/f32/f64 fields and no
        // padding (its layout is pinned by a unit test), so any bytes are a valid value.
        unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<RgbdFrame>()) }
    };
    let valid = RgbdFrame::new(CameraIntrinsics {
        width: 4,
        height: 3,
        fx: 4.0,
        fy: 4.0,
        cx: 1.5,
        cy: 1.0,
        ..CameraIntrinsics::default()
    });
    // SAFETY: reading the N bytes of a live, initialized value without padding.
    let valid_bytes: Vec<u8> =
        unsafe { std::slice::from_raw_parts((&raw const valid).cast::<u8>(), N) }.to_vec();
    prop_oneof![
        prop::collection::vec(any::<u8>(), N).prop_map(from_bytes),
        prop::collection::vec((0..N, any::<u8>()), 1..6).prop_map(move |flips| {
            let mut b = valid_bytes.clone();
            for (i, v) in flips {
                b[i] = v;
            }
            from_bytes(b)
        }),
    ]
}

/// Payload lengths: the canonical one and its neighbours, small, and anything.
fn payload_len(h: &RgbdFrame) -> BoxedStrategy<usize> {
    let canonical = if h.width() <= MAX_WIDTH && h.height() <= MAX_HEIGHT {
        FrameLayout::for_size(h.width(), h.height()).total_bytes
    } else {
        0
    };
    prop_oneof![
        4 => (-70i64..=70).prop_map(move |d| canonical.saturating_add_signed(d as isize)),
        2 => 0usize..=1024,
        1 => 0usize..=FrameLayout::max().total_bytes + 64,
        1 => any::<usize>(),
    ]
    .boxed()
}

#[derive(Debug, PartialEq)]
enum Verdict {
    LayoutVersion,
    PixelFormat,
    Size,
    Intrinsics,
    Planes,
    Ok,
}

/// What `validate` must say, computed independently in 128-bit arithmetic (nothing overflows).
fn model(h: &RgbdFrame, payload_bytes: usize) -> Verdict {
    if h.layout_version != LAYOUT_VERSION {
        return Verdict::LayoutVersion;
    }
    if h.rgb_format != PixelFormat::RGB8 || h.depth_format != PixelFormat::DEPTH16 {
        return Verdict::PixelFormat;
    }
    let (w, hh) = (h.width(), h.height());
    if !(1..=MAX_WIDTH).contains(&w) || !(1..=MAX_HEIGHT).contains(&hh) {
        return Verdict::Size;
    }
    // The plausibility rules are CameraIntrinsics::validate's, tested on their own.
    if h.intrinsics.validate().is_err() {
        return Verdict::Intrinsics;
    }
    let pixels = u128::from(w) * u128::from(hh);
    let n = payload_bytes as u128;
    let (ro, rl) = (u128::from(h.rgb_offset_bytes), u128::from(h.rgb_len_bytes));
    let (d_o, dl) = (
        u128::from(h.depth_offset_bytes),
        u128::from(h.depth_len_bytes),
    );
    let ok = rl == pixels * 3
        && dl == pixels * 2
        && ro + rl <= n
        && d_o + dl <= n
        && (ro + rl <= d_o || d_o + dl <= ro);
    if ok { Verdict::Ok } else { Verdict::Planes }
}

fn verdict(r: &Result<FrameLayout, FrameError>) -> Verdict {
    match r {
        Ok(_) => Verdict::Ok,
        Err(FrameError::LayoutVersion { .. }) => Verdict::LayoutVersion,
        Err(FrameError::PixelFormat { .. }) => Verdict::PixelFormat,
        Err(FrameError::Size { .. }) => Verdict::Size,
        Err(FrameError::Intrinsics(_)) => Verdict::Intrinsics,
        Err(FrameError::Planes { .. }) => Verdict::Planes,
        Err(e) => panic!("validate never checks alignment: {e:?}"),
    }
}

/// `validate` agrees with the model, and an accepted layout lies inside the payload.
fn check_validate(h: &RgbdFrame, n: usize) -> Result<(), TestCaseError> {
    let r = h.validate(n);
    prop_assert_eq!(
        verdict(&r),
        model(h, n),
        "{:?} with {} bytes: {:?}",
        h,
        n,
        r
    );
    match r {
        Ok(l) => {
            let pixels = h.width() as usize * h.height() as usize;
            prop_assert_eq!(l.rgb_len_bytes, pixels * 3);
            prop_assert_eq!(l.depth_len_bytes, pixels * 2);
            prop_assert!(l.rgb_offset_bytes + l.rgb_len_bytes <= n);
            prop_assert!(l.depth_offset_bytes + l.depth_len_bytes <= n);
            prop_assert_eq!(l.total_bytes, n);
        }
        Err(e) => prop_assert!(!e.to_string().is_empty()),
    }
    // Debug prints the header without its planes: short whatever the fields hold.
    let dbg = format!("{h:?}");
    prop_assert!(dbg.len() < 1024, "{}", dbg);
    Ok(())
}

/// `rgb` and `depth` on a real buffer of `n` bytes starting `shift` bytes past a u16
/// boundary: slices of exactly the image's size, at the header's offsets, or an error.
fn check_planes(h: &RgbdFrame, n: usize, shift: usize) -> Result<(), TestCaseError> {
    let mut storage = vec![0u64; (n + shift).div_ceil(8)];
    // SAFETY: the u64 storage spans at least n + shift bytes; u8 has no alignment.
    let all: &mut [u8] =
        unsafe { std::slice::from_raw_parts_mut(storage.as_mut_ptr().cast::<u8>(), n + shift) };
    for (i, b) in all.iter_mut().enumerate() {
        *b = i as u8;
    }
    let payload = &all[shift..];
    let expected = h.validate(n);
    let pixels = h.width() as usize * h.height() as usize;
    match (h.rgb(payload), &expected) {
        (Ok(rgb), Ok(l)) => {
            prop_assert_eq!(rgb.len(), pixels * 3);
            prop_assert_eq!(rgb.as_ptr(), payload[l.rgb_offset_bytes..].as_ptr());
        }
        (Err(e), Err(f)) => prop_assert_eq!(&e, f),
        (r, _) => prop_assert!(false, "rgb {:?} but validate {:?}", r, expected),
    }
    match (h.depth(payload), &expected) {
        (Ok(depth), Ok(l)) => {
            prop_assert_eq!(depth.len(), pixels);
            prop_assert_eq!(
                depth.as_ptr().cast::<u8>(),
                payload[l.depth_offset_bytes..].as_ptr()
            );
            let first = u16::from_ne_bytes([
                payload[l.depth_offset_bytes],
                payload[l.depth_offset_bytes + 1],
            ]);
            prop_assert_eq!(depth[0], first);
        }
        (Err(FrameError::Misaligned), Ok(l)) => {
            prop_assert!(!(payload.as_ptr() as usize + l.depth_offset_bytes).is_multiple_of(2));
        }
        (Err(e), Err(f)) => prop_assert_eq!(&e, f),
        (r, _) => prop_assert!(false, "depth {:?} but validate {:?}", r, expected),
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn validate_agrees_with_the_model(
        (h, n) in header().prop_flat_map(|h| (Just(h), payload_len(&h)))
    ) {
        check_validate(&h, n)?;
    }

    #[test]
    fn raw_header_bytes_validate_or_are_refused(
        (h, n) in raw_header().prop_flat_map(|h| (Just(h), payload_len(&h)))
    ) {
        check_validate(&h, n)?;
    }

    #[test]
    fn planes_are_exactly_the_image_or_an_error(
        (h, n) in tiny_header().prop_flat_map(|h| {
                let canonical = FrameLayout::for_size(h.width(), h.height()).total_bytes;
                (Just(h), prop_oneof![
                    3 => (-70i64..=70).prop_map(move |d| canonical.saturating_add_signed(d as isize)),
                    1 => 0usize..=1024,
                ])
            }),
        shift in prop_oneof![3 => Just(0usize), 1 => Just(1usize)],
    ) {
        check_planes(&h, n, shift)?;
    }
}
