"""Tests of dhkin.plotting: what the figures draw, checked against fk and fk_all (issue 7).

Plots use the Agg backend (tests/conftest.py). Every artist is found by its gid
and its coordinates are compared with the frames of ``robot.fk_all``; every
figure is closed.
"""

from __future__ import annotations

import functools
import importlib
import io
import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import DHKinError, Robot
from dhkin.geometry import characteristic_length, joint_ranges
from dhkin.ik.result import IKResult
from dhkin.plotting import (
    link_points,
    plot,
    plot_ik_family,
    plot_path,
    plot_reachability,
    plot_solutions,
    plot_workspace,
)
from dhkin.transforms import rot_x, rot_z, translation

TOL = 1e-12
SUBSCRIPTS = str.maketrans("0123456789", "".join(chr(0x2080 + k) for k in range(10)))
SIZE = 0.1  # frame_size passed explicitly, so that expected tips do not use plotting's defaults


def _robots() -> dict[str, Robot]:
    """Both conventions, prismatic joints, base and tool; and every built-in model."""
    tool = translation([0.0, 0.05, 0.1]) @ rot_x(0.4)
    robots = {
        "planar": Robot.from_table([(1.0, 0, 0, 0), (0.8, 0, 0, 0)], name="planar"),
        "stanford-like": Robot.from_table(
            [(0, -np.pi / 2, 0.4, 0), (0, np.pi / 2, 0.15, 0), (0, 0, 0.3, 0),
             (0, -np.pi / 2, 0, 0), (0, np.pi / 2, 0, 0), (0, 0, 0.1, 0)],
            joints="RRPRRR", qlim=[None, None, (0.1, 0.8), None, None, None], tool=tool,
        ),
        "modified": Robot.from_table(
            [(0, 0, 0.3, 0.2), (0.4, 0.5, 0, -0.3), (0.3, np.pi, 0.05, 0.1), (0.1, -0.7, 0.1, 0.4)],
            joints="RRPR", convention="modified", base=translation([0.2, -0.1, 0.3]) @ rot_z(0.5),
            tool=tool,
        ),
    }
    for name in dhkin.models.names():
        robots[f"model-{name}"] = dhkin.models.get(name)
    return robots


ROBOTS = _robots()


@pytest.fixture(autouse=True)
def _close_figures():
    """Close every figure a test opened."""
    yield
    plt.close("all")


def _random_q(robot: Robot, seed: int, shape: tuple[int, ...] = ()) -> np.ndarray:
    ranges = joint_ranges(robot)
    return np.random.default_rng(seed).uniform(ranges[0], ranges[1], size=(*shape, robot.n))


def _by_gid(ax, gid: str):
    found = [a for a in [*ax.lines, *ax.collections, *ax.texts] if a.get_gid() == gid]
    assert len(found) == 1, f"expected one artist with gid {gid!r}, found {len(found)}"
    return found[0]


def _line_points(line) -> np.ndarray:
    return np.array(line.get_data_3d()).T


@functools.cache
def _drawing(key: str) -> tuple[np.ndarray, object]:
    """One drawing per robot (q, axes), shared by the tests that only read its artists."""
    robot = ROBOTS[key]
    q = _random_q(robot, seed=1)
    ax = plot(robot, q, frame_size=SIZE)
    plt.close(ax.figure)  # the artists stay readable
    return q, ax


# --------------------------------------------------------------------------- plot


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_plot_draws_the_frames_of_fk_all(key: str) -> None:
    """Each frame i is a triad from o_i along x_i, y_i, z_i of fk_all, labelled x_i, y_i, z_i."""
    robot = ROBOTS[key]
    q, ax = _drawing(key)
    frames = robot.fk_all(q)
    has_tool = not np.array_equal(robot.tool, np.eye(4))
    for i in range(robot.n + 1):
        origin = frames[i, :3, 3]
        for k, axis in enumerate("xyz"):
            direction = frames[i, :3, k]
            assert_allclose(_line_points(_by_gid(ax, f"frame-{i}-{axis}")),
                            [origin, origin + SIZE * direction], atol=TOL)
            label = _by_gid(ax, f"frame-{i}-{axis}-label")
            assert label.get_text().startswith(axis + str(i).translate(SUBSCRIPTS))
            offset = np.array(label.get_position_3d()) - origin
            assert np.linalg.norm(offset) > SIZE
            assert_allclose(offset / np.linalg.norm(offset), direction, atol=1e-9)
    last_labels = [_by_gid(ax, f"frame-{robot.n}-{axis}-label").get_text() for axis in "xyz"]
    if has_tool:
        assert not any("≡" in text for text in last_labels)
    else:
        assert [text[-3:] for text in last_labels] == ["≡ n", "≡ s", "≡ a"]


