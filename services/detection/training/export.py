#!/usr/bin/env python3
"""Exports a trained checkpoint's EMA weights to ONNX with the Rust side's contract:

  input  `images`     float32 [1,3,240,320], RGB, pixel/255
  output `detections` float32 [1,1200,6]: x0,y0,x1,y1 (input-tensor pixels, image spans
         [0,320]x[0,240]), score (sigmoid applied), class id (0.0 = drill)

BatchNorm is folded into the convolutions before export. The exported graph is checked with
onnx.checker and its outputs compared with PyTorch (on random and real frames) via onnxruntime.

Usage: .venv/bin/python services/detection/training/export.py [--ckpt out/detector/run/last.pt]
                                                        [--onnx services/detection/models/drill_detector.onnx]
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import detlib as D  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def fold_bn(module: nn.Module) -> nn.Module:
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    for name, child in module.named_children():
        if isinstance(child, D.CBR):
            conv, bn, act = child[0], child[1], child[2]
            setattr(module, name, nn.Sequential(fuse_conv_bn_eval(conv, bn), act))
        else:
            fold_bn(child)
    return module


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ckpt", default=os.path.join(ROOT, "out", "detector", "run", "last.pt"))
    ap.add_argument("--onnx", default=os.path.join(ROOT, "services", "detector", "models", "drill_detector.onnx"))
    ap.add_argument("--opset", type=int, default=17)
    ap.add_argument("--data", default=os.path.join(ROOT, "out", "detector_data"))
    args = ap.parse_args()
    torch.set_num_threads(1)

    ck = torch.load(args.ckpt, map_location="cpu")
    net = D.DrillNet()
    net.load_state_dict(ck["ema"])
    net.eval()
    ref = D.ExportWrapper(net).eval()
    net2 = D.DrillNet()
    net2.load_state_dict(ck["ema"])
    folded = D.ExportWrapper(fold_bn(net2.eval())).eval()

    x = torch.rand(1, 3, D.IN_H, D.IN_W, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        a, b = ref(x), folded(x)
    print("BN folding max |diff|:", float((a - b).abs().max()))

    os.makedirs(os.path.dirname(args.onnx), exist_ok=True)
    tmp = args.onnx + ".tmp"
    torch.onnx.export(
        folded,
        (x,),
        tmp,
        input_names=["images"],
        output_names=["detections"],
        opset_version=args.opset,
        do_constant_folding=True,
        dynamo=False,
    )
    import onnx

    m = onnx.load(tmp)
    onnx.checker.check_model(m, full_check=True)
    m.doc_string = f"graspline drill detector (DrillNet, {ck.get('it')} iters); see services/detection/models/MODEL_CARD.md"
    onnx.save(m, tmp)
    os.replace(tmp, args.onnx)

    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    sess = ort.InferenceSession(args.onnx, so, providers=["CPUExecutionProvider"])
    i, o = sess.get_inputs()[0], sess.get_outputs()[0]
    print("input :", i.name, i.type, i.shape)
    print("output:", o.name, o.type, o.shape)
    assert i.name == "images" and i.shape == [1, 3, D.IN_H, D.IN_W]
    assert o.name == "detections" and o.shape == [1, D.GRID_H * D.GRID_W, 6]
    tests = [x]
    paper = os.path.join(args.data, "eval", "paper_all", "rgb")
    from PIL import Image

    for p in sorted(glob.glob(os.path.join(paper, "*.png")))[::20]:
        im = D.downscale2x(np.asarray(Image.open(p).convert("RGB")))
        tests.append(torch.from_numpy(im).permute(2, 0, 1)[None].float() / 255)
    worst_box, worst_score = 0.0, 0.0
    for t in tests:
        with torch.no_grad():
            pt = ref(t).numpy()
        on = sess.run(["detections"], {"images": t.numpy()})[0]
        worst_box = max(worst_box, float(np.abs(pt[..., :4] - on[..., :4]).max()))
        worst_score = max(worst_score, float(np.abs(pt[..., 4] - on[..., 4]).max()))
        assert np.all(on[..., 5] == 0)
    print(f"onnxruntime vs PyTorch over {len(tests)} inputs: max |box diff| {worst_box:.2e} px, max |score diff| {worst_score:.2e}")
    assert worst_box < 1e-2 and worst_score < 1e-4, "ONNX output does not match PyTorch"
    ops = sorted({n.op_type for n in m.graph.node})
    print(f"wrote {args.onnx}: {os.path.getsize(args.onnx) / 1e6:.2f} MB, opset {args.opset}, ops {ops}")


if __name__ == "__main__":
    main()
