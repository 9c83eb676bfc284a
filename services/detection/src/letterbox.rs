//! Letterbox geometry: the source frame scaled to fit the input tensor keeping its aspect,
//! centred, the rest padded; and the way back from tensor pixels to source pixels.
//!
//! Two conventions meet here. The tensor side (the model contract, and YOLO/torchvision heads)
//! puts pixel `i` on `[i, i + 1)`, so the tensor spans `[0, W]`. The source side is the ground
//! truth's and the point-cloud stage's: pixel centres at integers, so pixel `i` spans
//! `[i - 0.5, i + 0.5]` and a `W`-wide frame `[-0.5, W - 0.5]`. Hence the half pixel in
//! [`Letterbox::to_source`].

/// Pad value of the letterbox border, as YOLO-family training uses (grey 114).
pub const PAD_VALUE_U8: u8 = 114;

/// Where the source frame lies inside the input tensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    pub source_px: [u32; 2],
    pub input_px: [u32; 2],
    /// Size of the scaled frame inside the tensor, `[w, h]`.
    pub content_px: [u32; 2],
    /// Left and top padding, tensor pixels.
    pub pad_px: [u32; 2],
    /// Tensor pixels per source pixel, per axis (equal up to the rounding of `content_px`).
    pub scale: [f32; 2],
}

impl Letterbox {
    /// The largest aspect-keeping fit of `source_px` (`[w, h]`) into `input_px`, centred
    /// (odd padding puts the extra pixel right/bottom).
    pub fn fit(source_px: [u32; 2], input_px: [u32; 2]) -> Self {
        let [sw, sh] = source_px.map(|v| v.max(1) as f64);
        let [iw, ih] = input_px.map(f64::from);
        let s = (iw / sw).min(ih / sh);
        let content_px = [
            ((sw * s).round() as u32).clamp(1, input_px[0]),
            ((sh * s).round() as u32).clamp(1, input_px[1]),
        ];
        let pad_px = [
            (input_px[0] - content_px[0]) / 2,
            (input_px[1] - content_px[1]) / 2,
        ];
        let scale = [
            content_px[0] as f32 / source_px[0].max(1) as f32,
            content_px[1] as f32 / source_px[1].max(1) as f32,
        ];
        Self {
            source_px,
            input_px,
            content_px,
            pad_px,
            scale,
        }
    }

    /// A box `[x0, y0, x1, y1]` in tensor pixels (edges, `[0, W]`) to source pixels (centres
    /// at integers), clipped to the frame `[-0.5, W - 0.5]`.
    pub fn to_source(&self, b: [f32; 4]) -> [f32; 4] {
        let [sw, sh] = self.source_px.map(|v| v as f32);
        let x = |v: f32| ((v - self.pad_px[0] as f32) / self.scale[0] - 0.5).clamp(-0.5, sw - 0.5);
        let y = |v: f32| ((v - self.pad_px[1] as f32) / self.scale[1] - 0.5).clamp(-0.5, sh - 0.5);
        [x(b[0]), y(b[1]), x(b[2]), y(b[3])]
    }

    /// A box in source pixels to tensor pixels (the inverse of [`Self::to_source`] inside the frame).
    pub fn to_input(&self, b: [f32; 4]) -> [f32; 4] {
        let x = |v: f32| (v + 0.5) * self.scale[0] + self.pad_px[0] as f32;
        let y = |v: f32| (v + 0.5) * self.scale[1] + self.pad_px[1] as f32;
        [x(b[0]), y(b[1]), x(b[2]), y(b[3])]
    }

    /// `Some(k)` when the source is exactly `k` times the content on both axes (640x480 into
    /// 320x240: `k = 2`), so a k×k box filter resamples it without interpolation.
    pub fn integer_factor(&self) -> Option<u32> {
        let [sw, sh] = self.source_px;
        let [cw, ch] = self.content_px;
        let k = sw / cw;
        (k >= 1 && sw == k * cw && sh == k * ch).then_some(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vga_into_qvga_is_exact_half_without_pad() {
        let lb = Letterbox::fit([640, 480], [320, 240]);
        assert_eq!(lb.content_px, [320, 240]);
        assert_eq!(lb.pad_px, [0, 0]);
        assert_eq!(lb.scale, [0.5, 0.5]);
        assert_eq!(lb.integer_factor(), Some(2));
        // Tensor edge 10 is source edge 20, i.e. -0.5 + 20 in centre coordinates.
        assert_eq!(
            lb.to_source([10.0, 20.0, 30.0, 40.0]),
            [19.5, 39.5, 59.5, 79.5]
        );
        // The whole tensor is the whole frame, pixel centres 0..=639 with half a pixel around.
        assert_eq!(
            lb.to_source([0.0, 0.0, 320.0, 240.0]),
            [-0.5, -0.5, 639.5, 479.5]
        );
    }

    #[test]
    fn wide_source_pads_top_and_bottom() {
        // 1280x720 into 640x640: scale 0.5, content 640x360, 140 px of pad above and below.
        let lb = Letterbox::fit([1280, 720], [640, 640]);
        assert_eq!(lb.content_px, [640, 360]);
        assert_eq!(lb.pad_px, [0, 140]);
        let b = [100.0, 200.0, 300.0, 400.0];
        let back = lb.to_source(lb.to_input(b));
        for (a, e) in back.iter().zip(b) {
            assert!((a - e).abs() < 1e-3, "{back:?}");
        }
    }

    #[test]
    fn to_source_clips_to_the_frame() {
        let lb = Letterbox::fit([640, 480], [640, 640]);
        assert_eq!(lb.pad_px, [0, 80]);
        // A box reaching into the padding is clipped at the frame edges.
        assert_eq!(
            lb.to_source([-5.0, 10.0, 700.0, 630.0]),
            [-0.5, -0.5, 639.5, 479.5]
        );
    }

    #[test]
    fn identity_when_sizes_match() {
        let lb = Letterbox::fit([640, 480], [640, 480]);
        assert_eq!(lb.integer_factor(), Some(1));
        assert_eq!(lb.pad_px, [0, 0]);
    }
}
