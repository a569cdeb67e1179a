#!/usr/bin/env bash
# Peak memory and wall time of `cogstereo match` and `cogstereo locate --preset paper` on Middlebury
# Motorcycle scaled up, measured with `/usr/bin/time -v` (maximum resident set size,
# elapsed wall clock), the median of --runs runs of each command, for the binary under test and,
# when given, a baseline binary in the same run: their ratios, and whether both printed the same.
#
#   cargo build --release -p cogstereo-cli
#   bench/memory.sh target/release/cogstereo [BASELINE_BINARY]
#   bench/memory.sh --scales "1 3 4 5.7" --runs 3 --threads 1 target/release/cogstereo old/cogstereo
#
# Each scale s gets the pair resized by bench/scale_pair.py (bicubic, OpenCV from bench/.venv, or
# $PYTHON) under --work (default /tmp/cogstereo-memory; regenerated only when missing): 3 is
# 2223 x 1500 (3.3 MP), 4 is 2964 x 2000 (5.9 MP), 5.7 is 4224 x 2850 (12.0 MP). The window is
# Motorcycle's (300, 200, 64, 64) scaled, 900,600,192,192 at 3x, with 64 s disparities; `locate`
# uses a knowledge base of five entities taught (paper preset) from top-down cells of the scaled
# left image, and the scaled calib.txt. RAYON_NUM_THREADS is --threads (default 1: the time target is
# single-threaded). The baseline is skipped above --baseline-max-scale (default 4): its whole
# summed-area tables take 288 bytes per pixel per image, 7 GB at 12 MP.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
runs=3
scales="1 3 4"
threads=1
data="$here/../../shared/data/middlebury-motorcycle"
work="${TMPDIR:-/tmp}/cogstereo-memory"
baseline_max_scale=4
python="${PYTHON:-$here/.venv/bin/python}"
while [ $# -gt 0 ]; do
    case "$1" in
        --runs) runs="$2"; shift 2 ;;
        --scales) scales="$2"; shift 2 ;;
        --threads) threads="$2"; shift 2 ;;
        --data) data="$2"; shift 2 ;;
        --work) work="$2"; shift 2 ;;
        --baseline-max-scale) baseline_max_scale="$2"; shift 2 ;;
        -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
        *) break ;;
    esac
