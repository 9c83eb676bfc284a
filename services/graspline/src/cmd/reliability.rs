//! The confidence reliability table of `graspline eval`: per confidence bin, how many poses
//! and what share of them were within 2 cm and 10 deg; and its picture.

use std::path::Path;

use anyhow::Context;
use serde::Serialize;

use super::eval::Pattern;

/// What "good" means for a pose: the and the calibration's definition.
pub const GOOD_POSITION_M: f64 = 0.02;
pub const GOOD_ORIENTATION_DEG: f64 = 10.0;
/// What a pose must never be at or above the arm's confidence threshold.
pub const GROSS_POSITION_M: f64 = 0.05;
pub const GROSS_ORIENTATION_DEG: f64 = 20.0;
/// The arm controller's default `min_confidence`: the threshold the table is read at.
fn arm_threshold() -> f64 {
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

fn errors(p: &Pattern) -> Option<(f64, f64, f64)> {
    Some((p.confidence?, p.position_error_m?, p.orientation_error_deg?))
}

fn good(pos_m: f64, ori_deg: f64) -> bool {
    pos_m <= GOOD_POSITION_M && ori_deg <= GOOD_ORIENTATION_DEG
}

/// Share of `sel` (confidence, position error, orientation error) that is good.
fn share_good(sel: &[&(f64, f64, f64)]) -> Option<f64> {
    (!sel.is_empty())
        .then(|| sel.iter().filter(|(_, p, o)| good(*p, *o)).count() as f64 / sel.len() as f64)
}

pub fn table(patterns: &[Pattern]) -> Reliability {
    let posed: Vec<(f64, f64, f64)> = patterns.iter().filter_map(errors).collect();
    let bins = (0..BINS)
        .map(|i| {
            let (from, to) = (i as f64 / BINS as f64, (i + 1) as f64 / BINS as f64);
            let last = i + 1 == BINS;
            let sel: Vec<_> = posed
                .iter()
                .filter(|(c, _, _)| *c >= from && (*c < to || last))
                .collect();
            let n = sel.len();
            Bin {
                from,
                to,
                count: n,
                share_good: share_good(&sel),
                mean_confidence: (n > 0)
                    .then(|| sel.iter().map(|(c, _, _)| c).sum::<f64>() / n as f64),
            }
        })
        .collect();
    let threshold = arm_threshold();
    let at: Vec<_> = posed.iter().filter(|(c, _, _)| *c >= threshold).collect();
    Reliability {
        bins,
        at_threshold: at.len(),
        at_threshold_share_good: share_good(&at),
        at_threshold_gross: at
            .iter()
            .filter(|(_, p, o)| *p > GROSS_POSITION_M || *o > GROSS_ORIENTATION_DEG)
            .count(),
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

/// A reliability diagram: per bin, a bar of the share within 2 cm / 10 deg (blue; its
/// width grows with the bin's share of the poses), the diagonal a calibrated confidence
/// follows (grey), and lines at the arm's threshold and at 95 % (red). The numbers are in
/// the JSON report.
pub fn draw(r: &Reliability, path: &Path) -> anyhow::Result<()> {
    const W: u32 = 400;
    const H: u32 = 400;
    const M: u32 = 20;
    let mut img = image::RgbImage::from_pixel(W, H, image::Rgb([255, 255, 255]));
    let plot = (W - 2 * M) as f64;
    let x_px = |v: f64| M + (v.clamp(0.0, 1.0) * plot) as u32;
    let y_px = |v: f64| H - M - (v.clamp(0.0, 1.0) * plot) as u32;
    let total = r.bins.iter().map(|b| b.count).sum::<usize>().max(1) as f64;
    for b in &r.bins {
        let Some(share) = b.share_good else { continue };
        let width = (b.to - b.from) * (0.3 + 0.7 * (b.count as f64 / total).sqrt());
        let mid = 0.5 * (b.from + b.to);
        for x in x_px(mid - width / 2.0)..x_px(mid + width / 2.0) {
            for y in y_px(share)..(H - M) {
                img.put_pixel(x, y, image::Rgb([70, 110, 200]));
            }
        }
    }
    for i in 0..=plot as u32 {
        let v = i as f64 / plot;
        img.put_pixel(
            x_px(v).min(W - 1),
            y_px(v).min(H - 1),
            image::Rgb([120, 120, 120]),
        );
        img.put_pixel(
            x_px(arm_threshold()),
            y_px(v).min(H - 1),
            image::Rgb([200, 60, 60]),
        );
        img.put_pixel(x_px(v).min(W - 1), y_px(0.95), image::Rgb([200, 60, 60]));
        img.put_pixel(x_px(v).min(W - 1), H - M, image::Rgb([0, 0, 0]));
        img.put_pixel(M, y_px(v).min(H - 1), image::Rgb([0, 0, 0]));
    }
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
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
        let dir = tempfile::tempdir().unwrap();
        draw(&r, &dir.path().join("r.png")).unwrap();
        assert!(dir.path().join("r.png").metadata().unwrap().len() > 100);
    }
}
