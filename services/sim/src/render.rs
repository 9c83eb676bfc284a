//! Z-buffer rasterizer: a pinhole camera over analytic planes (floor, walls) and triangle
//! meshes, with Lambert shading and texture or vertex colour.
//!
//! Depth is the distance along the optical axis (what a depth camera reports), kept as f32
//! metres here; [`crate::noise`] turns it into a 16-bit image. Pixel centres sit at integer
//! coordinates, matching the intrinsics' `cx = (width - 1) / 2` convention.

use nalgebra::{Isometry3, Point3, Vector3};
use shared_types::CameraIntrinsics;

use crate::mesh::Mesh;
use crate::shadow::ShadowMap;
use crate::surface::{Pattern, Recolour};

/// Triangles closer than this are dropped rather than clipped: in our scenes nothing the
/// camera should see comes this close.
const NEAR_M: f32 = 0.05;

/// What covers a pixel, for ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PixelClass {
    /// No surface: the depth camera gets no return.
    Empty = 0,
    Floor = 1,
    Wall = 2,
    Drill = 3,
    Distractor = 4,
}

/// A directional light plus ambient term, in the camera frame for the rasterizer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Unit vector from the surface toward the light.
    pub to_light: Vector3<f32>,
    pub ambient: f32,
    pub diffuse: f32,
    /// Per-channel multiplier for the light's colour.
    pub tint: [f32; 3],
    /// Strength of a Blinn-Phong highlight (0 = matte, the plain look) and its exponent.
    pub specular: f32,
    pub shininess: f32,
}

impl Lighting {
    /// The highlight at a surface with normal `n` seen along `ray` (camera to surface).
    #[inline]
    fn highlight(&self, n: &Vector3<f32>, ray: &Vector3<f32>) -> f32 {
        if self.specular <= 0.0 {
            return 0.0;
        }
        let half = self.to_light - ray.normalize();
        let norm = half.norm();
        if norm < 1e-6 {
            return 0.0;
        }
        self.specular * (n.dot(&half) / norm).max(0.0).powf(self.shininess)
    }
}

/// An infinite plane n·p + d = 0 (camera frame) drawn with a two-colour checker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneSurface {
    pub normal: Vector3<f32>,
    pub offset_m: f32,
    pub class: PixelClass,
    /// Maps a camera-frame point to the surface's own 2-D coordinates for the checker.
    pub pattern_from_camera: Isometry3<f32>,
    pub tile_m: f32,
    pub rgb: [u8; 3],
    pub alt_rgb: [u8; 3],
    /// Drawn over the checker's colour; [`Pattern::Plain`] keeps the checker alone.
    pub pattern: Pattern,
}

/// A mesh to rasterize with its pose.
pub struct MeshInstance<'a> {
    pub mesh: &'a Mesh,
    pub camera_from_model: Isometry3<f32>,
    pub class: PixelClass,
    /// Repaints the mesh's saturated colours (a drill of another colour).
    pub recolour: Option<Recolour>,
}

/// Owns every per-pixel buffer, so rendering a frame allocates nothing after the first.
pub struct Renderer {
    intrinsics: CameraIntrinsics,
    depth_m: Vec<f32>,
    rgb: Vec<u8>,
    class: Vec<PixelClass>,
    /// |cos| of the angle between the surface normal and the viewing ray, for dropouts.
    cos_incidence: Vec<f32>,
    /// Share of each pixel's brightness that comes straight from the light (diffuse and
    /// highlight), which a cast shadow takes away.
    direct_share: Vec<f32>,
    scratch_vertices: Vec<Point3<f32>>,
}

impl Renderer {
    pub fn new(intrinsics: CameraIntrinsics) -> Self {
        let n = intrinsics.pixel_count();
        Self {
            intrinsics,
            depth_m: vec![f32::INFINITY; n],
            rgb: vec![0; 3 * n],
            class: vec![PixelClass::Empty; n],
            cos_incidence: vec![0.0; n],
            direct_share: vec![0.0; n],
            scratch_vertices: Vec::new(),
        }
    }

