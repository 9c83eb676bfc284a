#!/usr/bin/env python3
"""Builds the real-frame development set: a frame directory from data/real/frames.json.

    python3 scripts/real-frames.py OUT_DIR [--mirror owner/name=GIT_DIR ...]

Each frame's colour and depth PNG are taken at the pinned commit of their public repository,
from https://raw.githubusercontent.com or, with --mirror, from a local git directory of that
repository (a clone or a bare mirror). Every file must have the git blob hash the list gives,
so a moved or edited upstream file is an error, not a silently different frame. The PNGs are
copied byte for byte (the format of services/framedir: 8-bit RGB, 16-bit depth); camera.json
carries the source's intrinsics and depth scale; gt/NNNNNN.json carries the hand-checked box
and the floor plane fitted to the frame's bare-table patch, and, where the source publishes the
drill's pose, the grasp truth that scripts/real-grasp-truth.py derived from it. `graspline eval
--frames OUT_DIR` scores every frame on posed / refused, and those with truth on their errors.

Only the standard library: it runs on a fresh machine.
"""
import argparse
import hashlib
import json
import math
import os
import struct
import subprocess
import sys
import urllib.request
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LIST = os.path.join(ROOT, "data", "real", "frames.json")
# A floor patch must hold this many valid pixels for its plane to be trusted.
MIN_FLOOR_PIXELS = 500
# Pixels this far from the first plane fit are left out of the second (clutter, edges).
FLOOR_INLIER_M = 0.01


def git_blob_sha1(data):
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def fetch(repo, commit, path, mirrors):
    if repo in mirrors:
        return subprocess.run(
            ["git", "--git-dir", mirrors[repo], "show", f"{commit}:{path}"],
            check=True,
            capture_output=True,
        ).stdout
    url = f"https://raw.githubusercontent.com/{repo}/{commit}/{path}"
    with urllib.request.urlopen(url, timeout=60) as r:
        return r.read()


def png_gray16(data):
    """Decodes a non-interlaced 16-bit grayscale PNG to (width, height, row-major values)."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
    if header is None:
        raise ValueError("PNG without IHDR")
    w, h, depth, colour, _, _, interlace = header
    if (depth, colour, interlace) != (16, 0, 0):
        raise ValueError(f"depth PNG is bit depth {depth}, colour type {colour}, interlace {interlace}")
    raw, bpp, stride = zlib.decompress(b"".join(idat)), 2, 2 * w
    if len(raw) != h * (stride + 1):
        raise ValueError(f"PNG data is {len(raw)} bytes, {w}x{h} 16-bit gray needs {h * (stride + 1)}")
    out, prev = [], bytearray(stride)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        if f > 4:
            raise ValueError(f"PNG row {y}: unknown filter {f}")
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out.extend(struct.unpack(f">{w}H", bytes(line)))
        prev = line
    return w, h, out


def solve3(m, v):
    """Cramer's rule for a 3x3 system."""
    det = lambda a: (
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    )
    d = det(m)
    cols = []
    for k in range(3):
        mk = [[v[r] if c == k else m[r][c] for c in range(3)] for r in range(3)]
        cols.append(det(mk) / d)
    return cols


def fit_plane(points):
    """Least-squares plane z = a x + b y + c over camera-frame points; returns (n, d), n·p + d = 0."""
    sxx = sxy = sx = syy = sy = sxz = syz = sz = 0.0
    for x, y, z in points:
        sxx += x * x; sxy += x * y; sx += x; syy += y * y; sy += y
        sxz += x * z; syz += y * z; sz += z
    a, b, c = solve3([[sxx, sxy, sx], [sxy, syy, sy], [sx, sy, len(points)]], [sxz, syz, sz])
    n = (a, b, -1.0)
    norm = math.sqrt(sum(t * t for t in n))
    n, d = tuple(t / norm for t in n), c / norm
    # REP 103 camera frame: y is down, so the floor's upward normal has negative y.
    if n[1] > 0:
        n, d = tuple(-t for t in n), -d
    return n, d


