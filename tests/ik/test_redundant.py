"""Tests of dhkin.ik.redundant: the solution nearest to q_near over the whole self-motion
of a 7-joint arm (issue 18, items 4 and 5)."""

import numpy as np
import pytest

from dhkin import models
from dhkin.ik import IKBatchResult, IKResult, numeric
from dhkin.ik.redundant import applies, sweep_joint
from tests.ik.arms import random_q

ARMS = ("panda", "iiwa14", "gen3")


def _cases(robot, seed, count):
    """Random reachable poses and a q_near about 0.5 rad from the configuration of each."""
    rng = np.random.default_rng(seed)
    q = random_q(robot, rng, count)
    lower, upper = np.where(np.isfinite(robot.qlim), robot.qlim, [[-np.pi], [np.pi]])
    near = np.clip(q + rng.normal(0.0, 0.5, q.shape), lower, upper)
    return robot.fk(q), near


@pytest.mark.parametrize("name", ARMS)
def test_never_farther_than_the_numerical_solver(name):
    """On random cases the global nearest is never farther from q_near than the numerical
    solver's answer from the same q_near, and reproduces the pose (issue 18, item 5)."""
    robot = models.get(name)
    T, near = _cases(robot, 18, 12)
    result = robot.ik(T, q_near=near)
    assert isinstance(result, IKBatchResult)
    assert np.all(result.count == 1)
    assert result.method.startswith("global nearest over the self-motion")
    found = result.q[:, 0]
    answer = numeric.solve(robot, T, q_near=near)
    reference = np.linalg.norm(answer.q[:, 0] - near, axis=-1)
    distance = np.linalg.norm(found - near, axis=-1)
    assert np.all(distance <= reference + 1e-12)
    np.testing.assert_allclose(robot.fk(found), T, atol=1e-9)
    assert result.within_limits.all()


def test_single_pose_says_which_value_and_branch():
    """One pose: an IKResult with one solution; its method names the swept joint, the
    value chosen (the solution's own) and the branch, or that the numerical answer won."""
    robot = models.gen3()
    T, near = _cases(robot, 7, 1)
    result = robot.ik(T[0], q_near=near[0])
    assert isinstance(result, IKResult)
    assert len(result) == 1
    k = sweep_joint(robot)
    assert f"q{k} swept" in result.method
    if "numerical solver's answer was nearer" not in result.method:
        assert f"q{k} = {result.q[0, k - 1]:.6g} on branch " in result.method
    np.testing.assert_allclose(robot.fk(result.q[0]), T[0], atol=1e-9)


def test_global_nearest_finds_q_itself_when_it_is_q_near():
    """q_near = a configuration that reaches T: the nearest over the self-motion is q."""
    robot = models.panda()
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.3])
    result = robot.ik(robot.fk(q), q_near=q)
    np.testing.assert_allclose(result.q[0], q, atol=1e-7)


def test_sweep_joint_is_an_end_joint_with_a_closed_form():
    """The swept joint is 1 or 7, and the arms of issue 18 all have one; a 6-joint arm
    is not handled here."""
    for name in ARMS:
        assert sweep_joint(models.get(name)) in (1, 7)
        assert applies(models.get(name))
    assert not applies(models.puma560())


def test_numeric_and_no_q_near_are_unchanged():
    """method='numeric', and 'auto' without q_near, still run the numerical solver."""
    robot = models.iiwa14()
    T, near = _cases(robot, 3, 1)
    assert robot.ik(T[0], q_near=near[0], method="numeric").method.startswith("numeric")
    assert robot.ik(T[0]).method.startswith("numeric")


def test_unreachable_pose_is_an_empty_result_with_a_reason():
    """A pose 3 m away: no solution and a reason, single and in a batch beside a
    reachable pose (issue 18; an unreachable pose is not an error)."""
    robot = models.panda()
    far = np.eye(4)
    far[0, 3] = 3.0
    single = robot.ik(far, q_near=np.zeros(7))
    assert len(single) == 0
    assert single.reason
    batch = robot.ik(np.stack([far, robot.fk(np.full(7, 0.2))]), q_near=np.full(7, 0.1))
    assert batch.count.tolist() == [0, 1]
    assert batch.reason[0]
    assert batch.reason[1] == ""