@pytest.mark.parametrize("key", sorted(ROBOTS))
def test_plot_links_pass_through_the_origins_and_common_normals(key: str) -> None:
    """The link polyline is o_0, c_1, o_1, ..., o_n; c_i splits link i into its d and a parts."""
    robot = ROBOTS[key]
    q, ax = _drawing(key)
    frames = robot.fk_all(q)
    points = _line_points(_by_gid(ax, "link"))
    assert points.shape == (2 * robot.n + 1, 3)
    assert_allclose(points[0::2], frames[:, :3, 3], atol=1e-12)
    table = robot.table
    for i in range(1, robot.n + 1):
        before, corner, after = points[2 * i - 2], points[2 * i - 1], points[2 * i]
        if robot.convention is dhkin.Convention.MODIFIED:
            # a_{i-1} along x_{i-1}, then d_i along z_i
            along, across, length_along = frames[i - 1, :3, 0], frames[i, :3, 2], table[i - 1, 0]
            length_across = robot.joints[i - 1].dh_row(q[i - 1])[2]
        else:
            # d_i along z_{i-1}, then a_i along the common normal x_i
            along, across = frames[i - 1, :3, 2], frames[i, :3, 0]
            length_along, length_across = robot.joints[i - 1].dh_row(q[i - 1])[2], table[i - 1, 0]
        assert_allclose(corner - before, length_along * along, atol=1e-12)
        assert_allclose(after - corner, length_across * across, atol=1e-12)


@pytest.mark.parametrize(("key", "frames"), [("stanford-like", True), ("modified", True),
                                             ("model-puma560", False)])
def test_plot_tool_frame_is_fk_labelled_n_s_a(key: str, frames: bool) -> None:
    """The tool triad starts at fk(q)'s origin along its n, s, a columns, labelled n, s, a."""
    robot = ROBOTS[key]
    q = _random_q(robot, seed=3)
    pose = robot.fk(q)
    ax = plot(robot, q, frames=frames, frame_size=SIZE)
    for k, axis in enumerate("nsa"):
        points = _line_points(_by_gid(ax, f"tool-{axis}"))
        assert_allclose(points[0], pose[:3, 3], atol=TOL)
        direction = (points[1] - points[0]) / np.linalg.norm(points[1] - points[0])
        assert_allclose(direction, pose[:3, k], atol=1e-12)
        assert _by_gid(ax, f"tool-{axis}-label").get_text() == axis
    if not np.array_equal(robot.tool, np.eye(4)):
        link = _line_points(_by_gid(ax, "tool-link"))
        assert_allclose(link, [robot.fk_all(q)[-1, :3, 3], pose[:3, 3]], atol=TOL)


def test_plot_draws_one_solid_per_joint_and_equal_axes() -> None:
    """Joint i is one solid; the three axes share one scale and contain every frame origin."""
    robot = ROBOTS["stanford-like"]
    q = _random_q(robot, seed=4)
    ax = plot(robot, q)
    solids = [c for c in ax.collections if (c.get_gid() or "").startswith("joint-")]
    assert sorted(c.get_gid() for c in solids) == [f"joint-{i}" for i in range(1, robot.n + 1)]
    spans = [np.ptp(limits) for limits in (ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())]
    assert_allclose(spans, [spans[0]] * 3, rtol=1e-12)
    low = [ax.get_xlim3d()[0], ax.get_ylim3d()[0], ax.get_zlim3d()[0]]
    high = [ax.get_xlim3d()[1], ax.get_ylim3d()[1], ax.get_zlim3d()[1]]
    origins = robot.fk_all(q)[:, :3, 3]
    assert np.all(origins >= low)
    assert np.all(origins <= high)
    assert ax.get_title() == robot.name


