#!/usr/bin/env bash
# The README's test command: everything a fresh machine needs, then the whole test suite.
# Reads the drill meshes from ../shared/data/drills (or $GRASPLINE_DRILLS_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
# The detector's ONNX Runtime library (fetched once into third_party/, see setup.sh).
scripts/setup.sh
export ORT_DYLIB_PATH="${ORT_DYLIB_PATH:-$PWD/third_party/onnxruntime/libonnxruntime.so.1.32.0}"
export GRASPLINE_DRILLS_DIR="${GRASPLINE_DRILLS_DIR:-$(cd .. && pwd)/shared/data/drills}"
cargo test --workspace --locked "$@"
