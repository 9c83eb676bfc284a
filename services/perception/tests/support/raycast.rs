//! Analytic ray-caster for tests: a floor plus a drill made of boxes and cylinders, with
//! exact ground truth, seen by a 640x480 camera (fx = fy = 525) at any height, pitch, roll.
//!
//! World frame: metres, Z up, floor z = 0; the camera stands at (0, 0, height) looking
//! along +X (pitched down, rolled). Drill frame = the drill.toml canonical frame: Z up
//! standing on its battery, chuck toward +X, mid-plane X-Z, side handle toward +Y.
#![allow(dead_code)]

use graspline_perception::PixelBox;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg32;
use shared_types::CameraIntrinsics;

#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Axis-aligned box in its local frame.
    Box { half: Vector3<f64> },
    /// Elliptic cylinder along local z (semi-axes a along x, b along y).
    Cyl { a: f64, b: f64, half_len: f64 },
}

/// A primitive placed by `pose` (parent from local).
#[derive(Debug, Clone, Copy)]
pub struct Prim {
    pub pose: Isometry3<f64>,
    pub shape: Shape,
}

impl Prim {
    pub fn cuboid(centre: [f64; 3], half: [f64; 3]) -> Self {
        Self {
            pose: Isometry3::translation(centre[0], centre[1], centre[2]),
            shape: Shape::Box { half: half.into() },
        }
    }
    /// Round cylinder of radius `r` along `axis` ('x', 'y' or 'z') from `centre`.
    pub fn cylinder(centre: [f64; 3], axis: char, r: f64, half_len: f64) -> Self {
        let rot = match axis {
            'x' => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
            'y' => {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2)
            }
            _ => UnitQuaternion::identity(),
        };
        Self {
            pose: Isometry3::from_parts(Translation3::new(centre[0], centre[1], centre[2]), rot),
            shape: Shape::Cyl {
                a: r,
                b: r,
                half_len,
            },
        }
    }

    /// Pixel rectangle (u0, v0, u1, v1) that contains the primitive's image.
    fn screen_rect(&self, cam_from_world: &Isometry3<f64>, k: &CameraIntrinsics) -> [f64; 4] {
        let e = match self.shape {
            Shape::Box { half } => half,
            Shape::Cyl { a, b, half_len } => Vector3::new(a, b, half_len),
        };
        let mut r = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for i in 0..8 {
            let c = Point3::new(
                if i & 1 == 0 { -e.x } else { e.x },
                if i & 2 == 0 { -e.y } else { e.y },
                if i & 4 == 0 { -e.z } else { e.z },
            );
            let p = cam_from_world * (self.pose * c);
            if p.z < 0.01 {
                return [0.0, 0.0, k.width as f64, k.height as f64];
            }
            let (u, v) = (k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy);
            r = [r[0].min(u), r[1].min(v), r[2].max(u), r[3].max(v)];
        }
        [r[0] - 2.0, r[1] - 2.0, r[2] + 2.0, r[3] + 2.0]
    }

    /// Ray parameter of the first hit, in the ray's own parametrisation.
    fn hit(&self, o: &Point3<f64>, d: &Vector3<f64>) -> Option<f64> {
        let o = self.pose.inverse_transform_point(o);
        let d = self.pose.inverse_transform_vector(d);
        match self.shape {
            Shape::Box { half } => slab(&o.coords, &d, &(-half), &half),
            Shape::Cyl { a, b, half_len } => {
                let (ox, oy, dx, dy) = (o.x / a, o.y / b, d.x / a, d.y / b);
                let qa = dx * dx + dy * dy;
                let qb = 2.0 * (ox * dx + oy * dy);
                let qc = ox * ox + oy * oy - 1.0;
                let mut best = f64::INFINITY;
                if qa > 1e-15 {
                    let disc = qb * qb - 4.0 * qa * qc;
                    if disc >= 0.0 {
                        let t = (-qb - disc.sqrt()) / (2.0 * qa);
                        if t > 1e-9 && (o.z + t * d.z).abs() <= half_len {
                            best = t;
                        }
                    }
                }
                if d.z.abs() > 1e-15 {
                    for cap in [-half_len, half_len] {
                        let t = (cap - o.z) / d.z;
                        let (x, y) = ((o.x + t * d.x) / a, (o.y + t * d.y) / b);
                        if t > 1e-9 && x * x + y * y <= 1.0 && t < best {
                            best = t;
                        }
                    }
                }
                best.is_finite().then_some(best)
            }
        }
    }
}

