//! A standing drill whose grip the camera cannot see.
//!
//! Seen from in front of the chuck, 20-35° above the floor, the motor body hides the grip
//! below it while the battery's top stays in view: the height profile is empty between the
//! battery and the lowest point of the body in view, so there is no grip core narrower than
//! its neighbours to find (`grip_not_narrower`). Of the 40 standing frames of the
//! development set refused at the part split (random seeds 0-9, detector boxes; their
//! profiles read again with labelled boxes) 13 showed an empty band of 4-11 cm starting
//! 7.5-12 cm above the floor. The fit is the estimate's last fallback but one (before
//! [`super::slice_gaps`]). The grip is then placed from the battery top, as a lying drill's
//! hidden grip is ([`GRIP_BEHIND_BATTERY_M`] behind the battery's middle along the chuck),
//! at [`HIDDEN_GRIP_HEIGHT_FRAC`] of the empty band's height.

use nalgebra::Vector2;

use super::profile::Profile;
use super::tuning::{
    GRIP_BEHIND_BATTERY_M, HIDDEN_BAND_M, HIDDEN_BATTERY_TOP_M, HIDDEN_GRIP_HEIGHT_FRAC,
    HIDDEN_MAX_FOOT_FRAC, HIDDEN_MIN_PART_M, HIDDEN_MIN_TOP_POINTS, MIN_SLICE_POINTS,
};
use super::{PlanePt, trimmed_range};

/// The empty band of a standing drill's height profile where the grip is hidden.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HiddenBand {
    /// Top of the part below (the battery, with the grip's foot where it shows), metres
    /// above the support.
    pub lo: f32,
    /// Bottom of the part above (the lowest body point in view).
    pub hi: f32,
}

impl HiddenBand {
    /// The widest empty run of slices in `profile` with a part of at least
    /// [`HIDDEN_MIN_PART_M`] on each side, if it is as long as a hidden grip and starts low
    /// enough on the drill to sit on its battery.
    pub fn find(profile: &Profile) -> Option<Self> {
        let len = profile.len;
        let occupied = |i: usize| profile.slices[i].count >= MIN_SLICE_POINTS;
        let first = (0..len).find(|&i| occupied(i))?;
        let last = (0..len).rev().find(|&i| occupied(i))?;
        let at = |i: usize| profile.origin + i as f32 * profile.slice_m;
        let top = at(last + 1);
        let mut best: Option<Self> = None;
        let mut start = None;
        for i in first..=last {
            match (occupied(i), start) {
                (false, None) => start = Some(i),
                (true, Some(s)) => {
                    let band = Self {
                        lo: at(s),
                        hi: at(i),
                    };
                    start = None;
                    let parts_long = band.lo - at(first) >= HIDDEN_MIN_PART_M
                        && top - band.hi >= HIDDEN_MIN_PART_M;
                    if parts_long
                        && HIDDEN_BAND_M.contains(&(band.hi - band.lo))
                        && band.lo as f64 <= HIDDEN_MAX_FOOT_FRAC * top as f64
                        && best.is_none_or(|b| band.hi - band.lo > b.hi - b.lo)
                    {
                        best = Some(band);
                    }
                }
                _ => {}
            }
        }
        best
    }

    /// Height of the grip centre above the support.
    pub fn grip_height_m(&self) -> f64 {
        (self.lo + HIDDEN_GRIP_HEIGHT_FRAC * (self.hi - self.lo)) as f64
    }

    /// The battery's top measured along `d` and across it; `None` with too few points
    /// there to measure it.
    pub fn battery_top(
        &self,
        pts: &[PlanePt],
        d: Vector2<f64>,
        scratch: &mut Vec<f32>,
    ) -> Option<BatteryTop> {
        let across = Vector2::new(-d.y, d.x);
        let mut range = |axis: Vector2<f64>| {
            scratch.clear();
            scratch.extend(
                pts.iter()
                    .filter(|p| p.z <= self.lo && p.z > self.lo - HIDDEN_BATTERY_TOP_M)
                    .map(|p| (p.x as f64 * axis.x + p.y as f64 * axis.y) as f32),
            );
            if scratch.len() < HIDDEN_MIN_TOP_POINTS {
                return None;
            }
            trimmed_range(scratch)
        };
        Some(BatteryTop {
            d,
            along: range(d)?,
            across: range(across)?,
        })
    }

