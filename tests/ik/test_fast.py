"""The compiled closed forms (dhkin.ik.closed_form.compiled) give what the NumPy path
gives (issue 3)."""

import numpy as np
import pytest

from dhkin import ik, models
from dhkin.ik import closed_form
from dhkin.ik.closed_form import compiled as _fast
from tests.ik.arms import as_modified, elbow_arm, random_q, shoulder_arm, ur_arm

pytest.importorskip("numba")
if _fast.kernel() is None:  # DHKIN_NUMBA=0
    pytest.skip("the compiled kernels are disabled", allow_module_level=True)


@pytest.mark.parametrize("make", [elbow_arm, shoulder_arm, ur_arm,
                                  lambda rng: shoulder_arm(rng, prismatic=False)])
@pytest.mark.parametrize("limits", [True, False])
def test_compiled_equals_numpy(make, limits):
    """Same solutions, order, labels, errors and limit flags, with and without q_near."""
    rng = np.random.default_rng(21)
    robot = as_modified(make(rng))
    plan = ik.closed_form.plan_of(robot)
    fast = closed_form.compiled_plan(robot, plan)
    assert fast is not None
    q = random_q(robot, rng, 60)
    T = robot.fk(q)
    for near in (None, q + 0.05):
        expected, names = closed_form._run_numpy(robot, plan, T, near, limits)
        found, names_fast = closed_form._run_compiled(robot, plan, fast, T, near, limits)
        assert names == names_fast
        np.testing.assert_allclose(found.q, expected.q, atol=1e-9)
        assert np.array_equal(found.valid, expected.valid)
        assert np.array_equal(np.where(found.valid, found.codes, 0),
                              np.where(expected.valid, expected.codes, 0))
        assert np.array_equal(found.within_limits, expected.within_limits)
        np.testing.assert_allclose(found.error, expected.error, atol=1e-12)


def test_kernel_flags_singular_poses_for_the_numpy_path():
    """A wrist at s5 = 0 is flagged singular by the kernel so the result carries its reason."""
    robot = models.articulated()
    plan = ik.closed_form.plan_of(robot)
    fast = closed_form.compiled_plan(robot, plan)
    T = robot.fk(np.array([[0.3, 0.4, -0.5, 0.2, 0.0, 0.1], [0.3, 0.4, -0.5, 0.2, 0.6, 0.1]]))
    *_, singular, ok = _fast.run(*fast, T, None, True)
    assert ok
    assert singular.tolist() == [True, False]


def test_kernel_reports_non_rigid_pose():
    """A pose with a non-orthonormal rotation makes the kernel report failure."""
    robot = models.puma560()
    fast = closed_form.compiled_plan(robot, ik.closed_form.plan_of(robot))
    T = robot.fk(np.zeros((2, 6)))
    T[1, 0, 0] = 1.5
    *_, ok = _fast.run(*fast, T, None, True)
    assert not ok


@pytest.mark.parametrize("name", ["puma560", "irb140", "ur5", "stanford_arm"])
def test_compiled_equals_numpy_with_joint_limits(name):
    """With the model's joint limits (and a joint limited to [0, 2π]) both paths agree."""
    robot = models.get(name)
    first = robot.joints[0]
    robot = robot.replace(joints=(type(first)(**{
        "a": first.a, "alpha": first.alpha, "offset": first.offset, "d": first.d,
        "qlim": (0.0, 2 * np.pi)}), *robot.joints[1:]))
    plan = ik.closed_form.plan_of(robot)
    fast = closed_form.compiled_plan(robot, plan)
    rng = np.random.default_rng(22)
    q = random_q(robot, rng, 80)
    T = robot.fk(q)
    for limits in (True, False):
        expected, _ = closed_form._run_numpy(robot, plan, T, q, limits)
        found, _ = closed_form._run_compiled(robot, plan, fast, T, q, limits)
        np.testing.assert_allclose(found.q, expected.q, atol=1e-9)
        assert np.array_equal(found.within_limits, expected.within_limits)
        assert found.reason == expected.reason
        assert np.all(found.q[found.valid][:, 0] >= 0.0)


