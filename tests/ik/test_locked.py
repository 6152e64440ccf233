"""Tests of dhkin.ik.locked: robot.ik(T, fixed={k: v}) for arms with more than six joints
(issue 18, items 1 and 5)."""

import numpy as np
import pytest

from dhkin import DHKinError, Prismatic, Revolute, Robot, models
from dhkin.ik import IKBatchResult, IKResult
from dhkin.ik.locked import fold
from dhkin.transforms import rot_x, rot_z, trans_x, trans_z
from tests.ik.arms import joint_gap, random_q

ATOL = 1e-10

# (arm, joint to lock): every joint of the Panda and the Gen3; the iiwa's but its elbow,
# whose locking leaves the arm-angle self-motion (tested below)
CASES = ([("panda", k) for k in range(1, 8)] + [("gen3", k) for k in range(1, 8)]
         + [("iiwa14", k) for k in (1, 2, 3, 5, 6, 7)])


@pytest.mark.parametrize(("name", "k"), CASES)
def test_locking_joint_k_at_q_k_returns_q(name, k):
    """For random q, locking joint k at q_k gives q among the solutions, every solution
    reproduces the pose to 1e-10 and holds q_k in column k (issue 18, item 5)."""
    robot = models.get(name)
    rng = np.random.default_rng(100 + k)
    for q in random_q(robot, rng, 2):
        T = robot.fk(q)
        result = robot.ik(T, fixed={k: q[k - 1]}, q_near=q)
        assert isinstance(result, IKResult)
        assert result.q.shape[1] == 7
        assert len(result) >= 1
        assert joint_gap(robot, result.q[0], q) < 1e-8  # nearest to q_near first: q itself
        np.testing.assert_allclose(robot.fk(result.q), np.broadcast_to(T, (len(result), 4, 4)),
                                   atol=ATOL)
        assert np.all(result.q[:, k - 1] == q[k - 1])
        assert result.method.startswith(f"locked q{k} = ")


def test_iiwa_elbow_locked_keeps_the_self_motion():
    """The iiwa's elbow (joint 4) locked leaves a spherical shoulder and wrist, still
    redundant: the answer reproduces the pose with q4 in place (issue 18)."""
    robot = models.iiwa14()
    q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.6, 0.1])
    result = robot.ik(robot.fk(q), fixed={4: q[3]}, q_near=q)
    assert len(result) >= 1
    np.testing.assert_allclose(robot.fk(result.q[0]), robot.fk(q), atol=1e-9)
    assert result.q[0, 3] == q[3]


@pytest.mark.parametrize("k", [2, 4, 7])
def test_folded_chain_reproduces_the_locked_arm(k):
    """fold(): left @ chain.fk(q_free) @ right equals robot.fk(q) with q_k held, for
    interior and end joints of both conventions (issue 18, item 1)."""
    rng = np.random.default_rng(k)
    for robot in (models.panda(), models.iiwa14()):
        q = random_q(robot, rng, 5)
        q[:, k - 1] = 0.7
        folded = fold(robot, {k: np.array(0.7)})
        middle = folded.chain.fk(q[:, list(folded.free)])
        if folded.inverted:  # the chain runs from the tool (reversed_chain)
            middle = np.linalg.inv(middle)
        T = folded.left @ middle @ folded.right
        np.testing.assert_allclose(T, robot.fk(q), atol=1e-12)
        assert folded.chain.n == 6


def test_batch_of_poses_equals_single_calls():
    """(N, 4, 4) poses with one locked value give a batch whose pose i is the single result."""
    robot = models.panda()
    rng = np.random.default_rng(3)
    q = random_q(robot, rng, 4)
    q[:, 6] = 0.3
    T = robot.fk(q)
    batch = robot.ik(T, fixed={7: 0.3}, q_near=q)
    assert isinstance(batch, IKBatchResult)
    assert batch.q.shape[0] == 4
    assert batch.q.shape[2] == 7
    for i in range(4):
        one = robot.ik(T[i], fixed={7: 0.3}, q_near=q[i])
        assert batch.count[i] == len(one)
        np.testing.assert_allclose(batch[i].q, one.q, atol=1e-12)
        assert batch[i].branches == one.branches
        assert joint_gap(robot, batch[i].q[0], q[i]) < 1e-8


