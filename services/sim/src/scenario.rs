//! Scenario sets: the paper's 32 patterns and seeded random scenes.
//!
//! Every scene is a pure function of its set's options and its index, so frame 417 of a
//! random set is the same whatever `count` was asked for.

use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde_json::json;
use shared_types::CameraIntrinsics;

use crate::camera::CameraPose;
use crate::drill::{DrillLoadError, DrillModel, DrillSpec, find_mesh_drills};
use crate::household;
use crate::mesh::Mesh;
use crate::noise::NoiseModel;
use crate::photo::PhotoLibrary;
use crate::primitives;
use crate::scene::{Appearance, PlacedDrill, Posture, Scene, Table, Wall};

/// The paper's set-up: an ideal camera 0.22 m above the floor, optical axis level.
pub const PAPER_CAMERA_HEIGHT_M: f64 = 0.22;
pub const PAPER_DISTANCES_M: [f64; 2] = [0.6, 0.8];
pub const PAPER_YAWS_DEG: [f64; 8] = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0];

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    #[error(transparent)]
    Drill(#[from] DrillLoadError),
    #[error("no drill to place: the drill list is empty")]
    NoDrills,
    #[error(
        "no mesh drill (*/drill.toml) under {}: the repository ships them in data/drills; set GRASPLINE_DRILLS_DIR or pass another folder",
        .0.display()
    )]
    NoMeshDrills(PathBuf),
    #[error(
        "scene {index}: found no placement that keeps the whole drill in view after {tries} tries"
    )]
    NoPlacement { index: usize, tries: usize },
}

/// The paper's patterns for each drill: grip centre 0.6 and 0.8 m straight ahead on the
/// optical axis line, yaw 0..315 step 45 (yaw 0 = chuck to the camera's right, growing
/// counter-clockwise seen from above). Drills A and B by default: 32 scenes.
pub fn paper(
    drills: &[DrillSpec],
    noise: NoiseModel,
    intrinsics: CameraIntrinsics,
) -> Result<Vec<Scene>, ScenarioError> {
    let defaults = [DrillSpec::A, DrillSpec::B];
    let specs = if drills.is_empty() {
        &defaults[..]
    } else {
        drills
    };
    let mut scenes = Vec::with_capacity(specs.len() * 16);
    for spec in specs {
        let model = Arc::new(spec.nominal()?);
        for &distance_m in &PAPER_DISTANCES_M {
            for &yaw_deg in &PAPER_YAWS_DEG {
                let mut scene = Scene::new(intrinsics, CameraPose::level(PAPER_CAMERA_HEIGHT_M));
                scene.drill = Some(PlacedDrill::on_floor(
                    model.clone(),
                    Posture::Standing,
                    [0.0, distance_m],
                    yaw_deg.to_radians(),
                ));
                scene.noise = noise;
                scene.noise_seed = scenes.len() as u64;
                scene.params = params(json!({
                    "scenario": "paper",
                    "index": scenes.len(),
                    "distance_m": distance_m,
                    "yaw_deg": yaw_deg,
                    "lateral_m": 0.0,
                    "camera_height_m": PAPER_CAMERA_HEIGHT_M,
                    "pitch_deg": 0.0,
                    "roll_deg": 0.0,
                    "distractors": 0,
                }));
                scenes.push(scene);
            }
        }
    }
    Ok(scenes)
}

/// Options of the random set.
#[derive(Debug, Clone)]
pub struct RandomOptions {
    pub seed: u64,
    pub intrinsics: CameraIntrinsics,
    /// Drills to draw from; empty = A, B and every mesh drill in `mesh_drills_dir`.
    pub drills: Vec<DrillSpec>,
    pub mesh_drills_dir: Option<PathBuf>,
    pub noise: NoiseModel,
    pub distance_m: (f64, f64),
    pub camera_height_m: (f64, f64),
    pub pitch_down_deg: (f64, f64),
    pub roll_deg: (f64, f64),
    pub max_distractors: usize,
    /// Chance that the drill lies on its side instead of standing on its battery.
    pub lying_probability: f64,
    /// Chance of a scene with no drill at all (for detector training and false-positive tests).
    pub empty_probability: f64,
    /// Whether distractors may stand between the camera and the drill.
    pub allow_occlusion: bool,
    /// Whether part of the drill may fall outside the image.
    pub allow_cut_by_border: bool,
    /// Chance that the drill and the distractors stand on a table, with the room's floor
    /// below it visible past its edges (0 draws nothing, so older sets are unchanged).
    pub table_probability: f64,
    /// Textured surfaces, highlights, cast shadows, drills of other colours and a real colour
    /// camera's faults ([`crate::scene::RichLook`]); off, scenes render as they always have.
    pub rich_look: bool,
    /// Household clutter ([`crate::household::clutter`]), which may touch the drill, instead
    /// of the primitive distractors that keep their distance.
    pub household_clutter: bool,
    /// Photographs painted on walls, floors, tables and packaging of scenes in the rich look
    /// ([`household::photo_surfaces`]), for detector training; `None` changes nothing.
    pub photos: Option<PhotoLibrary>,
}

