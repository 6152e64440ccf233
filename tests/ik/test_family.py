"""Tests of dhkin.ik.family: the self-motion of an S-R-S arm as curves q(ψ) (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import DHKinError, NoClosedFormError
from dhkin.ik.family import IKFamily, ik_family
from dhkin.ik.srs import arm_angle
from dhkin.transforms import translation

TWO_PI = 2.0 * np.pi


def _random_q(rng: np.random.Generator, count: int) -> np.ndarray:
    lower, upper = dhkin.models.iiwa14().qlim
    return rng.uniform(lower, upper, size=(count, 7))


def test_family_curves_pass_through_q() -> None:
    """For random q, one branch of the family at ψ = arm_angle(q) is q (mod 2π)."""
    robot = dhkin.models.iiwa14()
    rng = np.random.default_rng(3)
    for q in _random_q(rng, 5):
        psi = float(arm_angle(robot, q))
        family = robot.ik_family(robot.fk(q), samples=73, angles=[psi])
        k = int(np.argmin(np.abs(family.psi - psi)))
        assert abs(family.psi[k] - psi) < 1e-15
        gap = np.max(np.abs(np.mod(family.q[:, k] - q + np.pi, TWO_PI) - np.pi), axis=-1)
        best = int(np.argmin(gap))
        assert gap[best] < 1e-9
        assert_allclose(np.cos(family.at(best, psi)), np.cos(q), atol=1e-9)
        assert_allclose(np.sin(family.at(best, psi)), np.sin(q), atol=1e-9)


def test_family_points_reach_the_pose_and_marks_match_the_intervals() -> None:
    """Every point of every curve reproduces the pose to 1e-10; the marked stretches are
    those of the exact intervals; the grid holds every interval end."""
    robot = dhkin.models.iiwa14()
    q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1])
    T = robot.fk(q)
    family = ik_family(robot, T, samples=181)
    B, K, n = family.q.shape
    assert (B, n) == (8, 7)
    assert family.psi.shape == (K,)
    assert K >= 181
    assert np.all(np.diff(family.psi) > 0)
    found = robot.fk(family.q.reshape(-1, 7))
    assert np.max(np.abs(found - T)) < 1e-10
    assert np.nanmax(family.error) < 1e-10
    assert np.array_equal(family.within_limits, family.intervals.feasible(family.psi))
    assert np.array_equal(family.within_limits,
                          robot.within_limits(family.q, tol=1e-12))
    for spans in family.intervals.intervals:
        assert np.all(np.isin(spans.ravel(), family.psi))


def test_family_of_an_unreachable_pose_is_nan_with_a_reason() -> None:
    """No curve: q is NaN, nothing is within limits, and the reason says why."""
    family = dhkin.models.iiwa14().ik_family(translation([2.5, 0.0, 0.0]), samples=11)
    assert isinstance(family, IKFamily)
    assert np.all(np.isnan(family.q))
    assert not family.within_limits.any()
    assert "the elbow reaches" in family.reason


def test_family_refuses_bad_input() -> None:
    """A non-S-R-S arm, too few samples, non-finite extra angles, a batch of poses."""
    iiwa = dhkin.models.iiwa14()
    T = iiwa.fk(np.full(7, 0.2))
    with pytest.raises(NoClosedFormError, match="not an S-R-S arm"):
        dhkin.models.puma560().ik_family(np.eye(4))
    with pytest.raises(DHKinError, match="`samples` must be an integer >= 2"):
        iiwa.ik_family(T, samples=1)
    with pytest.raises(DHKinError, match="`angles` must be finite"):
        iiwa.ik_family(T, angles=[np.inf])
    with pytest.raises(DHKinError, match=r"one \(4, 4\) pose"):
        iiwa.ik_family(np.stack([T, T]))
