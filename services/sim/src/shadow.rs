//! Cast shadows of a directional light: a shadow map of the scene's meshes seen along the
//! light, looked up for every camera pixel with a 3x3 percentage-closer filter so that
//! shadow edges are soft, as under a real lamp or window.
//!
//! Only meshes cast shadows (drill, distractors, table): the floor and walls are infinite
//! planes and would only shadow what lies behind them.

use nalgebra::{Point3, Vector3};

use crate::mesh::Mesh;
use crate::render::MeshInstance;

/// Texels per side of the map.
const MAP_TEXELS: usize = 512;
/// How far a surface must lie behind the nearest occluder to be in shadow, in metres plus
/// texels of the map (slope bias): a surface must not shadow itself.
const BIAS_M: f32 = 0.004;
const BIAS_TEXELS: f32 = 1.5;

/// Heights toward the light of the nearest occluder, over a grid across the light direction.
pub struct ShadowMap {
    e1: Vector3<f32>,
    e2: Vector3<f32>,
    to_light: Vector3<f32>,
    origin: [f32; 2],
    texel_m: f32,
    /// Largest height toward the light of any mesh over each texel; -inf where none.
    top: Vec<f32>,
}

impl ShadowMap {
    /// Builds the map of `meshes` (camera frame) for a light toward `to_light` (camera frame,
    /// unit). `None` when there is nothing to cast a shadow.
    pub fn build(meshes: &[MeshInstance<'_>], to_light: Vector3<f32>) -> Option<Self> {
        let l = to_light.normalize();
        let helper = if l.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = l.cross(&helper).normalize();
        let e2 = l.cross(&e1);
        let project = |p: &Point3<f32>| [p.coords.dot(&e1), p.coords.dot(&e2), p.coords.dot(&l)];
        let mut lo = [f32::INFINITY; 2];
        let mut hi = [f32::NEG_INFINITY; 2];
        let mut projected: Vec<Vec<[f32; 3]>> = Vec::with_capacity(meshes.len());
        for m in meshes {
            let pts: Vec<[f32; 3]> = m
                .mesh
                .positions
                .iter()
                .map(|p| project(&(m.camera_from_model * p)))
                .collect();
            for q in &pts {
                lo = [lo[0].min(q[0]), lo[1].min(q[1])];
                hi = [hi[0].max(q[0]), hi[1].max(q[1])];
            }
            projected.push(pts);
        }
        if !(lo[0] < hi[0] && lo[1] < hi[1]) {
            return None;
        }
        let texel_m = (hi[0] - lo[0]).max(hi[1] - lo[1]) / (MAP_TEXELS - 1) as f32;
        let mut map = Self {
            e1,
            e2,
            to_light: l,
            origin: lo,
            texel_m,
            top: vec![f32::NEG_INFINITY; MAP_TEXELS * MAP_TEXELS],
        };
        for (m, pts) in meshes.iter().zip(&projected) {
            map.splat(m.mesh, pts);
        }
        Some(map)
    }

    fn splat(&mut self, mesh: &Mesh, pts: &[[f32; 3]]) {
        let n = MAP_TEXELS as i32;
        let to_grid = |q: &[f32; 3]| {
            (
                (q[0] - self.origin[0]) / self.texel_m,
                (q[1] - self.origin[1]) / self.texel_m,
                q[2],
            )
        };
        for tri in &mesh.triangles {
            let [a, b, c] = tri.map(|i| to_grid(&pts[i as usize]));
            let area = (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1);
            let min_u = (a.0.min(b.0).min(c.0).floor() as i32).max(0);
            let max_u = (a.0.max(b.0).max(c.0).ceil() as i32).min(n - 1);
            let min_v = (a.1.min(b.1).min(c.1).floor() as i32).max(0);
            let max_v = (a.1.max(b.1).max(c.1).ceil() as i32).min(n - 1);
            if area.abs() < 1e-9 {
                // Edge-on to the light: it covers no area but still blocks a line of texels.
                let h = a.2.max(b.2).max(c.2);
                for v in min_v..=max_v {
                    for u in min_u..=max_u {
                        let t = &mut self.top[v as usize * MAP_TEXELS + u as usize];
                        *t = t.max(h);
                    }
                }
                continue;
            }
            let inv = 1.0 / area;
            for v in min_v..=max_v {
                for u in min_u..=max_u {
                    let (uf, vf) = (u as f32, v as f32);
                    let w0 = ((b.0 - uf) * (c.1 - vf) - (c.0 - uf) * (b.1 - vf)) * inv;
                    let w1 = ((c.0 - uf) * (a.1 - vf) - (a.0 - uf) * (c.1 - vf)) * inv;
                    let w2 = 1.0 - w0 - w1;
                    // A texel touched by the triangle counts (conservative), so thin parts
                    // such as a hammer handle still cast a shadow.
                    let tol = 0.5 * inv.abs() * (b.0 - a.0).abs().max((c.1 - a.1).abs());
                    if w0 < -tol || w1 < -tol || w2 < -tol {
                        continue;
                    }
                    let h = w0 * a.2 + w1 * b.2 + w2 * c.2;
                    let t = &mut self.top[v as usize * MAP_TEXELS + u as usize];
                    *t = t.max(h);
                }
            }
        }
    }

    /// Fraction of the light reaching camera-frame point `p`: 1 lit, 0 fully shadowed.
    pub fn light_at(&self, p: Point3<f32>) -> f32 {
        let gu = (p.coords.dot(&self.e1) - self.origin[0]) / self.texel_m;
        let gv = (p.coords.dot(&self.e2) - self.origin[1]) / self.texel_m;
        let h = p.coords.dot(&self.to_light) + BIAS_M + BIAS_TEXELS * self.texel_m;
        let (u0, v0) = (gu.round() as i32, gv.round() as i32);
        let n = MAP_TEXELS as i32;
        let mut lit = 0;
        for dv in -1..=1 {
            for du in -1..=1 {
                let (u, v) = (u0 + du, v0 + dv);
                let blocked = (0..n).contains(&u)
                    && (0..n).contains(&v)
                    && self.top[v as usize * MAP_TEXELS + u as usize] > h;
                lit += usize::from(!blocked);
            }
        }
        lit as f32 / 9.0
    }
}