def _counting(monkeypatch):
    """Count the compiled kernel's calls and poses, and the NumPy reference's calls."""
    from dhkin.ik.closed_form import reference

    seen = {"kernel": 0, "poses": 0, "reference": 0}
    run, candidates = _fast.run, reference.candidates

    def counted_run(*args, **kwargs):
        seen["kernel"] += 1
        seen["poses"] += args[3].shape[0]
        return run(*args, **kwargs)

    def counted_candidates(*args, **kwargs):
        seen["reference"] += 1
        return candidates(*args, **kwargs)

    monkeypatch.setattr(_fast, "run", counted_run)
    monkeypatch.setattr(reference, "candidates", counted_candidates)
    return seen


def test_singular_pose_goes_through_the_kernel_once_then_the_reference_once(monkeypatch):
    """A wrist at s5 = 0: one kernel pass, one NumPy pass, and the result says why."""
    robot = models.puma560()
    T = robot.fk(np.array([0.3, 0.4, -0.5, 0.2, 0.0, 0.1]))
    ik.closed_form.plan_of(robot)
    seen = _counting(monkeypatch)
    result = robot.ik(T, limits=False)
    assert result.singular
    assert "singular" in result.reason
    assert len(result) > 0
    assert (seen["kernel"], seen["reference"]) == (1, 1)


def test_unreachable_pose_goes_through_the_kernel_once_then_the_reference_once(monkeypatch):
    """A pose out of reach: one kernel pass; its reason written by one NumPy pass."""
    robot = models.puma560()
    T = robot.fk(np.zeros(6))
    T[:3, 3] *= 10.0
    ik.closed_form.plan_of(robot)
    seen = _counting(monkeypatch)
    result = robot.ik(T)
    assert len(result) == 0
    assert result.reason
    assert (seen["kernel"], seen["reference"]) == (1, 1)


def test_batch_solves_each_pose_once_and_only_rounded_poses_again(monkeypatch):
    """Four poses, one singular, one unreachable, one rounded to 6 decimals: the kernel sees
    the four and the projected one (not the batch twice), NumPy the singular pose once
    (for its reason, when read)."""
    robot = models.puma560()
    rng = np.random.default_rng(5)
    q = random_q(robot, rng, 4)
    q[1, 4] = 0.0
    T = robot.fk(q)
    T[2, :3, 3] *= 10.0
    T[3] = np.round(T[3], 6)
    ik.closed_form.plan_of(robot)
    seen = _counting(monkeypatch)
    result = robot.ik(T, limits=False)
    assert result.count[2] == 0
    assert result.reason[2]
    assert result.singular[1]
    assert result.count[1] > 0
    assert result.pose_defect[3] > 0
    assert result.error[3][result.valid[3]].max() < 1e-9
    assert (seen["kernel"], seen["poses"]) == (2, 5)
    assert seen["reference"] == 1  # the unreachable pose's reason; the kernel finished pose 1
    assert "singular" in result.reason[1]  # written by NumPy for that pose when read
    assert seen["reference"] == 2  # the singular pose, and the reason of the unreachable one


def general(robot, T, q_near=None, limits=True):
    """robot.ik by the general path: an explicit ``pose_tol`` (the default's value) is not
    the one-pose call."""
    from dhkin.tolerances import POSE_TOL

    return robot.ik(T, q_near, limits, pose_tol=POSE_TOL)


def _same_result(fast, slow):
    """Every public field of two IKResults equal (arrays exactly), and read-only arrays."""
    import dataclasses

    for field in dataclasses.fields(fast):
        a, b = getattr(fast, field.name), getattr(slow, field.name)
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape, field.name
            assert a.dtype == b.dtype, field.name
            assert np.array_equal(a, b, equal_nan=True), field.name
            assert not a.flags.writeable, field.name
        else:
            assert a == b, field.name


@pytest.mark.parametrize("make", [elbow_arm, ur_arm, shoulder_arm,
                                  lambda rng: as_modified(shoulder_arm(rng, prismatic=False))])
