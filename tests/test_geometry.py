"""Tests of dhkin.geometry: the robot's geometry shared by the figures and the viewer.

The first two tests were in tests/test_viewer.py before these functions moved out of
dhkin.viewer (issue 16.3).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dhkin import Robot, geometry, viewer
from dhkin.geometry import characteristic_length, home, joint_ranges


def test_ranges_of_unlimited_and_one_sided_joints() -> None:
    """Unlimited revolute: [−π, π]; unlimited prismatic: [0, L]; one-sided limits keep a side."""
    robot = Robot.from_table(
        [(1.0, 0, 0, 0), (0, 0, 0.5, 0), (0, 0, 0, 0), (0.5, 0, 0, 0)], joints="RPRP",
        qlim=[None, None, (0.5, np.inf), (-np.inf, 0.2)],
    )
    length = 1.0 + 0.5 + 0.5  # |a1| + |d2| + |a4|
    assert characteristic_length(robot) == pytest.approx(length, abs=1e-12)
    expected = np.array([[-np.pi, 0.0, 0.5, 0.2 - length], [np.pi, length, 0.5 + 2 * np.pi, 0.2]])
    assert_allclose(joint_ranges(robot), expected, atol=1e-12)


def test_home_is_zero_moved_into_the_limits() -> None:
    """home(): zero where allowed, the nearest limit otherwise."""
    robot = Robot.from_table(  # the stanford-like robot of tests/test_viewer.py
        [(0, -np.pi / 2, 0.4, 0), (0, np.pi / 2, 0.15, 0), (0, 0, 0.3, 0),
         (0, -np.pi / 2, 0, 0), (0, np.pi / 2, 0, 0), (0, 0, 0.1, 0)],
        joints="RRPRRR", qlim=[None, (-2, 2), (0.1, 0.8), None, None, None],
    )
    assert_allclose(home(robot), [0, 0, 0.1, 0, 0, 0], atol=0)


def test_viewer_and_figures_use_the_one_geometry() -> None:
    """Issue 16.3: the viewer and the figures take characteristic_length, home and
    joint_ranges from dhkin.geometry (one definition), and the names stay importable from
    dhkin.viewer as before."""
    plotting = pytest.importorskip("dhkin.plotting")
    for name in geometry.__all__:
        assert getattr(viewer, name) is getattr(geometry, name), name
        assert getattr(plotting, name) is getattr(geometry, name), name
        assert getattr(geometry, name).__module__ == "dhkin.geometry"
