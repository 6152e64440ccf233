"""Every IK solution of the general 6-joint chain (issue 8): dhkin.ik.general6r.

Expected values come from forward kinematics (the generating q, the pose each
solution must reproduce), from an independent multi-start Newton search, and
from the closed forms of structured arms — never from the solver itself.
"""

from __future__ import annotations

import numpy as np
import pytest

from dhkin import Robot, models
from dhkin.errors import DHKinError, InvalidPoseError, UnitWarning
from dhkin.ik import general6r
from dhkin.ik.result import IKBatchResult, IKResult

POSE_TOL = 1e-10
"""Largest pose error [m + rad] a solution may have (issue 8)."""
FOUND_TOL = 1e-7
"""Largest joint distance [rad or m] at which the generating q counts as found."""


def random_arm(rng: np.random.Generator, joints: str = "RRRRRR",
               convention: str = "standard", **frames: object) -> Robot:
    """A random 6-joint arm: a, d uniform in (−1, 1) m, α and offsets uniform angles."""
    rows = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-np.pi, np.pi, 6),
                            rng.uniform(-1, 1, 6), rng.uniform(-np.pi, np.pi, 6)])
    return Robot.from_table(rows, joints=joints, convention=convention, **frames)  # type: ignore[arg-type]


def random_q(rng: np.random.Generator, robot: Robot, size: int) -> np.ndarray:
    """Joint values: angles uniform in (−π, π), slides uniform in (−0.5, 0.5) m."""
    q = rng.uniform(-np.pi, np.pi, (size, 6))
    slides = np.array([kind == "P" for kind in robot.kinds])
    q[:, slides] = rng.uniform(-0.5, 0.5, (size, int(slides.sum())))
    return q


