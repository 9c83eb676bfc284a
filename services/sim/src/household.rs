//! The household set's ingredients: clutter from a kitchen table or a workbench (mugs,
//! bowls, bottles, labelled cans, cereal boxes, hand tools) placed so that it may touch the
//! drill, and the rich look drawn per scene.
//!
//! A third of the clutter wears a drill's colours (orange, red, green, yellow, blue, black):
//! those are the hard negatives that the detector must learn to tell from a drill by shape.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use rand::Rng;

use crate::colour_camera::ColourCamera;
use crate::mesh::Mesh;
use crate::photo::{PhotoLayout, PhotoLibrary};
use crate::primitives;
use crate::scenario;
use crate::scene::{Appearance, PlacedDrill, RichLook, Wall};
use crate::surface::{Pattern, Recolour};

/// Paint colours of real power drills (and of things mistaken for them).
const DRILL_PAINTS: [[u8; 3]; 8] = [
    [226, 112, 24],
    [200, 40, 30],
    [40, 140, 60],
    [230, 190, 30],
    [30, 90, 170],
    [30, 150, 150],
    [35, 35, 38],
    [120, 122, 128],
];

/// Hue, saturation and value factors that repaint a drill's housing (see [`Recolour`]).
const DRILL_RECOLOURS: [(f32, f32, f32); 8] = [
    (120.0, 1.0, 0.8),  // green
    (215.0, 1.0, 0.8),  // blue
    (50.0, 1.0, 1.1),   // yellow
    (175.0, 1.0, 0.8),  // teal
    (0.0, 1.0, 0.9),    // red
    (25.0, 1.0, 1.0),   // orange
    (0.0, 0.15, 0.3),   // black
    (210.0, 0.1, 0.65), // grey
];

/// Floors, walls and furniture of homes and workshops: wood, tile, concrete, carpet, paint.
const ROOM_COLOURS: [[u8; 3]; 12] = [
    [150, 110, 70],
    [190, 150, 100],
    [110, 75, 45],
    [200, 195, 185],
    [160, 160, 160],
    [95, 95, 100],
    [225, 220, 205],
    [120, 130, 145],
    [170, 160, 130],
    [60, 60, 65],
    [210, 200, 170],
    [140, 150, 120],
];

/// A room's colours and light: natural colours most of the time, any colour otherwise (so
/// the detector does not learn that drills sit on beige).
pub fn room_appearance(rng: &mut impl Rng, mut a: Appearance) -> Appearance {
    let room = |rng: &mut dyn rand::RngCore| -> [u8; 3] {
        if rng.random_bool(0.8) {
            let c = ROOM_COLOURS[rng.random_range(0..ROOM_COLOURS.len())];
            let gain: f32 = rng.random_range(0.75..1.2);
            c.map(|v| (v as f32 * gain + rng.random_range(-10.0..10.0)).clamp(0.0, 255.0) as u8)
        } else {
            std::array::from_fn(|_| rng.random_range(30..=230))
        }
    };
    a.floor_rgb = room(rng);
    let seam: i16 = rng.random_range(-25..=25);
    a.floor_alt_rgb = a.floor_rgb.map(|c| (c as i16 + seam).clamp(0, 255) as u8);
    a.background_rgb = room(rng);
    a.ambient = rng.random_range(0.25..0.55);
    a.diffuse = rng.random_range(0.4..0.9);
    let warmth: f32 = rng.random_range(-0.08..0.1);
    a.tint = [1.0 + warmth, 1.0, 1.0 - warmth];
    a
}

/// A wall's colours in a room.
pub fn room_wall(rng: &mut impl Rng, w: &mut Wall) {
    let c = ROOM_COLOURS[rng.random_range(0..ROOM_COLOURS.len())];
    let gain: f32 = rng.random_range(0.8..1.25);
    w.rgb = c.map(|v| (v as f32 * gain).clamp(0.0, 255.0) as u8);
    w.alt_rgb = w.rgb.map(|c| c.saturating_sub(10));
}

