#!/usr/bin/env python3
"""The confidence on `graspline eval` reports (a quoted glob): reliability bins, the share
within 2 cm / 10 deg at >= 0.5 and the poses there more than 5 cm or 20 deg off; also that
the Rust confidence equals the fitted model (fitted.txt)."""
import collections
import glob
import json
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import fit_confidence as fc  # noqa: E402

GROSS_POSITION_M = 0.05
GROSS_ORIENTATION_DEG = 20.0
THRESHOLD = 0.5


def good(p):
    return (
        p["position_error_m"] <= fc.GOOD_POSITION_M
        and p["orientation_error_deg"] <= fc.GOOD_ORIENTATION_DEG
    )


def gross(p):
    return (
        p["position_error_m"] > GROSS_POSITION_M
        or p["orientation_error_deg"] > GROSS_ORIENTATION_DEG
    )


def share(ps, f):
    return sum(1 for p in ps if f(p)) / len(ps)


rows = [p for f in sorted(glob.glob(sys.argv[1])) for p in json.load(open(f))["patterns"]]
est = [p for p in rows if p["estimated"]]
print(len(rows), "frames; posed", len(est), "%.3f" % (len(est) / len(rows)))

fitted = os.path.join(os.path.dirname(__file__), "fitted.txt")
coef = dict(l.split(" = ") for l in open(fitted).read().splitlines() if " = " in l)
w = [float(coef[k]) for k in fc.FEATURES]
def model(p):
    # A pose whose chuck sign was undecided, whose chuck tip reaches further than any
    # drill's, or fitted on a reshaped cloud seen from above (src/confidence.rs), or that
    # did not hold when the box grew and shrank (src/stability.rs), is capped.
    ev = p["estimate"]["evidence"]
    c = fc.sigmoid(sum(a * b for a, b in zip(w, fc.features(ev))))
    undecided = ev["sign_margin"] < fc.SIGN_UNDECIDED_MARGIN
    unstable = not ev.get("box_shift_stable", True)
    too_long = ev.get("chuck_reach_m", 0.0) > fc.MAX_CHUCK_REACH_M
    reshaped_above = ev.get("cloud_reshaped", False) and (
        ev.get("view_elevation_rad", 0.0) > fc.RESHAPED_MAX_ELEVATION_RAD
    )
    capped = undecided or unstable or too_long or reshaped_above
    return min(c, fc.CAPPED_CONFIDENCE) if capped else c



print("max |python model - rust confidence| = %.2e" % max(abs(model(p) - p["confidence"]) for p in est))

bins = [i / 10 for i in range(11)]
for lo, hi in zip(bins, bins[1:]):
    s = [p for p in est if lo <= p["confidence"] < (hi if hi < 1 else 1.01)]
    if s:
        mean = sum(p["confidence"] for p in s) / len(s)
        print("[%.1f,%.1f) %5d good %.3f mean %.3f" % (lo, hi, len(s), share(s, good), mean))
at = [p for p in est if p["confidence"] >= THRESHOLD]
bad = [p for p in at if gross(p)]
paths = collections.Counter(p["estimate"]["evidence"]["path"] for p in bad)
print(">= %.1f:" % THRESHOLD, len(at), "good %.4f" % share(at, good), "gross", len(bad), dict(paths))
for posture in ("standing", "lying"):
    ps = [p for p in rows if p.get("posture") == posture]
    if ps:
        print(posture, "posed %.3f of %d" % (share(ps, lambda p: p["estimated"]), len(ps)))
print("detected %.3f" % share(rows, lambda p: p["detected"]))
