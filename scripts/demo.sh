#!/usr/bin/env bash
# The README's demo: renders the paper's 32 scenes and a preview sheet of every drill.
set -euo pipefail
cd "$(dirname "$0")/.."
# The detector's ONNX Runtime library (fetched once into third_party/, see setup.sh).
scripts/setup.sh
export ORT_DYLIB_PATH="${ORT_DYLIB_PATH:-$PWD/third_party/onnxruntime/libonnxruntime.so.1.32.0}"
export GRASPLINE_DRILLS_DIR="${GRASPLINE_DRILLS_DIR:-$(cd .. && pwd)/shared/data/drills}"
cargo build --release --locked -p graspline
mkdir -p out
./target/release/graspline sim --scenario paper --out out/paper
./target/release/graspline sim --preview out/preview.png
echo "frames in out/paper, contact sheet in out/preview.png"
