"""The ``--annotations`` mode of compare_opencv.py: OpenCV's trained and untrained detectors on the
split that ``cogstereo eval detection --annotations FILE --teach-frames A-B --test-frames C-D``
evaluates, scored with the same protocol (COCO AP, pycocotools' matching, 101 recall points).

Input: a COCO JSON file (``images`` in frame order from 1, ``annotations`` ``bbox`` [x, y, w, h],
``categories``). Every box of the teaching frames is a training sample of its label.

- ``hog-svm``: Dalal and Triggs' detector. OpenCV 5's wheel has neither ``HOGDescriptor`` nor
  ``cv2.ml``, so scikit-image's ``hog`` (9 bins, cells of ``HOG_CELL`` px, blocks of 2 x 2 cells,
  L2-Hys) and scikit-learn's ``LinearSVC`` (``C = SVM_C``, balanced class weights). Per label a
  window of the label's median aspect, short side ``HOG_SHORT`` px; positives = every teaching box
  resized to the window, plus its mirror; negatives =
  ``RANDOM_NEGATIVES`` random windows per frame of the teaching frames covering no box of the label
  (at the label's box sizes). The SVM, then ``MINING_ROUNDS``
  rounds of Dalal and Triggs' bootstrapping, as ours: the teaching frames are scanned and every box
  scoring above 0 that covers no labelled box of its label (shares less than ``ELSEWHERE_OVERLAP``
  of either's area, as ours) is added as a negative (at most ``MINED_PER_FRAME`` per frame), and the
  SVM is retrained. Detection: one HOG pyramid per frame shared by the labels, the grey frame
  upscaled ``UPSCALE`` times (so boxes down to ``HOG_SHORT / UPSCALE`` px are reachable) then shrunk
  by ``HOG_SCALE`` per level until a window passes twice the largest teaching box; windows stepped
  by one cell; score = the SVM margin, kept above 0; greedy NMS per label (IoU ``NMS_IOU``); at most
  100 boxes per frame (COCO).
- ``opencv-tm-multiscale``: every teaching box of a label as a grey template at scales
  ``TM_SCALES``; ``cv2.matchTemplate(TM_CCOEFF_NORMED)``; every local maximum above ``TM_FLOOR`` is a
  box scored by its correlation; greedy NMS per label over all templates.

Metrics (per label, as ours): AP at IoU 0.5 and mean AP over IoU 0.5:0.95, recall at IoU 0.5 with at
most one false box per test frame, ms per frame (median). Truth boxes under ``--min-size`` px on a
side are ignored (neither found nor missed), as are unmatched detections that small.
"""

import json
import os
import subprocess
import sys
import time

import cv2
import numpy as np

COCO_IOUS = [0.5 + 0.05 * i for i in range(10)]
MAX_DETECTIONS = 100
ELSEWHERE_OVERLAP = 0.25
NMS_IOU = 0.5
HOG_SHORT = 16
HOG_CELL = 4
HOG_SCALE = 1.1
UPSCALE = 1.25
SVM_C = 0.01
RANDOM_NEGATIVES = 100
MINING_ROUNDS = 2
MINED_PER_FRAME = 32
TM_SCALES = [0.8, 1.0, 1.25]
TM_FLOOR = 0.5
SEED = 7


def fail(message):
    sys.exit(f"compare_opencv.py: {message}")


def iou(a, b):
    ix = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    iy = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    if ix <= 0 or iy <= 0:
        return 0.0
    inter = ix * iy
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def containment(a, b):
    ix = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    iy = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    if ix <= 0 or iy <= 0:
        return 0.0
    return ix * iy / min(a[2] * a[3], b[2] * b[3])


