"""Tests of dhkin.ik.polish: the pose error and the Newton polish below every solver (issue 16).

The pose-error tests came from tests/ik/test_numeric.py and tests/ik/test_assemble.py,
where the functions lived before; their assertions are unchanged."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dhkin import DHKinError, Robot, models
from dhkin.ik import general6r
from dhkin.ik.numeric import compiled
from dhkin.ik.polish import newton_polish, polish, pose_distance, pose_error
from dhkin.transforms import homogeneous, rot_z
from tests.ik.arms import pose_errors, sample_q

NUMBA = compiled.kernel() is not None


def rodrigues(axis, angle):
    """Rotation about an axis (Rodrigues' formula), written independently of the solver."""
    axis = np.asarray(axis) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.4, 2.0, np.pi - 1e-3, np.pi - 1e-9])
def test_pose_error_is_the_rotation_vector(angle):
    """e_R of R_target = Rot(u, θ) R is θ u, across [0, π) including near π; e_p is p_t - p."""
    rng = np.random.default_rng(16)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    R = rodrigues(rng.normal(size=3) / 2, 0.7)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [0.1, 0.2, 0.3]
    T_target = np.eye(4)
    T_target[:3, :3], T_target[:3, 3] = rodrigues(u, angle) @ R, [0.4, -0.1, 0.3]
    e_p, e_R = pose_error(T_target, T)
    assert_allclose(e_p, [0.3, -0.3, 0.0], atol=1e-15)
    assert_allclose(e_R, angle * u, atol=1e-9)


def test_pose_error_at_half_a_turn_has_angle_pi():
    """At exactly π the axis is ±u: either sign, with norm π."""
    u = np.array([1.0, 2.0, -2.0]) / 3.0
    T_target = np.eye(4)
    T_target[:3, :3] = rodrigues(u, np.pi)
    _, e_R = pose_error(T_target, np.eye(4))
    assert_allclose(np.abs(e_R @ u), np.pi, atol=1e-12)
    assert_allclose(np.linalg.norm(e_R), np.pi, atol=1e-12)


def test_pose_distance_is_distance_plus_angle():
    """pose_distance of a pose moved by 0.3 m and turned by 1e-9 rad is 0.3 + 1e-9 (the
    scalar pose error that lived in dhkin.ik.closed_form.assemble)."""
    T = homogeneous(np.eye(3), [1.0, 2.0, 3.0])
    moved = homogeneous(rot_z(1e-9)[:3, :3], [1.3, 2.0, 3.0])
    np.testing.assert_allclose(pose_distance(moved, T), 0.3 + 1e-9, rtol=1e-12)
    assert pose_distance(np.stack([T, T]), T).shape == (2,)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_pose_distance_is_the_size_of_pose_error(shape):
    """|e_p| + |e_R| of pose_error equals pose_distance, over leading axes (), (1,), (2, 3)."""
    robot = models.get("puma560")
    rng = np.random.default_rng(3)
    q = rng.uniform(-2, 2, (*shape, robot.n))
    T, T_target = robot.fk(q), robot.fk(q + rng.normal(scale=0.3, size=q.shape))
    e_p, e_R = pose_error(T_target, T)
    distance = pose_distance(T, T_target)
    assert distance.shape == shape
    assert_allclose(np.linalg.norm(e_p, axis=-1) + np.linalg.norm(e_R, axis=-1), distance,
                    rtol=1e-13, atol=1e-15)


def test_polish_restores_digits():
    """Newton steps bring a candidate off by 1e-7 rad back to a 1e-14 pose error."""
    robot = Robot.from_table([(1.0, 0, 0, 0), (0.7, np.pi / 2, 0.2, 0), (0.5, 0, 0.1, 0)])
    q = np.array([[0.3, -0.4, 0.8]])
    T = robot.fk(q)
    rough = q + 1e-7
    fixed, error = polish(robot, rough, T, pose_distance(robot.fk(rough), T))
    assert error[0] < 1e-13
    np.testing.assert_allclose(fixed, q, atol=1e-12)


SETTINGS = dict(steps=general6r.NEWTON_STEPS, converged=general6r.CONVERGED_TOL,
                stall_steps=general6r.STALL_STEPS, stall_ratio=general6r.STALL_RATIO,
                damping=general6r.NEWTON_DAMPING)


@pytest.mark.skipif(not NUMBA, reason="numba is not installed")
def test_newton_polish_converges_and_agrees_with_its_numpy_twin():
    """From q perturbed by 1e-4 rad the compiled polish reaches the pose to 1e-13, as the
    NumPy iteration does; rows far off stop, with their error. (Formerly compared with the
    NumPy polish of dhkin.ik.general6r, which is now kernel="numpy" here.)"""
    robot = models.get("jaco")
    rng = np.random.default_rng(5)
    q = sample_q(robot, rng, 12)
    T = robot.fk(q)
    start = q + rng.normal(scale=1e-4, size=q.shape)
    start[-1] = q[-1] + 2.0  # a spurious candidate: far from any solution
    x, error, jacobians = newton_polish(robot, T, start, **SETTINGS, kernel="numba")
    reference = newton_polish(robot, T, start.copy(), **SETTINGS, kernel="numpy")
    position, angle = pose_errors(robot, x[:-1], T[:-1])
    assert np.all(position + angle < 1e-13)
    assert np.all(error[:-1] < 1e-13)
    assert_allclose(x[:-1], q[:-1], atol=1e-9)
    assert_allclose(x[:-1], reference[0][:-1], atol=1e-12)
    assert error[-1] > 1e-6  # the spurious row is not a solution, in either form
    assert reference[1][-1] > 1e-6
    assert_allclose(jacobians[:-1], robot.jacobian(x[:-1]), atol=1e-12)


@pytest.mark.parametrize("name", ["jaco", "scara", "panda"])
def test_numpy_newton_polish_converges_and_returns_the_jacobians(name):
    """The NumPy polish (6, fewer and more joints) brings q off by 1e-5 back to the pose,
    leaves the start untouched, and returns fk's Jacobian at the result."""
    robot = models.get(name)
    rng = np.random.default_rng(11)
    q = sample_q(robot, rng, 6)
    T = robot.fk(q)
    start = q + rng.normal(scale=1e-5, size=q.shape)
    given = start.copy()
    x, error, J = newton_polish(robot, T, start, **SETTINGS, kernel="numpy")
    assert_allclose(start, given, atol=0)
    position, angle = pose_errors(robot, x, T)
    assert np.all(position + angle < 1e-12)
    assert np.all(error < 1e-12)
    assert J.shape == (6, 6, robot.n)
    assert_allclose(J, robot.jacobian(x), atol=1e-12)


@pytest.mark.skipif(not NUMBA, reason="numba is not installed")
def test_compiled_newton_polish_has_the_reference_signature():
    """The compiled twin takes the reference's arguments, by the same names."""
    import inspect

    reference = inspect.signature(newton_polish).parameters
    twin = inspect.signature(compiled.newton_polish).parameters
    assert list(twin) == [name for name in reference if name != "kernel"]


def test_newton_polish_rejects_an_unknown_kernel():
    """kernel must be auto, numpy or numba; the message names it."""
    robot = models.get("jaco")
    q = np.zeros((1, 6))
    with pytest.raises(DHKinError, match="`kernel`"):
        newton_polish(robot, robot.fk(q), q, **SETTINGS, kernel="fortran")