def joint_gap(robot: Robot, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Largest per-joint difference, revolute joints modulo 2π, over the last axis."""
    revolute = np.array([kind == "R" for kind in robot.kinds])
    difference = q - q_ref
    difference = np.where(revolute, np.angle(np.exp(1j * difference)), difference)
    return np.max(np.abs(difference), axis=-1)


def pose_error(robot: Robot, q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Position error [m] plus rotation angle [rad] between fk(q) and T."""
    pose = robot.fk(q)
    position = np.linalg.norm(pose[..., :3, 3] - T[..., :3, 3], axis=-1)
    R = np.swapaxes(pose[..., :3, :3], -1, -2) @ T[..., :3, :3]
    cosine = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    sine = np.linalg.norm(R - np.swapaxes(R, -1, -2), axis=(-2, -1)) / (2 * np.sqrt(2))
    return position + np.arctan2(sine, cosine)


def check_batch(robot: Robot, q: np.ndarray) -> IKBatchResult:
    """Solve fk(q) for every row of q; assert each q is found and each solution exact."""
    T = robot.fk(q)
    result = general6r.solve(robot, T, limits=False)
    assert isinstance(result, IKBatchResult)
    gaps = np.where(result.valid, joint_gap(robot, result.q, q[:, None, :]), np.inf)
    assert np.all(gaps.min(axis=1) < FOUND_TOL), gaps.min(axis=1).max()
    solutions = result.q[result.valid]
    targets = np.repeat(T, result.count, axis=0)
    assert np.all(pose_error(robot, solutions, targets) < POSE_TOL)
    return result


def multistart(robot: Robot, T: np.ndarray, rng: np.random.Generator,
               starts: int = 1500) -> np.ndarray:
    """Distinct solutions of fk(q) = T by damped Newton from random starts (independent check)."""
    x = random_q(rng, robot, starts)
    target = np.broadcast_to(T, (starts, 4, 4))
    for iteration in range(60):
        pose = robot.fk(x)
        R_err = target[:, :3, :3] @ np.swapaxes(pose[:, :3, :3], -1, -2)
        e = np.concatenate([target[:, :3, 3] - pose[:, :3, 3], 0.5 * np.stack(
            [R_err[:, 2, 1] - R_err[:, 1, 2], R_err[:, 0, 2] - R_err[:, 2, 0],
             R_err[:, 1, 0] - R_err[:, 0, 1]], axis=-1)], axis=-1)
        J = robot.jacobian(x)
        damping = 1e-9 + 0.1 * np.exp(-iteration / 5)
        step = np.swapaxes(J, -1, -2) @ np.linalg.solve(
            J @ np.swapaxes(J, -1, -2) + damping * np.eye(6), e[..., None])
        x = x + step[..., 0]
    x = x[pose_error(robot, x, target) < POSE_TOL]
    distinct: list[np.ndarray] = []
    for candidate in x:
        if all(joint_gap(robot, candidate, other) > 1e-6 for other in distinct):
            distinct.append(candidate)
    return np.array(distinct).reshape(-1, 6)


# ------------------------------------------------------------------ random arms


def test_random_6r_arms_find_the_generating_q_and_reproduce_the_pose() -> None:
    """Random a, α, d and random q: q is among the solutions, each reproduces T to 1e-10."""
    rng = np.random.default_rng(8)
    for _ in range(6):
        robot = random_arm(rng)
        result = check_batch(robot, random_q(rng, robot, 40))
        assert np.all(result.count % 2 == 0)  # complex roots come in pairs (bound: 16)
        assert np.all(result.count <= 16)


def test_arm_in_millimetres() -> None:
    """The same random arm in mm: the tolerances scale, every q is found, poses reproduce."""
    rng = np.random.default_rng(1000)
    metres = random_arm(rng)
    rows = np.asarray(metres.table) * np.array([1000.0, 1.0, 1000.0, 1.0])
    with pytest.warns(UnitWarning, match="millimetres"):  # issue 14: from_table says so
        millimetres = Robot.from_table(rows)
    q = random_q(rng, metres, 20)
    T = millimetres.fk(q)
    result = general6r.solve(millimetres, T, limits=False)
    reference = general6r.solve(metres, metres.fk(q), limits=False)
    assert isinstance(result, IKBatchResult)
    assert isinstance(reference, IKBatchResult)
    np.testing.assert_array_equal(result.count, reference.count)
    gaps = np.where(result.valid, joint_gap(metres, result.q, q[:, None, :]), np.inf)
    assert np.all(gaps.min(axis=1) < FOUND_TOL)
    errors = pose_error(millimetres, result.q[result.valid], np.repeat(T, result.count, axis=0))
    assert np.all(errors < POSE_TOL * 1000)


def test_solution_count_agrees_with_multistart_newton() -> None:
    """No solution is missed: an independent multi-start search finds none that the solver lacks."""
    rng = np.random.default_rng(81)
    for _ in range(3):
        robot = random_arm(rng)
        q = random_q(rng, robot, 1)[0]
        T = robot.fk(q)
        result = general6r.solve(robot, T, limits=False)
        assert isinstance(result, IKResult)
        found = multistart(robot, T, rng)
        assert len(found) <= len(result)
        for solution in found:
            assert joint_gap(robot, result.q, solution).min() < 1e-6


def test_manseur_doty_sixteen_real_solutions() -> None:
    """Manseur and Doty's arm and pose with 16 real solutions: all 16 found, distinct, exact.

    R. Manseur and K. L. Doty, "A robot manipulator with 16 real inverse kinematic
    solution sets", Int. J. Robotics Research 8(5), 75–79, 1989. Standard DH rows
    (a [m], α [rad], d [m]), all offsets θ = 0::

        (0.3, π/2, 0), (1, 1, 0), (0, π/2, 0.2), (1.5, 1, 0), (0, π/2, 0), (0, 1, 0)

    with the published pose (rotation and position [m], four decimals)::

        [[-0.4655, -0.4822,  0.7421, -0.5377],
         [-0.6987,  0.7150,  0.0263, -1.1561],
         [-0.5433, -0.5063, -0.6697,  0.1895]]

    and one of its published solution sets, q = (0°, 107.458°, 112.460°, −7.662°, 0°, 0°).
    Values as transcribed from the paper in the test case ``test_manseur_doty_16.cpp`` of
    github.com/haijunsu-osu/IK_6R_RR_1993 (phase4/tests). The transcription is checked
    here: the forward kinematics of the published q reproduce the published pose to its
    rounding (5e-5). The exact pose fk(q) is solved (the rounded matrix is not exactly a
    rotation); 16 is the degree of the general 6R's characteristic polynomial (Raghavan
    and Roth 1993), so 16 distinct exact solutions are all of them.
    """
    rows = [(0.3, np.pi / 2, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0), (0.0, np.pi / 2, 0.2, 0.0),
            (1.5, 1.0, 0.0, 0.0), (0.0, np.pi / 2, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0)]
    robot = Robot.from_table(rows)
    published = np.array([[-0.4655, -0.4822, 0.7421, -0.5377],
                          [-0.6987, 0.7150, 0.0263, -1.1561],
                          [-0.5433, -0.5063, -0.6697, 0.1895]])
    q = np.radians([0.0, 107.458, 112.460, -7.662, 0.0, 0.0])
    T = robot.fk(q)
    assert np.abs(T[:3] - published).max() < 5e-5
    result = general6r.solve(robot, T, limits=False)
    assert isinstance(result, IKResult)
    assert len(result) == 16
    assert np.all(pose_error(robot, result.q, np.broadcast_to(T, (16, 4, 4))) < POSE_TOL)
    gaps = joint_gap(robot, result.q[:, None, :], result.q[None, :, :]) + np.eye(16)
    assert gaps.min() > 1e-3
    assert joint_gap(robot, result.q, q).min() < FOUND_TOL
    assert not result.singular


def test_sixteen_real_solutions() -> None:
    """A second arm and pose with 16 real solutions: all 16 found, distinct and exact.

    This example was found by a search over random arms and poses (not from the
    literature; see the Manseur–Doty test above for the published one).
    """
    robot, q = SIXTEEN
    T = robot.fk(q)
    result = general6r.solve(robot, T, limits=False)
    assert len(result) == 16
    assert np.all(pose_error(robot, result.q, np.broadcast_to(T, (16, 4, 4))) < POSE_TOL)
    gaps = joint_gap(robot, result.q[:, None, :], result.q[None, :, :]) + np.eye(16)
    assert gaps.min() > 1e-3
    assert joint_gap(robot, result.q, q).min() < FOUND_TOL


# ------------------------------------------------------------------ structured arms


@pytest.mark.parametrize("name", ["puma560", "ur5", "irb140"])
def test_special_arms_match_their_closed_form(name: str) -> None:
    """PUMA 560, UR5, IRB 140: the same solutions as the closed form (up to 8), to 1e-9."""
    robot = models.get(name).replace(joints=tuple(
        joint.__class__(**{**{f: getattr(joint, f) for f in joint.__slots__}, "qlim": None})
        for joint in models.get(name).joints))
    rng = np.random.default_rng(140)
    q = random_q(rng, robot, 20)
    T = robot.fk(q)
    general = general6r.solve(robot, T, limits=False)
    closed = robot.ik(T, limits=False)
    assert isinstance(general, IKBatchResult)
    assert isinstance(closed, IKBatchResult)
    assert closed.method.startswith("closed-form")
    assert closed.method != general6r.METHOD
    np.testing.assert_array_equal(general.count, closed.count)
    for k in range(len(T)):
        mine, theirs = general[k].q, closed[k].q
        gaps = joint_gap(robot, mine[:, None, :], theirs[None, :, :])
        assert np.all(gaps.min(axis=1) < 1e-9)
    check_batch(robot, q)


def test_tool_axis_parallel_to_the_first_axis() -> None:
    """PUMA 560 pointing straight down or up (axis 6 ∥ axis 1: the loop's common normal
    is not unique): the 8 closed-form solutions."""
    robot = models.puma560()
    robot = robot.replace(joints=tuple(
        joint.__class__(**{**{f: getattr(joint, f) for f in joint.__slots__}, "qlim": None})
        for joint in robot.joints))
    for R in (np.diag([1.0, -1.0, -1.0]), np.eye(3)):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, (0.4, 0.2, 0.3)
        general = general6r.solve(robot, T, limits=False)
        closed = robot.ik(T, limits=False)
        assert isinstance(general, IKResult)
        assert isinstance(closed, IKResult)
        assert len(general) == len(closed) == 8
        gaps = joint_gap(robot, general.q[:, None, :], closed.q[None, :, :])
        assert np.all(gaps.min(axis=1) < 1e-9)


def test_wrist_singularity_continuum_is_one_solution() -> None:
    """PUMA 560 with s5 = 0: the continuum (θ4 + θ6 fixed) counts once, as in the closed form;
    every isolated closed-form solution is found and the result is flagged singular."""
    robot = models.puma560()
    robot = robot.replace(joints=tuple(
        joint.__class__(**{**{f: getattr(joint, f) for f in joint.__slots__}, "qlim": None})
        for joint in robot.joints))
    q = np.array([0.3, -0.5, 0.4, 0.7, 0.0, 0.2])
    T = robot.fk(q)
    general = general6r.solve(robot, T, limits=False)
    closed = robot.ik(T, limits=False)
    assert isinstance(general, IKResult)
    assert isinstance(closed, IKResult)
    assert general.singular
    assert len(general) == len(closed)
    on_continuum = np.abs(general.q[:, 4]) < 1e-9
    assert np.count_nonzero(on_continuum) == 1
    member = general.q[on_continuum][0]
    assert joint_gap(robot, member[3] + member[5], q[3] + q[5]) < 1e-9
    isolated = closed.q[np.abs(closed.q[:, 4]) > 1e-9]
    gaps = joint_gap(robot, general.q[None, :, :], isolated[:, None, :])
    assert np.all(gaps.min(axis=1) < 1e-9)


def test_kinova_jaco_solutions_match_multistart() -> None:
    """The Jaco (60° wrist, no closed form): q found, and multi-start finds nothing more."""
    robot = models.jaco()
    robot = robot.replace(joints=tuple(
        joint.__class__(**{**{f: getattr(joint, f) for f in joint.__slots__}, "qlim": None})
        for joint in robot.joints))
    rng = np.random.default_rng(6)
    check_batch(robot, random_q(rng, robot, 30))
    q = random_q(rng, robot, 1)[0]
    T = robot.fk(q)
    result = general6r.solve(robot, T, limits=False)
    found = multistart(robot, T, rng)
    for solution in found:
        assert joint_gap(robot, result.q, solution).min() < 1e-6


def test_robot_ik_dispatches_arms_without_closed_form_here() -> None:
    """robot.ik on the Jaco (no closed form) returns this solver's solutions.

    The limited joints sit off the middle of their ranges: at the middle (q2 = q3 = π)
    the arm is on a singularity, where q is a double root found to about 1e-6 only
    (test_double_root_at_a_singularity covers that case).
    """
    robot = models.jaco()
    rng = np.random.default_rng(7)
    low, high = robot.qlim
    finite = np.isfinite(low)
    q = rng.uniform(-np.pi, np.pi, 6)
    q[finite] = low[finite] + (high[finite] - low[finite]) * rng.uniform(0.3, 0.7, finite.sum())
    assert np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] > 1e-3  # not singular
    result = robot.ik(robot.fk(q))
    assert isinstance(result, IKResult)
    assert result.method == general6r.METHOD
    assert not result.singular
    assert joint_gap(robot, result.q, q).min() < FOUND_TOL


