"""Tests of dhkin.ik.solve, the dispatcher behind Robot.ik (issue 3, items 4-6)."""

import numpy as np
import pytest

import dhkin
from dhkin import DHKinError, InvalidPoseError, NoClosedFormError, Robot, models
from dhkin.ik import IKBatchResult, IKResult, solve
from dhkin.transforms import rot_z
from tests.ik.arms import as_modified, elbow_arm, joint_gap, random_q, shoulder_arm, unlimited

ATOL = 1e-10


def _puma_unlimited():
    return unlimited(models.puma560())


def test_single_pose_gives_ikresult_with_every_solution():
    """One (4, 4) pose: an IKResult with the eight PUMA solutions, each reproducing the pose."""
    robot = _puma_unlimited()
    q = np.array([0.3, -0.5, 0.4, 0.9, -0.7, 0.2])
    result = robot.ik(robot.fk(q))
    assert isinstance(result, IKResult)
    assert len(result) == 8
    np.testing.assert_allclose(robot.fk(result.q), np.broadcast_to(robot.fk(q), (8, 4, 4)),
                               atol=ATOL)
    assert result.error.max() <= ATOL
    assert result.within_limits.all()
    assert result.method.startswith("closed-form")
    assert len(set(result.branches)) == 8


@pytest.mark.parametrize("shape", [(1,), (5,)])
def test_batch_equals_single_pose_calls(shape):
    """(N, 4, 4) poses give an IKBatchResult whose pose k equals the single-pose result."""
    robot = _puma_unlimited()
    rng = np.random.default_rng(7)
    T = robot.fk(random_q(robot, rng, shape[0]))
    batch = robot.ik(T)
    assert isinstance(batch, IKBatchResult)
    assert batch.q.shape[0] == shape[0]
    for k in range(shape[0]):
        single = robot.ik(T[k])
        np.testing.assert_allclose(batch[k].q, single.q, atol=1e-12)
        assert batch.branches[k] == single.branches
        assert batch[k].reason == single.reason


def test_q_near_orders_solutions_and_nearest_picks_generator():
    """With q_near the first solution is the nearest; nearest(q) returns the generating q."""
    robot = _puma_unlimited()
    q = np.array([-1.0, 0.2, -0.3, 0.5, 0.8, -0.4])
    result = robot.ik(robot.fk(q), q_near=q + 0.01)
    distances = np.linalg.norm(result.q - q, axis=1)
    assert np.all(np.diff(distances) >= 0)
    np.testing.assert_allclose(result.nearest(q), q, atol=1e-10)


def test_revolute_solution_is_shifted_by_two_pi_into_limits():
    """A joint limited to [0, 2π] receives θ + 2π instead of a negative θ."""
    rows = [(1.0, 0, 0, 0), (1.0, 0, 0, 0)]
    robot = Robot.from_table(rows, qlim=[(0.0, 2 * np.pi), None])
    result = robot.ik(robot.fk([-0.5, 0.6]))
    assert len(result) == 1
    np.testing.assert_allclose(result.q[0], [2 * np.pi - 0.5, 0.6], atol=1e-12)


def test_limits_filter_and_reason_names_the_joint():
    """limits=True drops solutions outside the limits; with none left, the reason names a joint."""
    robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], qlim=[(0.0, 0.1), None])
    T = robot.fk([1.0, 0.5])
    assert len(robot.ik(T, limits=False)) == 1
    assert not robot.ik(T, limits=False).within_limits[0]
    result = robot.ik(T)
    assert len(result) == 0
    assert "q1" in result.reason
    assert "[0, 0.1]" in result.reason


def test_unreachable_pose_is_empty_with_distances():
    """A pose beyond the reach gives no solution and a reason with the distances."""
    robot = _puma_unlimited()
    T = robot.fk(np.zeros(6))
    T[:3, 3] = [3.0, 0.0, 0.0]
    result = robot.ik(T)
    assert len(result) == 0
    assert result.q.shape == (0, 6)
    assert "unreachable" in result.reason
    assert " m" in result.reason
    with pytest.raises(DHKinError, match="unreachable"):
        result.nearest(np.zeros(6))


