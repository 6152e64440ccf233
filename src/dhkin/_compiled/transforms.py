r"""Rotations and rigid transforms as tuples, compiled (numba): twins of :mod:`dhkin.transforms`.

A 3×3 rotation is a row-major 9-tuple ``(r11, r12, r13, r21, ..., r33)``; a rigid
transform is its top three rows, a row-major 12-tuple. Names follow the NumPy
functions they mirror (:func:`dhkin.transforms.unit_axis_rotation`,
:func:`~dhkin.transforms.wrap_angle`, :func:`~dhkin.transforms.zyz_from_rotation`,
:func:`~dhkin.transforms.inverse`), or say what they compute (``transposed_product``
is :math:`A^T B`).
"""

from __future__ import annotations

import math
from typing import Any

from dhkin.transforms import NEAR_HALF_TURN, SMALL_SINE

__all__ = [
    "axis_rotation_of",
    "inverse",
    "inverse_rotate_vector",
    "is_rigid",
    "product_transposed",
    "rotate_vector",
    "rotation_at",
    "rotation_log",
    "rotation_product",
    "transform_product",
    "transposed_product",
    "unit_axis_rotation",
    "wrap_angle",
    "zyz_arguments",
    "zyz_from_rotation",
    "zyz_trig",
]

INLINE = ("axis_rotation_of", "zyz_arguments", "zyz_trig")
"""Inlined into their callers at numba's level (:func:`dhkin._compiled.compile_functions`),
as the kernels that had them as their own functions did."""

Vector = tuple[float, float, float]
Matrix = tuple[float, float, float, float, float, float, float, float, float]
Rows = tuple[float, float, float, float, float, float, float, float, float, float, float, float]

TWO_PI = 2.0 * math.pi



def rotation_at(c: Any, i: int) -> Matrix:
    """The 3×3 matrix stored row-major at ``c[i:i + 9]``."""
    return (c[i], c[i + 1], c[i + 2], c[i + 3], c[i + 4], c[i + 5], c[i + 6], c[i + 7], c[i + 8])


def unit_axis_rotation(k: Any, theta: float) -> Matrix:
    r"""Rodrigues' :math:`\mathrm{rot}(k, \theta)` of a unit axis k."""
    return axis_rotation_of(k, math.cos(theta), math.sin(theta))


def axis_rotation_of(k: Any, c: float, s: float) -> Matrix:
    r""":func:`unit_axis_rotation` of the angle whose cosine c and sine s are given."""
    t = 1.0 - c
    return (c + t * k[0] * k[0], t * k[0] * k[1] - s * k[2], t * k[0] * k[2] + s * k[1],
            t * k[1] * k[0] + s * k[2], c + t * k[1] * k[1], t * k[1] * k[2] - s * k[0],
            t * k[2] * k[0] - s * k[1], t * k[2] * k[1] + s * k[0], c + t * k[2] * k[2])


def rotation_product(A: Any, B: Any) -> Matrix:
    """A B."""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
            A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
            A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
            A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


def transposed_product(A: Any, B: Any) -> Matrix:
    """A^T B."""
    return (A[0] * B[0] + A[3] * B[3] + A[6] * B[6],
            A[0] * B[1] + A[3] * B[4] + A[6] * B[7],
            A[0] * B[2] + A[3] * B[5] + A[6] * B[8],
            A[1] * B[0] + A[4] * B[3] + A[7] * B[6],
            A[1] * B[1] + A[4] * B[4] + A[7] * B[7],
            A[1] * B[2] + A[4] * B[5] + A[7] * B[8],
            A[2] * B[0] + A[5] * B[3] + A[8] * B[6],
            A[2] * B[1] + A[5] * B[4] + A[8] * B[7],
            A[2] * B[2] + A[5] * B[5] + A[8] * B[8])


def product_transposed(A: Any, B: Any) -> Matrix:
    """A B^T."""
    return (A[0] * B[0] + A[1] * B[1] + A[2] * B[2],
            A[0] * B[3] + A[1] * B[4] + A[2] * B[5],
            A[0] * B[6] + A[1] * B[7] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[1] + A[5] * B[2],
            A[3] * B[3] + A[4] * B[4] + A[5] * B[5],
            A[3] * B[6] + A[4] * B[7] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[1] + A[8] * B[2],
            A[6] * B[3] + A[7] * B[4] + A[8] * B[5],
            A[6] * B[6] + A[7] * B[7] + A[8] * B[8])


