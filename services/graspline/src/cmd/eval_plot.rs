//! `graspline eval --plot DIR` (and `graspline plot EVAL.json`): the error distributions and
//! the confidence reliability curve, drawn from the same per-frame results the JSON report
//! holds, so a plot redrawn from an old report matches the run that made it.
//!
//! - `position_error_cdf.svg`, `orientation_error_cdf.svg`: the share of poses within each
//!   error, for every pose and for those at or above the arm's confidence threshold (the
//!   ones the arm would take), with the "good" and "gross" limits marked;
//! - `error_vs_confidence.svg`: each pose's position error against its confidence, a dot
//!   per pose, so a confident gross error stands out;
//! - `reliability.svg`: per confidence bin, the share within 2 cm / 10 deg against the
//!   bin's mean confidence, beside the diagonal a calibrated confidence follows.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use plotters::prelude::*;

use super::reliability::{
    GOOD_ORIENTATION_DEG, GOOD_POSITION_M, GROSS_ORIENTATION_DEG, GROSS_POSITION_M, Reliability,
    Sample, arm_threshold,
};

const ALL: RGBColor = RGBColor(31, 119, 180);
const TAKEN: RGBColor = RGBColor(214, 39, 40);
const LIMIT: RGBColor = RGBColor(120, 120, 120);

/// The samples of an `eval --json` report (its `patterns`), for `graspline plot`.
pub fn samples_of_report(report: &serde_json::Value) -> anyhow::Result<(String, Vec<Sample>)> {
    let patterns = report
        .get("patterns")
        .and_then(serde_json::Value::as_array)
        .context("not an eval report: no patterns")?;
    let f = |p: &serde_json::Value, k: &str| p.get(k).and_then(serde_json::Value::as_f64);
    let samples = patterns
        .iter()
        .filter_map(|p| {
            Some(Sample {
                confidence: f(p, "confidence")?,
                position_error_m: f(p, "position_error_m")?,
                orientation_error_deg: f(p, "orientation_error_deg")?,
            })
        })
        .collect();
    let s = |k: &str| report.get(k).and_then(serde_json::Value::as_str);
    let title = format!(
        "{} / {} / {} boxes",
        s("scenario").unwrap_or("?"),
        s("method").unwrap_or("?"),
        s("boxes").unwrap_or("?")
    );
    Ok((title, samples))
}

/// Draws the four plots into `out` (which must exist) and returns their paths.
pub fn draw(samples: &[Sample], title: &str, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    if samples.is_empty() {
        bail!("no pose with grasp truth to plot errors of ({title})");
    }
    let threshold = arm_threshold();
    let taken: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.confidence >= threshold)
        .collect();
    let all: Vec<&Sample> = samples.iter().collect();
    let pos = out.join("position_error_cdf.svg");
    cdf(
        &pos,
        &format!("Position error, {title}"),
        "position error (cm)",
        [(&all, "all poses"), (&taken, "confidence >= threshold")],
        |s| s.position_error_m * 100.0,
        [GOOD_POSITION_M * 100.0, GROSS_POSITION_M * 100.0],
        threshold,
    )?;
    let ori = out.join("orientation_error_cdf.svg");
    cdf(
        &ori,
        &format!("Orientation error, {title}"),
        "orientation error (deg)",
        [(&all, "all poses"), (&taken, "confidence >= threshold")],
        |s| s.orientation_error_deg,
        [GOOD_ORIENTATION_DEG, GROSS_ORIENTATION_DEG],
        threshold,
    )?;
    let scatter = out.join("error_vs_confidence.svg");
    error_vs_confidence(&scatter, title, samples, threshold)?;
    let rel = out.join("reliability.svg");
    reliability(
        &rel,
        title,
        &super::reliability::table_of(samples),
        threshold,
    )?;
    Ok(vec![pos, ori, scatter, rel])
}

/// Where a CDF's x axis ends: past the gross limit, and past the 98th percentile, so one
/// wild pose does not squash the curve (the share beyond the axis is in the legend).
fn x_end(values: &[f64], gross: f64) -> f64 {
    let p98 = values[((values.len() - 1) as f64 * 0.98) as usize];
    (gross * 1.5).max(p98 * 1.1)
}

