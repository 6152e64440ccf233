"""robot.ik_path: the joint path of least motion over every IK solution (issue 17)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import dhkin
from dhkin.errors import DHKinError, InvalidPoseError
from dhkin.ik.path import (
    DEFAULT_MAX_STEP,
    PathResult,
    StepNorm,
    nearest_representative,
    step_sizes,
)
from dhkin.transforms import trans_x, wrap_angle

PUMA = dhkin.models.puma560()
UR5 = dhkin.models.ur5()


def _line(robot, qa, qb, n):
    return dhkin.path.line(robot.fk(qa), robot.fk(qb), n)


def _steps(q: np.ndarray) -> np.ndarray:
    """L∞ steps between consecutive rows of q, as they are (no wrapping)."""
    return np.abs(np.diff(q, axis=0)).max(axis=1)


def _greedy(result, q_start: np.ndarray) -> np.ndarray:
    """The nearest solution per waypoint (robot.ik(...).nearest: L2, as the IK gives them)."""
    chosen = [q_start]
    for k in range(len(result)):
        chosen.append(result[k].nearest(chosen[-1]))
    return np.array(chosen[1:])


def _reproduces(robot, path: PathResult, poses: np.ndarray) -> None:
    rows = path.reached
    assert_allclose(robot.fk(path.q[rows]), poses[rows], atol=1e-10)


def test_a_reachable_line_is_continuous_and_reproduces_every_pose() -> None:
    """A PUMA line between two regular configurations: no break, tiny steps, every
    waypoint's q gives its pose to 1e-10, and the path starts and ends where it should."""
    qa = np.array([0.0, 0.2, -0.3, 0.4, 0.6, 0.1])
    qb = np.array([0.5, 0.4, -0.5, 0.1, 0.9, -0.2])
    poses = _line(PUMA, qa, qb, 200)
    path = PUMA.ik_path(poses, q_start=qa)
    assert path.breaks == []
    assert path.continuous
    _reproduces(PUMA, path, poses)
    assert_allclose(path.q[0], qa, atol=1e-9)
    assert_allclose(path.q[-1], qb, atol=1e-9)
    assert path.max_step == pytest.approx(np.nanmax(path.step))
    assert path.max_step_at == int(np.nanargmax(path.step))
    assert path.total_motion == pytest.approx(np.nansum(path.step))
    assert path.max_step < 0.01
    assert len(path.branches) == 200
    assert all(len(b) == 3 for b in path.branches)


def test_shapes_one_waypoint_and_many() -> None:
    """(1, 4, 4) gives a (1, n) path with no step; (N, 4, 4) gives (N, n) and N labels."""
    one = PUMA.ik_path(PUMA.fk(np.zeros((1, 6))) @ trans_x(0.0))
    assert one.q.shape == (1, 6)
    assert one.step.shape == (1,)
    assert one.singular.shape == (1,)
    assert one.max_step == 0.0
    assert one.max_step_at == -1
    many = PUMA.ik_path(_line(PUMA, np.full(6, 0.3), np.full(6, 0.4), 7))
    assert many.q.shape == (7, 6)
    assert len(many.branches) == 7
    assert len(many) == 7


def test_bad_input_is_a_named_error() -> None:
    """Poses that are not (N, 4, 4), and bad options, raise naming the argument."""
    T = PUMA.fk(np.zeros(6))
    with pytest.raises(InvalidPoseError, match="`poses` must have shape"):
        PUMA.ik_path(T)
    poses = T[None]
    with pytest.raises(DHKinError, match="`max_step` must be a number > 0"):
        PUMA.ik_path(poses, max_step=-1.0)
    with pytest.raises(DHKinError, match="`weights` must have one value per joint"):
        PUMA.ik_path(poses, weights=[1.0, 2.0])
    with pytest.raises(DHKinError, match="`q_start`"):
        PUMA.ik_path(poses, q_start=[0.0, np.nan, 0, 0, 0, 0])
    with pytest.raises(DHKinError, match="`norm` must be one of"):
        PUMA.ik_path(poses, norm="l7")
    with pytest.raises(DHKinError, match="'elbow-upp' is not a branch label"):
        PUMA.ik_path(poses, branch="elbow-upp")
    bad = poses.copy()
    bad[0, 0, 0] = 2.0
    with pytest.raises(InvalidPoseError):
        PUMA.ik_path(bad)


