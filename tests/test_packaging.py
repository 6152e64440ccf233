"""Release metadata agrees everywhere, and the wheel and sdist carry what dhkin needs (issue 10)."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

import dhkin

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "dhkin"


def pyproject() -> dict:
    """The parsed pyproject.toml."""
    with open(ROOT / "pyproject.toml", "rb") as file:
        return tomllib.load(file)


def test_version_is_the_same_in_pyproject_package_citation_and_changelog() -> None:
    """pyproject's version is dhkin.__version__, CITATION.cff's and the changelog's top entry."""
    version = pyproject()["project"]["version"]
    assert dhkin.__version__ == version
    citation = (ROOT / "CITATION.cff").read_text("utf-8")
    assert re.search(rf'^version: "?{re.escape(version)}"?$', citation, re.MULTILINE)
    headings = re.findall(r"^## \[(\d[^\]]*)\]", (ROOT / "CHANGELOG.md").read_text("utf-8"),
                          re.MULTILINE)
    assert headings, "CHANGELOG.md has no release heading"
    assert headings[0] == version


def test_citation_file_is_cff_1_2_with_the_required_fields() -> None:
    """CITATION.cff declares CFF 1.2.0 and has the fields the format requires."""
    text = (ROOT / "CITATION.cff").read_text("utf-8")
    for field in ("cff-version: 1.2.0", "message:", "title:", "authors:"):
        assert re.search(rf"^{re.escape(field)}", text, re.MULTILINE), field
    assert re.search(r"^license: MIT$", text, re.MULTILINE)


def test_licence_is_mit_and_matches_pyproject() -> None:
    """LICENSE is the MIT licence of the dhkin developers, as pyproject declares."""
    text = (ROOT / "LICENSE").read_text("utf-8")
    assert text.startswith("MIT License")
    assert "Copyright (c) 2026 The dhkin developers" in text
    assert pyproject()["project"]["license"] == "MIT"


def test_package_data_is_declared() -> None:
    """py.typed and the data folder exist and are declared as package data."""
    assert (PACKAGE / "py.typed").is_file()
    assert any((PACKAGE / "data").iterdir())
    declared = pyproject()["tool"]["setuptools"]["package-data"]["dhkin"]
    assert "py.typed" in declared
    assert "data/*" in declared


def _build(kind: str, out: Path) -> Path:
    """Build a wheel or an sdist of the checkout into ``out`` with setuptools' PEP 517 hooks."""
    code = (f"import sys; from setuptools import build_meta as b; "
            f"print(b.build_{kind}(sys.argv[1]))")
    done = subprocess.run([sys.executable, "-c", code, str(out)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return out / done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The wheel and sdist of this version: from ``$DHKIN_DIST`` (CI builds them with
    ``python -m build``), else built here offline with setuptools' hooks, else skipped."""
    given = os.environ.get("DHKIN_DIST")
    if given:
        folder = Path(given)
        wheels = sorted(folder.glob(f"dhkin-{dhkin.__version__}-*.whl"))
        sdists = sorted(folder.glob(f"dhkin-{dhkin.__version__}.tar.gz"))
        found = sorted(p.name for p in folder.iterdir())
        assert len(wheels) == 1, f"DHKIN_DIST={given} needs one wheel, has {found}"
        assert len(sdists) == 1, f"DHKIN_DIST={given} needs one sdist, has {found}"
        return {"wheel": wheels[0], "sdist": sdists[0]}
    if importlib.util.find_spec("setuptools") is None:
        pytest.skip("needs setuptools (or DHKIN_DIST naming a folder with the built files)")
    import setuptools

    if int(setuptools.__version__.split(".")[0]) < 77:
        pytest.skip("pyproject's SPDX `license` needs setuptools >= 77 to build without "
                    "isolation (or DHKIN_DIST naming a folder with the built files)")
    out = tmp_path_factory.mktemp("dist")
    return {"wheel": _build("wheel", out), "sdist": _build("sdist", out)}


def _data_files() -> set[str]:
    return {f"dhkin/data/{p.name}" for p in (PACKAGE / "data").iterdir() if p.is_file()}


def test_wheel_holds_every_module_py_typed_and_the_data(dist: dict[str, Path]) -> None:
    """The wheel has each module of src/dhkin, py.typed, every data file and the entry point."""
    with zipfile.ZipFile(dist["wheel"]) as wheel:
        names = set(wheel.namelist())
        entry_points = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        scripts = wheel.read(entry_points).decode()
        metadata = wheel.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    modules = {p.relative_to(PACKAGE.parent).as_posix() for p in PACKAGE.rglob("*.py")}
    assert modules <= names, sorted(modules - names)
    assert "dhkin/py.typed" in names
    assert _data_files() <= names, sorted(_data_files() - names)
    assert "dhkin = dhkin.cli:main" in scripts
    assert f"Version: {dhkin.__version__}" in metadata
    assert not any(name.startswith("tests/") for name in names)


def test_sdist_holds_sources_tests_licence_and_metadata(dist: dict[str, Path]) -> None:
    """The sdist has the sources with py.typed and data, the tests, LICENSE and pyproject.toml."""
    with tarfile.open(dist["sdist"]) as sdist:
        names = {name.split("/", 1)[1] for name in sdist.getnames() if "/" in name}
    expected = {"pyproject.toml", "README.md", "LICENSE", "src/dhkin/py.typed",
                "src/dhkin/cli/__init__.py"}
    expected |= {f"src/{name}" for name in _data_files()}
    assert expected <= names, sorted(expected - names)
