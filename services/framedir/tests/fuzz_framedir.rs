//! Property-based fuzzing of the frame-directory reader: [`FrameDir::open`] on directories
//! with garbled `camera.json`, and [`FrameDir::read`] on garbled RGB/depth PNGs and ground
//! truth. Each case writes a tiny directory (images up to 9x9) into a reused temporary
//! directory, so a case costs a few small file writes.
//!
//! PNGs are garbled with their chunk CRCs repaired (so the garbage reaches the header, the
//! zlib stream and the row filters rather than stopping at the first checksum) as well as
//! without.
//!
//! Cases per property: `PROPTEST_CASES` (`scripts/fuzz.sh` runs 1,000,000), else 2,000.

mod common;

use std::cell::RefCell;
use std::fs;
use std::path::Path;

use graspline_framedir::{
    CameraIntrinsics, DrillTruth, FrameDir, FrameDirError, GraspTruth, GroundTruth,
};
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};
use proptest::prelude::*;

const CAMERA_KEYS: &[&[&str]] = &[&["width", "height", "fx", "fy", "cx", "cy", "depth_scale_m"]];

const COLORS: [ExtendedColorType; 8] = [
    ExtendedColorType::Rgb8,
    ExtendedColorType::L16,
    ExtendedColorType::L8,
    ExtendedColorType::La8,
    ExtendedColorType::Rgba8,
    ExtendedColorType::La16,
    ExtendedColorType::Rgb16,
    ExtendedColorType::Rgba16,
];

// --- PNG construction and garbling --------------------------------------------------------

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xEDB8_8320 & (crc & 1).wrapping_neg());
        }
    }
    !crc
}

/// One chunk: type and data (length and CRC are recomputed when written).
type Chunk = ([u8; 4], Vec<u8>);

fn split_chunks(png: &[u8]) -> Vec<Chunk> {
    let mut chunks = Vec::new();
    let mut at = 8;
    while at + 12 <= png.len() {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
        let kind: [u8; 4] = png[at + 4..at + 8].try_into().unwrap();
        let Some(data) = png.get(at + 8..at + 8 + len) else {
            break;
        };
        chunks.push((kind, data.to_vec()));
        at += 12 + len;
    }
    chunks
}

fn join_chunks(chunks: &[Chunk]) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    for (kind, data) in chunks {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let start = out.len();
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let crc = crc32(&out[start..]);
        out.extend_from_slice(&crc.to_be_bytes());
    }
    out
}

fn encode(color: ExtendedColorType, width: u32, height: u32, seed: u64) -> Vec<u8> {
    let n = width as usize * height as usize * usize::from(color.bits_per_pixel()) / 8;
    let mut state = seed | 1;
    let pixels: Vec<u8> = (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u8
        })
        .collect();
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(&pixels, width, height, color)
        .unwrap();
    out
}

/// A change to a PNG. All but `Raw` keep the chunk CRCs right.
#[derive(Debug, Clone)]
enum PngEdit {
    /// Overwrites a byte of some chunk's data.
    ChunkByte(prop::sample::Index, prop::sample::Index, u8),
    /// Overwrites IHDR byte 8..13: bit depth, colour type, compression, filter, interlace.
    IhdrByte(usize, u8),
    /// Sets the size IHDR declares.
    IhdrSize(u32, u32),
    Insert(prop::sample::Index, [u8; 4], Vec<u8>),
    Remove(prop::sample::Index),
    Duplicate(prop::sample::Index),
    /// Cuts a chunk's data short.
    Shorten(prop::sample::Index, prop::sample::Index),
    /// Byte-level garbling of the file, checksums and all.
    Raw(common::Edit),
}