def _through_wrist_singularity(offset: float = 0.0, n: int = 101):
    """A PUMA line of fixed orientation whose middle waypoint has θ5 = 0 (offset 0), or
    that passes ``offset`` metres beside it."""
    q_middle = np.array([0.2, 0.4, -0.3, 0.7, 0.0, 0.4])
    middle = PUMA.fk(q_middle)
    shift = np.array([0.0, 0.08, 0.05])
    start, end = middle.copy(), middle.copy()
    start[:3, 3] += -shift + np.array([offset, 0, 0])
    end[:3, 3] += shift + np.array([offset, 0, 0])
    return dhkin.path.line(start, end, n), PUMA.ik(start).nearest(q_middle)


def test_a_line_through_the_wrist_singularity_crosses_it_continuously() -> None:
    """Through θ5 = 0 the arm passes from no-flip to flip with θ4 and θ6 continuous: no
    break, the crossing is reported at the singular waypoint, the pose there is marked
    singular, and every waypoint reproduces its pose."""
    poses, q_start = _through_wrist_singularity()
    assert PUMA.ik(poses[50]).singular
    path = PUMA.ik_path(poses, q_start=q_start)
    assert path.breaks == []
    assert path.max_step < 0.1
    assert [k for k, _ in path.crossings] in ([50], [51])
    assert "wrist singularity (no-flip → flip)" in path.crossings[0][1]
    assert path.singular[50]
    assert abs(path.q[50, 4]) < 1e-9
    _reproduces(PUMA, path, poses)


def test_a_required_branch_through_the_wrist_singularity_breaks_with_its_reason() -> None:
    """Held on the no-flip branch, the same line cannot continue past θ5 = 0: the break is
    reported there, naming the wrist, and the path is continuous on each side of it."""
    poses, q_start = _through_wrist_singularity()
    path = PUMA.ik_path(poses, q_start=q_start, branch=("right", "elbow-down", "no-flip"))
    assert len(path.breaks) == 1
    k, reason = path.breaks[0]
    assert 49 <= k <= 52
    assert "limit 0.5" in reason
    assert ("wrist" in reason or "singular" in reason)
    assert all("no-flip" in labels for labels in path.branches)
    before, after = path.q[:k], path.q[k:]
    assert _steps(before).max() <= DEFAULT_MAX_STEP
    assert _steps(after).max() <= DEFAULT_MAX_STEP
    _reproduces(PUMA, path, poses)


def test_a_line_beside_the_singularity_reports_a_break_or_stays_continuous() -> None:
    """0.2 mm beside the singularity the wrist must swing by about π: every step beyond the
    limit is a break with its reason in numbers (σ_min of J), never a silent jump."""
    poses, q_start = _through_wrist_singularity(offset=2e-4)
    path = PUMA.ik_path(poses, q_start=q_start)
    big = np.flatnonzero(path.step > DEFAULT_MAX_STEP)
    assert sorted(k for k, _ in path.breaks) == big.tolist()
    assert all("singular value of J" in reason or "crosses" in reason
               for _, reason in path.breaks)
    _reproduces(PUMA, path, poses)


def test_the_optimum_does_not_flip_where_the_nearest_solution_does() -> None:
    """θ6 crosses ±π on this line: the nearest solution per step (L2, as the IK returns
    the angles) flips the wrist, a step of about 2.4 rad; the optimum keeps θ6 continuous
    (unwrapped beyond π, inside the PUMA's ±266°) with less total motion."""
    qa = np.array([0.1, 0.3, -0.2, 0.4, 0.5, 3.0])
    qb = np.array([0.3, 0.4, -0.4, 0.5, 0.6, 3.3])
    poses = _line(PUMA, qa, qb, 200)
    path = PUMA.ik_path(poses, q_start=qa)
    greedy = _greedy(PUMA.ik(poses), qa)
    greedy_steps = _steps(np.vstack([qa, greedy]))
    assert greedy_steps.max() > 2.0
    assert path.breaks == []
    assert path.max_step < 0.01
    assert path.total_motion < greedy_steps.sum() / 5
    assert path.q[-1, 5] == pytest.approx(3.3, abs=1e-9)  # beyond π, not -2.98
    assert np.abs(_steps(path.q)).max() < 0.01  # no 2π flip in the unwrapped values