@pytest.mark.parametrize("limits", [True, False])
def test_one_pose_call_equals_the_general_path(make, limits):
    """robot.ik(T) and robot.ik(T, q_near) through the one-pose kernel
    (closed_form.solve_one) give the general path's result field for field: q_near as an
    array or a list, with and without the joint limits."""
    rng = np.random.default_rng(31)
    robot = make(rng)
    q = random_q(robot, rng, 12)
    T = robot.fk(q)
    robot.ik(T[0])  # the first call prepares the closed form
    taken = 0
    for k in range(len(T)):
        for near in (None, q[k] + 0.1, list(q[k] - 0.1)):
            taken += closed_form.solve_one(robot, T[k], near, limits) is not None
            _same_result(robot.ik(T[k], near, limits), general(robot, T[k], near, limits))
    assert taken >= 30  # of 36: the kernel answered (the rest were delicate poses)


@pytest.mark.parametrize("name", ["puma560", "kr5", "irb140", "stanford_arm"])
def test_one_pose_whose_solutions_all_violate_a_limit(name):
    """A pose whose every solution lies outside the joint limits (random q past them):
    the one-pose call answers it (no NumPy reference, 4 ms) with the general path's
    empty result and reason, field for field, with and without q_near; a pose with a
    solution inside, or with none at all, is answered as before."""
    robot = models.get(name)
    rng = np.random.default_rng(41)
    lower, upper = robot.qlim
    span = np.where(np.isfinite(upper - lower), upper - lower, 2 * np.pi)
    q = rng.uniform(lower - 0.3 * span, upper + 0.3 * span, (60, robot.n))
    T = robot.fk(q)
    robot.ik(T[0])
    answered = 0
    for k in range(len(T)):
        for near in (None, q[k] + 0.1):
            fast, slow = robot.ik(T[k], near), general(robot, T[k], near)
            _same_result(fast, slow)
            assert fast.outside_limits == slow.outside_limits
            if len(slow) == 0:
                answered += closed_form.solve_one(robot, T[k], near) is not None
                assert slow.reason.startswith("every one of the")
    assert answered >= 10, answered


def test_one_pose_call_hands_back_what_needs_words():
    """The one-pose kernel declines (None), and robot.ik answers as the general path does:
    a rounded pose (projected, pose_defect), NaN, a translation beyond MAX_LENGTH,
    q_near with NaN or of another shape, a singular or unreachable pose; and it is not
    tried for a float32, Fortran-ordered or stacked T, or an integer ``limits``."""
    from dhkin.errors import DHKinError, InvalidPoseError

    robot = models.puma560()
    q = np.array([0.1, 0.2, -0.3, 0.4, 0.5, 0.6])
    T = robot.fk(q)
    robot.ik(T)
    assert closed_form.solve_one(robot, T) is not None
    rounded = np.round(T, 6)
    assert closed_form.solve_one(robot, rounded) is None
    assert robot.ik(rounded).pose_defect > 0
    _same_result(robot.ik(rounded), general(robot, rounded))
    not_finite, too_far = T.copy(), T.copy()
    not_finite[1, 1] = np.nan
    too_far[0, 3] = 1e7
    for bad, match in ((not_finite, "finite|NaN|nan"), (too_far, "beyond")):
        assert closed_form.solve_one(robot, bad) is None
        with pytest.raises(InvalidPoseError, match=match):
            robot.ik(bad)
    for near in (np.full(6, np.nan), np.zeros(5)):
        assert closed_form.solve_one(robot, T, near) is None
        with pytest.raises(DHKinError, match="q_near"):
            robot.ik(T, near)
    singular = robot.fk(np.array([0.3, 0.4, -0.5, 0.2, 0.0, 0.1]))
    far = T.copy()
    far[:3, 3] *= 10.0
    for pose in (singular, far):
        assert closed_form.solve_one(robot, pose) is None
        _same_result(robot.ik(pose), general(robot, pose))
    assert robot.ik(singular).singular
    assert robot.ik(far).reason
    for pose in (T.astype(np.float32), np.asfortranarray(T), T[None]):
        assert closed_form.solve_one(robot, pose) is None
    assert closed_form.solve_one(robot, T, None, 1) is None
    assert np.array_equal(robot.ik(np.asfortranarray(T)).q, robot.ik(T).q)


