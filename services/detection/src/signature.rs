//! Checks a model's inputs and outputs against what the configured adapter will read, once at
//! load time, so a wrong model or adapter is a clear error instead of garbage boxes (or an
//! index panic) on the first frame. Pure: works on [`TensorSpec`]s, not on a live session.

use std::fmt;

use ort::value::TensorElementType;

use crate::config::{AdapterKind, DetectorConfig};

/// One model input or output as the model declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorSpec {
    pub name: String,
    /// `None` for a non-tensor value (sequence, map).
    pub element: Option<TensorElementType>,
    /// Dimensions; `-1` where the model leaves one dynamic.
    pub shape: Vec<i64>,
}

impl fmt::Display for TensorSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let dims: Vec<String> = self
            .shape
            .iter()
            .map(|&d| if d < 0 { "?".into() } else { d.to_string() })
            .collect();
        match self.element {
            Some(e) => write!(f, "{} {}[{}]", self.name, elem_name(e), dims.join(", ")),
            None => write!(f, "{} (not a tensor)", self.name),
        }
    }
}

fn elem_name(e: TensorElementType) -> &'static str {
    match e {
        TensorElementType::Float32 => "float32",
        TensorElementType::Float16 => "float16",
        TensorElementType::Float64 => "float64",
        TensorElementType::Uint8 => "uint8",
        TensorElementType::Int32 => "int32",
        TensorElementType::Int64 => "int64",
        TensorElementType::Bool => "bool",
        _ => "other",
    }
}

/// Both sides of the model's interface, as found in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelIo {
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
}

impl fmt::Display for ModelIo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |v: &[TensorSpec]| {
            v.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        };
        write!(
            f,
            "inputs: {}; outputs: {}",
            list(&self.inputs),
            list(&self.outputs)
        )
    }
}

/// What a valid model resolves to.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    pub input_name: String,
    /// `[width, height]` of the image input.
    pub input_px: [u32; 2],
    pub input_batch_dim: bool,
    /// Output names in the adapter's order.
    pub outputs: Vec<String>,
    /// Classes in a YOLO head (from its static shape).
    pub num_classes: Option<usize>,
}

/// Why a model does not fit the adapter; `expected` and `problem` name the rule broken.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    pub problem: String,
    pub expected: String,
}

/// The signature each adapter reads, as said in error messages.
pub fn expected_signature(adapter: AdapterKind, batch: bool) -> String {
    let input = if batch {
        "float32[1, 3, H, W]"
    } else {
        "float32[3, H, W]"
    };
    let out = match adapter {
        AdapterKind::Graspline => "output `detections` float32[1, N, 6]",
        AdapterKind::YoloV5 => "one output float32[1, N, 5 + C] with N > 5 + C",
        AdapterKind::YoloV8 => "one output float32[1, 4 + C, N] with N > 4 + C",
        AdapterKind::TorchvisionFasterRcnn => {
            "outputs `boxes` float32[N, 4], `labels` int64[N], `scores` float32[N]"
        }
    };
    format!("{adapter:?}: one image input {input}; {out}")
}