    pub fn intrinsics(&self) -> &CameraIntrinsics {
        &self.intrinsics
    }

    /// Depth along the optical axis in metres; `f32::INFINITY` where nothing was hit.
    pub fn depth_m(&self) -> &[f32] {
        &self.depth_m
    }

    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    pub fn classes(&self) -> &[PixelClass] {
        &self.class
    }

    pub fn cos_incidence(&self) -> &[f32] {
        &self.cos_incidence
    }

    /// Renders planes, then meshes over them, into the internal buffers.
    pub fn render(
        &mut self,
        planes: &[PlaneSurface],
        meshes: &[MeshInstance<'_>],
        light: &Lighting,
        background_rgb: [u8; 3],
    ) {
        self.draw_planes(planes, light, background_rgb);
        for m in meshes {
            self.draw_mesh(m, light);
        }
    }

    fn draw_planes(&mut self, planes: &[PlaneSurface], light: &Lighting, background: [u8; 3]) {
        let k = self.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let (fx, fy, cx, cy) = (k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32);
        // Everything along a row is linear in u, so each plane costs a few multiply-adds, one
        // division and one square root per pixel: this pass touches every pixel of the frame.
        struct Prepared {
            colours: [[u8; 3]; 2],
            /// Light on the plane (it is flat: one value) and the share of it that is direct.
            s: f32,
            share: f32,
            /// n · ray = n_u * u + row constant.
            n_u: f32,
            /// Pattern coordinates of the unnormalised ray, per unit u and per row.
            pat_u: [f32; 2],
            pat_t: [f32; 2],
        }
        let prepared: Vec<Prepared> = planes
            .iter()
            .map(|p| {
                let s = light.ambient + light.diffuse * p.normal.dot(&light.to_light).max(0.0);
                let m = p
                    .pattern_from_camera
                    .rotation
                    .to_rotation_matrix()
                    .into_inner();
                Prepared {
                    colours: [
                        to_u8(shade(p.rgb, s, light.tint)),
                        to_u8(shade(p.alt_rgb, s, light.tint)),
                    ],
                    s,
                    share: 1.0 - light.ambient / s.max(1e-6),
                    n_u: p.normal.x / fx,
                    pat_u: [m[(0, 0)] / fx, m[(1, 0)] / fx],
                    pat_t: [
                        p.pattern_from_camera.translation.x,
                        p.pattern_from_camera.translation.y,
                    ],
                }
            })
            .collect();
        let mut row_consts: Vec<(f32, [f32; 2])> = Vec::with_capacity(planes.len());
        for v in 0..h {
            let ry = (v as f32 - cy) / fy;
            let row = v * w;
            // Per plane: n·ray and the pattern direction at u = 0 of this row.
            let ray0 = Vector3::new(-cx / fx, ry, 1.0);
            row_consts.clear();
            row_consts.extend(planes.iter().map(|p| {
                let d0 = p.pattern_from_camera.rotation * ray0;
                (p.normal.dot(&ray0), [d0.x, d0.y])
            }));
            for u in 0..w {
                let uf = u as f32;
                let mut best_t = f32::INFINITY;
                let mut best = usize::MAX;
                let mut best_denom = 0.0;
                for (i, (p, q)) in planes.iter().zip(&prepared).enumerate() {
                    let denom = q.n_u * uf + row_consts[i].0;
                    // Only planes seen from their front side: the camera is never behind a wall.
                    if denom < -1e-6 {
                        let t = -p.offset_m / denom;
                        if t > 0.0 && t < best_t {
                            best_t = t;
                            best = i;
                            best_denom = denom;
                        }
                    }
                }
                let i = row + u;
                if best == usize::MAX {
                    self.depth_m[i] = f32::INFINITY;
                    self.class[i] = PixelClass::Empty;
                    self.cos_incidence[i] = 0.0;
                    self.rgb[3 * i..3 * i + 3].copy_from_slice(&background);
                    continue;
                }
                let (p, q) = (&planes[best], &prepared[best]);
                let px = best_t * (q.pat_u[0] * uf + row_consts[best].1[0]) + q.pat_t[0];
                let py = best_t * (q.pat_u[1] * uf + row_consts[best].1[1]) + q.pat_t[1];
                let checker = ((px / p.tile_m).floor() as i64 + (py / p.tile_m).floor() as i64) & 1;
                let rx = (uf - cx) / fx;
                self.depth_m[i] = best_t;
                self.class[i] = p.class;
                self.cos_incidence[i] = -best_denom / (rx * rx + ry * ry + 1.0).sqrt();
                self.direct_share[i] = q.share;
                if p.pattern == Pattern::Plain && light.specular <= 0.0 {
                    self.rgb[3 * i..3 * i + 3].copy_from_slice(&q.colours[checker as usize]);
                    continue;
                }
                let base = if checker == 0 { p.rgb } else { p.alt_rgb };
                let base = p.pattern.colour(Point3::new(px, py, 0.0), base);
                let ray = Vector3::new(rx, ry, 1.0);
                let spec = light.highlight(&p.normal, &ray);
                let col = lit(base, q.s, spec, light.tint);
                self.direct_share[i] = direct_share(q.s, spec, base, light.ambient);
                self.rgb[3 * i..3 * i + 3].copy_from_slice(&to_u8(col));
            }
        }
    }

    fn draw_mesh(&mut self, inst: &MeshInstance<'_>, light: &Lighting) {
        let mesh = inst.mesh;
        self.scratch_vertices.clear();
        self.scratch_vertices
            .extend(mesh.positions.iter().map(|p| inst.camera_from_model * p));
        let k = self.intrinsics;
        let (w, h) = (k.width as i32, k.height as i32);
        let (fx, fy, cx, cy) = (k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32);
        let textured = mesh.texture.is_some() && mesh.uvs.len() == mesh.positions.len();
        let has_colors = mesh.colors.len() == mesh.positions.len();
        // The plain look keeps its original, flat per-triangle colour path.
        let rich = mesh.pattern.is_some() || inst.recolour.is_some() || light.specular > 0.0;
        let pattern_from_camera = mesh.pattern.map(|mp| {
            (
                mp.pattern,
                mp.pattern_from_model * inst.camera_from_model.inverse(),
            )
        });

        for tri in &mesh.triangles {
            let [a, b, c] = tri.map(|i| i as usize);
            let (p0, p1, p2) = (
                self.scratch_vertices[a],
                self.scratch_vertices[b],
                self.scratch_vertices[c],
            );
            if p0.z < NEAR_M || p1.z < NEAR_M || p2.z < NEAR_M {
                continue;
            }
            let mut n = (p1 - p0).cross(&(p2 - p0));
            let len = n.norm();
            if len < 1e-12 {
                continue;
            }
            n /= len;
            // Two-sided: light the side that faces the camera, so mixed winding renders right.
            if n.dot(&p0.coords) > 0.0 {
                n = -n;
            }
            let s = light.ambient + light.diffuse * n.dot(&light.to_light).max(0.0);
            let cos_inc = -n.dot(&p0.coords) / p0.coords.norm();
            let centroid = (p0.coords + p1.coords + p2.coords) / 3.0;
            let spec = light.highlight(&n, &centroid);

            let proj = |p: &Point3<f32>| (fx * p.x / p.z + cx, fy * p.y / p.z + cy);
            let (u0, v0) = proj(&p0);
            let (u1, v1) = proj(&p1);
            let (u2, v2) = proj(&p2);
            let area = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0);
            if area.abs() < 1e-9 {
                continue;
            }
            let min_u = (u0.min(u1).min(u2).ceil() as i32).max(0);
            let max_u = (u0.max(u1).max(u2).floor() as i32).min(w - 1);
            let min_v = (v0.min(v1).min(v2).ceil() as i32).max(0);
            let max_v = (v0.max(v1).max(v2).floor() as i32).min(h - 1);
            if min_u > max_u || min_v > max_v {
                continue;
            }
            let inv_area = 1.0 / area;
            let (iz0, iz1, iz2) = (1.0 / p0.z, 1.0 / p1.z, 1.0 / p2.z);
            let vertex_rgb = if has_colors {
                mesh.colors[a]
            } else {
                [180, 180, 180]
            };
            let flat = if textured {
                [0.0; 3]
            } else {
                shade(vertex_rgb, s, light.tint)
            };
            let flat_share = 1.0 - light.ambient / s.max(1e-6);
            for v in min_v..=max_v {
                let vf = v as f32;
                for u in min_u..=max_u {
                    let uf = u as f32;
                    let w0 = ((u1 - uf) * (v2 - vf) - (u2 - uf) * (v1 - vf)) * inv_area;
                    let w1 = ((u2 - uf) * (v0 - vf) - (u0 - uf) * (v2 - vf)) * inv_area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let iz = w0 * iz0 + w1 * iz1 + w2 * iz2;
                    let z = 1.0 / iz;
                    let i = v as usize * w as usize + u as usize;
                    if z >= self.depth_m[i] {
                        continue;
                    }
                    self.depth_m[i] = z;
                    self.class[i] = inst.class;
                    self.cos_incidence[i] = cos_inc;
                    self.direct_share[i] = flat_share;
                    let texel = || {
                        let (t0, t1, t2) = (mesh.uvs[a], mesh.uvs[b], mesh.uvs[c]);
                        let pu = (w0 * t0[0] * iz0 + w1 * t1[0] * iz1 + w2 * t2[0] * iz2) * z;
                        let pv = (w0 * t0[1] * iz0 + w1 * t1[1] * iz1 + w2 * t2[1] * iz2) * z;
                        let tex = mesh.texture.as_ref().expect("checked above");
                        tex.sample([pu, pv])
                    };
                    let col = if rich {
                        let mut base = if textured { texel() } else { vertex_rgb };
                        if let Some((pattern, pfc)) = &pattern_from_camera {
                            let p = Point3::new((uf - cx) / fx * z, (vf - cy) / fy * z, z);
                            base = pattern.colour(pfc * p, base);
                        }
                        if let Some(r) = &inst.recolour {
                            base = r.apply(base);
                        }
                        self.direct_share[i] = direct_share(s, spec, base, light.ambient);
                        lit(base, s, spec, light.tint)
                    } else if textured {
                        shade(texel(), s, light.tint)
                    } else {
                        flat
                    };
                    self.rgb[3 * i..3 * i + 3].copy_from_slice(&to_u8(col));
                }
            }
        }
    }
}

