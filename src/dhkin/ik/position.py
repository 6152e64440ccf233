r"""Inverse position (seed §4.3): the first three joints that place the wrist centre.

Each solver takes the wrist centre of N targets and returns every branch as
arrays (N, m, ...) with a validity mask, written with the subproblems of
:mod:`dhkin.ik.subproblems` on the joint lines of :class:`~dhkin.ik.structure.Chain`,
so that offsets and frame choices of any DH table are covered:

- :func:`elbow` — axes 2 ∥ 3 (articulated arm, PUMA, ABB IRB, KUKA KR: shoulder
  offsets, a1 ≠ 0, d1 ≠ 0, elbow offsets), (4.16)–(4.31): left/right × elbow up/down;
- :func:`shoulder` — axes 1 and 2 meet (spherical and Stanford arms, 4.32–4.35):
  joint 3 fixes the distance from the shoulder, joints 1–2 point at the wrist;
- :func:`cylindrical` — a revolute joint then two prismatic joints (Example 3.2);
- :func:`cartesian` — three prismatic joints;
- :func:`pieper` — any other 3R positioner (arbitrary twists): Pieper's quartic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin.ik.closed_form.candidates import Label, Note
from dhkin.ik.decoupling import axis_rotation
from dhkin.ik.structure import Plan
from dhkin.ik.subproblems import (
    DOUBLE_ROOT_TOL,
    MARGIN_NOISE,
    Roots,
    constant,
    cross,
    dot,
    namespace,
    owned,
    rotate,
    rotation_at_distance,
    rotation_in_plane,
    rotation_to,
    two_rotations,
)

__all__ = ["NEAR_SINGULAR", "ArmSolution", "cartesian", "cylindrical", "elbow", "shoulder", "solve"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

NEAR_SINGULAR = 1e-8
"""Margin [m] (or sine) below which a pose is reported as singular."""


@dataclass
class ArmSolution:
    """Every branch of joints 1-3: ``q`` (N, m, 3), ``valid`` (N, m), ``R`` (N, m, 3, 3)."""

    q: FloatArray
    valid: BoolArray
    R: FloatArray
    labels: list[Label]
    singular: list[Note]
    failures: list[Note]


def _norm(v: FloatArray) -> FloatArray:
    xp = namespace(v)
    return xp.sqrt(dot(xp, v, v))


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    return dot(namespace(u, v), u, v)


def arm_side(
    h1: FloatArray, h2_world: FloatArray, shoulder: FloatArray, wrist: FloatArray
) -> BoolArray:
    r"""The "right" arm: :math:`h_1 \cdot (h_2 \times (o_c - s)) > 0` (the upper arm's side).

    ``h2_world`` is axis 2 after θ1 and ``shoulder`` a point on it; the two θ1
    branches of (4.16)/(4.18) and (4.22)/(4.28) lie on opposite sides.
    """
    xp = namespace(h2_world, wrist)
    return dot(xp, cross(xp, h2_world, wrist - shoulder), h1) > 0.0


def elbow_up(
    up: FloatArray, shoulder: FloatArray, elbow_point: FloatArray, wrist: FloatArray
) -> BoolArray:
    """The elbow lies above (along ``up``) the line from the shoulder to the wrist."""
    xp = namespace(wrist, elbow_point)
    line = wrist - shoulder
    arm = elbow_point - shoulder
    length_sq = xp.maximum(_dot(line, line), 1e-300)
    off = arm - (_dot(arm, line) / length_sq)[..., None] * line
    return _dot(off, up) > 0.0


def _reach_note(stage: str, roots_value: FloatArray, low: FloatArray, high: FloatArray,
                fail: BoolArray, what: str) -> Note:
    def text(k: int) -> str:
        value = float(np.min(roots_value[k]))
        lo, hi = float(np.min(low[k])), float(np.max(high[k]))
        reach = (f"{lo:.6g} to {hi:.6g} m" if np.isfinite(hi)
                 else f"distances of at least {lo:.6g} m")
        return f"{what} is {value:.6g} m from {stage}; the arm reaches only {reach}"
    return Note(fail, text)


def shoulder_offset_note(roots1: Roots, what: str) -> Note:
    """Left = right: ``what`` lies at exactly the shoulder offset from axis 1 (a double θ1)."""
    xp = namespace(roots1.margin)
    mask = (xp.abs(roots1.margin) < NEAR_SINGULAR) & (roots1.high >= NEAR_SINGULAR)
    return Note(mask, lambda k: (
        f"{what} is at the shoulder offset's distance from axis 1 (to {roots1.margin[k]:.2g} m): "
        "the left and right arms coincide"))


def stretched_note(margin: FloatArray, valid: BoolArray, coupled: str) -> Note:
    """The elbow fully stretched or folded on a real branch: its two roots coincide.

    ``margin`` (N, ..., 2) of subproblem 3 per shoulder branch, ``valid`` (N, ...)
    the real candidates, reshaped alike.
    """
    xp = namespace(margin)
    N, width = margin.shape[0], math.prod(margin.shape[1:])  # explicit: N may be 0
    near = xp.abs(xp.reshape(margin, (N, width))) < NEAR_SINGULAR
    real = xp.any(xp.reshape(valid, (N, width, math.prod(valid.shape[1:]) // max(width, 1))),
                  axis=-1)
    return Note(xp.any(near & real, axis=1), lambda k: (
        f"the elbow is fully stretched or folded: {coupled}"))


def elbow(plan: Plan, pw: FloatArray, q_ref: FloatArray) -> ArmSolution:
    r"""Axes 2 ∥ 3: shoulder (4.16)–(4.28), elbow (4.29)–(4.31), in subproblem form.

    1. θ1: joints 2 and 3 keep the wrist centre's coordinate along their common
       axis, :math:`h_2^T \mathrm{rot}(h_1, -\theta_1)(o_c - p_1) = h_2^T (c - p_1)`
       (subproblem 4). With a shoulder offset this is (4.19)–(4.28); without one,
       the two roots are θ1 and θ1 + π of (4.16), (4.18). On axis 1 every θ1 solves
       it (Figure 4.4): θ1 is taken from ``q_ref``.
    2. θ3: the distance from axis 2 to the wrist centre (subproblem 3), the law
       of cosines (4.29)–(4.30) including the elbow offset.
    3. θ2: the rotation about axis 2 that carries the elbow's image of the wrist
       centre to its target (subproblem 1), (4.31).
    """
    chain = plan.chain
    h1, h2, h3 = chain.axes[:3]
    p1, p2, p3 = chain.points[:3]
    c = plan.point
    N = pw.shape[0]
    xp = namespace(pw)
    p1, p2, p3, c = (constant(xp, point, pw) for point in (p1, p2, p3, c))
    height = float(chain.axes[1] @ (plan.point - chain.points[0]))  # h2 · (c - p1)
    roots1 = rotation_in_plane(h2, h1, pw - p1, height)
    theta1 = xp.where(roots1.degenerate[:, None], q_ref[:, :1], -roots1.theta)  # (N, 2)
    x = p1 + rotate(h1, -theta1, (pw - p1)[:, None, :])  # (N, 2, 3)
    distance = _norm(x - p2)
    roots3 = rotation_at_distance(h3, c - p3, p2 - p3, distance)  # (N, 2) -> (N, 2, 2)
    theta3 = roots3.theta
    y = p3 + rotate(h3, theta3, c - p3)  # (N, 2, 2, 3)
    theta2 = rotation_to(h2, y - p2, (x - p2)[:, :, None, :])
    theta1 = xp.broadcast_to(theta1[:, :, None], theta3.shape)
    valid = roots1.valid[:, :, None] & roots3.valid
    q = xp.reshape(xp.stack([theta1, theta2, theta3], axis=-1), (N, 4, 3))
    R1 = axis_rotation(h1, theta1)
    R = R1 @ axis_rotation(h2, theta2) @ axis_rotation(h3, theta3)
    shoulder_world = p1 + rotate(h1, theta1, p2 - p1)
    h2_world = rotate(h1, theta1, h2)
    elbow_world = shoulder_world + rotate(h1, theta1, rotate(h2, theta2, p3 - p2))
    wrist = xp.broadcast_to(pw[:, None, None, :], elbow_world.shape)
    h1 = constant(xp, h1, pw)
    labels = [
        Label(xp.reshape(arm_side(h1, h2_world, shoulder_world, wrist), (N, 4)), "right", "left"),
        Label(xp.reshape(elbow_up(h1, shoulder_world, elbow_world, wrist), (N, 4)),
              "elbow-up", "elbow-down"),
    ]
    offset_fail = roots1.margin < 0
    reach_fail = ~xp.any(roots3.valid & roots1.valid[:, :, None], axis=(-1, -2))
    failures = [
        Note(offset_fail & ~roots1.valid[:, 0], lambda k: (
            f"the wrist centre lies {roots1.high[k]:.6g} m from axis 1 across the arm, "
            f"less than the shoulder offset {roots1.value[k]:.6g} m")),
        _reach_note("the shoulder (axis 2)", roots3.value, roots3.low, roots3.high, reach_fail,
                    "the wrist centre"),
    ]
    singular = [
        Note(roots1.high < NEAR_SINGULAR, lambda k: (
            f"the wrist centre is on axis 1 (within {roots1.high[k]:.2g} m): θ1 is free; "
            "θ1 set to its value in q_near" )),
        shoulder_offset_note(roots1, "the wrist centre"),
        stretched_note(roots3.margin, valid, "θ2 and θ3 are coupled (elbow-up = elbow-down)"),
    ]
    return ArmSolution(q, xp.reshape(valid, (N, 4)), xp.reshape(R, (N, 4, 3, 3)), labels,
                       singular, failures)


def shoulder(plan: Plan, pw: FloatArray, q_ref: FloatArray) -> ArmSolution:
    r"""Axes 1 and 2 meet at the shoulder s (spherical and Stanford arms, (4.32)–(4.35)).

    Joints 1 and 2 turn about lines through s, so only joint 3 changes the
    distance :math:`|o_c - s|` (4.35): a revolute joint 3 by subproblem 3, a
    prismatic one by the quadratic :math:`|c + d_3 h_3 - s| = |o_c - s|`. Then θ1, θ2
    point the arm at the wrist centre: subproblem 2, two roots ((4.32) and (4.34)).
    """
    chain = plan.chain
    h1, h2, h3 = chain.axes[:3]
    p3 = chain.points[2]
    c = plan.point
    s = plan.shoulder
    assert s is not None
    N = pw.shape[0]
    xp = namespace(pw)
    S = constant(xp, s, pw)
    distance = _norm(pw - S)
    if chain.kinds[2] == "R":
        roots3 = rotation_at_distance(h3, c - p3, s - p3, distance)
        joint3 = roots3.theta  # (N, 2)
        y = constant(xp, p3, pw) + rotate(h3, joint3, c - p3)
        valid3 = roots3.valid
        margin3 = xp.broadcast_to(roots3.margin[:, None], joint3.shape)
        value3, low3, high3 = roots3.value, roots3.low, roots3.high
        R3 = axis_rotation(h3, joint3)
        third = ("elbow-up", "elbow-down")
    else:
        b = float(h3 @ (c - s))
        disc = (b * b - float((c - s) @ (c - s))) + distance * distance
        scale = xp.maximum(distance * distance, 1.0)
        root = xp.sqrt(xp.maximum(disc, 0.0))
        # one double root (subproblems.DOUBLE_ROOT_TOL, in metres of slide)
        root = xp.where((root < DOUBLE_ROOT_TOL * xp.sqrt(scale))
                        | (xp.abs(disc) <= MARGIN_NOISE * scale), 0.0, root)
        joint3 = xp.stack([-b + root, -b - root], axis=-1)
        y = constant(xp, c, pw) + joint3[..., None] * constant(xp, h3, pw)
        valid3 = xp.broadcast_to((disc >= -1e-9 * scale)[:, None], joint3.shape)
        margin3 = xp.broadcast_to(disc[:, None], joint3.shape)
        closest = math.sqrt(max(float((c - s) @ (c - s)) - b * b, 0.0))
        value3, low3, high3 = distance, np.full(N, closest), np.full(N, np.inf)
        R3 = xp.broadcast_to(constant(xp, np.eye(3), pw), (*joint3.shape, 3, 3))
        third = ("extended", "reversed")
    theta1, theta2, valid12, rest, degenerate = two_rotations(
        h1, h2, y - S, (pw - S)[:, None, :], theta1_free=q_ref[:, :1])
    joint3 = xp.broadcast_to(joint3[:, :, None], theta1.shape)
    valid = valid3[:, :, None] & valid12
    q = xp.reshape(xp.stack([theta1, theta2, joint3], axis=-1), (N, 4, 3))
    R = axis_rotation(h1, theta1) @ axis_rotation(h2, theta2) @ R3[:, :, None, ...]
    h2_world = rotate(h1, theta1, h2)
    wrist = xp.broadcast_to(pw[:, None, None, :], (N, 2, 2, 3))
    H1 = constant(xp, h1, pw)
    right = arm_side(H1, h2_world, xp.broadcast_to(S, wrist.shape), wrist)
    labels = [Label(xp.reshape(right, (N, 4)), "right", "left")]
    if chain.kinds[2] == "R":
        elbow_world = S + rotate(h1, theta1, rotate(h2, theta2, chain.points[2] - s))
        labels.append(Label(xp.reshape(elbow_up(H1, xp.broadcast_to(S, wrist.shape),
                                                elbow_world, wrist), (N, 4)), *third))
    else:
        extended = constant(xp, [1.0, 0.0], pw) > 0.5
        labels.append(Label(xp.reshape(xp.broadcast_to(extended[None, :, None], (N, 2, 2)),
                                       (N, 4)), *third))
    reach_fail = ~xp.any(valid3, axis=-1)
    failures = [_reach_note("the shoulder (where axes 1 and 2 meet)", value3, low3, high3,
                            reach_fail, "the wrist centre")]
    real = xp.any(xp.reshape(valid, (N, 2, 2)), axis=-1)
    singular = [
        Note(xp.any(degenerate & real, axis=-1), lambda k: (
            "the wrist centre is on axis 1: θ1 is free; θ1 set to its value in q_near")),
        Note(xp.any((xp.abs(margin3) < NEAR_SINGULAR) & real, axis=-1),
             lambda k: "joint 3 is at the limit of reach: its two roots coincide"),
        Note(xp.any((xp.abs(rest) < NEAR_SINGULAR) & ~degenerate & real, axis=-1),
             lambda k: (
            "the arm from the shoulder to the wrist centre lies in the plane of axes 1 and 2: "
            "the left and right arms coincide")),
    ]
    return ArmSolution(q, xp.reshape(valid, (N, 4)), xp.reshape(R, (N, 4, 3, 3)), labels,
                       singular, failures)


def cylindrical(plan: Plan, pw: FloatArray, q_ref: FloatArray) -> ArmSolution:
    r"""A revolute joint then two prismatic ones (the cylindrical arm of Example 3.2).

    The slides move the wrist centre to :math:`y = c + d_2 h_2 + d_3 h_3`; joint 1
    keeps its height along :math:`h_1` (a linear equation in d2, d3) and its
    distance from axis 1 (a quadratic), then θ1 turns y onto the target
    (subproblem 1). Two roots: the arm reaching out or back through the axis.
    """
    chain = plan.chain
    h1, h2, h3 = chain.axes[:3]
    p1 = chain.points[0]
    c = plan.point
    N = pw.shape[0]
    xp = namespace(pw)
    a2, a3 = float(h1 @ h2), float(h1 @ h3)
    swap = abs(a3) > abs(a2)
    u, v_dir, a_u, a_v = (h3, h2, a3, a2) if swap else (h2, h3, a2, a3)
    b = (pw - constant(xp, c, pw)) @ constant(xp, h1, pw)
    P = np.eye(3) - np.outer(h1, h1)
    w0 = constant(xp, P @ (c - p1), pw)[None, :] + (b / a_u)[:, None] * constant(xp, P @ u, pw)
    v = P @ v_dir - (a_v / a_u) * (P @ u)
    target = _norm((pw - constant(xp, p1, pw)) @ constant(xp, P, pw))
    A = float(v @ v)
    B = w0 @ constant(xp, v, pw)
    C = dot(xp, w0, w0) - target * target
    disc = B * B - A * C
    root = xp.sqrt(xp.maximum(disc, 0.0))
    t = xp.stack([(-B + root) / A, (-B - root) / A], axis=-1)  # (N, 2) along v_dir
    s_u = (b[:, None] - a_v * t) / a_u
    d2, d3 = (t, s_u) if swap else (s_u, t)
    y = constant(xp, c, pw) + d2[..., None] * constant(xp, h2, pw) \
        + d3[..., None] * constant(xp, h3, pw)
    p1_ = constant(xp, p1, pw)
    theta1 = rotation_to(h1, y - p1_, (pw - p1_)[:, None, :])
    degenerate = target < 1e-14
    theta1 = xp.where(degenerate[:, None], q_ref[:, :1], theta1)
    valid = xp.broadcast_to((disc >= -1e-9 * xp.maximum(target * target, 1.0))[:, None], t.shape)
    q = xp.stack([theta1, d2, d3], axis=-1)
    R = axis_rotation(h1, theta1)
    extended = constant(xp, [1.0, 0.0], pw) > 0.5
    labels = [Label(xp.broadcast_to(extended, (N, 2)), "extended", "reversed")]
    failures = [Note(disc < -1e-9, lambda k: (
        f"the wrist centre is {target[k]:.6g} m from axis 1; the slides cannot reach that "
        "distance at this height"))]
    singular = [Note(xp.abs(disc) < NEAR_SINGULAR, lambda k: "the two slide solutions coincide"),
                Note(degenerate, lambda k: "the wrist centre is on axis 1: θ1 is free; "
                     "θ1 set to its value in q_near")]
    return ArmSolution(q, owned(xp, valid), R, labels, singular, failures)


def cartesian(plan: Plan, pw: FloatArray, q_ref: FloatArray) -> ArmSolution:
    """Three prismatic joints: :math:`c + \\sum d_i h_i = o_c`, one linear solve."""
    chain = plan.chain
    N = pw.shape[0]
    xp = namespace(pw)
    # d = D^-1 (o_c - c), D = [h1 h2 h3] (a property of the arm: inverted once)
    D_inverse_t = np.linalg.inv(chain.axes[:3].T).T
    d = (pw - constant(xp, plan.point, pw)) @ constant(xp, D_inverse_t, pw)
    q = d[:, None, :]
    R = xp.broadcast_to(constant(xp, np.eye(3), pw), (N, 1, 3, 3))
    valid = constant(xp, np.ones((N, 1)), pw) > 0.5
    return ArmSolution(q, valid, R, [], [], [])


def _sinusoid(k: FloatArray, v: FloatArray, w: Any) -> tuple[Any, ...]:
    r"""``(a, b, c)`` with :math:`w \cdot \mathrm{rot}(k,\theta) v = a + b\cos\theta + c\sin\theta`.

    ``k``, ``v`` (3,) are NumPy constants of the arm; ``w`` (3,) gives floats, (N, 3) of
    any array library gives arrays (N,) of it.
    """
    along = float(k @ v) * k
    vectors = (along, v - along, np.cross(k, v))
    if isinstance(w, np.ndarray) and w.ndim == 1:
        return tuple(float(w @ vector) for vector in vectors)
    xp = namespace(w)
    return tuple(dot(xp, w, constant(xp, vector, w)) for vector in vectors)


QUARTIC_STEPS = 40
"""Aberth–Ehrlich iterations of the quartic's roots on the array path (cubic convergence
from a circle that encloses every root: simple roots are exact to rounding long before)."""


def _quartic_roots(monic: Any) -> tuple[Any, Any]:
    r"""Real and imaginary parts (N, 4) of the roots of
    :math:`t^4 + c_1 t^3 + c_2 t^2 + c_3 t + c_4`, ``monic`` (N, 4) the :math:`c_i`.

    NumPy: the eigenvalues of the companion matrix. Other array libraries (no ``eigvals``
    in the array API standard): the Aberth–Ehrlich iteration
    :math:`z_k \leftarrow z_k - w_k / (1 - w_k \sum_{j \ne k} (z_k - z_j)^{-1})`,
    :math:`w_k = p(z_k)/p'(z_k)`, :data:`QUARTIC_STEPS` times from four points on the circle
    of Fujiwara's bound :math:`2 \max_i |c_i|^{1/i}`. Both then take two Newton steps (a
    step that would not be finite, at coincident iterates, is skipped); :func:`_refine_arm`
    then brings either to the arm's own rounding.
    """
    xp = namespace(monic)
    complex_dtype = np.complex128 if xp is np else (
        xp.complex128 if monic.dtype == xp.float64 else xp.complex64)
    c = [xp.astype(monic[:, i:i + 1], complex_dtype) for i in range(4)]

    def ratio(z: Any) -> Any:
        value = (((z + c[0]) * z + c[1]) * z + c[2]) * z + c[3]
        slope = ((4.0 * z + 3.0 * c[0]) * z + 2.0 * c[1]) * z + c[2]
        return value / slope

    def finite(z: Any) -> Any:
        return xp.isfinite(xp.real(z)) & xp.isfinite(xp.imag(z))

    if xp is np:
        N = monic.shape[0]
        companion = np.zeros((N, 4, 4))
        companion[:, 0, :] = -monic
        companion[:, 1, 0] = companion[:, 2, 1] = companion[:, 3, 2] = 1.0
        z = np.linalg.eigvals(companion)
    else:
        z = _aberth_start(xp, monic, complex_dtype)
    off = constant(xp, 1.0 - np.eye(4), monic) > 0.5
    for _ in range(0 if xp is np else QUARTIC_STEPS):
        w = ratio(z)
        gap = z[:, :, None] - z[:, None, :]
        gap = xp.where(off, gap, xp.ones_like(gap))
        pull = xp.sum(xp.where(off, 1.0 / gap, xp.zeros_like(gap)), axis=-1)
        moved = z - w / (1.0 - w * pull)
        z = xp.where(finite(moved), moved, z)
    for _ in range(2):  # both ways: the roots to rounding, whatever found them
        moved = z - ratio(z)
        z = xp.where(finite(moved), moved, z)
    return xp.real(z), xp.imag(z)


def _aberth_start(xp: Any, monic: Any, complex_dtype: Any) -> Any:
    """Four points (N, 4) on the circle of Fujiwara's bound, off the real axis."""
    bound = xp.max(xp.stack([xp.abs(monic[:, i]) ** (1.0 / (i + 1)) for i in range(4)],
                            axis=-1), axis=-1)
    radius = 2.0 * xp.maximum(bound, 1e-3)[:, None]
    angle = constant(xp, 2.0 * np.pi * np.arange(4) / 4 + 0.4, monic)
    return (xp.astype(radius * xp.cos(angle), complex_dtype)
            + xp.astype(radius * xp.sin(angle), complex_dtype) * 1j)


