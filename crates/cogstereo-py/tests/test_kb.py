"""KnowledgeBase: a session learnt from Python is the CLI's, and the other way round."""

import json

import numpy as np
import pytest

import cogstereo
from conftest import scene, write_png

BOX = (30, 14, 24, 22)


def test_a_session_learnt_from_python_is_seen_by_the_cli(tmp_path, cli):
    kb = cogstereo.KnowledgeBase(tmp_path / "k.db")
    img = scene()
    session = kb.learn("red square", [img], rects=[BOX])
    assert isinstance(session, int) and session >= 1
    listed = cli.json_lines("entities", "--kb", tmp_path / "k.db", "--json")
    assert listed == kb.entities()
    (entity,) = listed
    assert entity["label"] == "red square"
    assert entity["nodes"][0]["session"] == session
    # One box under the default preset: the session was made from it (19 samples, as the CLI's).
    assert entity["nodes"][0]["samples"] == 19


def test_python_learns_what_the_cli_learns(tmp_path, cli):
    img = scene()
    path = write_png(tmp_path / "scene.png", img)
    cli.run("learn", "--kb", tmp_path / "cli.db", "--label", "sq", "--crop", ",".join(map(str, BOX)), path)
    kb = cogstereo.KnowledgeBase(tmp_path / "py.db")
    kb.learn("sq", [img], rects=[BOX])
    from_cli = cogstereo.KnowledgeBase(tmp_path / "cli.db").entities()
    from_py = kb.entities()
    strip = lambda es: [{**e, "created": 0, "nodes": [{**n, "created": 0} for n in e["nodes"]]} for e in es]
    assert strip(from_py) == strip(from_cli)
    # The same nodes, so the same detections.
    assert kb.recognize(img) == cogstereo.KnowledgeBase(tmp_path / "cli.db").recognize(img)


def test_a_session_learnt_by_the_cli_is_seen_and_used_from_python(tmp_path, cli):
    img = scene()
    path = write_png(tmp_path / "scene.png", img)
    db = tmp_path / "k.db"
    (learnt,) = cli.json_lines("learn", "--kb", db, "--label", "sq", "--crop", ",".join(map(str, BOX)), "--json", path)
    kb = cogstereo.KnowledgeBase(db)
    (entity,) = kb.entities()
    assert entity["label"] == "sq" and entity["nodes"][0]["session"] == learnt["session"]
    (line,) = cli.json_lines("recognize", "--kb", db, "--json", path)
    assert kb.recognize(img) == line["detections"]
    assert any(d["label"] == "sq" for d in line["detections"])


def test_the_confidence_of_the_nearest_label_is_the_clis(tmp_path, cli):
    # Two labels of several samples each: the knowledge can be wrong, so it is calibrated.
    db = tmp_path / "two.db"
    kb = cogstereo.KnowledgeBase(db)
    kb.learn("scene", [scene(seed=s) for s in range(4)])
    kb.learn("flipped", [scene(seed=s)[::-1, ::-1].copy() for s in range(4, 8)])
    probe = scene(seed=11)
    path = write_png(tmp_path / "probe.png", probe)
    (line,) = cli.json_lines("recognize", "--kb", db, "--whole", "--json", path)
    got = kb.recognize(probe, whole=True)
    assert 0.0 <= got["confidence"] <= 1.0
    assert got["confidence"] == pytest.approx(line["confidence"], abs=1e-12)
    assert got["nearest"] == line["nearest"]


def test_whole_image_recognition_is_the_clis(tmp_path, cli):
    db = tmp_path / "k.db"
    kb = cogstereo.KnowledgeBase(db)
    kb.learn("textured", [scene(seed=s) for s in range(3)], preset="paper")
    probe = scene(seed=11)
    path = write_png(tmp_path / "probe.png", probe)
    (line,) = cli.json_lines("recognize", "--kb", db, "--whole", "--json", path)
    got = kb.recognize(probe, whole=True)
    assert set(got) == {"label", "possibility", "scores", "status", "nearest"}
    assert got == {k: line[k] for k in ("label", "possibility", "scores", "status", "nearest")}
    assert got["status"] in ("identified", "uncertain", "unknown")
    assert got["nearest"] == "textured"
    assert (got["label"] is None) == (got["status"] == "unknown")
    assert set(got["scores"]) == {"textured"}


def test_paper_preset_sessions_of_files_and_arrays(tmp_path, cli):
    imgs = [scene(seed=s) for s in range(3)]
    paths = [write_png(tmp_path / f"{i}.png", im) for i, im in enumerate(imgs)]
    db = tmp_path / "k.db"
    kb = cogstereo.KnowledgeBase(db)
    a = kb.learn("thing", imgs, rects=[BOX], preset="paper")
    b = kb.learn("thing", paths, rects=[BOX, BOX, None], preset="paper")
    (entity,) = cli.json_lines("entities", "--kb", db, "--json")
    assert [n["session"] for n in entity["nodes"]] == [a, b]
    assert [n["samples"] for n in entity["nodes"]] == [3, 3]
    shown = json.loads(cli.run("kb", "show", "--kb", db, "--json", "thing").stdout)
    sources = [s["source"] for sess in shown["sessions"] for s in sess["samples"]]
    assert sources[:3] == ["images[0]", "images[1]", "images[2]"]
    assert sources[3:] == [str(p) for p in paths]


def test_forget_rename_export(tmp_path, cli):
    db = tmp_path / "k.db"
    kb = cogstereo.KnowledgeBase(db)
    img = scene()
    first = kb.learn("a", [img], rects=[BOX], preset="paper")
    kb.learn("a", [img], rects=[(0, 0, 20, 20)], preset="paper")
    kb.learn("b", [img], preset="paper")
    assert kb.forget(session=first) == {"forgot": "session", "session": first, "label": "a", "entity_removed": False}
    kb.rename("b", "c")
    assert [e["label"] for e in cli.json_lines("entities", "--kb", db, "--json")] == ["a", "c"]
    assert kb.forget("c") == {"forgot": "entity", "label": "c", "sessions": 1}
    kb.export(tmp_path / "k.json")
    exported = json.loads((tmp_path / "k.json").read_text())
    assert [e["label"] for e in exported["entities"]] == ["a"]
    with pytest.raises(cogstereo.Error, match="exists"):
        kb.export(tmp_path / "k.json")
    kb.export(tmp_path / "k.json", force=True)


def test_knowledge_base_errors_have_the_clis_messages(tmp_path, cli):
    db = tmp_path / "none.db"
    with pytest.raises(cogstereo.Error) as e:
        cogstereo.KnowledgeBase(db).entities()
    p = cli.run("entities", "--kb", db, check=False)
    assert p.stderr.strip() == f"error: {e.value}"
    kb = cogstereo.KnowledgeBase(tmp_path / "k.db")
    img = scene()
    with pytest.raises(cogstereo.Error, match=r"outside the 97x61 image"):
        kb.learn("x", [img], rects=[(90, 50, 20, 20)])
    with pytest.raises(cogstereo.Error, match=r"^images\[1\]: dtype float64"):
        kb.learn("x", [img, img.astype(np.float64)])
    with pytest.raises(cogstereo.Error, match=r"^rects: 2 given for 3 images"):
        kb.learn("x", [img, img, img], rects=[BOX, BOX])
    with pytest.raises(cogstereo.Error, match="invalid label"):
        kb.learn("", [img])
    with pytest.raises(cogstereo.Error, match="has no entity 'nobody'"):
        kb.forget("nobody")
    with pytest.raises(cogstereo.Error, match="holds no entity"):
        cogstereo.KnowledgeBase(tmp_path / "k.db").recognize(img)
