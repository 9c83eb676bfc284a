use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use shared_types::CameraIntrinsics;

use crate::layout::{self, DEPTH_DIR, GT_DIR, RGB_DIR};
use crate::{FrameDirError, GroundTruth, RgbdImage, camera, png_io};

/// Writes a frame directory (see the [crate docs](crate) for the format).
///
/// Each file appears whole (written under a temporary name, then renamed), and a frame's RGB
/// image is written last, so a reader listing `rgb/` while frames are being written only sees
/// complete frames.
#[derive(Debug)]
pub struct FrameDirWriter {
    dir: PathBuf,
    intrinsics: CameraIntrinsics,
    // Reused across frames so that writing one allocates (almost) nothing of its own.
    encoded: Vec<u8>,
}

impl FrameDirWriter {
    /// Creates `dir` (and its parents) with `rgb/`, `depth/` and `gt/`, and writes
    /// `camera.json`. An existing directory is written into; frames already there stay.
    pub fn create(dir: &Path, intrinsics: &CameraIntrinsics) -> Result<Self, FrameDirError> {
        let camera_path = layout::camera_path(dir);
        camera::check(intrinsics, &camera_path)?;
        for sub in [RGB_DIR, DEPTH_DIR, GT_DIR] {
            let path = dir.join(sub);
            fs::create_dir_all(&path).map_err(FrameDirError::io(&path))?;
        }
        camera::write(&camera_path, intrinsics)?;
        Ok(Self {
            dir: dir.to_owned(),
            intrinsics: *intrinsics,
            encoded: Vec::new(),
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn intrinsics(&self) -> &CameraIntrinsics {
        &self.intrinsics
    }

    /// Writes (or overwrites) frame `index`. Without `gt`, any ground truth an earlier write
    /// left for this index is removed, so that it cannot be mistaken for this frame's.
    ///
    /// Everything is checked before any file is touched.
    pub fn write(
        &mut self,
        index: usize,
        image: &RgbdImage,
        gt: Option<&GroundTruth>,
    ) -> Result<(), FrameDirError> {
        let rgb_path = layout::rgb_path(&self.dir, index);
        let (width, height) = (self.intrinsics.width, self.intrinsics.height);
        if (image.width, image.height) != (width, height) {
            return Err(FrameDirError::SizeMismatch {
                path: rgb_path,
                expected_width: width,
                expected_height: height,
                found_width: image.width,
                found_height: image.height,
            });
        }
        image.check_lengths()?;
        let gt_path = layout::gt_path(&self.dir, index);
        if let Some(reason) = gt.and_then(GroundTruth::unwritable_reason) {
            return Err(FrameDirError::InvalidGroundTruth {
                path: gt_path,
                reason,
            });
        }

        let depth_path = layout::depth_path(&self.dir, index);
        self.encoded.clear();
        png_io::encode_depth(&mut self.encoded, &image.depth, width, height)
            .map_err(FrameDirError::png(&depth_path))?;
        write_file_atomically(&depth_path, &self.encoded)?;

        match gt {
            Some(gt) => {
                self.encoded.clear();
                serde_json::to_writer_pretty(&mut self.encoded, gt)
                    .map_err(FrameDirError::json(&gt_path))?;
                self.encoded.push(b'\n');
                write_file_atomically(&gt_path, &self.encoded)?;
            }
            None => match fs::remove_file(&gt_path) {
                Err(e) if e.kind() != ErrorKind::NotFound => {
                    return Err(FrameDirError::Io {
                        path: gt_path,
                        source: e,
                    });
                }
                _ => {}
            },
        }

        self.encoded.clear();
        png_io::encode_rgb(&mut self.encoded, &image.rgb, width, height)
            .map_err(FrameDirError::png(&rgb_path))?;
        write_file_atomically(&rgb_path, &self.encoded)
    }
}

/// Writes `bytes` to `path` so that readers never see a partial file.
pub(crate) fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), FrameDirError> {
    // The temporary name must not parse as a frame file (see `layout::parse_file_name`).
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    fs::write(&tmp, bytes).map_err(FrameDirError::io(&tmp))?;
    fs::rename(&tmp, path).map_err(|source| {
        let _ = fs::remove_file(&tmp);
        FrameDirError::Io {
            path: path.to_owned(),
            source,
        }
    })
}