def test_orientation_a_scara_cannot_reach_is_unreachable():
    """A SCARA reaches only rotations about its axes (4.56); a tilted pose has no solution."""
    robot = models.scara()
    T = robot.fk([0.3, 0.4, 0.1, 0.2])
    T[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    result = robot.ik(T)
    assert len(result) == 0
    assert "cannot reach this pose" in result.reason


def test_singular_wrist_is_flagged_and_theta4_follows_q_near():
    """At s5 = 0 the solutions are representatives, singular=True, θ4 taken from q_near."""
    robot = _puma_unlimited()
    q = np.array([0.2, -0.4, 0.3, 0.6, 0.0, -0.2])
    result = robot.ik(robot.fk(q), q_near=np.array([0, 0, 0, 0.9, 0, 0]))
    assert result.singular
    assert "θ4 + θ6" in result.reason
    assert result.error.max() <= ATOL
    np.testing.assert_allclose(result.q[0][3], 0.9, atol=1e-12)


def test_wrist_centre_on_base_axis_is_flagged():
    """Articulated arm with its wrist centre on z0: θ1 is free, singular, solutions exact."""
    robot = models.articulated()
    # θ2 = π/2 points the upper arm up; the forearm continues up: the wrist centre is on z0
    q = np.array([0.4, np.pi / 2, 0.0, 0.3, 0.5, 0.1])
    result = robot.ik(robot.fk(q), q_near=q)
    assert result.singular
    assert "θ1 is free" in result.reason
    assert len(result) >= 1
    assert result.error.max() <= ATOL
    np.testing.assert_allclose(result.q[0], q, atol=1e-9)


@pytest.mark.parametrize("offset", [1e-9, -1e-9])
def test_near_singular_wrist_is_finite_and_exact(offset):
    """s5 ~ 1e-9: every solution is finite, reproduces the pose to 1e-10, the pose is flagged."""
    robot = _puma_unlimited()
    q = np.array([0.2, -0.4, 0.3, 0.6, offset, -0.2])
    result = robot.ik(robot.fk(q))
    assert np.isfinite(result.q).all()
    assert len(result) >= 2
    assert result.error.max() <= ATOL
    assert result.singular


def test_near_base_axis_is_finite_and_exact():
    """Wrist centre within 1e-9 of z0: finite solutions to 1e-10, flagged singular."""
    robot = models.articulated()
    q = np.array([0.4, np.pi / 2 + 1e-9, 0.0, 0.3, 0.5, 0.1])
    result = robot.ik(robot.fk(q))
    assert np.isfinite(result.q).all()
    assert len(result) >= 2
    assert result.error.max() <= ATOL
    assert result.singular


def test_method_analytic_raises_for_arm_without_closed_form():
    """method='analytic' on a 7-joint arm raises NoClosedFormError naming the missing structure."""
    with pytest.raises(NoClosedFormError, match=r"spherical wrist|not revolute"):
        models.panda().ik(np.eye(4), method="analytic")


def test_method_auto_hands_over_to_numeric_for_redundant_arm():
    """method='auto' on a 7-joint arm runs the numerical solver, which reproduces the pose."""
    robot = models.panda()
    q = np.array([0.1, -0.3, 0.2, -1.5, 0.1, 1.2, 0.3])
    result = robot.ik(robot.fk(q), q_near=q + 0.05)
    assert not result.method.startswith("closed-form")
    assert len(result) >= 1
    np.testing.assert_allclose(robot.fk(result.q[0]), robot.fk(q), atol=1e-6)


def test_method_numeric_is_dispatched():
    """method='numeric' runs the numerical solver even where a closed form exists."""
    robot = _puma_unlimited()
    q = np.array([0.3, -0.5, 0.4, 0.9, -0.7, 0.2])
    result = robot.ik(robot.fk(q), method="numeric", q_near=q + 0.01)
    assert not result.method.startswith("closed-form")
    np.testing.assert_allclose(joint_gap(robot, result.q[0], q), 0.0, atol=1e-6)


def test_bad_inputs_raise_clear_errors():
    """A bad method, a non-rigid pose, a bad shape and a bad q_near raise DHKinError subclasses."""
    robot = _puma_unlimited()
    T = robot.fk(np.zeros(6))
    with pytest.raises(DHKinError, match="`method` must be one of"):
        robot.ik(T, method="magic")
    bad = T.copy()
    bad[0, 0] = 2.0
    with pytest.raises(InvalidPoseError, match="orthonormal"):
        robot.ik(bad)
    with pytest.raises(InvalidPoseError, match=r"\(\.\.\., 4, 4\)"):
        robot.ik(np.eye(3))
    with pytest.raises(DHKinError, match="q_near"):
        robot.ik(T, q_near=np.zeros(5))
    nan = np.stack([T, T])
    nan[1, 0, 3] = np.nan
    with pytest.raises(InvalidPoseError, match="index 1"):
        robot.ik(nan)


def test_solve_accepts_lists():
    """The dispatcher validates array-likes: a nested list pose works like an array."""
    robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)])
    T = robot.fk([0.2, 0.3])
    assert len(solve(robot, T.tolist())) == 1
    np.testing.assert_allclose(solve(robot, rot_z(0.5) @ robot.fk([0, 0])).q, [[0.5, 0.0]],
                               atol=1e-12)


