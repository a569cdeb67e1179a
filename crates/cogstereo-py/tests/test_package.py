"""The package as installed: version, stubs, docstrings."""

import re
from pathlib import Path

import cogstereo
from conftest import REPO


def test_version_is_the_workspace_version():
    cargo = (REPO / "Cargo.toml").read_text()
    version = re.search(r'\[workspace\.package\]\s+version = "([^"]+)"', cargo).group(1)
    assert cogstereo.__version__ == version


def test_stubs_ship_and_cover_the_api():
    package = Path(cogstereo.__file__).parent
    assert (package / "py.typed").is_file()
    stubs = (package / "__init__.pyi").read_text()
    for name in cogstereo.__all__:
        assert re.search(rf"^(def|class) {name}\b|^{name}:", stubs, re.M), name
    for method in ["learn", "entities", "recognize", "forget", "rename", "export"]:
        assert hasattr(cogstereo.KnowledgeBase, method)
        assert re.search(rf"    def {method}\(", stubs), method


def test_docstrings_name_the_papers_equations():
    assert "Eq. 2-11" in cogstereo.features.__doc__
    assert "Eq. 20-21" in cogstereo.match.__doc__
    assert "Eq. 15-17" in cogstereo.KnowledgeBase.learn.__doc__
    assert "Eq. 18-19" in cogstereo.locate.__doc__
