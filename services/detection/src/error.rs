//! One error enum per operation: loading a model, and detecting on a frame.

use std::path::PathBuf;

/// Why [`crate::OrtDetector::new`] failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// No ONNX Runtime shared library at the configured, `ORT_DYLIB_PATH` or default location.
    #[error(
        "ONNX Runtime library not found (tried {}): run scripts/setup.sh, or set ORT_DYLIB_PATH (or the detector's runtime_library) to libonnxruntime.so.1.32.0",
        tried.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    RuntimeMissing { tried: Vec<PathBuf> },
    /// The library file exists but could not be loaded as ONNX Runtime (wrong file, too old).
    #[error("loading ONNX Runtime from {}: {source}", path.display())]
    RuntimeLoad {
        path: PathBuf,
        #[source]
        source: ort::LoadDynamicError,
    },
    /// ONNX Runtime loaded but could not set up its environment or session options.
    #[error("setting up ONNX Runtime: {0}")]
    Runtime(#[source] ort::Error),
    /// The model file does not exist.
    #[error("model file {} not found", path.display())]
    ModelMissing { path: PathBuf },
    /// ONNX Runtime refused the model file (corrupt, not ONNX, unsupported operators).
    #[error("loading model {}: {source}", path.display())]
    ModelInvalid {
        path: PathBuf,
        #[source]
        source: ort::Error,
    },
    /// The model's inputs/outputs do not fit the configured adapter.
    #[error(
        "model {} does not fit the {adapter} adapter: {problem}\n  expected: {expected}\n  found:    {found}",
        path.display()
    )]
    SignatureMismatch {
        path: PathBuf,
        adapter: String,
        problem: String,
        expected: String,
        found: String,
    },
}

/// Why [`crate::Detector::detect`] failed on one frame; the caller counts and skips it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DetectError {
    /// The frame buffer is smaller than its width, height and stride claim.
    #[error("frame {width}x{height} (stride {stride_bytes} B) does not fit its {len}-byte buffer")]
    BadFrame {
        width: u32,
        height: u32,
        stride_bytes: usize,
        len: usize,
    },
    /// ONNX Runtime failed while running the model.
    #[error("running the model: {0}")]
    Inference(#[source] ort::Error),
    /// An output's run-time shape (a dynamic dimension) does not fit the adapter.
    #[error("output `{name}` has shape {shape:?}: {problem}")]
    OutputShape {
        name: String,
        shape: Vec<i64>,
        problem: &'static str,
    },
    /// The oracle was asked for boxes of a frame without simulator ground truth.
    #[error("oracle boxes need simulator ground truth and this frame has none (use the model)")]
    NoSimulatorTruth,
}
