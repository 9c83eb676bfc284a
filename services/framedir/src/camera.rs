//! `camera.json`.

use std::path::Path;

use shared_types::CameraIntrinsics;

use crate::FrameDirError;

pub(crate) fn read(path: &Path) -> Result<CameraIntrinsics, FrameDirError> {
    let bytes = std::fs::read(path).map_err(FrameDirError::io(path))?;
    let intrinsics = serde_json::from_slice(&bytes).map_err(FrameDirError::json(path))?;
    check(&intrinsics, path)?;
    Ok(intrinsics)
}

/// Call [`check`] first.
pub(crate) fn write(path: &Path, intrinsics: &CameraIntrinsics) -> Result<(), FrameDirError> {
    let mut json = serde_json::to_vec_pretty(intrinsics).map_err(FrameDirError::json(path))?;
    json.push(b'\n');
    crate::writer::write_file_atomically(path, &json)
}

/// Rejects intrinsics no real camera could have (see [`CameraIntrinsics::validate`]): a
/// principal point outside the image or a wrong focal length would put every grasp off.
pub(crate) fn check(k: &CameraIntrinsics, path: &Path) -> Result<(), FrameDirError> {
    k.validate().map_err(|e| FrameDirError::InvalidIntrinsics {
        path: path.to_owned(),
        reason: e.0,
    })
}