/// Checks `io` against `cfg.adapter` and resolves input size and output names.
pub fn check(cfg: &DetectorConfig, io: &ModelIo) -> Result<Resolved, Mismatch> {
    let expected = expected_signature(cfg.adapter, cfg.input_batch_dim);
    let fail = |problem: String| Mismatch {
        problem,
        expected: expected.clone(),
    };
    let input = io
        .inputs
        .iter()
        .find(|t| t.name == cfg.input_name)
        .ok_or_else(|| fail(format!("no input named `{}`", cfg.input_name)))?;
    if io.inputs.len() != 1 {
        return Err(fail(format!(
            "{} inputs; the detector feeds exactly one",
            io.inputs.len()
        )));
    }
    let input_px = check_input(cfg, input).map_err(fail)?;
    let outputs = resolve_outputs(cfg, io).map_err(fail)?;
    let spec = |name: &str| {
        io.outputs
            .iter()
            .find(|t| t.name == name)
            .expect("resolved")
    };
    let num_classes = match cfg.adapter {
        AdapterKind::Graspline => {
            let t = spec(&outputs[0]);
            want(t, TensorElementType::Float32, 3).map_err(fail)?;
            batch_of_one(t).map_err(fail)?;
            if !dim_is(t.shape[2], 6) {
                return Err(fail(format!("`{}` rows are not 6 wide: {t}", t.name)));
            }
            None
        }
        AdapterKind::YoloV5 | AdapterKind::YoloV8 => {
            let v8 = cfg.adapter == AdapterKind::YoloV8;
            let t = spec(&outputs[0]);
            want(t, TensorElementType::Float32, 3).map_err(fail)?;
            batch_of_one(t).map_err(fail)?;
            // v5: [1, N, 5 + C]; v8: [1, 4 + C, N]. The attribute axis must be static to know C.
            let (attr, anchors, base) = if v8 {
                (t.shape[1], t.shape[2], 4)
            } else {
                (t.shape[2], t.shape[1], 5)
            };
            if attr <= base {
                return Err(fail(format!(
                    "`{}` has no static class axis of {base} + C values: {t}",
                    t.name
                )));
            }
            // A head has far more anchors than attributes; the reverse means the other layout.
            if anchors >= 0 && anchors <= attr {
                return Err(fail(format!(
                    "`{}` looks transposed ({t}): is it the {} layout?",
                    t.name,
                    if v8 { "YOLOv5" } else { "YOLOv8" }
                )));
            }
            Some((attr - base) as usize)
        }
        AdapterKind::TorchvisionFasterRcnn => {
            let (b, l, s) = (spec(&outputs[0]), spec(&outputs[1]), spec(&outputs[2]));
            want(b, TensorElementType::Float32, 2).map_err(fail)?;
            want(l, TensorElementType::Int64, 1).map_err(fail)?;
            want(s, TensorElementType::Float32, 1).map_err(fail)?;
            if !dim_is(b.shape[1], 4) {
                return Err(fail(format!("`{}` rows are not 4 wide: {b}", b.name)));
            }
            None
        }
    };
    if let (Some(c), Some(n)) = (cfg.drill_class_id, num_classes)
        && c as usize >= n
    {
        return Err(fail(format!(
            "drill_class_id {c} but the model has {n} classes"
        )));
    }
    Ok(Resolved {
        input_name: input.name.clone(),
        input_px,
        input_batch_dim: cfg.input_batch_dim,
        outputs,
        num_classes,
    })
}

fn dim_is(d: i64, v: i64) -> bool {
    d < 0 || d == v
}

fn want(t: &TensorSpec, e: TensorElementType, rank: usize) -> Result<(), String> {
    if t.element != Some(e) || t.shape.len() != rank {
        return Err(format!(
            "`{}` should be {}[rank {rank}], is {t}",
            t.name,
            elem_name(e)
        ));
    }
    Ok(())
}

fn batch_of_one(t: &TensorSpec) -> Result<(), String> {
    if dim_is(t.shape[0], 1) {
        Ok(())
    } else {
        Err(format!(
            "`{}` has batch {} (expected 1): {t}",
            t.name, t.shape[0]
        ))
    }
}

fn check_input(cfg: &DetectorConfig, t: &TensorSpec) -> Result<[u32; 2], String> {
    let rank = if cfg.input_batch_dim { 4 } else { 3 };
    want(t, TensorElementType::Float32, rank)?;
    if cfg.input_batch_dim {
        batch_of_one(t)?;
    }
    let [c, h, w] = [t.shape[rank - 3], t.shape[rank - 2], t.shape[rank - 1]];
    if !dim_is(c, 3) {
        return Err(format!("`{}` is not 3-channel (NCHW RGB): {t}", t.name));
    }
    let from_model = (h > 0 && w > 0).then_some([w as u32, h as u32]);
    match (cfg.input_size_px, from_model) {
        (Some(cfg_px), Some(m)) if cfg_px != m => Err(format!(
            "input_size_px {cfg_px:?} but the model's input is fixed at {m:?} (w, h): {t}"
        )),
        (Some(px), _) | (None, Some(px)) if px[0] > 0 && px[1] > 0 => Ok(px),
        (Some(px), _) => Err(format!("input_size_px {px:?} is empty")),
        (None, _) => Err(format!(
            "`{}` has a dynamic size ({t}): set input_size_px",
            t.name
        )),
    }
}

