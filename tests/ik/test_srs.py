"""Tests of dhkin.ik.srs: S-R-S arms at a chosen arm angle, and the intervals of ψ (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import DHKinError, NoClosedFormError, Robot
from dhkin.ik import srs
from dhkin.transforms import rigid_pose, rot_x, rot_z, translation

POSE_TOL = 1e-10
TWO_PI = 2.0 * np.pi

# the iiwa's table in Craig's (modified) convention: a_{i-1}, alpha_{i-1}, d_i, theta_i
IIWA_MODIFIED = [(0, 0, 0.360, 0), (0, -np.pi / 2, 0, 0), (0, np.pi / 2, 0.420, 0),
                 (0, np.pi / 2, 0, 0), (0, -np.pi / 2, 0.400, 0), (0, -np.pi / 2, 0, 0),
                 (0, np.pi / 2, 0.126, 0)]


def _arms() -> dict[str, Robot]:
    iiwa = dhkin.models.iiwa14()
    moved = Robot(iiwa.joints, base=translation([0.1, -0.2, 0.3]) @ rot_z(0.7),
                  tool=translation([0.0, 0.02, 0.1]) @ rot_x(0.3), name="iiwa-moved")
    modified = Robot.from_table(IIWA_MODIFIED, joints="RRRRRRR", convention="modified",
                                name="iiwa-mdh")
    # a WAM-like arm: S-R-S with the elbow offset by ±0.045 m from the shoulder–wrist plane
    offset_rows = [(0, -np.pi / 2, 0, 0), (0, np.pi / 2, 0, 0), (0.045, -np.pi / 2, 0.55, 0),
                   (-0.045, np.pi / 2, 0, 0), (0, -np.pi / 2, 0.3, 0), (0, np.pi / 2, 0, 0),
                   (0, 0, 0.06, 0)]
    offset = Robot.from_table(offset_rows, joints="RRRRRRR", name="elbow-offset",
                              qlim=[(-2.6, 2.6), (-2.0, 2.0), (-2.8, 2.8), (-0.9, 3.1),
                                    (-4.76, 1.24), (-1.6, 1.6), (-3.0, 3.0)])
    return {"iiwa14": iiwa, "iiwa-moved": moved, "iiwa-mdh": modified, "elbow-offset": offset}


ARMS = _arms()


def _random_q(robot: Robot, rng: np.random.Generator, count: int) -> np.ndarray:
    lower, upper = robot.qlim
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    return rng.uniform(lower, upper, size=(count, robot.n))


def _angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest joint difference modulo 2π."""
    d = np.mod(a - b + np.pi, TWO_PI) - np.pi
    return np.max(np.abs(d), axis=-1)


