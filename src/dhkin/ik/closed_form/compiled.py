r"""Compiled closed forms (numba, optional): the same mathematics, one pose at a time.

The NumPy closed forms (:mod:`dhkin.ik.position`, :mod:`dhkin.ik.parallel`,
:mod:`dhkin.ik.closed_form.reference`,
:mod:`dhkin.ik.closed_form.assemble`) pay a fixed cost per array
operation, which dominates for one pose and remains a few microseconds per pose
in large batches. Where numba is installed, the commonest families are also
compiled to scalar code that runs the whole pipeline per pose — decoupling,
subproblems, ZYZ angles, wrapping into the limits, forward-kinematics check,
ordering — with the same branch order, labels and tolerances:

- a spherical wrist after an elbow (axes 2 ∥ 3: PUMA, IRB, KUKA KR, ...),
- a spherical wrist after a shoulder where axes 1 and 2 meet (spherical and
  Stanford arms, revolute or prismatic joint 3),
- three parallel axes 2 ∥ 3 ∥ 4 with axes 5, 6 meeting (UR).

Poses that need words — no solution, a singular pose — are finished here as the
NumPy path finishes them (flags, merged double roots) and flagged, and the NumPy
path writes their reason when it is read; an invalid transform, and the few
singular poses that the reference solves differently (:data:`FOR_NUMPY`, rounding
it polishes), are handed to the NumPy path. Set ``DHKIN_NUMBA=0`` to disable.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions
from dhkin._compiled.chain import (
    apply_joint_at,
    apply_tool,
    base_frame,
    joint_link,
    pose_distance,
)
from dhkin._compiled.ordering import (
    clear_rows,
    distance,
    order_solutions,
    row_into_limits,
    within_limits,
)
from dhkin._compiled.subproblems import (
    rotate,
    rotation_at_distance,
    rotation_in_plane,
    rotation_to,
    two_rotations,
)
from dhkin._compiled.transforms import (
    axis_rotation_of,
    inverse_rotate_vector,
    is_rigid,
    product_transposed,
    rotate_vector,
    rotation_at,
    rotation_product,
    transposed_product,
    unit_axis_rotation,
    wrap_angle,
    zyz_from_rotation,
    zyz_trig,
)
from dhkin._compiled.vectors import add, cross, dot, scale, subtract, vector_at
from dhkin._validate import MAX_LENGTH
from dhkin.ik.closed_form.assemble import (
    ACCEPT_TOL,
    DUPLICATE_TOL,
    NEAR_DUPLICATE_TOL,
    POLISH_TOL,
)
from dhkin.ik.decoupling import FREE_TOL, UNREACHED_TOL
from dhkin.ik.position import NEAR_SINGULAR
from dhkin.ik.result import LIMIT_TOL
from dhkin.ik.structure import Plan
from dhkin.ik.subproblems import DOUBLE_ROOT_TOL, MARGIN_NOISE
from dhkin.transforms import DEFAULT_TOL

__all__ = ["FAMILY_CODES", "constants", "kernel"]

FloatArray = npt.NDArray[np.float64]

FAMILY_CODES = {("spherical-wrist", "elbow"): 0, ("spherical-wrist", "shoulder-R"): 1,
                ("spherical-wrist", "shoulder-P"): 2, ("three-parallel", "elbow"): 3}

# layout of the constants vector
_AXES, _POINTS, _C, _S, _F, _BETA, _MINV, _M, _LO, _HI, _REV, _FY, _TILT, _OFFSET = (
    0, 18, 36, 39, 42, 51, 52, 68, 84, 90, 96, 102, 111, 113)
_SPLIT_SIZE, _SIZE = 120, 121

TWO_PI = 2.0 * math.pi

SAME_ANGLE_TOL = 1e-14
"""Largest gap [rad] from a half turn or the opposite at which the check of
:func:`_solve_range` takes a wrist angle's cosine and sine from its other solution's
(the gaps of the closed forms' wrist solutions are rounding, below 1e-15)."""

SPLIT_STEPS = 100.0
"""Largest step of :func:`_recentred` [rad or m, times the split d per metre of the arm's
size] kept in the kernel; what the first-order step leaves grows as the step cubed over d
(at 100, at most 1.2e-13 over 20,000 poses of rtb-data's PUMA 560 file, where about 3 %
of the branches step further), and a larger step (near a singular pose) has the branch
solved again instead (:func:`_resolved`)."""


def family_code(plan: Plan) -> int | None:
    """The compiled family of a plan, or None where only the NumPy path exists."""
    if plan.reversed or plan.chain.n != 6:
        return None
    position = plan.position
    if position == "shoulder":
        position += "-" + plan.chain.kinds[2]
    return FAMILY_CODES.get((plan.family, position))


def constants(plan: Plan, qlim: FloatArray) -> FloatArray:
    """The plan's constants packed for :func:`kernel`."""
    from dhkin.ik.decoupling import tilt_rotation, wrist_frame, wrist_tilt
    from dhkin.transforms import inverse

    chain = plan.chain
    out = np.zeros(_SIZE)
    out[_AXES:_AXES + 18] = chain.axes.ravel()
    out[_POINTS:_POINTS + 18] = chain.points.ravel()
    out[_C:_C + 3] = plan.point
    if plan.shoulder is not None:
        out[_S:_S + 3] = plan.shoulder
    if plan.family == "spherical-wrist":
        F, beta = wrist_frame(*chain.axes[3:])
        tilt = wrist_tilt(*chain.axes[3:])
        out[_F:_F + 9] = F.ravel()
        out[_BETA] = beta
        out[_FY:_FY + 9] = (F @ tilt_rotation(beta, tilt)).ravel()
        out[_TILT:_TILT + 2] = tilt
    if plan.wrist_offset is not None:  # (d, o4, o5): see _recentred
        d, o4, o5 = plan.wrist_offset
        out[_OFFSET] = d
        out[_OFFSET + 1:_OFFSET + 4] = o4
        out[_OFFSET + 4:_OFFSET + 7] = o5
        out[_SPLIT_SIZE] = max(1.0, float(np.max(np.abs(chain.points))))
    out[_MINV:_MINV + 16] = inverse(chain.M).ravel()
    out[_M:_M + 16] = chain.M.ravel()
    out[_LO:_LO + 6] = qlim[0]
    out[_HI:_HI + 6] = qlim[1]
    out[_REV:_REV + 6] = [1.0 if kind == "R" else 0.0 for kind in chain.kinds]
    return out


# ----------------------------------------------------------------- the arm's labels

LABEL_NOISE = 1e-12
"""Relative size [of the arm's lengths] below which the quantity whose sign makes a
branch label ("right", "elbow-up") is rounding: it vanishes only where the two branches
it tells apart are one double root (snapped by :func:`~dhkin._compiled.subproblems.snap_double`),
whose label the reference's own rounding picks; such a pose is for NumPy
(:data:`FOR_NUMPY`). Off the snap, the quantity is at least about
:data:`~dhkin.ik.subproblems.DOUBLE_ROOT_TOL` times the lever, four orders above this."""


def arm_side(h1: Any, h2w: Any, shoulder: Any, wrist: Any) -> tuple[bool, bool]:
    """The "right" arm (:func:`dhkin.ik.position.arm_side`), and whether its side is
    within :data:`LABEL_NOISE` of neither."""
    line = subtract(wrist, shoulder)
    side = dot(cross(h2w, line), h1)
    return side > 0.0, side * side <= LABEL_NOISE * LABEL_NOISE * max(dot(line, line), 1.0)


def elbow_up(up: Any, shoulder: Any, elbow: Any, wrist: Any) -> tuple[bool, bool]:
    """The elbow above the shoulder-wrist line (:func:`dhkin.ik.position.elbow_up`), and
    whether its height above that line is within :data:`LABEL_NOISE` of 0."""
    line = subtract(wrist, shoulder)
    arm = subtract(elbow, shoulder)
    length_sq = max(dot(line, line), 1e-300)
    off = subtract(arm, scale(dot(arm, line) / length_sq, line))
    height = dot(off, up)
    return height > 0.0, height * height <= LABEL_NOISE * LABEL_NOISE * max(dot(arm, arm), 1.0)


def tilt_correction(X: Any, sin5: float, singular: bool, sine4: float,
                    sine6: float) -> tuple[float, float, float, float]:
    """(θ, a, b, sin θ) of a tilted wrist (:func:`dhkin.ik.decoupling.tilt_correction`);
    sin θ is 0 where no middle angle reaches X (for NumPy, which says so)."""
    c4, c6 = math.sqrt(1.0 - sine4 * sine4), math.sqrt(1.0 - sine6 * sine6)
    cosine = (X[8] - sine4 * sine6) / (c4 * c6)
    kappa = c4 * sine6 - sine4 * c6 * cosine
    rest = sin5 * sin5 - kappa * kappa
    sine = math.sqrt(max(rest, 0.0)) / c6
    theta = math.atan2(sine, cosine)
    if rest < -UNREACHED_TOL:
        return theta, 0.0, 0.0, 0.0
    if singular:
        return theta, 0.0, 0.0, sine
    return (theta, math.atan2(kappa, c6 * sine),
            math.atan2(c6 * sine4 - sine6 * c4 * cosine, c4 * sine), sine)


def _wrist(beta: float, R12: Any, R3: Any, arm: Any, valid: bool, F: Any, B: Any,
           phi_free: float, sine4: float, sine6: float, out: Any, ok: Any, slot: int,
           trig: Any) -> float:
    """One branch of the arm, ``arm`` = (θ1, θ2, θ3) with R12 R3 its rotation, and both
    wrist solutions on it into out[slot], out[slot + 1] (ok: ``valid``); returns the sine
    of the middle Euler angle θ5 + β (0 where a tilted wrist cannot reach the pose).
    An untilted wrist with β = 0 also writes the cosines and sines of the first
    solution's θ4, θ5, θ6 into trig[slot, 6:12] (:data:`WRIST_TRIG`), from the
    quantities of :func:`~dhkin._compiled.transforms.zyz_from_rotation` whose atan2 they
    are (:func:`~dhkin._compiled.transforms.zyz_trig`).

    ``sine4``, ``sine6``: the wrist's tilt (:func:`dhkin.ik.decoupling.wrist_tilt`), 0 for
    the seed's wrist; :func:`dhkin.ik.decoupling.wrist_angles` is the NumPy twin."""
    for w in range(2):
        out[slot + w, 0], out[slot + w, 1], out[slot + w, 2] = arm
        ok[slot + w] = valid
    # X = F^T (R123^T R_G) F K = (R123 F)^T B, B = R_G F K per pose (4.13), K = R_y(beta)
    # untilted (dhkin.ik.decoupling.tilt_rotation)
    X = transposed_product(rotation_product(rotation_product(R12, R3), F), B)
    phi, theta, psi, sin_t = zyz_from_rotation(X, phi_free, FREE_TOL)
    a = b = 0.0
    sine = sin_t
    if sine4 != 0.0 or sine6 != 0.0:  # the tilted middle axis; untilted all of this is 0
        theta, a, b, sine = tilt_correction(X, sin_t, sin_t < FREE_TOL, sine4, sine6)
    out[slot, 3] = wrap_angle(phi - a)
    out[slot, 4] = wrap_angle(theta) - beta
    out[slot, 5] = wrap_angle(psi - b)
    if sine4 == 0.0 and sine6 == 0.0 and beta == 0.0:
        (trig[slot, 6], trig[slot, 7], trig[slot, 8], trig[slot, 9], trig[slot, 10],
         trig[slot, 11]) = zyz_trig(X, phi, sin_t, FREE_TOL)
    if sin_t < FREE_TOL:
        for j in range(3, 6):
            out[slot + 1, j] = out[slot, j]
    else:
        out[slot + 1, 3] = wrap_angle(phi + math.pi + a)
        out[slot + 1, 4] = wrap_angle(-theta) - beta
        out[slot + 1, 5] = wrap_angle(psi + math.pi + b)
    return sine


def _recentred(c: Any, RG: Any, o5: Any, h6w: Any, R1: Any, R12: Any, R3: Any, pw: Any,
               shoulder: Any, elbow: Any, cand: Any, slot: int) -> bool:
    r"""Solutions ``slot``, ``slot + 1`` of family 0 moved onto a wrist whose centre is split
    by d along axis 5 (``c[_OFFSET]``, :func:`dhkin.ik.structure.wrist_offset`).

    The decoupling placed the wrist centre c at ``pw``; joints 1–3 must put :math:`o_4`
    at :math:`G(o_5 - d\, \mathrm{rot}(h_6, -\theta_6) h_5)` instead
    (:func:`dhkin.ik.decoupling.offset_centre`), a gap δ of about d. The joints 1–3 that
    close it to first order solve :math:`\sum_i (h_i \times (o_4 - p_i))\, \Delta\theta_i
    = \delta` (world axes of the solution), and joints 4–6 undo the turn that adds,
    :math:`\sum_{i \ge 4} h_i \Delta\theta_i = -\sum_{i \le 3} h_i \Delta\theta_i`
    (they turn about lines through :math:`o_4` and :math:`o_5`, so δ stays closed).
    What is left grows as the cube of the steps over d: about 1e-20 m for rtb-data's
    PUMA 560 (d = 1e-10 m, steps of about d); near a singular pose the steps grow, and a
    step of joints 1–3 above :data:`SPLIT_STEPS` times d / (the arm's size) returns True:
    the caller then solves the branch again from that centre (:func:`_resolved`, as the
    NumPy twin :func:`dhkin.ik.closed_form.reference._resolved` always does).
    :data:`dhkin.ik.structure.SPLIT_MAX` bounds d."""
    d = c[_OFFSET]
    h1, h2, h3 = vector_at(c, _AXES), vector_at(c, _AXES + 3), vector_at(c, _AXES + 6)
    R123 = rotation_product(R12, R3)
    o4 = add(pw, rotate_vector(R123, subtract(vector_at(c, _OFFSET + 1), vector_at(c, _C))))
    h2w, h3w = rotate_vector(R1, h2), rotate_vector(R12, h3)
    j1 = cross(h1, subtract(o4, vector_at(c, _POINTS)))
    j2 = cross(h2w, subtract(o4, shoulder))
    j3 = cross(h3w, subtract(o4, elbow))
    a1, a2, a3 = cross(j2, j3), cross(j3, j1), cross(j1, j2)  # Cramer's rule, shared
    det = dot(j1, a1)
    h4w = rotate_vector(R123, vector_at(c, _AXES + 9))
    # axis 5 of the no-flip solution; the flip's is its opposite (to the wrist's tilt)
    h5w = rotate_vector(RG, rotate(vector_at(c, _AXES + 15), -cand[slot, 5],
                                   vector_at(c, _AXES + 12)))
    b1, b2, b3 = cross(h5w, h6w), cross(h6w, h4w), cross(h4w, h5w)
    det_w = dot(h4w, b1)
    largest = SPLIT_STEPS * abs(d) / c[_SPLIT_SIZE]
    far = False
    for w in range(2):
        sign = 1.0 if w == 0 else -1.0
        gap = subtract(subtract(o5, scale(sign * d, h5w)), o4)
        d1, d2, d3 = dot(gap, a1) / det, dot(gap, a2) / det, dot(gap, a3) / det
        turn = add(add(scale(d1, h1), scale(d2, h2w)), scale(d3, h3w))
        cand[slot + w, 0] += d1
        cand[slot + w, 1] += d2
        cand[slot + w, 2] += d3
        cand[slot + w, 3] -= dot(turn, b1) / det_w
        cand[slot + w, 4] -= sign * dot(turn, b2) / det_w
        cand[slot + w, 5] -= dot(turn, b3) / det_w
        if not max(abs(d1), abs(d2), abs(d3)) <= largest:
            far = True
    return far


def _resolved(c: Any, RG: Any, pG: Any, B: Any, q_ref: Any, cand: Any, valid: Any,
              slot: int) -> None:
    """Solutions ``slot``, ``slot + 1`` of family 0 with its wrist centre split along axis 5
    (``c[_OFFSET]`` = d) solved again on their own branch, joints 1–3 placing o4 where
    their θ6 puts it (:func:`dhkin.ik.decoupling.offset_centre`), as the NumPy twin
    :func:`dhkin.ik.closed_form.reference._resolved` does: exact where the first-order
    step of :func:`_recentred` is not (near a singular pose)."""
    d = c[_OFFSET]
    o4, o5 = vector_at(c, _OFFSET + 1), vector_at(c, _OFFSET + 4)
    h1, h2, h3 = vector_at(c, _AXES), vector_at(c, _AXES + 3), vector_at(c, _AXES + 6)
    h5, h6 = vector_at(c, _AXES + 12), vector_at(c, _AXES + 15)
    p1, p2, p3 = vector_at(c, _POINTS), vector_at(c, _POINTS + 3), vector_at(c, _POINTS + 6)
    F = rotation_at(c, _F)
    height = dot(h2, subtract(o4, p1))
    two = np.empty((2, 6))
    two_ok = np.empty(2, dtype=np.bool_)
    scratch = np.empty((2, 12))  # the wrist's cosines and sines, unused here
    for s in range(slot, slot + 2):
        if not valid[s]:
            continue
        pw = add(rotate_vector(RG, subtract(o5, scale(d, rotate(h6, -cand[s, 5], h5)))), pG)
        a, b, ok1, deg1, _, _ = rotation_in_plane(h2, h1, subtract(pw, p1), height)
        t1 = q_ref[0] if deg1 else -(a if s < 4 else b)
        R1 = unit_axis_rotation(h1, t1)
        xd = subtract(add(p1, inverse_rotate_vector(R1, subtract(pw, p1))), p2)
        u, v, ok3, _ = rotation_at_distance(h3, subtract(o4, p3), subtract(p2, p3),
                                            math.sqrt(dot(xd, xd)))
        t3 = u if (s // 2) % 2 == 0 else v
        R3 = unit_axis_rotation(h3, t3)
        y = add(p3, rotate_vector(R3, subtract(o4, p3)))
        t2 = rotation_to(h2, subtract(y, p2), xd)
        R12 = rotation_product(R1, unit_axis_rotation(h2, t2))
        _wrist(c[_BETA], R12, R3, (t1, t2, t3), ok1 and ok3, F, B, q_ref[3], c[_TILT],
               c[_TILT + 1], two, two_ok, 0, scratch)
        w = s % 2
        for j in range(6):
            cand[s, j] = two[w, j]
        valid[s] = two_ok[w]


NEAR = 1
"""Bit of :func:`_branches`: a margin, a sine or a distance below
:data:`~dhkin.ik.position.NEAR_SINGULAR` on some branch, real or not (the conservative
test that :func:`_candidates` answers)."""

SINGULAR = 2
"""Bit of :func:`_branches`: one of the NumPy reference's singular notes holds (its own
conditions: :func:`dhkin.ik.position.elbow`, :func:`dhkin.ik.position.shoulder`,
:func:`dhkin.ik.parallel.three_parallel`, the wrist's in
:func:`dhkin.ik.closed_form.reference.spherical_wrist`)."""

FOR_NUMPY = 4
"""Bit of :func:`_branches`: a pose that the reference solves differently from the
kernel, for the NumPy path: the wrist centre on axis 1 of a spherical shoulder (θ1
free, where the kernel's subproblem 2 returns its roots as computed), a branch label
decided by rounding (:data:`LABEL_NOISE`), or a UR wrist
with s5 below NEAR_SINGULAR where :func:`dhkin.ik.parallel._free_theta6` may move θ6:
s5 below FREE_TOL (θ6 free), or an elbow whose margin is within :data:`REACH_NOISE`
of the edge of its reach."""

ARM_TRIG = 8
"""Bit of :func:`_branches`: its ``trig`` holds the cosines and sines of joints 1–3 of
every branch, which the check then takes instead of computing them again."""

WRIST_TRIG = 16
"""Bit of :func:`_branches`: its ``trig`` holds the cosines and sines of joints 4–6 of
the first wrist solution of every branch (an untilted spherical wrist with β = 0 and
no split: :func:`~dhkin._compiled.transforms.zyz_trig`); the second's follow from them
(:func:`_solve_range`)."""

UR_TRIG = 32
"""Bit of :func:`_branches`: its ``trig`` holds the cosines and sines of joints 1, 5 and 6
of every branch of a UR arm (family 3), those of the rotations the solve built."""

REACH_NOISE = 1e-14
"""Relative rounding of θ6 times s5 on a UR wrist near s5 = 0: with s5 below
NEAR_SINGULAR the reference keeps θ6 where the elbow reaches the point it gives
(:func:`dhkin.ik.parallel._free_theta6`), and the kernel's θ6 and the reference's
differ by about 1e-16 / s5 [rad], which moves that point by at most its distance
from axis 2 times as much; an elbow margin above REACH_NOISE (1 + that distance) / s5
[m] leaves the elbow inside its reach at both, so θ6 stays and the kernel's answer is
the reference's."""


def _candidates(family: int, c: Any, T: Any, n: int, q_ref: Any, cand: Any, valid: Any,
                codes: Any) -> bool:
    """Every branch of pose T[n] into cand (8, 6), valid (8,), codes (8,); True if some
    branch is nearly singular (:data:`NEAR`; :func:`_branches` says more)."""
    trig = np.empty((8, 12))
    return (_branches(family, c, T, n, q_ref, cand, valid, codes, trig) & NEAR) != 0


def _keep_trig(trig: Any, slot: int, c1: float, s1: float, c2: float, s2: float, c3: float,
               s3: float) -> None:
    """The cosines and sines of joints 1-3 of solutions ``slot``, ``slot + 1`` into
    ``trig`` (8, 6): (c1, s1, c2, s2, c3, s3), for the check (:data:`ARM_TRIG`)."""
    for w in range(2):
        trig[slot + w, 0], trig[slot + w, 1] = c1, s1
        trig[slot + w, 2], trig[slot + w, 3] = c2, s2
        trig[slot + w, 4], trig[slot + w, 5] = c3, s3


def _branches(family: int, c: Any, T: Any, n: int, q_ref: Any, cand: Any, valid: Any,
              codes: Any, trig: Any) -> int:
    """Every branch of pose T[n] into cand (8, 6), valid (8,), codes (8,); returns the
    bits :data:`NEAR`, :data:`SINGULAR`, :data:`FOR_NUMPY` that hold for the pose, and
    :data:`ARM_TRIG` where ``trig`` (8, 12) holds the cosines and sines of joints 1-3 of
    every branch as the solve computed them (revolute joints 1-3 and no split wrist),
    :data:`WRIST_TRIG` where it holds those of joints 4-6 of the even rows,
    :data:`UR_TRIG` where it holds those of joints 1, 5 and 6 of every row.

    :data:`SINGULAR` is the reference's decision, note for note: a condition on a
    shoulder or elbow branch counts where that branch has a real candidate, the wrist's
    where its arm branch is real, as the reference's masks do."""
    # the target with the chain's home pose M removed: R_G = R M_R^T, p_G = p - R_G p_M
    TR = (T[n, 0, 0], T[n, 0, 1], T[n, 0, 2], T[n, 1, 0], T[n, 1, 1], T[n, 1, 2],
          T[n, 2, 0], T[n, 2, 1], T[n, 2, 2])
    MinvR = (c[_MINV], c[_MINV + 1], c[_MINV + 2], c[_MINV + 4], c[_MINV + 5], c[_MINV + 6],
             c[_MINV + 8], c[_MINV + 9], c[_MINV + 10])
    RG = rotation_product(TR, MinvR)
    pG = add(rotate_vector(TR, (c[_MINV + 3], c[_MINV + 7], c[_MINV + 11])),
              (T[n, 0, 3], T[n, 1, 3], T[n, 2, 3]))
    h1, h2, h3 = vector_at(c, _AXES), vector_at(c, _AXES + 3), vector_at(c, _AXES + 6)
    h5, h6 = vector_at(c, _AXES + 12), vector_at(c, _AXES + 15)
    p1, p2, p3 = vector_at(c, _POINTS), vector_at(c, _POINTS + 3), vector_at(c, _POINTS + 6)
    p4 = vector_at(c, _POINTS + 9)
    point = vector_at(c, _C)
    pw = add(rotate_vector(RG, point), pG)
    beta = c[_BETA]
    F = rotation_at(c, _F)
    B = RG  # R_G F K, shared by the wrist solutions of every branch
    sine4, sine6 = c[_TILT], c[_TILT + 1]
    if family <= 2:
        B = rotation_product(RG, rotation_at(c, _FY))
    bits = 0
    for s in range(8):
        valid[s] = False
        codes[s] = 0
    if family == 1 and c[_OFFSET] == 0.0:
        bits |= ARM_TRIG
    if family <= 2 and c[_OFFSET] == 0.0 and beta == 0.0 and sine4 == 0.0 and sine6 == 0.0:
        bits |= WRIST_TRIG
    if family == 0:
        a, b, ok1, deg1, r1, m1 = rotation_in_plane(h2, h1, subtract(pw, p1),
                                                    dot(h2, subtract(point, p1)))
        if r1 < NEAR_SINGULAR or abs(m1) < NEAR_SINGULAR:  # on axis 1, or left = right
            bits |= NEAR | SINGULAR
        o5w = add(rotate_vector(RG, vector_at(c, _OFFSET + 4)), pG)  # a split wrist's o5, h6
        h6w = rotate_vector(RG, h6)
        if c[_OFFSET] == 0.0:
            bits |= ARM_TRIG
        for i1 in range(2):
            t1 = q_ref[0] if deg1 else -(a if i1 == 0 else b)
            c1, s1 = math.cos(t1), math.sin(t1)
            R1 = axis_rotation_of(h1, c1, s1)
            x = add(p1, inverse_rotate_vector(R1, subtract(pw, p1)))
            xd = subtract(x, p2)
            u, v, ok3, margin3 = rotation_at_distance(h3, subtract(point, p3), subtract(p2, p3),
                                                      math.sqrt(dot(xd, xd)))
            if abs(margin3) < NEAR_SINGULAR:  # stretched or folded
                bits |= NEAR | (SINGULAR if ok1 and ok3 else 0)
            shoulder = add(p1, rotate_vector(R1, subtract(p2, p1)))
            h2w = rotate_vector(R1, h2)
            right, tie = arm_side(h1, h2w, shoulder, pw)
            if tie and ok1 and ok3:  # only a real branch's label counts
                bits |= FOR_NUMPY
            for i3 in range(2):
                t3 = u if i3 == 0 else v
                c3, s3 = math.cos(t3), math.sin(t3)
                R3 = axis_rotation_of(h3, c3, s3)
                y = add(p3, rotate_vector(R3, subtract(point, p3)))
                t2 = rotation_to(h2, subtract(y, p2), xd)
                c2, s2 = math.cos(t2), math.sin(t2)
                R12 = rotation_product(R1, axis_rotation_of(h2, c2, s2))
                slot = 4 * i1 + 2 * i3
                _keep_trig(trig, slot, c1, s1, c2, s2, c3, s3)
                if _wrist(beta, R12, R3, (t1, t2, t3), ok1 and ok3, F, B, q_ref[3], sine4, sine6,
                          cand, valid, slot, trig) < NEAR_SINGULAR:
                    bits |= NEAR | (SINGULAR if ok1 and ok3 else 0)
                elbow = add(shoulder, rotate_vector(R12, subtract(p3, p2)))
                up, tie = elbow_up(h1, shoulder, elbow, pw)
                if tie and ok1 and ok3:
                    bits |= FOR_NUMPY
                code = (1 if right else 0) | (2 if up else 0)
                codes[slot] = code
                codes[slot + 1] = code | 4
                if c[_OFFSET] != 0.0 and _recentred(c, RG, o5w, h6w, R1, R12, R3, pw,
                                                    shoulder, elbow, cand, slot):
                    _resolved(c, RG, pG, B, q_ref, cand, valid, slot)  # near singular
    elif family == 1 or family == 2:
        sh = vector_at(c, _S)
        dist = math.sqrt(dot(subtract(pw, sh), subtract(pw, sh)))
        target = subtract(pw, sh)
        for i3 in range(2):
            if family == 1:
                u, v, ok3, margin3 = rotation_at_distance(h3, subtract(point, p3),
                                                          subtract(sh, p3), dist)
                j3 = u if i3 == 0 else v
                y = add(p3, rotate(h3, j3, subtract(point, p3)))
                c3, s3 = math.cos(j3), math.sin(j3)
                R3 = axis_rotation_of(h3, c3, s3)
            else:
                cs = subtract(point, sh)
                bb = dot(h3, cs)
                disc = bb * bb - dot(cs, cs) + dist * dist
                ok3 = disc >= -1e-9 * max(dist * dist, 1.0)
                margin3 = disc
                root = math.sqrt(max(disc, 0.0))
                scale3 = max(dist * dist, 1.0)
                if root < DOUBLE_ROOT_TOL * math.sqrt(scale3) or abs(disc) <= MARGIN_NOISE * scale3:
                    root = 0.0  # one double root, as position.shoulder
                j3 = -bb + root if i3 == 0 else -bb - root
                y = add(point, scale(j3, h3))
                R3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
                c3, s3 = 1.0, 0.0  # not a revolute joint: no ARM_TRIG
            # subproblem 2: rot(h1, t1) rot(h2, t2) (y - s) = pw - s
            p = subtract(y, sh)
            t1p, t2p, t1m, t2m, ok2, rest, on_axis = two_rotations(h1, h2, p, target)
            real = ok3 and ok2
            if abs(margin3) < NEAR_SINGULAR:  # joint 3 at the limit of its reach
                bits |= NEAR | (SINGULAR if real else 0)
            if on_axis:  # θ1 free: the reference takes it from q_ref
                bits |= NEAR | (FOR_NUMPY if real else 0)
            elif abs(rest) < NEAR_SINGULAR:  # the arm in the plane of axes 1 and 2
                bits |= NEAR | (SINGULAR if real else 0)
            for ig in range(2):
                t1 = t1p if ig == 0 else t1m
                t2 = t2p if ig == 0 else t2m
                c1, s1 = math.cos(t1), math.sin(t1)
                c2, s2 = math.cos(t2), math.sin(t2)
                R12 = rotation_product(axis_rotation_of(h1, c1, s1), axis_rotation_of(h2, c2, s2))
                slot = 4 * i3 + 2 * ig
                _keep_trig(trig, slot, c1, s1, c2, s2, c3, s3)
                if _wrist(beta, R12, R3, (t1, t2, j3), ok3 and ok2, F, B, q_ref[3], sine4, sine6,
                          cand, valid, slot, trig) < NEAR_SINGULAR:
                    bits |= NEAR | (SINGULAR if real else 0)
                h2w = rotate(h1, t1, h2)
                right, tie = arm_side(h1, h2w, sh, pw)
                if tie and real:
                    bits |= FOR_NUMPY
                if family == 1:
                    elbow = add(sh, rotate(h1, t1, rotate(h2, t2, subtract(p3, sh))))
                    second, tie = elbow_up(h1, sh, elbow, pw)
                    if tie and real:
                        bits |= FOR_NUMPY
                else:
                    second = i3 == 0
                code = (1 if right else 0) | (2 if second else 0)
                codes[slot] = code
                codes[slot + 1] = code | 4
    else:
        a, b, ok1, deg1, r1, m1 = rotation_in_plane(h2, h1, subtract(pw, p1),
                                                    dot(h2, subtract(point, p1)))
        if r1 < NEAR_SINGULAR or abs(m1) < NEAR_SINGULAR:  # on axis 1, or left = right
            bits |= NEAR | SINGULAR
        # a unit vector perpendicular to h2, as parallel._perpendicular
        ax = 0
        if abs(h2[1]) < abs(h2[ax]):
            ax = 1
        if abs(h2[2]) < abs(h2[ax]):
            ax = 2
        trial = (1.0 if ax == 0 else 0.0, 1.0 if ax == 1 else 0.0, 1.0 if ax == 2 else 0.0)
        vv = subtract(trial, scale(dot(trial, h2), h2))
        vv = scale(1.0 / math.sqrt(dot(vv, vv)), vv)
        if c[_OFFSET] == 0.0:
            bits |= UR_TRIG
        for i1 in range(2):
            t1 = q_ref[0] if deg1 else -(a if i1 == 0 else b)
            c1, s1 = math.cos(t1), math.sin(t1)
            R1 = axis_rotation_of(h1, c1, s1)
            h2G = inverse_rotate_vector(RG, rotate_vector(R1, h2))
            d5 = dot(h2G, h6)
            a5, b5, ok5, _, _, _ = rotation_in_plane(h2, h5, h6, d5)
            # exact small δ near s5 = 0, as dhkin.ik.parallel._accurate_theta5
            C5 = dot(h2, h5) * dot(h5, h6)
            a6 = subtract(h6, scale(dot(h5, h6), h5))
            amp_a, amp_b = dot(h2, a6), dot(h2, cross(h5, h6))
            amp = math.sqrt(amp_a * amp_a + amp_b * amp_b)
            if amp >= 1e-12:
                kappa = 1.0 - amp - C5
                if abs(kappa) < 1e-12:
                    kappa = 0.0
                kappa_back = 1.0 - amp + C5
                if abs(kappa_back) < 1e-12:
                    kappa_back = 0.0
                cr = cross(h2G, h6)
                gamma = math.atan2(math.sqrt(dot(cr, cr)), d5)
                half = (2.0 * math.sin(0.5 * gamma) ** 2 - kappa) / (2.0 * amp)
                half_back = (2.0 * math.cos(0.5 * gamma) ** 2 - kappa_back) / (2.0 * amp)
                mid = 0.5 * (a5 + b5)
                if half < 0.25:
                    delta = 2.0 * math.asin(math.sqrt(min(max(half, 0.0), 1.0)))
                    a5, b5 = mid + delta, mid - delta
                elif half_back < 0.25:
                    delta = math.pi - 2.0 * math.asin(math.sqrt(min(max(half_back, 0.0), 1.0)))
                    a5, b5 = mid + delta, mid - delta
            x = add(p1, rotate(h1, -t1, subtract(pw, p1)))
            shoulder = add(p1, rotate(h1, t1, subtract(p2, p1)))
            h2w = rotate(h1, t1, h2)
            for i5 in range(2):
                t5 = a5 if i5 == 0 else b5
                c5, s5 = math.cos(t5), math.sin(t5)
                R5 = axis_rotation_of(h5, c5, s5)
                source = inverse_rotate_vector(R5, h2)
                offax = subtract(source, scale(dot(source, h6), h6))
                off_norm = math.sqrt(dot(offax, offax))
                near6 = off_norm < NEAR_SINGULAR  # s5 = 0 nearly: θ6 known to rounding / s5
                if near6:
                    bits |= NEAR
                t6 = q_ref[5] if off_norm < FREE_TOL else -rotation_to(h6, source, h2G)
                c6, s6 = math.cos(t6), math.sin(t6)
                # R14 = R1^T RG R6^T R5^T
                Q = product_transposed(product_transposed(transposed_product(R1, RG),
                                                          axis_rotation_of(h6, c6, s6)), R5)
                t234 = rotation_to(h2, vv, rotate_vector(Q, vv))
                z = subtract(x, rotate_vector(Q, subtract(point, p4)))
                zd = subtract(z, p2)
                u, v, ok3, margin3 = rotation_at_distance(h3, subtract(p4, p3), subtract(p2, p3),
                                                          math.sqrt(dot(zd, zd)))
                if abs(margin3) < NEAR_SINGULAR:  # stretched or folded
                    bits |= NEAR | (SINGULAR if ok1 and ok5 and ok3 else 0)
                if near6:  # the reference moves θ6 where the elbow does not reach at it
                    if off_norm < FREE_TOL or not margin3 > REACH_NOISE * (
                            1.0 + math.sqrt(dot(zd, zd))) / off_norm:
                        bits |= FOR_NUMPY
                    elif ok1 and ok5:
                        bits |= SINGULAR
                wrist = add(p1, rotate(h1, t1, subtract(z, p1)))
                right, tie = arm_side(h1, h2w, shoulder, wrist)
                if tie and ok1 and ok5 and ok3:
                    bits |= FOR_NUMPY
                for i3 in range(2):
                    t3 = u if i3 == 0 else v
                    arm = add(p3, rotate(h3, t3, subtract(p4, p3)))
                    t2 = rotation_to(h2, subtract(arm, p2), zd)
                    slot = 4 * i1 + 2 * i5 + i3
                    cand[slot, 0] = t1
                    cand[slot, 1] = t2
                    cand[slot, 2] = t3
                    cand[slot, 3] = t234 - t2 - t3
                    cand[slot, 4] = t5
                    cand[slot, 5] = t6
                    trig[slot, 0], trig[slot, 1] = c1, s1
                    trig[slot, 8], trig[slot, 9] = c5, s5
                    trig[slot, 10], trig[slot, 11] = c6, s6
                    valid[slot] = ok1 and ok5 and ok3
                    elbow = add(shoulder, rotate(h1, t1, rotate(h2, t2, subtract(p3, p2))))
                    up, tie = elbow_up(h1, shoulder, elbow, wrist)
                    if tie and ok1 and ok5 and ok3:
                        bits |= FOR_NUMPY
                    codes[slot] = ((1 if right else 0) | (2 if up else 0)
                                   | (4 if s5 < 0 else 0))  # s5 = math.sin(t5)
    return bits


def _solve_range(family: int, c: Any, T: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, singular: Any, start: int, stop: int,
                 packed: Any, check: bool) -> bool:
    r"""Poses start..stop-1; returns False if one is not a rigid transform, or has a
    translation beyond :data:`~dhkin._validate.MAX_LENGTH` (the caller's NumPy check
    then names it).

    A singular pose is finished here as the reference finishes it
    (:func:`dhkin.ik.closed_form.assemble.pack`): ``singular`` where one of the
    reference's notes holds (:data:`SINGULAR`) or two kept solutions come within
    :data:`NEAR_DUPLICATE_TOL` (the later of two within :data:`DUPLICATE_TOL` dropped,
    :func:`merge_duplicates`), and only where a solution is left. ``delicate`` marks the
    poses for the NumPy reference: not rigid, :data:`FOR_NUMPY`, a candidate that misses
    the pose by more than :data:`ACCEPT_TOL` (the reference's polish may save it), or a
    singular pose with a solution off by more than :data:`POLISH_TOL` (which the
    reference polishes).

    The check of each solution is the robot's own forward kinematics (the DH
    recurrence of :mod:`dhkin._compiled.chain`, ``packed`` its compiled chain), with the
    product of the first three links shared by the solutions that share q1..q3, and the
    sines and cosines of every solution's joints computed first, in one loop (where the
    processor overlaps them: a third of the check's time).

    The two wrist solutions of one arm branch differ by a half turn of θ4 and θ6 and
    the opposite θ5 (the seed's (2.55)–(2.56)): where a wrist angle of the second is,
    to :data:`SAME_ANGLE_TOL`, the half turn or the opposite of the first's, its cosine
    and sine are the first's with their signs changed (exact), not computed again (a
    third of the check's sines and cosines). The forward kinematics evaluated is then
    that of a q̃ with :math:`|\tilde q_j - q_j| \le` SAME_ANGLE_TOL (the angle whose
    cosine and sine those are), and since a joint's turn δ moves the tool by at most
    :math:`\delta (1 + r_j)` in :func:`~dhkin._compiled.chain.pose_distance`'s measure
    (r_j the distance from axis j to the tool), the error reported differs from that of
    q by at most :math:`3 \cdot` SAME_ANGLE_TOL :math:`\cdot (1 + \max_j r_j)`: 3e-13 for
    an arm of 10 m, six orders below :data:`ACCEPT_TOL`. Every solution is still checked
    against the pose by the whole chain, tool included.

    Joints 1–3 of the families that build their rotations (:data:`ARM_TRIG`), and
    joints 1, 5, 6 of a UR arm (:data:`UR_TRIG`), take their cosines and sines from the
    solve: the cosine and sine of the angle t that
    :func:`_branches` computed (``math.cos``, ``math.sin``, correctly rounded to half
    an ulp), turned by the joint's DH offset o (exact where o = 0), so the chain is
    evaluated at the angle t + o to a few ulps, :math:`|\tilde q_j - t_j| \le 4 \epsilon`.
    The reported :math:`q_j` is t, or t moved by whole turns into the limits (or to the
    turn nearest ``q_near``): :math:`|q_j - t_j - 2\pi k| \le` ulp(q_j), below 1e-14 for
    |q_j| < 40 rad. The error reported then differs from that of q by at most
    :math:`3 (10^{-14} + 4 \epsilon)(1 + \max_j r_j)` more, by the same lever argument:
    4e-13 for an arm of 10 m.
    """
    rows = np.empty((4, 8, 6))  # fewer allocations (each costs a one-pose call 40 ns);
    cand, link_d, cos_t, sin_t = rows[0], rows[1], rows[2], rows[3]  # C-ordered views
    trig = np.empty((8, 12))
    per_row = np.empty((2, 8))
    key, error = per_row[0], per_row[1]
    marks = np.empty((2, 8), dtype=np.bool_)
    valid, inside = marks[0], marks[1]
    codes = np.empty(8, dtype=np.int64)
    revolute = np.empty(6, dtype=np.bool_)
    offset_cos, offset_sin = np.empty(6), np.empty(6)  # of the joints' DH offsets
    for j in range(6):
        revolute[j] = c[_REV + j] > 0.5
    for j in range(6):
        offset = joint_link(packed, j, 0.0)[1]
        offset_cos[j], offset_sin[j] = (1.0, 0.0) if offset == 0.0 else (math.cos(offset),
                                                                          math.sin(offset))
    prefix = base_frame(packed)
    q_ref = np.zeros(6)
    all_ok = True
    for n in range(start, stop):
        if not (is_rigid(T, n, DEFAULT_TOL) and abs(T[n, 0, 3]) <= MAX_LENGTH
                and abs(T[n, 1, 3]) <= MAX_LENGTH and abs(T[n, 2, 3]) <= MAX_LENGTH):
            all_ok = False
            delicate[n] = True
            singular[n] = False
            out_count[n] = 0
            clear_rows(n, 0, out_q, out_codes, out_error, out_inside)
            continue
        if has_near:
            for j in range(6):
                q_ref[j] = q_near[n, j]
        bits = _branches(family, c, T, n, q_ref, cand, valid, codes, trig)
        arm_trig = (bits & ARM_TRIG) != 0
        wrist_trig = (bits & WRIST_TRIG) != 0
        ur_trig = (bits & UR_TRIG) != 0
        flag = (bits & FOR_NUMPY) != 0
        noted = (bits & SINGULAR) != 0
        rough = False
        for s in range(8):
            key[s] = np.inf
            if not valid[s]:
                continue
            if not row_into_limits(cand, s, c, _LO, _HI, revolute, q_ref, has_near, LIMIT_TOL):
                valid[s] = False
                continue
            inside[s] = within_limits(cand, s, c, _LO, _HI, LIMIT_TOL)
            if check:  # q1..q3 as the row before: its first three links serve (below)
                same = s > 0 and cand[s, 0] == cand[s - 1, 0] and cand[s, 1] == cand[s - 1, 1] \
                    and cand[s, 2] == cand[s - 1, 2] and valid[s - 1]
                for j in range(3 if same else 0, 6):
                    d, theta = joint_link(packed, j, cand[s, j])
                    link_d[s, j] = d
                    if revolute[j] and ((arm_trig if j < 3 else wrist_trig and not same)
                                        or (ur_trig and j != 1 and j != 2 and j != 3)):
                        ct, st = trig[s, 2 * j], trig[s, 2 * j + 1]
                        cos_t[s, j] = ct * offset_cos[j] - st * offset_sin[j]
                        sin_t[s, j] = st * offset_cos[j] + ct * offset_sin[j]
                        continue
                    if same:  # the wrist's other solution: its angles from the row before's
                        _, before = joint_link(packed, j, cand[s - 1, j])
                        turn = theta - before - math.pi  # a half turn (θ4, θ6)?
                        turn -= TWO_PI * math.floor(turn / TWO_PI + 0.5)
                        if abs(turn) <= SAME_ANGLE_TOL:
                            cos_t[s, j] = -cos_t[s - 1, j]
                            sin_t[s, j] = -sin_t[s - 1, j]
                            continue
                        mirror = theta + before  # the opposite angle (θ5)?
                        mirror -= TWO_PI * math.floor(mirror / TWO_PI + 0.5)
                        if abs(mirror) <= SAME_ANGLE_TOL:
                            cos_t[s, j] = cos_t[s - 1, j]
                            sin_t[s, j] = -sin_t[s - 1, j]
                            continue
                    cos_t[s, j] = np.cos(theta)
                    sin_t[s, j] = np.sin(theta)
        for s in range(8):
            if not valid[s]:
                continue
            ins = inside[s]
            if check:
                same = s > 0 and cand[s, 0] == cand[s - 1, 0] and cand[s, 1] == cand[s - 1, 1] \
                    and cand[s, 2] == cand[s - 1, 2] and valid[s - 1]
                if not same:
                    prefix = base_frame(packed)
                    for j in range(3):
                        prefix = apply_joint_at(prefix, packed, j, link_d[s, j], cos_t[s, j],
                                                sin_t[s, j])
                state = prefix
                for j in range(3, 6):
                    state = apply_joint_at(state, packed, j, link_d[s, j], cos_t[s, j],
                                           sin_t[s, j])
                if packed[1] == 1.0:
                    state = apply_tool(state, packed)
                err = pose_distance(state, T, n)
            else:
                err = np.nan  # not measured; the 6-joint closed forms are exact by construction
            error[s] = err
            if err > ACCEPT_TOL:
                flag = True
                continue
            if err > POLISH_TOL:
                rough = True
            if limits and not ins:
                continue
            key[s] = distance(cand, s, q_ref) if has_near else s
        if merge_duplicates(key, cand, revolute):
            noted = True  # two nearly equal solutions: branches meet (a singular pose)
        count = order_solutions(key, cand, codes, error, inside, n, out_q, out_codes, out_error,
                                out_inside)
        out_count[n] = count
        clear_rows(n, count, out_q, out_codes, out_error, out_inside)
        noted = noted and count > 0
        singular[n] = noted
        delicate[n] = flag or (noted and rough)  # a pose with no solution (count 0), or a
    return all_ok  # singular one, is final; its reason is written in NumPy only when read


def merge_duplicates(key: Any, cand: Any, revolute: Any) -> bool:
    """The kept rows (finite ``key``) of a pose merged as
    :func:`dhkin.ik.closed_form.assemble.pack` merges them: a row within
    :data:`DUPLICATE_TOL` of an earlier kept row in every joint (revolute joints modulo a
    turn) is dropped (its key set to inf); returns whether two kept rows left apart are
    within :data:`NEAR_DUPLICATE_TOL` (the first joint apart by that much settles a pair).
    """
    rows = key.shape[0]
    near = False
    drop = 0  # bit s: row s equals an earlier kept row
    for s in range(1, rows):
        if not key[s] < np.inf:
            continue
        for t in range(s):
            if not key[t] < np.inf:
                continue
            gap = 0.0
            for j in range(cand.shape[1]):
                d = abs(cand[s, j] - cand[t, j])
                if revolute[j] and d > math.pi:  # to the nearest whole turn
                    d = abs(d - TWO_PI * math.floor(d / TWO_PI + 0.5))
                if d >= NEAR_DUPLICATE_TOL:
                    gap = np.inf
                    break
                gap = max(gap, d)
            if gap < DUPLICATE_TOL:
                drop |= 1 << s
            elif gap < NEAR_DUPLICATE_TOL:
                near = True
    for s in range(rows):
        if (drop >> s) & 1:
            key[s] = np.inf
    return near


CHUNK = 256
"""Poses per task of the parallel batch loop."""


def _solve_batch(family: int, c: Any, T: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, singular: Any, packed: Any, check: bool) -> bool:
    """All poses, in chunks spread over the threads; False if a pose is not rigid."""
    N = T.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    ok = np.ones(chunks, dtype=np.bool_)
    for k in prange(chunks):
        ok[k] = _solve_range(family, c, T, q_near, has_near, limits, out_q, out_codes, out_error,
                             out_inside, out_count, delicate, singular, k * CHUNK,
                             min(N, (k + 1) * CHUNK), packed, check)
    return bool(np.all(ok))


ONE_ERROR, ONE_INSIDE, ONE_SIZE = 48, 56, 64
"""Layout of the output of :func:`_solve_one`: q (8 × 6, row-major), error (8), within
the limits (8, 1.0 or 0.0)."""

CODE_BITS = 3
"""Bits of one solution's branch code in the status of :func:`_solve_one` (labels per plan)."""


def one_plan(code: int, consts: FloatArray, packed: FloatArray) -> FloatArray:
    """The family ``code``, its constants and the packed chain in one array, as
    :func:`_solve_one` takes them (one argument instead of three: each costs the call
    about 0.1 µs)."""
    return np.concatenate((np.array([float(code)]), consts, packed))


def _solve_one(plan: Any, T: Any, q_near: Any, has_near: bool, limits: bool,
               out: Any) -> int:
    """One pose ``T`` (4, 4) by :func:`_solve_range` (with the check), for the one-pose
    call (:func:`dhkin.ik.closed_form.solve_one`); ``plan`` from :func:`one_plan`.

    Writes the m solutions into ``out`` (:data:`ONE_SIZE`; layout :data:`ONE_ERROR`,
    :data:`ONE_INSIDE`) and returns m + 16 × the branch codes, :data:`CODE_BITS` per
    solution, the first lowest; or -1 where the pose is for the general path, which
    says why: not finite, not rigid to :data:`DEFAULT_TOL`, a translation beyond
    :data:`MAX_LENGTH`, ``q_near`` not finite, no solution, singular or delicate.
    """
    if has_near:
        for j in range(6):
            if not math.isfinite(q_near[j]):
                return -1
    family = int(plan[0])
    c = plan[1:1 + _SIZE]
    packed = plan[1 + _SIZE:]
    codes = np.empty((1, 8), dtype=np.int64)
    inside = np.empty((1, 8), dtype=np.bool_)
    count = np.zeros(1, dtype=np.int64)
    marks = np.zeros((2, 1), dtype=np.bool_)  # delicate, singular
    ok = _solve_range(family, c, T.reshape((1, 4, 4)), q_near.reshape((1, 6)), has_near,
                      limits, out[:ONE_ERROR].reshape((1, 8, 6)),  # q and error in place
                      codes, out[ONE_ERROR:ONE_INSIDE].reshape((1, 8)), inside, count,
                      marks[0], marks[1], 0, 1, packed, True)
    m = count[0]
    if not ok or marks[0, 0] or marks[1, 0] or m == 0:
        return -1
    key = 0
    for k in range(m):
        out[ONE_INSIDE + k] = 1.0 if inside[0, k] else 0.0
        key |= codes[0, k] << (CODE_BITS * k)
    return m + 16 * key


prange = range  # numba.prange once compiled
_compiled: Any = None
_failed = False


def kernel_for(count: int) -> Any:
    """The compiled solver for a call of ``count`` poses, or None: the NumPy path
    (:func:`dhkin._kernels.wanted`, use "closed-form")."""
    if _compiled is not None:
        return _compiled
    return kernel() if _kernels.wanted("closed-form", count) else None


def kernel() -> Any:
    """The compiled batch solver, or None where numba is missing or disabled; compiles
    (or loads from numba's cache) now, whatever the size rule says."""
    global _compiled, _failed
    if _compiled is not None or _failed:
        return _compiled
    if _kernels.numba_kernels() is None:  # the FK kernels run with the closed forms
        _failed = True
        return None
    _kernels.announce("closed-form")
    namespace = globals()
    inline = compile_functions(namespace, ("_keep_trig",),
                               inline="always")
    helpers = compile_functions(namespace, ("arm_side", "elbow_up", "tilt_correction", "_wrist",
                                             "_recentred", "_resolved", "_branches",
                                             "_candidates", "merge_duplicates"))
    single = compile_functions(namespace, ("_solve_range", "_solve_one"), nogil=True)
    batch = compile_functions(namespace, ("_solve_batch",), nogil=True, parallel=True)
    if inline is None or helpers is None or single is None or batch is None:  # no numba
        _failed = True
        return None
    _compiled = (batch[0], single[0], single[1])
    _kernels.acquired("closed-form")
    return _compiled


_NO_NEAR = np.zeros((1, 6))
"""The kernel's ``q_near`` when there is none (it reads it only with ``has_near``)."""


class Solutions(NamedTuple):
    """What :func:`run` found for N poses: up to 8 solutions each, NaN-padded past ``counts``."""

    q: FloatArray
    """(N, 8, 6) joint values [rad, m]."""
    codes: npt.NDArray[np.int64]
    """(N, 8) branch bits: bit j set where label j of the plan takes its ``when_true``
    name (:func:`dhkin.ik.closed_form.label_names`)."""
    error: FloatArray
    """(N, 8) pose error of each solution [m + rad]; NaN with ``check=False``."""
    within_limits: npt.NDArray[np.bool_]
    """(N, 8) the solution lies within the joint limits."""
    counts: npt.NDArray[np.int64]
    """(N,) number of solutions of each pose."""
    delicate: npt.NDArray[np.bool_]
    """(N,) poses the NumPy reference must solve: not rigid, or singular in a way the
    kernel does not finish (:func:`_solve_range`)."""
    singular: npt.NDArray[np.bool_]
    """(N,) poses with a solution on a singularity, as the reference flags them
    (:attr:`dhkin.ik.closed_form.assemble.Packed.singular`); their reason is for NumPy."""
    ok: bool
    """Every pose was a rigid transform (to :data:`POSE_TOL`) with its translation within
    :data:`~dhkin._validate.MAX_LENGTH`."""


def run(code: int, consts: FloatArray, packed: FloatArray, T: FloatArray,
        q_near: FloatArray | None, limits: bool, check: bool = True) -> Solutions:
    """Run the compiled family ``code`` on ``T`` (N, 4, 4): its :class:`Solutions`.

    ``packed`` is the robot's DH chain for the check (:attr:`dhkin.Robot.packed_chain`);
    ``check=False`` skips the forward-kinematics check of each solution (``error`` is
    then NaN). Poses that are not rigid, or beyond :data:`~dhkin._validate.MAX_LENGTH`,
    are ``delicate`` with no solution, and ``ok`` is False.
    """
    solver = _compiled if _compiled is not None else kernel()
    N = T.shape[0]
    out_q = np.empty((N, 8, 6))  # the kernel writes every entry, NaN past the count
    out_codes = np.empty((N, 8), dtype=np.int64)
    out_error = np.empty((N, 8))
    out_inside = np.empty((N, 8), dtype=np.bool_)
    out_count = np.zeros(N, dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    singular = np.zeros(N, dtype=np.bool_)
    near = _NO_NEAR if q_near is None else np.ascontiguousarray(q_near, dtype=float)
    T = np.ascontiguousarray(T)
    if N > CHUNK:  # in parallel chunks
        ok = solver[0](code, consts, T, near, q_near is not None, limits, out_q, out_codes,
                       out_error, out_inside, out_count, delicate, singular, packed, check)
    else:
        ok = solver[1](code, consts, T, near, q_near is not None, limits, out_q, out_codes,
                       out_error, out_inside, out_count, delicate, singular, 0, N, packed, check)
    return Solutions(out_q, out_codes, out_error, out_inside, out_count, delicate, singular,
                     bool(ok))
