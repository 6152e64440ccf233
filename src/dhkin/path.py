r"""Making paths: poses along lines, arcs and waypoints; joint-space interpolation.

The poses these functions return are what :meth:`dhkin.Robot.ik_path` follows
(:mod:`dhkin.ik.path`). Between two poses the position moves on the straight line
and the rotation on the geodesic of SO(3), at constant speed in both:

.. math:: p(s) = p_0 + s\,(p_1 - p_0), \qquad
          R(s) = R_0 \exp\!\big(s \log(R_0^\mathsf{T} R_1)\big), \qquad s \in [0, 1]

(the rotation about the fixed axis of :math:`R_0^\mathsf{T} R_1` by the fraction s of
its angle, seed §2.5.3; for an angle of exactly π, one of the two shortest ways).

Examples
--------
>>> import numpy as np, dhkin
>>> from dhkin.transforms import rot_z
>>> poses = dhkin.path.line(np.eye(4), rot_z(np.pi / 2) @ dhkin.transforms.trans_x(1.0), 3)
>>> poses.shape
(3, 4, 4)
>>> poses[1, :3, 3].round(12) + 0.0  # halfway, turned by π/4
array([0. , 0.5, 0. ])
>>> float(np.degrees(np.arctan2(poses[1, 1, 0], poses[1, 0, 0])).round(9))
45.0
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import (
    as_flag,
    as_float_array,
    as_joint_values,
    as_transform,
    as_vector3,
)
from dhkin.errors import DHKinError
from dhkin.tolerances import POSE_TOL
from dhkin.transforms import rigid_pose, rotation_log, unit_axis_rotation

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["arc", "circle", "interpolate", "interpolate_joints", "line", "read", "through"]

FloatArray = npt.NDArray[np.float64]


def _axis_angle(R: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit axis (..., 3) and angle in [0, π] (...) of rotations R (..., 3, 3): the rotation
    vector of :func:`dhkin.transforms.rotation_log` (exact near π as near 0) split into its
    direction and norm; the axis of no rotation is z."""
    vector = rotation_log(R)
    angle = np.linalg.norm(vector, axis=-1)
    axis = np.where(angle[..., None] > 0, vector / np.where(angle > 0, angle, 1.0)[..., None],
                    np.array([0.0, 0.0, 1.0]))
    return axis, angle


