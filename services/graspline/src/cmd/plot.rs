//! `graspline plot`: latency where people would rather look than read.
//!
//! From a recording (`graspline run --record`) every pose's stage times are in the file, so
//! the latency of each stage is recomputed frame by frame, exactly as the arm controller
//! does: a CDF per stage, latency over time, and the percentile table as JSON. From a
//! `graspline bench --json` report, whose percentiles are all it keeps: p50 / p90 / p99
//! per stage as bars. SVG (plotters' SVG backend: no font files needed).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use graspline_arm_controller::{Latencies, STAGES, durations};
use graspline_recording::{Recording, StageTimesRecord, topic};
use plotters::prelude::*;

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A recording (`.mcap`), a `graspline bench --json` report or a `graspline eval --json`
    /// report (error distributions and reliability).
    pub input: PathBuf,
    /// Directory for the SVGs (and, from a recording, latency.json).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: &PlotArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let written = if args.input.extension().is_some_and(|e| e == "mcap") {
        from_recording(&args.input, &args.out)?
    } else {
        let text = std::fs::read_to_string(&args.input)
            .with_context(|| format!("reading {}", args.input.display()))?;
        let report: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a bench JSON report", args.input.display()))?;
        if report.get("patterns").is_some() {
            let (title, samples) = super::eval_plot::samples_of_report(&report)?;
            super::eval_plot::draw(&samples, &title, &args.out)?
        } else {
            vec![from_bench(&report, &args.out)?]
        }
    };
    for w in written {
        eprintln!("wrote {}", w.display());
    }
    Ok(())
}

/// Stage times of the poses in `rec`, as the arm controller saw them.
fn stage_samples(rec: &Recording) -> anyhow::Result<Vec<StageTimesRecord>> {
    let times: Vec<StageTimesRecord> = rec.records(topic::STAGE_TIMES)?;
    if times.is_empty() {
        bail!(
            "{} has no stage times (no poses were recorded)",
            rec.path().display()
        );
    }
    Ok(times)
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(0, 0, 0),
];

/// The latency CDFs, latency over time and latency.json of a recording.
pub fn from_recording(path: &Path, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let rec = Recording::open(path).with_context(|| format!("opening {}", path.display()))?;
    let times = stage_samples(&rec)?;
    let mut lat = Latencies::new();
    // Per stage: (seconds since the first capture, milliseconds).
    let mut series: Vec<Vec<(f64, f64)>> = vec![Vec::new(); STAGES.len()];
    let t0 = times
        .iter()
        .map(|t| t.capture_ns)
        .filter(|&c| c > 0)
        .min()
        .unwrap_or(0);
    for t in &times {
        let s = t.stamps();
        lat.record(&s, t.recorder_received_ns);
        let at_s = t.capture_ns.saturating_sub(t0) as f64 * 1e-9;
        for (i, d) in durations(&s, t.recorder_received_ns)
            .into_iter()
            .enumerate()
        {
            if let Some(us) = d {
                series[i].push((at_s, us as f64 / 1000.0));
            }
        }
    }
    let table: BTreeMap<&str, _> = lat.all().into_iter().collect();
    let json_path = out.join("latency.json");
    std::fs::write(
        &json_path,
        serde_json::to_vec_pretty(&serde_json::json!({
            "source": path.display().to_string(),
            "poses": times.len(),
            "stages_us": table,
        }))?,
    )?;

    let cdf_path = out.join("latency_cdf.svg");
    let p999 = table.get("e2e").map_or(1, |p| p.p999.max(1)) as f64 / 1000.0;
    {
        let root = SVGBackend::new(&cdf_path, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Latency per stage, {} poses ({})",
                    times.len(),
                    file_name(path)
                ),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..p999 * 1.05, 0f64..1.0)?;
        chart
            .configure_mesh()
            .x_desc("latency (ms)")
            .y_desc("fraction of poses")
            .draw()?;
        for (i, name) in STAGES.iter().enumerate() {
            let mut v: Vec<f64> = series[i].iter().map(|p| p.1).collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            let n = v.len() as f64;
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    v.iter().enumerate().map(|(k, &x)| (x, (k + 1) as f64 / n)),
                    c.stroke_width(if *name == "e2e" { 3 } else { 2 }),
                ))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }

    let time_path = out.join("latency_over_time.svg");
    {
        let shown = ["detect", "estimate", "e2e"];
        let t_max = series
            .iter()
            .flatten()
            .map(|p| p.0)
            .fold(0.0, f64::max)
            .max(1e-3);
        let root = SVGBackend::new(&time_path, (900, 460)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Latency over time ({})", file_name(path)),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..t_max, 0f64..p999 * 1.1)?;
        chart
            .configure_mesh()
            .x_desc("time since the first frame (s)")
            .y_desc("latency (ms)")
            .draw()?;
        for (i, name) in STAGES.iter().enumerate().filter(|(_, n)| shown.contains(n)) {
            let c = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    series[i].iter().copied(),
                    c.stroke_width(1),
                ))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(vec![json_path, cdf_path, time_path])
}

