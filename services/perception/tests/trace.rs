//! `estimate_traced`: the same result as `estimate`, and a trace whose roles agree with the
//! pose it came with.
mod support;

use graspline_perception::{
    DepthImage, EstimatorConfig, GraspEstimator, Method, PixelBox, PointRole, Posture,
};
use support::raycast::{DrillSpec, Frame, Scene, render};

fn depth(f: &Frame) -> DepthImage<'_> {
    DepthImage {
        depth: &f.depth,
        intrinsics: &f.intrinsics,
    }
}

fn count(points: &[graspline_perception::TracedPoint], role: PointRole) -> usize {
    points.iter().filter(|p| p.role == role).count()
}

#[test]
fn traced_result_is_the_estimate_and_roles_follow_the_standing_split() {
    let frames = [
        render(&Scene::paper(DrillSpec::A, 0.7, 45.0)),
        render(&Scene::paper(DrillSpec::B, 0.8, 270.0)),
    ];
    let mut plain = GraspEstimator::new(EstimatorConfig::default());
    let mut traced = GraspEstimator::new(EstimatorConfig::default());
    for (i, f) in frames.iter().enumerate() {
        let bbox = f.loose_bbox(0.05);
        let want = plain.estimate(&depth(f), bbox);
        let (got, trace) = traced.estimate_traced(&depth(f), bbox);
        assert_eq!(got, want, "frame {i}");
        // And the traced estimator's next plain estimate is unaffected by the trace.
        assert_eq!(traced.estimate(&depth(f), bbox), want, "frame {i}");
        let est = want.unwrap_or_else(|e| panic!("frame {i}: {e}"));
        assert_eq!(est.posture, Posture::Standing);
        let plane = trace.support_plane.expect("a support plane");
        assert!(plane.normal.dot(&est.floor_normal) > 0.999_999, "frame {i}");
        assert!(
            (plane.offset_m - est.floor_offset_m).abs() < 1e-9,
            "frame {i}"
        );
        // The grip centre is at the middle of the band's height.
        let (lo, hi) = trace.grip_band_m.expect("a grip band");
        let grip_h = plane.normal.dot(&est.position_m.coords) + plane.offset_m;
        assert!(
            (grip_h - 0.5 * (lo + hi)).abs() < 1e-6,
            "frame {i}: {grip_h} vs {lo}..{hi}"
        );
        let p = &trace.points;
        for role in [
            PointRole::SupportPlane,
            PointRole::Battery,
            PointRole::Grip,
            PointRole::Body,
        ] {
            assert!(
                count(p, role) > 20,
                "frame {i}: {role:?} {}",
                count(p, role)
            );
        }
        assert_eq!(count(p, PointRole::Drill), 0, "frame {i}");
        // Body points are above the grip points, the grip above the battery.
        let mean_h = |role| {
            let (s, n) = p
                .iter()
                .filter(|q| q.role == role)
                .fold((0.0, 0), |(s, n), q| {
                    let h = plane.normal.dot(&q.position_m.cast::<f64>()) + plane.offset_m;
                    (s + h, n + 1)
                });
            s / n as f64
        };
        assert!(mean_h(PointRole::Body) > mean_h(PointRole::Grip));
        assert!(mean_h(PointRole::Grip) > mean_h(PointRole::Battery));
        assert!(mean_h(PointRole::SupportPlane).abs() < 0.01);
    }
}

#[test]
fn lying_drill_points_are_drill_without_a_band() {
    let f = render(&Scene {
        camera_height_m: 0.6,
        pitch_down_deg: None,
        lying: true,
        ..Scene::paper(DrillSpec::A, 0.7, 30.0)
    });
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    let (result, trace) = est.estimate_traced(&depth(&f), f.loose_bbox(0.05));
    let g = result.expect("a lying pose");
    assert_eq!(g.posture, Posture::Lying);
    assert!(trace.grip_band_m.is_none());
    assert!(count(&trace.points, PointRole::Drill) > 50);
    assert_eq!(count(&trace.points, PointRole::Grip), 0);
}

#[test]
fn refused_input_has_an_empty_trace_and_paper_has_points_only() {
    let f = render(&Scene::paper(DrillSpec::A, 0.7, 45.0));
    let mut est = GraspEstimator::new(EstimatorConfig::default());
    // A first frame fills the buffers; a refused box must not show them.
    let _ = est.estimate_traced(&depth(&f), f.loose_bbox(0.05));
    let empty = PixelBox {
        x0: 10.0,
        y0: 10.0,
        x1: 5.0,
        y1: 20.0,
    };
    let (r, trace) = est.estimate_traced(&depth(&f), empty);
    assert!(r.is_err());
    assert!(trace.points.is_empty() && trace.support_plane.is_none());

    let mut paper = GraspEstimator::new(EstimatorConfig {
        method: Method::Paper,
        ..EstimatorConfig::default()
    });
    let bbox = f.loose_bbox(0.05);
    let want = GraspEstimator::new(EstimatorConfig {
        method: Method::Paper,
        ..EstimatorConfig::default()
    })
    .estimate(&depth(&f), bbox);
    let (got, trace) = paper.estimate_traced(&depth(&f), bbox);
    assert_eq!(got, want);
    assert!(trace.points.len() > 100);
    assert!(trace.points.iter().all(|p| p.role == PointRole::Other));
    assert!(trace.support_plane.is_none());
}

#[test]
fn a_pose_in_a_grown_box_is_traced_in_that_box() {
    // Drill A's box with its lower half cut off, the battery with it: every fit in it
    // refuses and the pose is fitted in the box grown down to the floor.
    let f = render(&Scene::paper(DrillSpec::A, 0.7, 45.0));
    let mut bbox = f.loose_bbox(0.05);
    bbox.y1 -= 0.5 * (bbox.y1 - bbox.y0);
    let mut plain = GraspEstimator::new(EstimatorConfig::default());
    let mut traced = GraspEstimator::new(EstimatorConfig::default());
    let want = plain.estimate(&depth(&f), bbox);
    let (got, trace) = traced.estimate_traced(&depth(&f), bbox);
    assert_eq!(got, want);
    let est = want.expect("posed from the grown box");
    let [_, _, _, v1] = est
        .evidence
        .and_then(|e| e.grown_box_px)
        .expect("fitted in a grown box");
    assert!(v1 as f32 > bbox.y1 + 10.0, "{v1} vs {}", bbox.y1);
    // The battery lies below the box as given: the trace is of the grown one.
    assert!(count(&trace.points, PointRole::Battery) > 20);
    assert!(count(&trace.points, PointRole::Grip) > 20);
}