def test_plot_trajectory_is_ghosted_and_ends_at_the_last_configuration() -> None:
    """A (2, 3, n) batch draws 5 fading ghosts and the last in full; a long one at most `ghosts`."""
    robot = ROBOTS["model-puma560"] if "model-puma560" in ROBOTS else ROBOTS["stanford-like"]
    q = _random_q(robot, seed=5, shape=(2, 3))
    ax = plot(robot, q)
    ghosts = _by_gid(ax, "ghosts")
    per_configuration = 2 * robot.n + (0 if np.array_equal(robot.tool, np.eye(4)) else 1)
    alpha = ghosts.get_colors()[:, 3]
    assert len(alpha) == 5 * per_configuration
    assert np.all(np.diff(alpha) >= 0)
    assert alpha[0] < alpha[-1] < 1
    last = q.reshape(-1, robot.n)[-1]
    assert_allclose(_line_points(_by_gid(ax, "link"))[0::2], robot.fk_all(last)[:, :3, 3], atol=TOL)
    long = plot(robot, _random_q(robot, seed=5, shape=(500,)), ghosts=10)
    assert len(_by_gid(long, "ghosts").get_colors()) == 10 * per_configuration


def test_plot_renders_every_builtin_robot_to_png() -> None:
    """Every robot renders to a PNG without error (both conventions, prismatic joints, tools)."""
    for key, robot in ROBOTS.items():
        ax = plot(robot, _random_q(robot, seed=6))
        buffer = io.BytesIO()
        ax.figure.savefig(buffer, format="png", dpi=30)
        assert buffer.getvalue()[:8] == b"\x89PNG\r\n\x1a\n", key
        plt.close(ax.figure)


def test_plot_into_given_axes_and_home_default() -> None:
    """plot draws into a given 3D axes and returns it; q=None draws home (zero, within limits)."""
    robot = ROBOTS["stanford-like"]
    figure = plt.figure()
    ax = figure.add_subplot(projection="3d")
    assert plot(robot, None, ax, labels=False) is ax
    assert len(ax.texts) == 0
    home = np.clip(np.zeros(robot.n), robot.qlim[0], robot.qlim[1])
    assert_allclose(_line_points(_by_gid(ax, "link"))[0::2], robot.fk_all(home)[:, :3, 3], atol=TOL)


def test_plot_rejects_bad_input() -> None:
    """A wrong joint count, NaN, or a 2D axes raises a DHKinError naming the problem."""
    robot = ROBOTS["planar"]
    with pytest.raises(DHKinError, match=r"`q` must have shape \(\.\.\., 2\)"):
        plot(robot, [0.1, 0.2, 0.3])
    with pytest.raises(DHKinError, match="must be finite"):
        plot(robot, [0.1, np.inf])
    _, flat = plt.subplots()
    with pytest.raises(DHKinError, match="3D axes"):
        plot(robot, [0.1, 0.2], flat)


def test_link_points_broadcasts_over_leading_axes() -> None:
    """link_points maps (n,), (1, n), (2, 3, n) to (..., 2n+1, 3); a bad q raises."""
    robot = ROBOTS["modified"]
    for shape in [(), (1,), (2, 3)]:
        q = _random_q(robot, seed=7, shape=shape)
        points = link_points(robot, q)
        assert points.shape == (*shape, 2 * robot.n + 1, 3)
        assert_allclose(points[..., 0::2, :], robot.fk_all(q)[..., :3, 3], atol=TOL)
    with pytest.raises(DHKinError, match=r"`q` must have shape \(\.\.\., 4\)"):
        link_points(robot, np.zeros((2, 3)))


# --------------------------------------------------------------------------- workspace


def test_workspace_cloud_is_the_tool_positions_of_the_samples() -> None:
    """Given samples, the cloud is fk(samples)'s positions; a section keeps its central slab."""
    robot = ROBOTS["stanford-like"]
    q = _random_q(robot, seed=8, shape=(400,))
    points = robot.fk(q)[:, :3, 3]
    panels = plot_workspace(robot, q, slab=0.2, arm=False)
    assert sorted(panels) == ["3d", "xy", "xz", "yz"]
    assert_allclose(_line_points(_by_gid(panels["3d"], "workspace")), points, atol=TOL)
    half = 0.1 * np.max(np.ptp(points, axis=0))
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    for name, (u, v, w) in {"xy": (0, 1, 2), "xz": (0, 2, 1), "yz": (1, 2, 0)}.items():
        inside = np.abs(points[:, w] - centre[w]) <= half
        assert 0 < inside.sum() < len(points)
        shown = _by_gid(panels[name], f"section-{name}").get_xydata()
        assert_allclose(shown, points[inside][:, [u, v]], atol=TOL)


