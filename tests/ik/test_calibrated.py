"""Calibrated (near-structured) arms (issue 14, point 2): dhkin.ik.calibrated.

Expected values come from forward kinematics (the generating q, the pose each solution
must reproduce) and from the general 6R (every solution, found independently of any
closed form), never from the solver under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from dhkin import Robot, models
from dhkin.errors import DHKinError
from dhkin.ik import calibrated, general6r
from dhkin.ik.calibrated.reference import (
    DESCENT_DAMPING,
    DESCENT_STEPS,
    MARGIN_FACTOR,
    MARGIN_RADIUS,
)
from dhkin.ik.polish import newton_polish, pose_distance
from dhkin.ik.result import IKBatchResult, IKResult

POSE_TOL = 1e-10
"""Largest pose error [m + rad] of a solution (per metre of size; these arms are < 2 m)."""
SAME_TOL = 1e-6
"""Joint distance [rad] at which two solutions are the same."""

KR16 = [(0.26, -np.pi / 2, 0.675, 0.0), (0.68, 0.0, 0.0, 0.0), (0.035, np.pi / 2, 0.0, 0.0),
        (0.0, -np.pi / 2, -0.67, 0.0), (0.0, np.pi / 2, 0.0, 0.0), (0.0, np.pi, -0.158, 0.0)]
"""KUKA KR 16 (DH as dhkin.models.kr5, with the KR 16-2 lengths)."""


def arm(name: str) -> Robot:
    """A structured arm without joint limits (so every solution counts)."""
    if name == "kr16":
        return Robot.from_table(KR16, name="kr16")
    robot = models.get(name)
    return robot.replace(joints=tuple(
        type(joint)(**{**{f: getattr(joint, f) for f in joint.__slots__}, "qlim": None})
        for joint in robot.joints))


def perturb(robot: Robot, rng: np.random.Generator, length: float, angle: float) -> Robot:
    """Every a, α, d, θ moved by a uniform amount up to ``length`` [m] / ``angle`` [rad]."""
    joints = []
    for joint in robot.joints:
        fields = {f: getattr(joint, f) for f in joint.__slots__}
        fields["a"] += rng.uniform(-length, length)
        fields["alpha"] += rng.uniform(-angle, angle)
        fields["offset"] += rng.uniform(-angle, angle)
        fields["d"] += rng.uniform(-length, length)
        joints.append(type(joint)(**fields))
    return robot.replace(joints=tuple(joints))


def gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Largest joint difference modulo 2π of every row of a (m, 6) to every row of b (k, 6)."""
    return np.abs(np.angle(np.exp(1j * (a[:, None, :] - b[None, :, :])))).max(axis=-1)


def same_sets(a: np.ndarray, b: np.ndarray) -> bool:
    if len(a) != len(b):
        return False
    return len(a) == 0 or bool(gap(a, b).min(axis=1).max() < SAME_TOL
                               and gap(b, a).min(axis=1).max() < SAME_TOL)


def by_general(result: IKBatchResult, k: int) -> bool:
    """Whether pose k was handed to the general 6R (its labels are its roots)."""
    return any(label[0].startswith("root ") for label in result.branches[k])


CASES = [("ur5", 1e-3, 2e-3, 0.3), ("ur10", 5e-4, 1e-3, 0.5), ("puma560", 5e-4, 1e-3, 0.5),
         ("kr16", 2e-3, 1e-2, 0.0), ("irb140", 1e-4, 1e-4, 0.8)]
"""Arm, largest length [m] and angle [rad] perturbation, least fraction carried (the rest
is near a branch boundary within the calibration's margin, which grows with it)."""


@pytest.mark.parametrize(("seed", "case"), enumerate(CASES))
def test_solution_sets_equal_the_general_6r(seed: int, case: tuple[str, float, float, float]
                                            ) -> None:
    """Random calibrations (0.1–2 mm, 0.1–10 mrad): none missed, none extra, q found."""
    name, length, angle, fraction = case
    rng = np.random.default_rng(seed)
    robot = perturb(arm(name), rng, length, angle)
    assert calibrated.nominal(robot) is not None
    q = rng.uniform(-np.pi, np.pi, (60, 6))
    T = robot.fk(q)
    result = robot.ik(T)
    assert isinstance(result, IKBatchResult)
    assert result.method.startswith("closed-form on the nominal arm")
    general = general6r.solve(robot, T)
    assert isinstance(general, IKBatchResult)
    carried = 0
    for k in range(len(T)):
        mine = result[k].q
        assert gap(mine, q[k:k + 1]).min() < SAME_TOL  # the generating q is found
        errors = np.abs(robot.fk(mine) - T[k]).max(axis=(-2, -1))
        assert errors.max() < POSE_TOL
        if not by_general(result, k):
            carried += 1
            assert same_sets(mine, general[k].q), k
    assert carried >= fraction * len(T)  # the closed form did the work where it could