# ------------------------------------------------------------------ conventions, joints, frames


def test_modified_dh_with_base_and_tool() -> None:
    """A modified-DH arm with base and tool transforms: q found, poses reproduced."""
    rng = np.random.default_rng(3)
    base = models.get("puma560").fk(rng.uniform(-1, 1, 6))
    tool = models.get("ur5").fk(rng.uniform(-1, 1, 6))
    for _ in range(3):
        robot = random_arm(rng, convention="modified", base=base, tool=tool)
        check_batch(robot, random_q(rng, robot, 20))


@pytest.mark.parametrize("joints", ["RRPRRR", "PRRRRR", "RRRRRP", "RPRRPR", "PPPRRR"])
def test_prismatic_joints(joints: str) -> None:
    """Chains with prismatic joints (anywhere, up to three): q found, poses reproduced.

    RPRRPR and PPPRRR make every elimination's pencil singular: the rank completion runs.
    """
    rng = np.random.default_rng(len(joints) + joints.index("P"))
    for _ in range(2):
        robot = random_arm(rng, joints=joints)
        check_batch(robot, random_q(rng, robot, 15))


def test_root_at_the_first_mobius_infinity() -> None:
    """A solution whose hidden joint sits where the first Möbius rotation puts x = ∞.

    There the leading coefficient is singular (an infinite eigenvalue); another
    rotation is chosen and the solution is still found.
    """
    from dhkin.ik.general6r import reference as _raghavan_roth

    rng = np.random.default_rng(13)
    robot = random_arm(rng)
    shift, _ = general6r._plan(robot)[1][0]
    hidden = (shift + 2) % 6
    q = random_q(rng, robot, 5)
    q[:, hidden] = np.pi + 2 * _raghavan_roth.MOBIUS_ANGLES[0] - 2 * np.pi
    check_batch(robot, q)


