r"""The S-R-S closed form at an arm angle, compiled (numba, optional): one pose at a time.

The same mathematics as :mod:`dhkin.ik.srs` — the elbow by subproblem 3, the
shoulder rotation :math:`\mathrm{rot}(\hat v, \psi) R_{03}(0)`, the ZYZ angles of the
shoulder and the wrist — with the same branch order, labels, wrapping into the
limits, forward-kinematics check and ordering as
:func:`dhkin.ik.closed_form.assemble.pack`, as scalar code per pose, on the primitives
of the compiled core (:mod:`dhkin._compiled`) that the compiled 6-joint families of
:mod:`dhkin.ik.closed_form.compiled` use too. Poses that need words or care — out of
reach, stretched, singular, on axis 1, a solution that misses the pose by more than
rounding — are flagged and solved again by the NumPy path, which explains them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions
from dhkin._compiled.chain import (
    COS_ALPHA,
    LINKS,
    SIN_ALPHA,
    THETA,
    A,
    D,
    apply_link,
    apply_tool,
    base_frame,
    pose_distance,
)
from dhkin._compiled.ordering import (
    clear_rows,
    distance,
    order_solutions,
    row_into_limits,
    within_limits,
)
from dhkin._compiled.subproblems import rotation_at_distance
from dhkin._compiled.transforms import (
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
from dhkin.ik.closed_form import compiled as closed_form_compiled
from dhkin.ik.closed_form.assemble import NEAR_DUPLICATE_TOL, POLISH_TOL
from dhkin.ik.decoupling import FREE_TOL
from dhkin.ik.position import NEAR_SINGULAR
from dhkin.ik.result import LIMIT_TOL
from dhkin.transforms import DEFAULT_TOL

__all__ = ["constants", "kernel", "one_plan", "run"]

FloatArray = npt.NDArray[np.float64]

# layout of the constants vector
_AXES, _POINTS, _S, _W, _E, _REF, _F1, _F1Y, _B1, _F2, _F2Y, _B2, _MINV, _LO, _HI, _TOL = (
    0, 21, 42, 45, 48, 51, 54, 63, 72, 73, 82, 91, 92, 108, 115, 122)
_TRIG_B1, _TRIG_B2 = 123, 125  # cos β, sin β of the shoulder and of the wrist
_SIZE = 127

TWO_PI = 2.0 * math.pi


def constants(srs: Any, qlim: FloatArray, line_tol: float) -> FloatArray:
    """The geometry of an S-R-S arm (:class:`dhkin.ik.srs.SRS`) packed for :func:`kernel`."""
    from dhkin.ik.srs import _rotation_y

    F1, beta1, F2, beta2 = srs.frames
    out = np.zeros(_SIZE)
    out[_AXES:_AXES + 21] = srs.chain.axes.ravel()
    out[_POINTS:_POINTS + 21] = srs.chain.points.ravel()
    out[_S:_S + 3] = srs.shoulder
    out[_W:_W + 3] = srs.wrist
    out[_E:_E + 3] = srs.elbow
    out[_REF:_REF + 3] = srs.reference
    out[_F1:_F1 + 9] = F1.ravel()
    out[_F1Y:_F1Y + 9] = (F1 @ _rotation_y(beta1)).ravel()
    out[_B1] = beta1
    out[_F2:_F2 + 9] = F2.ravel()
    out[_F2Y:_F2Y + 9] = (F2 @ _rotation_y(beta2)).ravel()
    out[_B2] = beta2
    out[_MINV:_MINV + 16] = srs.M_inverse.ravel()
    out[_LO:_LO + 7] = qlim[0]
    out[_HI:_HI + 7] = qlim[1]
    out[_TOL] = line_tol
    out[_TRIG_B1:_TRIG_B1 + 2] = np.cos(beta1), np.sin(beta1)
    out[_TRIG_B2:_TRIG_B2 + 2] = np.cos(beta2), np.sin(beta2)
    return out


def _frame(a: Any, b: Any) -> Any:
    """Row-major rotation with columns â, (b ⟂ â) normalised, and their cross product."""
    na = math.sqrt(dot(a, a))
    x = scale(1.0 / na, a)
    y = subtract(b, scale(dot(b, x), x))
    y = scale(1.0 / math.sqrt(dot(y, y)), y)
    z = cross(x, y)
    return (x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2])


def _euler(X: Any, beta: float, cb: float, sb: float, phi_free: float, link: Any, first: int,
           out: Any, trig: Any, e: int, side: int) -> float:
    r"""Both ZYZ rows of X (``zyz_from_rotation``, the seed's (2.54)–(2.59)) into out (2, 3),
    the middle angle less β (cos β = ``cb``, sin β = ``sb``); returns sin θ.

    And into trig[e, side] (2 flips, 3 joints, 2) the cosine and sine of each joint's DH angle
    :math:`q_j + \theta_{0,j}` (j = ``first`` + 0, 1, 2; ``link[j, 5:7]`` the cosine and
    sine of the offset :math:`\theta_{0,j}`) without a sine or cosine call: those of
    :math:`\operatorname{atan2}(y, x)` are :math:`(x, y)/\sqrt{x^2 + y^2}`, of the
    arguments of the atan2 that made it; a flip's angles are φ + π, -θ, ψ + π (signs
    only); the turns by -β and by the offset are angle sums.
    """
    phi, theta, psi, sin_t = zyz_from_rotation(X, phi_free, FREE_TOL)
    # the arguments of zyz_from_rotation's three atan2, its own expressions (inlined:
    # compiled into the same registers, not evaluated again)
    cf, sf, ct, st, cp, sp = zyz_trig(X, phi, sin_t, FREE_TOL)
    phi_w, psi_w = wrap_angle(phi), wrap_angle(psi)
    out[0, 0] = phi_w
    out[0, 1] = wrap_angle(theta) - beta
    out[0, 2] = psi_w
    out[1, 0] = _half_turn(phi_w)
    out[1, 1] = wrap_angle(-theta) - beta
    out[1, 2] = _half_turn(psi_w)
    _joint_trig(trig, e, side, 0, 0, link, first, cf, sf)
    _joint_trig(trig, e, side, 0, 1, link, first + 1, ct * cb + st * sb, st * cb - ct * sb)
    _joint_trig(trig, e, side, 0, 2, link, first + 2, cp, sp)
    _joint_trig(trig, e, side, 1, 0, link, first, -cf, -sf)
    _joint_trig(trig, e, side, 1, 1, link, first + 1, ct * cb - st * sb, -st * cb - ct * sb)
    _joint_trig(trig, e, side, 1, 2, link, first + 2, -cp, -sp)
    return sin_t


def _half_turn(x: float) -> float:
    """``wrap_angle(x + π)`` of x in [-π, π] without its modulo (which half the flipped
    angles would take): x - π above 0, else x + π."""
    return x - math.pi if x > 0.0 else x + math.pi


def _joint_trig(trig: Any, e: int, side: int, flip: int, k: int, link: Any, j: int, c: float,
                s: float) -> None:
    """trig[e, side, flip, k] = cosine and sine of joint j's DH angle, from (c, s) of its
    joint value (the offset's turn is exact where the offset is 0)."""
    co, so = link[j, 5], link[j, 6]
    trig[e, side, flip, k, 0] = c * co - s * so
    trig[e, side, flip, k, 1] = s * co + c * so


def _g(c: Any, T: Any, n: int, i: int, j: int, start: float) -> float:
    """Entry (i, j) of T[n] M⁻¹ (M⁻¹ in the constants), from ``start`` (T[n, i, 3] for j = 3)."""
    return start + T[n, i, 0] * c[_MINV + j] + T[n, i, 1] * c[_MINV + 4 + j] \
        + T[n, i, 2] * c[_MINV + 8 + j]


def _candidates(c: Any, T: Any, n: int, psi: float, q_ref: Any, cand: Any,
                shoulder: Any, wrist: Any, link: Any, trig: Any, trig4: Any) -> int:
    """The 8 branches of pose T[n] at ψ into cand (8, 7) (row 4e + 2s + w: elbow e, shoulder
    flip s, wrist flip w), the cosines and sines of their DH angles into trig (elbow, side,
    flip, joint, 2) (see :func:`_euler`) and trig4 (elbow, 2); returns :data:`DELICATE` where
    the pose is for the NumPy path, :data:`STRETCHED` where the arm is stretched or
    folded (subproblem 3's margin below ``NEAR_SINGULAR``: singular, solved), else 0."""
    line_tol = c[_TOL]
    # G = T M⁻¹ (M⁻¹'s bottom row is 0 0 0 1), in registers
    RG = (_g(c, T, n, 0, 0, 0.0), _g(c, T, n, 0, 1, 0.0), _g(c, T, n, 0, 2, 0.0),
          _g(c, T, n, 1, 0, 0.0), _g(c, T, n, 1, 1, 0.0), _g(c, T, n, 1, 2, 0.0),
          _g(c, T, n, 2, 0, 0.0), _g(c, T, n, 2, 1, 0.0), _g(c, T, n, 2, 2, 0.0))
    pG = (_g(c, T, n, 0, 3, T[n, 0, 3]), _g(c, T, n, 1, 3, T[n, 1, 3]),
          _g(c, T, n, 2, 3, T[n, 2, 3]))
    S = vector_at(c, _S)
    W0 = vector_at(c, _W)
    w = add(rotate_vector(RG, W0), pG)
    v = subtract(w, S)
    dist = math.sqrt(dot(v, v))
    if not dist > 0.0:
        return DELICATE
    vh = scale(1.0 / dist, v)
    h4 = vector_at(c, _AXES + 9)
    p4 = vector_at(c, _POINTS + 9)
    plus, minus, real, margin = rotation_at_distance(h4, subtract(W0, p4), subtract(S, p4), dist)
    if not real:
        return DELICATE
    note = STRETCHED if margin < NEAR_SINGULAR else 0
    ref = vector_at(c, _REF)
    along = subtract(ref, scale(dot(ref, vh), vh))
    size = math.sqrt(dot(along, along))
    if size < line_tol:
        return DELICATE
    r = scale(1.0 / size, along)
    turn = unit_axis_rotation(vh, psi)
    # the frame of (v, the elbow target at ψ = 0), the NumPy path's _frame(v, target), is
    # (v̂, r, v̂ × r) for either elbow: the target is a v̂ + b r with b > 0 (b = 0 is an
    # elbow on the line, handed on below); turned by ψ once for both
    z = cross(vh, r)
    turned = rotation_product(turn, (vh[0], r[0], z[0], vh[1], r[1], z[1], vh[2], r[2], z[2]))
    e0 = subtract(vector_at(c, _E), S)
    ne0 = math.sqrt(dot(e0, e0))
    for e in range(2):
        q4 = plus if e == 0 else minus
        R4 = unit_axis_rotation(h4, q4)
        # q4's cosine and sine from Rodrigues' R4 (trace 1 + 2 cos, skew part sin · h4),
        # turned by the DH offset: no sine or cosine call
        cq = 0.5 * (R4[0] + R4[4] + R4[8] - 1.0)
        sq = 0.5 * (h4[0] * (R4[7] - R4[5]) + h4[1] * (R4[2] - R4[6]) + h4[2] * (R4[3] - R4[1]))
        trig4[e, 0] = cq * link[3, 5] - sq * link[3, 6]
        trig4[e, 1] = sq * link[3, 5] + cq * link[3, 6]
        u = subtract(add(rotate_vector(R4, subtract(W0, p4)), p4), S)
        nu = math.sqrt(dot(u, u))
        s = cross(u, e0)
        if math.sqrt(dot(s, s)) < line_tol * nu * ne0:
            return DELICATE  # E on the line: the NumPy path measures ψ from a second point
        R03 = product_transposed(turned, _frame(u, e0))  # rot(v̂, ψ) R_03(0)
        X1 = transposed_product(rotation_at(c, _F1), rotation_product(R03, rotation_at(c, _F1Y)))
        if _euler(X1, c[_B1], c[_TRIG_B1], c[_TRIG_B1 + 1], q_ref[0], link, 0, shoulder,
                  trig, e, 0) < NEAR_SINGULAR:
            return DELICATE
        R47 = transposed_product(rotation_product(R03, R4), RG)
        X2 = transposed_product(rotation_at(c, _F2), rotation_product(R47, rotation_at(c, _F2Y)))
        if _euler(X2, c[_B2], c[_TRIG_B2], c[_TRIG_B2 + 1], q_ref[4], link, 4, wrist,
                  trig, e, 1) < NEAR_SINGULAR:
            return DELICATE
        for sh in range(2):
            for wr in range(2):
                row = 4 * e + 2 * sh + wr
                for j in range(3):
                    cand[row, j] = shoulder[sh, j]
                    cand[row, 4 + j] = wrist[wr, j]
                cand[row, 3] = q4
    return note


def _apart(d: float, tol: float) -> bool:
    """Whether ``abs(wrap_angle(d)) >= tol`` (tol < π/2), without wrap_angle's modulo where
    |d| settles it: below tol it is d itself, and up to 2π - 2·tol the wrapped value is at
    least 2·tol away from 0 (the modulo costs a two-pose pair loop 20 ns)."""
    a = abs(d)
    if a < tol:
        return False
    if a <= TWO_PI - 2.0 * tol:
        return True
    return abs(wrap_angle(d)) >= tol


def _near_duplicate(out_q: Any, n: int, count: int, tol: float) -> bool:
    """``has_near_duplicate`` (:mod:`dhkin._compiled.ordering`) of pose n's ``count``
    solutions, every joint revolute (an S-R-S arm), each gap by :func:`_apart`."""
    for i in range(count):
        for k in range(i + 1, count):
            near = True
            for j in range(7):  # the first joint apart settles the pair
                if _apart(out_q[n, i, j] - out_q[n, k, j], tol):
                    near = False
                    break
            if near:
                return True
    return False


def _in_order(key: Any, cand: Any, codes: Any, error: Any, inside: Any, n: int, out_q: Any,
              out_codes: Any, out_error: Any, out_inside: Any) -> int:
    """``order_solutions`` where each kept row's key is its number (no ``q_near``): the
    rows with a finite key as they come, into row n of the outputs; returns their count."""
    count = 0
    for s in range(8):
        if key[s] < np.inf:
            for j in range(7):
                out_q[n, count, j] = cand[s, j]
            out_codes[n, count] = codes[s]
            out_error[n, count] = error[s]
            out_inside[n, count] = inside[s]
            count += 1
    return count


def _check(modified: bool, c: Any, T: Any, n: int, packed: Any, has_tool: bool, link: Any,
           trig: Any, trig4: Any, base: Any, cand: Any, inside: Any, key: Any, error: Any,
           q_ref: Any, has_near: bool, limits: bool) -> bool:
    """The check of pose n's 8 rows (see :func:`_solve_range`): ``error`` and the sort
    ``key`` (inf: not kept) of each; True where one misses by more than rounding."""
    flag = False
    prefix = base
    for s in range(8):
        key[s] = np.inf
        # the check: the robot's own forward kinematics (the DH recurrence (3.5));
        # an odd row is the even row's other wrist flip: the same first four links
        e, sh, wr = s >> 2, (s >> 1) & 1, s & 1
        if wr == 0:
            prefix = base
            for j in range(3):
                prefix = apply_link(prefix, modified, link[j, 0], link[j, 1], link[j, 2],
                                    link[j, 3], trig[e, 0, sh, j, 0], trig[e, 0, sh, j, 1])
            prefix = apply_link(prefix, modified, link[3, 0], link[3, 1], link[3, 2],
                                link[3, 3], trig4[e, 0], trig4[e, 1])
        state = prefix
        for j in range(3):
            state = apply_link(state, modified, link[4 + j, 0], link[4 + j, 1],
                               link[4 + j, 2], link[4 + j, 3], trig[e, 1, wr, j, 0],
                               trig[e, 1, wr, j, 1])
        if has_tool:
            state = apply_tool(state, packed)
        err = pose_distance(state, T, n)
        error[s] = err
        if not err <= POLISH_TOL:
            flag = True  # rounding-damaged: NumPy polishes it
        if limits and not inside[s]:
            continue
        key[s] = distance(cand, s, q_ref) if has_near else s
    return flag


def _solve_range(c: Any, T: Any, psi: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, stretched: Any, start: int, stop: int,
                 packed: Any) -> bool:
    r"""Poses start..stop-1; returns False at the first that is not a finite rigid
    transform (to ``DEFAULT_TOL``) or has a translation beyond
    :data:`~dhkin._validate.MAX_LENGTH`, leaving the rest unsolved: the caller checks
    and projects the poses in NumPy (which names a bad one) and solves them again.

    ``delicate[n]``: pose n is for the NumPy path, which explains or polishes it;
    ``stretched[n]``: the arm is stretched or folded and the pose is solved here, and
    singular for that reason alone (no other note of the NumPy path applies: those
    poses are delicate).

    Every solution is checked by the robot's own forward kinematics (the DH recurrence
    (3.5) of :mod:`dhkin._compiled.chain`, base and tool included) against the pose,
    with the product of the first four links shared by the two wrist flips (which
    share q1..q4). The cosines and sines of the DH angles come from the solve
    (:func:`_euler`: the normalised arguments of the atan2 that made each angle, the
    flips' by signs, q4's from the entries of Rodrigues' R4), not from a sine
    and cosine of each returned value; what the check evaluates is the forward
    kinematics of a q̃ near the returned q:

    - a pair :math:`(x, y)/\sqrt{x^2 + y^2}` is the cosine and sine of
      :math:`a = \operatorname{atan2}(y, x)` to within 2u (u = 2⁻⁵³, the unit
      roundoff: one rounding each of the square root and the division, and the
      square root's argument), q4's from R4 (its trace and skew part) within 4u,
      and the turns by -β and by the DH offset (angle sums with cosines and sines
      of β and of the offset rounded to u) add 4u each;
    - the returned value is a, plus π (a flip), less β, plus whole turns (the
      wrapping into the limits, and the turn nearest ``q_near``), each step rounded:
      within :math:`4u(|q_j| + 2\pi)` of the angle whose cosine and sine those are;

    so the joint angles of the check lie within
    :math:`\delta_j = 12u + 4u(|q_j| + 2\pi)` of q (in angle, and the pairs off the
    unit circle by at most 12u). A joint's turn δ moves the tool by at most
    :math:`\delta(1 + r_j)` in :func:`~dhkin._compiled.chain.pose_distance`'s measure
    (rotation [rad] plus position [m], r_j the distance from axis j to the tool point),
    and a pair off the circle by η scales one link's rotation by 1 + η, moving it by at
    most :math:`\eta(1 + r_j)`: the error reported differs from the forward-kinematics
    error of the returned q by at most :math:`\sum_j 2\delta_j (1 + r_j)` (first order)
    — for joints within ±2π (δ_j ≤ 62u = 7e-15) and an arm of 2 m, 7 · 2 · 7e-15 · 3 =
    3e-13, a thirtieth of :data:`~dhkin.ik.closed_form.assemble.POLISH_TOL`, above which
    a solution goes to the NumPy path's Newton polish (measured: within 3e-15 of the
    error of fk(q) on 10,000 iiwa poses).
    """
    # the scratch arrays: views of three allocations (each costs the one-pose call)
    work = np.empty(WORK)
    flags = np.empty(FLAGS, dtype=np.bool_)
    codes = np.empty(8, dtype=np.int64)
    return _solve_poses(c, T, psi, q_near, has_near, limits, out_q, out_codes, out_error,
                        out_inside, out_count, delicate, stretched, start, stop, packed, work,
                        flags, codes)


WORK, FLAGS = 192, 15
"""Sizes of the float and bool scratch of :func:`_solve_poses`."""


def _solve_poses(c: Any, T: Any, psi: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, stretched: Any, start: int, stop: int,
                 packed: Any, work: Any, flags: Any, codes: Any) -> bool:
    """:func:`_solve_range` in the caller's scratch: ``work`` (:data:`WORK` floats),
    ``flags`` (:data:`FLAGS` bools), ``codes`` (8 integers)."""
    cand = work[0:56].reshape((8, 7))
    shoulder = work[56:62].reshape((2, 3))
    wrist = work[62:68].reshape((2, 3))
    key = work[68:76]
    error = work[76:84]
    q_ref = work[84:91]
    link = work[91:140].reshape((7, 7))  # a, cos α, sin α, d, θ offset, its cosine, sine
    trig = work[140:188].reshape((2, 2, 2, 3, 2))  # elbow, side, flip, joint, (cos, sin)
    trig4 = work[188:192].reshape((2, 2))  # elbow, (cos, sin) of joint 4
    inside = flags[0:8]
    revolute = flags[8:15]
    # codes: row 4e + 2s + w: elbow e, shoulder s, wrist w
    for s in range(8):
        codes[s] = ((s >> 2) & 1) | (((s >> 1) & 1) << 1) | ((s & 1) << 2)
    revolute[:] = True
    q_ref[:] = 0.0
    # the check's chain: every joint revolute (an S-R-S arm), its link constants read once
    modified = packed[0] == 1.0
    has_tool = packed[1] == 1.0
    for j in range(7):
        row = LINKS + 6 * j
        link[j, 0] = packed[row + A]
        link[j, 1] = packed[row + COS_ALPHA]
        link[j, 2] = packed[row + SIN_ALPHA]
        link[j, 3] = packed[row + D]
        offset = packed[row + THETA]
        link[j, 4] = offset
        link[j, 5] = 1.0 if offset == 0.0 else math.cos(offset)
        link[j, 6] = 0.0 if offset == 0.0 else math.sin(offset)
    base = base_frame(packed)
    for n in range(start, stop):
        out_count[n] = 0  # rows past the count are cleared below (a delicate pose's by
        stretched[n] = False  # the caller, which writes the NumPy path's answer over them)
        if not (is_rigid(T, n, DEFAULT_TOL) and abs(T[n, 0, 3]) <= MAX_LENGTH
                and abs(T[n, 1, 3]) <= MAX_LENGTH and abs(T[n, 2, 3]) <= MAX_LENGTH):
            delicate[n] = True
            return False
        if has_near:
            for j in range(7):
                q_ref[j] = q_near[n, j]
        note = _candidates(c, T, n, psi[n], q_ref, cand, shoulder, wrist, link, trig, trig4)
        if note == DELICATE:
            delicate[n] = True
            continue
        flag = False
        for s in range(8):
            # the turn nearest q_near within the limits, as assemble.pack
            row_into_limits(cand, s, c, _LO, _HI, revolute, q_ref, has_near, LIMIT_TOL)
            inside[s] = within_limits(cand, s, c, _LO, _HI, LIMIT_TOL)
        # the check, with the convention a constant in each copy (a tenth of a pose)
        if modified:
            rough = _check(True, c, T, n, packed, has_tool, link, trig, trig4, base, cand,
                           inside, key, error, q_ref, has_near, limits)
        else:
            rough = _check(False, c, T, n, packed, has_tool, link, trig, trig4, base, cand,
                           inside, key, error, q_ref, has_near, limits)
        flag = flag or rough
        if has_near:
            count = order_solutions(key, cand, codes, error, inside, n, out_q, out_codes,
                                    out_error, out_inside)
        else:
            count = _in_order(key, cand, codes, error, inside, n, out_q, out_codes, out_error,
                              out_inside)
        out_count[n] = count
        clear_rows(n, count, out_q, out_codes, out_error, out_inside)
        if _near_duplicate(out_q, n, count, NEAR_DUPLICATE_TOL):
            flag = True  # two nearly equal solutions: a singular pose, for NumPy
        delicate[n] = flag or count == 0
        stretched[n] = note == STRETCHED and not delicate[n]
    return True


CHUNK = 256
"""Poses per task of the parallel batch loop."""

DELICATE, STRETCHED = 1, 2
"""Codes of :func:`_candidates`: a pose for the NumPy path; a stretched or folded arm
(solved, singular)."""


def _solve_batch(c: Any, T: Any, psi: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, stretched: Any, packed: Any) -> bool:
    """All poses, in chunks spread over the threads; False if a pose is not rigid."""
    N = T.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    ok = np.ones(chunks, dtype=np.bool_)
    for k in prange(chunks):
        ok[k] = _solve_range(c, T, psi, q_near, has_near, limits, out_q, out_codes, out_error,
                             out_inside, out_count, delicate, stretched, k * CHUNK,
                             min(N, (k + 1) * CHUNK), packed)
    return bool(np.all(ok))


ONE_ERROR, ONE_SIZE = 56, 64
"""Layout of the output of :func:`_solve_one`: q (8 × 7, row-major), error (8)."""

CODE_BITS = 3
"""Bits of one solution's branch code in the status of :func:`_solve_one`."""

INSIDE_SHIFT = 4 + 8 * CODE_BITS
"""First bit of the status of :func:`_solve_one` that says which solutions lie within the
limits (bit k: solution k)."""


def one_plan(consts: FloatArray, packed: FloatArray) -> FloatArray:
    """The constants (:func:`constants`) and the packed chain in one array, as
    :func:`_solve_one` takes them (one argument instead of two: each costs the call
    about 0.1 µs)."""
    return np.concatenate((consts, packed))


def _solve_one(plan: Any, T: Any, psi: float, q_near: Any, has_near: bool, limits: bool,
               out: Any) -> int:
    """One pose ``T`` (4, 4) at arm angle ``psi`` by :func:`_solve_range`, for the
    one-pose call (:func:`dhkin.ik.srs.solve_one`); ``plan`` from :func:`one_plan`.

    Writes the m solutions into ``out`` (:data:`ONE_SIZE`; layout :data:`ONE_ERROR`) and
    returns m + 16 × the branch codes, :data:`CODE_BITS` per solution, the first lowest,
    plus, from bit :data:`INSIDE_SHIFT`, one bit per solution within the limits; or -1
    where the pose is for the general path, which says why: not finite, not rigid to
    :data:`DEFAULT_TOL`, a translation beyond :data:`MAX_LENGTH`, ψ or ``q_near`` not
    finite, no solution, delicate or stretched (singular: the general path says so).
    """
    if not math.isfinite(psi):
        return -1
    if has_near:
        for j in range(7):
            if not math.isfinite(q_near[j]):
                return -1
    c = plan[:_SIZE]
    packed = plan[_SIZE:]
    # one allocation of each type: the kernel's scratch and this call's
    work = np.empty(WORK + 1)
    work[WORK] = psi
    numbers = np.zeros(17, dtype=np.int64)
    codes = numbers[0:8].reshape((1, 8))
    count = numbers[8:9]
    flags = np.zeros(10 + FLAGS, dtype=np.bool_)
    inside = flags[0:8].reshape((1, 8))
    delicate = flags[8:9]
    stretched = flags[9:10]
    ok = _solve_poses(c, T.reshape((1, 4, 4)), work[WORK:], q_near.reshape((1, 7)), has_near,
                      limits, out[:ONE_ERROR].reshape((1, 8, 7)), codes,  # q, error in place
                      out[ONE_ERROR:ONE_SIZE].reshape((1, 8)), inside, count, delicate,
                      stretched, 0, 1, packed, work[:WORK], flags[10:], numbers[9:])
    m = count[0]
    if not ok or delicate[0] or stretched[0] or m == 0:
        return -1
    key = 0
    mask = 0
    for k in range(m):
        key |= codes[0, k] << (CODE_BITS * k)
        if inside[0, k]:
            mask |= 1 << k
    return m + 16 * key + (mask << INSIDE_SHIFT)


prange = range  # numba.prange once compiled
_compiled: Any = None
_failed = False


def kernel_for(count: int) -> Any:
    """The compiled solvers for a call of ``count`` poses, or None: the NumPy path, by the
    closed forms' start-up rule (:func:`dhkin.ik.closed_form.compiled.kernel_for`:
    compiling pays back only for large batches or many calls)."""
    if _compiled is not None:
        return _compiled
    return kernel() if closed_form_compiled.kernel_for(count) is not None else None


def kernel() -> Any:
    """The compiled (batch, range, one-pose) solvers, or None where numba is missing or
    disabled."""
    global _compiled, _failed
    if _compiled is not None or _failed:
        return _compiled
    # the family of the closed forms: announced, compiled and running with them
    if _kernels.numba_module() is None or closed_form_compiled.kernel() is None:
        _failed = True
        return None
    namespace = globals()
    inline = compile_functions(namespace, ("_g", "_joint_trig", "_half_turn", "_apart",
                                           "_near_duplicate", "_in_order"), inline="always")
    helpers = compile_functions(namespace, ("_frame", "_euler", "_candidates", "_check",
                                            "_solve_poses"))
    single = compile_functions(namespace, ("_solve_range",), nogil=True)
    batch = compile_functions(namespace, ("_solve_batch",), nogil=True, parallel=True)
    one = compile_functions(namespace, ("_solve_one",))
    if helpers is None or inline is None or single is None or batch is None or one is None:
        _failed = True
        return None
    _compiled = (batch[0], single[0], one[0])
    return _compiled


_NO_NEAR = np.zeros((1, 7))


def run(consts: FloatArray, packed: FloatArray, T: FloatArray, psi: FloatArray,
        q_near: FloatArray | None, limits: bool) -> tuple[Any, ...]:
    """The compiled solver on T (N, 4, 4) at ψ (N,): ``q`` (N, 8, 7) NaN-padded, ``codes``,
    ``error``, ``inside`` (N, 8), ``count``, ``delicate``, ``stretched`` (N,) (see
    :func:`_solve_range`) and whether every pose was rigid and within reach of the
    translation bound (else the rest are not solved)."""
    batch, single, _ = kernel()
    N = T.shape[0]
    out_q = np.empty((N, 8, 7))
    out_codes = np.empty((N, 8), dtype=np.int64)
    out_error = np.empty((N, 8))
    out_inside = np.empty((N, 8), dtype=np.bool_)
    out_count = np.empty(N, dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    stretched = np.zeros(N, dtype=np.bool_)
    T = np.ascontiguousarray(T, dtype=np.float64)
    psi = np.ascontiguousarray(psi, dtype=np.float64)
    near = _NO_NEAR if q_near is None else np.ascontiguousarray(q_near, dtype=np.float64)
    args = (consts, T, psi, near, q_near is not None, limits, out_q, out_codes, out_error,
            out_inside, out_count, delicate, stretched)
    ok = single(*args, 0, N, packed) if N <= CHUNK else batch(*args, packed)
    return out_q, out_codes, out_error, out_inside, out_count, delicate, stretched, bool(ok)
