"""`compare_opencv.py --rig`: OpenCV on the windows of `cogstereo eval rig`.

The protocol is rebuilt here from the data with OpenCV alone, as `crates/cogstereo-eval/src/rig.rs`
documents it:

- chessboard folder (``corners.json``): per pair, 48 x 48 windows centred on the four outermost
  inner corners; the truth is ``cv2.triangulatePoints`` of the undistorted left and right corners;
- EuRoC folder (``board_truth.json``): 50 frames spread evenly over the sequence, one 32 x 32
  window centred on ``cv2.projectPoints`` of the board centre ``centre_m``; the truth is that centre.

Both are rectified with ``cv2.stereoRectify`` (``CALIB_ZERO_DISPARITY``, alpha 0) and
``initUndistortRectifyMap`` + ``remap`` (bilinear); a window is centred on the rectified position
of its pixel (``undistortPoints`` with R1, P1) and the truth turned into the rectified frame
(R1 X). The disparity range is ours: 0..ceil(f B / 0.2 m), at most the width - 1.

- ``opencv-tm-ccoeff-normed``: ``matchTemplate`` (``TM_CCOEFF_NORMED``) of the grey window along
  the same rows; Z = f B / d at the arg-max.
- ``opencv-sgbm-median``: the median of a dense ``StereoSGBM`` map (``SGBM_PARAMS`` of
  compare_opencv.py, numDisparities the range rounded up to 16) over the window's valid pixels.

A window is right when |Z - Z_true| <= 3 % of Z_true. On the chessboard a second truth, the board
plane, is the corner's point on the least-squares plane of all the pair's triangulated corners,
along its ray from the left camera (as ``eval rig`` computes it). OpenCV reports no acceptance, so "wrong
but accepted" is ours only.
"""

import json
import math
import os
import re
import subprocess

import cv2
import numpy as np

DEPTH_TOLERANCE = 0.03
MIN_DEPTH_M = 0.2
CHESSBOARD_WINDOW = 48
EUROC_WINDOW = 32
EUROC_FRAMES = 50


def _sensor(path):
    """K, D, T_BS and the resolution of an EuRoC sensor.yaml (strict YAML parsers reject it)."""
    text = open(path).read()

    def flow(key):
        m = re.search(key + r":\s*\[([^\]]*)\]", text)
        return np.array([float(v) for v in m.group(1).replace("\n", " ").split(",")])

    t_bs = np.array([float(v) for v in re.search(r"data:\s*\[([^\]]*)\]", text, re.S).group(1).split(",")])
    fu, fv, cu, cv = flow("intrinsics")
    k = np.array([[fu, 0, cu], [0, fv, cv], [0, 0, 1.0]])
    w, h = flow("resolution")
    return k, flow("distortion_coefficients"), t_bs.reshape(4, 4), (int(w), int(h))