/// The rich look of one scene.
pub fn random_look(rng: &mut impl Rng) -> RichLook {
    let wood = |rng: &mut dyn rand::RngCore| Pattern::Wood {
        board_m: rng.random_range(0.07..0.25),
        grain_m: rng.random_range(0.004..0.025),
        contrast: rng.random_range(0.3..0.9),
    };
    let mottled = |rng: &mut dyn rand::RngCore| Pattern::Mottled {
        scale_m: rng.random_range(0.03..0.6),
        contrast: rng.random_range(0.08..0.5),
    };
    let fabric = |rng: &mut dyn rand::RngCore| Pattern::Fabric {
        period_m: rng.random_range(0.002..0.01),
        contrast: rng.random_range(0.1..0.45),
    };
    let floor = match rng.random_range(0..10) {
        0..=2 => wood(rng),
        3..=4 => fabric(rng),
        5..=7 => mottled(rng),
        _ => Pattern::Plain,
    };
    let walls = if rng.random_bool(0.7) {
        mottled(rng)
    } else {
        Pattern::Plain
    };
    let table = match rng.random_range(0..10) {
        0..=5 => wood(rng),
        6..=8 => mottled(rng),
        _ => fabric(rng),
    };
    let drill_recolour = rng.random_bool(0.55).then(|| {
        let (hue_deg, saturation, value) = DRILL_RECOLOURS[rng.random_range(0..8)];
        Recolour {
            hue_deg: hue_deg + rng.random_range(-8.0..8.0),
            saturation,
            value: value * rng.random_range(0.85..1.15),
        }
    });
    RichLook {
        floor,
        walls,
        table,
        specular: rng.random_range(0.0..0.35),
        shininess: rng.random_range(8.0..80.0),
        shadows: rng.random_bool(0.85),
        drill_recolour,
        camera: ColourCamera::random(rng),
        seed: rng.random(),
    }
}

/// Up to `max` pieces of clutter around the drill, in the world frame. About 40 % are
/// placed touching it (a gap of -5..10 mm from its footprint); unless `allow_occlusion`,
/// none stands between the camera and the drill.
pub fn clutter(
    rng: &mut impl Rng,
    drill: &PlacedDrill,
    max: usize,
    allow_occlusion: bool,
) -> Vec<Mesh> {
    let count = rng.random_range(0..=max);
    let footprint = drill_footprint(drill);
    let grip = drill.grip_center_world();
    let drill_range = grip.x.hypot(grip.y);
    let drill_bearing = grip.x.atan2(grip.y);
    let drill_radius = footprint
        .iter()
        .map(|p| (p[0] - grip.x).hypot(p[1] - grip.y))
        .fold(0.0, f64::max);
    let mut placed: Vec<(f64, f64, f64)> = Vec::new();
    let mut meshes = Vec::with_capacity(count);
    'objects: for _ in 0..count {
        for _ in 0..20 {
            let (mesh, radius) = random_prop(rng);
            let gap = if rng.random_bool(0.4) {
                rng.random_range(-0.005..0.01)
            } else {
                rng.random_range(0.01..0.45)
            };
            let angle = rng.random_range(0.0..2.0 * PI);
            let (dx, dy) = (angle.cos(), angle.sin());
            // Walk out from the grip until the prop clears the drill's footprint by `gap`.
            let mut r = 0.0;
            let (x, y) = loop {
                let (x, y) = (grip.x + r * dx, grip.y + r * dy);
                let clearance = footprint
                    .iter()
                    .map(|p| (p[0] - x).hypot(p[1] - y))
                    .fold(f64::INFINITY, f64::min)
                    - radius;
                if clearance >= gap || r > drill_radius + radius + 1.0 {
                    break (x, y);
                }
                r += 0.004;
            };
            if y < 0.2
                || placed
                    .iter()
                    .any(|&(px, py, pr)| (x - px).hypot(y - py) < pr + radius + 0.005)
            {
                continue;
            }
            let range = x.hypot(y);
            let bearing = x.atan2(y);
            let blocks_view = range - radius < drill_range
                && (bearing - drill_bearing).abs()
                    < (radius / range + drill_radius / drill_range) * 1.1;
            if blocks_view && !allow_occlusion {
                continue;
            }
            meshes.push(scenario::set_down(rng, mesh, x, y));
            placed.push((x, y, radius));
            continue 'objects;
        }
    }
    meshes
}

/// The drill's outline on the support: a subsample of its vertices, world xy.
fn drill_footprint(drill: &PlacedDrill) -> Vec<[f64; 2]> {
    let positions = &drill.model.mesh.positions;
    let step = (positions.len() / 400).max(1);
    positions
        .iter()
        .step_by(step)
        .map(|p| {
            let w = drill.world_from_drill * p.cast::<f64>();
            [w.x, w.y]
        })
        .collect()
}

