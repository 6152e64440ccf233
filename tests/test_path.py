"""dhkin.path: poses along lines, arcs and waypoints; joint interpolation (issue 17.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin.errors import DHKinError, InvalidPoseError
from dhkin.path import arc, circle, interpolate, interpolate_joints, line, read, through
from dhkin.transforms import rot_x, rot_z, rotation_from_axis_angle, trans_x, trans_y, trans_z


def _angle_between(R0: np.ndarray, R1: np.ndarray) -> np.ndarray:
    """The rotation angle of R0ᵀR1 (from its trace)."""
    trace = np.trace(np.swapaxes(R0, -1, -2) @ R1, axis1=-2, axis2=-1)
    return np.arccos(np.clip((trace - 1) / 2, -1, 1))


def test_line_ends_at_both_poses_and_moves_at_constant_speed() -> None:
    """Position linear, rotation on the geodesic: equal angles and distances per step."""
    T0 = trans_x(0.2) @ rot_x(0.3)
    T1 = trans_z(1.0) @ rot_z(2.0) @ rot_x(-0.4)
    poses = line(T0, T1, 11)
    assert_allclose(poses[0], T0, atol=1e-15)
    assert_allclose(poses[-1], T1, atol=1e-12)
    angles = _angle_between(poses[:-1, :3, :3], poses[1:, :3, :3])
    assert_allclose(angles, angles[0], atol=1e-9)
    assert_allclose(angles.sum(), _angle_between(T0[:3, :3], T1[:3, :3]), atol=1e-9)
    distances = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert_allclose(distances, np.linalg.norm(T1[:3, 3] - T0[:3, 3]) / 10, atol=1e-12)


def test_interpolate_turns_about_the_fixed_axis_of_the_relative_rotation() -> None:
    """Halfway from I to a rotation of 2 rad about an axis is 1 rad about that axis; a
    rotation of exactly π is split into two quarter turns about its axis."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    T1 = np.eye(4)
    T1[:3, :3] = rotation_from_axis_angle(axis, 2.0)
    half = interpolate(np.eye(4), T1, 0.5)
    assert_allclose(half[:3, :3], rotation_from_axis_angle(axis, 1.0), atol=1e-12)
    flip = interpolate(np.eye(4), rot_x(np.pi), 0.5)
    assert_allclose(_angle_between(np.eye(3), flip[:3, :3]), np.pi / 2, atol=1e-12)
    assert_allclose(flip[:3, :3] @ flip[:3, :3], rot_x(np.pi)[:3, :3], atol=1e-12)


def test_interpolate_shapes_broadcast() -> None:
    """s of shape (), (1,) and (2, 3) give (4, 4), (1, 4, 4) and (2, 3, 4, 4)."""
    T1 = trans_y(1.0)
    assert interpolate(np.eye(4), T1, 0.5).shape == (4, 4)
    assert interpolate(np.eye(4), T1, [0.5]).shape == (1, 4, 4)
    out = interpolate(np.eye(4), T1, np.full((2, 3), 0.25))
    assert out.shape == (2, 3, 4, 4)
    assert_allclose(out[..., 1, 3], 0.25)


def test_through_visits_every_waypoint_once() -> None:
    """sum(steps) + 1 poses, the waypoints among them at the segment ends."""
    W = np.stack([np.eye(4), trans_x(1.0) @ rot_z(0.5), trans_x(1.0) @ trans_y(1.0)])
    poses = through(W, [4, 2])
    assert poses.shape == (7, 4, 4)
    assert_allclose(poses[[0, 4, 6]], W, atol=1e-12)
    with pytest.raises(DHKinError, match="`steps` must be an int or 2 ints"):
        through(W, [1, 2, 3])