def test_double_root_at_a_singularity() -> None:
    """A pose on the singular set (det J = 0: two solutions merge) still yields its q."""
    rng = np.random.default_rng(11)
    robot = random_arm(rng)
    q0, direction = random_q(rng, robot, 1)[0], rng.normal(size=6)

    def det(t: float) -> float:
        return float(np.linalg.det(robot.jacobian(q0 + t * direction)))

    grid = np.linspace(0.0, 6.0, 241)
    values = np.linalg.det(robot.jacobian(q0 + grid[:, None] * direction))
    k = int(np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0][0])
    low, high = grid[k], grid[k + 1]
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if np.sign(det(middle)) == np.sign(det(low)) else (low, middle)
    q = q0 + low * direction
    T = robot.fk(q)
    result = general6r.solve(robot, T, limits=False)
    assert isinstance(result, IKResult)
    assert joint_gap(robot, result.q, q).min() < 1e-5
    assert np.all(pose_error(robot, result.q, np.broadcast_to(T, (len(result), 4, 4))) < POSE_TOL)


# ------------------------------------------------------------------ results, limits, shapes


def test_single_pose_and_batch_agree() -> None:
    """(4, 4) gives an IKResult, (1, 4, 4) and (N, 4, 4) an IKBatchResult with the same rows."""
    rng = np.random.default_rng(4)
    robot = random_arm(rng)
    T = robot.fk(random_q(rng, robot, 3))
    batch = general6r.solve(robot, T)
    assert isinstance(batch, IKBatchResult)
    assert batch.q.shape[0] == 3
    assert batch.q.shape[2] == 6
    one = general6r.solve(robot, T[:1])
    assert isinstance(one, IKBatchResult)
    assert len(one) == 1
    for k in range(3):
        single = general6r.solve(robot, T[k])
        assert isinstance(single, IKResult)
        assert single.method == general6r.METHOD
        np.testing.assert_allclose(single.q, batch[k].q, atol=1e-9)
        assert len(single.branches) == len(single)
        assert single.branches[0] == (f"root 1 of {len(single)}",)


