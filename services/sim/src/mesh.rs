//! Triangle meshes as the rasterizer consumes them.

use nalgebra::{Isometry3, Point3};

use crate::surface::Pattern;

/// An RGB8 texture, row 0 at the top (image convention), sampled with OBJ texture
/// coordinates (v = 0 at the bottom).
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// `width * height * 3` bytes, row-major.
    pub rgb: Vec<u8>,
}

impl Texture {
    /// Nearest-texel lookup; `uv` wraps around like OpenGL's `REPEAT`.
    #[inline]
    pub fn sample(&self, uv: [f32; 2]) -> [u8; 3] {
        let u = uv[0] - uv[0].floor();
        let v = uv[1] - uv[1].floor();
        let x = ((u * self.width as f32) as u32).min(self.width - 1);
        let y = (((1.0 - v) * self.height as f32) as u32).min(self.height - 1);
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// An indexed triangle mesh in its own model frame (metres).
///
/// Colour comes from the texture when there is one (then `uvs` has one entry per vertex),
/// otherwise from `colors` (one per vertex, sRGB). Triangles wind counter-clockwise seen
/// from outside; the rasterizer does not cull, so a mesh with mixed winding still renders.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Point3<f32>>,
    pub colors: Vec<[u8; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
    pub texture: Option<Texture>,
    /// A solid texture over the base colours (rich look only), with its frame.
    pub pattern: Option<MeshPattern>,
}

/// A [`Pattern`] fixed to a mesh: it follows the mesh through [`Mesh::transform`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshPattern {
    pub pattern: Pattern,
    /// Pattern frame from the mesh's current model frame.
    pub pattern_from_model: Isometry3<f32>,
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Appends `other` (which must not be textured) to this mesh.
    pub fn append(&mut self, other: &Mesh) {
        debug_assert!(
            other.texture.is_none(),
            "appending a textured mesh drops its texture"
        );
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.colors.extend_from_slice(&other.colors);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }

    /// Moves every vertex by `pose` (new frame from model frame).
    pub fn transform(&mut self, pose: &Isometry3<f32>) {
        for p in &mut self.positions {
            *p = pose * *p;
        }
        if let Some(mp) = &mut self.pattern {
            mp.pattern_from_model *= pose.inverse();
        }
    }

    /// Covers the mesh with `pattern`, laid out in the mesh's current model frame.
    pub fn with_pattern(mut self, pattern: Pattern) -> Self {
        self.pattern = Some(MeshPattern {
            pattern,
            pattern_from_model: Isometry3::identity(),
        });
        self
    }

    /// Sets every vertex colour to `rgb`.
    pub fn paint(&mut self, rgb: [u8; 3]) {
        self.colors.clear();
        self.colors.resize(self.positions.len(), rgb);
    }

    /// Axis-aligned bounds `(min, max)` of the vertices; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Point3<f32>, Point3<f32>)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
        )
    }
}
