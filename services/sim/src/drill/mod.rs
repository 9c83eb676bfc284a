//! Drills with ground truth, in one canonical frame shared by procedural and real meshes.
//!
//! Canonical drill frame: metres, Z up with the drill standing on its battery (lowest point
//! z = 0), chuck toward +X, mid-plane = X-Z, x = y = 0 at the centre of the battery
//! footprint; a side handle sticks out toward +Y. This is the frame of
//! `data/drills/*/drill.toml`, so ground truth means the same thing for both kinds.
//!
//! - [`DrillParams`] builds type A (plain) and type B (DRC-style side handle) drills from
//!   primitives, nominal or with randomized dimensions and colours.
//! - [`load_drill_toml`] loads a real mesh with the ground truth measured in its drill.toml.
//! - [`DrillSpec`] is what a command line names: `a`, `b` or a path to a drill.toml.

mod layout;
mod mesh_file;
mod ply;
mod procedural;
mod random;
#[cfg(test)]
mod tests;

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use nalgebra::{Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::mesh::Mesh;

pub use mesh_file::{
    DrillLoadError, MeshSource, default_drills_dir, find_mesh_drills, load_drill_toml,
    load_drill_toml_with,
};
pub use ply::load_ply;
pub use procedural::DrillParams;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DrillKind {
    /// Procedural drill without a side handle.
    TypeA,
    /// Procedural drill with a side handle toward +Y.
    TypeB,
    /// A real mesh loaded from a drill.toml.
    Mesh,
}

/// A drill mesh and its ground truth, all in the canonical drill frame.
#[derive(Debug, Clone)]
pub struct DrillModel {
    /// "a", "b", or the drill.toml `name`.
    pub name: String,
    pub kind: DrillKind,
    pub mesh: Mesh,
    /// Ground-truth grasp position: centroid of the enclosed volume of the hand grip between
    /// the battery top and the motor body's underside, trigger excluded.
    pub grip_center_m: Point3<f32>,
    /// Chuck axis, motor body toward the chuck tip.
    pub chuck_axis: Unit<Vector3<f32>>,
    /// Centre of the chuck's front face.
    pub chuck_tip_m: Point3<f32>,
    pub bbox_min_m: Point3<f32>,
    pub bbox_max_m: Point3<f32>,
    pub side_handle: bool,
}

/// Which drill to use, as named on a command line: `a`, `b` (case-insensitive) or a path to
/// a drill.toml (or to the folder holding one).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DrillSpec {
    A,
    B,
    File(PathBuf),
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DrillSpecParseError {
    #[error("empty drill name: expected \"a\", \"b\" or a path to a drill.toml")]
    Empty,
}

impl FromStr for DrillSpec {
    type Err = DrillSpecParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if s.is_empty() {
            Err(DrillSpecParseError::Empty)
        } else if s.eq_ignore_ascii_case("a") {
            Ok(Self::A)
        } else if s.eq_ignore_ascii_case("b") {
            Ok(Self::B)
        } else {
            // Existence is checked on load, so parsing stays pure and errors name the path.
            Ok(Self::File(PathBuf::from(s)))
        }
    }
}

impl fmt::Display for DrillSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::A => f.write_str("a"),
            Self::B => f.write_str("b"),
            Self::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl DrillSpec {
    /// Nominal procedural drill, or the mesh file.
    pub fn nominal(&self) -> Result<DrillModel, DrillLoadError> {
        match self {
            Self::A => Ok(DrillParams::type_a().build()),
            Self::B => Ok(DrillParams::type_b().build()),
            Self::File(p) => load_drill_toml(&Self::toml_path(p)),
        }
    }

    /// Procedural drill with random dimensions and colours; a mesh file loads unchanged
    /// (and draws nothing from `rng`).
    pub fn randomized(&self, rng: &mut impl rand::Rng) -> Result<DrillModel, DrillLoadError> {
        match self {
            Self::A => Ok(DrillParams::random(DrillKind::TypeA, rng).build()),
            Self::B => Ok(DrillParams::random(DrillKind::TypeB, rng).build()),
            Self::File(p) => load_drill_toml(&Self::toml_path(p)),
        }
    }

    fn toml_path(p: &std::path::Path) -> PathBuf {
        if p.is_dir() {
            p.join("drill.toml")
        } else {
            p.to_path_buf()
        }
    }
}