def rotate_vector(A: Any, v: Any) -> Vector:
    """A v."""
    return (A[0] * v[0] + A[1] * v[1] + A[2] * v[2],
            A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
            A[6] * v[0] + A[7] * v[1] + A[8] * v[2])


def inverse_rotate_vector(A: Any, v: Any) -> Vector:
    """A^T v (the inverse rotation of a rotation A)."""
    return (A[0] * v[0] + A[3] * v[1] + A[6] * v[2],
            A[1] * v[0] + A[4] * v[1] + A[7] * v[2],
            A[2] * v[0] + A[5] * v[1] + A[8] * v[2])


def wrap_angle(x: float) -> float:
    """x wrapped into (-π, π]; values already there (most atan2 results) pass untouched."""
    if -math.pi < x <= math.pi:
        return x
    return math.pi - (math.pi - x) % TWO_PI


def zyz_from_rotation(X: Any, phi_singular: float, tol: float) -> tuple[float, float, float, float]:
    """(φ, θ, ψ, sin θ) of X = R_z(φ) R_y(θ) R_z(ψ), the first solution (θ in [0, π]);
    φ = ``phi_singular`` where sin θ < ``tol`` (the seed's (2.54)–(2.59))."""
    sin_t = math.sqrt(X[2] * X[2] + X[5] * X[5])
    theta = math.atan2(sin_t, X[8])
    phi = phi_singular if sin_t < tol else math.atan2(X[5], X[2])
    m1, n0 = zyz_arguments(X, phi, sin_t, tol)[4:]
    return phi, theta, math.atan2(m1, n0), sin_t


def zyz_arguments(X: Any, phi: float, sin_t: float, tol: float
                  ) -> tuple[float, float, float, float, float, float]:
    """What :func:`zyz_from_rotation` takes the atan2 of, given its φ and sin θ: (cos φ,
    sin φ) as it uses them (X's over sin θ, or of φ where sin θ < ``tol``), θ's
    (X[8], sin θ) over their length, and ψ's (m1, n0), in that order."""
    rho = math.sqrt(sin_t * sin_t + X[8] * X[8])
    ct, st = X[8] / rho, sin_t / rho
    if sin_t < tol:
        cf, sf = math.cos(phi), math.sin(phi)
    else:
        cf, sf = X[2] / sin_t, X[5] / sin_t
    m0 = cf * X[0] + sf * X[3]
    m1 = -sf * X[0] + cf * X[3]
    return cf, sf, ct, st, m1, ct * m0 - st * X[6]


def zyz_trig(X: Any, phi: float, sin_t: float, tol: float
             ) -> tuple[float, float, float, float, float, float]:
    """The cosines and sines (cφ, sφ, cθ, sθ, cψ, sψ) of the angles of
    :func:`zyz_from_rotation` (whose φ and sin θ are given), without a sine or cosine
    call where sin θ ≥ ``tol``: each atan2's arguments over their length
    (:func:`zyz_arguments`). Each pair points along its angle to rounding and has length 1
    to a few ulps."""
    cf, sf, ct, st, m1, n0 = zyz_arguments(X, phi, sin_t, tol)
    h = math.sqrt(m1 * m1 + n0 * n0)
    if h > 0.0:
        return cf, sf, ct, st, n0 / h, m1 / h
    return cf, sf, ct, st, 1.0, 0.0