@settings(max_examples=8)
@given(st.integers(0, 2**32 - 1))
def test_total_motion_is_never_more_than_the_greedy_choice(seed: int) -> None:
    """Where the greedy choice (the solution of least L∞ step modulo 2π, from the same
    start) has no break, the optimum's total motion is at most the greedy one's."""
    rng = np.random.default_rng(seed)
    qa = rng.uniform(-1.0, 1.0, 6)
    qb = qa + rng.uniform(-0.5, 0.5, 6)
    poses = _line(PUMA, qa, qb, 60)
    result = PUMA.ik(poses)
    chosen = [qa]
    for k in range(len(poses)):
        solutions = result[k].q
        if not len(solutions):
            return
        chosen.append(solutions[np.abs(wrap_angle(solutions - chosen[-1])).max(axis=1)
                                .argmin()])
    greedy = np.abs(wrap_angle(np.diff(np.array(chosen), axis=0))).max(axis=1)
    path = PUMA.ik_path(poses, q_start=qa)
    if greedy.max() <= DEFAULT_MAX_STEP:
        assert path.breaks == []
        assert path.total_motion <= greedy.sum() + 1e-9


def test_a_line_leaving_the_workspace_breaks_with_the_reason() -> None:
    """A line that runs 2 m out: the first waypoint without a solution is a break that
    says it leaves the workspace and why (the IK's reason, in metres); those waypoints
    are NaN and the part before is continuous."""
    qa = np.array([0.1, 0.3, -0.2, 0.4, 0.5, 0.2])
    poses = dhkin.path.line(PUMA.fk(qa), trans_x(2.0) @ PUMA.fk(qa), 50)
    path = PUMA.ik_path(poses, q_start=qa)
    reached = path.reached
    first = int(np.argmin(reached))
    assert 0 < first < 50
    assert not reached[first:].any()
    assert path.breaks[0][0] == first
    assert "leaves the workspace" in path.breaks[0][1]
    assert "unreachable" in path.breaks[0][1]
    assert " m" in path.breaks[0][1]
    assert np.isnan(path.q[first:]).all()
    assert path.branches[first] == ()
    assert _steps(path.q[:first]).max() <= DEFAULT_MAX_STEP
    _reproduces(PUMA, path, poses)


def test_a_path_with_no_reachable_waypoint_is_all_nan_with_one_break() -> None:
    """Every waypoint out of reach: NaN rows, no step, one break naming the run."""
    far = trans_x(3.0) @ PUMA.fk(np.full(6, 0.3))
    path = PUMA.ik_path(np.stack([far, far, far]))
    assert np.isnan(path.q).all()
    assert path.max_step_at == -1
    assert path.total_motion == 0.0
    assert [k for k, _ in path.breaks] == [0]
    assert "waypoints 0..2 have no solution" in path.breaks[0][1]