def test_one_pose_call_takes_only_the_types_it_was_compiled_for():
    """The one-pose kernel is called through its compiled entry point, which does not
    check types: a read-only, big-endian or strided T, and a read-only, float32, strided
    or integer q_near, are converted or left to the general path, with its answer."""
    robot = models.puma560()
    q = np.array([0.1, 0.2, -0.3, 0.4, 0.5, 0.6])
    T = robot.fk(q)
    expected = robot.ik(T, q + 0.1)
    readonly = T.copy()
    readonly.setflags(write=False)
    strided = np.zeros((4, 8))
    strided[:, ::2] = T
    for pose in (readonly, T.astype(">f8"), strided[:, ::2]):
        assert closed_form.solve_one(robot, pose) is None
        _same_result(robot.ik(pose, q + 0.1), expected)
    near = q + 0.1
    frozen = near.copy()
    frozen.setflags(write=False)
    wide = np.zeros(12)
    wide[::2] = near
    for given in (frozen, near.astype(np.float32), wide[::2], list(near)):
        found = closed_form.solve_one(robot, T, given)
        assert found is not None
        assert np.allclose(found.q, expected.q, atol=1e-6)  # float32: q_near to 1e-7
        assert found.branches == expected.branches
    assert closed_form.solve_one(robot, T, np.array([0, 0, 0, 1, 1, 1])) is not None


@pytest.mark.parametrize("name", ["puma560", "ur5", "stanford", "irb140"])
@pytest.mark.parametrize("limits", [True, False])
def test_kernel_error_is_the_forward_kinematics_error(name, limits):
    """The error the kernel reports for every solution (its second wrist solution's
    cosines and sines taken from the first's) is the pose error of the robot's own
    forward kinematics at the q it returns, to 1e-13."""
    from dhkin.ik.polish import pose_distance

    robot = models.get(name)
    rng = np.random.default_rng(5)
    lower, upper = np.maximum(robot.qlim[0], -3.0), np.minimum(robot.qlim[1], 3.0)
    T = robot.fk(rng.uniform(lower, upper, size=(50, 6)))
    result = robot.ik(T, limits=limits)
    rows = np.nonzero(result.valid)
    assert rows[0].size > 100
    measured = pose_distance(robot.fk(result.q[rows]), T[rows[0]])
    np.testing.assert_allclose(result.error[rows], measured, rtol=0, atol=1e-13)
    assert np.all(result.error[rows] < 1e-9)


def test_batch_kernel_refuses_a_translation_beyond_the_bound():
    """The batch kernel checks the translation bound itself (NumPy no longer does before
    it): a batch through the kernel with one pose beyond MAX_LENGTH is an InvalidPoseError
    naming that pose, with or without a rounded pose beside it, and the same batch within
    the bound is solved, the rounded pose projected."""
    from dhkin._validate import MAX_LENGTH
    from dhkin.errors import InvalidPoseError

    robot = models.puma560()
    rng = np.random.default_rng(8)
    T = robot.fk(rng.uniform(-2.0, 2.0, size=(300, 6)))
    T[7, :3, :3] = np.round(T[7, :3, :3], 6)
    assert closed_form.compiled_plan(robot, closed_form.plan_of(robot), len(T)) is not None
    result = robot.ik(T, limits=False)
    assert result.pose_defect[7] > 0
    assert result.count[7] > 0
    for rounded in (False, True):
        bad = T.copy() if rounded else robot.fk(rng.uniform(-2.0, 2.0, size=(300, 6)))
        bad[200, 1, 3] = 2.0 * MAX_LENGTH
        with pytest.raises(InvalidPoseError, match=r"`T` at index \(200,\).*beyond"):
            robot.ik(bad)


def _smallest_singular_value(robot, q):
    return np.linalg.svd(robot.jacobian(q), compute_uv=False)[..., -1]


