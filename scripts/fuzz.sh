#!/usr/bin/env bash
# The long fuzz run: every property-based harness of the decoders that read outside input,
# in release mode, with PROPTEST_CASES generated cases per property (default 1,000,000;
# `cargo test` runs the same harnesses with a few thousand).
#
#   scripts/fuzz.sh                      all harnesses, 1,000,000 cases per property
#   scripts/fuzz.sh framedir config      only these (names as listed below)
#   PROPTEST_CASES=10000 scripts/fuzz.sh a shorter run
#
# Each harness prints its wall time; a failure stops the run with proptest's minimal failing
# input (and, in the harness's directory, a *.proptest-regressions file that makes every
# later run, `cargo test` included, try that input first). Extra cargo arguments can be
# given in CARGO_ARGS (e.g. CARGO_ARGS=--locked).
set -euo pipefail
cd "$(dirname "$0")/.."

export PROPTEST_CASES="${PROPTEST_CASES:-1000000}"

# name  package  test target  (what it fuzzes)
HARNESSES=(
    "frame_header  shared_types                fuzz_frame_header"  # RgbdFrame::validate/rgb/depth
    "driver_frame  graspline-camera-ingest     fuzz_driver_frame"  # camera-ingest's check_driver_frame
    "framedir      graspline-framedir          fuzz_framedir"      # FrameDir::open/read on garbled dirs
    "ground_truth  graspline-framedir          fuzz_ground_truth"  # GroundTruth from JSON
    "config        graspline-detector          fuzz_config"        # ConfigFile + section types
    "decode        graspline-detection         fuzz_decode"        # detector output decoders + NMS
)

selected=()
for h in "${HARNESSES[@]}"; do
    name=${h%% *}
    if [[ $# -eq 0 || " $* " == *" $name "* ]]; then selected+=("$h"); fi
done
if [[ ${#selected[@]} -ne $(($# == 0 ? ${#HARNESSES[@]} : $#)) ]]; then
    echo "unknown harness in: $*; known: $(for h in "${HARNESSES[@]}"; do printf '%s ' "${h%% *}"; done)" >&2
    exit 2
fi

# shellcheck disable=SC2086 # CARGO_ARGS is a list of words.
for h in "${selected[@]}"; do
    read -r _ pkg target _ <<<"$h"
    cargo test ${CARGO_ARGS:-} --release -p "$pkg" --test "$target" --no-run
done

echo "PROPTEST_CASES=$PROPTEST_CASES per property"
for h in "${selected[@]}"; do
    read -r name pkg target _ <<<"$h"
    start=$(date +%s)
    # shellcheck disable=SC2086
    cargo test ${CARGO_ARGS:-} --release -p "$pkg" --test "$target"
    echo "== $name ($pkg --test $target): $(($(date +%s) - start)) s"
done