def test_wrist_at_the_base_is_solved_on_the_reversed_chain():
    """An arm whose first three axes meet (a wrist at joints 1-3) gets every solution."""
    from dhkin import frames
    from dhkin.ik.structure import chain_of
    from tests.ik.arms import elbow_arm

    rng = np.random.default_rng(3)
    reversed_chain = chain_of(elbow_arm(rng, frames=False)).reversed()
    robot = frames.assign(reversed_chain.points, reversed_chain.axes, reversed_chain.kinds,
                          tool=reversed_chain.M)
    q = random_q(robot, rng, 10)
    result = robot.ik(robot.fk(q))
    assert "reversed chain" in result.method
    assert np.all(result.count >= 4)
    assert np.nanmax(result.error) <= ATOL
    assert np.all(np.nanmin(joint_gap(robot, result.q, q[:, None, :]), axis=1) <= 1e-8)


@pytest.mark.parametrize(("kinds", "rows", "count"), [
    ("PPPRRR", [(0, -np.pi / 2, 0, 0), (0, -np.pi / 2, 0, -np.pi / 2), (0, 0, 0, 0),
                (0, -np.pi / 2, 0.2, 0), (0, np.pi / 2, 0, 0), (0, 0, 0.1, 0)], 2),
    ("RPPRRR", None, 4),
])
def test_prismatic_positioners_with_spherical_wrist(kinds, rows, count):
    """Cartesian (PPP) and cylindrical (RPP) arms with a wrist: 2 and 4 exact solutions."""
    robot = Robot.from_table(rows, joints=kinds) if rows else models.cylindrical_wrist()
    rng = np.random.default_rng(4)
    q = random_q(robot, rng, 10)
    result = robot.ik(robot.fk(q), limits=False)
    assert np.all(result.count == count)
    assert np.nanmax(result.error) <= ATOL
    assert np.all(np.nanmin(joint_gap(robot, result.q, q[:, None, :]), axis=1) <= 1e-9)