def floor(depth, w, k, region):
    x0, y0, x1, y1 = region
    if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= k["height"]):
        raise ValueError(f"floor patch {region} is not inside the {w}x{k['height']} image")
    pts = []
    for v in range(y0, y1):
        for u in range(x0, x1):
            raw = depth[v * w + u]
            if raw:
                z = raw * k["depth_scale_m"]
                pts.append(((u - k["cx"]) / k["fx"] * z, (v - k["cy"]) / k["fy"] * z, z))
    if len(pts) < MIN_FLOOR_PIXELS:
        raise ValueError(f"floor patch {region} has {len(pts)} valid pixels")
    n, d = fit_plane(pts)
    near = [p for p in pts if abs(sum(a * b for a, b in zip(n, p)) + d) < FLOOR_INLIER_M]
    if len(near) < MIN_FLOOR_PIXELS:
        raise ValueError(f"floor patch {region}: only {len(near)} pixels lie on one plane")
    n, d = fit_plane(near)
    residual = math.sqrt(sum((sum(a * b for a, b in zip(n, p)) + d) ** 2 for p in near) / len(near))
    return n, d, len(near), residual


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--mirror", action="append", default=[], metavar="OWNER/NAME=GIT_DIR")
    args = ap.parse_args()
    mirrors = dict(m.split("=", 1) for m in args.mirror)
    spec = json.load(open(LIST))
    frames = spec["frames"]
    cams = {spec["sources"][f["source"]]["intrinsics"].__repr__() for f in frames}
    if len(cams) != 1:
        sys.exit("a frame directory has one camera: split the list by source camera")
    k = spec["sources"][frames[0]["source"]]["intrinsics"]
    for sub in ("rgb", "depth", "gt"):
        os.makedirs(os.path.join(args.out, sub), exist_ok=True)
    with open(os.path.join(args.out, "camera.json"), "w") as f:
        json.dump(k, f, indent=2)
        f.write("\n")
    for i, fr in enumerate(frames):
        src = spec["sources"][fr["source"]]
        files = {}
        for kind in ("rgb", "depth"):
            data = fetch(src["repo"], src["commit"], fr[kind]["path"], mirrors)
            got = git_blob_sha1(data)
            if got != fr[kind]["blob"]:
                sys.exit(f"{src['repo']}:{fr[kind]['path']}: blob {got}, expected {fr[kind]['blob']}")
            files[kind] = data
        if files["rgb"][:8] != b"\x89PNG\r\n\x1a\n" or files["rgb"][24:26] != b"\x08\x02":
            sys.exit(f"{fr['rgb']['path']}: not an 8-bit RGB PNG")
        w, h, depth = png_gray16(files["depth"])
        if (w, h) != (k["width"], k["height"]):
            sys.exit(f"{fr['depth']['path']}: {w}x{h}, camera.json says {k['width']}x{k['height']}")
        n, d, inliers, rms = floor(depth, w, k, fr["floor_region_px"])
        tilt_deg = math.degrees(math.acos(max(-1.0, min(1.0, -n[1]))))
        gt = {
            "floor_normal": list(n),
            "floor_offset_m": d,
            "drill": fr["drill"],
            "bbox_xyxy": fr["bbox_xyxy"],
            "visible_fraction": fr["visible_fraction"],
            "index": i,
            "posture": fr["posture"],
            "scene": fr["scene"],
            "source": f"{src['repo']}@{src['commit']}:{fr['rgb']['path']}",
            "licence": src["licence"],
            "labels": "box checked by hand; floor fitted to floor_region_px; "
            + ("grasp truth: " + fr["grasp_truth"]["how"] if "grasp_truth" in fr else "no grasp truth"),
            "floor_region_px": fr["floor_region_px"],
            "floor_fit_inliers": inliers,
            "floor_fit_rms_m": rms,
            "floor_normal_from_camera_up_deg": tilt_deg,
        }
        if "grasp_truth" in fr:
            gt["grasp_position_m"] = fr["grasp_truth"]["grasp_position_m"]
            gt["chuck_axis"] = fr["grasp_truth"]["chuck_axis"]
        name = f"{i:06d}"
        for kind in ("rgb", "depth"):
            with open(os.path.join(args.out, kind, name + ".png"), "wb") as f:
                f.write(files[kind])
        with open(os.path.join(args.out, "gt", name + ".json"), "w") as f:
            json.dump(gt, f, indent=2)
            f.write("\n")
        print(
            f"{name}: {fr['rgb']['path']} ({fr['posture']}), floor {tilt_deg:.1f} deg from the camera's up, "
            f"{inliers} px, rms {rms * 1e3:.1f} mm"
        )


if __name__ == "__main__":
    main()
