r"""Subproblems 1–4 compiled (numba): twins of :mod:`dhkin.ik.subproblems`, one instance each.

The same formulas, names, root order (``+``, ``-``) and tolerances
(:data:`~dhkin.ik.subproblems.ROOT_TOL`, :data:`~dhkin.ik.subproblems.DOUBLE_ROOT_TOL`,
:data:`~dhkin.ik.subproblems.MARGIN_NOISE`, :data:`~dhkin.ik.subproblems.SPLIT_TOL`,
imported from there) as the NumPy functions, on 3-vectors given as tuples; the roots
come back as plain floats with the flags the kernels need.
"""

from __future__ import annotations

import math
from typing import Any

from dhkin._compiled.vectors import cross, dot, scale, subtract
from dhkin.ik.subproblems import DOUBLE_ROOT_TOL, MARGIN_NOISE, ROOT_TOL, SPLIT_TOL

__all__ = [
    "rotate",
    "rotation_at_distance",
    "rotation_in_plane",
    "rotation_to",
    "snap_double",
    "two_rotations",
]

Vector = tuple[float, float, float]


def rotate(k: Any, theta: float, p: Any) -> Vector:
    r"""Rodrigues' formula: :math:`\mathrm{rot}(k, \theta)\, p`."""
    c, s = math.cos(theta), math.sin(theta)
    kp = dot(k, p)
    kxp = cross(k, p)
    return (kp * k[0] + c * (p[0] - kp * k[0]) + s * kxp[0],
            kp * k[1] + c * (p[1] - kp * k[1]) + s * kxp[1],
            kp * k[2] + c * (p[2] - kp * k[2]) + s * kxp[2])


def rotation_to(k: Any, p: Any, q: Any) -> float:
    r"""Subproblem 1: the θ minimising :math:`|\mathrm{rot}(k,\theta)p - q|` (projections first)."""
    pp = subtract(p, scale(dot(k, p), k))
    qp = subtract(q, scale(dot(k, q), k))
    return math.atan2(dot(k, cross(pp, qp)), dot(pp, qp))


def snap_double(delta: float, margin: float, size: float) -> float:
    """δ of roots φ ± δ, a double root set to 0 or π (:func:`dhkin.ik.subproblems._snap_double`)."""
    noise = abs(margin) <= MARGIN_NOISE * size
    if delta < DOUBLE_ROOT_TOL or (noise and delta < SPLIT_TOL):
        return 0.0
    if math.pi - delta < DOUBLE_ROOT_TOL or (noise and math.pi - delta < SPLIT_TOL):
        return math.pi
    return delta


def rotation_in_plane(h: Any, k: Any, p: Any,
                      d: float) -> tuple[float, float, bool, bool, float, float]:
    r"""Subproblem 4: (θ+, θ-, real, degenerate, r, margin r - |e|) of
    :math:`h^T \mathrm{rot}(k, \theta)\, p = d` (the seed's (4.19)–(4.28))."""
    kp = dot(k, p)
    perp = subtract(p, scale(kp, k))
    A = dot(h, perp)
    B = dot(h, cross(k, p))
    e = d - dot(h, k) * kp
    r = math.sqrt(A * A + B * B)
    size = max(max(abs(e), r), 1.0)
    degenerate = r <= 1e-14 * size and abs(e) <= ROOT_TOL * size
    ok = (r - abs(e)) >= -ROOT_TOL * size or degenerate
    cosine = e / r if r > 0 else 0.0
    cosine = min(max(cosine, -1.0), 1.0)
    phi = math.atan2(B, A)
    delta = snap_double(math.acos(cosine), r - abs(e), size)
    return phi + delta, phi - delta, ok, degenerate, r, r - abs(e)


def rotation_at_distance(k: Any, p: Any, q: Any, d: float) -> tuple[float, float, bool, float]:
    r"""Subproblem 3: (θ+, θ-, real, margin) of :math:`|\mathrm{rot}(k,\theta)\,p - q| = d`
    (the law of cosines of the seed's elbow, (4.29))."""
    pp = subtract(p, scale(dot(k, p), k))
    qp = subtract(q, scale(dot(k, q), k))
    height = dot(k, subtract(p, q))
    dsq = d * d - height * height
    norm_p = math.sqrt(dot(pp, pp))
    norm_q = math.sqrt(dot(qp, qp))
    size = max(max(norm_p + norm_q, abs(d)), 1.0)
    d_perp = math.sqrt(max(dsq, 0.0))
    margin = min(d_perp - abs(norm_p - norm_q), norm_p + norm_q - d_perp)
    if dsq < 0.0:
        margin = -math.sqrt(-dsq)
    degenerate = norm_p * norm_q <= 1e-14 * size * size and abs(margin) <= ROOT_TOL * size
    ok = margin >= -ROOT_TOL * size or degenerate
    den = 2.0 * norm_p * norm_q
    cosine = (norm_p * norm_p + norm_q * norm_q - d_perp * d_perp) / den if den > 0 else 1.0
    phi = rotation_to(k, pp, qp)
    delta = snap_double(math.acos(min(max(cosine, -1.0), 1.0)), margin, size)
    return phi + delta, phi - delta, ok, margin


def two_rotations(k1: Any, k2: Any, p: Any,
                  q: Any) -> tuple[float, float, float, float, bool, float, bool]:
    r"""Subproblem 2: (θ1+, θ2+, θ1-, θ2-, real, margin, degenerate) of
    :math:`\mathrm{rot}(k_1, \theta_1) \mathrm{rot}(k_2, \theta_2)\, p = q` (the spherical
    shoulder, (4.32)–(4.35)), roots ordered ``+γ``, ``-γ``.

    ``degenerate``: q lies on k1, θ1 is arbitrary; unlike the NumPy function, the
    roots are then returned as computed (the caller hands the pose to NumPy).
    """
    k12 = dot(k1, k2)
    normal = cross(k1, k2)
    sin_sq = 1.0 - k12 * k12
    a_target = dot(k1, q)
    b_target = dot(k2, p)
    alpha = (a_target - k12 * b_target) / sin_sq
    beta = (b_target - k12 * a_target) / sin_sq
    length_sq = 0.5 * (dot(p, p) + dot(q, q))
    rest = length_sq - alpha * alpha - beta * beta - 2.0 * alpha * beta * k12
    ok = rest >= -ROOT_TOL * max(length_sq, 1.0)
    gamma = math.sqrt(max(rest, 0.0) / sin_sq)
    lever = min(math.sqrt(max(dot(q, q) - a_target * a_target, 0.0)),
                math.sqrt(max(dot(p, p) - b_target * b_target, 0.0)))
    if snap_double(math.atan2(gamma * math.sqrt(sin_sq), lever), rest,
                   max(length_sq, 1.0)) == 0.0:
        gamma = 0.0  # one double root
    off = subtract(q, scale(a_target, k1))
    degenerate = math.sqrt(dot(off, off)) <= ROOT_TOL * math.sqrt(max(length_sq, 1.0))
    plus = (alpha * k1[0] + beta * k2[0] + gamma * normal[0],
            alpha * k1[1] + beta * k2[1] + gamma * normal[1],
            alpha * k1[2] + beta * k2[2] + gamma * normal[2])
    minus = (alpha * k1[0] + beta * k2[0] - gamma * normal[0],
             alpha * k1[1] + beta * k2[1] - gamma * normal[1],
             alpha * k1[2] + beta * k2[2] - gamma * normal[2])
    return (rotation_to(k1, plus, q), rotation_to(k2, p, plus),
            rotation_to(k1, minus, q), rotation_to(k2, p, minus), ok, rest, degenerate)