def test_check_false_skips_only_the_measurement():
    """check=False returns the same solutions with error NaN (6-joint compiled closed forms)."""
    pytest.importorskip("numba")
    from dhkin.ik.closed_form import compiled as _fast

    compiled = _fast.kernel() is not None  # running from now on, at every size (issue 15)
    robot = _puma_unlimited()
    T = robot.fk(random_q(robot, np.random.default_rng(12), 300))
    checked, unchecked = robot.ik(T), robot.ik(T, check=False)
    np.testing.assert_allclose(unchecked.q, checked.q, atol=0.0)
    if compiled:
        assert np.isnan(unchecked.error[unchecked.valid]).all()
    scara = models.scara()
    tilted = scara.fk([0.3, 0.4, 0.1, 0.2]) @ np.diag([1.0, -1.0, -1.0, 1.0])
    assert len(scara.ik(tilted, check=False)) == 0  # a 4-joint arm is always checked


@pytest.mark.parametrize("table", ["craig", "lee"])
def test_puma_from_published_tables_gives_eight_exact_solutions(table):
    """The PUMA 560 entered from Craig's (modified) or Lee's (standard) table: 8 solutions."""
    from tests.ik.test_structure import PUMA_CRAIG, PUMA_LEE

    robot = (Robot.from_table(PUMA_CRAIG, convention="modified") if table == "craig"
             else Robot.from_table(PUMA_LEE))
    q = np.array([0.3, -0.5, 0.4, 0.9, -0.7, 0.2])
    result = robot.ik(robot.fk(q))
    assert len(result) == 8
    assert result.error.max() <= ATOL
    np.testing.assert_allclose(result.nearest(q), q, atol=1e-10)


def test_method_analytic_solves_any_6_joint_arm_with_the_general_6r():
    """Issue 8: a 6R arm without structure (the Jaco) gets every solution from 'analytic'."""
    robot = models.jaco()
    q = np.array([0.3, 2.9, 1.2, -0.7, 0.9, 0.4])
    result = robot.ik(robot.fk(q), method="analytic", limits=False)
    assert result.method.startswith("closed-form: general 6R")
    assert np.min(np.linalg.norm(np.angle(np.exp(1j * (result.q - q))), axis=1)) < 1e-8
    assert np.max(result.error) < 1e-10


# ---------------------------------------------------------------------- rounded poses (issue 14)


def _rounded_puma_poses(decimals, count=4, seed=14):
    robot = _puma_unlimited()
    q = random_q(robot, np.random.default_rng(seed), count)
    return robot, q, robot.fk(q), np.round(robot.fk(q), decimals)


def test_pose_rounded_to_6_decimals_is_projected_and_solved():
    """Issue 14 point 3: a pose printed with 6 decimals is accepted by default, projected
    onto the nearest rotation, and solved; pose_defect is its |RᵀR − I| and the solutions
    are those of the exact pose to the rounding."""
    from dhkin.tolerances import POSE_TOL
    from dhkin.transforms import pose_defects

    robot, q, exact, rounded = _rounded_puma_poses(6, 1)
    result = robot.ik(rounded[0])
    expected_defect = float(pose_defects(rounded[0]).gram_error[0])
    assert 1e-9 < expected_defect < POSE_TOL
    assert result.pose_defect == expected_defect
    assert len(result) == len(robot.ik(exact[0])) == 8
    assert result.method.startswith("closed-form")
    assert result.error.max() <= ATOL  # exact for the projected pose
    assert np.abs(result.nearest(q[0]) - q[0]).max() < 1e-4
    np.testing.assert_allclose(robot.fk(result.q), np.broadcast_to(rounded[0], (8, 4, 4)),
                               atol=1e-5)


def test_exact_pose_has_zero_pose_defect():
    """An exact pose is used as given: pose_defect 0.0, per pose in a batch too."""
    robot, _, exact, _ = _rounded_puma_poses(6, 3)
    assert robot.ik(exact[0]).pose_defect == 0.0
    batch = robot.ik(exact)
    np.testing.assert_array_equal(batch.pose_defect, np.zeros(3))
    assert batch[1].pose_defect == 0.0