def rotation_log(M: Any) -> Vector:
    r"""The rotation vector :math:`\log(M)^\vee` of a rotation M, angle in [0, π].

    Away from π from the skew part, :math:`(M - M^T)^\vee / 2 = \sin\theta\,\hat k`;
    below :data:`NEAR_HALF_TURN` the axis from the symmetric part,
    :math:`M + M^T - 2\cos\theta\, I = 2(1 - \cos\theta)\,\hat k \hat k^T` (its largest
    diagonal column), signed by the skew part.
    """
    vx = 0.5 * (M[7] - M[5])
    vy = 0.5 * (M[2] - M[6])
    vz = 0.5 * (M[3] - M[1])
    sine = math.sqrt(vx * vx + vy * vy + vz * vz)
    cosine = 0.5 * (M[0] + M[4] + M[8] - 1.0)
    angle = math.atan2(sine, cosine)
    if cosine >= NEAR_HALF_TURN:
        factor = angle / sine if sine > SMALL_SINE else 1.0 + angle * angle / 6.0
        return (vx * factor, vy * factor, vz * factor)
    denominator = 2.0 * (1.0 - cosine)
    best, column = -1.0, 0
    for c in range(3):
        value = (2.0 * M[4 * c] - 2.0 * cosine) / denominator
        if value > best:
            best, column = value, c
    ax = (M[column] + M[3 * column] - (2.0 * cosine if column == 0 else 0.0)) / denominator
    ay = (M[3 + column] + M[3 * column + 1] - (2.0 * cosine if column == 1 else 0.0)) / denominator
    az = (M[6 + column] + M[3 * column + 2] - (2.0 * cosine if column == 2 else 0.0)) / denominator
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    sign = -1.0 if ax * vx + ay * vy + az * vz < 0.0 else 1.0
    return (ax / norm * sign * angle, ay / norm * sign * angle, az / norm * sign * angle)


def is_rigid(T: Any, n: int, tol: float) -> bool:
    """Whether ``T[n]`` (4, 4) is a finite rigid transform to within ``tol``: the bottom
    row, the largest entry of ``|RᵀR − I|``, det R > 0 (:func:`dhkin.transforms.check_pose`)."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[n, i, j]):
                return False
    if abs(T[n, 3, 0]) > tol or abs(T[n, 3, 1]) > tol or abs(T[n, 3, 2]) > tol:
        return False
    if abs(T[n, 3, 3] - 1.0) > tol:
        return False
    for i in range(3):
        for j in range(3):
            g = T[n, 0, i] * T[n, 0, j] + T[n, 1, i] * T[n, 1, j] + T[n, 2, i] * T[n, 2, j]
            if abs(g - (1.0 if i == j else 0.0)) > tol:
                return False
    det = (T[n, 0, 0] * (T[n, 1, 1] * T[n, 2, 2] - T[n, 1, 2] * T[n, 2, 1])
           - T[n, 0, 1] * (T[n, 1, 0] * T[n, 2, 2] - T[n, 1, 2] * T[n, 2, 0])
           + T[n, 0, 2] * (T[n, 1, 0] * T[n, 2, 1] - T[n, 1, 1] * T[n, 2, 0]))
    return det > 0


def inverse(T: Any) -> Rows:
    """Inverse of a rigid transform given as its top three rows: (Rᵀ, −Rᵀ p)."""
    return (T[0], T[4], T[8], -(T[0] * T[3] + T[4] * T[7] + T[8] * T[11]),
            T[1], T[5], T[9], -(T[1] * T[3] + T[5] * T[7] + T[9] * T[11]),
            T[2], T[6], T[10], -(T[2] * T[3] + T[6] * T[7] + T[10] * T[11]))


def transform_product(A: Any, B: Any) -> Rows:
    """Product of two rigid transforms given as their top three rows (12-tuples)."""
    return (A[0] * B[0] + A[1] * B[4] + A[2] * B[8],
            A[0] * B[1] + A[1] * B[5] + A[2] * B[9],
            A[0] * B[2] + A[1] * B[6] + A[2] * B[10],
            A[0] * B[3] + A[1] * B[7] + A[2] * B[11] + A[3],
            A[4] * B[0] + A[5] * B[4] + A[6] * B[8],
            A[4] * B[1] + A[5] * B[5] + A[6] * B[9],
            A[4] * B[2] + A[5] * B[6] + A[6] * B[10],
            A[4] * B[3] + A[5] * B[7] + A[6] * B[11] + A[7],
            A[8] * B[0] + A[9] * B[4] + A[10] * B[8],
            A[8] * B[1] + A[9] * B[5] + A[10] * B[9],
            A[8] * B[2] + A[9] * B[6] + A[10] * B[10],
            A[8] * B[3] + A[9] * B[7] + A[10] * B[11] + A[11])
