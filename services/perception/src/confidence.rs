//! The robust method's confidence: an estimate of the probability that a pose is within
//! 2 cm and 10 deg (floor-plane angle) of the truth, from its [`Evidence`].
//!
//! A logistic regression on the logs of the evidence terms, the sign margin and which fit
//! produced the pose. The coefficients were fitted by
//! `services/perception/calibration/fit_confidence.py` on the development set only (random
//! scenes, seeds 0-9, 500 frames each, 20 % lying, every drill, the shipped detector's
//! boxes: 4,670 poses) and are checked on the held-out set (seeds 1000-1009) by
//! `graspline eval`'s reliability table; see the crate README's "Tuning discipline".

use crate::{Evidence, FitPath};

/// Evidence terms are clamped to [0, 1]; a log of zero is taken at this.
const LOG_FLOOR: f64 = 0.02;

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
}

/// `fit_confidence.py /tmp/cal/dev_detector_{0..9}.json` (seeds 0-9, `--count 500
/// --lying 0.2 --boxes detector`).
const FITTED: Coefficients = Coefficients {
    bias: 3.1669033736529015,
    ln_floor: 0.3181319037393416,
    ln_points: 0.4147953847041482,
    ln_parts: 1.0485575822227649,
    ln_axis: -0.1399398860405551,
    sign_margin: 1.0346181813805846,
    lying: -2.173273977373933,
    lying_joined: -1.2008805087461214,
    lying_hidden_grip: -2.140177406150282,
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
            floor: all,
            points: all,
            parts: all,
            axis: all,
            sign_margin: all,
            path,
            raw: all,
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
}
