//! The robust method's [`EstimateTrace`], read after [`super::estimate`] has run on the same
//! frame: the box samples are still in `box_pts` and the drill's component in `objects`;
//! the support plane and the standing grip band are computed again by the estimate's own
//! functions on the same inputs (both are deterministic: the plane's RANSAC is seeded from
//! the configuration on every call), so they are the ones the estimate used.

use std::collections::HashSet;

use nalgebra::{Unit, Vector3};

use super::{RobustBuffers, median_depth, posture_cue, profile_slice_m, standing, support_plane};
use crate::cloud::{PixelRect, stride_for};
use crate::trace::{EstimateTrace, PointRole, TracedPlane, TracedPoint};
use crate::{
    DepthImage, EstimateError, FitPath, GraspEstimate, Posture, Refusal, RobustConfig, Stage,
};

/// The trace of the estimate that just returned `result` on (`depth`, `rect`). Must be
/// called right after that estimate, with the same buffers.
pub(crate) fn trace(
    cfg: &RobustConfig,
    buf: &mut RobustBuffers,
    depth: &DepthImage,
    rect: &PixelRect,
    result: &Result<GraspEstimate, EstimateError>,
) -> EstimateTrace {
    let mut out = EstimateTrace::default();
    let Ok(support) = support_plane(cfg, buf, depth, rect) else {
        // Refused at the box samples or the plane: nothing has a role yet.
        out.points = buf
            .box_pts
            .iter()
            .map(|&p| TracedPoint {
                position_m: p,
                role: PointRole::Other,
            })
            .collect();
        return out;
    };
    out.support_plane = Some(TracedPlane {
        normal: Unit::new_normalize(support.plane.normal),
        offset_m: support.plane.offset_m,
    });
    // A plane found means the estimate went on to the drill's cloud: `objects` is this
    // frame's. Refused there for want of objects, it holds everything above the plane,
    // not a component.
    let component = match result {
        Ok(_) => true,
        Err(e) => e.rule() != Refusal::NoObjectAbovePlane,
    };
    // The standing split's band, where it is the one behind what the estimate returned.
    if component && !buf.objects.is_empty() {
        let cue = posture_cue(cfg, &buf.objects, &mut buf.heights);
        let path = result
            .as_ref()
            .ok()
            .and_then(|est| est.evidence)
            .map(|e| e.path);
        let hidden = path == Some(FitPath::StandingHiddenGrip);
        let standing_band = match result {
            Ok(_) => path == Some(FitPath::Standing) || hidden,
            Err(e) => cue.posture == Posture::Standing && e.rule().stage() > Stage::DrillCloud,
        };
        if standing_band {
            let stride = stride_for(rect.area(), cfg.max_box_samples);
            let z_med = median_depth(&buf.box_pts, &mut buf.heights);
            let slice_m = profile_slice_m(cfg, stride, z_med, depth.intrinsics.fy);
            out.grip_band_m = standing::grip_band(
                cfg,
                &buf.objects,
                slice_m as f32,
                &mut buf.standing.profile,
                hidden,
            )
            .map(|(lo, hi)| (lo as f64, hi as f64));
        }
    }
    // The component's points are the box samples' plane coordinates, bit for bit (the
    // conversion below is `drill_cloud`'s), so membership is an exact lookup.
    let bits = |q: &Vector3<f32>| q.map(f32::to_bits);
    let drill: HashSet<Vector3<u32>> = if component {
        buf.objects.iter().map(|p| bits(&p.0)).collect()
    } else {
        HashSet::new()
    };
    let band = out.grip_band_m.map(|(lo, hi)| (lo as f32, hi as f32));
    out.points = buf
        .box_pts
        .iter()
        .map(|p| {
            let q = support.basis.coords(&p.cast::<f64>()).cast::<f32>();
            let z = p.z as f64;
            let tol_m = cfg.plane_tol_m + cfg.plane_tol_per_m2 * z * z;
            let role = if drill.contains(&bits(&q)) {
                match band {
                    // As the standing fit splits: body above the band's top, battery below
                    // its bottom.
                    Some((_, hi)) if q.z > hi => PointRole::Body,
                    Some((lo, _)) if q.z < lo => PointRole::Battery,
                    Some(_) => PointRole::Grip,
                    None => PointRole::Drill,
                }
            } else if support.plane.height(p).abs() <= tol_m {
                PointRole::SupportPlane
            } else {
                PointRole::Other
            };
            TracedPoint {
                position_m: *p,
                role,
            }
        })
        .collect();
    out
}
