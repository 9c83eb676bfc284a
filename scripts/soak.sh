#!/usr/bin/env bash
# Soak: the pipeline at 30 fps for SECONDS (default 600) on the synthetic camera with the
# shipped detector; prints each stage's RSS 30 s in and at the end, and the arm controller's
# counters (poses, forwarded, refused, skipped). Needs a release build (scripts/demo.sh does one).
#   scripts/soak.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-600}"
fps=30
frames=$(( secs * fps ))
bin=target/release
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin/graspline" run --frames "$frames" --fps "$fps" --instance soak$$ \
    --print-pose-interval-s 0 --report-interval-s 0 --poses-out "$work/poses.jsonl" \
    >"$work/run.out" 2>"$work/run.err" &
sup=$!
rss() { # stage -> kB
    local pid
    pid=$(pgrep -P "$sup" -x "$1" | head -1)
    [[ -n "$pid" ]] && awk '/VmRSS/ {print $2}' "/proc/$pid/status" || echo 0
}
sleep 30
declare -A start
for s in camera-ingest detector grasp-estimator arm-controller; do start[$s]=$(rss "$s"); done
sleep $(( secs - 35 ))
echo "stage rss_kb_at_30s rss_kb_at_end growth_kb"
for s in camera-ingest detector grasp-estimator arm-controller; do
    end=$(rss "$s")
    echo "$s ${start[$s]} $end $(( end - start[$s] ))"
done
wait "$sup"
tail -n 30 "$work/run.out" | grep -E "^poses" || true
lines=$(wc -l < "$work/poses.jsonl")
fwd=$(grep -c '"forwarded":true' "$work/poses.jsonl" || true)
echo "frames $frames, pose lines $lines, forwarded $fwd"
