#!/usr/bin/env bash
# Renders the detector's training / validation / evaluation frame directories with the
# simulator CLI, with fixed seeds, under $DATA (default <repo>/out/detector_data, gitignored).
# Depth images are deleted (the detector is RGB-only). Existing complete chunks are kept.
#
#   train/train_SSSS   --scenario train,  seeds 1001..(1000+TRAIN_CHUNKS), 1000 frames each
#   train/random_SSSS  --scenario random, seeds 2001..(2000+RANDOM_CHUNKS), 1000 frames each
#   train/household_SSSS --scenario household, seeds 6001..(6000+HOUSEHOLD_CHUNKS), 1000 frames
#                      each, 15 % drill-free (the rich look, clutter touching the drill)
#   train/household_photos_SSSS --scenario household --photos, seeds 7001..(7000+PHOTO_CHUNKS),
#                      1000 frames each, 15 % drill-free: real photographs on walls, floors,
#                      tables and packaging (fetch_photos.sh), for real cluttered backgrounds
#   train/household_close_SSSS the same with a narrow lens (--focal-px 1066, the YCB-Video
#                      camera's) at 0.5-1.3 m, seeds 7101..(7100+CLOSE_CHUNKS): drills
#                      150-450 px across, as a table-top robot camera sees them
#   train/household_hard_SSSS household --photos, seeds 7301..(7300+HARD_CHUNKS): more of the
#                      frames the photographs model still missed (stage 5)
#   train/household_mid_SSSS household --photos through a RealSense D4xx colour lens (--focal-px
#                      615) at 0.4-1.0 m, seeds 7201..(7200+MID_CHUNKS): drills 150-400 px
#                      across, as an arm's camera sees them (stage 5)
#   val/random_s7      --scenario random, seed 7, 300 frames      (model selection)
#   val/empty_s3001    --scenario train,  seed 3001, 2500 frames  (~250 drill-free ones used)
#   val/empty_s5001    --scenario train,  seed 5001, 2500 frames  (2nd FP check, model choice)
#   eval/random_s0     --scenario random, seed 0, 1000 frames     (reported metrics)
#   eval/paper_all     --scenario paper --drill all (80 frames: 16 per drill a, b + 3 meshes)
#   eval/empty_s4001   --scenario train,  seed 4001, 2500 frames  (first 200 drill-free used)
#   eval/household_s1000 --scenario household, seed 1000, 1000 frames, 15 % drill-free (held out)
#   eval/household_photos_s1000  the same scenes with photographs (held out)
#   eval/household_close_s1100   500 close-up frames, narrow lens (held out)
#
# Usage: services/detection/training/make_dataset.sh
#        Two instances may run at once (one per core): each claims a directory before
#        rendering it, so they split the work.
# Env:   DATA, TRAIN_CHUNKS (16), RANDOM_CHUNKS (3), HOUSEHOLD_CHUNKS (8), PHOTO_CHUNKS (6), CLOSE_CHUNKS (3),
#        HARD_CHUNKS (4), MID_CHUNKS (3), EVAL (1; 0 skips the evaluation sets, which
#        `graspline detect-eval` renders itself),
#        PHOTOS (default <repo>/out/photos, made by fetch_photos.sh),
#        GRASPLINE_DRILLS_DIR (default: the repository's data/drills)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
DATA="${DATA:-$ROOT/out/detector_data}"
TRAIN_CHUNKS="${TRAIN_CHUNKS:-16}"
RANDOM_CHUNKS="${RANDOM_CHUNKS:-3}"
HOUSEHOLD_CHUNKS="${HOUSEHOLD_CHUNKS:-8}"
PHOTO_CHUNKS="${PHOTO_CHUNKS:-6}"
CLOSE_CHUNKS="${CLOSE_CHUNKS:-3}"
HARD_CHUNKS="${HARD_CHUNKS:-4}"
MID_CHUNKS="${MID_CHUNKS:-3}"
EVAL="${EVAL:-1}"
PHOTOS="${PHOTOS:-$ROOT/out/photos}"
if [ "$PHOTO_CHUNKS" -gt 0 ] || [ "$CLOSE_CHUNKS" -gt 0 ] || [ "$HARD_CHUNKS" -gt 0 ] || [ "$MID_CHUNKS" -gt 0 ]; then PHOTOS="$PHOTOS" "$ROOT/services/detection/training/fetch_photos.sh"; fi
BIN="${GRASPLINE_BIN:-$ROOT/target/release/graspline}"

