//! Whether a pose survives a slightly different box.
//!
//! A detector's box is never exact, and a pose the arm may act on must not hinge on a few
//! pixels of it. The robust method is run again on the box grown and on it shrunk by
//! `RobustConfig::box_shift_px`; a pose that is refused then, or moves, was carried by
//! what the box edge let in or left out (a touching can, an occluder's rim, a bit of the
//! floor beyond a table edge). Its confidence is then capped: on the development set such
//! poses were within 2 cm / 10 deg less than half the time.

use crate::cloud::{self, PixelRect};
use crate::confidence::CAPPED_CONFIDENCE;
use crate::robust::{self, RobustBuffers};
use crate::shift_worker::{Answer, ShiftWorker};
use crate::{DepthImage, GraspEstimate, PixelBox, RobustConfig};

/// A shifted estimate further than this from the pose makes it unstable.
const MAX_MOVE_M: f64 = 0.02;
const MAX_TURN_DEG: f64 = 10.0;

/// Re-estimates `g` from shifted boxes and caps its confidence if it does not hold. With a
/// worker (`RobustConfig::box_shift_parallel`) the grown box is estimated on its thread
/// while this one does the shrunk box; both always run, and the verdict is the sequential
/// one's. `buf` is left holding the shrunk box's estimate.
pub(crate) fn check(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    worker: Option<&ShiftWorker>,
    depth: &DepthImage,
    bbox: &PixelBox,
    g: &mut GraspEstimate,
) {
    let s = cfg.box_shift_px as f32;
    if s <= 0.0 {
        return;
    }
    // A pose fitted in the box grown to the object it clipped is checked on that box: the
    // question is whether the pose hinges on the edges of the box it was fitted in.
    let bbox = g.evidence.and_then(|e| e.grown_box()).unwrap_or(*bbox);
    let rect = |d: f32| {
        let shifted = PixelBox {
            x0: bbox.x0 - d,
            y0: bbox.y0 - d,
            x1: bbox.x1 + d,
            y1: bbox.y1 + d,
        };
        cloud::clip_box(&shifted, depth.intrinsics).ok()
    };
    let holds = |a: Answer| {
        a.is_some_and(|(p, axis)| {
            (p - g.position_m).norm() <= MAX_MOVE_M
                && axis.angle(&g.chuck_axis).to_degrees() <= MAX_TURN_DEG
        })
    };
    let here = |buf: &mut RobustBuffers, r: &PixelRect| {
        robust::estimate_in(cfg, buf, depth, r)
            .ok()
            .map(|h| (h.position_m, h.chuck_axis))
    };
    // A box too small to shrink, or grown past the image, is no evidence either way.
    let (grown, shrunk) = (rect(s), rect(-s));
    let pending = grown.and_then(|r| worker.and_then(|w| w.start(depth, r)));
    let shrunk_holds = shrunk.is_none_or(|r| holds(here(buf, &r)));
    let grown_holds = match (pending, grown) {
        (Some(p), _) => holds(p.wait()),
        (None, Some(r)) => holds(here(buf, &r)),
        (None, None) => true,
    };
    if !(grown_holds && shrunk_holds) {
        // On the development set (household seed 0, 200 frames, labelled boxes, two random
        // +-4 px box jitters), 16 of the 38 poses at confidence >= 0.5 that moved or were
        // refused were within 2 cm / 10 deg (0.42), against 56 of 75 of those that held; 15
        // of the 18 grossly wrong poses were among the unstable.
        // The cap is the confidence's own (`confidence::cap`), so that what it reports and
        // what it caps cannot part.
        match &mut g.evidence {
            Some(e) => {
                e.box_shift_stable = false;
                g.confidence = crate::confidence::calibrated(e);
            }
            None => g.confidence = g.confidence.min(CAPPED_CONFIDENCE),
        }
    }
}
