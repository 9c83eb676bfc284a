//! Photographs as textures: real clutter behind and around a rendered drill.
//!
//! A detector trained on rendered rooms learns that a drill is the one busy thing in a
//! plain scene; a real camera sees monitors, chairs, printed boxes and shelves behind it
//! (see `services/detection/models/MODEL_CARD.md`). Painting real photographs on the walls,
//! floors, tables and packaging of household scenes (Hinterstoisser et al. 2018, "On
//! pre-trained image features and synthetic images for deep learning", and Tremblay et al.
//! 2018 found real backgrounds the largest single gain for detectors trained on renders)
//! puts real image statistics everywhere except on the drill, which stays the one thing
//! the renderer draws.
//!
//! The photographs are not part of the product: `services/detection/training/
//! fetch_photos.sh` takes them from Debian's and PyPI's packages. A library is loaded once
//! per process and lives until it exits (`Box::leak`), so that a [`Pattern`] can hold a
//! photograph by reference and stay `Copy`.
//!
//! [`Pattern`]: crate::surface::Pattern

use std::path::{Path, PathBuf};

use nalgebra::Point3;

/// One photograph, 8-bit RGB.
pub struct Photo {
    pub name: String,
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl std::fmt::Debug for Photo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Photo({} {}x{})", self.name, self.width, self.height)
    }
}

/// Two photographs are the same one only if they are the same loaded image.
impl PartialEq for Photo {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self, other)
    }
}

/// How a photograph is laid on a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhotoLayout {
    /// On the pattern frame's (x, y) plane, y up in the photo: walls (x along the wall, y
    /// up), floors and table tops.
    Plane,
    /// Wrapped around the pattern frame's z axis, z up in the photo: a printed box or can.
    Wrap,
}

impl Photo {
    pub fn from_rgb(name: String, width: usize, height: usize, rgb: Vec<u8>) -> Self {
        assert_eq!(rgb.len(), width * height * 3, "rgb buffer matches the size");
        Self {
            name,
            width,
            height,
            rgb,
        }
    }

    /// The colour at `q` of the photograph `width_m` wide with its corner at `origin_m`,
    /// mirrored at its edges so that it tiles without seams; `gain` scales it.
    #[inline]
    pub fn colour(
        &self,
        q: Point3<f32>,
        layout: PhotoLayout,
        width_m: f32,
        origin_m: [f32; 2],
        gain: f32,
    ) -> [u8; 3] {
        let (a, b) = match layout {
            PhotoLayout::Plane => (q.x, q.y),
            PhotoLayout::Wrap => (q.y.atan2(q.x) * q.coords.xy().norm(), q.z),
        };
        let px_per_m = self.width as f32 / width_m;
        let x = mirror(((a - origin_m[0]) * px_per_m) as i64, self.width);
        let y = mirror(((origin_m[1] - b) * px_per_m) as i64, self.height);
        let i = 3 * (y * self.width + x);
        let c = &self.rgb[i..i + 3];
        [c[0], c[1], c[2]].map(|v| (v as f32 * gain).clamp(0.0, 255.0) as u8)
    }
}

/// `i` folded into `0..n`, mirrored at each edge.
fn mirror(i: i64, n: usize) -> usize {
    let n = n as i64;
    let m = i.rem_euclid(2 * n);
    (if m < n { m } else { 2 * n - 1 - m }) as usize
}

/// Why a photograph library could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum PhotoError {
    #[error("reading photo directory {path}: {source}")]
    Dir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("decoding photo {path}: {source}")]
    Decode {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("no PNG or JPEG photographs in {0}")]
    Empty(PathBuf),
}

/// The photographs of one directory, loaded for the life of the process.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoLibrary {
    photos: Vec<&'static Photo>,
}

/// Photographs wider or taller than this are shrunk on loading: a texture never needs more
/// than the 640 px of the image it is drawn into.
const MAX_SIDE_PX: u32 = 1024;

impl PhotoLibrary {
    /// Every `.png`, `.jpg` and `.jpeg` in `dir`, in name order (so that a seed picks the
    /// same photograph on every machine with the same files).
    pub fn load_dir(dir: &Path) -> Result<Self, PhotoError> {
        let entries = std::fs::read_dir(dir).map_err(|source| PhotoError::Dir {
            path: dir.to_owned(),
            source,
        })?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension().and_then(|e| e.to_str()).is_some_and(|e| {
                    matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg")
                })
            })
            .collect();
        paths.sort();
        if paths.is_empty() {
            return Err(PhotoError::Empty(dir.to_owned()));
        }
        let mut photos = Vec::with_capacity(paths.len());
        for path in paths {
            let img = image::open(&path).map_err(|source| PhotoError::Decode {
                path: path.clone(),
                source,
            })?;
            let img = if img.width().max(img.height()) > MAX_SIDE_PX {
                img.resize(
                    MAX_SIDE_PX,
                    MAX_SIDE_PX,
                    image::imageops::FilterType::Triangle,
                )
            } else {
                img
            };
            let rgb = img.to_rgb8();
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let photo = Photo::from_rgb(
                name,
                rgb.width() as usize,
                rgb.height() as usize,
                rgb.into_raw(),
            );
            photos.push(&*Box::leak(Box::new(photo)));
        }
        Ok(Self { photos })
    }

    /// A library of the given photographs (tests).
    pub fn from_photos(photos: Vec<Photo>) -> Self {
        Self {
            photos: photos
                .into_iter()
                .map(|p| &*Box::leak(Box::new(p)))
                .collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.photos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.photos.is_empty()
    }

    pub fn get(&self, i: usize) -> &'static Photo {
        self.photos[i % self.photos.len()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_by_one() -> Photo {
        Photo::from_rgb("t".into(), 2, 1, vec![10, 20, 30, 200, 210, 220])
    }

    #[test]
    fn plane_layout_maps_metres_to_pixels_and_mirrors_at_edges() {
        let p = two_by_one();
        let at = |x: f32| {
            p.colour(
                Point3::new(x, -0.1, 0.0),
                PhotoLayout::Plane,
                2.0,
                [0.0, 0.0],
                1.0,
            )
        };
        assert_eq!(at(0.5), [10, 20, 30]);
        assert_eq!(at(1.5), [200, 210, 220]);
        // Mirrored: the pixel past the right edge is the edge pixel again, then the left one.
        assert_eq!(at(2.5), [200, 210, 220]);
        assert_eq!(at(3.5), [10, 20, 30]);
        assert_eq!(at(-0.5), [10, 20, 30]);
    }

    #[test]
    fn gain_scales_and_saturates() {
        let p = two_by_one();
        let c = p.colour(
            Point3::new(1.5, -0.1, 0.0),
            PhotoLayout::Plane,
            2.0,
            [0.0, 0.0],
            1.2,
        );
        assert_eq!(c, [240, 252, 255]);
    }

    #[test]
    fn a_missing_or_empty_directory_is_an_error() {
        assert!(matches!(
            PhotoLibrary::load_dir(Path::new("/nonexistent/photos")),
            Err(PhotoError::Dir { .. })
        ));
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("notes.txt"), "not a photo").unwrap();
        assert!(matches!(
            PhotoLibrary::load_dir(dir.path()),
            Err(PhotoError::Empty(_))
        ));
    }
}
