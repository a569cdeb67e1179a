"""match and Calibration against `cogstereo match --json` on the same files."""

import pytest

import cogstereo
from conftest import REPO, stereo, write_png

FIXTURES = REPO / "crates" / "cogstereo" / "tests" / "data" / "calib"


def cli_match(cli, left, right, rect, *args):
    (line,) = cli.json_lines("match", "--left", left, "--right", right, "--rect", ",".join(map(str, rect)), "--json", *args)
    return line


@pytest.mark.parametrize("method", [None, "forward", "inverse", "combined", "zncc"])
def test_match_equals_the_cli_on_a_synthetic_pair(tmp_path, cli, method):
    left, right = stereo(disparity=9)
    lp, rp = write_png(tmp_path / "l.png", left), write_png(tmp_path / "r.png", right)
    rect = (60, 30, 24, 24)
    args = ["--max-disparity", "20"] + (["--method", method] if method else [])
    expected = cli_match(cli, lp, rp, rect, *args)
    got = cogstereo.match(left, right, rect, method=method, max_disparity=20)
    assert got == expected
    if method in (None, "zncc"):
        assert round(got["disparity"]) == 9


def test_match_on_motorcycle_with_its_calibration(motorcycle, cli):
    left = cogstereo.read_image(motorcycle / "im0.png")
    right = cogstereo.read_image(motorcycle / "im1.png")
    calib = cogstereo.Calibration.from_file(motorcycle / "calib.txt")
    assert (calib.width, calib.height) == (741, 500) and calib.is_rectified
    for rect in [(300, 200, 64, 64), (100, 320, 48, 48)]:
        for method in [None, "forward"]:
            extra = ["--method", method] if method else []
            expected = cli_match(cli, motorcycle / "im0.png", motorcycle / "im1.png", rect,
                                 "--calib", motorcycle / "calib.txt", *extra)
            got = cogstereo.match(left, right, rect, calib, method=method)
            assert got["disparity"] == expected["disparity"]
            assert got == expected
            assert got["point"] is not None and got["point"][2] > 0


@pytest.mark.parametrize(
    "files,rectified",
    [
        (["kitti-calib_cam_to_cam.txt"], False),
        (["opencv-chessboard-intrinsics.yml", "opencv-chessboard-extrinsics.yml"], False),
        (["opencv-chessboard-extrinsics.yml", "opencv-chessboard-intrinsics.yml"], False),
        (["opencv-yaml10-combined.yml"], False),
        (["ros-left.yaml", "ros-right.yaml"], False),
    ],
)
def test_every_calibration_format_reads(files, rectified):
    calib = cogstereo.Calibration.from_file(*[FIXTURES / f for f in files])
    assert calib.baseline > 0
    assert calib.is_rectified == rectified
    d = calib.to_dict()
    assert {"left", "right", "rotation", "translation"} <= set(d)
    assert "Calibration(" in repr(calib)


def test_kitti_cameras_pick_the_pair():
    grey = cogstereo.Calibration.from_file(FIXTURES / "kitti-calib_cam_to_cam.txt")
    colour = cogstereo.Calibration.from_file(FIXTURES / "kitti-calib_cam_to_cam.txt", kitti_cameras="02-03")
    assert grey.baseline != colour.baseline


def test_euroc_sensor_pair(euroc):
    cam = euroc / "mav0"
    calib = cogstereo.Calibration.from_file(cam / "cam0" / "sensor.yaml", cam / "cam1" / "sensor.yaml")
    assert abs(calib.baseline - 0.110) < 0.002
    with pytest.raises(cogstereo.Error, match="describes one camera"):
        cogstereo.Calibration.from_file(cam / "cam0" / "sensor.yaml")