fn resolve_outputs(cfg: &DetectorConfig, io: &ModelIo) -> Result<Vec<String>, String> {
    let names: Vec<String> = if !cfg.output_names.is_empty() {
        cfg.output_names.clone()
    } else if let Some(d) = cfg.adapter.default_output_names() {
        d.iter().map(|s| s.to_string()).collect()
    } else if io.outputs.len() == 1 {
        vec![io.outputs[0].name.clone()]
    } else {
        return Err(format!(
            "{} outputs and no output_names to pick one",
            io.outputs.len()
        ));
    };
    let want_n = match cfg.adapter {
        AdapterKind::TorchvisionFasterRcnn => 3,
        _ => 1,
    };
    if names.len() != want_n {
        return Err(format!(
            "output_names has {} names, the adapter reads {want_n}",
            names.len()
        ));
    }
    for n in &names {
        if !io.outputs.iter().any(|t| &t.name == n) {
            return Err(format!("no output named `{n}`"));
        }
    }
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(name: &str, e: TensorElementType, shape: &[i64]) -> TensorSpec {
        TensorSpec {
            name: name.into(),
            element: Some(e),
            shape: shape.to_vec(),
        }
    }
    use TensorElementType::{Float32 as F, Int64 as I};

    fn graspline_io() -> ModelIo {
        ModelIo {
            inputs: vec![t("images", F, &[1, 3, 240, 320])],
            outputs: vec![t("detections", F, &[1, -1, 6])],
        }
    }

    fn cfg(adapter: AdapterKind) -> DetectorConfig {
        DetectorConfig::new("m.onnx", adapter)
    }

    #[test]
    fn graspline_contract_resolves_size_from_the_model() {
        let r = check(&cfg(AdapterKind::Graspline), &graspline_io()).unwrap();
        assert_eq!(r.input_px, [320, 240]);
        assert_eq!(r.outputs, ["detections"]);
    }

    #[test]
    fn graspline_rejects_a_yolo_v8_head() {
        let io = ModelIo {
            inputs: vec![t("images", F, &[1, 3, 640, 640])],
            outputs: vec![t("output0", F, &[1, 84, 8400])],
        };
        let e = check(&cfg(AdapterKind::Graspline), &io).unwrap_err();
        assert!(e.problem.contains("no output named `detections`"), "{e:?}");
        let r = check(&cfg(AdapterKind::YoloV8), &io).unwrap();
        assert_eq!(r.num_classes, Some(80));
        let e = check(&cfg(AdapterKind::YoloV5), &io).unwrap_err();
        assert!(e.problem.contains("YOLOv8 layout"), "{e:?}");
    }

    #[test]
    fn input_problems_are_named() {
        let mut io = graspline_io();
        io.inputs[0].shape = vec![1, 3, -1, -1];
        let e = check(&cfg(AdapterKind::Graspline), &io).unwrap_err();
        assert!(e.problem.contains("set input_size_px"), "{e:?}");
        let mut c = cfg(AdapterKind::Graspline);
        c.input_size_px = Some([320, 240]);
        assert_eq!(check(&c, &io).unwrap().input_px, [320, 240]);

        let mut io = graspline_io();
        io.inputs[0].element = Some(TensorElementType::Uint8);
        let e = check(&cfg(AdapterKind::Graspline), &io).unwrap_err();
        assert!(e.problem.contains("should be float32"), "{e:?}");

        let mut c = cfg(AdapterKind::Graspline);
        c.input_size_px = Some([640, 480]);
        let e = check(&c, &graspline_io()).unwrap_err();
        assert!(e.problem.contains("fixed at [320, 240]"), "{e:?}");
    }

    #[test]
    fn faster_rcnn_without_batch_dim() {
        let io = ModelIo {
            inputs: vec![t("images", F, &[3, -1, -1])],
            outputs: vec![
                t("boxes", F, &[-1, 4]),
                t("labels", I, &[-1]),
                t("scores", F, &[-1]),
            ],
        };
        let mut c = cfg(AdapterKind::TorchvisionFasterRcnn);
        c.input_batch_dim = false;
        c.input_size_px = Some([640, 480]);
        let r = check(&c, &io).unwrap();
        assert_eq!(r.outputs, ["boxes", "labels", "scores"]);
        // The same model read as batched is a mismatch.
        c.input_batch_dim = true;
        assert!(check(&c, &io).is_err());
    }

    #[test]
    fn class_id_must_exist_in_a_yolo_head() {
        let io = ModelIo {
            inputs: vec![t("images", F, &[1, 3, 640, 640])],
            outputs: vec![t("output0", F, &[1, 25200, 7])],
        };
        let mut c = cfg(AdapterKind::YoloV5);
        assert_eq!(check(&c, &io).unwrap().num_classes, Some(2));
        c.drill_class_id = Some(2);
        assert!(check(&c, &io).unwrap_err().problem.contains("2 classes"));
    }
}