/// Counts the pixels a mesh would cover with nothing in front of it and no image border:
/// the denominator of a visible fraction. Pixels are counted on the unbounded pixel grid.
pub fn unoccluded_coverage(
    mesh: &Mesh,
    camera_from_model: &Isometry3<f32>,
    k: &CameraIntrinsics,
    scratch: &mut Vec<bool>,
) -> usize {
    let (fx, fy, cx, cy) = (k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32);
    let projected: Vec<Option<(f32, f32)>> = mesh
        .positions
        .iter()
        .map(|p| {
            let q = camera_from_model * p;
            (q.z >= NEAR_M).then(|| (fx * q.x / q.z + cx, fy * q.y / q.z + cy))
        })
        .collect();
    let (mut lo_u, mut lo_v, mut hi_u, mut hi_v) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for &(u, v) in projected.iter().flatten() {
        lo_u = lo_u.min(u);
        lo_v = lo_v.min(v);
        hi_u = hi_u.max(u);
        hi_v = hi_v.max(v);
    }
    if lo_u > hi_u {
        return 0;
    }
    let (u0, v0) = (lo_u.ceil() as i64, lo_v.ceil() as i64);
    let (cw, ch) = (
        (hi_u.floor() as i64 - u0 + 1).max(0) as usize,
        (hi_v.floor() as i64 - v0 + 1).max(0) as usize,
    );
    scratch.clear();
    scratch.resize(cw * ch, false);
    for tri in &mesh.triangles {
        let [Some(a), Some(b), Some(c)] = tri.map(|i| projected[i as usize]) else {
            continue;
        };
        let area = (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1);
        if area.abs() < 1e-9 {
            continue;
        }
        let inv = 1.0 / area;
        let min_u = a.0.min(b.0).min(c.0).ceil() as i64;
        let max_u = a.0.max(b.0).max(c.0).floor() as i64;
        let min_v = a.1.min(b.1).min(c.1).ceil() as i64;
        let max_v = a.1.max(b.1).max(c.1).floor() as i64;
        for v in min_v..=max_v {
            for u in min_u..=max_u {
                let (uf, vf) = (u as f32, v as f32);
                let w0 = ((b.0 - uf) * (c.1 - vf) - (c.0 - uf) * (b.1 - vf)) * inv;
                let w1 = ((c.0 - uf) * (a.1 - vf) - (a.0 - uf) * (c.1 - vf)) * inv;
                if w0 >= 0.0 && w1 >= 0.0 && w0 + w1 <= 1.0 {
                    scratch[(v - v0) as usize * cw + (u - u0) as usize] = true;
                }
            }
        }
    }
    scratch.iter().filter(|&&b| b).count()
}