impl Default for RandomOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            intrinsics: CameraIntrinsics::default(),
            drills: Vec::new(),
            mesh_drills_dir: Some(crate::drill::default_drills_dir()),
            noise: NoiseModel::StructuredLight,
            distance_m: (0.4, 1.5),
            camera_height_m: (0.15, 1.2),
            pitch_down_deg: (0.0, 35.0),
            roll_deg: (-5.0, 5.0),
            max_distractors: 4,
            lying_probability: 0.0,
            empty_probability: 0.0,
            allow_occlusion: false,
            allow_cut_by_border: false,
            table_probability: 0.0,
            rich_look: false,
            household_clutter: false,
            photos: None,
        }
    }
}

impl RandomOptions {
    /// The household set: a drill on a table (most of the time) or the floor of a home or
    /// workshop, among clutter that may touch and partly hide it, seen by a robot's head or
    /// wrist camera 0.3-1.5 m away looking down 0-80 deg with up to 10 deg of roll, in the
    /// rich look, depth from an active-stereo (RealSense D4xx) camera; 30 % of the drills lie
    /// on their side.
    pub fn household() -> Self {
        Self {
            distance_m: (0.3, 1.5),
            camera_height_m: (0.15, 1.5),
            pitch_down_deg: (0.0, 80.0),
            roll_deg: (-10.0, 10.0),
            max_distractors: 8,
            lying_probability: 0.3,
            allow_occlusion: true,
            table_probability: 0.6,
            noise: NoiseModel::ActiveStereo,
            rich_look: true,
            household_clutter: true,
            ..Self::default()
        }
    }
}

/// A seeded, endless source of random scenes.
pub struct RandomScenes {
    opts: RandomOptions,
    /// Mesh drills are loaded once; procedural ones get new dimensions per scene.
    pool: Vec<PoolDrill>,
}

enum PoolDrill {
    Procedural(DrillSpec),
    Loaded(Arc<DrillModel>),
}

impl RandomScenes {
    pub fn new(opts: RandomOptions) -> Result<Self, ScenarioError> {
        let mut specs = opts.drills.clone();
        if specs.is_empty() {
            specs = vec![DrillSpec::A, DrillSpec::B];
            // A named folder that is missing or empty is an error, not a set of scenes
            // quietly without the real drills.
            if let Some(dir) = opts.mesh_drills_dir.as_deref() {
                let found = match dir.is_dir() {
                    true => find_mesh_drills(dir)?,
                    false => Vec::new(),
                };
                if found.is_empty() {
                    return Err(ScenarioError::NoMeshDrills(dir.to_owned()));
                }
                specs.extend(found.into_iter().map(DrillSpec::File));
            }
        }
        let pool = specs
            .into_iter()
            .map(|s| match s {
                DrillSpec::File(_) => s.nominal().map(|m| PoolDrill::Loaded(Arc::new(m))),
                _ => Ok(PoolDrill::Procedural(s)),
            })
            .collect::<Result<Vec<_>, _>>()?;
        if pool.is_empty() {
            return Err(ScenarioError::NoDrills);
        }
        Ok(Self { opts, pool })
    }

    pub fn options(&self) -> &RandomOptions {
        &self.opts
    }

