//! Which end of a lying drill's body is the chuck.
//!
//! Along the chuck the body reaches far from the grip (body front, collar and chuck: 11-16
//! cm), backwards only to the motor housing's back (3-10 cm). Seen from the side both ends
//! are in view and the longer reach is the chuck. Seen along the axis the far end hides
//! behind the body (the chuck is lower than the housing's top), so its reach is only a
//! lower bound; the near end is always in view and its reach alone says what it is. A side
//! handle, where there is one, stands up ahead of the grip and marks the chuck's side
//! whatever the view. Seen from above, the chuck is also narrower across than the
//! housing's back; a weaker cue, kept for the ties the reach leaves in the hidden-grip fit.

use nalgebra::Vector2;

use super::PlanePt;
use super::axis::ReachHist;
use super::tuning::{
    ALONG_VIEW, END_M, FULL_MARGIN_NEAR_M, FULL_MARGIN_REACH_M, MIN_BODY_M, MIN_END_POINTS,
    MIN_THICKNESS_M, NARROW_END_RATIO, NARROW_END_WINDOW_M, NEAR_CHUCK_MIN_M, REACH_MARGIN_M,
    TALL_END,
};

/// What the body shows at one end.
#[derive(Debug, Clone, Copy)]
struct End {
    reach_m: f64,
    /// Height extent of the last `END_M` of the end over the drill's thickness.
    thickness: f64,
}

impl End {
    fn tall(&self) -> bool {
        self.thickness > TALL_END
    }
}

/// The chuck direction (`d` or `-d`) and a 0..1 margin; `None` where the cues are too
/// weak or the body is too short to be one. `body` are the body's points (plane coordinates), `g` the grip centre, `view`
/// the horizontal direction from the camera to the drill, `thickness_m` the drill's
/// thickness (its height lying on its side, side handle aside).
pub(crate) fn chuck_sign(
    body: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    view: Vector2<f64>,
    thickness_m: f64,
) -> Option<(Vector2<f64>, f64)> {
    let (pos, neg) = ends(body, g, d, thickness_m.max(MIN_THICKNESS_M) as f32)?;
    if pos.reach_m + neg.reach_m < MIN_BODY_M {
        return None;
    }
    let along = view.dot(&d);
    let (positive, margin) = if pos.tall() != neg.tall() {
        (pos.tall(), 1.0)
    } else if along.abs() < ALONG_VIEW {
        // From the side both ends are in view: the longer reach.
        let diff = pos.reach_m - neg.reach_m;
        if diff.abs() < REACH_MARGIN_M {
            return None;
        }
        (diff > 0.0, diff.abs() / FULL_MARGIN_REACH_M)
    } else {
        // +d leads away from the camera when it has a positive component along the view.
        let near_is_pos = along < 0.0;
        let (near, far) = if near_is_pos { (pos, neg) } else { (neg, pos) };
        if far.reach_m >= near.reach_m + REACH_MARGIN_M {
            // The far reach is a lower bound: clearly longer, it is the chuck.
            (
                !near_is_pos,
                (far.reach_m - near.reach_m) / FULL_MARGIN_REACH_M,
            )
        } else {
            let chuck_near = near.reach_m >= NEAR_CHUCK_MIN_M;
            (
                near_is_pos == chuck_near,
                (near.reach_m - NEAR_CHUCK_MIN_M).abs() / FULL_MARGIN_NEAR_M,
            )
        }
    };
    Some((if positive { d } else { -d }, margin.min(1.0)))
}

/// The end of the body that is narrower across the chuck direction, as `d` or `-d`, and how
/// many times narrower; `None` where neither end is clearly narrower.
///
/// Seen from above, a lying drill's body is as wide across as its motor housing is deep
/// (5-7 cm) up to the housing's back, and as wide as the chuck (3-4.5 cm) over the chuck's
/// length. The very ends are no measure (a rounded back narrows to its apex within a
/// centimetre or two), so each end is measured `NARROW_END_WINDOW_M` in from its edge.
/// Where the reach cannot tell the ends apart, this can; it is a weaker cue than the
/// reach (measured in the same windows, ends taken from the grip, on the bodies of the
/// plain lying fit's poses of development `--lying 1` seed 0, labelled boxes: of the ends
/// differing by more than `NARROW_END_RATIO`, the narrower was the chuck 124 times in 130;
/// the height extent of the same windows, 93 in 152), so it only breaks ties.
pub(crate) fn narrower_end(body: &[PlanePt], d: Vector2<f64>) -> Option<(Vector2<f64>, f64)> {
    let c = super::centroid_xy(body);
    let t_of = |p: &PlanePt| (p.x as f64 - c.x) * d.x + (p.y as f64 - c.y) * d.y;
    let u_of = |p: &PlanePt| (p.y as f64 - c.y) * d.x - (p.x as f64 - c.x) * d.y;
    let (t_pos, t_neg) = edges_along(body, &t_of)?;
    let (near, far) = NARROW_END_WINDOW_M;
    let width = |from: f64, to: f64| {
        let (lo, hi, n) = extent_in(body, &t_of, from, to, u_of);
        (n >= MIN_END_POINTS).then_some(hi - lo)
    };
    let w_pos = width(t_pos - far, t_pos - near)?;
    let w_neg = width(t_neg + near, t_neg + far)?;
    let (narrow, wide, dir) = if w_pos < w_neg {
        (w_pos, w_neg, d)
    } else {
        (w_neg, w_pos, -d)
    };
    let ratio = wide / narrow.max(1e-3);
    (ratio > NARROW_END_RATIO).then_some((dir, ratio))
}

