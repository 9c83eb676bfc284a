//! A scene: camera, floor and walls, lighting, one drill (or none), distractors.
//!
//! World frame: metres, Z up, floor z = 0, camera above the origin looking along +Y
//! (see [`CameraPose`]). Rendering a scene gives a [`SimFrame`] whose ground truth is in
//! the camera optical frame.

use std::sync::Arc;

use graspline_framedir::{DrillTruth, GraspTruth, GroundTruth, RgbdImage};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use shared_types::CameraIntrinsics;

use crate::camera::CameraPose;
use crate::colour_camera::ColourCamera;
use crate::drill::DrillModel;
use crate::mesh::Mesh;
use crate::noise::{self, NoiseModel};
use crate::render::{self, Lighting, MeshInstance, PixelClass, PlaneSurface, Renderer};
use crate::shadow::ShadowMap;
use crate::surface::{Pattern, Recolour};

/// How a drill rests on the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Posture {
    /// On its battery, as in the paper.
    Standing,
    /// On its left side (canonical -Y down), so a side handle on +Y points up.
    Lying,
}

impl Posture {
    pub fn name(&self) -> &'static str {
        match self {
            Self::Standing => "standing",
            Self::Lying => "lying",
        }
    }
}

/// A drill model placed in the world.
#[derive(Debug, Clone)]
pub struct PlacedDrill {
    pub model: Arc<DrillModel>,
    pub posture: Posture,
    pub world_from_drill: Isometry3<f64>,
}

impl PlacedDrill {
    /// Puts the drill on the floor so that its grip centre is above `grip_xy_m` (world) and
    /// its chuck, projected onto the floor, points `yaw_rad` counter-clockwise from world +X.
    pub fn on_floor(
        model: Arc<DrillModel>,
        posture: Posture,
        grip_xy_m: [f64; 2],
        yaw_rad: f64,
    ) -> Self {
        let rest = match posture {
            Posture::Standing => UnitQuaternion::identity(),
            Posture::Lying => {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
            }
        };
        let lowest_z = model
            .mesh
            .positions
            .iter()
            .map(|p| (rest * p.cast::<f64>()).z)
            .fold(f64::INFINITY, f64::min);
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad);
        let rotation = yaw * rest;
        let grip = rotation * model.grip_center_m.cast::<f64>();
        let t = Vector3::new(grip_xy_m[0] - grip.x, grip_xy_m[1] - grip.y, -lowest_z);
        Self {
            model,
            posture,
            world_from_drill: Isometry3::from_parts(Translation3::from(t), rotation),
        }
    }

    pub fn grip_center_world(&self) -> Point3<f64> {
        self.world_from_drill * self.model.grip_center_m.cast::<f64>()
    }

    /// The eight corners of the drill's bounding box, in the world.
    pub fn corners_world(&self) -> [Point3<f64>; 8] {
        let (lo, hi) = (
            self.model.bbox_min_m.cast::<f64>(),
            self.model.bbox_max_m.cast::<f64>(),
        );
        std::array::from_fn(|i| {
            let p = Point3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            self.world_from_drill * p
        })
    }
}

/// A vertical wall, the world points p with `normal_world`·p = `distance_m`; `normal_world`
/// is horizontal and points away from the camera, which sees the wall's front.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub normal_world: Vector3<f64>,
    pub distance_m: f64,
    pub rgb: [u8; 3],
    pub alt_rgb: [u8; 3],
    pub tile_m: f64,
}

/// A table the drill stands on. Its top is the world's z = 0, the support every other part
/// of the scene is placed on; the room's floor lies `drop_m` below, and past the top's edges
/// the camera sees down to it (a box reaching past the edge has depth jumping to the floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    pub top_min_xy_m: [f64; 2],
    pub top_max_xy_m: [f64; 2],
    pub drop_m: f64,
    pub rgb: [u8; 3],
}

impl Table {
    /// A solid block from the floor to the top (what the camera sees of a table or a counter
    /// near its top edge; legs would only add holes under it).
    pub fn mesh(&self) -> Mesh {
        let [x0, y0] = self.top_min_xy_m.map(|v| v as f32);
        let [x1, y1] = self.top_max_xy_m.map(|v| v as f32);
        crate::primitives::cuboid(
            Point3::new(x0, y0, -self.drop_m as f32),
            Point3::new(x1, y1, 0.0),
            self.rgb,
        )
    }
}