def _near_singular(robot, rng, joints, offsets, count=3):
    """Configurations at the singularities that moving one of ``joints`` (0-based) reaches
    from random ones — the smallest singular value of the Jacobian brought down by a grid,
    then golden sections — and at each ``offset`` from them (near-double elbows, wrists at
    s5 ≈ 0, shoulders over axis 1 or at its offset's distance)."""
    lower, upper = robot.qlim
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    out = []
    for _ in range(count):
        q0 = rng.uniform(lower + 0.1 * (upper - lower), upper - 0.1 * (upper - lower))
        for j in joints:
            grid = np.linspace(lower[j], upper[j], 401)
            Q = np.repeat(q0[None], grid.size, axis=0)
            Q[:, j] = grid
            k = int(np.argmin(_smallest_singular_value(robot, Q)))

            def f(x, j=j, q0=q0):
                q = q0.copy()
                q[j] = x
                return _smallest_singular_value(robot, q)

            a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
            c, d = b - golden * (b - a), a + golden * (b - a)
            fc, fd = f(c), f(d)
            for _ in range(80):
                if fc < fd:
                    b, d, fd = d, c, fc
                    c = b - golden * (b - a)
                    fc = f(c)
                else:
                    a, c, fc = c, d, fd
                    d = a + golden * (b - a)
                    fd = f(d)
            for offset in offsets:
                q = q0.copy()
                q[j] = 0.5 * (a + b) + offset
                out.append(q)
    return np.array(out)


def _panda_q7_locked():
    from dhkin.ik.locked import fold

    return fold(models.panda(), {7: np.array(0.3)}).chain


SINGULAR_CHAINS = {"puma560": models.puma560, "ur5": models.ur5,
                   "stanford": lambda: models.get("stanford"), "panda-q7-locked": _panda_q7_locked}


@pytest.mark.parametrize("name", list(SINGULAR_CHAINS))
def test_kernel_finishes_singular_poses_as_the_reference(name):
    """Near-double elbows, wrists at s5 ≈ 0, shoulders over axis 1 or at its offset's
    distance: the kernel's answer (with the NumPy path only where it hands a pose over)
    equals the NumPy reference's field by field — counts, order, branch labels, limit
    flags, singular flags, reasons; errors to POLISH_TOL; solutions to the pose's
    conditioning (rounding over the Jacobian's smallest singular value) — and the kernel
    finishes most of them itself."""
    from dhkin.ik.closed_form.assemble import POLISH_TOL

    robot = SINGULAR_CHAINS[name]()
    plan = ik.closed_form.plan_of(robot)
    fast = closed_form.compiled_plan(robot, plan)
    assert fast is not None
    assert plan.deviation == 0.0
    offsets = [0.0, 1e-10, -1e-9, 3e-9, 1e-7, -1e-6, 1e-5, -3e-5, 1e-4, 1e-3]
    q = _near_singular(robot, np.random.default_rng(1), [1, 2, 4], offsets)
    T = robot.fk(q)
    revolute = np.array([kind == "R" for kind in robot.kinds])
    for near in (None, q + 0.05):
        for limits in (True, False):
            expected, names = closed_form._run_numpy(robot, plan, T, near, limits)
            found, names_fast = closed_form._run_compiled(robot, plan, fast, T, near, limits)
            assert names == names_fast
            assert np.array_equal(found.valid, expected.valid)
            assert np.array_equal(found.singular, expected.singular)
            assert np.array_equal(np.where(found.valid, found.codes, 0),
                                  np.where(expected.valid, expected.codes, 0))
            assert np.array_equal(found.within_limits, expected.within_limits)
            assert [found.reason[k] for k in range(len(T))] == \
                [expected.reason[k] for k in range(len(T))]
            rows = np.nonzero(expected.valid)
            assert np.max(np.abs(found.error[rows] - expected.error[rows])) <= POLISH_TOL
            gap = np.abs(found.q[rows] - expected.q[rows])
            gap = np.where(revolute, np.minimum(gap, 2 * np.pi - gap), gap).max(axis=-1)
            conditioning = _smallest_singular_value(robot, expected.q[rows])
            assert np.all(gap <= 1e-9 + 1e-12 / np.maximum(conditioning, 1e-15))
    kinds = {"elbow": ("stretched", "limit of reach"),
             "wrist": ("wrist is singular", "axis 6 is parallel"),
             "shoulder": ("shoulder offset", "plane of axes 1 and 2")}
    reasons = [expected.reason[k] for k in np.flatnonzero(expected.singular)]
    for words in kinds.values():  # the poses found cover each singularity
        assert any(any(word in reason for word in words) for reason in reasons)
    solved = _fast.run(*fast, T, None, True)  # the kernel alone: most finished there
    assert np.sum(solved.singular & ~solved.delicate) >= 0.5 * np.sum(expected.singular)