fn slab(o: &Vector3<f64>, d: &Vector3<f64>, lo: &Vector3<f64>, hi: &Vector3<f64>) -> Option<f64> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..3 {
        if d[i].abs() < 1e-15 {
            if o[i] < lo[i] || o[i] > hi[i] {
                return None;
            }
        } else {
            let (a, b) = ((lo[i] - o[i]) / d[i], (hi[i] - o[i]) / d[i]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t1 >= t0 && t0 > 1e-9).then_some(t0)
}

/// Procedural drill in the canonical frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrillSpec {
    pub side_handle: bool,
    pub trigger: bool,
}

impl DrillSpec {
    pub const A: Self = Self {
        side_handle: false,
        trigger: true,
    };
    pub const B: Self = Self {
        side_handle: true,
        trigger: true,
    };

    /// (parts, grip centre, chuck axis) in the drill frame.
    pub fn parts(&self) -> (Vec<Prim>, Point3<f64>, Vector3<f64>) {
        let mut p = vec![
            Prim::cuboid([0.0, 0.0, 0.035], [0.065, 0.04, 0.035]),
            Prim {
                pose: Isometry3::translation(-0.025, 0.0, 0.115),
                shape: Shape::Cyl {
                    a: 0.024,
                    b: 0.016,
                    half_len: 0.045,
                },
            },
            Prim::cylinder([-0.0125, 0.0, 0.195], 'x', 0.035, 0.0725),
            Prim::cylinder([0.0925, 0.0, 0.195], 'x', 0.02, 0.0325),
        ];
        if self.trigger {
            p.push(Prim::cuboid([0.0045, 0.0, 0.1425], [0.0065, 0.006, 0.0175]));
        }
        if self.side_handle {
            p.push(Prim::cylinder([0.04, 0.08, 0.19], 'y', 0.016, 0.05));
        }
        // Grip volume: the elliptic cylinder over the band 0.07..0.16 (trigger excluded).
        (p, Point3::new(-0.025, 0.0, 0.115), Vector3::x())
    }
}

#[derive(Debug, Clone)]
pub struct Scene {
    pub camera_height_m: f64,
    /// None: aim the optical axis at the grip centre.
    pub pitch_down_deg: Option<f64>,
    pub roll_deg: f64,
    pub drill: DrillSpec,
    /// Horizontal distance of the grip centre ahead of the camera, and to its left (+Y).
    pub distance_m: f64,
    pub lateral_m: f64,
    /// Drill yaw about world Z; 0 = chuck pointing away from the camera.
    pub yaw_deg: f64,
    /// Lying on its side (rotated +90° about the chuck axis, side handle up).
    pub lying: bool,
    /// Extra objects in world coordinates.
    pub distractors: Vec<Prim>,
    /// Gaussian depth noise sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 when set (seed).
    pub noise_seed: Option<u64>,
}

impl Scene {
    /// The paper's set-up: level camera 0.22 m above the floor.
    pub fn paper(drill: DrillSpec, distance_m: f64, yaw_deg: f64) -> Self {
        Self {
            camera_height_m: 0.22,
            pitch_down_deg: Some(0.0),
            roll_deg: 0.0,
            drill,
            distance_m,
            lateral_m: 0.0,
            yaw_deg,
            lying: false,
            distractors: Vec::new(),
            noise_seed: None,
        }
    }
}

/// A rendered frame with ground truth in the camera optical frame.
#[derive(Debug, Clone)]
pub struct Frame {
    pub intrinsics: CameraIntrinsics,
    pub depth: Vec<u16>,
    /// Tight box around the drill's pixels.
    pub bbox: PixelBox,
    pub grip_center: Point3<f64>,
    pub chuck_axis: Vector3<f64>,
    /// Floor normal (up) and offset in the camera frame.
    pub floor_normal: Vector3<f64>,
    pub floor_offset_m: f64,
}

impl Frame {
    /// The tight box grown by `frac` of its size on every side.
    pub fn loose_bbox(&self, frac: f32) -> PixelBox {
        let (w, h) = (self.bbox.x1 - self.bbox.x0, self.bbox.y1 - self.bbox.y0);
        PixelBox {
            x0: self.bbox.x0 - frac * w,
            y0: self.bbox.y0 - frac * h,
            x1: self.bbox.x1 + frac * w,
            y1: self.bbox.y1 + frac * h,
        }
    }
}

