/// Counts the frames a stage never saw, from the gaps in the ids it did see.
///
/// Frame ids grow by one per published frame; a stage that fell behind and took the newest
/// sample sees a jump. An id at or below the last one means the source restarted (ids start
/// again at 0): that is counted separately and is not a skip.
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
            Some(last) if id > last => id - last - 1,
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
}
