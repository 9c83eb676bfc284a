"""Shared code for the drill detector: frame-dir cache, model, targets, loss, decode, metrics.

Coordinate conventions
----------------------
* Simulator ground truth (gt/*.json "bbox_xyxy") is in source pixels with pixel centres at
  integers, so the image spans [-0.5, 639.5] and box edges sit at k - 0.5.
* The network input tensor is the 640x480 frame averaged 2x2 down to 320x240. Its output boxes
  use the tensor's pixel-edge convention: the image spans [0, 320] x [0, 240] and tensor pixel
  j covers [j, j+1]. Hence   u = (x_src + 0.5) * s   and   x_src = u / s - 0.5   (s = 0.5).
"""

from __future__ import annotations

import glob
import json
import math
import os
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from boxes import iou as iou_np, nms

IN_W, IN_H = 320, 240
STRIDE = 8
GRID_W, GRID_H = IN_W // STRIDE, IN_H // STRIDE  # 40 x 30 = 1200 cells
PAD_VALUE = 114.0 / 255.0
SRC_TO_IN = 0.5  # 640x480 -> 320x240


# --------------------------------------------------------------------------- data cache
def downscale2x(rgb: np.ndarray) -> np.ndarray:
    """640x480x3 uint8 -> 320x240x3 uint8 by 2x2 box averaging (round half up)."""
    a = rgb.astype(np.uint16)
    s = a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2]
    return ((s + 2) // 4).astype(np.uint8)


def load_frame_dir(frame_dir: str):
    """Returns (list of rgb png paths, boxes float32 [n,4] in tensor coords, has_drill bool [n],
    drill names list). Frames without drill keys get a NaN box."""
    from PIL import Image  # noqa: F401  (import check only)

    gts = sorted(glob.glob(os.path.join(frame_dir, "gt", "*.json")))
    paths, boxes, names = [], [], []
    for g in gts:
        stem = os.path.splitext(os.path.basename(g))[0]
        with open(g) as f:
            d = json.load(f)
        paths.append(os.path.join(frame_dir, "rgb", stem + ".png"))
        if "bbox_xyxy" in d and "drill" in d:
            b = np.asarray(d["bbox_xyxy"], np.float32)
            boxes.append((b + 0.5) * SRC_TO_IN)
            names.append(d["drill"])
        else:
            boxes.append(np.full(4, np.nan, np.float32))
            names.append(None)
    return paths, np.stack(boxes) if boxes else np.zeros((0, 4), np.float32), names


def build_cache(frame_dir: str, cache_dir: str):
    """Decodes a frame dir once into cache_dir/<name>.{u8,npz}: uint8 [n,240,320,3] memmap +
    boxes/names. Returns (images memmap, boxes, names)."""
    from PIL import Image

    os.makedirs(cache_dir, exist_ok=True)
    name = os.path.relpath(os.path.abspath(frame_dir), os.path.dirname(os.path.dirname(os.path.abspath(frame_dir)))).replace(os.sep, "__")
    img_path = os.path.join(cache_dir, name + ".u8")
    meta_path = os.path.join(cache_dir, name + ".npz")
    if not os.path.exists(meta_path):
        paths, boxes, names = load_frame_dir(frame_dir)
        mm = np.lib.format.open_memmap(img_path + ".tmp", mode="w+", dtype=np.uint8, shape=(len(paths), IN_H, IN_W, 3))
        for i, p in enumerate(paths):
            im = np.asarray(Image.open(p).convert("RGB"))
            if im.shape[:2] == (IN_H * 2, IN_W * 2):
                mm[i] = downscale2x(im)
            else:
                mm[i] = letterbox_np(im)[0]
        mm.flush()
        del mm
        os.replace(img_path + ".tmp", img_path)
        np.savez(meta_path, boxes=boxes, names=np.array([n or "" for n in names]))
    meta = np.load(meta_path)
    imgs = np.load(img_path, mmap_mode="r")
    names = [n if n else None for n in meta["names"].tolist()]
    return imgs, meta["boxes"], names


def letterbox_np(im: np.ndarray):
    """Generic letterbox to 320x240 (keep aspect, pad 114). Returns (uint8 img, scale, padx, pady)."""
    from PIL import Image

    h, w = im.shape[:2]
    s = min(IN_W / w, IN_H / h)
    nw, nh = int(round(w * s)), int(round(h * s))
    r = np.asarray(Image.fromarray(im).resize((nw, nh), Image.BILINEAR))
    out = np.full((IN_H, IN_W, 3), 114, np.uint8)
    px, py = (IN_W - nw) // 2, (IN_H - nh) // 2
    out[py : py + nh, px : px + nw] = r
    return out, s, px, py


# --------------------------------------------------------------------------- model
class CBR(nn.Sequential):
    def __init__(self, cin, cout, k=3, s=1):
        super().__init__(
            nn.Conv2d(cin, cout, k, s, k // 2, bias=False),
            nn.BatchNorm2d(cout),
            nn.ReLU(inplace=True),
        )


class DrillNet(nn.Module):
    """Small anchor-free (FCOS-style) single-class detector, output stride 8 (40x30 cells),
    with a tiny top-down path from strides 16 and 32 for receptive field."""

    def __init__(self, w=(16, 32, 48, 96, 128), head=48):
        super().__init__()
        c1, c2, c3, c4, c5 = w
        self.stem = nn.Sequential(CBR(3, c1, s=2), CBR(c1, c2, s=2))  # /4
        self.s8 = nn.Sequential(CBR(c2, c3, s=2), CBR(c3, c3))  # /8
        self.s16 = nn.Sequential(CBR(c3, c4, s=2), CBR(c4, c4))  # /16
        self.s32 = nn.Sequential(CBR(c4, c5, s=2), CBR(c5, c5))  # /32
        self.lat32 = nn.Conv2d(c5, c4, 1)
        self.lat16 = nn.Conv2d(c4, head, 1)
        self.lat8 = nn.Conv2d(c3, head, 1)
        self.head = nn.Sequential(CBR(head, head), CBR(head, head))
        self.out = nn.Conv2d(head, 5, 1)  # cls logit, l, t, r, b
        nn.init.normal_(self.out.weight, std=0.01)
        nn.init.constant_(self.out.bias, 0.0)
        with torch.no_grad():
            self.out.bias[0] = -4.6  # prior p = 0.01

    def forward(self, x):
        x = self.stem(x)
        f8 = self.s8(x)
        f16 = self.s16(f8)
        f32 = self.s32(f16)
        p16 = f16 + F.interpolate(self.lat32(f32), size=f16.shape[-2:], mode="nearest")
        p8 = self.lat8(f8) + F.interpolate(self.lat16(p16), size=f8.shape[-2:], mode="nearest")
        return self.out(self.head(F.relu(p8)))  # [B,5,30,40]


def cell_centres(device=None):
    ys, xs = torch.meshgrid(torch.arange(GRID_H, dtype=torch.float32), torch.arange(GRID_W, dtype=torch.float32), indexing="ij")
    return torch.stack([(xs + 0.5) * STRIDE, (ys + 0.5) * STRIDE], -1).reshape(-1, 2).to(device)  # [1200,2]


def decode(raw, centres):
    """raw [B,5,H,W] -> boxes [B,HW,4] (tensor coords, clipped), logits [B,HW]."""
    b = raw.shape[0]
    r = raw.flatten(2).transpose(1, 2)  # [B,HW,5]
    d = F.softplus(r[..., 1:5]) * STRIDE
    x0 = centres[:, 0] - d[..., 0]
    y0 = centres[:, 1] - d[..., 1]
    x1 = centres[:, 0] + d[..., 2]
    y1 = centres[:, 1] + d[..., 3]
    boxes = torch.stack([x0.clamp(0, IN_W), y0.clamp(0, IN_H), x1.clamp(0, IN_W), y1.clamp(0, IN_H)], -1)
    return boxes, r[..., 0]


class ExportWrapper(nn.Module):
    """images [1,3,240,320] in 0..1 -> detections [1,1200,6] = x0,y0,x1,y1,score,class(0)."""

    def __init__(self, net):
        super().__init__()
        self.net = net
        self.register_buffer("centres", cell_centres())

    def forward(self, images):
        boxes, logits = decode(self.net(images), self.centres)
        score = torch.sigmoid(logits).unsqueeze(-1)
        return torch.cat([boxes, score, torch.zeros_like(score)], -1)


def count_macs(net, shape=(1, 3, IN_H, IN_W)):
    macs = []

    def hook(m, i, o):
        k = m.kernel_size[0] * m.kernel_size[1] * (m.in_channels // m.groups)
        macs.append(o.numel() * k)

    hs = [m.register_forward_hook(hook) for m in net.modules() if isinstance(m, nn.Conv2d)]
    with torch.no_grad():
        net.eval()(torch.zeros(shape))
    for h in hs:
        h.remove()
    return int(sum(macs))


# --------------------------------------------------------------------------- targets / loss
def build_targets(gt, centres, radius=1.5, centre_frac=0.0):
    """gt [B,4] (NaN row = no drill). Returns pos mask [B,HW] bool, gt per cell [B,HW,4],
    centre-ness weight [B,HW].

    Positives are the cells within `radius` cells of the box centre, or within
    `centre_frac` of the box's width / height of it where that is more: with one output
    level, a fixed radius leaves a drill 150 px across only the few cells at its centre as
    positives and every other cell on it a negative, and the network learns to score large
    drills low (FCOS avoids this by sending large objects to coarser levels)."""
    B = gt.shape[0]
    has = ~torch.isnan(gt[:, 0])
    g = torch.nan_to_num(gt, nan=-1000.0)
    cx, cy = centres[:, 0][None], centres[:, 1][None]  # [1,HW]
    x0, y0, x1, y1 = [g[:, i : i + 1] for i in range(4)]
    inside = (cx > x0) & (cx < x1) & (cy > y0) & (cy < y1)
    bcx, bcy = (x0 + x1) / 2, (y0 + y1) / 2
    r = radius * STRIDE
    rx = torch.clamp(centre_frac * (x1 - x0), min=r)
    ry = torch.clamp(centre_frac * (y1 - y0), min=r)
    near = ((cx - bcx).abs() < rx) & ((cy - bcy).abs() < ry)
    pos = inside & near & has[:, None]
    # always one positive: the cell containing the box centre (clamped into the grid)
    ci = (bcx / STRIDE).floor().clamp(0, GRID_W - 1)
    cj = (bcy / STRIDE).floor().clamp(0, GRID_H - 1)
    idx = (cj * GRID_W + ci).long().squeeze(1)
    pos[torch.arange(B)[has], idx[has]] = True
    l, t, rr, bb = cx - x0, cy - y0, x1 - cx, y1 - cy
    lr = torch.stack([l, rr]).clamp(min=0.01)
    tb = torch.stack([t, bb]).clamp(min=0.01)
    ctr = torch.sqrt((lr.min(0)[0] / lr.max(0)[0]) * (tb.min(0)[0] / tb.max(0)[0]))
    return pos, g[:, None, :].expand(B, centres.shape[0], 4), ctr


def giou_loss(p, g, eps=1e-7):
    ix0, iy0 = torch.max(p[:, 0], g[:, 0]), torch.max(p[:, 1], g[:, 1])
    ix1, iy1 = torch.min(p[:, 2], g[:, 2]), torch.min(p[:, 3], g[:, 3])
    inter = (ix1 - ix0).clamp(min=0) * (iy1 - iy0).clamp(min=0)
    ap = (p[:, 2] - p[:, 0]).clamp(min=0) * (p[:, 3] - p[:, 1]).clamp(min=0)
    ag = (g[:, 2] - g[:, 0]) * (g[:, 3] - g[:, 1])
    union = ap + ag - inter + eps
    iou = inter / union
    cx0, cy0 = torch.min(p[:, 0], g[:, 0]), torch.min(p[:, 1], g[:, 1])
    cx1, cy1 = torch.max(p[:, 2], g[:, 2]), torch.max(p[:, 3], g[:, 3])
    carea = (cx1 - cx0) * (cy1 - cy0) + eps
    giou = iou - (carea - union) / carea
    return 1 - giou, iou


def detection_loss(raw, gt, centres, box_w=2.0, l1_w=0.05, centre_frac=0.0):
    boxes, logits = decode(raw, centres)
    # unclipped decode for regression so the loss sees the raw distances
    pos, gcell, ctr = build_targets(gt, centres, centre_frac=centre_frac)
    npos = pos.sum().clamp(min=1).float()
    cls_t = pos.float()
    cls = F.binary_cross_entropy_with_logits(logits, cls_t, reduction="sum") / npos
    if pos.any():
        pb, gb, w = boxes[pos], gcell[pos], ctr[pos]
        gl, iou = giou_loss(pb, gb)
        reg = (gl * w).sum() / w.sum().clamp(min=1e-6)
        l1 = ((pb - gb).abs().sum(-1) / STRIDE * w).sum() / w.sum().clamp(min=1e-6)
        miou = iou.mean().detach()
    else:
        reg = l1 = raw.sum() * 0
        miou = torch.tensor(0.0)
    return cls + box_w * reg + l1_w * l1, dict(cls=float(cls.detach()), giou=float(reg.detach()), l1=float(l1.detach()), iou=float(miou))


# --------------------------------------------------------------------------- augmentation
def augment(x, boxes, gen, strength=1.0):
    """x float [B,3,H,W] in 0..1, boxes [B,4] (NaN = none). Cheap, batch-vectorised:
    scale/translate jitter (affine, pad 114), horizontal flip, brightness/contrast/saturation,
    per-channel gain, hue rotation (30 %), optional blur, gaussian noise."""
    B = x.shape[0]
    dev = x.device
    u = lambda *s: torch.rand(*s, generator=gen)
    # --- geometry: output pixel p_out maps to input p_in = c + (p_out - c) / s + t
    s = torch.exp((u(B) * (math.log(1.3) + math.log(1.15)) - math.log(1.15)) * strength)  # zoom 1/1.15 .. 1.3
    tx = (u(B) * 2 - 1) * 0.12 * IN_W * strength
    ty = (u(B) * 2 - 1) * 0.12 * IN_H * strength
    flip = u(B) < 0.5
    sx = torch.where(flip, -s, s)
    theta = torch.zeros(B, 2, 3)
    theta[:, 0, 0] = 1 / sx
    theta[:, 1, 1] = 1 / s
    theta[:, 0, 2] = tx / (IN_W / 2)
    theta[:, 1, 2] = ty / (IN_H / 2)
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    x = F.grid_sample(x - PAD_VALUE, grid, mode="bilinear", padding_mode="zeros", align_corners=False) + PAD_VALUE
    # boxes: p_out = c + sx * (p_in - c - t)
    cxp, cyp = IN_W / 2, IN_H / 2
    bx0 = cxp + sx * (boxes[:, 0] - cxp - tx)
    bx1 = cxp + sx * (boxes[:, 2] - cxp - tx)
    by0 = cyp + s * (boxes[:, 1] - cyp - ty)
    by1 = cyp + s * (boxes[:, 3] - cyp - ty)
    nb = torch.stack([torch.min(bx0, bx1), by0, torch.max(bx0, bx1), by1], 1)
    full_area = (nb[:, 2] - nb[:, 0]) * (nb[:, 3] - nb[:, 1])
    nb = torch.stack([nb[:, 0].clamp(0, IN_W), nb[:, 1].clamp(0, IN_H), nb[:, 2].clamp(0, IN_W), nb[:, 3].clamp(0, IN_H)], 1)
    w, h = nb[:, 2] - nb[:, 0], nb[:, 3] - nb[:, 1]
    gone = (w < 3) | (h < 3) | (w * h < 0.15 * full_area)
    nb[gone] = float("nan")
    nb[torch.isnan(boxes[:, 0])] = float("nan")
    # --- photometric
    bright = 1 + (u(B, 1, 1, 1) * 2 - 1) * 0.35 * strength
    gain = 1 + (u(B, 3, 1, 1) * 2 - 1) * 0.10 * strength
    x = x * bright * gain
    mean = x.mean(dim=(1, 2, 3), keepdim=True)
    contrast = 1 + (u(B, 1, 1, 1) * 2 - 1) * 0.35 * strength
    x = (x - mean) * contrast + mean
    grey = x.mean(dim=1, keepdim=True)
    sat = 1 + (u(B, 1, 1, 1) * 2 - 1) * 0.5 * strength
    x = (x - grey) * sat + grey
    # hue: a rotation about the grey axis for 30 % of images, so that the detector keys on a
    # drill's shape more than on its paint (drills come orange, red, green, blue, yellow...)
    hue = u(B) < 0.3 * strength
    if hue.any():
        ang = (u(int(hue.sum())) * 2 - 1) * math.pi
        k = torch.full((3,), 1 / math.sqrt(3.0))
        kx = torch.tensor([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        c, sn = torch.cos(ang)[:, None, None], torch.sin(ang)[:, None, None]
        rot = c * torch.eye(3) + sn * kx + (1 - c) * torch.outer(k, k)
        x[hue] = torch.einsum("bij,bjhw->bihw", rot, x[hue])
    blur = u(B) < 0.25 * strength
    if blur.any():
        k = torch.tensor([1.0, 2.0, 1.0])
        k = (k[:, None] * k[None, :]) / 16
        xb = F.conv2d(F.pad(x[blur], (1, 1, 1, 1), mode="replicate"), k.expand(3, 1, 3, 3).contiguous(), groups=3)
        x[blur] = xb
    sigma = u(B, 1, 1, 1) * 0.03 * strength
    x = x + torch.randn(x.shape, generator=gen) * sigma
    return x.clamp(0, 1), nb


# --------------------------------------------------------------------------- eval helpers
def score_frames(all_dets, gt_boxes, names, conf=0.8, iou_thr=0.5, nms_iou=0.5):
    """all_dets: list of [N,6] arrays (tensor coords). gt_boxes [n,4] tensor coords (NaN = none).
    A frame with a drill is detected if any kept detection has IoU >= iou_thr; its IoU is the best
    kept detection's IoU (0 if none). Every kept detection that does not match the GT (or any on
    a drill-free frame) is a false positive."""
    per = []
    for dets, g, n in zip(all_dets, gt_boxes, names):
        k = nms(dets, conf, nms_iou)
        if n is None or np.isnan(g[0]):
            per.append(dict(drill=None, hit=None, iou=None, fp=len(k), top=float(dets[:, 4].max())))
            continue
        ious = iou_np(k[:, :4], g[None]) if len(k) else np.zeros(0)
        best = float(ious.max()) if len(ious) else 0.0
        fp = int((ious < iou_thr).sum()) if len(ious) else 0
        per.append(dict(drill=n, hit=best >= iou_thr, iou=best, fp=fp, top=float(dets[:, 4].max())))
    return per


def summarise(per):
    pos = [p for p in per if p["drill"] is not None]
    neg = [p for p in per if p["drill"] is None]
    out = {}
    if pos:
        out["frames"] = len(pos)
        out["recall"] = float(np.mean([p["hit"] for p in pos]))
        out["mean_iou"] = float(np.mean([p["iou"] for p in pos]))
        hits = [p["iou"] for p in pos if p["hit"]]
        out["mean_iou_detected"] = float(np.mean(hits)) if hits else 0.0
        out["fp_per_frame"] = float(np.mean([p["fp"] for p in pos]))
        by = {}
        for p in pos:
            by.setdefault(p["drill"], []).append(p)
        out["per_drill"] = {k: dict(hits=int(sum(q["hit"] for q in v)), frames=len(v), mean_iou=float(np.mean([q["iou"] for q in v]))) for k, v in sorted(by.items())}
    if neg:
        out["empty_frames"] = len(neg)
        out["empty_fp_per_frame"] = float(np.mean([p["fp"] for p in neg]))
        out["empty_max_score"] = float(np.max([p["top"] for p in neg]))
    return out


@torch.no_grad()
def predict(wrapper, imgs_u8, batch=50):
    """imgs_u8 [n,240,320,3] uint8 -> list of [1200,6] numpy detections."""
    wrapper.eval()
    out = []
    for i in range(0, len(imgs_u8), batch):
        x = torch.from_numpy(np.ascontiguousarray(imgs_u8[i : i + batch])).permute(0, 3, 1, 2).float() / 255.0
        d = wrapper(x)
        out.extend(d.numpy())
    return out


def now():
    return time.strftime("%H:%M:%S")
