#!/usr/bin/env python3
"""Compares two scripts/identity.sh outputs frame by frame: exit 1 on any difference.

scripts/identity-diff.py A B [KEY ...] ignores the named keys of each frame's `estimate`
(fields added since A was made)."""
import json, pathlib, sys

a_dir, b_dir = map(pathlib.Path, sys.argv[1:3])
ignored = set(sys.argv[3:])


def strip(line):
    p = json.loads(line)
    for k in ignored:
        (p.get("estimate") or {}).pop(k, None)
    return json.dumps(p, sort_keys=True)


bad = 0
for a in sorted(a_dir.glob("*.frames")):
    b = b_dir / a.name
    la = [strip(x) for x in a.read_text().splitlines()]
    lb = [strip(x) for x in b.read_text().splitlines()]
    diff = sum(x != y for x, y in zip(la, lb)) + abs(len(la) - len(lb))
    bad += diff
    print(f"{a.stem}: {len(la)} frames, {diff} differ")
    for x, y in zip(la, lb):
        if x != y:
            x, y = json.loads(x), json.loads(y)
            keys = sorted(k for k in set(x) | set(y) if x.get(k) != y.get(k))
            print("  first difference in", keys)
            break
sys.exit(1 if bad else 0)