def _sorted_roots(t: Any, real: Any) -> tuple[Any, Any]:
    """Roots ``t`` (N, 4) with mask ``real``, real roots first in ascending order: one order
    for every way of finding them (five compare-exchanges, no data-dependent branch)."""
    xp = namespace(t)
    key = xp.where(real, t, float("inf"))
    columns = [(key[:, i], t[:, i], real[:, i]) for i in range(4)]
    for i, j in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):
        first, second = columns[i], columns[j]
        swap = second[0] < first[0]
        columns[i] = tuple(xp.where(swap, b, a) for a, b in zip(first, second))
        columns[j] = tuple(xp.where(swap, a, b) for a, b in zip(first, second))
    return (xp.stack([column[1] for column in columns], axis=-1),
            xp.stack([column[2] for column in columns], axis=-1))


def _pieper_quartic(K: Any, f: Any) -> tuple[Any, Any, Any]:
    r"""Roots θ of :math:`|K u + f|^2 = 1`, :math:`u = (\cos\theta, \sin\theta)`, via t = tan(θ/2).

    Returns θ (N, 4) (real roots first, ascending), the relative size of the leading
    coefficient (N,) and the mask of real roots (N, 4).
    """
    xp = namespace(K)
    Q = xp.matrix_transpose(K) @ K
    ell = (xp.matrix_transpose(K) @ f[:, :, None])[:, :, 0]
    r0 = dot(xp, f, f) - 1.0
    q11, q12, q22 = Q[:, 0, 0], Q[:, 0, 1], Q[:, 1, 1]
    l1, l2 = ell[:, 0], ell[:, 1]
    # (1-t^2)^2 q11 + 4 t (1-t^2) q12 + 4 t^2 q22 + 2 l1 (1-t^4) + 4 l2 t (1+t^2) + r0 (1+t^2)^2
    coefficients = xp.stack([
        q11 - 2 * l1 + r0,                    # t^4
        -4 * q12 + 4 * l2,                    # t^3
        -2 * q11 + 4 * q22 + 2 * r0,          # t^2
        4 * q12 + 4 * l2,                     # t^1
        q11 + 2 * l1 + r0,                    # t^0
    ], axis=-1)
    lead = coefficients[:, 0]
    relative = xp.abs(lead) / xp.maximum(xp.max(xp.abs(coefficients), axis=-1), 1e-300)
    safe = relative > 1e-12
    monic = coefficients[:, 1:] / xp.where(safe, lead, 1.0)[:, None]
    t, imaginary = _quartic_roots(monic)
    real = (xp.abs(imaginary) <= 1e-7 * (1.0 + xp.abs(t))) & safe[:, None]
    t, real = _sorted_roots(t, real)
    return 2.0 * xp.atan(t), relative, real


