r"""The Paden–Kahan subproblems, vectorized: the building blocks of closed-form IK.

Every closed form of :mod:`dhkin.ik` reduces the pose equation (4.2) to a few
geometric questions about one or two rotations about known axes [1]_, [2]_:

1. :func:`rotation_to` — the angle that turns one vector into another about an axis;
2. :func:`two_rotations` — two rotations about intersecting axes carrying a vector onto another;
3. :func:`rotation_at_distance` — the angle that brings a rotated point to a given distance
   from another point (the elbow of §4.3, (4.29));
4. :func:`rotation_in_plane` — the angle that puts a rotated vector in a given plane
   (the shoulder offset of §4.3, (4.19)–(4.28)).

Vectors have shape ``(..., 3)`` and broadcast; axes are unit vectors. Functions
with two roots return them on a new axis of length 2, with a ``valid`` mask (no
real root) and the ``margin`` by which the root condition holds (negative when it
fails, so that callers can say by how much a pose is out of reach).

References
----------
.. [1] B. Paden, *Kinematics and control of robot manipulators*, PhD thesis,
   UC Berkeley, 1986; W. Kahan, lecture notes (1983).
.. [2] A. J. Elias and J. T. Wen, "IK-Geo: Unified robot inverse kinematics using
   subproblem decomposition", *Mechanism and Machine Theory* 209 (2025).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

__all__ = [
    "DOUBLE_ROOT_TOL",
    "MARGIN_NOISE",
    "ROOT_TOL",
    "SPLIT_TOL",
    "Roots",
    "rotate",
    "rotation_at_distance",
    "rotation_in_plane",
    "rotation_to",
    "two_rotations",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

ROOT_TOL = 1e-9
"""Relative slack below which a double root is accepted (a pose on the boundary of reach)."""

DOUBLE_ROOT_TOL = 3e-8
"""Half-split [rad] below which two roots of a subproblem are one double root.