/// Colours and light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    pub floor_rgb: [u8; 3],
    pub floor_alt_rgb: [u8; 3],
    pub floor_tile_m: f64,
    /// What the colour camera sees where there is no surface.
    pub background_rgb: [u8; 3],
    /// Unit vector toward the light, world frame.
    pub to_light_world: Vector3<f64>,
    pub ambient: f32,
    pub diffuse: f32,
    pub tint: [f32; 3],
}

impl Default for Appearance {
    /// Neutral grey floor under light from above and behind the camera, like the paper's Gazebo world.
    fn default() -> Self {
        Self {
            floor_rgb: [150, 150, 150],
            floor_alt_rgb: [135, 135, 135],
            floor_tile_m: 0.5,
            background_rgb: [178, 204, 230],
            to_light_world: Vector3::new(0.2, -0.4, 1.0).normalize(),
            ambient: 0.35,
            diffuse: 0.65,
            tint: [1.0, 1.0, 1.0],
        }
    }
}

/// What the rich look adds to a scene: textured surfaces, highlights, cast shadows, a drill
/// of another colour and a real colour camera's faults. A scene without one renders as
/// before (flat colours, checkers, matte, no shadows), bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RichLook {
    pub floor: Pattern,
    pub walls: Pattern,
    pub table: Pattern,
    pub specular: f32,
    pub shininess: f32,
    pub shadows: bool,
    pub drill_recolour: Option<Recolour>,
    pub camera: ColourCamera,
    /// Seeds the colour camera's noise.
    pub seed: u64,
}

/// Everything needed to render one frame.
#[derive(Debug, Clone)]
pub struct Scene {
    pub intrinsics: CameraIntrinsics,
    pub camera: CameraPose,
    pub appearance: Appearance,
    pub walls: Vec<Wall>,
    pub drill: Option<PlacedDrill>,
    /// Meshes already in the world frame.
    pub distractors: Vec<Mesh>,
    /// `None`: the drill stands on the floor.
    pub table: Option<Table>,
    pub noise: NoiseModel,
    /// Seeds the depth noise, so a scene renders identically every time.
    pub noise_seed: u64,
    /// The scenario's own parameters, copied into the ground truth.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// `None`: the plain look.
    pub look: Option<RichLook>,
}

impl Scene {
    pub fn new(intrinsics: CameraIntrinsics, camera: CameraPose) -> Self {
        Self {
            intrinsics,
            camera,
            appearance: Appearance::default(),
            walls: Vec::new(),
            drill: None,
            distractors: Vec::new(),
            table: None,
            noise: NoiseModel::Ideal,
            noise_seed: 0,
            params: serde_json::Map::new(),
            look: None,
        }
    }

    /// Whether the drill's grip centre projects inside the image (the drill may still be cut
    /// by the border).
    pub fn grip_in_view(&self) -> bool {
        let Some(drill) = &self.drill else {
            return false;
        };
        let q = self.camera.world_from_camera().inverse() * drill.grip_center_world();
        let k = &self.intrinsics;
        k.project([q.x, q.y, q.z]).is_some_and(|[u, v]| {
            u >= 0.0 && v >= 0.0 && u <= k.width as f64 - 1.0 && v <= k.height as f64 - 1.0
        })
    }

    /// Whether every corner of the drill's bounding box projects inside the image with
    /// `margin_px` to spare.
    pub fn drill_fully_in_view(&self, margin_px: f64) -> bool {
        let Some(drill) = &self.drill else {
            return false;
        };
        let camera_from_world = self.camera.world_from_camera().inverse();
        let k = &self.intrinsics;
        drill.corners_world().iter().all(|p| {
            let q = camera_from_world * p;
            k.project([q.x, q.y, q.z]).is_some_and(|[u, v]| {
                u >= margin_px - 0.5
                    && v >= margin_px - 0.5
                    && u <= k.width as f64 - 0.5 - margin_px
                    && v <= k.height as f64 - 0.5 - margin_px
            })
        })
    }
}

