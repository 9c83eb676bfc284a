#!/usr/bin/env python3
"""Fits the robust method's calibrated confidence on `graspline eval` reports.

    python3 fit_confidence.py DEV.json [DEV.json ...] > table.txt

Each frame with a pose is a sample: the label is "within 2 cm and 10 deg" (position error
and the floor-plane orientation error of the paper's equations), the features are those of
`features()` from the pose's evidence. The model is a logistic regression, fitted by Newton's
method with a small ridge (no third-party packages). More evidence must never lower the
confidence: an evidence term whose coefficient comes out negative (collinear terms can do
that) is fixed at 0 and the rest refitted. It prints the coefficients in the order
of `FEATURES`, for `services/perception/src/confidence.rs`, and the reliability table on the
files given. Run it on the development set only; check the result with `graspline eval` on
the held-out set (services/perception/README.md, "Tuning discipline").
"""
import json
import math
import sys

GOOD_POSITION_M = 0.02
GOOD_ORIENTATION_DEG = 10.0
FLOOR = 0.02  # terms are clamped to [0, 1]; logs of zero are taken at this
FEATURES = [
    "bias",
    "ln_floor",
    "ln_points",
    "ln_parts",
    "ln_axis",
    "sign_margin",
    "lying",
    "lying_joined",
    "lying_hidden_grip",
    "standing_hidden_grip",
    "near_min_range",
    "ln_lying_body",
    "steep_view",
]
# Coefficients that must not be negative: evidence for a good pose.
NON_NEGATIVE = {"ln_floor", "ln_points", "ln_parts", "ln_axis", "sign_margin", "ln_lying_body"}
# Coefficients that must not be positive: a fallback fit is no better evidence than the
# standing fit in full view (the hidden standing grip, placed rather than measured, has too
# few development poses to say otherwise).
NON_POSITIVE = {"lying", "lying_joined", "lying_hidden_grip", "standing_hidden_grip"}
NEAR_RANGE_M = 0.2
# The steep-view ramp, the undecided-sign margin, the longest chuck reach, the steepest view
# of a reshaped cloud and the cap, as in
# src/confidence.rs (whose comments say why). The caps apply after the fit, which therefore
# keeps those poses in.
STEEP_FROM_RAD = math.radians(30.0)
STEEP_SPAN_RAD = math.radians(40.0)
SIGN_UNDECIDED_MARGIN = 0.05
MAX_CHUCK_REACH_M = 0.195
RESHAPED_MAX_ELEVATION_RAD = math.radians(44.0)
CAPPED_CONFIDENCE = 0.4
RIDGE = 1e-3


def features(ev):
    ln = lambda v: math.log(max(v, FLOOR))
    path = ev["path"]
    return [
        1.0,
        ln(ev["floor"]),
        ln(ev["points"]),
        ln(ev["parts"]),
        ln(ev["axis"]),
        ev["sign_margin"],
        1.0 if path == "lying" else 0.0,
        1.0 if path == "lying_joined" else 0.0,
        1.0 if path == "lying_hidden_grip" else 0.0,
        1.0 if path == "standing_hidden_grip" else 0.0,
        min(max((NEAR_RANGE_M - ev["beyond_min_range_m"]) / NEAR_RANGE_M, 0.0), 1.0),
        ln(ev.get("lying_body", 1.0)),
        min(max((ev.get("view_elevation_rad", 0.0) - STEEP_FROM_RAD) / STEEP_SPAN_RAD, 0.0), 1.0),
    ]


def samples(paths):
    for path in paths:
        for p in json.load(open(path))["patterns"]:
            est = p.get("estimate")
            if not est or not est.get("evidence"):
                continue
            good = (
                p["position_error_m"] <= GOOD_POSITION_M
                and p["orientation_error_deg"] <= GOOD_ORIENTATION_DEG
            )
            yield features(est["evidence"]), 1.0 if good else 0.0, p


def sigmoid(z):
    return 1.0 / (1.0 + math.exp(-max(-40.0, min(40.0, z))))


def solve(a, b):
    """Gaussian elimination with partial pivoting (a is small and square)."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[piv] = m[piv], m[c]
        for r in range(n):
            if r != c and m[c][c] != 0.0:
                f = m[r][c] / m[c][c]
                for k in range(c, n + 1):
                    m[r][k] -= f * m[c][k]
    return [m[i][n] / m[i][i] for i in range(n)]


def fit(xs, ys):
    """Newton's method on the free coefficients; `fixed` ones stay 0."""
    fixed = set()
    while True:
        w = fit_free(xs, ys, fixed)
        wrong = [
            i
            for i, name in enumerate(FEATURES)
            if i not in fixed
            and (
                (name in NON_NEGATIVE and w[i] < 0.0)
                or (name in NON_POSITIVE and w[i] > 0.0)
            )
        ]
        if not wrong:
            return w
        fixed.add(max(wrong, key=lambda i: abs(w[i])))


def fit_free(xs, ys, fixed):
    n = len(FEATURES)
    xs = [[0.0 if i in fixed else v for i, v in enumerate(x)] for x in xs]
    w = [0.0] * n
    for _ in range(50):
        grad = [0.0] * n
        hess = [[0.0] * n for _ in range(n)]
        for x, y in zip(xs, ys):
            p = sigmoid(sum(wi * xi for wi, xi in zip(w, x)))
            g = p - y
            h = p * (1.0 - p)
            for i in range(n):
                grad[i] += g * x[i]
                for j in range(n):
                    hess[i][j] += h * x[i] * x[j]
        for i in range(1, n):
            grad[i] += RIDGE * len(xs) * w[i]
            hess[i][i] += RIDGE * len(xs)
        for i in fixed:
            grad[i] = 0.0
            hess[i] = [0.0] * n
            for j in range(n):
                hess[j][i] = 0.0
            hess[i][i] = 1.0
        step = solve(hess, grad)
        w = [wi - si for wi, si in zip(w, step)]
        if max(abs(s) for s in step) < 1e-9:
            break
    return w


def main():
    data = list(samples(sys.argv[1:]))
    xs = [d[0] for d in data]
    ys = [d[1] for d in data]
    w = fit(xs, ys)
    print(f"# {len(xs)} poses, {sum(ys):.0f} within 2 cm / 10 deg")
    for name, v in zip(FEATURES, w):
        print(f"{name} = {v!r}")
    bins = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.01]
    print("# confidence bin: count, share good, worst position m / orientation deg")
    for lo, hi in zip(bins, bins[1:]):
        sel = [
            (y, p)
            for x, y, p in data
            if lo <= sigmoid(sum(wi * xi for wi, xi in zip(w, x))) < hi
        ]
        if sel:
            good = sum(y for y, _ in sel) / len(sel)
            wp = max(p["position_error_m"] for _, p in sel)
            wo = max(p["orientation_error_deg"] for _, p in sel)
            print(f"# [{lo:.1f}, {min(hi, 1.0):.1f}): {len(sel)}, {good:.3f}, {wp:.3f} / {wo:.1f}")


if __name__ == "__main__":
    main()
