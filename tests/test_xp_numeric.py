"""dhkin.xp.numeric: the batched numerical IK on PyTorch, JAX and array-api-strict (issue 21).

The iteration is the NumPy solver's (its constants and stopping rules); the same code on
NumPy arrays is the reference. An iterative solver stops within its tolerance, so two
libraries whose linear solves round differently agree on the converged poses to the
tolerance (not to 1e-12); each solution reproduces its pose to the tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

import dhkin
from dhkin.errors import DHKinError
from dhkin.ik.numeric import DEFAULT_TOL
from dhkin.xp.numeric import NumericSolution, rotation_log

ROUNDS = {"restarts": 3, "iterations": 25}
"""Few rounds keep the module fast (JAX compiles each eager operation once)."""


def _torch():
    torch = pytest.importorskip("torch")
    return torch.asarray, lambda a: a.numpy()


def _strict():
    xp = pytest.importorskip("array_api_strict")
    return xp.asarray, np.asarray


BACKENDS = {"torch": _torch, "array_api_strict": _strict}
"""JAX runs the iteration under ``jax.jit`` (test_jax_jit_traces_the_iteration): eager JAX
compiles each round's ``fori_loop`` anew, tens of seconds for the same code path."""


def _configurations(robot: dhkin.Robot, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lower = np.maximum(robot.qlim[0], -3.0)
    upper = np.minimum(robot.qlim[1], 3.0)
    return rng.uniform(lower, upper, (count, robot.n))


@pytest.fixture(scope="module")
def panda_case():
    """Poses of a 7-joint arm (no closed form) and the NumPy run of the same iteration."""
    robot = dhkin.models.panda()
    q = _configurations(robot, 12, seed=1)
    T = robot.fk(q)
    return robot, T, dhkin.xp.ik_numeric(robot, T, **ROUNDS)


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_backend_agrees_with_numpy(panda_case, backend):
    """Same converged mask; converged solutions agree to the tolerance and solve the pose."""
    robot, T, reference = panda_case
    to_array, to_numpy = BACKENDS[backend]()
    found = robot.ik(to_array(T), method="numeric", **ROUNDS)
    assert isinstance(found, NumericSolution)
    q, converged, error = (to_numpy(x) for x in found)
    assert q.dtype == np.float64
    assert q.shape == (12, 7)
    assert error.shape == (12,)
    assert reference.converged.mean() >= 0.5  # the reference itself works
    np.testing.assert_array_equal(converged, reference.converged)
    np.testing.assert_allclose(q[converged], reference.q[converged], rtol=0.0, atol=1e-7)
    assert np.all(error[converged] <= 2 * DEFAULT_TOL)
    pose_gap = np.abs(robot.fk(q[converged]) - T[converged]).max()
    assert pose_gap <= 2 * DEFAULT_TOL


def test_auto_uses_the_numerical_ik_without_a_closed_form(panda_case):
    torch = pytest.importorskip("torch")
    robot, T, _ = panda_case
    found = robot.ik(torch.asarray(T[:2]), restarts=1, iterations=5)
    assert isinstance(found, NumericSolution)
    assert isinstance(robot.ik(torch.asarray(T[:2])), NumericSolution)


def test_closed_form_arm_keeps_the_closed_form_unless_numeric_is_asked():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.puma560()
    q = _configurations(robot, 4, seed=2)
    T = torch.asarray(robot.fk(q))
    assert isinstance(robot.ik(T), dhkin.xp.Solutions)
    found = robot.ik(T, q_near=torch.asarray(q + 0.05), method="numeric")
    assert bool(found.converged.all())
    np.testing.assert_allclose(found.q.numpy(), q, atol=1e-7)  # from q_near, the nearby one


def test_limits_hold(panda_case):
    """With limits the iteration stays inside them (projection, active set)."""
    robot, _, reference = panda_case
    lower, upper = robot.qlim
    assert np.all((reference.q >= lower) & (reference.q <= upper))


def test_unreachable_pose_is_not_converged():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.panda()
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]
    found = robot.ik(torch.asarray(far), method="numeric", restarts=2, iterations=10)
    assert found.q.shape == (7,)
    assert found.converged.shape == ()
    assert not bool(found.converged)
    assert float(found.error) > 3.0


def test_jax_jit_traces_the_iteration(panda_case):
    """Under jax.jit (one compiled fori_loop per round) the result is NumPy's."""
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    robot, T, _ = panda_case
    one = {"restarts": 1, "iterations": ROUNDS["iterations"]}
    solve = jax.jit(lambda pose: tuple(dhkin.xp.ik_numeric(robot, pose, **one)))
    q, converged, error = (np.asarray(x) for x in solve(jnp.asarray(T)))
    assert q.dtype == np.float64
    reference = dhkin.xp.ik_numeric(robot, T, **one)
    assert reference.converged.any()
    np.testing.assert_array_equal(converged, reference.converged)
    np.testing.assert_allclose(q[converged], reference.q[converged], rtol=0.0, atol=1e-7)
    assert np.all(error[converged] <= 2 * DEFAULT_TOL)


def test_float32_stays_float32():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.panda()
    q = _configurations(robot, 6, seed=4)
    T = torch.asarray(robot.fk(q), dtype=torch.float32)
    found = robot.ik(T, q_near=torch.asarray(q + 0.02, dtype=torch.float32), method="numeric",
                     restarts=1, iterations=30)
    assert found.q.dtype == torch.float32
    assert found.error.dtype == torch.float32
    assert bool(found.converged.all())
    assert float(found.error.max()) < 1e-4


def test_planar_arm_uses_the_small_system():
    """n < 6: the n×n system (J^T J + λI) Δq = J^T e, as the NumPy solver."""
    xp = pytest.importorskip("array_api_strict")
    arm = dhkin.Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0), (0.5, 0, 0, 0)], joints="RRR")
    q = np.array([[0.3, -0.5, 0.9], [1.0, 0.4, -0.2]])
    found = arm.ik(xp.asarray(arm.fk(q)), method="numeric")
    assert bool(xp.all(found.converged))
    np.testing.assert_allclose(arm.fk(np.asarray(found.q)), arm.fk(q), atol=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-7, 0.7, 3.0, np.pi - 1e-9, np.pi])
def test_rotation_log_equals_numpy(angle):
    """The branch-free log equals dhkin.transforms.rotation_log, near π too."""
    from dhkin.transforms import rotation_from_axis_angle
    from dhkin.transforms import rotation_log as numpy_log

    xp = pytest.importorskip("array_api_strict")
    axes = np.random.default_rng(5).normal(size=(4, 3))
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    R = rotation_from_axis_angle(axes, angle)
    expected = numpy_log(R)
    found = np.asarray(rotation_log(xp, xp.asarray(R)))
    np.testing.assert_allclose(found, expected, rtol=0.0, atol=1e-12)


def test_options_are_checked():
    torch = pytest.importorskip("torch")
    robot = dhkin.models.panda()
    T = torch.asarray(robot.fk(np.zeros(7)))
    with pytest.raises(DHKinError, match="`iterations`"):
        robot.ik(T, method="numeric", iterations=0)
    with pytest.raises(DHKinError, match="'kernel'"):
        robot.ik(T, method="numeric", kernel="numba")
    with pytest.raises(DHKinError, match="`fixed`"):
        robot.ik(T, fixed={1: 0.0})
    with pytest.raises(DHKinError, match="`method`"):
        robot.ik(T, method="fast")
    with pytest.raises(DHKinError, match="`q_near`"):
        robot.ik(T, torch.zeros(3), method="numeric")