if [ ! -x "$BIN" ]; then
  (cd "$ROOT" && cargo build --release -p graspline)
fi

render() { # dir scenario seed count [extra args...]
  local dir="$1" scenario="$2" seed="$3" count="$4"; shift 4
  if [ -f "$dir/.done" ]; then return; fi
  mkdir -p "$(dirname "$dir")"
  # The claim: another instance renders this one (a claim left by a killed run: delete it).
  mkdir "$dir.claim" 2>/dev/null || return 0
  rm -rf "$dir"
  if [ "$scenario" = paper ]; then
    "$BIN" sim --scenario paper --seed "$seed" --out "$dir" "$@"
  else
    "$BIN" sim --scenario "$scenario" --seed "$seed" --count "$count" --out "$dir" "$@"
  fi
  rm -rf "$dir/depth"
  touch "$dir/.done"
  rmdir "$dir.claim"
}

chunks() { # name seed_base count scenario [extra args...]: train/<name>_<base+i>, i = 1..count
  local name="$1" base="$2" n="$3" scenario="$4" i s; shift 4
  for i in $(seq 1 "$n"); do
    s=$((base + i)); render "$DATA/train/${name}_$s" "$scenario" "$s" 1000 "$@"
  done
}

chunks train 1000 "$TRAIN_CHUNKS" train
# The shipped model was trained when the random set laid 10 % of its drills down; the random
# set now stands them all (lying is its own option), so ask for those 10 % explicitly.
chunks random 2000 "$RANDOM_CHUNKS" random --lying 0.1
chunks household 6000 "$HOUSEHOLD_CHUNKS" household --drill-free 0.15
chunks household_photos 7000 "$PHOTO_CHUNKS" household --drill-free 0.15 --photos "$PHOTOS"
CLOSE=(--photos "$PHOTOS" --focal-px 1066 --distance-m 0.5,1.3)
chunks household_close 7100 "$CLOSE_CHUNKS" household --drill-free 0.15 "${CLOSE[@]}"
# The photographs set again, other seeds: a family of its own so that stage 5 can focus on it.
chunks household_hard 7300 "$HARD_CHUNKS" household --drill-free 0.15 --photos "$PHOTOS"
MID=(--photos "$PHOTOS" --focal-px 615 --distance-m 0.4,1.0)
chunks household_mid 7200 "$MID_CHUNKS" household --drill-free 0.15 "${MID[@]}"
render "$DATA/val/random_s7" random 7 300 --lying 0.1
render "$DATA/val/empty_s3001" train 3001 2500
if [ "$EVAL" = 0 ]; then echo "dataset ready under $DATA (evaluation sets skipped)"; exit 0; fi
render "$DATA/val/empty_s5001" train 5001 2500
render "$DATA/eval/random_s0" random 0 1000 --lying 0.1
render "$DATA/eval/paper_all" paper 0 0 --drill all
render "$DATA/eval/empty_s4001" train 4001 2500
render "$DATA/eval/household_s1000" household 1000 1000 --drill-free 0.15
if [ "$PHOTO_CHUNKS" -gt 0 ]; then
  render "$DATA/eval/household_photos_s1000" household 1000 1000 --drill-free 0.15 --photos "$PHOTOS"
fi
if [ "$CLOSE_CHUNKS" -gt 0 ]; then
  render "$DATA/eval/household_close_s1100" household 1100 500 --drill-free 0.15 "${CLOSE[@]}"
fi
echo "dataset ready under $DATA"
