"""The ``--detection`` mode of compare_opencv.py: OpenCV's baseline for
``cogstereo eval detection`` and the side-by-side table. Documented in compare_opencv.py's docstring.

An entity is taught from ONE box on the first frame of a sequence and searched for in the other
frames. Sequences (told apart by the folder's contents):

- ``euroc-board``: an EuRoC/ASL folder (``mav0/cam0/data.csv``, ``mav0/cam0/data/<t>.png``) with
  ``board_truth.json``; the truth of a frame is its ``bbox`` [x, y, w, h].
- ``opencv-chessboard``: OpenCV's stereo calibration sample (``left01.jpg`` ...) with
  ``corners.json``; the truth of an image is the bounding box of its corners (min/max x, y).

Teach frame = the first frame; teach box = the rounded truth box of that frame; the other frames are
evaluated against their truth boxes.
"""

import json
import os
import subprocess
import sys
import time

import cv2
import numpy as np

OPENCV_METHOD = "opencv-tm-multiscale"
IOU_FOUND = 0.5
TRUTH_TOLERANCE_PX = 0.01
# Template scales: geometric, 0.5x to 2.0x inclusive, 2^(k/7) for k = -7..7: 15 scales, ratio
# 2^(1/7) = 1.104 between neighbours, 1.0 exactly in the middle.
SCALE_MIN, SCALE_MAX, SCALE_STEPS = 0.5, 2.0, 15
SCALES = [float(s) for s in np.geomspace(SCALE_MIN, SCALE_MAX, SCALE_STEPS)]


def fail(message):
    sys.exit(f"compare_opencv.py: {message}")


def truth_box(points):
    """[x, y, w, h] of the bounding box of points (min/max x, y)."""
    a = np.asarray(points, dtype=np.float64)
    x0, y0 = a.min(axis=0)
    x1, y1 = a.max(axis=0)
    return [float(x0), float(y0), float(x1 - x0), float(y1 - y0)]


def load_sequence(dataset):
    """The sequence in `dataset`: its kind, frames [(name, path)] in order, truth boxes by name."""
    euroc_csv = os.path.join(dataset, "mav0", "cam0", "data.csv")
    chess_json = os.path.join(dataset, "corners.json")
    if os.path.exists(euroc_csv) and os.path.exists(os.path.join(dataset, "board_truth.json")):
        kind = "euroc-board"
        names = []
        for line in open(euroc_csv):
            line = line.strip()
            if line and not line.startswith("#"):
                names.append(line.split(",")[1].strip())
        frames = [(n, os.path.join(dataset, "mav0", "cam0", "data", n)) for n in names]
        board = json.load(open(os.path.join(dataset, "board_truth.json")))
        truth = {f["frame"]: [float(v) for v in f["bbox"]] for f in board["frames"]}
    elif os.path.exists(chess_json):
        kind = "opencv-chessboard"
        corners = json.load(open(chess_json))["corners"]
        names = sorted(n for n in os.listdir(dataset) if n.startswith("left") and n.endswith(".jpg"))
        frames = [(n, os.path.join(dataset, n)) for n in names]
        truth = {n: truth_box(corners[n]) for n in names if n in corners}
    else:
        fail(
            f"{dataset} is no detection sequence: expected mav0/cam0/data.csv + board_truth.json (EuRoC) "
            "or corners.json + left*.jpg (OpenCV chessboard)"
        )
    missing = [n for n, _ in frames if n not in truth]
    if missing:
        fail(f"{dataset}: no truth box for {len(missing)} frame(s), first {missing[0]}")
    if len(frames) < 2:
        fail(f"{dataset}: {len(frames)} frame(s); need a teach frame and at least one more")
    return kind, frames, truth


def iou(a, b):
    """Intersection over union of two [x, y, w, h] boxes (0 when either is missing)."""
    if a is None or b is None:
        return 0.0
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = a[2] * a[3] + b[2] * b[3] - inter
    return float(inter / union) if union > 0 else 0.0


def read_grey(path):
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None:
        fail(f"cannot read {path}")
    return img


def templates(teach_grey, rect):
    """(scale, template) for every scale in SCALES; built once at teach time, not timed per frame."""
    x, y, w, h = rect
    tpl = teach_grey[y : y + h, x : x + w]
    out = []
    for s in SCALES:
        size = (max(1, round(w * s)), max(1, round(h * s)))
        if size == (w, h):
            out.append((s, tpl.copy()))
        else:
            out.append((s, cv2.resize(tpl, size, interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)))
    return out


def search(frame, pyramid):
    """Best TM_CCOEFF_NORMED score over all scales and positions: (box, score, scale)."""
    best = (None, -np.inf, None)
    fh, fw = frame.shape
    for s, tpl in pyramid:
        th, tw = tpl.shape
        if th > fh or tw > fw:
            continue
        _, score, _, (bx, by) = cv2.minMaxLoc(cv2.matchTemplate(frame, tpl, cv2.TM_CCOEFF_NORMED))
        if score > best[1]:
            best = ([bx, by, tw, th], float(score), s)
    return best


