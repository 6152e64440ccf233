"""Kinematic decoupling (dhkin.ik.decoupling): the wrist centre (4.10) and ZYZ wrist angles."""

import numpy as np
import pytest

from dhkin import Robot, models
from dhkin.ik.decoupling import (
    axis_rotation,
    offset_centre,
    wrist_angles,
    wrist_centre,
    wrist_frame,
    wrist_tilt,
)
from dhkin.ik.structure import chain_of, closed_form, wrist_offset
from dhkin.transforms import inverse


def test_wrist_centre_is_o_minus_d6_R_k():
    """For the articulated arm (tool = frame 6) the wrist centre is o − d6 R k (4.10)."""
    d6 = 0.1
    robot = models.articulated(d6=d6)
    plan = closed_form(robot)
    T = robot.fk(np.array([[0.2, 0.5, -0.7, 0.3, 0.9, -0.4]]))
    centre = wrist_centre(T @ inverse(plan.chain.M), plan.point)
    np.testing.assert_allclose(centre[0], T[0, :3, 3] - d6 * T[0, :3, 2], atol=1e-14)


@pytest.mark.parametrize("shape", [(1,), (2, 3)])
def test_wrist_angles_round_trip(shape):
    """Angles from wrist_angles rebuild the rotation, both solutions, over leading axes."""
    rng = np.random.default_rng(9)
    h4, h5, h6 = np.array([0, 0, 1.0]), np.array([0, 1.0, 0]), np.array([1.0, 0, 0])
    F, beta = wrist_frame(h4, h5, h6)
    angles = rng.uniform(-np.pi, np.pi, size=(*shape, 3))
    R = (axis_rotation(h4, angles[..., 0]) @ axis_rotation(h5, angles[..., 1])
         @ axis_rotation(h6, angles[..., 2]))
    found, singular, _ = wrist_angles(R, F, beta, np.zeros(shape))
    assert found.shape == (*shape, 2, 3)
    assert not singular.any()
    for row in range(2):
        a = found[..., row, :]
        rebuilt = (axis_rotation(h4, a[..., 0]) @ axis_rotation(h5, a[..., 1])
                   @ axis_rotation(h6, a[..., 2]))
        np.testing.assert_allclose(rebuilt, R, atol=1e-12)


def test_singular_wrist_takes_theta4_given():
    """At θ5 = 0 only θ4 + θ6 is fixed: θ4 is the value given, θ6 the rest (§4.4)."""
    h4, h5 = np.array([0, 0, 1.0]), np.array([0, 1.0, 0])
    F, beta = wrist_frame(h4, h5, h4)
    R = axis_rotation(h4, 0.9)
    found, singular, _ = wrist_angles(R[None], F, beta, np.array([0.3]))
    assert singular[0]
    np.testing.assert_allclose(found[0, 0], [0.3, 0.0, 0.6], atol=1e-12)


def _tilted_axes(rng: np.random.Generator, tilt4: float, tilt6: float):
    """Unit axes h4, h5, h6 with h5 off perpendicular to h4 by ``tilt4`` and h6 off
    perpendicular to h5 by ``tilt6`` [rad], in random directions."""
    h4 = rng.normal(size=3)
    h4 /= np.linalg.norm(h4)
    side = np.cross(h4, rng.normal(size=3))
    side /= np.linalg.norm(side)
    h5 = np.cos(tilt4) * side + np.sin(tilt4) * h4
    across = np.cross(h5, rng.normal(size=3))
    across /= np.linalg.norm(across)
    h6 = np.cos(tilt6) * across + np.sin(tilt6) * h5
    return h4, h5, h6


@pytest.mark.parametrize(("tilt4", "tilt6"), [(1e-9, -1e-9), (1.8e-9, 1.8e-9), (-1e-7, 3e-8),
                                              (1e-3, 2e-3), (0.2, -0.1)])
