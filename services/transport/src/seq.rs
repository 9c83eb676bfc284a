/// Bits of a frame id that count frames within one epoch.
pub const FRAME_SEQ_BITS: u32 = 30;

/// The epoch of a frame id: when the camera-ingest that assigned it started.
pub fn frame_epoch(id: u64) -> u64 {
    id >> FRAME_SEQ_BITS
}

/// The frame's number within its epoch: 0 for the first frame a camera-ingest published.
pub fn frame_seq(id: u64) -> u64 {
    id & ((1 << FRAME_SEQ_BITS) - 1)
}

/// Whether `id` after `last` means the source restarted (or began a new epoch): an id at
/// or below the last one, or of another epoch.
pub fn is_restart(last: u64, id: u64) -> bool {
    id <= last || frame_epoch(id) != frame_epoch(last)
}

/// Assigns frame ids that grow across camera-ingest restarts: `epoch << 30 | seq`, the
/// epoch being `CLOCK_MONOTONIC` in 10 ms units when the generator was made (or when `seq`
/// ran out, after 2^30 frames). A restarted ingest starts above every id its predecessor
/// gave, so ids from two runs can never be taken for one another.
#[derive(Debug, Clone)]
pub struct FrameIds {
    epoch: u64,
    seq: u64,
}

/// Epoch ticks are 10 ms: no restart is quicker, and 34 bits of them last 5 years of uptime.
const EPOCH_NS: u64 = 10_000_000;

impl FrameIds {
    pub fn new(now_ns: u64) -> Self {
        Self {
            epoch: (now_ns / EPOCH_NS).max(1),
            seq: 0,
        }
    }

    /// The next id; `now_ns` only matters when the epoch's sequence is used up.
    pub fn next(&mut self, now_ns: u64) -> u64 {
        if self.seq == 1 << FRAME_SEQ_BITS {
            self.epoch = (self.epoch + 1).max(now_ns / EPOCH_NS);
            self.seq = 0;
        }
        let id = self.epoch << FRAME_SEQ_BITS | self.seq;
        self.seq += 1;
        id
    }
}

/// Counts the frames a stage never saw, from the gaps in the ids it did see.
///
/// Frame ids grow by one per published frame within an epoch ([`FrameIds`]); a stage that
/// fell behind and took the newest sample sees a jump. A new epoch, or an id at or below the
/// last one, means the source restarted: that is counted separately and is not a skip.
#[derive(Debug, Default, Clone)]
pub struct SeqTracker {
    last: Option<u64>,
    pub seen: u64,
    pub skipped: u64,
    pub restarts: u64,
}

impl SeqTracker {
    /// Records `id`; returns how many ids were skipped just before it.
    pub fn observe(&mut self, id: u64) -> u64 {
        self.seen += 1;
        let gap = match self.last {
            Some(last) if !is_restart(last, id) => id - last - 1,
            Some(_) => {
                self.restarts += 1;
                0
            }
            None => 0,
        };
        self.last = Some(id);
        self.skipped += gap;
        gap
    }

    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_gaps_and_restarts() {
        let mut s = SeqTracker::default();
        assert_eq!(s.observe(5), 0);
        assert_eq!(s.observe(6), 0);
        assert_eq!(s.observe(9), 2);
        assert_eq!(s.observe(0), 0);
        assert_eq!((s.seen, s.skipped, s.restarts), (4, 2, 1));
    }

    #[test]
    fn ids_grow_across_restarts_and_a_new_epoch_is_a_restart_not_a_skip() {
        let boot = 3_600_000_000_000; // an hour after boot
        let mut a = FrameIds::new(boot);
        let first = a.next(boot);
        let second = a.next(boot);
        assert_eq!((frame_seq(first), second), (0, first + 1));
        // A restart 50 ms later starts above everything the first run gave.
        let mut b = FrameIds::new(boot + 50_000_000);
        let restarted = b.next(boot + 50_000_000);
        assert!(restarted > second && frame_seq(restarted) == 0);
        let mut t = SeqTracker::default();
        t.observe(first);
        t.observe(second);
        assert_eq!(t.observe(restarted), 0);
        assert_eq!((t.skipped, t.restarts), (0, 1));
        // Running out of sequence numbers moves to the next epoch, still growing.
        let mut c = FrameIds {
            epoch: 7,
            seq: 1 << FRAME_SEQ_BITS,
        };
        let id = c.next(0);
        assert!(frame_epoch(id) == 8 && frame_seq(id) == 0);
    }
}
