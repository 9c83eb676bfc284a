//! The paper's Tables 3-6 (error per yaw and distance) with our figures beside its own.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Deserialize;

use super::eval::Pattern;

#[derive(Debug, Deserialize)]
pub struct PaperPattern {
    pub drill: String,
    pub distance_m: f64,
    pub yaw_deg: f64,
    pub position_error_m: Option<f64>,
    pub orientation_error_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
pub struct PaperTables {
    pub patterns: Vec<PaperPattern>,
}

impl PaperTables {
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    fn cell(&self, drill: &str, distance_m: f64, yaw_deg: f64) -> Option<&PaperPattern> {
        self.patterns.iter().find(|p| {
            p.drill == drill
                && (p.distance_m - distance_m).abs() < 1e-6
                && (p.yaw_deg - yaw_deg).abs() < 1e-6
        })
    }
}

/// The repository's copy of the paper's tables (`data/paper/paper_tables.json`), found from
/// any working directory; `$GRASPLINE_PAPER_TABLES` overrides it.
pub fn default_path() -> PathBuf {
    graspline_assets::default_path(graspline_assets::Asset::PaperTables)
}

/// Which of the paper's drills a drill of ours is compared with: B (side handle) or A.
fn paper_drill(name: &str, side_handle: bool) -> &'static str {
    if name == "b" || side_handle { "B" } else { "A" }
}

/// One position and one orientation table per drill, for the frames that carry the paper's
/// `distance_m` and `yaw_deg` parameters (the paper scenario); nothing for other sets.
pub fn render(patterns: &[Pattern], paper: Option<&PaperTables>, method: &str) -> String {
    let mut by_drill: BTreeMap<&str, Vec<&Pattern>> = BTreeMap::new();
    for p in patterns
        .iter()
        .filter(|p| p.params.get("scenario").and_then(|v| v.as_str()) == Some("paper"))
    {
        by_drill.entry(p.drill.as_str()).or_default().push(p);
    }
    let mut out = String::new();
    for (drill, rows) in by_drill {
        let side_handle = rows
            .iter()
            .any(|p| p.params.get("side_handle").and_then(|v| v.as_bool()) == Some(true));
        let theirs = paper_drill(drill, side_handle);
        for (what, unit, digits, get, get_paper) in [
            (
                "position error",
                "m",
                4usize,
                (|p: &Pattern| p.position_error_m) as fn(&Pattern) -> Option<f64>,
                (|p: &PaperPattern| p.position_error_m) as fn(&PaperPattern) -> Option<f64>,
            ),
            (
                "orientation error",
                "deg",
                2,
                |p: &Pattern| p.orientation_error_deg,
                |p: &PaperPattern| p.orientation_error_deg,
            ),
        ] {
            let _ = writeln!(
                out,
                "\n{what} [{unit}], drill {drill} ({method}) beside the paper's drill {theirs}"
            );
            let _ = writeln!(
                out,
                "{:>7} | {:>9} {:>9} | {:>9} {:>9}",
                "yaw", "ours 0.6", "paper 0.6", "ours 0.8", "paper 0.8"
            );
            let mut yaws: Vec<f64> = rows
                .iter()
                .filter_map(|p| p.params.get("yaw_deg")?.as_f64())
                .collect();
            yaws.sort_by(f64::total_cmp);
            yaws.dedup();
            for yaw in yaws {
                let _ = write!(out, "{yaw:>7.0} |");
                for dist in [0.6, 0.8] {
                    let ours = rows.iter().find(|p| {
                        p.params.get("yaw_deg").and_then(|v| v.as_f64()) == Some(yaw)
                            && p.params
                                .get("distance_m")
                                .and_then(|v| v.as_f64())
                                .is_some_and(|d| (d - dist).abs() < 1e-6)
                    });
                    let ours = match ours {
                        Some(p) => get(p).map_or_else(
                            || p.failure.clone().unwrap_or_else(|| "-".into()),
                            |v| format!("{v:.digits$}"),
                        ),
                        None => "".into(),
                    };
                    let their = paper
                        .and_then(|t| t.cell(theirs, dist, yaw))
                        .and_then(get_paper);
                    let their = their.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"));
                    let _ = write!(out, " {ours:>9.9} {their:>9} |");
                }
                out.push('\n');
            }
        }
    }
    out
}
