#!/usr/bin/env python3
"""Turns a shipped float detector (ONNX, BatchNorm folded into the convolutions) back into a
training checkpoint that `train.py --init` can fine-tune, for when the checkpoint that made
the model is gone (training checkpoints live in the gitignored out/, the ONNX file in git).

Folding threw BatchNorm away, so it is rebuilt as an exact identity: for each conv + BN pair
the conv keeps the folded weight W, BN's running mean and variance are set to the mean and
variance of W*x over calibration frames (so that a training batch normalises to nearly the
same thing), and BN's scale and shift to sqrt(var + eps) and b + mean. In eval mode the
network then equals the ONNX model exactly (checked below on real frames to 1e-4); in train
mode it starts within a batch's statistics of it.

Usage: .venv/bin/python services/detection/training/onnx_to_ckpt.py \
           --onnx services/detection/models/drill_detector.onnx --data out/detector_data \
           --out out/detector/shipped/last.pt
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import onnx
import onnx.numpy_helper
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import detlib as D  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def calibration_frames(data: str, cache: str, per_dir: int) -> torch.Tensor:
    dirs = sorted(d for d in glob.glob(os.path.join(data, "train", "*")) if os.path.exists(os.path.join(d, ".done")))
    if not dirs:
        sys.exit(f"no finished training directory under {data}/train (run make_dataset.sh)")
    out = []
    for d in dirs:
        imgs, _, _ = D.build_cache(d, cache)
        idx = np.linspace(0, len(imgs) - 1, per_dir).astype(int)
        out.append(np.asarray(imgs[idx]))
    return torch.from_numpy(np.concatenate(out)).permute(0, 3, 1, 2).float() / 255.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--onnx", default=os.path.join(ROOT, "services", "detection", "models", "drill_detector.onnx"))
    ap.add_argument("--data", default=os.path.join(ROOT, "out", "detector_data"))
    ap.add_argument("--cache", default=os.path.join(ROOT, "out", "detector_cache"))
    ap.add_argument("--per-dir", type=int, default=24, help="calibration frames per training directory")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "detector", "shipped", "last.pt"))
    args = ap.parse_args()
    torch.set_num_threads(1)

    weights = {i.name: torch.from_numpy(onnx.numpy_helper.to_array(i).copy()) for i in onnx.load(args.onnx).graph.initializer}
    net = D.DrillNet().eval()
    cbrs = [(name, m) for name, m in net.named_modules() if isinstance(m, D.CBR)]
    with torch.no_grad():
        for name, m in net.named_modules():
            if isinstance(m, torch.nn.Conv2d) and m.bias is not None:  # laterals and the output conv
                m.weight.copy_(weights[f"net.{name}.weight"])
                m.bias.copy_(weights[f"net.{name}.bias"])
        for name, m in cbrs:
            m[0].weight.copy_(weights[f"net.{name}.0.weight"])
            bn = m[1]
            bn.running_mean.zero_()
            bn.running_var.fill_(1.0 - bn.eps)
            bn.weight.fill_(1.0)
            bn.bias.copy_(weights[f"net.{name}.0.bias"])
        # With unit scale and zero mean each BN is `W*x + b`, the folded model; now measure
        # W*x layer by layer (the layers before it are already exact) and re-express BN
        # around those statistics without changing what it computes.
        x = calibration_frames(args.data, args.cache, args.per_dir)
        sums = {}  # per conv: frames, sum of per-frame channel means, of mean squares

        def hook(name):
            def f(_m, _i, o):
                s = sums.setdefault(name, [0, 0.0, 0.0])
                s[0] += len(o)
                s[1] = s[1] + o.mean(dim=(2, 3)).sum(0)
                s[2] = s[2] + (o * o).mean(dim=(2, 3)).sum(0)

            return f

        hs = [m[0].register_forward_hook(hook(name)) for name, m in cbrs]
        for i in range(0, len(x), 32):
            net(x[i : i + 32])
        for h in hs:
            h.remove()
        for name, m in cbrs:
            n, s1, s2 = sums[name]
            mu = s1 / n
            var = (s2 / n - mu * mu).clamp(min=1e-6)
            bn = m[1]
            b = weights[f"net.{name}.0.bias"]
            bn.running_mean.copy_(mu)
            bn.running_var.copy_(var)
            bn.weight.copy_(torch.sqrt(var + bn.eps))
            bn.bias.copy_(b + mu)

    import onnxruntime as ort

    sess = ort.InferenceSession(args.onnx, providers=["CPUExecutionProvider"])
    probe = x[:: max(1, len(x) // 16)][:16]
    ref = np.concatenate([sess.run(None, {"images": probe[i : i + 1].numpy()})[0] for i in range(len(probe))])
    with torch.no_grad():
        got = D.ExportWrapper(net).eval()(probe).numpy()
    box_diff = float(np.abs(got[..., :4] - ref[..., :4]).max())
    score_diff = float(np.abs(got[..., 4] - ref[..., 4]).max())
    print(f"checkpoint vs ONNX on {len(probe)} training frames: max |box| diff {box_diff:.2e} px, max |score| diff {score_diff:.2e}")
    if box_diff > 1e-2 or score_diff > 1e-4:
        sys.exit("the rebuilt checkpoint does not reproduce the ONNX model")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    sd = net.state_dict()
    torch.save({"ema": sd, "net": sd, "it": 0, "args": {"from_onnx": os.path.relpath(args.onnx, ROOT)}}, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