def test_nominal_snaps_only_what_the_structure_needs() -> None:
    """α2, α3 of a UR10 off by 1 mrad: exactly those two come back, by their amounts."""
    robot = arm("ur10")
    joints = list(robot.joints)
    for i, delta in ((1, 1e-3), (2, -2e-3)):
        joints[i] = type(joints[i])(**{**{f: getattr(joints[i], f)
                                          for f in joints[i].__slots__},
                                       "alpha": joints[i].alpha + delta})
    found = calibrated.nominal(robot.replace(joints=tuple(joints)))
    assert found is not None
    nominal, what = found
    assert what == "UR type, snapped: α2 by 1.0e-03 rad, α3 by 2.0e-03 rad"
    np.testing.assert_array_equal(nominal.table, robot.table)
    np.testing.assert_array_equal(nominal.qlim, robot.qlim)


def test_modified_convention_names_craig_indices() -> None:
    """In modified DH row i holds α_{i-1}: the description says so."""
    rows = np.array(arm("puma560").table)
    rows[3, 1] += 3e-3
    robot = Robot.from_table(rows)
    found = calibrated.nominal(robot)
    assert found is not None
    assert found.description.endswith("α4 by 3.0e-03 rad")


def test_no_nominal_for_exact_far_or_short_arms() -> None:
    """Exact structured arms, arms beyond the bounds and 5-joint arms are not calibrated."""
    assert calibrated.nominal(arm("puma560")) is None
    rows = np.array(arm("puma560").table)
    rows[4, 1] += 5 * calibrated.ANGLE_BOUND  # far beyond a calibration: general 6R
    far = Robot.from_table(rows)
    assert calibrated.nominal(far) is None
    assert far.ik(far.fk(np.full(6, 0.3))).method == general6r.METHOD
    assert calibrated.nominal(Robot.from_table(rows[:5])) is None
    with pytest.raises(DHKinError, match="not a calibrated arm"):
        calibrated.solve(far, far.fk(np.zeros(6)))


def test_single_pose_matches_batch_with_labels_and_q_near() -> None:
    rng = np.random.default_rng(2)
    robot = perturb(arm("puma560"), rng, 5e-4, 1e-3)
    q = np.array([0.4, -0.7, 0.9, 0.5, 1.1, -0.6])
    T = robot.fk(q)
    single = robot.ik(T, q_near=q)
    batch = robot.ik(T[None], q_near=q)
    assert isinstance(single, IKResult)
    assert isinstance(batch, IKBatchResult)
    assert single.method == batch.method
    np.testing.assert_allclose(single.q, batch[0].q, atol=1e-12)
    assert joint_distance_first(single.q, q) < SAME_TOL  # q_near first
    assert single.branches[0] == ("left", "elbow-up", "no-flip") or len(single.branches[0]) == 3
    assert single.branches == batch.branches[0]
    assert len(set(single.branches)) == len(single)
    assert np.all(single.error < POSE_TOL)
    assert not single.singular


