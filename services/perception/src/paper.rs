//! The paper's method, as written.
//!
//! Box crop → points; the camera's optical axis is assumed parallel to the floor, so up is
//! -y of the camera frame. Pass-through filter: the axis-aligned box around the cloud with
//! its bottom raised by a margin (drops the floor). Slices along up; per slice the
//! axis-aligned box gives a 4-D feature (box centre x, y, z and bottom area = extent x ×
//! extent z). k-means (k = 3) seeded with the highest, middle and lowest slice; clusters
//! ordered by height are battery / handle / chuck. Position = centroid of the handle
//! cluster's points; orientation = first PCA eigenvector of the chuck cluster's points
//! projected onto the floor (x-z) plane.
//!
//! The paper does not say how the eigenvector's sign is chosen, yet its type-A errors are
//! all small, so it chose well. Our reading: toward the end of the chuck cluster that
//! reaches farther from the handle centroid along the eigenvector (the chuck tip reaches
//! farther than the back of the motor housing). Pointing from the handle centroid to the
//! chuck centroid, our first reading, flipped A at three of the eight yaws: seen along the
//! axis the two centroids nearly coincide.

use nalgebra::{Point3, Unit, Vector3, Vector4};

use crate::cloud::{PixelRect, for_each_point};
use crate::frame::grasp_frame;
use crate::kmeans::kmeans;
use crate::pca::pca3;
use crate::{DepthImage, EstimateError, GraspEstimate, PaperConfig, Posture, Refusal};

/// Reused storage of the paper method.
#[derive(Debug, Default)]
pub(crate) struct PaperBuffers {
    points: Vec<Vector3<f32>>,
    slice_of: Vec<u32>,
    slices: Vec<SliceBox>,
    features: Vec<Vector4<f64>>,
    feature_slice: Vec<u32>,
    labels: Vec<usize>,
}

