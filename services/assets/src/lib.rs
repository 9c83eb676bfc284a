//! Where the product's own files are, found the same way from any working directory.
//!
//! Every default path of the product (the drill meshes, the paper's tables, the detector
//! model, the ONNX Runtime library, the stage binaries) is resolved here, so that `graspline
//! eval`, `graspline run` and the stage processes agree on it whether they are started from
//! the repository root, from another directory, or installed by `deploy/install.sh`.
//!
//! Each [`Asset`] is looked for, in order:
//! 1. the environment variable that overrides it (e.g. `GRASPLINE_DRILLS_DIR`), taken as is;
//! 2. the installed layout beside the running executable (`<prefix>/bin/<exe>` with
//!    `<prefix>/share`, `<prefix>/models`, `<prefix>/lib`, as `deploy/install.sh` lays it out);
//! 3. the repository the running executable was built in (`<repo>/target/<profile>/<exe>`);
//! 4. the repository this crate was compiled from (for tests and examples, whose executables
//!    live deeper in `target/`).
//!
//! The first candidate that exists wins; [`locate`] names every place it tried when none does.

use std::path::{Path, PathBuf};

/// One of the product's own files or folders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Asset {
    /// The folder of real drill meshes (`*/drill.toml`).
    Drills,
    /// The paper's Tables 1-6 as JSON.
    PaperTables,
    /// The detector's ONNX model: the INT8 one (`drill_detector_int8.onnx`, made from the
    /// float `drill_detector.onnx` by `training/quantize.py`; within half a point of it on
    /// every evaluation set, 30-40 % faster).
    DetectorModel,
    /// ONNX Runtime's shared library (`scripts/setup.sh` fetches it).
    OnnxRuntime,
}

/// The ONNX Runtime version the product is built and tested against.
pub const ONNX_RUNTIME_FILE: &str = "libonnxruntime.so.1.32.0";

impl Asset {
    /// What it is, for messages.
    pub fn description(self) -> &'static str {
        match self {
            Self::Drills => "the drill mesh folder",
            Self::PaperTables => "the paper's tables",
            Self::DetectorModel => "the detector model",
            Self::OnnxRuntime => "the ONNX Runtime library",
        }
    }

    /// The environment variable that overrides the search.
    pub fn env_var(self) -> &'static str {
        match self {
            Self::Drills => "GRASPLINE_DRILLS_DIR",
            Self::PaperTables => "GRASPLINE_PAPER_TABLES",
            Self::DetectorModel => "GRASPLINE_DETECTOR_MODEL",
            Self::OnnxRuntime => "ORT_DYLIB_PATH",
        }
    }

    /// Path in the repository, from its root.
    pub fn repo_path(self) -> PathBuf {
        match self {
            Self::Drills => "data/drills".into(),
            Self::PaperTables => "data/paper/paper_tables.json".into(),
            Self::DetectorModel => "services/detection/models/drill_detector_int8.onnx".into(),
            Self::OnnxRuntime => Path::new("third_party/onnxruntime").join(ONNX_RUNTIME_FILE),
        }
    }

    /// Path in an installation, from its prefix (`/opt/graspline`).
    pub fn installed_path(self) -> PathBuf {
        match self {
            Self::Drills => "share/drills".into(),
            Self::PaperTables => "share/paper_tables.json".into(),
            Self::DetectorModel => "models/drill_detector_int8.onnx".into(),
            Self::OnnxRuntime => Path::new("lib").join(ONNX_RUNTIME_FILE),
        }
    }

    /// What the user runs to get it, for error messages.
    pub fn remedy(self) -> String {
        match self {
            Self::OnnxRuntime => format!(
                "run scripts/setup.sh (it fetches {ONNX_RUNTIME_FILE} into third_party/onnxruntime/), or set {}",
                self.env_var()
            ),
            Self::DetectorModel => format!(
                "the repository ships it at {}; retrain with services/detection/training/retrain.sh, or set {}",
                self.repo_path().display(),
                self.env_var()
            ),
            _ => format!(
                "the repository ships it at {}; set {} to use another",
                self.repo_path().display(),
                self.env_var()
            ),
        }
    }
}

/// None of the places a file was looked for has it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotFound {
    /// What was looked for, e.g. "the detector model".
    pub what: String,
    pub tried: Vec<PathBuf>,
    /// What the user can do about it.
    pub remedy: String,
}

impl std::fmt::Display for NotFound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} not found; tried", self.what)?;
        for (i, p) in self.tried.iter().enumerate() {
            write!(f, "{} {}", if i == 0 { "" } else { "," }, p.display())?;
        }
        write!(f, ". {}", self.remedy)
    }
}

impl std::error::Error for NotFound {}

