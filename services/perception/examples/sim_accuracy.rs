//! Accuracy of both methods on the project's simulator, with the ground-truth box.
//!
//! `cargo run --release -p graspline-perception --example sim_accuracy -- [RANDOM_FRAMES] [BOX_GROW]`
//!
//! Paper scenario (level camera 0.22 m, 0.6 / 0.8 m, yaw 0..315, ideal depth) for drills
//! a, b and every mesh drill in data/drills; then the default random scenario
//! (structured-light noise, distractors, lying drills). `BOX_GROW` loosens the ground-truth
//! box by that fraction on every side (default 0).
use std::time::Instant;

use graspline_framedir::GroundTruth;
use graspline_perception::{
    DepthImage, EstimatorConfig, GraspEstimator, Method, PixelBox, metrics,
};
use graspline_sim::drill::{DrillSpec, default_drills_dir, find_mesh_drills};
use graspline_sim::scenario::{self, RandomOptions, RandomScenes};
use graspline_sim::{NoiseModel, Simulator};
use nalgebra::{Point3, Vector3};
use shared_types::CameraIntrinsics;

#[derive(Default)]
struct Stats {
    n: usize,
    fails: Vec<String>,
    pos_mm: Vec<f64>,
    ori_deg: Vec<f64>,
    ms: Vec<f64>,
}