@pytest.mark.parametrize("k", [1, 3, 7])
def test_batch_over_locked_values(k):
    """One locked value per pose ((N,) array): pose i solved with its own value, ends
    of the chain and interior joints alike (issue 18, item 1)."""
    robot = models.gen3()
    rng = np.random.default_rng(30 + k)
    q = random_q(robot, rng, 3)
    T = robot.fk(q)
    batch = robot.ik(T, fixed={k: q[:, k - 1]}, q_near=q)
    assert isinstance(batch, IKBatchResult)
    for i in range(3):
        solutions = batch[i].q
        assert np.all(solutions[:, k - 1] == q[i, k - 1])
        assert joint_gap(robot, solutions[0], q[i]) < 1e-8
        np.testing.assert_allclose(robot.fk(solutions),
                                   np.broadcast_to(T[i], (len(solutions), 4, 4)), atol=ATOL)


def test_one_pose_for_several_locked_values():
    """A single pose with an (N,) array of values gives N results, one per value."""
    robot = models.panda()
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.3])
    values = np.array([0.3, 0.5, -0.2])
    batch = robot.ik(robot.fk(q), fixed={7: values})
    assert len(batch) == 3
    for i, value in enumerate(values):
        one = robot.ik(robot.fk(q), fixed={7: value})
        np.testing.assert_allclose(batch[i].q, one.q, atol=1e-12)
    assert joint_gap(robot, batch[0].nearest(q), q) < 1e-8


def _with_slide_base_and_tool(convention):
    """A 7-joint arm with a prismatic joint 3, a base and a tool, in ``convention``."""
    joints = (Revolute(d=0.3, alpha=np.pi / 2), Revolute(a=0.4), Prismatic(alpha=np.pi / 2),
              Revolute(d=0.1, alpha=-np.pi / 2, a=0.05), Revolute(alpha=np.pi / 2, d=0.2),
              Revolute(alpha=-np.pi / 2, a=0.03), Revolute(d=0.12, alpha=0.4))
    base = trans_x(0.2) @ rot_z(0.3)
    tool = trans_z(0.05) @ rot_x(0.2)
    return Robot(joints, convention=convention, base=base, tool=tool)


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("k", [1, 3, 5, 7])
def test_prismatic_joints_base_and_tool_in_both_conventions(convention, k):
    """Locking a revolute or the prismatic joint of an arm with base and tool, in either
    convention, returns the configuration among its solutions (issue 18, item 1)."""
    robot = _with_slide_base_and_tool(convention)
    q = np.array([0.3, -0.6, 0.25, 0.8, -0.4, 0.9, 0.2])
    T = robot.fk(q)
    result = robot.ik(T, fixed={k: q[k - 1]}, q_near=q)
    assert len(result) >= 1
    assert joint_gap(robot, result.q[0], q) < 1e-7
    np.testing.assert_allclose(robot.fk(result.q), np.broadcast_to(T, (len(result), 4, 4)),
                               atol=1e-9)


def test_two_locked_joints_leave_a_five_joint_chain():
    """Locking two joints of a 7-joint arm solves the 5-joint chain that remains: q is
    among the solutions."""
    robot = models.gen3()
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, -0.7, 0.3])
    result = robot.ik(robot.fk(q), fixed={1: q[0], 7: q[6]}, q_near=q)
    assert joint_gap(robot, result.q[0], q) < 1e-8
    assert np.all(result.q[:, [0, 6]] == q[[0, 6]])


def test_locked_value_outside_its_limits_leaves_no_solution():
    """With limits, joint 4 of the Panda locked at +0.5 (its range is -3.07..-0.07)
    gives an empty result whose reason names the joint and its limits; without
    limits the arm is solved."""
    robot = models.panda()
    T = robot.fk(np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.3]))
    result = robot.ik(T, fixed={4: 0.5})
    assert len(result) == 0
    assert "joint 4 is locked at 0.5, outside its limits" in result.reason
    batch = robot.ik(np.stack([T, T]), fixed={4: np.array([0.5, -2.0])})
    assert batch.count[0] == 0
    assert batch.count[1] >= 1
    assert "joint 4" in batch.reason[0]
    assert batch.reason[1] == ""


