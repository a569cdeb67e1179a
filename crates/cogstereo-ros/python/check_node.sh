#!/usr/bin/env bash
# The live node (issue 17) against a real Zenoh peer: PyPI's eclipse-zenoh publishes EuRoC's
# frames to `cogstereo node` over loopback and reads its detections back (live_node.py check).
# Run from the repository root with the release binary built:
#   crates/cogstereo-ros/python/check_node.sh EUROC_DIR
# Makes (or reuses) the venv .venv-ros with the packages of requirements.txt.
set -euo pipefail
data="${1:?usage: check_node.sh EUROC_DIR}"
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/venv.sh"
bin=${COGSTEREO_BIN:-target/release/cogstereo}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mav0="$data/mav0"
first=$(sed -n '2p' "$mav0/cam0/data.csv" | cut -d, -f2 | tr -d '\r ')
"$bin" learn --kb "$work/k.db" --label board --crop 627,186,52,69 "$mav0/cam0/data/$first" >/dev/null
echo "== cogstereo node on loopback, fed and read by PyPI's eclipse-zenoh"
"$venv/bin/python" "$here/live_node.py" check --bin "$bin" --data "$data" --kb "$work/k.db"
echo "live node: all checks passed"