impl Renderer {
    /// Darkens what the shadow map says the light cannot reach, by the share of each pixel's
    /// brightness that came straight from the light.
    pub fn apply_shadows(&mut self, map: &ShadowMap) {
        let k = self.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let (fx, fy, cx, cy) = (k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32);
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let z = self.depth_m[i];
                if !z.is_finite() || self.direct_share[i] <= 0.0 {
                    continue;
                }
                let p = Point3::new((u as f32 - cx) / fx * z, (v as f32 - cy) / fy * z, z);
                let light = map.light_at(p);
                if light < 1.0 {
                    let f = 1.0 - self.direct_share[i] * (1.0 - light);
                    for c in &mut self.rgb[3 * i..3 * i + 3] {
                        *c = (*c as f32 * f) as u8;
                    }
                }
            }
        }
    }

    /// The colour image, for the colour camera's own effects.
    pub fn rgb_mut(&mut self) -> &mut [u8] {
        &mut self.rgb
    }
}

/// Diffuse light `s` on `rgb` plus a white highlight `spec`, tinted by the light's colour.
#[inline]
fn lit(rgb: [u8; 3], s: f32, spec: f32, tint: [f32; 3]) -> [f32; 3] {
    let mut c = shade(rgb, s, tint);
    for (c, t) in c.iter_mut().zip(tint) {
        *c += 255.0 * spec * t;
    }
    c
}

/// The share of a lit pixel's brightness that the light gives directly (not ambient).
#[inline]
fn direct_share(s: f32, spec: f32, rgb: [u8; 3], ambient: f32) -> f32 {
    let luma = (rgb[0] as f32 + rgb[1] as f32 + rgb[2] as f32) / 3.0;
    let ambient_part = ambient * luma;
    let total = s * luma + 255.0 * spec;
    if total <= 1e-3 {
        0.0
    } else {
        (1.0 - ambient_part / total).clamp(0.0, 1.0)
    }
}

#[inline]
fn shade(rgb: [u8; 3], s: f32, tint: [f32; 3]) -> [f32; 3] {
    [
        rgb[0] as f32 * s * tint[0],
        rgb[1] as f32 * s * tint[1],
        rgb[2] as f32 * s * tint[2],
    ]
}

#[inline]
fn to_u8(c: [f32; 3]) -> [u8; 3] {
    c.map(|x| x.clamp(0.0, 255.0) as u8)
}