    /// Scene number `index` of this set.
    pub fn scene(&self, index: usize) -> Result<Scene, ScenarioError> {
        let o = &self.opts;
        // Mixing the index through a second generator decorrelates neighbouring scenes.
        let mut rng =
            Pcg64::seed_from_u64(o.seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let appearance = random_appearance(&mut rng);
        let empty = rng.random_bool(o.empty_probability.clamp(0.0, 1.0));
        let model = match &self.pool[rng.random_range(0..self.pool.len())] {
            PoolDrill::Procedural(spec) => Arc::new(spec.randomized(&mut rng)?),
            PoolDrill::Loaded(m) => m.clone(),
        };
        let posture = if rng.random_bool(o.lying_probability.clamp(0.0, 1.0)) {
            Posture::Lying
        } else {
            Posture::Standing
        };

        const TRIES: usize = 400;
        for _ in 0..TRIES {
            let camera = CameraPose {
                height_m: rng.random_range(o.camera_height_m.0..=o.camera_height_m.1),
                pitch_down_rad: rng
                    .random_range(o.pitch_down_deg.0..=o.pitch_down_deg.1)
                    .to_radians(),
                roll_rad: rng.random_range(o.roll_deg.0..=o.roll_deg.1).to_radians(),
            };
            let distance_m = rng.random_range(o.distance_m.0..=o.distance_m.1);
            let yaw_deg: f64 = rng.random_range(0.0..360.0);
            let half_fov = (o.intrinsics.width as f64 / 2.0 / o.intrinsics.fx).atan();
            let lateral_max = distance_m * half_fov.tan();
            let mut scene = Scene::new(o.intrinsics, camera);
            scene.appearance = appearance;
            scene.noise = o.noise;
            scene.noise_seed = rng.random();
            for _ in 0..8 {
                let lateral_m = rng.random_range(-lateral_max..=lateral_max);
                scene.drill = Some(PlacedDrill::on_floor(
                    model.clone(),
                    posture,
                    [lateral_m, distance_m],
                    yaw_deg.to_radians(),
                ));
                let in_view = if o.allow_cut_by_border {
                    scene.grip_in_view()
                } else {
                    scene.drill_fully_in_view(2.0)
                };
                if !in_view {
                    continue;
                }
                let drill = scene.drill.as_ref().expect("just placed");
                scene.distractors = if o.household_clutter {
                    household::clutter(&mut rng, drill, o.max_distractors, o.allow_occlusion)
                } else {
                    random_distractors(&mut rng, drill, o.max_distractors, o.allow_occlusion)
                };
                if o.table_probability > 0.0 && rng.random_bool(o.table_probability.min(1.0)) {
                    scene.table = Some(random_table(&mut rng, drill, &scene.distractors));
                }
                if rng.random_bool(0.4) {
                    scene.walls.push(random_wall(&mut rng, distance_m));
                }
                scene.params = params(json!({
                    "scenario": "random",
                    "index": index,
                    "seed": o.seed,
                    "distance_m": distance_m,
                    "yaw_deg": yaw_deg,
                    "lateral_m": lateral_m,
                    "camera_height_m": camera.height_m,
                    "pitch_deg": camera.pitch_down_rad.to_degrees(),
                    "roll_deg": camera.roll_rad.to_degrees(),
                    "distractors": scene.distractors.len(),
                }));
                if let Some(t) = &scene.table {
                    scene.params.insert("table_drop_m".into(), t.drop_m.into());
                }
                if o.rich_look {
                    // A generator of its own, so the look never shifts the scene's geometry.
                    let mut look_rng = Pcg64::seed_from_u64(
                        o.seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03) ^ LOOK_SALT,
                    );
                    scene.look = Some(household::random_look(&mut look_rng));
                    if o.household_clutter {
                        scene.appearance =
                            household::room_appearance(&mut look_rng, scene.appearance);
                        for w in &mut scene.walls {
                            household::room_wall(&mut look_rng, w);
                        }
                    }
                    scene.params.insert("look".into(), "rich".into());
                }
                if let (Some(lib), Some(look)) = (&o.photos, scene.look.as_mut()) {
                    let mut photo_rng = Pcg64::seed_from_u64(
                        o.seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03) ^ PHOTO_SALT,
                    );
                    let used = household::photo_surfaces(
                        &mut photo_rng,
                        lib,
                        look,
                        &mut scene.distractors,
                    );
                    scene.params.insert("photos".into(), used.into());
                }
                if o.household_clutter {
                    scene.params.insert("clutter".into(), "household".into());
                }
                if empty {
                    scene.drill = None;
                    scene.params.insert("empty".into(), true.into());
                }
                return Ok(scene);
            }
        }
        Err(ScenarioError::NoPlacement {
            index,
            tries: TRIES,
        })
    }
}

const LOOK_SALT: u64 = 0x6C6F_6F6B_5F72_6963;
const PHOTO_SALT: u64 = 0x7068_6F74_6F73_2121;

fn params(v: serde_json::Value) -> serde_json::Map<String, serde_json::Value> {
    match v {
        serde_json::Value::Object(m) => m,
        _ => unreachable!("params are built from object literals"),
    }
}