def test_q_near_orders_solutions_by_distance() -> None:
    """With q_near the nearest solution comes first and distances never decrease."""
    rng = np.random.default_rng(5)
    robot = random_arm(rng)
    q = random_q(rng, robot, 1)[0]
    result = general6r.solve(robot, robot.fk(q), q_near=q + 1e-3)
    assert isinstance(result, IKResult)
    distance = np.linalg.norm(result.q - (q + 1e-3), axis=1)
    assert np.all(np.diff(distance) >= 0)
    assert joint_gap(robot, result.q[0], q) < FOUND_TOL


def test_limits_wrap_and_drop() -> None:
    """Revolute values are shifted by 2π into the limits; solutions outside are dropped."""
    rng = np.random.default_rng(9)
    rows = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-np.pi, np.pi, 6),
                            rng.uniform(-1, 1, 6), np.zeros(6)])
    q = np.array([2.5, -0.5, 0.5, 1.0, -1.0, 0.3])
    free = Robot.from_table(rows)
    every = general6r.solve(free, free.fk(q), limits=False)
    assert isinstance(every, IKResult)
    limited = Robot.from_table(rows, qlim=[(0.0, 2 * np.pi)] + [None] * 5)
    kept = general6r.solve(limited, limited.fk(q))
    assert isinstance(kept, IKResult)
    assert len(kept) == len(every)  # every θ1 can be shifted into [0, 2π]
    assert np.all((kept.q[:, 0] >= 0) & (kept.q[:, 0] <= 2 * np.pi))
    assert np.all(np.abs(every.q) <= np.pi + 1e-12)
    narrow = Robot.from_table(rows, qlim=[(2.5 - 1e-6, 2.5 + 1e-6)] + [None] * 5)
    few = general6r.solve(narrow, narrow.fk(q))
    assert isinstance(few, IKResult)
    assert 1 <= len(few) < len(every)
    assert np.all(few.within_limits)
    none = Robot.from_table(rows, qlim=[(2.6, 2.7)] + [None] * 5)
    empty = general6r.solve(none, none.fk(q))
    assert isinstance(empty, IKResult)
    if not np.any(np.abs(every.q[:, 0] - 2.65) < 0.05):
        assert len(empty) == 0
        assert "outside the joint limits" in empty.reason
    outside = general6r.solve(none, none.fk(q), limits=False)
    assert isinstance(outside, IKResult)
    assert len(outside) == len(every)
    assert not np.all(outside.within_limits)


