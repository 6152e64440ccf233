r"""Rotations, homogeneous transforms, Euler/RPY angles, quaternions and axis-angle.

The chapter-2 material that the seed's chapters 3 and 4 stand on: the basic
rotations and translations that make up an A-matrix (3.10), the homogeneous
transform (3.4), its inverse, and the ZYZ Euler angles of the spherical wrist
(§4.4, the seed's eqs. 2.54–2.59).

Every function broadcasts over leading axes: an angle of shape ``(...)`` gives
matrices of shape ``(..., 4, 4)`` or ``(..., 3, 3)``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin.errors import InvalidPoseError
from dhkin.tolerances import POSE_TOL, QUATERNION_TOL, RIGID_TOL

__all__ = [
    "DEFAULT_TOL",
    "SINGULAR_TOL",
    "PoseDefects",
    "ZYZAngles",
    "check_pose",
    "homogeneous",
    "inverse",
    "is_rotation",
    "nearest_rotation",
    "pose_defects",
    "rigid_pose",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_angle",
    "rotation_from_axis_angle",
    "rotation_from_quaternion",
    "rotation_from_rpy",
    "rotation_from_zyz",
    "rotation_log",
    "trans_x",
    "trans_y",
    "trans_z",
    "translation",
    "unit_axis_rotation",
    "wrap_angle",
    "zyz_from_rotation",
]

DEFAULT_TOL = RIGID_TOL
"""Tolerance on orthonormality used by :func:`is_rotation` and :func:`check_pose`
(:data:`dhkin.tolerances.RIGID_TOL`)."""

FloatArray = npt.NDArray[np.float64]


def _rotation(axis: int, angle: npt.ArrayLike) -> FloatArray:
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    T = np.zeros((*angle.shape, 4, 4))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    T[..., axis, axis] = 1.0
    T[..., i, i] = c
    T[..., i, j] = -s
    T[..., j, i] = s
    T[..., j, j] = c
    T[..., 3, 3] = 1.0
    return T


def _translation(axis: int, distance: npt.ArrayLike) -> FloatArray:
    distance = np.asarray(distance, dtype=float)
    T = np.zeros((*distance.shape, 4, 4))
    T[..., [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    T[..., axis, 3] = distance
    return T


def rot_x(angle: npt.ArrayLike) -> FloatArray:
    r"""Homogeneous rotation :math:`\mathrm{Rot}_{x,\alpha}` about x [rad], ``(..., 4, 4)``.

    >>> rot_x(np.pi / 2)[1:3, 1:3].round(12)
    array([[ 0., -1.],
           [ 1.,  0.]])
    """
    return _rotation(0, angle)


def rot_y(angle: npt.ArrayLike) -> FloatArray:
    r"""Homogeneous rotation about y [rad], ``(..., 4, 4)``."""
    return _rotation(1, angle)


def rot_z(angle: npt.ArrayLike) -> FloatArray:
    r"""Homogeneous rotation :math:`\mathrm{Rot}_{z,\theta}` about z [rad], ``(..., 4, 4)``."""
    return _rotation(2, angle)


def trans_x(distance: npt.ArrayLike) -> FloatArray:
    r"""Homogeneous translation :math:`\mathrm{Trans}_{x,a}` along x, ``(..., 4, 4)``."""
    return _translation(0, distance)


def trans_y(distance: npt.ArrayLike) -> FloatArray:
    """Homogeneous translation along y, ``(..., 4, 4)``."""
    return _translation(1, distance)


def trans_z(distance: npt.ArrayLike) -> FloatArray:
    r"""Homogeneous translation :math:`\mathrm{Trans}_{z,d}` along z, ``(..., 4, 4)``."""
    return _translation(2, distance)


def translation(p: npt.ArrayLike) -> FloatArray:
    """Homogeneous translation by the vector ``p`` of shape ``(..., 3)``."""
    p = np.asarray(p, dtype=float)
    return homogeneous(np.broadcast_to(np.eye(3), (*p.shape[:-1], 3, 3)), p)


def homogeneous(R: npt.ArrayLike, o: npt.ArrayLike) -> FloatArray:
    r"""The homogeneous transform :math:`H = [R\ o;\ 0\ 1]` (3.4).

    Parameters
    ----------
    R : (..., 3, 3) array_like
        Rotation part.
    o : (..., 3) array_like
        Translation part; leading axes broadcast with those of ``R``.

    Returns
    -------
    T : (..., 4, 4) ndarray
    """
    R = np.asarray(R, dtype=float)
    o = np.asarray(o, dtype=float)
    shape = np.broadcast_shapes(R.shape[:-2], o.shape[:-1])
    T = np.zeros((*shape, 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = o
    T[..., 3, 3] = 1.0
    return T


def inverse(T: npt.ArrayLike) -> FloatArray:
    r"""Inverse of a rigid transform, :math:`T^{-1} = [R^T\ \ -R^T o;\ 0\ 1]`.

    Uses the transpose of the rotation, not a general matrix inverse, so the result
    is exactly rigid again.

    An array of another library than NumPy (:mod:`dhkin.xp`, issue 21) gives one of that
    library, by the same formula in array-API operations.

    >>> T = homogeneous(rot_z(0.3)[:3, :3], [1.0, 2.0, 3.0])
    >>> bool(np.allclose(inverse(T) @ T, np.eye(4)))
    True
    """
    from dhkin.ik.subproblems import _inputs

    xp, M = _inputs(T)  # NumPy's float array, or an array of another library
    if xp is np:
        R_t = np.swapaxes(M[..., :3, :3], -1, -2)
        return homogeneous(R_t, -np.einsum("...ij,...j->...i", R_t, M[..., :3, 3]))
    R_t = xp.matrix_transpose(M[..., :3, :3])
    o = -(R_t @ M[..., :3, 3:])
    top = xp.concat([R_t, o], axis=-1)
    bottom = xp.broadcast_to(xp.asarray([0.0, 0.0, 0.0, 1.0], dtype=M.dtype, device=_device(M)),
                             (*top.shape[:-2], 1, 4))
    result: FloatArray = xp.concat([top, bottom], axis=-2)
    return result


def _device(array: Any) -> Any:
    from dhkin.xp import _compat

    return _compat().device(array)


def is_rotation(R: npt.ArrayLike, tol: float = DEFAULT_TOL) -> npt.NDArray[np.bool_]:
    r"""Whether ``R`` of shape ``(..., 3, 3)`` is in SO(3): :math:`R^T R = I`, det R = +1.

    Returns a boolean array of the leading shape.
    """
    R = np.asarray(R, dtype=float)
    finite = np.all(np.isfinite(R), axis=(-2, -1))
    R = np.where(finite[..., None, None], R, 0.0)
    gram = np.swapaxes(R, -1, -2) @ R
    orthonormal = np.all(np.abs(gram - np.eye(3)) <= tol, axis=(-2, -1))
    return orthonormal & (np.linalg.det(R) > 0) & finite


def check_pose(T: npt.ArrayLike, name: str = "T", tol: float = DEFAULT_TOL, *,
               rotation_tol: float | None = None, hint: str = "") -> FloatArray:
    """Return ``T`` as a float64 ``(..., 4, 4)`` rigid transform, or raise.

    ``tol`` bounds the bottom row's deviation from ``[0, 0, 0, 1]`` and, unless
    ``rotation_tol`` is given, the largest entry of ``|RᵀR − I|``; ``hint`` is
    appended to the message of a rotation that is not orthonormal (how to accept it).

    Raises
    ------
    InvalidPoseError
        Naming the defect: the shape, a non-finite entry, a bottom row other than
        ``[0, 0, 0, 1]``, a rotation part that is not orthonormal or has det -1.
        For a batch, the message names the first offending pose.
    """
    return _checked_pose(T, name, tol, tol if rotation_tol is None else rotation_tol, hint)[0]


def rigid_pose(T: npt.ArrayLike, name: str = "T", tol: float = POSE_TOL, *,
               hint: str = "") -> tuple[FloatArray, FloatArray]:
    r"""``T`` with each rotation that is orthonormal to within ``tol`` made exactly one.

    A rotation part whose ``|RᵀR − I|`` (largest entry) exceeds :data:`DEFAULT_TOL`
    but not ``tol`` — a pose printed with few decimals — is replaced by
    :func:`nearest_rotation`; the translation is kept. Everything else is checked
    as :func:`check_pose` checks it (shape, NaN, bottom row to :data:`DEFAULT_TOL`,
    det +1).

    Parameters
    ----------
    T : (..., 4, 4) array_like
    name : str
        The argument's name for messages.
    tol : float
        Largest accepted entry of ``|RᵀR − I|`` [dimensionless]; default
        :data:`dhkin.tolerances.POSE_TOL`.
    hint : str
        Appended to the message of a rotation beyond ``tol``.

    Returns
    -------
    T : (..., 4, 4) ndarray
        The poses, projected where needed (``T`` itself where none was).
    defect : (...) ndarray
        The largest entry of ``|RᵀR − I|`` of each given rotation where it was
        projected, 0.0 where it was orthonormal to :data:`DEFAULT_TOL` and used as given.

    Examples
    --------
    >>> T = np.round(homogeneous(rotation_from_zyz(0.1, 0.2, 0.3), [1.0, 0.0, 0.0]), 6)
    >>> P, defect = rigid_pose(T)
    >>> bool(is_rotation(P[:3, :3], 1e-14)), bool(1e-9 < defect < 1e-5)
    (True, True)
    """
    if type(T) is np.ndarray and T.shape == (4, 4) and T.dtype == np.float64:
        measures = _rigidity(T.tolist())  # one pose: no array overhead
        if measures is not None and measures[0] <= DEFAULT_TOL and measures[2] > 0:
            if measures[1] <= DEFAULT_TOL:
                return T, np.zeros(())
            if measures[1] <= tol:
                T = T.copy()
                T[:3, :3] = nearest_rotation(T[:3, :3])
                return T, np.array(measures[1])
    T, gram = _checked_pose(T, name, DEFAULT_TOL, max(tol, DEFAULT_TOL), hint)
    lead = T.shape[:-2]
    if gram is None:  # one pose, rigid to DEFAULT_TOL
        return T, np.zeros(lead)
    gram = gram.reshape(lead)
    rounded = gram > DEFAULT_TOL
    if not np.any(rounded):
        return T, np.zeros(lead)
    T = T.copy()
    T[rounded, :3, :3] = nearest_rotation(T[rounded, :3, :3])
    return T, np.where(rounded, gram, 0.0)


def nearest_rotation(M: npt.ArrayLike) -> FloatArray:
    r"""The rotation nearest to each ``M`` (..., 3, 3) in the Frobenius norm (polar decomposition).

    With the singular value decomposition :math:`M = U \Sigma V^T`,

    .. math:: R = U\, \mathrm{diag}(1, 1, \det(U V^T))\, V^T,

    the orthogonal factor of :math:`M`, with det +1 (the solution of Wahba's problem).
    For an ``M`` that is already a rotation, ``R`` equals it to rounding.

    >>> bool(np.allclose(nearest_rotation(1.001 * rot_z(0.4)[:3, :3]), rot_z(0.4)[:3, :3]))
    True
    """
    M = np.asarray(M, dtype=float)
    U, _, Vt = np.linalg.svd(M)
    R = U @ Vt
    # det(U Vᵀ) = -1: flip the last singular direction, R - 2 u₃ v₃ᵀ = U diag(1, 1, -1) Vᵀ
    reflected = (np.linalg.det(R) < 0)[..., None, None]
    return np.where(reflected, R - 2.0 * U[..., :, 2:3] * Vt[..., 2:3, :], R)


def _checked_pose(T: npt.ArrayLike, name: str, tol: float, rotation_tol: float,
                  hint: str) -> tuple[FloatArray, FloatArray | None]:
    """``T`` checked (see :func:`check_pose`), and its (N,) ``|RᵀR − I|`` (None: one pose
    that is rigid to ``tol`` and ``rotation_tol``, checked without arrays)."""
    try:
        T = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidPoseError(
            f"`{name}` must be a (..., 4, 4) array of numbers: {error}."
        ) from None
    if T.ndim < 2 or T.shape[-2:] != (4, 4):
        raise InvalidPoseError(f"`{name}` must have shape (..., 4, 4), got {T.shape}.")
    if T.ndim == 2 and _is_rigid(T.tolist(), min(tol, rotation_tol)):  # no array overhead
        return T, None
    lead = T.shape[:-2]
    defects = pose_defects(T)
    if not np.all(defects.finite):
        raise InvalidPoseError(
            f"`{name}`{_where(~defects.finite.reshape(lead))} has a non-finite entry (NaN or inf)."
        )
    bad = defects.bottom_error > tol
    if np.any(bad):
        rows = T.reshape(-1, 4, 4)[np.argmax(defects.bottom_error), 3]
        raise InvalidPoseError(
            f"`{name}`{_where(bad.reshape(lead))} must have bottom row "
            f"[0, 0, 0, 1], got {rows.tolist()}."
        )
    bad = defects.gram_error > rotation_tol
    if np.any(bad):
        raise InvalidPoseError(
            f"`{name}`{_where(bad.reshape(lead))}: rotation part is not orthonormal "
            f"(|R^T R - I| = {float(np.max(defects.gram_error)):.3g} > {rotation_tol:g})"
            + (f"; {hint}" if hint else ".")
        )
    bad = defects.determinant < 0
    if np.any(bad):
        raise InvalidPoseError(
            f"`{name}`{_where(bad.reshape(lead))}: rotation part has determinant -1 "
            "(a reflection, not a rotation)."
        )
    return T, defects.gram_error


class PoseDefects(NamedTuple):
    """How far each of N poses is from a rigid transform (see :func:`pose_defects`)."""

    finite: npt.NDArray[np.bool_]
    """(N,) every entry is finite; the measures below are 0 where it is not."""
    bottom_error: FloatArray
    """(N,) largest deviation of the bottom row from [0, 0, 0, 1]."""
    gram_error: FloatArray
    """(N,) largest entry of ``|RᵀR − I|``."""
    determinant: FloatArray
    """(N,) det R (the triple product of its columns)."""


def pose_defects(T: npt.ArrayLike) -> PoseDefects:
    """Rigidity measures of the poses ``T`` (..., 4, 4), flattened to N, without raising.

    One (N,) array per matrix entry, so that every measure is a plain vectorized sum;
    :func:`check_pose` and the batch pipeline's row report both read them.
    """
    entries = np.ascontiguousarray(np.asarray(T, dtype=float).reshape(-1, 16).T)
    finite = np.all(np.isfinite(entries), axis=0)
    entries = np.where(finite, entries, np.eye(4).reshape(16, 1))
    bottom_error = np.max(np.abs(entries[12:16] - np.array([[0.0], [0.0], [0.0], [1.0]])), axis=0)
    x, y, z = entries[[0, 4, 8]], entries[[1, 5, 9]], entries[[2, 6, 10]]
    gram_error = np.max(
        np.abs([
            np.sum(x * x, axis=0) - 1.0, np.sum(y * y, axis=0) - 1.0,
            np.sum(z * z, axis=0) - 1.0, np.sum(x * y, axis=0),
            np.sum(x * z, axis=0), np.sum(y * z, axis=0),
        ]),
        axis=0,
    )
    determinant = np.sum(x * np.cross(y, z, axis=0), axis=0)
    return PoseDefects(finite, bottom_error, gram_error, determinant)


def _is_rigid(rows: list[list[float]], tol: float) -> bool:
    """Whether one pose, as nested lists, is a finite rigid transform (no messages)."""
    measures = _rigidity(rows)
    return measures is not None and measures[0] <= tol and measures[1] <= tol and measures[2] > 0


def _rigidity(rows: list[list[float]]) -> tuple[float, float, float] | None:
    """(bottom-row error, largest entry of |RᵀR − I|, det R) of one pose as nested lists;
    None where an entry is not finite. Plain floats: a single pose pays no array overhead."""
    if not all(math.isfinite(value) for row in rows for value in row):
        return None
    bottom = max(abs(rows[3][0]), abs(rows[3][1]), abs(rows[3][2]), abs(rows[3][3] - 1.0))
    (x0, y0, z0, _), (x1, y1, z1, _), (x2, y2, z2, _) = rows[0], rows[1], rows[2]
    gram = (
        x0 * x0 + x1 * x1 + x2 * x2 - 1.0, y0 * y0 + y1 * y1 + y2 * y2 - 1.0,
        z0 * z0 + z1 * z1 + z2 * z2 - 1.0, x0 * y0 + x1 * y1 + x2 * y2,
        x0 * z0 + x1 * z1 + x2 * z2, y0 * z0 + y1 * z1 + y2 * z2,
    )
    det = x0 * (y1 * z2 - y2 * z1) - x1 * (y0 * z2 - y2 * z0) + x2 * (y0 * z1 - y1 * z0)
    return bottom, max(abs(value) for value in gram), det


def _where(bad: npt.NDArray[np.bool_]) -> str:
    """`` at index (i, j)`` of the first bad entry of a batch; empty for one pose."""
    if bad.ndim == 0:
        return ""
    index = tuple(int(i) for i in np.argwhere(bad)[0])
    return f" at index {index if len(index) > 1 else index[0]}"


def wrap_angle(angle: Any) -> FloatArray:
    """Wrap angles into (-π, π].

    >>> float(wrap_angle(-np.pi)) == float(np.pi)
    True
    """
    from dhkin.ik.subproblems import _inputs

    xp, angle = _inputs(angle)  # NumPy, or the angle's array library (issue 21)
    wrapped = np.pi - xp.remainder(np.pi - angle, 2.0 * np.pi)
    return wrapped


NEAR_HALF_TURN = -0.99
r"""Below this :math:`\cos\theta` :func:`rotation_log` takes the axis from the symmetric part."""

SMALL_SINE = 1e-12
"""sin θ below which :func:`rotation_log` takes the series θ / sin θ ≈ 1 + θ²/6."""


def _sine_axis_and_cosine(R: FloatArray) -> tuple[FloatArray, FloatArray]:
    r""":math:`\tfrac12 (R - R^T)^\vee = \sin\theta\, u` (..., 3) and :math:`\cos\theta` (...)."""
    from dhkin.ik.subproblems import namespace

    sine_axis = 0.5 * namespace(R).stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    return sine_axis, 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)


def _as_matrices(R: Any) -> FloatArray:
    from dhkin.ik.subproblems import _inputs

    R = _inputs(R)[1]  # NumPy's float array, or an array of another library (issue 21)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InvalidPoseError(f"`R` must have shape (..., 3, 3), got {R.shape}.")
    return R


def rotation_angle(R: npt.ArrayLike) -> FloatArray:
    r"""The angle :math:`\theta \in [0, \pi]` of rotations ``R`` (..., 3, 3) [rad].

    .. math:: \theta = \operatorname{atan2}\!\big(\lVert \tfrac12 (R - R^T)^\vee \rVert,\
        \tfrac12 (\operatorname{tr} R - 1)\big)

    accurate for tiny angles and near π alike (an ``arccos`` of the trace is not).
    ``R`` is trusted to be a rotation (:func:`is_rotation` checks one).

    >>> round(float(rotation_angle(rot_z(0.3)[:3, :3])), 15)
    0.3
    """
    from dhkin.ik.subproblems import namespace

    sine_axis, cosine = _sine_axis_and_cosine(_as_matrices(R))
    xp = namespace(sine_axis)
    if xp is np:
        return np.arctan2(np.linalg.norm(sine_axis, axis=-1), cosine)
    return xp.atan2(xp.sqrt(xp.sum(sine_axis * sine_axis, axis=-1)), cosine)


def rotation_log(R: npt.ArrayLike) -> FloatArray:
    r"""The rotation vector :math:`\theta u = \log(R)^\vee` of rotations ``R`` (..., 3, 3).

    The inverse of :func:`rotation_from_axis_angle` (the seed's :math:`R_{k,\theta}`,
    §2.5.3): with :math:`v = \tfrac12 (R - R^T)^\vee = \sin\theta\, u` and
    :math:`\theta` of :func:`rotation_angle`,

    .. math:: \log(R)^\vee = \frac{\theta}{\sin\theta}\, v
        \qquad (\theta / \sin\theta \to 1 + \theta^2/6 \text{ as } \theta \to 0).

    Near a half turn (:math:`\cos\theta <` :data:`NEAR_HALF_TURN`) :math:`v` vanishes
    and the axis comes from the symmetric part,
    :math:`R + R^T - 2\cos\theta\, I = 2 (1 - \cos\theta)\, u u^T`: its column of
    largest diagonal entry, normalised, with the sign of :math:`v` (which is
    :math:`+u` for :math:`\theta < \pi`). At exactly π either sign is returned.

    Parameters
    ----------
    R : (..., 3, 3) array_like
        Rotation matrices, trusted to be rotations (:func:`is_rotation`).

    Returns
    -------
    (..., 3) ndarray
        Rotation vectors [rad], of norm :math:`\theta \in [0, \pi]`.

    Raises
    ------
    InvalidPoseError
        If ``R`` does not have shape (..., 3, 3).

    Examples
    --------
    >>> rotation_log(rot_x(0.5)[:3, :3]).round(12).tolist()
    [0.5, 0.0, 0.0]
    """
    R = _as_matrices(R)
    sine_axis, cosine = _sine_axis_and_cosine(R)
    sine = np.linalg.norm(sine_axis, axis=-1)
    angle = np.arctan2(sine, cosine)
    # away from π: sine_axis = sin(angle) * axis
    small = sine <= SMALL_SINE
    scale = np.where(small, 1.0 + angle**2 / 6, angle / np.where(small, 1.0, sine))
    vector = sine_axis * scale[..., None]
    near_pi = cosine < NEAR_HALF_TURN
    if np.any(near_pi):
        # from the symmetric part: R + R^T - 2 cos I = 2 (1 - cos) u u^T
        S = R[near_pi] + np.swapaxes(R[near_pi], -1, -2)
        c = cosine[near_pi]
        outer = (S - 2 * c[:, None, None] * np.eye(3)) / (2 * (1 - c))[:, None, None]
        column = np.argmax(np.diagonal(outer, axis1=-2, axis2=-1), axis=-1)
        axis = outer[np.arange(len(c)), :, column]
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        # the sign of the axis follows the skew part (sin > 0 for angle < π)
        sign = np.where(np.sum(axis * sine_axis[near_pi], axis=-1) < 0, -1.0, 1.0)
        vector[near_pi] = axis * (sign * angle[near_pi])[:, None]
    return vector


def rotation_from_zyz(phi: npt.ArrayLike, theta: npt.ArrayLike, psi: npt.ArrayLike) -> FloatArray:
    r"""Rotation :math:`R_{z,\phi} R_{y,\theta} R_{z,\psi}` of ZYZ Euler angles (seed 2.51).

    Angles broadcast; the result has shape ``(..., 3, 3)``. Its entries are those
    of the spherical wrist's :math:`R_6^3` (3.32), (4.37), with
    :math:`(\phi, \theta, \psi) = (\theta_4, \theta_5, \theta_6)`.
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (phi, theta, psi)))
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rows = [
        [cf * ct * cp - sf * sp, -cf * ct * sp - sf * cp, cf * st],
        [sf * ct * cp + cf * sp, -sf * ct * sp + cf * cp, sf * st],
        [-st * cp, st * sp, ct],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def rotation_from_rpy(roll: npt.ArrayLike, pitch: npt.ArrayLike,
                      yaw: npt.ArrayLike) -> FloatArray:
    r"""Rotation of roll, pitch, yaw angles [rad] about the fixed axes x, y, z (URDF's ``rpy``).

    .. math:: R = R_{z,\text{yaw}}\, R_{y,\text{pitch}}\, R_{x,\text{roll}}

    (the seed's §2.5.2, roll-pitch-yaw: roll about :math:`x_0` first, then pitch about
    :math:`y_0`, then yaw about :math:`z_0`). Angles broadcast; the result is ``(..., 3, 3)``.

    >>> rotation_from_rpy(0.0, 0.0, np.pi / 2).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    roll, pitch, yaw = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                             for x in (roll, pitch, yaw)))
    return (rot_z(yaw) @ rot_y(pitch) @ rot_x(roll))[..., :3, :3]


def rotation_from_quaternion(quaternion: npt.ArrayLike, *,
                             tol: float = QUATERNION_TOL) -> FloatArray:
    r"""Rotation of unit quaternions ``(..., 4)`` in the order **w, x, y, z** (scalar first).

    .. math::
        R = \begin{bmatrix}
        1 - 2(y^2 + z^2) & 2(xy - wz) & 2(xz + wy) \\
        2(xy + wz) & 1 - 2(x^2 + z^2) & 2(yz - wx) \\
        2(xz - wy) & 2(yz + wx) & 1 - 2(x^2 + y^2)
        \end{bmatrix}

    A quaternion whose norm is within ``tol`` of 1 (one printed with few decimals) is
    normalised first; any other is an error. Note that scipy's
    ``Rotation.from_quat`` takes x, y, z, w unless given ``scalar_first=True``.

    Raises
    ------
    InvalidPoseError
        The shape is not ``(..., 4)``, an entry is not finite, or the norm is not 1
        to within ``tol`` (default :data:`dhkin.tolerances.QUATERNION_TOL`).

    >>> rotation_from_quaternion([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    quaternion = _numbers(quaternion, "quaternion", 4)
    norm = np.linalg.norm(quaternion, axis=-1)
    off = np.abs(norm - 1.0) > tol
    if np.any(off):
        raise InvalidPoseError(
            f"`quaternion`{_where(off)} must have norm 1 (w, x, y, z), got "
            f"{float(norm[off].flat[0]):.6g}; norms within {tol:g} of 1 are normalised."
        )
    w, x, y, z = np.moveaxis(quaternion / norm[..., None], -1, 0)
    rows = [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def rotation_from_axis_angle(axis: npt.ArrayLike, angle: npt.ArrayLike) -> FloatArray:
    r"""Rotation by ``angle`` [rad] about ``axis`` ``(..., 3)`` (right-hand rule; Rodrigues).

    .. math:: R = I + \sin\theta\, [k]_\times + (1 - \cos\theta)\, [k]_\times^2,
        \qquad k = \text{axis} / \lVert \text{axis} \rVert

    (the seed's rotation about an arbitrary axis, :math:`R_{k,\theta}`, §2.5.3). The axis
    need not be a unit vector, only non-zero; shapes broadcast with ``angle``.

    Raises
    ------
    InvalidPoseError
        The axis has the wrong shape, is not finite, or is zero.

    >>> rotation_from_axis_angle([0.0, 0.0, 2.0], np.pi / 2).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    axis = _numbers(axis, "axis", 3)
    angle = np.asarray(angle, dtype=float)
    length = np.linalg.norm(axis, axis=-1)
    zero = ~(length > 0.0)
    if np.any(zero) or not np.all(np.isfinite(angle)):
        what = "a non-zero vector" if np.any(zero) else "given with a finite angle"
        raise InvalidPoseError(f"`axis` must be {what}, got {np.asarray(axis).tolist()} "
                               f"and angle {angle.tolist()}.")
    return unit_axis_rotation(axis / length[..., None], angle)


def unit_axis_rotation(k: Any, theta: Any) -> FloatArray:
    r"""Rodrigues' :math:`\mathrm{rot}(k, \theta)` ``(..., 3, 3)`` of a *unit* axis, unchecked.

    The formula of :func:`rotation_from_axis_angle` for callers that hold unit axes
    (the IK solvers: :func:`dhkin.ik.decoupling.axis_rotation`).
    """
    from dhkin.ik.subproblems import _inputs, constant

    xp, k, theta = _inputs(k, theta)  # NumPy, or theta's array library (issue 21)
    c = xp.cos(theta)[..., None, None]
    s = xp.sin(theta)[..., None, None]
    if xp is np:
        K = np.zeros((*k.shape[:-1], 3, 3))
        K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
        K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
        eye = np.eye(3)
    else:
        zero = xp.zeros_like(k[..., 0])
        K = xp.stack([xp.stack([zero, -k[..., 2], k[..., 1]], axis=-1),
                      xp.stack([k[..., 2], zero, -k[..., 0]], axis=-1),
                      xp.stack([-k[..., 1], k[..., 0], zero], axis=-1)], axis=-2)
        eye = constant(xp, np.eye(3), k)
    outer = k[..., :, None] * k[..., None, :]
    return c * eye + s * K + (1.0 - c) * outer


def _numbers(value: npt.ArrayLike, name: str, size: int) -> FloatArray:
    """``value`` as a finite float array of shape ``(..., size)``, or InvalidPoseError."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidPoseError(f"`{name}` must be numbers of shape (..., {size}).") from None
    if array.ndim == 0 or array.shape[-1] != size:
        raise InvalidPoseError(f"`{name}` must have shape (..., {size}), got {array.shape}.")
    if not np.all(np.isfinite(array)):
        raise InvalidPoseError(f"`{name}` must be finite, got {array.tolist()}.")
    return array


class ZYZAngles(NamedTuple):
    """Both ZYZ solutions of a rotation, as returned by :func:`zyz_from_rotation`."""

    angles: FloatArray
    """``(..., 2, 3)``: rows ``(φ, θ, ψ)``, first with θ in [0, π], second with θ in [-π, 0]."""
    singular: npt.NDArray[np.bool_]
    """``(...)``: sin θ is below the tolerance; only φ + ψ (θ = 0) or φ − ψ (θ = π) is fixed."""


SINGULAR_TOL = 1e-12
"""|sin θ| below which the ZYZ angle φ is taken as given (the wrist is singular)."""


def zyz_from_rotation(
    R: Any, *, phi_singular: Any = 0.0, tol: float = SINGULAR_TOL
) -> ZYZAngles:
    r"""Both sets of ZYZ Euler angles of ``R`` (the seed's eqs. 2.54–2.59, §4.4).

    .. math::
        \theta = \operatorname{atan2}\!\left(\pm\sqrt{r_{13}^2 + r_{23}^2},\ r_{33}\right),\quad
        \phi = \operatorname{atan2}(\pm r_{23}, \pm r_{13})

    and ψ from the residual rotation :math:`R_{y,\theta}^T R_{z,\phi}^T R = R_{z,\psi}`,
    which stays exact when sin θ is tiny (the seed's ψ = atan2(r32, −r31) loses
    all digits there). Where :math:`|\sin\theta| <` ``tol`` the wrist is singular
    (§4.4: "only the sum θ4 + θ6 can be determined"): φ is set to ``phi_singular``
    and ψ absorbs the rest, so the returned angles reproduce ``R`` to within
    2 ``tol``; elsewhere to rounding.

    Parameters
    ----------
    R : (..., 3, 3) array_like
        Rotation matrices (not checked here; see :func:`check_pose`).
    phi_singular : (...) array_like, optional
        Value of φ at singular rotations, for example θ4 of a reference configuration.
    tol : float
        Threshold on sin θ below which the rotation counts as singular.

    Returns
    -------
    ZYZAngles
        ``angles`` of shape ``(..., 2, 3)`` (both rows equal where singular) and the
        ``singular`` mask, angles wrapped into (-π, π].

    Examples
    --------
    >>> R = rotation_from_zyz(0.1, 0.2, 0.3)
    >>> zyz_from_rotation(R).angles[0].round(12)
    array([0.1, 0.2, 0.3])
    """
    from dhkin.ik.subproblems import _inputs

    xp, R, phi_singular = _inputs(R, phi_singular)  # NumPy, or R's array library (issue 21)
    sin_theta = xp.hypot(R[..., 0, 2], R[..., 1, 2])
    singular = sin_theta < tol
    theta = xp.atan2(sin_theta, R[..., 2, 2])
    phi = xp.where(
        singular,
        xp.broadcast_to(phi_singular, singular.shape),
        xp.atan2(R[..., 1, 2], R[..., 0, 2]),
    )
    psi = _residual_psi(R, phi, theta)
    first = xp.stack([phi, theta, psi], axis=-1)
    second = xp.where(
        singular[..., None], first, xp.stack([phi + np.pi, -theta, psi + np.pi], axis=-1)
    )
    return ZYZAngles(wrap_angle(xp.stack([first, second], axis=-2)), singular)


def _residual_psi(R: FloatArray, phi: FloatArray, theta: FloatArray) -> FloatArray:
    r"""ψ with :math:`R_{z,\psi} = R_{y,\theta}^T R_{z,\phi}^T R`: atan2 of its (1,0), (0,0)."""
    from dhkin.ik.subproblems import namespace

    xp = namespace(R)
    cf, sf = xp.cos(phi), xp.sin(phi)
    ct, st = xp.cos(theta), xp.sin(theta)
    # rows 0 and 1 of R_z(phi)^T R
    m0 = cf[..., None] * R[..., 0, :] + sf[..., None] * R[..., 1, :]
    m1 = -sf[..., None] * R[..., 0, :] + cf[..., None] * R[..., 1, :]
    # row 0 of R_y(theta)^T M is ct*m0 - st*m2; row 1 is m1
    m2 = R[..., 2, :]
    n0 = ct[..., None] * m0 - st[..., None] * m2
    return xp.atan2(m1[..., 0], n0[..., 0])
