use std::fmt;

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

use super::LAYOUT_VERSION;
use crate::CameraIntrinsics;

// SAFETY: `CameraIntrinsics` is `#[repr(C)]`, `Copy`, and holds only `u32` and `f64` (48 bytes,
// no padding, no pointers), so it means the same in every process that maps it.
unsafe impl ZeroCopySend for CameraIntrinsics {}

/// Largest image the frame services are specified for (the payload is sized per source, so a
/// VGA camera uses VGA-sized shared memory).
pub const MAX_WIDTH: u32 = 1280;
pub const MAX_HEIGHT: u32 = 720;

/// Payload alignment of the frame services; the depth plane starts on such a boundary.
pub const PAYLOAD_ALIGN: usize = 64;

/// How the pixels of one plane are encoded.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("graspline.PixelFormat.v1")]
pub struct PixelFormat(pub u32);

impl PixelFormat {
    /// 3 bytes per pixel, R G B, row-major from the top-left pixel.
    pub const RGB8: Self = Self(1);
    /// One native-endian `u16` per pixel in units of `depth_scale_m`, 0 = no return.
    pub const DEPTH16: Self = Self(2);

    pub fn name(self) -> &'static str {
        match self {
            Self::RGB8 => "rgb8",
            Self::DEPTH16 => "depth16",
            _ => "unknown",
        }
    }
}

impl fmt::Debug for PixelFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}({})", self.name(), self.0)
    }
}

/// Ground truth of a simulated frame, in the camera optical frame, carried in the frame's
/// header. Real cameras send `valid = 0`; nothing in the product path reads it (only the
/// oracle box source of the detector, which is refused for non-simulated sources, and the
/// grasp estimator's error report).
#[repr(C)]
#[derive(Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("graspline.FrameTruth.v2")]
pub struct FrameTruth {
    pub layout_version: u32,
    /// 1 when this frame came with ground truth.
    pub valid: u32,
    pub frame_id: u64,
    /// 1 when a drill is in view (its box is then meaningful, its grasp when `has_grasp`).
    pub has_drill: u32,
    /// 1 when a simulator produced it (exact); 0 for a recorded label (a frame directory's
    /// `gt/`). Oracle boxes are only taken from simulator truth.
    pub simulated: u32,
    /// Box of the visible part of the drill, `[x0, y0, x1, y1]`.
    pub bbox_xyxy_px: [f32; 4],
    pub grasp_position_m: [f64; 3],
    /// Unit vector from the motor body towards the chuck tip.
    pub chuck_axis: [f64; 3],
    /// Unit floor normal, pointing up; the floor is `n·p + floor_offset_m = 0`.
    pub floor_normal: [f64; 3],
    pub floor_offset_m: f64,
    /// 1 when `grasp_position_m` and `chuck_axis` are known; a recorded frame may be
    /// labelled with its drill's box only.
    pub has_grasp: u32,
    pub _reserved: u32,
}

impl FrameTruth {
    pub const NONE: Self = Self {
        layout_version: LAYOUT_VERSION,
        valid: 0,
        frame_id: 0,
        has_drill: 0,
        simulated: 0,
        bbox_xyxy_px: [0.0; 4],
        grasp_position_m: [0.0; 3],
        chuck_axis: [0.0; 3],
        floor_normal: [0.0; 3],
        floor_offset_m: 0.0,
        has_grasp: 0,
        _reserved: 0,
    };
}

impl fmt::Debug for FrameTruth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.valid == 0 {
            return f.write_str("FrameTruth(none)");
        }
        f.debug_struct("FrameTruth")
            .field("frame_id", &self.frame_id)
            .field("has_drill", &(self.has_drill != 0))
            .field("simulated", &(self.simulated != 0))
            .field("has_grasp", &(self.has_grasp != 0))
            .field("bbox_xyxy_px", &self.bbox_xyxy_px)
            .field("grasp_position_m", &self.grasp_position_m)
            .field("chuck_axis", &self.chuck_axis)
            .finish_non_exhaustive()
    }
}

/// Where the planes lie in a frame's `[u8]` payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLayout {
    pub rgb_offset_bytes: usize,
    pub rgb_len_bytes: usize,
    pub depth_offset_bytes: usize,
    pub depth_len_bytes: usize,
    /// The payload length to loan.
    pub total_bytes: usize,
}

