"""Result types (dhkin.ik.result): the lazy branch table and the batch result's fields."""

import numpy as np
import pytest

from dhkin import models
from dhkin.ik.result import BranchTable, IKBatchResult, IKResult, ReasonTable


def test_branch_table_builds_labels_per_pose():
    """Bit codes become label tuples of the valid rows, pose by pose."""
    table = BranchTable(np.array([[0, 3], [1, 0]]), np.array([[True, True], [True, False]]),
                        (("left", "right"), ("down", "up")))
    assert len(table) == 2
    assert table[0] == (("left", "down"), ("right", "up"))
    assert table[1] == (("right", "down"),)
    assert table[0:2] == [table[0], table[1]]


def test_batch_result_carries_within_limits_into_each_pose():
    """IKBatchResult keeps within_limits (N, m) and hands each pose its own flags."""
    q = np.zeros((1, 2, 3))
    result = IKBatchResult(q=q, valid=np.array([[True, True]]),
                           within_limits=np.array([[True, False]]))
    assert result[0].within_limits.tolist() == [True, False]
    assert result.count.tolist() == [2]


def test_robot_batch_result_labels_match_single_results():
    """For the PUMA the batch labels of pose k equal the single-pose labels."""
    robot = models.puma560()
    T = robot.fk(np.array([[0.1, -0.2, -0.3, 0.4, 0.5, 0.6], [0.0, 0.3, -1.0, 0.0, 1.0, 0.0]]))
    batch = robot.ik(T)
    for k in range(2):
        assert batch.branches[k] == robot.ik(T[k]).branches


def test_reason_table_writes_each_reason_once_when_read():
    """A batch's reasons are written on first read, '' where none is due (no loop over N)."""
    calls = []

    def explain(k):
        calls.append(k)
        return f"pose {k}"

    table = ReasonTable(np.array([False, True, False, True]), explain)
    assert calls == []
    assert table[1] == "pose 1"
    assert table[1] == "pose 1"
    assert table[-1] == "pose 3"
    assert calls == [1, 3]
    assert list(table) == ["", "pose 1", "", "pose 3"]
    assert table == ("", "pose 1", "", "pose 3")
    with pytest.raises(IndexError):
        table[4]


def test_batch_reasons_match_single_pose_reasons():
    """The lazily written reasons of a batch equal those of each pose alone."""
    robot = models.puma560()
    q = np.random.default_rng(70).uniform(-3, 3, (40, 6))
    poses = robot.fk(q)
    batch = robot.ik(poses)
    assert any(batch.reason)
    for k in range(len(poses)):
        assert batch.reason[k] == robot.ik(poses[k]).reason


def test_batch_nearest_checks_the_shape_of_q():
    """Issue 19: a q of the wrong length raised numpy's broadcast error; now a DHKinError."""
    from dhkin import DHKinError

    robot = models.puma560()
    result = robot.ik(robot.fk(np.full((3, 6), 0.3)))
    with pytest.raises(DHKinError, match=r"`q` must have shape \(\.\.\., 6\)"):
        result.nearest(np.zeros(5))
    with pytest.raises(DHKinError, match=r"`q` must have shape \(6,\) or \(3, 6\) for 3 poses"):
        result.nearest(np.zeros((2, 6)))
    with pytest.raises(DHKinError, match="must be finite"):
        result.nearest(np.full(6, np.nan))
    np.testing.assert_allclose(result.nearest(np.full(6, 0.3)), np.full((3, 6), 0.3), atol=1e-9)
    single = robot.ik(robot.fk(np.full(6, 0.3)))
    with pytest.raises(DHKinError, match="`q` must be an array of numbers"):
        single.nearest("x")


def test_result_from_a_solver_equals_the_dataclass_constructed_one():
    """IKResult._from_solver (the compiled closed form's one-pose result) sets every field
    as IKResult(..., owned=True) does, read-only arrays included."""
    import dataclasses

    q, error, inside = np.ones((2, 3)), np.zeros(2), np.array([True, False])
    branches = (("left",), ("right",))
    fast = IKResult._from_solver(q.copy(), branches, "m", error.copy(), inside.copy())
    slow = IKResult(q=q.copy(), branches=branches, method="m", error=error.copy(),
                    within_limits=inside.copy(), owned=True)
    assert set(vars(fast)) == {f.name for f in dataclasses.fields(IKResult)}
    for name in vars(fast):
        a, b = getattr(fast, name), getattr(slow, name)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b)
            assert not a.flags.writeable
        else:
            assert a == b
    assert dataclasses.replace(fast, pose_defect=1e-6).pose_defect == 1e-6


def test_nearest_compares_revolute_angles_modulo_a_turn():
    """A solution stored as q6 − 2π is the configuration q: nearest(q) picks its branch
    (raw angle differences chose the other shoulder of the PUMA here)."""
    robot = models.puma560()
    q = np.array([0.0, 0.3, -0.2, 0.0, 0.5, 4.0])  # q6 within its limits, past π
    T = robot.fk(q)
    chosen = robot.ik(T).nearest(q)
    assert np.allclose(np.angle(np.exp(1j * (chosen - q))), 0.0, atol=1e-9)
    batch = robot.ik(np.stack([T, T])).nearest(q)
    assert np.allclose(np.angle(np.exp(1j * (batch - q))), 0.0, atol=1e-9)


def test_outside_limits_counts_what_the_limits_dropped():
    """Issue 14: robot.ik(T) of the PUMA gives fewer solutions than limits=False; the
    result says how many more lie outside the joint limits (repr too), each of them one of
    limits=False's solutions flagged outside; limits=False counts nothing."""
    puma = models.puma560()
    T = puma.fk([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    limited, everything = puma.ik(T), puma.ik(T, limits=False)
    outside = int(np.count_nonzero(~everything.within_limits))
    assert outside > 0
    assert limited.outside_limits == outside == len(everything) - len(limited)
    assert f"({outside} more outside the joint limits; limits=False shows them)" in repr(limited)
    assert limited.limits_note("--no-limits").endswith("--no-limits shows them")
    assert everything.outside_limits is None
    assert everything.limits_note() == ""
    inside = models.ur5()
    assert inside.ik(inside.fk(np.full(6, 0.3))).outside_limits == 0


def test_outside_limits_is_none_where_not_counted():
    """Issue 14: the numerical solver (one solution, not all) and a result built by hand
    count nothing: None, and no note."""
    puma = models.puma560()
    T = puma.fk([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert puma.ik(T, method="numeric").outside_limits is None
    assert IKResult(q=np.zeros((1, 2))).outside_limits is None
