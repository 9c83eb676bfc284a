//! The robust method's confidence: an estimate of the probability that a pose is within
//! 2 cm and 10 deg (floor-plane angle) of the truth, from its [`Evidence`].
//!
//! A logistic regression on the logs of the evidence terms, the sign margin, which fit
//! produced the pose, how near the camera's minimum range it is, how steeply the camera
//! looks down at the grip and, for a lying drill, how much of its body the chuck direction
//! rests on; no evidence term may lower it (the axis term, collinear with the others on
//! random scenes alone, counts since the household set, where clutter often leaves the
//! axis ill-supported, joined the fit). A pose whose chuck sign was undecided, or whose
//! chuck tip lies further ahead of the grip than any drill's, is capped below the arm's
//! threshold.
//! The coefficients were fitted by
//! `services/perception/calibration/fit_confidence.py` on the development set only (random
//! scenes, seeds 0-9, 500 frames each, 20 % lying, every drill, the detector's boxes; and
//! household scenes, seeds 0-1, 500 frames each, labelled boxes: 5,487 poses) and are
//! checked on the held-out set (random seeds 1000-1009, household seed 1000) by
//! `graspline eval`'s reliability table; see the crate README's "Tuning discipline".

use crate::{Evidence, FitPath};

/// Evidence terms are clamped to [0, 1]; a log of zero is taken at this.
const LOG_FLOOR: f64 = 0.02;
/// Within this of the camera's minimum range, an end of the drill may be cut off.
const NEAR_RANGE_M: f64 = 0.2;
/// Seen more steeply than 30 deg, the body starts to hide the grip below it; the term is 1
/// at 70 deg (development set: standing poses within 2 cm / 10 deg 96-98 % of the time up
/// to 40 deg, 68 % at 50-60 deg, 60 % at 60-70 deg).
const STEEP_FROM_RAD: f64 = 30.0 * std::f64::consts::PI / 180.0;
const STEEP_SPAN_RAD: f64 = 40.0 * std::f64::consts::PI / 180.0;
/// A chuck sign decided by less than this margin is a coin toss: on the development set 2
/// of the 11 standing poses at a nil margin were within 2 cm / 10 deg and 7 were reversed.
/// Their confidence is capped whatever the other evidence says; the logistic fit, dominated
/// by thousands of clear signs, cannot take them below 0.5 on its own.
const SIGN_UNDECIDED_MARGIN: f64 = 0.05;

/// A chuck tip further than this ahead of the grip centre is no drill's: the grip was placed
/// behind the real one (seen steeply from above, the body hides the grip and the fit takes
/// its back or the battery's top), or the cloud runs on into clutter ahead of the chuck, or
/// a lying drill's direction runs along more than its body. On the development set (the
/// files of `FITTED`, 5,487 poses) the poses within 2 cm / 10 deg of the five drills reach
/// at most 14-18 cm standing and 9-16 cm lying (98th percentile per drill); of the 41 poses
/// reaching 20 cm or more, 8 were within. At confidence >= 0.5 the cap took 6 of the 20
/// poses more than 5 cm or 20 deg off (4 standing seen 56-69 deg from above, 2 Gazebo
/// drills lying 23 deg off), 5 good ones and 2 in between. Reaches are 1 cm bin edges, so
/// the bound sits between two.
pub(crate) const MAX_CHUCK_REACH_M: f64 = 0.195;

/// A pose fitted on a cloud a fallback reshaped ([`Evidence::cloud_reshaped`]) is not
/// trusted with the grip seen more steeply than this: from above, the body hides the grip,
/// and what the fallback kept under it decides where the grip is placed (the hidden-grip
/// fit stops at the same elevation, `HIDDEN_ELEVATION_RAD`). On the development set
/// (household seeds 0-1 and random seed 0 with the camera 45-80 deg down, labelled boxes;
/// random seeds 0-9, detector boxes) 17 poses on reshaped clouds seen from above 44 deg
/// were at confidence >= 0.5 before the cap: 15 within 2 cm / 10 deg and 2 (both of the
/// steep set) 5.3-5.6 cm off; of the 37 seen from lower, 32 were within and none more than
/// 5 cm or 20 deg off. The cap gives up the 15 for the 2.
pub(crate) const RESHAPED_MAX_ELEVATION_RAD: f64 = 44.0 * std::f64::consts::PI / 180.0;

/// The most confidence a pose gets when a rule of [`cap`] says not to trust it whatever its
/// evidence (a pose that moved with the box, `stability.rs`; an undecided chuck sign; a
/// chuck tip beyond any drill's): below the arm's default threshold of 0.5, so it is
/// reported but not acted on.
pub(crate) const CAPPED_CONFIDENCE: f64 = 0.4;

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
    /// A fallback's term may not be positive (`fit_confidence.NON_POSITIVE`); this one,
    /// fitted on 7 development poses, is held there at 0.
    standing_hidden_grip: f64,
    /// Per unit of `near_min_range` (0 from 20 cm beyond the minimum range, 1 at it).
    near_min_range: f64,
    ln_lying_body: f64,
    /// Per unit of the steep-view term (0 up to 30 deg of elevation, 1 from 70 deg).
    steep_view: f64,
}

