r"""Closed forms for parallel axes: three parallel axes (UR type) and planar/SCARA chains.

Neither family has a spherical wrist; both use that a rotation about an axis
parallel to h leaves components along h alone, and that rotations about parallel
axes add up.

- :func:`three_parallel` — 6R arms with axes 2 ∥ 3 ∥ 4 and axes 5, 6 meeting
  (Universal Robots UR3/UR5/UR10 and their kin): θ1 and θ5 from subproblem 4,
  θ6 and θ2 + θ3 + θ4 from subproblem 1, then the planar elbow θ2, θ3
  (subproblems 3 and 1): eight solutions.
- :func:`planar` — every axis parallel: the planar 2R of Example 3.1 and the
  SCARA of Example 4.4 (4.55)–(4.62), which reaches only orientations about its
  axes (4.56).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from dhkin.ik.closed_form.candidates import Candidates, Label, Note
from dhkin.ik.decoupling import FREE_TOL, axis_rotation
from dhkin.ik.position import (
    NEAR_SINGULAR,
    arm_side,
    elbow_up,
    shoulder_offset_note,
    stretched_note,
)
from dhkin.ik.structure import Plan
from dhkin.ik.subproblems import (
    MARGIN_NOISE,
    constant,
    cross,
    dot,
    namespace,
    owned,
    rotate,
    rotation_at_distance,
    rotation_in_plane,
    rotation_to,
)

__all__ = ["planar", "three_parallel"]

FloatArray = npt.NDArray[np.float64]


def _norm(v: FloatArray) -> FloatArray:
    xp = namespace(v)
    return xp.sqrt(dot(xp, v, v))


def _wrapped(xp: object, angle: FloatArray) -> FloatArray:
    """``angle`` into [-π, π]: the argument of exp(i angle), as ``np.angle(np.exp(1j * angle))``."""
    return xp.atan2(xp.sin(angle), xp.cos(angle))  # type: ignore[attr-defined]


def _perpendicular(h: FloatArray) -> FloatArray:
    """A unit vector perpendicular to the unit vector h."""
    trial = np.eye(3)[int(np.argmin(np.abs(h)))]
    v = trial - (trial @ h) * h
    return v / np.linalg.norm(v)


def three_parallel(plan: Plan, G: FloatArray, q_ref: FloatArray) -> Candidates:
    r"""All solutions of a 6R arm with axes 2 ∥ 3 ∥ 4 and axes 5, 6 meeting at w.

    With :math:`G = T M^{-1} = E_1 \cdots E_6` and :math:`h = h_2`:

    1. :math:`h^T E_1^{-1} G w = h^T w` (joints 2–6 keep w's height along h):
       subproblem 4 in θ1 — the shoulder, two roots.
    2. :math:`h^T R_1^T R_G h_6 = h^T \mathrm{rot}(h_5, \theta_5) h_6`: subproblem 4
       in θ5 — the wrist, two roots.
    3. :math:`\mathrm{rot}(h_6, -\theta_6) R_5^T h = R_G^T R_1 h`: θ6 by subproblem 1
       (free when axis 6 is parallel to h, s5 = 0: taken from ``q_ref``).
    4. :math:`\mathrm{rot}(h, \theta_2+\theta_3+\theta_4) = R_1^T R_G R_6^T R_5^T`.
    5. The planar elbow carries :math:`p_4` to :math:`E_1^{-1} G w - R_{234}(w - p_4)`:
       θ3 by subproblem 3, θ2 by subproblem 1, θ4 by difference.
    """
    chain = plan.chain
    h1, h2, h3, _, h5, h6 = chain.axes
    p1, p2, p3, p4 = chain.points[:4]
    w = plan.point
    N = G.shape[0]
    xp = namespace(G)
    R_G = G[:, :3, :3]
    if xp is np:
        pt = np.einsum("nij,j->ni", R_G, w) + G[:, :3, 3]
    else:
        pt = R_G @ constant(xp, w, G) + G[:, :3, 3]
    p1_ = constant(xp, p1, G)
    roots1 = rotation_in_plane(h2, h1, pt - p1_, h2 @ (w - p1))
    theta1 = xp.where(roots1.degenerate[:, None], q_ref[:, :1], -roots1.theta)  # (N, 2)
    R1 = axis_rotation(h1, theta1)  # (N, 2, 3, 3)
    if xp is np:
        # R_G^T R1 h2
        h2_in_G = np.einsum("nij,nbi->nbj", R_G, np.einsum("nbij,j->nbi", R1, h2))
        d5 = np.einsum("nbi,i->nb", h2_in_G, h6)
    else:
        h2_in_G = (xp.matrix_transpose(R_G)[:, None, ...]
                   @ (R1 @ constant(xp, h2, G))[..., None])[..., 0]
        d5 = h2_in_G @ constant(xp, h6, G)
    roots5 = rotation_in_plane(h2, h5, h6, d5)  # (N, 2, 2)
    theta5 = _accurate_theta5(roots5, h2, h5, h6, h2_in_G, d5)
    R5 = axis_rotation(h5, theta5)  # (N, 2, 2, 3, 3)
    if xp is np:
        source = np.einsum("nbcji,j->nbci", R5, h2)  # R5^T h2
    else:
        source = xp.matrix_transpose(R5) @ constant(xp, h2, G)
    target6 = xp.broadcast_to(h2_in_G[:, :, None, :], source.shape)
    h6_ = constant(xp, h6, G)
    off_axis = _norm(source - (source @ h6_)[..., None] * h6_)
    free6 = off_axis < FREE_TOL
    theta6 = -rotation_to(h6, source, target6)
    # nearly aligned (s5 below NEAR_SINGULAR): θ6 is known only to rounding / s5, so it is
    # moved, where needed, to the nearest value at which the elbow reaches; aligned
    # (below FREE_TOL): θ6 is free and taken from q_ref. Other libraries than NumPy always
    # take this step (no branch on the data, so that jax.jit traces it).
    near6 = off_axis < NEAR_SINGULAR
    if xp is not np or np.any(near6):
        reference = xp.where(free6, q_ref[:, None, None, 5], theta6)
        moved = _free_theta6(chain, plan.point, G, pt, theta1, theta5, reference)
        # a computed θ6 is moved only within its own uncertainty (rounding / s5): a
        # larger move would make a solution of a branch that does not reach the pose
        within = xp.abs(_wrapped(xp, moved - theta6)) \
            <= MARGIN_NOISE / xp.maximum(off_axis, 1e-300)
        theta6 = xp.where(free6 | (near6 & within), moved, theta6)
    R6 = axis_rotation(h6, theta6)
    R14 = xp.matrix_transpose(R1)[:, :, None, ...] @ R_G[:, None, None, ...] \
        @ xp.matrix_transpose(R6) @ xp.matrix_transpose(R5)
    v = _perpendicular(h2)
    x = p1_ + rotate(h1, -theta1, (pt - p1_)[:, None, :])  # (N, 2, 3)
    if xp is np:
        theta234 = rotation_to(h2, v, np.einsum("nbcij,j->nbci", R14, v))
        z = x[:, :, None, :] - np.einsum("nbcij,j->nbci", R14, w - p4)  # (N, 2, 2, 3)
    else:
        theta234 = rotation_to(h2, v, R14 @ constant(xp, v, G))
        z = x[:, :, None, :] - R14 @ constant(xp, w - p4, G)
    p2_ = constant(xp, p2, G)
    roots3 = rotation_at_distance(h3, p4 - p3, p2 - p3, _norm(z - p2_))  # (N, 2, 2, 2)
    theta3 = roots3.theta
    elbow_arm = constant(xp, p3, G) + rotate(h3, theta3, p4 - p3)
    theta2 = rotation_to(h2, elbow_arm - p2_, (z - p2_)[:, :, :, None, :])
    theta4 = theta234[..., None] - theta2 - theta3
    shape = theta3.shape
    q = xp.reshape(xp.stack([
        xp.broadcast_to(theta1[:, :, None, None], shape), theta2, theta3, theta4,
        xp.broadcast_to(theta5[:, :, :, None], shape), xp.broadcast_to(theta6[..., None], shape),
    ], axis=-1), (N, 8, 6))
    valid = (roots1.valid[:, :, None, None] & roots5.valid[..., None] & roots3.valid)
    t1 = xp.broadcast_to(theta1[:, :, None, None], shape)
    shoulder_world = p1_ + rotate(h1, t1, p2 - p1)
    h2_world = rotate(h1, t1, h2)
    elbow_world = shoulder_world + rotate(h1, t1, rotate(h2, theta2, p3 - p2))
    z_arm = xp.broadcast_to((z - p1_)[:, :, :, None, :], elbow_world.shape)
    wrist_world = p1_ + rotate(h1, t1, z_arm)
    h1_ = constant(xp, h1, G)
    labels = [
        Label(xp.reshape(arm_side(h1_, h2_world, shoulder_world, wrist_world), (N, 8)),
              "right", "left"),
        Label(xp.reshape(elbow_up(h1_, shoulder_world, elbow_world, wrist_world), (N, 8)),
              "elbow-up", "elbow-down"),
        Label(xp.reshape(xp.broadcast_to((xp.sin(theta5) < 0)[..., None], shape), (N, 8)),
              "flip", "no-flip"),
    ]
    reach_fail = ~xp.any(xp.reshape(roots3.valid, (N, math.prod(roots3.valid.shape[1:]))),
                         axis=-1)
    failures = [
        Note(~roots1.valid[:, 0], lambda k: (
            f"the point where axes 5 and 6 meet lies {roots1.high[k]:.6g} m from axis 1 across "
            f"the arm, less than the offset {roots1.value[k]:.6g} m along axis 2")),
        Note(~xp.any(roots5.valid, axis=(-1, -2)), lambda k: (
            "the tool's axis cannot be oriented: axis 6 would need a tilt the wrist lacks")),
        Note(reach_fail, lambda k: (
            f"the wrist is {float(np.min(roots3.value[k])):.6g} m from the shoulder (axis 2); "
            f"the elbow reaches only {float(np.min(roots3.low[k])):.6g} to "
            f"{float(np.max(roots3.high[k])):.6g} m")),
    ]
    singular = [
        Note(roots1.high < NEAR_SINGULAR, lambda k: (
            "the wrist point is on axis 1: θ1 is free; θ1 set to its value in q_near")),
        Note(xp.any((off_axis < NEAR_SINGULAR) & xp.any(valid, axis=-1), axis=(-1, -2)),
             lambda k: (
            f"axis 6 is parallel to axes 2–4 (s5 = {float(np.min(off_axis[k])):.2g}): θ6 and "
            "θ2 + θ3 + θ4 are coupled"
            + ("; θ6 set to its value in q_near (or the nearest value at which the elbow "
               "reaches)" if np.any(free6[k]) else ""))),
        shoulder_offset_note(roots1, "the point where axes 5 and 6 meet"),
        stretched_note(roots3.margin, valid, "θ2, θ3, θ4 are coupled"),
    ]
    return Candidates(q, xp.reshape(valid, (N, 8)), labels, singular, failures)


def _accurate_theta5(roots: object, h2: FloatArray, h5: FloatArray, h6: FloatArray,
                     v: FloatArray, d5: FloatArray) -> FloatArray:
    r"""θ5 = φ ± δ of subproblem 4, with δ exact near the wrist singularity (s5 → 0).

    :math:`r\cos\delta = d_5 - C` gives δ only to :math:`\sqrt{\epsilon}` where δ is
    small. With κ = 1 − r − C (a constant of the arm; zero where axis 6 can align
    with axes 2–4) and :math:`1 - d_5 = 2\sin^2(\gamma/2)`, γ the angle between
    :math:`v = R_G^T R_1 h_2` and :math:`h_6` taken from its sine and cosine,

    .. math:: 2 r \sin^2(\delta/2) = 2\sin^2(\gamma/2) - \kappa,

    which keeps every digit of a small δ; likewise with cosines (κ' = 1 − r + C)
    for δ near π, where axis 6 turns against axes 2–4.
    """
    theta = roots.theta  # type: ignore[attr-defined]
    C = float((h2 @ h5) * (h5 @ h6))
    a = h6 - (h5 @ h6) * h5
    r = float(np.hypot(h2 @ a, h2 @ np.cross(h5, h6)))
    if r < 1e-12:
        return theta
    kappa = 1.0 - r - C
    kappa = 0.0 if abs(kappa) < 1e-12 else kappa  # the arm can align axis 6 with axis 2
    kappa_back = 1.0 - r + C
    kappa_back = 0.0 if abs(kappa_back) < 1e-12 else kappa_back  # ... or against it
    xp = namespace(v)
    if xp is np:
        sine = np.linalg.norm(np.cross(v, h6), axis=-1)
    else:
        normal = cross(xp, v, constant(xp, h6, v))
        sine = xp.sqrt(xp.sum(normal * normal, axis=-1))
    gamma = xp.atan2(sine, d5)
    half = (2.0 * xp.sin(0.5 * gamma) ** 2 - kappa) / (2.0 * r)
    half_back = (2.0 * xp.cos(0.5 * gamma) ** 2 - kappa_back) / (2.0 * r)
    delta = xp.where(
        half < 0.25, 2.0 * xp.asin(xp.sqrt(xp.clip(half, 0.0, 1.0))),
        xp.where(half_back < 0.25, np.pi - 2.0 * xp.asin(xp.sqrt(xp.clip(half_back, 0.0, 1.0))),
                 0.5 * (theta[..., 0] - theta[..., 1])))
    phi = 0.5 * (theta[..., 0] + theta[..., 1])
    return xp.stack([phi + delta, phi - delta], axis=-1)


def _free_theta6(chain: object, w: FloatArray, G: FloatArray, pt: FloatArray, theta1: FloatArray,
                 theta5: FloatArray, reference: FloatArray) -> FloatArray:
    r"""θ6 at s5 = 0, where axis 6 joins axes 2–4 and θ6 trades against θ2 + θ3 + θ4.

    The point that the elbow must reach, :math:`z(\theta_6) = x - A\,\mathrm{rot}(h_6,-\theta_6)\,b`
    (:math:`A = R_1^T R_G`, :math:`b = R_5^T (w - p_4)`), runs on a circle as θ6 turns.
    θ6 is ``reference`` (its value in ``q_ref``, or the value computed from a nearly
    aligned axis 6) where the elbow reaches that point; otherwise the nearest θ6 that
    brings the point to the edge of the elbow's reach (subproblem 3).
    """
    axes, points = chain.axes, chain.points  # type: ignore[attr-defined]
    h1, h3, h5, h6 = axes[0], axes[2], axes[4], axes[5]
    p1, p2, p3, p4 = points[:4]
    xp = namespace(G)
    R1 = axis_rotation(h1, theta1)[:, :, None, ...]  # (N, 2, 1, 3, 3)
    A = xp.matrix_transpose(R1) @ G[:, None, None, :3, :3]
    p1_, p2_ = constant(xp, p1, G), constant(xp, p2, G)
    x = p1_ + rotate(h1, -theta1, (pt - p1_)[:, None, :])
    if xp is np:
        b = np.einsum("nbcji,j->nbci", axis_rotation(h5, theta5), w - p4)
        target = np.einsum("nbcji,nbcj->nbci", A,
                           np.broadcast_to((x - p2)[:, :, None, :], b.shape))
    else:
        b = xp.matrix_transpose(axis_rotation(h5, theta5)) @ constant(xp, w - p4, G)
        target = (xp.matrix_transpose(A) @ (x - p2_)[:, :, None, :, None])[..., 0]
    reach = rotation_at_distance(h3, p4 - p3, p2 - p3, 0.0)
    low, high = float(np.max(reach.low)), float(np.min(reach.high))
    distance = _norm(rotate(h6, -reference, b) - target)
    inside = (distance >= low) & (distance <= high)
    edge = xp.clip(distance, low + 1e-9 * (high - low), high - 1e-9 * (high - low))
    roots = rotation_at_distance(h6, b, target, edge)
    choices = -roots.theta
    gap = xp.abs(_wrapped(xp, choices - reference[..., None]))
    # the root nearer to the reference (the first where both are as near, as argmin)
    nearest = xp.where(gap[..., 1] < gap[..., 0], choices[..., 1], choices[..., 0])
    return xp.where(inside, reference, nearest)


def planar(plan: Plan, G: FloatArray, q_ref: FloatArray) -> Candidates:
    r"""Chains whose axes are all parallel to h: planar 2R/3R arms and the SCARA.

    The revolute angles add up to the rotation of the target about h (the
    seed's (4.57)); the first two revolute joints place a point of the plane
    (the axis of the third revolute joint, or the tool) by the law of cosines
    (4.58)–(4.60); a prismatic joint along h sets the height (4.62). An orientation
    that is not a rotation about h (4.56) leaves candidates that miss the pose and
    are discarded with their error as reason.
    """
    chain = plan.chain
    h = chain.axes[0]
    N = G.shape[0]
    revolute = [i for i, kind in enumerate(chain.kinds) if kind == "R"]
    prismatic = [i for i, kind in enumerate(chain.kinds) if kind == "P"]
    sign = [float(x) for x in np.sign(chain.axes @ h)]  # axes may point along -h: θ about
    # -h is -θ about h
    xp = namespace(G)
    R_G = G[:, :3, :3]
    v = _perpendicular(h)
    total = rotation_to(h, v, R_G @ constant(xp, v, G))  # (N,)
    w = plan.point
    pt = R_G @ constant(xp, w, G) + G[:, :3, 3]
    P = np.eye(3) - np.outer(h, h)
    zero = xp.zeros_like(G[:, :2, 0])
    columns = [zero] * chain.n  # q (N, 2, n), one column per joint
    valid = np.ones((N, 2), dtype=bool) if xp is np else zero == 0.0
    labels: list[Label] = []
    failures: list[Note] = []
    singular: list[Note] = []
    if len(revolute) >= 2:
        r1, r2 = revolute[:2]
        p_r1, p_r2 = chain.points[r1], chain.points[r2]
        target = (pt - constant(xp, p_r1, G)) @ constant(xp, P, G)
        roots = rotation_at_distance(h, P @ (w - p_r2), P @ (p_r1 - p_r2), _norm(target))
        theta2 = roots.theta
        arm = rotate(h, theta2, P @ (w - p_r2)) + constant(xp, P @ (p_r2 - p_r1), G)
        theta1 = rotation_to(h, arm, target[:, None, :])
        free = _norm(target) < 1e-14
        theta1 = xp.where(free[:, None], sign[r1] * q_ref[:, r1:r1 + 1], theta1)
        columns[r1], columns[r2] = sign[r1] * theta1, sign[r2] * theta2
        if len(revolute) == 3:
            columns[revolute[2]] = sign[revolute[2]] * (total[:, None] - theta1 - theta2)
        valid = owned(xp, roots.valid)
        labels.append(Label(xp.sin(theta2) > 0,
                            "elbow-up", "elbow-down"))
        reach_fail = ~roots.valid[:, 0]
        failures.append(Note(reach_fail, lambda k: (
            f"the point to place is {roots.value[k]:.6g} m from axis {r1 + 1} in the plane; "
            f"the arm reaches only {roots.low[k]:.6g} to {roots.high[k]:.6g} m")))
        singular.append(Note((xp.abs(roots.margin) < NEAR_SINGULAR) & ~reach_fail, lambda k: (
            "the arm is fully stretched or folded: both elbow branches coincide")))
        singular.append(Note(free, lambda k: (
            f"the point is on axis {r1 + 1}: θ{r1 + 1} is free; set to its value in q_near")))
    else:
        columns[revolute[0]] = sign[revolute[0]] * xp.broadcast_to(total[:, None], (N, 2))
    if prismatic:
        height = (pt - constant(xp, w, G)) @ constant(xp, h, G)
        columns[prismatic[0]] = sign[prismatic[0]] * xp.broadcast_to(height[:, None], (N, 2))
    q = xp.stack(columns, axis=-1)
    return Candidates(q, valid, labels, singular, failures,
                      may_repeat=np.full(N, len(revolute) < 2))
