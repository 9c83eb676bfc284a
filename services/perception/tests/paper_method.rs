//! The paper's method on the analytic fixture shows the paper's character: small
//! orientation errors for the plain drill at most yaws, large ones for the side-handle
//! drill, and centimetre position bias (only the grip's near side is seen).
mod support;

use graspline_perception::{DepthImage, EstimatorConfig, GraspEstimator, Method, Posture, metrics};
use support::raycast::{DrillSpec, Scene, render};

fn errors(drill: DrillSpec) -> Vec<(f64, f64)> {
    let mut est = GraspEstimator::new(EstimatorConfig {
        method: Method::Paper,
        ..Default::default()
    });
    let mut out = Vec::new();
    for dist in [0.6, 0.8] {
        for yaw in (0..8).map(|i| 45.0 * i as f64) {
            let f = render(&Scene::paper(drill, dist, yaw));
            let g = est
                .estimate(
                    &DepthImage {
                        depth: &f.depth,
                        intrinsics: &f.intrinsics,
                    },
                    f.bbox,
                )
                .expect("the paper's method runs on every pattern");
            assert_eq!(g.posture, Posture::Standing);
            // It assumes a level camera: the floor is -y at the camera's height.
            assert!((g.floor_normal.y + 1.0).abs() < 1e-12);
            assert!(
                (g.floor_offset_m - 0.22).abs() < 0.003,
                "{}",
                g.floor_offset_m
            );
            out.push((
                metrics::position_error_m(&g.position_m, &f.grip_center),
                metrics::orientation_error_deg(&g.chuck_axis, &f.chuck_axis, &f.floor_normal),
            ));
        }
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn paper_method_has_the_papers_character() {
    let a = errors(DrillSpec::A);
    let b = errors(DrillSpec::B);
    // Type A: small orientation errors at most yaws.
    assert!(median(a.iter().map(|e| e.1).collect()) < 8.0);
    // ... and the eigenvector's sign right at all but the end-on views from behind.
    let a_ok = a.iter().filter(|e| e.1 < 10.0).count();
    assert!(a_ok >= 14, "type A within 10 deg at {a_ok} of 16 patterns");
    // Type B: the side handle pulls the chuck PCA far off at some yaws.
    assert!(b.iter().map(|e| e.1).fold(0.0, f64::max) > 20.0);
    // Position: the handle centroid of the near side only is biased by centimetres.
    for (p, _) in a.iter().chain(&b) {
        assert!((0.008..0.07).contains(p), "position error {p}");
    }
}
