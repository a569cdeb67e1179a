"""Shared fixtures of the Python tests: the CLI binary, the real data, small synthetic images.

Real-data tests read ``$COGSTEREO_DATA`` or ``../shared/data`` beside the checkout, like the
Rust ones (crates/cogstereo-testdata): missing data skips them, unless ``COGSTEREO_REQUIRE_DATA``
is set (as in .ci/run), which makes it a failure. The same holds for the ``cogstereo`` binary
(``$COGSTEREO_CLI``, else target/release/cogstereo) that the parity tests compare against.
"""

import json
import os
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]


def _required() -> bool:
    return bool(os.environ.get("COGSTEREO_REQUIRE_DATA"))


def _missing(what: str) -> None:
    if _required():
        pytest.fail(f"{what} is required (COGSTEREO_REQUIRE_DATA) but missing")
    pytest.skip(f"{what} is missing")


@pytest.fixture(scope="session")
def data_dir() -> Path:
    d = Path(os.environ.get("COGSTEREO_DATA", REPO.parent / "shared" / "data"))
    if not d.is_dir():
        _missing(f"real data at {d} (set COGSTEREO_DATA; see README 'Data')")
    return d


def dataset(data_dir: Path, name: str) -> Path:
    d = data_dir / name
    if not d.is_dir():
        _missing(f"dataset {d}")
    return d


@pytest.fixture(scope="session")
def motorcycle(data_dir: Path) -> Path:
    return dataset(data_dir, "middlebury-motorcycle")


@pytest.fixture(scope="session")
def euroc(data_dir: Path) -> Path:
    return dataset(data_dir, "euroc-micro")


@pytest.fixture(scope="session")
def cli() -> "Cli":
    path = Path(os.environ.get("COGSTEREO_CLI", REPO / "target" / "release" / "cogstereo"))
    if not path.is_file():
        _missing(f"the cogstereo binary {path} (cargo build --release -p cogstereo-cli)")
    return Cli(path)


class Cli:
    """Runs the cogstereo binary."""

    def __init__(self, path: Path):
        self.path = path

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run([str(self.path), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"cogstereo {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    def json_lines(self, *args: str) -> list:
        return [json.loads(line) for line in self.run(*args).stdout.splitlines() if line.strip()]


def write_png(path: Path, image: np.ndarray) -> Path:
    """An 8-bit RGB (H x W x 3) or grey (H x W) PNG, with zlib only (no imaging package needed)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    h, w = image.shape[:2]
    colour = 2 if image.ndim == 3 else 0
    rows = b"".join(b"\x00" + image[y].tobytes() for y in range(h))

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    header = struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))
    return path


def scene(width: int = 97, height: int = 61, seed: int = 7) -> np.ndarray:
    """A textured RGB test image of odd size: smooth gradients plus noise and a bright square."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width]
    base = np.stack([x * 2.0, y * 3.0, (x + y) * 1.5], axis=-1)
    img = base + rng.normal(0, 12, (height, width, 3))
    img[height // 4 : height // 4 + 16, width // 3 : width // 3 + 20] = [230, 40, 40]
    return np.clip(img, 0, 255).astype(np.uint8)


def stereo(width: int = 160, height: int = 90, disparity: int = 9, seed: int = 3):
    """A rectified random-texture pair whose right view is the left shifted by ``disparity``."""
    rng = np.random.default_rng(seed)
    wide = rng.integers(0, 256, (height, width + disparity, 3), dtype=np.uint8)
    # Smooth a little so that windows have structure at several scales.
    wide = ((wide.astype(np.uint16) + np.roll(wide, 1, axis=1) + np.roll(wide, 1, axis=0)) // 3).astype(np.uint8)
    # Left pixel x is right pixel x - disparity.
    left = np.ascontiguousarray(wide[:, :width])
    right = np.ascontiguousarray(wide[:, disparity:])
    return left, right
