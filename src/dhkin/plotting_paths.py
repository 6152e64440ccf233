r"""Figures of paths with matplotlib: joint values along a path, and reachability maps.

- :func:`plot_path` draws the joint values along a path (``robot.ik_path``) with its
  breaks and singular waypoints marked;
- :func:`plot_reachability` maps which poses of a plane or a box the arm reaches,
  and with how many solutions.

Both are re-exported by :mod:`dhkin.plotting` (and :func:`dhkin.plot_path`); the
conventions (``gid`` on every artist, no ``plt.show()``) are that module's. Needs
matplotlib: ``pip install dhkin[plot]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_float_array, as_joint_path
from dhkin.errors import DHKinError
from dhkin.robot import Robot

try:
    import matplotlib.pyplot as plt
    from matplotlib.axes import Axes
    from matplotlib.colors import BoundaryNorm, ListedColormap, to_rgb
    from matplotlib.transforms import blended_transform_factory
except ImportError as error:  # pragma: no cover - exercised only without matplotlib
    raise ImportError(
        "dhkin's figures need matplotlib; install it with: pip install dhkin[plot]"
    ) from error

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d.axes3d import Axes3D

__all__ = ["plot_path", "plot_reachability"]

FloatArray = npt.NDArray[np.float64]

BREAK_COLOR = "#d62728"
SINGULAR_COLOR = "#ff7f0e"
NO_SOLUTION_COLOR = "0.6"
UNREACHABLE_COLOR = "0.88"
MAX_LISTED_BREAKS = 10
"""Most breaks whose reasons :func:`plot_path` lists under the figure."""
PLANE_TOL = 1e-9
"""Spread of the points along an axis, relative to their extent, below which
:func:`plot_reachability` takes them as lying in a plane."""


# --------------------------------------------------------------------------- paths


def _runs(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.intp]:
    """First and last index of each run of True in ``mask``, ``(runs, 2)``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return np.stack([edges[0::2], edges[1::2] - 1], axis=1)


def _path_axes(ax: Any, n: int) -> list[Axes]:
    """One panel per joint in a new figure, the given axes, or the given n axes."""
    if ax is None:
        figure = plt.figure(figsize=(7.5, 1.0 + 1.25 * n), layout="constrained")
        grid = figure.subplots(n, 1, sharex=True, squeeze=False)
        return list(grid[:, 0])
    panels = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
    if len(panels) not in (1, n) or any(
        not isinstance(panel, Axes) or getattr(panel, "name", None) == "3d" for panel in panels
    ):
        raise DHKinError(
            f"`ax` must be one 2D axes or {n} of them (one per joint), got {ax!r}."
        )
    return panels


