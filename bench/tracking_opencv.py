"""OpenCV's trackers on a video with a box per frame (OTB layout), beside `cogstereo eval detection`.

    bench/.venv/bin/python bench/compare_opencv.py --tracking --dataset /work/shared/data/otb-crossing --ours

The folder holds ``img/`` (frames in name order) and ``groundtruth_rect.txt`` (one ``x y w h`` line
per frame, tabs, commas or spaces), as ``cogstereo eval detection --dataset DIR`` reads it. Each
tracker is initialised on frame 1's box (rounded to whole pixels, as ours is taught) and updated
on every later frame; a frame is found when the tracker's box has IoU >= 0.5 with the truth (a
frame where the tracker reports failure has no box). Trackers: MIL (``cv2.TrackerMIL``, in every
OpenCV build), KCF and CSRT (``cv2.TrackerKCF``, ``cv2.TrackerCSRT``: opencv-contrib only, under
``cv2`` or ``cv2.legacy``), each where the installed OpenCV has it; the missing ones are listed.
Ms per frame: the tracker's ``update`` alone (median), on ``--threads`` OpenCV threads (1).
``--ours`` runs ``cogstereo eval detection --dataset DIR --methods default --json`` in the same run
(``--ours-json FILE`` reads a saved one) and prints one table.
"""

import json
import os
import re
import statistics
import subprocess
import sys
import time

import cv2

FOUND_IOU = 0.5
TRACKERS = ["MIL", "KCF", "CSRT"]


def read_truth(path):
    boxes = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            v = [float(x) for x in re.split(r"[,\s]+", line.strip())]
            if len(v) != 4:
                sys.exit(f"{path} line {n}: expected x y w h")
            boxes.append(tuple(int(round(x)) for x in v))
    return boxes


def iou(a, b):
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    x0, y0 = max(ax, bx), max(ay, by)
    x1, y1 = min(ax + aw, bx + bw), min(ay + ah, by + bh)
    if x1 <= x0 or y1 <= y0:
        return 0.0
    inter = (x1 - x0) * (y1 - y0)
    return inter / (aw * ah + bw * bh - inter)


def make_tracker(name):
    """The tracker `name` of the installed OpenCV, or None."""
    for module in (cv2, getattr(cv2, "legacy", None)):
        if module is None:
            continue
        for attr in (f"Tracker{name}_create", f"Tracker{name}"):
            make = getattr(module, attr, None)
            if make is None:
                continue
            make = getattr(make, "create", make)
            try:
                return make()
            except (cv2.error, TypeError):
                continue
    return None


def run_tracker(name, frames, truth):
    tracker = make_tracker(name)
    if tracker is None:
        return None
    tracker.init(cv2.imread(frames[0], cv2.IMREAD_COLOR), truth[0])
    found, ious, times = 0, [], []
    for path, t in zip(frames[1:], truth[1:]):
        img = cv2.imread(path, cv2.IMREAD_COLOR)
        start = time.perf_counter()
        ok, box = tracker.update(img)
        times.append((time.perf_counter() - start) * 1e3)
        v = iou(tuple(int(round(x)) for x in box), t) if ok else 0.0
        ious.append(v)
        found += v >= FOUND_IOU
    n = len(truth) - 1
    return {
        "method": f"opencv-{name.lower()}",
        "evaluated": n,
        "found": found,
        "found_pct": 100.0 * found / n if n else 0.0,
        "mean_iou": sum(ious) / n if n else 0.0,
        "ms_per_frame_median": statistics.median(times) if times else 0.0,
    }


def main(args):
    cv2.setNumThreads(args.threads)
    truth = read_truth(os.path.join(args.dataset, "groundtruth_rect.txt"))
    img_dir = os.path.join(args.dataset, "img")
    frames = sorted(os.path.join(img_dir, f) for f in os.listdir(img_dir) if f.lower().endswith((".jpg", ".jpeg", ".png")))
    if len(frames) != len(truth):
        sys.exit(f"{args.dataset}: {len(truth)} boxes but {len(frames)} frames")
    rows, missing = [], []
    for name in TRACKERS:
        r = run_tracker(name, frames, truth)
        if r is None:
            missing.append(name)
        else:
            rows.append(r)
    ours = None
    if args.ours_json:
        ours = json.load(open(args.ours_json))
    elif args.ours:
        out = subprocess.run(
            [args.cogstereo, "eval", "detection", "--dataset", args.dataset, "--methods", "default", "--json"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        ours = json.loads(out.strip().splitlines()[-1])
    if ours is not None:
        for r in ours["results"]:
            rows.insert(0, {k: r[k] for k in ("method", "evaluated", "found", "found_pct", "mean_iou", "ms_per_frame_median")})
    result = {"video": os.path.basename(os.path.normpath(args.dataset)), "opencv": cv2.__version__, "missing": missing, "rows": rows}
    if args.json:
        print(json.dumps(result))
        return
    lines = [
        f"## Tracking: {result['video']} (OpenCV {cv2.__version__}; not in this build: {', '.join(missing) or 'none'})",
        "",
        "| method | found (IoU >= 0.5) | mean IoU | ms/frame (median) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['method']} | {r['found']}/{r['evaluated']} ({r['found_pct']:.1f}%) | {r['mean_iou']:.3f} | {r['ms_per_frame_median']:.1f} |"
        )
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.report:
        open(args.report, "w").write(text)