fn cdf(
    path: &Path,
    caption: &str,
    x_desc: &str,
    sets: [(&[&Sample], &str); 2],
    value: impl Fn(&Sample) -> f64,
    [good, gross]: [f64; 2],
    threshold: f64,
) -> anyhow::Result<()> {
    let sorted: Vec<Vec<f64>> = sets
        .iter()
        .map(|(s, _)| {
            let mut v: Vec<f64> = s.iter().map(|s| value(s)).collect();
            v.sort_by(f64::total_cmp);
            v
        })
        .collect();
    let end = x_end(&sorted[0], gross);
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..end, 0f64..1.0)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("fraction of poses within")
        .draw()?;
    let unit = x_desc
        .rsplit_once('(')
        .map_or("", |(_, u)| u.trim_end_matches(')'));
    for (limit, name) in [(good, "good"), (gross, "gross")] {
        chart
            .draw_series(DashedLineSeries::new(
                [(limit, 0.0), (limit, 1.0)],
                6,
                4,
                LIMIT.stroke_width(1),
            ))?
            .label(format!("{name}: {limit} {unit}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], LIMIT));
    }
    for ((v, (_, label)), colour) in sorted.iter().zip(sets.iter()).zip([ALL, TAKEN]) {
        if v.is_empty() {
            continue;
        }
        let n = v.len() as f64;
        let within_good = v.iter().filter(|&&x| x <= good).count() as f64 / n;
        let beyond_gross = v.iter().filter(|&&x| x > gross).count();
        let label = if *label == "all poses" {
            format!(
                "all {} poses: {:.3} good, {beyond_gross} gross",
                v.len(),
                within_good
            )
        } else {
            format!(
                "{} at confidence >= {threshold}: {:.3} good, {beyond_gross} gross",
                v.len(),
                within_good
            )
        };
        chart
            .draw_series(LineSeries::new(
                v.iter()
                    .enumerate()
                    .map(|(k, &x)| (x.min(end), (k + 1) as f64 / n)),
                colour.stroke_width(2),
            ))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn error_vs_confidence(
    path: &Path,
    title: &str,
    samples: &[Sample],
    threshold: f64,
) -> anyhow::Result<()> {
    let mut cm: Vec<f64> = samples.iter().map(|s| s.position_error_m * 100.0).collect();
    cm.sort_by(f64::total_cmp);
    let top = x_end(&cm, GROSS_POSITION_M * 100.0);
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Position error against confidence, {title}"),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..1.0, 0f64..top)?;
    chart
        .configure_mesh()
        .x_desc("confidence")
        .y_desc("position error (cm; beyond the axis drawn on it)")
        .draw()?;
    chart.draw_series(DashedLineSeries::new(
        [(threshold, 0.0), (threshold, top)],
        6,
        4,
        TAKEN.stroke_width(1),
    ))?;
    for limit in [GOOD_POSITION_M * 100.0, GROSS_POSITION_M * 100.0] {
        chart.draw_series(DashedLineSeries::new(
            [(0.0, limit), (1.0, limit)],
            6,
            4,
            LIMIT.stroke_width(1),
        ))?;
    }
    chart.draw_series(samples.iter().map(|s| {
        let colour = if s.gross() { TAKEN } else { ALL };
        Circle::new(
            (
                s.confidence.clamp(0.0, 1.0),
                (s.position_error_m * 100.0).min(top),
            ),
            2,
            colour.mix(0.6).filled(),
        )
    }))?;
    root.present()?;
    Ok(())
}

fn reliability(path: &Path, title: &str, r: &Reliability, threshold: f64) -> anyhow::Result<()> {
    let root = SVGBackend::new(path, (620, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Reliability, {title}"), ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..1.0, 0f64..1.0)?;
    chart
        .configure_mesh()
        .x_desc("confidence")
        .y_desc("share within 2 cm / 10 deg")
        .draw()?;
    chart
        .draw_series(LineSeries::new([(0.0, 0.0), (1.0, 1.0)], LIMIT))?
        .label("calibrated")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], LIMIT));
    chart.draw_series(DashedLineSeries::new(
        [(threshold, 0.0), (threshold, 1.0)],
        6,
        4,
        TAKEN.stroke_width(1),
    ))?;
    let total = r.bins.iter().map(|b| b.count).sum::<usize>().max(1) as f64;
    chart.draw_series(r.bins.iter().filter_map(|b| {
        let share = b.share_good?;
        Some(Rectangle::new(
            [(b.from + 0.01, 0.0), (b.to - 0.01, share)],
            ALL.mix(0.25 + 0.75 * (b.count as f64 / total).sqrt())
                .filled(),
        ))
    }))?;
    let points: Vec<(f64, f64)> = r
        .bins
        .iter()
        .filter_map(|b| Some((b.mean_confidence?, b.share_good?)))
        .collect();
    chart
        .draw_series(LineSeries::new(
            points.iter().copied(),
            BLACK.stroke_width(2),
        ))?
        .label("per bin (bar shade: share of poses)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
    chart.draw_series(r.bins.iter().filter(|b| b.count > 0).map(|b| {
        Text::new(
            b.count.to_string(),
            (b.from + 0.02, b.share_good.unwrap_or(0.0).max(0.03) + 0.02),
            ("sans-serif", 12),
        )
    }))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(c: f64, p: f64, o: f64) -> Sample {
        Sample {
            confidence: c,
            position_error_m: p,
            orientation_error_deg: o,
        }
    }

    #[test]
    fn four_plots_name_their_shares_and_a_report_without_poses_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let report = serde_json::json!({
            "scenario": "random", "method": "robust", "boxes": "oracle",
            "patterns": [
                {"confidence": 0.9, "position_error_m": 0.01, "orientation_error_deg": 3.0},
                {"confidence": 0.8, "position_error_m": 0.30, "orientation_error_deg": 90.0},
                {"confidence": 0.2, "position_error_m": 0.03, "orientation_error_deg": 8.0},
                {"confidence": null, "position_error_m": null, "orientation_error_deg": null},
            ]
        });
        let (title, samples) = samples_of_report(&report).unwrap();
        assert_eq!(samples.len(), 3);
        let files = draw(&samples, &title, dir.path()).unwrap();
        assert_eq!(files.len(), 4);
        let pos = std::fs::read_to_string(dir.path().join("position_error_cdf.svg")).unwrap();
        // Two of three posed within 5 cm, one of them good; two at the threshold, one gross.
        assert!(pos.contains("all 3 poses: 0.333 good, 1 gross"), "{pos}");
        assert!(
            pos.contains("2 at confidence &gt;= 0.5: 0.500 good, 1 gross"),
            "{pos}"
        );
        assert!(draw(&[], "x", dir.path()).is_err());
        assert!(samples_of_report(&serde_json::json!({"fps": 30})).is_err());
    }

    #[test]
    fn a_cdf_axis_ends_past_the_gross_limit_and_the_98th_percentile() {
        let mut v: Vec<f64> = (0..100).map(f64::from).collect();
        assert_eq!(x_end(&v, 10.0), 97.0 * 1.1);
        v.truncate(3);
        assert_eq!(x_end(&v, 10.0), 15.0);
        let s = sample(0.6, 0.051, 1.0);
        assert!(s.gross() && !s.good());
    }
}
