//! The black-box mode (`[recorder] ring_s`): the last seconds in memory, written to the file
//! only when something is worth keeping: SIGUSR1, or (`record_on_refusal`) a pose that was
//! refused or below the confidence the arm acts on. A robot can record all day this way and
//! keep only the seconds before each miss.

use std::collections::VecDeque;

use shared_types::messages::{GraspPose, PoseStatus};

use crate::Item;

impl Item {
    /// The capture time of the frame the item belongs to.
    fn capture_ns(&self) -> u64 {
        match self {
            Item::Frame(f) => f.header.capture_time_ns,
            Item::Detections(d) => d.stamps.capture_ns,
            Item::Pose(p, _) => p.stamps.capture_ns,
            Item::Flush => 0,
        }
    }
}

/// Items of the last `window_ns`, at most `max_frames` of them frames.
pub(crate) struct Ring {
    window_ns: u64,
    max_frames: usize,
    frames: usize,
    items: VecDeque<Item>,
}

impl Ring {
    pub fn new(window_s: f64, max_frames: usize) -> Self {
        Self {
            window_ns: (window_s * 1e9) as u64,
            max_frames,
            frames: 0,
            items: VecDeque::new(),
        }
    }

    /// Keeps `item`; what falls out of the window (or past `max_frames`) goes to `evicted`.
    pub fn push(&mut self, item: Item, evicted: &mut Vec<Item>) {
        let newest = item.capture_ns();
        self.frames += usize::from(matches!(item, Item::Frame(_)));
        self.items.push_back(item);
        while let Some(front) = self.items.front() {
            let old = newest.saturating_sub(front.capture_ns()) > self.window_ns;
            if !old && self.frames <= self.max_frames {
                break;
            }
            let e = self.items.pop_front().expect("front exists");
            self.frames -= usize::from(matches!(e, Item::Frame(_)));
            evicted.push(e);
        }
    }

    /// Everything kept, oldest first; the ring is empty after.
    pub fn drain(&mut self) -> impl Iterator<Item = Item> + '_ {
        self.frames = 0;
        self.items.drain(..)
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }
}

/// Whether `p` is a pose the arm would not act on: refused by the estimator (or no drill
/// seen), or below `min_confidence`.
pub(crate) fn worth_keeping(p: &GraspPose, min_confidence: f64) -> bool {
    p.status != PoseStatus::OK || f64::from(p.confidence) < min_confidence
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FrameBuf;
    use shared_types::CameraIntrinsics;
    use shared_types::messages::{RgbdFrame, StageStamps};

    fn frame(t_ms: u64) -> Item {
        let mut header = RgbdFrame::new(CameraIntrinsics::default());
        header.capture_time_ns = t_ms * 1_000_000;
        Item::Frame(FrameBuf {
            header,
            rgb: Vec::new(),
            depth: Vec::new(),
        })
    }

    fn pose(t_ms: u64, status: PoseStatus, confidence: f32) -> GraspPose {
        let stamps = StageStamps {
            capture_ns: t_ms * 1_000_000,
            ..StageStamps::default()
        };
        let mut p = GraspPose::failed(t_ms, status, "", stamps);
        p.confidence = confidence;
        p
    }

    #[test]
    fn keeps_the_last_window_and_at_most_max_frames() {
        let mut r = Ring::new(1.0, 100);
        let mut out = Vec::new();
        for t in (0..3000).step_by(100) {
            r.push(frame(t), &mut out);
        }
        // 0..2900 ms pushed: 1900..2900 kept (11 frames), the rest evicted.
        assert_eq!(r.len(), 11);
        assert_eq!(out.len(), 19);
        let mut r = Ring::new(10.0, 5);
        let mut out = Vec::new();
        for t in 0..8 {
            r.push(frame(t), &mut out);
        }
        r.push(Item::Pose(pose(7, PoseStatus::OK, 0.9), 0), &mut out);
        assert_eq!((r.len(), out.len()), (6, 3), "5 frames and the pose");
        let kept: Vec<u64> = r.drain().map(|i| i.capture_ns() / 1_000_000).collect();
        assert_eq!(kept, vec![3, 4, 5, 6, 7, 7]);
        assert_eq!(r.len(), 0);
    }

    #[test]
    fn refused_and_unconfident_poses_are_kept_confident_ones_not() {
        assert!(worth_keeping(
            &pose(0, PoseStatus::ESTIMATE_FAILED, 0.0),
            0.5
        ));
        assert!(worth_keeping(&pose(0, PoseStatus::NO_DETECTION, 0.0), 0.5));
        assert!(worth_keeping(&pose(0, PoseStatus::OK, 0.4), 0.5));
        assert!(!worth_keeping(&pose(0, PoseStatus::OK, 0.5), 0.5));
    }
}