def test_locked_angle_is_wrapped_as_the_others():
    """A locked revolute value beyond (-π, π] comes back wrapped, as every solved angle does."""
    robot = models.gen3()  # joint 7 turns without limit
    q = np.array([0.2, 0.4, -0.3, 1.1, 0.5, -0.7, 0.3])
    result = robot.ik(robot.fk(q), fixed={7: q[6] + 2 * np.pi}, q_near=q)
    np.testing.assert_allclose(result.q[:, 6], q[6], atol=1e-12)
    assert joint_gap(robot, result.q[0], q) < 1e-8


@pytest.mark.parametrize(("fixed", "match"), [
    ([7, 0.3], "must be a dict"),
    ({}, "is empty"),
    ({8: 0.3}, "joint numbers run 1..7"),
    ({True: 0.3}, "joint numbers run 1..7"),
    ({7: float("nan")}, r"fixed\[7\].*must be finite"),
    ({7: "a"}, r"fixed\[7\]"),
    ({7: np.zeros((2, 2))}, r"number or an \(N,\) array"),
    ({k: 0.1 for k in range(1, 8)}, "leave at least one free"),
    ({1: np.zeros(2), 7: np.zeros(3)}, "differ in length"),
])
def test_bad_fixed_is_refused_naming_it(fixed, match):
    """A malformed `fixed` raises DHKinError naming `fixed` and what is wrong."""
    robot = models.panda()
    with pytest.raises(DHKinError, match=match):
        robot.ik(robot.fk(np.zeros(7)), fixed=fixed)


def test_locked_values_must_match_the_poses():
    """Three locked values for two poses: refused, saying so."""
    robot = models.panda()
    T = np.stack([robot.fk(np.zeros(7))] * 2)
    with pytest.raises(DHKinError, match="3 locked values for 2 poses"):
        robot.ik(T, fixed={7: np.zeros(3)})


def test_locked_value_outside_its_limits_is_solved_without_limits():
    """One pose, joint 4 locked outside its limits with limits=False: the arm is solved as
    in a batch (the limits no longer empty the result), every solution holding the value."""
    robot = models.panda()
    q = np.array([0.1, -0.4, 0.2, 0.5, 0.3, 1.6, 0.3])  # q4 = 0.5 is outside -3.07..-0.07
    T = robot.fk(q)
    result = robot.ik(T, fixed={4: 0.5}, q_near=q, limits=False)
    batch = robot.ik(np.stack([T]), fixed={4: np.array([0.5])}, q_near=q, limits=False)
    assert len(result) == batch.count[0] >= 1
    assert joint_gap(robot, result.q[0], q) < 1e-8
    assert np.all(result.q[:, 3] == 0.5)
    assert not result.within_limits.all()


def test_repeated_and_differently_typed_values_give_the_same_result():
    """The fold kept for one set of values serves later calls: {7: 0.3} as a float, a NumPy
    scalar and a 0-d array, twice each, and a batch with that value, give one answer;
    a bad value is still refused after a good one was kept (issue 18, speed)."""
    robot = models.panda()
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.3])
    T = robot.fk(q)
    first = robot.ik(T, fixed={7: 0.3}, q_near=q)
    for value in (0.3, np.float64(0.3), np.array(0.3), 0.3):
        again = robot.ik(T, fixed={7: value}, q_near=q)
        np.testing.assert_array_equal(again.q, first.q)
        assert again.branches == first.branches
        assert again.method == first.method
    batch = robot.ik(np.stack([T, T]), fixed={7: 0.3}, q_near=q)
    assert isinstance(batch, IKBatchResult)
    for i in range(2):
        np.testing.assert_allclose(batch[i].q, first.q, atol=1e-12)
        assert batch[i].branches == first.branches
    with pytest.raises(DHKinError, match=r"joint numbers run 1\.\.7"):
        robot.ik(T, fixed={8: 0.3})
    with pytest.raises(DHKinError, match=r"fixed\[7\].*must be finite"):
        robot.ik(T, fixed={7: float("inf")})


