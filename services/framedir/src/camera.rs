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

/// Rejects intrinsics no image could have, so that later size arithmetic and depth
/// conversion cannot go wrong.
pub(crate) fn check(k: &CameraIntrinsics, path: &Path) -> Result<(), FrameDirError> {
    let reason = if k.width == 0 || k.height == 0 {
        "width and height must be positive"
    } else if (k.width as usize)
        .checked_mul(k.height as usize)
        .and_then(|n| n.checked_mul(3))
        .is_none()
    {
        "image too large"
    } else if !(k.fx.is_finite() && k.fy.is_finite() && k.fx > 0.0 && k.fy > 0.0) {
        "fx and fy must be positive"
    } else if !(k.cx.is_finite() && k.cy.is_finite()) {
        "cx and cy must be finite"
    } else if !(k.depth_scale_m.is_finite() && k.depth_scale_m > 0.0) {
        "depth_scale_m must be positive"
    } else {
        return Ok(());
    };
    Err(FrameDirError::InvalidIntrinsics {
        path: path.to_owned(),
        reason,
    })
}
