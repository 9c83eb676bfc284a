//! Bad input gives an error with a stable reason, never a panic or a made-up pose.
mod support;

use graspline_perception::{
    DepthImage, EstimateError, EstimatorConfig, GraspEstimator, Method, PixelBox, Refusal,
};
use support::raycast::{DrillSpec, Scene, render};

fn both() -> [GraspEstimator; 2] {
    [Method::Paper, Method::Robust].map(|method| {
        GraspEstimator::new(EstimatorConfig {
            method,
            ..Default::default()
        })
    })
}

#[test]
fn errors_for_bad_input() {
    let f = render(&Scene::paper(DrillSpec::A, 0.7, 45.0));
    let k = f.intrinsics;
    let img = DepthImage {
        depth: &f.depth,
        intrinsics: &k,
    };
    let zeros = vec![0u16; f.depth.len()];
    for mut est in both() {
        let short = DepthImage {
            depth: &f.depth[1..],
            intrinsics: &k,
        };
        let e = est.estimate(&short, f.bbox).unwrap_err();
        assert_eq!(e.reason(), "depth_size_mismatch");
        let nan = PixelBox {
            x0: f32::NAN,
            ..f.bbox
        };
        assert_eq!(
            est.estimate(&img, nan).unwrap_err(),
            EstimateError::EmptyBox
        );
        let flipped = PixelBox {
            x0: f.bbox.x1,
            x1: f.bbox.x0,
            ..f.bbox
        };
        assert_eq!(
            est.estimate(&img, flipped).unwrap_err().reason(),
            "empty_box"
        );
        let outside = PixelBox {
            x0: 700.0,
            y0: 10.0,
            x1: 800.0,
            y1: 90.0,
        };
        assert_eq!(
            est.estimate(&img, outside).unwrap_err().reason(),
            "box_outside_image"
        );
        let empty = DepthImage {
            depth: &zeros,
            intrinsics: &k,
        };
        assert_eq!(
            est.estimate(&empty, f.bbox).unwrap_err().reason(),
            "no_valid_depth"
        );
        let mut bad_k = k;
        bad_k.fx = 0.0;
        let e = est
            .estimate(
                &DepthImage {
                    depth: &f.depth,
                    intrinsics: &bad_k,
                },
                f.bbox,
            )
            .unwrap_err();
        assert_eq!(e.reason(), "invalid_intrinsics");
    }
}

#[test]
fn box_over_empty_floor_is_refused() {
    let f = render(&Scene {
        camera_height_m: 0.6,
        pitch_down_deg: Some(30.0),
        ..Scene::paper(DrillSpec::A, 0.9, 0.0)
    });
    let img = DepthImage {
        depth: &f.depth,
        intrinsics: &f.intrinsics,
    };
    // Bottom-left corner of the image: floor only.
    let floor = PixelBox {
        x0: 20.0,
        y0: 380.0,
        x1: 140.0,
        y1: 470.0,
    };
    let mut robust = GraspEstimator::new(EstimatorConfig::default());
    let e = robust.estimate(&img, floor).unwrap_err();
    assert!(
        matches!(e.reason(), "no_object_above_plane" | "too_few_points"),
        "{e}"
    );
}

#[test]
fn box_partly_outside_the_image_is_clipped() {
    let f = render(&Scene::paper(DrillSpec::A, 0.7, 100.0));
    let img = DepthImage {
        depth: &f.depth,
        intrinsics: &f.intrinsics,
    };
    let mut b = f.loose_bbox(0.1);
    b.y1 = 10_000.0; // far below the image
    let mut robust = GraspEstimator::new(EstimatorConfig::default());
    let g = robust
        .estimate(&img, b)
        .expect("clipped box still holds the drill");
    assert!((g.position_m - f.grip_center).norm() < 0.01);
}

#[test]
fn error_reasons_are_stable_snake_case() {
    let all = [
        EstimateError::DepthSizeMismatch {
            found: 1,
            expected: 2,
        },
        EstimateError::InvalidIntrinsics { what: "x" },
        EstimateError::EmptyBox,
        EstimateError::BoxOutsideImage {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
            width: 1,
            height: 1,
        },
        EstimateError::NoValidDepth,
        EstimateError::TooFewPoints {
            found: 1,
            needed: 2,
            rule: Refusal::TooFewDrillPoints,
        },
        EstimateError::NoSupportPlane,
        EstimateError::NoObjectAbovePlane,
        EstimateError::PartsNotSeparable {
            rule: Refusal::GripBandTooShort,
        },
        EstimateError::OrientationUndetermined {
            rule: Refusal::NearEndCut,
        },
    ];
    for e in &all {
        let r = e.reason();
        assert!(r.chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{r}");
        assert!(!e.to_string().is_empty());
    }
}
