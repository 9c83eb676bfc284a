//! Which frames the estimator keeps while their detections are on the way: a pure policy
//! over frame ids, so it is tested without shared memory.
//!
//! The detector takes the newest frame each time it is free, and says in each detections
//! message which frame it took next (`next_frame_id`). So the estimator knows the frame being
//! detected (the *claimed* one) and keeps it, plus the newest frames: the detector's next pick
//! is among them. When the list is over its limit, the oldest unclaimed frame goes.
//!
//! Until a message has said (at start, or after a detector restart) the oldest held frame
//! stands in for the claimed one. When the detector had no frame waiting, it takes the next
//! to arrive, and that frame becomes the claimed one. (Guessing alone, "the oldest held is
//! being detected", went wrong for good once it was wrong: at 400 fps with three frames held
//! the guess was always one frame early and 88 % of the detections found no frame.)

use std::collections::VecDeque;

/// Frames (`T`, e.g. borrowed samples) keyed by frame id, oldest first.
#[derive(Debug)]
pub struct HeldFrames<T> {
    frames: VecDeque<(u64, T)>,
    limit: usize,
    claim: Claim,
}

/// What the estimator knows of the detector's current frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Claim {
    /// Nothing said yet: the oldest held frame is the best guess.
    Unknown,
    /// The detector had nothing waiting: it takes the next frame to arrive.
    NextArrival,
    /// The detector is on this frame.
    Frame(u64),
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
            claim: Claim::Unknown,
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

    /// Holds frame `id`. An id of a new epoch (or at or below the newest held) means
    /// camera-ingest restarted: what is held is from before and is released.
    pub fn push(&mut self, id: u64, frame: T) -> Released {
        let mut r = Released::default();
        if self
            .frames
            .back()
            .is_some_and(|(last, _)| graspline_transport::is_restart(*last, id))
        {
            r.unmatched += self.frames.len() as u64;
            self.frames.clear();
            self.claim = Claim::Unknown;
        }
        if self.claim == Claim::NextArrival {
            self.claim = Claim::Frame(id);
        }
        self.frames.push_back((id, frame));
        r.unmatched += self.release_before_claim();
        while self.frames.len() > self.limit {
            // The oldest unclaimed frame; never the newest (the detector's likely next).
            let keep = match self.claim {
                Claim::Frame(c) => Some(c),
                _ => self.frames.front().map(|(f, _)| *f),
            };
            let i = match self.frames.iter().position(|(f, _)| Some(*f) != keep) {
                Some(i) if i + 1 < self.frames.len() => i,
                _ => 0,
            };
            self.frames.remove(i);
            r.unmatched += 1;
        }
        r
    }

    /// The frame whose detections arrived, if still held; frames older than it are
    /// released (their detections will never come). `next` is the frame the detector took
    /// after it (`None`: the detector had none waiting).
    pub fn take(&mut self, id: u64, next: Option<u64>) -> (Option<T>, Released) {
        let mut r = Released::default();
        while self.frames.front().is_some_and(|(f, _)| *f < id) {
            self.frames.pop_front();
            r.unmatched += 1;
        }
        let taken = match self.frames.front() {
            Some((f, _)) if *f == id => self.frames.pop_front().map(|(_, t)| t),
            _ => None,
        };
        self.claim = match next {
            Some(n) => Claim::Frame(n),
            None => Claim::NextArrival,
        };
        r.unmatched += self.release_before_claim();
        (taken, r)
    }

    /// Frames older than the claimed one will never be detected (ids only grow).
    fn release_before_claim(&mut self) -> u64 {
        let Claim::Frame(c) = self.claim else {
            return 0;
        };
        let mut n = 0;
        while self.frames.front().is_some_and(|(f, _)| *f < c) {
            self.frames.pop_front();
            n += 1;
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera `ratio` times faster than the detector, and detections that reach the
    /// estimator `lag` frames after the detector sent them: the detector takes the newest
    /// frame each time it is free and says which.
    fn matched_share(limit: usize, ratio: u64, lag: u64, frames: u64) -> f64 {
        let mut held = HeldFrames::new(limit);
        let (mut matched, mut detections) = (0u64, 0u64);
        let mut working_on: Option<u64> = None;
        let mut in_flight: VecDeque<(u64, u64, Option<u64>)> = VecDeque::new();
        for id in 0..frames {
            while in_flight.front().is_some_and(|(due, _, _)| *due <= id) {
                let (_, d, next) = in_flight.pop_front().unwrap();
                detections += 1;
                matched += u64::from(held.take(d, next).0.is_some());
            }
            held.push(id, ());
            if id % ratio == 0 {
                if let Some(w) = working_on {
                    in_flight.push_back((id + 1 + lag, w, Some(id)));
                }
                working_on = Some(id);
            }
        }
        matched as f64 / detections as f64
    }

    #[test]
    fn a_camera_faster_than_the_detector_still_gets_every_detection_matched() {
        for ratio in [1, 2, 3, 10, 100] {
            let share = matched_share(2, ratio, 0, 10_000);
            assert_eq!(share, 1.0, "camera {ratio}x the detector: {share}");
        }
    }

    /// Detections a frame late need a third held frame; two late, a fourth.
    #[test]
    fn late_detections_are_matched_when_the_limit_covers_the_lag() {
        for ratio in [2, 3, 10, 100] {
            for (limit, lag) in [(3, 1), (4, 2)] {
                let share = matched_share(limit, ratio, lag, 10_000);
                assert_eq!(share, 1.0, "ratio {ratio} limit {limit} lag {lag}: {share}");
            }
        }
        assert!(
            matched_share(2, 10, 1, 10_000) < 0.9,
            "a late detection loses frames at limit 2"
        );
    }

    /// The detector finished A and took B; frame C and A's detections arrive in one wake-up.
    /// Taking the held frame's detections before holding C keeps B, which the detector is on.
    #[test]
    fn detections_for_a_held_frame_are_taken_before_new_frames_are_held() {
        let mut h = HeldFrames::new(2);
        h.push(1, "A");
        h.push(2, "B");
        assert!(h.contains(1));
        assert_eq!(h.take(1, Some(2)).0, Some("A"));
        h.push(3, "C");
        assert_eq!(h.take(2, Some(3)).0, Some("B"));
        // Holding C first instead releases B while A's claim stands.
        let mut h = HeldFrames::new(2);
        h.push(1, "A");
        h.push(2, "B");
        h.push(3, "C");
        h.take(1, Some(2));
        assert_eq!(h.take(2, None).0, None);
    }

    #[test]
    fn keeps_the_claimed_frame_and_the_newest() {
        let mut h = HeldFrames::new(2);
        assert_eq!(h.push(10, "a").unmatched, 0);
        assert_eq!(h.push(11, "b").unmatched, 0);
        // No claim yet: the oldest stands in for it.
        assert_eq!(h.push(12, "c").unmatched, 1);
        assert_eq!(h.take(10, Some(12)), (Some("a"), Released { unmatched: 0 }));
        assert_eq!(h.push(13, "d").unmatched, 0);
        assert_eq!(h.push(14, "e").unmatched, 1, "13 goes, 12 is claimed");
        assert_eq!(h.take(12, None), (Some("c"), Released { unmatched: 0 }));
        // Nothing was waiting: the next frame to arrive is the one being detected.
        h.push(15, "f");
        h.push(16, "g");
        assert_eq!(h.take(15, Some(16)).0, Some("f"));
        assert_eq!(h.take(16, None).0, Some("g"));
        assert!(h.is_empty());
    }

    #[test]
    fn frames_older_than_the_claim_and_after_a_restart_are_released() {
        let mut h = HeldFrames::new(3);
        h.push(20, "d");
        h.push(21, "e");
        // Detections for a frame already released: nothing, and older frames go.
        assert_eq!(h.take(22, None), (None, Released { unmatched: 2 }));
        h.push(23, "f");
        h.push(24, "g");
        h.push(25, "h");
        // The detector skipped 23 and 24 (it took 25 after 23's predecessor).
        assert_eq!(h.take(22, Some(25)).1, Released { unmatched: 2 });
        assert!(h.contains(25));
        // A claim for a frame not here yet: older frames that arrive meanwhile go at once.
        assert_eq!(h.take(25, Some(27)).0, Some("h"));
        assert_eq!(h.push(26, "i").unmatched, 1);
        assert_eq!(h.push(27, "j").unmatched, 0);
        // A restart of camera-ingest (ids at or below the newest) clears what was held.
        h.push(30, "k");
        assert_eq!(h.push(5, "l").unmatched, 2);
        assert_eq!(h.len(), 1);
        // So does a restart that began a new epoch (its ids are higher: see FrameIds).
        let next_epoch = 1 << graspline_transport::FRAME_SEQ_BITS;
        assert_eq!(h.push(next_epoch, "m").unmatched, 1);
        assert_eq!(h.len(), 1);
    }
}
