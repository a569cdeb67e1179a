#!/usr/bin/env python3
"""OpenCV baselines on exactly the windows that `cogstereo eval stereo` evaluates.

    bench/setup.sh                                   # once: bench/.venv with numpy + OpenCV
    target/release/cogstereo eval stereo --dataset DIR --export-windows windows.json
    bench/.venv/bin/python bench/compare_opencv.py --dataset DIR --windows windows.json --ours
    bench/.venv/bin/python bench/compare_opencv.py --detection --dataset /work/shared/data/euroc-micro --ours

Methods (same disparity range as ours: 0..=max disparity, from --max-disparity or calib.txt's
ndisp, else 64):

- ``opencv-tm-ccoeff-normed``: ``cv2.matchTemplate`` with ``TM_CCOEFF_NORMED`` of the grey left
  window (``cv2.cvtColor(BGR2GRAY)``, uint8) along the same rows of the grey right image, over
  x - d for d = 0..=max disparity (windows stay inside the image); the disparity is the arg-max,
  the possibility the best correlation clamped to [0, 1].
- ``opencv-sgbm-median``: one dense ``cv2.StereoSGBM`` map of the colour pair (parameters in
  ``SGBM_PARAMS`` below: block size 5, 3-way mode, penalties as in OpenCV's sample
  ``stereo_match.py``); a window's disparity is the median of the map's valid pixels (>= minDisparity) inside
  it. A window with no valid pixel predicts 0 (counted, reported as ``sgbm_windows_without_valid``).
  SGBM reports no possibility (AUC null).

Metrics follow ``crates/cogstereo-eval/src/metrics.rs``: bad-1/2/4 (% of windows whose absolute
error exceeds 1, 2, 4 px), MAE and median AE, "explained" (% of a window's valid ground-truth
pixels within 2 px of the prediction, averaged over windows), the possibility's ROC AUC at
telling correct (error <= 2 px) from wrong matches (midranks for ties), ms per window.

``--ours`` also runs ``cogstereo eval stereo --windows ... --json`` in the same run and prints
one table with our methods and OpenCV's side by side (``--json`` prints it as JSON instead);
``--ours-json FILE`` reads a saved run of it instead of running it again.
``--timing`` times instead of scoring, with no windows file: in one run it times
OpenCV's SGBM dense map of the pair and ``matchTemplate`` (``TM_CCOEFF_NORMED``) of one 64 x 64
window over its band of 64 disparities (the window ``cogstereo bench`` matches: the image centre,
moved right until all 64 disparities fit), then runs ``cogstereo bench --json`` on the same
folder, and prints each of our stages beside the OpenCV figure it compares with and their ratio
(``--runs``, ``--threads``; ``--json`` prints it all as JSON). OpenCV runs on one thread
(``cv2.setNumThreads``) unless ``--threads`` says otherwise, like ours.

``--detection`` (code in ``bench/detection_opencv.py``) evaluates detection on a sequence
instead, with no windows file, like ``cogstereo eval detection --dataset DIR``: an entity is taught
from ONE box on the first frame and searched for in every other frame. The sequence is told by the
folder's contents: ``euroc-board`` (EuRoC ``mav0/cam0/data.csv`` + ``board_truth.json``; truth = each
frame's ``bbox``) or ``opencv-chessboard`` (``left*.jpg`` + ``corners.json``; truth = the bounding box
of the image's corners). The teach box is the first frame's truth box rounded to whole pixels.

- ``opencv-tm-multiscale``: the grey (``IMREAD_GRAYSCALE``) teach box of the teach frame as a template,
  resized (``INTER_AREA`` down, ``INTER_LINEAR`` up; built once at teach time) to 15 scales
  2^(k/7), k = -7..7 (0.5x to 2.0x, ratio 1.104, 1.0 included; scales where the template exceeds the
  frame are skipped); ``cv2.matchTemplate(frame, template, TM_CCOEFF_NORMED)`` at each; the best score
  over all scales and positions gives the one box per frame (its possibility: the score clamped to
  [0, 1]). Timed per frame without and with ``cv2.imread``.

Metrics: ``found_pct`` (% of evaluated frames whose best box has IoU >= 0.5 with the truth),
``false_per_frame`` (mean number of returned boxes per frame with IoU < 0.5: OpenCV's one box when it
misses), ``mean_iou`` of the best box (0 where none), ms per frame median and p95 (NumPy's linear
percentile). ``--ours`` runs ``cogstereo eval detection --dataset DIR --json`` and checks that it
taught on the same frame and box and evaluated the same frames; ``--ours-json FILE`` reads a saved
run; both print one table with our methods and OpenCV's row (``--json``: the combined result in our
JSON shape, OpenCV as one more entry of ``methods``, plus ``opencv`` with the version and scales).
``--tracking`` (code in ``bench/tracking_opencv.py``) runs OpenCV's MIL, KCF and CSRT trackers (those the
installed OpenCV has) on a video with a box per frame (OTB: ``img/`` and ``groundtruth_rect.txt``),
initialised on frame 1's box, beside ``cogstereo eval detection --dataset DIR`` (``--ours``).

``--per-frame`` adds a table of every frame's truth and boxes; ``--overlay DIR`` writes one PNG per
evaluated frame (truth green, OpenCV red, ours blue); ``--threads`` sets OpenCV's threads (1).

``--annotations FILE --teach-frames A-B [--test-frames C-D] [--min-size 12]`` (code and its protocol
in ``bench/annotations_opencv.py``): HOG + linear SVM with mined negatives and multi-scale template
matching, trained on every box of the teaching frames of a COCO file, scored as ``cogstereo eval
detection --annotations`` scores (COCO AP50, AP50:95, recall at one false box per frame);
``--ours`` runs that command on the same split, ``--ours-json FILE`` reads its saved ``--json``.

``--rig``, with a chessboard or EuRoC folder as ``--dataset`` and no windows file:
OpenCV's NCC and SGBM median on the windows of ``cogstereo eval rig``, rebuilt from the data with
OpenCV alone, scored by the depth of the window centre; ``--ours`` adds ``cogstereo eval rig``'s
rows (see ``bench/rig_opencv.py``).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

import cv2
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_COGSTEREO = os.path.join(REPO, "target", "release", "cogstereo")
DEFAULT_MAX_DISPARITY = 64
CORRECT_PX = 2.0
BAD_THRESHOLDS = (1.0, 2.0, 4.0)
# SGBM: penalties as in OpenCV's samples/python/stereo_match.py (P1 = 8 * 3 * b^2, P2 = 32 * 3 * b^2),
# block size 5, the 3-way mode; numDisparities is the range rounded up to a multiple of 16.
SGBM_BLOCK = 5
SGBM_PARAMS = dict(
    minDisparity=0,
    blockSize=SGBM_BLOCK,
    P1=8 * 3 * SGBM_BLOCK**2,
    P2=32 * 3 * SGBM_BLOCK**2,
    disp12MaxDiff=1,
    preFilterCap=63,
    uniquenessRatio=10,
    speckleWindowSize=100,
    speckleRange=2,
    mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
)
SGBM_FIXED_POINT = 16.0  # StereoSGBM returns disparities * 16 as int16
SPLITS = (("all", None), ("edge", True), ("no_edge", False))


def read_pfm(path):
    """A PFM file as a float32 array, rows top to bottom (inf = no ground truth)."""
    with open(path, "rb") as f:
        data = f.read()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        start = pos
        while not data[pos : pos + 1].isspace():
            pos += 1
        fields.append(data[start:pos].decode("ascii"))
    magic, width, height, scale = fields[0], int(fields[1]), int(fields[2]), float(fields[3])
    channels = {"Pf": 1, "PF": 3}[magic]
    dtype = "<f4" if scale < 0 else ">f4"
    count = width * height * channels
    arr = np.frombuffer(data, dtype=dtype, count=count, offset=pos + 1).astype(np.float32)
    arr = arr.reshape(height, width, channels)[::-1, :, 0]
    return np.where(np.isfinite(arr), arr, np.inf)


def read_ground_truth(args):
    if args.gt_png:
        raw = cv2.imread(args.gt_png, cv2.IMREAD_UNCHANGED).astype(np.float64)
        if raw.ndim == 3:
            raw = raw[:, :, 0]
        return np.where(raw == 0, np.inf, raw / args.gt_scale)
    return read_pfm(os.path.join(args.dataset, "disp0.pfm"))


def calib_ndisp(dataset):
    path = os.path.join(dataset, "calib.txt")
    if not os.path.exists(path):
        return None
    for line in open(path):
        key, _, value = line.partition("=")
        if key.strip() == "ndisp":
            return int(float(value))
    return None


def midrank_auc(positives, negatives):
    """ROC AUC with ties counting one half (Mann-Whitney U with midranks); None without both."""
    if len(positives) == 0 or len(negatives) == 0:
        return None
    values = np.concatenate([positives, negatives]).astype(np.float64)
    order = np.argsort(values, kind="mergesort")
    ranks = np.empty(len(values))
    sorted_vals = values[order]
    i = 0
    while i < len(values):
        j = i
        while j + 1 < len(values) and sorted_vals[j + 1] == sorted_vals[i]:
            j += 1
        ranks[order[i : j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    n_p, n_n = len(positives), len(negatives)
    return float((ranks[:n_p].sum() - n_p * (n_p + 1) / 2.0) / (n_p * n_n))


def summarise(windows, gt_map, preds, possibilities, millis):
    """The JSON form of one method, as `cogstereo eval stereo --json` writes it."""
    errors = np.array([abs(p - w["gt"]) for p, w in zip(preds, windows)])
    explained = []
    for p, w in zip(preds, windows):
        x, y, ww, hh = w["rect"]
        g = gt_map[y : y + hh, x : x + ww]
        g = g[np.isfinite(g)]
        explained.append(100.0 * np.mean(np.abs(g - p) <= CORRECT_PX) if g.size else 0.0)
    explained = np.array(explained)
    out = {}
    for name, edge in SPLITS:
        sel = np.array([edge is None or w["edge"] == edge for w in windows])
        e = errors[sel]
        if e.size == 0:
            out[name] = None
            continue
        out[name] = {
            **{f"bad{int(t)}": float(100.0 * np.mean(e > t)) for t in BAD_THRESHOLDS},
            "mae": float(np.mean(e)),
            "median_ae": float(np.median(e)),
            "explained": float(np.mean(explained[sel])),
        }
    out["ms_per_window"] = float(np.mean(millis)) if len(millis) else 0.0
    correct = errors <= CORRECT_PX
    out["possibility_auc"] = (
        None
        if possibilities is None
        else midrank_auc(np.array(possibilities)[correct], np.array(possibilities)[~correct])
    )
    return out


def run_tm(left_grey, right_grey, windows, max_d):
    preds, poss, millis = [], [], []
    for w in windows:
        x, y, ww, hh = w["rect"]
        start = time.perf_counter()
        tpl = left_grey[y : y + hh, x : x + ww]
        x0 = max(0, x - max_d)
        strip = right_grey[y : y + hh, x0 : x + ww]
        res = cv2.matchTemplate(strip, tpl, cv2.TM_CCOEFF_NORMED)[0]
        i = int(np.argmax(res))
        millis.append(1e3 * (time.perf_counter() - start))
        preds.append(float(x - (x0 + i)))
        poss.append(float(min(max(res[i], 0.0), 1.0)))
    return preds, poss, millis


def run_sgbm(left, right, windows, max_d):
    num = int(math.ceil(max(max_d, 1) / 16.0) * 16)
    sgbm = cv2.StereoSGBM_create(numDisparities=num, **SGBM_PARAMS)
    start = time.perf_counter()
    dense = sgbm.compute(left, right).astype(np.float32) / SGBM_FIXED_POINT
    dense_ms = 1e3 * (time.perf_counter() - start)
    valid = dense >= SGBM_PARAMS["minDisparity"]
    preds, empty = [], 0
    for w in windows:
        x, y, ww, hh = w["rect"]
        v = dense[y : y + hh, x : x + ww][valid[y : y + hh, x : x + ww]]
        if v.size == 0:
            empty += 1
            preds.append(0.0)
        else:
            preds.append(float(np.median(v)))
    # The dense map's time shared over the windows.
    millis = [dense_ms / max(len(windows), 1)] * len(windows)
    return preds, millis, empty, num


def run_ours(args, max_d):
    cmd = [args.cogstereo, "eval", "stereo", "--dataset", args.dataset, "--windows", args.windows]
    cmd += ["--json", "--max-disparity", str(max_d), "--methods", args.methods]
    if args.gt_png:
        cmd += ["--gt-png", args.gt_png, "--gt-scale", str(args.gt_scale)]
    print("running: " + " ".join(cmd), file=sys.stderr)
    done = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True)
    return json.loads(done.stdout)


def fmt(v, decimals):
    return "-" if v is None else f"{v:.{decimals}f}"


def table(result):
    rows = [
        "| method | bad-2 all % | bad-2 edge % | bad-2 non-edge % | bad-1 all % | bad-4 all % | MAE px "
        "| explained % | possibility AUC | ms/window |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, m in result["methods"].items():
        split = lambda s, k: None if m.get(s) is None else m[s][k]  # noqa: E731
        rows.append(
            f"| {name} | {fmt(split('all', 'bad2'), 1)} | {fmt(split('edge', 'bad2'), 1)} "
            f"| {fmt(split('no_edge', 'bad2'), 1)} | {fmt(split('all', 'bad1'), 1)} | {fmt(split('all', 'bad4'), 1)} "
            f"| {fmt(split('all', 'mae'), 2)} | {fmt(split('all', 'explained'), 1)} "
            f"| {fmt(m.get('possibility_auc'), 3)} | {fmt(m.get('ms_per_window'), 2)} |"
        )
    return "\n".join(rows) + "\n"


TIMING_RUNS = 11
TIMING_WINDOW = 64
# Our stages and the OpenCV figure each one is set beside.
TIMING_PAIRS = (
    ("locate", "sgbm-dense"),
    ("prepare", "sgbm-dense"),
    ("match-voting", "match-template-64"),
    ("match-zncc", "match-template-64"),
    ("match-forward", "match-template-64"),
    ("match-inverse", "match-template-64"),
    ("floor", "sgbm-dense"),
)


def median_ms(fn, runs):
    """Median, min and max wall time of `fn` in ms, after one warm-up call."""
    fn()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - start))
    times.sort()
    return {"median_ms": times[len(times) // 2], "min_ms": times[0], "max_ms": times[-1], "runs": runs}


def timing_window(width, height, max_d):
    """The window `cogstereo bench` matches (benches/common/workload.rs, Workload::match_window)."""
    side = min(TIMING_WINDOW, width, height)
    x = max((width - side) // 2, min(max_d, width - side))
    return x, (height - side) // 2, side


def run_timing(args):
    max_d = args.max_disparity or calib_ndisp(args.dataset) or DEFAULT_MAX_DISPARITY
    left = cv2.imread(os.path.join(args.dataset, "im0.png"), cv2.IMREAD_COLOR)
    right = cv2.imread(os.path.join(args.dataset, "im1.png"), cv2.IMREAD_COLOR)
    if left is None or right is None:
        sys.exit(f"compare_opencv.py: cannot read im0.png / im1.png in {args.dataset}")
    cv2.setNumThreads(args.threads)
    left_grey = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY)
    right_grey = cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
    num = int(math.ceil(max(max_d, 1) / 16.0) * 16)
    sgbm = cv2.StereoSGBM_create(numDisparities=num, **SGBM_PARAMS)
    x, y, side = timing_window(left.shape[1], left.shape[0], max_d)
    tpl = left_grey[y : y + side, x : x + side]
    band = right_grey[y : y + side, max(0, x - max_d) : x + side]
    opencv = {
        "sgbm-dense": median_ms(lambda: sgbm.compute(left, right), args.runs),
        "match-template-64": median_ms(lambda: cv2.matchTemplate(band, tpl, cv2.TM_CCOEFF_NORMED), args.runs),
    }
    cmd = [args.cogstereo, "bench", "--json", "--dataset", args.dataset]
    cmd += ["--runs", str(args.runs), "--threads", str(args.threads)]
    print("running: " + " ".join(cmd), file=sys.stderr)
    ours = json.loads(subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout)
    rows = []
    for stage, reference in TIMING_PAIRS:
        if stage in ours["stages"]:
            a, b = ours["stages"][stage]["median_ms"], opencv[reference]["median_ms"]
            rows.append({"ours": stage, "ours_ms": a, "opencv": reference, "opencv_ms": b, "ratio": a / b})
    result = {
        "dataset": os.path.basename(os.path.normpath(args.dataset)),
        "threads": args.threads,
        "window": [x, y, side, side],
        "max_disparity": max_d,
        "opencv_version": cv2.__version__,
        "opencv": opencv,
        "ours": ours,
        "ratios": rows,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"{result['dataset']}: {args.threads} thread(s), median of {args.runs} runs, disparities 0..={max_d}, "
        f"window {result['window']}, OpenCV {cv2.__version__}\n"
    )
    print("| ours | ms | OpenCV | ms | ours / OpenCV |")
    print("|---|---:|---|---:|---:|")
    for r in rows:
        print(f"| {r['ours']} | {r['ours_ms']:.3f} | {r['opencv']} | {r['opencv_ms']:.3f} | {r['ratio']:.2f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--dataset", help="Middlebury 2014 folder (im0.png, im1.png, disp0.pfm); a sequence with --detection"
    )
    ap.add_argument(
        "--annotations", help="COCO JSON: HOG + linear SVM and template matching on labelled frames (bench/annotations_opencv.py)"
    )
    ap.add_argument("--teach-frames", help="--annotations: the teaching frames A-B (numbered from 1)")
    ap.add_argument("--test-frames", help="--annotations: the test frames C-D (default: every frame after the teaching ones)")
    ap.add_argument("--min-size", type=int, default=12, help="--annotations: truth boxes under this many px a side are ignored")
    ap.add_argument(
        "--windows", help="windows JSON from `cogstereo eval stereo --export-windows` (not with --timing, --detection)"
    )
    ap.add_argument("--max-disparity", type=int, help="default: calib.txt's ndisp, else 64")
    ap.add_argument("--gt-png", help="ground truth PNG instead of disp0.pfm (disparity = value / --gt-scale)")
    ap.add_argument("--gt-scale", type=float, default=1.0)
    ap.add_argument(
        "--ours", action="store_true", help="also run cogstereo eval stereo on the same windows (eval detection with --detection)"
    )
    ap.add_argument(
        "--ours-json", help="instead of --ours: a saved `cogstereo eval stereo --windows W --json` (eval detection) output"
    )
    ap.add_argument("--cogstereo", default=DEFAULT_COGSTEREO, help="the cogstereo binary (default: release build)")
    ap.add_argument("--methods", default="all", help="our methods for --ours (comma-separated)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a markdown table")
    ap.add_argument("--report", help="also write the markdown table to this file")
    ap.add_argument("--timing", action="store_true", help="time OpenCV and `cogstereo bench` instead")
    ap.add_argument("--runs", type=int, default=TIMING_RUNS, help="--timing: timed runs per measurement")
    ap.add_argument("--threads", type=int, default=1, help="--timing, --detection: threads for OpenCV (and ours, --timing)")
    ap.add_argument("--detection", action="store_true", help="detection on a sequence instead")
    ap.add_argument("--per-frame", action="store_true", help="--detection: also print a table of every frame's boxes")
    ap.add_argument("--overlay", help="--detection: write one PNG per frame here (truth green, OpenCV red, ours blue)")
    ap.add_argument(
        "--tracking", action="store_true", help="OpenCV's MIL/KCF/CSRT trackers on a video with a box per frame: see bench/tracking_opencv.py"
    )
    ap.add_argument("--rig", action="store_true", help="3D on a raw rig (chessboard or EuRoC folder): see bench/rig_opencv.py")
    args = ap.parse_args()
    if args.annotations:
        if not args.teach_frames:
            ap.error("--annotations needs --teach-frames A-B")
        import annotations_opencv

        return annotations_opencv.main(args, emit)
    if not args.dataset:
        ap.error("--dataset is required (except with --annotations)")
    if args.timing and args.detection:
        ap.error("--timing and --detection are separate modes")
    if args.timing:
        return run_timing(args)
    if args.rig:
        import rig_opencv

        return rig_opencv.main(args, SGBM_PARAMS, SGBM_FIXED_POINT, emit)
    if args.tracking:
        import tracking_opencv

        return tracking_opencv.main(args)
    if args.detection:
        import detection_opencv

        return detection_opencv.main(args, emit)
    if not args.windows:
        ap.error("--windows is required (except with --timing, --detection, --rig)")

    max_d = args.max_disparity or calib_ndisp(args.dataset) or DEFAULT_MAX_DISPARITY
    windows = json.load(open(args.windows))
    left = cv2.imread(os.path.join(args.dataset, "im0.png"), cv2.IMREAD_COLOR)
    right = cv2.imread(os.path.join(args.dataset, "im1.png"), cv2.IMREAD_COLOR)
    if left is None or right is None:
        sys.exit(f"compare_opencv.py: cannot read im0.png / im1.png in {args.dataset}")
    gt_map = read_ground_truth(args)
    left_grey = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY)
    right_grey = cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)

    result = {"dataset": os.path.basename(os.path.normpath(args.dataset)), "windows": len(windows), "methods": {}}
    ours = None
    if args.ours:
        ours = run_ours(args, max_d)
    elif args.ours_json:
        ours = json.load(open(args.ours_json))
        if ours.get("windows") != len(windows):
            sys.exit(f"compare_opencv.py: {args.ours_json} has {ours.get('windows')} windows, {args.windows} has {len(windows)}")
    if ours is not None:
        result["default_method"] = ours.get("default_method")
        result["methods"].update(ours["methods"])
    preds, poss, millis = run_tm(left_grey, right_grey, windows, max_d)
    result["methods"]["opencv-tm-ccoeff-normed"] = summarise(windows, gt_map, preds, poss, millis)
    preds, millis, empty, num = run_sgbm(left, right, windows, max_d)
    result["methods"]["opencv-sgbm-median"] = summarise(windows, gt_map, preds, None, millis)
    result["opencv"] = {
        "version": cv2.__version__,
        "max_disparity": max_d,
        "sgbm_params": {**{k: v for k, v in SGBM_PARAMS.items() if k != "mode"}, "mode": "SGBM_3WAY", "numDisparities": num},
        "sgbm_windows_without_valid": empty,
    }
    md = (
        f"{result['dataset']}: {len(windows)} windows, {sum(w['edge'] for w in windows)} edge, "
        f"disparities 0..={max_d}, OpenCV {cv2.__version__}\n\n" + table(result)
    )
    emit(args, result, md)


def emit(args, result, md):
    """Prints the result as JSON (--json) or markdown, and writes the markdown to --report."""
    if args.json:
        print(json.dumps(result))
    else:
        print(md, end="")
    if args.report:
        with open(args.report, "w") as f:
            f.write(md)


if __name__ == "__main__":
    main()
