//! Latency histograms per stage and end to end, from the stamps that travel with each pose.

use std::fmt::Write as _;

use hdrhistogram::Histogram;
use shared_types::messages::StageStamps;

use graspline_node::Percentiles;
use graspline_transport::clock::elapsed_ns;

/// The stages, in pipeline order: name and the two stamps that bound it (the last one's
/// end is the arrival at the arm controller).
pub const STAGES: [&str; 8] = [
    "ingest",
    "frame_hop",
    "detect",
    "detections_hop",
    "estimate",
    "pose_hop",
    "frame_hop_estimator",
    "e2e",
];

/// What each of [`STAGES`] took for one pose, microseconds (`None`: a stamp is missing).
pub fn durations(s: &StageStamps, received_ns: u64) -> [Option<u64>; 8] {
    let d = |a: u64, b: u64| elapsed_ns(a, b).map(|n| n / 1000);
    [
        d(s.capture_ns, s.ingest_sent_ns),
        d(s.ingest_sent_ns, s.detector_received_ns),
        d(s.detector_received_ns, s.detector_sent_ns),
        d(s.detector_sent_ns, s.estimator_detections_ns),
        d(s.estimator_detections_ns, s.estimator_sent_ns),
        d(s.estimator_sent_ns, received_ns),
        d(s.ingest_sent_ns, s.estimator_frame_ns),
        d(s.capture_ns, received_ns),
    ]
}

/// One histogram per stage; 1 µs to 60 s at 3 significant digits (allocated once).
pub struct Latencies {
    hists: Vec<Histogram<u64>>,
}

impl Default for Latencies {
    fn default() -> Self {
        Self::new()
    }
}

impl Latencies {
    pub fn new() -> Self {
        Self {
            hists: STAGES
                .iter()
                .map(|_| Histogram::new_with_bounds(1, 60_000_000, 3).expect("valid bounds"))
                .collect(),
        }
    }

    pub fn record(&mut self, stamps: &StageStamps, received_ns: u64) {
        for (h, d) in self.hists.iter_mut().zip(durations(stamps, received_ns)) {
            if let Some(us) = d {
                h.saturating_record(us.max(1));
            }
        }
    }

    pub fn get(&self, stage: &str) -> Percentiles {
        STAGES
            .iter()
            .position(|s| *s == stage)
            .map_or_else(Percentiles::default, |i| Percentiles::of(&self.hists[i]))
    }

    pub fn all(&self) -> Vec<(&'static str, Percentiles)> {
        STAGES
            .iter()
            .zip(&self.hists)
            .map(|(s, h)| (*s, Percentiles::of(h)))
            .collect()
    }

    /// The percentile table, as printed every few seconds and at exit.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<20} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "stage (us)", "count", "p50", "p90", "p99", "p99.9", "max"
        );
        for (name, p) in self.all() {
            let _ = writeln!(
                out,
                "{:<20} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
                name, p.count, p.p50, p.p90, p.p99, p.p999, p.max
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_each_stage_from_its_stamps() {
        let mut l = Latencies::new();
        let s = StageStamps {
            capture_ns: 1_000_000,
            ingest_sent_ns: 1_200_000,
            detector_received_ns: 1_300_000,
            detector_sent_ns: 4_300_000,
            estimator_frame_ns: 1_310_000,
            estimator_detections_ns: 4_400_000,
            estimator_sent_ns: 7_400_000,
        };
        l.record(&s, 7_500_000);
        assert_eq!(l.get("ingest").p50, 200);
        // 3 significant digits: values come back within 0.1 %.
        assert!((2997..=3003).contains(&l.get("detect").max));
        assert_eq!(l.get("e2e").count, 1);
        assert!((6495..=6505).contains(&l.get("e2e").p50));
        // A pose with missing stamps records only what it has.
        l.record(
            &StageStamps {
                capture_ns: 5,
                ..Default::default()
            },
            1_005_005,
        );
        assert_eq!(l.get("e2e").count, 2);
        assert_eq!(l.get("detect").count, 1);
        assert!(l.table().contains("frame_hop"));
    }
}