@pytest.mark.parametrize("limits", [True, False])
def test_one_pose_call_is_the_general_path_field_for_field(limits: bool) -> None:
    """calibrated.solve_one (robot.ik of one pose): the result of calibrated.solve, field
    for field, with and without q_near; the poses it hands back (handed on to the general
    6R, unreachable, not rigid) are None, and robot.ik answers them as before."""
    rng = np.random.default_rng(12)
    robot = perturb(models.puma560(), rng, 5e-4, 1e-3)  # with the PUMA's limits
    q = rng.uniform(-np.pi, np.pi, (30, 6))
    T = robot.fk(q)
    robot.ik(T)  # sets the robot up, as a first call does
    why = calibrated.handed_on(robot, T)
    assert np.any(why == 0)
    setup = calibrated._setup(robot)
    assert setup is not None
    compiled = setup.compiled is not None and calibrated.compiled.runs("solve")
    for k in range(len(T)):
        for near in (None, q[k] + 0.05, list(q[k])):
            one = calibrated.solve_one(robot, T[k], near, limits)
            general = calibrated.solve(robot, T[k], q_near=near, limits=limits)
            assert isinstance(general, IKResult)
            if why[k] or len(general) == 0 or not compiled:  # NumPy only: the general path
                assert one is None
                continue
            assert one is not None
            assert one.method == general.method
            assert one.branches == general.branches
            np.testing.assert_array_equal(one.q, general.q)
            np.testing.assert_array_equal(one.error, general.error)
            np.testing.assert_array_equal(one.within_limits, general.within_limits)
            assert (one.singular, one.reason, one.pose_defect) == (
                general.singular, general.reason, general.pose_defect)
            assert np.all(robot.fk(one.q) - T[k] < POSE_TOL)
    certified = int(np.flatnonzero(why == 0)[0])
    rounded = T[certified].round(6)  # not rigid to RIGID_TOL: the general path projects it
    assert calibrated.solve_one(robot, rounded, None, limits) is None
    assert robot.ik(rounded).pose_defect > 0  # type: ignore[union-attr]
    far = T[certified].copy()
    far[0, 3] = 5.0
    assert calibrated.solve_one(robot, far, None, limits) is None
    assert "unreachable" in robot.ik(far).reason  # type: ignore[union-attr]
    assert calibrated.solve_one(models.puma560(), T[certified], None, limits) is None


def joint_distance_first(solutions: np.ndarray, q: np.ndarray) -> float:
    return float(gap(solutions[:1], q[None])[0, 0])


def test_limits_drop_and_flag() -> None:
    rng = np.random.default_rng(3)
    robot = perturb(models.puma560(), rng, 5e-4, 1e-3)  # with the PUMA's limits
    q = np.array([0.2, -0.5, 0.6, 0.3, 0.8, 0.1])
    free = robot.ik(robot.fk(q), limits=False)
    kept = robot.ik(robot.fk(q))
    assert isinstance(free, IKResult)
    assert isinstance(kept, IKResult)
    assert len(kept) == int(free.within_limits.sum()) < len(free)
    assert np.all(robot.within_limits(kept.q))
    assert gap(kept.q, q[None]).min() < SAME_TOL


def test_unreachable_pose_is_empty_with_a_reason() -> None:
    rng = np.random.default_rng(4)
    robot = perturb(arm("ur10"), rng, 5e-4, 1e-3)
    T = robot.fk(np.zeros(6))
    T[:3, 3] = [5.0, 0.0, 0.0]
    result = robot.ik(T)
    assert isinstance(result, IKResult)
    assert len(result) == 0
    assert "unreachable" in result.reason


def test_stretched_elbow_is_handed_on() -> None:
    """At the elbow's branch boundary the true arm's count differs: general 6R decides."""
    rng = np.random.default_rng(5)
    robot = perturb(arm("puma560"), rng, 5e-4, 1e-3)
    # θ3 where the elbow is stretched: the wrist centre farthest from the shoulder
    q = np.tile([0.3, -0.4, 0.0, 0.2, 0.9, 0.1], (7, 1))
    scan = np.tile(q[0], (3601, 1))
    scan[:, 2] = np.linspace(-np.pi, np.pi, 3601)
    frames = robot.fk_all(scan)
    reach = np.linalg.norm(frames[:, 4, :3, 3] - frames[:, 1, :3, 3], axis=-1)
    stretched = scan[int(np.argmax(reach)), 2]
    q[:, 2] = stretched + np.linspace(-3e-3, 3e-3, 7)
    T = robot.fk(q)
    result = robot.ik(T)
    general = general6r.solve(robot, T)
    assert isinstance(result, IKBatchResult)
    assert isinstance(general, IKBatchResult)
    assert "by the general 6R" in result.method
    for k in range(len(T)):
        assert same_sets(result[k].q, general[k].q)


