//! Real drill meshes described by a `drill.toml` (see `data/drills/README.md`):
//! a textured OBJ, a vertex-coloured PLY of the same geometry, and measured ground truth.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Unit};
use serde::Deserialize;

use super::{DrillKind, DrillModel, load_ply};
use crate::mesh::{Mesh, Texture};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DrillLoadError {
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: invalid drill.toml: {source}", .path.display())]
    Toml {
        path: PathBuf,
        source: toml::de::Error,
    },
    #[error("{}: `{field}`: {reason}", .path.display())]
    InvalidField {
        path: PathBuf,
        field: &'static str,
        reason: String,
    },
    #[error("{}: names neither `mesh` nor `mesh_ply`", .path.display())]
    NoMesh { path: PathBuf },
    #[error("{}: cannot load OBJ: {source}", .path.display())]
    Obj {
        path: PathBuf,
        source: tobj::LoadError,
    },
    #[error("{}: OBJ has no texture coordinates on every vertex", .path.display())]
    ObjWithoutUvs { path: PathBuf },
    #[error("{}: cannot load texture: {source}", .path.display())]
    Texture {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{}: bad PLY: {reason}", .path.display())]
    Ply { path: PathBuf, reason: String },
    /// The textured OBJ failed and so did the PLY fallback.
    #[error("{}: no usable mesh ({primary}; fallback: {fallback})", .path.display())]
    NoUsableMesh {
        path: PathBuf,
        primary: Box<DrillLoadError>,
        fallback: Box<DrillLoadError>,
    },
}

/// Which of a drill.toml's meshes to load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshSource {
    /// Textured OBJ; the vertex-coloured PLY when the OBJ or its texture is missing or bad.
    #[default]
    Auto,
    /// Textured OBJ only.
    Obj,
    /// Vertex-coloured PLY only (cheaper to shade: no texture lookups).
    Ply,
}

/// The keys of drill.toml this crate uses; the rest (provenance, notes, checks) is ignored.
#[derive(Deserialize)]
struct DrillToml {
    name: String,
    mesh: Option<PathBuf>,
    texture: Option<PathBuf>,
    mesh_ply: Option<PathBuf>,
    grip_center: [f64; 3],
    chuck_axis: [f64; 3],
    chuck_tip: [f64; 3],
    bbox_min: Option<[f64; 3]>,
    bbox_max: Option<[f64; 3]>,
    side_handle_bbox_min: Option<[f64; 3]>,
}

/// Default folder of the real drills: `$GRASPLINE_DRILLS_DIR` if set, else the product's own
/// copy (`data/drills/` of the repository, `share/drills/` of an installation), found from
/// any working directory (see `graspline-assets`).
pub fn default_drills_dir() -> PathBuf {
    graspline_assets::default_path(graspline_assets::Asset::Drills)
}

/// `*/drill.toml` under `dir`, sorted.
pub fn find_mesh_drills(dir: &Path) -> Result<Vec<PathBuf>, DrillLoadError> {
    let io = |source| DrillLoadError::Io {
        path: dir.to_owned(),
        source,
    };
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let toml = entry.map_err(io)?.path().join("drill.toml");
        if toml.is_file() {
            found.push(toml);
        }
    }
    found.sort();
    Ok(found)
}

/// Loads a drill.toml with [`MeshSource::Auto`].
pub fn load_drill_toml(path: &Path) -> Result<DrillModel, DrillLoadError> {
    load_drill_toml_with(path, MeshSource::Auto)
}