def test_rounded_batch_carries_a_defect_per_pose_and_matches_single_calls():
    """A batch with rounded and exact poses: pose_defect (N,) and the same solutions as one
    call per pose, on the compiled and the NumPy path alike."""
    robot, _, exact, rounded = _rounded_puma_poses(6, 4)
    mixed = rounded.copy()
    mixed[2] = exact[2]
    batch = robot.ik(mixed)
    assert batch.pose_defect.shape == (4,)
    assert batch.pose_defect[2] == 0.0
    assert np.all(batch.pose_defect[[0, 1, 3]] > 1e-9)
    for k in range(4):
        alone = robot.ik(mixed[k])
        assert batch[k].pose_defect == alone.pose_defect
        np.testing.assert_allclose(batch[k].q, alone.q, atol=1e-12)


def test_pose_beyond_the_default_bound_names_the_defect_and_pose_tol():
    """3 decimals (|RᵀR − I| ~ 1e-3) is refused with the defect and how to accept it;
    pose_tol= accepts it."""
    robot, q, _, rounded = _rounded_puma_poses(3, 1)
    with pytest.raises(InvalidPoseError, match=r"not orthonormal .*> 1e-05.*pose_tol="):
        robot.ik(rounded[0])
    result = robot.ik(rounded[0], pose_tol=1e-2)
    assert result.pose_defect > 1e-5
    assert np.abs(result.nearest(q[0]) - q[0]).max() < 1e-1


@pytest.mark.parametrize("method", ["numeric", "analytic"])
def test_rounded_pose_projected_for_every_method(method):
    """The projection happens once in solve, for the general 6R and numeric solvers too."""
    robot = Robot.from_table([(0.1, 0.5, 0.2, 0), (0.6, -0.3, 0.1, 0), (0.1, 1.1, 0.3, 0),
                              (0.2, 0.4, 0.2, 0), (0.05, -0.8, 0.1, 0), (0.1, 0.2, 0.1, 0)])
    q = np.array([0.3, -0.2, 0.5, 0.1, 0.7, -0.4])
    rounded = np.round(robot.fk(q), 6)
    result = robot.ik(rounded, method=method, **({"q_near": q} if method == "numeric" else {}))
    assert result.pose_defect > 1e-9
    assert len(result) >= 1
    assert np.abs(result.nearest(q) - q).max() < 1e-4


def test_bad_poses_stay_errors_whatever_pose_tol():
    """NaN, a bottom row, a reflection and a bad pose_tol are errors; pose_tol does not
    loosen them."""
    robot = _puma_unlimited()
    T = robot.fk(np.zeros(6))
    nan, bottom, mirror = T.copy(), T.copy(), T.copy()
    nan[0, 0] = np.nan
    bottom[3, 0] = 1e-6
    mirror[:3, 0] *= -1
    for pose, match in ((nan, "non-finite"), (bottom, "bottom row"), (mirror, "determinant")):
        with pytest.raises(InvalidPoseError, match=match):
            robot.ik(pose, pose_tol=0.5)
    for bad in (-1.0, 2.0, "1e-3", True):
        with pytest.raises(DHKinError, match="pose_tol"):
            robot.ik(T, pose_tol=bad)
@pytest.mark.parametrize("name", ["puma560", "jaco", "ur5"])
def test_unknown_options_are_a_named_error_for_every_solver(name):
    """Issue 19: puma.ik(T, foo=1) ignored foo and jaco.ik(T, foo=1) raised TypeError; one rule
    now: a DHKinError naming the option and listing the accepted ones."""
    robot = models.get(name)
    T = robot.fk(np.full(robot.n, 0.3))
    for method in ("auto", "analytic", "numeric"):
        with pytest.raises(DHKinError, match=r"unknown option\(s\) 'foo' for ik; it accepts q_near"
                                             r".*restarts"):
            robot.ik(T, method=method, foo=1)
    assert isinstance(robot.ik(T, method="numeric", restarts=2), IKResult)  # a known option


