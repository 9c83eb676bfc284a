//! Whether a pose survives a slightly different box.
//!
//! A detector's box is never exact, and a pose the arm may act on must not hinge on a few
//! pixels of it. The robust method is run again on the box grown and on it shrunk by
//! `RobustConfig::box_shift_px`; a pose that is refused then, or moves, was carried by
//! what the box edge let in or left out (a touching can, an occluder's rim, a bit of the
//! floor beyond a table edge). Its confidence is then capped: on the development set such
//! poses were within 2 cm / 10 deg less than half the time.

use crate::cloud;
use crate::robust::{self, RobustBuffers};
use crate::{DepthImage, GraspEstimate, PixelBox, RobustConfig};

/// A shifted estimate further than this from the pose makes it unstable.
const MAX_MOVE_M: f64 = 0.02;
const MAX_TURN_DEG: f64 = 10.0;
/// The confidence of an unstable pose is at most this: on the development set (household
/// seed 0, 200 frames, labelled boxes, two random +-4 px box jitters), 16 of the 38 poses at
/// confidence >= 0.5 that moved or were refused were within 2 cm / 10 deg (0.42), against
/// 56 of 75 of those that held; 15 of the 18 grossly wrong poses were among the unstable.
pub(crate) const UNSTABLE_MAX_CONFIDENCE: f64 = 0.4;

/// Re-estimates `g` from shifted boxes and caps its confidence if it does not hold. The
/// buffers are left holding the last shifted estimate.
pub(crate) fn check(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    bbox: &PixelBox,
    g: &mut GraspEstimate,
) {
    let s = cfg.box_shift_px as f32;
    if s <= 0.0 {
        return;
    }
    let stable = [s, -s].into_iter().all(|d| {
        let shifted = PixelBox {
            x0: bbox.x0 - d,
            y0: bbox.y0 - d,
            x1: bbox.x1 + d,
            y1: bbox.y1 + d,
        };
        // A box too small to shrink, or grown past the image, is no evidence either way.
        let Ok(rect) = cloud::clip_box(&shifted, depth.intrinsics) else {
            return true;
        };
        match robust::estimate(cfg, buf, depth, &rect) {
            Ok(h) => {
                (h.position_m - g.position_m).norm() <= MAX_MOVE_M
                    && h.chuck_axis.angle(&g.chuck_axis).to_degrees() <= MAX_TURN_DEG
            }
            Err(_) => false,
        }
    });
    if !stable {
        g.confidence = g.confidence.min(UNSTABLE_MAX_CONFIDENCE);
        if let Some(e) = &mut g.evidence {
            e.box_shift_stable = false;
        }
    }
}
