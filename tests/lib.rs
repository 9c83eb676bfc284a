//! Integration tests live in `tests/tests/`; this is what they share: finding the stage
//! binaries, running `graspline run` with a deadline, reading the poses file, checking that
//! an instance left nothing in /dev/shm, finding a stage's pid.

pub mod harness {
    use std::path::{Path, PathBuf};
    use std::process::Child;
    use std::time::{Duration, Instant};

    use serde_json::Value;

    pub const BINS: [&str; 7] = [
        "graspline",
        "sim-camera",
        "camera-ingest",
        "detector",
        "grasp-estimator",
        "arm-controller",
        "recorder",
    ];

    /// target/<profile>/, where the workspace's binaries are.
    pub fn bin_dir() -> PathBuf {
        let exe = std::env::current_exe().unwrap();
        // target/<profile>/deps/pipeline-<hash>
        let dir = exe.parent().unwrap().parent().unwrap().to_path_buf();
        let missing: Vec<&str> = BINS
            .iter()
            .copied()
            .filter(|b| !dir.join(b).is_file())
            .collect();
        assert!(
            missing.is_empty(),
            "{missing:?} not built in {}: run scripts/test.sh, or `cargo build --workspace --bins` before `cargo test`",
            dir.display()
        );
        dir
    }

    /// A configuration file in `dir` naming the shipped detector model (absolute path); it
    /// and ONNX Runtime missing fail the test with what to run.
    pub fn model_config(dir: &Path) -> PathBuf {
        use graspline_assets::{Asset, locate};
        let model = locate(Asset::DetectorModel).unwrap_or_else(|e| panic!("{e}"));
        locate(Asset::OnnxRuntime).unwrap_or_else(|e| panic!("{e}"));
        let cfg = dir.join("graspline.toml");
        std::fs::write(
            &cfg,
            format!(
                "[detector]\nmodel_path = {:?}\n",
                model.canonicalize().unwrap()
            ),
        )
        .unwrap();
        cfg
    }

    pub fn wait_with_timeout(child: &mut Child, timeout: Duration) -> std::process::ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                return s;
            }
            if t0.elapsed() > timeout {
                let _ = child.kill();
                let _ = child.wait();
                panic!("pipeline did not finish within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn shm_leftovers(instance: &str) -> Vec<String> {
        let prefix = format!("gl_{instance}_");
        std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with(&prefix))
            .collect()
    }

    pub fn read_poses(path: &Path) -> Vec<Value> {
        std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    pub fn child_named(parent: u32, name: &str) -> Option<u32> {
        for e in std::fs::read_dir("/proc").ok()?.flatten() {
            let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
                continue;
            };
            let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
                continue;
            };
            let comm = &stat[open + 1..close];
            let ppid: u32 = stat[close + 2..]
                .split_whitespace()
                .nth(1)
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
            if comm == name && ppid == parent {
                return Some(pid);
            }
        }
        None
    }

    /// Removes what a stage run on its own leaves of `instance` in /dev/shm: its management
    /// segment (`graspline run` removes it at the end of a pipeline; a lone stage cannot know
    /// it was the last node). Call it once no process of the instance runs.
    pub fn remove_management_segment(instance: &str) {
        for f in shm_leftovers(instance) {
            if f.ends_with(".global_mgmt") {
                let _ = std::fs::remove_file(Path::new("/dev/shm").join(f));
            }
        }
    }
}