def load(path):
    """Frames [(path, {label: [boxes]})] in file order, and the labels."""
    coco = json.load(open(path))
    base = os.path.dirname(os.path.abspath(path))
    cats = {c["id"]: c["name"] for c in coco["categories"]}
    index = {}
    frames = []
    for im in coco["images"]:
        index[im["id"]] = len(frames)
        frames.append((os.path.join(base, im["file_name"]), {}))
    for a in coco["annotations"]:
        x, y, w, h = a["bbox"]
        x0, y0, x1, y1 = round(x), round(y), round(x + w), round(y + h)
        frames[index[a["image_id"]]][1].setdefault(cats[a["category_id"]], []).append([x0, y0, x1 - x0, y1 - y0])
    return frames, sorted(set(cats.values()))


def frame_range(text, count):
    a, _, b = text.partition("-")
    first, last = int(a), int(b or a)
    if first < 1 or last < first or last > count:
        fail(f"frames {text}: expected A-B within 1-{count}")
    return first, last


def nms(boxes, scores, iou_max=NMS_IOU):
    order = np.argsort(-np.asarray(scores), kind="stable")
    keep = []
    for i in order:
        if all(iou(boxes[i], boxes[j]) <= iou_max for j in keep):
            keep.append(i)
    return [(boxes[i], float(scores[i])) for i in keep]


# --- Average precision, as crates/cogstereo-eval/src/detection/average_precision.rs (pycocotools).


def match_image(truths, dets, thr):
    """truths [(box, ignored)], dets [(box, score, small)] -> [(score, hit)] of counted dets."""
    dets = sorted(dets, key=lambda d: -d[1])[:MAX_DETECTIONS]
    truths = sorted(truths, key=lambda t: t[1])
    taken = [False] * len(truths)
    out = []
    for box, score, small in dets:
        best, m = min(thr, 1 - 1e-10), None
        for g, (t, ignored) in enumerate(truths):
            if taken[g]:
                continue
            if m is not None and not truths[m][1] and ignored:
                break
            o = iou(box, t)
            if o < best:
                continue
            best, m = o, g
        if m is not None:
            taken[m] = True
            if not truths[m][1]:
                out.append((score, True))
        elif not small:
            out.append((score, False))
    return out


def average_precision(images, thr):
    """(AP, hits in score order, counted truths) over images [(truths, dets)]."""
    hits = [h for t, d in images for h in match_image(t, d, thr)]
    hits.sort(key=lambda h: -h[0])
    n = sum(1 for t, _ in images for _, ign in t if not ign)
    if n == 0:
        return None, hits, n
    tp = np.cumsum([1 if h else 0 for _, h in hits])
    fp = np.cumsum([0 if h else 1 for _, h in hits])
    rc = tp / n if len(hits) else np.array([])
    pr = tp / np.maximum(tp + fp, 1) if len(hits) else np.array([])
    pr = list(pr)
    for i in range(len(pr) - 1, 0, -1):
        pr[i - 1] = max(pr[i - 1], pr[i])
    q = []
    for r in np.linspace(0, 1, 101):
        i = int(np.searchsorted(rc, r, side="left"))
        q.append(pr[i] if i < len(pr) else 0.0)
    return float(np.mean(q)), hits, n


def label_metrics(images, frames):
    ap50, hits, n = average_precision(images, 0.5)
    aps = [average_precision(images, t)[0] for t in COCO_IOUS]
    recall = None
    if n:
        tp = fp = best = 0
        for _, h in hits:
            tp, fp = tp + h, fp + (not h)
            if fp <= frames:
                best = tp
        recall = best / n
    return {
        "ap50": ap50,
        "ap50_95": None if any(a is None for a in aps) else float(np.mean(aps)),
        "recall_at_1_false_per_frame": recall,
        "truths": n,
    }


# --- HOG + linear SVM (scikit-image's HOG, scikit-learn's LinearSVC: OpenCV 5 has neither HOG nor ml).


def window_cells(boxes):
    """The label's window in cells (rows, cols): its median aspect, short side HOG_SHORT px."""
    aspect = float(np.median([b[2] / b[3] for b in boxes]))
    short = HOG_SHORT // HOG_CELL
    if aspect >= 1:
        return short, max(short, round(short * aspect))
    return max(short, round(short / aspect)), short