def _pose_gap(robot: Robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    return np.max(np.abs(robot.fk(q) - T), axis=(-2, -1))


def test_detect_finds_the_iiwa_in_both_conventions_with_base_and_tool() -> None:
    """The iiwa is S-R-S from its DH lines, whatever the convention, base and tool."""
    for name in ("iiwa14", "iiwa-moved", "iiwa-mdh"):
        robot = ARMS[name]
        geometry = srs.detect(robot)
        frames = robot.fk_all(np.zeros(7))
        assert srs.applies(robot)
        # the shoulder is 0.36 m above the base, the wrist 0.42 + 0.40 m above it
        assert_allclose(np.linalg.norm(geometry.wrist - geometry.shoulder), 0.82, atol=1e-12)
        assert_allclose(geometry.shoulder, frames[1, :3, 3] if robot.convention.value ==
                        "standard" else frames[2, :3, 3], atol=1e-12)


def test_detect_refuses_arms_that_are_not_srs() -> None:
    """A 6-joint arm and a 7-joint arm with a shoulder offset are refused, saying why."""
    with pytest.raises(NoClosedFormError, match="7-joint all-revolute"):
        srs.detect(dhkin.models.puma560())
    rows = [(0, -np.pi / 2, 0.36, 0), (0.05, np.pi / 2, 0, 0)] + \
        [(0, a, d, 0) for a, d in ((np.pi / 2, 0.42), (-np.pi / 2, 0), (-np.pi / 2, 0.4),
                                   (np.pi / 2, 0), (0, 0.126))]
    offset = Robot.from_table(rows, joints="RRRRRRR", name="offset")
    with pytest.raises(NoClosedFormError, match="axes 1, 2 and 3 do not meet"):
        srs.detect(offset)
    assert not srs.applies(offset)
    with pytest.raises(NoClosedFormError, match="not an S-R-S arm"):
        offset.ik(offset.fk(np.zeros(7)), arm_angle=0.2)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_arm_angle_of_q_gives_q_back_and_every_solution_reaches_the_pose(name: str) -> None:
    """For random q, q is among the solutions at arm_angle(q); all reproduce the pose (1e-10)."""
    robot = ARMS[name]
    rng = np.random.default_rng(18)
    q = _random_q(robot, rng, 40)
    T = robot.fk(q)
    psi = srs.arm_angle(robot, q)
    result = robot.ik(T, arm_angle=psi, limits=False)
    assert result.q.shape[0] == 40
    assert np.all(result.count == 8)
    found = np.nan_to_num(result.q, nan=1e9)
    assert np.all(np.min(_angle_gap(found, q[:, None, :]), axis=1) < 1e-9)
    rows = result.valid
    assert np.all(_pose_gap(robot, result.q[rows], np.repeat(T, 8, axis=0)) < POSE_TOL)
    # every solution lies at the asked arm angle
    assert np.all(np.abs(np.mod(srs.arm_angle(robot, result.q[rows])
                                - np.repeat(psi, 8) + np.pi, TWO_PI) - np.pi) < 1e-9)


def test_arm_angle_is_the_elbow_about_the_shoulder_wrist_line() -> None:
    """ψ read from fk_all (S, E, W = origins of frames 1, 3, 5; reference z0) matches, and
    q3 = 0 puts the elbow in the reference plane (Shimizu's ψ = 0 or π)."""
    robot = dhkin.models.iiwa14()
    rng = np.random.default_rng(5)
    q = _random_q(robot, rng, 25)
    frames = robot.fk_all(q)
    S, E, W = frames[:, 1, :3, 3], frames[:, 3, :3, 3], frames[:, 5, :3, 3]
    v = (W - S) / np.linalg.norm(W - S, axis=-1, keepdims=True)
    z = np.array([0.0, 0.0, 1.0])
    r = z - (v @ z)[:, None] * v
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    e = (E - S) - np.sum((E - S) * v, axis=-1, keepdims=True) * v
    expected = np.arctan2(np.sum(np.cross(v, r) * e, axis=-1), np.sum(r * e, axis=-1))
    assert_allclose(srs.arm_angle(robot, q), expected, atol=1e-12)
    q[:, 2] = 0.0
    assert_allclose(np.sin(srs.arm_angle(robot, q)), 0.0, atol=1e-12)


def test_shapes_one_pose_batches_and_angles() -> None:
    """(4, 4) and a number give one IKResult; (1, 4, 4) a batch of 1; one pose and (K,)
    angles a batch of K; arm_angle keeps the leading shape of q."""
    robot = dhkin.models.iiwa14()
    q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1])
    T = robot.fk(q)
    one = robot.ik(T, arm_angle=0.4)
    assert isinstance(one, dhkin.ik.IKResult)
    assert one.q.shape[1] == 7
    batch = robot.ik(T[None], arm_angle=0.4)
    assert isinstance(batch, dhkin.ik.IKBatchResult)
    assert len(batch) == 1
    assert_allclose(batch.q[0][batch.valid[0]], one.q, atol=1e-14)
    angles = robot.ik(T, arm_angle=[0.1, 0.4, -2.0])
    assert len(angles) == 3
    assert_allclose(angles[1].q, one.q, atol=1e-14)
    assert srs.arm_angle(robot, q).shape == ()
    assert srs.arm_angle(robot, np.tile(q, (2, 3, 1))).shape == (2, 3)