def test_tangent_is_the_unit_null_direction_of_the_jacobian():
    """The tangent of the self-motion (redundant._tangent) is a unit null vector of J, the
    last right singular vector up to sign, also where J's first six columns are singular
    (there it comes from the SVD)."""
    from dhkin.ik.redundant import _tangent

    robot = models.panda()
    rng = np.random.default_rng(5)
    q = random_q(robot, rng, 3)
    J = robot.jacobian(q)
    J_singular = J[:1].copy()
    J_singular[0, :, 5] = J_singular[0, :, 4]  # columns 5 and 6 equal: J6 singular
    for jacobian in (J, J_singular, np.concatenate([J, J_singular])):
        tangent = _tangent(jacobian)
        reference = np.linalg.svd(jacobian)[2][:, -1]
        np.testing.assert_allclose(np.linalg.norm(tangent, axis=-1), 1.0, atol=1e-12)
        np.testing.assert_allclose(np.einsum("mij,mj->mi", jacobian, tangent), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.abs(np.einsum("mi,mi->m", tangent, reference)), 1.0,
                                   atol=1e-9)


def _search(robot, T, near, limits=True):
    """Steps 1-3 of dhkin.ik.redundant by the compiled search and by the NumPy path."""
    from dhkin.ik import redundant, redundant_compiled
    from dhkin.ik.closed_form import compiled as closed_form_compiled

    if closed_form_compiled.kernel() is None or redundant_compiled.kernel() is None:
        pytest.skip("numba is not installed (or DHKIN_NUMBA=0)")
    k = sweep_joint(robot)
    values, swept = redundant._grid_fold(robot, k, limits)
    fast = redundant._compiled_nearest(robot, k, values, swept.part, T, near, limits)
    assert fast is not None
    slow = redundant._nearest_numpy(robot, k, values, swept, T, near, limits)
    return k, fast, slow


@pytest.mark.parametrize("name", ARMS)
def test_compiled_search_is_as_near_as_the_numpy_path(name):
    """The compiled search (dhkin.ik.redundant_compiled) returns configurations that reach
    the pose, within the limits, nearer to q_near than the NumPy path's overall, each a
    locked-joint solution at the value it holds; its branch label is that solution's."""
    robot = models.get(name)
    T, near = _cases(robot, 29, 30)
    k, (q, distance, label), (_, slow_distance, _) = _search(robot, T, near)
    # (a nearly stretched iiwa may leave both grids without a solution: the numerical
    # solver answers those)
    found = np.isfinite(slow_distance)
    assert np.isfinite(distance[found]).all()
    assert found.sum() >= 28
    q, T, near = q[found], T[found], near[found]
    distance, slow_distance = distance[found], slow_distance[found]
    np.testing.assert_allclose(distance, np.linalg.norm(q - near, axis=-1), atol=1e-12)
    np.testing.assert_allclose(robot.fk(q), T, atol=1e-9)
    assert robot.within_limits(q, tol=1e-9).all()
    # a local search of a different kind: nearer on some cases, rarely farther
    # (measured on 200 cases of each arm: nearer on 36-46, farther on 1-2)
    assert np.sum(distance > slow_distance + 1e-9) <= 2
    assert np.sum(distance) <= np.sum(slow_distance)
    for i in range(3):
        locked = robot.ik(T[i], fixed={k: float(q[i, k - 1])}, q_near=q[i])
        np.testing.assert_allclose(locked.q[0], q[i], atol=1e-6)
        assert label(i) == locked.branches[0] or np.linalg.norm(locked.q[0] - q[i]) > 1e-9


