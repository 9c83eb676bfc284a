//! The ONNX Runtime backend: a thin layer that owns the session and the reused buffers, and
//! hands the raw tensors to the pure pre-/post-processing.

use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::{Tensor, ValueType};

use crate::config::{AdapterKind, DetectorConfig};
use crate::decode::{self, Filter};
use crate::detection::Detection;
use crate::error::{DetectError, LoadError};
use crate::frame::RgbView;
use crate::letterbox::Letterbox;
use crate::nms;
use crate::preprocess::Preprocessor;
use crate::signature::{self, ModelIo, Resolved, TensorSpec};
use crate::{Detector, runtime};

/// A loaded model with everything a frame needs preallocated.
pub struct OrtDetector {
    cfg: DetectorConfig,
    session: Session,
    io: ModelIo,
    sig: Resolved,
    /// Owned by ONNX Runtime's allocator side, filled in place every frame.
    input: Tensor<f32>,
    pre: Preprocessor,
    letterbox: Option<Letterbox>,
    candidates: Vec<Detection>,
    detections: Vec<Detection>,
}

impl std::fmt::Debug for OrtDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OrtDetector")
            .field("model", &self.cfg.model_path)
            .field("adapter", &self.cfg.adapter)
            .field("io", &self.io.to_string())
            .finish_non_exhaustive()
    }
}

impl OrtDetector {
    /// Loads the runtime (first time in the process), the model, and checks its signature.
    pub fn new(cfg: DetectorConfig) -> Result<Self, LoadError> {
        // Cheap file checks first, so a missing file is reported as such whatever state ort is in.
        runtime::locate(cfg.runtime_library.as_deref())?;
        if !cfg.model_path.is_file() {
            return Err(LoadError::ModelMissing {
                path: cfg.model_path.clone(),
            });
        }
        let env = runtime::environment(cfg.runtime_library.as_deref())?;
        let session = Session::builder(env)
            .and_then(|b| Ok(b.with_optimization_level(GraphOptimizationLevel::All)?))
            .and_then(|b| Ok(b.with_intra_threads(cfg.intra_op_threads.max(1))?))
            .and_then(|b| Ok(b.with_inter_threads(1)?))
            .and_then(|b| Ok(b.with_intra_op_spinning(cfg.intra_op_spinning)?))
            .and_then(|b| match cfg.spin_stops_after_run {
                true => Ok(b.with_config_entry("session.force_spinning_stop", "1")?),
                false => Ok(b),
            })
            .map_err(LoadError::Runtime)?
            .commit_from_file(&cfg.model_path)
            .map_err(|source| LoadError::ModelInvalid {
                path: cfg.model_path.clone(),
                source,
            })?;
        let io = ModelIo {
            inputs: session.inputs().iter().map(spec).collect(),
            outputs: session.outputs().iter().map(spec).collect(),
        };
        let sig = signature::check(&cfg, &io).map_err(|m| LoadError::SignatureMismatch {
            path: cfg.model_path.clone(),
            adapter: format!("{:?}", cfg.adapter),
            problem: m.problem,
            expected: m.expected,
            found: io.to_string(),
        })?;
        let [w, h] = sig.input_px.map(|v| v as usize);
        let shape: Vec<i64> = if sig.input_batch_dim {
            vec![1, 3, h as i64, w as i64]
        } else {
            vec![3, h as i64, w as i64]
        };
        let input = Tensor::from_array((shape, vec![0f32; 3 * w * h].into_boxed_slice()))
            .map_err(LoadError::Runtime)?;
        tracing::info!(model = %cfg.model_path.display(), adapter = ?cfg.adapter, io = %io, "detector loaded");
        Ok(Self {
            candidates: Vec::with_capacity(cfg.max_candidates),
            detections: Vec::with_capacity(64),
            cfg,
            session,
            io,
            sig,
            input,
            pre: Preprocessor::default(),
            letterbox: None,
        })
    }

    pub fn config(&self) -> &DetectorConfig {
        &self.cfg
    }

    /// The model's inputs and outputs as declared in the file.
    pub fn model_io(&self) -> &ModelIo {
        &self.io
    }

