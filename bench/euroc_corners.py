"""The EuRoC board's inner corners, per frame and camera, for `cogstereo eval rig`'s corner splits.

The EuRoC folder ships only the board's box and centre (``board_truth.json``); its README says they
come from ``cv2.findChessboardCorners(img, (7, 6))`` in both raw images. This script finds the same
corners the same way (plus ``cornerSubPix``, as for the box) and writes them beside the data, in the
layout of the chessboard folder's ``corners.json``::

    {"pattern_inner_corners": [7, 6], "order": ..., "corners": {"cam0/<frame>": [[x, y], ...],
     "cam1/<frame>": [...]}}

The right image's corners are put in the left image's order (OpenCV may start a symmetric-looking
board from the opposite corner). The check printed at the end: the mean of the corners triangulated
with the rig (``undistortPoints`` + ``triangulatePoints``, as ``board_truth.json`` was made) against
the file's ``centre_m``.

Usage: bench/.venv/bin/python bench/euroc_corners.py ../shared/data/euroc-micro
       [--out ../shared/data/euroc-micro/board_corners.json]
The output is data: keep it in the data folder, never in the repository.
"""

import argparse
import json
import os
import sys

import cv2
import numpy as np

from rig_opencv import _sensor

PATTERN = (7, 6)
SUBPIX_WINDOW = (5, 5)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)


def find(path):
    grey = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if grey is None:
        sys.exit(f"cannot read {path}")
    found, corners = cv2.findChessboardCorners(grey, PATTERN)
    if not found:
        return None
    return cv2.cornerSubPix(grey, corners, SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA).reshape(-1, 2)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dataset")
    parser.add_argument("--out", help="default: DATASET/board_corners.json")
    args = parser.parse_args()
    out = args.out or os.path.join(args.dataset, "board_corners.json")
    k0, d0, t0, _ = _sensor(os.path.join(args.dataset, "mav0/cam0/sensor.yaml"))
    k1, d1, t1, _ = _sensor(os.path.join(args.dataset, "mav0/cam1/sensor.yaml"))
    rel = np.linalg.inv(t1) @ t0
    p_left = np.hstack([np.eye(3), np.zeros((3, 1))])
    p_right = rel[:3, :]
    frames = json.load(open(os.path.join(args.dataset, "board_truth.json")))["frames"]
    corners, offsets, missing = {}, [], []
    for f in frames:
        name = f["frame"]
        left = find(os.path.join(args.dataset, "mav0/cam0/data", name))
        right = find(os.path.join(args.dataset, "mav0/cam1/data", name))
        if left is None or right is None:
            missing.append(name)
            continue
        # Same order in both images: the first-to-last direction must agree.
        if np.dot(left[-1] - left[0], right[-1] - right[0]) < 0:
            right = right[::-1].copy()
        ul = cv2.undistortPoints(left.reshape(-1, 1, 2).astype(np.float64), k0, d0).reshape(-1, 2).T
        ur = cv2.undistortPoints(right.reshape(-1, 1, 2).astype(np.float64), k1, d1).reshape(-1, 2).T
        x = cv2.triangulatePoints(p_left, p_right, ul, ur)
        x = (x[:3] / x[3]).T
        offsets.append(float(np.linalg.norm(x.mean(axis=0) - np.array(f["centre_m"]))))
        corners[f"cam0/{name}"] = left.round(4).tolist()
        corners[f"cam1/{name}"] = right.round(4).tolist()
    doc = {
        "pattern_inner_corners": list(PATTERN),
        "order": "OpenCV findChessboardCorners order in cam0, refined with cornerSubPix; cam1 in the same order",
        "source": f"bench/euroc_corners.py, OpenCV {cv2.__version__}",
        "corners": corners,
    }
    with open(out, "w") as fh:
        json.dump(doc, fh)
    print(
        f"{out}: {len(corners) // 2} of {len(frames)} frames (board not found in {missing or 'none'}); "
        f"mean of the triangulated corners vs centre_m: max {1000 * max(offsets):.2f} mm"
    )


if __name__ == "__main__":
    main()
