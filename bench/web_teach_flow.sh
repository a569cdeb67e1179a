#!/usr/bin/env bash
# The web UI's teaching flow on EuRoC through its API: `cogstereo serve` on the
# folder, frames 0-2 shown, the board taught from RECT on frame 2 (626,186,52,68 is the box
# the e2e test's mouse draws), then frames 3-94 in order. Prints the frames where the board is
# not found exactly once at IoU >= 0.5 with board_truth.json's box.
# Usage: bench/web_teach_flow.sh [RECT] [BINARY] [EUROC_DIR] [PORT]
set -euo pipefail
rect="${1:-626,186,52,68}"
bin="${2:-target/release/cogstereo}"
euroc="${3:-../shared/data/euroc-micro}"
port="${4:-8765}"
tmp="$(mktemp -d)"
"$bin" serve --kb "$tmp/k.db" --addr "127.0.0.1:$port" "$euroc" > "$tmp/serve.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; rm -rf "$tmp"' EXIT
for _ in $(seq 50); do curl -sf "localhost:$port/api/health" > /dev/null && break; sleep 0.2; done
for f in 0 1 2; do curl -sf "localhost:$port/api/frames/$f/detections" > /dev/null; done
curl -sf -F label=board -F "rect=$rect" -F frame=2 "localhost:$port/api/learn" > /dev/null
for f in $(seq 3 94); do curl -sf "localhost:$port/api/frames/$f/detections"; echo; done > "$tmp/frames.jsonl"
python3 - "$euroc/board_truth.json" "$tmp/frames.jsonl" "$rect" <<'PY'
import json, sys
truth = json.load(open(sys.argv[1]))["frames"]
def iou(a, b):
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    inter = max(0, w) * max(0, h)
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)
bad = []
for line in open(sys.argv[2]):
    o = json.loads(line)
    d = o["detections"]
    if len(d) != 1 or iou(d[0]["rect"], truth[o["frame"]]["bbox"]) < 0.5:
        bad.append((o["frame"], [(x["rect"], round(x["possibility"], 2)) for x in d]))
print(f"taught {sys.argv[3]} on frame 2: {len(bad)} of 92 frames wrong {bad}")
PY
