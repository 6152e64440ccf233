"""Tests of ``Robot.jacobian``: the geometric Jacobian against central differences (issue 5)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from dhkin import DHKinError, Robot, models
from dhkin.transforms import rot_x, rot_z, trans_x, trans_z, translation

STEP = 1e-6
ATOL = 1e-8


def finite_difference_jacobian(robot, q, step=STEP):
    """Central differences of fk: v = dp/dq_i, [ω]× = dR/dq_i R^T, shape (..., 6, n)."""
    q = np.asarray(q, dtype=float)
    n = robot.n
    shift = step * np.eye(n)
    T_plus = robot.fk(q[..., None, :] + shift)  # (..., n, 4, 4): one row per joint
    T_minus = robot.fk(q[..., None, :] - shift)
    R = robot.fk(q)[..., None, :3, :3]
    dp = (T_plus[..., :3, 3] - T_minus[..., :3, 3]) / (2 * step)
    dR = (T_plus[..., :3, :3] - T_minus[..., :3, :3]) / (2 * step)
    W = dR @ np.swapaxes(R, -1, -2)
    omega = np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)
    return np.swapaxes(np.concatenate([dp, omega], axis=-1), -1, -2)


def sample_q(robot, rng, shape=()):
    """Joint values inside the limits (±π or ±0.5 m where unlimited)."""
    low, high = robot.qlim
    revolute = np.array([kind == "R" for kind in robot.kinds])
    default = np.where(revolute, np.pi, 0.5)
    low = np.where(np.isfinite(low), low, -default)
    high = np.where(np.isfinite(high), high, default)
    return rng.uniform(low, high, size=(*shape, robot.n))


@pytest.mark.parametrize("name", models.names())
def test_jacobian_matches_central_differences_of_fk_for_every_model(name):
    """Every built-in model (standard and modified DH, R and P joints, base, tool): J = dfk/dq."""
    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(5), (4,))
    assert_allclose(robot.jacobian(q), finite_difference_jacobian(robot, q), atol=ATOL)


def test_jacobian_of_the_planar_elbow_is_the_textbook_formula():
    """Planar elbow: the linear rows differentiate (a1 c1 + a2 c12, a1 s1 + a2 s12)."""
    a1, a2 = 0.7, 0.4
    robot = Robot.from_table([(a1, 0, 0, 0), (a2, 0, 0, 0)], joints="RR")
    q1, q2 = 0.3, -1.1
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    expected = np.array([
        [-a1 * s1 - a2 * s12, -a2 * s12],
        [a1 * c1 + a2 * c12, a2 * c12],
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        [1.0, 1.0],
    ])
    assert_allclose(robot.jacobian([q1, q2]), expected, atol=1e-14)


def test_prismatic_column_is_its_axis_with_no_rotation():
    """A prismatic column is [z; 0]: for the Stanford arm's joint 3, the axis z_2 of fk_all."""
    robot = models.stanford()
    q = sample_q(robot, np.random.default_rng(1))
    J = robot.jacobian(q)
    z2 = robot.fk_all(q)[2, :3, 2]
    assert_allclose(J[:3, 2], z2, atol=1e-14)
    assert_allclose(J[3:, 2], 0.0, atol=0.0)


def test_modified_dh_uses_the_axis_of_frame_i():
    """Modified DH: the angular part of column i is z_i, the axis of frame i (Panda)."""
    robot = models.panda()
    q = sample_q(robot, np.random.default_rng(2))
    frames = robot.fk_all(q)
    assert_allclose(robot.jacobian(q)[3:], frames[1:, :3, 2].T, atol=1e-14)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_jacobian_broadcasts_leading_axes(shape):
    """q of shape (..., n) gives J of shape (..., 6, n), each equal to its own evaluation."""
    robot = models.puma560()
    q = sample_q(robot, np.random.default_rng(3), shape)
    J = robot.jacobian(q)
    assert J.shape == (*shape, 6, 6)
    flat_q, flat_J = q.reshape(-1, 6), J.reshape(-1, 6, 6)
    for row, expected in zip(flat_q, flat_J):
        assert_allclose(robot.jacobian(row), expected, atol=1e-15)


