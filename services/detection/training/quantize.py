#!/usr/bin/env python3
"""Static INT8 quantisation of the shipped detector (issue 16): ONNX Runtime's QDQ format,
weights int8 per output channel, activations uint8 per tensor, calibrated on simulator
training frames (never on an evaluation set).

The first convolution (on the raw image), the head (the last convolution) and the box
decode after it stay float: the head's outputs are box distances and logits whose 8-bit
steps would move box edges; the first conv sees the image's full range. Everything between
(the backbone and the feature pyramid) is int8. Chosen on the development sets (household
seed 0, close-ups seed 100; `training/README.md`): with the first conv quantised too,
close-up recall fell 0.6 points below the float model's; kept float it is 0.6 above.

  .venv/bin/python services/detection/training/quantize.py \
      [--onnx services/detection/models/drill_detector.onnx] \
      [--out services/detection/models/drill_detector_int8.onnx] \
      [--data out/detector_data/train] [--frames 300] [--method minmax|percentile|entropy]
      [--quantize-first] [--quantize-head] [--reduce-range]

The calibration frames are the first `--frames` spread evenly over every training frame
directory (the same mix the model was trained on: random, household, photographs, close-ups),
decoded through detlib's cache exactly as training reads them. It prints the int8 model's
largest output difference from the float model on those frames as a sanity check; accuracy is
measured by `graspline detect-eval --model` (MODEL_CARD.md).
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import tempfile

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import onnx
import onnxruntime as ort
from onnxruntime.quantization import (
    CalibrationDataReader,
    CalibrationMethod,
    QuantFormat,
    QuantType,
    quantize_static,
)
from onnxruntime.quantization.shape_inference import quant_pre_process

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import detlib as D  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def calibration_frames(data: str, cache: str, n: int) -> np.ndarray:
    dirs = sorted(d for d in glob.glob(os.path.join(data, "*")) if os.path.isdir(os.path.join(d, "gt")))
    if not dirs:
        sys.exit(f"no frame directories under {data}: run make_dataset.sh first")
    per = max(1, n // len(dirs))
    out = []
    for d in dirs:
        imgs, _, _ = D.build_cache(d, cache)
        idx = np.linspace(0, len(imgs) - 1, per).round().astype(int)
        out.append(np.asarray(imgs[idx]))
    x = np.concatenate(out)[:n]
    return (x.transpose(0, 3, 1, 2).astype(np.float32) / 255.0)[:, None]


class Reader(CalibrationDataReader):
    def __init__(self, name: str, frames: np.ndarray):
        self.name, self.frames, self.i = name, frames, 0

    def get_next(self):
        if self.i >= len(self.frames):
            return None
        self.i += 1
        return {self.name: self.frames[self.i - 1]}

    def rewind(self):
        self.i = 0


def head_and_after(model: onnx.ModelProto) -> list[str]:
    """The last Conv and every node downstream of it (the decode)."""
    nodes = model.graph.node
    last = max(i for i, n in enumerate(nodes) if n.op_type == "Conv")
    tainted = set(nodes[last].output)
    names = [nodes[last].name]
    for n in nodes[last + 1 :]:
        if tainted.intersection(n.input):
            tainted.update(n.output)
            names.append(n.name)
    return names


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--onnx", default=os.path.join(ROOT, "services", "detection", "models", "drill_detector.onnx"))
    ap.add_argument("--out", default=os.path.join(ROOT, "services", "detection", "models", "drill_detector_int8.onnx"))
    ap.add_argument("--data", default=os.path.join(ROOT, "out", "detector_data", "train"))
    ap.add_argument("--cache", default=os.path.join(ROOT, "out", "detector_cache"))
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--method", choices=["minmax", "percentile", "entropy"], default="minmax")
    ap.add_argument("--quantize-head", action="store_true", help="quantise the head conv too")
    ap.add_argument("--quantize-first", action="store_true",
                    help="quantise the first conv (on the raw image) too; by default it stays float")
    ap.add_argument("--reduce-range", action="store_true",
                    help="7-bit weights (avoids u8s8 saturation on AVX2 without VNNI, at some accuracy)")
    args = ap.parse_args()

    frames = calibration_frames(args.data, args.cache, args.frames)
    print(f"calibrating on {len(frames)} training frames")
    with tempfile.TemporaryDirectory() as tmp:
        pre = os.path.join(tmp, "pre.onnx")
        quant_pre_process(args.onnx, pre, skip_symbolic_shape=True)
        model = onnx.load(pre)
        exclude = [] if args.quantize_head else head_and_after(model)
        if not args.quantize_first:
            exclude.append(next(n.name for n in model.graph.node if n.op_type == "Conv"))
        name = model.graph.input[0].name
        method = {
            "minmax": CalibrationMethod.MinMax,
            "percentile": CalibrationMethod.Percentile,
            "entropy": CalibrationMethod.Entropy,
        }[args.method]
        quantize_static(
            pre,
            args.out,
            Reader(name, frames),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            reduce_range=args.reduce_range,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=method,
            nodes_to_exclude=exclude,
        )
    onnx.checker.check_model(onnx.load(args.out))
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    f32 = ort.InferenceSession(args.onnx, so, providers=["CPUExecutionProvider"])
    i8 = ort.InferenceSession(args.out, so, providers=["CPUExecutionProvider"])
    worst_box, worst_score = 0.0, 0.0
    for x in frames[:: max(1, len(frames) // 50)]:
        a = f32.run(None, {name: x})[0][0]
        b = i8.run(None, {name: x})[0][0]
        top = a[:, 4] > 0.5
        if top.any():
            worst_box = max(worst_box, float(np.abs(a[top, :4] - b[top, :4]).max()))
        worst_score = max(worst_score, float(np.abs(a[:, 4] - b[:, 4]).max()))
    print(f"wrote {args.out} ({os.path.getsize(args.out) / 1e6:.2f} MB; float {os.path.getsize(args.onnx) / 1e6:.2f} MB)")
    print(f"largest difference from float on calibration frames: box edge {worst_box:.2f} px (320x240 input), score {worst_score:.3f}")


if __name__ == "__main__":
    main()