def plot_path(
    path: Any,
    ax: Axes | Sequence[Axes] | None = None,
    *,
    robot: Robot | None = None,
    breaks: Sequence[tuple[int, str]] | None = None,
    singular: npt.ArrayLike | None = None,
    t: npt.ArrayLike | None = None,
    degrees: bool = False,
    limits: bool = True,
    title: str | None = None,
) -> list[Axes]:
    r"""The joint values along a path, with its breaks and singular waypoints marked.

    Each joint's value is drawn against the waypoint (or ``t``). A waypoint
    without a solution (a row of NaN) leaves a gap over a grey band; a break
    (``robot.ik_path`` found no continuous path there) is a dashed red line
    between waypoints k − 1 and k, numbered at the top, with its reason listed
    under the figure, and the curves are not joined across it; a singular
    waypoint is an orange band. With a robot, panels are labelled θi or di in
    their units and show the joint limits as dotted lines where they are in view.

    Parameters
    ----------
    path : PathResult or (N, n) array_like
        The result of ``robot.ik_path`` (its ``q``, ``breaks`` and ``singular``
        are read where it has them), or the joint path itself [rad or m].
    ax : Axes or sequence of Axes, optional
        One axes to draw every joint into, or one axes per joint; by default a
        new figure with one panel per joint.
    robot : Robot, optional
        The arm, for the joint names, units and limits.
    breaks : sequence of (int, str), optional
        ``(waypoint, reason)`` pairs; they take the place of the result's.
    singular : (N,) array_like of bool, optional
        Which waypoints are singular; takes the place of the result's.
    t : (N,) array_like, optional
        Increasing abscissae of the waypoints (time [s], arc length [m]); the
        waypoint index by default.
    degrees : bool
        Draw revolute joints in degrees (every joint where no robot is given).
    limits : bool
        Draw the robot's finite joint limits (one panel per joint only).
    title : str, optional
        The title of the first panel; by default it counts the waypoints, breaks
        and singular waypoints, with the result's ``max_step`` and
        ``total_motion`` where it has them.

    Returns
    -------
    list of Axes
        The axes drawn into. Artists carry gids: ``"joint-{i}"`` (i from 1),
        ``"break-{k}"`` in every panel and ``"break-{k}-label"`` in the first (k
        from 1), ``"break-reasons"`` in the last, ``"singular-{k}"`` and
        ``"no-solution-{k}"`` (the k-th band), ``"limit-{i}-low"``/``"-high"``.

    Raises
    ------
    DHKinError
        For a path that is not ``(N, n)``, a row partly NaN, a break outside the
        path, a ``singular`` or ``t`` of the wrong length, or bad axes.

    Examples
    --------
    >>> q = np.array([[0.0, 1.0], [0.2, 1.1], [np.nan, np.nan], [2.9, -3.0]])
    >>> panels = plot_path(q, breaks=[(2, "leaves the workspace")])
    >>> len(panels), panels[-1].texts[-1].get_text()
    (2, '1: waypoint 2: leaves the workspace')
    >>> plt.close(panels[0].figure)
    """
    n = None if robot is None else robot.n
    q, pairs, mask = as_joint_path(path, n, breaks, singular)
    count, n = q.shape
    if t is None:
        x = np.arange(count, dtype=float)
    else:
        x = as_float_array(t, "t")
        if x.shape != (count,) or not np.isfinite(x).all() or np.any(np.diff(x) <= 0):
            raise DHKinError(
                f"`t` must be {count} finite, increasing numbers (one per waypoint), "
                f"got shape {x.shape}."
            )
    gap = np.diff(x)
    end_gaps = (gap[0], gap[-1]) if count > 1 else (1.0, 1.0)
    half = np.concatenate([[end_gaps[0]], gap, [end_gaps[1]]]) / 2
    left, right = x - half[:-1], x + half[1:]  # the band of each waypoint
    revolute = np.array([True] * n if robot is None else [kind == "R" for kind in robot.kinds])
    factor = np.where(revolute & degrees, 180.0 / np.pi, 1.0)
    shown = q * factor
    # no line across a break: a NaN point before each break's waypoint
    cut = np.unique(np.array([w for w, _ in pairs if w > 0], dtype=np.intp))
    line_x, line_q = np.insert(x, cut, np.nan), np.insert(shown, cut, np.nan, axis=0)
    panels = _path_axes(ax, n)
    single = len(panels) == 1 and n > 1
    unit = {True: "deg" if degrees else "rad", False: "m"}
    for i in range(n):
        panel = panels[0 if single else i]
        symbol = "θ" if revolute[i] else "d"
        name = f"q{i + 1}" if robot is None else f"q{i + 1} ({symbol}{i + 1})"
        (line,) = panel.plot(line_x, line_q[:, i], linewidth=1.6,
                             label=name if single else None)
        line.set_gid(f"joint-{i + 1}")
        if not single:
            unit_text = f" [{unit[bool(revolute[i])]}]" if robot is not None or degrees else ""
            panel.set_ylabel(f"{name}{unit_text}", fontsize=9)
            if limits and robot is not None:
                view = panel.get_ylim()
                for side, value in zip(("low", "high"), robot.qlim[:, i] * factor[i]):
                    if np.isfinite(value):
                        limit = panel.axhline(value, color="0.4", linestyle=":", linewidth=1.0)
                        limit.set_gid(f"limit-{i + 1}-{side}")
                panel.set_ylim(view)
    if single:
        units = sorted({unit[bool(r)] for r in revolute})
        panels[0].set_ylabel(f"q [{', '.join(units)}]" if robot is not None or degrees else "q")
    missing = np.isnan(q[:, 0])
    for panel_index, panel in enumerate(panels):
        first = panel_index == 0
        for kind, flags, color in (("singular", mask, SINGULAR_COLOR),
                                   ("no-solution", missing, NO_SOLUTION_COLOR)):
            for k, (start, stop) in enumerate(_runs(flags), start=1):
                legend = kind.replace("-", " ") if first and k == 1 else None
                band = panel.axvspan(left[start], right[stop], color=color, alpha=0.25,
                                     linewidth=0, label=legend)
                band.set_gid(f"{kind}-{k}")
        for k, (waypoint, _) in enumerate(pairs, start=1):
            mark = panel.axvline(left[waypoint], color=BREAK_COLOR, linestyle="--", linewidth=1.2,
                                 label="break" if first and k == 1 else None)
            mark.set_gid(f"break-{k}")
            if first:
                top = blended_transform_factory(panel.transData, panel.transAxes)
                label = panel.text(left[waypoint], 1.01, str(k), color=BREAK_COLOR, fontsize=8,
                                   ha="center", va="bottom", transform=top)
                label.set_gid(f"break-{k}-label")
    if pairs:
        lines = [f"{k}: waypoint {waypoint}: {reason}"
                 for k, (waypoint, reason) in enumerate(pairs[:MAX_LISTED_BREAKS], start=1)]
        if len(pairs) > MAX_LISTED_BREAKS:
            lines.append(f"... and {len(pairs) - MAX_LISTED_BREAKS} more breaks")
        reasons = panels[-1].annotate(
            "\n".join(lines), xy=(0.0, 0.0), xycoords="axes fraction", xytext=(0, -30),
            textcoords="offset points", ha="left", va="top", fontsize=8, color=BREAK_COLOR,
        )
        reasons.set_gid("break-reasons")
    panels[-1].set_xlabel("waypoint" if t is None else "t")
    if panels[0].get_legend_handles_labels()[0]:
        panels[0].legend(loc="upper right", fontsize=8)
    if title is None:
        parts = [f"{count} waypoint{'s' if count != 1 else ''}"]
        if pairs:
            parts.append(f"{len(pairs)} break{'s' if len(pairs) != 1 else ''}")
        if mask.any():
            parts.append(f"{int(mask.sum())} singular")
        largest, at = getattr(path, "max_step", None), getattr(path, "max_step_at", None)
        if largest is not None and np.isfinite(largest) and (at is None or at >= 0):
            where = "" if at is None else f" at waypoint {at}"  # -1: no step was measured
            parts.append(f"largest step {largest:.3g}{where}")
        motion = getattr(path, "total_motion", None)
        if motion is not None and np.isfinite(motion):
            parts.append(f"total motion {motion:.3g}")
        name = robot.name if robot is not None and robot.name else "joint path"
        title = f"{name}: {', '.join(parts)}"
    panels[0].set_title(title, fontsize=10, pad=14 if pairs else 6)
    return panels