fn paint(rng: &mut impl Rng) -> [u8; 3] {
    if rng.random_bool(0.35) {
        let base = DRILL_PAINTS[rng.random_range(0..DRILL_PAINTS.len())];
        base.map(|c| (c as i16 + rng.random_range(-20..=20)).clamp(0, 255) as u8)
    } else {
        std::array::from_fn(|_| rng.random_range(20..=240))
    }
}

fn label(rng: &mut impl Rng, z_min_m: f32, z_max_m: f32) -> Pattern {
    let bands = [paint(rng), paint(rng), paint(rng)];
    let ink = if rng.random_bool(0.5) {
        [20, 20, 24]
    } else {
        [240, 240, 235]
    };
    Pattern::Label {
        z_min_m,
        z_max_m,
        bands,
        ink,
        row_m: rng.random_range(0.004..0.015),
        seed: rng.random(),
    }
}

fn mottled(rng: &mut impl Rng) -> Pattern {
    Pattern::Mottled {
        scale_m: rng.random_range(0.01..0.1),
        contrast: rng.random_range(0.05..0.3),
    }
}

/// One prop at the origin resting on z = 0, with its horizontal bounding radius.
fn random_prop(rng: &mut impl Rng) -> (Mesh, f64) {
    let rgb = paint(rng);
    let up = Vector3::z();
    match rng.random_range(0..9) {
        0 => {
            // Mug: a cup and a handle.
            let r = rng.random_range(0.035..0.05f32);
            let h = rng.random_range(0.08..0.11f32);
            let mut m = primitives::cylinder(Point3::origin(), up * h, r, 32, rgb);
            let handle = primitives::torus(
                Point3::new(r + 0.012, 0.0, h * 0.55),
                Vector3::y(),
                0.025,
                0.006,
                16,
                8,
                rgb,
            );
            m.append(&handle);
            let pattern = if rng.random_bool(0.5) {
                label(rng, h * 0.2, h * 0.85)
            } else {
                mottled(rng)
            };
            (m.with_pattern(pattern), (r + 0.03) as f64)
        }
        1 => {
            // Bowl, its rim wider than its foot.
            let r0 = rng.random_range(0.035..0.06f32);
            let r1 = rng.random_range(0.07..0.12f32);
            let h = rng.random_range(0.045..0.08f32);
            let m = primitives::frustum(Point3::origin(), up * h, r0, r1, 40, rgb);
            (m.with_pattern(mottled(rng)), r1 as f64)
        }
        2 => {
            // Bottle: body, shoulder, neck, cap.
            let r = rng.random_range(0.03..0.045f32);
            let h = rng.random_range(0.14..0.24f32);
            let mut m = primitives::cylinder(Point3::origin(), up * h, r, 32, rgb);
            let shoulder =
                primitives::frustum(Point3::new(0.0, 0.0, h), up * 0.04, r, 0.013, 32, rgb);
            let cap = primitives::cylinder(
                Point3::new(0.0, 0.0, h + 0.04),
                up * 0.025,
                0.014,
                16,
                paint(rng),
            );
            m.append(&shoulder);
            m.append(&cap);
            (m.with_pattern(label(rng, h * 0.3, h * 0.85)), r as f64)
        }
        3 | 4 => {
            // Can with a printed label.
            let r = rng.random_range(0.028..0.05f32);
            let h = rng.random_range(0.07..0.17f32);
            let m = primitives::cylinder(Point3::origin(), up * h, r, 32, rgb);
            (m.with_pattern(label(rng, h * 0.08, h * 0.92)), r as f64)
        }
        5 => {
            // Cereal or shoe box, printed, standing or lying.
            let (mut sx, sy, mut sz) = (
                rng.random_range(0.05..0.1f32),
                rng.random_range(0.14..0.3f32),
                rng.random_range(0.18..0.33f32),
            );
            if rng.random_bool(0.4) {
                std::mem::swap(&mut sx, &mut sz);
            }
            let m = primitives::cuboid(
                Point3::new(-sx / 2.0, -sy / 2.0, 0.0),
                Point3::new(sx / 2.0, sy / 2.0, sz),
                rgb,
            );
            let half_diag = 0.5 * (sx * sx + sy * sy).sqrt();
            (m.with_pattern(label(rng, 0.0, sz)), half_diag as f64)
        }
        6 => {
            // Screwdriver lying down: a coloured handle and a steel shaft.
            let handle_len = rng.random_range(0.08..0.13f32);
            let hr = rng.random_range(0.011..0.018f32);
            let shaft_len = rng.random_range(0.07..0.2f32);
            let mut m = primitives::cylinder(
                Point3::new(-handle_len, 0.0, hr),
                Vector3::x() * handle_len,
                hr,
                16,
                rgb,
            );
            let shaft = primitives::cylinder(
                Point3::new(0.0, 0.0, hr),
                Vector3::x() * shaft_len,
                0.003,
                8,
                [150, 150, 155],
            );
            m.append(&shaft);
            (m, (handle_len.max(shaft_len)) as f64)
        }
        7 => {
            // Wrench or pliers lying flat: a bar with a head.
            let len = rng.random_range(0.12..0.25f32);
            let mut m = primitives::cuboid(
                Point3::new(-len / 2.0, -0.01, 0.0),
                Point3::new(len / 2.0, 0.01, 0.008),
                [140, 140, 145],
            );
            let head = primitives::cuboid(
                Point3::new(len / 2.0 - 0.03, -0.022, 0.0),
                Point3::new(len / 2.0, 0.022, 0.01),
                [140, 140, 145],
            );
            m.append(&head);
            let grip = primitives::cuboid(
                Point3::new(-len / 2.0, -0.013, 0.0),
                Point3::new(-len / 8.0, 0.013, 0.012),
                rgb,
            );
            m.append(&grip);
            (m, (len / 2.0) as f64)
        }
        _ => {
            // Tape measure or glue gun body: a chunky coloured block.
            let (sx, sy, sz) = (
                rng.random_range(0.06..0.12f32),
                rng.random_range(0.03..0.07f32),
                rng.random_range(0.06..0.12f32),
            );
            let m = primitives::cuboid(
                Point3::new(-sx / 2.0, -sy / 2.0, 0.0),
                Point3::new(sx / 2.0, sy / 2.0, sz),
                rgb,
            );
            (
                m.with_pattern(mottled(rng)),
                0.5 * ((sx * sx + sy * sy) as f64).sqrt(),
            )
        }
    }
}

