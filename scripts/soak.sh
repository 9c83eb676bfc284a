#!/usr/bin/env bash
# Soak: the pipeline at 30 fps for SECONDS (default 600) on the synthetic camera with the
# shipped detector; prints each stage's RSS 30 s in and at the end, and the arm controller's
# counters (poses, forwarded, refused, skipped). Needs a release build (scripts/demo.sh does one).
#   scripts/soak.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-600}"
(( secs >= 60 )) || { echo "soak.sh: at least 60 s" >&2; exit 2; }
fps=30
frames=$(( secs * fps ))
bin=target/release
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin/graspline" run --frames "$frames" --fps "$fps" --instance soak$$ \
    --print-pose-interval-s 0 --report-interval-s 0 --poses-out "$work/poses.jsonl" \
    >"$work/run.out" 2>"$work/run.err" &
sup=$!
rss() { # stage field -> kB (RssAnon: the process's own memory; RssShmem: shared frames it touched)
    local pid
    pid=$(pgrep -P "$sup" -x "$1" | head -1)
    [[ -n "$pid" ]] && awk -v f="$2:" '$1 == f {print $2}' "/proc/$pid/status" || echo 0
}
sleep 30
declare -A anon shm
stages=(camera-ingest detector grasp-estimator arm-controller)
for s in "${stages[@]}"; do anon[$s]=$(rss "$s" RssAnon); shm[$s]=$(rss "$s" RssShmem); done
sleep $(( secs - 35 ))
echo "stage anon_kb_at_30s anon_kb_at_end anon_growth_kb shmem_kb_at_30s shmem_kb_at_end"
for s in "${stages[@]}"; do
    a=$(rss "$s" RssAnon); m=$(rss "$s" RssShmem)
    echo "$s ${anon[$s]} $a $(( a - anon[$s] )) ${shm[$s]} $m"
done
wait "$sup"
tail -n 30 "$work/run.out" | grep -E "^poses" || true
lines=$(wc -l < "$work/poses.jsonl")
fwd=$(grep -c '"forwarded":true' "$work/poses.jsonl" || true)
echo "frames $frames, pose lines $lines, forwarded $fwd"
