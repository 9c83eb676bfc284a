//! Contact sheets: rendered frames side by side with their depth, ground truth drawn on top,
//! so that a person can check scenes at a glance.

use nalgebra::Vector3;

use crate::scene::SimFrame;

/// An RGB8 canvas.
pub struct Sheet {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// Lays out each frame as a tile pair (colour with ground truth | colourised depth), downscaled
/// by `downscale`, `columns` pairs per row.
pub fn contact_sheet(frames: &[SimFrame], columns: usize, downscale: u32) -> Sheet {
    let columns = columns.max(1);
    let Some(first) = frames.first() else {
        return Sheet {
            width: 0,
            height: 0,
            rgb: Vec::new(),
        };
    };
    let (tw, th) = (
        first.image.width / downscale,
        first.image.height / downscale,
    );
    let gap = 4;
    let rows = frames.len().div_ceil(columns) as u32;
    let width = columns as u32 * (2 * tw + 3 * gap);
    let height = rows * (th + gap) + gap;
    let mut sheet = Sheet {
        width,
        height,
        rgb: vec![255; (width * height * 3) as usize],
    };
    for (i, f) in frames.iter().enumerate() {
        let (col, row) = ((i % columns) as u32, (i / columns) as u32);
        let x0 = col * (2 * tw + 3 * gap) + gap;
        let y0 = row * (th + gap) + gap;
        let annotated = annotate(f);
        blit_downscaled(&mut sheet, x0, y0, &annotated, f.image.width, downscale);
        let depth_rgb = colourise_depth(&f.image.depth, f.intrinsics.depth_scale_m);
        blit_downscaled(
            &mut sheet,
            x0 + tw + gap,
            y0,
            &depth_rgb,
            f.image.width,
            downscale,
        );
    }
    sheet
}

/// The colour image with the ground-truth box (green), grip centre (red) and chuck axis
/// (yellow, 8 cm long) drawn in.
pub fn annotate(f: &SimFrame) -> Vec<u8> {
    let mut img = f.image.rgb.clone();
    let (w, h) = (f.image.width as i64, f.image.height as i64);
    let Some(d) = &f.truth.drill else { return img };
    let mut put = |x: i64, y: i64, c: [u8; 3]| {
        if x >= 0 && y >= 0 && x < w && y < h {
            let i = 3 * (y * w + x) as usize;
            img[i..i + 3].copy_from_slice(&c);
        }
    };
    let [x0, y0, x1, y1] = d.bbox_xyxy.map(|v| v.round() as i64);
    for x in x0..=x1 {
        for t in 0..2 {
            put(x, y0 + t, [0, 220, 0]);
            put(x, y1 - t, [0, 220, 0]);
        }
    }
    for y in y0..=y1 {
        for t in 0..2 {
            put(x0 + t, y, [0, 220, 0]);
            put(x1 - t, y, [0, 220, 0]);
        }
    }
    let k = &f.intrinsics;
    let Some(grasp) = &d.grasp else {
        return img;
    };
    let g = Vector3::from(grasp.position_m);
    let tip = g + Vector3::from(grasp.chuck_axis) * 0.08;
    if let (Some(a), Some(b)) = (k.project(g.into()), k.project(tip.into())) {
        let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()) as i64).max(1);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                put(x.round() as i64 + dx, y.round() as i64 + dy, [255, 230, 0]);
            }
        }
        for dy in -3..=3 {
            for dx in -3..=3 {
                put(
                    a[0].round() as i64 + dx,
                    a[1].round() as i64 + dy,
                    [230, 0, 0],
                );
            }
        }
    }
    img
}

/// Near = warm, far = cool, over 0.3..3 m; no return = black.
pub fn colourise_depth(depth: &[u16], depth_scale_m: f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(depth.len() * 3);
    for &d in depth {
        if d == 0 {
            out.extend_from_slice(&[0, 0, 0]);
            continue;
        }
        let z = d as f64 * depth_scale_m;
        let t = ((z - 0.3) / 2.7).clamp(0.0, 1.0);
        out.extend_from_slice(&[
            (255.0 * (1.0 - t)) as u8,
            (255.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8,
            (255.0 * t) as u8,
        ]);
    }
    out
}

fn blit_downscaled(sheet: &mut Sheet, x0: u32, y0: u32, src: &[u8], src_w: u32, s: u32) {
    let src_h = src.len() as u32 / 3 / src_w;
    for y in 0..src_h / s {
        for x in 0..src_w / s {
            let si = 3 * ((y * s) * src_w + x * s) as usize;
            let di = 3 * ((y0 + y) * sheet.width + x0 + x) as usize;
            sheet.rgb[di..di + 3].copy_from_slice(&src[si..si + 3]);
        }
    }
}