/// p50 / p90 / p99 per stage of a bench report, as grouped bars.
pub fn from_bench(report: &serde_json::Value, out: &Path) -> anyhow::Result<PathBuf> {
    let mut rows: Vec<(String, [f64; 3])> = Vec::new();
    let get = |v: &serde_json::Value| {
        ["p50", "p90", "p99"]
            .map(|k| v.get(k).and_then(serde_json::Value::as_f64).unwrap_or(0.0) / 1000.0)
    };
    let stages = report
        .get("stages_us")
        .and_then(serde_json::Value::as_object)
        .context("not a bench report: no stages_us")?;
    for name in STAGES.iter().filter(|s| **s != "e2e") {
        if let Some(v) = stages.get(*name) {
            rows.push((name.to_string(), get(v)));
        }
    }
    if let Some(v) = report.get("e2e_us") {
        rows.push(("e2e".into(), get(v)));
    }
    let top = rows.iter().flat_map(|r| r.1).fold(0.0, f64::max).max(0.1);
    let path = out.join("latency_percentiles.svg");
    let root = SVGBackend::new(&path, (960, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let fps = report
        .get("fps")
        .and_then(serde_json::Value::as_f64)
        .unwrap_or(0.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("graspline bench, {fps} fps: latency per stage"),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..rows.len() as f64, 0f64..top * 1.1)?;
    let names: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(rows.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 && i < names.len() {
                names[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc("latency (ms)")
        .draw()?;
    for (k, label) in ["p50", "p90", "p99"].iter().enumerate() {
        let c = COLOURS[k];
        chart
            .draw_series(rows.iter().enumerate().map(|(i, r)| {
                let x0 = i as f64 + 0.12 + k as f64 * 0.26;
                Rectangle::new([(x0, 0.0), (x0 + 0.24, r.1[k])], c.filled())
            }))?
            .label(*label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    drop(chart);
    drop(root);
    Ok(path)
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use graspline_recording::{Compression, RecordingWriter};
    use shared_types::messages::{GraspPose, Pose3, PoseStatus, StageStamps};

    #[test]
    fn a_recording_gives_the_arm_controllers_percentiles_and_two_plots() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        let mut w = RecordingWriter::create(&path, Compression::None, 0, Pose3::IDENTITY).unwrap();
        let mut lat = Latencies::new();
        for i in 0..50u64 {
            let c = 1_000_000_000 + i * 33_000_000;
            let s = StageStamps {
                capture_ns: c,
                ingest_sent_ns: c + 500_000,
                detector_received_ns: c + 600_000,
                detector_sent_ns: c + 6_000_000 + i * 10_000,
                estimator_frame_ns: c + 700_000,
                estimator_detections_ns: c + 6_200_000 + i * 10_000,
                estimator_sent_ns: c + 7_500_000 + i * 10_000,
            };
            let received = s.estimator_sent_ns + 150_000;
            lat.record(&s, received);
            w.pose(&GraspPose::failed(i, PoseStatus::OK, "", s), received)
                .unwrap();
        }
        w.finish().unwrap();
        let out = dir.path().join("plots");
        std::fs::create_dir_all(&out).unwrap();
        let files = from_recording(&path, &out).unwrap();
        assert_eq!(files.len(), 3);
        let j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("latency.json")).unwrap()).unwrap();
        let e2e = &j["stages_us"]["e2e"];
        assert_eq!(e2e["p50"].as_u64().unwrap(), lat.get("e2e").p50);
        assert_eq!(e2e["count"].as_u64().unwrap(), 50);
        let svg = std::fs::read_to_string(out.join("latency_cdf.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("e2e") && svg.contains("detect"));
    }

    #[test]
    fn a_bench_report_gives_percentile_bars_and_anything_else_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let report = serde_json::json!({
            "fps": 30.0,
            "stages_us": {"detect": {"p50": 5000, "p90": 6000, "p99": 9000}},
            "e2e_us": {"p50": 9000, "p90": 11000, "p99": 15000},
        });
        let p = from_bench(&report, dir.path()).unwrap();
        let svg = std::fs::read_to_string(p).unwrap();
        assert!(svg.contains("p99") && svg.contains("detect"));
        assert!(from_bench(&serde_json::json!({"fps": 30}), dir.path()).is_err());
    }
}
