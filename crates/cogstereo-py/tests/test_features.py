"""features and read_image against `cogstereo features` on the same files."""

import numpy as np
import pytest

import cogstereo
from conftest import scene, write_png

RTOL = 1e-9


def cli_features(cli, path, *args):
    (line,) = cli.json_lines("features", *args, path)
    return np.array(line["features"])


@pytest.mark.parametrize("domain,size", [("hybrid", 32), ("time", 16), ("frequency", 32), ("hybrid", None)])
def test_features_equal_the_cli_on_a_synthetic_image(tmp_path, cli, domain, size):
    img = scene()
    path = write_png(tmp_path / "scene.png", img)
    args = ["--domain", domain] + (["--native"] if size is None else ["--size", str(size)])
    expected = cli_features(cli, path, *args)
    got = cogstereo.features(img, domain=domain, size=size)
    assert got.dtype == np.float64
    assert got.shape == expected.shape == ((48,) if domain == "hybrid" else (24,))
    np.testing.assert_allclose(got, expected, rtol=RTOL, atol=0)


def test_grey_arrays_are_r_equals_g_equals_b(tmp_path, cli):
    grey = scene()[..., 1].copy()
    path = write_png(tmp_path / "grey.png", grey)
    expected = cli_features(cli, path)
    np.testing.assert_allclose(cogstereo.features(grey), expected, rtol=RTOL, atol=0)
    rgb = np.repeat(grey[..., None], 3, axis=2)
    np.testing.assert_array_equal(cogstereo.features(rgb), cogstereo.features(grey))


def test_read_image_gives_the_pixels_written(tmp_path):
    img = scene()
    back = cogstereo.read_image(write_png(tmp_path / "s.png", img))
    assert back.dtype == np.uint8 and back.shape == img.shape
    np.testing.assert_array_equal(back, img)
    grey = cogstereo.read_image(write_png(tmp_path / "g.png", img[..., 0]))
    assert grey.shape == img.shape
    np.testing.assert_array_equal(grey[..., 2], img[..., 0])


def test_a_strided_view_gives_the_features_of_its_copy():
    img = scene(121, 77)
    view = img[5:60:2, 3:100:3]
    assert not view.flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(cogstereo.features(view), cogstereo.features(np.ascontiguousarray(view)))


def test_rects_give_the_features_of_each_window():
    img = scene(121, 77)
    rects = [(0, 0, 121, 77), (10, 5, 40, 30), (60, 20, 33, 41)]
    rows = cogstereo.features(img, rects=rects)
    assert rows.shape == (3, 48)
    for (x, y, w, h), row in zip(rects, rows):
        crop = np.ascontiguousarray(img[y : y + h, x : x + w])
        np.testing.assert_allclose(row, cogstereo.features(crop), rtol=1e-6)


def test_features_release_the_input():
    # The array is only read: its bytes are unchanged and it stays writeable.
    img = scene()
    before = img.copy()
    cogstereo.features(img)
    np.testing.assert_array_equal(img, before)
    img[0, 0, 0] = 1


def test_features_of_motorcycle_equal_the_cli(motorcycle, cli):
    for name in ["im0.png", "im1.png"]:
        path = motorcycle / name
        img = cogstereo.read_image(path)
        assert img.shape == (500, 741, 3)
        for args, size in [((), 32), (("--native",), None)]:
            expected = cli_features(cli, path, *args)
            np.testing.assert_allclose(cogstereo.features(img, size=size), expected, rtol=RTOL, atol=0)


def test_version_is_the_crates(cli):
    assert cogstereo.__version__ == cli.run("--version").stdout.split()[-1]
