#!/usr/bin/env bash
# The README's demo: renders the paper's 32 scenes and a preview sheet of every drill.
set -euo pipefail
cd "$(dirname "$0")/.."
export GRASPLINE_DRILLS_DIR="${GRASPLINE_DRILLS_DIR:-$(cd .. && pwd)/shared/data/drills}"
cargo build --release --locked -p graspline
mkdir -p out
./target/release/graspline sim --scenario paper --out out/paper
./target/release/graspline sim --preview out/preview.png
echo "frames in out/paper, contact sheet in out/preview.png"