fn png_edit() -> impl Strategy<Value = PngEdit> {
    let index = any::<prop::sample::Index>;
    let size = || prop_oneof![4 => 0u32..=10, 1 => any::<u32>()];
    let kind = prop::sample::select(vec![
        *b"IDAT", *b"IEND", *b"IHDR", *b"PLTE", *b"tRNS", *b"tEXt", *b"zTXt", *b"iCCP", *b"gAMA",
        *b"sBIT", *b"acTL", *b"fcTL", *b"fdAT", *b"abCD", *b"ABCD",
    ]);
    prop_oneof![
        4 => (index(), index(), any::<u8>()).prop_map(|(c, i, b)| PngEdit::ChunkByte(c, i, b)),
        3 => (8usize..13, prop_oneof![0u8..20, any::<u8>()]).prop_map(|(i, b)| PngEdit::IhdrByte(i, b)),
        2 => (size(), size()).prop_map(|(w, h)| PngEdit::IhdrSize(w, h)),
        2 => (index(), kind, prop::collection::vec(any::<u8>(), 0..40))
            .prop_map(|(i, k, d)| PngEdit::Insert(i, k, d)),
        1 => index().prop_map(PngEdit::Remove),
        1 => index().prop_map(PngEdit::Duplicate),
        1 => (index(), index()).prop_map(|(c, i)| PngEdit::Shorten(c, i)),
        2 => prop::collection::vec(
            prop_oneof![
                (index(), any::<u8>()).prop_map(|(i, b)| common::Edit::Set(i, b)),
                index().prop_map(common::Edit::Truncate),
                index().prop_map(common::Edit::Delete),
            ],
            1..2,
        )
        .prop_map(|mut e| PngEdit::Raw(e.remove(0))),
    ]
}

fn apply_png_edits(png: Vec<u8>, edits: &[PngEdit]) -> Vec<u8> {
    let mut raw = Vec::new();
    let mut chunks = split_chunks(&png);
    for e in edits {
        match e {
            PngEdit::Raw(r) => raw.push(r.clone()),
            _ if chunks.is_empty() => {}
            PngEdit::ChunkByte(c, i, b) => {
                let c = c.index(chunks.len());
                let data = &mut chunks[c].1;
                if !data.is_empty() {
                    let i = i.index(data.len());
                    data[i] = *b;
                }
            }
            PngEdit::IhdrByte(i, b) => {
                if let Some((_, d)) = chunks.iter_mut().find(|(k, _)| k == b"IHDR")
                    && let Some(x) = d.get_mut(*i)
                {
                    *x = *b;
                }
            }
            PngEdit::IhdrSize(w, h) => {
                if let Some((_, d)) = chunks.iter_mut().find(|(k, _)| k == b"IHDR")
                    && d.len() >= 8
                {
                    d[..4].copy_from_slice(&w.to_be_bytes());
                    d[4..8].copy_from_slice(&h.to_be_bytes());
                }
            }
            PngEdit::Insert(i, k, d) => {
                let at = i.index(chunks.len() + 1);
                chunks.insert(at, (*k, d.clone()));
            }
            PngEdit::Remove(i) => {
                chunks.remove(i.index(chunks.len()));
            }
            PngEdit::Duplicate(i) => {
                let i = i.index(chunks.len());
                let c = chunks[i].clone();
                chunks.insert(i, c);
            }
            PngEdit::Shorten(c, i) => {
                let c = c.index(chunks.len());
                let data = &mut chunks[c].1;
                let n = i.index(data.len() + 1);
                data.truncate(n);
            }
        }
    }
    let mut out = join_chunks(&chunks);
    common::apply(&mut out, &raw);
    out
}

/// What an image file of a case holds.
#[derive(Debug, Clone)]
enum ImageFile {
    Missing,
    Png {
        color: usize,
        width: u32,
        height: u32,
        seed: u64,
        edits: Vec<PngEdit>,
    },
    Bytes(Vec<u8>),
}

impl ImageFile {
    fn bytes(&self) -> Option<Vec<u8>> {
        match self {
            Self::Missing => None,
            Self::Png {
                color,
                width,
                height,
                seed,
                edits,
            } => Some(apply_png_edits(
                encode(COLORS[*color], *width, *height, *seed),
                edits,
            )),
            Self::Bytes(b) => Some(b.clone()),
        }
    }

    /// `Some((colour, width, height))` for an untouched PNG.
    fn intact(&self) -> Option<(ExtendedColorType, u32, u32)> {
        match self {
            Self::Png {
                color,
                width,
                height,
                edits,
                ..
            } if edits.is_empty() => Some((COLORS[*color], *width, *height)),
            _ => None,
        }
    }
}

