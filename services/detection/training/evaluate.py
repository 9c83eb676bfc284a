#!/usr/bin/env python3
"""Evaluates the exported ONNX detector with onnxruntime on simulator frame directories, the
way the Rust `graspline detect-eval` is meant to: letterbox (640x480 -> exact 2x2 average),
pixel/255, run, keep score > --conf (0.8), greedy NMS (IoU 0.5), map boxes back to source
pixels (x_src = (u - pad_x) / s - 0.5), match against gt bbox_xyxy.

Per set it reports: recall at IoU >= 0.5, mean IoU (best kept detection per drill frame, 0 if
none), mean IoU over detected frames, per-drill hits, false positives per frame (kept
detections not matching the GT; on drill-free frames every kept detection). It also measures
the median latency of the whole detect step (pre-process + inference + NMS) for one 640x480
frame at --threads (2) intra-op threads.

Usage:
  .venv/bin/python services/detection/training/evaluate.py \
      --set paper=out/detector_data/eval/paper_all \
      --set random=out/detector_data/eval/random_s0 \
      --set empty=out/detector_data/eval/empty_s4001:empty200 \
      [--onnx services/detection/models/drill_detector.onnx] [--json out/detector/eval.json]
A set spec DIR:empty200 keeps only the first 200 drill-free frames of DIR.
With no --set, the three sets above are used.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from boxes import iou, nms  # noqa: E402 (after the path insert)

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
IN_W, IN_H = 320, 240


def preprocess(rgb: np.ndarray):
    """uint8 HxWx3 -> (float32 [1,3,240,320], scale, pad_x, pad_y)."""
    h, w = rgb.shape[:2]
    if (w, h) == (2 * IN_W, 2 * IN_H):
        from PIL import Image

        # exact 2x2 box average (PIL's C reduce), HWC uint8 -> CHW float32 / 255
        small = np.asarray(Image.fromarray(rgb).reduce(2))
        x = np.empty((1, 3, IN_H, IN_W), np.float32)
        np.multiply(small.transpose(2, 0, 1), np.float32(1.0 / 255.0), out=x[0])
        return x, 0.5, 0, 0
    import detlib as D

    im, s, px, py = D.letterbox_np(rgb)
    return np.ascontiguousarray((im.astype(np.float32) / 255).transpose(2, 0, 1))[None], s, px, py


def postprocess(det, s, px, py, conf=0.8, nms_iou=0.5):
    k = nms(det[0], conf, nms_iou).copy()
    k[:, [0, 2]] = (k[:, [0, 2]] - px) / s - 0.5
    k[:, [1, 3]] = (k[:, [1, 3]] - py) / s - 0.5
    return k


def load_set(spec):
    d, _, mode = spec.partition(":")
    frames = []
    for g in sorted(glob.glob(os.path.join(d, "gt", "*.json"))):
        with open(g) as f:
            j = json.load(f)
        has = "bbox_xyxy" in j and "drill" in j
        frames.append((os.path.join(d, "rgb", os.path.basename(g)[:-5] + ".png"), j.get("drill") if has else None, np.asarray(j["bbox_xyxy"], np.float32) if has else None))
    if mode.startswith("empty"):
        n = int(mode[5:] or 200)
        frames = [f for f in frames if f[1] is None][:n]
        if len(frames) < n:
            print(f"warning: only {len(frames)} drill-free frames in {d}", file=sys.stderr)
    return frames


def run_set(sess, frames, conf, iou_thr=0.5):
    from PIL import Image

    pos, neg = [], []
    for path, drill, box in frames:
        x, s, px, py = preprocess(np.asarray(Image.open(path).convert("RGB")))
        det = sess.run(["detections"], {"images": x})[0]
        k = postprocess(det, s, px, py, conf)
        if drill is None:
            neg.append(len(k))
            continue
        ious = iou(k[:, :4], box[None]) if len(k) else np.zeros(0)
        best = float(ious.max()) if len(ious) else 0.0
        pos.append(dict(drill=drill, iou=best, hit=best >= iou_thr, fp=int((ious < iou_thr).sum()), top=float(det[0, :, 4].max()), path=path))
    out = {}
    if pos:
        out["frames"] = len(pos)
        out["detected"] = int(sum(p["hit"] for p in pos))
        out["recall"] = round(float(np.mean([p["hit"] for p in pos])), 4)
        out["mean_iou"] = round(float(np.mean([p["iou"] for p in pos])), 4)
        out["mean_iou_detected"] = round(float(np.mean([p["iou"] for p in pos if p["hit"]] or [0])), 4)
        out["fp_per_frame"] = round(float(np.mean([p["fp"] for p in pos])), 4)
        by = {}
        for p in pos:
            by.setdefault(p["drill"], []).append(p)
        out["per_drill"] = {k: {"detected": int(sum(q["hit"] for q in v)), "frames": len(v), "mean_iou": round(float(np.mean([q["iou"] for q in v])), 4)} for k, v in sorted(by.items())}
        out["misses"] = [{"path": os.path.relpath(p["path"], ROOT), "iou": round(p["iou"], 3), "top_score": round(p["top"], 3)} for p in pos if not p["hit"]][:20]
    if neg:
        out["empty_frames"] = len(neg)
        out["empty_fp_per_frame"] = round(float(np.mean(neg)), 4)
        out["empty_frames_with_fp"] = int(sum(n > 0 for n in neg))
    return out


def speed(onnx_path, frame_path, threads, runs=500):
    import onnxruntime as ort
    from PIL import Image

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    sess = ort.InferenceSession(onnx_path, so, providers=["CPUExecutionProvider"])
    rgb = np.asarray(Image.open(frame_path).convert("RGB"))
    ts, ti = [], []
    for i in range(runs + 50):
        t0 = time.perf_counter()
        x, s, px, py = preprocess(rgb)
        t1 = time.perf_counter()
        det = sess.run(["detections"], {"images": x})[0]
        t2 = time.perf_counter()
        postprocess(det, s, px, py)
        t3 = time.perf_counter()
        if i >= 50:
            ts.append(t3 - t0)
            ti.append(t2 - t1)
    return {"threads": threads, "runs": runs, "median_ms_total": round(1e3 * float(np.median(ts)), 3), "median_ms_inference": round(1e3 * float(np.median(ti)), 3), "p90_ms_total": round(1e3 * float(np.percentile(ts, 90)), 3)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--onnx", default=os.path.join(ROOT, "services", "detector", "models", "drill_detector.onnx"))
    ap.add_argument("--set", action="append", default=[], help="NAME=DIR[:emptyN]")
    ap.add_argument("--conf", type=float, default=0.8)
    ap.add_argument("--threads", type=int, default=2, help="intra-op threads for the speed check")
    ap.add_argument("--eval-threads", type=int, default=1, help="intra-op threads for the accuracy runs")
    ap.add_argument("--no-speed", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    data = os.path.join(ROOT, "out", "detector_data", "eval")
    sets = args.set or [f"paper={data}/paper_all", f"random={data}/random_s0", f"empty={data}/empty_s4001:empty200"]

    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = args.eval_threads
    sess = ort.InferenceSession(args.onnx, so, providers=["CPUExecutionProvider"])
    res = {"onnx": os.path.relpath(args.onnx, ROOT), "size_bytes": os.path.getsize(args.onnx), "conf": args.conf, "nms_iou": 0.5, "match_iou": 0.5}
    first_frame = None
    for spec in sets:
        name, _, rest = spec.partition("=")
        frames = load_set(rest)
        first_frame = first_frame or (frames[0][0] if frames else None)
        t = time.time()
        res[name] = run_set(sess, frames, args.conf)
        r = {k: v for k, v in res[name].items() if k != "misses"}
        print(f"{name}: {json.dumps(r)}  ({time.time() - t:.0f}s)", flush=True)
        for m in res[name].get("misses", [])[:5]:
            print("   miss:", m)
    if not args.no_speed and first_frame:
        res["speed"] = speed(args.onnx, first_frame, args.threads)
        print("speed:", json.dumps(res["speed"]))
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