def run_opencv(frames, truth, teach_rect):
    """OpenCV's per-frame results on frames[1:], taught on frames[0]."""
    pyramid = templates(read_grey(frames[0][1]), teach_rect)
    per_frame = []
    for name, path in frames[1:]:
        start = time.perf_counter()
        frame = read_grey(path)
        decoded = time.perf_counter()
        box, score, scale = search(frame, pyramid)
        end = time.perf_counter()
        v = iou(box, truth[name])
        per_frame.append(
            {
                "frame": name,
                "truth": truth[name],
                "best": box,
                "iou": v,
                "possibility": None if box is None else min(max(score, 0.0), 1.0),
                "false": int(box is not None and v < IOU_FOUND),
                "score": score,
                "scale": scale,
                "ms": 1e3 * (end - decoded),
                "ms_with_decode": 1e3 * (end - start),
            }
        )
    return per_frame


def ms_stats(values):
    # p95: NumPy's default (linear interpolation between closest ranks).
    return {"median": float(np.median(values)), "p95": float(np.percentile(values, 95))}


def summarise_opencv(per_frame):
    n = len(per_frame)
    return {
        "method": OPENCV_METHOD,
        "frames": n,
        "found_pct": 100.0 * sum(f["iou"] >= IOU_FOUND for f in per_frame) / n,
        "false_per_frame": sum(f["false"] for f in per_frame) / n,
        "mean_iou": float(np.mean([f["iou"] for f in per_frame])),
        "ms_per_frame": ms_stats([f["ms"] for f in per_frame]),
        "ms_per_frame_with_decode": ms_stats([f["ms_with_decode"] for f in per_frame]),
        "per_frame": per_frame,
    }


def run_ours(args):
    """`cogstereo eval detection --dataset DIR --json`, parsed; one-line exits when it cannot run."""
    if not os.path.exists(args.cogstereo):
        fail(f"{args.cogstereo} not found: build it (cargo build --release) or pass --cogstereo / --ours-json")
    cmd = [args.cogstereo, "eval", "detection", "--dataset", args.dataset, "--json"]
    print("running: " + " ".join(cmd), file=sys.stderr)
    done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        if "unrecognized subcommand" in done.stderr and "detection" in done.stderr:
            fail(f"{args.cogstereo} has no `eval detection`: build one that has it, or pass --ours-json FILE")
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        fail(f"`{' '.join(cmd)}` failed (exit {done.returncode}): {last}")
    try:
        return json.loads(done.stdout)
    except json.JSONDecodeError as e:
        fail(f"`{' '.join(cmd)}` printed no JSON object: {e}")


def check_ours(ours, source, teach_name, teach_rect, evaluated, truth):
    """Exits unless our run taught on the same frame and box and evaluated the same frames; warns
    where a frame's truth box differs from the one computed here."""
    if not isinstance(ours, dict) or not isinstance(ours.get("methods"), list) or not ours["methods"]:
        fail(f"{source}: expected an object with a non-empty \"methods\" list (cogstereo eval detection --json)")
    teach = ours.get("teach") or {}
    if teach.get("frame") != teach_name or list(teach.get("rect") or []) != list(teach_rect):
        fail(f"{source}: taught on {teach.get('frame')} {teach.get('rect')}, OpenCV on {teach_name} {teach_rect}")
    for m in ours["methods"]:
        names = [f.get("frame") for f in m.get("per_frame") or []]
        if names and sorted(names) != sorted(evaluated):
            fail(f"{source}: method {m.get('method')} evaluated {len(names)} frames, OpenCV {len(evaluated)} (different frames)")
        if m.get("frames") != len(evaluated):
            fail(f"{source}: method {m.get('method')} has {m.get('frames')} frames, OpenCV {len(evaluated)}")
        for f in m.get("per_frame") or []:
            t, u = f.get("truth"), truth.get(f.get("frame"))
            if t is None or u is None or max(abs(a - b) for a, b in zip(t, u)) > TRUTH_TOLERANCE_PX:
                print(
                    f"compare_opencv.py: warning: {source}: {m.get('method')} {f.get('frame')}: truth {t}, "
                    f"here {u if u is None else [round(v, 2) for v in u]}",
                    file=sys.stderr,
                )


def fmt(v, decimals):
    return "-" if v is None else f"{v:.{decimals}f}"


def ms(m, key, stat):
    return fmt((m.get(key) or {}).get(stat), 2)


