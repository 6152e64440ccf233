r"""An interactive page of the arm: one self-contained HTML file, no network needed.

:func:`write_html` writes a page that draws the robot in 3D with its DH frames
(seed §3.2, Figures 3.1–3.11), one slider per joint, and the tool pose as a 4×4
matrix, a position and ZYZ Euler angles (seed eq. 2.51). The page computes its
forward kinematics in JavaScript from the robot's table, embedded as JSON, with
the same recurrence as :meth:`dhkin.Robot.fk` (3.5), (3.10): standard and
modified conventions, offsets, base, tool and prismatic joints. Everything it
needs (its own small canvas renderer, no third-party library) is inside the file.

The page defines ``window.dhkin`` with ``setJoints(q)``, ``getJoints()`` and
``getPose()`` (the displayed tool pose, 16 numbers, row-major), and has one
``<input type="range" data-joint="i">`` per joint, i from 1, in the joint's units
(radians or metres). ``setJoints`` takes any finite values (a slider shows its
nearest value; the pose uses the exact one) and throws on a wrong length or NaN;
``getFrames()`` gives frames 0..n like :meth:`~dhkin.Robot.fk_all`.

Slider ranges (:func:`dhkin.geometry.joint_ranges`): a joint's limits where it has
them; otherwise [−π, π] for a revolute joint and [0, L] for a prismatic one, where L
is the robot's :func:`dhkin.geometry.characteristic_length`. A range is widened to
include the initial ``q`` and the joint path.

A page can play a joint path (``write_html(..., joint_path=robot.ik_path(...))``,
or ``window.dhkin.setPath(rows, options)`` from JavaScript): a Play/Pause button,
a time slider, the waypoint shown, the tool's trace in 3D, and at each waypoint
whether it is singular, has no solution, or is a break and why.
``window.dhkin.play()`` and ``pause()`` drive it.
"""

from __future__ import annotations

import html
import json
import os
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_joint_path, as_joint_values, as_tolerance
from dhkin.errors import DHKinError
from dhkin.geometry import characteristic_length, home, joint_ranges
from dhkin.joints import Convention
from dhkin.robot import Robot

# characteristic_length, home and joint_ranges live in dhkin.geometry (the figures use
# them too); they stay importable from here.
__all__ = ["to_html", "write_html"]

FloatArray = npt.NDArray[np.float64]

SLIDER_STEPS = 2000
"""Number of slider steps across a joint's range."""

FIT_SAMPLES = 256
"""Random configurations whose frames the initial camera view keeps in sight."""

PATH_SECONDS = 5.0
"""How long the page takes to play a joint path by default [s]."""


def _model(robot: Robot, q: FloatArray, path: FloatArray | None = None) -> dict[str, object]:
    """The JSON the page reads: the table, frames, ranges and the view's size."""
    ranges = joint_ranges(robot)
    shown = q[None, :] if path is None else np.concatenate([q[None, :], path])
    ranges = np.stack([np.minimum(ranges[0], np.nanmin(shown, axis=0)),
                       np.maximum(ranges[1], np.nanmax(shown, axis=0))])
    rng = np.random.default_rng(0)
    samples = rng.uniform(ranges[0], ranges[1], size=(FIT_SAMPLES, robot.n))
    frames = robot.fk_all(np.concatenate([q[None, :], samples]))
    points = np.concatenate(
        [frames[..., :3, 3].reshape(-1, 3), (frames[:, -1] @ robot.tool)[:, :3, 3]]
    )
    low, high = points.min(axis=0), points.max(axis=0)
    scale = characteristic_length(robot)
    extent = max(float(np.linalg.norm(high - low)) / 2.0, 0.5 * scale)
    grid = float(10.0 ** np.floor(np.log10(extent / 2.0)))
    return {
        "name": robot.name,
        "convention": str(robot.convention),
        "kinds": robot.kinds,
        "names": [joint.name for joint in robot.joints],
        "table": np.asarray(robot.table).tolist(),
        "base": np.asarray(robot.base).reshape(16).tolist(),
        "tool": np.asarray(robot.tool).reshape(16).tolist(),
        "hasTool": not np.array_equal(robot.tool, np.eye(4)),
        "q": q.tolist(),
        "ranges": ranges.T.tolist(),
        "scale": scale,
        "extent": extent,
        "centre": ((low + high) / 2.0).tolist(),
        "grid": grid,
    }


def _slider(robot: Robot, i: int, low: float, high: float, value: float) -> str:
    joint = robot.joints[i - 1]
    symbol = f"θ{i}" if joint.kind == "R" else f"d{i}"
    unit = "rad" if joint.kind == "R" else "m"
    label = f"q{i} ({symbol}{', ' + joint.name if joint.name else ''}) [{unit}]"
    step = (high - low) / SLIDER_STEPS
    return (
        f'<div class="dhkin-joint"><label for="dhkin-q{i}"><span>{html.escape(label)}</span>'
        f'<output data-joint="{i}"></output></label>'
        f'<input id="dhkin-q{i}" type="range" data-joint="{i}" min="{low!r}" max="{high!r}" '
        f'step="{step!r}" value="{value!r}"></div>'
    )


def _path_model(
    robot: Robot, joint_path: object, breaks: object, singular: object, duration: float | None
) -> dict[str, object]:
    """The joint path as the page reads it: rows (null without a solution), breaks, flags."""
    q, pairs, flags = as_joint_path(joint_path, robot.n, breaks, singular, name="joint_path")
    solved = ~np.isnan(q[:, 0])
    if not solved.any():
        raise DHKinError(
            f"`joint_path` has no waypoint with a solution (all {len(q)} rows are NaN)."
        )
    seconds = (PATH_SECONDS if duration is None
               else as_tolerance(duration, "duration", positive=True))
    return {
        "q": [row.tolist() if ok else None for row, ok in zip(q, solved)],
        "breaks": [[waypoint, reason] for waypoint, reason in pairs],
        "singular": flags.tolist(),
        "duration": seconds,
    }