def test_workspace_density_counts_the_section_points() -> None:
    """kind='density' draws a 2D histogram whose counts add up to the points in the slab."""
    robot = ROBOTS["planar"]
    q = _random_q(robot, seed=9, shape=(300,))
    panels = plot_workspace(robot, q, kind="density", sections=("xy",), slab=None, arm=False)
    assert sorted(panels) == ["3d", "xy"]
    counts = _by_gid(panels["xy"], "section-xy").get_array()
    assert np.nansum(counts) == 300


def test_workspace_samples_lie_within_reach_and_follow_the_seed() -> None:
    """Sampled positions are within the arm's reach; one seed gives one cloud, another differs."""
    robot = ROBOTS["stanford-like"]
    def cloud(seed: int) -> np.ndarray:
        panels = plot_workspace(robot, 500, sections=(), seed=seed, arm=False)
        return _line_points(_by_gid(panels["3d"], "workspace"))

    first, again, other = cloud(1), cloud(1), cloud(2)
    assert first.shape == (500, 3)
    assert_allclose(first, again, atol=0)
    assert not np.allclose(first, other)
    # |p - o_0| <= sum of |a_i|, |d_i| (prismatic: its upper limit) and the tool offset
    reach = characteristic_length(robot) + 1e-12
    assert np.all(np.linalg.norm(first - robot.base[:3, 3], axis=1) <= reach)


def test_workspace_into_given_axes_and_bad_arguments() -> None:
    """With ax, only the cloud is drawn there; bad kind, section, slab or samples raise."""
    robot = ROBOTS["planar"]
    ax = plt.figure().add_subplot(projection="3d")
    assert plot_workspace(robot, 100, ax) == {"3d": ax}
    with pytest.raises(DHKinError, match="`kind` must be"):
        plot_workspace(robot, 10, kind="heat")
    with pytest.raises(DHKinError, match="`sections` must be among"):
        plot_workspace(robot, 10, sections=("xw",))
    with pytest.raises(DHKinError, match="`slab` must be"):
        plot_workspace(robot, 10, slab=0.0)
    with pytest.raises(DHKinError, match="`samples` must be a positive count"):
        plot_workspace(robot, 0)
    with pytest.raises(DHKinError, match=r"`samples` must have shape \(\.\.\., 2\)"):
        plot_workspace(robot, np.zeros((4, 3)))


# --------------------------------------------------------------------------- solutions


def _planar_solutions(a1: float, a2: float, x: float, y: float) -> np.ndarray:
    """Both IK solutions of the planar elbow arm, by the law of cosines."""
    c2 = (x * x + y * y - a1 * a1 - a2 * a2) / (2 * a1 * a2)
    q2 = np.array([np.arccos(c2), -np.arccos(c2)])
    q1 = np.arctan2(y, x) - np.arctan2(a2 * np.sin(q2), a1 + a2 * np.cos(q2))
    return np.stack([q1, q2], axis=1)


def test_solutions_panels_show_each_solution_with_its_branch() -> None:
    """One panel per solution, titled with its branch, drawing that solution, all at one scale."""
    robot = ROBOTS["planar"]
    q = _planar_solutions(1.0, 0.8, 1.2, 0.7)
    target = robot.fk(q[0])
    assert_allclose(robot.fk(q[1])[:3, 3], target[:3, 3], atol=1e-12)  # both reach the point
    result = IKResult(q, branches=(("elbow-down",), ("elbow-up",)), method="test")
    panels = plot_solutions(robot, target, result=result)
    assert [panel.get_title() for panel in panels] == ["elbow-down", "elbow-up"]
    for panel, solution in zip(panels, q):
        assert_allclose(_line_points(_by_gid(panel, "link"))[0::2],
                        robot.fk_all(solution)[:, :3, 3], atol=TOL)
        assert_allclose(_line_points(_by_gid(panel, "target-x"))[0], target[:3, 3], atol=TOL)
    assert panels[0].get_xlim3d() == panels[1].get_xlim3d()
    assert panels[0].get_zlim3d() == panels[1].get_zlim3d()
    assert "2 solutions" in panels[0].figure.get_suptitle()


