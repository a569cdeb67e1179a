"""Memory of a long stream: the peak RSS of `cogstereo run` must stay flat over a
10,000-frame stream. Not a test: a benchmark, as the issue asks.

The stream is a left/ + right/ folder of symbolic links that cycle through the 95 real EuRoC micro
pairs (so it costs no disk), with the calibration from the two sensor.yaml files and the board
taught from one box on the first frame (`learn --crop 627,186,52,69`). The script reads the
process's VmRSS from /proc every 0.2 s and the frame count from its `--json` lines, and prints the
RSS at frames 500, 1000, 2000, ..., N, with the growth from frame 1000 to the end.

    cargo build --release -p cogstereo-cli
    python3 bench/stream_rss.py [--frames 10000] [--threads 1] [--data DIR] [--binary PATH]
"""

import argparse
import json
import os
import subprocess
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BOARD = "627,186,52,69"


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=10000)
    ap.add_argument("--threads", type=int, default=1, help="RAYON_NUM_THREADS of the run")
    ap.add_argument("--data", type=Path, default=Path(os.environ.get("COGSTEREO_DATA", REPO.parent / "shared" / "data")))
    ap.add_argument("--binary", type=Path, default=REPO / "target" / "release" / "cogstereo")
    args = ap.parse_args()
    mav0 = args.data / "euroc-micro" / "mav0"
    lefts = sorted((mav0 / "cam0" / "data").glob("*.png"))
    rights = sorted((mav0 / "cam1" / "data").glob("*.png"))
    assert lefts and len(lefts) == len(rights), f"no EuRoC micro pairs under {mav0}"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for side, files in (("left", lefts), ("right", rights)):
            (tmp / side).mkdir()
            for i in range(args.frames):
                (tmp / side / f"{i:06d}.png").symlink_to(files[i % len(files)])
        kb = tmp / "board.db"
        subprocess.run([str(args.binary), "learn", "--kb", str(kb), "--label", "board", "--crop", BOARD, str(lefts[0])],
                       check=True, capture_output=True)
        cmd = [str(args.binary), "run", "--kb", str(kb), "--calib", str(mav0 / "cam0" / "sensor.yaml"),
               "--calib", str(mav0 / "cam1" / "sensor.yaml"), "--json", str(tmp)]
        env = dict(os.environ, RAYON_NUM_THREADS=str(args.threads))
        start = time.time()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)
        frames = [0]
        samples = []  # (frames done, rss MB)
        done = threading.Event()

        def sample() -> None:
            while not done.is_set():
                try:
                    samples.append((frames[0], rss_mb(proc.pid)))
                except OSError:
                    break
                time.sleep(0.2)

        sampler = threading.Thread(target=sample)
        sampler.start()
        summary = None
        found = 0
        for line in proc.stdout:
            obj = json.loads(line)
            if "summary" in obj:
                summary = obj["summary"]
            else:
                frames[0] += 1
                found += any(d["label"] == "board" for d in obj["detections"])
        proc.wait()
        done.set()
        sampler.join()
        wall = time.time() - start
    assert proc.returncode == 0 and summary is not None, f"run failed with {proc.returncode}"
    marks = sorted({m for m in [500, 1000] + list(range(2000, args.frames + 1, 2000)) + [args.frames] if m <= args.frames})
    print(f"cogstereo run over {args.frames} frames (the {len(lefts)} EuRoC micro pairs cycled), "
          f"RAYON_NUM_THREADS={args.threads}: {wall:.0f} s, median {summary['ms_per_frame']['median']:.1f} ms/frame, "
          f"board found in {found} frames, {summary['tracks']} tracks")
    print("frames  peak RSS so far (MB)  RSS now (MB)")
    peak = 0.0
    table = {}
    it = iter(samples)
    for m in marks:
        now = None
        for f, r in it:
            peak = max(peak, r)
            now = r
            if f >= m:
                break
        table[m] = (peak, now)
        print(f"{m:6d}  {peak:20.1f}  {now if now is not None else float('nan'):12.1f}")
    base = table.get(1000, table[marks[0]])[0]
    end = table[marks[-1]][0]
    print(f"peak RSS growth from frame 1000 to {args.frames}: {end - base:+.1f} MB ({(end / base - 1) * 100:+.1f}%)")
    print(json.dumps({"frames": args.frames, "rss_mb": {str(k): v[0] for k, v in table.items()},
                      "growth_mb": end - base, "median_ms": summary["ms_per_frame"]["median"], "wall_s": wall}))


if __name__ == "__main__":
    main()