pub fn load_drill_toml_with(path: &Path, source: MeshSource) -> Result<DrillModel, DrillLoadError> {
    let text = std::fs::read_to_string(path).map_err(|source| DrillLoadError::Io {
        path: path.to_owned(),
        source,
    })?;
    let spec: DrillToml = toml::from_str(&text).map_err(|source| DrillLoadError::Toml {
        path: path.to_owned(),
        source,
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let point = |field: &'static str, v: [f64; 3]| -> Result<Point3<f32>, DrillLoadError> {
        if v.iter().all(|c| c.is_finite()) {
            Ok(Point3::new(v[0] as f32, v[1] as f32, v[2] as f32))
        } else {
            Err(DrillLoadError::InvalidField {
                path: path.to_owned(),
                field,
                reason: "not finite".into(),
            })
        }
    };
    let grip_center_m = point("grip_center", spec.grip_center)?;
    let chuck_tip_m = point("chuck_tip", spec.chuck_tip)?;
    let chuck_axis =
        Unit::try_new(point("chuck_axis", spec.chuck_axis)?.coords, 1e-9).ok_or_else(|| {
            DrillLoadError::InvalidField {
                path: path.to_owned(),
                field: "chuck_axis",
                reason: "zero vector".into(),
            }
        })?;

    let obj = spec.mesh.as_ref().map(|m| dir.join(m));
    let texture = spec.texture.as_ref().map(|t| dir.join(t));
    let ply = spec.mesh_ply.as_ref().map(|p| dir.join(p));
    let textured = || match &obj {
        Some(obj) => load_textured_obj(obj, texture.as_deref(), path),
        None => Err(DrillLoadError::NoMesh {
            path: path.to_owned(),
        }),
    };
    let coloured = || match &ply {
        Some(ply) => load_ply(ply),
        None => Err(DrillLoadError::NoMesh {
            path: path.to_owned(),
        }),
    };
    let mesh = match source {
        MeshSource::Obj => textured()?,
        MeshSource::Ply => coloured()?,
        MeshSource::Auto => match (textured(), &ply) {
            (Ok(m), _) => m,
            (Err(e), None) => return Err(e),
            (Err(primary), Some(_)) => {
                coloured().map_err(|fallback| DrillLoadError::NoUsableMesh {
                    path: path.to_owned(),
                    primary: Box::new(primary),
                    fallback: Box::new(fallback),
                })?
            }
        },
    };

    let bounds = mesh.bounds();
    let bbox = |field, v: Option<[f64; 3]>, from_mesh: Option<Point3<f32>>| match v {
        Some(v) => point(field, v),
        None => Ok(from_mesh.unwrap_or_else(Point3::origin)),
    };
    Ok(DrillModel {
        name: spec.name,
        kind: DrillKind::Mesh,
        bbox_min_m: bbox("bbox_min", spec.bbox_min, bounds.map(|b| b.0))?,
        bbox_max_m: bbox("bbox_max", spec.bbox_max, bounds.map(|b| b.1))?,
        mesh,
        grip_center_m,
        chuck_axis,
        chuck_tip_m,
        side_handle: spec.side_handle_bbox_min.is_some(),
    })
}

/// OBJ with its texture; vertex colours are filled from the texture too, for consumers that
/// ignore textures (point-cloud colouring, previews).
fn load_textured_obj(
    obj: &Path,
    texture: Option<&Path>,
    toml: &Path,
) -> Result<Mesh, DrillLoadError> {
    let texture_path = texture.ok_or_else(|| DrillLoadError::InvalidField {
        path: toml.to_owned(),
        field: "texture",
        reason: "missing (needed with the OBJ)".into(),
    })?;
    // The struct update keeps this compiling if another crate enables tobj's optional
    // `merging`/`reordering` features, which add fields.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // The .mtl only repeats the texture named in drill.toml, so its errors don't matter.
    let (models, _materials) =
        tobj::load_obj(obj, &options).map_err(|source| DrillLoadError::Obj {
            path: obj.to_owned(),
            source,
        })?;
    let mut mesh = Mesh::default();
    for model in &models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        if m.texcoords.len() != 2 * n {
            return Err(DrillLoadError::ObjWithoutUvs {
                path: obj.to_owned(),
            });
        }
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| Point3::new(p[0], p[1], p[2])),
        );
        mesh.uvs
            .extend(m.texcoords.chunks_exact(2).map(|t| [t[0], t[1]]));
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(DrillLoadError::Obj {
                    path: obj.to_owned(),
                    source: tobj::LoadError::FaceVertexOutOfBounds,
                });
            }
            mesh.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(DrillLoadError::Obj {
            path: obj.to_owned(),
            source: tobj::LoadError::GenericFailure,
        });
    }
    let texture = load_texture(texture_path)?;
    mesh.colors = mesh.uvs.iter().map(|&uv| texture.sample(uv)).collect();
    mesh.texture = Some(texture);
    Ok(mesh)
}

fn load_texture(path: &Path) -> Result<Texture, DrillLoadError> {
    let io = |source| DrillLoadError::Io {
        path: path.to_owned(),
        source,
    };
    let image = image::ImageReader::open(path)
        .map_err(io)?
        .with_guessed_format()
        .map_err(io)?
        .decode()
        .map_err(|source| DrillLoadError::Texture {
            path: path.to_owned(),
            source,
        })?
        .to_rgb8();
    if image.width() == 0 || image.height() == 0 {
        let reason = "image has no pixels".into();
        return Err(DrillLoadError::InvalidField {
            path: path.to_owned(),
            field: "texture",
            reason,
        });
    }
    // image rows run top to bottom, which is what Texture expects.
    Ok(Texture {
        width: image.width(),
        height: image.height(),
        rgb: image.into_raw(),
    })
}