fn random_rgb(rng: &mut impl Rng, lo: u8, hi: u8) -> [u8; 3] {
    std::array::from_fn(|_| rng.random_range(lo..=hi))
}

fn random_appearance(rng: &mut impl Rng) -> Appearance {
    let floor = random_rgb(rng, 40, 220);
    let shift: i16 = rng.random_range(-40..=40);
    let alt = floor.map(|c| (c as i16 + shift).clamp(0, 255) as u8);
    let elevation = rng.random_range(25f64..85.0).to_radians();
    let azimuth = rng.random_range(0.0..2.0 * PI);
    let tint_base: f32 = rng.random_range(0.8..1.15);
    Appearance {
        floor_rgb: floor,
        floor_alt_rgb: alt,
        floor_tile_m: rng.random_range(0.1..1.2),
        background_rgb: random_rgb(rng, 20, 240),
        to_light_world: Vector3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        ),
        ambient: rng.random_range(0.2..0.5),
        diffuse: rng.random_range(0.45..0.9),
        tint: std::array::from_fn(|_| tint_base * rng.random_range(0.9f32..1.1)),
    }
}

/// A table under the drill and the distractors: its top covers them with a margin of 2-45 cm
/// on each side, so an edge is often in view and a loose box may reach past it.
fn random_table(rng: &mut impl Rng, drill: &PlacedDrill, distractors: &[Mesh]) -> Table {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let points = drill.corners_world().into_iter().chain(
        distractors
            .iter()
            .flat_map(|m| m.positions.iter().map(|p| p.cast::<f64>())),
    );
    for p in points {
        for (i, v) in [p.x, p.y].into_iter().enumerate() {
            lo[i] = lo[i].min(v);
            hi[i] = hi[i].max(v);
        }
    }
    let mut margin = || rng.random_range(0.02..0.45);
    let top_min_xy_m = [lo[0] - margin(), lo[1] - margin()];
    let top_max_xy_m = [hi[0] + margin(), hi[1] + margin()];
    // Wood tones most of the time, any paint otherwise.
    let rgb = if rng.random_bool(0.7) {
        let base = rng.random_range(70.0..200.0);
        [
            base,
            base * rng.random_range(0.55..0.75),
            base * rng.random_range(0.3..0.5),
        ]
        .map(|c: f64| c as u8)
    } else {
        random_rgb(rng, 30, 230)
    };
    Table {
        top_min_xy_m,
        top_max_xy_m,
        drop_m: rng.random_range(0.4..0.8),
        rgb,
    }
}

fn random_wall(rng: &mut impl Rng, drill_distance_m: f64) -> Wall {
    let rgb = random_rgb(rng, 40, 230);
    Wall {
        normal_world: Vector3::y(),
        distance_m: drill_distance_m + rng.random_range(0.35..2.0),
        rgb,
        alt_rgb: rgb.map(|c| c.saturating_sub(20)),
        tile_m: rng.random_range(0.2..2.0),
    }
}

/// Boxes, cylinders and valve wheels on the floor around the drill. Unless `allow_occlusion`,
/// none stands in front of the drill as seen from the camera.
fn random_distractors(
    rng: &mut impl Rng,
    drill: &PlacedDrill,
    max: usize,
    allow_occlusion: bool,
) -> Vec<Mesh> {
    let count = rng.random_range(0..=max);
    let corners = drill.corners_world();
    let grip = drill.grip_center_world();
    let drill_radius = corners
        .iter()
        .map(|c| ((c.x - grip.x).powi(2) + (c.y - grip.y).powi(2)).sqrt())
        .fold(0.0, f64::max);
    let drill_range = (grip.x.powi(2) + grip.y.powi(2)).sqrt();
    let drill_bearing = grip.x.atan2(grip.y);
    let mut placed: Vec<(f64, f64, f64)> = vec![(grip.x, grip.y, drill_radius)];
    let mut meshes = Vec::with_capacity(count);
    'objects: for _ in 0..count {
        for _ in 0..30 {
            let (mesh, radius) = random_object(rng);
            let angle = rng.random_range(0.0..2.0 * PI);
            let dist = drill_radius + radius + rng.random_range(0.03..0.6);
            let (x, y) = (grip.x + dist * angle.cos(), grip.y + dist * angle.sin());
            if y < 0.25
                || placed.iter().any(|&(px, py, pr)| {
                    ((x - px).powi(2) + (y - py).powi(2)).sqrt() < pr + radius + 0.02
                })
            {
                continue;
            }
            let range = (x * x + y * y).sqrt();
            let bearing = x.atan2(y);
            let blocks_view = range - radius < drill_range + drill_radius
                && (bearing - drill_bearing).abs()
                    < (radius / range + drill_radius / drill_range) * 1.1;
            if blocks_view && !allow_occlusion {
                continue;
            }
            meshes.push(set_down(rng, mesh, x, y));
            placed.push((x, y, radius));
            continue 'objects;
        }
    }
    meshes
}