def test_base_rotates_and_tool_shifts_the_jacobian():
    """J with base B and tool offset r: v' = R_B (v + ω × R r), ω' = R_B ω (rigid-body velocity)."""
    robot = models.puma560()
    base = translation([0.3, -0.2, 0.5]) @ rot_z(0.7) @ rot_x(-0.4)
    r = np.array([0.05, -0.02, 0.15])
    tool = translation(r) @ rot_x(0.3)
    moved = robot.replace(base=base, tool=tool)
    q = sample_q(robot, np.random.default_rng(4), (5,))
    J = robot.jacobian(q)
    R = robot.fk(q)[..., :3, :3]
    v, omega = J[..., :3, :], J[..., 3:, :]
    lever = np.einsum("...ij,j->...i", R, r)
    expected_v = base[:3, :3] @ (v + np.cross(omega, lever[..., :, None], axis=-2))
    expected_omega = base[:3, :3] @ omega
    J_moved = moved.jacobian(q)
    assert_allclose(J_moved[..., :3, :], expected_v, atol=1e-13)
    assert_allclose(J_moved[..., 3:, :], expected_omega, atol=1e-13)
    assert_allclose(J_moved, finite_difference_jacobian(moved, q), atol=ATOL)


def test_jacobian_rejects_bad_joint_values():
    """A joint vector of the wrong length or with NaN raises DHKinError naming q."""
    robot = models.puma560()
    with pytest.raises(DHKinError, match="shape"):
        robot.jacobian(np.zeros(5))
    with pytest.raises(DHKinError, match="finite"):
        robot.jacobian([0, 0, np.nan, 0, 0, 0])


@st.composite
def random_robots(draw):
    """A random chain: 1–7 joints of either kind, either convention, random base and tool."""
    n = draw(st.integers(1, 7))
    kinds = "".join(draw(st.lists(st.sampled_from("RP"), min_size=n, max_size=n)))
    length = st.floats(-1.0, 1.0)
    angle = st.floats(-np.pi, np.pi)
    rows = [(draw(length), draw(angle), draw(length), draw(angle)) for _ in range(n)]
    convention = draw(st.sampled_from(["standard", "modified"]))
    base = trans_x(draw(length)) @ rot_z(draw(angle)) @ rot_x(draw(angle))
    tool = trans_z(draw(length)) @ rot_x(draw(angle)) @ trans_x(draw(length))
    return Robot.from_table(rows, joints=kinds, convention=convention, base=base, tool=tool)


@given(robot=random_robots(), seed=st.integers(0, 2**31))
def test_jacobian_matches_central_differences_for_random_chains(robot, seed):
    """Property: for any chain, both conventions, batched, J equals central differences of fk."""
    q = sample_q(robot, np.random.default_rng(seed), (3,))
    assert_allclose(robot.jacobian(q), finite_difference_jacobian(robot, q), atol=ATOL)


@given(robot=random_robots(), seed=st.integers(0, 2**31))
def test_angular_rows_of_revolute_columns_are_unit_axes(robot, seed):
    """Property: a revolute column's angular part is a unit vector, a prismatic one's is zero."""
    q = sample_q(robot, np.random.default_rng(seed))
    omega = robot.jacobian(q)[3:]
    revolute = np.array([kind == "R" for kind in robot.kinds])
    assert_allclose(np.linalg.norm(omega, axis=0), revolute.astype(float), atol=1e-12)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
@pytest.mark.parametrize("name", ["puma560", "panda", "stanford"])
def test_pose_and_jacobian_gives_fk_and_the_jacobian(name, shape):
    """dhkin.robot.pose_and_jacobian, the one NumPy Jacobian (issue 16): its pose is fk(q)
    and its Jacobian that of central differences, over leading axes (), (1,) and (2, 3)."""
    from dhkin.robot import pose_and_jacobian

    robot = models.get(name)
    q = sample_q(robot, np.random.default_rng(31), shape)
    T, J = pose_and_jacobian(robot, q)
    assert T.shape == (*shape, 4, 4)
    assert J.shape == (*shape, 6, robot.n)
    assert_allclose(T, robot.fk(q), atol=1e-14)
    assert np.array_equal(J, robot.jacobian(q))
    assert_allclose(J, finite_difference_jacobian(robot, q), atol=ATOL)
