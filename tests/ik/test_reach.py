"""robot.reachable and reachability maps (issue 17.4)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import dhkin
from dhkin.errors import InvalidPoseError
from dhkin.ik.reach import Reachability, reachability_map

PUMA = dhkin.models.puma560()


def _poses(shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    """Poses of random configurations, every other one moved 3 m out of reach."""
    rng = np.random.default_rng(seed)
    T = PUMA.fk(rng.uniform(-1.0, 1.0, (*shape, 6)))
    flat = T.reshape(-1, 4, 4)
    flat[::2, 0, 3] += 3.0
    return flat.reshape(T.shape)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_reachable_is_the_ik_count_over_leading_axes(shape: tuple[int, ...]) -> None:
    """The mask has the poses' leading shape and is True exactly where robot.ik finds a
    solution; np.asarray(result) is the mask."""
    T = _poses(shape)
    result = PUMA.reachable(T)
    assert isinstance(result, Reachability)
    assert result.mask.shape == shape
    assert result.count.shape == shape
    counts = PUMA.ik(T.reshape(-1, 4, 4)).count.reshape(shape)
    assert_array_equal(result.count, counts)
    assert_array_equal(np.asarray(result), counts > 0)


def test_every_unreachable_pose_has_a_reason_and_reached_ones_none() -> None:
    """reason[k] says why pose k is out of reach, in metres; "" where it is reached."""
    T = _poses((6,))
    result = PUMA.reachable(T)
    assert_array_equal(result.mask, [False, True] * 3)
    for k in range(6):
        if result.mask[k]:
            assert result.reason[k] == ""
        else:
            assert result.reason[k].startswith("unreachable")
            assert " m " in result.reason[k]


def test_reachable_refuses_what_is_not_a_pose() -> None:
    """A (3, 3) array is not a batch of poses."""
    with pytest.raises(InvalidPoseError, match=r"`T` must have shape \(\.\.\., 4, 4\)"):
        PUMA.reachable(np.eye(3))


def test_a_reachability_map_counts_the_solutions_of_every_grid_point() -> None:
    """A plane of positions with the tool pointing down: the counts are those of robot.ik
    at each point, the mask is count > 0, points lie on the grid."""
    R = np.diag([1.0, -1.0, -1.0])
    x = np.linspace(-0.9, 0.9, 7)
    grid = reachability_map(PUMA, R, x, x, 0.2)
    assert grid.count.shape == (7, 7, 1)
    assert grid.points.shape == (7, 7, 1, 3)
    T = np.broadcast_to(np.eye(4), (49, 4, 4)).copy()
    T[:, :3, :3] = R
    T[:, :3, 3] = grid.points.reshape(-1, 3)
    assert_array_equal(grid.count.reshape(-1), PUMA.ik(T).count)
    assert 0 < grid.fraction < 1
    assert_array_equal(grid.mask, grid.count > 0)


def test_one_pose_reads_as_a_truth_value():
    """DESIGN.md: reachable(T) is a (...) bool; for one pose, `if robot.reachable(T):`."""
    robot = dhkin.models.puma560()
    T = robot.fk(np.zeros(6))
    assert robot.reachable(T)
    far = T.copy()
    far[0, 3] = 5.0
    assert not robot.reachable(far)