def test_wrist_near_s5_zero_is_handed_on() -> None:
    rng = np.random.default_rng(6)
    robot = perturb(arm("ur10"), rng, 5e-4, 1e-3)
    q = np.tile([0.3, -1.2, 1.1, -0.4, 0.0, 0.7], (5, 1))
    q[:, 4] = np.linspace(-2e-3, 2e-3, 5)
    T = robot.fk(q)
    result = robot.ik(T)
    general = general6r.solve(robot, T)
    assert isinstance(result, IKBatchResult)
    assert isinstance(general, IKBatchResult)
    assert all(by_general(result, k) for k in range(len(T)))
    for k in range(len(T)):
        assert same_sets(result[k].q, general[k].q)
        assert gap(result[k].q, q[k:k + 1]).min() < SAME_TOL


UR10_SEED_21 = [
    (-0.00023616085799052847, 1.5711420322181155, 0.12746809554048494, 0.00023370883252083185),
    (-0.6129175643683525, 0.000527937407433935, -0.0004977884488955416, -0.0006859598802454465),
    (-0.5729797967427234, -0.0009466766440811008, -0.00015852750571615956, -0.0007503284178955051),
    (-2.519194732406993e-05, 1.5711474852932148, 0.164007546431143, 0.0008132059554640962),
    (9.362448448741554e-05, -1.569866773732932, 0.11546263804568976, 0.00102312023665601),
    (0.0002640306160723394, -0.0009889881069931245, 0.09259129185578246, -0.001664325825870594),
]
"""A UR10 perturbed by σ 0.5 mm / 1 mrad (``benchmarks/ik_calibrated.py``'s ``perturb``,
seed 21): the arm of the one pose in 10,000 that the certificate missed while it measured
a missing branch at its clamped candidate (DESCENT_STEPS)."""


def test_missing_branch_far_from_its_clamp_is_handed_on() -> None:
    """At the UR's wrist clamp (s5 = 0) the clamped candidate of the missing branches
    misses the pose by ~100 local margins, their closest approach by less than one: the
    descent from the clamp finds that, and the pose goes to the general 6R."""
    robot = Robot.from_table(UR10_SEED_21)
    q = np.array([1.101837755889779, 2.9433777457831027, 0.14431045276412124,
                  -0.35381860876123383, -0.002438041277350589, -0.9108144806738232])
    T = robot.fk(q)
    general = general6r.solve(robot, T)
    assert len(general) == 2  # the true arm has two solutions, near s5 = 0
    result = robot.ik(T)
    assert same_sets(result.q, general.q)


def test_perturbation_is_measured_and_bounded_by_the_worst_case() -> None:
    """ε (issue 14): at least the pose difference of the two arms at random q and at
    most the worst-case sum of the snapped constants."""
    rng = np.random.default_rng(7)
    robot = perturb(arm("ur10"), rng, 5e-4, 1e-3)
    setup = calibrated._setup(robot)
    assert setup is not None
    nominal_arm = setup.nominal.robot
    q = rng.uniform(-np.pi, np.pi, (500, 6))
    found = np.abs(robot.fk(q) - nominal_arm.fk(q))[..., :3, 3].max()
    assert found <= setup.margin
    table = np.asarray(robot.table)
    snaps = [(i, c, float(table[i, c] - nominal_arm.table[i, c]))
             for i in range(6) for c in range(4) if table[i, c] != nominal_arm.table[i, c]]
    worst = calibrated._worst_case(robot, table, snaps)
    assert setup.margin <= worst


def test_conditioning_check_agrees_with_the_svd() -> None:
    """σmin(J) ≥ b by Cholesky of JᵀJ − b²I: the same verdict as the SVD, both sides."""
    rng = np.random.default_rng(8)
    J = rng.normal(size=(400, 6, 6))
    J[:100, :, 0] = J[:100, :, 1] * (1.0 + 1e-3 * rng.normal(size=(100, 6)))  # near rank 5
    smallest = np.linalg.svd(J, compute_uv=False)[:, -1]
    bound = float(np.median(smallest))
    expected = smallest >= bound
    np.testing.assert_array_equal(calibrated._well_conditioned(J, bound), expected)
    assert 0 < expected.sum() < len(J)
    assert calibrated._well_conditioned(J[:0], bound).shape == (0,)


