#!/usr/bin/env python3
"""Writes the ROS, KITTI and OpenCV %YAML:1.0 fixtures of this folder (see README.md).

The layouts follow each format's documentation; the numbers are derived from OpenCV's stereo
chessboard calibration (opencv-chessboard-*.yml, copied here) so that the tests can check the
readers against one known rig. Plain Python, no numpy: run `python3 make_fixtures.py`.
"""
import math
import os
import re

HERE = os.path.dirname(os.path.abspath(__file__))


def read_opencv(name):
    text = open(os.path.join(HERE, name)).read()
    out = {}
    for m in re.finditer(r"(\w+): !!opencv-matrix\s+rows: (\d+)\s+cols: (\d+)\s+dt: \w\s+data: \[([^\]]*)\]", text):
        key, rows, cols, data = m.group(1), int(m.group(2)), int(m.group(3)), m.group(4)
        vals = [float(v) for v in data.replace("\n", " ").split(",")]
        out[key] = [vals[r * cols:(r + 1) * cols] for r in range(rows)]
    return out


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))] for i in range(len(a))]


def transpose(a):
    return [list(r) for r in zip(*a)]


def rot(rx, ry, rz):
    """Rotation from a Rodrigues vector."""
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    if th == 0:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    kx, ky, kz = rx / th, ry / th, rz / th
    c, s, v = math.cos(th), math.sin(th), 1 - math.cos(th)
    return [
        [c + kx * kx * v, kx * ky * v - kz * s, kx * kz * v + ky * s],
        [ky * kx * v + kz * s, c + ky * ky * v, ky * kz * v - kx * s],
        [kz * kx * v - ky * s, kz * ky * v + kx * s, c + kz * kz * v],
    ]


def col(v):
    return [[x] for x in v]


def flat(m):
    return [x for r in m for x in r]


intr = read_opencv("opencv-chessboard-intrinsics.yml")
extr = read_opencv("opencv-chessboard-extrinsics.yml")
M1, D1, M2, D2 = intr["M1"], flat(intr["D1"]), intr["M2"], flat(intr["D2"])
R, T, R1, R2, P1, P2 = extr["R"], flat(extr["T"]), extr["R1"], extr["R2"], extr["P1"], extr["P2"]
W, H = 640, 480


# ---- ROS camera_info, camera_calibration_parsers layout -------------------------------------
def ros_matrix(name, rows, cols, data):
    vals = ", ".join(repr(float(v)) for v in data)
    return f"{name}:\n  rows: {rows}\n  cols: {cols}\n  data: [{vals}]\n"


def ros_file(cam_name, k, d, r, p):
    return (
        "# camera_info of one camera of a stereo pair, camera_calibration_parsers layout\n"
        f"image_width: {W}\nimage_height: {H}\ncamera_name: {cam_name}\n"
        + ros_matrix("camera_matrix", 3, 3, flat(k))
        + "distortion_model: plumb_bob\n"
        + ros_matrix("distortion_coefficients", 1, 5, d)
        + ros_matrix("rectification_matrix", 3, 3, flat(r))
        + ros_matrix("projection_matrix", 3, 4, flat(p))
    )


open(os.path.join(HERE, "ros-left.yaml"), "w").write(ros_file("chessboard_stereo/left", M1, D1, R1, P1))
open(os.path.join(HERE, "ros-right.yaml"), "w").write(ros_file("chessboard_stereo/right", M2, D2, R2, P2))

# ---- KITTI raw calib_cam_to_cam.txt ---------------------------------------------------------
# Cameras 00/01 are the chessboard pair (R_01 = R, T_01 = T, R_rect = R1/R2, P_rect = P1/P2).
# Cameras 02/03 are made up, KITTI-like: 6 cm left of 00 and 48 cm right of it, slightly turned,
# their centres on the rectified x axis; R_rect_xx = R_rect_00 R_xx^T, P_rect_xx = K_rect [I | t_xx].
K_rect = [row[:3] for row in P1]
cams = {
    "00": (M1, D1, rot(0, 0, 0), [0.0, 0.0, 0.0]),
    "01": (M2, D2, R, T),
}
extra = {
    "02": ([[721.0, 0.0, 331.0], [0.0, 719.5, 238.0], [0.0, 0.0, 1.0]], [-0.36, 0.18, 0.0012, 0.0005, -0.06],
           rot(0.004, -0.005, 0.003), -0.06),
    "03": ([[716.0, 0.0, 318.0], [0.0, 715.0, 242.0], [0.0, 0.0, 1.0]], [-0.35, 0.17, 0.0006, -0.0004, -0.05],
           rot(-0.002, 0.02, -0.017), 0.48),
}
rect = {"00": (R1, P1), "01": (R2, P2)}
for xx, (k, d, rxx, cx_rect) in extra.items():
    centre = flat(matmul(transpose(R1), col([cx_rect, 0.0, 0.0])))  # in cam 00's frame
    txx = [-v for v in flat(matmul(rxx, col(centre)))]
    cams[xx] = (k, d, rxx, txx)
    t_rect = [-cx_rect, 0.0, 0.0]
    p = [K_rect[i] + [sum(K_rect[i][j] * t_rect[j] for j in range(3))] for i in range(3)]
    rect[xx] = (matmul(R1, transpose(rxx)), p)


def e(vals):
    return " ".join(f"{v:.6e}" for v in vals)


lines = ["calib_time: 13-Dec-2025 12:00:00", "corner_dist: 2.500000e-02"]
for xx in ["00", "01", "02", "03"]:
    k, d, rxx, txx = cams[xx]
    rr, pp = rect[xx]
    lines += [
        f"S_{xx}: {e([W, H])}",
        f"K_{xx}: {e(flat(k))}",
        f"D_{xx}: {e(d)}",
        f"R_{xx}: {e(flat(rxx))}",
        f"T_{xx}: {e(txx)}",
        f"S_rect_{xx}: {e([W, H])}",
        f"R_rect_{xx}: {e(flat(rr))}",
        f"P_rect_{xx}: {e(flat(pp))}",
    ]
open(os.path.join(HERE, "kitti-calib_cam_to_cam.txt"), "w").write("\n".join(lines) + "\n")

# ---- OpenCV 3/4 header: %YAML:1.0, intrinsics and extrinsics in one file, with the size ------
text = open(os.path.join(HERE, "opencv-chessboard-intrinsics.yml")).read().replace("%YAML 1.2", "%YAML:1.0")
etext = open(os.path.join(HERE, "opencv-chessboard-extrinsics.yml")).read()
body = etext.split("---\n", 1)[1]
body = body.split("R1:")[0]  # R and T only
open(os.path.join(HERE, "opencv-yaml10-combined.yml"), "w").write(
    text + body + f"image_width: {W}\nimage_height: {H}\n"
)