def _pose_rows() -> str:
    """The cells of the 4×4 pose table, ``<td data-row="r" data-col="c">``."""
    return "\n".join(
        "<tr>" + "".join(f'<td data-row="{r}" data-col="{c}"></td>' for c in range(4)) + "</tr>"
        for r in range(4)
    )


def to_html(
    robot: Robot,
    q: npt.ArrayLike | None = None,
    *,
    title: str | None = None,
    joint_path: object = None,
    breaks: object = None,
    singular: object = None,
    duration: float | None = None,
) -> str:
    """The viewer page of ``robot`` as one HTML string (see :func:`write_html`).

    Examples
    --------
    >>> page = to_html(Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)]))
    >>> page.count('type="range"')
    2
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"`robot` must be a dhkin.Robot, got {type(robot).__name__}.")
    path = None
    if joint_path is not None:
        path = _path_model(robot, joint_path, breaks, singular, duration)
    elif breaks is not None or singular is not None or duration is not None:
        raise DHKinError(
            "`breaks`, `singular` and `duration` describe a `joint_path`; none was given."
        )
    rows = None if path is None else np.array(
        [np.full(robot.n, np.nan) if row is None else row for row in path["q"]])  # type: ignore[attr-defined]
    if q is None and rows is not None:
        q0 = rows[int(np.argmax(~np.isnan(rows[:, 0])))]
    else:
        q0 = home(robot) if q is None else as_joint_values(q, robot.n)
    if q0.shape != (robot.n,):
        raise DHKinError(
            f"`q` must be one configuration of shape ({robot.n},), got {q0.shape}."
        )
    q0 = np.array(q0, dtype=float)
    model = _model(robot, q0, rows)
    model["path"] = path
    ranges = np.asarray(model["ranges"])
    sliders = "\n".join(
        _slider(robot, i, float(low), float(high), float(value))
        for i, ((low, high), value) in enumerate(zip(ranges, q0), start=1)
    )
    pose_rows = _pose_rows()
    name = title if title is not None else (robot.name or "robot")
    convention = "standard" if robot.convention is Convention.STANDARD else "modified"
    info = f"{robot.n} joints ({robot.kinds}), {convention} DH"
    payload = json.dumps(model, allow_nan=False).replace("<", "\\u003c").replace(">", "\\u003e")
    from dhkin import __version__

    return _template("viewer.html").format(
        version=__version__,
        title=html.escape(f"dhkin: {name}"),
        info=html.escape(info),
        sliders=sliders,
        pose_rows=pose_rows,
        model=payload,
        kinematics=_template("kinematics.js"),
        viewer=_template("viewer.js"),
    )


def write_html(
    robot: Robot,
    path: str | os.PathLike[str],
    q: npt.ArrayLike | None = None,
    *,
    title: str | None = None,
    joint_path: object = None,
    breaks: object = None,
    singular: object = None,
    duration: float | None = None,
) -> Path:
    """Write the interactive viewer of ``robot`` to ``path``: one self-contained HTML file.

    The page opens from a file with no network. It shows the arm in 3D with its
    frames 0..n and the tool frame (n, s, a); one slider per joint within
    :func:`dhkin.geometry.joint_ranges`; the tool pose ``robot.fk(q)`` (3.5) as a 4×4 matrix,
    a position [m] and ZYZ angles [rad and deg]. Drag to orbit, scroll to zoom.
    With ``joint_path`` it also plays that path: Play/Pause, a time slider, the
    tool's trace, and the state of each waypoint (singular, no solution, a break
    and its reason). Between two solved waypoints the joints move linearly; a
    break at waypoint k lies between k − 1 and k, and the page jumps there
    instead; where a waypoint has no solution the arm stays at the last solved one.

    Parameters
    ----------
    robot : Robot
        The arm.
    path : str or os.PathLike
        The HTML file to write (overwritten).
    q : (n,) array_like, optional
        The initial configuration [rad or m]; :func:`dhkin.geometry.home` by default.
    title : str, optional
        The page's title; the robot's name by default.
    joint_path : PathResult or (N, n) array_like, optional
        A joint path to play: the result of ``robot.ik_path`` (its ``q``,
        ``breaks`` and ``singular`` are read) or the ``(N, n)`` joint values,
        a row of NaN where a waypoint has no solution. ``q`` defaults to its
        first solved waypoint.
    breaks : sequence of (int, str), optional
        ``(waypoint, reason)`` of each break; takes the place of the result's.
    singular : (N,) array_like of bool, optional
        Which waypoints are singular; takes the place of the result's.
    duration : float, optional
        How long playing the whole path takes [s]; :data:`PATH_SECONDS` by default.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    DHKinError
        If ``q`` has the wrong length or a non-finite entry, or the joint path is
        not ``(N, n)``, has a row partly NaN or none solved, a break outside it,
        or a bad ``singular`` or ``duration``.

    Examples
    --------
    >>> import tempfile
    >>> robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], name="planar")
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     page = write_html(robot, Path(folder) / "arm.html")
    ...     "window.dhkin" in page.read_text(encoding="utf-8")
    True
    """
    page = to_html(robot, q, title=title, joint_path=joint_path, breaks=breaks,
                   singular=singular, duration=duration)
    target = Path(path)
    target.write_text(page, encoding="utf-8")
    return target


def _template(name: str) -> str:
    return resources.files("dhkin").joinpath("data", name).read_text(encoding="utf-8")
