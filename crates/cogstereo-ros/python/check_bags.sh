#!/usr/bin/env bash
# ROS 2 bags (issue 17): PyPI's mcap-ros2-support writes EuRoC's frames as bags, cogstereo reads
# them (`run BAG.mcap`), writes its results (`--mcap-out`), and the same Python package decodes
# them. Run from the repository root with the release binary built:
#   crates/cogstereo-ros/python/check_bags.sh EUROC_DIR
# Makes (or reuses) the venv .venv-ros with the packages of requirements.txt.
set -euo pipefail
data="${1:?usage: check_bags.sh EUROC_DIR}"
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/venv.sh"
py="$venv/bin/python"
bin=target/release/cogstereo
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mav0="$data/mav0"
calib=(--calib "$mav0/cam0/sensor.yaml" --calib "$mav0/cam1/sensor.yaml")
first=$(sed -n '2p' "$mav0/cam0/data.csv" | cut -d, -f2 | tr -d '\r ')
"$bin" learn --kb "$work/k.db" --label board --crop 627,186,52,69 "$mav0/cam0/data/$first" >/dev/null
frames=$(grep -vc '^#' "$mav0/cam0/data.csv")

for kind in raw compressed; do
  flag=(); [ "$kind" = compressed ] && flag=(--compressed)
  echo "== bag of $kind images: written by mcap-ros2-support, read by cogstereo"
  "$py" "$here/euroc_bag.py" write "$work/$kind.mcap" --data "$data" "${flag[@]}"
  "$bin" run --kb "$work/k.db" --json --left-topic /cam0/image_raw --right-topic /cam1/image_raw \
    "${calib[@]}" --mcap-out "$work/$kind-out.mcap" "$work/$kind.mcap" > "$work/$kind.jsonl"
  summary=$(tail -n 1 "$work/$kind.jsonl")
  echo "$summary" | "$py" -c 'import json,sys; s=json.load(sys.stdin)["summary"]; print("cogstereo: %d of %d frames, %d skipped, %d track(s), %.1f ms median" % (s["processed"], s["frames"], len(s["skipped"]), s["tracks"], s["ms_per_frame"]["median"]))'
  processed=$(echo "$summary" | "$py" -c 'import json,sys; print(json.load(sys.stdin)["summary"]["processed"])')
  [ "$processed" = "$frames" ] || { echo "error: $processed of $frames frames processed" >&2; exit 1; }
  echo "== its --mcap-out, decoded by mcap-ros2-support"
  "$py" "$here/euroc_bag.py" check "$work/$kind-out.mcap" --frames "$frames" --min-found $((frames * 9 / 10)) \
    --truth "$data/board_truth.json"
done

echo "== bad input: malformed CDR, an unknown encoding, a size mismatch: counted, skipped, reported"
"$py" "$here/euroc_bag.py" write "$work/bad.mcap" --data "$data" --bad
"$bin" run --kb "$work/k.db" --json --left-topic /cam0/image_raw --right-topic /cam1/image_raw \
  "${calib[@]}" "$work/bad.mcap" | tail -n 1 > "$work/bad.json"
"$py" - "$work/bad.json" "$frames" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["summary"]
reasons = {k["frame"]: k["reason"] for k in s["skipped"]}
print(f"cogstereo: {s['processed']} of {s['frames']} frames, skipped: {reasons}")
want = {10: "malformed CDR", 20: "yuv422", 30: "size mismatch"}
bad = [f"frame {f}: expected '{w}', got '{reasons.get(f)}'" for f, w in want.items() if w not in (reasons.get(f) or "")]
if len(reasons) != 3 or s["processed"] != int(sys.argv[2]) - 3 or bad:
    sys.exit("error: " + "; ".join(bad or [f"{len(reasons)} skipped, {s['processed']} processed"]))
PY

echo "== a bag without the named topics: one error naming the topics it has"
if "$bin" run --kb "$work/k.db" --left-topic /left --right-topic /right "$work/raw.mcap" 2> "$work/err.txt"; then
  echo "error: a bag without /left was accepted" >&2; exit 1
fi
cat "$work/err.txt"
grep -q "/cam0/image_raw" "$work/err.txt" && grep -q "/left" "$work/err.txt" && [ "$(wc -l < "$work/err.txt")" = 1 ]
echo "ROS 2 bags: all checks passed"
