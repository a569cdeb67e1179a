"""The overhead of cogstereo's Python binding against the Rust library (issue 16; target < 5%).

Work: the hybrid features (Eq. 1-14, 32 x 32) of every top-down sample (max_k 28: 1651 samples)
of Middlebury Motorcycle's left image. Rust: the library call `extract_each` on a ColorImage,
timed inside the example `features_all` (crates/cogstereo/examples). Python:
`cogstereo.features(img, rects=...)` on the uint8 array of `read_image`, the same rects, which
adds the argument checks, the uint8 -> planar f32 conversion and the numpy result. Rounds
alternate Rust and Python so that the machine's drift hits both; medians of all runs, then the
ratio. Build the example first:

    cargo build --release -p cogstereo --example features_all
    .venv/bin/python bench/python_overhead.py [--image PATH] [--rounds R] [--runs N]
"""

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

import cogstereo

REPO = Path(__file__).resolve().parents[1]
TARGET_PERCENT = 5.0


def default_image() -> Path:
    data = Path(os.environ.get("COGSTEREO_DATA", REPO.parent / "shared" / "data"))
    return data / "middlebury-motorcycle" / "im0.png"


def rust_runs(example: Path, image: Path, runs: int) -> dict:
    out = subprocess.run([str(example), str(image), "28", str(runs)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def python_runs(img: np.ndarray, rects: list, runs: int) -> list:
    ms = []
    for _ in range(runs):
        start = time.perf_counter()
        rows = cogstereo.features(img, rects=rects)
        ms.append((time.perf_counter() - start) * 1e3)
    assert rows.shape == (len(rects), 48)
    return ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--image", type=Path, default=default_image())
    ap.add_argument("--example", type=Path, default=REPO / "target" / "release" / "examples" / "features_all")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--runs", type=int, default=11, help="runs per round and side")
    args = ap.parse_args()
    img = cogstereo.read_image(args.image)
    first = rust_runs(args.example, args.image, 1)
    rects = [tuple(r) for r in first["rects"]]
    python_runs(img, rects, 1)  # warm-up
    rust, python = [], []
    for _ in range(args.rounds):
        rust += rust_runs(args.example, args.image, args.runs)["ms"]
        python += python_runs(img, rects, args.runs)
    r, p = statistics.median(rust), statistics.median(python)
    overhead = (p / r - 1.0) * 100.0
    print(f"cogstereo {cogstereo.__version__}: features of {len(rects)} samples of {args.image.name} "
          f"({img.shape[1]}x{img.shape[0]}), {args.rounds} rounds x {args.runs} runs per side")
    print(f"Rust library (extract_each)     median {r:8.2f} ms  (min {min(rust):.2f}, max {max(rust):.2f})")
    print(f"Python cogstereo.features(...)  median {p:8.2f} ms  (min {min(python):.2f}, max {max(python):.2f})")
    print(f"ratio Python / Rust {p / r:.3f}: overhead {overhead:+.1f}% (target under {TARGET_PERCENT:.0f}%)")
    print(json.dumps({"samples": len(rects), "rust_ms": r, "python_ms": p, "ratio": p / r, "overhead_percent": overhead}))


if __name__ == "__main__":
    main()