@pytest.mark.parametrize("name", ["puma560", "jaco"])
def test_an_empty_batch_gives_an_empty_result(name):
    """Issue 19: jaco.ik(np.zeros((0, 4, 4))) raised "max() arg is an empty sequence"; the
    general 6R gives an empty batch, as the closed forms do."""
    robot = models.get(name)
    result = robot.ik(np.zeros((0, 4, 4)))
    assert isinstance(result, IKBatchResult)
    assert (len(result), result.q.shape[0], result.q.shape[2]) == (0, 0, 6)
    assert result.nearest(np.zeros(6)).shape == (0, 6)


def test_poses_beyond_the_length_bound_are_refused():
    """Issue 19: a pose 1e308 m away gave RuntimeWarnings and "misses it by inf"; a pose
    beyond MAX_LENGTH is an InvalidPoseError naming T (one at 9e5 m is just unreachable)."""
    robot = models.puma560()
    T = np.eye(4)
    T[0, 3] = 1e308
    with pytest.raises(InvalidPoseError, match="`T`: a translation of 1e\\+308 m is beyond"):
        robot.ik(T)
    with pytest.raises(InvalidPoseError, match="`T` at index \\(1,\\)"):
        robot.ik(np.stack([np.eye(4), T]))
    T[0, 3] = 9e5
    result = robot.ik(T)
    assert len(result) == 0
    assert "unreachable" in result.reason


def test_masked_and_complex_poses_are_refused():
    """Issue 19: the mask or the imaginary part of a pose is not dropped silently."""
    robot = models.puma560()
    T = robot.fk(np.full(6, 0.3))
    mask = np.zeros((4, 4), dtype=bool)
    mask[0, 3] = True
    with pytest.raises(InvalidPoseError, match="masked"):
        robot.ik(np.ma.masked_array(T, mask=mask))
    with pytest.raises(InvalidPoseError, match="real numbers"):
        robot.ik(T + 0j)


# ---------------------------------------------------------------------- singular poses (issue 19)


def _assert_flagged_and_exact(robot, q, expected_count=None):
    T = robot.fk(q)
    result = robot.ik(T, q_near=q, limits=False)
    assert len(result) >= 1
    assert result.singular
    assert result.reason
    assert np.max(np.abs(robot.fk(result.q) - T)) < 1e-9
    gaps = joint_gap(robot, result.q[:, None], result.q[None]) + np.eye(len(result))
    assert gaps.min() > 1e-9, "a singular result holds the same solution twice"
    assert joint_gap(robot, result.q, q).min() < 1e-6, "q_near's member of the continuum"
    if expected_count is not None:
        assert len(result) == expected_count
    return result


def test_ur5_wrist_singular_near_stretched_elbow_is_reached():
    """Issue 19: UR5 q5 = 1e-14, |q3| small: 'unreachable ... 0.817401 m' before."""
    robot = unlimited(models.ur5())
    result = _assert_flagged_and_exact(robot, np.array([0.5, -3.1, 0.02, -0.4, 1e-14, -1.1]))
    assert "axis 6 is parallel to axes 2–4" in result.reason


def test_stanford_shoulder_singular_left_equals_right_is_flagged_and_merged():
    """Issue 19: Stanford q2 = 0: 8 solutions, 'left' = 'right', singular=False before."""
    robot = unlimited(models.stanford())
    result = _assert_flagged_and_exact(robot, np.array([0.5, 0, 0.3, 0.4, 1, 0.2]), 4)
    assert "left and right arms coincide" in result.reason


def test_stanford_double_singularity_honours_q_near():
    """Issue 19: q2 = 0 and q5 = 0 at once: 8 'solutions' equal in pairs, q_near ignored."""
    robot = unlimited(models.stanford())
    q = np.array([0.8606, 0, -2.8841, -3.0377, 0, 2.5934])
    result = _assert_flagged_and_exact(robot, q, 2)
    assert "the wrist is singular" in result.reason
    assert abs(result.nearest(q)[3] - q[3]) < 1e-12  # θ4 from q_near