Two nearly equal roots θ = φ ± δ have δ ≈ √(2·margin / lever), and the margin is
known only to rounding (:data:`MARGIN_NOISE` of the arm's size), so a small computed
δ is noise. Where δ is below this bound, or the margin is within rounding of zero
and δ below :data:`SPLIT_TOL`, both roots are set to φ: the equation then holds to
within the margin (≲ 4e-15 of the arm's size), and the two equal solutions are
merged by :mod:`dhkin.ik.closed_form.assemble` on a pose flagged singular.
"""

MARGIN_NOISE = 16 * np.finfo(float).eps
"""Relative size of a subproblem's margin that is rounding, not geometry (3.6e-15)."""

SPLIT_TOL = 3e-7
"""Largest half-split [rad] that a margin within rounding of zero may close."""


def _snap_double(delta: FloatArray, margin: FloatArray, scale: FloatArray) -> FloatArray:
    """δ of two roots φ ± δ, with a double root (see :data:`DOUBLE_ROOT_TOL`) set to 0 or π."""
    noise = np.abs(margin) <= MARGIN_NOISE * scale
    delta = np.where((delta < DOUBLE_ROOT_TOL) | (noise & (delta < SPLIT_TOL)), 0.0, delta)
    back = np.pi - delta
    return np.where((back < DOUBLE_ROOT_TOL) | (noise & (back < SPLIT_TOL)), np.pi, delta)


class Roots(NamedTuple):
    """Two roots of a subproblem: ``theta (..., 2)``, ``valid (..., 2)``, ``margin (...)``.

    ``margin`` is the slack of the root condition in the subproblem's own units
    (for :func:`rotation_at_distance` a distance, for :func:`rotation_in_plane` a
    projection): positive with two distinct roots, about zero at a double root
    (a singular pose), negative without a real root. ``degenerate`` marks inputs
    for which every angle is a root (a point on the axis).
    """

    theta: FloatArray
    valid: BoolArray
    margin: FloatArray
    degenerate: BoolArray
    value: FloatArray
    """The quantity that must lie in ``[low, high]`` for real roots (``|e|`` or ``d``)."""
    low: FloatArray
    high: FloatArray


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    return np.einsum("...i,...i->...", u, v)


def rotate(k: npt.ArrayLike, theta: npt.ArrayLike, p: npt.ArrayLike) -> FloatArray:
    r"""Rodrigues' formula: :math:`\mathrm{rot}(k, \theta)\, p`, shapes ``(..., 3)``.

    >>> rotate([0.0, 0.0, 1.0], np.pi / 2, [1.0, 0.0, 0.0]).round(12)
    array([0., 1., 0.])
    """
    k = np.asarray(k, dtype=float)
    p = np.asarray(p, dtype=float)
    theta = np.asarray(theta, dtype=float)[..., None]
    c, s = np.cos(theta), np.sin(theta)
    along = _dot(k, p)[..., None] * k
    return along + c * (p - along) + s * np.cross(k, p)


def rotation_to(k: npt.ArrayLike, p: npt.ArrayLike, q: npt.ArrayLike) -> FloatArray:
    r"""Subproblem 1: the θ minimising :math:`|\mathrm{rot}(k,\theta)p - q|` (exact if one exists).

    .. math:: \theta = \operatorname{atan2}\big(k\cdot(p'\times q'),\ p'\cdot q'\big)

    with :math:`p', q'` the projections on the plane normal to k (taken first, which
    keeps the digits of vectors nearly along k).

    Parameters
    ----------
    k : (..., 3) array_like
        Unit axis.
    p, q : (..., 3) array_like
        Vectors from a point on the axis.

    Returns
    -------
    theta : (...) ndarray
        [rad]; 0 when ``p`` or ``q`` lies on the axis (every angle is then a solution).

    >>> float(rotation_to([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]))
    1.5707963267948966
    """
    k = np.asarray(k, dtype=float)
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    # project first: for p, q nearly along k, p·q - (k·p)(k·q) cancels every digit
    p_perp = p - _dot(k, p)[..., None] * k
    q_perp = q - _dot(k, q)[..., None] * k
    return np.arctan2(_dot(k, np.cross(p_perp, q_perp)), _dot(p_perp, q_perp))


def rotation_in_plane(
    h: npt.ArrayLike, k: npt.ArrayLike, p: npt.ArrayLike, d: npt.ArrayLike,
    *, tol: float = ROOT_TOL,
) -> Roots:
    r"""Subproblem 4: both θ with :math:`h^T \mathrm{rot}(k, \theta)\, p = d`.

    With :math:`A = h\cdot(p - (k\cdot p)k)`, :math:`B = h\cdot(k\times p)`,
    :math:`r = \sqrt{A^2+B^2}` and :math:`e = d - (h\cdot k)(k\cdot p)` the equation is
    :math:`r\cos(\theta - \phi) = e`, :math:`\phi = \operatorname{atan2}(B, A)`, so

    .. math:: \theta = \phi \pm \arccos(e / r).

    This is the shoulder-offset equation of the seed (4.19)–(4.28). The roots are
    ordered ``+``, ``-``. ``margin`` is :math:`r - |e|`; where :math:`r` is below
    ``tol`` every θ solves the equation (``degenerate``, if also :math:`|e|` is) and
    both roots are returned as φ = 0 for the caller to replace.
    """
    h, k, p = (np.asarray(x, dtype=float) for x in (h, k, p))
    kp = _dot(k, p)
    perp = p - kp[..., None] * k
    A = _dot(h, perp)
    B = _dot(h, np.cross(k, p))
    e = np.asarray(d, dtype=float) - _dot(h, k) * kp
    r = np.hypot(A, B)
    scale = np.maximum(np.maximum(np.abs(e), r), 1.0)
    margin = r - np.abs(e)
    degenerate = (r <= 1e-14 * scale) & (np.abs(e) <= tol * scale)
    ok = margin >= -tol * scale
    e, r = np.broadcast_arrays(e, r)
    cosine = np.clip(np.divide(e, r, out=np.zeros_like(r), where=r > 0), -1.0, 1.0)
    phi = np.arctan2(B, A)
    delta = _snap_double(np.arccos(cosine), margin, scale)
    theta = np.stack([phi + delta, phi - delta], axis=-1)
    valid = np.broadcast_to((ok | degenerate)[..., None], theta.shape).copy()
    return Roots(theta, valid, margin, degenerate, np.abs(e), np.zeros_like(r), r)


def rotation_at_distance(
    k: npt.ArrayLike, p: npt.ArrayLike, q: npt.ArrayLike, d: npt.ArrayLike,
    *, tol: float = ROOT_TOL,
) -> Roots:
    r"""Subproblem 3: both θ with :math:`|\mathrm{rot}(k,\theta)\,p - q| = d`.

    Projecting on the plane normal to ``k`` (the component along ``k`` is fixed)
    leaves the law of cosines of the seed's elbow (4.29):

    .. math::
        d'^2 = d^2 - (k\cdot(p-q))^2,\qquad
        \cos(\theta - \phi) = \frac{|p'|^2 + |q'|^2 - d'^2}{2|p'||q'|}

    with φ the angle of subproblem 1 from p' to q'. Roots are ordered ``+``, ``-``.
    ``margin`` is the distance by which ``d'`` lies inside
    :math:`[\,||p'|-|q'||,\ |p'|+|q'|\,]` (negative: out of reach).
    """
    k, p, q = (np.asarray(x, dtype=float) for x in (k, p, q))
    d = np.asarray(d, dtype=float)
    p_perp = p - _dot(k, p)[..., None] * k
    q_perp = q - _dot(k, q)[..., None] * k
    height = _dot(k, p - q)
    d_perp_sq = d * d - height * height
    norm_p = np.sqrt(_dot(p_perp, p_perp))
    norm_q = np.sqrt(_dot(q_perp, q_perp))
    scale = np.maximum(np.maximum(norm_p + norm_q, np.abs(d)), 1.0)
    d_perp = np.sqrt(np.maximum(d_perp_sq, 0.0))
    low, high = np.abs(norm_p - norm_q), norm_p + norm_q
    margin = np.minimum(d_perp - low, high - d_perp)
    margin = np.where(d_perp_sq < 0.0, -np.sqrt(np.maximum(-d_perp_sq, 0.0)), margin)
    degenerate = (norm_p * norm_q <= 1e-14 * scale * scale) & (np.abs(margin) <= tol * scale)
    ok = margin >= -tol * scale
    norm_p, norm_q, d_perp = np.broadcast_arrays(norm_p, norm_q, d_perp)
    denominator = 2.0 * norm_p * norm_q
    cosine = np.divide(
        norm_p * norm_p + norm_q * norm_q - d_perp * d_perp, denominator,
        out=np.ones_like(denominator), where=denominator > 0,
    )
    phi = rotation_to(k, p_perp, q_perp)
    delta = _snap_double(np.arccos(np.clip(cosine, -1.0, 1.0)), margin, scale)
    theta = np.stack([phi + delta, phi - delta], axis=-1)
    valid = np.broadcast_to((ok | degenerate)[..., None], theta.shape).copy()
    low3 = np.broadcast_to(np.sqrt(low * low + height * height), margin.shape)
    high3 = np.broadcast_to(np.sqrt(high * high + height * height), margin.shape)
    return Roots(theta, valid, margin, degenerate, np.broadcast_to(d, margin.shape), low3, high3)


def two_rotations(
    k1: npt.ArrayLike, k2: npt.ArrayLike, p: npt.ArrayLike, q: npt.ArrayLike,
    *, theta1_free: npt.ArrayLike = 0.0, tol: float = ROOT_TOL,
) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray, BoolArray]:
    r"""Subproblem 2: both (θ1, θ2) with rot(k1, θ1) rot(k2, θ2) p = q.

    The intermediate vector :math:`c = \mathrm{rot}(k_2,\theta_2)p = \mathrm{rot}(k_1,-\theta_1)q`
    lies on both cones: :math:`c = \alpha k_1 + \beta k_2 + \gamma\, k_1\times k_2` with
    :math:`k_1\cdot c = k_1\cdot q`, :math:`k_2\cdot c = k_2\cdot p` and
    :math:`|c| = |q|`, two roots ±γ. This is the spherical-arm shoulder of (4.32)–(4.35).

    Parameters
    ----------
    k1, k2 : (..., 3) array_like
        Unit axes through a common point, not parallel.
    p, q : (..., 3) array_like
        Vectors from the common point, of equal length.
    theta1_free : (...) array_like
        θ1 where ``q`` lies on ``k1`` and θ1 is arbitrary (a singular pose).

    Returns
    -------
    theta1, theta2 : (..., 2) ndarray
        Roots ordered ``+γ``, ``-γ`` [rad].
    valid : (..., 2) ndarray of bool
    margin : (...) ndarray
        :math:`\gamma^2 |k_1\times k_2|^2`, negative without a real root [length²].
    degenerate : (...) ndarray of bool
        ``q`` lies on ``k1``: θ1 was set to ``theta1_free``.
    """
    k1, k2, p, q = (np.asarray(x, dtype=float) for x in (k1, k2, p, q))
    k12 = _dot(k1, k2)
    cross = np.cross(k1, k2)
    sin_sq = 1.0 - k12 * k12
    a_target = _dot(k1, q)
    b_target = _dot(k2, p)
    alpha = (a_target - k12 * b_target) / sin_sq
    beta = (b_target - k12 * a_target) / sin_sq
    length_sq = 0.5 * (_dot(p, p) + _dot(q, q))
    rest = length_sq - alpha * alpha - beta * beta - 2.0 * alpha * beta * k12
    scale = np.maximum(length_sq, 1.0)
    ok = rest >= -tol * scale
    gamma = np.sqrt(np.maximum(rest, 0.0) / sin_sq)
    # the roots ±γ differ by about 2γ|k1 × k2| / |q ⊥ k1| in θ1 and / |p ⊥ k2| in θ2
    lever = np.minimum(np.sqrt(np.maximum(_dot(q, q) - a_target * a_target, 0.0)),
                       np.sqrt(np.maximum(_dot(p, p) - b_target * b_target, 0.0)))
    split = np.arctan2(gamma * np.sqrt(sin_sq), lever)
    gamma = np.where(_snap_double(split, rest, scale) == 0.0, 0.0, gamma)
    signs = np.array([1.0, -1.0])
    c = (alpha[..., None, None] * k1[..., None, :] + beta[..., None, None] * k2[..., None, :]
         + (signs[:, None] * gamma[..., None, None]) * cross[..., None, :])
    q_off_axis = q - a_target[..., None] * k1
    degenerate = np.sqrt(_dot(q_off_axis, q_off_axis)) <= tol * np.sqrt(scale)
    free = np.broadcast_to(np.asarray(theta1_free, dtype=float), degenerate.shape)
    theta1 = np.where(degenerate[..., None], free[..., None],
                      rotation_to(k1[..., None, :], c, q[..., None, :]))
    c_free = rotate(k1[..., None, :], -theta1, q[..., None, :])
    target = np.where(degenerate[..., None, None], c_free, c)
    theta2 = rotation_to(k2[..., None, :], p[..., None, :], target)
    valid = np.broadcast_to(ok[..., None], theta1.shape).copy()
    return theta1, theta2, valid, rest, degenerate
