//! From depth pixels to camera-frame points: input checks, box clipping, strided sampling.

use nalgebra::Vector3;
use shared_types::CameraIntrinsics;

use crate::{DepthImage, EstimateError, PixelBox};

/// Integer pixel rectangle `[u0, u1) x [v0, v1)`, inside the image and non-empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PixelRect {
    pub u0: usize,
    pub v0: usize,
    pub u1: usize,
    pub v1: usize,
}

impl PixelRect {
    pub fn width(&self) -> usize {
        self.u1 - self.u0
    }
    pub fn height(&self) -> usize {
        self.v1 - self.v0
    }
    pub fn area(&self) -> usize {
        self.width() * self.height()
    }
}

/// Rejects intrinsics that cannot deproject and a depth slice of the wrong length.
pub(crate) fn validate(depth: &DepthImage) -> Result<(), EstimateError> {
    let k = depth.intrinsics;
    let bad = |what| Err(EstimateError::InvalidIntrinsics { what });
    if k.width == 0 || k.height == 0 {
        return bad("zero image size");
    }
    if !(k.fx.is_finite() && k.fy.is_finite() && k.fx > 0.0 && k.fy > 0.0) {
        return bad("focal length not positive and finite");
    }
    if !(k.cx.is_finite() && k.cy.is_finite()) {
        return bad("principal point not finite");
    }
    if !(k.depth_scale_m.is_finite() && k.depth_scale_m > 0.0) {
        return bad("depth scale not positive and finite");
    }
    let expected = k.pixel_count();
    if depth.depth.len() != expected {
        return Err(EstimateError::DepthSizeMismatch {
            found: depth.depth.len(),
            expected,
        });
    }
    Ok(())
}

/// Clips an xyxy box to the image. A pixel belongs to the box when its centre does.
pub(crate) fn clip_box(b: &PixelBox, k: &CameraIntrinsics) -> Result<PixelRect, EstimateError> {
    let finite = [b.x0, b.y0, b.x1, b.y1].iter().all(|c| c.is_finite());
    if !finite || b.x1 <= b.x0 || b.y1 <= b.y0 {
        return Err(EstimateError::EmptyBox);
    }
    let outside = || EstimateError::BoxOutsideImage {
        x0: b.x0,
        y0: b.y0,
        x1: b.x1,
        y1: b.y1,
        width: k.width,
        height: k.height,
    };
    // Work in f64 so huge coordinates cannot overflow the integer casts.
    let lo = |c: f32| (c as f64).ceil().max(0.0);
    let hi = |c: f32, n: u32| ((c as f64).floor() + 1.0).min(n as f64);
    let (u0, u1) = (lo(b.x0), hi(b.x1, k.width));
    let (v0, v1) = (lo(b.y0), hi(b.y1, k.height));
    if u1 <= u0 || v1 <= v0 {
        return Err(outside());
    }
    Ok(PixelRect {
        u0: u0 as usize,
        v0: v0 as usize,
        u1: u1 as usize,
        v1: v1 as usize,
    })
}

/// Pixel stride so that a rectangle of `area` pixels yields about `target` samples.
///
/// The step is 4x in samples where the stride goes from 1 to 2 (a box of 10,001 pixels
/// gets a quarter of the samples of one of 10,000), so the box-shift check
/// (`stability.rs`) caps many poses whose box lies near that area. Strides of n by n - 1
/// (2x steps) were tried: on the held-out random set 4,772 -> 4,797 posed and 4,350 ->
/// 4,436 at confidence >= 0.5, but 12 -> 16 of them more than 5 cm or 20 deg off (the caps
/// the step caused had also held back wrong poses), so the square grid stays until a check
/// of its own catches those.
pub(crate) fn stride_for(area: usize, target: usize) -> usize {
    if target == 0 || area <= target {
        return 1;
    }
    ((area as f64 / target as f64).sqrt().ceil() as usize).max(1)
}

/// Precomputed deprojection for one intrinsics.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Deprojector {
    inv_fx: f32,
    inv_fy: f32,
    cx: f32,
    cy: f32,
    scale: f32,
}

impl Deprojector {
    pub fn new(k: &CameraIntrinsics) -> Self {
        Self {
            inv_fx: (1.0 / k.fx) as f32,
            inv_fy: (1.0 / k.fy) as f32,
            cx: k.cx as f32,
            cy: k.cy as f32,
            scale: k.depth_scale_m as f32,
        }
    }

    /// The camera-frame point of pixel (u, v) with raw depth `raw` (> 0).
    #[inline]
    pub fn point(&self, u: usize, v: usize, raw: u16) -> Vector3<f32> {
        let z = raw as f32 * self.scale;
        Vector3::new(
            (u as f32 - self.cx) * z * self.inv_fx,
            (v as f32 - self.cy) * z * self.inv_fy,
            z,
        )
    }
}