def test_arc_and_circle_keep_their_distance_to_the_axis() -> None:
    """Every pose of an arc is as far from the axis as the first; the tool turns with it
    (rotate=True) or keeps its orientation; a circle ends where it begins."""
    T0 = trans_x(0.5) @ trans_z(0.3) @ rot_x(0.2)
    poses = arc(T0, [0.1, 0.0, 0.0], [0, 0, 2.0], math.pi / 3, 7)
    radius = np.linalg.norm(poses[:, :2, 3] - [0.1, 0.0], axis=1)
    assert_allclose(radius, 0.4, atol=1e-12)
    assert_allclose(poses[:, 2, 3], 0.3, atol=1e-12)
    assert_allclose(_angle_between(T0[:3, :3], poses[-1, :3, :3]), math.pi / 3, atol=1e-12)
    fixed = arc(T0, [0.1, 0.0, 0.0], [0, 0, 1], math.pi / 3, 7, rotate=False)
    assert_allclose(fixed[:, :3, :3], np.broadcast_to(T0[:3, :3], (7, 3, 3)), atol=1e-15)
    assert_allclose(fixed[:, :3, 3], poses[:, :3, 3], atol=1e-12)
    loop = circle(T0, [0, 0, 0], [0, 0, 1], 9)
    assert_allclose(loop[-1], T0, atol=1e-12)
    with pytest.raises(DHKinError, match="`axis` not zero"):
        arc(T0, [0, 0, 0], [0, 0, 0], 1.0, 3)


def test_read_takes_poses_from_npy_and_csv(tmp_path) -> None:
    """Files as dhkin batch reads them: (N, 4, 4) .npy, or CSV rows of 16 numbers."""
    robot = dhkin.models.puma560()
    poses = line(robot.fk(np.full(6, 0.2)), robot.fk(np.full(6, 0.4)), 5)
    np.save(tmp_path / "p.npy", poses)
    assert_allclose(read(tmp_path / "p.npy"), poses, atol=1e-15)
    text = "\n".join(",".join(repr(float(v)) for v in row) for row in poses.reshape(5, 16))
    (tmp_path / "p.csv").write_text("# a path\n" + text + "\n")
    assert_allclose(read(tmp_path / "p.csv"), poses, atol=1e-15)
    (tmp_path / "bad.csv").write_text(text + "\n1,2,3\n")
    with pytest.raises(DHKinError, match="row 5"):
        read(tmp_path / "bad.csv")
    skew = poses.copy()
    skew[2, 0, 0] += 0.1
    np.save(tmp_path / "skew.npy", skew)
    with pytest.raises(InvalidPoseError, match=r"skew\.npy"):
        read(tmp_path / "skew.npy")


def test_interpolate_joints_goes_the_short_way_inside_the_limits() -> None:
    """UR5 (±2π): 6.0 → -0.1 goes forward to 6.18; PUMA joint 1 (±160°): 2.7 → -2.7 must go
    the long way through 0, since the short way passes ±π outside the limits."""
    ur5 = dhkin.models.ur5()
    q = interpolate_joints(ur5, [6.0, 0, 0, 0, 0, 0], [-0.1, 0, 0, 0, 0, 0], 5)
    assert_allclose(q[-1, 0], 2 * np.pi - 0.1)
    assert np.all(np.diff(q[:, 0]) > 0)
    puma = dhkin.models.puma560()
    q = interpolate_joints(puma, [2.7, 0, 0, 0, 0, 0], [-2.7, 0, 0, 0, 0, 0], 3)
    assert_allclose(q[:, 0], [2.7, 0.0, -2.7], atol=1e-12)
    assert puma.within_limits(q).all()
    assert_allclose(puma.fk(q[-1]), puma.fk([-2.7, 0, 0, 0, 0, 0]), atol=1e-12)
    with pytest.raises(DHKinError, match="`q0`: joint 1 is 3"):
        interpolate_joints(puma, [3.0, 0, 0, 0, 0, 0], np.zeros(6), 3)
    with pytest.raises(DHKinError, match="`n` must be an integer >= 2"):
        interpolate_joints(puma, np.zeros(6), np.zeros(6), 1)


def test_bad_poses_and_counts_are_named_errors() -> None:
    """Non-rigid end poses and bad counts raise, naming the argument."""
    with pytest.raises(InvalidPoseError, match="T1"):
        line(np.eye(4), np.ones((4, 4)), 3)
    with pytest.raises(DHKinError, match="`n` must be an integer >= 2"):
        line(np.eye(4), np.eye(4), 1)
    with pytest.raises(DHKinError, match="`s` must be finite"):
        interpolate(np.eye(4), np.eye(4), np.nan)
