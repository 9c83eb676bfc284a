#!/usr/bin/env bash
# Per-frame results of the estimator on a fixed set, for behaviour-preserving refactors:
#   scripts/identity.sh before/   (on the old commit)
#   scripts/identity.sh after/    (on the new one)
#   scripts/identity-diff.py before after   (exit 0: bit-identical)
# The set: the paper protocol with every drill, random seeds 0, 11 and 23, lying seed 0
# (ground-truth boxes), and random seed 0 with the detector's boxes. Each file holds one
# line per frame: the frame's parameters, the box used, the pose (full precision) or the
# refusal code and text.
set -euo pipefail
out=${1:?usage: scripts/identity.sh OUTDIR}
cd "$(dirname "$0")/.."
cargo build --release --locked -q -p graspline
mkdir -p "$out"
bin=target/release/graspline
run() {
    local name=$1
    shift
    "$bin" eval "$@" --json "$out/$name.json" >/dev/null 2>&1
    python3 - "$out/$name.json" >"$out/$name.frames" <<'PY'
import json, sys
for p in json.load(open(sys.argv[1]))["patterns"]:
    print(json.dumps(p, sort_keys=True))
PY
    rm "$out/$name.json"
    echo "$name: $(wc -l <"$out/$name.frames") frames"
}
run paper --scenario paper --drill all --boxes oracle
for s in 0 11 23; do
    run "random$s" --scenario random --seed "$s" --boxes oracle
done
run lying0 --scenario random --seed 0 --lying 1 --boxes oracle
run random0_detector --scenario random --seed 0 --boxes detector