impl FrameLayout {
    /// RGB8 first, then depth16 on the next [`PAYLOAD_ALIGN`] boundary.
    pub fn for_size(width: u32, height: u32) -> Self {
        let pixels = width as usize * height as usize;
        let rgb_len_bytes = pixels * 3;
        let depth_offset_bytes = rgb_len_bytes.div_ceil(PAYLOAD_ALIGN) * PAYLOAD_ALIGN;
        let depth_len_bytes = pixels * 2;
        Self {
            rgb_offset_bytes: 0,
            rgb_len_bytes,
            depth_offset_bytes,
            depth_len_bytes,
            total_bytes: depth_offset_bytes + depth_len_bytes,
        }
    }

    /// The payload length of the largest frame ([`MAX_WIDTH`] x [`MAX_HEIGHT`]).
    pub fn max() -> Self {
        Self::for_size(MAX_WIDTH, MAX_HEIGHT)
    }
}

/// Why a frame message cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// Written by a process with another message layout.
    LayoutVersion { found: u32, expected: u32 },
    /// A pixel format this build does not read.
    PixelFormat { rgb: u32, depth: u32 },
    /// Zero or larger than [`MAX_WIDTH`] x [`MAX_HEIGHT`], or not what the intrinsics say.
    Size { width: u32, height: u32 },
    /// The plane offsets or lengths do not fit the payload or the image size.
    Planes { payload_bytes: usize },
    /// The depth plane is not 2-byte aligned in this process's mapping.
    Misaligned,
    /// The intrinsics cannot describe this image (see [`CameraIntrinsics::validate`]).
    Intrinsics(crate::IntrinsicsError),
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LayoutVersion { found, expected } => write!(
                f,
                "frame message layout version {found}, this build reads {expected}"
            ),
            Self::PixelFormat { rgb, depth } => {
                write!(f, "unsupported pixel formats rgb={rgb} depth={depth}")
            }
            Self::Size { width, height } => write!(
                f,
                "frame size {width}x{height} is outside 1..={MAX_WIDTH}x1..={MAX_HEIGHT}"
            ),
            Self::Planes { payload_bytes } => write!(
                f,
                "plane offsets/lengths do not fit a {payload_bytes}-byte payload"
            ),
            Self::Misaligned => f.write_str("depth plane is not 2-byte aligned"),
            Self::Intrinsics(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for FrameError {}

/// The user header of a frame sample; the planes follow in the sample's `[u8]` payload as
/// [`FrameLayout`] describes (the offsets are repeated here so that a reader need not
/// recompute them).
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
#[type_name("graspline.RgbdFrame.v2")]
pub struct RgbdFrame {
    pub layout_version: u32,
    pub rgb_format: PixelFormat,
    pub depth_format: PixelFormat,
    pub _reserved: u32,
    /// Assigned by `camera-ingest`, +1 per frame it publishes, growing across its restarts
    /// (`epoch << 30 | seq`, see `graspline_transport::FrameIds`).
    pub frame_id: u64,
    /// The driver's own sequence number of this frame.
    pub source_seq: u64,
    /// When the camera exposed the frame (`CLOCK_MONOTONIC`).
    pub capture_time_ns: u64,
    /// When the writer handed it to iceoryx2 (just before `send`).
    pub publish_time_ns: u64,
    /// Width, height, focal lengths, principal point and `depth_scale_m`.
    pub intrinsics: CameraIntrinsics,
    pub rgb_offset_bytes: u64,
    pub rgb_len_bytes: u64,
    pub depth_offset_bytes: u64,
    pub depth_len_bytes: u64,
    /// Simulated sources only; `valid = 0` otherwise.
    pub truth: FrameTruth,
}

impl RgbdFrame {
    /// A header for a frame of these intrinsics with ids and stamps zeroed.
    pub fn new(intrinsics: CameraIntrinsics) -> Self {
        let layout = FrameLayout::for_size(intrinsics.width, intrinsics.height);
        Self {
            layout_version: LAYOUT_VERSION,
            rgb_format: PixelFormat::RGB8,
            depth_format: PixelFormat::DEPTH16,
            _reserved: 0,
            frame_id: 0,
            source_seq: 0,
            capture_time_ns: 0,
            publish_time_ns: 0,
            intrinsics,
            rgb_offset_bytes: layout.rgb_offset_bytes as u64,
            rgb_len_bytes: layout.rgb_len_bytes as u64,
            depth_offset_bytes: layout.depth_offset_bytes as u64,
            depth_len_bytes: layout.depth_len_bytes as u64,
            truth: FrameTruth::NONE,
        }
    }

    pub fn width(&self) -> u32 {
        self.intrinsics.width
    }

    pub fn height(&self) -> u32 {
        self.intrinsics.height
    }

    /// Checks the header against the payload it came with. Cheap: no pixel is read.
    pub fn validate(&self, payload_bytes: usize) -> Result<FrameLayout, FrameError> {
        if self.layout_version != LAYOUT_VERSION {
            return Err(FrameError::LayoutVersion {
                found: self.layout_version,
                expected: LAYOUT_VERSION,
            });
        }
        if self.rgb_format != PixelFormat::RGB8 || self.depth_format != PixelFormat::DEPTH16 {
            return Err(FrameError::PixelFormat {
                rgb: self.rgb_format.0,
                depth: self.depth_format.0,
            });
        }
        let (w, h) = (self.width(), self.height());
        if w == 0 || h == 0 || w > MAX_WIDTH || h > MAX_HEIGHT {
            return Err(FrameError::Size {
                width: w,
                height: h,
            });
        }
        self.intrinsics.validate().map_err(FrameError::Intrinsics)?;
        let pixels = w as usize * h as usize;
        let rgb = (self.rgb_offset_bytes as usize, self.rgb_len_bytes as usize);
        let depth = (
            self.depth_offset_bytes as usize,
            self.depth_len_bytes as usize,
        );
        let fits =
            |(off, len): (usize, usize)| off.checked_add(len).is_some_and(|e| e <= payload_bytes);
        // Only evaluated once both planes fit, so the ends cannot overflow.
        let disjoint = || rgb.0 + rgb.1 <= depth.0 || depth.0 + depth.1 <= rgb.0;
        if rgb.1 != pixels * 3 || depth.1 != pixels * 2 || !fits(rgb) || !fits(depth) || !disjoint()
        {
            return Err(FrameError::Planes { payload_bytes });
        }
        Ok(FrameLayout {
            rgb_offset_bytes: rgb.0,
            rgb_len_bytes: rgb.1,
            depth_offset_bytes: depth.0,
            depth_len_bytes: depth.1,
            total_bytes: payload_bytes,
        })
    }

    /// The RGB8 plane of `payload` (validated first).
    pub fn rgb<'a>(&self, payload: &'a [u8]) -> Result<&'a [u8], FrameError> {
        let l = self.validate(payload.len())?;
        Ok(&payload[l.rgb_offset_bytes..l.rgb_offset_bytes + l.rgb_len_bytes])
    }

    /// The depth16 plane of `payload` (validated first), read in place.
    pub fn depth<'a>(&self, payload: &'a [u8]) -> Result<&'a [u16], FrameError> {
        let l = self.validate(payload.len())?;
        let bytes = &payload[l.depth_offset_bytes..l.depth_offset_bytes + l.depth_len_bytes];
        // SAFETY: every bit pattern is a valid u16; alignment and length are checked by
        // `align_to`, which leaves a non-empty prefix or suffix when they are wrong.
        let (prefix, depth, suffix) = unsafe { bytes.align_to::<u16>() };
        if !prefix.is_empty() || !suffix.is_empty() {
            return Err(FrameError::Misaligned);
        }
        Ok(depth)
    }
}