PIEPER_NEWTON_STEPS = 2
"""Newton steps of :func:`_refine_arm` on every branch of Pieper's solution."""


def _refine_arm(chain: Any, c: FloatArray, pw: Any, theta1: Any, theta2: Any, theta3: Any
                ) -> tuple[Any, Any, Any]:
    r"""θ1..θ3 (N, m) refined by Newton steps on the position of the wrist centre itself,
    :math:`o(\theta) = E_1 E_2 E_3\, c = o_c` (3 equations, 3 unknowns, Cramer's rule).

    Pieper's quartic can be worse conditioned than the arm: a root of it is as exact as
    the polynomial's rounding, which θ2 and θ3 amplify. The Newton step
    :math:`\Delta\theta = J^{-1}(o_c - o(\theta))`, with the columns
    :math:`h_i' \times (o - p_i')` of the joints' world lines, brings every branch to the
    rounding of the arm itself; a step that is not finite, not small (1e-6 rad) or of a
    singular J (|det| ≤ 1e-12) is not taken.
    """
    xp = namespace(theta1)
    h1, h2, h3 = chain.axes[:3]
    p1, p2, p3 = chain.points[:3]
    P1, P21, P32 = (constant(xp, point, pw) for point in (p1, p2 - p1, p3 - p2))
    target = pw[:, None, :]
    for _ in range(PIEPER_NEWTON_STEPS):
        t1 = theta1
        y3 = rotate(h2, theta2, rotate(h3, theta3, c - p3) + P32)  # from p2, before E1
        o = P1 + rotate(h1, t1, y3 + P21)
        h2w = rotate(h1, t1, h2)
        p2w = P1 + rotate(h1, t1, p2 - p1)
        h3w = rotate(h1, t1, rotate(h2, theta2, h3))
        p3w = P1 + rotate(h1, t1, rotate(h2, theta2, p3 - p2) + P21)
        H1 = xp.broadcast_to(constant(xp, h1, pw), o.shape)
        j = [cross(xp, H1, o - P1), cross(xp, h2w, o - p2w), cross(xp, h3w, o - p3w)]
        r = target - o
        det = dot(xp, j[0], cross(xp, j[1], j[2]))
        safe = xp.abs(det) > 1e-12
        scale = xp.where(safe, det, 1.0)
        steps = [dot(xp, r, cross(xp, j[1], j[2])) / scale,
                 dot(xp, j[0], cross(xp, r, j[2])) / scale,
                 dot(xp, j[0], cross(xp, j[1], r)) / scale]
        small = safe & xp.isfinite(steps[0]) & xp.isfinite(steps[1]) & xp.isfinite(steps[2])
        small = small & (xp.abs(steps[0]) < 1e-6) & (xp.abs(steps[1]) < 1e-6) \
            & (xp.abs(steps[2]) < 1e-6)
        theta1, theta2, theta3 = (xp.where(small, angle + step, angle)
                                  for angle, step in zip((theta1, theta2, theta3), steps))
    return theta1, theta2, theta3