def test_wrist_angles_of_a_tilted_wrist_rebuild_the_rotation(tilt4, tilt6):
    """Twists off 90° (a file printing π/2 as 1.570796325, issue 14): with wrist_tilt the
    angles rebuild the rotation to rounding, both solutions, for any tilt; the tilt's sines
    are the dot products of consecutive axes."""
    rng = np.random.default_rng(31)
    h4, h5, h6 = _tilted_axes(rng, tilt4, tilt6)
    tilt = wrist_tilt(h4, h5, h6)
    np.testing.assert_allclose(tilt, [np.sin(tilt4), np.sin(tilt6)], rtol=1e-6)
    F, beta = wrist_frame(h4, h5, h6)
    np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-15)
    angles = rng.uniform(-3.0, 3.0, size=(200, 3))
    R = (axis_rotation(h4, angles[:, 0]) @ axis_rotation(h5, angles[:, 1])
         @ axis_rotation(h6, angles[:, 2]))
    found, singular, _ = wrist_angles(R, F, beta, np.zeros(200), tilt)
    assert not singular.any()
    for row in range(2):
        a = found[:, row]
        rebuilt = (axis_rotation(h4, a[:, 0]) @ axis_rotation(h5, a[:, 1])
                   @ axis_rotation(h6, a[:, 2]))
        np.testing.assert_allclose(rebuilt, R, atol=1e-13)
    untilted, _, _ = wrist_angles(R, F, beta, np.zeros(200))  # the tilt ignored: off by it
    assert np.max(np.abs(untilted - found)) > 0.1 * abs(tilt4 - tilt6)


def test_wrist_tilt_of_a_seed_wrist_is_zero_and_changes_nothing():
    """The seed's wrist (and one off by rounding only) has no tilt; wrist_angles with it
    gives what the plain ZYZ angles give, bit for bit."""
    h4, h5, h6 = np.array([0, 0, 1.0]), np.array([0, 1.0, 0]), np.array([1.0, 0, 0])
    assert wrist_tilt(h4, h5, h6) == (0.0, 0.0)
    assert wrist_tilt(h4, np.array([0, 1.0, 1e-13]) / np.hypot(1.0, 1e-13), h6) == (0.0, 0.0)
    rng = np.random.default_rng(4)
    R = axis_rotation(h4, rng.uniform(-3, 3, 50)) @ axis_rotation(h5, rng.uniform(-3, 3, 50))
    F, beta = wrist_frame(h4, h5, h6)
    plain, _, _ = wrist_angles(R, F, beta, np.zeros(50))
    zero, _, _ = wrist_angles(R, F, beta, np.zeros(50), (0.0, 0.0))
    assert np.array_equal(plain, zero)


def test_tilted_wrist_beyond_its_reach_has_no_solution():
    """Axes 4 and 6 of a wrist tilted by 1e-3 and -1e-3 can never line up: a rotation that
    lines them up has no solution (NaN angles), not a near miss."""
    h4, h5, h6 = _tilted_axes(np.random.default_rng(8), 1e-3, -1e-3)
    F, beta = wrist_frame(h4, h5, h6)
    normal = np.cross(h6, h4)
    onto = axis_rotation(normal / np.linalg.norm(normal), np.arccos(h6 @ h4))  # h6 to h4
    np.testing.assert_allclose(onto @ h6, h4, atol=1e-15)
    reached = onto @ axis_rotation(h6, np.array([0.0, 0.4]))  # R h6 = h4 for both
    found, _, _ = wrist_angles(reached, F, beta, np.zeros(2), wrist_tilt(h4, h5, h6))
    assert np.isnan(found[..., 1]).all()
    near = axis_rotation(h5, np.array([0.5])) @ reached[:1]  # h6 0.5 rad from h4: reached
    assert not np.isnan(wrist_angles(near, F, beta, np.zeros(1), wrist_tilt(h4, h5, h6))[0]).any()


def test_offset_centre_is_where_joints_1_to_3_put_o4():
    """A wrist centre split by d5 along axis 5: offset_centre(θ6) is o4 of the arm at q."""
    rows = np.array(models.puma560().table)
    rows[4, 2] = 2e-4  # d5
    robot = Robot.from_table(rows)
    chain = chain_of(robot)
    d, _o4, o5, miss = wrist_offset(chain)
    assert d == pytest.approx(2e-4, rel=1e-9) or d == pytest.approx(-2e-4, rel=1e-9)
    assert miss < 1e-15
    q = np.random.default_rng(2).uniform(-2, 2, size=(5, 6))
    G = robot.fk(q) @ inverse(chain.M)
    found = offset_centre(G, o5, d, chain.axes[4], chain.axes[5], q[:, 5])
    frames = robot.fk_all(q)  # o4 lies on axes 4 and 5: frame 4's origin (standard DH)
    np.testing.assert_allclose(found, frames[:, 4, :3, 3], atol=1e-14)