@pytest.mark.parametrize("name", ["irb140", "kr5", "puma560", "articulated"])
def test_stretched_elbow_with_shoulder_offset_is_flagged(name):
    """Issue 19: IRB 140 / KR 5 at the stretched elbow: elbow-up = elbow-down unflagged before."""
    from dhkin.ik.singular_sets import move_onto

    robot = unlimited(models.get(name))
    q, _ = move_onto(robot, "elbow", np.array([[0.3, 0.5, -np.pi / 2, 0.4, 0.9, 0.2]]))
    result = _assert_flagged_and_exact(robot, q[0])
    assert "stretched or folded" in result.reason
    if name == "irb140":
        q = np.array([0.3, 0.5, -np.pi / 2, 0.4, 0.9, 0.2])  # the configuration
        assert np.linalg.matrix_rank(robot.jacobian(q)) == 5
        _assert_flagged_and_exact(robot, q)


@pytest.mark.parametrize("d5", [9e-10, 9e-8])
def test_wrist_offset_within_tolerance_gives_exact_solutions(d5):
    """Issue 19: d5 below the structure tolerance: solutions exact on the true arm (1.8e-9
    and 1.8e-7 pose errors were accepted before)."""
    rows = [(0, np.pi / 2, 0.5, 0), (0.4, 0, 0, 0), (0, np.pi / 2, 0, 0),
            (0, -np.pi / 2, 0.4, 0), (0, np.pi / 2, d5, 0), (0, 0, 0.1, 0)]
    robot = Robot.from_table(rows)
    q = np.array([0.3, 0.5, -0.4, 0.4, 0.9, 0.2])
    T = robot.fk(q)
    result = robot.ik(T)
    assert len(result) == 8
    assert np.max(np.abs(robot.fk(result.q) - T)) < 1e-12
    assert joint_gap(robot, result.q, q).min() < 1e-9


def test_degenerate_six_joint_table_gives_an_answer_not_a_linalg_error():
    """Issue 19: six coincident axes raised numpy's LinAlgError from the general 6R."""
    robot = Robot.from_table([(0, 0, 0, 0)] * 6)
    result = robot.ik(np.eye(4))
    assert len(result) == 1
    assert result.singular
    assert np.max(np.abs(robot.fk(result.q[0]) - np.eye(4))) < 1e-9
    assert result.method.startswith("numeric")


def test_singular_reason_says_what_the_free_joint_was_set_to():
    """Without q_near the free joint is set to 0, and the reason says so (not 'q_near')."""
    robot = models.puma560()
    q = np.array([0.2, 0.4, -0.3, 0.5, 0.0, -0.2])
    alone = robot.ik(robot.fk(q))
    assert alone.singular
    assert "θ4 set to 0 (no q_near given)" in alone.reason
    assert "θ4 set to its value in q_near" in robot.ik(robot.fk(q), q_near=q).reason


@pytest.mark.parametrize("numba", [True, False])
def test_q_near_picks_the_nearest_turn_within_the_limits(numba, monkeypatch):
    """A newcomer's UR5 with q6 = 4.0 inside its ±2π limits: the nearest solution is q itself,
    not its copy at q6 − 2π (or another branch that happened to be nearer unwrapped)."""
    if not numba:
        monkeypatch.setenv("DHKIN_NUMBA", "0")
    robot = models.ur5()
    q = np.array([0.3, -1.0, 1.0, 0.2, 1.0, 4.0])
    for result in (robot.ik(robot.fk(q), q_near=q), robot.ik(robot.fk(q)[None], q_near=q[None])):
        nearest = result.q[0] if result.q.ndim == 2 else result.q[0, 0]
        assert np.allclose(nearest, q, atol=1e-9)
    far = robot.ik(robot.fk(q))  # without q_near: angles as wrapped, q6 = 4 - 2π among them
    assert np.any(np.all(np.isclose(far.q, q - [0, 0, 0, 0, 0, 2 * np.pi], atol=1e-9), axis=1))


