"""Box IoU and greedy NMS on numpy arrays: shared by training (detlib) and by the
evaluation script, which must not import torch (it times ONNX Runtime alone)."""

from __future__ import annotations

import numpy as np


def iou(a, b):
    """IoU of xyxy boxes, broadcast over the leading axes."""
    ix0, iy0 = np.maximum(a[..., 0], b[..., 0]), np.maximum(a[..., 1], b[..., 1])
    ix1, iy1 = np.minimum(a[..., 2], b[..., 2]), np.minimum(a[..., 3], b[..., 3])
    inter = np.clip(ix1 - ix0, 0, None) * np.clip(iy1 - iy0, 0, None)
    aa = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
    ab = (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    return inter / np.maximum(aa + ab - inter, 1e-9)


def nms(dets, conf=0.8, iou_thr=0.5):
    """dets [N,6] -> kept rows (score > conf), greedy NMS, best first."""
    d = dets[dets[:, 4] > conf]
    d = d[np.argsort(-d[:, 4], kind="stable")]
    keep = []
    while len(d):
        keep.append(d[0])
        if len(d) == 1:
            break
        d = d[1:][iou(d[1:, :4], d[0, :4]) < iou_thr]
    return np.stack(keep) if keep else np.zeros((0, 6), np.float32)
