#!/usr/bin/env bash
# End-to-end retraining of the drill detector, CPU only:
#   1. virtualenv at <repo>/.venv          (setup_venv.sh)
#   2. simulator renders, fixed seeds      (make_dataset.sh -> out/detector_data)
#   3. training, 1 thread                  (train.py -> out/detector/run/last.pt, 5000 iters)
#      + hard-negative fine-tune             (train.py --init ... -> out/detector/ft/last.pt, 400 iters)
#      + photographs fine-tune               (-> out/detector/photos/last.pt, 2500 iters, 40 % of
#        each batch from household_photos_*)
#      + close-up fine-tune                  (-> out/detector/close/last.pt, 1000 iters, 50 % from
#        household_close_* and household_photos_*)
#      + hard-household fine-tune           (-> out/detector/hard/last.pt, 2500 iters, 50 % from
#        household_hard_*, household_mid_* and household_close_*, positives scaled with the box)
#   4. ONNX export + onnxruntime check     (export.py -> services/detection/models/drill_detector.onnx)
#      + static INT8 quantisation           (quantize.py -> services/detection/models/drill_detector_int8.onnx)
#   5. evaluation + latency at 2 threads   (evaluate.py -> out/detector/eval.json)
#
# Usage (from anywhere):  services/detection/training/retrain.sh
# Env: ITERS (5000), FT_ITERS (400), PHOTO_ITERS (2500), CLOSE_ITERS (1000), HARD_ITERS (2500), RUN
#      (out/detector/run), FT (out/detector/ft), PHOTO (out/detector/photos), CLOSE
#      (out/detector/close), HARD (out/detector/hard), ONNX (services/detection/models/drill_detector.onnx),
#      plus make_dataset.sh's DATA / TRAIN_CHUNKS / RANDOM_CHUNKS.
# Wall time on the 2-core dev machine: ~2 min venv, ~25 min renders (2 instances of
# make_dataset.sh in parallel: ~14 min), ~14 min decoding the 27,000 frames once, ~90 + 8 min
# training (1 thread, while others compiled), ~53 + 20 min for the photo and close-up
# fine-tunes (36,000 frames), ~3 min export/eval.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../../.." && pwd)"
RUN="${RUN:-$ROOT/out/detector/run}"
FT="${FT:-$ROOT/out/detector/ft}"
PHOTO="${PHOTO:-$ROOT/out/detector/photos}"
CLOSE="${CLOSE:-$ROOT/out/detector/close}"
HARD="${HARD:-$ROOT/out/detector/hard}"
ONNX="${ONNX:-$ROOT/services/detection/models/drill_detector.onnx}"
export DATA="${DATA:-$ROOT/out/detector_data}"
# training must leave the second core to others
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

"$HERE/setup_venv.sh"
PY="$ROOT/.venv/bin/python"
"$HERE/make_dataset.sh"
"$PY" "$HERE/train.py" --data "$DATA" --out "$RUN" --iters "${ITERS:-5000}" --threads 1
"$PY" "$HERE/train.py" --data "$DATA" --out "$FT" --init "$RUN/last.pt" --iters "${FT_ITERS:-400}" \
  --lr 3e-4 --warmup 20 --empty-frac 0.3 --eval-every 400 --seed 1 --threads 1
"$PY" "$HERE/train.py" --data "$DATA" --out "$PHOTO" --init "$FT/last.pt" --iters "${PHOTO_ITERS:-2500}" \
  --lr 1e-3 --warmup 100 --focus household_photos --focus-frac 0.4 --empty-frac 0.05 \
  --exclude household_close --eval-every 500 --seed 2 --threads 1
"$PY" "$HERE/train.py" --data "$DATA" --out "$CLOSE" --init "$PHOTO/last.pt" --iters "${CLOSE_ITERS:-1000}" \
  --lr 5e-4 --warmup 50 --focus household_close,household_photos --focus-frac 0.5 --empty-frac 0.05 \
  --eval-every 500 --seed 3 --threads 1
"$PY" "$HERE/train.py" --data "$DATA" --out "$HARD" --init "$CLOSE/last.pt" --iters "${HARD_ITERS:-2500}" \
  --lr 5e-4 --warmup 50 --focus household_hard,household_mid,household_close --focus-frac 0.5 --empty-frac 0.05 \
  --centre-frac 0.2 --eval-every 500 --seed 4 --threads 1
"$PY" "$HERE/export.py" --ckpt "$HARD/last.pt" --onnx "$ONNX" --data "$DATA"
"$PY" "$HERE/quantize.py" --onnx "$ONNX" --out "${ONNX%.onnx}_int8.onnx" --data "$DATA/train"
# accuracy at 1 thread, the speed check at 2 intra-op threads
"$PY" "$HERE/evaluate.py" --onnx "$ONNX" --threads 2 --json "$HARD/eval.json" \
  --set "paper=$DATA/eval/paper_all" \
  --set "random=$DATA/eval/random_s0" \
  --set "empty=$DATA/eval/empty_s4001:empty200" \
  --set "household=$DATA/eval/household_s1000" \
  --set "household_photos=$DATA/eval/household_photos_s1000" \
  --set "household_close=$DATA/eval/household_close_s1100"
echo "model: $ONNX   metrics: $HARD/eval.json"