/// Where `asset` is looked for, in order (see the crate docs).
pub fn candidates(asset: Asset) -> Vec<PathBuf> {
    let explicit = std::env::var_os(asset.env_var()).filter(|p| !p.is_empty());
    candidates_from(asset, explicit.map(PathBuf::from), exe_dir().as_deref())
}

/// [`candidates`] given the override and the executable's folder.
pub fn candidates_from(
    asset: Asset,
    explicit: Option<PathBuf>,
    exe_dir: Option<&Path>,
) -> Vec<PathBuf> {
    if let Some(p) = explicit {
        return vec![p];
    }
    let mut v = Vec::new();
    if let Some(dir) = exe_dir {
        if let Some(prefix) = dir.parent() {
            v.push(prefix.join(asset.installed_path()));
        }
        // <repo>/target/<profile>/<exe>, or <repo>/target/<triple>/<profile>/<exe>
        for up in [2, 3] {
            if let Some(repo) = dir.ancestors().nth(up)
                && repo.join("Cargo.toml").is_file()
            {
                v.push(repo.join(asset.repo_path()));
            }
        }
    }
    let source = source_repo().join(asset.repo_path());
    if !v.contains(&source) {
        v.push(source);
    }
    v
}

/// The first candidate of `asset` that exists.
pub fn locate(asset: Asset) -> Result<PathBuf, NotFound> {
    let tried = candidates(asset);
    match tried.iter().find(|p| p.exists()) {
        Some(p) => Ok(p.canonicalize().unwrap_or_else(|_| p.clone())),
        None => Err(NotFound {
            what: asset.description().into(),
            tried,
            remedy: asset.remedy(),
        }),
    }
}

/// [`locate`], or the last candidate (the source repository's copy) when none exists: for a
/// default whose absence the loader reports, naming the path.
pub fn default_path(asset: Asset) -> PathBuf {
    locate(asset).unwrap_or_else(|e| e.tried.into_iter().next_back().unwrap_or_default())
}

/// A binary of the product beside the running executable (`graspline run` starts the stage
/// binaries, `camera-ingest` the `sim-camera` driver, from the folder they are in).
pub fn sibling_binary(name: &str) -> Result<PathBuf, NotFound> {
    let tried: Vec<PathBuf> = exe_dir().map(|d| d.join(name)).into_iter().collect();
    match tried.iter().find(|p| p.is_file()) {
        Some(p) => Ok(p.clone()),
        None => Err(NotFound {
            what: format!("the `{name}` binary"),
            tried,
            remedy: "build every binary of the workspace (cargo build --workspace --bins)".into(),
        }),
    }
}

/// The running executable's folder (symbolic links resolved).
pub fn exe_dir() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let exe = exe.canonicalize().unwrap_or(exe);
    exe.parent().map(Path::to_path_buf)
}

/// The repository this crate was compiled from.
pub fn source_repo() -> PathBuf {
    // services/assets -> services -> repository root
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_repository_carries_what_the_tools_read_by_default() {
        for a in [Asset::Drills, Asset::PaperTables, Asset::DetectorModel] {
            let p = source_repo().join(a.repo_path());
            assert!(p.exists(), "{} missing at {}", a.description(), p.display());
        }
    }

    #[test]
    fn an_override_is_the_only_candidate() {
        let explicit = PathBuf::from("/nonexistent/tables.json");
        let c = candidates_from(
            Asset::PaperTables,
            Some(explicit.clone()),
            Some(Path::new("/x/bin")),
        );
        assert_eq!(c, vec![explicit]);
    }

    #[test]
    fn an_installed_binary_looks_in_its_prefix_first_and_the_source_last() {
        let c = candidates_from(
            Asset::DetectorModel,
            None,
            Some(Path::new("/opt/graspline/bin")),
        );
        assert_eq!(
            c[0],
            Path::new("/opt/graspline/models/drill_detector_int8.onnx")
        );
        assert_eq!(
            c.last(),
            Some(&source_repo().join(Asset::DetectorModel.repo_path()))
        );
    }

    #[test]
    fn a_binary_built_in_a_repository_finds_that_repository() {
        let repo = source_repo();
        let c = candidates_from(Asset::Drills, None, Some(&repo.join("target/release")));
        assert_eq!(
            c,
            vec![repo.join("target/share/drills"), repo.join("data/drills")]
        );
    }

    #[test]
    fn not_found_names_every_place_and_the_remedy() {
        let e = NotFound {
            what: Asset::OnnxRuntime.description().into(),
            tried: vec!["/a".into(), "/b".into()],
            remedy: Asset::OnnxRuntime.remedy(),
        };
        let m = e.to_string();
        assert!(
            m.contains("/a, /b") && m.contains("scripts/setup.sh"),
            "{m}"
        );
    }
}