def test_compiled_search_without_limits_and_out_of_reach():
    """Without the limits the search is never farther than with them; a pose out of
    reach has no solution (an infinite distance), beside reachable ones."""
    robot = models.iiwa14()
    T, near = _cases(robot, 31, 8)
    T[3, 0, 3] += 3.0
    _, (q, distance, _), _ = _search(robot, T, near)
    _, (q_free, distance_free, _), (_, slow_free, _) = _search(robot, T, near, limits=False)
    assert distance[3] == distance_free[3] == np.inf
    assert np.isnan(q[3]).all()
    # (the grid without limits misses pose 0, as the NumPy path's does: the numerical
    # solver answers it)
    assert np.array_equal(np.isfinite(distance_free), np.isfinite(slow_free))
    reachable = np.isfinite(distance_free)
    assert reachable.sum() == 6
    assert np.all(distance_free[reachable] <= distance[reachable] + 1e-9)
    np.testing.assert_allclose(robot.fk(q_free[reachable]), T[reachable], atol=1e-9)


def test_stale_compiled_cache_is_dropped(tmp_path, monkeypatch):
    """numba's cache of the compiled search is removed where it is older than the closed
    forms' kernels it embeds (numba keys it on its own file only), kept where newer."""
    import os
    from pathlib import Path

    from dhkin import _kernels
    from dhkin.ik import redundant_compiled
    from dhkin.ik.closed_form import compiled as closed_form_compiled

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    (folder,) = _kernels._cache_directories(Path(redundant_compiled.__file__))
    folder.mkdir(parents=True)
    stamp = Path(closed_form_compiled.__file__).stat().st_mtime
    # the numerical kernels' file no newer than the closed forms' (the test below has it newer)
    numeric_source = tmp_path / "compiled.py"
    numeric_source.write_text("")
    os.utime(numeric_source, (stamp, stamp))
    monkeypatch.setattr(redundant_compiled.numeric_compiled, "__file__", str(numeric_source))
    old = folder / "redundant_compiled._evaluate-1.py311.nbi"
    new = folder / "redundant_compiled._evaluate-1.py311.1.nbc"
    other = folder / "compiled._candidates-1.py311.nbi"
    for path, age in ((old, -10.0), (new, 10.0), (other, -10.0)):
        path.write_text("")
        os.utime(path, (stamp + age, stamp + age))
    redundant_compiled._drop_stale_cache()
    assert not old.exists()
    assert new.exists()
    assert other.exists()


def test_compiled_cache_older_than_the_numerical_kernels_is_dropped(tmp_path, monkeypatch):
    """The compiled search embeds the numerical solver's compiled Newton loop (its polish):
    its numba cache is removed where it is older than that module too."""
    import os
    from pathlib import Path

    from dhkin import _kernels
    from dhkin.ik import redundant_compiled
    from dhkin.ik.closed_form import compiled as closed_form_compiled

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    (folder,) = _kernels._cache_directories(Path(redundant_compiled.__file__))
    folder.mkdir(parents=True)
    stamp = Path(closed_form_compiled.__file__).stat().st_mtime
    numeric_source = tmp_path / "compiled.py"  # stands for dhkin/ik/numeric/compiled.py
    numeric_source.write_text("")
    os.utime(numeric_source, (stamp + 100.0, stamp + 100.0))
    monkeypatch.setattr(redundant_compiled.numeric_compiled, "__file__", str(numeric_source))
    old = folder / "redundant_compiled._polish-1.py311.nbi"
    new = folder / "redundant_compiled._polish-1.py311.1.nbc"
    for path, age in ((old, 10.0), (new, 110.0)):
        path.write_text("")
        os.utime(path, (stamp + age, stamp + age))
    redundant_compiled._drop_stale_cache()
    assert not old.exists()  # newer than the closed forms, older than the numerical kernels
    assert new.exists()


