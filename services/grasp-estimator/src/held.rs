//! Which frames the estimator keeps while their detections are on the way: a pure policy
//! over frame ids, so it is tested without shared memory.
//!
//! The detector takes the newest frame each time it is free. So the frame it is working on is
//! the oldest one held, and the one it will take next is the newest; anything between will
//! never get detections. When the list is over its limit, the ones between go. (Releasing the
//! oldest instead, the first policy, dropped the very frame whose detections were coming once
//! the camera outran the detector: at 400 fps nearly every frame went unmatched.)

use std::collections::VecDeque;

/// Frames (`T`, e.g. borrowed samples) keyed by frame id, oldest first.
#[derive(Debug)]
pub struct HeldFrames<T> {
    frames: VecDeque<(u64, T)>,
    limit: usize,
}

/// What one call released, for the counters.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Released {
    /// Frames given up without detections.
    pub unmatched: u64,
}

impl<T> HeldFrames<T> {
    /// Holds at most `limit` frames (at least 2: the one being detected and the next).
    pub fn new(limit: usize) -> Self {
        let limit = limit.max(2);
        Self {
            frames: VecDeque::with_capacity(limit + 1),
            limit,
        }
    }

    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    pub fn contains(&self, id: u64) -> bool {
        self.frames.iter().any(|(f, _)| *f == id)
    }

    /// Holds frame `id`. An id at or below the newest held means camera-ingest restarted:
    /// what is held is from before and is released.
    pub fn push(&mut self, id: u64, frame: T) -> Released {
        let mut r = Released::default();
        if self.frames.back().is_some_and(|(last, _)| *last >= id) {
            r.unmatched += self.frames.len() as u64;
            self.frames.clear();
        }
        self.frames.push_back((id, frame));
        while self.frames.len() > self.limit {
            self.frames.remove(1);
            r.unmatched += 1;
        }
        r
    }

    /// The frame whose detections arrived, if still held; frames older than it are
    /// released (their detections will never come).
    pub fn take(&mut self, id: u64) -> (Option<T>, Released) {
        let mut r = Released::default();
        while self.frames.front().is_some_and(|(f, _)| *f < id) {
            self.frames.pop_front();
            r.unmatched += 1;
        }
        match self.frames.front() {
            Some((f, _)) if *f == id => (self.frames.pop_front().map(|(_, t)| t), r),
            _ => (None, r),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera `ratio` times faster than the detector: the detector always takes the newest
    /// frame when it is free, and its detections come back before it takes the next.
    fn matched_share(ratio: u64, frames: u64) -> f64 {
        let mut held = HeldFrames::new(2);
        let (mut matched, mut detections) = (0u64, 0u64);
        let mut working_on = None;
        for id in 0..frames {
            held.push(id, ());
            if id % ratio == 0 {
                if let Some(w) = working_on {
                    detections += 1;
                    matched += u64::from(held.take(w).0.is_some());
                }
                working_on = Some(id);
            }
        }
        matched as f64 / detections as f64
    }

    #[test]
    fn a_camera_faster_than_the_detector_still_gets_every_detection_matched() {
        for ratio in [1, 2, 3, 10, 100] {
            let share = matched_share(ratio, 10_000);
            assert_eq!(share, 1.0, "camera {ratio}x the detector: {share}");
        }
    }

    /// The detector finished A and took B; frame C and A's detections arrive in one wake-up.
    /// Taking the held frame's detections before holding C keeps B, which the detector is on.
    #[test]
    fn detections_for_a_held_frame_are_taken_before_new_frames_are_held() {
        let mut h = HeldFrames::new(2);
        h.push(1, "A");
        h.push(2, "B");
        assert!(h.contains(1));
        assert_eq!(h.take(1).0, Some("A"));
        h.push(3, "C");
        assert_eq!(
            h.take(2).0,
            Some("B"),
            "the frame being detected was released"
        );
        // Holding C first instead releases B.
        let mut h = HeldFrames::new(2);
        h.push(1, "A");
        h.push(2, "B");
        h.push(3, "C");
        h.take(1);
        assert_eq!(h.take(2).0, None);
    }

    #[test]
    fn keeps_the_oldest_and_the_newest_and_releases_between() {
        let mut h = HeldFrames::new(2);
        assert_eq!(h.push(10, "a").unmatched, 0);
        assert_eq!(h.push(11, "b").unmatched, 0);
        assert_eq!(h.push(12, "c").unmatched, 1);
        assert_eq!(h.take(10), (Some("a"), Released { unmatched: 0 }));
        assert_eq!(h.take(12), (Some("c"), Released { unmatched: 0 }));
        assert!(h.is_empty());
        // Detections for a frame already released: nothing, and older frames go.
        h.push(20, "d");
        h.push(21, "e");
        assert_eq!(h.take(22), (None, Released { unmatched: 2 }));
        // A restart of camera-ingest (ids at or below the newest) clears what was held.
        h.push(30, "f");
        assert_eq!(h.push(5, "g").unmatched, 1);
        assert_eq!(h.len(), 1);
    }
}
