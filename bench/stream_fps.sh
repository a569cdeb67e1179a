#!/usr/bin/env bash
# Streams: `cogstereo run` on the EuRoC folder with one taught entity (the board from
# one box on the first left frame, as the tests teach it), one thread, BEFORE and NOW back to
# back in the same script, RUNS times each (interleaved, so that both see the same load); then
# NOW's per-stage profile (`bench --stream`). Prints each run's summary median, its wall time and
# CPU time per frame (/usr/bin/time), their medians, and the load before and after.
#
#   bench/stream_fps.sh BEFORE_BINARY [NOW_BINARY] [EUROC_FOLDER]     (RUNS=3 by default)
set -euo pipefail
before=${1:?usage: bench/stream_fps.sh BEFORE_BINARY [NOW_BINARY] [EUROC_FOLDER]}
now=${2:-target/release/cogstereo}
data=${3:-../shared/data/euroc-micro}
runs=${RUNS:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

first=$(awk -F, '!/^#/ && NF > 1 { gsub(/[ \r]/, "", $2); print $2; exit }' "$data/mav0/cam0/data.csv")
"$now" learn --kb "$tmp/k.db" --label board --crop 627,186,52,69 "$data/mav0/cam0/data/$first" >/dev/null
echo "nproc $(nproc); load before: $(uptime)"
for i in $(seq "$runs"); do
  for name in before now; do
    bin=$before
    [ "$name" = now ] && bin=$now
    RAYON_NUM_THREADS=1 /usr/bin/time -f "%e %U %S" -o "$tmp/time" \
      "$bin" run --kb "$tmp/k.db" --json "$data" | tail -n 1 >"$tmp/summary"
    python3 - "$name" "$i" "$tmp/summary" "$tmp/time" >>"$tmp/rows" <<'PY'
import json, sys
name, i, summary, timing = sys.argv[1:]
s = json.load(open(summary))["summary"]
wall, user, sys_ = map(float, open(timing).read().split()[-3:])
n = s["processed"]
print(json.dumps({"name": name, "run": int(i), "processed": n, "frames": s["frames"],
                  "median": s["ms_per_frame"]["median"], "wall": 1e3 * wall / n, "cpu": 1e3 * (user + sys_) / n}))
PY
    tail -n 1 "$tmp/rows"
  done
done
python3 - "$tmp/rows" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
med = {}
for name in ("before", "now"):
    r = [x for x in rows if x["name"] == name]
    med[name] = {k: statistics.median(x[k] for x in r) for k in ("median", "wall", "cpu")}
    print(f"{name}: {r[0]['processed']} of {r[0]['frames']} frames; medians of {len(r)} runs: summary median "
          f"{med[name]['median']:.1f} ms/frame, wall {med[name]['wall']:.1f} ms/frame, CPU {med[name]['cpu']:.1f} ms/frame")
for k in ("median", "wall", "cpu"):
    print(f"now / before, {k}: {med['now'][k] / med['before'][k]:.2f}")
PY
RAYON_NUM_THREADS=1 "$now" bench --stream "$data" --kb "$tmp/k.db" --threads 1 --runs "$runs"
echo "load after: $(uptime)"