impl Stats {
    fn pct(v: &[f64], p: f64) -> f64 {
        if v.is_empty() {
            return f64::NAN;
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[((s.len() - 1) as f64 * p).round() as usize]
    }
    fn line(&self, name: &str) -> String {
        let mut reasons: Vec<String> = self.fails.clone();
        reasons.sort();
        reasons.dedup();
        format!(
            "{name:<34} n {:4} ok {:5.1}%  pos mm p50 {:5.1} p95 {:5.1} max {:6.1}  ori deg p50 {:5.2} p95 {:6.2} max {:6.1}  ms p50 {:.3}{}",
            self.n,
            100.0 * (self.n - self.fails.len()) as f64 / self.n.max(1) as f64,
            Self::pct(&self.pos_mm, 0.5),
            Self::pct(&self.pos_mm, 0.95),
            Self::pct(&self.pos_mm, 1.0),
            Self::pct(&self.ori_deg, 0.5),
            Self::pct(&self.ori_deg, 0.95),
            Self::pct(&self.ori_deg, 1.0),
            Self::pct(&self.ms, 0.5),
            if reasons.is_empty() {
                String::new()
            } else {
                format!("  fails: {}", reasons.join(","))
            }
        )
    }
}

fn bbox(t: &GroundTruth, grow: f32) -> Option<PixelBox> {
    let b = t.drill.as_ref()?.bbox_xyxy.map(|v| v as f32);
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    Some(PixelBox {
        x0: b[0] - grow * w,
        y0: b[1] - grow * h,
        x1: b[2] + grow * w,
        y1: b[3] + grow * h,
    })
}

/// Runs one frame; returns (pos mm, ori deg) or the failure reason.
fn run(
    est: &mut GraspEstimator,
    depth: &[u16],
    k: &CameraIntrinsics,
    t: &GroundTruth,
    grow: f32,
    st: &mut Stats,
) -> Option<(f64, f64, char, f64)> {
    let d = t.drill.as_ref()?;
    let img = DepthImage {
        depth,
        intrinsics: k,
    };
    st.n += 1;
    let t0 = Instant::now();
    let r = est.estimate(&img, bbox(t, grow)?);
    st.ms.push(t0.elapsed().as_secs_f64() * 1e3);
    match r {
        Ok(g) => {
            let p = 1e3
                * metrics::position_error_m(
                    &g.position_m,
                    &Point3::from(d.grasp.expect("simulated truth has a grasp").position_m),
                );
            let o = metrics::orientation_error_deg(
                &g.chuck_axis,
                &Vector3::from(d.grasp.expect("simulated truth has a grasp").chuck_axis),
                &Vector3::from(t.floor_normal),
            );
            st.pos_mm.push(p);
            st.ori_deg.push(o);
            Some((
                p,
                o,
                if g.posture == graspline_perception::Posture::Lying {
                    'L'
                } else {
                    'S'
                },
                g.confidence,
            ))
        }
        Err(e) => {
            st.fails.push(e.reason().to_string());
            None
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let random_frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(300);
    let grow: f32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let verbose = std::env::var("VERBOSE").is_ok();
    let k = CameraIntrinsics::default();
    let mut sim = Simulator::new(k);
    let methods = [Method::Paper, Method::Robust];
    let mut ests: Vec<GraspEstimator> = methods
        .iter()
        .map(|&method| {
            GraspEstimator::new(EstimatorConfig {
                method,
                ..Default::default()
            })
        })
        .collect();

    let mut drills = vec![DrillSpec::A, DrillSpec::B];
    drills.extend(
        find_mesh_drills(&default_drills_dir())
            .expect("mesh drills")
            .into_iter()
            .map(DrillSpec::File),
    );
    println!("== paper scenario (ideal depth), box grown by {grow}");
    let skip_paper = std::env::var("NO_PAPER").is_ok();
    for spec in drills.iter().filter(|_| !skip_paper) {
        let scenes = scenario::paper(std::slice::from_ref(spec), NoiseModel::Ideal, k)
            .expect("paper scenes");
        let mut stats: Vec<Stats> = methods.iter().map(|_| Stats::default()).collect();
        let mut name = String::new();
        for scene in &scenes {
            let f = sim.render(scene);
            name = f
                .truth
                .drill
                .as_ref()
                .map(|d| d.name.clone())
                .unwrap_or_default();
            for (est, st) in ests.iter_mut().zip(stats.iter_mut()) {
                let r = run(est, &f.image.depth, &k, &f.truth, grow, st);
                if verbose {
                    println!(
                        "  {} {:?} {:?} -> {:?}",
                        est.config().method,
                        f.truth.params.get("distance_m"),
                        f.truth.params.get("yaw_deg"),
                        r
                    );
                }
            }
        }
        for (m, st) in methods.iter().zip(&stats) {
            println!("{}", st.line(&format!("{m} {name}")));
        }
    }

    println!("== random scenario: {random_frames} frames (structured light, distractors, lying)");
    // SEED and NOISE (ideal | structured-light) vary the random set (default 7, structured light).
    let env_seed = std::env::var("SEED").ok().and_then(|s| s.parse().ok());
    let noise: NoiseModel = std::env::var("NOISE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(NoiseModel::StructuredLight);
    let rs = RandomScenes::new(RandomOptions {
        seed: env_seed.unwrap_or(7),
        noise,
        ..Default::default()
    })
    .expect("random scenes");
    let mut all: Vec<Stats> = methods.iter().map(|_| Stats::default()).collect();
    let mut by_posture: Vec<[Stats; 2]> = methods.iter().map(|_| Default::default()).collect();
    for i in 0..random_frames {
        let scene = rs.scene(i).expect("random scene");
        let lying = matches!(
            scene.drill.as_ref().map(|d| d.posture),
            Some(graspline_sim::Posture::Lying)
        );
        let f = sim.render(&scene);
        for (mi, est) in ests.iter_mut().enumerate() {
            let r = run(est, &f.image.depth, &k, &f.truth, grow, &mut all[mi]);
            run(
                est,
                &f.image.depth,
                &k,
                &f.truth,
                grow,
                &mut by_posture[mi][lying as usize],
            );
            let bad = r.is_none_or(|(p, o, _, _)| p > 20.0 || o > 5.0);
            if methods[mi] == Method::Robust && (verbose || bad) {
                let fail = if r.is_none() {
                    all[mi].fails.last().cloned().unwrap_or_default()
                } else {
                    String::new()
                };
                println!(
                    "  frame {i} {} {} {} -> {}",
                    if lying { 'L' } else { 'S' },
                    f.truth
                        .drill
                        .as_ref()
                        .map(|d| d.name.as_str())
                        .unwrap_or("-"),
                    serde_json_params(&f.truth),
                    r.map_or(fail, |(p, o, post, c)| format!(
                        "pos {p:.1} ori {o:.1} {post} conf {c:.2}"
                    ))
                );
            }
        }
    }
    for (mi, m) in methods.iter().enumerate() {
        println!("{}", all[mi].line(&format!("{m} random all")));
        println!(
            "{}",
            by_posture[mi][0].line(&format!("{m} random standing"))
        );
        println!("{}", by_posture[mi][1].line(&format!("{m} random lying")));
    }
}

fn serde_json_params(t: &GroundTruth) -> String {
    let p = &t.params;
    let g = |k: &str| p.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    // Angle between the horizontal view (camera to grip) and the chuck: 0 = chuck away.
    let view_deg = t.drill.as_ref().map_or(f64::NAN, |d| {
        let n = Vector3::from(t.floor_normal);
        let flat = |v: Vector3<f64>| v - n * n.dot(&v);
        let (a, b) = (
            flat(Vector3::from(
                d.grasp.expect("simulated truth has a grasp").position_m,
            )),
            flat(Vector3::from(
                d.grasp.expect("simulated truth has a grasp").chuck_axis,
            )),
        );
        a.angle(&b).to_degrees()
    });
    format!(
        "view {view_deg:3.0} d {:.2} yaw {:.0} h {:.2} pitch {:.0} distr {}",
        g("distance_m"),
        g("yaw_deg"),
        g("camera_height_m"),
        g("pitch_deg"),
        g("distractors")
    )
}