def test_a_ur5_path_near_its_2pi_ends_stays_inside_without_flips() -> None:
    """A UR5 starting at θ1 = 6.1 and θ6 = -6.0 rad (limits ±2π): moving back from the
    ends, the path stays there (no 2π jump to the other representative); moving on past
    them, a joint has to unwind, and the break says which joint and which limit."""
    qa = np.array([6.1, -1.0, 1.2, -0.5, 1.4, -6.0])
    inward = qa + np.array([-0.3, 0.1, 0.1, 0.1, 0.1, 0.2])
    poses = _line(UR5, qa, inward, 100)
    path = UR5.ik_path(poses, q_start=qa)
    assert path.breaks == []
    assert_allclose(path.q[[0, -1]], [qa, inward], atol=1e-9)
    assert _steps(path.q).max() < 0.01
    assert UR5.within_limits(path.q).all()
    _reproduces(UR5, path, poses)
    outward = qa + np.array([0.4, 0.1, 0.1, 0.1, 0.1, -0.4])
    poses = _line(UR5, qa, outward, 100)
    free = UR5.ik_path(poses, q_start=qa)  # fewest breaks: it may change branch instead
    assert UR5.within_limits(free.q).all()
    assert 1 <= len(free.breaks) <= 2
    on_branch = UR5.ik_path(poses, q_start=qa, branch=path.branches[0])
    reasons = dict(on_branch.breaks)
    assert 1 <= len(reasons) <= 2  # both joints unwind, at one waypoint or at two
    text = " ".join(reasons.values())
    assert "joint 1 reaches its upper limit 6.28319" in text
    assert "joint 6 reaches its lower limit -6.28319" in text
    for k in reasons:
        assert on_branch.step[k] == pytest.approx(2 * math.pi, abs=0.05)
    assert UR5.within_limits(on_branch.q).all()
    _reproduces(UR5, on_branch, poses)


def test_a_free_start_and_an_arc() -> None:
    """Without q_start any solution may begin the path; a UR5 arc is followed without a
    break and reproduces its poses."""
    q = np.array([0.3, -1.2, 1.4, -0.6, 1.3, 0.2])
    T = UR5.fk(q)
    poses = dhkin.path.arc(T, T[:3, 3] + [0.0, 0.1, 0.0], [0, 0, 1], math.pi, 300)
    path = UR5.ik_path(poses)
    assert path.breaks == []
    assert path.max_step < 0.1
    _reproduces(UR5, path, poses)


def test_weights_and_norms_measure_the_steps() -> None:
    """Weights scale the measured steps; the sum norm is at least the max norm."""
    poses = _line(PUMA, np.full(6, 0.3), np.full(6, 0.5), 40)
    plain = PUMA.ik_path(poses, q_start=np.full(6, 0.3))
    doubled = PUMA.ik_path(poses, q_start=np.full(6, 0.3), weights=np.full(6, 2.0))
    assert doubled.max_step == pytest.approx(2 * plain.max_step)
    assert_allclose(doubled.q, plain.q, atol=1e-12)
    summed = PUMA.ik_path(poses, q_start=np.full(6, 0.3), norm="sum")
    assert summed.total_motion >= plain.total_motion
    assert_allclose(step_sizes(np.array([3.0, -4.0]), np.ones(2), StepNorm("euclidean")), 5.0)


def test_a_step_limit_turns_large_steps_into_breaks() -> None:
    """With a step limit below the path's steps every step is a break, each with a reason."""
    poses = _line(PUMA, np.full(6, 0.3), np.full(6, 0.5), 5)
    path = PUMA.ik_path(poses, q_start=np.full(6, 0.3), max_step=1e-3)
    assert [k for k, _ in path.breaks] == [1, 2, 3, 4]
    assert all("limit 0.001" in reason for _, reason in path.breaks)


def test_nearest_representative_stays_in_the_limits() -> None:
    """The 2π-equivalent of q nearest to x inside the limits; free joints wrap to x."""
    assert float(nearest_representative(-6.0, 6.0, -2 * np.pi, 2 * np.pi)) == \
        pytest.approx(2 * np.pi - 6.0)
    assert float(nearest_representative(-0.1, 6.0, -2 * np.pi, 2 * np.pi)) == \
        pytest.approx(2 * np.pi - 0.1)
    assert float(nearest_representative(0.1, 6.0, -2 * np.pi, 2 * np.pi)) == pytest.approx(0.1)
    assert float(nearest_representative(3.0, -3.0, -np.inf, np.inf)) == \
        pytest.approx(3.0 - 2 * np.pi)
    assert float(nearest_representative(-2.7, 2.7, -2.79, 2.79)) == pytest.approx(-2.7)


def test_path_result_is_exported_from_dhkin() -> None:
    """dhkin.PathResult is the class robot.ik_path returns."""
    assert dhkin.PathResult is PathResult
    assert "PathResult" in dhkin.__all__
