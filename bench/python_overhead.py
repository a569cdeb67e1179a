"""The overhead of cogstereo's Python binding against the Rust library (target < 5%).

Work: the hybrid features (Eq. 1-14, 32 x 32) of every top-down sample (max_k 28: 1651 samples)
of Middlebury Motorcycle's left image. Rust: the library call `extract_each` on a ColorImage,
timed inside the example `features_all` (crates/cogstereo/examples). Python:
`cogstereo.features(img, rects=...)` on the uint8 array of `read_image`, the same rects, which
adds the argument checks, the uint8 -> planar f32 conversion and the numpy result.

The runs are paired: the example stays up (RUNS 0) and runs once per line it reads, so each
Rust run is followed or preceded (alternately) by one Python run, and both see the same moment
of a shared machine. The overhead is the median of the pairs' ratios; the medians of each side
are printed beside it. `--threads` sets RAYON_NUM_THREADS for both sides (1 by default: the
binding's cost per call, without the scheduling noise of a second, shared core). With
`--rust-from-bytes` each Rust run starts, as the Python call does, from the image's 8-bit RGB
bytes (`ColorImage::from_rgb8`, then `extract_each`), rather than from an image converted once.

    cargo build --release -p cogstereo --example features_all
    .venv/bin/python bench/python_overhead.py [--image PATH] [--pairs N] [--threads T] [--rust-from-bytes]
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


def python_run(img: np.ndarray, rects: list) -> float:
    start = time.perf_counter()
    rows = cogstereo.features(img, rects=rects)
    ms = (time.perf_counter() - start) * 1e3
    assert rows.shape == (len(rects), 48)
    return ms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--image", type=Path, default=default_image())
    ap.add_argument("--example", type=Path, default=REPO / "target" / "release" / "examples" / "features_all")
    ap.add_argument("--pairs", type=int, default=101, help="Rust/Python run pairs")
    ap.add_argument("--threads", type=int, default=1, help="RAYON_NUM_THREADS for both sides")
    ap.add_argument("--rust-from-bytes", action="store_true",
                    help="each Rust run converts the 8-bit RGB bytes first, as the binding does")
    args = ap.parse_args()
    # Rayon reads it when its pool first starts: before this process's first cogstereo call.
    os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    mode = ["bytes"] if args.rust_from_bytes else []
    rust = subprocess.Popen([str(args.example), str(args.image), "28", "0", *mode], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    assert rust.stdin is not None and rust.stdout is not None
    rects = [tuple(r) for r in json.loads(rust.stdout.readline())["rects"]]
    img = cogstereo.read_image(args.image)

    def rust_run() -> float:
        rust.stdin.write("\n")
        rust.stdin.flush()
        return float(rust.stdout.readline())

    rust_run(), python_run(img, rects)  # warm-up
    pairs = []
    for i in range(args.pairs):
        if i % 2:
            p = python_run(img, rects)
            r = rust_run()
        else:
            r = rust_run()
            p = python_run(img, rects)
        pairs.append((r, p))
    rust.stdin.close()
    rust.wait()
    r = statistics.median(x for x, _ in pairs)
    p = statistics.median(y for _, y in pairs)
    ratio = statistics.median(y / x for x, y in pairs)
    overhead = (ratio - 1.0) * 100.0
    print(f"cogstereo {cogstereo.__version__}: features of {len(rects)} samples of {args.image.name} "
          f"({img.shape[1]}x{img.shape[0]}), {args.pairs} paired runs, {args.threads} thread(s), "
          f"Rust {'from the bytes' if args.rust_from_bytes else 'from an image converted once'}, load {os.getloadavg()[0]:.2f}")
    print(f"Rust library (extract_each)     median {r:8.2f} ms  (min {min(x for x, _ in pairs):.2f})")
    print(f"Python cogstereo.features(...)  median {p:8.2f} ms  (min {min(y for _, y in pairs):.2f})")
    print(f"median of the pairs' ratios Python / Rust {ratio:.3f}: overhead {overhead:+.1f}% (target under {TARGET_PERCENT:.0f}%)")
    print(json.dumps({"samples": len(rects), "pairs": args.pairs, "threads": args.threads,
                      "rust_from_bytes": args.rust_from_bytes, "rust_ms": r,
                      "python_ms": p, "ratio": ratio, "overhead_percent": overhead}))


if __name__ == "__main__":
    main()
