r"""Figures of an arm with matplotlib: links and frames, the workspace, IK solutions.

- :func:`plot` draws the arm as the seed's Figures 3.1–3.11 do: links between the
  frame origins (through the common normals), revolute joints as cylinders and
  prismatic joints as boxes along their axes, and every frame as a labelled
  triad; a batch of configurations is drawn as a ghosted sequence.
- :func:`plot_workspace` scatters the tool positions of joint values sampled
  inside the joint ranges, with sections in the coordinate planes.
- :func:`plot_solutions` draws every inverse-kinematics solution of one pose side
  by side, labelled with its branch (the seed's Figure 4.9 for any arm).
- :func:`plot_path` draws the joint values along a path (``robot.ik_path``) with its
  breaks and singular waypoints marked; :func:`plot_reachability` maps which poses
  of a plane or a box the arm reaches, and with how many solutions (both written in
  :mod:`dhkin.plotting_paths`).
- :func:`plot_ik_family` draws the self-motion of a redundant arm: every solution
  branch of one pose as curves q_j(ψ) against the arm angle, solid where it lies
  within the joint limits (issue 18).

Every artist has a ``gid`` (for example ``"frame-2-x"``, ``"link"``,
``"joint-3"``) so that programs and tests can find what was drawn. Nothing here
calls ``plt.show()``. Needs matplotlib: ``pip install dhkin[plot]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_flag, as_joint_values, as_transform
from dhkin.errors import DHKinError
from dhkin.geometry import characteristic_length, home, joint_ranges
from dhkin.joints import Convention
from dhkin.robot import Robot

try:
    import matplotlib.pyplot as plt
    from matplotlib.axes import Axes
    from matplotlib.colors import to_rgb
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
except ImportError as error:  # pragma: no cover - exercised only without matplotlib
    raise ImportError(
        "dhkin's figures need matplotlib; install it with: pip install dhkin[plot]"
    ) from error

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d.axes3d import Axes3D

    from dhkin.ik.family import IKFamily
    from dhkin.ik.result import IKResult

__all__ = [
    "plot", "plot_ik_family", "plot_path", "plot_reachability", "plot_solutions",
    "plot_workspace",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")
"""Colours of the x, y and z axes of a frame (red, green, blue)."""
LINK_COLOR = "0.3"
REVOLUTE_COLOR = "#e69f00"
PRISMATIC_COLOR = "#56b4e9"
TOOL_COLOR = "#9467bd"
TARGET_COLOR = "#000000"

FRAME_SIZE = 0.15
"""Length of a frame's axes, as a fraction of the robot's characteristic length."""
JOINT_RADIUS = 0.035
"""Radius of a joint's cylinder (half-width of its box), same fraction."""
JOINT_LENGTH = 0.12
"""Length of a joint's cylinder or box along its axis, same fraction."""
CYLINDER_SIDES = 12
"""Sides of the prism that draws a revolute joint's cylinder (even)."""
MAX_GHOSTS = 40
"""Most ghosts drawn of a trajectory; longer ones are drawn at evenly spaced steps."""
GHOST_ALPHA = (0.08, 0.4)
"""Opacity of the first and the last ghost of a trajectory."""
DEFAULT_VIEW = (25.0, -60.0)
"""Elevation and azimuth of the camera [deg]."""
DEFAULT_SAMPLES = 20_000
"""Joint configurations sampled by :func:`plot_workspace`."""
BRANCH_COLORS = ("#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#d55e00",
                 "#f0e442", "#000000")
"""Colours of the branches of :func:`plot_ik_family` (Okabe–Ito, colour-blind safe)."""
OUTSIDE_ALPHA = 0.3
"""Opacity of the stretches of a branch outside the joint limits."""


# --------------------------------------------------------------------------- geometry