def table(methods):
    rows = [
        "| method | frames | found % | false/frame | mean IoU | ms/frame median | ms/frame p95 "
        "| with decode median | with decode p95 |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m in methods:
        rows.append(
            f"| {m.get('method')} | {m.get('frames')} | {fmt(m.get('found_pct'), 1)} | {fmt(m.get('false_per_frame'), 2)} "
            f"| {fmt(m.get('mean_iou'), 3)} | {ms(m, 'ms_per_frame', 'median')} | {ms(m, 'ms_per_frame', 'p95')} "
            f"| {ms(m, 'ms_per_frame_with_decode', 'median')} | {ms(m, 'ms_per_frame_with_decode', 'p95')} |"
        )
    return "\n".join(rows) + "\n"


def box_str(b):
    return "-" if b is None else "[" + ", ".join(f"{v:.0f}" for v in b) + "]"


def per_frame_table(methods):
    """One row per evaluated frame: the truth, then each method's best box and IoU."""
    head = "| frame | truth |" + "".join(f" {m['method']} box | IoU |" for m in methods)
    rows = [head, "|---|---|" + "---|---:|" * len(methods)]
    by_frame = [{f["frame"]: f for f in m.get("per_frame") or []} for m in methods]
    for f in methods[-1]["per_frame"]:
        cells = [f["frame"], box_str(f["truth"])]
        for lookup in by_frame:
            g = lookup.get(f["frame"])
            found = g is not None and (g.get("iou") or 0.0) >= IOU_FOUND
            cells += ["-", "-"] if g is None else [box_str(g.get("best")), fmt(g.get("iou"), 3) + ("" if found else " miss")]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


# Overlay colours (BGR): truth green, OpenCV red, our methods blue / yellow / magenta.
TRUTH_COLOUR, OPENCV_COLOUR = (0, 200, 0), (0, 0, 255)
OURS_COLOURS = ((255, 128, 0), (0, 220, 255), (255, 0, 255))


def write_overlays(out_dir, frames, methods):
    """One PNG per evaluated frame: truth box green, OpenCV red, ours blue (then yellow, magenta)."""
    os.makedirs(out_dir, exist_ok=True)
    paths = dict(frames)
    lookups = [{f["frame"]: f for f in m.get("per_frame") or []} for m in methods]
    for f in methods[-1]["per_frame"]:
        img = cv2.cvtColor(read_grey(paths[f["frame"]]), cv2.COLOR_GRAY2BGR)
        x, y, w, h = f["truth"]
        cv2.rectangle(img, (round(x), round(y)), (round(x + w), round(y + h)), TRUTH_COLOUR, 2)
        ours_i = 0
        for m, lookup in zip(methods, lookups):
            g = lookup.get(f["frame"])
            if g is None or g.get("best") is None:
                continue
            if m["method"] == OPENCV_METHOD:
                colour = OPENCV_COLOUR
            else:
                colour, ours_i = OURS_COLOURS[ours_i % len(OURS_COLOURS)], ours_i + 1
            x, y, w, h = g["best"]
            cv2.rectangle(img, (round(x), round(y)), (round(x + w), round(y + h)), colour, 1)
        stem = os.path.splitext(f["frame"])[0]
        cv2.imwrite(os.path.join(out_dir, f"{stem}.png"), img)


def main(args, emit):
    cv2.setNumThreads(args.threads)
    kind, frames, truth = load_sequence(args.dataset)
    teach_name = frames[0][0]
    teach_rect = [round(v) for v in truth[teach_name]]
    evaluated = [n for n, _ in frames[1:]]
    ours = None
    if args.ours:
        ours, source = run_ours(args), f"{args.cogstereo} eval detection"
    elif args.ours_json:
        ours, source = json.load(open(args.ours_json)), args.ours_json
    if ours is not None:
        check_ours(ours, source, teach_name, teach_rect, evaluated, truth)
    opencv = summarise_opencv(run_opencv(frames, truth, teach_rect))
    result = {
        "dataset": os.path.basename(os.path.normpath(args.dataset)),
        "sequence": kind,
        "teach": {"frame": teach_name, "rect": teach_rect},
        "methods": (ours["methods"] if ours is not None else []) + [opencv],
        "opencv": {
            "version": cv2.__version__,
            "threads": args.threads,
            "scales": SCALES,
            "scale_ratio": SCALES[1] / SCALES[0],
            "match": "TM_CCOEFF_NORMED",
        },
    }
    md = (
        f"{result['dataset']} ({kind}): taught on {teach_name} {teach_rect}, {len(evaluated)} frames evaluated, "
        f"found = IoU >= {IOU_FOUND}; OpenCV {cv2.__version__}, {args.threads} thread(s), "
        f"{len(SCALES)} scales {SCALE_MIN}x..{SCALE_MAX}x (ratio {result['opencv']['scale_ratio']:.3f})\n\n"
        + table(result["methods"])
    )
    if args.per_frame:
        md += "\n" + per_frame_table(result["methods"])
    if args.overlay:
        write_overlays(args.overlay, frames, result["methods"])
    emit(args, result, md)