def test_one_pose_frame_and_columns_are_the_batch_ones():
    """The one-pose shortcuts of the fold: the free chain's target of one pose is the
    batch's (a chain run from the tool, the Panda with q7 locked, and one run from the
    base), and a reversed run of columns is a slice that indexes as the list does."""
    import dataclasses

    from dhkin.ik.locked import _as_slice, _inverse, _solve_frame

    q = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.3])
    for robot, k in ((models.panda(), 7), (models.gen3(), 1)):
        T = robot.fk(q)
        for inverted in (False, True):  # (whether a fold runs from the tool depends on
            # the compiled kernels running: both are checked here)
            part = dataclasses.replace(fold(robot, {k: np.array(0.3)}), inverted=inverted)
            one, batch = _solve_frame(part, T), _solve_frame(part, T[None])[0]
            np.testing.assert_allclose(one, batch, atol=1e-15)
            middle = _inverse(part.left) @ T @ _inverse(part.right)
            np.testing.assert_allclose(one, _inverse(middle) if inverted else middle,
                                       atol=1e-14)
    rows = np.arange(42.0).reshape(6, 7)
    for columns in ([5, 4, 3, 2, 1, 0], [6, 5, 4], [1, 2, 3], [0, 2, 3]):
        assert np.array_equal(rows[:, _as_slice(columns)], rows[:, columns])
    assert isinstance(_as_slice([5, 4, 3, 2, 1, 0]), slice)


@pytest.mark.parametrize(("relative", "tip"), [
    ("franka_panda/panda.urdf", "panda_hand"),
    ("kuka_iiwa/model.urdf", "lbr_iiwa_link_7"),
])
def test_every_joint_of_a_pybullet_urdf_locks(relative, tip):
    """Files nobody here wrote: pybullet_data's rounded frames leave the Panda's parallel
    axes parallel to ~5e-12 rad only, whose exact common normal is 1e10 m away; the fold
    snaps them (FOLD_TOLERANCES) and every joint locks, q among the solutions, each exact."""
    pybullet_data = pytest.importorskip("pybullet_data")
    from pathlib import Path

    from dhkin import from_urdf

    robot = from_urdf(Path(pybullet_data.getDataPath()) / relative, tip_link=tip)
    q = random_q(robot, np.random.default_rng(7), 1)[0]
    T = robot.fk(q)
    for k in range(1, 8):
        if relative.startswith("kuka") and k == 4:
            continue  # the iiwa's elbow: its self-motion stays (test above)
        result = robot.ik(T, fixed={k: q[k - 1]}, q_near=q, limits=False)
        assert len(result) >= 1, (k, result.reason)
        assert joint_gap(robot, result.q[0], q) < 1e-8, k
        np.testing.assert_allclose(robot.fk(result.q), np.broadcast_to(T, (len(result), 4, 4)),
                                   atol=ATOL)


@pytest.mark.parametrize(("name", "k"), [("panda", 7), ("gen3", 1)])
def test_one_pose_by_the_one_pose_kernel_is_the_general_paths(name, k, monkeypatch):
    """One pose goes through the closed form's one-pose kernel where it applies; its
    result is the general path's, field for field, with and without q_near and limits."""
    from dhkin.ik import closed_form

    robot = models.get(name)
    rng = np.random.default_rng(5)
    q = random_q(robot, rng, 12)
    q[:, k - 1] = 0.3
    T = robot.fk(q)
    near = q + rng.normal(0.0, 0.2, q.shape)
    cases = [(T[i], near[i] if i % 2 else None, i % 3 != 0) for i in range(len(T))]
    fast = [robot.ik(pose, q_near=qn, limits=limits, fixed={k: 0.3})
            for pose, qn, limits in cases]
    calls = []
    monkeypatch.setattr(closed_form, "solve_one",
                        lambda *args, **kwargs: calls.append(args) or None)
    for (pose, qn, limits), one in zip(cases, fast):
        general = robot.ik(pose, q_near=qn, limits=limits, fixed={k: 0.3})
        np.testing.assert_array_equal(one.q, general.q)
        np.testing.assert_array_equal(one.error, general.error)
        np.testing.assert_array_equal(one.within_limits, general.within_limits)
        assert one.branches == general.branches
        assert one.method == general.method
        assert (one.singular, one.reason) == (general.singular, general.reason)
    assert len(calls) == len(cases)  # the shortcut was on the way of every call
