//! Property-based fuzzing of [`check_driver_frame`], camera-ingest's gate for the frames a
//! camera driver process (any language, any bug) publishes: arbitrary header fields against
//! payloads of any length. It must never panic, accept exactly the canonical layout
//! ([`FrameLayout::for_size`] in a payload of that size) of a header `validate` accepts, and
//! whatever it accepts must read as planes of exactly the image's size.
//!
//! Cases per property: `PROPTEST_CASES` (`scripts/fuzz.sh` runs 1,000,000), else 10,000.

use graspline_camera_ingest::driver::check_driver_frame;
use proptest::prelude::*;
use shared_types::CameraIntrinsics;
use shared_types::messages::{
    FrameLayout, FrameTruth, LAYOUT_VERSION, MAX_HEIGHT, MAX_WIDTH, PixelFormat, RgbdFrame,
};

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    ProptestConfig::with_cases(cases)
}

fn dim(max: u32) -> impl Strategy<Value = u32> {
    prop_oneof![
        6 => 1u32..=8,
        2 => 0u32..=max + 2,
        1 => prop::sample::select(vec![0, max, max + 1, u32::MAX]),
        1 => any::<u32>(),
    ]
}

fn u32_field(good: u32) -> impl Strategy<Value = u32> {
    prop_oneof![8 => Just(good), 1 => 0u32..4, 1 => any::<u32>()]
}

fn plane_field(c: usize) -> impl Strategy<Value = u64> {
    let c = c as u64;
    prop_oneof![
        6 => Just(c),
        3 => (-130i64..=130).prop_map(move |d| c.wrapping_add_signed(d)),
        1 => (0u64..=300).prop_map(|d| u64::MAX - d),
        1 => any::<u64>(),
    ]
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => 0.0f64..1000.0,
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 0.0]),
        1 => any::<f64>(),
    ]
}

/// `[fx, fy, cx, cy, depth_scale_m]` that `CameraIntrinsics::validate` accepts for the size.
fn plausible(width: u32, height: u32) -> [f64; 5] {
    let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
    [w, w, (w - 1.0) / 2.0, (h - 1.0) / 2.0, 0.001]
}

/// A header close to the canonical one for its size, with every field sometimes off.
fn header() -> impl Strategy<Value = RgbdFrame> {
    (dim(MAX_WIDTH), dim(MAX_HEIGHT))
        .prop_flat_map(|(width, height)| {
            let l = if width <= MAX_WIDTH && height <= MAX_HEIGHT {
                FrameLayout::for_size(width, height)
            } else {
                FrameLayout::for_size(8, 8)
            };
            (
                Just((width, height)),
                (
                    u32_field(LAYOUT_VERSION),
                    u32_field(PixelFormat::RGB8.0),
                    u32_field(PixelFormat::DEPTH16.0),
                ),
                // Random floats almost never make a camera that validates: half the time, one
                // that does, so the accepting path is fuzzed too.
                prop_oneof![
                    1 => [float(), float(), float(), float(), float()],
                    1 => Just(plausible(width, height)),
                ],
                prop_oneof![
                    Just(
                        [
                            l.rgb_offset_bytes,
                            l.rgb_len_bytes,
                            l.depth_offset_bytes,
                            l.depth_len_bytes,
                        ]
                        .map(|v| v as u64)
                    ),
                    [
                        plane_field(l.rgb_offset_bytes),
                        plane_field(l.rgb_len_bytes),
                        plane_field(l.depth_offset_bytes),
                        plane_field(l.depth_len_bytes),
                    ],
                ],
                (any::<u64>(), any::<u32>()),
            )
        })
        .prop_map(
            |(
                (width, height),
                (version, rgb, depth),
                [fx, fy, cx, cy, s],
                planes,
                (seq, valid),
            )| {
                RgbdFrame {
                    layout_version: version,
                    rgb_format: PixelFormat(rgb),
                    depth_format: PixelFormat(depth),
                    _reserved: 0,
                    frame_id: 0,
                    source_seq: seq,
                    capture_time_ns: seq,
                    publish_time_ns: 0,
                    intrinsics: CameraIntrinsics {
                        width,
                        height,
                        fx,
                        fy,
                        cx,
                        cy,
                        depth_scale_m: s,
                    },
                    rgb_offset_bytes: planes[0],
                    rgb_len_bytes: planes[1],
                    depth_offset_bytes: planes[2],
                    depth_len_bytes: planes[3],
                    truth: FrameTruth {
                        valid,
                        ..FrameTruth::NONE
                    },
                }
            },
        )
}

fn canonical_len(h: &RgbdFrame) -> usize {
    if h.width() <= MAX_WIDTH && h.height() <= MAX_HEIGHT {
        FrameLayout::for_size(h.width(), h.height()).total_bytes
    } else {
        0
    }
}

fn payload_len(h: &RgbdFrame) -> impl Strategy<Value = usize> + use<> {
    let canonical = canonical_len(h);
    prop_oneof![
        6 => Just(canonical),
        3 => (-70i64..=70).prop_map(move |d| canonical.saturating_add_signed(d as isize)),
        1 => 0usize..=FrameLayout::max().total_bytes + 64,
        1 => any::<usize>(),
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn driver_frames_are_accepted_exactly_in_the_canonical_layout(
        (h, n) in header().prop_flat_map(|h| (Just(h), payload_len(&h)))
    ) {
        let got = check_driver_frame(&h, n);
        let canonical = (h.validate(n).is_ok()).then(|| FrameLayout::for_size(h.width(), h.height()));
        let expected = canonical.is_some_and(|l| {
            h.rgb_offset_bytes == l.rgb_offset_bytes as u64
                && h.depth_offset_bytes == l.depth_offset_bytes as u64
                && n == l.total_bytes
        });
        prop_assert_eq!(got.is_ok(), expected, "{:?} with {} bytes: {:?}", h, n, got);
        if let Err(why) = &got {
            prop_assert!(!why.is_empty());
        }
        // An accepted frame of a size the test can allocate reads in place, as camera-ingest
        // will read it: a 64-byte aligned payload, as the driver service loans them.
        if got.is_ok() && n <= 64 * 1024 {
            #[repr(C, align(64))]
            struct Block([u8; 64]);
            let mut storage: Vec<Block> = (0..n.div_ceil(64)).map(|_| Block([0; 64])).collect();
            // SAFETY: the blocks are plain bytes spanning at least n bytes.
            let payload: &[u8] = unsafe {
                std::slice::from_raw_parts_mut(storage.as_mut_ptr().cast::<u8>(), n)
            };
            let pixels = h.width() as usize * h.height() as usize;
            prop_assert_eq!(h.rgb(payload).map(<[u8]>::len), Ok(pixels * 3));
            prop_assert_eq!(h.depth(payload).map(<[u16]>::len), Ok(pixels));
        }
    }
}