impl Default for RgbdFrame {
    /// A header for the default VGA camera (iceoryx2 initializes loaned headers with it; the
    /// writer then stores the real one).
    fn default() -> Self {
        Self::new(CameraIntrinsics::default())
    }
}

impl fmt::Debug for RgbdFrame {
    // The planes live in the payload; the header alone is small, but say so explicitly.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RgbdFrame")
            .field("layout_version", &self.layout_version)
            .field("frame_id", &self.frame_id)
            .field("source_seq", &self.source_seq)
            .field("capture_time_ns", &self.capture_time_ns)
            .field("size", &format_args!("{}x{}", self.width(), self.height()))
            .field("rgb_format", &self.rgb_format)
            .field("depth_format", &self.depth_format)
            .field("depth_scale_m", &self.intrinsics.depth_scale_m)
            .field("truth", &self.truth)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vga_layout_is_aligned_and_validates() {
        let k = CameraIntrinsics::default();
        let l = FrameLayout::for_size(k.width, k.height);
        assert_eq!(l.rgb_len_bytes, 921_600);
        assert_eq!(l.depth_offset_bytes % PAYLOAD_ALIGN, 0);
        assert_eq!(l.total_bytes, 921_600 + 614_400);
        let h = RgbdFrame::new(k);
        assert_eq!(h.validate(l.total_bytes).unwrap(), l);
        assert!(matches!(
            h.validate(l.total_bytes - 1),
            Err(FrameError::Planes { .. })
        ));
        let mut bad = h;
        bad.layout_version = 99;
        assert!(matches!(
            bad.validate(l.total_bytes),
            Err(FrameError::LayoutVersion { .. })
        ));
        bad = h;
        bad.intrinsics.width = 4000;
        assert!(matches!(
            bad.validate(l.total_bytes),
            Err(FrameError::Size { .. })
        ));
        assert!(FrameLayout::max().total_bytes > 4_600_000);
    }