def interpolate(T0: npt.ArrayLike, T1: npt.ArrayLike, s: npt.ArrayLike) -> FloatArray:
    r"""Poses at fractions ``s`` of the way from ``T0`` to ``T1``.

    Position on the straight line, rotation on the geodesic of SO(3) (see the
    module's text); ``s = 0`` gives ``T0`` and ``s = 1`` gives ``T1``.

    Parameters
    ----------
    T0, T1 : (..., 4, 4) array_like
        The end poses (rigid transforms).
    s : (...) array_like
        Fractions of the way [dimensionless]; values outside [0, 1] extrapolate.

    Returns
    -------
    T : (..., 4, 4) ndarray
        Leading shape: ``T0``, ``T1`` and ``s`` broadcast.

    Raises
    ------
    InvalidPoseError
        ``T0`` or ``T1`` is not a rigid transform.

    Examples
    --------
    >>> from dhkin.transforms import rot_x, trans_z
    >>> T = interpolate(np.eye(4), trans_z(2.0) @ rot_x(1.0), [0.0, 0.25, 1.0])
    >>> T[:, 2, 3].round(12) + 0.0, float(np.arctan2(T[1, 2, 1], T[1, 1, 1]).round(12))
    (array([0. , 0.5, 2. ]), 0.25)
    """
    T0 = as_transform(T0, "T0")
    T1 = as_transform(T1, "T1")
    s = as_float_array(s, "s")
    if not np.isfinite(s).all():
        raise DHKinError("`s` must be finite.")
    axis, angle = _axis_angle(np.swapaxes(T0[..., :3, :3], -1, -2) @ T1[..., :3, :3])
    shape = np.broadcast_shapes(T0.shape[:-2], T1.shape[:-2], s.shape)
    out = np.zeros((*shape, 4, 4))
    turn = unit_axis_rotation(axis, s * angle)
    out[..., :3, :3] = T0[..., :3, :3] @ turn
    out[..., :3, 3] = T0[..., :3, 3] + s[..., None] * (T1[..., :3, 3] - T0[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def line(T0: npt.ArrayLike, T1: npt.ArrayLike, n: int) -> FloatArray:
    """``n`` poses evenly spaced from ``T0`` to ``T1``, both included (:func:`interpolate`).

    Parameters
    ----------
    T0, T1 : (4, 4) array_like
    n : int
        Number of poses, at least 2.

    Returns
    -------
    T : (n, 4, 4) ndarray

    Examples
    --------
    >>> from dhkin.transforms import trans_x
    >>> line(np.eye(4), trans_x(1.0), 5)[:, 0, 3]
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    count = _count(n, "n", 2)
    T0, T1 = _one_pose(T0, "T0"), _one_pose(T1, "T1")
    return interpolate(T0, T1, np.linspace(0.0, 1.0, count))


def through(waypoints: npt.ArrayLike, steps: int | Sequence[int]) -> FloatArray:
    """Poses along the straight segments between consecutive ``waypoints``.

    Each segment is cut into ``steps`` equal pieces (:func:`interpolate`); each
    waypoint appears once, so the result has ``sum(steps) + 1`` poses.

    Parameters
    ----------
    waypoints : (K, 4, 4) array_like
        K >= 2 poses.
    steps : int or sequence of K - 1 int
        Pieces per segment, at least 1.

    Returns
    -------
    T : (sum(steps) + 1, 4, 4) ndarray

    Examples
    --------
    >>> from dhkin.transforms import trans_x, trans_y
    >>> T = through([np.eye(4), trans_x(1.0), trans_x(1.0) @ trans_y(1.0)], [2, 1])
    >>> T[:, :2, 3]
    array([[0. , 0. ],
           [0.5, 0. ],
           [1. , 0. ],
           [1. , 1. ]])
    """
    W = as_transform(waypoints, "waypoints")
    if W.ndim != 3 or W.shape[0] < 2:
        raise DHKinError(f"`waypoints` must have shape (K, 4, 4) with K >= 2, got {W.shape}.")
    K = W.shape[0]
    if isinstance(steps, (int, np.integer)) and not isinstance(steps, bool):
        pieces = np.full(K - 1, _count(steps, "steps", 1))
    else:
        pieces = np.array([_count(value, "steps", 1) for value in steps], dtype=np.int64) \
            if isinstance(steps, Sequence) else np.array([], dtype=np.int64)
        if pieces.shape != (K - 1,):
            raise DHKinError(f"`steps` must be an int or {K - 1} ints (one per segment), "
                             f"got {steps!r}.")
    segment = np.repeat(np.arange(K - 1), pieces)
    start = np.repeat(np.cumsum(pieces) - pieces, pieces)
    fraction = (np.arange(int(pieces.sum())) - start) / pieces[segment]
    inner = interpolate(W[segment], W[segment + 1], fraction)
    return np.concatenate([inner, W[-1:]], axis=0)


def arc(T0: npt.ArrayLike, center: npt.ArrayLike, axis: npt.ArrayLike, angle: float, n: int,
        *, rotate: bool = True) -> FloatArray:
    r"""``n`` poses on a circular arc: ``T0`` turned about an axis by 0 .. ``angle``.

    The axis is the line through ``center`` with direction ``axis`` (world frame);
    pose k is :math:`\text{Trans}(c)\,\text{Rot}(a, \theta_k)\,\text{Trans}(-c)\,T_0`
    with :math:`\theta_k = k\,\text{angle}/(n-1)`, so that the tool turns with the
    arc, as along a circular seam (``rotate=True``); with ``rotate=False`` only the
    position moves and the orientation stays that of ``T0``.

    Parameters
    ----------
    T0 : (4, 4) array_like
        The first pose.
    center : (3,) array_like
        A point of the axis [m].
    axis : (3,) array_like
        Its direction (any length but 0); positive angles turn by the right-hand rule.
    angle : float
        The angle of the arc [rad]; 2π for a full circle (:func:`circle`).
    n : int
        Number of poses, at least 2.

    Returns
    -------
    T : (n, 4, 4) ndarray

    Examples
    --------
    >>> from dhkin.transforms import trans_x
    >>> T = arc(trans_x(1.0), [0, 0, 0], [0, 0, 1], np.pi / 2, 3)
    >>> T[:, :2, 3].round(12) + 0.0
    array([[1.        , 0.        ],
           [0.70710678, 0.70710678],
           [0.        , 1.        ]])
    """
    T0 = _one_pose(T0, "T0")
    c = as_vector3(center, "center")
    a = as_vector3(axis, "axis")
    length = float(np.linalg.norm(a))
    if c.shape != (3,) or a.shape != (3,) or not length > 0:
        raise DHKinError(f"`center` and `axis` must be 3 numbers each, `axis` not zero; got "
                         f"{c.tolist()} and {a.tolist()}.")
    if isinstance(angle, bool) or not isinstance(angle, (int, float, np.number)) \
            or not np.isfinite(angle):
        raise DHKinError(f"`angle` must be a finite number [rad], got {angle!r}.")
    count = _count(n, "n", 2)
    theta = np.linspace(0.0, float(angle), count)
    R = unit_axis_rotation(a / length, theta)
    out = np.broadcast_to(T0, (count, 4, 4)).copy()
    out[:, :3, 3] = c + (R @ (T0[:3, 3] - c))
    if as_flag(rotate, "rotate"):
        out[:, :3, :3] = R @ T0[:3, :3]
    return out


def circle(T0: npt.ArrayLike, center: npt.ArrayLike, axis: npt.ArrayLike, n: int, *,
           rotate: bool = True) -> FloatArray:
    """``n`` poses on the full circle of :func:`arc` (angle 2π): the last pose is ``T0``.

    Examples
    --------
    >>> from dhkin.transforms import trans_x
    >>> T = circle(trans_x(0.5), [0, 0, 0], [0, 0, 1], 5)
    >>> bool(np.allclose(T[0], T[-1])), T[2, :3, 3].round(12) + 0.0
    (True, array([-0.5,  0. ,  0. ]))
    """
    return arc(T0, center, axis, 2.0 * np.pi, n, rotate=rotate)


def read(path: str | os.PathLike[str], *, pose_tol: float = POSE_TOL) -> FloatArray:
    """The poses of a file, one per row, as ``dhkin batch ik`` reads them.

    A ``.npy``/``.npz`` array (N, 4, 4) or (N, 16), a CSV or Parquet file of 16
    numbers per row (the 4x4 matrix row by row; see :mod:`dhkin.batch_io` for the
    CSV dialect). Rotations orthonormal to within ``pose_tol`` (printed decimals)
    are projected onto the nearest rotation.

    Returns
    -------
    T : (N, 4, 4) ndarray

    Raises
    ------
    DHKinError
        The file cannot be read, a row is not 16 numbers (naming the row and line),
        or a pose is not rigid (naming the file and the pose).
    """
    from dhkin.batch import describe_bad_rows
    from dhkin.batch_io import open_reader

    reader = open_reader(path, 16, names=("T", "poses"))
    try:
        chunks = list(reader.chunks(65536))
    finally:
        reader.close()
    problems: dict[int, str] = {}
    for chunk in chunks:
        problems.update(chunk.problems)
    if problems:
        raise DHKinError(f"{path}: {len(problems)} bad row(s): {describe_bad_rows(problems)}")
    values = np.concatenate([chunk.values for chunk in chunks]) if chunks else np.zeros((0, 16))
    if not values.shape[0]:
        raise DHKinError(f"{path}: no poses in the file.")
    T, _ = rigid_pose(values.reshape(-1, 4, 4), f"{path}", pose_tol)
    return np.asarray(T, dtype=float)


def interpolate_joints(robot: Robot, q0: npt.ArrayLike, q1: npt.ArrayLike,
                       n: int) -> FloatArray:
    """``n`` configurations evenly spaced from ``q0`` to ``q1`` in joint space.

    Each revolute joint goes the shortest way round to ``q1``'s angle (modulo 2π)
    that stays inside its limits, so the last row may be ``q1`` plus a multiple of
    2π on a joint (the same pose); prismatic joints go straight.

    Parameters
    ----------
    robot : Robot
    q0, q1 : (n,) array_like
        The end configurations; ``q0`` inside the joint limits.
    n : int
        Number of configurations, at least 2.

    Returns
    -------
    q : (n, robot.n) ndarray

    Raises
    ------
    DHKinError
        A bad configuration, or ``q0`` outside the limits, or a joint whose limits
        contain no angle of ``q1`` (naming it).

    Examples
    --------
    >>> import dhkin
    >>> arm = dhkin.models.ur5()
    >>> q = interpolate_joints(arm, [6.0, 0, 0, 0, 0, 0], [-0.1, 0, 0, 0, 0, 0], 3)
    >>> q[:, 0].round(6)  # 0.18 rad forward (to -0.1 + 2π), not 6.1 rad back
    array([6.      , 6.091593, 6.183185])
    """
    from dhkin.ik.path import nearest_representative

    start = as_joint_values(q0, robot.n, "q0")
    goal = as_joint_values(q1, robot.n, "q1")
    for name, value in (("q0", start), ("q1", goal)):
        if value.shape != (robot.n,):
            raise DHKinError(f"`{name}` must have shape ({robot.n},), got {value.shape}.")
    count = _count(n, "n", 2)
    low, high = robot.qlim
    outside = ~robot.within_limits(start, tol=1e-12)
    if np.any(outside):
        joint = int(np.flatnonzero(np.atleast_1d(_outside(robot, start)))[0])
        raise DHKinError(f"`q0`: joint {joint + 1} is {start[joint]:.6g}, outside its limits "
                         f"[{low[joint]:.6g}, {high[joint]:.6g}].")
    revolute = np.array([kind == "R" for kind in robot.kinds])
    end = np.where(revolute, nearest_representative(goal, start, low, high), goal)
    missing = revolute & ((end < low - 1e-12) | (end > high + 1e-12))
    if missing.any():
        joint = int(np.flatnonzero(missing)[0])
        raise DHKinError(f"`q1`: joint {joint + 1} ({goal[joint]:.6g} rad) has no equivalent "
                         f"angle inside its limits [{low[joint]:.6g}, {high[joint]:.6g}].")
    fraction = np.linspace(0.0, 1.0, count)[:, None]
    return np.asarray(start + fraction * (end - start), dtype=float)


def _outside(robot: Robot, q: FloatArray) -> Any:
    low, high = robot.qlim
    return (q < low - 1e-12) | (q > high + 1e-12)


def _count(value: Any, name: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise DHKinError(f"`{name}` must be an integer >= {least}, got {value!r}.")
    return int(value)


def _one_pose(T: Any, name: str) -> FloatArray:
    pose = as_transform(T, name)
    if pose.shape != (4, 4):
        raise DHKinError(f"`{name}` must be one (4, 4) pose, got shape {pose.shape}.")
    return pose