/// One rendered frame with its ground truth.
#[derive(Debug, Clone)]
pub struct SimFrame {
    pub intrinsics: CameraIntrinsics,
    pub image: RgbdImage,
    pub truth: GroundTruth,
}

/// Renders scenes; owns the buffers so that a stream of frames allocates little.
pub struct Simulator {
    renderer: Renderer,
    coverage_scratch: Vec<bool>,
}

impl Simulator {
    pub fn new(intrinsics: CameraIntrinsics) -> Self {
        Self {
            renderer: Renderer::new(intrinsics),
            coverage_scratch: Vec::new(),
        }
    }

    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// Rasterizes the scene into the renderer's buffers (no noise, no ground truth).
    ///
    /// # Panics
    /// If the scene's intrinsics differ from the simulator's.
    pub fn rasterize(&mut self, scene: &Scene) {
        assert_eq!(
            scene.intrinsics,
            *self.renderer.intrinsics(),
            "one simulator per camera model"
        );
        let world_from_camera = scene.camera.world_from_camera();
        let camera_from_world = world_from_camera.inverse();
        let cfw32: Isometry3<f32> = camera_from_world.cast();
        let a = &scene.appearance;
        let look = scene.look.as_ref();
        let mut planes = vec![plane(
            &camera_from_world,
            Vector3::z(),
            scene.table.map_or(0.0, |t| t.drop_m),
            PixelClass::Floor,
            PlaneLook {
                tile_m: a.floor_tile_m,
                rgb: a.floor_rgb,
                alt_rgb: a.floor_alt_rgb,
                pattern: look.map_or(Pattern::Plain, |l| l.floor),
            },
        )];
        for w in &scene.walls {
            // The wall's visible side faces the camera: its normal points back toward it.
            planes.push(plane(
                &camera_from_world,
                -w.normal_world,
                w.distance_m,
                PixelClass::Wall,
                PlaneLook {
                    tile_m: w.tile_m,
                    rgb: w.rgb,
                    alt_rgb: w.alt_rgb,
                    pattern: look.map_or(Pattern::Plain, |l| l.walls),
                },
            ));
        }
        let light = Lighting {
            to_light: (camera_from_world.rotation * a.to_light_world).cast::<f32>(),
            ambient: a.ambient,
            diffuse: a.diffuse,
            tint: a.tint,
            specular: look.map_or(0.0, |l| l.specular),
            shininess: look.map_or(1.0, |l| l.shininess),
        };
        let table = scene.table.map(|t| match look {
            Some(l) => t.mesh().with_pattern(l.table),
            None => t.mesh(),
        });
        let mut meshes: Vec<MeshInstance<'_>> = scene
            .distractors
            .iter()
            .chain(&table)
            .map(|m| MeshInstance {
                mesh: m,
                camera_from_model: cfw32,
                class: PixelClass::Distractor,
                recolour: None,
            })
            .collect();
        if let Some(d) = &scene.drill {
            meshes.push(MeshInstance {
                mesh: &d.model.mesh,
                camera_from_model: (camera_from_world * d.world_from_drill).cast(),
                class: PixelClass::Drill,
                recolour: look.and_then(|l| l.drill_recolour),
            });
        }
        self.renderer
            .render(&planes, &meshes, &light, a.background_rgb);
        if look.is_some_and(|l| l.shadows)
            && let Some(map) = ShadowMap::build(&meshes, light.to_light)
        {
            self.renderer.apply_shadows(&map);
        }
    }

    /// Renders the scene with its noise model and computes its ground truth.
    pub fn render(&mut self, scene: &Scene) -> SimFrame {
        self.rasterize(scene);
        let mut depth = Vec::new();
        let mut rng = Pcg64::seed_from_u64(scene.noise_seed);
        noise::depth_image(&self.renderer, scene.noise, &mut rng, &mut depth);
        let k = scene.intrinsics;
        let mut rgb = self.renderer.rgb().to_vec();
        if let Some(look) = &scene.look {
            let mut rng = Pcg64::seed_from_u64(look.seed);
            look.camera.apply(&mut rgb, k.width as usize, &mut rng);
        }
        let image = RgbdImage::new(k.width, k.height, rgb, depth)
            .expect("renderer buffers match the intrinsics");
        let truth = self.ground_truth(scene);
        SimFrame {
            intrinsics: k,
            image,
            truth,
        }
    }