@pytest.mark.parametrize("name", ARMS)
def test_compiled_search_with_base_and_tool(name):
    """A base and a tool fold into the search's per-pose factor (the Panda's chain run
    from the tool, modified DH; the Gen3 swept at joint 1): every configuration found
    reaches the pose, wherever the NumPy path finds one, rarely farther than it."""
    from dhkin.transforms import homogeneous, rotation_from_zyz

    base = homogeneous(rotation_from_zyz(0.3, 0.5, -0.2), [0.1, -0.2, 0.3])
    tool = homogeneous(rotation_from_zyz(-0.4, 0.2, 0.7), [0.0, 0.05, 0.1])
    robot = models.get(name).replace(base=base, tool=tool)
    T, near = _cases(robot, 5, 12)
    _, (q, distance, _), (_, slow_distance, _) = _search(robot, T, near)
    found = np.isfinite(distance)
    assert found[np.isfinite(slow_distance)].all()
    assert found.sum() >= 10
    np.testing.assert_allclose(robot.fk(q[found]), T[found], atol=1e-9)
    assert np.sum(distance[found] > slow_distance[found] + 1e-9) <= 1


@pytest.mark.parametrize(("name", "limits"), [("panda", True), ("gen3", False)])
def test_reported_error_and_limit_flags_are_those_of_the_answer(name, limits):
    """The pose error and the limit flag the result reports (the compiled search measures
    the error, the numerical answer brings its own) are the forward kinematics' and the
    limits' own, with a base and a tool, one pose and a batch."""
    from dhkin.ik.polish import pose_distance
    from dhkin.ik.result import LIMIT_TOL
    from dhkin.transforms import homogeneous, rotation_from_zyz

    base = homogeneous(rotation_from_zyz(0.2, -0.4, 0.1), [0.2, 0.1, -0.3])
    tool = homogeneous(rotation_from_zyz(0.5, 0.3, -0.6), [0.02, 0.0, 0.12])
    robot = models.get(name).replace(base=base, tool=tool)
    T, near = _cases(robot, 8, 20)
    batch = robot.ik(T, q_near=near, limits=limits)
    assert isinstance(batch, IKBatchResult)
    rows = np.flatnonzero(batch.valid[:, 0])
    assert rows.size >= 18
    q = batch.q[rows, 0]
    np.testing.assert_allclose(batch.error[rows, 0], pose_distance(robot.fk(q), T[rows]),
                               atol=1e-12)
    assert (batch.error[rows, 0] < 1e-9).all()
    np.testing.assert_array_equal(batch.within_limits[rows, 0],
                                  robot.within_limits(q, tol=LIMIT_TOL))
    one = robot.ik(T[rows[0]], q_near=near[rows[0]], limits=limits)
    assert isinstance(one, IKResult)
    np.testing.assert_allclose(one.error, pose_distance(robot.fk(one.q), T[rows[0]]),
                               atol=1e-12)


@pytest.mark.parametrize(("name", "limits"), [("panda", True), ("gen3", False)])
def test_numerical_answer_is_the_numerical_solvers(name, limits):
    """Step 4 compares with the numerical solver's own answer: its q, error, limit flags
    and, for a pose out of reach, its reason, one pose and a batch (whose restarts are
    the batch's own)."""
    from dhkin.ik.redundant import _numeric_answer

    robot = models.get(name)
    T, near = _cases(robot, 11, 6)
    T[-1, :3, 3] += 5.0  # out of reach
    batch = numeric.solve(robot, T, q_near=near, limits=limits)
    cases = [(_numeric_answer(robot, T[i:i + 1], near[i:i + 1], limits),
              [numeric.solve(robot, T[i], q_near=near[i], limits=limits)])
             for i in range(len(T))]
    cases.append((_numeric_answer(robot, T, near, limits), [batch[i] for i in range(len(T))]))
    for answer, results in cases:
        for i, result in enumerate(results):
            assert answer.found[i] == (len(result) == 1)
            if len(result):
                np.testing.assert_array_equal(answer.q[i], result.q[0])
                assert answer.error[i] == result.error[0]
                assert answer.within_limits[i] == result.within_limits[0]
                assert answer.reason(i) == ""
            else:
                assert np.isnan(answer.q[i]).all()
                assert answer.reason(i) == result.reason
                assert result.reason
    assert not cases[-1][0].found[-1]
