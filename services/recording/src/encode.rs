//! The pipeline's messages as Foxglove's well-known types (pure: no I/O).

use foxglove::messages::{
    CameraCalibration, CircleAnnotation, Color, FrameTransform, ImageAnnotations, Point2,
    PointsAnnotation, Pose, PoseInFrame, Quaternion, RawImage, TextAnnotation, Timestamp, Vector3,
    points_annotation,
};
use shared_types::CameraIntrinsics;
use shared_types::messages::{Detections, GraspPose, Pose3, PoseStatus};

/// The camera optical frame (REP 103: x right, y down, z forward).
pub const CAMERA_FRAME: &str = "camera_color_optical_frame";
/// The robot base frame of `[robot] base_from_camera`.
pub const BASE_FRAME: &str = "base_link";
/// The grasp frame: origin at the grip centre, x the chuck direction, z up.
pub const GRASP_FRAME: &str = "grasp";

/// Length of the chuck arrow drawn on the image.
const ARROW_M: f64 = 0.05;

pub(crate) fn timestamp(wall_ns: u64) -> Timestamp {
    Timestamp::new(
        (wall_ns / 1_000_000_000) as u32,
        (wall_ns % 1_000_000_000) as u32,
    )
}

pub(crate) fn colour_image(wall_ns: u64, k: &CameraIntrinsics, rgb: &[u8]) -> RawImage {
    RawImage {
        timestamp: Some(timestamp(wall_ns)),
        frame_id: CAMERA_FRAME.into(),
        width: k.width,
        height: k.height,
        encoding: "rgb8".into(),
        step: k.width * 3,
        data: rgb.to_vec().into(),
    }
}

/// Depth as little-endian `u16` in the camera's raw units.
pub(crate) fn depth_image(wall_ns: u64, k: &CameraIntrinsics, depth: &[u16]) -> RawImage {
    let mut bytes = Vec::with_capacity(depth.len() * 2);
    for d in depth {
        bytes.extend_from_slice(&d.to_le_bytes());
    }
    RawImage {
        timestamp: Some(timestamp(wall_ns)),
        frame_id: CAMERA_FRAME.into(),
        width: k.width,
        height: k.height,
        encoding: "16UC1".into(),
        step: k.width * 2,
        data: bytes.into(),
    }
}

pub(crate) fn calibration(wall_ns: u64, k: &CameraIntrinsics) -> CameraCalibration {
    CameraCalibration {
        timestamp: Some(timestamp(wall_ns)),
        frame_id: CAMERA_FRAME.into(),
        width: k.width,
        height: k.height,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: vec![k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: vec![
            k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
    }
}

fn pose(p: &Pose3) -> Pose {
    let [x, y, z] = p.translation_m.map(f64::from);
    let [qx, qy, qz, qw] = p.rotation_xyzw.map(f64::from);
    Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        }),
    }
}

pub(crate) fn transform(wall_ns: u64, parent: &str, child: &str, p: &Pose3) -> FrameTransform {
    let q = pose(p);
    FrameTransform {
        timestamp: Some(timestamp(wall_ns)),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: q.position,
        rotation: q.orientation,
    }
}

pub(crate) fn pose_in_frame(wall_ns: u64, frame: &str, p: &Pose3) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(timestamp(wall_ns)),
        frame_id: frame.into(),
        pose: Some(pose(p)),
    }
}

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}
const BOX_COLOUR: Color = rgba(0.1, 0.9, 0.2, 1.0);
const GRASP_COLOUR: Color = rgba(1.0, 0.15, 0.6, 1.0);
const CHUCK_COLOUR: Color = rgba(0.1, 0.8, 1.0, 1.0);