def hog_blocks(grey):
    """HOG blocks of a whole image: (block rows, block cols, features per block)."""
    from skimage.feature import hog

    b = hog(grey, orientations=9, pixels_per_cell=(HOG_CELL, HOG_CELL), cells_per_block=(2, 2), feature_vector=False)
    return b.reshape(b.shape[0], b.shape[1], -1).astype(np.float32)


def window_vector(grey, box, cells):
    rows, cols = cells
    patch = crop_resized(grey, box, (cols * HOG_CELL, rows * HOG_CELL))
    return None if patch is None else hog_blocks(patch).ravel()


def crop_resized(grey, b, size):
    x, y, w, h = [int(v) for v in b]
    patch = grey[max(y, 0) : y + h, max(x, 0) : x + w]
    if patch.size == 0:
        return None
    return cv2.resize(patch, size, interpolation=cv2.INTER_AREA if w > size[0] else cv2.INTER_LINEAR)


def train_svm(pos, neg):
    from sklearn.svm import LinearSVC

    x = np.vstack([pos, neg])
    y = np.hstack([np.ones(len(pos)), np.zeros(len(neg))])
    svm = LinearSVC(C=SVM_C, class_weight="balanced", max_iter=20000, random_state=SEED)
    svm.fit(x, y)
    return svm.coef_.ravel().astype(np.float32), float(svm.intercept_[0])


def pyramid(grey, largest):
    """(scale, HOG blocks) of the frame upscaled UPSCALE times, then shrunk by HOG_SCALE until a
    window covers more than `largest` px of the frame."""
    levels = []
    scale = UPSCALE
    while True:
        size = (round(grey.shape[1] * scale), round(grey.shape[0] * scale))
        if min(size) < 2 * HOG_SHORT or HOG_SHORT / scale > largest:
            break
        levels.append((scale, hog_blocks(cv2.resize(grey, size, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR))))
        scale /= HOG_SCALE
    return levels


def best_after_nms(boxes, scores, keep_factor):
    """Greedy NMS over the `keep_factor * MAX_DETECTIONS` best boxes; at most MAX_DETECTIONS."""
    if not boxes:
        return []
    order = np.argsort(-np.asarray(scores))[: keep_factor * MAX_DETECTIONS]
    return nms([boxes[i] for i in order], [scores[i] for i in order])[:MAX_DETECTIONS]


def hog_detect(levels, model, threshold=0.0):
    """Every window scoring above `threshold`, greedy NMS, at most MAX_DETECTIONS."""
    rows, cols = model["cells"]
    br, bc = rows - 1, cols - 1
    w = model["w"].reshape(br, bc, -1)
    boxes, scores = [], []
    for scale, blocks in levels:
        if blocks.shape[0] < br or blocks.shape[1] < bc:
            continue
        out_r, out_c = blocks.shape[0] - br + 1, blocks.shape[1] - bc + 1
        score = np.full((out_r, out_c), model["b"], np.float32)
        for i in range(br):
            for j in range(bc):
                score += blocks[i : i + out_r, j : j + out_c] @ w[i, j]
        ys, xs = np.nonzero(score > threshold)
        for y, x in zip(ys, xs):
            boxes.append([round(x * HOG_CELL / scale), round(y * HOG_CELL / scale), round(cols * HOG_CELL / scale), round(rows * HOG_CELL / scale)])
            scores.append(float(score[y, x]))
    return best_after_nms(boxes, scores, 50)


