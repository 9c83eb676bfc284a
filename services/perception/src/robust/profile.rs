//! Width profile of the drill along one axis and the grip band in it.
//!
//! Standing, the axis is height: horizontal cross-sections are wide at the battery, narrow
//! at the grip and wide again at the motor body (the ground truth defines the grip band
//! the same way, from cross-section area). Lying, the axis runs along the grip in the
//! floor plane and the width is the extent along the chuck.

use super::tuning::{GROW_OUT_FRAC, GROW_WIDTH_MULT, MIN_OBJECT_SLICES};
use crate::{EstimateError, Refusal};

/// Slices the profile can hold (5 mm slices → 64 cm).
pub(crate) const MAX_SLICES: usize = 128;

/// Statistics of one slice in a 2-D (s, r) frame: s lateral to the view, r along it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Slice {
    pub count: u32,
    pub s_min: f32,
    pub s_max: f32,
    pub r_min: f32,
    pub r_max: f32,
    pub s_sum: f64,
    pub r_sum: f64,
}

impl Slice {
    const EMPTY: Self = Self {
        count: 0,
        s_min: f32::INFINITY,
        s_max: f32::NEG_INFINITY,
        r_min: f32::INFINITY,
        r_max: f32::NEG_INFINITY,
        s_sum: 0.0,
        r_sum: 0.0,
    };

    #[inline]
    fn add(&mut self, s: f32, r: f32) {
        self.count += 1;
        self.s_min = self.s_min.min(s);
        self.s_max = self.s_max.max(s);
        self.r_min = self.r_min.min(r);
        self.r_max = self.r_max.max(r);
        self.s_sum += s as f64;
        self.r_sum += r as f64;
    }

    pub fn mean_s(&self) -> f64 {
        self.s_sum / self.count.max(1) as f64
    }
    pub fn mean_r(&self) -> f64 {
        self.r_sum / self.count.max(1) as f64
    }
}

/// Fixed-size slice table along a coordinate starting at `origin`.
#[derive(Debug, Clone)]
pub(crate) struct Profile {
    pub slices: [Slice; MAX_SLICES],
    pub slice_m: f32,
    pub origin: f32,
    /// Number of slices in use (index of the highest occupied + 1).
    pub len: usize,
}

impl Profile {
    pub fn new() -> Self {
        Self {
            slices: [Slice::EMPTY; MAX_SLICES],
            slice_m: 0.005,
            origin: 0.0,
            len: 0,
        }
    }

    pub fn reset(&mut self, origin: f32, slice_m: f32) {
        self.slices = [Slice::EMPTY; MAX_SLICES];
        self.origin = origin;
        self.slice_m = slice_m;
        self.len = 0;
    }

    #[inline]
    pub fn index(&self, x: f32) -> Option<usize> {
        // Truncation equals `floor` on the range kept, without its library call.
        let i = (x - self.origin) / self.slice_m;
        (i >= 0.0 && i < MAX_SLICES as f32).then_some(i as usize)
    }

    #[inline]
    pub fn add(&mut self, x: f32, s: f32, r: f32) {
        if let Some(i) = self.index(x) {
            self.slices[i].add(s, r);
            self.len = self.len.max(i + 1);
        }
    }

    /// Coordinate of the centre of slice `i`.
    pub fn centre(&self, i: usize) -> f32 {
        self.origin + (i as f32 + 0.5) * self.slice_m
    }
}

/// The grip band found in a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Band {
    /// Band limits along the profile axis (battery top, body underside when standing).
    pub lo: f32,
    pub hi: f32,
    /// Slices strictly inside the band: `first..=last`.
    pub first: usize,
    pub last: usize,
    /// Narrowest width in the core and the widths of the parts below and above.
    pub core_width: f32,
    pub below_width: f32,
    pub above_width: f32,
}

impl Band {
    /// How clearly the grip stands out from its neighbours (1 = not at all).
    pub fn contrast(&self) -> f32 {
        self.below_width.min(self.above_width) / self.core_width.max(1e-3)
    }
}

/// Finds the narrow band between two wide parts. `width[i]` is NaN for slices with too
/// few points; `min_contrast` is the least ratio of neighbour to core width accepted.
/// The band also ends where the slices' mean point jumps by more than `jump_m` from one
/// slice to the next: seen end-on, the bottom of a round motor body is as narrow as the
/// grip but sits centimetres in front of it.
pub(crate) fn find_band(
    profile: &Profile,
    width: &[f32],
    min_contrast: f32,
    jump_m: f32,
) -> Result<Band, EstimateError> {
    find_band_in(profile, width, min_contrast, jump_m, CoreSearch::DEFAULT)
}