def test_duplicate_check_wraps_revolute_joints() -> None:
    """Two rows 2π apart in a revolute joint are one solution; in a prismatic one, not;
    rows that are not valid never count."""
    x = np.zeros((4, 3, 6))
    x[:, 1] = 0.5
    x[0, 2] = x[0, 0]
    x[0, 2, 2] += 2.0 * np.pi       # pose 0: rows 0 and 2 the same modulo 2π
    x[1, 2] = x[1, 0]
    x[1, 2, 5] += 2.0 * np.pi       # pose 1: joint 6 prismatic: different
    x[2, 2] = x[2, 0] + 1e-9        # pose 2: the same, but row 2 is not valid
    x[3, 2] = x[3, 0] + 1e-3        # pose 3: different
    valid = np.ones((4, 3), dtype=bool)
    valid[2, 2] = False
    revolute = np.array([True] * 5 + [False])
    found = calibrated._converged_together(x, valid, revolute)
    np.testing.assert_array_equal(found, [True, False, False, False])


@pytest.mark.parametrize("with_near", [False, True])
@pytest.mark.parametrize("limits", [False, True])
def test_compiled_tidy_equals_the_numpy_one(monkeypatch: pytest.MonkeyPatch, with_near: bool,
                                            limits: bool) -> None:
    """Wrapping into the limits, dropping and ordering: the compiled pass (where numba is
    installed) gives the NumPy pass's solutions, order, errors, flags and codes."""
    rng = np.random.default_rng(9)
    robot = perturb(models.puma560(), rng, 5e-4, 1e-3)  # limits: the ±2π shifts matter
    setup = calibrated._setup(robot)
    assert setup is not None
    x = rng.uniform(-7.0, 7.0, (50, 8, 6))
    error = rng.uniform(0.0, 1e-12, (50, 8))
    valid = rng.random((50, 8)) < 0.7
    codes = rng.integers(0, 8, (50, 8))
    near = rng.uniform(-np.pi, np.pi, (50, 6)) if with_near else None
    first = calibrated._tidy(robot, setup, x, error, valid, codes, near, limits)
    monkeypatch.setitem(calibrated.compiled._raw_state, "checks", None)  # the NumPy pass
    second = calibrated._tidy(robot, setup, x, error, valid, codes, near, limits)
    q, err, inside, keep, code = first
    np.testing.assert_array_equal(keep, second[3])
    np.testing.assert_array_equal(q, second[0])
    np.testing.assert_array_equal(err, second[1])
    np.testing.assert_array_equal(inside, second[2])
    np.testing.assert_array_equal(code[keep], second[4][keep])
    assert keep.sum() > 0
    assert not limits or inside[keep].all()


@pytest.mark.parametrize("with_near", [False, True])
def test_compiled_pass_equals_the_numpy_one(monkeypatch: pytest.MonkeyPatch,
                                            with_near: bool) -> None:
    """The one compiled call (candidates, Newton, certificate, tidy) gives the NumPy
    pass's solutions, labels, hand-offs and reasons, also with limits and q_near."""
    rng = np.random.default_rng(10)
    robot = perturb(models.puma560(), rng, 5e-4, 1e-3)  # with the PUMA's limits
    q = rng.uniform(-np.pi, np.pi, (40, 6))
    T = robot.fk(q)
    near = q + 0.1 if with_near else None
    first = robot.ik(T, q_near=near)
    for key in ("solve", "carry"):
        monkeypatch.setitem(calibrated.compiled._raw_state, key, None)  # the NumPy certificate
    second = robot.ik(T, q_near=near)
    assert isinstance(first, IKBatchResult)
    assert isinstance(second, IKBatchResult)
    assert first.method == second.method
    np.testing.assert_array_equal(first.valid, second.valid)
    np.testing.assert_allclose(first.q[first.valid], second.q[second.valid], atol=1e-12)
    assert [first.branches[k] for k in range(len(T))] == [second.branches[k]
                                                          for k in range(len(T))]
    assert list(first.reason) == list(second.reason)
    assert first.count.sum() > 0


