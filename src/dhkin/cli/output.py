"""Text and JSON output of the command-line tool (:mod:`dhkin.cli`).

Tables are drawn with rich on the current ``sys.stdout`` (so that a caller who
redirects it, such as pytest's ``capsys``, gets the text); JSON is plain
:func:`json.dumps` of lists and floats, every float as its ``repr``.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import click
import numpy as np
import numpy.typing as npt
from rich import box
from rich.console import Console
from rich.table import Table

from dhkin.joints import Convention
from dhkin.robot import Robot

__all__ = [
    "bench_table",
    "console",
    "dh_table",
    "frame_table",
    "ik_csv",
    "ik_table",
    "joint_text",
    "json_text",
    "matrix_table",
    "models_table",
    "number",
    "pose_words",
]

WIDTH = 160
"""Line width of tables when stdout is not a terminal (files, pipes, tests)."""


class _Console(Console):
    """rich's console, but a closed stdout raises BrokenPipeError for :func:`dhkin.cli.main`
    to report (rich itself exits with status 1 and no message, issue 19)."""

    def on_broken_pipe(self) -> None:
        raise BrokenPipeError(errno.EPIPE, "broken pipe")


def console() -> Console:
    """A rich console on the current ``sys.stdout``, without colour when it is not a terminal."""
    out = sys.stdout
    terminal = hasattr(out, "isatty") and out.isatty()
    return _Console(file=out, highlight=False, markup=False, emoji=False,
                   width=None if terminal else WIDTH, no_color=not terminal, soft_wrap=False)


def number(value: float, digits: int = 6) -> str:
    """``value`` with ``digits`` significant digits; values below 1e-12 print as 0."""
    value = float(value)
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if abs(value) < 1e-12:
        return "0"
    return f"{value:.{digits}g}"


def fixed(value: float, decimals: int = 6) -> str:
    """``value`` with a fixed number of decimals, never ``-0.000000``."""
    text = f"{float(value):.{decimals}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def joint_text(robot: Robot, q: npt.ArrayLike, degrees: bool) -> list[str]:
    """Joint values as text, revolute ones in degrees when ``degrees``."""
    values = np.asarray(q, dtype=float)
    return [
        number(np.degrees(x) if degrees and kind == "R" else x)
        for x, kind in zip(values, robot.kinds)
    ]


def angle_unit(degrees: bool) -> str:
    return "deg" if degrees else "rad"


def joint_header(robot: Robot, degrees: bool) -> list[str]:
    """Column headers ``q1 [rad]``, ``q3 [m]``, ... for a joint vector."""
    return [
        f"q{i} [{angle_unit(degrees) if kind == 'R' else 'm'}]"
        for i, kind in enumerate(robot.kinds, start=1)
    ]


def matrix_table(
    matrix: npt.ArrayLike,
    rows: Sequence[str] | None = None,
    columns: Sequence[str] | None = None,
    decimals: int = 6,
) -> Table:
    """A matrix as a right-aligned table, with optional row and column labels."""
    M = np.asarray(matrix, dtype=float)
    table = Table(box=box.SIMPLE_HEAD if columns is not None else None,
                  show_header=columns is not None, pad_edge=False, show_edge=False)
    if rows is not None:
        table.add_column("", style="bold")
    for label in columns if columns is not None else [""] * M.shape[1]:
        table.add_column(label, justify="right")
    for i, row in enumerate(M):
        cells = [fixed(x, decimals) for x in row]
        table.add_row(*([rows[i]] if rows is not None else []), *cells)
    return table


def frame_table(labels: Sequence[str], poses: npt.ArrayLike, zyz: npt.ArrayLike,
                degrees: bool) -> Table:
    """One row per frame: its origin [m] and its ZYZ angles."""
    unit = angle_unit(degrees)
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
    table.add_column("frame")
    for axis in ("x", "y", "z"):
        table.add_column(f"{axis} [m]", justify="right")
    for angle in ("φ", "θ", "ψ"):
        table.add_column(f"{angle} [{unit}]", justify="right")
    for label, T, angles in zip(labels, np.asarray(poses), np.asarray(zyz)):
        shown = np.degrees(angles) if degrees else angles
        table.add_row(label, *(fixed(x) for x in T[:3, 3]), *(fixed(x) for x in shown))
    return table


def _limits_text(low: float, high: float, kind: str, degrees: bool) -> str:
    if math.isinf(low) and math.isinf(high):
        return "-"
    scale = math.degrees if degrees and kind == "R" else float
    return f"[{number(scale(low))}, {number(scale(high))}]"


def _variable(symbol: str, offset: float, degrees: bool, kind: str) -> str:
    """The entry of a variable column, ``q2*`` or ``q2* + 90`` (θ or d = q + offset)."""
    if offset == 0.0:
        return f"{symbol}*"
    shown = math.degrees(offset) if degrees and kind == "R" else offset
    sign = "+" if shown > 0 else "-"
    return f"{symbol}* {sign} {number(abs(shown))}"


def dh_table(robot: Robot, degrees: bool) -> Table:
    """The link table in the seed's layout (Tables 3.1-3.5): variables marked with *."""
    unit = angle_unit(degrees)
    modified = robot.convention is Convention.MODIFIED
    lower = "i-1" if modified else "i"
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False,
                  caption="* joint variable: θ = q + offset (R), d = q + offset (P)",
                  caption_justify="left")
    table.add_column("link", justify="right")
    table.add_column("joint")
    table.add_column(f"a_{lower} [m]", justify="right")
    table.add_column(f"α_{lower} [{unit}]", justify="right")
    table.add_column("d_i [m]", justify="right")
    table.add_column(f"θ_i [{unit}]", justify="right")
    table.add_column("limits of q")
    table.add_column("name")
    angle = math.degrees if degrees else float
    for i, joint in enumerate(robot.joints, start=1):
        a, alpha, d, theta = joint.dh_row(0.0)
        if joint.kind == "R":
            d_text, theta_text = number(d), _variable(f"q{i}", joint.offset, degrees, "R")
        else:
            d_text, theta_text = _variable(f"q{i}", joint.offset, degrees, "P"), number(
                angle(theta))
        low, high = robot.qlim[:, i - 1]
        table.add_row(
            str(i), "revolute" if joint.kind == "R" else "prismatic", number(a),
            number(angle(alpha)), d_text, theta_text,
            _limits_text(low, high, joint.kind, degrees) + (
                "" if math.isinf(low) and math.isinf(high)
                else f" {unit if joint.kind == 'R' else 'm'}"
            ),
            joint.name or "",
        )
    return table