/// Where [`find_band_in`] looks for the grip core and how populated a core slice must be.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CoreSearch {
    /// Range of the core as fractions of the object's length.
    pub from: f32,
    pub to: f32,
    /// A core slice holds at least 1 / `sparse_div` of the typical slice's points.
    pub sparse_div: u32,
    /// A part also starts where the width is 1.5 x the core's and grew on both sides.
    pub grow_rule: bool,
}

impl CoreSearch {
    pub const DEFAULT: Self = Self {
        from: 0.15,
        to: 0.75,
        sparse_div: 2,
        grow_rule: true,
    };
}

/// [`find_band`] with the core searched, and the band walked, as `search` says.
pub(crate) fn find_band_in(
    profile: &Profile,
    width: &[f32],
    min_contrast: f32,
    jump_m: f32,
    search: CoreSearch,
) -> Result<Band, EstimateError> {
    let n = width.len().min(profile.len);
    let (first, last) = extent(width, n)?;
    let smooth = smoothed(width, first, last);
    let core = grip_core(profile, width, &smooth, first, last, search)?;
    let core_width = smooth[core];
    let max_of = |r: std::ops::RangeInclusive<usize>| {
        r.filter(|&i| smooth[i].is_finite())
            .map(|i| smooth[i])
            .fold(f32::NEG_INFINITY, f32::max)
    };
    let below_width = max_of(first..=core);
    let above_width = max_of(core..=last);
    if below_width < min_contrast * core_width || above_width < min_contrast * core_width {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::GripNotNarrower,
        });
    }
    let walk = BandWalk {
        profile,
        width,
        core,
        core_width,
        jump_m,
        grow_rule: search.grow_rule,
    };
    // A part starts where the width is halfway to the part's.
    let lo_i = walk.out(first, core_width + 0.5 * (below_width - core_width), false);
    let hi_i = walk.out(last, core_width + 0.5 * (above_width - core_width), true);
    if lo_i == first || hi_i == last {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::GripBandAtEnd,
        });
    }
    if hi_i < lo_i + 2 {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::GripBandTooShort,
        });
    }
    Ok(Band {
        lo: profile.centre(lo_i - 1),
        hi: profile.centre(hi_i + 1),
        first: lo_i,
        last: hi_i,
        core_width,
        below_width,
        above_width,
    })
}

/// The first and last slices with a width; refused when none has one or they span fewer
/// than 8 slices.
fn extent(width: &[f32], n: usize) -> Result<(usize, usize), EstimateError> {
    let first = (0..n).find(|&i| width[i].is_finite());
    let last = (0..n).rev().find(|&i| width[i].is_finite());
    let (Some(first), Some(last)) = (first, last) else {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::EmptyProfile,
        });
    };
    if last - first < MIN_OBJECT_SLICES {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::ObjectTooShort,
        });
    }
    Ok((first, last))
}

/// Median of five, to keep a noisy slice, or a sliver of another part, from looking like
/// the grip.
fn smoothed(width: &[f32], first: usize, last: usize) -> [f32; MAX_SLICES] {
    let mut smooth = [f32::NAN; MAX_SLICES];
    for (i, out) in smooth.iter_mut().enumerate().take(last + 1).skip(first) {
        let mut v = [f32::NAN; 5];
        let mut k = 0;
        let near = i.saturating_sub(2)..(i + 3).min(last + 1);
        for &w in width[near].iter().filter(|w| w.is_finite()) {
            v[k] = w;
            k += 1;
        }
        if k > 0 {
            v[..k].sort_by(f32::total_cmp);
            *out = v[k / 2];
        }
    }
    smooth
}

/// The grip core: the narrowest well-populated slice in the search's share of the height.
fn grip_core(
    profile: &Profile,
    width: &[f32],
    smooth: &[f32; MAX_SLICES],
    first: usize,
    last: usize,
    search: CoreSearch,
) -> Result<usize, EstimateError> {
    // The ground truth looks for the grip core in 15-75 % of the height; so do we.
    let span = (last - first) as f32;
    let c0 = first + (search.from * span).round() as usize;
    let c1 = first + (search.to * span).round() as usize;
    // A slice the camera sees only part of (under the body's overhang, say) is sparse
    // and looks narrow: the core must be a well-populated slice.
    let mut counts = [0u32; MAX_SLICES];
    let mut nc = 0;
    for i in (c0..=c1).filter(|&i| width[i].is_finite()) {
        counts[nc] = profile.slices[i].count;
        nc += 1;
    }
    if nc == 0 {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::NoGripCore,
        });
    }
    let typical = *counts[..nc].select_nth_unstable(nc / 2).1;
    let dense = |i: usize| search.sparse_div * profile.slices[i].count >= typical;
    (c0..=c1)
        .filter(|&i| smooth[i].is_finite() && dense(i))
        .min_by(|&a, &b| smooth[a].total_cmp(&smooth[b]))
        .ok_or(EstimateError::PartsNotSeparable {
            rule: Refusal::NoGripCore,
        })
}

