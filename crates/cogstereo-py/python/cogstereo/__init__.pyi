"""Type stubs of cogstereo (the Rust core, built by maturin). See the docstrings at run time."""

from os import PathLike
from typing import Any, Dict, Iterator, List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "PathLike[str]"]
_Image = npt.NDArray[np.uint8]
"""``H x W x 3`` RGB or ``H x W`` grey, ``uint8``. OpenCV's arrays are BGR: convert first."""
_Rect = Sequence[int]
"""``(x, y, w, h)`` in pixels."""

class Error(ValueError):
    """A bad input or a failed computation; the message is the one the cogstereo CLI prints."""

def read_image(path: _Path) -> npt.NDArray[np.uint8]:
    """A PNG or JPEG file as an ``H x W x 3`` ``uint8`` RGB array, as the CLI reads it."""

def features(
    image: _Image,
    domain: str = "hybrid",
    size: Optional[int] = 32,
    *,
    rects: Optional[Sequence[_Rect]] = None,
) -> npt.NDArray[np.float64]:
    """The feature vector of ``cogstereo features`` (Eq. 1-14): shape (48,) for ``hybrid``,
    (24,) for ``time`` or ``frequency``; with ``rects``, one row per window."""

class Calibration:
    """A stereo rig read from any calibration file the CLI reads."""

    @staticmethod
    def from_file(
        path: _Path, second: Optional[_Path] = None, kitti_cameras: Optional[str] = None
    ) -> "Calibration": ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def baseline(self) -> float: ...
    @property
    def is_rectified(self) -> bool: ...
    def to_dict(self) -> Dict[str, Any]: ...

def match(
    left: _Image,
    right: _Image,
    rect: _Rect,
    calib: Optional[Calibration] = None,
    method: Optional[str] = None,
    *,
    preset: str = "default",
    max_disparity: Optional[int] = None,
    min_depth: Optional[float] = None,
    table_budget: Optional[int] = None,
) -> Dict[str, Any]:
    """The JSON of ``cogstereo match --json`` for one left window (Eq. 20-21)."""

class KnowledgeBase:
    """The SQLite knowledge base of the CLI's ``--kb`` (created when missing)."""

    def __init__(self, path: _Path) -> None: ...
    @property
    def path(self) -> str: ...
    def learn(
        self,
        label: str,
        images: Sequence[_Image],
        rects: Optional[Sequence[Optional[_Rect]]] = None,
        negative: bool = False,
        *,
        preset: str = "default",
    ) -> int:
        """Learns one session (Eq. 15-17) and returns its id, as ``cogstereo learn``."""
    def entities(self) -> List[Dict[str, Any]]:
        """The JSON of ``cogstereo entities --json``, one dict per entity."""
    def recognize(
        self,
        image: _Image,
        *,
        whole: bool = False,
        preset: str = "default",
        max_k: Optional[int] = None,
        sampling: Optional[str] = None,
    ) -> Union[List[Dict[str, Any]], Dict[str, Any]]:
        """The detections of ``cogstereo recognize --json`` (Eq. 18-19); with ``whole=True`` the
        image as one sample, as ``recognize --whole --json``: ``{"label", "possibility", "scores",
        "status", "nearest"}`` (``status`` is ``"identified"``, ``"uncertain"`` or ``"unknown"``)."""
    def forget(self, label: Optional[str] = None, session: Optional[int] = None) -> int: ...
    def rename(self, old: str, new: str) -> None: ...
    def export(self, path: _Path, force: bool = False) -> None: ...

def locate(
    left: _Image,
    right: _Image,
    kb: KnowledgeBase,
    calib: Optional[Calibration] = None,
    *,
    preset: str = "default",
    max_k: Optional[int] = None,
    sampling: Optional[str] = None,
    max_disparity: Optional[int] = None,
    table_budget: Optional[int] = None,
) -> List[Dict[str, Any]]:
    """The detections of ``cogstereo locate --json``: each with its match and 3D point."""

class Run(Iterator[Dict[str, Any]]):
    """The frames of ``cogstereo run --json``; ``summary`` is set once the stream ends."""

    def __iter__(self) -> "Run": ...
    def __next__(self) -> Dict[str, Any]: ...
    @property
    def summary(self) -> Optional[Dict[str, Any]]: ...
    def close(self) -> None: ...

def run(
    source: _Path,
    kb: KnowledgeBase,
    calib: Optional[Calibration] = None,
    *,
    layout: Optional[str] = None,
    preset: str = "default",
    max_k: Optional[int] = None,
    sampling: Optional[str] = None,
    max_disparity: Optional[int] = None,
    table_budget: Optional[int] = None,
    patience: int = 10,
    full_scan_every: int = 10,
    max_frames: Optional[int] = None,
) -> Run:
    """Every frame of a stereo stream (``cogstereo run --json``), one dict per processed frame."""

__all__: List[str]
