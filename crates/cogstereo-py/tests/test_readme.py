"""The README's Python example, run as written (on the real data), and `run` against the CLI."""

import contextlib
import io
import re

import pytest

import cogstereo
from conftest import REPO

BOARD_Z_M = (2.2, 2.35)  # board_truth.json: Z 2.274-2.285 m


def readme_example() -> str:
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Python") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs(tmp_path, monkeypatch, data_dir, euroc):
    code = readme_example()
    assert 10 <= len(code.strip().splitlines()) <= 20
    # The example reads ../shared/data as the README says; here that is wherever the data is.
    code = code.replace('"../shared/data/', f'"{data_dir}/')
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("learnt session 1 ['board']"), lines
    found = [l for l in lines[1:] if l.startswith("board ")]
    assert found, lines
    z = float(re.search(r"Z=([0-9.]+) m", found[0]).group(1))
    assert BOARD_Z_M[0] < z < BOARD_Z_M[1], found


def test_run_gives_the_frames_of_the_cli(tmp_path, cli, euroc):
    mav0 = euroc / "mav0"
    frame = mav0 / "cam0" / "data" / "1403715273262142976.png"
    db = tmp_path / "k.db"
    cli.run("learn", "--kb", db, "--label", "board", "--crop", "627,186,52,69", frame)
    lines = cli.json_lines("run", "--kb", db, "--json", "--max-frames", "6", euroc)
    expected, summary = lines[:-1], lines[-1]["summary"]
    stream = cogstereo.run(euroc, cogstereo.KnowledgeBase(db), max_frames=6)
    assert stream.summary is None
    frames = list(stream)
    assert frames == expected
    assert len(frames) == 6 and all(f["detections"] for f in frames)
    got = stream.summary
    assert {k: got[k] for k in ("frames", "processed", "skipped", "tracks", "stopped")} == {
        k: summary[k] for k in ("frames", "processed", "skipped", "tracks", "stopped")
    }


def test_a_run_stopped_early_and_bad_sources(tmp_path, cli, euroc):
    mav0 = euroc / "mav0"
    db = tmp_path / "k.db"
    cli.run("learn", "--kb", db, "--label", "board", "--crop", "627,186,52,69", mav0 / "cam0" / "data" / "1403715273262142976.png")
    kb = cogstereo.KnowledgeBase(db)
    stream = cogstereo.run(euroc, kb)
    first = next(stream)
    assert first["frame"] == 0
    stream.close()
    assert list(stream) == []
    with pytest.raises(cogstereo.Error, match="not a stereo source"):
        cogstereo.run(tmp_path, kb)
    with pytest.raises(cogstereo.Error, match="unknown layout 'diagonal'"):
        cogstereo.run(tmp_path / "x.mp4", kb, layout="diagonal")
