//! Finding and loading the ONNX Runtime shared library, once per process.
//!
//! `ort` is built with `load-dynamic`: nothing links against ONNX Runtime at build time, and the
//! library (`libonnxruntime.so.1.32.0`, from the PyPI wheel) is opened on the first model load.
//! Where it is looked for, first match wins:
//!
//! 1. [`DetectorConfig::runtime_library`](crate::DetectorConfig::runtime_library), if set;
//! 2. `$ORT_DYLIB_PATH`, if set;
//! 3. the installed copy, `<prefix>/lib/` beside `<prefix>/bin/<exe>` (`deploy/install.sh`);
//! 4. the repository's copy, `third_party/onnxruntime/`, of the repository the executable was
//!    built in, then of the one this crate was compiled from (tests, benches, examples).
//!
//! Steps 2-4 are [`graspline_assets::Asset::OnnxRuntime`]'s search.
//!
//! If 1 or 2 is set, it is the only candidate: an explicit path that does not exist is an error,
//! not a reason to pick up some other library. The existence check happens before `ort` is
//! called, so a missing library is a [`LoadError::RuntimeMissing`] even after another detector
//! in the process has loaded one (and `ort`'s global state stays untouched).
//!
//! ONNX Runtime allows one environment per process and `ort` loads one library per process:
//! the first successful load wins, and later detectors share it.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use ort::environment::Environment;

use crate::error::LoadError;

/// The library file name `scripts/setup.sh` installs.
pub const LIBRARY_FILE: &str = graspline_assets::ONNX_RUNTIME_FILE;

/// Where the library is looked for, given an explicit path (config) if any.
pub fn candidates(explicit: Option<&Path>) -> Vec<PathBuf> {
    match explicit {
        Some(p) => vec![p.to_path_buf()],
        None => graspline_assets::candidates(graspline_assets::Asset::OnnxRuntime),
    }
}

/// The first candidate that is a file.
pub fn locate(explicit: Option<&Path>) -> Result<PathBuf, LoadError> {
    let tried = candidates(explicit);
    tried
        .iter()
        .find(|p| p.is_file())
        .map(|p| p.canonicalize().unwrap_or_else(|_| p.clone()))
        .ok_or(LoadError::RuntimeMissing { tried })
}

static ENVIRONMENT: OnceLock<(PathBuf, Environment)> = OnceLock::new();
static INIT: Mutex<()> = Mutex::new(());

/// The process's ONNX Runtime environment, loading the library on first use.
pub fn environment(explicit: Option<&Path>) -> Result<&'static Environment, LoadError> {
    let path = locate(explicit)?;
    if let Some(env) = loaded(&path) {
        return Ok(env);
    }
    // Two detectors created at once must not race into ort's one-shot initialisation.
    let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(env) = loaded(&path) {
        return Ok(env);
    }
    let builder = ort::init_from(&path).map_err(|source| LoadError::RuntimeLoad {
        path: path.clone(),
        source,
    })?;
    let env = builder
        .with_name("graspline-detector")
        .with_telemetry(false)
        .build()
        .map_err(LoadError::Runtime)?;
    tracing::info!(path = %path.display(), "loaded ONNX Runtime");
    Ok(&ENVIRONMENT.get_or_init(|| (path, env)).1)
}

fn loaded(path: &Path) -> Option<&'static Environment> {
    let (first, env) = ENVIRONMENT.get()?;
    if first != path {
        tracing::warn!(
            requested = %path.display(),
            loaded = %first.display(),
            "ONNX Runtime is already loaded from another file; using that one"
        );
    }
    Some(env)
}

/// The path the process's runtime was loaded from, if it has been.
pub fn loaded_from() -> Option<&'static Path> {
    ENVIRONMENT.get().map(|(p, _)| p.as_path())
}