/// An image of mostly the right colour type (`right`) and size.
fn image_file(right: usize, width: u32, height: u32) -> impl Strategy<Value = ImageFile> {
    let size = move || prop_oneof![6 => Just((width, height)), 1 => (1u32..=9, 1u32..=9)];
    prop_oneof![
        1 => Just(ImageFile::Missing),
        16 => (
            prop_oneof![6 => Just(right), 1 => 0..COLORS.len()],
            size(),
            any::<u64>(),
            prop_oneof![1 => Just(Vec::new()), 1 => prop::collection::vec(png_edit(), 1..4)],
        )
            .prop_map(|(color, (width, height), seed, edits)| ImageFile::Png {
                color,
                width,
                height,
                seed,
                edits,
            }),
        1 => prop::collection::vec(any::<u8>(), 0..80).prop_map(ImageFile::Bytes),
    ]
}

// --- The directory ------------------------------------------------------------------------

#[derive(Debug, Clone)]
enum CameraFile {
    Missing,
    Intrinsics(CameraIntrinsics),
    Bytes(Vec<u8>),
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        40 => 0.001f64..600.0,
        1 => prop::sample::select(vec![0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, 1e-300]),
        1 => any::<f64>(),
    ]
}

fn camera_file() -> impl Strategy<Value = CameraFile> {
    let dim = || prop_oneof![16 => 1u32..=8, 1 => Just(0u32), 1 => Just(9u32)];
    prop_oneof![
        1 => Just(CameraFile::Missing),
        20 => (dim(), dim()).prop_map(|(w, h)| CameraFile::Intrinsics(common::plausible(w, h))),
        20 => (dim(), dim(), [float(), float(), float(), float(), float()]).prop_map(
            |(width, height, [fx, fy, cx, cy, depth_scale_m])| {
                CameraFile::Intrinsics(CameraIntrinsics {
                    width,
                    height,
                    fx,
                    fy,
                    cx,
                    cy,
                    depth_scale_m,
                })
            }
        ),
        5 => common::file_bytes(CAMERA_KEYS).prop_map(CameraFile::Bytes),
    ]
}

impl CameraFile {
    fn bytes(&self) -> Option<Vec<u8>> {
        match self {
            Self::Missing => None,
            // Non-finite numbers come out as `null`: an invalid file, which is fine.
            Self::Intrinsics(k) => Some(serde_json::to_vec_pretty(k).unwrap()),
            Self::Bytes(b) => Some(b.clone()),
        }
    }

    /// The size the images should have, where the file says one; else any.
    fn size(&self) -> (u32, u32) {
        let k = match self {
            Self::Intrinsics(k) => Some(*k),
            Self::Bytes(b) => serde_json::from_slice::<CameraIntrinsics>(b).ok(),
            Self::Missing => None,
        };
        match k {
            Some(k) if (1..=9).contains(&k.width) && (1..=9).contains(&k.height) => {
                (k.width, k.height)
            }
            _ => (4, 3),
        }
    }
}

/// A ground-truth file as a writer makes it, with drawn numbers.
fn valid_gt() -> impl Strategy<Value = Vec<u8>> {
    let f = || -1e3f64..1e3;
    (
        [f(), f(), f()],
        f(),
        prop::option::of((
            "[a-z_]{0,8}",
            [f(), f(), f(), f()],
            prop::option::of([f(), f(), f()]),
            0.0f64..1.0,
        )),
    )
        .prop_map(|(floor_normal, floor_offset_m, drill)| {
            let gt = GroundTruth {
                floor_normal,
                floor_offset_m,
                drill: drill.map(|(name, bbox_xyxy, grasp_position_m, visible_fraction)| {
                    DrillTruth {
                        name,
                        bbox_xyxy,
                        grasp: grasp_position_m.map(|position_m| GraspTruth {
                            position_m,
                            chuck_axis: [0.0, 0.0, 1.0],
                        }),
                        visible_fraction,
                    }
                }),
                params: serde_json::Map::new(),
            };
            serde_json::to_vec_pretty(&gt).unwrap()
        })
}

#[derive(Debug, Clone)]
struct Case {
    camera: CameraFile,
    rgb: ImageFile,
    depth: ImageFile,
    gt: Option<Vec<u8>>,
    /// Files `open` must ignore: a non-canonical name and a writer's temporary file.
    strays: bool,
}