def link_points(robot: Robot, q: FloatArray) -> FloatArray:
    r"""The corners of the arm's polyline, ``(..., 2n + 1, 3)`` in the world [m].

    The sequence :math:`o_0, c_1, o_1, \ldots, c_n, o_n`, where :math:`c_i` is the
    corner of link i. Standard DH (3.10): :math:`A_i` moves :math:`d_i` along
    :math:`z_{i-1}` to :math:`c_i = o_{i-1} + d_i z_{i-1}`, then :math:`a_i` along
    the common normal :math:`x_i` to :math:`o_i`. Modified DH: :math:`a_{i-1}`
    along :math:`x_{i-1}` to :math:`c_i`, then :math:`d_i` along :math:`z_i`.

    Parameters
    ----------
    robot : Robot
    q : (..., n) array_like
        Joint values [rad or m].

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0.5, 0)])
    >>> link_points(robot, [0.0]).round(12).tolist()
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [1.0, 0.0, 0.5]]
    """
    q = as_joint_values(q, robot.n)
    frames = robot.fk_all(q)
    origins = frames[..., :3, 3]
    table = np.asarray(robot.table)
    if robot.convention is Convention.MODIFIED:
        corners = origins[..., :-1, :] + table[:, 0, None] * frames[..., :-1, :3, 0]
    else:
        prismatic = np.array([kind == "P" for kind in robot.kinds])
        d = table[:, 2] + np.where(prismatic, q, 0.0)
        corners = origins[..., :-1, :] + d[..., None] * frames[..., :-1, :3, 2]
    points = np.empty((*q.shape[:-1], 2 * robot.n + 1, 3))
    points[..., 0::2, :] = origins
    points[..., 1::2, :] = corners
    return points


def _joint_solid(
    frame: FloatArray, kind: str, radius: float, length: float
) -> list[FloatArray]:
    """Faces of a cylinder (revolute) or box (prismatic) along the z-axis of ``frame``."""
    sides = 4 if kind == "P" else CYLINDER_SIDES
    angles = 2.0 * np.pi * (np.arange(sides) + (0.5 if kind == "P" else 0.0)) / sides
    circle = np.cos(angles)[:, None] * frame[:3, 0] + np.sin(angles)[:, None] * frame[:3, 1]
    if kind == "P":
        circle = circle * math.sqrt(2.0)  # a square of half-width `radius`
    origin, axis = frame[:3, 3], frame[:3, 2]
    bottom = origin + radius * circle - 0.5 * length * axis
    top = origin + radius * circle + 0.5 * length * axis
    following = np.roll(np.arange(sides), -1)
    mantle = np.stack([bottom, bottom[following], top[following], top], axis=1)
    if kind == "P":
        return [*mantle, top, bottom[::-1]]
    # caps as fans of 4-vertex faces, so that every polygon has the same length
    # (matplotlib pads ragged polygons with huge fill values that overflow)
    even = np.arange(0, sides, 2)
    after, next_after = following[even], following[following[even]]
    top_centre = np.broadcast_to(origin + 0.5 * length * axis, (len(even), 3))
    bottom_centre = np.broadcast_to(origin - 0.5 * length * axis, (len(even), 3))
    top_cap = np.stack([top_centre, top[even], top[after], top[next_after]], axis=1)
    bottom_cap = np.stack(
        [bottom_centre, bottom[next_after], bottom[after], bottom[even]], axis=1
    )
    return [*mantle, *top_cap, *bottom_cap]


# --------------------------------------------------------------------------- helpers


def _axes3d(ax: Any) -> Axes3D:
    if ax is None:
        figure = plt.figure(figsize=(6.4, 6.0))
        return figure.add_subplot(projection="3d")
    if getattr(ax, "name", None) != "3d":
        raise DHKinError(
            "`ax` must be a 3D axes (fig.add_subplot(projection='3d')), "
            f"got {type(ax).__name__}."
        )
    return ax


def _configurations(robot: Robot, q: npt.ArrayLike | None) -> FloatArray:
    """``q`` as ``(N, n)``: one configuration or a flattened batch."""
    values = home(robot) if q is None else as_joint_values(q, robot.n)
    return values.reshape(-1, robot.n)


