use std::path::{Path, PathBuf};

/// Everything that can go wrong reading or writing a frame directory.
///
/// Messages name the file involved; the underlying cause, where there is one, is the
/// [`source`](std::error::Error::source) (print the chain, e.g. anyhow's `{:#}`, to see it).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FrameDirError {
    #[error("{path}: I/O error")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("{path}: cannot encode or decode PNG")]
    Png {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },

    #[error("{path}: invalid JSON")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },

    #[error("{path}: invalid camera intrinsics: {reason}")]
    InvalidIntrinsics { path: PathBuf, reason: String },

    #[error("{path}: ground truth cannot be written: {reason}")]
    InvalidGroundTruth { path: PathBuf, reason: String },

    #[error(
        "{path}: image is {found_width}x{found_height} but camera.json says \
         {expected_width}x{expected_height}"
    )]
    SizeMismatch {
        path: PathBuf,
        expected_width: u32,
        expected_height: u32,
        found_width: u32,
        found_height: u32,
    },

    #[error("{path}: expected {expected} PNG, found {found}")]
    WrongPixelFormat {
        path: PathBuf,
        expected: &'static str,
        found: &'static str,
    },

    #[error("{path}: missing, but frame {index} has an RGB image")]
    MissingDepth { path: PathBuf, index: usize },

    #[error("{dir}: no frames (rgb/ holds no NNNNNN.png)")]
    Empty { dir: PathBuf },

    /// An [`RgbdImage`](crate::RgbdImage) whose buffers do not fit its size; no file involved.
    #[error("RGB-D image {width}x{height}: {buffer} has {found} elements, expected {expected}")]
    BufferLength {
        width: u32,
        height: u32,
        buffer: &'static str,
        expected: usize,
        found: usize,
    },
}

// Constructors for `map_err` that copy the path only when there is an error.
impl FrameDirError {
    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Io {
            path: path.to_owned(),
            source,
        }
    }

    pub(crate) fn png(path: &Path) -> impl FnOnce(image::ImageError) -> Self + '_ {
        move |source| Self::Png {
            path: path.to_owned(),
            source,
        }
    }

    pub(crate) fn json(path: &Path) -> impl FnOnce(serde_json::Error) -> Self + '_ {
        move |source| Self::Json {
            path: path.to_owned(),
            source,
        }
    }
}
