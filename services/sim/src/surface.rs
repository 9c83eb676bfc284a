//! Procedural surface appearance for the rich look: solid textures (wood, fabric, mottled
//! paint, printed labels) and the drill's recolouring.
//!
//! Patterns are *solid* textures: a colour as a function of a 3-D point in the pattern's own
//! frame, so they need no texture coordinates and stay put on a surface as the camera moves.
//! A plane evaluates them at its 2-D pattern coordinates (z = 0); a mesh at its model-frame
//! point (see [`crate::mesh::Mesh::pattern`]).

use nalgebra::Point3;

use crate::photo::{Photo, PhotoLayout};

/// How a surface's base colour varies over it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Pattern {
    /// The base colour and the checker's alternate colour (planes) or the base colour alone
    /// (meshes): what the plain look draws.
    #[default]
    Plain,
    /// Boards of `board_m` across y, grain rings of `grain_m`, each board a little lighter or
    /// darker than the next; `contrast` in 0..1.
    Wood {
        board_m: f32,
        grain_m: f32,
        contrast: f32,
    },
    /// A woven cloth or carpet: threads of `period_m` along x and y.
    Fabric { period_m: f32, contrast: f32 },
    /// Paint, concrete or plastic with low-frequency blotches of about `scale_m`.
    Mottled { scale_m: f32, contrast: f32 },
    /// A printed label wrapped around the pattern frame's z axis between `z_min_m` and
    /// `z_max_m` (a can, a bottle, a cereal box): colour bands with rows of print in `ink`.
    Label {
        z_min_m: f32,
        z_max_m: f32,
        bands: [[u8; 3]; 3],
        ink: [u8; 3],
        /// Height of one row of print.
        row_m: f32,
        seed: u32,
    },
    /// A photograph `width_m` wide, its corner at `origin_m` of the layout's coordinates,
    /// its brightness scaled by `gain` (see [`crate::photo`]).
    Photo {
        photo: &'static Photo,
        layout: PhotoLayout,
        width_m: f32,
        origin_m: [f32; 2],
        gain: f32,
    },
}

impl Pattern {
    /// The colour at `q` (pattern frame) of a surface whose base colour is `base`.
    #[inline]
    pub fn colour(&self, q: Point3<f32>, base: [u8; 3]) -> [u8; 3] {
        match *self {
            Pattern::Plain => base,
            Pattern::Wood {
                board_m,
                grain_m,
                contrast,
            } => {
                let board = (q.y / board_m).floor();
                let across = q.y / board_m - board;
                let tint = 1.0 + 0.25 * contrast * (hash1(board as i32, 17) - 0.5);
                // Grain: rings along the board, bent by noise so they do not look ruled.
                let bend = value_noise(Point3::new(q.x * 1.5, board * 7.0, q.z * 1.5)) * 3.0;
                let ring = (q.y / grain_m + bend + 0.2 * (q.x * 0.8).sin()).fract();
                let grain = ring * ring * ring;
                let seam = if !(0.015..=0.985).contains(&across) {
                    0.6
                } else {
                    1.0
                };
                scale(base, tint * (1.0 - 0.35 * contrast * grain) * seam)
            }
            Pattern::Fabric { period_m, contrast } => {
                let k = std::f32::consts::TAU / period_m;
                let weave = 0.5 + 0.25 * ((q.x * k).sin() + (q.y * k).sin());
                let fleck = value_noise(Point3::new(q.x, q.y, q.z) * (4.0 / period_m));
                scale(
                    base,
                    1.0 - contrast * (0.6 * weave + 0.4 * fleck) + 0.5 * contrast,
                )
            }
            Pattern::Mottled { scale_m, contrast } => {
                let p = q * (1.0 / scale_m);
                let n = 0.6 * value_noise(p) + 0.4 * value_noise(p * 3.1);
                scale(base, 1.0 + contrast * (n - 0.5))
            }
            Pattern::Label {
                z_min_m,
                z_max_m,
                bands,
                ink,
                row_m,
                seed,
            } => {
                if q.z < z_min_m || q.z > z_max_m {
                    return base;
                }
                let t = (q.z - z_min_m) / (z_max_m - z_min_m);
                let band = ((t * 3.0) as usize).min(2);
                // Around the axis, in metres of label, so print keeps its size on any radius.
                let around = q.y.atan2(q.x) * q.coords.xy().norm();
                let row = (q.z / row_m).floor() as i32;
                let col = (around / (0.6 * row_m)).floor() as i32;
                let in_row = (q.z / row_m).fract();
                let printed = in_row > 0.25
                    && in_row < 0.75
                    && hash2(row, col, seed) < 0.55
                    && hash1(row, seed.wrapping_add(band as u32)) < 0.7;
                if printed { ink } else { bands[band] }
            }
            Pattern::Photo {
                photo,
                layout,
                width_m,
                origin_m,
                gain,
            } => photo.colour(q, layout, width_m, origin_m, gain),
        }
    }
}

