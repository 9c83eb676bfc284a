//! The detector's output type and the box geometry shared by NMS and evaluation.

use serde::Serialize;

/// One detected object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    /// `[x0, y0, x1, y1]` in source-frame pixels with pixel centres at integers (pixel `i`
    /// spans `[i - 0.5, i + 0.5]`), the convention of the ground truth's `bbox_xyxy` and of the
    /// point-cloud stage's `PixelBox`; clipped to the frame, `[-0.5, W - 0.5]`.
    pub bbox: [f32; 4],
    /// 0..1.
    pub score: f32,
    pub class_id: u32,
}

/// Area of an xyxy box; 0 for an empty or inverted one.
#[inline]
pub fn area(b: &[f32; 4]) -> f32 {
    (b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0)
}

/// Intersection over union of two xyxy boxes (0 when both are empty).
pub fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let inter = area(&[
        a[0].max(b[0]),
        a[1].max(b[1]),
        a[2].min(b[2]),
        a[3].min(b[3]),
    ]);
    let union = area(a) + area(b) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_of_known_overlaps() {
        let a = [0.0, 0.0, 10.0, 10.0];
        assert_eq!(iou(&a, &a), 1.0);
        assert_eq!(iou(&a, &[10.0, 0.0, 20.0, 10.0]), 0.0);
        // Half overlap: 50 / 150.
        assert!((iou(&a, &[5.0, 0.0, 15.0, 10.0]) - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(iou(&[0.0; 4], &[0.0; 4]), 0.0);
    }
}
