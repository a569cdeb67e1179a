"""Four Python threads calling cogstereo.features at once against one thread.

The same calls are made by one thread, then split over four threads started together. With the
GIL released during the computation the four threads use both cores of a 2-core machine, so the
same work takes about half the time (speed-up ~2 = cores); a call that held the GIL would give
~1. The same script measures a pure-Python control that holds the GIL, as the baseline of
what "held" looks like. Medians of several rounds.

    .venv/bin/python bench/python_threads.py [--image PATH] [--calls N] [--rounds R]
"""

import argparse
import json
import os
import statistics
import threading
import time
from pathlib import Path

import numpy as np

import cogstereo

THREADS = 4
# The process's CPU seconds per wall second of each measurement: above 1 only when threads
# compute at once (a machine busy with other work can lower the speed-up, not this).
CPU_SHARE: list = []


def default_image() -> Path:
    data = Path(os.environ.get("COGSTEREO_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"))
    return data / "middlebury-motorcycle" / "im0.png"


def timed(threads: int, calls: int, work) -> float:
    """Seconds for `calls` calls of `work`, split evenly over `threads` threads started together."""
    start_gate = threading.Barrier(threads + 1)
    per = calls // threads

    def worker():
        start_gate.wait()
        for _ in range(per):
            work()

    pool = [threading.Thread(target=worker) for _ in range(threads)]
    for t in pool:
        t.start()
    start_gate.wait()
    start, cpu = time.perf_counter(), time.process_time()
    for t in pool:
        t.join()
    wall = time.perf_counter() - start
    CPU_SHARE.append((time.process_time() - cpu) / wall)
    return wall


def python_control(n: int = 60_000) -> int:
    # Holds the GIL throughout: the baseline for "no parallelism".
    total = 0
    for i in range(n):
        total += i * i
    return total


def measure(name: str, work, calls: int, rounds: int) -> dict:
    timed(1, THREADS, work)  # warm-up
    one, four, share = [], [], []
    for _ in range(rounds):
        one.append(timed(1, calls, work))
        four.append(timed(THREADS, calls, work))
        share.append(CPU_SHARE[-1])
    m1, m4 = statistics.median(one), statistics.median(four)
    return {
        "work": name,
        "calls": calls,
        "one_thread_ms": round(m1 * 1e3, 2),
        "four_threads_ms": round(m4 * 1e3, 2),
        "speedup": round(m1 / m4, 2),
        "cpu_per_wall_4_threads": round(statistics.median(share), 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--image", type=Path, default=default_image())
    ap.add_argument("--calls", type=int, default=40, help="calls per measurement (a multiple of 4)")
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    img = cogstereo.read_image(args.image)
    crop = np.ascontiguousarray(img[100:356, 200:456])
    rows = [
        measure(f"features(hybrid, 32) of {img.shape[1]}x{img.shape[0]}", lambda: cogstereo.features(img), args.calls, args.rounds),
        measure("features(hybrid, native) of a 256x256 crop", lambda: cogstereo.features(crop, size=None), args.calls, args.rounds),
        measure("pure-Python control (holds the GIL)", python_control, args.calls, args.rounds),
    ]
    print(f"cogstereo {cogstereo.__version__}, {os.cpu_count()} CPUs, {THREADS} threads vs 1, medians of {args.rounds} rounds")
    print(f"load average {os.getloadavg()[0]:.1f} (other processes compete for the cores)")
    print(f"{'work':52} {'1 thread ms':>12} {'4 threads ms':>13} {'speed-up':>9} {'CPU s / wall s':>15}")
    for r in rows:
        print(f"{r['work']:52} {r['one_thread_ms']:12.2f} {r['four_threads_ms']:13.2f} {r['speedup']:9.2f} "
              f"{r['cpu_per_wall_4_threads']:15.2f}")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
