use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use shared_types::CameraIntrinsics;

use crate::layout::{self, RGB_DIR};
use crate::{FrameDirError, GroundTruth, RgbdImage, camera, png_io};

/// An opened frame directory (see the [crate docs](crate) for the format).
///
/// The frames are those present when it was opened.
#[derive(Debug, Clone)]
pub struct FrameDir {
    dir: PathBuf,
    intrinsics: CameraIntrinsics,
    indices: Vec<usize>,
}

impl FrameDir {
    /// Reads `camera.json` and lists the frames. Fails if there are none, or if a frame in
    /// `rgb/` has no depth image.
    pub fn open(dir: &Path) -> Result<Self, FrameDirError> {
        let intrinsics = camera::read(&layout::camera_path(dir))?;
        let rgb_dir = dir.join(RGB_DIR);
        let mut indices = Vec::new();
        for entry in fs::read_dir(&rgb_dir).map_err(FrameDirError::io(&rgb_dir))? {
            let entry = entry.map_err(FrameDirError::io(&rgb_dir))?;
            let name = entry.file_name();
            if let Some(index) = name
                .to_str()
                .and_then(|n| layout::parse_file_name(n, "png"))
            {
                indices.push(index);
            }
        }
        if indices.is_empty() {
            return Err(FrameDirError::Empty {
                dir: dir.to_owned(),
            });
        }
        indices.sort_unstable();
        for &index in &indices {
            let path = layout::depth_path(dir, index);
            match fs::metadata(&path) {
                Ok(_) => {}
                Err(e) if e.kind() == ErrorKind::NotFound => {
                    return Err(FrameDirError::MissingDepth { path, index });
                }
                Err(source) => return Err(FrameDirError::Io { path, source }),
            }
        }
        Ok(Self {
            dir: dir.to_owned(),
            intrinsics,
            indices,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn intrinsics(&self) -> &CameraIntrinsics {
        &self.intrinsics
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Always false: `open` refuses a directory without frames.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Frame indices, ascending.
    pub fn indices(&self) -> &[usize] {
        &self.indices
    }

    /// Reads frame `index` exactly as written, with its ground truth if it has any.
    pub fn read(&self, index: usize) -> Result<(RgbdImage, Option<GroundTruth>), FrameDirError> {
        let (width, height) = (self.intrinsics.width, self.intrinsics.height);
        let rgb = png_io::decode_rgb(&layout::rgb_path(&self.dir, index), width, height)?;
        let depth = png_io::decode_depth(&layout::depth_path(&self.dir, index), width, height)?;
        let image = RgbdImage {
            width,
            height,
            rgb,
            depth,
        };
        Ok((image, self.read_gt(index)?))
    }

    fn read_gt(&self, index: usize) -> Result<Option<GroundTruth>, FrameDirError> {
        let path = layout::gt_path(&self.dir, index);
        let bytes = match fs::read(&path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(FrameDirError::Io { path, source }),
        };
        let gt = serde_json::from_slice(&bytes).map_err(FrameDirError::json(&path))?;
        Ok(Some(gt))
    }
}
