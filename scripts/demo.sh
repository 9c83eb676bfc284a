#!/usr/bin/env bash
# The README's demo: the streaming pipeline on the synthetic camera (poses and the latency
# table on screen, 20 s at 30 fps), then a preview sheet of every drill.
# Extra arguments go to `graspline run` (see `graspline run --help`); DEMO_FRAMES sets the
# number of frames (600 = 20 s at 30 fps).
set -euo pipefail
cd "$(dirname "$0")/.."
# The detector's ONNX Runtime library (fetched once into third_party/, see setup.sh); the
# model and the drill meshes ship with the repository.
scripts/setup.sh
cargo build --release --locked --workspace --bins
mkdir -p out
./target/release/graspline run --frames "${DEMO_FRAMES:-600}" --poses-out out/poses.jsonl "$@"
./target/release/graspline sim --preview out/preview.png
echo "poses in out/poses.jsonl, contact sheet of the simulator's drills in out/preview.png"