def train_hog(label, teach, greys, levels, rng):
    boxes = [b for _, lab in teach for b in lab.get(label, [])]
    cells = window_cells(boxes)
    pos, neg = [], []
    for g, (_, lab) in zip(greys, teach):
        for b in lab.get(label, []):
            pos.append(window_vector(g, b, cells))
            pos.append(window_vector(cv2.flip(g, 1), [g.shape[1] - b[0] - b[2], b[1], b[2], b[3]], cells))
    sizes = [(b[2], b[3]) for b in boxes]
    for g, (_, lab) in zip(greys, teach):
        mine = lab.get(label, [])
        tries = count = 0
        while count < RANDOM_NEGATIVES and tries < 20 * RANDOM_NEGATIVES:
            tries += 1
            w, h = sizes[rng.integers(len(sizes))]
            x, y = rng.integers(0, g.shape[1] - w), rng.integers(0, g.shape[0] - h)
            cand = [int(x), int(y), int(w), int(h)]
            if all(containment(cand, m) < ELSEWHERE_OVERLAP for m in mine):
                neg.append(window_vector(g, cand, cells))
                count += 1
    pos, neg = np.asarray(pos), np.asarray(neg)
    model = {"cells": cells, "largest": 2 * max(max(b[2], b[3]) for b in boxes)}
    model["w"], model["b"] = train_svm(pos, neg)
    rounds = []
    for _ in range(MINING_ROUNDS):
        mined = []
        for g, lv, (_, lab) in zip(greys, levels, teach):
            mine = lab.get(label, [])
            found = [d for d, s in hog_detect(lv, model) if all(containment(d, m) < ELSEWHERE_OVERLAP for m in mine)]
            for d in found[:MINED_PER_FRAME]:
                v = window_vector(g, d, cells)
                if v is not None:
                    mined.append(v)
        rounds.append(len(mined))
        if not mined:
            break
        neg = np.vstack([neg, np.asarray(mined)])
        model["w"], model["b"] = train_svm(pos, neg)
    model.update({"positives": len(pos), "negatives": len(neg), "rounds": rounds})
    return model


# --- Multi-scale template matching.


def tm_templates(label, teach):
    out = []
    for p, lab in teach:
        g = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
        for x, y, w, h in lab.get(label, []):
            t = g[y : y + h, x : x + w]
            for s in TM_SCALES:
                size = (max(4, round(w * s)), max(4, round(h * s)))
                out.append(cv2.resize(t, size, interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR))
    return out


def tm_detect(grey, templates):
    boxes, scores = [], []
    for t in templates:
        th, tw = t.shape
        if th > grey.shape[0] or tw > grey.shape[1]:
            continue
        r = cv2.matchTemplate(grey, t, cv2.TM_CCOEFF_NORMED)
        peaks = (r >= TM_FLOOR) & (r == cv2.dilate(r, np.ones((3, 3), np.uint8)))
        ys, xs = np.nonzero(peaks)
        for y, x in zip(ys, xs):
            boxes.append([int(x), int(y), tw, th])
            scores.append(float(r[y, x]))
    return best_after_nms(boxes, scores, 20)


# --- The evaluation.


def evaluate(name, labels, test, detect, min_size):
    per_label = {l: [] for l in labels}
    ms = []
    for p, lab in test:
        t0 = time.perf_counter()
        grey = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
        found = detect(grey)
        ms.append((time.perf_counter() - t0) * 1e3)
        for l in labels:
            truths = [(b, min(b[2], b[3]) < min_size) for b in lab.get(l, [])]
            dets = [(d, s, min(d[2], d[3]) < min_size) for d, s in found[l]]
            per_label[l].append((truths, dets))
    out = []
    for l in labels:
        m = label_metrics(per_label[l], len(test))
        m["label"] = l
        m["detections"] = sum(len(d) for _, d in per_label[l])
        out.append(m)
    return {"method": name, "labels": out, "ms_per_frame": {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95))}}


def pct(v):
    return "-" if v is None else f"{100 * v:.1f}"


