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

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin.xp import handles as _handles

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

MARGIN_NOISE = float(16 * np.finfo(float).eps)
"""Relative size of a subproblem's margin that is rounding, not geometry (3.6e-15)."""

SPLIT_TOL = 3e-7
"""Largest half-split [rad] that a margin within rounding of zero may close."""


# ------------------------------------------------ the array namespace (issue 21)
# The closed forms run on NumPy arrays (the reference) and on any array-API array
# (PyTorch, JAX, CuPy, array-api-strict: :mod:`dhkin.xp.ik`). ``xp`` is NumPy itself for
# NumPy input, so that NumPy keeps its numbers and speed bit for bit; the few NumPy calls
# outside the standard (``einsum``, ``cross``) keep their NumPy spelling there.


def namespace(*arrays: Any) -> Any:
    """``numpy`` for NumPy arrays and Python numbers, else the array-API namespace
    (``array_api_compat.array_namespace``) of the arrays of other libraries among them."""
    others = [a for a in arrays if _handles(a)]
    if not others:
        return np
    from dhkin.xp import _compat

    return _compat().array_namespace(*others)


def constant(xp: Any, value: npt.ArrayLike, like: Any) -> Any:
    """A NumPy constant (an axis, a point) as an array of ``xp`` in ``like``'s dtype and
    device; NumPy's own float array for NumPy."""
    if xp is np:
        return np.asarray(value, dtype=float)
    from dhkin.xp import _compat

    return xp.asarray(np.asarray(value, dtype=float).tolist(), dtype=like.dtype,
                      device=_compat().device(like))


def cross(xp: Any, u: Any, v: Any) -> Any:
    """``u × v`` over the last axis (length 3); shapes broadcast. For NumPy too: the same
    products and differences as ``np.cross`` (so the same rounding) at a third of its
    time, which its axis handling spends (60 against 20 µs for one vector here)."""
    return xp.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
                     u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                     u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)


def dot(xp: Any, u: Any, v: Any) -> Any:
    """``u · v`` over the last axis; shapes broadcast."""
    if xp is np:
        return np.einsum("...i,...i->...", u, v)
    return xp.sum(u * v, axis=-1)


def divide_where(xp: Any, top: Any, bottom: Any, where: Any, otherwise: float) -> Any:
    """``top / bottom`` where ``where`` holds, else ``otherwise`` (no division there)."""
    if xp is np:
        return np.divide(top, bottom, out=np.full_like(bottom, otherwise), where=where)
    return xp.where(where, top / xp.where(where, bottom, 1.0), otherwise)


def owned(xp: Any, mask: Any) -> Any:
    """A writable copy of a broadcast NumPy array (other libraries never write into it)."""
    return mask.copy() if xp is np else mask


def _snap_double(delta: FloatArray, margin: FloatArray, scale: FloatArray) -> FloatArray:
    """δ of two roots φ ± δ, with a double root (see :data:`DOUBLE_ROOT_TOL`) set to 0 or π."""
    xp = namespace(delta, margin, scale)
    noise = xp.abs(margin) <= MARGIN_NOISE * scale
    delta = xp.where((delta < DOUBLE_ROOT_TOL) | (noise & (delta < SPLIT_TOL)), 0.0, delta)
    back = np.pi - delta
    return xp.where((back < DOUBLE_ROOT_TOL) | (noise & (back < SPLIT_TOL)), np.pi, delta)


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
    return dot(namespace(u, v), u, v)


def _inputs(*values: Any) -> tuple[Any, ...]:
    """The namespace of ``values`` and each of them as its float array (NumPy constants
    in the dtype and device of the first array of another library)."""
    xp = namespace(*values)
    if xp is np:
        return (np, *(np.asarray(x, dtype=float) for x in values))
    like = next(x for x in values if _handles(x))
    return (xp, *(x if _handles(x) else constant(xp, x, like) for x in values))


def rotate(k: Any, theta: Any, p: Any) -> FloatArray:
    r"""Rodrigues' formula: :math:`\mathrm{rot}(k, \theta)\, p`, shapes ``(..., 3)``.

    >>> rotate([0.0, 0.0, 1.0], np.pi / 2, [1.0, 0.0, 0.0]).round(12)
    array([0., 1., 0.])
    """
    xp, k, theta, p = _inputs(k, theta, p)
    theta = theta[..., None]
    c, s = xp.cos(theta), xp.sin(theta)
    along = dot(xp, k, p)[..., None] * k
    return along + c * (p - along) + s * cross(xp, k, p)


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
    xp, k, p, q = _inputs(k, p, q)
    # project first: for p, q nearly along k, p·q - (k·p)(k·q) cancels every digit
    p_perp = p - dot(xp, k, p)[..., None] * k
    q_perp = q - dot(xp, k, q)[..., None] * k
    return xp.atan2(dot(xp, k, cross(xp, p_perp, q_perp)), dot(xp, p_perp, q_perp))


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
    xp, h, k, p, d = _inputs(h, k, p, d)
    kp = dot(xp, k, p)
    perp = p - kp[..., None] * k
    A = dot(xp, h, perp)
    B = dot(xp, h, cross(xp, k, p))
    e = d - dot(xp, h, k) * kp
    r = xp.hypot(A, B)
    scale = xp.maximum(xp.maximum(xp.abs(e), r), 1.0)
    margin = r - xp.abs(e)
    degenerate = (r <= 1e-14 * scale) & (xp.abs(e) <= tol * scale)
    ok = margin >= -tol * scale
    e, r = xp.broadcast_arrays(e, r)
    cosine = xp.clip(divide_where(xp, e, r, r > 0, 0.0), -1.0, 1.0)
    phi = xp.atan2(B, A)
    delta = _snap_double(xp.acos(cosine), margin, scale)
    theta = xp.stack([phi + delta, phi - delta], axis=-1)
    valid = owned(xp, xp.broadcast_to((ok | degenerate)[..., None], theta.shape))
    return Roots(theta, valid, margin, degenerate, xp.abs(e), xp.zeros_like(r), r)