/// Walking out from the grip core to where a part starts.
struct BandWalk<'a> {
    profile: &'a Profile,
    width: &'a [f32],
    core: usize,
    core_width: f32,
    jump_m: f32,
    grow_rule: bool,
}

impl BandWalk<'_> {
    fn valid(&self, i: usize) -> bool {
        self.width[i].is_finite()
    }

    /// A part starts where the width passes `t`, or already where it is 1.5 x the core (the
    /// ground truth's rule on areas) if it grew on both sides: a side handle makes the
    /// body look much wider than where it begins, but the trigger in front of the grip's
    /// top widens it on one side only and belongs to the grip band.
    fn is_wide(&self, i: usize, t: f32) -> bool {
        let c = self.profile.slices[self.core];
        let grew_both_ways = || {
            let s = &self.profile.slices[i];
            let out_s = (c.s_min - s.s_min).min(s.s_max - c.s_max);
            let out_r = (c.r_min - s.r_min).min(s.r_max - c.r_max);
            out_s.max(out_r) > GROW_OUT_FRAC * self.core_width
        };
        self.valid(i)
            && (self.width[i] > t
                || (self.grow_rule
                    && self.width[i] > GROW_WIDTH_MULT * self.core_width
                    && grew_both_ways()))
    }

    fn mean(&self, i: usize) -> [f32; 2] {
        let s = &self.profile.slices[i];
        [s.mean_s() as f32, s.mean_r() as f32]
    }

    /// The mean point of slice `i` lies more than `jump_m` from `from`: another part.
    fn jumps(&self, from: [f32; 2], i: usize) -> bool {
        let m = self.mean(i);
        self.valid(i) && ((m[0] - from[0]).powi(2) + (m[1] - from[1]).powi(2)).sqrt() > self.jump_m
    }

    /// The last band slice from the core toward `end` (up when `up`), over raw widths; an
    /// empty slice does not end the band. The first wide slice straddles the boundary:
    /// the caller puts the boundary in its middle.
    fn out(&self, end: usize, t: f32, up: bool) -> usize {
        let mut i = self.core;
        let mut last_mean = self.mean(self.core);
        loop {
            let next = match up {
                true if i < end => i + 1,
                false if i > end => i - 1,
                _ => return i,
            };
            if self.is_wide(next, t) || self.jumps(last_mean, next) {
                return i;
            }
            i = next;
            if self.valid(i) {
                last_mean = self.mean(i);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_between_wide_parts() {
        let mut p = Profile::new();
        p.reset(0.0, 0.01);
        p.len = 25;
        let mut w = [f32::NAN; 25];
        for (i, v) in w.iter_mut().enumerate() {
            *v = match i {
                0..=6 => 0.13,
                7..=15 => 0.05,
                _ => 0.22,
            };
        }
        w[11] = f32::NAN; // a hole in the grip does not split it
        let b = find_band(&p, &w, 1.3, 0.012).unwrap();
        assert_eq!((b.first, b.last), (7, 15));
        assert!((b.lo - 0.065).abs() < 1e-6 && (b.hi - 0.165).abs() < 1e-6);
        let flat = [0.1f32; 25];
        assert!(find_band(&p, &flat, 1.3, 0.012).is_err());
    }

    /// A grip whose width varies along it (a lying drill's extent along the chuck is narrow
    /// at the trigger, wide at its foot): the "1.5 x the core on both sides" rule ends the
    /// band where the grip widens, leaving its wide half to the battery; without it the
    /// band is the whole grip.
    #[test]
    fn grow_rule_ends_the_band_where_the_grip_widens() {
        let mut p = Profile::new();
        p.reset(0.0, 0.01);
        let widths = |i: usize| match i {
            0..=6 => 0.13,
            7..=10 => 0.04,
            11..=15 => 0.022,
            _ => 0.22,
        };
        for i in 0..25 {
            let w = widths(i);
            for k in 0..10 {
                let s = -0.5 * w + w * k as f32 / 9.0;
                p.add(0.01 * i as f32 + 0.005, s, 0.0);
            }
        }
        let mut w = [f32::NAN; 25];
        for (v, s) in w.iter_mut().zip(&p.slices[..p.len]) {
            *v = s.s_max - s.s_min;
        }
        let with = CoreSearch::DEFAULT;
        let without = CoreSearch {
            grow_rule: false,
            ..with
        };
        let b = find_band_in(&p, &w, 1.3, 0.012, with).unwrap();
        assert_eq!((b.first, b.last), (11, 15));
        let b = find_band_in(&p, &w, 1.3, 0.012, without).unwrap();
        assert_eq!((b.first, b.last), (7, 15));
    }
}