impl PaperBuffers {
    pub fn with_capacity(pixels: usize) -> Self {
        Self {
            points: Vec::with_capacity(pixels),
            slice_of: Vec::with_capacity(pixels),
            slices: Vec::with_capacity(512),
            features: Vec::with_capacity(512),
            feature_slice: Vec::with_capacity(512),
            labels: Vec::with_capacity(512),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct SliceBox {
    lo: Vector3<f32>,
    hi: Vector3<f32>,
    count: u32,
}

impl SliceBox {
    const EMPTY: Self = Self {
        lo: Vector3::new(f32::INFINITY, f32::INFINITY, f32::INFINITY),
        hi: Vector3::new(f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY),
        count: 0,
    };
}

/// Slices beyond this many are refused rather than allocated for (a 1 cm slice over 5 m).
const MAX_SLICES: usize = 512;

pub(crate) fn estimate(
    cfg: &PaperConfig,
    buf: &mut PaperBuffers,
    depth: &DepthImage,
    rect: &PixelRect,
) -> Result<GraspEstimate, EstimateError> {
    buf.points.clear();
    for_each_point(depth, rect, 1, |_, _, p| buf.points.push(p));
    if buf.points.is_empty() {
        return Err(EstimateError::NoValidDepth);
    }
    // Pass-through: drop everything within `margin` of the cloud's lowest point (max y).
    let y_bottom = buf
        .points
        .iter()
        .map(|p| p.y)
        .fold(f32::NEG_INFINITY, f32::max);
    let cut = y_bottom - cfg.pass_through_margin_m as f32;
    buf.points.retain(|p| p.y < cut);
    let needed = cfg.min_points.max(3);
    if buf.points.len() < needed {
        return Err(EstimateError::TooFewPoints {
            found: buf.points.len(),
            needed,
            rule: Refusal::PaperTooFewPoints,
        });
    }

    // Slices along up (-y), indexed from the raised bottom.
    let slice_m = cfg.slice_m.max(1e-4) as f32;
    let top = buf.points.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let n_slices = (((cut - top) / slice_m) as usize + 1).min(MAX_SLICES);
    buf.slices.clear();
    buf.slices.resize(n_slices, SliceBox::EMPTY);
    buf.slice_of.clear();
    for p in &buf.points {
        let i = (((cut - p.y) / slice_m) as usize).min(n_slices - 1);
        let s = &mut buf.slices[i];
        s.lo = s.lo.inf(p);
        s.hi = s.hi.sup(p);
        s.count += 1;
        buf.slice_of.push(i as u32);
    }
    buf.features.clear();
    buf.feature_slice.clear();
    for (i, s) in buf.slices.iter().enumerate().filter(|(_, s)| s.count > 0) {
        let c = (s.lo + s.hi).cast::<f64>() * 0.5;
        let ext = (s.hi - s.lo).cast::<f64>();
        buf.features
            .push(Vector4::new(c.x, c.y, c.z, ext.x * ext.z));
        buf.feature_slice.push(i as u32);
    }
    let nf = buf.features.len();
    if nf < 3 {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::PaperTooFewSlices,
        });
    }
    // Features are ordered bottom to top: seeds are the highest, middle and lowest.
    let mut centres = [buf.features[nf - 1], buf.features[nf / 2], buf.features[0]];
    kmeans(
        &buf.features,
        &mut centres,
        &mut buf.labels,
        cfg.kmeans_max_iterations,
    );

    // Order clusters by height (up = -y): battery, handle, chuck.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| centres[b].y.total_cmp(&centres[a].y));
    let [battery, handle, chuck] = order;
    let mut slice_label = [u8::MAX; MAX_SLICES];
    let mut members = [0usize; 3];
    for (&s, &l) in buf.feature_slice.iter().zip(&buf.labels) {
        slice_label[s as usize] = l as u8;
        members[l] += 1;
    }
    if members.contains(&0) {
        return Err(EstimateError::PartsNotSeparable {
            rule: Refusal::PaperEmptyCluster,
        });
    }
    let in_cluster = |c: usize| {
        let sl = &slice_label;
        buf.points
            .iter()
            .zip(&buf.slice_of)
            .filter(move |(_, s)| sl[**s as usize] as usize == c)
            .map(|(p, _)| p)
    };
    let centroid = |c: usize| {
        let (sum, n) = in_cluster(c).fold((Vector3::zeros(), 0usize), |(s, n), p| {
            (s + p.cast::<f64>(), n + 1)
        });
        sum / n.max(1) as f64
    };
    let handle_c = centroid(handle);
    let pca = pca3(in_cluster(chuck)).ok_or(EstimateError::TooFewPoints {
        found: members[chuck],
        needed: 3,
        rule: Refusal::PaperTooFewChuckPoints,
    })?;
    let mut dir = pca.axes[0];
    dir.y = 0.0;
    if dir.norm() < 1e-6 {
        return Err(EstimateError::OrientationUndetermined {
            rule: Refusal::PaperChuckVertical,
        });
    }
    // Toward the end of the chuck cluster that reaches farther from the handle.
    let (mut reach_pos, mut reach_neg) = (0.0f64, 0.0f64);
    for p in in_cluster(chuck) {
        let t = (p.cast::<f64>() - handle_c).dot(&dir);
        reach_pos = reach_pos.max(t);
        reach_neg = reach_neg.max(-t);
    }
    if reach_neg > reach_pos {
        dir = -dir;
    }
    let dir = Unit::new_normalize(dir);
    let up = Unit::new_unchecked(Vector3::new(0.0, -1.0, 0.0));
    let position = Point3::from(handle_c);
    let camera_from_grasp =
        grasp_frame(&position, &dir, &up).ok_or(EstimateError::OrientationUndetermined {
            rule: Refusal::PaperChuckNotHorizontal,
        })?;
    // Confidence: k-means parts with few slices and sparse clouds are the paper's failures.
    let min_members = members.iter().copied().min().unwrap_or(0) as f64;
    let confidence = (min_members / 4.0).min(1.0) * (buf.points.len() as f64 / 2000.0).min(1.0);
    let _ = battery;
    Ok(GraspEstimate {
        camera_from_grasp,
        position_m: position,
        chuck_axis: dir,
        floor_normal: up,
        floor_offset_m: y_bottom as f64,
        posture: Posture::Standing,
        confidence,
        points_used: buf.points.len(),
        evidence: None,
    })
}
