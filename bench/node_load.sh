#!/usr/bin/env bash
# The live node under load: PyPI's eclipse-zenoh publishes EuRoC's pairs to
# `cogstereo node` at RATE Hz for SECONDS s over loopback (crates/cogstereo-ros/python/live_node.py
# load), and the node's summary tells what it processed, dropped (the slot of one replaced: the
# pipeline was behind) and the most images that ever waited. The baseline, in the same script:
# `cogstereo run` on the same folder, whose median ms per frame says how many pairs per second
# the pipeline can take; the node should process about min(RATE, 1000 / median) per second.
#
#   bench/node_load.sh [EUROC_FOLDER]          (RATE=20 SECONDS_RUN=60 by default; the venv .venv-ros)
set -euo pipefail
data=${1:-../shared/data/euroc-micro}
rate=${RATE:-20}
seconds=${SECONDS_RUN:-60}
bin=${COGSTEREO_BIN:-target/release/cogstereo}
venv="${ROS_VENV:-.venv-ros}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q -r crates/cogstereo-ros/python/requirements.txt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
first=$(awk -F, '!/^#/ && NF > 1 { gsub(/[ \r]/, "", $2); print $2; exit }' "$data/mav0/cam0/data.csv")
"$bin" learn --kb "$tmp/k.db" --label board --crop 627,186,52,69 "$data/mav0/cam0/data/$first" >/dev/null
echo "nproc $(nproc); load before: $(uptime)"
"$bin" run --kb "$tmp/k.db" --json "$data" | tail -n 1 > "$tmp/run.json"
"$venv/bin/python" crates/cogstereo-ros/python/live_node.py load --bin "$bin" --data "$data" --kb "$tmp/k.db" \
  --rate "$rate" --seconds "$seconds" | tail -n 1 > "$tmp/load.json"
python3 - "$tmp/run.json" "$tmp/load.json" <<'PY'
import json, sys
run = json.load(open(sys.argv[1]))["summary"]
load = json.load(open(sys.argv[2]))
n = load["node"]
median = run["ms_per_frame"]["median"]
capacity = min(load["rate_hz"], 1000.0 / median) * load["seconds"]
print(f"baseline: cogstereo run, {run['processed']} frames, {median:.1f} ms per frame (median): "
      f"at most {1000.0 / median:.1f} pairs/s")
print(f"node at {load['rate_hz']} Hz for {load['seconds']} s: {load['pairs_sent']} pairs sent in {load['send_seconds']} s; "
      f"{n['pairs']} paired, {n['processed']} processed, {n['dropped']} dropped, {n['unpaired']} unpaired, "
      f"{n['published']} published, {load['arrays_received']} Detection2DArray received")
print(f"processed / expected from the baseline: {n['processed']} / {capacity:.0f} = {n['processed'] / capacity:.2f}")
print(f"most images waiting at once: {n['max_waiting']} (bound 18); node RSS KiB first/last/max: {load['rss_kib_first_last_max']}")
PY
echo "load after: $(uptime)"
