#!/usr/bin/env python3
"""Writes a Middlebury folder scaled up by a factor, for the memory bench.

    bench/.venv/bin/python bench/scale_pair.py --dataset ../shared/data/middlebury-motorcycle \
        --scale 3 --out /tmp/motorcycle-x3

Both images are resized with OpenCV's bicubic interpolation (``cv2.INTER_CUBIC``) to
``round(width * scale) x round(height * scale)``; ``calib.txt`` gets its focal lengths, principal
points, ``doffs``, size and ``ndisp`` scaled alike (the baseline stays). The ground truth is not
written: the bench times and measures, it does not score. Large images are generated, never
committed.
"""

import argparse
import os
import re

import cv2

# calib.txt keys whose values are in pixels and scale with the image.
PIXEL_KEYS = ("doffs",)


def scale_calib(text, scale, width, height):
    """calib.txt with its pixel quantities multiplied by ``scale`` and the new size."""
    out = []
    for line in text.splitlines():
        key, _, value = line.partition("=")
        if key in ("cam0", "cam1"):
            nums = [float(v) for v in re.findall(r"[-+0-9.eE]+", value)]
            # [fx 0 cx; 0 fy cy; 0 0 1]: every entry but the last row scales.
            nums = [v * scale if i < 6 else v for i, v in enumerate(nums)]
            m = " ".join(f"{v:g}" for v in nums[:3]), " ".join(f"{v:g}" for v in nums[3:6]), " ".join(
                f"{v:g}" for v in nums[6:]
            )
            line = f"{key}=[{m[0]}; {m[1]}; {m[2]}]"
        elif key == "width":
            line = f"width={width}"
        elif key == "height":
            line = f"height={height}"
        elif key == "ndisp":
            line = f"ndisp={round(float(value) * scale)}"
        elif key in PIXEL_KEYS:
            line = f"{key}={float(value) * scale:g}"
        out.append(line)
    return "\n".join(out) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True, help="a Middlebury folder: im0.png, im1.png, calib.txt")
    ap.add_argument("--scale", type=float, required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    size = None
    for name in ("im0.png", "im1.png"):
        img = cv2.imread(os.path.join(args.dataset, name), cv2.IMREAD_COLOR)
        if img is None:
            raise SystemExit(f"cannot read {os.path.join(args.dataset, name)}")
        h, w = img.shape[:2]
        size = (round(w * args.scale), round(h * args.scale))
        cv2.imwrite(os.path.join(args.out, name), cv2.resize(img, size, interpolation=cv2.INTER_CUBIC))
    calib = os.path.join(args.dataset, "calib.txt")
    if os.path.exists(calib):
        with open(calib) as f:
            text = scale_calib(f.read(), args.scale, *size)
        with open(os.path.join(args.out, "calib.txt"), "w") as f:
            f.write(text)
    print(f"{args.out}: {size[0]}x{size[1]}")


if __name__ == "__main__":
    main()