def test_handed_on_says_why_and_matches_the_hand_off() -> None:
    """handed_on: a bit mask of WHY per pose, non-zero exactly for the poses that the
    solver hands to the general 6R; the stretched elbow of test_stretched_elbow_is_handed_on
    is near a missing branch or near-singular."""
    rng = np.random.default_rng(5)
    robot = perturb(arm("puma560"), rng, 5e-4, 1e-3)
    q = rng.uniform(-np.pi, np.pi, (60, 6))
    q[:3] = [0.3, -0.4, 0.0, 0.2, 0.9, 0.1]
    scan = np.tile(q[0], (3601, 1))
    scan[:, 2] = np.linspace(-np.pi, np.pi, 3601)
    frames = robot.fk_all(scan)
    reach = np.linalg.norm(frames[:, 4, :3, 3] - frames[:, 1, :3, 3], axis=-1)
    q[:3, 2] = scan[int(np.argmax(reach)), 2] + np.array([-1e-3, 0.0, 1e-3])
    T = robot.fk(q)
    why = calibrated.handed_on(robot, T)
    assert why.shape == (60,)
    assert np.all((why >= 0) & (why < 1 << len(calibrated.WHY)))
    result = robot.ik(T)
    assert isinstance(result, IKBatchResult)
    np.testing.assert_array_equal(why != 0, [by_general(result, k) for k in range(60)])
    assert np.all(why[:3] & (calibrated.NEAR_MISS | calibrated.ILL))
    assert np.count_nonzero(why == 0) > 30
    assert calibrated.handed_on(robot, T[5]).shape == (1,)
    with pytest.raises(DHKinError, match="not a calibrated arm"):
        calibrated.handed_on(arm("puma560"), T)


def test_near_miss_is_held_to_the_local_margin() -> None:
    """A missing branch hands the pose on where its miss (the smaller of that at its
    clamped candidate and that after DESCENT_STEPS damped steps from it, at the point q_c
    of the two) is within MARGIN_FACTOR × (δ(q_c) + MARGIN_RADIUS ε), δ the two arms'
    pose difference at q_c: the rule recomputed here from forward kinematics; it hands on
    fewer poses than the global ε would, and the poses it keeps equal the general 6R's."""
    rng = np.random.default_rng(12)
    robot = perturb(arm("ur10"), rng, 5e-4, 1e-3)
    setup = calibrated._setup(robot)
    assert setup is not None
    nominal_arm = setup.nominal.robot
    q = rng.uniform(-np.pi, np.pi, (400, 6))
    T = robot.fk(q)
    cand, valid, _, _ = calibrated._raw(setup, T, None)
    pose, slot = np.nonzero(~valid & np.all(np.isfinite(cand), axis=-1))
    gaps = cand[pose, slot]
    clamp = pose_distance(nominal_arm.fk(gaps), T[pose])
    # the miss is the smaller of the clamp's and that after DESCENT_STEPS damped steps
    down, after, _ = newton_polish(nominal_arm, T[pose], gaps, steps=DESCENT_STEPS,
                                   converged=0.0, stall_steps=DESCENT_STEPS, stall_ratio=1.0,
                                   damping=DESCENT_DAMPING, kernel="numpy")
    lower = after < clamp
    miss = np.where(lower, after, clamp)
    at = np.where(lower[:, None], down, gaps)
    delta = pose_distance(robot.fk(at), nominal_arm.fk(at))
    local = np.zeros(len(T), dtype=bool)
    local[pose[miss <= MARGIN_FACTOR * (delta + MARGIN_RADIUS * setup.margin)]] = True
    wide = np.zeros(len(T), dtype=bool)
    wide[pose[miss <= MARGIN_FACTOR * setup.margin]] = True
    why = calibrated.handed_on(robot, T)
    np.testing.assert_array_equal(why & calibrated.NEAR_MISS != 0, local)
    assert local.sum() < wide.sum()
    kept = np.flatnonzero(wide & (why == 0))  # certified by the local margin alone
    assert kept.size > 0
    general = general6r.solve(robot, T[kept])
    result = robot.ik(T[kept])
    assert isinstance(general, IKBatchResult)
    assert isinstance(result, IKBatchResult)
    for k in range(kept.size):
        assert same_sets(result[k].q, general[k].q), kept[k]


def test_parallel_batch_equals_one_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    """More than CHUNK poses run in chunks over the threads: the same outputs as one pass."""
    rng = np.random.default_rng(11)
    robot = perturb(arm("ur10"), rng, 5e-4, 1e-3)
    q = rng.uniform(-np.pi, np.pi, (2 * calibrated.compiled.CHUNK + 17, 6))
    T = robot.fk(q)
    robot.ik(T[:2])
    setup = calibrated._setup(robot)
    assert setup is not None
    kernels = calibrated.compiled._solve_kernel()
    if kernels is None:
        pytest.skip("numba is not installed")
    first = calibrated._solved(robot, setup, T, q + 0.1, True)
    monkeypatch.setitem(calibrated.compiled._raw_state, "solve", (kernels[0], kernels[0]))
    second = calibrated._solved(robot, setup, T, q + 0.1, True)
    assert first is not None
    assert second is not None
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    assert first[5].sum() > 0  # solutions were found