# --------------------------------------------------------------------------- reachability


def plot_reachability(
    points: npt.ArrayLike,
    count: npt.ArrayLike,
    ax: Axes | None = None,
    *,
    reachable: npt.ArrayLike | None = None,
    title: str | None = None,
) -> Axes:
    r"""A reachability map: which poses of a plane or a box the arm reaches, and how.

    Each pose's position is coloured by its number of inverse-kinematics
    solutions (``robot.ik(Ts).count``, one colour per count, a colour bar beside);
    unreachable poses are light grey. Points in a coordinate plane give a 2D map
    (cells of the grid where ``points`` is one ``(H, W, 3)`` grid, else square
    markers); points of a box give a 3D scatter with the unreachable points as
    small grey dots.

    Parameters
    ----------
    points : (..., 3) array_like
        The positions of the poses [m], in the world frame.
    count : (...) array_like of int
        The number of solutions at each pose (0: unreachable).
    ax : Axes, optional
        A 2D axes (points in a coordinate plane) or a 3D axes; new by default.
    reachable : (...) array_like of bool, optional
        Which poses count as reached (for example ``robot.reachable(Ts)``, or the
        solutions within the limits); ``count > 0`` by default. A pose it calls
        reached must have a solution.
    title : str, optional
        By default: how many of the poses are reached.

    Returns
    -------
    Axes
        The map. Its artist ``"reachability"`` holds the points coloured by count
        (in 3D the reached ones; ``"unreachable"`` the others); the colour bar's
        axes has the gid ``"reachability-colorbar"``.

    Raises
    ------
    DHKinError
        For points not of shape (..., 3) or not finite, a ``count`` or
        ``reachable`` of another shape, a negative or fractional count, a pose
        reached with no solution, or a 2D ``ax`` for points not in a plane.

    Examples
    --------
    >>> x, y = np.meshgrid(np.linspace(-2, 2, 5), np.linspace(-2, 2, 5))
    >>> points = np.stack([x, y, np.zeros_like(x)], axis=-1)
    >>> count = np.where(np.hypot(x, y) <= 1.8, 2, 0)
    >>> ax = plot_reachability(points, count)
    >>> ax.get_title()
    'reachable: 9 of 25 poses (36.0 %)'
    >>> plt.close(ax.figure)
    """
    positions = as_float_array(points, "points")
    if positions.ndim < 1 or positions.shape[-1] != 3 or positions.size == 0:
        raise DHKinError(f"`points` must have shape (..., 3), got {positions.shape}.")
    if not np.isfinite(positions).all():
        raise DHKinError("`points` must be finite.")
    counts = as_float_array(count, "count")
    if counts.shape != positions.shape[:-1]:
        raise DHKinError(
            f"`count` must have the shape of the points, {positions.shape[:-1]}, "
            f"got {counts.shape}."
        )
    whole = np.isfinite(counts) & (counts >= 0) & (counts == np.round(counts))
    if not whole.all():
        raise DHKinError("`count` must hold whole numbers >= 0 (solutions per pose).")
    if reachable is None:
        mask = counts > 0
    else:
        raw = np.asarray(reachable)
        if raw.shape != counts.shape or raw.dtype != bool:
            raise DHKinError(
                f"`reachable` must be booleans of shape {counts.shape}, got {raw.dtype} "
                f"of shape {raw.shape}."
            )
        mask = raw
        empty = mask & (counts == 0)
        if empty.any():
            where = tuple(int(i) for i in np.argwhere(empty)[0])
            raise DHKinError(
                f"`reachable` is true where `count` is 0 at {int(empty.sum())} poses "
                f"(the first at index {where})."
            )
    shown = np.where(mask, counts, 0.0)
    flat, values, flags = positions.reshape(-1, 3), shown.reshape(-1), mask.reshape(-1)
    spread = np.ptp(flat, axis=0)
    flat_axes = spread <= PLANE_TOL * max(float(spread.max()), 1.0)
    planar = bool(flat_axes.any())
    plane = [k for k in range(3) if not flat_axes[k]]
    plane = (plane + [k for k in range(3) if k not in plane])[:2]
    if ax is None:
        figure = plt.figure(figsize=(6.4, 5.2), layout="constrained")
        ax = figure.add_subplot(projection=None if planar else "3d")
    elif not isinstance(ax, Axes):
        raise DHKinError(f"`ax` must be a matplotlib axes, got {type(ax).__name__}.")
    three_d = getattr(ax, "name", None) == "3d"
    if not three_d and not planar:
        raise DHKinError(
            "`points` do not lie in a coordinate plane (x, y or z constant): pass a 3D "
            "axes (fig.add_subplot(projection='3d')) or no `ax`."
        )
    most = max(int(values.max()), 1)
    palette = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, most))
    colormap = ListedColormap([to_rgb(UNREACHABLE_COLOR), *palette[:, :3]])
    norm = BoundaryNorm(np.arange(most + 2) - 0.5, most + 1)
    names = "xyz"
    if three_d:
        axes3d: Axes3D = ax
        far = axes3d.scatter(*flat[~flags].T, s=2, color=UNREACHABLE_COLOR, alpha=0.5,
                             depthshade=False)
        far.set_gid("unreachable")
        drawn = axes3d.scatter(*flat[flags].T, c=values[flags], cmap=colormap, norm=norm, s=12,
                               depthshade=False)
        from dhkin.plotting import _set_equal_limits  # the arm figures' 3D framing

        _set_equal_limits(axes3d, flat)
        axes3d.set_zlabel("z [m]")
        axes3d.set_xlabel("x [m]")
        axes3d.set_ylabel("y [m]")
    else:
        u, v = plane
        if positions.ndim == 3 and min(positions.shape[:2]) >= 2:
            drawn = ax.pcolormesh(positions[..., u], positions[..., v], shown, cmap=colormap,
                                  norm=norm, shading="nearest")
        else:
            drawn = ax.scatter(flat[:, u], flat[:, v], c=values, cmap=colormap, norm=norm,
                               marker="s", s=16)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"{names[u]} [m]")
        ax.set_ylabel(f"{names[v]} [m]")
    drawn.set_gid("reachability")
    bar = ax.figure.colorbar(drawn, ax=ax, ticks=np.arange(most + 1), shrink=0.8)
    bar.set_label("solutions (0: unreachable)")
    bar.ax.set_gid("reachability-colorbar")
    total, reached = len(values), int(flags.sum())
    if title is None:
        title = f"reachable: {reached} of {total} poses ({100.0 * reached / total:.1f} %)"
    ax.set_title(title)
    return ax
