//! What the detector loads and how it reads the model's output: one struct, read from the
//! deployment TOML (`[detector]`) or built in code.

use std::path::PathBuf;

use serde::Deserialize;

/// Which output layout the model has; decides the decoder and the expected I/O signature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum AdapterKind {
    /// The product's own model: output `detections` `[1, N, 6]`, rows `x0, y0, x1, y1, score,
    /// class_id`, boxes in input-tensor pixels, score after the sigmoid.
    Graspline,
    /// YOLOv5-style head: one output `[1, N, 5 + C]`, rows `cx, cy, w, h, objectness, class
    /// scores...`; score = objectness × class score.
    YoloV5,
    /// YOLOv8-style head: one output `[1, 4 + C, N]` (e.g. `[1, 84, 8400]`), columns `cx, cy, w,
    /// h, class scores...`, no objectness.
    YoloV8,
    /// torchvision Faster R-CNN export: outputs `boxes` `[N, 4]` xyxy, `labels` `[N]` int64,
    /// `scores` `[N]`; already thresholded/NMSed inside the graph, which is harmless to repeat.
    TorchvisionFasterRcnn,
}

impl AdapterKind {
    /// Output names used when [`DetectorConfig::output_names`] is empty. `None`: the adapter
    /// takes the model's single output, whatever its name (YOLO exports name it `output0` or
    /// `output`).
    pub fn default_output_names(self) -> Option<&'static [&'static str]> {
        match self {
            Self::Graspline => Some(&["detections"]),
            Self::YoloV5 | Self::YoloV8 => None,
            Self::TorchvisionFasterRcnn => Some(&["boxes", "labels", "scores"]),
        }
    }
}

/// Everything needed to load a model and turn its output into drill boxes.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    /// The `.onnx` file. Default: the shipped model (`$GRASPLINE_DETECTOR_MODEL`, else the
    /// installed or the repository's `drill_detector_int8.onnx`).
    pub model_path: PathBuf,
    pub adapter: AdapterKind,
    /// The ONNX Runtime shared library. Unset: `$ORT_DYLIB_PATH`, else the copy that
    /// `scripts/setup.sh` installs (see [`crate::runtime`]).
    pub runtime_library: Option<PathBuf>,
    /// Name of the image input.
    pub input_name: String,
    /// Input tensor `[width_px, height_px]`. Unset: taken from the model's static input shape
    /// (a model with a dynamic input size must set it; for Faster R-CNN, the camera size).
    pub input_size_px: Option<[u32; 2]>,
    /// Whether the image input has a leading batch dimension (`[1, 3, H, W]`) or not
    /// (`[3, H, W]`, as torchvision detection exports often have).
    pub input_batch_dim: bool,
    /// Output names, in the adapter's order (see [`AdapterKind::default_output_names`]); empty
    /// = the adapter's defaults.
    pub output_names: Vec<String>,
    /// Minimum score (0..1) of a reported detection.
    pub score_threshold: f32,
    /// Boxes overlapping a higher-scored box of the same class by more than this IoU are dropped.
    pub nms_iou: f32,
    /// Class id of the drill in the model's output; `None` keeps every class.
    pub drill_class_id: Option<u32>,
    /// Threads ONNX Runtime uses inside one operator. The robot shares its cores with the
    /// point-cloud stage, so this is small by default.
    pub intra_op_threads: usize,
    /// Whether idle intra-op threads spin-wait for work. Off by default: spinning shaves a
    /// little latency but burns the cores the rest of the pipeline needs between frames.
    pub intra_op_spinning: bool,
    /// With `intra_op_spinning`: the threads stop spinning when a run ends (ONNX Runtime's
    /// `session.force_spinning_stop`), so they spin inside an inference, between its
    /// operators, but not through the gap to the next frame.
    pub spin_stops_after_run: bool,
    /// Upper bound on detections kept before NMS (highest scores first), which bounds NMS time
    /// when a badly thresholded model returns thousands of boxes.
    pub max_candidates: usize,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            // The shipped model, found from any working directory (see graspline-assets).
            model_path: graspline_assets::default_path(graspline_assets::Asset::DetectorModel),
            adapter: AdapterKind::Graspline,
            runtime_library: None,
            input_name: "images".into(),
            input_size_px: None,
            input_batch_dim: true,
            output_names: Vec::new(),
            // The paper's detector threshold.
            score_threshold: 0.8,
            nms_iou: 0.5,
            drill_class_id: Some(0),
            intra_op_threads: 2,
            intra_op_spinning: false,
            spin_stops_after_run: false,
            max_candidates: 1000,
        }
    }
}

impl DetectorConfig {
    /// Every problem of the section at once (`[detector] ...; ...`).
    pub fn validate(&self) -> Result<(), String> {
        let mut p = Vec::new();
        for (name, v) in [
            ("score_threshold", self.score_threshold),
            ("nms_iou", self.nms_iou),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                p.push(format!("{name} = {v}: a number in [0, 1]"));
            }
        }
        if !(1..=64).contains(&self.intra_op_threads) {
            p.push(format!(
                "intra_op_threads = {}: 1..=64",
                self.intra_op_threads
            ));
        }
        if !(1..=100_000).contains(&self.max_candidates) {
            p.push(format!(
                "max_candidates = {}: 1..=100000",
                self.max_candidates
            ));
        }
        if let Some([w, h]) = self.input_size_px
            && !((16..=4096).contains(&w) && (16..=4096).contains(&h))
        {
            p.push(format!("input_size_px = [{w}, {h}]: each in 16..=4096"));
        }
        match p.is_empty() {
            true => Ok(()),
            false => Err(format!("[detector] {}", p.join("; "))),
        }
    }

    /// The default configuration for `model_path` with `adapter`.
    pub fn new(model_path: impl Into<PathBuf>, adapter: AdapterKind) -> Self {
        Self {
            model_path: model_path.into(),
            adapter,
            ..Self::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_fills_defaults() {
        let cfg: DetectorConfig = toml::from_str(
            r#"
            model_path = "m.onnx"
            adapter = "yolo_v8"
            score_threshold = 0.5
            drill_class_id = 3
            "#,
        )
        .unwrap();
        assert_eq!(cfg.adapter, AdapterKind::YoloV8);
        assert_eq!(cfg.drill_class_id, Some(3));
        assert_eq!(cfg.nms_iou, 0.5);
        assert_eq!(cfg.intra_op_threads, 2);
        assert!(cfg.input_batch_dim);
    }

    #[test]
    fn readme_example_is_the_default() {
        let readme = include_str!("../README.md");
        let start = readme.find("```toml\n").expect("toml block") + 8;
        let len = readme[start..].find("```").expect("block end");
        let table: toml::Table = toml::from_str(&readme[start..start + len]).unwrap();
        let cfg: DetectorConfig = table["detector"].clone().try_into().unwrap();
        let default = DetectorConfig::default();
        // The README names the shipped model by its repository path; the default resolves
        // that same file from wherever the process runs.
        assert!(
            default.model_path.ends_with(&cfg.model_path),
            "{:?}",
            default.model_path
        );
        assert_eq!(
            DetectorConfig {
                model_path: default.model_path.clone(),
                ..cfg
            },
            default
        );
    }

    #[test]
    fn toml_rejects_unknown_keys() {
        assert!(toml::from_str::<DetectorConfig>("treshold = 0.5").is_err());
    }
}
