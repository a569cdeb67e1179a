"""cogstereo: object-level stereovision that learns (Xie, Lai & Fang 2023), the Rust core.

Images are numpy ``uint8`` arrays, ``H x W x 3`` RGB (as imageio, PIL and scikit-image give
them) or ``H x W`` grey. OpenCV's arrays are BGR: convert them with
``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)`` (or ``img[..., ::-1]``) first. Results are numpy arrays
or the dicts of the CLI's ``--json``. Every computation releases the GIL. Every bad input raises
:class:`cogstereo.Error`, a ``ValueError`` with the CLI's message.
"""

from ._native import (
    Calibration,
    Error,
    KnowledgeBase,
    Run,
    __version__,
    features,
    locate,
    match,
    read_image,
    run,
)

__all__ = [
    "Calibration",
    "Error",
    "KnowledgeBase",
    "Run",
    "__version__",
    "features",
    "locate",
    "match",
    "read_image",
    "run",
]