def _set_equal_limits(ax: Axes3D, points: FloatArray, margin: float = 0.05) -> None:
    """Cube limits around ``points`` (M, 3) so that the three axes share one scale."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    half = max(float(np.max(high - low)) / 2.0, 1e-9) * (1.0 + margin)
    ax.set_xlim3d(centre[0] - half, centre[0] + half)
    ax.set_ylim3d(centre[1] - half, centre[1] + half)
    ax.set_zlim3d(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _triad(
    ax: Axes3D,
    frame: FloatArray,
    length: float,
    labels: Sequence[str] | None,
    gid: str,
    names: Sequence[str] = ("x", "y", "z"),
    linewidth: float = 1.6,
) -> FloatArray:
    """Draw the axes of ``frame``; return their tips (3, 3)."""
    origin = frame[:3, 3]
    tips = origin + length * frame[:3, :3].T
    for k, name in enumerate(names):
        (line,) = ax.plot(
            *np.stack([origin, tips[k]]).T, color=AXIS_COLORS[k], linewidth=linewidth
        )
        line.set_gid(f"{gid}-{name}")
        if labels is not None:
            position = origin + 1.18 * length * frame[:3, k]
            text = ax.text(
                *position, labels[k], color=AXIS_COLORS[k], fontsize=9,
                ha="center", va="center",
            )
            text.set_gid(f"{gid}-{name}-label")
    return tips


SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def _frame_labels(i: int, tool_is_frame: bool) -> list[str]:
    """``x₁, y₁, z₁`` (Unicode subscripts: no mathtext to parse); ``x₆ ≡ n`` for a bare tool."""
    labels = [f"{axis}{str(i).translate(SUBSCRIPTS)}" for axis in "xyz"]
    if tool_is_frame:
        labels = [f"{label} ≡ {tool}" for label, tool in zip(labels, "nsa")]
    return labels


# --------------------------------------------------------------------------- plot


def plot(
    robot: Robot,
    q: npt.ArrayLike | None = None,
    ax: Axes3D | None = None,
    *,
    frames: bool = True,
    labels: bool = True,
    joints: bool = True,
    frame_size: float | None = None,
    ghosts: int = MAX_GHOSTS,
    color: Any = LINK_COLOR,
    view: tuple[float, float] | None = DEFAULT_VIEW,
    title: str | None = None,
) -> Axes3D:
    r"""Draw the arm at ``q``: links, joints and DH frames (seed Figures 3.1–3.11).

    Links are segments from :math:`o_{i-1}` to :math:`o_i` through the corner
    where the common normal meets the joint axis (:func:`link_points`). Joint i
    is a cylinder (revolute) or a box (prismatic) along :math:`z_{i-1}`
    (standard DH) or :math:`z_i` (modified DH), the axis it moves about or along.
    Frame i is an x/y/z triad (red, green, blue) labelled ``x₁, y₁, z₁``;
    the tool frame ``fk(q)`` is labelled n, s, a (normal, sliding, approach),
    or ``x₆ ≡ n`` etc. when the tool is frame n. A batch of
    configurations (a trajectory) is drawn as ghosts fading in towards the last
    one, which is drawn in full.

    Parameters
    ----------
    robot : Robot
        The arm.
    q : (n,) or (..., n) array_like, optional
        Joint values [rad or m]; a batch is a sequence. :func:`dhkin.geometry.home`
        (zero, moved into the limits) by default.
    ax : Axes3D, optional
        A 3D axes to draw into; a new figure by default.
    frames : bool
        Draw frames 0..n (the tool frame is always drawn).
    labels : bool
        Label the axes of the frames.
    joints : bool
        Draw the joints as cylinders and boxes.
    frame_size : float, optional
        Length of the frames' axes [m]; a fraction of the robot's size by default.
    ghosts : int
        Most configurations of a batch drawn as ghosts before the last one;
        a longer batch is drawn at evenly spaced steps.
    color : matplotlib colour
        Colour of the links.
    view : (float, float) or None
        Camera elevation and azimuth [deg]; None keeps the axes' view.
    title : str, optional
        The axes' title; the robot's name by default.

    Returns
    -------
    Axes3D
        The axes drawn into. Artists carry gids: ``"link"``, ``"tool-link"``,
        ``"ghosts"``, ``"joint-{i}"``, ``"frame-{i}-{x|y|z}"`` (and ``-label``),
        ``"tool-{n|s|a}"`` (and ``-label``).

    Raises
    ------
    DHKinError
        If ``q`` has the wrong length or a non-finite entry, or ``ax`` is not 3D.

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], name="planar")
    >>> ax = plot(robot, [0.3, 0.6])
    >>> [text.get_text() for text in ax.texts][:3]
    ['x₀', 'y₀', 'z₀']
    >>> plt.close(ax.figure)
    """
    frames, labels, joints = (as_flag(value, name) for value, name in
                              ((frames, "frames"), (labels, "labels"), (joints, "joints")))
    configurations = _configurations(robot, q)
    ax = _axes3d(ax)
    scale = characteristic_length(robot)
    size = FRAME_SIZE * scale if frame_size is None else float(frame_size)
    points = link_points(robot, configurations)  # (N, 2n + 1, 3)
    all_frames = robot.fk_all(configurations)  # (N, n + 1, 4, 4)
    tools = all_frames[:, -1] @ robot.tool
    has_tool = not np.array_equal(robot.tool, np.eye(4))
    if has_tool:
        points = np.concatenate([points, tools[:, None, :3, 3]], axis=1)
    drawn = [points.reshape(-1, 3)]

    if len(configurations) > 1:
        count = min(max(int(ghosts), 1), len(configurations) - 1)
        shown = np.unique(np.linspace(0, len(configurations) - 2, count).round().astype(int))
        earlier = points[shown]
        segments = np.stack([earlier[:, :-1], earlier[:, 1:]], axis=2).reshape(-1, 2, 3)
        alpha = np.repeat(np.linspace(*GHOST_ALPHA, len(shown)), points.shape[1] - 1)
        colors = np.zeros((len(alpha), 4))
        colors[:, :3] = np.asarray(to_rgb(color))
        colors[:, 3] = alpha
        ghost_lines = Line3DCollection(segments, colors=colors, linewidths=1.5)
        ghost_lines.set_gid("ghosts")
        ax.add_collection3d(ghost_lines)

    last = points[-1]
    end = 2 * robot.n + 1
    (line,) = ax.plot(*last[:end].T, color=color, linewidth=3.0, solid_capstyle="round")
    line.set_gid("link")
    if has_tool:
        (tool_line,) = ax.plot(*last[end - 1:].T, color=TOOL_COLOR, linewidth=2.0)
        tool_line.set_gid("tool-link")

    frame_stack = all_frames[-1]
    if joints:
        modified = robot.convention is Convention.MODIFIED
        for i, kind in enumerate(robot.kinds, start=1):
            axis_frame = frame_stack[i] if modified else frame_stack[i - 1]
            faces = _joint_solid(axis_frame, kind, JOINT_RADIUS * scale, JOINT_LENGTH * scale)
            solid = Poly3DCollection(
                faces, facecolors=PRISMATIC_COLOR if kind == "P" else REVOLUTE_COLOR,
                edgecolors="0.25", linewidths=0.3, alpha=0.9,
            )
            solid.set_gid(f"joint-{i}")
            ax.add_collection3d(solid)
            drawn.append(np.concatenate(faces))

    if frames:
        for i in range(robot.n + 1):
            tool_is_frame = i == robot.n and not has_tool
            tips = _triad(
                ax, frame_stack[i], size,
                _frame_labels(i, tool_is_frame) if labels else None, f"frame-{i}",
            )
            drawn.append(tips)
    if has_tool or not frames:
        tips = _triad(
            ax, tools[-1], 1.2 * size, ("n", "s", "a") if labels else None, "tool",
            names=("n", "s", "a"), linewidth=2.2,
        )
        drawn.append(tips)

    _set_equal_limits(ax, np.concatenate(drawn))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if view is not None:
        ax.view_init(elev=view[0], azim=view[1])
    ax.set_title(robot.name if title is None else title)
    return ax


# --------------------------------------------------------------------------- workspace


def _workspace_samples(
    robot: Robot, samples: int | npt.ArrayLike, seed: int | np.random.Generator
) -> FloatArray:
    if isinstance(samples, (int, np.integer)) and not isinstance(samples, bool):
        if samples < 1:
            raise DHKinError(f"`samples` must be a positive count, got {samples}.")
        rng = np.random.default_rng(seed)
        ranges = joint_ranges(robot)
        return rng.uniform(ranges[0], ranges[1], size=(int(samples), robot.n))
    return as_joint_values(samples, robot.n, name="samples").reshape(-1, robot.n)


def plot_workspace(
    robot: Robot,
    samples: int | npt.ArrayLike = DEFAULT_SAMPLES,
    ax: Axes3D | None = None,
    *,
    kind: str = "scatter",
    sections: Sequence[str] = ("xy", "xz", "yz"),
    slab: float | None = 0.05,
    seed: int | np.random.Generator = 0,
    arm: bool = True,
) -> dict[str, Axes]:
    r"""The reachable tool positions: a 3D point cloud and sections in planes.

    Joint values are drawn uniformly inside :func:`dhkin.geometry.joint_ranges`
    (the limits; [−π, π] or [0, L] where a joint has none), and the tool
    positions come from one batched :meth:`~dhkin.Robot.fk` (3.5).

    Parameters
    ----------
    robot : Robot
        The arm.
    samples : int or (N, n) array_like
        How many configurations to sample, or the configurations themselves.
    ax : Axes3D, optional
        Draw only the point cloud, into this 3D axes. By default a new figure
        holds the cloud and one panel per section.
    kind : {"scatter", "density"}
        Sections as points, or as a 2D histogram of the points.
    sections : sequence of {"xy", "xz", "yz"}
        Planes to cut the workspace with, through the centre of the box that
        bounds the reachable points.
    slab : float or None
        Thickness of a section, as a fraction of the workspace's largest
        extent; the points within half of it from the plane are shown. None
        projects every point onto the plane instead.
    seed : int or numpy.random.Generator
        Seed of the sampling.
    arm : bool
        Draw the arm at :func:`dhkin.geometry.home` in the 3D panel.

    Returns
    -------
    dict of str to Axes
        ``"3d"`` and one entry per section.

    Raises
    ------
    DHKinError
        For a bad ``samples``, ``kind`` or section name, or a non-3D ``ax``.

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], qlim=[(-1, 1), (-2, 2)])
    >>> panels = plot_workspace(robot, samples=500)
    >>> sorted(panels)
    ['3d', 'xy', 'xz', 'yz']
    >>> plt.close(panels["3d"].figure)
    """
    arm = as_flag(arm, "arm")
    if kind not in ("scatter", "density"):
        raise DHKinError(f"`kind` must be 'scatter' or 'density', got {kind!r}.")
    planes = {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}
    unknown = [name for name in sections if name not in planes]
    if unknown:
        raise DHKinError(f"`sections` must be among 'xy', 'xz', 'yz', got {unknown[0]!r}.")
    if slab is not None and not slab > 0:
        raise DHKinError(f"`slab` must be a positive fraction or None, got {slab!r}.")
    q = _workspace_samples(robot, samples, seed)
    points = robot.fk(q)[:, :3, 3]

    if ax is not None:
        panels: dict[str, Axes] = {"3d": _axes3d(ax)}
        sections = ()
    else:
        count = len(sections)
        figure = plt.figure(figsize=(5.5 + 4.2 * count, 5.0), layout="constrained")
        grid = figure.add_gridspec(1, 1 + count, width_ratios=[1.3] + [1.0] * count)
        panels = {"3d": figure.add_subplot(grid[0, 0], projection="3d")}
        for column, name in enumerate(sections, start=1):
            panels[name] = figure.add_subplot(grid[0, column])

    cloud: Axes3D = panels["3d"]
    (dots,) = cloud.plot(*points.T, linestyle="none", marker=".", markersize=1.5,
                         color="#1f77b4", alpha=0.25)
    dots.set_gid("workspace")
    if arm:
        plot(robot, None, cloud, frames=False, labels=False, view=None, title="")
    _set_equal_limits(cloud, points)
    cloud.set_xlabel("x [m]")
    cloud.set_ylabel("y [m]")
    cloud.set_zlabel("z [m]")
    cloud.set_title(f"{robot.name + ': ' if robot.name else ''}workspace, {len(points)} samples")

    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2.0
    extent = float(np.max(high - low))
    half = None if slab is None else 0.5 * slab * max(extent, 1e-12)
    for name in sections:
        u, v, w = planes[name]
        inside = (
            np.ones(len(points), dtype=bool) if half is None
            else np.abs(points[:, w] - centre[w]) <= half
        )
        section = points[inside]
        panel = panels[name]
        if kind == "density":
            bins = int(np.clip(np.sqrt(len(section)) / 1.5, 10, 80))
            pad = 0.02 * extent + 1e-9
            box = [[low[u] - pad, high[u] + pad], [low[v] - pad, high[v] + pad]]
            *_, mesh = panel.hist2d(
                section[:, u], section[:, v], bins=bins, range=box, cmap="Blues", cmin=1
            )
            mesh.set_gid(f"section-{name}")
        else:
            (dots2d,) = panel.plot(section[:, u], section[:, v], linestyle="none", marker=".",
                                   markersize=1.5, color="#1f77b4", alpha=0.4)
            dots2d.set_gid(f"section-{name}")
        panel.set_aspect("equal", adjustable="datalim")
        panel.set_xlabel(f"{'xyz'[u]} [m]")
        panel.set_ylabel(f"{'xyz'[v]} [m]")
        where = (
            "projection" if half is None
            else f"|{'xyz'[w]} − {centre[w]:.3g}| ≤ {half:.3g} m"
        )
        panel.set_title(f"{name}-section ({where}, {len(section)} points)", fontsize=9)
    return panels


# --------------------------------------------------------------------------- solutions


def plot_solutions(
    robot: Robot,
    T: npt.ArrayLike,
    *,
    q_near: npt.ArrayLike | None = None,
    limits: bool = True,
    frames: bool = False,
    labels: bool = False,
    columns: int = 4,
    result: IKResult | None = None,
) -> list[Axes]:
    """Every inverse-kinematics solution of the pose ``T``, side by side (seed Figure 4.9).

    Solves ``robot.ik(T)`` (4.2) and draws each solution with :func:`plot` in its
    own panel, titled with its branch labels (for example "left, elbow-up,
    no-flip"), all panels at one scale, each with the target pose as a black
    triad.

    Parameters
    ----------
    robot : Robot
        The arm.
    T : (4, 4) array_like
        One target pose of the tool in the world.
    q_near, limits
        Passed to :meth:`dhkin.Robot.ik`.
    frames, labels : bool
        Draw (and label) frames 0..n in every panel.
    columns : int
        Panels per row.
    result : IKResult, optional
        The solutions, when already computed; ``robot.ik`` is not called then.

    Returns
    -------
    list of Axes
        One 3D axes per solution, in the order of the result. Where the pose has
        no solution, one 2D axes that states the reason.

    Raises
    ------
    InvalidPoseError
        If ``T`` is not one rigid transform.
    """
    limits, frames, labels = (as_flag(value, name) for value, name in
                              ((limits, "limits"), (frames, "frames"), (labels, "labels")))
    target = as_transform(T)
    if target.shape != (4, 4):
        raise DHKinError(f"`T` must be one (4, 4) pose, got shape {target.shape}.")
    if not isinstance(columns, int) or columns < 1:
        raise DHKinError(f"`columns` must be a positive integer, got {columns!r}.")
    if result is None:
        result = robot.ik(target, q_near=q_near, limits=limits)  # type: ignore[assignment]
    assert result is not None
    count = len(result.q)
    name = robot.name or "robot"
    if count == 0:
        figure = plt.figure(figsize=(6.0, 2.5))
        panel = figure.add_subplot()
        panel.set_axis_off()
        panel.text(0.5, 0.5, f"no solution:\n{result.reason}", ha="center", va="center",
                   wrap=True, transform=panel.transAxes)
        panel.set_title(f"{name}: inverse kinematics")
        return [panel]

    per_row = min(count, columns)
    rows = -(-count // per_row)
    figure = plt.figure(figsize=(4.0 * per_row, 4.2 * rows + 0.6))
    size = FRAME_SIZE * characteristic_length(robot)
    panels: list[Axes] = []
    panels3d: list[Axes3D] = []
    for k, (q, branch) in enumerate(zip(result.q, result.branches)):
        panel = figure.add_subplot(rows, per_row, k + 1, projection="3d")
        heading = ", ".join(branch) if branch else f"solution {k + 1}"
        if not result.within_limits[k]:
            heading += " (outside limits)"
        plot(robot, q, panel, frames=frames, labels=labels, title=heading)
        _triad(panel, target, 1.6 * size, None, "target", linewidth=1.0)
        for line in panel.lines[-3:]:
            line.set_color(TARGET_COLOR)
            line.set_linestyle("--")
        panels.append(panel)
        panels3d.append(panel)
    bounds = np.array([[p.get_xlim3d(), p.get_ylim3d(), p.get_zlim3d()] for p in panels3d])
    corners = np.stack([bounds[:, :, 0].min(axis=0), bounds[:, :, 1].max(axis=0)])
    for panel in panels3d:
        _set_equal_limits(panel, corners, margin=0.0)
    heading = f"{name}: {count} solution{'s' if count != 1 else ''} ({result.method})"
    if result.singular:
        heading += f"; singular: {result.reason}"
    figure.suptitle(heading)
    return panels


def _broken(psi: FloatArray, values: FloatArray, keep: BoolArray) -> tuple[FloatArray, FloatArray]:
    """``values`` where ``keep`` holds, NaN elsewhere and at jumps of more than π (a wrap)."""
    out = np.where(keep, values, np.nan)
    jump = np.concatenate([[False], np.abs(np.diff(values)) > np.pi])
    out = np.where(jump, np.nan, out)
    return psi, out


def plot_ik_family(
    robot: Robot,
    T: npt.ArrayLike,
    *,
    family: IKFamily | None = None,
    samples: int | None = None,
    psi: float | None = None,
    columns: int = 2,
) -> list[Axes]:
    """The self-motion of a redundant arm at the pose ``T``: each joint against ψ (issue 18).

    One panel per joint; every branch of :meth:`dhkin.Robot.ik_family` is a curve in
    its own colour, solid where the whole configuration lies within the joint limits
    and faint where it does not, with the joint's limits as dashed lines. Curves are
    broken where an angle wraps by 2π.

    Parameters
    ----------
    robot : Robot
        A redundant arm that :func:`dhkin.ik.family.ik_family` traces (an S-R-S arm).
    T : (4, 4) array_like
        One target pose of the tool in the world.
    family : IKFamily, optional
        The family, when already computed; ``robot.ik_family`` is not called then.
    samples : int, optional
        Passed to ``robot.ik_family``.
    psi : float, optional
        An arm angle to mark with a vertical line (a chosen solution's).
    columns : int
        Panels per row.

    Returns
    -------
    list of Axes
        One axes per joint (artists with gids ``"branch-b-joint-j"`` for the part
        within the limits, ``"branch-b-joint-j-outside"``, ``"limit-j"``,
        ``"arm-angle"``), then the axes of the legend.
    """
    target = as_transform(T)
    if target.shape != (4, 4):
        raise DHKinError(f"`T` must be one (4, 4) pose, got shape {target.shape}.")
    if not isinstance(columns, int) or columns < 1:
        raise DHKinError(f"`columns` must be a positive integer, got {columns!r}.")
    if family is None:
        options = {} if samples is None else {"samples": samples}
        family = robot.ik_family(target, **options)
    n = family.q.shape[-1]
    rows = -(-(n + 1) // columns)
    figure = plt.figure(figsize=(4.2 * columns, 2.3 * rows + 0.6))
    panels: list[Axes] = []
    lower, upper = robot.qlim
    for j in range(n):
        panel = figure.add_subplot(rows, columns, j + 1)
        for b in range(family.q.shape[0]):
            color = BRANCH_COLORS[b % len(BRANCH_COLORS)]
            values = family.q[b, :, j]
            inside = family.within_limits[b]
            panel.plot(*_broken(family.psi, values, np.ones_like(inside)), color=color,
                       alpha=OUTSIDE_ALPHA, linewidth=0.8, gid=f"branch-{b}-joint-{j + 1}-outside")
            panel.plot(*_broken(family.psi, values, inside), color=color, linewidth=1.6,
                       gid=f"branch-{b}-joint-{j + 1}")
        for bound in (lower[j], upper[j]):
            if np.isfinite(bound):
                panel.axhline(bound, color="0.4", linestyle="--", linewidth=0.8,
                              gid=f"limit-{j + 1}")
        if psi is not None:
            panel.axvline(psi, color=TARGET_COLOR, linewidth=0.8, gid="arm-angle")
        panel.set_xlim(-np.pi, np.pi)
        panel.set_ylabel(f"q{j + 1} [rad]")
        if j >= n - columns:
            panel.set_xlabel(f"{family.parameter} [rad]")
        panels.append(panel)
    legend = figure.add_subplot(rows, columns, n + 1)
    legend.set_axis_off()
    handles = [legend.plot([], [], color=BRANCH_COLORS[b % len(BRANCH_COLORS)],
                           label=", ".join(labels))[0]
               for b, labels in enumerate(family.branches)]
    legend.legend(handles=handles, loc="center", fontsize="small", frameon=False)
    panels.append(legend)
    name = robot.name or "robot"
    heading = f"{name}: self-motion of the pose, {len(family.branches)} branches"
    if family.reason:
        heading += f" (no solution: {family.reason})"
    figure.suptitle(heading)
    figure.tight_layout()
    return panels


from dhkin.plotting_paths import plot_path, plot_reachability  # noqa: E402