def test_q_near_orders_and_limits_filter() -> None:
    """q_near puts the nearest first; limits=True keeps only solutions inside the limits."""
    robot = dhkin.models.iiwa14()
    q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1])
    psi = float(srs.arm_angle(robot, q))
    result = robot.ik(robot.fk(q), q_near=q, arm_angle=psi)
    assert_allclose(result.q[0], q, atol=1e-10)
    assert np.all(robot.within_limits(result.q))
    every = robot.ik(robot.fk(q), arm_angle=psi, limits=False)
    assert len(result) == int(np.sum(robot.within_limits(every.q, tol=1e-12)))


def test_unreachable_pose_is_an_empty_result_with_a_reason() -> None:
    """A wrist centre beyond the elbow's reach gives no solution and says by how much."""
    robot = dhkin.models.iiwa14()
    result = robot.ik(translation([2.0, 0.0, 0.5]), arm_angle=0.0)
    assert len(result) == 0
    assert "unreachable: the wrist centre is" in result.reason
    assert "the elbow reaches" in result.reason


def test_stretched_arm_is_flagged_singular() -> None:
    """At q = 0 (straight up) the elbow lies on the shoulder–wrist line: singular, solved."""
    robot = dhkin.models.iiwa14()
    result = robot.ik(robot.fk(np.zeros(7)), arm_angle=0.3, limits=False)
    assert result.singular
    assert "stretched" in result.reason
    assert len(result) > 0
    assert np.all(_pose_gap(robot, result.q, robot.fk(np.zeros(7))) < 1e-9)


def test_bad_arm_angles_raise() -> None:
    """NaN, a 2-D array, a count that does not match the poses, or a numerical method."""
    robot = dhkin.models.iiwa14()
    T = robot.fk(np.full(7, 0.3))
    with pytest.raises(DHKinError, match="`arm_angle` must be finite"):
        robot.ik(T, arm_angle=np.nan)
    with pytest.raises(DHKinError, match=r"an \(N,\) array"):
        robot.ik(T, arm_angle=np.zeros((2, 2)))
    with pytest.raises(DHKinError, match="3 values for 2 poses"):
        robot.ik(np.stack([T, T]), arm_angle=[0.1, 0.2, 0.3])
    with pytest.raises(DHKinError, match="method 'auto' or 'analytic'"):
        robot.ik(T, arm_angle=0.1, method="numeric")
    with pytest.raises(dhkin.InvalidPoseError):
        robot.ik(np.ones((4, 4)), arm_angle=0.1)
    with pytest.raises(DHKinError, match="`arm_angle` must be a number"):
        robot.ik(T, arm_angle=True)
    with pytest.raises(DHKinError, match=r"shape \(\.\.\., 7\)"):
        srs.arm_angle(robot, np.zeros(6))


def _dense_feasibility(robot: Robot, T: np.ndarray, psi: np.ndarray,
                       names: tuple[tuple[str, ...], ...]) -> np.ndarray:
    """(8, K): each branch within limits at each ψ, from robot.ik at every sample."""
    result = robot.ik(T, arm_angle=psi, limits=False)
    inside = np.zeros((8, psi.size), dtype=bool)
    for k in range(psi.size):  # reading labels of a result, not solving
        for label, ok in zip(result.branches[k], result.within_limits[k][result.valid[k]]):
            inside[names.index(tuple(label)), k] = ok
    return inside


@pytest.mark.parametrize("name", sorted(ARMS))
def test_intervals_agree_with_a_dense_sample(name: str) -> None:
    """The exact intervals match the limits test of solutions at 4001 arm angles."""
    robot = ARMS[name]
    rng = np.random.default_rng(7)
    psi = np.linspace(-np.pi, np.pi, 4001)
    for q in _random_q(robot, rng, 3):
        T = robot.fk(q)
        intervals = srs.arm_angle_intervals(robot, T)
        dense = _dense_feasibility(robot, T, psi, intervals.branches)
        near_edge = np.min(np.abs(psi[:, None] - intervals.crossings[None, :]), axis=1,
                           initial=np.inf) < 1e-7
        assert np.array_equal(intervals.feasible(psi)[:, ~near_edge], dense[:, ~near_edge])
        # the configuration q itself lies in an interval of its branch
        assert intervals.feasible(srs.arm_angle(robot, q)).any()