/// `fit_confidence.py DEV/dev_detector_{0..9}.json DEV/dev_household_{0,1}.json`
/// (random seeds 0-9, `--count 500 --lying 0.2 --boxes detector`; household seeds 0-1,
/// `--count 500 --boxes oracle`).
const FITTED: Coefficients = Coefficients {
    bias: 2.866958353010214,
    ln_floor: 0.567773442132562,
    ln_points: 0.14110569216635105,
    ln_parts: 1.514691580710445,
    ln_axis: 0.6811546606160809,
    sign_margin: 1.0961313569931599,
    lying: -1.7097277799033634,
    lying_joined: -0.8241466132101851,
    lying_hidden_grip: -1.9995720724286343,
    standing_hidden_grip: 0.0,
    near_min_range: -0.17650889112871015,
    ln_lying_body: 1.6926914343907575,
    steep_view: -2.214577710965053,
};

/// Which rule capped the confidence of a pose with evidence `e` at [`CAPPED_CONFIDENCE`]
/// whatever the fit said, the first that applies; `None` if none did.
pub(crate) fn cap(e: &Evidence) -> Option<&'static str> {
    if !e.box_shift_stable {
        Some("box_shift_unstable")
    } else if e.sign_margin < SIGN_UNDECIDED_MARGIN {
        Some("chuck_sign_undecided")
    } else if e.chuck_reach_m > MAX_CHUCK_REACH_M {
        Some("chuck_tip_beyond_drill")
    } else if e.cloud_reshaped && e.view_elevation_rad > RESHAPED_MAX_ELEVATION_RAD {
        Some("reshaped_seen_from_above")
    } else {
        None
    }
}

/// The calibrated confidence of a pose with evidence `e`, in (0, 1).
pub(crate) fn calibrated(e: &Evidence) -> f64 {
    let c = &FITTED;
    let ln = |v: f64| v.max(LOG_FLOOR).ln();
    let path = match e.path {
        FitPath::Standing => 0.0,
        FitPath::StandingHiddenGrip => c.standing_hidden_grip,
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
        + c.steep_view * ((e.view_elevation_rad - STEEP_FROM_RAD) / STEEP_SPAN_RAD).clamp(0.0, 1.0)
        + path;
    let p = 1.0 / (1.0 + (-z).exp());
    let p = if cap(e).is_some() {
        p.min(CAPPED_CONFIDENCE)
    } else {
        p
    };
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
            view_elevation_rad: 0.3,
            chuck_reach_m: 0.15,
            cloud_reshaped: false,
            grown_box_px: None,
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

    #[test]
    fn a_steep_view_or_an_undecided_sign_lowers_it() {
        let level = calibrated(&evidence(FitPath::Standing, 1.0));
        let steep = calibrated(&Evidence {
            view_elevation_rad: 65f64.to_radians(),
            ..evidence(FitPath::Standing, 1.0)
        });
        assert!(steep < level - 0.02, "{steep} vs {level}");
        let undecided = calibrated(&Evidence {
            sign_margin: 0.01,
            ..evidence(FitPath::Standing, 1.0)
        });
        assert!(undecided < 0.5, "{undecided}");
    }

    #[test]
    fn a_chuck_tip_beyond_any_drills_caps_it() {
        let reach = |m| {
            calibrated(&Evidence {
                chuck_reach_m: m,
                ..evidence(FitPath::Standing, 1.0)
            })
        };
        assert!(reach(0.18) > 0.95);
        assert_eq!(reach(0.20), CAPPED_CONFIDENCE);
        // Reports written before the term carry none: no cap.
        assert!(reach(0.0) > 0.95);
    }

    #[test]
    fn a_reshaped_cloud_seen_from_above_caps_it() {
        let seen = |reshaped, deg: f64| {
            let e = Evidence {
                cloud_reshaped: reshaped,
                view_elevation_rad: deg.to_radians(),
                ..evidence(FitPath::Standing, 1.0)
            };
            (calibrated(&e), e.cap())
        };
        let (c, cap) = seen(true, 50.0);
        assert_eq!(
            (c, cap),
            (CAPPED_CONFIDENCE, Some("reshaped_seen_from_above"))
        );
        assert!(seen(true, 40.0).0 > 0.5);
        assert!(seen(false, 50.0).0 > 0.5);
    }

    #[test]
    fn the_cap_names_its_rule() {
        let e = evidence(FitPath::Standing, 1.0);
        assert_eq!(e.cap(), None);
        let long = Evidence {
            chuck_reach_m: 0.25,
            ..e
        };
        assert_eq!(long.cap(), Some("chuck_tip_beyond_drill"));
        let undecided = Evidence {
            sign_margin: 0.0,
            ..long
        };
        assert_eq!(undecided.cap(), Some("chuck_sign_undecided"));
        let moved = Evidence {
            box_shift_stable: false,
            ..undecided
        };
        assert_eq!(moved.cap(), Some("box_shift_unstable"));
    }
}
