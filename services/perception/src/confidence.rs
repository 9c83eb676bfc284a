//! The robust method's confidence: an estimate of the probability that a pose is within
//! 2 cm and 10 deg (floor-plane angle) of the truth, from its [`Evidence`].
//!
//! A logistic regression on the logs of the evidence terms, the sign margin, which fit
//! produced the pose, how near the camera's minimum range it is and, for a lying drill,
//! how much of its body the chuck direction rests on; no evidence term may
//! lower it (the axis term, collinear with the others on random scenes alone, counts since
//! the household set, where clutter often leaves the axis ill-supported, joined the fit).
//! The coefficients were fitted by
//! `services/perception/calibration/fit_confidence.py` on the development set only (random
//! scenes, seeds 0-9, 500 frames each, 20 % lying, every drill, the detector's boxes; and
//! household scenes, seeds 0-1, 500 frames each, labelled boxes: 5,482 poses) and are
//! checked on the held-out set (random seeds 1000-1009, household seed 1000) by
//! `graspline eval`'s reliability table; see the crate README's "Tuning discipline".

use crate::{Evidence, FitPath};

/// Evidence terms are clamped to [0, 1]; a log of zero is taken at this.
const LOG_FLOOR: f64 = 0.02;
/// Within this of the camera's minimum range, an end of the drill may be cut off.
const NEAR_RANGE_M: f64 = 0.2;

/// The fitted coefficients, in the script's `FEATURES` order.
struct Coefficients {
    bias: f64,
    ln_floor: f64,
    ln_points: f64,
    ln_parts: f64,
    ln_axis: f64,
    sign_margin: f64,
    lying: f64,
    lying_joined: f64,
    lying_hidden_grip: f64,
    /// Per unit of `near_min_range` (0 from 20 cm beyond the minimum range, 1 at it).
    near_min_range: f64,
    ln_lying_body: f64,
}

/// `fit_confidence.py /tmp/cal/dev_detector_{0..9}.json /tmp/cal/dev_household_{0,1}.json`
/// (random seeds 0-9, `--count 500 --lying 0.2 --boxes detector`; household seeds 0-1,
/// `--count 500 --boxes oracle`).
const FITTED: Coefficients = Coefficients {
    bias: 3.0260714761023064,
    ln_floor: 0.5395462155692963,
    ln_points: 0.10575622371727926,
    ln_parts: 2.0042699957923182,
    ln_axis: 0.6252243504836528,
    sign_margin: 0.6689262593365541,
    lying: -1.897516131664058,
    lying_joined: -0.43817292164565685,
    lying_hidden_grip: -1.2224537106899895,
    near_min_range: -0.070073133516115,
    ln_lying_body: 1.544998924255435,
};

/// The calibrated confidence of a pose with evidence `e`, in (0, 1).
pub(crate) fn calibrated(e: &Evidence) -> f64 {
    let c = &FITTED;
    let ln = |v: f64| v.max(LOG_FLOOR).ln();
    let path = match e.path {
        FitPath::Standing => 0.0,
        FitPath::Lying => c.lying,
        FitPath::LyingJoined => c.lying_joined,
        FitPath::LyingHiddenGrip => c.lying_hidden_grip,
    };
    let z = c.bias
        + c.ln_floor * ln(e.floor)
        + c.ln_points * ln(e.points)
        + c.ln_parts * ln(e.parts)
        + c.ln_axis * ln(e.axis)
        + c.sign_margin * e.sign_margin
        + c.near_min_range * ((NEAR_RANGE_M - e.beyond_min_range_m) / NEAR_RANGE_M).clamp(0.0, 1.0)
        + c.ln_lying_body * ln(e.lying_body)
        + path;
    let p = 1.0 / (1.0 + (-z).exp());
    // NaN evidence (it cannot arise from clamped terms) must not read as confident.
    if p.is_finite() { p } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evidence(path: FitPath, all: f64) -> Evidence {
        Evidence {
            box_shift_stable: true,
            floor: all,
            points: all,
            parts: all,
            axis: all,
            sign_margin: all,
            path,
            beyond_min_range_m: 0.5,
            lying_body: all,
        }
    }

    #[test]
    fn strong_evidence_is_confident_weak_is_not_and_lying_less_than_standing() {
        let strong = calibrated(&evidence(FitPath::Standing, 1.0));
        let weak = calibrated(&evidence(FitPath::Standing, 0.0));
        let lying = calibrated(&evidence(FitPath::Lying, 1.0));
        assert!(strong > 0.95, "{strong}");
        assert!(weak < 0.5, "{weak}");
        assert!(lying < strong && lying > weak, "{lying}");
        assert_eq!(calibrated(&evidence(FitPath::Standing, f64::NAN)), 0.0);
    }

    #[test]
    fn a_lying_drill_with_little_body_seen_is_less_confident() {
        let full = calibrated(&evidence(FitPath::Lying, 1.0));
        let short = calibrated(&Evidence {
            lying_body: 0.5,
            ..evidence(FitPath::Lying, 1.0)
        });
        assert!(short < full - 0.05, "{short} vs {full}");
    }
}
