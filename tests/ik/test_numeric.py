"""Tests of dhkin.ik.numeric: damped least squares IK on any chain (issue 5)."""

import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from dhkin import DHKinError, Robot, models
from dhkin.ik import numeric
from dhkin.ik.result import IKBatchResult, IKResult
from dhkin.transforms import rot_x, rot_z, translation
from tests.ik.arms import pose_errors, sample_q

TOL = 1e-9
KERNELS = ["numpy", pytest.param("numba", marks=pytest.mark.skipif(
    numeric.compiled.kernel() is None, reason="numba is not installed"))]


def assert_solves(robot, result, T, tol=TOL):
    """Every valid row of a batch result reaches its target inside the limits."""
    assert isinstance(result, IKBatchResult)
    assert np.all(result.count >= 1), [r for r in result.reason if r]
    q = result.q[:, 0]
    position, angle = pose_errors(robot, q, T)
    assert np.all(position <= 10 * tol)
    assert np.all(angle <= 10 * tol)
    assert np.all(robot.within_limits(q, tol=1e-12))
    assert np.all(result.within_limits[:, 0])


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", ["panda", "iiwa14", "jaco"])
def test_solves_random_reachable_targets_of_arms_without_closed_form(name, kernel):
    """7-joint Panda (modified DH) and iiwa, and the non-Pieper 6R Jaco: every target solved."""
    robot = models.get(name)
    T = robot.fk(sample_q(robot, np.random.default_rng(7), 24))
    result = numeric.solve(robot, T, kernel=kernel)
    assert_solves(robot, result, T)
    assert result.method == numeric.METHOD


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", ["stanford", "scara", "cylindrical"])
def test_solves_arms_with_prismatic_joints(name, kernel):
    """Stanford (RRPRRR), SCARA (RRPR, fewer than 6 joints) and the cylindrical arm (RPP)."""
    robot = models.get(name)
    T = robot.fk(sample_q(robot, np.random.default_rng(8), 16))
    assert_solves(robot, numeric.solve(robot, T, kernel=kernel), T)


@pytest.mark.parametrize("kernel", KERNELS)
def test_prismatic_joints_are_never_wrapped(kernel):
    """A prismatic extension of 4 m (more than π) comes back as 4 m, not wrapped."""
    robot = Robot.from_table([(0, 0, 0, 0), (0.5, 0, 0, 0), (0, 0, 0, 0)], joints="RPR",
                             qlim=[None, (0.0, 6.0), None])
    q = np.array([0.4, 4.0, -0.3])
    result = numeric.solve(robot, robot.fk(q), kernel=kernel)
    assert len(result) == 1
    assert_allclose(result.q[0, 1], 4.0, atol=1e-8)


@pytest.mark.parametrize("kernel", KERNELS)
def test_single_pose_gives_an_ik_result_with_its_error(kernel):
    """A (4, 4) target gives an IKResult with one row, its pose error and the method."""
    robot = models.panda()
    q = sample_q(robot, np.random.default_rng(9), 1)[0]
    T = robot.fk(q)
    result = numeric.solve(robot, T, kernel=kernel)
    assert isinstance(result, IKResult)
    assert result.q.shape == (1, 7)
    position, angle = pose_errors(robot, result.q[0], T)
    assert position + angle <= 2e-8
    assert result.error[0] <= 2 * TOL
    assert bool(result.within_limits[0])


