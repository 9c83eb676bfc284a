//! The confidence reliability table of `graspline eval`: per confidence bin, how many poses
//! and what share of them were within 2 cm and 10 deg (`eval_plot` draws it).

use serde::Serialize;

use super::eval::Pattern;

/// What "good" means for a pose: the and the calibration's definition.
pub const GOOD_POSITION_M: f64 = 0.02;
pub const GOOD_ORIENTATION_DEG: f64 = 10.0;
/// What a pose must never be at or above the arm's confidence threshold.
pub const GROSS_POSITION_M: f64 = 0.05;
pub const GROSS_ORIENTATION_DEG: f64 = 20.0;
/// The arm controller's default `min_confidence`: the threshold the table is read at.
pub fn arm_threshold() -> f64 {
    graspline_arm_controller::SafetyConfig::default().min_confidence
}

const BINS: usize = 10;

#[derive(Debug, Clone, Serialize)]
pub struct Bin {
    pub from: f64,
    pub to: f64,
    pub count: usize,
    /// Share of the bin's poses within 2 cm / 10 deg (`None`: empty bin).
    pub share_good: Option<f64>,
    /// Mean confidence in the bin (what a calibrated share should be near).
    pub mean_confidence: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Reliability {
    pub bins: Vec<Bin>,
    /// Poses at or above the arm's default threshold.
    pub at_threshold: usize,
    pub at_threshold_share_good: Option<f64>,
    /// Of those, poses more than 5 cm or 20 deg off.
    pub at_threshold_gross: usize,
}

/// One pose with grasp truth: what the reliability table and the error plots are made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub confidence: f64,
    pub position_error_m: f64,
    pub orientation_error_deg: f64,
}

impl Sample {
    pub fn of(p: &Pattern) -> Option<Self> {
        Some(Self {
            confidence: p.confidence?,
            position_error_m: p.position_error_m?,
            orientation_error_deg: p.orientation_error_deg?,
        })
    }

    pub fn good(&self) -> bool {
        self.position_error_m <= GOOD_POSITION_M
            && self.orientation_error_deg <= GOOD_ORIENTATION_DEG
    }

    pub fn gross(&self) -> bool {
        self.position_error_m > GROSS_POSITION_M
            || self.orientation_error_deg > GROSS_ORIENTATION_DEG
    }
}

/// Share of `sel` that is good.
fn share_good(sel: &[&Sample]) -> Option<f64> {
    (!sel.is_empty()).then(|| sel.iter().filter(|s| s.good()).count() as f64 / sel.len() as f64)
}

pub fn table(patterns: &[Pattern]) -> Reliability {
    let posed: Vec<Sample> = patterns.iter().filter_map(Sample::of).collect();
    table_of(&posed)
}

pub fn table_of(posed: &[Sample]) -> Reliability {
    let bins = (0..BINS)
        .map(|i| {
            let (from, to) = (i as f64 / BINS as f64, (i + 1) as f64 / BINS as f64);
            let last = i + 1 == BINS;
            let sel: Vec<_> = posed
                .iter()
                .filter(|s| s.confidence >= from && (s.confidence < to || last))
                .collect();
            let n = sel.len();
            Bin {
                from,
                to,
                count: n,
                share_good: share_good(&sel),
                mean_confidence: (n > 0)
                    .then(|| sel.iter().map(|s| s.confidence).sum::<f64>() / n as f64),
            }
        })
        .collect();
    let threshold = arm_threshold();
    let at: Vec<_> = posed.iter().filter(|s| s.confidence >= threshold).collect();
    Reliability {
        bins,
        at_threshold: at.len(),
        at_threshold_share_good: share_good(&at),
        at_threshold_gross: at.iter().filter(|s| s.gross()).count(),
    }
}

pub fn print(r: &Reliability) {
    if r.at_threshold == 0 && r.bins.iter().all(|b| b.count == 0) {
        println!("confidence: no pose with grasp truth to check it on");
        return;
    }
    println!("confidence  count  within 2 cm / 10 deg  mean confidence");
    for b in r.bins.iter().filter(|b| b.count > 0) {
        println!(
            "[{:.1}, {:.1}{} {:>6}  {:>20.3}  {:>15.3}",
            b.from,
            b.to,
            if b.to >= 1.0 { "]" } else { ")" },
            b.count,
            b.share_good.unwrap_or(f64::NAN),
            b.mean_confidence.unwrap_or(f64::NAN)
        );
    }
    println!(
        "at confidence >= {}: {} poses, {:.3} within 2 cm / 10 deg, {} more than 5 cm or 20 deg off",
        arm_threshold(),
        r.at_threshold,
        r.at_threshold_share_good.unwrap_or(f64::NAN),
        r.at_threshold_gross
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pattern(conf: f64, pos_m: f64, ori_deg: f64) -> Pattern {
        let mut p = super::super::eval::Pattern::empty("a");
        p.estimated = true;
        p.confidence = Some(conf);
        p.position_error_m = Some(pos_m);
        p.orientation_error_deg = Some(ori_deg);
        p
    }

    #[test]
    fn bins_count_good_shares_and_gross_errors_at_the_threshold() {
        let ps = [
            pattern(0.95, 0.01, 2.0),
            pattern(1.0, 0.03, 2.0),
            pattern(0.55, 0.01, 30.0),
            pattern(0.2, 0.2, 90.0),
        ];
        let r = table(&ps);
        assert_eq!(r.bins[9].count, 2);
        assert_eq!(r.bins[9].share_good, Some(0.5));
        assert_eq!(r.bins[5].count, 1);
        assert_eq!(r.bins[2].share_good, Some(0.0));
        assert_eq!(r.at_threshold, 3);
        assert_eq!(r.at_threshold_gross, 1);
    }
}