def test_q_near_turns_in_the_general_6r():
    robot = models.get("jaco")
    q = np.array([0.3, 2.9, 1.0, 0.4, 1.2, 5.0])  # joint 6 unlimited: 5.0 is its own turn
    assert np.allclose(robot.ik(robot.fk(q), q_near=q).q[0], q, atol=1e-9)


def _wrist_twists_off(robot: Robot, error: float, rng: np.random.Generator) -> Robot:
    """``robot`` with the twists α3, α4, α5 moved by up to ``error`` [rad] each (a file that
    prints π/2 to 9 digits), base and tool kept."""
    rows = np.array(robot.table)
    rows[2:5, 1] += error * rng.uniform(-1.0, 1.0, size=3)
    return Robot.from_table(rows, joints=robot.kinds, base=robot.base, tool=robot.tool)


@pytest.mark.parametrize("numba", [True, False])
@pytest.mark.parametrize("error", [1e-9, 1e-8, 1e-7])
@pytest.mark.parametrize("make", [elbow_arm, lambda rng: shoulder_arm(rng, prismatic=False)],
                         ids=["elbow", "shoulder"])
def test_wrist_twists_off_90_degrees_are_solved_as_they_are(make, error, numba, monkeypatch):
    """Wrist twists 1e-9..1e-7 off ±90° in either convention (issue 14): the closed form of
    the arm as it is, not refined, every solution exact to 1e-12, the pose's own q among
    them, as many as the general 6R finds; compiled and NumPy alike."""
    from dhkin.ik import general6r

    if not numba:
        monkeypatch.setenv("DHKIN_NUMBA", "0")
    rng = np.random.default_rng(int(error * 1e10) + 5)
    standard = _wrist_twists_off(make(rng), error, rng)
    for robot in (standard, as_modified(standard)):
        plan = dhkin.ik.plan(robot)
        assert plan.solver == "closed-form"
        assert not plan.refined
        assert 0.0 < plan.exact_deviation <= error
        q = random_q(robot, rng, 30)
        T = robot.fk(q)
        result = robot.ik(T, limits=False)
        assert "refined" not in result.method
        rows = np.nonzero(result.valid)
        assert np.max(np.abs(robot.fk(result.q[rows]) - T[rows[0]])) <= 1e-12
        for k in range(30):
            assert np.min(joint_gap(robot, result.q[k][result.valid[k]], q[k])) < 1e-9
        general = general6r.solve(robot, T[:3], limits=False)
        assert np.array_equal(general.count, result.count[:3])


@pytest.mark.parametrize("numba", [True, False])
def test_tilted_wrist_at_theta5_zero_is_still_flagged_singular(numba, monkeypatch):
    """The PUMA with wrist twists 2e-9 off 90°: at θ5 = 0 (axes 4, 5, 6 in one plane) the
    result is singular with the wrist's reason, and its solutions reproduce the pose."""
    if not numba:
        monkeypatch.setenv("DHKIN_NUMBA", "0")
    rows = np.array(models.puma560().table)
    rows[2:5, 1] -= 2e-9 * np.sign(rows[2:5, 1])
    robot = Robot.from_table(rows)
    q = np.array([0.2, 0.4, -0.3, 0.5, -rows[4, 3], -0.2])
    for single in (True, False):
        result = robot.ik(robot.fk(q) if single else robot.fk(q)[None], limits=False)
        if not single:
            assert result.singular.tolist() == [True]
            result = result[0]
        assert result.singular
        assert "the wrist is singular" in result.reason
        assert np.max(np.abs(robot.fk(result.q) - robot.fk(q))) <= 1e-10
