r"""Rotations, homogeneous transforms and ZYZ Euler angles.

The chapter-2 material that the seed's chapters 3 and 4 stand on: the basic
rotations and translations that make up an A-matrix (3.10), the homogeneous
transform (3.4), its inverse, and the ZYZ Euler angles of the spherical wrist
(§4.4, the seed's eqs. 2.54–2.59).

Every function broadcasts over leading axes: an angle of shape ``(...)`` gives
matrices of shape ``(..., 4, 4)`` or ``(..., 3, 3)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin.errors import InvalidPoseError
from dhkin.tolerances import POSE_TOL

__all__ = [
    "DEFAULT_TOL",
    "SINGULAR_TOL",
    "PoseDefects",
    "ZYZAngles",
    "check_pose",
    "homogeneous",
    "inverse",
    "is_rotation",
    "pose_defects",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_from_zyz",
    "trans_x",
    "trans_y",
    "trans_z",
    "translation",
    "wrap_angle",
    "zyz_from_rotation",
]

DEFAULT_TOL = POSE_TOL
"""Tolerance on orthonormality used by :func:`is_rotation` and :func:`check_pose`
(:data:`dhkin.tolerances.POSE_TOL`)."""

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

    >>> T = homogeneous(rot_z(0.3)[:3, :3], [1.0, 2.0, 3.0])
    >>> bool(np.allclose(inverse(T) @ T, np.eye(4)))
    True
    """
    T = np.asarray(T, dtype=float)
    R_t = np.swapaxes(T[..., :3, :3], -1, -2)
    return homogeneous(R_t, -np.einsum("...ij,...j->...i", R_t, T[..., :3, 3]))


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


def check_pose(T: npt.ArrayLike, name: str = "T", tol: float = DEFAULT_TOL) -> FloatArray:
    """Return ``T`` as a float64 ``(..., 4, 4)`` rigid transform, or raise.

    Raises
    ------
    InvalidPoseError
        Naming the defect: the shape, a non-finite entry, a bottom row other than
        ``[0, 0, 0, 1]``, a rotation part that is not orthonormal or has det -1.
        For a batch, the message names the first offending pose.
    """
    try:
        T = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidPoseError(
            f"`{name}` must be a (..., 4, 4) array of numbers: {error}."
        ) from None
    if T.ndim < 2 or T.shape[-2:] != (4, 4):
        raise InvalidPoseError(f"`{name}` must have shape (..., 4, 4), got {T.shape}.")
    if T.ndim == 2 and _is_rigid(T.tolist(), tol):  # one valid pose: no array overhead
        return T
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
    bad = defects.gram_error > tol
    if np.any(bad):
        raise InvalidPoseError(
            f"`{name}`{_where(bad.reshape(lead))}: rotation part is not orthonormal "
            f"(|R^T R - I| = {float(np.max(defects.gram_error)):.3g} > {tol:g})."
        )
    bad = defects.determinant < 0
    if np.any(bad):
        raise InvalidPoseError(
            f"`{name}`{_where(bad.reshape(lead))}: rotation part has determinant -1 "
            "(a reflection, not a rotation)."
        )
    return T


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
    if not all(math.isfinite(value) for row in rows for value in row):
        return False
    if max(abs(rows[3][0]), abs(rows[3][1]), abs(rows[3][2]), abs(rows[3][3] - 1.0)) > tol:
        return False
    (x0, y0, z0, _), (x1, y1, z1, _), (x2, y2, z2, _) = rows[0], rows[1], rows[2]
    gram = (
        x0 * x0 + x1 * x1 + x2 * x2 - 1.0, y0 * y0 + y1 * y1 + y2 * y2 - 1.0,
        z0 * z0 + z1 * z1 + z2 * z2 - 1.0, x0 * y0 + x1 * y1 + x2 * y2,
        x0 * z0 + x1 * z1 + x2 * z2, y0 * z0 + y1 * z1 + y2 * z2,
    )
    if max(abs(value) for value in gram) > tol:
        return False
    det = x0 * (y1 * z2 - y2 * z1) - x1 * (y0 * z2 - y2 * z0) + x2 * (y0 * z1 - y1 * z0)
    return det > 0


def _where(bad: npt.NDArray[np.bool_]) -> str:
    """`` at index (i, j)`` of the first bad entry of a batch; empty for one pose."""
    if bad.ndim == 0:
        return ""
    index = tuple(int(i) for i in np.argwhere(bad)[0])
    return f" at index {index if len(index) > 1 else index[0]}"


def wrap_angle(angle: npt.ArrayLike) -> FloatArray:
    """Wrap angles into (-π, π].

    >>> float(wrap_angle(-np.pi)) == float(np.pi)
    True
    """
    angle = np.asarray(angle, dtype=float)
    wrapped = np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
    return wrapped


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


class ZYZAngles(NamedTuple):
    """Both ZYZ solutions of a rotation, as returned by :func:`zyz_from_rotation`."""

    angles: FloatArray
    """``(..., 2, 3)``: rows ``(φ, θ, ψ)``, first with θ in [0, π], second with θ in [-π, 0]."""
    singular: npt.NDArray[np.bool_]
    """``(...)``: sin θ is below the tolerance; only φ + ψ (θ = 0) or φ − ψ (θ = π) is fixed."""


SINGULAR_TOL = 1e-12
"""|sin θ| below which the ZYZ angle φ is taken as given (the wrist is singular)."""


def zyz_from_rotation(
    R: npt.ArrayLike, *, phi_singular: npt.ArrayLike = 0.0, tol: float = SINGULAR_TOL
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
    R = np.asarray(R, dtype=float)
    sin_theta = np.hypot(R[..., 0, 2], R[..., 1, 2])
    singular = sin_theta < tol
    theta = np.arctan2(sin_theta, R[..., 2, 2])
    phi = np.where(
        singular,
        np.broadcast_to(np.asarray(phi_singular, dtype=float), singular.shape),
        np.arctan2(R[..., 1, 2], R[..., 0, 2]),
    )
    psi = _residual_psi(R, phi, theta)
    first = np.stack([phi, theta, psi], axis=-1)
    second = np.where(
        singular[..., None], first, np.stack([phi + np.pi, -theta, psi + np.pi], axis=-1)
    )
    return ZYZAngles(wrap_angle(np.stack([first, second], axis=-2)), singular)


def _residual_psi(R: FloatArray, phi: FloatArray, theta: FloatArray) -> FloatArray:
    r"""ψ with :math:`R_{z,\psi} = R_{y,\theta}^T R_{z,\phi}^T R`: atan2 of its (1,0), (0,0)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    # rows 0 and 1 of R_z(phi)^T R
    m0 = cf[..., None] * R[..., 0, :] + sf[..., None] * R[..., 1, :]
    m1 = -sf[..., None] * R[..., 0, :] + cf[..., None] * R[..., 1, :]
    # row 0 of R_y(theta)^T M is ct*m0 - st*m2; row 1 is m1
    m2 = R[..., 2, :]
    n0 = ct[..., None] * m0 - st[..., None] * m2
    return np.arctan2(m1[..., 0], n0[..., 0])