/// The sign margin of a tie the reach left and [`narrower_end`] broke with `ratio`: nil
/// (so capped below the arm's threshold) at `NARROW_END_RATIO`, full at twice it.
pub(crate) fn tie_margin(ratio: f64) -> f64 {
    ((ratio - NARROW_END_RATIO) / NARROW_END_RATIO).clamp(0.0, 1.0)
}

/// Reach and end thickness of the body toward +d and -d from the grip.
fn ends(
    body: &[PlanePt],
    g: Vector2<f64>,
    d: Vector2<f64>,
    thickness_m: f32,
) -> Option<(End, End)> {
    let t_of = |p: &PlanePt| (p.x as f64 - g.x) * d.x + (p.y as f64 - g.y) * d.y;
    let (e_pos, e_neg) = edges_along(body, &t_of)?;
    let thickness = |from: f64, to: f64| {
        // Heights are f32: the extent is taken in f32, as they are.
        let (lo, hi, _) = extent_in(body, &t_of, from, to, |p| p.z as f64);
        ((hi as f32 - lo as f32) / thickness_m).max(0.0) as f64
    };
    Some((
        End {
            reach_m: e_pos.max(0.0),
            thickness: thickness(e_pos - END_M, e_pos),
        },
        End {
            reach_m: (-e_neg).max(0.0),
            thickness: thickness(e_neg, e_neg + END_M),
        },
    ))
}

/// The body's outer edges along `t_of` (highest, then lowest; [`ReachHist::edges`], so
/// that a stray point does not set them).
fn edges_along(body: &[PlanePt], t_of: &impl Fn(&PlanePt) -> f64) -> Option<(f64, f64)> {
    let mut hist = ReachHist::default();
    for p in body {
        hist.add(t_of(p));
    }
    hist.edges()
}

/// Lowest and highest `value` of the body's points whose `t_of` lies in `from..=to`, and
/// how many there are (infinities when none).
fn extent_in(
    body: &[PlanePt],
    t_of: &impl Fn(&PlanePt) -> f64,
    from: f64,
    to: f64,
    value: impl Fn(&PlanePt) -> f64,
) -> (f64, f64, usize) {
    let (mut lo, mut hi, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for p in body.iter().filter(|p| (from..=to).contains(&t_of(p))) {
        let v = value(p);
        lo = lo.min(v);
        hi = hi.max(v);
        n += 1;
    }
    (lo, hi, n)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body strip along x at height 4-7 cm: from `back_m` behind the grip to `front_m`
    /// ahead of it, the last 3 cm ahead only 3 cm thick (the chuck).
    fn body(back_m: f32, front_m: f32) -> Vec<PlanePt> {
        let mut pts = Vec::new();
        let mut x = -back_m;
        while x <= front_m {
            let (lo, hi) = if x > front_m - 0.03 {
                (0.025, 0.055)
            } else {
                (0.01, 0.07)
            };
            for k in 0..4 {
                pts.push(PlanePt::new(x, 0.05, lo + (hi - lo) * k as f32 / 3.0));
            }
            x += 0.004;
        }
        pts
    }

    #[test]
    fn side_view_takes_the_longer_reach() {
        let pts = body(0.06, 0.14);
        for d in [Vector2::x(), -Vector2::x()] {
            let (s, _) = chuck_sign(&pts, Vector2::zeros(), d, Vector2::y(), 0.08).unwrap();
            assert!(s.x > 0.9, "{s:?}");
        }
    }

    /// A body seen from above along x, from `back_m` behind to `front_m` ahead of x = 0:
    /// 6 cm across, narrowing to `chuck_across_m` over its last 5 cm ahead.
    fn footprint(back_m: f32, front_m: f32, chuck_across_m: f32) -> Vec<PlanePt> {
        let mut pts = Vec::new();
        let mut x = -back_m;
        while x <= front_m {
            let half = if x > front_m - 0.05 {
                0.5 * chuck_across_m
            } else {
                0.03
            };
            let mut y = -half;
            while y <= half {
                pts.push(PlanePt::new(x, y, 0.06));
                y += 0.004;
            }
            x += 0.004;
        }
        pts
    }

    #[test]
    fn the_narrower_end_is_the_chuck_and_bodies_alike_at_both_ends_say_nothing() {
        let pts = footprint(0.1, 0.1, 0.032);
        for d in [Vector2::x(), -Vector2::x()] {
            let (dir, ratio) = narrower_end(&pts, d).unwrap();
            assert!(dir.x > 0.99, "{dir:?}");
            assert!(ratio > 1.6, "{ratio}");
        }
        assert!(narrower_end(&footprint(0.1, 0.1, 0.06), Vector2::x()).is_none());
        // A chuck hardly narrower than the housing is no cue.
        assert!(narrower_end(&footprint(0.1, 0.1, 0.045), Vector2::x()).is_none());
    }

    #[test]
    fn from_behind_the_near_end_decides() {
        // The chuck hidden behind the housing: both reaches look alike, the near one is
        // short, so the near end is the back and the chuck leads away.
        let pts = body(0.07, 0.075);
        let (s, _) = chuck_sign(&pts, Vector2::zeros(), -Vector2::x(), Vector2::x(), 0.08).unwrap();
        assert!(s.x > 0.9, "{s:?}");
        // Too short a body for a drill is refused.
        let stub = body(0.04, 0.06);
        assert!(chuck_sign(&stub, Vector2::zeros(), Vector2::x(), Vector2::x(), 0.08).is_none());
    }
}