def test_solutions_without_a_solution_state_the_reason() -> None:
    """An empty result gives one panel whose text says why there is no solution."""
    robot = ROBOTS["planar"]
    result = IKResult(np.zeros((0, 2)), reason="the point is 3 m away, the arm reaches 1.8 m")
    panels = plot_solutions(robot, translation([3.0, 0.0, 0.0]), result=result)
    assert len(panels) == 1
    assert "the arm reaches 1.8 m" in panels[0].texts[0].get_text()


@pytest.mark.parametrize("key", ["model-puma560", "model-stanford", "model-articulated"])
def test_solutions_of_builtin_arms_reach_the_target(key: str) -> None:
    """With the library's IK, every panel's arm ends at the target pose (Figure 4.9 for any arm)."""
    robot = ROBOTS[key]
    q = _random_q(robot, seed=10)
    target = robot.fk(q)
    result = robot.ik(target, limits=False)
    panels = plot_solutions(robot, target, limits=False)
    assert len(panels) == len(result.q) >= 1
    for panel, solution, branch in zip(panels, result.q, result.branches):
        assert panel.get_title().startswith(", ".join(branch))
        assert_allclose(robot.fk(solution), target, atol=1e-8)
        tool = _line_points(_by_gid(panel, "tool-n"))[0]
        assert_allclose(tool, target[:3, 3], atol=1e-8)


def test_solutions_reject_a_batch_of_poses() -> None:
    """plot_solutions takes one pose: a (2, 4, 4) batch or a bad column count raises."""
    robot = ROBOTS["planar"]
    with pytest.raises(DHKinError, match=r"one \(4, 4\) pose"):
        plot_solutions(robot, np.stack([np.eye(4)] * 2))
    with pytest.raises(DHKinError, match="`columns`"):
        plot_solutions(robot, np.eye(4), columns=0)


# --------------------------------------------------------------------------- paths


class _Path:
    """A hand-made stand-in for robot.ik_path's PathResult (issue 17): only the fields read."""

    def __init__(self, q, breaks, singular, max_step=None, max_step_at=None, total_motion=None):
        self.q, self.breaks, self.singular = q, breaks, singular
        self.max_step, self.max_step_at, self.total_motion = max_step, max_step_at, total_motion