def load(dataset):
    """The rig (M1 D1 M2 D2 R T, size), the image pairs and the windows (pair, raw centre, truth)."""
    if os.path.exists(os.path.join(dataset, "corners.json")):
        fs = cv2.FileStorage(os.path.join(dataset, "intrinsics.yml"), cv2.FILE_STORAGE_READ)
        m1, d1, m2, d2 = (fs.getNode(k).mat() for k in ("M1", "D1", "M2", "D2"))
        fs = cv2.FileStorage(os.path.join(dataset, "extrinsics.yml"), cv2.FILE_STORAGE_READ)
        r, t = fs.getNode("R").mat(), fs.getNode("T").mat()
        doc = json.load(open(os.path.join(dataset, "corners.json")))
        cols, rows = doc["pattern_inner_corners"]
        corners = doc["corners"]
        pairs, windows = [], []
        p_left = np.hstack([np.eye(3), np.zeros((3, 1))])
        p_right = np.hstack([r, t.reshape(3, 1)])
        for left in sorted(k for k in corners if k.startswith("left")):
            right = left.replace("left", "right", 1)
            cl = np.array(corners[left], np.float64).reshape(-1, 1, 2)
            cr = np.array(corners[right], np.float64).reshape(-1, 1, 2)
            ul = cv2.undistortPoints(cl, m1, d1).reshape(-1, 2).T
            ur = cv2.undistortPoints(cr, m2, d2).reshape(-1, 2).T
            x = cv2.triangulatePoints(p_left, p_right, ul, ur)
            x = (x[:3] / x[3]).T
            centroid = x.mean(axis=0)
            normal = np.linalg.svd(x - centroid)[2][-1]
            for i in (0, cols - 1, cols * (rows - 1), cols * rows - 1):
                on_plane = x[i] * (normal @ centroid) / (normal @ x[i])
                windows.append((len(pairs), cl[i, 0], x[i], on_plane))
            pairs.append((os.path.join(dataset, left), os.path.join(dataset, right)))
        size = cv2.imread(pairs[0][0]).shape[1::-1]
        return (m1, d1, m2, d2, r, t, size), pairs, windows, CHESSBOARD_WINDOW
    k0, d0, t0, size = _sensor(os.path.join(dataset, "mav0/cam0/sensor.yaml"))
    k1, d1, t1, _ = _sensor(os.path.join(dataset, "mav0/cam1/sensor.yaml"))
    rel = np.linalg.inv(t1) @ t0
    frames = json.load(open(os.path.join(dataset, "board_truth.json")))["frames"]
    count = min(EUROC_FRAMES, len(frames))
    pairs, windows = [], []
    for j in range(count):
        f = frames[j * len(frames) // count]
        c = np.array(f["centre_m"], np.float64)
        px, _ = cv2.projectPoints(c.reshape(1, 1, 3), np.zeros(3), np.zeros(3), k0, d0)
        windows.append((len(pairs), px.reshape(2), c, None))
        pairs.append(tuple(os.path.join(dataset, f"mav0/cam{i}/data", f["frame"]) for i in (0, 1)))
    return (k0, d0, k1, d1, rel[:3, :3].copy(), rel[:3, 3].reshape(3, 1).copy(), size), pairs, windows, EUROC_WINDOW


def evaluate(dataset, sgbm_params, fixed_point):
    (m1, d1, m2, d2, r, t, size), pairs, windows, side = load(dataset)
    r1, r2, p1, p2, _, _, _ = cv2.stereoRectify(m1, d1, m2, d2, size, r, t, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    f, baseline = p1[0, 0], -p2[0, 3] / p2[0, 0]
    max_d = min(int(math.ceil(f * baseline / MIN_DEPTH_M)), size[0] - 1)
    maps = [cv2.initUndistortRectifyMap(m, d, rr, p, size, cv2.CV_32FC1) for m, d, rr, p in ((m1, d1, r1, p1), (m2, d2, r2, p2))]
    num = int(math.ceil(max_d / 16.0) * 16)
    sgbm = cv2.StereoSGBM_create(numDisparities=num, **sgbm_params)
    results = {"opencv-tm-ccoeff-normed": [], "opencv-sgbm-median": []}
    on_plane = {name: [] for name in results}
    half = (side - 1) / 2.0
    for i, (lp, rp) in enumerate(pairs):
        left = cv2.remap(cv2.imread(lp, cv2.IMREAD_COLOR), *maps[0], cv2.INTER_LINEAR)
        right = cv2.remap(cv2.imread(rp, cv2.IMREAD_COLOR), *maps[1], cv2.INTER_LINEAR)
        lg, rg = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
        dense = sgbm.compute(left, right).astype(np.float32) / fixed_point
        for pair, centre, truth, plane_truth in windows:
            if pair != i:
                continue
            z_true = (r1 @ truth)[2]
            z_plane = None if plane_truth is None else (r1 @ plane_truth)[2]
            c = cv2.undistortPoints(centre.reshape(1, 1, 2), m1, d1, R=r1, P=p1).reshape(2)
            x, y = int(round(c[0] - half)), int(round(c[1] - half))
            inside = 0 <= x and 0 <= y and x + side <= size[0] and y + side <= size[1]
            tm = sg = None
            if inside:
                x0 = max(0, x - max_d)
                res = cv2.matchTemplate(rg[y : y + side, x0 : x + side], lg[y : y + side, x : x + side], cv2.TM_CCOEFF_NORMED)[0]
                tm = float(x - (x0 + int(np.argmax(res))))
                v = dense[y : y + side, x : x + side]
                v = v[v >= sgbm_params["minDisparity"]]
                sg = float(np.median(v)) if v.size else None
            for name, d in (("opencv-tm-ccoeff-normed", tm), ("opencv-sgbm-median", sg)):
                z = f * baseline / d if d and d > 0 else None
                results[name].append(z is not None and abs(z - z_true) <= DEPTH_TOLERANCE * z_true)
                if z_plane is not None:
                    on_plane[name].append(z is not None and abs(z - z_plane) <= DEPTH_TOLERANCE * z_plane)
    share = lambda v: 100.0 * sum(v) / max(len(v), 1)  # noqa: E731
    rows = {name: share(v) for name, v in results.items()}
    plane = {name: share(v) for name, v in on_plane.items() if v}
    return {"windows": len(windows), "max_disparity": max_d, "sgbm_num_disparities": num, "within_3pct": rows, "within_3pct_plane": plane}


def run_ours(cogstereo, dataset):
    out = subprocess.run([cogstereo, "eval", "rig", "--dataset", dataset, "--chosen", "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main(args, sgbm_params, fixed_point, emit):
    result = {"dataset": os.path.basename(os.path.normpath(args.dataset)), "opencv": cv2.__version__}
    result.update(evaluate(args.dataset, sgbm_params, fixed_point))
    rows = []
    if args.ours:
        for r in run_ours(args.cogstereo, args.dataset):
            name = f"ours, {r['path']} pair" if r["path"] == "raw" else "ours, rectify then match"
            rows.append((name, r["within"], r.get("within_plane"), r["wrong_accepted"]))
    for name, v in result["within_3pct"].items():
        rows.append((f"{name} (rectified)", v, result["within_3pct_plane"].get(name), None))
    result["rows"] = [{"method": m, "within_3pct": w, "within_3pct_plane": p, "wrong_accepted": a} for m, w, p, a in rows]
    pct = lambda v: "n/a" if v is None else f"{v:.1f} %"  # noqa: E731
    md = (
        f"{result['dataset']}: {result['windows']} windows, disparities 0..{result['max_disparity']}, OpenCV {cv2.__version__}\n\n"
        "| method | Z within 3 % | Z within 3 % of the board plane | wrong but accepted |\n|---|---:|---:|---:|\n"
        + "".join(f"| {m} | {w:.1f} % | {pct(p)} | {'' if a is None else a} |\n" for m, w, p, a in rows)
    )
    emit(args, result, md)