def test_interval_ends_are_where_a_joint_meets_its_limit() -> None:
    """Every end of an interval (other than ±π) puts some joint of the branch on a limit."""
    robot = dhkin.models.iiwa14()
    rng = np.random.default_rng(11)
    lower, upper = robot.qlim
    checked = 0
    for q in _random_q(robot, rng, 3):
        T = robot.fk(q)
        intervals = srs.arm_angle_intervals(robot, T)
        for b, spans in enumerate(intervals.intervals):
            for end in spans.ravel():
                if abs(abs(end) - np.pi) < 1e-12:
                    continue
                at = robot.ik(T, arm_angle=end, limits=False)
                row = [k for k, label in enumerate(at.branches)
                       if tuple(label) == intervals.branches[b]]
                assert len(row) == 1
                qb = at.q[row[0]]
                gap = np.minimum(np.abs(qb - lower), np.abs(qb - upper))
                assert np.min(gap) < 1e-9
                checked += 1
    assert checked > 0


def test_intervals_of_an_unreachable_pose_are_empty() -> None:
    """No interval, and the reason names the distance."""
    intervals = srs.arm_angle_intervals(dhkin.models.iiwa14(), translation([3.0, 0.0, 0.0]))
    assert all(len(spans) == 0 for spans in intervals.intervals)
    assert "the elbow reaches" in intervals.reason
    assert str(intervals).startswith("no arm angle")


@pytest.mark.parametrize("name", ["iiwa14", "iiwa-moved", "elbow-offset"])
def test_compiled_path_agrees_with_numpy(name: str) -> None:
    """The numba kernel (dhkin.ik.srs.compiled) returns what the NumPy path does: the same
    solutions, order, labels, limit flags, for poses with and without q_near and limits;
    the poses it flags (stretched, unreachable) are the NumPy path's answers."""
    robot = ARMS[name]
    geometry = srs.detect(robot)
    if geometry.compiled is None:
        pytest.skip("numba is not installed (or DHKIN_NUMBA=0)")
    rng = np.random.default_rng(23)
    q = _random_q(robot, rng, 300)
    T = robot.fk(q)
    T[:3] = robot.fk(np.zeros((3, 7)))                       # stretched: singular
    T[3, :3, 3] += 5.0                                        # out of reach
    psi = rng.uniform(-np.pi, np.pi, 300)
    for near in (None, q):
        for limits in (True, False):
            q_near = None if near is None else np.broadcast_to(near, (300, 7))
            fast = srs._compiled(robot, geometry, geometry.compiled, T, psi, q_near, limits)
            slow = srs._numpy(robot, geometry, T, psi, q_near, limits)
            assert np.array_equal(fast.valid, slow.valid)
            assert_allclose(fast.q[fast.valid], slow.q[slow.valid], atol=1e-11)
            assert np.array_equal(fast.codes[fast.valid], slow.codes[slow.valid])
            assert np.array_equal(fast.within_limits, slow.within_limits)
            assert np.array_equal(fast.singular, slow.singular)
            if not limits:  # (within the limits some have no solution, hence no flag)
                assert fast.singular[:3].all()
            assert fast.reason[3] == slow.reason[3] != ""