def _path_parts(robot: Robot, count: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """A smooth path with waypoints 10..12 unsolved, and singular waypoints 20..21 and 25."""
    s = np.linspace(0.0, 1.0, count)[:, None]
    q = np.sin(3.0 * s + np.arange(robot.n)) + s * np.arange(robot.n)
    q[10:13] = np.nan
    singular = np.zeros(count, dtype=bool)
    singular[[20, 21, 25]] = True
    return q, singular


def _patches(ax, prefix: str) -> list:
    return sorted((p for p in ax.patches if (p.get_gid() or "").startswith(prefix)),
                  key=lambda p: p.get_gid())


def test_path_draws_each_joint_with_gaps_and_no_line_across_a_break() -> None:
    """Issue 17.6: panel i draws q[:, i]; NaN rows are gaps; the curve is cut at each break."""
    robot = ROBOTS["model-puma560"]
    q, singular = _path_parts(robot)
    breaks = [(10, "leaves the workspace"), (17, "crosses the wrist singularity: θ5 = 0")]
    panels = plot_path(_Path(q, breaks, singular), robot=robot)
    assert len(panels) == robot.n
    for i, panel in enumerate(panels):
        x, y = _by_gid(panel, f"joint-{i + 1}").get_data()
        drawn = ~np.isnan(y)
        assert_allclose(x[drawn], np.flatnonzero(~np.isnan(q[:, i])), atol=0)
        assert_allclose(y[drawn], q[~np.isnan(q[:, i]), i], atol=0)
        # a NaN point sits between waypoints 16 and 17, where the second break is
        cut = np.flatnonzero(np.isnan(y) & np.isnan(x))
        assert [(x[k - 1], x[k + 1]) for k in cut] == [(9.0, 10.0), (16.0, 17.0)]
        assert panel.get_ylabel() == f"q{i + 1} (θ{i + 1}) [rad]"


def test_path_marks_breaks_singular_and_unsolved_waypoints() -> None:
    """Breaks are lines between k−1 and k, numbered, their reasons listed; bands cover the runs."""
    robot = ROBOTS["model-puma560"]
    q, singular = _path_parts(robot)
    breaks = [(17, "crosses the wrist singularity: θ5 = 0"), (10, "leaves the workspace")]
    panels = plot_path(_Path(q, breaks, singular, max_step=0.25, max_step_at=4, total_motion=7.5),
                       robot=robot)
    for panel in panels:
        assert [_by_gid(panel, f"break-{k}").get_xdata()[0] for k in (1, 2)] == [9.5, 16.5]
        singular_bands = [p.get_x() for p in _patches(panel, "singular-")]
        assert [(round(x0, 12), round(x0 + p.get_width(), 12)) for x0, p in
                zip(singular_bands, _patches(panel, "singular-"))] == [(19.5, 21.5), (24.5, 25.5)]
        (unsolved,) = _patches(panel, "no-solution-")
        assert (unsolved.get_x(), unsolved.get_x() + unsolved.get_width()) == (9.5, 12.5)
    assert _by_gid(panels[0], "break-2-label").get_text() == "2"
    reasons = _by_gid(panels[-1], "break-reasons").get_text().splitlines()
    assert reasons == ["1: waypoint 10: leaves the workspace",
                       "2: waypoint 17: crosses the wrist singularity: θ5 = 0"]
    title = panels[0].get_title()
    for part in ("30 waypoints", "2 breaks", "3 singular", "largest step 0.25 at waypoint 4",
                 "total motion 7.5"):
        assert part in title


def test_path_of_a_plain_array_in_one_axes_in_degrees_with_limits() -> None:
    """An (N, n) array with keywords; one given axes holds every joint; degrees convert revolute
    joints only; a panel per joint shows the finite limits it has in view."""
    robot = ROBOTS["stanford-like"]
    q = np.column_stack([np.linspace(-1, 1, 8)] * 2 + [np.linspace(0.2, 0.7, 8)]
                        + [np.linspace(0, 2, 8)] * 3)
    ax = plt.figure().add_subplot()
    (panel,) = plot_path(q, ax, robot=robot, degrees=True, singular=np.arange(8) == 3,
                         t=np.arange(8) * 0.5)
    assert panel is ax
    assert_allclose(_by_gid(ax, "joint-3").get_ydata(), q[:, 2], atol=0)  # prismatic: metres
    assert_allclose(_by_gid(ax, "joint-1").get_ydata(), np.degrees(q[:, 0]), atol=1e-12)
    assert_allclose(_by_gid(ax, "joint-1").get_xdata(), np.arange(8) * 0.5, atol=0)
    assert ax.get_ylabel() == "q [deg, m]"
    assert [text.get_text() for text in ax.get_legend().get_texts()][:2] == ["q1 (θ1)", "q2 (θ2)"]
    (band,) = _patches(ax, "singular-")
    assert (band.get_x(), band.get_x() + band.get_width()) == (1.25, 1.75)
    panels = plot_path(q, robot=robot)
    limits = [_by_gid(panels[2], f"limit-3-{side}").get_ydata()[0] for side in ("low", "high")]
    assert limits == [0.1, 0.8]
    assert not any((line.get_gid() or "").startswith("limit") for line in panels[0].lines)


def test_path_rejects_bad_input() -> None:
    """Wrong width, a partly NaN row, a break outside the path, bad singular, t or axes raise."""
    robot = ROBOTS["planar"]
    q = np.zeros((5, 2))
    with pytest.raises(DHKinError, match=r"`path` must be a joint path of shape \(N, 2\)"):
        plot_path(np.zeros((5, 3)), robot=robot)
    partly = q.copy()
    partly[3, 1] = np.nan
    with pytest.raises(DHKinError, match="row 3: joint 2 is NaN but others are not"):
        plot_path(partly)
    with pytest.raises(DHKinError, match=r"`breaks`\[0\]: waypoint 5 is not among"):
        plot_path(q, breaks=[(5, "far")])
    with pytest.raises(DHKinError, match=r"`breaks`\[0\] must be a pair"):
        plot_path(q, breaks=[7])
    with pytest.raises(DHKinError, match="`singular` must be 5 booleans"):
        plot_path(q, singular=[True, False])
    with pytest.raises(DHKinError, match="`t` must be 5 finite, increasing"):
        plot_path(q, t=[0, 1, 1, 2, 3])
    with pytest.raises(DHKinError, match="`ax` must be one 2D axes or 2"):
        plot_path(q, plt.figure().add_subplot(projection="3d"))


# --------------------------------------------------------------------------- reachability


def _reach_plane() -> tuple[np.ndarray, np.ndarray]:
    """The planar arm (1 m + 0.8 m) on a grid of its plane: 2 solutions inside the annulus."""
    x, y = np.meshgrid(np.linspace(-2.0, 2.0, 21), np.linspace(-2.0, 2.0, 17))
    points = np.stack([x, y, np.full_like(x, 0.0)], axis=-1)
    radius = np.hypot(x, y)
    count = np.where((radius > 0.2) & (radius < 1.8), 2, np.where(np.isclose(radius, 1.8), 1, 0))
    return points, count


def test_reachability_of_a_plane_is_a_map_of_the_solution_counts() -> None:
    """Issue 17.4: a grid in a plane gives cells coloured by count; the title counts the reached."""
    points, count = _reach_plane()
    ax = plot_reachability(points, count)
    assert ax.name != "3d"
    mesh = _by_gid(ax, "reachability")
    assert_allclose(np.asarray(mesh.get_array()).reshape(count.shape), count, atol=0)
    reached = int((count > 0).sum())
    share = 100 * reached / count.size
    assert ax.get_title() == f"reachable: {reached} of {count.size} poses ({share:.1f} %)"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    colorbar = [a for a in ax.figure.axes if a.get_gid() == "reachability-colorbar"]
    assert len(colorbar) == 1
    # each count has its own colour, and 0 is the unreachable grey
    colors = mesh.cmap(mesh.norm(np.array([0, 1, 2])))
    assert_allclose(colors[0, :3], plt.matplotlib.colors.to_rgb("0.88"), atol=1e-12)
    assert len({tuple(c) for c in colors}) == 3


def test_reachability_with_a_mask_and_scattered_points_in_a_side_plane() -> None:
    """A mask decides what is reached; flat points in y = const use x and z; 2D scatter."""
    rng = np.random.default_rng(12)
    points = np.column_stack([rng.uniform(-1, 1, 50), np.full(50, 0.3), rng.uniform(0, 2, 50)])
    count = rng.integers(0, 5, 50)
    within = (count > 0) & (points[:, 0] > 0)
    ax = plot_reachability(points, count, reachable=within)
    dots = _by_gid(ax, "reachability")
    assert_allclose(dots.get_offsets(), points[:, [0, 2]], atol=0)
    assert_allclose(dots.get_array(), np.where(within, count, 0), atol=0)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "z [m]")


