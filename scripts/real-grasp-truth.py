#!/usr/bin/env python3
"""Grasp truth for a real frame whose source publishes the drill's 6-D pose.

    .venv/bin/python scripts/real-grasp-truth.py FRAME_DIR INDEX POSE_JSON

POSE_JSON is a megapose/cosypose `object_data.json` ([{"label", "TWO": [[qx,qy,qz,qw],
[tx,ty,tz]]}], metres, the camera optical frame) in the BOP ycbv model frame, which is the
YCB google_16k scan moved so that its bounding-box centre is the origin. The published pose
is refined by ICP against the frame's own depth (projective association, trimmed at 30 ->
6 mm), and the drill's grip centre and chuck axis (data/drills/<drill>/drill.toml, canonical
frame) are mapped through drill.toml's source transform and the refined pose into the camera
optical frame. Prints them with the fit's residuals; data/real/frames.json keeps the result.

Why the BOP frame: of the pose's two quaternion orders and three candidate model origins
(google_16k as is, its vertex centroid, its bounding-box centre), only xyzw with the box
centre projects the mesh onto the hand-checked box (to 3 px) and onto the depth (half the
pixels within 1 cm before ICP).
"""
import argparse
import json
import os
import tomllib

import numpy as np
from PIL import Image

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# ICP inlier gates, coarse to fine: the published pose is within a centimetre or two.
GATES_M = (0.03, 0.02, 0.01, 0.01, 0.006, 0.006, 0.006)
ITERS_PER_GATE = 8
# A vertex is seen when it is this close to the nearest vertex on its pixel.
VISIBLE_SLACK_M = 0.003


def quat_xyzw(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def ply_vertices(path):
    raw = open(path, "rb").read()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    n = int(next(l for l in raw[:end].decode().split("\n") if l.startswith("element vertex")).split()[-1])
    dt = np.dtype([("p", "<f4", 3), ("n", "<f4", 3), ("c", "u1", 3)])
    return np.frombuffer(raw[end : end + n * dt.itemsize], dt)["p"].astype(np.float64)


def project(P, k):
    u = np.round(k["fx"] * P[:, 0] / P[:, 2] + k["cx"]).astype(int)
    v = np.round(k["fy"] * P[:, 1] / P[:, 2] + k["cy"]).astype(int)
    return u, v


def seen(P, k):
    u, v = project(P, k)
    ok = (u >= 0) & (u < k["width"]) & (v >= 0) & (v < k["height"]) & (P[:, 2] > 0)
    zb = np.full((k["height"], k["width"]), np.inf)
    np.minimum.at(zb, (v[ok], u[ok]), P[ok, 2])
    vis = ok.copy()
    vis[ok] = P[ok, 2] <= zb[v[ok], u[ok]] + VISIBLE_SLACK_M
    return vis, u, v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("frame_dir")
    ap.add_argument("index", type=int)
    ap.add_argument("pose_json")
    args = ap.parse_args()
    k = json.load(open(os.path.join(args.frame_dir, "camera.json")))
    name = f"{args.index:06d}"
    gt = json.load(open(os.path.join(args.frame_dir, "gt", name + ".json")))
    depth = np.asarray(Image.open(os.path.join(args.frame_dir, "depth", name + ".png"))).astype(np.float64) * k["depth_scale_m"]
    drill_dir = os.path.join(ROOT, "data", "drills", gt["drill"])
    spec = tomllib.load(open(os.path.join(drill_dir, "drill.toml"), "rb"))
    R_src = np.array(spec["transform"]["R_from_source"])
    t_src = np.array(spec["transform"]["t_from_source"])
    v_src = (ply_vertices(os.path.join(drill_dir, "drill.ply")) - t_src) @ R_src  # R^T (X - t)
    bop_origin = (v_src.min(0) + v_src.max(0)) / 2
    v_bop = v_src - bop_origin

    two = json.load(open(args.pose_json))[0]["TWO"]
    R = quat_xyzw(two[0])
    t = np.array(two[1], dtype=np.float64)
    R0, t0 = R.copy(), t.copy()
    for gate in GATES_M:
        for _ in range(ITERS_PER_GATE):
            P = v_bop @ R.T + t
            vis, u, v = seen(P, k)
            d = depth[v[vis], u[vis]]
            X = np.stack([(u[vis] - k["cx"]) * d / k["fx"], (v[vis] - k["cy"]) * d / k["fy"], d], 1)
            r = np.linalg.norm(X - P[vis], axis=1)
            ok = (d > 0) & (r < gate)
            A, B = P[vis][ok], X[ok]
            ca, cb = A.mean(0), B.mean(0)
            U, _, Wt = np.linalg.svd((A - ca).T @ (B - cb))
            D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Wt.T @ U.T))])
            dR = Wt.T @ D @ U.T
            R, t = dR @ R, dR @ t + cb - dR @ ca
        print(f"gate {gate * 1e3:.0f} mm: {ok.sum()} of {vis.sum()} seen vertices, rms {np.sqrt(np.mean(r[ok] ** 2)) * 1e3:.1f} mm")
    dR = R @ R0.T
    print(
        f"ICP moved the published pose {np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1))):.2f} deg, "
        f"{np.linalg.norm(t - t0) * 1e3:.1f} mm"
    )
    u, v = project(v_bop @ R.T + t, k)
    print(f"mesh box {u.min()} {v.min()} {u.max()} {v.max()} px; hand-checked box {gt['bbox_xyxy']}")
    grip = R @ ((np.array(spec["grip_center"]) - t_src) @ R_src - bop_origin) + t
    axis = R @ (R_src.T @ np.array(spec["chuck_axis"]))
    axis /= np.linalg.norm(axis)
    print(json.dumps({"grasp_position_m": [round(x, 4) for x in grip], "chuck_axis": [round(x, 4) for x in axis]}))


if __name__ == "__main__":
    main()
