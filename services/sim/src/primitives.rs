//! Closed, vertex-coloured mesh primitives (metres) for procedural drills and distractors.
//!
//! Every builder returns a closed surface (each edge shared by exactly two triangles),
//! wound counter-clockwise seen from outside, with `colors` filled and no texture. Parts of
//! a compound object are separate closed shells that overlap; the rasterizer resolves the
//! union by depth, so no boolean operations are needed.
//!
//! Degenerate input (zero axis, fewer than 3 segments, zero radius) never panics: segment
//! counts are raised to 3 and a zero axis falls back to +Z, which yields a flat but valid mesh.

use nalgebra::{Point3, Unit, Vector3};

use crate::mesh::Mesh;

/// Segment counts are clamped to this so a typo cannot allocate gigabytes.
const MAX_SEGMENTS: u32 = 16_384;

fn clamp_segments(n: u32) -> u32 {
    n.clamp(3, MAX_SEGMENTS)
}

fn unit_or_z(v: &Vector3<f32>) -> Unit<Vector3<f32>> {
    Unit::try_new(*v, 1e-12).unwrap_or(Vector3::z_axis())
}

/// `(u, v)` orthonormal and perpendicular to `n`, with `u × v = n`, so that angles measured
/// from `u` toward `v` run counter-clockwise about `n`.
fn basis(n: &Unit<Vector3<f32>>) -> (Vector3<f32>, Vector3<f32>) {
    // Cross with the world axis least aligned with n to stay well conditioned.
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let v = n.cross(&helper).normalize();
    let u = v.cross(n);
    (u, v)
}

/// Axis-aligned box between two opposite corners (either order).
pub fn cuboid(min: Point3<f32>, max: Point3<f32>, rgb: [u8; 3]) -> Mesh {
    let (lo, hi) = (min.inf(&max), min.sup(&max));
    // Vertex index bits: x | y << 1 | z << 2.
    let positions = (0..8u32)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    #[rustfmt::skip]
    let triangles = vec![
        [0, 2, 3], [0, 3, 1], // -Z
        [4, 5, 7], [4, 7, 6], // +Z
        [0, 1, 5], [0, 5, 4], // -Y
        [2, 6, 7], [2, 7, 3], // +Y
        [0, 4, 6], [0, 6, 2], // -X
        [1, 3, 7], [1, 7, 5], // +X
    ];
    Mesh {
        positions,
        colors: vec![rgb; 8],
        triangles,
        ..Mesh::default()
    }
}