    /// The grip centre in the floor plane for the chuck direction `d` (signed): behind the
    /// battery's middle.
    pub fn place(
        &self,
        pts: &[PlanePt],
        d: Vector2<f64>,
        scratch: &mut Vec<f32>,
    ) -> Option<Vector2<f64>> {
        self.battery_top(pts, d, scratch).map(|t| t.grip())
    }
}

/// The battery's top seen over a hidden grip: trimmed ranges of its points along a
/// direction `d` and across it, metres (kept in the points' precision).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BatteryTop {
    d: Vector2<f64>,
    along: (f32, f32),
    across: (f32, f32),
}

impl BatteryTop {
    /// The top's middle in the floor plane.
    pub fn middle(&self) -> Vector2<f64> {
        let mid = |(a, b): (f32, f32)| 0.5 * (a + b) as f64;
        self.d * mid(self.along) + Vector2::new(-self.d.y, self.d.x) * mid(self.across)
    }

    /// The grip centre for the chuck direction `d` (signed), behind the middle.
    pub fn grip(&self) -> Vector2<f64> {
        self.middle() - self.d * GRIP_BEHIND_BATTERY_M
    }

    pub fn length_m(&self) -> f64 {
        (self.along.1 - self.along.0) as f64
    }

    pub fn width_m(&self) -> f64 {
        (self.across.1 - self.across.0) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile_with(counts: &[(f32, u32)]) -> Profile {
        let mut p = Profile::new();
        p.reset(0.0, 0.005);
        for &(z, n) in counts {
            for k in 0..n {
                p.add(z, k as f32 * 0.001, 0.0);
            }
        }
        p
    }

    /// Battery 0-8 cm, nothing from 8 to 15 cm, body 15-22 cm.
    fn hidden_profile() -> Profile {
        let mut counts = Vec::new();
        for i in 0..44 {
            let z = 0.0025 + i as f32 * 0.005;
            if !(0.08..0.15).contains(&z) {
                counts.push((z, 10));
            }
        }
        profile_with(&counts)
    }

    #[test]
    fn finds_the_empty_band_between_battery_and_body() {
        let band = HiddenBand::find(&hidden_profile()).expect("band");
        assert!((band.lo - 0.08).abs() < 1e-4, "{band:?}");
        assert!((band.hi - 0.15).abs() < 1e-4, "{band:?}");
        let h = band.grip_height_m();
        assert!(h > 0.08 && h < 0.115, "{h}");
    }

    #[test]
    fn no_band_in_a_full_profile_or_a_short_gap() {
        let full: Vec<_> = (0..44).map(|i| (0.0025 + i as f32 * 0.005, 10)).collect();
        assert_eq!(HiddenBand::find(&profile_with(&full)), None);
        // A 2 cm gap is the grip's sparse slices, not a hidden grip.
        let short: Vec<_> = (0..44)
            .map(|i| 0.0025 + i as f32 * 0.005)
            .filter(|z| !(0.08..0.10).contains(z))
            .map(|z| (z, 10))
            .collect();
        assert_eq!(HiddenBand::find(&profile_with(&short)), None);
    }

    #[test]
    fn places_the_grip_behind_the_battery_middle() {
        let band = HiddenBand { lo: 0.08, hi: 0.15 };
        // A battery top 12 x 8 cm centred at (0.3, 1.0), just below the band.
        let mut pts = Vec::new();
        for i in 0..25 {
            for j in 0..17 {
                pts.push(PlanePt::new(
                    0.3 - 0.06 + i as f32 * 0.005,
                    1.0 - 0.04 + j as f32 * 0.005,
                    0.07,
                ));
            }
        }
        let mut scratch = Vec::new();
        let d = Vector2::x();
        let g = band.place(&pts, d, &mut scratch).expect("grip");
        assert!((g.x - (0.3 - GRIP_BEHIND_BATTERY_M)).abs() < 0.005, "{g}");
        assert!((g.y - 1.0).abs() < 0.005, "{g}");
        assert_eq!(band.place(&pts[..5], d, &mut scratch), None);
    }
}