    /// Ground truth of the last rasterized scene, in the camera optical frame.
    fn ground_truth(&mut self, scene: &Scene) -> GroundTruth {
        let world_from_camera = scene.camera.world_from_camera();
        let camera_from_world = world_from_camera.inverse();
        let n = camera_from_world.rotation * Vector3::z();
        let mut params = scene.params.clone();
        params.insert("noise".into(), scene.noise.name().into());
        let drill = scene.drill.as_ref().and_then(|d| {
            let bbox = class_bbox(
                self.renderer.classes(),
                scene.intrinsics.width as usize,
                PixelClass::Drill,
            )?;
            let camera_from_drill = camera_from_world * d.world_from_drill;
            let visible = self
                .renderer
                .classes()
                .iter()
                .filter(|&&c| c == PixelClass::Drill)
                .count();
            let coverage = render::unoccluded_coverage(
                &d.model.mesh,
                &camera_from_drill.cast(),
                &scene.intrinsics,
                &mut self.coverage_scratch,
            );
            let grip = camera_from_drill * d.model.grip_center_m.cast::<f64>();
            let axis = camera_from_drill.rotation * d.model.chuck_axis.into_inner().cast::<f64>();
            params.insert("posture".into(), d.posture.name().into());
            params.insert("side_handle".into(), d.model.side_handle.into());
            Some(DrillTruth {
                name: d.model.name.clone(),
                bbox_xyxy: bbox,
                grasp: Some(GraspTruth {
                    position_m: grip.coords.into(),
                    chuck_axis: axis.normalize().into(),
                }),
                visible_fraction: if coverage == 0 {
                    0.0
                } else {
                    (visible as f64 / coverage as f64).min(1.0)
                },
            })
        });
        GroundTruth {
            floor_normal: n.into(),
            floor_offset_m: scene.camera.height_m,
            drill,
            params,
        }
    }
}

/// How a floor or wall looks: checker tiles of two colours, under a pattern.
struct PlaneLook {
    tile_m: f64,
    rgb: [u8; 3],
    alt_rgb: [u8; 3],
    pattern: Pattern,
}

fn plane(
    camera_from_world: &Isometry3<f64>,
    normal_world: Vector3<f64>,
    offset_world: f64,
    class: PixelClass,
    look: PlaneLook,
) -> PlaneSurface {
    // n·p_w + d = 0 with p_w = R^T (p_c - t): n_c = R n, d_c = d - n_c·t.
    let n_c = camera_from_world.rotation * normal_world;
    let d_c = offset_world - n_c.dot(&camera_from_world.translation.vector);
    // Checker coordinates: world x and (for a floor) y, or the wall's horizontal and z.
    let world_from_camera = camera_from_world.inverse();
    let pattern_from_world = if normal_world.z.abs() > 0.9 {
        Isometry3::identity()
    } else {
        let h = Vector3::z().cross(&normal_world).normalize();
        let r = nalgebra::Matrix3::from_rows(&[
            h.transpose(),
            Vector3::z().transpose(),
            normal_world.transpose(),
        ]);
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r)),
        )
    };
    PlaneSurface {
        normal: n_c.cast(),
        offset_m: d_c as f32,
        class,
        pattern_from_camera: (pattern_from_world * world_from_camera).cast(),
        tile_m: look.tile_m as f32,
        rgb: look.rgb,
        alt_rgb: look.alt_rgb,
        pattern: look.pattern,
    }
}

/// Pixel-edge box [x0, y0, x1, y1] of the pixels of one class (pixel centres at integers).
fn class_bbox(classes: &[PixelClass], width: usize, class: PixelClass) -> Option<[f64; 4]> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, _) in classes.iter().enumerate().filter(|(_, c)| **c == class) {
        let (x, y) = (i % width, i / width);
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    (x0 != usize::MAX).then_some({
        [
            x0 as f64 - 0.5,
            y0 as f64 - 0.5,
            x1 as f64 + 0.5,
            y1 as f64 + 0.5,
        ]
    })
}