/// Moves a prop made at the origin to floor point (x, y), turned by a random yaw.
pub(crate) fn set_down(rng: &mut impl Rng, mut mesh: Mesh, x: f64, y: f64) -> Mesh {
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(0.0..2.0 * PI));
    mesh.transform(&Isometry3::from_parts(
        Translation3::new(x as f32, y as f32, 0.0),
        yaw.cast(),
    ));
    mesh
}

/// One distractor at the origin resting on z = 0, with its horizontal bounding radius.
fn random_object(rng: &mut impl Rng) -> (Mesh, f64) {
    let rgb = random_rgb(rng, 20, 240);
    match rng.random_range(0..5) {
        3 => hammer(rng, rgb),
        4 => spray_can(rng, rgb),
        0 => {
            let (sx, sy, sz) = (
                rng.random_range(0.04..0.3f32),
                rng.random_range(0.04..0.3f32),
                rng.random_range(0.03..0.3f32),
            );
            let m = primitives::cuboid(
                Point3::new(-sx / 2.0, -sy / 2.0, 0.0),
                Point3::new(sx / 2.0, sy / 2.0, sz),
                rgb,
            );
            (m, 0.5 * ((sx * sx + sy * sy) as f64).sqrt())
        }
        1 => {
            let r = rng.random_range(0.02..0.12f32);
            let h = rng.random_range(0.04..0.35f32);
            (
                primitives::cylinder(Point3::origin(), Vector3::new(0.0, 0.0, h), r, 32, rgb),
                r as f64,
            )
        }
        _ => {
            let rim = rng.random_range(0.06..0.16f32);
            let thick = rng.random_range(0.012..0.025f32);
            let spokes = rng.random_range(3..=6);
            if rng.random_bool(0.5) {
                // Lying flat.
                let m = primitives::valve_wheel(
                    Point3::new(0.0, 0.0, thick),
                    Vector3::z(),
                    rim,
                    thick,
                    spokes,
                    rgb,
                );
                (m, (rim + thick) as f64)
            } else {
                // Standing on its rim.
                let m = primitives::valve_wheel(
                    Point3::new(0.0, 0.0, rim + thick),
                    Vector3::x(),
                    rim,
                    thick,
                    spokes,
                    rgb,
                );
                (m, (rim + thick) as f64)
            }
        }
    }
}

/// A hammer lying on the floor: a tool-like hard negative for the detector (handle + head).
fn hammer(rng: &mut impl Rng, rgb: [u8; 3]) -> (Mesh, f64) {
    let handle_len = rng.random_range(0.2..0.35f32);
    let r = rng.random_range(0.012..0.02f32);
    let mut m = primitives::cylinder(
        Point3::new(-handle_len / 2.0, 0.0, r),
        Vector3::new(handle_len, 0.0, 0.0),
        r,
        16,
        rgb,
    );
    let (hx, hy, hz) = (
        rng.random_range(0.025..0.04f32),
        rng.random_range(0.08..0.14f32),
        rng.random_range(0.025..0.04f32),
    );
    let head = primitives::cuboid(
        Point3::new(handle_len / 2.0 - hx, -hy / 2.0, 0.0),
        Point3::new(handle_len / 2.0, hy / 2.0, hz),
        random_rgb(rng, 20, 120),
    );
    m.append(&head);
    (m, 0.5 * (handle_len as f64).hypot(hy as f64))
}

/// An upright can with a narrower cap: a cylinder-like tool with a nozzle.
fn spray_can(rng: &mut impl Rng, rgb: [u8; 3]) -> (Mesh, f64) {
    let r = rng.random_range(0.025..0.04f32);
    let h = rng.random_range(0.12..0.25f32);
    let mut m = primitives::cylinder(Point3::origin(), Vector3::new(0.0, 0.0, h), r, 24, rgb);
    let cap = primitives::cylinder(
        Point3::new(0.0, 0.0, h),
        Vector3::new(0.0, 0.0, 0.03),
        r * 0.7,
        16,
        random_rgb(rng, 20, 240),
    );
    m.append(&cap);
    (m, r as f64)
}