pub fn render(scene: &Scene) -> Frame {
    let k = CameraIntrinsics::default();
    let (parts, grip_d, axis_d) = scene.drill.parts();
    // Drill frame -> world.
    let mut drill_rot =
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), scene.yaw_deg.to_radians());
    let mut lift = 0.0;
    if scene.lying {
        drill_rot *=
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        lift = 0.04; // battery half-width: it rests on its -Y flank
    }
    let grip_rot = drill_rot * grip_d;
    let world_from_drill = Isometry3::from_parts(
        Translation3::new(
            scene.distance_m - grip_rot.x,
            scene.lateral_m - grip_rot.y,
            lift,
        ),
        drill_rot,
    );
    let grip_w = world_from_drill * grip_d;
    let axis_w = world_from_drill * axis_d;

    let pitch = scene
        .pitch_down_deg
        .map(f64::to_radians)
        .unwrap_or_else(|| (scene.camera_height_m - grip_w.z).atan2(scene.distance_m));
    let level = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        0.0, 0.0, 1.0, //
        -1.0, 0.0, 0.0, //
        0.0, -1.0, 0.0,
    ));
    let rot = UnitQuaternion::from_rotation_matrix(&level)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), scene.roll_deg.to_radians());
    let world_from_cam =
        Isometry3::from_parts(Translation3::new(0.0, 0.0, scene.camera_height_m), rot);

    let drill: Vec<Prim> = parts
        .iter()
        .map(|p| Prim {
            pose: world_from_drill * p.pose,
            shape: p.shape,
        })
        .collect();
    let objects: Vec<&Prim> = drill.iter().chain(scene.distractors.iter()).collect();
    let n_drill = drill.len();
    let cam_from_world = world_from_cam.inverse();
    let rects: Vec<[f64; 4]> = objects
        .iter()
        .map(|p| p.screen_rect(&cam_from_world, &k))
        .collect();

    let mut rng = scene.noise_seed.map(Pcg32::seed_from_u64);
    let (w, h) = (k.width as usize, k.height as usize);
    let mut depth = vec![0u16; w * h];
    let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
    let o = Point3::from(world_from_cam.translation.vector);
    for v in 0..h {
        for u in 0..w {
            let dc = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let dw = world_from_cam.rotation * dc;
            let mut best = if dw.z < -1e-12 {
                -o.z / dw.z
            } else {
                f64::INFINITY
            };
            let mut is_drill = false;
            let (uf, vf) = (u as f64, v as f64);
            for (i, p) in objects.iter().enumerate() {
                let r = &rects[i];
                if uf < r[0] || vf < r[1] || uf > r[2] || vf > r[3] {
                    continue;
                }
                if let Some(t) = p.hit(&o, &dw)
                    && t < best
                {
                    best = t;
                    is_drill = i < n_drill;
                }
            }
            if best > 8.0 {
                continue;
            }
            if is_drill {
                (u0, v0, u1, v1) = (u0.min(u), v0.min(v), u1.max(u), v1.max(v));
            }
            let mut z = best; // dc.z = 1, so the ray parameter is the optical-axis depth
            if let Some(r) = rng.as_mut() {
                let sigma = 0.0012 + 0.0019 * (z - 0.4).powi(2);
                z += sigma * gaussian(r);
            }
            depth[v * w + u] = (z * 1000.0).round().clamp(0.0, 65535.0) as u16;
        }
    }
    let up = cam_from_world.rotation * Vector3::z();
    let floor_pt = cam_from_world * Point3::new(scene.distance_m, 0.0, 0.0);
    let bbox = if u1 >= u0 && v1 >= v0 {
        PixelBox {
            x0: u0 as f32,
            y0: v0 as f32,
            x1: u1 as f32,
            y1: v1 as f32,
        }
    } else {
        PixelBox {
            x0: 0.0,
            y0: 0.0,
            x1: 0.0,
            y1: 0.0,
        }
    };
    Frame {
        intrinsics: k,
        depth,
        bbox,
        grip_center: cam_from_world * grip_w,
        chuck_axis: cam_from_world.rotation * axis_w,
        floor_normal: up,
        floor_offset_m: -up.dot(&floor_pt.coords),
    }
}

fn gaussian(r: &mut Pcg32) -> f64 {
    let u1: f64 = r.random::<f64>().max(1e-12);
    let u2: f64 = r.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
