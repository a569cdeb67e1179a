"""Bad input raises cogstereo.Error (a ValueError) with the CLI's message; nothing crashes."""

import re

import numpy as np
import pytest

import cogstereo
from conftest import scene, stereo, write_png


def test_error_is_a_value_error():
    assert issubclass(cogstereo.Error, ValueError)


@pytest.mark.parametrize(
    "array,message",
    [
        (np.zeros((8, 8, 3), dtype=np.float64), "dtype float64 given, expected uint8"),
        (np.zeros((8, 8, 3), dtype=np.uint16), "dtype uint16 given, expected uint8"),
        (np.zeros((8, 8, 4), dtype=np.uint8), "4 channels given, expected 3"),
        (np.zeros((8, 8, 1), dtype=np.uint8), "1 channels given, expected 3"),
        (np.zeros((0, 8, 3), dtype=np.uint8), "empty image"),
        (np.zeros((8, 0), dtype=np.uint8), "empty image"),
        (np.zeros(8, dtype=np.uint8), "shape [8] given"),
        (np.zeros((2, 8, 8, 3), dtype=np.uint8), "shape [2, 8, 8, 3] given"),
        ([[1, 2], [3, 4]], "expected a numpy uint8 array, got list"),
    ],
)
def test_bad_arrays(array, message):
    with pytest.raises(ValueError, match="^image: .*" + re.escape(message)) as e:
        cogstereo.features(array)
    assert isinstance(e.value, cogstereo.Error)


def test_bad_arrays_name_the_argument():
    left, right = stereo()
    with pytest.raises(cogstereo.Error, match="^right: dtype float32"):
        cogstereo.match(left, right.astype(np.float32), (10, 10, 16, 16))


def test_unknown_domain_and_method():
    with pytest.raises(cogstereo.Error, match="unknown domain 'space'"):
        cogstereo.features(scene(), domain="space")
    left, right = stereo()
    with pytest.raises(cogstereo.Error, match="unknown matching method 'best'"):
        cogstereo.match(left, right, (10, 10, 16, 16), method="best")
    with pytest.raises(cogstereo.Error, match="unknown preset 'fast'"):
        cogstereo.match(left, right, (10, 10, 16, 16), preset="fast")


def test_rect_outside_the_image_has_the_clis_message(tmp_path, cli):
    left, right = stereo()
    rect = (150, 10, 20, 20)
    with pytest.raises(cogstereo.Error) as e:
        cogstereo.match(left, right, rect)
    lp, rp = write_png(tmp_path / "l.png", left), write_png(tmp_path / "r.png", right)
    p = cli.run("match", "--left", lp, "--right", rp, "--rect", "150,10,20,20", check=False)
    assert p.returncode != 0
    assert p.stderr.strip() == f"error: {e.value}"
    assert "lies outside the 160x90 image" in str(e.value)


def test_bad_rects():
    left, right = stereo()
    with pytest.raises(cogstereo.Error, match="^rect: 3 values given"):
        cogstereo.match(left, right, (1, 2, 3))
    with pytest.raises(cogstereo.Error, match="^rect: .* negative"):
        cogstereo.match(left, right, (-1, 2, 3, 4))
    with pytest.raises(cogstereo.Error, match="^rect: expected four integers"):
        cogstereo.match(left, right, "a box")
    with pytest.raises(cogstereo.Error, match=r"^rects\[1\]: window .* lies outside the 97x61 image"):
        cogstereo.features(scene(), rects=[(0, 0, 5, 5), (90, 0, 10, 10)])
    with pytest.raises(cogstereo.Error, match=r"empty window"):
        cogstereo.features(scene(), rects=[(0, 0, 0, 5)])


def test_pair_of_two_sizes():
    left, right = stereo()
    with pytest.raises(cogstereo.Error, match="images differ in size"):
        cogstereo.match(left, right[:, :100], (10, 10, 16, 16))


def test_bad_calibration_files_have_the_clis_message(tmp_path, cli):
    bad = tmp_path / "calib.txt"
    bad.write_text("hello: world\n")
    missing = tmp_path / "none.txt"
    left, right = stereo()
    lp, rp = write_png(tmp_path / "l.png", left), write_png(tmp_path / "r.png", right)
    for files in [[bad], [missing]]:
        with pytest.raises(cogstereo.Error) as e:
            cogstereo.Calibration.from_file(*files)
        args = [a for f in files for a in ("--calib", f)]
        p = cli.run("match", "--left", lp, "--right", rp, "--rect", "1,1,8,8", *args, check=False)
        assert p.returncode != 0
        assert p.stderr.strip() == f"error: {e.value}", str(files)
    with pytest.raises(cogstereo.Error, match="unknown calibration format"):
        cogstereo.Calibration.from_file(bad)
    with pytest.raises(cogstereo.Error, match="kitti_cameras: '04-05'"):
        cogstereo.Calibration.from_file(bad, kitti_cameras="04-05")


def test_unreadable_image_file(tmp_path):
    path = tmp_path / "x.png"
    path.write_bytes(b"not a png")
    with pytest.raises(cogstereo.Error, match=f"cannot read image {path}"):
        cogstereo.read_image(path)
    with pytest.raises(cogstereo.Error, match="no such file"):
        cogstereo.read_image(tmp_path / "none.png")