/// Hue replacement for a drill body: saturated pixels (the housing's paint) take `hue_deg`,
/// dark and grey ones (rubber, metal) keep theirs, so a mesh drill's texture shows a green,
/// blue or yellow drill of the same make. `saturation` and `value` scale the painted pixels
/// (a black or grey drill has both low).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recolour {
    pub hue_deg: f32,
    pub saturation: f32,
    pub value: f32,
}

impl Recolour {
    /// Pixels less saturated than this are rubber, metal or print, not paint.
    const PAINT_MIN_SATURATION: f32 = 0.35;
    const PAINT_MIN_VALUE: f32 = 0.2;

    #[inline]
    pub fn apply(&self, rgb: [u8; 3]) -> [u8; 3] {
        let [r, g, b] = rgb.map(|c| c as f32 / 255.0);
        let max = r.max(g).max(b);
        let min = r.min(g).min(b);
        let s = if max > 0.0 { (max - min) / max } else { 0.0 };
        if s < Self::PAINT_MIN_SATURATION || max < Self::PAINT_MIN_VALUE {
            return rgb;
        }
        hsv_to_rgb(
            self.hue_deg,
            (s * self.saturation).min(1.0),
            (max * self.value).min(1.0),
        )
    }
}

fn hsv_to_rgb(h_deg: f32, s: f32, v: f32) -> [u8; 3] {
    let h = (h_deg.rem_euclid(360.0)) / 60.0;
    let c = v * s;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|c| ((c + m) * 255.0).round().clamp(0.0, 255.0) as u8)
}

#[inline]
fn scale(rgb: [u8; 3], f: f32) -> [u8; 3] {
    rgb.map(|c| (c as f32 * f).clamp(0.0, 255.0) as u8)
}

/// A hash of integers to [0, 1): cheap, stateless, the same on every machine.
#[inline]
pub(crate) fn hash1(a: i32, seed: u32) -> f32 {
    let mut h = (a as u32).wrapping_mul(0x9E37_79B1) ^ seed.wrapping_mul(0x85EB_CA77);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

#[inline]
fn hash2(a: i32, b: i32, seed: u32) -> f32 {
    hash1(a.wrapping_mul(0x632B_E5AB_u32 as i32) ^ b, seed)
}

#[inline]
fn hash3(a: i32, b: i32, c: i32) -> f32 {
    hash1(
        a.wrapping_mul(0x632B_E5AB_u32 as i32) ^ b.wrapping_mul(0x1B87_3593) ^ c,
        0x5BD1_E995,
    )
}

/// Trilinear value noise in [0, 1) with a smooth fade, period 1 lattice.
#[inline]
pub(crate) fn value_noise(p: Point3<f32>) -> f32 {
    let (fx, fy, fz) = (p.x.floor(), p.y.floor(), p.z.floor());
    let (x, y, z) = (fx as i32, fy as i32, fz as i32);
    let fade = |t: f32| t * t * (3.0 - 2.0 * t);
    let (u, v, w) = (fade(p.x - fx), fade(p.y - fy), fade(p.z - fz));
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let c = |dx, dy, dz| hash3(x + dx, y + dy, z + dz);
    lerp(
        lerp(
            lerp(c(0, 0, 0), c(1, 0, 0), u),
            lerp(c(0, 1, 0), c(1, 1, 0), u),
            v,
        ),
        lerp(
            lerp(c(0, 0, 1), c(1, 0, 1), u),
            lerp(c(0, 1, 1), c(1, 1, 1), u),
            v,
        ),
        w,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_in_range_and_continuous() {
        let mut prev = value_noise(Point3::new(0.0, 0.3, 0.7));
        for i in 1..2000 {
            let n = value_noise(Point3::new(i as f32 * 0.001, 0.3, 0.7));
            assert!((0.0..1.0).contains(&n));
            assert!((n - prev).abs() < 0.01, "a jump at step {i}");
            prev = n;
        }
    }

    #[test]
    fn recolour_paints_the_housing_and_keeps_the_rubber() {
        let green = Recolour {
            hue_deg: 120.0,
            saturation: 1.0,
            value: 1.0,
        };
        let [r, g, b] = green.apply([226, 112, 24]);
        assert!(g > r && g > b, "orange became {r},{g},{b}");
        assert_eq!(green.apply([32, 32, 34]), [32, 32, 34]);
        assert_eq!(green.apply([120, 122, 128]), [120, 122, 128]);
    }

    #[test]
    fn label_prints_only_inside_its_band() {
        let label = Pattern::Label {
            z_min_m: 0.02,
            z_max_m: 0.1,
            bands: [[200, 0, 0], [0, 200, 0], [0, 0, 200]],
            ink: [10, 10, 10],
            row_m: 0.01,
            seed: 3,
        };
        assert_eq!(
            label.colour(Point3::new(0.03, 0.0, 0.01), [7, 7, 7]),
            [7, 7, 7]
        );
        let inside: Vec<[u8; 3]> = (0..200)
            .map(|i| label.colour(Point3::new(0.03, 0.0, 0.02 + i as f32 * 0.0004), [7; 3]))
            .collect();
        assert!(inside.contains(&[10, 10, 10]), "some print");
        assert!(inside.contains(&[0, 200, 0]), "the middle band");
    }
}
