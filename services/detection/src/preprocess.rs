//! RGB8 frame → float NCHW input tensor in one pass: resample into the letterbox, divide by
//! 255, write the three planes; no intermediate image. An exact integer down-scale (the
//! camera's 640x480 into the model's 320x240) averages k×k blocks, which is both faster and
//! less aliased than bilinear; any other scale is bilinear with pixel-centre alignment (as
//! OpenCV's `INTER_LINEAR` and PIL's resize use for training data).

use crate::frame::RgbView;
use crate::letterbox::{Letterbox, PAD_VALUE_U8};

/// One bilinear tap pair along an axis: byte/row offsets of the two neighbours and the weight
/// of the second.
#[derive(Debug, Clone, Copy, Default)]
struct Tap {
    i0: usize,
    i1: usize,
    w1: f32,
}

/// Reusable pre-processor; its tables depend only on the letterbox, so they are rebuilt only
/// when the frame size changes.
#[derive(Debug, Default)]
pub struct Preprocessor {
    letterbox: Option<Letterbox>,
    cols: Vec<Tap>,
    rows: Vec<Tap>,
}

impl Preprocessor {
    /// Writes `frame` into `tensor` (`3 × input_h × input_w` floats, planar R, G, B).
    ///
    /// # Panics
    /// If `tensor` has the wrong length or the frame does not match `letterbox.source_px`
    /// (callers check both once, outside the per-pixel loop).
    pub fn fill(&mut self, frame: &RgbView, letterbox: &Letterbox, tensor: &mut [f32]) {
        let [iw, ih] = letterbox.input_px.map(|v| v as usize);
        assert_eq!(tensor.len(), 3 * iw * ih, "tensor size");
        assert_eq!(
            [frame.width, frame.height],
            letterbox.source_px,
            "frame size"
        );
        if self.letterbox.as_ref() != Some(letterbox) {
            self.rebuild(letterbox);
        }
        let pad = f32::from(PAD_VALUE_U8) / 255.0;
        let plane = iw * ih;
        let (r, gb) = tensor.split_at_mut(plane);
        let (g, b) = gb.split_at_mut(plane);
        let [px, py] = letterbox.pad_px.map(|v| v as usize);
        let [cw, ch] = letterbox.content_px.map(|v| v as usize);
        let factor = letterbox.integer_factor();
        for y in 0..ih {
            let row = y * iw..(y + 1) * iw;
            let (r, g, b) = (&mut r[row.clone()], &mut g[row.clone()], &mut b[row]);
            if y < py || y >= py + ch {
                r.fill(pad);
                g.fill(pad);
                b.fill(pad);
                continue;
            }
            for plane in [&mut *r, &mut *g, &mut *b] {
                plane[..px].fill(pad);
                plane[px + cw..].fill(pad);
            }
            let (r, g, b) = (
                &mut r[px..px + cw],
                &mut g[px..px + cw],
                &mut b[px..px + cw],
            );
            let cy = y - py;
            match factor {
                Some(k) => box_row(frame, k as usize, cy, r, g, b),
                None => self.bilinear_row(frame, cy, r, g, b),
            }
        }
    }

    fn rebuild(&mut self, lb: &Letterbox) {
        let taps = |n_out: u32, n_in: u32, stride: usize| -> Vec<Tap> {
            let s = n_in as f32 / n_out as f32;
            (0..n_out)
                .map(|o| {
                    let x = ((o as f32 + 0.5) * s - 0.5).clamp(0.0, (n_in - 1) as f32);
                    let x0 = x.floor() as usize;
                    let x1 = (x0 + 1).min(n_in as usize - 1);
                    Tap {
                        i0: x0 * stride,
                        i1: x1 * stride,
                        w1: x - x0 as f32,
                    }
                })
                .collect()
        };
        self.cols = taps(lb.content_px[0], lb.source_px[0], 3);
        self.rows = taps(lb.content_px[1], lb.source_px[1], 1);
        self.letterbox = Some(*lb);
    }

    fn bilinear_row(
        &self,
        frame: &RgbView,
        cy: usize,
        r: &mut [f32],
        g: &mut [f32],
        b: &mut [f32],
    ) {
        let t = self.rows[cy];
        let (row0, row1) = (frame.row(t.i0), frame.row(t.i1));
        let (wy1, wy0) = (t.w1 / 255.0, (1.0 - t.w1) / 255.0);
        for (x, c) in self.cols.iter().enumerate() {
            let (wx1, wx0) = (c.w1, 1.0 - c.w1);
            let at = |ch: usize| {
                let top = wx0 * f32::from(row0[c.i0 + ch]) + wx1 * f32::from(row0[c.i1 + ch]);
                let bot = wx0 * f32::from(row1[c.i0 + ch]) + wx1 * f32::from(row1[c.i1 + ch]);
                wy0 * top + wy1 * bot
            };
            r[x] = at(0);
            g[x] = at(1);
            b[x] = at(2);
        }
    }
}

/// `LEVELS[v] = v / 255`: a table lookup is cheaper than the int-to-float conversion and
/// multiply it replaces, in the loop that is most of the pre-processing time.
static LEVELS: [f32; 256] = {
    let mut t = [0f32; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = i as f32 / 255.0;
        i += 1;
    }
    t
};