def test_nearly_stretched_poses_are_solved_and_explained_by_the_kernel() -> None:
    """A nearly stretched elbow (subproblem 3's margin below NEAR_SINGULAR, q4 ~ 3e-4) is
    solved by the kernel, not handed to NumPy, and reads as the NumPy path does: the same
    solutions, labels, singular flag and reason."""
    robot = ARMS["iiwa14"]
    geometry = srs.detect(robot)
    if geometry.compiled is None:
        pytest.skip("numba is not installed (or DHKIN_NUMBA=0)")
    rng = np.random.default_rng(41)
    q = rng.uniform(-1.0, 1.0, (40, 7))
    q[:, 3] = 3e-4 * np.where(rng.uniform(size=40) < 0.5, -1.0, 1.0)
    q[20:, 3] = rng.uniform(0.5, 1.5, 20)                    # and clear poses between them
    T = robot.fk(q)
    psi = srs.arm_angle(robot, q)
    found = srs._fast().run(geometry.compiled, robot.packed_chain, T, psi, None, False)
    delicate, stretched = found[5], found[6]
    assert stretched[:20].all()
    assert not delicate[:20].any()
    assert not stretched[20:].any()
    fast = srs._compiled(robot, geometry, geometry.compiled, T, psi, None, False)
    slow = srs._numpy(robot, geometry, T, psi, None, False)
    assert fast is not None
    assert np.array_equal(fast.valid, slow.valid)
    assert_allclose(fast.q[fast.valid], slow.q[slow.valid], atol=1e-11)
    assert np.array_equal(fast.codes[fast.valid], slow.codes[slow.valid])
    assert np.array_equal(fast.singular, slow.singular)
    assert fast.singular[:20].all()
    assert list(fast.reason) == list(slow.reason)
    batch = robot.ik(T, arm_angle=psi, limits=False)
    assert batch.singular[:20].all()
    assert "stretched" in batch.reason[0]
    assert np.all(_pose_gap(robot, batch.q[batch.valid], T[np.nonzero(batch.valid)[0]])
                  < POSE_TOL)


def test_batch_as_given_is_checked_by_the_kernel_and_projected_where_rounded() -> None:
    """A float64 batch goes to the kernel unchecked; a rounded batch is projected (and
    reports its defect), a NaN or a far translation is refused with the pose named, as
    for a batch checked in NumPy first."""
    robot = ARMS["iiwa14"]
    rng = np.random.default_rng(43)
    q = _random_q(robot, rng, 300)
    T = robot.fk(q)
    psi = srs.arm_angle(robot, q)
    exact = robot.ik(T, arm_angle=psi, limits=False)
    assert exact.pose_defect is None or not np.any(exact.pose_defect)
    rounded = np.round(T, 6)
    projected = robot.ik(rounded, arm_angle=psi, limits=False)
    assert np.all(projected.pose_defect > 0)
    nearest, defect = rigid_pose(rounded)
    assert_allclose(projected.pose_defect, defect)
    again = robot.ik(nearest, arm_angle=psi, limits=False)  # exact now: the kernel's first pass
    assert np.array_equal(projected.valid, again.valid)
    assert np.array_equal(projected.q[projected.valid], again.q[again.valid])
    assert np.array_equal(projected.singular, again.singular)
    bad = T.copy()
    bad[150, 0, 0] = np.nan
    with pytest.raises(dhkin.InvalidPoseError):
        robot.ik(bad, arm_angle=psi)
    far = T.copy()
    far[150, 1, 3] = 1e7
    with pytest.raises(dhkin.InvalidPoseError, match=r"at index \(150,\)"):
        robot.ik(far, arm_angle=psi)


def test_rounded_pose_is_projected_and_reports_its_defect() -> None:
    """A pose printed to 6 decimals is accepted (pose_tol), solved for the nearest rotation,
    and says how far off it was; one pose takes the compiled path, and the result is the
    same as that of a batch of one."""
    robot = dhkin.models.iiwa14()
    q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1])
    T = np.round(robot.fk(q), 6)
    one = robot.ik(T, arm_angle=0.4, q_near=q)
    assert one.pose_defect > 0
    batch = robot.ik(T[None], arm_angle=0.4, q_near=q)
    assert_allclose(batch.q[0][batch.valid[0]], one.q, atol=1e-13)
    assert [tuple(b) for b in batch.branches[0]] == [tuple(b) for b in one.branches]
    assert np.max(np.abs(robot.fk(one.q)[:, :3, 3] - T[:3, 3])) < 1e-6


