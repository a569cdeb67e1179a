#!/usr/bin/env sh
# Creates bench/.venv (git-ignored) and installs bench/requirements.txt from PyPI.
# Usage: bench/setup.sh   (then: bench/.venv/bin/python bench/compare_opencv.py --help)
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
python="${PYTHON:-python3}"
if [ ! -x "$here/.venv/bin/python" ]; then
    "$python" -m venv "$here/.venv"
fi
"$here/.venv/bin/python" -m pip install --quiet --upgrade pip
"$here/.venv/bin/python" -m pip install --quiet -r "$here/requirements.txt"
"$here/.venv/bin/python" -c "import cv2, numpy; print('bench/.venv ready: OpenCV', cv2.__version__, 'NumPy', numpy.__version__)"