def table(methods):
    md = "| method | label | truth | detections | AP50 % | AP50:95 % | recall @ 1 false/frame % | ms / frame |\n"
    md += "|---|---|---:|---:|---:|---:|---:|---:|\n"
    for m in methods:
        for l in m["labels"]:
            md += (
                f"| {m['method']} | {l['label']} | {l['truths']} | {l['detections']} | {pct(l['ap50'])} | "
                f"{pct(l['ap50_95'])} | {pct(l['recall_at_1_false_per_frame'])} | {m['ms_per_frame']['median']:.0f} |\n"
            )
    return md


def run_ours(args):
    cmd = [args.cogstereo, "eval", "detection", "--annotations", args.annotations, "--teach-frames", args.teach_frames]
    if args.test_frames:
        cmd += ["--test-frames", args.test_frames]
    cmd += ["--min-size", str(args.min_size), "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        fail(f"{' '.join(cmd)} failed: {out.stderr.strip()}")
    return json.loads(out.stdout)


def ours_rows(reports):
    rows = []
    for r in reports:
        rows.append(
            {
                "method": f"cogstereo {r['method']}",
                "labels": [
                    {k: l[k] for k in ("label", "truths", "detections", "ap50", "ap50_95", "recall_at_1_false_per_frame")}
                    for l in r["labels"]
                ],
                "ms_per_frame": r["ms_per_frame"],
            }
        )
    return rows


def main(args, emit):
    cv2.setNumThreads(args.threads)
    frames, labels = load(args.annotations)
    a, b = frame_range(args.teach_frames, len(frames))
    c, d = frame_range(args.test_frames, len(frames)) if args.test_frames else (b + 1, len(frames))
    teach, test = frames[a - 1 : b], frames[c - 1 : d]
    labels = [l for l in labels if any(l in lab for _, lab in teach)]
    rng = np.random.default_rng(SEED)
    t0 = time.perf_counter()
    greys = [cv2.imread(p, cv2.IMREAD_GRAYSCALE) for p, _ in teach]
    largest = 2 * max(max(b[2], b[3]) for _, lab in teach for bs in lab.values() for b in bs)
    levels = [pyramid(g, largest) for g in greys]
    models = {l: train_hog(l, teach, greys, levels, rng) for l in labels}
    hog_train_s = time.perf_counter() - t0

    def hog_frame(grey):
        lv = pyramid(grey, largest)
        return {l: hog_detect(lv, models[l]) for l in labels}

    hog = evaluate("hog-svm (skimage + sklearn)", labels, test, hog_frame, args.min_size)
    hog["train_seconds"] = hog_train_s
    hog["training"] = {
        l: {"window_px": [m["cells"][1] * HOG_CELL, m["cells"][0] * HOG_CELL], **{k: m[k] for k in ("positives", "negatives", "rounds")}}
        for l, m in models.items()
    }
    templates = {l: tm_templates(l, teach) for l in labels}
    tm = evaluate("opencv-tm-multiscale", labels, test, lambda g: {l: tm_detect(g, templates[l]) for l in labels}, args.min_size)
    tm["templates"] = {l: len(t) for l, t in templates.items()}
    methods = [hog, tm]
    ours = None
    if args.ours:
        ours = run_ours(args)
    elif args.ours_json:
        ours = json.load(open(args.ours_json))
    if ours is not None:
        methods = ours_rows(ours) + methods
    result = {
        "annotations": args.annotations,
        "teach_frames": f"{a}-{b}",
        "test_frames": f"{c}-{d}",
        "min_size": args.min_size,
        "opencv": {"version": cv2.__version__, "threads": args.threads, "hog_short": HOG_SHORT, "hog_cell": HOG_CELL, "upscale": UPSCALE, "tm_scales": TM_SCALES},
        "methods": methods,
    }
    md = (
        f"{args.annotations}: taught on frames {a}-{b}, tested on {c}-{d}, boxes under {args.min_size} px ignored; "
        f"OpenCV {cv2.__version__}, {args.threads} thread(s)\n\n" + table(methods)
    )
    emit(args, result, md)