def test_reachability_of_a_box_is_a_3d_scatter() -> None:
    """Points of a box: reached ones in colour by count, the others as grey dots, in 3D."""
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 5)] * 3, indexing="ij"), axis=-1)
    count = np.where(np.linalg.norm(grid, axis=-1) < 1.0, 4, 0)
    ax = plot_reachability(grid, count)
    assert ax.name == "3d"
    inside = count.reshape(-1) > 0
    reached = _by_gid(ax, "reachability")
    assert_allclose(np.array(reached._offsets3d).T, grid.reshape(-1, 3)[inside], atol=0)
    assert_allclose(reached.get_array(), 4, atol=0)
    far = _by_gid(ax, "unreachable")
    assert len(np.array(far._offsets3d).T) == (~inside).sum()


def test_reachability_of_a_real_arm_from_its_ik_counts() -> None:
    """With robot.ik(Ts).count of a PUMA 560 plane, reached cells are the poses with solutions."""
    robot = ROBOTS["model-puma560"]
    home_pose = robot.fk(np.zeros(robot.n))
    x, z = np.meshgrid(np.linspace(-1.0, 1.0, 9), np.linspace(-1.0, 1.0, 7))
    Ts = np.broadcast_to(home_pose, (*x.shape, 4, 4)).copy()
    Ts[..., 0, 3], Ts[..., 2, 3] = x, z
    count = robot.ik(Ts.reshape(-1, 4, 4)).count.reshape(x.shape)
    assert 0 < (count > 0).sum() < count.size
    ax = plot_reachability(Ts[..., :3, 3], count)
    shown = np.asarray(_by_gid(ax, "reachability").get_array()).reshape(x.shape)
    assert_allclose(shown, count, atol=0)