/// The boxes of `d` with their scores and, for an OK `pose`, the grasp point and a chuck
/// arrow projected with `k`; a refused pose's reason is written under the first box.
pub(crate) fn annotations(
    wall_ns: u64,
    k: &CameraIntrinsics,
    d: Option<&Detections>,
    pose: Option<&GraspPose>,
) -> ImageAnnotations {
    let ts = Some(timestamp(wall_ns));
    let pt = |[x, y]: [f64; 2]| Point2 { x, y };
    let mut out = ImageAnnotations::default();
    for b in d.map(Detections::boxes).unwrap_or_default() {
        let [x0, y0, x1, y1] = b.bbox_xyxy_px.map(f64::from);
        out.points.push(PointsAnnotation {
            timestamp: ts,
            r#type: points_annotation::Type::LineLoop as i32,
            points: vec![pt([x0, y0]), pt([x1, y0]), pt([x1, y1]), pt([x0, y1])],
            outline_color: Some(BOX_COLOUR),
            thickness: 2.0,
            ..Default::default()
        });
        out.texts.push(TextAnnotation {
            timestamp: ts,
            position: Some(pt([x0, y0 - 4.0])),
            text: format!("drill {:.2}", b.score),
            font_size: 14.0,
            text_color: Some(BOX_COLOUR),
            background_color: Some(rgba(0.0, 0.0, 0.0, 0.6)),
            ..Default::default()
        });
    }
    let Some(p) = pose else { return out };
    if p.status != PoseStatus::OK {
        let at = d.and_then(|d| d.boxes().first()).map_or([8.0, 20.0], |b| {
            [b.bbox_xyxy_px[0] as f64, b.bbox_xyxy_px[3] as f64 + 16.0]
        });
        out.texts.push(TextAnnotation {
            timestamp: ts,
            position: Some(pt(at)),
            text: format!("{}: {}", p.status.name(), p.reason()),
            font_size: 14.0,
            text_color: Some(rgba(1.0, 0.3, 0.2, 1.0)),
            background_color: Some(rgba(0.0, 0.0, 0.0, 0.6)),
            ..Default::default()
        });
        return out;
    }
    let g = p.camera_from_grasp.translation_m.map(f64::from);
    let a = p.chuck_axis_camera.map(f64::from);
    let tip = [
        g[0] + ARROW_M * a[0],
        g[1] + ARROW_M * a[1],
        g[2] + ARROW_M * a[2],
    ];
    if let (Some(g_px), Some(tip_px)) = (k.project(g), k.project(tip)) {
        out.circles.push(CircleAnnotation {
            timestamp: ts,
            position: Some(pt(g_px)),
            diameter: 10.0,
            thickness: 2.0,
            fill_color: Some(GRASP_COLOUR),
            outline_color: Some(GRASP_COLOUR),
            ..Default::default()
        });
        out.points.push(PointsAnnotation {
            timestamp: ts,
            r#type: points_annotation::Type::LineList as i32,
            points: vec![pt(g_px), pt(tip_px)],
            outline_color: Some(CHUCK_COLOUR),
            thickness: 3.0,
            ..Default::default()
        });
        out.texts.push(TextAnnotation {
            timestamp: ts,
            position: Some(pt([g_px[0] + 8.0, g_px[1] + 4.0])),
            text: format!("grasp {:.2}", p.confidence),
            font_size: 14.0,
            text_color: Some(GRASP_COLOUR),
            background_color: Some(rgba(0.0, 0.0, 0.0, 0.6)),
            ..Default::default()
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::{BoxSource, Detection, StageStamps};

    #[test]
    fn annotations_draw_each_box_and_an_ok_grasp() {
        let k = CameraIntrinsics::default();
        let mut d = Detections::new(7, BoxSource::MODEL, StageStamps::default());
        d.boxes[0] = Detection {
            bbox_xyxy_px: [100.0, 120.0, 200.0, 260.0],
            score: 0.93,
            class_id: 0,
        };
        d.count = 1;
        let mut p = GraspPose::failed(7, PoseStatus::OK, "", StageStamps::default());
        p.camera_from_grasp.translation_m = [0.0, 0.0, 1.0];
        p.chuck_axis_camera = [1.0, 0.0, 0.0];
        let a = annotations(5, &k, Some(&d), Some(&p));
        assert_eq!(a.points.len(), 2, "the box and the chuck arrow");
        assert_eq!(a.circles.len(), 1);
        let c = a.circles[0].position.unwrap();
        assert!((c.x - k.cx).abs() < 1e-9 && (c.y - k.cy).abs() < 1e-9);
        let arrow = &a.points[1].points;
        assert!((arrow[1].x - (k.cx + k.fx * 0.05)).abs() < 1e-6);
        assert!(a.texts.iter().any(|t| t.text == "drill 0.93"));

        let refused = GraspPose::failed(
            7,
            PoseStatus::ESTIMATE_FAILED,
            "no_support_plane",
            StageStamps::default(),
        );
        let a = annotations(5, &k, Some(&d), Some(&refused));
        assert!(a.circles.is_empty());
        assert!(
            a.texts
                .iter()
                .any(|t| t.text == "estimate_failed: no_support_plane")
        );
    }

    #[test]
    fn depth_is_little_endian_raw_units() {
        let k = CameraIntrinsics {
            width: 2,
            height: 1,
            ..CameraIntrinsics::default()
        };
        let img = depth_image(0, &k, &[0x0102, 0xA0B0]);
        assert_eq!(img.data.as_ref(), &[0x02, 0x01, 0xB0, 0xA0]);
        assert_eq!((img.step, img.encoding.as_str()), (4, "16UC1"));
    }
}