/// A closed tube: `stacks + 1` rings of `n` points each (`ring(i, j)`, counter-clockwise
/// about the direction from ring 0 to the last ring), joined by quads and closed by a fan
/// at each end around the ring's vertex centroid.
fn tube(n: u32, stacks: u32, rgb: [u8; 3], mut ring: impl FnMut(u32, u32) -> Point3<f32>) -> Mesh {
    let stacks = stacks.clamp(1, MAX_SEGMENTS);
    let rings = stacks + 1;
    let mut positions = Vec::with_capacity((rings * n + 2) as usize);
    for i in 0..rings {
        for j in 0..n {
            positions.push(ring(i, j));
        }
    }
    let centroid = |pts: &[Point3<f32>]| {
        let sum = pts.iter().fold(Vector3::zeros(), |acc, p| acc + p.coords);
        Point3::from(sum / pts.len() as f32)
    };
    let start_c = centroid(&positions[..n as usize]);
    let end_c = centroid(&positions[(stacks * n) as usize..]);
    let (start_i, end_i) = (rings * n, rings * n + 1);
    positions.push(start_c);
    positions.push(end_c);

    let idx = |i: u32, j: u32| i * n + j % n;
    let mut triangles = Vec::with_capacity((2 * n * stacks + 2 * n) as usize);
    for i in 0..stacks {
        for j in 0..n {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    for j in 0..n {
        triangles.push([start_i, idx(0, j + 1), idx(0, j)]);
        triangles.push([end_i, idx(stacks, j), idx(stacks, j + 1)]);
    }
    let colors = vec![rgb; positions.len()];
    Mesh {
        positions,
        colors,
        triangles,
        ..Mesh::default()
    }
}

/// Capped cylinder from `base_center` to `base_center + axis` (the axis length is the height).
pub fn cylinder(
    base_center: Point3<f32>,
    axis: Vector3<f32>,
    radius: f32,
    segments: u32,
    rgb: [u8; 3],
) -> Mesh {
    frustum(base_center, axis, radius, radius, segments, rgb)
}

/// Capped cone frustum: radius `r0` at `base_center`, `r1` at `base_center + axis`.
/// A zero radius gives a cone whose tip triangles are degenerate (zero area) but keep the
/// surface closed.
pub fn frustum(
    base_center: Point3<f32>,
    axis: Vector3<f32>,
    r0: f32,
    r1: f32,
    segments: u32,
    rgb: [u8; 3],
) -> Mesh {
    frustum_stacked(base_center, axis, r0, r1, segments, 1, rgb)
}

/// [`frustum`] with the side split into `stacks` rings along the axis, so long parts get
/// roughly square quads instead of slivers (keeps rasterizer benchmarks realistic).
pub(crate) fn frustum_stacked(
    base_center: Point3<f32>,
    axis: Vector3<f32>,
    r0: f32,
    r1: f32,
    segments: u32,
    stacks: u32,
    rgb: [u8; 3],
) -> Mesh {
    let n = clamp_segments(segments);
    let (u, v) = basis(&unit_or_z(&axis));
    let stacks = stacks.clamp(1, MAX_SEGMENTS);
    tube(n, stacks, rgb, |i, j| {
        let t = i as f32 / stacks as f32;
        let r = r0 + (r1 - r0) * t;
        let phi = std::f32::consts::TAU * j as f32 / n as f32;
        base_center + axis * t + (u * phi.cos() + v * phi.sin()) * r
    })
}

/// Capped elliptic cylinder from `base_center` to `base_center + axis`, semi-axis `semi_a`
/// along `a_dir` and `semi_b` along `axis × a_dir`.
///
/// `a_dir` need not be perpendicular to `axis`: the cross-sections lie in the plane of
/// `a_dir` and `axis × a_dir`, so a horizontal `a_dir` with a tilted axis gives an oblique
/// cylinder with horizontal caps - a drill grip that rakes back yet sits flat on the battery.
/// The volume is `π·a·b·h` with `h` the height perpendicular to the caps.
pub fn elliptic_cylinder(
    base_center: Point3<f32>,
    axis: Vector3<f32>,
    semi_a: f32,
    semi_b: f32,
    a_dir: Vector3<f32>,
    segments: u32,
    rgb: [u8; 3],
) -> Mesh {
    elliptic_cylinder_stacked(base_center, axis, semi_a, semi_b, a_dir, segments, 1, rgb)
}

/// [`elliptic_cylinder`] with `stacks` rings along the axis (see [`frustum_stacked`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn elliptic_cylinder_stacked(
    base_center: Point3<f32>,
    axis: Vector3<f32>,
    semi_a: f32,
    semi_b: f32,
    a_dir: Vector3<f32>,
    segments: u32,
    stacks: u32,
    rgb: [u8; 3],
) -> Mesh {
    let n = clamp_segments(segments);
    let axis_u = unit_or_z(&axis);
    // An a_dir along the axis would leave no ellipse plane; fall back to a perpendicular.
    let (a_hat, b_hat) = match Unit::try_new(axis_u.cross(&a_dir), 1e-6) {
        Some(b) => (a_dir.normalize(), b.into_inner()),
        None => basis(&axis_u),
    };
    let stacks = stacks.clamp(1, MAX_SEGMENTS);
    tube(n, stacks, rgb, |i, j| {
        let t = i as f32 / stacks as f32;
        let phi = std::f32::consts::TAU * j as f32 / n as f32;
        base_center + axis * t + a_hat * (semi_a * phi.cos()) + b_hat * (semi_b * phi.sin())
    })
}

/// Torus around `axis` through `center`: tube radius `minor_r` swept on a circle of radius
/// `major_r`.
pub fn torus(
    center: Point3<f32>,
    axis: Vector3<f32>,
    major_r: f32,
    minor_r: f32,
    seg_major: u32,
    seg_minor: u32,
    rgb: [u8; 3],
) -> Mesh {
    let (m, k) = (clamp_segments(seg_major), clamp_segments(seg_minor));
    let n = unit_or_z(&axis);
    let (u, v) = basis(&n);
    let tau = std::f32::consts::TAU;
    let mut positions = Vec::with_capacity((m * k) as usize);
    for i in 0..m {
        let phi = tau * i as f32 / m as f32;
        let e = u * phi.cos() + v * phi.sin();
        for j in 0..k {
            let theta = tau * j as f32 / k as f32;
            positions.push(
                center + e * (major_r + minor_r * theta.cos()) + *n * (minor_r * theta.sin()),
            );
        }
    }
    // d/dφ × d/dθ points away from the tube centre line, so (i,j),(i+1,j),(i+1,j+1) is CCW
    // seen from outside.
    let idx = |i: u32, j: u32| (i % m) * k + j % k;
    let mut triangles = Vec::with_capacity((2 * m * k) as usize);
    for i in 0..m {
        for j in 0..k {
            triangles.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            triangles.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    let colors = vec![rgb; positions.len()];
    Mesh {
        positions,
        colors,
        triangles,
        ..Mesh::default()
    }
}

/// A hand wheel like the valves of the DRC valve task: a torus rim of tube diameter
/// `rim_thickness`, a hub along `axis` through `center`, and `spokes` radial bars.
/// The rim lies in the plane through `center` perpendicular to `axis`.
pub fn valve_wheel(
    center: Point3<f32>,
    axis: Vector3<f32>,
    rim_radius: f32,
    rim_thickness: f32,
    spokes: u32,
    rgb: [u8; 3],
) -> Mesh {
    let n = unit_or_z(&axis);
    let (u, v) = basis(&n);
    let minor_r = 0.5 * rim_thickness;
    let mut mesh = torus(center, *n, rim_radius, minor_r, 48, 12, rgb);

    // The hub stands proud of the rim on both sides, as on real gate valves.
    let hub_r = (1.2 * rim_thickness).max(0.15 * rim_radius);
    let hub_len = 2.0 * rim_thickness;
    mesh.append(&cylinder(
        center - *n * (0.5 * hub_len),
        *n * hub_len,
        hub_r,
        24,
        rgb,
    ));

    let spoke_r = 0.3 * rim_thickness;
    for s in 0..spokes.min(64) {
        let phi = std::f32::consts::TAU * s as f32 / spokes as f32;
        let dir = u * phi.cos() + v * phi.sin();
        // From inside the hub to the rim's tube centre line: overlaps both, so no gaps.
        mesh.append(&cylinder(center, dir * rim_radius, spoke_r, 12, rgb));
    }
    mesh
}

/// Volume enclosed by a closed, outward-wound mesh (negative if wound inward).
pub fn signed_volume(mesh: &Mesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].coords.cast::<f64>());
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

/// Number of undirected edges not shared by exactly two triangles, plus directed edges used
/// twice (inconsistent winding); 0 for a closed, consistently wound surface.
#[cfg(test)]
pub(crate) fn topology_defects(mesh: &Mesh) -> usize {
    use std::collections::HashMap;
    let mut undirected: HashMap<(u32, u32), u32> = HashMap::new();
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *undirected.entry((a.min(b), a.max(b))).or_default() += 1;
            *directed.entry((a, b)).or_default() += 1;
        }
    }
    undirected.values().filter(|&&c| c != 2).count()
        + directed.values().filter(|&&c| c != 1).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn assert_well_formed(m: &Mesh) {
        assert_eq!(
            topology_defects(m),
            0,
            "mesh not closed / consistently wound"
        );
        assert_eq!(m.colors.len(), m.positions.len());
        assert!(m.uvs.is_empty() && m.texture.is_none());
        assert!(
            m.triangles
                .iter()
                .flatten()
                .all(|&i| (i as usize) < m.positions.len())
        );
    }

    fn assert_bounds(m: &Mesh, lo: [f32; 3], hi: [f32; 3], tol: f32) {
        let (a, b) = m.bounds().unwrap();
        for k in 0..3 {
            assert!((a[k] - lo[k]).abs() < tol, "min[{k}] {} vs {}", a[k], lo[k]);
            assert!((b[k] - hi[k]).abs() < tol, "max[{k}] {} vs {}", b[k], hi[k]);
        }
    }

    fn polygon_area(r: f64, n: u32) -> f64 {
        0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin()
    }

    fn rel_close(got: f64, want: f64, rel: f64) {
        assert!(((got - want) / want).abs() < rel, "volume {got} vs {want}");
    }

    #[test]
    fn cuboid_closed_bounded_outward() {
        let m = cuboid(
            Point3::new(0.1, -0.2, 0.0),
            Point3::new(-0.1, 0.3, 0.05),
            [1, 2, 3],
        );
        assert_well_formed(&m);
        assert_eq!(m.triangle_count(), 12);
        assert_bounds(&m, [-0.1, -0.2, 0.0], [0.1, 0.3, 0.05], 1e-7);
        rel_close(signed_volume(&m), 0.2 * 0.5 * 0.05, 1e-5);
    }

    #[test]
    fn frustum_and_cylinder_exact_polygonal_volume() {
        let n = 24;
        let m = frustum(
            Point3::new(1.0, 2.0, 3.0),
            Vector3::new(0.0, 0.0, 0.2),
            0.05,
            0.02,
            n,
            [9; 3],
        );
        assert_well_formed(&m);
        assert_eq!(m.triangle_count(), 4 * n as usize);
        let (a0, a1) = (polygon_area(0.05, n), polygon_area(0.02, n));
        rel_close(
            signed_volume(&m),
            0.2 / 3.0 * (a0 + a1 + (a0 * a1).sqrt()),
            1e-4,
        );
        assert_bounds(&m, [0.95, 1.95, 3.0], [1.05, 2.05, 3.2], 1e-3);

        // Tilted axis: volume is invariant, bounds follow the axis.
        let axis = Vector3::new(0.3, -0.1, 0.2);
        let c = cylinder(Point3::origin(), axis, 0.04, 64, [0; 3]);
        assert_well_formed(&c);
        rel_close(
            signed_volume(&c),
            polygon_area(0.04, 64) * axis.norm() as f64,
            1e-4,
        );
        let stacked = frustum_stacked(Point3::origin(), axis, 0.04, 0.04, 64, 7, [0; 3]);
        assert_well_formed(&stacked);
        assert_eq!(stacked.triangle_count(), 2 * 64 * 7 + 2 * 64);
        rel_close(signed_volume(&stacked), signed_volume(&c), 1e-4);
    }

    #[test]
    fn cone_and_degenerate_input_do_not_break() {
        let cone = frustum(Point3::origin(), Vector3::z() * 0.1, 0.05, 0.0, 32, [0; 3]);
        assert_well_formed(&cone);
        rel_close(
            signed_volume(&cone),
            polygon_area(0.05, 32) * 0.1 / 3.0,
            1e-4,
        );
        let flat = cylinder(Point3::origin(), Vector3::zeros(), 0.05, 0, [0; 3]);
        assert_eq!(topology_defects(&flat), 0);
        assert!(signed_volume(&flat).abs() < 1e-12);
        let e = elliptic_cylinder(
            Point3::origin(),
            Vector3::z(),
            0.1,
            0.1,
            Vector3::z(),
            8,
            [0; 3],
        );
        assert_well_formed(&e);
    }

    #[test]
    fn elliptic_cylinder_oblique_has_flat_caps() {
        let tilt = 12f32.to_radians();
        let h = 0.09;
        let axis = Vector3::new(h * tilt.tan(), 0.0, h);
        let base = Point3::new(-0.03, 0.0, 0.07);
        let m = elliptic_cylinder(base, axis, 0.025, 0.016, Vector3::x(), 64, [0; 3]);
        assert_well_formed(&m);
        // Caps horizontal: every vertex at either the base or the top height.
        assert!(
            m.positions
                .iter()
                .all(|p| (p.z - 0.07).abs() < 1e-6 || (p.z - 0.16).abs() < 1e-6)
        );
        rel_close(
            signed_volume(&m),
            polygon_area(1.0, 64) * 0.025 * 0.016 * h as f64,
            1e-4,
        );
        let dx = h * tilt.tan();
        assert_bounds(&m, [-0.055, -0.016, 0.07], [-0.005 + dx, 0.016, 0.16], 1e-3);
    }

    #[test]
    fn torus_closed_and_volume() {
        let (r_maj, r_min) = (0.2f32, 0.03f32);
        let m = torus(
            Point3::new(0.0, 0.0, 1.0),
            Vector3::x(),
            r_maj,
            r_min,
            96,
            32,
            [0; 3],
        );
        assert_well_formed(&m);
        assert_eq!(m.triangle_count(), 2 * 96 * 32);
        let analytic = 2.0 * PI * PI * r_maj as f64 * (r_min as f64).powi(2);
        rel_close(signed_volume(&m), analytic, 0.01);
        let o = r_maj + r_min;
        assert_bounds(&m, [-r_min, -o, 1.0 - o], [r_min, o, 1.0 + o], 2e-3);
    }

    #[test]
    fn valve_wheel_closed_bounded_outward() {
        let m = valve_wheel(
            Point3::new(0.0, 0.0, 0.5),
            Vector3::y(),
            0.15,
            0.02,
            5,
            [200, 0, 0],
        );
        assert_well_formed(&m);
        let rim = 2.0 * PI * PI * 0.15 * 0.01f64.powi(2);
        assert!(signed_volume(&m) > rim);
        // Rim in the X-Z plane, hub 2 × thickness long along Y.
        assert_bounds(&m, [-0.16, -0.02, 0.34], [0.16, 0.02, 0.66], 2e-3);
    }
}