def test_reachability_rejects_bad_input() -> None:
    """Bad shapes, counts, masks that contradict counts, and a 2D axes for a box raise."""
    points, count = _reach_plane()
    with pytest.raises(DHKinError, match=r"`points` must have shape \(\.\.\., 3\)"):
        plot_reachability(points[..., :2], count)
    with pytest.raises(DHKinError, match="`count` must have the shape of the points"):
        plot_reachability(points, count[:3])
    with pytest.raises(DHKinError, match="whole numbers >= 0"):
        plot_reachability(points, count - 1)
    with pytest.raises(DHKinError, match="`reachable` must be booleans"):
        plot_reachability(points, count, reachable=count)
    with pytest.raises(DHKinError, match="`reachable` is true where `count` is 0"):
        plot_reachability(points, count, reachable=np.ones(count.shape, dtype=bool))
    box = np.random.default_rng(1).uniform(size=(10, 3))
    with pytest.raises(DHKinError, match="do not lie in a coordinate plane"):
        plot_reachability(box, np.ones(10), plt.figure().add_subplot())
def test_ik_family_draws_every_branch_of_every_joint_against_the_arm_angle() -> None:
    """Issue 18: one panel per joint and a legend; each branch's solid line is its curve
    where it lies within the limits (NaN elsewhere), the faint one the whole curve; the
    limits are dashed lines and the chosen arm angle a vertical one."""
    robot = dhkin.models.iiwa14()
    q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1])
    target = robot.fk(q)
    family = robot.ik_family(target, samples=61)
    panels = plot_ik_family(robot, target, family=family, psi=0.5)
    assert len(panels) == robot.n + 1
    labels = [text.get_text() for text in panels[-1].get_legend().get_texts()]
    assert labels == [", ".join(branch) for branch in family.branches]
    for j, panel in enumerate(panels[:-1]):
        for b in range(8):
            x, y = _by_gid(panel, f"branch-{b}-joint-{j + 1}").get_data()
            assert_allclose(x, family.psi, atol=0)
            shown = np.isfinite(y)
            assert not np.any(shown & ~family.within_limits[b])
            assert_allclose(y[shown], family.q[b, shown, j], atol=0)
            _, whole = _by_gid(panel, f"branch-{b}-joint-{j + 1}-outside").get_data()
            assert np.sum(np.isfinite(whole)) >= np.sum(shown)
        limits = [line.get_ydata()[0] for line in panel.lines if line.get_gid() == f"limit-{j + 1}"]
        assert_allclose(sorted(limits), robot.qlim[:, j], atol=0)
        assert _by_gid(panel, "arm-angle").get_xdata()[0] == 0.5
    assert "8 branches" in panels[0].figure.get_suptitle()


def test_ik_family_refuses_a_batch_and_bad_columns() -> None:
    """plot_ik_family takes one pose and a positive column count."""
    robot = dhkin.models.iiwa14()
    with pytest.raises(DHKinError, match=r"one \(4, 4\) pose"):
        plot_ik_family(robot, np.stack([np.eye(4)] * 2))
    with pytest.raises(DHKinError, match="`columns`"):
        plot_ik_family(robot, np.eye(4), columns=0)


# --------------------------------------------------------------------------- packaging


def test_figures_are_reached_lazily_and_import_dhkin_stays_light() -> None:
    """dhkin.plot is plotting.plot, and a plain `import dhkin` does not import matplotlib."""
    assert dhkin.plot is plot
    assert dhkin.plot_workspace is plot_workspace
    assert dhkin.plot_solutions is plot_solutions
    assert dhkin.plot_path is plot_path
    assert dhkin.plot_reachability is plot_reachability
    code = "import sys, dhkin; dhkin.viewer; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "False"


def test_missing_matplotlib_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without matplotlib, importing the figures raises ImportError naming dhkin[plot]."""
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    monkeypatch.delitem(sys.modules, "dhkin.plotting")
    with pytest.raises(ImportError, match=r"pip install dhkin\[plot\]"):
        importlib.import_module("dhkin.plotting")