def test_wrist_above_the_shoulder_is_flagged_and_still_solved() -> None:
    """With the wrist centre on axis 1 the reference plane is undefined (Shimizu's
    algorithmic singularity): the pose is flagged, ψ is measured from axis 2 at q = 0, and
    every solution still reaches the pose and has the asked arm angle."""
    robot = dhkin.models.iiwa14()
    T = translation([0.0, 0.0, 0.36 + 0.7 + 0.126])       # wrist centre 0.7 m above S
    for psi in (-2.0, 0.0, 1.3):
        result = robot.ik(T, arm_angle=psi, limits=False)
        assert len(result) == 8
        assert result.singular
        assert "wrist centre lies on axis 1" in result.reason
        assert np.all(_pose_gap(robot, result.q, T) < POSE_TOL)
        assert_allclose(np.sin(srs.arm_angle(robot, result.q) - psi), 0.0, atol=1e-9)


def _fields(result: dhkin.IKResult) -> tuple:
    return (result.q.tolist(), result.branches, result.error.tolist(),
            result.within_limits.tolist(), result.singular, result.reason, result.method,
            result.pose_defect, result.revolute)


@pytest.mark.parametrize("name", ["iiwa14", "iiwa-moved", "iiwa-mdh"])
def test_one_pose_call_is_the_general_path_field_for_field(name: str) -> None:
    """robot.ik(T, arm_angle=psi) of one pose (the compiled one-pose call, solve_one, once
    the robot's kernel runs) gives what the general path gives a batch of one: q, labels,
    errors, limit flags, for poses with and without q_near and limits, in both
    conventions, with base and tool; the poses it hands on (stretched, out of reach, a
    q_near outside the limits' order) are answered by the general path, with reasons."""
    robot = ARMS[name]
    geometry = srs.detect(robot)
    if geometry.compiled is None or srs._fast().kernel() is None:
        pytest.skip("numba is not installed (or DHKIN_NUMBA=0)")
    rng = np.random.default_rng(31)
    q = _random_q(robot, rng, 40)
    T = robot.fk(q)
    T[0] = robot.fk(np.zeros(7))                              # stretched: singular
    T[1, :3, 3] += 5.0                                        # out of reach
    psi = srs.arm_angle(robot, q)
    psi[2:20] = rng.uniform(-np.pi, np.pi, 18)
    robot.ik(T[5], arm_angle=float(psi[5]))
    robot.ik(T[5], arm_angle=float(psi[5]))                   # the kernel runs now
    assert srs.solve_one(robot, T[5], float(psi[5])) is not None
    assert srs.solve_one(robot, T[0], 0.3) is None            # singular: the general path
    fast_count = 0
    for k in range(len(T)):
        for near in (None, q[(k + 7) % len(q)]):
            for limits in (True, False):
                one = robot.ik(T[k], arm_angle=float(psi[k]), q_near=near, limits=limits)
                general = srs._solve_rigid(robot, geometry, T[k], float(psi[k]), near, limits)
                object.__setattr__(general, "revolute", robot._revolute)
                assert _fields(one) == _fields(general)
                assert not one.q.flags.writeable
                assert not one.within_limits.flags.writeable
                fast_count += srs.solve_one(robot, T[k], float(psi[k]), near, limits) is not None
    assert fast_count > 100  # most of them took the compiled call
    assert robot.ik(T[0], arm_angle=0.3).singular
    assert "the elbow reaches" in robot.ik(T[1], arm_angle=0.3).reason
    with pytest.raises(DHKinError, match="`arm_angle` must be finite"):
        robot.ik(T[5], arm_angle=float("inf"))
    bad = T[5].copy()
    bad[0, 3] = np.nan
    with pytest.raises(dhkin.InvalidPoseError):
        robot.ik(bad, arm_angle=0.3)
    with pytest.raises(DHKinError, match="q_near"):
        robot.ik(T[5], arm_angle=0.3, q_near=np.full(7, np.nan))