/// Content row `cy` as the mean of k×k source blocks (k = 1 is a plain copy), rounded to the
/// nearest u8 level first, as the training pipeline's `downscale2x` does, so the model sees
/// exactly the values it was trained on.
fn box_row(frame: &RgbView, k: usize, cy: usize, r: &mut [f32], g: &mut [f32], b: &mut [f32]) {
    if k == 2 {
        // The camera-to-model case, unrolled with a constant divisor.
        let (a, c) = (frame.row(2 * cy), frame.row(2 * cy + 1));
        let quads = a.chunks_exact(6).zip(c.chunks_exact(6));
        for ((((pa, pc), r), g), b) in quads.zip(r.iter_mut()).zip(g.iter_mut()).zip(b.iter_mut()) {
            let mean = |ch: usize| {
                let s = u32::from(pa[ch])
                    + u32::from(pa[ch + 3])
                    + u32::from(pc[ch])
                    + u32::from(pc[ch + 3]);
                LEVELS[((s + 2) >> 2) as u8 as usize]
            };
            *r = mean(0);
            *g = mean(1);
            *b = mean(2);
        }
        return;
    }
    let n = (k * k) as u32;
    let level = |sum: u32| LEVELS[((sum + n / 2) / n) as u8 as usize];
    let mut acc = [0u32; 3];
    for x in 0..r.len() {
        acc.fill(0);
        for dy in 0..k {
            let row = frame.row(k * cy + dy);
            for px in row[3 * k * x..3 * k * (x + 1)].chunks_exact(3) {
                acc[0] += u32::from(px[0]);
                acc[1] += u32::from(px[1]);
                acc[2] += u32::from(px[2]);
            }
        }
        r[x] = level(acc[0]);
        g[x] = level(acc[1]);
        b[x] = level(acc[2]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame_from(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> Vec<u8> {
        let mut v = Vec::new();
        for y in 0..h {
            for x in 0..w {
                v.extend(f(x, y));
            }
        }
        v
    }

    fn at(t: &[f32], iw: usize, ih: usize, c: usize, x: usize, y: usize) -> f32 {
        t[c * iw * ih + y * iw + x]
    }

    #[test]
    fn exact_half_averages_2x2_blocks() {
        let (w, h) = (8, 6);
        let data = frame_from(w, h, |x, y| [(10 * x) as u8, (10 * y) as u8, 200]);
        let lb = Letterbox::fit([w, h], [4, 3]);
        let mut t = vec![0.0; 3 * 4 * 3];
        Preprocessor::default().fill(&RgbView::packed(&data, w, h), &lb, &mut t);
        // Output (1, 2) averages source x 2..=3, y 4..=5.
        assert!((at(&t, 4, 3, 0, 1, 2) - 25.0 / 255.0).abs() < 1e-6);
        assert!((at(&t, 4, 3, 1, 1, 2) - 45.0 / 255.0).abs() < 1e-6);
        assert!((at(&t, 4, 3, 2, 1, 2) - 200.0 / 255.0).abs() < 1e-6);
    }

    #[test]
    fn box_filter_rounds_half_up_to_u8_levels_like_training() {
        // R rows [1, 2, 1, 1] and [1, 2, 1, 2]: blocks sum to 6 (1.5 → 2) and 5 (1.25 → 1).
        let r = [1u8, 2, 1, 1, 1, 2, 1, 2];
        let data: Vec<u8> = r.iter().flat_map(|&v| [v, 0, 0]).collect();
        let lb = Letterbox::fit([4, 2], [2, 1]);
        let mut t = vec![0.0; 6];
        Preprocessor::default().fill(&RgbView::packed(&data, 4, 2), &lb, &mut t);
        assert_eq!(t[0], 2.0 / 255.0);
        assert_eq!(t[1], 1.0 / 255.0);
    }

    #[test]
    fn general_integer_factor_and_stride() {
        // 9x6 at k = 3 into 3x2, rows padded to 32 bytes.
        let (w, h, stride) = (9u32, 6u32, 32usize);
        let mut data = vec![0u8; stride * h as usize];
        for y in 0..h as usize {
            for x in 0..w as usize {
                data[y * stride + 3 * x..][..3].copy_from_slice(&[(x + y) as u8, 0, 255]);
            }
        }
        let view = RgbView {
            data: &data,
            width: w,
            height: h,
            stride_bytes: stride,
            truth: Default::default(),
        };
        let lb = Letterbox::fit([w, h], [3, 2]);
        assert_eq!(lb.integer_factor(), Some(3));
        let mut t = vec![0.0; 18];
        Preprocessor::default().fill(&view, &lb, &mut t);
        // Block (2, 1): x 6..=8, y 3..=5, mean of x + y = 7 + 4 = 11.
        assert!((at(&t, 3, 2, 0, 2, 1) - 11.0 / 255.0).abs() < 1e-6);
        assert!((at(&t, 3, 2, 2, 2, 1) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn letterbox_pads_with_114_and_bilinear_is_exact_on_ramps() {
        // A horizontal ramp 4x2 into 8x8: content 8x4, rows 0..2 and 6..8 padded.
        let (w, h) = (4, 2);
        let data = frame_from(w, h, |x, _| [(40 * x) as u8, 0, 0]);
        let lb = Letterbox::fit([w, h], [8, 8]);
        assert_eq!((lb.content_px, lb.pad_px), ([8, 4], [0, 2]));
        let mut t = vec![0.0; 3 * 64];
        Preprocessor::default().fill(&RgbView::packed(&data, w, h), &lb, &mut t);
        let pad = 114.0 / 255.0;
        assert_eq!(at(&t, 8, 8, 0, 3, 0), pad);
        assert_eq!(at(&t, 8, 8, 1, 3, 7), pad);
        // Output x = 3 samples source x = (3.5) * 0.5 - 0.5 = 1.25 → 40 * 1.25 = 50.
        assert!((at(&t, 8, 8, 0, 3, 3) - 50.0 / 255.0).abs() < 1e-5);
        // Edges clamp: output x = 0 samples source x = -0.25 → 0.
        assert_eq!(at(&t, 8, 8, 0, 0, 3), 0.0);
    }
}