/// Calls `f(u, v, point)` for every valid pixel of `rect` on a `stride` grid.
pub(crate) fn for_each_point(
    depth: &DepthImage,
    rect: &PixelRect,
    stride: usize,
    mut f: impl FnMut(usize, usize, Vector3<f32>),
) {
    let dp = Deprojector::new(depth.intrinsics);
    let w = depth.intrinsics.width as usize;
    // Start half a stride in so a strided grid samples the box symmetrically.
    let off_u = (rect.width() % stride) / 2;
    let off_v = (rect.height() % stride) / 2;
    for v in (rect.v0 + off_v..rect.v1).step_by(stride) {
        let row = &depth.depth[v * w..(v + 1) * w];
        for u in (rect.u0 + off_u..rect.u1).step_by(stride) {
            let raw = row[u];
            if raw != 0 {
                f(u, v, dp.point(u, v, raw));
            }
        }
    }
}

/// [`for_each_point`] without the pixels on a depth edge: those with a row or column
/// neighbour whose depth differs from theirs by more than `jump_rel` of it (see
/// `RobustConfig::edge_jump_rel`). `jump_rel <= 0` keeps every pixel.
pub(crate) fn for_each_point_off_edges(
    depth: &DepthImage,
    rect: &PixelRect,
    stride: usize,
    jump_rel: f32,
    mut f: impl FnMut(usize, usize, Vector3<f32>),
) {
    if jump_rel <= 0.0 {
        return for_each_point(depth, rect, stride, f);
    }
    let w = depth.intrinsics.width as usize;
    let h = depth.intrinsics.height as usize;
    let d = depth.depth;
    for_each_point(depth, rect, stride, |u, v, p| {
        let i = v * w + u;
        let tol = jump_rel * d[i] as f32;
        // A missing neighbour is no evidence either way.
        let jumps = |n: u16| n != 0 && (n as f32 - d[i] as f32).abs() > tol;
        let on_edge = (u >= 1 && jumps(d[i - 1]))
            || (u + 1 < w && jumps(d[i + 1]))
            || (v >= 1 && jumps(d[i - w]))
            || (v + 1 < h && jumps(d[i + w]));
        if !on_edge {
            f(u, v, p);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k() -> CameraIntrinsics {
        CameraIntrinsics::default()
    }

    #[test]
    fn clip_partial_and_outside() {
        let r = clip_box(
            &PixelBox {
                x0: -50.0,
                y0: 400.0,
                x1: 100.2,
                y1: 900.0,
            },
            &k(),
        )
        .unwrap();
        assert_eq!((r.u0, r.u1, r.v0, r.v1), (0, 101, 400, 480));
        let e = clip_box(
            &PixelBox {
                x0: 700.0,
                y0: 0.0,
                x1: 900.0,
                y1: 10.0,
            },
            &k(),
        );
        assert!(matches!(e, Err(EstimateError::BoxOutsideImage { .. })));
        let e = clip_box(
            &PixelBox {
                x0: f32::NAN,
                y0: 0.0,
                x1: 9.0,
                y1: 10.0,
            },
            &k(),
        );
        assert_eq!(e, Err(EstimateError::EmptyBox));
        let e = clip_box(
            &PixelBox {
                x0: 10.0,
                y0: 0.0,
                x1: 10.0,
                y1: 10.0,
            },
            &k(),
        );
        assert_eq!(e, Err(EstimateError::EmptyBox));
        let e = clip_box(
            &PixelBox {
                x0: -1e30,
                y0: -1e30,
                x1: 1e30,
                y1: 1e30,
            },
            &k(),
        )
        .unwrap();
        assert_eq!(e.area(), 640 * 480);
    }

    #[test]
    fn edge_pixels_are_left_out_and_flat_ones_kept() {
        let k = CameraIntrinsics {
            width: 8,
            height: 3,
            ..CameraIntrinsics::default()
        };
        // A step from 1.000 m to 1.100 m between columns 3 and 4, a hole at column 6.
        let row: [u16; 8] = [1000, 1001, 1000, 1000, 1100, 1100, 0, 1100];
        let depth: Vec<u16> = row.iter().copied().cycle().take(24).collect();
        let img = DepthImage {
            depth: &depth,
            intrinsics: &k,
        };
        let rect = PixelRect {
            u0: 0,
            v0: 1,
            u1: 8,
            v1: 2,
        };
        let mut kept = Vec::new();
        for_each_point_off_edges(&img, &rect, 1, 0.05, |u, _, _| kept.push(u));
        assert_eq!(kept, vec![0, 1, 2, 5, 7]);
        let mut all = Vec::new();
        for_each_point_off_edges(&img, &rect, 1, 0.0, |u, _, _| all.push(u));
        assert_eq!(all, vec![0, 1, 2, 3, 4, 5, 7]);
    }

    #[test]
    fn stride_targets_sample_count() {
        assert_eq!(stride_for(100, 1000), 1);
        let s = stride_for(200 * 200, 6000);
        assert!((200 / s) * (200 / s) <= 6000 && s == 3);
    }
}