done
[ $# -ge 1 ] || { echo "usage: $0 [options] BINARY [BASELINE_BINARY]" >&2; exit 2; }
bin="$(realpath "$1")"
base="${2:+$(realpath "$2")}"
[ -x /usr/bin/time ] || { echo "needs /usr/bin/time (GNU time)" >&2; exit 2; }
[ -x "$python" ] || python=python3
mkdir -p "$work"

# n * s rounded, for window coordinates.
scaled() { awk -v n="$1" -v s="$2" 'BEGIN { printf "%d", n * s + 0.5 }'; }
# The median of the numbers on stdin.
median() { sort -g | awk '{ v[NR] = $1 } END { if (NR == 0) print "-"; else if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# a / b with two decimals, or "-".
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (a == "-" || b == "-" || b == 0) print "-"; else printf "%.2f", a / b }'; }

# run BINARY OUT_PREFIX ARGS...: `runs` runs; prints "median_MB median_s" (or "error"), keeps the
# last run's stdout in OUT_PREFIX.out and its stderr in OUT_PREFIX.err.
run() {
    local exe="$1" out="$2"; shift 2
    local rss=() secs=()
    for _ in $(seq "$runs"); do
        if ! RAYON_NUM_THREADS="$threads" /usr/bin/time -v -o "$out.time" "$exe" "$@" >"$out.out" 2>"$out.err"; then
            echo "error"
            return
        fi
        rss+=("$(awk -F': ' '/Maximum resident set size/ { printf "%.1f", $2 / 1024 }' "$out.time")")
        # Elapsed (wall clock) time (h:mm:ss or m:ss): 0:01.53
        secs+=("$(awk -F': ' '/Elapsed \(wall clock\)/ { n = split($2, t, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + t[i]; printf "%.3f", s }' "$out.time")")
    done
    echo "$(printf '%s\n' "${rss[@]}" | median) $(printf '%s\n' "${secs[@]}" | median)"
}

echo "# bench/memory.sh: $(date -u '+%Y-%m-%d %H:%M UTC'), $(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo '?'), $runs runs, RAYON_NUM_THREADS=$threads"
echo "# binary: $bin${base:+; baseline: $base}"
echo
echo "| scale | image | command | baseline MB | now MB | now / baseline | baseline s | now s | now / baseline | same output |"
echo "|---:|---|---|---:|---:|---:|---:|---:|---:|---|"
for s in $scales; do
    dir="$work/x$s"
    if [ ! -f "$dir/im1.png" ]; then
        "$python" "$here/scale_pair.py" --dataset "$data" --scale "$s" --out "$dir" >&2
    fi
    size="$(awk -F= '/^width/ { w = $2 } /^height/ { h = $2 } END { printf "%dx%d (%.1f MP)", w, h, w * h / 1e6 }' "$dir/calib.txt")"
    rect="$(scaled 300 "$s"),$(scaled 200 "$s"),$(scaled 64 "$s"),$(scaled 64 "$s")"
    maxd="$(scaled 64 "$s")"
    kb="$dir/paper.db"
    if [ ! -f "$kb" ]; then
        read -r width height < <(awk -F= '/^width/ { w = $2 } /^height/ { h = $2 } END { print w, h }' "$dir/calib.txt")
        # Five entities, each a cell of a top-down grid (dv rows x dh columns, k = dv dh <= 28)
        # that the paper preset samples, taught from the cell and four crops shifted by 2 s px
        # (the node gets a spread), so that `locate` detects it and has windows to match.
        for cell in "4 4 1 1" "3 5 1 2" "4 6 2 4" "5 5 3 1" "7 4 3 2"; do
            read -r dv dh row col <<<"$cell"
            x0=$((col * width / dh)); x1=$(((col + 1) * width / dh))
            y0=$((row * height / dv)); y1=$(((row + 1) * height / dv))
            d="$(scaled 2 "$s")"
            crops=()
            for shift in "0 0" "-$d 0" "$d 0" "0 -$d" "0 $d"; do
                read -r sx sy <<<"$shift"
                crops+=(--crop "$((x0 + sx)),$((y0 + sy)),$((x1 - x0)),$((y1 - y0))")
            done
            "$bin" learn --preset paper --kb "$kb" --label "cell-$dv-$dh-$row-$col" "${crops[@]}" \
                "$dir/im0.png" "$dir/im0.png" "$dir/im0.png" "$dir/im0.png" "$dir/im0.png" >/dev/null
        done
    fi
    pair=(--left "$dir/im0.png" --right "$dir/im1.png")
    declare -A commands=(
        ["match forward"]="match --preset paper --method forward --rect $rect --max-disparity $maxd --json"
        ["match inverse"]="match --preset paper --method inverse --rect $rect --max-disparity $maxd --json"
        ["match combined"]="match --preset paper --method combined --rect $rect --max-disparity $maxd --json"
        ["match voting"]="match --rect $rect --max-disparity $maxd --json"
        ["locate paper"]="locate --preset paper --kb $kb --calib $dir/calib.txt --json"
    )
    for name in "match forward" "match inverse" "match combined" "match voting" "locate paper"; do
        read -ra args <<<"${commands[$name]}"
        # shellcheck disable=SC2206
        now=($(run "$bin" "$work/now" "${args[@]}" "${pair[@]}"))
        before=("-" "-")
        same="-"
        if [ -n "$base" ] && awk -v s="$s" -v m="$baseline_max_scale" 'BEGIN { exit !(s <= m) }'; then
            # shellcheck disable=SC2206
            before=($(run "$base" "$work/base" "${args[@]}" "${pair[@]}"))
            if [ "${before[0]}" != error ] && [ "${now[0]}" != error ]; then
                cmp -s "$work/now.out" "$work/base.out" && same=yes || same=NO
            fi
        fi
        if [ "${now[0]}" = error ]; then
            now=("error: $(head -c 200 "$work/now.err" | tr '\n' ' ')" "-")
        fi
        echo "| $s | $size | $name | ${before[0]} | ${now[0]} | $(ratio "${now[0]}" "${before[0]}") | ${before[1]:--} | ${now[1]:--} | $(ratio "${now[1]:--}" "${before[1]:--}") | $same |"
    done
    unset commands
done