    /// `[width, height]` of the input tensor.
    pub fn input_px(&self) -> [u32; 2] {
        self.sig.input_px
    }

    /// Changes the score threshold without reloading (evaluation sweeps it).
    pub fn set_score_threshold(&mut self, threshold: f32) {
        self.cfg.score_threshold = threshold;
    }

    fn letterbox_for(&mut self, frame: &RgbView) -> Letterbox {
        match self.letterbox {
            Some(lb) if lb.source_px == [frame.width, frame.height] => lb,
            _ => *self.letterbox.insert(Letterbox::fit(
                [frame.width, frame.height],
                self.sig.input_px,
            )),
        }
    }

    /// Runs the model on the filled input tensor and decodes into `self.candidates`.
    fn infer(&mut self) -> Result<(), DetectError> {
        let filter = Filter {
            score_threshold: self.cfg.score_threshold,
            class_id: self.cfg.drill_class_id,
        };
        let outputs = self
            .session
            .run(ort::inputs![self.sig.input_name.as_str() => &self.input])
            .map_err(DetectError::Inference)?;
        let f32_out = |i: usize| {
            let name = &self.sig.outputs[i];
            outputs[name.as_str()]
                .try_extract_tensor::<f32>()
                .map(|(s, d)| (name, s.to_vec(), d))
                .map_err(DetectError::Inference)
        };
        let bad = |name: &String, shape: Vec<i64>, problem| DetectError::OutputShape {
            name: name.clone(),
            shape,
            problem,
        };
        let out = &mut self.candidates;
        out.clear();
        match self.cfg.adapter {
            AdapterKind::Graspline => {
                let (name, shape, data) = f32_out(0)?;
                if shape.last() != Some(&6) {
                    return Err(bad(name, shape, "rows must be 6 wide"));
                }
                decode::graspline(data, &filter, out);
            }
            AdapterKind::YoloV5 | AdapterKind::YoloV8 => {
                let (name, shape, data) = f32_out(0)?;
                let c = self.sig.num_classes.expect("checked at load");
                let attr_axis = if self.cfg.adapter == AdapterKind::YoloV8 {
                    1
                } else {
                    2
                };
                let base = if attr_axis == 1 { 4 } else { 5 };
                if shape.len() != 3 || shape[attr_axis] != (base + c) as i64 {
                    return Err(bad(name, shape, "class axis changed since load"));
                }
                if attr_axis == 1 {
                    decode::yolo_v8(data, c, &filter, out);
                } else {
                    decode::yolo_v5(data, c, &filter, out);
                }
            }
            AdapterKind::TorchvisionFasterRcnn => {
                let (bname, bshape, boxes) = f32_out(0)?;
                let (_, _, scores) = f32_out(2)?;
                let (_, labels) = outputs[self.sig.outputs[1].as_str()]
                    .try_extract_tensor::<i64>()
                    .map_err(DetectError::Inference)?;
                let n = boxes.len() / 4;
                if labels.len() != n || scores.len() != n {
                    return Err(bad(
                        bname,
                        bshape,
                        "boxes, labels and scores differ in count",
                    ));
                }
                decode::faster_rcnn(boxes, labels, scores, &filter, out);
            }
        }
        Ok(())
    }
}

impl Detector for OrtDetector {
    fn detect(&mut self, frame: &RgbView) -> Result<&[Detection], DetectError> {
        frame.validate()?;
        let lb = self.letterbox_for(frame);
        let (_, tensor) = self.input.extract_tensor_mut();
        self.pre.fill(frame, &lb, tensor);
        self.infer()?;
        nms::finish(
            &mut self.candidates,
            &lb,
            self.cfg.nms_iou,
            self.cfg.max_candidates,
            &mut self.detections,
        );
        Ok(&self.detections)
    }
}

fn spec(o: &ort::value::Outlet) -> TensorSpec {
    let (element, shape) = match o.dtype() {
        ValueType::Tensor { ty, shape, .. } => (Some(*ty), shape.to_vec()),
        _ => (None, Vec::new()),
    };
    TensorSpec {
        name: o.name().to_string(),
        element,
        shape,
    }
}