def rotation_at_distance(
    k: Any, p: Any, q: Any, d: Any,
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
    xp, k, p, q, d = _inputs(k, p, q, d)
    p_perp = p - dot(xp, k, p)[..., None] * k
    q_perp = q - dot(xp, k, q)[..., None] * k
    height = dot(xp, k, p - q)
    d_perp_sq = d * d - height * height
    norm_p = xp.sqrt(dot(xp, p_perp, p_perp))
    norm_q = xp.sqrt(dot(xp, q_perp, q_perp))
    scale = xp.maximum(xp.maximum(norm_p + norm_q, xp.abs(d)), 1.0)
    d_perp = xp.sqrt(xp.maximum(d_perp_sq, 0.0))
    low, high = xp.abs(norm_p - norm_q), norm_p + norm_q
    margin = xp.minimum(d_perp - low, high - d_perp)
    margin = xp.where(d_perp_sq < 0.0, -xp.sqrt(xp.maximum(-d_perp_sq, 0.0)), margin)
    degenerate = (norm_p * norm_q <= 1e-14 * scale * scale) & (xp.abs(margin) <= tol * scale)
    ok = margin >= -tol * scale
    norm_p, norm_q, d_perp = xp.broadcast_arrays(norm_p, norm_q, d_perp)
    denominator = 2.0 * norm_p * norm_q
    cosine = divide_where(xp, norm_p * norm_p + norm_q * norm_q - d_perp * d_perp, denominator,
                          denominator > 0, 1.0)
    phi = rotation_to(k, p_perp, q_perp)
    delta = _snap_double(xp.acos(xp.clip(cosine, -1.0, 1.0)), margin, scale)
    theta = xp.stack([phi + delta, phi - delta], axis=-1)
    valid = owned(xp, xp.broadcast_to((ok | degenerate)[..., None], theta.shape))
    low3 = xp.broadcast_to(xp.sqrt(low * low + height * height), margin.shape)
    high3 = xp.broadcast_to(xp.sqrt(high * high + height * height), margin.shape)
    return Roots(theta, valid, margin, degenerate, xp.broadcast_to(d, margin.shape), low3, high3)


def two_rotations(
    k1: Any, k2: Any, p: Any, q: Any,
    *, theta1_free: Any = 0.0, tol: float = ROOT_TOL,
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
    xp, k1, k2, p, q, theta1_free = _inputs(k1, k2, p, q, theta1_free)
    k12 = dot(xp, k1, k2)
    normal = cross(xp, k1, k2)
    sin_sq = 1.0 - k12 * k12
    a_target = dot(xp, k1, q)
    b_target = dot(xp, k2, p)
    alpha = (a_target - k12 * b_target) / sin_sq
    beta = (b_target - k12 * a_target) / sin_sq
    length_sq = 0.5 * (dot(xp, p, p) + dot(xp, q, q))
    rest = length_sq - alpha * alpha - beta * beta - 2.0 * alpha * beta * k12
    scale = xp.maximum(length_sq, 1.0)
    ok = rest >= -tol * scale
    gamma = xp.sqrt(xp.maximum(rest, 0.0) / sin_sq)
    # the roots ±γ differ by about 2γ|k1 × k2| / |q ⊥ k1| in θ1 and / |p ⊥ k2| in θ2
    lever = xp.minimum(xp.sqrt(xp.maximum(dot(xp, q, q) - a_target * a_target, 0.0)),
                       xp.sqrt(xp.maximum(dot(xp, p, p) - b_target * b_target, 0.0)))
    split = xp.atan2(gamma * xp.sqrt(sin_sq), lever)
    gamma = xp.where(_snap_double(split, rest, scale) == 0.0, 0.0, gamma)
    signs = constant(xp, [1.0, -1.0], gamma)
    c = (alpha[..., None, None] * k1[..., None, :] + beta[..., None, None] * k2[..., None, :]
         + (signs[:, None] * gamma[..., None, None]) * normal[..., None, :])
    q_off_axis = q - a_target[..., None] * k1
    degenerate = xp.sqrt(dot(xp, q_off_axis, q_off_axis)) <= tol * xp.sqrt(scale)
    free = xp.broadcast_to(theta1_free, degenerate.shape)
    theta1 = xp.where(degenerate[..., None], free[..., None],
                      rotation_to(k1[..., None, :], c, q[..., None, :]))
    c_free = rotate(k1[..., None, :], -theta1, q[..., None, :])
    target = xp.where(degenerate[..., None, None], c_free, c)
    theta2 = rotation_to(k2[..., None, :], p[..., None, :], target)
    valid = owned(xp, xp.broadcast_to(ok[..., None], theta1.shape))
    return theta1, theta2, valid, rest, degenerate
