#!/usr/bin/env python3
"""Trains the drill detector (DrillNet, see detlib.py) from scratch on simulator renders.

Reproducible: fixed seeds (--seed), single-threaded CPU, deterministic batch sampling and
augmentation. Checkpoints and a JSON-lines log go to --out (default <repo>/out/detector/run).

Hyper-parameters (defaults = the shipped model):
  --iters 5000 --batch 32       iterations x batch size (160k samples, ~5.9 epochs of 27k)
  --lr 3e-3 --wd 1e-4           AdamW; linear warm-up 300 iters then cosine to lr*0.02
  --ema 0.998                   weight EMA (the EMA weights are evaluated / exported)
  --aug 1.0                     augmentation strength (zoom 1/1.3..1.3, shift +-12 %, h-flip,
                                brightness/contrast +-35 %, saturation +-50 %, hue rotation
                                (30 % of images, any angle), channel gain
                                +-10 %, 25 % 3x3 blur, gaussian noise sigma <= 0.03)
  loss: BCE(cls, centre-sampled positives, radius 1.5 cells) / num_pos
        + 2 * centre-ness weighted GIoU + 0.05 * L1 (in cells)
Stage 2 (shipped model): a short hard-negative fine-tune from stage 1's EMA weights:
  --init out/detector/run/last.pt --iters 400 --lr 3e-4 --warmup 20 --empty-frac 0.3
Usage:
  .venv/bin/python services/detection/training/train.py [--iters N] [--out DIR]
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import detlib as D  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))


def load_sets(dirs, cache):
    imgs, boxes, names = [], [], []
    for d in dirs:
        t = time.time()
        i, b, n = D.build_cache(d, cache)
        imgs.append(i)
        boxes.append(b)
        names.extend(n)
        print(f"[{D.now()}] cache {os.path.basename(d)}: {len(n)} frames ({time.time() - t:.1f}s)", flush=True)
    return imgs, np.concatenate(boxes), names


def gather(imgs, idx):
    """idx: global indices into the concatenation of the memmaps."""
    sizes = np.cumsum([0] + [len(a) for a in imgs])
    out = np.empty((len(idx), D.IN_H, D.IN_W, 3), np.uint8)
    for k, g in enumerate(idx):
        j = np.searchsorted(sizes, g, side="right") - 1
        out[k] = imgs[j][g - sizes[j]]
    return out


def evaluate(wrapper, sets):
    res = {}
    for name, (imgs, boxes, names) in sets.items():
        dets = D.predict(wrapper, imgs)
        s = D.summarise(D.score_frames(dets, boxes, names))
        s.pop("per_drill", None)
        res[name] = {k: round(v, 4) if isinstance(v, float) else v for k, v in s.items()}
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(ROOT, "out", "detector_data"))
    ap.add_argument("--cache", default=os.path.join(ROOT, "out", "detector_cache"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "detector", "run"))
    ap.add_argument("--iters", type=int, default=5000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--wd", type=float, default=1e-4)
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--ema", type=float, default=0.998)
    ap.add_argument("--aug", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-every", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--init", default=None, help="optional checkpoint to start from (fine-tuning)")
    ap.add_argument("--empty-frac", type=float, default=0.0, help="fraction of each batch drawn from drill-free frames (hard-negative fine-tuning)")
    ap.add_argument("--focus", default=None, help="with --focus-frac: train directories whose name contains this (or one of these, comma-separated): fine-tuning on a new kind of frame")
    ap.add_argument("--exclude", default=None, help="train directories whose name contains this (or one of these, comma-separated) are left out")
    ap.add_argument("--centre-frac", type=float, default=0.0, help="positives also within this share of the box's width / height of its centre (see detlib.build_targets)")
    ap.add_argument("--focus-frac", type=float, default=0.0, help="fraction of each batch drawn from the --focus directories, the rest from all")
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    os.makedirs(args.out, exist_ok=True)

    train_dirs = sorted(glob.glob(os.path.join(args.data, "train", "*")))
    train_dirs = [d for d in train_dirs if os.path.exists(os.path.join(d, ".done"))]
    if args.exclude:
        train_dirs = [d for d in train_dirs if not any(x in os.path.basename(d) for x in args.exclude.split(","))]
    imgs, boxes, names = load_sets(train_dirs, args.cache)
    n = len(names)
    print(f"[{D.now()}] train frames: {n}, with drill: {int((~np.isnan(boxes[:, 0])).sum())}", flush=True)

    val = {}
    for v in ("random_s7", "empty_s3001"):  # make_dataset.sh may still be rendering them
        while not os.path.exists(os.path.join(args.data, "val", v, ".done")):
            time.sleep(5)
    vi, vb, vn = D.build_cache(os.path.join(args.data, "val", "random_s7"), args.cache)
    val["val_random"] = (vi, vb, vn)
    ei, eb, en = D.build_cache(os.path.join(args.data, "val", "empty_s3001"), args.cache)
    keep = [k for k, x in enumerate(en) if x is None][:250]
    val["val_empty"] = (np.asarray(ei[keep]), eb[keep], [None] * len(keep))

    net = D.DrillNet()
    if args.init:
        net.load_state_dict(torch.load(args.init, map_location="cpu")["ema"])
    ema = D.DrillNet()
    ema.load_state_dict(net.state_dict())
    for p in ema.parameters():
        p.requires_grad_(False)
    centres = D.cell_centres()
    decay_p, no_decay = [], []
    for m in net.modules():
        for name_, p in m.named_parameters(recurse=False):
            (decay_p if (name_ == "weight" and p.ndim == 4) else no_decay).append(p)
    opt = torch.optim.AdamW([{"params": decay_p, "weight_decay": args.wd}, {"params": no_decay, "weight_decay": 0.0}], lr=args.lr)
    gen = torch.Generator().manual_seed(args.seed + 1)
    rng = np.random.default_rng(args.seed + 2)

    def lr_at(it):
        if it < args.warmup:
            return args.lr * (it + 1) / args.warmup
        p = (it - args.warmup) / max(1, args.iters - args.warmup)
        return args.lr * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * p)))

    log = open(os.path.join(args.out, "log.jsonl"), "a")
    json.dump({"args": vars(args), "train_dirs": [os.path.relpath(d, args.data) for d in train_dirs], "frames": n}, log)
    log.write("\n")
    t0 = time.time()
    empty_idx = np.flatnonzero(np.isnan(boxes[:, 0]))
    sizes = np.cumsum([0] + [len(a) for a in imgs])
    focus_idx = np.concatenate([np.arange(sizes[j], sizes[j + 1]) for j, d in enumerate(train_dirs) if args.focus and any(f in os.path.basename(d) for f in args.focus.split(","))] or [np.zeros(0, np.int64)])
    if args.focus_frac > 0 and len(focus_idx) == 0:
        sys.exit(f"--focus {args.focus!r} matches no train directory")
    if args.focus_frac > 0:
        print(f"[{D.now()}] focus: {len(focus_idx)} frames from directories matching {args.focus!r}, {args.focus_frac:.0%} of each batch", flush=True)
    order = rng.permutation(n)
    pos = 0
    run = {}
    for it in range(args.iters):
        if pos + args.batch > n:
            order, pos = rng.permutation(n), 0
        k_empty = int(round(args.batch * args.empty_frac))
        k_focus = int(round(args.batch * args.focus_frac))
        idx = order[pos : pos + args.batch - k_empty - k_focus]
        pos += args.batch - k_empty - k_focus
        if k_empty:
            idx = np.concatenate([idx, rng.choice(empty_idx, k_empty, replace=False)])
        if k_focus:
            idx = np.concatenate([idx, rng.choice(focus_idx, k_focus, replace=False)])
        idx = np.sort(idx)
        x = torch.from_numpy(gather(imgs, idx)).permute(0, 3, 1, 2).float() / 255.0
        gt = torch.from_numpy(boxes[idx].copy())
        net.train()
        if args.aug > 0:
            x, gt = D.augment(x, gt, gen, args.aug)
        for g in opt.param_groups:
            g["lr"] = lr_at(it)
        loss, st = D.detection_loss(net(x), gt, centres, centre_frac=args.centre_frac)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        with torch.no_grad():
            d = min(args.ema, (1 + it) / (10 + it))
            for pe, pn in zip(ema.parameters(), net.parameters()):
                pe.mul_(d).add_(pn.detach(), alpha=1 - d)
            for be, bn in zip(ema.buffers(), net.buffers()):
                be.copy_(bn)
        for k, v in st.items():
            run[k] = run.get(k, v) * 0.98 + v * 0.02
        if (it + 1) % 50 == 0:
            el = time.time() - t0
            print(f"[{D.now()}] it {it + 1}/{args.iters} lr {lr_at(it):.2e} " + " ".join(f"{k} {v:.3f}" for k, v in run.items()) + f" | {el / 60:.1f} min, {(it + 1) * args.batch / el:.1f} img/s", flush=True)
        if (it + 1) % args.eval_every == 0 or it + 1 == args.iters:
            w = D.ExportWrapper(ema)
            r = evaluate(w, val)
            rec = {"it": it + 1, "min": round((time.time() - t0) / 60, 2), "loss": {k: round(v, 4) for k, v in run.items()}, **r}
            print(f"[{D.now()}] EVAL {json.dumps(rec)}", flush=True)
            json.dump(rec, log)
            log.write("\n")
            log.flush()
            torch.save({"ema": ema.state_dict(), "net": net.state_dict(), "it": it + 1, "args": vars(args), "train_minutes": (time.time() - t0) / 60}, os.path.join(args.out, "last.pt"))
    print(f"[{D.now()}] done in {(time.time() - t0) / 60:.1f} min -> {args.out}/last.pt", flush=True)


if __name__ == "__main__":
    main()