@pytest.mark.parametrize("kernel", KERNELS)
def test_q_near_that_solves_the_target_is_returned(kernel):
    """Starting at a configuration that already solves T returns that configuration."""
    robot = models.iiwa14()
    q = sample_q(robot, np.random.default_rng(10), 3)
    result = numeric.solve(robot, robot.fk(q), q_near=q, kernel=kernel)
    assert_allclose(result.q[:, 0], q, atol=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_q_near_gives_the_nearby_solution_of_a_redundant_arm(kernel):
    """From a start near a solution, the Panda converges to it, not to a far self-motion pose."""
    robot = models.panda()
    q = sample_q(robot, np.random.default_rng(11), 1)[0]
    start = np.clip(q + 0.05, *robot.qlim)
    result = numeric.solve(robot, robot.fk(q), q_near=start, kernel=kernel)
    assert np.max(np.abs(result.q[0] - q)) < 0.2


@pytest.mark.parametrize("kernel", KERNELS)
def test_restarts_are_seeded_and_reproducible(kernel):
    """The same seed gives bit-identical solutions; with numba the restarts of a target depend on
    the seed and its index only, not on the other targets of the batch."""
    robot = models.panda()
    T = robot.fk(sample_q(robot, np.random.default_rng(12), 6))
    first = numeric.solve(robot, T, seed=3, kernel=kernel)
    again = numeric.solve(robot, T, seed=3, kernel=kernel)
    assert np.array_equal(first.q, again.q)
    if kernel == "numba":
        fewer = numeric.solve(robot, T[:4], seed=3, kernel=kernel)
        assert np.array_equal(fewer.q, first.q[:4])


def test_kernels_agree_on_what_they_solve():
    """NumPy and numba kernels both solve the same targets to the tolerance."""
    if numeric.compiled.kernel() is None:
        pytest.skip("numba is not installed")
    robot = models.jaco()
    T = robot.fk(sample_q(robot, np.random.default_rng(13), 10))
    for kernel in ("numpy", "numba"):
        assert_solves(robot, numeric.solve(robot, T, kernel=kernel), T)


@pytest.mark.parametrize("kernel", KERNELS)
def test_several_distinct_solutions_from_restarts(kernel):
    """solutions=4 on the PUMA (8 solutions without limits) gives 4 distinct configurations,
    each solving the target."""
    robot = models.puma560()
    q = np.array([0.3, 0.5, -0.6, 0.4, 0.7, -0.2])
    T = robot.fk(q)
    result = numeric.solve(robot, T, solutions=4, distinct=1e-3, kernel=kernel, q_near=q,
                           limits=False)
    assert len(result) == 4
    position, angle = pose_errors(robot, result.q, T)
    assert np.all(position <= 1e-8)
    assert np.all(angle <= 1e-8)
    difference = np.abs(result.q[:, None] - result.q[None])
    difference = np.minimum(difference, 2 * np.pi - difference).max(axis=-1)
    assert np.all(difference[~np.eye(4, dtype=bool)] > 1e-3)
    assert_allclose(result.q[0], q, atol=1e-8)  # nearest to q_near first


@pytest.mark.parametrize("kernel", KERNELS)
def test_target_at_the_edge_of_the_workspace(kernel):
    """The iiwa stretched straight up (q = 0, a singular pose at full reach) is solved."""
    robot = models.iiwa14()
    T = robot.fk(np.zeros(7))
    result = numeric.solve(robot, T, kernel=kernel)
    assert len(result) == 1
    position, angle = pose_errors(robot, result.q[0], T)
    assert position <= 1e-8
    assert angle <= 1e-8


@pytest.mark.parametrize("kernel", KERNELS)
def test_target_at_a_wrist_singularity_is_solved_and_flagged(kernel):
    """PUMA with θ5 = 0: solved, reported singular, and the reason names joints 4 and 6."""
    robot = models.puma560()
    q = np.array([0.3, 0.5, -0.6, 0.4, 0.0, -0.2])
    T = robot.fk(q)
    result = numeric.solve(robot, T, kernel=kernel, q_near=q + 0.05)
    assert len(result) == 1
    position, angle = pose_errors(robot, result.q[0], T)
    assert position <= 1e-8
    assert angle <= 1e-8
    assert result.singular
    assert "4, 6" in result.reason


@pytest.mark.parametrize("kernel", KERNELS)
def test_unreachable_target_fails_clearly_and_quickly(kernel):
    """A target 3 m from a 1.3 m arm: an empty result saying how far it got, in bounded time."""
    robot = models.iiwa14()
    T = translation([3.0, 0.0, 0.5])
    start = time.perf_counter()
    result = numeric.solve(robot, T, kernel=kernel, restarts=30)
    elapsed = time.perf_counter() - start
    assert len(result) == 0
    assert "30 attempt(s)" in result.reason
    assert "reaches at most" in result.reason
    assert "best reached" in result.reason
    assert elapsed < 30.0


@pytest.mark.parametrize("kernel", KERNELS)
def test_failure_reason_names_the_limit_that_blocked(kernel):
    """A one-joint arm limited to [0, 1] rad cannot turn to 2 rad: the reason names joint 1."""
    robot = Robot.from_table([(1.0, 0, 0, 0)], joints="R", qlim=[(0.0, 1.0)])
    T = robot.replace(joints=(robot.joints[0].__class__(a=1.0),)).fk([2.0])
    result = numeric.solve(robot, T, kernel=kernel, restarts=5)
    assert len(result) == 0
    assert "joint(s) 1 (upper limit 1)" in result.reason
    free = numeric.solve(robot, T, kernel=kernel, limits=False)
    assert_allclose(free.q[0], [2.0], atol=1e-9)
    assert not free.within_limits[0]


@pytest.mark.parametrize("kernel", KERNELS)
def test_empty_batch_gives_an_empty_result(kernel):
    """Zero poses (0, 4, 4) give a batch result with no rows."""
    result = numeric.solve(models.panda(), np.zeros((0, 4, 4)), kernel=kernel)
    assert len(result) == 0
    assert result.q.shape[0] == 0


def test_batch_reports_failures_per_target():
    """In a batch, unreachable targets have count 0 and a reason; reachable ones are solved."""
    robot = models.jaco()
    T = robot.fk(sample_q(robot, np.random.default_rng(14), 3))
    T[1] = translation([5.0, 0.0, 0.0])
    result = numeric.solve(robot, T, restarts=10)
    assert result.count.tolist() == [1, 0, 1]
    assert result.reason[1].startswith("no solution")
    assert np.all(np.isnan(result.q[1]))


def test_unlimited_revolute_joints_are_wrapped_into_minus_pi_pi():
    """Solutions of unlimited revolute joints lie in (-π, π]."""
    robot = models.stanford()
    q = np.array([3.0, -2.9, 0.3, 2.5, 1.0, -3.1])
    result = numeric.solve(robot, robot.fk(q), q_near=q + 2 * np.pi * np.array([1, 0, 0, 1, 0, -1]))
    assert np.all(np.abs(result.q) <= np.pi)


def test_base_and_tool_are_part_of_the_target():
    """The target is the tool pose in the world: a robot with base and tool is solved too."""
    robot = models.iiwa14().replace(base=translation([0.2, 0.1, 0.3]) @ rot_z(0.5),
                                    tool=translation([0.0, 0.05, 0.1]) @ rot_x(0.3))
    T = robot.fk(sample_q(robot, np.random.default_rng(15), 5))
    assert_solves(robot, numeric.solve(robot, T), T)


@pytest.mark.parametrize(
    ("option", "value"),
    [("tol", -1.0), ("orientation_tol", 0.0), ("iterations", 0), ("restarts", 2.5),
     ("solutions", 0), ("distinct", np.nan), ("seed", "x"), ("kernel", "cuda")],
)
def test_bad_options_raise(option, value):
    """Each bad option raises DHKinError naming it."""
    robot = models.iiwa14()
    with pytest.raises(DHKinError, match=f"`{option}`"):
        numeric.solve(robot, robot.fk(np.zeros(7)), **{option: value})


def test_bad_q_near_raises():
    """q_near of the wrong length or batch size raises DHKinError naming q_near."""
    robot = models.iiwa14()
    T = robot.fk(np.zeros((3, 7)))
    with pytest.raises(DHKinError, match="q_near"):
        numeric.solve(robot, T, q_near=np.zeros(6))
    with pytest.raises(DHKinError, match="q_near"):
        numeric.solve(robot, T, q_near=np.zeros((2, 7)))


@given(seed=st.integers(0, 2**31))
def test_round_trip_fk_of_ik_is_the_target(seed):
    """Property: for q inside the Panda's limits, fk(solve(fk(q))) = fk(q) within tolerance."""
    robot = models.panda()
    q = sample_q(robot, np.random.default_rng(seed), 1)[0]
    T = robot.fk(q)
    result = numeric.solve(robot, T, seed=seed % 1000)
    assert len(result) == 1
    position, angle = pose_errors(robot, result.q[0], T)
    assert position <= 1e-8
    assert angle <= 1e-8
    assert bool(robot.within_limits(result.q[0]))


def test_robot_ik_numeric_dispatches_here():
    """robot.ik(T, method="numeric") runs this solver (once the dispatcher exists)."""
    import dhkin.ik

    if not hasattr(dhkin.ik, "solve"):
        pytest.skip("dhkin.ik.solve is not written yet")
    robot = models.panda()
    T = robot.fk(sample_q(robot, np.random.default_rng(17), 4))
    batch = robot.ik(T, method="numeric")
    assert batch.method == numeric.METHOD
    assert_solves(robot, batch, T)
    single = robot.ik(T[0], method="auto")
    assert len(single) >= 1
    assert single.method == numeric.METHOD


def test_link_constants_are_those_of_the_forward_kinematics():
    """The solver's packed link constants are the FK chain's (one rule, issue 16): the same
    a, cos α, sin α, d, θ bit for bit, cos α and sin α exact at quarter turns, also at
    π/2 + 1.2e-15 (which the solver's former rule, |cos α| < 1e-15, left as -1.3e-15)."""
    from dhkin import _kernels
    from dhkin.ik.numeric.reference import _chain

    twists = [np.pi / 2 + 1.2e-15, -np.pi / 2, np.pi, 0.3, 1e-16, 1.5 * np.pi]
    rows = [(0.1 * i, alpha, 0.05 * i, 0.2 * i) for i, alpha in enumerate(twists, 1)]
    for convention in ("standard", "modified"):
        robot = Robot.from_table(rows, joints="RPRRPR", convention=convention)
        chain = _chain(robot)
        fk_links = robot._chain.links
        columns = [_kernels.A, _kernels.COS_ALPHA, _kernels.SIN_ALPHA, _kernels.D, _kernels.THETA]
        assert np.array_equal(chain.links, fk_links[:, columns])
        assert chain.kinds.tolist() == [0, 1, 0, 0, 1, 0]
        assert chain.links[:, 1].tolist()[:3] == [0.0, 0.0, -1.0]
        assert chain.links[:, 2].tolist()[:3] == [1.0, -1.0, 0.0]
        assert chain.links[5, 1:3].tolist() == [0.0, -1.0]


def test_backends_expose_the_same_run():
    """select_backend picks the module of a kernel; the NumPy reference and the compiled
    twin expose run with one signature (issue 16), and the twin's constants are the
    reference's objects, not copies."""
    import inspect

    from dhkin.ik.numeric import compiled, reference

    assert numeric.select_backend("numpy") is reference
    assert numeric.select_backend("numba") is compiled
    assert inspect.signature(reference.run) == inspect.signature(compiled.run)
    for name in ("DAMPING_START", "DAMPING_DOWN", "DAMPING_UP", "DAMPING_MIN", "DAMPING_MAX",
                 "STALL_STEPS", "STALL_RATIO", "STALL_FLOOR"):
        assert getattr(compiled, name) is getattr(reference, name)
    assert numeric.DAMPING_START is reference.DAMPING_START


def test_failure_of_a_four_joint_arm_says_four_joints_cannot_set_a_pose():
    """Issue 14: the numerical solver's failure on a 4-joint arm starts with why (4 joints
    cannot set a 6-D pose in general), and a joint that ends at its limit is no longer
    blamed ("blocked it")."""
    robot = Robot.from_table([(0.3, np.pi / 2, 0.2, 0), (0.4, 0, 0, 0), (0.1, np.pi / 2, 0, 0),
                              (0, 0, 0.3, 0)], joints="RRRR", qlim=[(-2, 2)] * 4)
    result = robot.ik(translation([0.3, 0.2, 0.1]))
    assert result.method.startswith("numeric")
    assert len(result) == 0
    assert result.reason.startswith("4 joints cannot set a 6-D pose")
    assert "blocked it" not in result.reason
    assert len(robot.ik(robot.fk([0.1, 0.2, 0.3, 0.4]))) == 1