fn case() -> impl Strategy<Value = Case> {
    camera_file().prop_flat_map(|camera| {
        let (w, h) = camera.size();
        (
            Just(camera),
            image_file(0, w, h),
            image_file(1, w, h),
            prop_oneof![
                2 => Just(None),
                2 => valid_gt().prop_map(Some),
                1 => common::file_bytes(common::GT_KEYS).prop_map(Some),
            ],
            any::<bool>(),
        )
            .prop_map(|(camera, rgb, depth, gt, strays)| Case {
                camera,
                rgb,
                depth,
                gt,
                strays,
            })
    })
}

const FILES: [&str; 6] = [
    "camera.json",
    "rgb/000000.png",
    "depth/000000.png",
    "gt/000000.json",
    "rgb/0000001.png",
    "rgb/000002.png.tmp",
];

fn put(dir: &Path, name: &str, bytes: Option<&[u8]>) {
    let path = dir.join(name);
    match bytes {
        Some(b) => fs::write(&path, b).unwrap(),
        None => match fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => panic!("{}: {e}", path.display()),
        },
    }
}

thread_local! {
    // One directory per test thread, rewritten by every case: creating and removing a
    // directory tree per case would cost more than the case itself.
    static DIR: RefCell<Option<tempfile::TempDir>> = const { RefCell::new(None) };
}

/// Under `$TMPDIR` when set, else in RAM (`/dev/shm`) where there is one: on a disk mounted
/// with `discard` every rewritten file costs milliseconds of waiting.
fn scratch_dir() -> tempfile::TempDir {
    let shm = Path::new("/dev/shm");
    if std::env::var_os("TMPDIR").is_none()
        && shm.is_dir()
        && let Ok(t) = tempfile::tempdir_in(shm)
    {
        return t;
    }
    tempfile::tempdir().unwrap()
}

fn with_dir<T>(f: impl FnOnce(&Path) -> T) -> T {
    DIR.with(|d| {
        let mut d = d.borrow_mut();
        let dir = d.get_or_insert_with(|| {
            let t = scratch_dir();
            for sub in ["rgb", "depth", "gt"] {
                fs::create_dir(t.path().join(sub)).unwrap();
            }
            t
        });
        f(dir.path())
    })
}

/// The bytes written as `camera.json`, the RGB and the depth image (`None`: no such file).
type Written = (Option<Vec<u8>>, Option<Vec<u8>>, Option<Vec<u8>>);

fn write_case(dir: &Path, c: &Case) -> Written {
    let camera = c.camera.bytes();
    let rgb = c.rgb.bytes();
    let depth = c.depth.bytes();
    let stray = c.strays.then_some(&b"not a frame"[..]);
    let files = [
        camera.as_deref(),
        rgb.as_deref(),
        depth.as_deref(),
        c.gt.as_deref(),
        stray,
        stray,
    ];
    for (name, bytes) in FILES.iter().zip(files) {
        put(dir, name, bytes);
    }
    (camera, rgb, depth)
}

/// Intrinsics `open` may accept: the rules of `camera.json` in the crate docs.
/// The plausibility rules are `CameraIntrinsics::validate`'s (tested on their own in
/// shared_types); what this harness checks is that the reader applies them and never panics.
fn acceptable(k: &CameraIntrinsics) -> bool {
    k.validate().is_ok()
}