def models_table(rows: Sequence[dict[str, Any]]) -> Table:
    """The built-in robots: name, joints, convention, DOF and the source of each."""
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
    for column in ("name", "joints", "convention", "DOF", "source"):
        table.add_column(column, justify="right" if column == "DOF" else "left")
    for row in rows:
        table.add_row(row["name"], row["joints"], row["convention"], str(row["dof"]),
                      row["source"])
    return table


def ik_table(robot: Robot, solutions: npt.ArrayLike, branches: Sequence[Sequence[str]],
             error: npt.ArrayLike, within: npt.ArrayLike, degrees: bool) -> Table:
    """One row per IK solution: its joint values, branch, pose error and limit check."""
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
    for column in ["#", *joint_header(robot, degrees)]:
        table.add_column(column, justify="right")
    table.add_column("branch")
    table.add_column("pose error", justify="right")
    table.add_column("within limits")
    rows = zip(np.asarray(solutions), branches, np.asarray(error), np.asarray(within))
    for k, (q, branch, e, ok) in enumerate(rows, start=1):
        table.add_row(str(k), *joint_text(robot, q, degrees), " / ".join(map(str, branch)),
                      f"{float(e):.1e}", "yes" if ok else "no")
    return table


def ik_csv(robot: Robot, solutions: npt.ArrayLike, branches: Sequence[Sequence[str]],
           error: npt.ArrayLike, within: npt.ArrayLike) -> str:
    """The IK solutions as CSV: a header ``q1..qn,branch,error,within_limits``, then one
    row per solution, joint values in radians and metres as exact ``repr`` floats."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*(f"q{i}" for i in range(1, robot.n + 1)), "branch", "error",
                     "within_limits"])
    for q, branch, e, ok in zip(np.asarray(solutions), branches, np.asarray(error),
                                np.asarray(within)):
        writer.writerow([*map(repr, q.tolist()), "/".join(map(str, branch)), repr(float(e)),
                         "true" if ok else "false"])
    return buffer.getvalue()


def pose_words(T: npt.ArrayLike) -> str:
    """The 16 entries of a pose, row by row, each as its shortest exact ``repr``: what
    ``dhkin ik --pose`` takes back without loss."""
    return " ".join(repr(float(x)) for x in np.asarray(T, dtype=float).reshape(16))


def duration(seconds: float) -> str:
    """A time with three significant digits in s, ms, µs or ns."""
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


@contextlib.contextmanager
def steps(total: int, *, enabled: bool) -> Iterator[Callable[[str], None]]:
    """A progress bar of ``total`` steps on stderr; ``step(text)`` starts the next one.

    Not ``enabled`` (stderr is not a terminal): each step is one line on stderr instead.
    """
    if not enabled:
        count = 0

        def line(text: str) -> None:
            nonlocal count
            count += 1
            click.echo(f"dhkin: [{count}/{total}] {text}", err=True)

        yield line
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TimeElapsedColumn(), console=Console(stderr=True))
    task = bar.add_task("", total=total)
    begun = False

    def advance(text: str) -> None:
        nonlocal begun
        bar.update(task, description=text, advance=1 if begun else 0)
        begun = True

    with bar:
        yield advance
        bar.update(task, completed=total, description="done")


def bench_table(rows: Sequence[dict[str, Any]]) -> Table:
    """Timings: per call, per pose and poses per second of each case."""
    table = Table(box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
    for column in ("case", "time per call", "time per pose", "poses per second"):
        table.add_column(column, justify="left" if column == "case" else "right")
    for row in rows:
        table.add_row(row["case"], duration(row["seconds"]), duration(row["per_pose_s"]),
                      f"{1.0 / row['per_pose_s']:,.0f}")
    return table


def plain(value: Any) -> Any:
    """``value`` with arrays as nested lists, NumPy scalars as Python ones, NaN and inf as None."""
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, dict):
        return {str(key): plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(item) for item in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def json_text(value: Any) -> str:
    """Machine-readable JSON: keys in the order given, floats exact, NaN/inf as null.

    Objects are indented; arrays of numbers (vectors, the rows of a matrix) stay on one line.

    Examples
    --------
    >>> print(json_text({"q": np.array([0.5, 1.0]), "ok": np.bool_(True)}))
    {
      "q": [0.5, 1.0],
      "ok": true
    }
    """
    return _json(plain(value), "")


def _json(value: Any, indent: str) -> str:
    inner = indent + "  "
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(key)}: {_json(item, inner)}" for key, item in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(value, list) and any(isinstance(item, (dict, list)) for item in value):
        if all(isinstance(item, list) and not any(isinstance(x, (dict, list)) for x in item)
               for item in value) and len(value) <= 8:
            return "[" + ", ".join(_json(item, inner) for item in value) + "]"
        return "[\n" + ",\n".join(inner + _json(item, inner) for item in value) + f"\n{indent}]"
    return json.dumps(value, ensure_ascii=False, allow_nan=False)


def silence_stdout() -> None:
    """Point stdout at the null device after a broken pipe, so that the interpreter's
    last flush at exit raises nothing more."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no file descriptor (a test's buffer)
        pass