def pieper(plan: Plan, pw: FloatArray, q_ref: FloatArray) -> ArmSolution:
    r"""Any 3R positioner (Pieper's case of a spherical wrist): a quartic in tan(θ1/2).

    With :math:`u = E_1^{-1} o_c = E_2 E_3 c`, joint 2 keeps both the distance of u
    from a point :math:`p_2` of its axis and its height along :math:`h_2`:

    .. math::
        |E_3 c - p_2|^2 = |E_1^{-1} o_c - p_2|^2,\qquad
        h_2 \cdot E_3 c = h_2 \cdot E_1^{-1} o_c .

    Both are linear in :math:`(\cos\theta_1, \sin\theta_1, \cos\theta_3, \sin\theta_3)`,
    :math:`M_3 (c_3, s_3)^T = M_1 (c_1, s_1)^T + e`; with :math:`M_3` invertible (a
    property of the arm, checked when the structure is detected),
    :math:`|M_3^{-1}(M_1 u_1 + e)|^2 = 1` is a quartic in :math:`t = \tan(\theta_1/2)`
    (Pieper's reduction [1]_), solved through its companion matrix (NumPy) or by the
    Aberth–Ehrlich iteration (other array libraries, :func:`_quartic_roots`). θ3 follows
    linearly and θ2 by subproblem 1. Up to four branches, the real roots of the quartic
    in ascending order.

    References
    ----------
    .. [1] D. L. Pieper, *The kinematics of manipulators under computer control*,
       PhD thesis, Stanford University, 1968.
    """
    chain = plan.chain
    h1, h2, h3 = chain.axes[:3]
    p1, p2, p3 = chain.points[:3]
    c = plan.point
    xp = namespace(pw)
    x = pw - constant(xp, p1, pw)
    w1 = p1 - p2
    v3, w3 = c - p3, p3 - p2
    # distance equation: (p1 - p2)·R1^T x = x·R1 (p1 - p2), a sinusoid in θ1
    a1, b1, g1 = _sinusoid(h1, w1, x)
    a3, b3, g3 = _sinusoid(h3, v3, w3)
    e_dist = a1 - a3 + 0.5 * (float(w1 @ w1) + dot(xp, x, x) - float(w3 @ w3 + v3 @ v3))
    # height equation along h2
    ha1, hb1, hg1 = _sinusoid(h1, h2, x)
    ha3, hb3, hg3 = _sinusoid(h3, v3, h2)
    e_height = float(h2 @ p1) + ha1 - float(h2 @ p3) - ha3
    M3 = np.array([[b3, g3], [hb3, hg3]])
    inverse3 = np.linalg.inv(M3)
    # (c3, s3) = K (c1, s1) + f
    M1 = xp.stack([xp.stack([b1, g1], axis=-1), xp.stack([hb1, hg1], axis=-1)], axis=-2)
    K = constant(xp, inverse3, pw) @ M1  # (N, 2, 2)
    f = xp.stack([e_dist, e_height], axis=-1) @ constant(xp, inverse3.T, pw)
    # θ1 = φ0 + 2 atan(t); of φ0 = 0 and π/2 take, per pose, the one whose quartic
    # keeps its degree (a root near θ1 = φ0 + π sends t to infinity)
    turn = constant(xp, [[0.0, -1.0], [1.0, 0.0]], pw)  # (c1, s1) = turn (c', s'), φ0 = π/2
    first, lead_first, real_first = _pieper_quartic(K, f)
    second, lead_second, real_second = _pieper_quartic(K @ turn, f)
    use_second = (lead_second > lead_first)[:, None]
    theta1 = xp.where(use_second, second + 0.5 * np.pi, first)
    real = xp.where(use_second, real_second, real_first)
    u1 = xp.stack([xp.cos(theta1), xp.sin(theta1)], axis=-1)
    u3 = (K[:, None, :, :] @ u1[..., None])[..., 0] + f[:, None, :]
    theta3 = xp.atan2(u3[..., 1], u3[..., 0])
    on_circle = xp.abs(xp.sqrt(u3[..., 0] ** 2 + u3[..., 1] ** 2) - 1.0) <= 1e-6
    P1, P2, P3 = (constant(xp, point, pw) for point in (p1, p2, p3))
    x_rot = P1 + rotate(h1, -theta1, x[:, None, :])
    y = P3 + rotate(h3, theta3, v3)
    theta2 = rotation_to(h2, y - P2, x_rot - P2)
    valid = real & on_circle
    theta1, theta2, theta3 = _refine_arm(chain, c, pw, theta1, theta2, theta3)
    q = xp.stack([theta1, theta2, theta3], axis=-1)
    R = axis_rotation(h1, theta1) @ axis_rotation(h2, theta2) @ axis_rotation(h3, theta3)
    shoulder_world = P1 + rotate(h1, theta1, p2 - p1)
    h2_world = rotate(h1, theta1, h2)
    elbow_world = shoulder_world + rotate(h1, theta1, rotate(h2, theta2, p3 - p2))
    wrist = xp.broadcast_to(pw[:, None, :], elbow_world.shape)
    H1 = constant(xp, h1, pw)
    labels = [
        Label(arm_side(H1, h2_world, shoulder_world, wrist), "right", "left"),
        Label(elbow_up(H1, shoulder_world, elbow_world, wrist), "elbow-up", "elbow-down"),
    ]
    failures = [Note(~xp.any(valid, axis=1), lambda k: (
        "the wrist centre is out of reach: Pieper's quartic in tan(θ1/2) has no real root"))]
    return ArmSolution(q, owned(xp, valid), R, labels, [], failures)


def solve(plan: Plan, pw: FloatArray, q_ref: FloatArray) -> ArmSolution:
    """Dispatch on ``plan.position``."""
    solver = {"elbow": elbow, "shoulder": shoulder, "prismatic": cylindrical,
              "cartesian": cartesian, "pieper": pieper}[plan.position]
    return solver(plan, pw, q_ref)