    #[test]
    fn overflowing_plane_offsets_are_refused() {
        // Found by tests/fuzz_frame_header.rs: offsets near u64::MAX made the overlap check
        // overflow (a panic in debug builds) before the fit check refused them.
        let k = CameraIntrinsics {
            width: 4,
            height: 3,
            fx: 4.0,
            fy: 4.0,
            cx: 1.5,
            cy: 1.0,
            ..CameraIntrinsics::default()
        };
        let l = FrameLayout::for_size(4, 3);
        for (rgb, depth) in [
            (u64::MAX, l.depth_offset_bytes as u64),
            (0, u64::MAX),
            (u64::MAX - 1, u64::MAX - 40),
        ] {
            let mut h = RgbdFrame::new(k);
            h.rgb_offset_bytes = rgb;
            h.depth_offset_bytes = depth;
            assert!(matches!(
                h.validate(l.total_bytes),
                Err(FrameError::Planes { .. })
            ));
        }
    }

    #[test]
    fn layout_is_pinned() {
        // The driver protocol (deploy/README.md) documents these sizes and offsets.
        assert_eq!(std::mem::size_of::<FrameTruth>(), 128);
        assert_eq!(std::mem::size_of::<RgbdFrame>(), 256);
        assert_eq!(std::mem::offset_of!(RgbdFrame, capture_time_ns), 32);
        assert_eq!(std::mem::offset_of!(RgbdFrame, intrinsics), 48);
        assert_eq!(std::mem::offset_of!(RgbdFrame, rgb_offset_bytes), 96);
        assert_eq!(std::mem::offset_of!(RgbdFrame, truth), 128);
    }

    #[test]
    fn planes_read_in_place() {
        let k = CameraIntrinsics {
            width: 4,
            height: 2,
            fx: 4.0,
            fy: 4.0,
            cx: 1.5,
            cy: 0.5,
            ..CameraIntrinsics::default()
        };
        let h = RgbdFrame::new(k);
        let l = FrameLayout::for_size(4, 2);
        // A u16-aligned buffer, as iceoryx2's 64-byte payload alignment gives.
        let mut storage = vec![0u16; l.total_bytes / 2];
        let bytes: &mut [u8] =
            unsafe { std::slice::from_raw_parts_mut(storage.as_mut_ptr().cast(), l.total_bytes) };
        bytes[0] = 7;
        bytes[l.depth_offset_bytes..l.depth_offset_bytes + 2]
            .copy_from_slice(&600u16.to_ne_bytes());
        assert_eq!(h.rgb(bytes).unwrap()[0], 7);
        assert_eq!(h.depth(bytes).unwrap()[0], 600);
        assert_eq!(h.depth(bytes).unwrap().len(), 8);
        let dbg = format!("{h:?}");
        assert!(dbg.contains("4x2") && dbg.len() < 400, "{dbg}");
    }
}