def test_q_near_picks_the_turn_of_each_angle() -> None:
    """A calibrated arm's solutions are moved by whole turns to the copy nearest q_near, as
    the closed forms' are: q with q6 = 5.2 comes back as q, not q6 − 2π (a newcomer's
    rtb-data IRB 140 URDF did, on 31 of 40 poses)."""
    rng = np.random.default_rng(5)
    robot = perturb(arm("puma560"), rng, 5e-4, 1e-3)
    q = np.array([0.4, -0.7, 0.9, 0.5, 1.1, 5.2])
    T = robot.fk(q)
    assert "nominal" in robot.ik(T).method
    np.testing.assert_allclose(robot.ik(T, q_near=q).q[0], q, atol=1e-9)
    batch = robot.ik(np.stack([T, T]), q_near=q)
    np.testing.assert_allclose(batch.q[:, 0], [q, q], atol=1e-9)


@pytest.mark.parametrize(("name", "length", "angle"), [("ur10", 5e-4, 1e-3), ("kr16", 2e-3, 1e-2)])
def test_compiled_carry_decides_as_the_numpy_one(name: str, length: float, angle: float) -> None:
    """The compiled carry (its own Newton: the frame and Jacobian in one pass, elimination
    with partial pivoting, the sines after a step advanced by series) and the NumPy carry
    (dhkin.ik.polish.newton_polish, an SVD for the conditioning): the same hand-off bits and
    missing-branch misses per pose, the same converged rows and their solutions."""
    rng = np.random.default_rng(13)
    robot = perturb(arm(name), rng, length, angle)
    q = rng.uniform(-np.pi, np.pi, (200, 6))
    T = robot.fk(q)
    robot.ik(T[:2])  # sets the robot up and compiles, as a first call does
    setup = calibrated._setup(robot)
    assert setup is not None
    if not calibrated.compiled.runs("carry"):
        pytest.skip("numba is not installed")
    cand, valid, _, delicate = calibrated._raw(setup, T, None)
    x, error, why, missed = calibrated.compiled.carry(robot, setup, T, cand, valid.copy(),
                                                      delicate)
    x_ref, error_ref, why_ref, missed_ref = calibrated.reference.carry(
        robot, setup, T, cand, valid.copy(), delicate)
    np.testing.assert_array_equal(why, why_ref)
    np.testing.assert_allclose(missed, missed_ref, rtol=1e-9)
    good = error < general6r.ACCEPT_TOL * setup.size
    np.testing.assert_array_equal(good, error_ref < general6r.ACCEPT_TOL * setup.size)
    np.testing.assert_allclose(x[good], x_ref[good], atol=1e-9)
    assert np.all(error[good] < POSE_TOL)
    assert 0 < np.count_nonzero(why) < len(T)


def test_sines_advanced_by_series_match_the_sines() -> None:
    """The carry's sines and cosines after a Newton step (compiled._turn_links, series in
    the move δ up to TURN_BOUND, the library's sine beyond it) are within a few units in
    the last place of np.sin and np.cos at the new joint values."""
    robot = perturb(arm("ur10"), np.random.default_rng(14), 5e-4, 1e-3)
    packed = robot._chain.packed
    rng = np.random.default_rng(15)
    offsets = np.array([joint.offset for joint in robot.joints])
    worst = 0.0
    for scale in (1e-12, 1e-6, 1e-3, 0.05):  # the last beyond TURN_BOUND
        q = rng.uniform(-np.pi, np.pi, 6)
        moved = q + scale * rng.uniform(-1.0, 1.0, 6)
        links = np.empty((6, 3))
        calibrated.compiled._links(q, packed, links)
        calibrated.compiled._turn_links(moved, q, packed, links)
        worst = max(worst, float(np.abs(links[:, 1] - np.cos(moved + offsets)).max()),
                    float(np.abs(links[:, 2] - np.sin(moved + offsets)).max()))
    assert worst < 1e-15