def test_unreachable_pose_is_an_empty_result_with_a_reason() -> None:
    """A pose 100 m away: no solution, and the reason says it is out of reach."""
    rng = np.random.default_rng(10)
    robot = random_arm(rng)
    T = np.eye(4)
    T[:3, 3] = 100.0
    result = general6r.solve(robot, T)
    assert isinstance(result, IKResult)
    assert len(result) == 0
    assert result.q.shape == (0, 6)
    assert "out of reach" in result.reason


def test_applies_and_bad_input() -> None:
    """applies() says which robots are handled; bad robots and poses raise DHKinError."""
    rng = np.random.default_rng(12)
    robot = random_arm(rng)
    assert general6r.applies(robot)
    five = Robot.from_table([(0.1, 0.2, 0.3, 0.0)] * 5)
    assert not general6r.applies(five)
    with pytest.raises(DHKinError, match="six joints"):
        general6r.solve(five, np.eye(4))
    with pytest.raises(InvalidPoseError):
        general6r.solve(robot, np.full((4, 4), np.nan))
    with pytest.raises(DHKinError, match="q_near"):
        general6r.solve(robot, np.eye(4), q_near=np.zeros(5))


# ------------------------------------------------------------------ the 16-solution example

SIXTEEN = (
    Robot.from_table([
        (0.27528677311386796, 1.9898565806705393, 0.0909848190033021, 0.0),
        (0.9005565890510151, 0.3719547077758718, 0.6320637312513109, 0.0),
        (0.7091905727163702, 2.560133149229525, -0.827169330745928, 0.0),
        (-0.4409084714162384, 2.0988749867606025, -0.4347204685343818, 0.0),
        (0.05706574253997546, 1.332800372903672, -0.9019622439669135, 0.0),
        (0.8225938405805866, 0.5765723977858108, 0.4753174214578578, 0.0),
    ]),
    np.array([0.279781274264637, 1.2499805353021989, 2.363920780161747,
              1.799653854385057, 2.433766061740225, -1.6916216798679595]),
)
"""A 6R arm (a, α, d) [m, rad, m] and a configuration whose pose has 16 real solutions."""


def test_jaco_on_a_singular_continuum_is_flagged():
    """Issue 19 (found by a newcomer): q2 = q3 = 3.14 puts the Jaco on a continuum; its
    returned members have Jacobians singular only to ~1e-7 (polished onto the curve)."""
    robot = models.get("jaco")
    q = np.array([0.0, 3.14, 3.14, 0.0, 0.0, 0.0])
    assert np.linalg.matrix_rank(robot.jacobian(q)) == 5
    result = robot.ik(robot.fk(q))
    assert len(result) >= 1
    assert result.singular
    assert "singularity" in result.reason
