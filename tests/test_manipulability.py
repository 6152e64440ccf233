"""Tests of dhkin.manipulability: Yoshikawa's measure and the singularity report (issue 5)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from dhkin import DHKinError, Robot, models
from dhkin.manipulability import manipulability, singularity


def planar_elbow(a1=0.7, a2=0.4):
    """The two-link planar arm of the seed's Example 3.1."""
    return Robot.from_table([(a1, 0, 0, 0), (a2, 0, 0, 0)], joints="RR")


def test_planar_arm_linear_manipulability_is_a1_a2_sin_q2():
    """Known value: the planar elbow's positional manipulability is a1 a2 |sin q2| [m²]."""
    robot = planar_elbow()
    q = np.array([[0.2, 0.9], [-1.0, -2.5], [0.4, 0.0]])
    expected = 0.7 * 0.4 * np.abs(np.sin(q[:, 1]))
    assert_allclose(manipulability(robot, q, rows="linear"), expected, atol=1e-14)


def test_manipulability_of_a_six_joint_arm_is_sqrt_det_J_JT():
    """Yoshikawa: w = sqrt(det(J J^T)), computed here through the determinant."""
    robot = models.puma560()
    q = np.random.default_rng(0).uniform(-1.0, 1.0, size=(5, 6))
    J = robot.jacobian(q)
    expected = np.sqrt(np.abs(np.linalg.det(J @ np.swapaxes(J, -1, -2))))
    assert_allclose(robot.manipulability(q), expected, rtol=1e-10)


def test_angular_manipulability_of_a_spherical_wrist_is_sin_theta5():
    """The angular rows of the spherical wrist (Example 3.3) span with w = |sin θ5|."""
    robot = models.spherical_wrist()
    q = np.array([[0.3, 0.8, -1.2], [1.0, -0.2, 0.4]])
    assert_allclose(manipulability(robot, q, rows="angular"), np.abs(np.sin(q[:, 1])), atol=1e-14)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_measures_broadcast_leading_axes(shape):
    """q (..., n) gives w (...) and report fields with the same leading shape."""
    robot = models.panda()
    q = np.random.default_rng(1).uniform(-1, 1, size=(*shape, 7))
    assert manipulability(robot, q).shape == shape
    report = singularity(robot, q)
    assert report.rank.shape == shape
    assert report.singular_values.shape == (*shape, 6)
    assert report.lost_directions.shape == (*shape, 6, 6)
    assert report.coupled_joints.shape == (*shape, 7)


def test_wrist_singularity_couples_joints_4_and_6():
    """PUMA 560 at θ5 = 0: rank 5, joints 4 and 6 lose a direction, the lost twist is ⊥ J."""
    robot = models.puma560()
    q = np.array([0.3, -0.4, 0.5, 0.7, 0.0, -0.2])
    report = robot.singularity(q)
    assert bool(report.singular)
    assert int(report.rank) == 5
    assert report.coupled_joints[3]
    assert report.coupled_joints[5]
    assert not report.coupled_joints[0]
    lost = report.lost_directions[:, report.lost]
    assert lost.shape == (6, 1)
    assert_allclose(lost.T @ robot.jacobian(q), 0.0, atol=1e-12)
    assert "joints 4, 6" in report.describe()


def test_regular_configuration_has_full_rank():
    """Away from singularities, rank is min(6, n), nothing is lost, and describe says so."""
    robot = models.puma560()
    report = singularity(robot, [0.3, -0.4, 0.5, 0.7, 0.6, -0.2])
    assert int(report.rank) == 6
    assert not bool(report.singular)
    assert not report.lost.any()
    assert report.describe().startswith("regular: rank 6 of 6")


def test_smallest_singular_value_crosses_the_tolerance():
    """Both sides of the threshold: θ5 = 1e-6 is singular at tol 1e-5, regular at tol 1e-7."""
    robot = models.puma560()
    q = [0.3, -0.4, 0.5, 0.7, 1e-6, -0.2]
    assert bool(singularity(robot, q, tol=1e-5).singular)
    assert not bool(singularity(robot, q, tol=1e-7).singular)


def test_bad_rows_argument_raises():
    """An unknown row selection raises DHKinError naming `rows`."""
    with pytest.raises(DHKinError, match="`rows`"):
        manipulability(models.puma560(), np.zeros(6), rows="position")


@given(seed=st.integers(0, 2**31))
def test_manipulability_equals_product_of_singular_values(seed):
    """Property: w is the product of the singular values; singular means σ_min <= tol."""
    robot = models.iiwa14()
    q = np.random.default_rng(seed).uniform(*robot.qlim)
    report = singularity(robot, q)
    w = manipulability(robot, q)
    assert_allclose(w, np.prod(report.singular_values), rtol=1e-12)
    assert bool(report.singular) == (float(report.smallest_singular_value) <= report.tol)


@pytest.mark.parametrize("tol", [np.nan, -1.0, np.inf, None])
def test_singularity_refuses_a_bad_tolerance(tol):
    """Issue 19: tol=nan reported rank 0 and tol=-1 full rank; tol must be finite and >= 0."""
    robot = models.puma560()
    with pytest.raises(DHKinError, match="`tol` must be"):
        singularity(robot, np.zeros(6), tol=tol)
    with pytest.raises(DHKinError, match="`tol` must be"):
        robot.singularity(np.zeros(6), tol=tol)
    assert int(singularity(robot, np.zeros(6), tol=0.0).rank) >= 5