fn check_case(dir: &Path, c: &Case) -> Result<(), TestCaseError> {
    let (camera, rgb, depth) = write_case(dir, c);
    let opened = FrameDir::open(dir);

    // open: camera.json first, then the listing of rgb/, then the depth images.
    let parsed = camera
        .as_deref()
        .map(serde_json::from_slice::<CameraIntrinsics>);
    let frames = match (&opened, &parsed) {
        (Ok(f), Some(Ok(k))) => {
            prop_assert!(acceptable(k), "accepted {:?}", k);
            prop_assert_eq!(f.intrinsics(), k);
            prop_assert!(rgb.is_some() && depth.is_some());
            prop_assert_eq!(f.indices(), &[0][..]);
            prop_assert_eq!(f.len(), 1);
            f
        }
        (Err(FrameDirError::Io { .. }), None) => return Ok(()),
        (Err(FrameDirError::Json { .. }), Some(Err(_))) => return Ok(()),
        (Err(FrameDirError::InvalidIntrinsics { .. }), Some(Ok(k))) => {
            prop_assert!(!acceptable(k));
            return Ok(());
        }
        (Err(FrameDirError::Empty { .. }), Some(Ok(k))) => {
            prop_assert!(acceptable(k) && rgb.is_none());
            return Ok(());
        }
        (Err(FrameDirError::MissingDepth { index, .. }), Some(Ok(k))) => {
            prop_assert!(acceptable(k) && rgb.is_some() && depth.is_none());
            prop_assert_eq!(*index, 0);
            return Ok(());
        }
        (r, p) => {
            return Err(TestCaseError::fail(format!(
                "open gave {r:?} for camera.json {p:?}"
            )));
        }
    };

    let k = *frames.intrinsics();
    let pixels = k.width as usize * k.height as usize;
    let read = frames.read(0);
    if let Ok((image, gt)) = &read {
        prop_assert_eq!((image.width, image.height), (k.width, k.height));
        prop_assert_eq!(image.rgb.len(), pixels * 3);
        prop_assert_eq!(image.depth.len(), pixels);
        let expected_gt =
            c.gt.as_deref()
                .map(|b| serde_json::from_slice::<GroundTruth>(b).unwrap());
        prop_assert_eq!(gt, &expected_gt);
    }
    // Untouched files: right ones read, wrong ones are refused for what is wrong with them.
    let right = |f: &ImageFile, color| f.intact() == Some((color, k.width, k.height));
    let rgb_ok = right(&c.rgb, ExtendedColorType::Rgb8);
    let depth_ok = right(&c.depth, ExtendedColorType::L16);
    let gt_ok =
        c.gt.as_deref()
            .is_none_or(|b| serde_json::from_slice::<GroundTruth>(b).is_ok());
    if rgb_ok && depth_ok {
        prop_assert_eq!(read.is_ok(), gt_ok, "{:?}", read);
    }
    if let Some((color, w, h)) = c.rgb.intact()
        && !rgb_ok
    {
        match &read {
            Err(FrameDirError::SizeMismatch { .. }) => prop_assert!((w, h) != (k.width, k.height)),
            Err(FrameDirError::WrongPixelFormat { .. }) => {
                prop_assert!(color != ExtendedColorType::Rgb8)
            }
            r => prop_assert!(false, "wrong rgb image read as {:?}", r),
        }
    }
    if let Some((color, w, h)) = c.depth.intact()
        && rgb_ok
        && !depth_ok
    {
        match &read {
            Err(FrameDirError::SizeMismatch { .. }) => prop_assert!((w, h) != (k.width, k.height)),
            Err(FrameDirError::WrongPixelFormat { .. }) => {
                prop_assert!(color != ExtendedColorType::L16)
            }
            r => prop_assert!(false, "wrong depth image read as {:?}", r),
        }
    }
    if let Err(e) = &read {
        prop_assert!(!e.to_string().is_empty());
    }
    Ok(())
}

proptest! {
    #![proptest_config(common::config(2_000))]

    #[test]
    fn frame_directories_open_and_read_or_fail_cleanly(c in case()) {
        with_dir(|dir| check_case(dir, &c))?;
    }

    /// `camera.json` and the PNG headers agree on a size far beyond memory: the reader must
    /// refuse it, not abort trying to allocate it.
    #[test]
    fn huge_declared_images_are_refused(
        width in prop::sample::select(vec![1u32 << 14, 1 << 16, 1 << 20, (1 << 31) - 1]),
        height in prop::sample::select(vec![1u32 << 14, 1 << 16, 1 << 20, (1 << 31) - 1]),
        seed in any::<u64>(),
    ) {
        let c = Case {
            camera: CameraFile::Intrinsics(common::plausible(width, height)),
            rgb: ImageFile::Png { color: 0, width: 2, height: 2, seed, edits: vec![PngEdit::IhdrSize(width, height)] },
            depth: ImageFile::Png { color: 1, width: 2, height: 2, seed, edits: vec![PngEdit::IhdrSize(width, height)] },
            gt: None,
            strays: false,
        };
        with_dir(|dir| -> Result<(), TestCaseError> {
            write_case(dir, &c);
            // Sizes past 32768 are refused with the intrinsics; the others at the read.
            match FrameDir::open(dir) {
                Ok(frames) => {
                    prop_assert!(width <= 1 << 15 && height <= 1 << 15);
                    prop_assert!(frames.read(0).is_err());
                }
                Err(e) => prop_assert!(width > 1 << 15 || height > 1 << 15, "{e}"),
            }
            Ok(())
        })?;
    }
}