/// Paints photographs from `lib` on the walls, floor and table of a scene in the rich look
/// and on the printed labels of its clutter (packaging); returns the names of those used,
/// for the ground truth. Draws only from `rng`, so a set rendered with photographs has the
/// same geometry as one without.
pub fn photo_surfaces(
    rng: &mut impl Rng,
    lib: &PhotoLibrary,
    look: &mut RichLook,
    clutter: &mut [Mesh],
) -> Vec<String> {
    let mut used = Vec::new();
    // A photograph `width_m` wide whose top edge is `top_m` up (walls) or anywhere (floors).
    let mut pick = |rng: &mut dyn rand::RngCore, layout, width_m: (f32, f32), top_m: (f32, f32)| {
        let photo = lib.get(rng.random_range(0..lib.len()));
        used.push(photo.name.clone());
        let width_m = rng.random_range(width_m.0..width_m.1);
        Pattern::Photo {
            photo,
            layout,
            width_m,
            origin_m: [
                rng.random_range(-width_m..0.0),
                rng.random_range(top_m.0..top_m.1),
            ],
            gain: rng.random_range(0.7..1.2),
        }
    };
    // Walls carry a room's worth of things (a photograph 1.5-5 m across), floors and
    // tables a rug, a board or papers; about half the printed packaging a real print.
    if rng.random_bool(0.85) {
        look.walls = pick(rng, PhotoLayout::Plane, (1.5, 5.0), (1.0, 2.5));
    }
    if rng.random_bool(0.5) {
        look.floor = pick(rng, PhotoLayout::Plane, (0.8, 3.0), (-2.0, 2.0));
    }
    if rng.random_bool(0.4) {
        look.table = pick(rng, PhotoLayout::Plane, (0.4, 1.5), (-1.0, 1.0));
    }
    for m in clutter {
        let Some(mp) = &mut m.pattern else { continue };
        if let Pattern::Label { z_max_m, .. } = mp.pattern
            && rng.random_bool(0.5)
        {
            mp.pattern = pick(
                rng,
                PhotoLayout::Wrap,
                (0.12, 0.5),
                (z_max_m, z_max_m + 0.05),
            );
        }
    }
    used
}
