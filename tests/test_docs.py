"""The examples of the documentation run and print what the pages say (issue 10).

Every ```` ```pycon ```` block of a Markdown page under ``docs/`` is a doctest; the
blocks of one page run in order in one namespace, in a temporary working directory.
A page whose examples need an optional library says so in an HTML comment,
``<!-- doctest-requires: roboticstoolbox spatialmath -->``, and is skipped when
one is missing. Figures, symbolic LaTeX and command output of the pages are
computed by the Sphinx build itself (``docs/conf.py``).
"""

from __future__ import annotations

import doctest
import importlib.util
import io
import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
FENCE = re.compile(r"^(?P<fence>`{3,})pycon[ \t]*\n(?P<body>.*?)^(?P=fence)[ \t]*$",
                   re.MULTILINE | re.DOTALL)
REQUIRES = re.compile(r"<!--\s*doctest-requires:(?P<modules>[^>]*?)-->")
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def examples(text: str) -> str:
    """The doctest text of a page: its pycon blocks, separated by blank lines."""
    return "\n\n".join(match["body"] for match in FENCE.finditer(text))


def required_modules(text: str) -> list[str]:
    """The modules named by the page's ``doctest-requires`` comments."""
    return [name for match in REQUIRES.finditer(text) for name in match["modules"].split()]


PAGES = sorted(p for p in DOCS.rglob("*.md")
               if "_build" not in p.parts and examples(p.read_text("utf-8")))


def test_fence_extraction_keeps_blocks_and_drops_the_rest() -> None:
    """Only pycon blocks become doctests; their fences and other blocks do not."""
    text = "x\n```pycon\n>>> 1 + 1\n2\n```\n\n```python\n>>> 1/0\n```\n````pycon\n>>> 3\n3\n````\n"
    assert examples(text) == ">>> 1 + 1\n2\n\n\n>>> 3\n3\n"
    assert required_modules("<!-- doctest-requires: a b -->\n<!--doctest-requires:c-->") == [
        "a", "b", "c"]


def test_the_documentation_has_examples() -> None:
    """The tutorial and how-to pages exist and carry examples (guards against a silent glob)."""
    names = {p.relative_to(DOCS).as_posix() for p in PAGES}
    assert {"getting-started.md", "conventions.md", "tutorial/forward.md",
            "tutorial/inverse.md"} <= names


def test_no_python_block_is_left_unexecuted() -> None:
    """Python code on the pages is a pycon doctest or a directive that runs at build time.

    A plain ```` ```python ```` block would be shown without ever being run, so none may exist.
    """
    fence = re.compile(r"^`{3,}\s*(python|py|python3|ipython)\s*$", re.MULTILINE)
    offending = [p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")
                 if "_build" not in p.parts and fence.search(p.read_text("utf-8"))]
    assert offending == []


@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(DOCS).as_posix() for p in PAGES])
def test_page_examples_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each pycon example of the page prints exactly what the page shows."""
    text = page.read_text("utf-8")
    source = examples(text)
    for module in required_modules(text):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"needs {module}")
    if importlib.util.find_spec("matplotlib") is not None:
        import matplotlib

        matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    name = page.relative_to(DOCS).as_posix()
    test = doctest.DocTestParser().get_doctest(source, {"__name__": "__docs__"}, name, name, 0)
    report = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    outcome = runner.run(test, out=report.write)
    assert outcome.attempted > 0
    assert outcome.failed == 0, report.getvalue()


# ---------------------------------------------------------------------- README (issue 14 point 7)

README = DOCS.parent / "README.md"
README_BLOCK = re.compile(r"^```(?P<language>python|bash)[ \t]*\n(?P<body>.*?)^```[ \t]*$",
                          re.MULTILINE | re.DOTALL)
SETUP_COMMANDS = (("pip",), ("python", "-m", "pytest"))
"""Commands of the README that set up or test the checkout: not run by its test."""


def readme_blocks(text: str, language: str) -> list[str]:
    """The bodies of the README's ```` ```python ```` or ```` ```bash ```` blocks, in order."""
    return [m["body"] for m in README_BLOCK.finditer(text) if m["language"] == language]


def shell_commands(block: str) -> list[list[str]]:
    """The commands of a shell block: one per line and per ``&&``, comments dropped."""
    import shlex

    commands: list[list[str]] = []
    for line in block.splitlines():
        words = shlex.split(line, comments=True)
        while words:
            cut = words.index("&&") if "&&" in words else len(words)
            commands.append(words[:cut])
            words = words[cut + 1:]
    return commands


def test_readme_shell_commands_are_split_as_a_shell_would() -> None:
    """&& separates commands, # starts a comment outside quotes, quotes group words."""
    block = 'pip install ".[all]" && dhkin fk puma560 --q 0 0  # a comment\npython -c "a # b"\n'
    assert shell_commands(block) == [["pip", "install", ".[all]"],
                                     ["dhkin", "fk", "puma560", "--q", "0", "0"],
                                     ["python", "-c", "a # b"]]


def _readme_checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A temporary directory that looks like a fresh clone's root: ``examples/`` in it."""
    import shutil

    pytest.importorskip("matplotlib").use("Agg")
    pytest.importorskip("sympy")
    shutil.copytree(DOCS.parent / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)


def test_readme_python_blocks_run_as_written(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """Every ```python block of README.md runs, in order, in one namespace, from a checkout's
    root: no placeholder file names or undefined variables."""
    blocks = readme_blocks(README.read_text("utf-8"), "python")
    assert len(blocks) >= 3
    _readme_checkout(tmp_path, monkeypatch)
    namespace: dict[str, object] = {"__name__": "__readme__"}
    for number, block in enumerate(blocks, start=1):
        exec(compile(block, f"README.md python block {number}", "exec"), namespace)
    assert "arm" in namespace
    assert (tmp_path / "arm.html").is_file()


def test_readme_shell_commands_run_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """Every command of the README's ```bash blocks succeeds: ``dhkin ...`` through the CLI's
    main in process, ``python -c`` in process; only the install and test-suite commands are
    skipped. The files they name ship with the project or are made by an earlier command."""
    from dhkin.cli import main

    commands = [c for block in readme_blocks(README.read_text("utf-8"), "bash")
                for c in shell_commands(block)]
    assert sum(c[0] == "dhkin" for c in commands) >= 10
    _readme_checkout(tmp_path, monkeypatch)
    for command in commands:
        if any(tuple(command[:len(setup)]) == setup for setup in SETUP_COMMANDS):
            continue
        if command[:2] == ["python", "-c"]:
            exec(compile(command[2], "README.md python -c", "exec"), {"__name__": "__readme__"})
            continue
        assert command[0] == "dhkin", f"README command not runnable by this test: {command}"
        code = main(command[1:])
        _, err = capsys.readouterr()
        assert code == 0, f"{' '.join(command)} failed: {err}"
    assert (tmp_path / "solutions.npz").is_file()
    assert (tmp_path / "ur5.toml").is_file()
