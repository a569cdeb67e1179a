#!/usr/bin/env python3
"""How much the EuRoC board's detection depends on the box it was taught from.

Teaches the board from its box on the first left frame (627,186,52,69) and from 15 boxes drawn
off by up to 2 px on each of x, y, w and h (a hand-drawn box), then recognises every 6th frame
(16 frames). A frame counts as right when exactly one box is found and it has IoU >= 0.5 with
board_truth.json's. Prints each box's count and the total. Needs only the release CLI.

Usage: bench/teach_box_jitter.py [--seed N] [BINARY] [EUROC_DIR]
       (defaults: target/release/cogstereo, ../shared/data/euroc-micro)
"""
import json
import os
import random
import subprocess
import sys
import tempfile

args = sys.argv[1:]
seed = 0
if args[:1] == ["--seed"]:
    seed, args = int(args[1]), args[2:]
binary = args[0] if len(args) > 0 else "target/release/cogstereo"
euroc = args[1] if len(args) > 1 else "../shared/data/euroc-micro"
images = os.path.join(euroc, "mav0", "cam0", "data")
names = sorted(os.listdir(images))
truth = json.load(open(os.path.join(euroc, "board_truth.json")))["frames"]
frames = list(range(0, len(names), 6))
rng = random.Random(seed)
taught = (627, 186, 52, 69)
boxes = [taught] + [tuple(v + rng.randint(-2, 2) for v in taught) for _ in range(15)]


def iou(a, b):
    w = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    h = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    inter = max(0, w) * max(0, h)
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


total = clean = 0
with tempfile.TemporaryDirectory() as tmp:
    for box in boxes:
        kb = os.path.join(tmp, f"{'-'.join(map(str, box))}.db")
        subprocess.run([binary, "learn", "--kb", kb, "--label", "board", "--crop", ",".join(map(str, box)),
                        os.path.join(images, names[0])], check=True, capture_output=True)
        out = subprocess.run([binary, "recognize", "--kb", kb, "--json"] + [os.path.join(images, names[i]) for i in frames],
                             check=True, capture_output=True, text=True).stdout
        right = 0
        for i, line in zip(frames, out.strip().split("\n")):
            found = json.loads(line)["detections"]
            right += len(found) == 1 and iou(found[0]["rect"], truth[i]["bbox"]) >= 0.5
        total += right
        clean += right == len(frames)
        print(f"taught {box}: right in {right} of {len(frames)} frames", flush=True)
print(f"seed {seed}: right in {total} of {len(boxes) * len(frames)} frames; boxes right in every frame: {clean} of {len(boxes)}")
