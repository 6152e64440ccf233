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

Poses that need words — no solution, a singular or nearly singular pose, an
invalid transform — are flagged and handed back to the NumPy path, which
explains them. Set ``DHKIN_NUMBA=0`` to disable.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin.ik.closed_form.assemble import ACCEPT_TOL, NEAR_DUPLICATE_TOL
from dhkin.ik.decoupling import FREE_TOL
from dhkin.ik.position import NEAR_SINGULAR
from dhkin.ik.result import LIMIT_TOL
from dhkin.ik.structure import Plan
from dhkin.ik.subproblems import DOUBLE_ROOT_TOL, MARGIN_NOISE, ROOT_TOL, SPLIT_TOL
from dhkin.transforms import DEFAULT_TOL

__all__ = ["FAMILY_CODES", "constants", "kernel"]

FloatArray = npt.NDArray[np.float64]
Vector = tuple[float, float, float]
Matrix = tuple[float, float, float, float, float, float, float, float, float]

FAMILY_CODES = {("spherical-wrist", "elbow"): 0, ("spherical-wrist", "shoulder-R"): 1,
                ("spherical-wrist", "shoulder-P"): 2, ("three-parallel", "elbow"): 3}

NEAR = NEAR_SINGULAR
ROOT = ROOT_TOL
DOUBLE = DOUBLE_ROOT_TOL
NOISE = MARGIN_NOISE
SPLIT = SPLIT_TOL
FREE = FREE_TOL
ACCEPT = ACCEPT_TOL
LIMIT = LIMIT_TOL
NEAR_SAME = NEAR_DUPLICATE_TOL
POSE_TOL = DEFAULT_TOL
TWO_PI = 2.0 * math.pi

# layout of the constants vector
_AXES, _POINTS, _C, _S, _F, _BETA, _MINV, _M, _LO, _HI, _REV, _FY, _SIZE = (
    0, 18, 36, 39, 42, 51, 52, 68, 84, 90, 96, 102, 111)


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
    from dhkin.ik.decoupling import wrist_frame
    from dhkin.transforms import inverse, rot_y

    chain = plan.chain
    out = np.zeros(_SIZE)
    out[_AXES:_AXES + 18] = chain.axes.ravel()
    out[_POINTS:_POINTS + 18] = chain.points.ravel()
    out[_C:_C + 3] = plan.point
    if plan.shoulder is not None:
        out[_S:_S + 3] = plan.shoulder
    if plan.family == "spherical-wrist":
        F, beta = wrist_frame(*chain.axes[3:])
        out[_F:_F + 9] = F.ravel()
        out[_BETA] = beta
        out[_FY:_FY + 9] = (F @ rot_y(beta)[:3, :3]).ravel()
    out[_MINV:_MINV + 16] = inverse(chain.M).ravel()
    out[_M:_M + 16] = chain.M.ravel()
    out[_LO:_LO + 6] = qlim[0]
    out[_HI:_HI + 6] = qlim[1]
    out[_REV:_REV + 6] = [1.0 if kind == "R" else 0.0 for kind in chain.kinds]
    return out


# ----------------------------------------------------------------- scalar vector helpers

def _v(c: Any, i: int) -> tuple[float, float, float]:
    return (c[i], c[i + 1], c[i + 2])


def _sub(a: Any, b: Any) -> tuple[float, float, float]:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _add(a: Any, b: Any) -> tuple[float, float, float]:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(s: float, a: Any) -> tuple[float, float, float]:
    return (s * a[0], s * a[1], s * a[2])


def _dot(a: Any, b: Any) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Any, b: Any) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rotate(k: Any, theta: float, p: Any) -> tuple[float, float, float]:
    c, s = math.cos(theta), math.sin(theta)
    kp = _dot(k, p)
    kxp = _cross(k, p)
    return (kp * k[0] + c * (p[0] - kp * k[0]) + s * kxp[0],
            kp * k[1] + c * (p[1] - kp * k[1]) + s * kxp[1],
            kp * k[2] + c * (p[2] - kp * k[2]) + s * kxp[2])


# 3x3 matrices are 9-tuples, row-major: values in registers, not array views, whose
# reference counting (atomic) cost more than the arithmetic.

def _rot(k: Any, theta: float) -> Matrix:
    """rot(k, theta) by Rodrigues' formula."""
    c, s = math.cos(theta), math.sin(theta)
    t = 1.0 - c
    return (c + t * k[0] * k[0], t * k[0] * k[1] - s * k[2], t * k[0] * k[2] + s * k[1],
            t * k[1] * k[0] + s * k[2], c + t * k[1] * k[1], t * k[1] * k[2] - s * k[0],
            t * k[2] * k[0] - s * k[1], t * k[2] * k[1] + s * k[0], c + t * k[2] * k[2])


def _matmul(A: Any, B: Any) -> Matrix:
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


def _tmatmul(A: Any, B: Any) -> Matrix:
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


def _matmult(A: Any, B: Any) -> Matrix:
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


def _mv(A: Any, v: Any) -> Vector:
    """A v."""
    return (A[0] * v[0] + A[1] * v[1] + A[2] * v[2],
            A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
            A[6] * v[0] + A[7] * v[1] + A[8] * v[2])


def _tmv(A: Any, v: Any) -> Vector:
    """A^T v."""
    return (A[0] * v[0] + A[3] * v[1] + A[6] * v[2],
            A[1] * v[0] + A[4] * v[1] + A[7] * v[2],
            A[2] * v[0] + A[5] * v[1] + A[8] * v[2])


def _m(c: Any, i: int) -> Matrix:
    """The 3x3 matrix stored row-major at c[i:i + 9]."""
    return (c[i], c[i + 1], c[i + 2], c[i + 3], c[i + 4], c[i + 5], c[i + 6], c[i + 7], c[i + 8])


def _sp1(k: Any, p: Any, q: Any) -> float:
    pp = _sub(p, _scale(_dot(k, p), k))
    qp = _sub(q, _scale(_dot(k, q), k))
    return math.atan2(_dot(k, _cross(pp, qp)), _dot(pp, qp))


def _snap(delta: float, margin: float, scale: float) -> float:
    """δ of roots φ ± δ, a double root set to 0 or π (subproblems._snap_double)."""
    noise = abs(margin) <= NOISE * scale
    if delta < DOUBLE or (noise and delta < SPLIT):
        return 0.0
    if math.pi - delta < DOUBLE or (noise and math.pi - delta < SPLIT):
        return math.pi
    return delta


def _sp4(h: Any, k: Any, p: Any, d: float) -> tuple[float, float, bool, bool, float, float]:
    """(θ+, θ-, real, degenerate, r, margin r - |e|) of h^T rot(k, θ) p = d."""
    kp = _dot(k, p)
    perp = _sub(p, _scale(kp, k))
    A = _dot(h, perp)
    B = _dot(h, _cross(k, p))
    e = d - _dot(h, k) * kp
    r = math.sqrt(A * A + B * B)
    scale = max(max(abs(e), r), 1.0)
    degenerate = r <= 1e-14 * scale and abs(e) <= ROOT * scale
    ok = (r - abs(e)) >= -ROOT * scale or degenerate
    cosine = e / r if r > 0 else 0.0
    cosine = min(max(cosine, -1.0), 1.0)
    phi = math.atan2(B, A)
    delta = _snap(math.acos(cosine), r - abs(e), scale)
    return phi + delta, phi - delta, ok, degenerate, r, r - abs(e)


def _sp3(k: Any, p: Any, q: Any, d: float) -> tuple[float, float, bool, float]:
    """(θ+, θ-, real, margin) of |rot(k, θ) p - q| = d."""
    pp = _sub(p, _scale(_dot(k, p), k))
    qp = _sub(q, _scale(_dot(k, q), k))
    height = _dot(k, _sub(p, q))
    dsq = d * d - height * height
    norm_p = math.sqrt(_dot(pp, pp))
    norm_q = math.sqrt(_dot(qp, qp))
    scale = max(max(norm_p + norm_q, abs(d)), 1.0)
    d_perp = math.sqrt(max(dsq, 0.0))
    margin = min(d_perp - abs(norm_p - norm_q), norm_p + norm_q - d_perp)
    if dsq < 0.0:
        margin = -math.sqrt(-dsq)
    degenerate = norm_p * norm_q <= 1e-14 * scale * scale and abs(margin) <= ROOT * scale
    ok = margin >= -ROOT * scale or degenerate
    den = 2.0 * norm_p * norm_q
    cosine = (norm_p * norm_p + norm_q * norm_q - d_perp * d_perp) / den if den > 0 else 1.0
    phi = _sp1(k, pp, qp)
    delta = _snap(math.acos(min(max(cosine, -1.0), 1.0)), margin, scale)
    return phi + delta, phi - delta, ok, margin


def _nearest_turn(x: float, reference: float, low: float, high: float) -> float:
    """x moved by whole turns to the value nearest ``reference`` in [low, high], else x
    (also at a tie: a flipped wrist's angle is π from it); nearest_turns for one angle."""
    y = x + TWO_PI * round((reference - x) / TWO_PI)
    if y > high:
        y -= TWO_PI * math.ceil((y - high) / TWO_PI)
    if y < low:
        y += TWO_PI * math.ceil((low - y) / TWO_PI)
    if y >= low and y <= high and abs(y - reference) < abs(x - reference) - 1e-9:
        return y
    return x


def _right(h1: Any, h2w: Any, shoulder: Any, wrist: Any) -> bool:
    return _dot(_cross(h2w, _sub(wrist, shoulder)), h1) > 0.0


def _elbow_up(up: Any, shoulder: Any, elbow: Any, wrist: Any) -> bool:
    line = _sub(wrist, shoulder)
    arm = _sub(elbow, shoulder)
    length_sq = max(_dot(line, line), 1e-300)
    off = _sub(arm, _scale(_dot(arm, line) / length_sq, line))
    return _dot(off, up) > 0.0


def _wrap(x: float) -> float:
    """x wrapped into (-π, π]; values already there (most atan2 results) pass untouched."""
    if -math.pi < x <= math.pi:
        return x
    return math.pi - (math.pi - x) % TWO_PI


def _zyz(X: Any, phi_free: float) -> tuple[float, float, float, float]:
    """(φ, θ, ψ, sin θ) of X = R_z(φ) R_y(θ) R_z(ψ), first solution (θ in [0, π])."""
    sin_t = math.sqrt(X[2] * X[2] + X[5] * X[5])
    theta = math.atan2(sin_t, X[8])
    rho = math.sqrt(sin_t * sin_t + X[8] * X[8])
    ct, st = X[8] / rho, sin_t / rho
    if sin_t < FREE:
        phi = phi_free
        cf, sf = math.cos(phi), math.sin(phi)
    else:
        phi = math.atan2(X[5], X[2])
        cf, sf = X[2] / sin_t, X[5] / sin_t
    m0 = cf * X[0] + sf * X[3]
    m1 = -sf * X[0] + cf * X[3]
    n0 = ct * m0 - st * X[6]
    return phi, theta, math.atan2(m1, n0), sin_t


def _wrist(beta: float, R123: Any, F: Any, B: Any, phi_free: float, out: Any,
           slot: int) -> float:
    """Write both wrist solutions into out[slot], out[slot + 1]; returns sin of θ5 + β."""
    # X = F^T (R123^T R_G) F R_y(beta) = (R123 F)^T B, B = R_G F R_y(beta) per pose (4.13)
    X = _tmatmul(_matmul(R123, F), B)
    phi, theta, psi, sin_t = _zyz(X, phi_free)
    out[slot, 3] = _wrap(phi)
    out[slot, 4] = _wrap(theta) - beta
    out[slot, 5] = _wrap(psi)
    if sin_t < FREE:
        for j in range(3, 6):
            out[slot + 1, j] = out[slot, j]
    else:
        out[slot + 1, 3] = _wrap(phi + math.pi)
        out[slot + 1, 4] = _wrap(-theta) - beta
        out[slot + 1, 5] = _wrap(psi + math.pi)
    return sin_t


def _candidates(family: int, c: Any, T: Any, n: int, q_ref: Any, cand: Any, valid: Any,
                codes: Any) -> bool:
    """Every branch of pose T[n] into cand (8, 6), valid (8,), codes (8,); True if delicate."""
    # the target with the chain's home pose M removed: R_G = R M_R^T, p_G = p - R_G p_M
    TR = (T[n, 0, 0], T[n, 0, 1], T[n, 0, 2], T[n, 1, 0], T[n, 1, 1], T[n, 1, 2],
          T[n, 2, 0], T[n, 2, 1], T[n, 2, 2])
    MinvR = (c[_MINV], c[_MINV + 1], c[_MINV + 2], c[_MINV + 4], c[_MINV + 5], c[_MINV + 6],
             c[_MINV + 8], c[_MINV + 9], c[_MINV + 10])
    RG = _matmul(TR, MinvR)
    pG = _add(_mv(TR, (c[_MINV + 3], c[_MINV + 7], c[_MINV + 11])),
              (T[n, 0, 3], T[n, 1, 3], T[n, 2, 3]))
    h1, h2, h3 = _v(c, _AXES), _v(c, _AXES + 3), _v(c, _AXES + 6)
    h5, h6 = _v(c, _AXES + 12), _v(c, _AXES + 15)
    p1, p2, p3 = _v(c, _POINTS), _v(c, _POINTS + 3), _v(c, _POINTS + 6)
    p4 = _v(c, _POINTS + 9)
    point = _v(c, _C)
    pw = _add(_mv(RG, point), pG)
    beta = c[_BETA]
    F = _m(c, _F)
    B = RG  # R_G F R_y(beta), shared by the wrist solutions of every branch
    if family <= 2:
        B = _matmul(RG, _m(c, _FY))
    delicate = False
    for s in range(8):
        valid[s] = False
        codes[s] = 0
    if family == 0:
        a, b, ok1, deg1, r1, m1 = _sp4(h2, h1, _sub(pw, p1), _dot(h2, _sub(point, p1)))
        if r1 < NEAR or abs(m1) < NEAR:
            delicate = True
        for i1 in range(2):
            t1 = q_ref[0] if deg1 else -(a if i1 == 0 else b)
            R1 = _rot(h1, t1)
            x = _add(p1, _tmv(R1, _sub(pw, p1)))
            xd = _sub(x, p2)
            u, v, ok3, margin3 = _sp3(h3, _sub(point, p3), _sub(p2, p3), math.sqrt(_dot(xd, xd)))
            if abs(margin3) < NEAR:
                delicate = True
            shoulder = _add(p1, _mv(R1, _sub(p2, p1)))
            h2w = _mv(R1, h2)
            right = _right(h1, h2w, shoulder, pw)
            for i3 in range(2):
                t3 = u if i3 == 0 else v
                R3 = _rot(h3, t3)
                y = _add(p3, _mv(R3, _sub(point, p3)))
                t2 = _sp1(h2, _sub(y, p2), xd)
                R12 = _matmul(R1, _rot(h2, t2))
                R123 = _matmul(R12, R3)
                slot = 4 * i1 + 2 * i3
                for w in range(2):
                    cand[slot + w, 0] = t1
                    cand[slot + w, 1] = t2
                    cand[slot + w, 2] = t3
                    valid[slot + w] = ok1 and ok3
                sin5 = _wrist(beta, R123, F, B, q_ref[3], cand, slot)
                if sin5 < NEAR:
                    delicate = True
                elbow = _add(shoulder, _mv(R12, _sub(p3, p2)))
                up = _elbow_up(h1, shoulder, elbow, pw)
                code = (1 if right else 0) | (2 if up else 0)
                codes[slot] = code
                codes[slot + 1] = code | 4
    elif family == 1 or family == 2:
        sh = _v(c, _S)
        dist = math.sqrt(_dot(_sub(pw, sh), _sub(pw, sh)))
        target = _sub(pw, sh)
        for i3 in range(2):
            if family == 1:
                u, v, ok3, margin3 = _sp3(h3, _sub(point, p3), _sub(sh, p3), dist)
                j3 = u if i3 == 0 else v
                y = _add(p3, _rotate(h3, j3, _sub(point, p3)))
                R3 = _rot(h3, j3)
            else:
                cs = _sub(point, sh)
                bb = _dot(h3, cs)
                disc = bb * bb - _dot(cs, cs) + dist * dist
                ok3 = disc >= -1e-9 * max(dist * dist, 1.0)
                margin3 = disc
                root = math.sqrt(max(disc, 0.0))
                scale3 = max(dist * dist, 1.0)
                if root < DOUBLE * math.sqrt(scale3) or abs(disc) <= NOISE * scale3:
                    root = 0.0  # one double root, as position.shoulder
                j3 = -bb + root if i3 == 0 else -bb - root
                y = _add(point, _scale(j3, h3))
                R3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
            if abs(margin3) < NEAR:
                delicate = True
            # subproblem 2: rot(h1, t1) rot(h2, t2) (y - s) = pw - s
            p = _sub(y, sh)
            k12 = _dot(h1, h2)
            cr = _cross(h1, h2)
            sin_sq = 1.0 - k12 * k12
            at = _dot(h1, target)
            bt = _dot(h2, p)
            al = (at - k12 * bt) / sin_sq
            be = (bt - k12 * at) / sin_sq
            length_sq = 0.5 * (_dot(p, p) + _dot(target, target))
            rest = length_sq - al * al - be * be - 2.0 * al * be * k12
            ok2 = rest >= -ROOT * max(length_sq, 1.0)
            gamma = math.sqrt(max(rest, 0.0) / sin_sq)
            lever = min(math.sqrt(max(_dot(target, target) - at * at, 0.0)),
                        math.sqrt(max(_dot(p, p) - bt * bt, 0.0)))
            if _snap(math.atan2(gamma * math.sqrt(sin_sq), lever), rest,
                     max(length_sq, 1.0)) == 0.0:
                gamma = 0.0  # one double root, as subproblems.two_rotations
            if abs(rest) < NEAR:
                delicate = True
            off = _sub(target, _scale(at, h1))
            if math.sqrt(_dot(off, off)) <= ROOT * math.sqrt(max(length_sq, 1.0)):
                delicate = True
            for ig in range(2):
                g = gamma if ig == 0 else -gamma
                cvec = _add(_add(_scale(al, h1), _scale(be, h2)), _scale(g, cr))
                t1 = _sp1(h1, cvec, target)
                t2 = _sp1(h2, p, cvec)
                R123 = _matmul(_matmul(_rot(h1, t1), _rot(h2, t2)), R3)
                slot = 4 * i3 + 2 * ig
                for w in range(2):
                    cand[slot + w, 0] = t1
                    cand[slot + w, 1] = t2
                    cand[slot + w, 2] = j3
                    valid[slot + w] = ok3 and ok2
                sin5 = _wrist(beta, R123, F, B, q_ref[3], cand, slot)
                if sin5 < NEAR:
                    delicate = True
                h2w = _rotate(h1, t1, h2)
                right = _right(h1, h2w, sh, pw)
                if family == 1:
                    elbow = _add(sh, _rotate(h1, t1, _rotate(h2, t2, _sub(p3, sh))))
                    second = _elbow_up(h1, sh, elbow, pw)
                else:
                    second = i3 == 0
                code = (1 if right else 0) | (2 if second else 0)
                codes[slot] = code
                codes[slot + 1] = code | 4
    else:
        a, b, ok1, deg1, r1, m1 = _sp4(h2, h1, _sub(pw, p1), _dot(h2, _sub(point, p1)))
        if r1 < NEAR or abs(m1) < NEAR:
            delicate = True
        # a unit vector perpendicular to h2, as parallel._perpendicular
        ax = 0
        if abs(h2[1]) < abs(h2[ax]):
            ax = 1
        if abs(h2[2]) < abs(h2[ax]):
            ax = 2
        trial = (1.0 if ax == 0 else 0.0, 1.0 if ax == 1 else 0.0, 1.0 if ax == 2 else 0.0)
        vv = _sub(trial, _scale(_dot(trial, h2), h2))
        vv = _scale(1.0 / math.sqrt(_dot(vv, vv)), vv)
        for i1 in range(2):
            t1 = q_ref[0] if deg1 else -(a if i1 == 0 else b)
            R1 = _rot(h1, t1)
            h2G = _tmv(RG, _mv(R1, h2))
            d5 = _dot(h2G, h6)
            a5, b5, ok5, _, _, _ = _sp4(h2, h5, h6, d5)
            # exact small δ near s5 = 0, as dhkin.ik.parallel._accurate_theta5
            C5 = _dot(h2, h5) * _dot(h5, h6)
            a6 = _sub(h6, _scale(_dot(h5, h6), h5))
            amp_a, amp_b = _dot(h2, a6), _dot(h2, _cross(h5, h6))
            amp = math.sqrt(amp_a * amp_a + amp_b * amp_b)
            if amp >= 1e-12:
                kappa = 1.0 - amp - C5
                if abs(kappa) < 1e-12:
                    kappa = 0.0
                kappa_back = 1.0 - amp + C5
                if abs(kappa_back) < 1e-12:
                    kappa_back = 0.0
                cr = _cross(h2G, h6)
                gamma = math.atan2(math.sqrt(_dot(cr, cr)), d5)
                half = (2.0 * math.sin(0.5 * gamma) ** 2 - kappa) / (2.0 * amp)
                half_back = (2.0 * math.cos(0.5 * gamma) ** 2 - kappa_back) / (2.0 * amp)
                mid = 0.5 * (a5 + b5)
                if half < 0.25:
                    delta = 2.0 * math.asin(math.sqrt(min(max(half, 0.0), 1.0)))
                    a5, b5 = mid + delta, mid - delta
                elif half_back < 0.25:
                    delta = math.pi - 2.0 * math.asin(math.sqrt(min(max(half_back, 0.0), 1.0)))
                    a5, b5 = mid + delta, mid - delta
            x = _add(p1, _rotate(h1, -t1, _sub(pw, p1)))
            shoulder = _add(p1, _rotate(h1, t1, _sub(p2, p1)))
            h2w = _rotate(h1, t1, h2)
            for i5 in range(2):
                t5 = a5 if i5 == 0 else b5
                R5 = _rot(h5, t5)
                source = _tmv(R5, h2)
                offax = _sub(source, _scale(_dot(source, h6), h6))
                off_norm = math.sqrt(_dot(offax, offax))
                if off_norm < NEAR:
                    delicate = True
                t6 = q_ref[5] if off_norm < FREE else -_sp1(h6, source, h2G)
                # R14 = R1^T RG R6^T R5^T
                Q = _matmult(_matmult(_tmatmul(R1, RG), _rot(h6, t6)), R5)
                t234 = _sp1(h2, vv, _mv(Q, vv))
                z = _sub(x, _mv(Q, _sub(point, p4)))
                zd = _sub(z, p2)
                u, v, ok3, margin3 = _sp3(h3, _sub(p4, p3), _sub(p2, p3), math.sqrt(_dot(zd, zd)))
                if abs(margin3) < NEAR:
                    delicate = True
                wrist = _add(p1, _rotate(h1, t1, _sub(z, p1)))
                right = _right(h1, h2w, shoulder, wrist)
                for i3 in range(2):
                    t3 = u if i3 == 0 else v
                    arm = _add(p3, _rotate(h3, t3, _sub(p4, p3)))
                    t2 = _sp1(h2, _sub(arm, p2), zd)
                    slot = 4 * i1 + 2 * i5 + i3
                    cand[slot, 0] = t1
                    cand[slot, 1] = t2
                    cand[slot, 2] = t3
                    cand[slot, 3] = t234 - t2 - t3
                    cand[slot, 4] = t5
                    cand[slot, 5] = t6
                    valid[slot] = ok1 and ok5 and ok3
                    elbow = _add(shoulder, _rotate(h1, t1, _rotate(h2, t2, _sub(p3, p2))))
                    up = _elbow_up(h1, shoulder, elbow, wrist)
                    codes[slot] = ((1 if right else 0) | (2 if up else 0)
                                   | (4 if math.sin(t5) < 0 else 0))
    return delicate


def _pose_ok(T: Any, n: int) -> bool:
    """Whether T[n] is a finite rigid transform (to POSE_TOL)."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[n, i, j]):
                return False
    if abs(T[n, 3, 0]) > POSE_TOL or abs(T[n, 3, 1]) > POSE_TOL or abs(T[n, 3, 2]) > POSE_TOL:
        return False
    if abs(T[n, 3, 3] - 1.0) > POSE_TOL:
        return False
    for i in range(3):
        for j in range(3):
            g = T[n, 0, i] * T[n, 0, j] + T[n, 1, i] * T[n, 1, j] + T[n, 2, i] * T[n, 2, j]
            if abs(g - (1.0 if i == j else 0.0)) > POSE_TOL:
                return False
    det = (T[n, 0, 0] * (T[n, 1, 1] * T[n, 2, 2] - T[n, 1, 2] * T[n, 2, 1])
           - T[n, 0, 1] * (T[n, 1, 0] * T[n, 2, 2] - T[n, 1, 2] * T[n, 2, 0])
           + T[n, 0, 2] * (T[n, 1, 0] * T[n, 2, 1] - T[n, 1, 1] * T[n, 2, 0]))
    return det > 0


def _state_error(state: Any, T: Any, n: int) -> float:
    """Pose error |p - p*| + angle(R^T R*) against T[n] of a frame given as the 12 scalars
    (x, y, z, p); the angle by its series where it is small (below 1e-4 rad: exact)."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = state
    dp = math.sqrt((p0 - T[n, 0, 3]) ** 2 + (p1 - T[n, 1, 3]) ** 2 + (p2 - T[n, 2, 3]) ** 2)
    # E = R^T T[:3, :3], rows of R^T are the columns x, y, z
    e00 = x0 * T[n, 0, 0] + x1 * T[n, 1, 0] + x2 * T[n, 2, 0]
    e11 = y0 * T[n, 0, 1] + y1 * T[n, 1, 1] + y2 * T[n, 2, 1]
    e22 = z0 * T[n, 0, 2] + z1 * T[n, 1, 2] + z2 * T[n, 2, 2]
    e01 = x0 * T[n, 0, 1] + x1 * T[n, 1, 1] + x2 * T[n, 2, 1]
    e10 = y0 * T[n, 0, 0] + y1 * T[n, 1, 0] + y2 * T[n, 2, 0]
    e02 = x0 * T[n, 0, 2] + x1 * T[n, 1, 2] + x2 * T[n, 2, 2]
    e20 = z0 * T[n, 0, 0] + z1 * T[n, 1, 0] + z2 * T[n, 2, 0]
    e12 = y0 * T[n, 0, 2] + y1 * T[n, 1, 2] + y2 * T[n, 2, 2]
    e21 = z0 * T[n, 0, 1] + z1 * T[n, 1, 1] + z2 * T[n, 2, 1]
    sx, sy, sz = e21 - e12, e02 - e20, e10 - e01
    y = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
    x = 0.5 * (e00 + e11 + e22 - 1.0)
    if y < 1e-4 * x:
        t = y / x
        return dp + t * (1.0 - t * t * (1.0 / 3.0 - 0.2 * t * t))
    return dp + math.atan2(y, x)


def _solve_range(family: int, c: Any, T: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, start: int, stop: int, packed: Any,
                 check: bool) -> bool:
    """Poses start..stop-1; returns False if one is not a rigid transform.

    The check of each solution is the robot's own forward kinematics (the DH
    recurrence of :mod:`dhkin._kernels`, ``packed`` its compiled chain), with the
    product of the first three links shared by the solutions that share q1..q3.
    """
    cand = np.empty((8, 6))
    valid = np.empty(8, dtype=np.bool_)
    codes = np.empty(8, dtype=np.int64)
    key = np.empty(8)
    inside = np.empty(8, dtype=np.bool_)
    error = np.empty(8)
    prefix = _kernels._start(packed)
    q_ref = np.zeros(6)
    all_ok = True
    for n in range(start, stop):
        if not _pose_ok(T, n):
            all_ok = False
            delicate[n] = True
            out_count[n] = 0
            for s in range(8):
                for j in range(6):
                    out_q[n, s, j] = np.nan
                out_codes[n, s] = 0
                out_error[n, s] = np.nan
                out_inside[n, s] = False
            continue
        if has_near:
            for j in range(6):
                q_ref[j] = q_near[n, j]
        flag = _candidates(family, c, T, n, q_ref, cand, valid, codes)
        for s in range(8):
            key[s] = np.inf
            if not valid[s]:
                continue
            ok = True
            for j in range(6):
                x = cand[s, j]
                if not math.isfinite(x):
                    ok = False
                if c[_REV + j] > 0.5:
                    lo, hi = c[_LO + j], c[_HI + j]
                    x = _wrap(x)
                    if x < lo and x + TWO_PI <= hi + LIMIT:
                        x += TWO_PI
                    elif x > hi and x - TWO_PI >= lo - LIMIT:
                        x -= TWO_PI
                    if has_near:
                        x = _nearest_turn(x, q_ref[j], lo - LIMIT, hi + LIMIT)
                    cand[s, j] = x
            if not ok:
                valid[s] = False
                continue
            ins = True
            for j in range(6):
                if cand[s, j] < c[_LO + j] - LIMIT or cand[s, j] > c[_HI + j] + LIMIT:
                    ins = False
            inside[s] = ins
            if check:
                same = s > 0 and cand[s, 0] == cand[s - 1, 0] and cand[s, 1] == cand[s - 1, 1] \
                    and cand[s, 2] == cand[s - 1, 2] and valid[s - 1]
                if not same:
                    prefix = _kernels._start(packed)
                    for j in range(3):
                        prefix = _kernels._advance(prefix, packed, j, cand[s, j])
                state = prefix
                for j in range(3, 6):
                    state = _kernels._advance(state, packed, j, cand[s, j])
                if packed[1] == 1.0:
                    state = _kernels._with_tool(state, packed)
                err = _state_error(state, T, n)
            else:
                err = np.nan  # not measured; the 6-joint closed forms are exact by construction
            error[s] = err
            if err > ACCEPT:
                flag = True
                continue
            if limits and not ins:
                continue
            if has_near:
                dist = 0.0
                for j in range(6):
                    dist += (cand[s, j] - q_ref[j]) ** 2
                key[s] = math.sqrt(dist)
            else:
                key[s] = s
        count = 0
        for _ in range(8):
            best = -1
            for s in range(8):
                if key[s] < np.inf and (best < 0 or key[s] < key[best]):
                    best = s
            if best < 0:
                break
            for j in range(6):
                out_q[n, count, j] = cand[best, j]
            out_codes[n, count] = codes[best]
            out_error[n, count] = error[best]
            out_inside[n, count] = inside[best]
            key[best] = np.inf
            count += 1
        out_count[n] = count
        for i in range(count):  # two nearly equal solutions: a singular pose, for NumPy
            for k in range(i + 1, count):
                gap = 0.0
                for j in range(6):
                    d = out_q[n, i, j] - out_q[n, k, j]
                    gap = max(gap, abs(_wrap(d)) if c[_REV + j] > 0.5 else abs(d))
                if gap < NEAR_SAME:
                    flag = True
        for s in range(count, 8):
            for j in range(6):
                out_q[n, s, j] = np.nan
            out_codes[n, s] = 0
            out_error[n, s] = np.nan
            out_inside[n, s] = False
        delicate[n] = flag  # a pose with no solution (count 0) is final; its reason is
    return all_ok       # written in NumPy only if somebody reads it


CHUNK = 256
"""Poses per task of the parallel batch loop."""


def _solve_batch(family: int, c: Any, T: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, packed: Any, check: bool) -> bool:
    """All poses, in chunks spread over the threads; False if a pose is not rigid."""
    N = T.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    ok = np.ones(chunks, dtype=np.bool_)
    for k in prange(chunks):
        ok[k] = _solve_range(family, c, T, q_near, has_near, limits, out_q, out_codes, out_error,
                             out_inside, out_count, delicate, k * CHUNK, min(N, (k + 1) * CHUNK),
                             packed, check)
    return bool(np.all(ok))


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
    numba = _kernels.numba_module()
    if numba is None or _kernels.numba_kernels() is None:  # compiles the FK helpers the check calls
        _failed = True
        return None
    _kernels.announce("closed-form")
    for helper in ("_v", "_sub", "_add", "_scale", "_dot", "_cross", "_rotate", "_rot", "_matmul",
                   "_tmatmul", "_matmult", "_mv", "_tmv", "_m", "_sp1", "_snap", "_sp4", "_sp3",
                   "_nearest_turn", "_right",
                   "_elbow_up", "_wrap", "_zyz", "_wrist", "_candidates", "_pose_ok",
                   "_state_error"):
        globals()[helper] = numba.njit(cache=True)(globals()[helper])
    globals()["_solve_range"] = numba.njit(cache=True, nogil=True)(_solve_range)
    globals()["prange"] = numba.prange
    _compiled = (numba.njit(cache=True, nogil=True, parallel=True)(_solve_batch),
                 globals()["_solve_range"])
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
    """(N,) poses the NumPy reference must solve: singular or nearly so, or not rigid."""
    ok: bool
    """Every pose was a rigid transform (to :data:`POSE_TOL`)."""


def run(code: int, consts: FloatArray, packed: FloatArray, T: FloatArray,
        q_near: FloatArray | None, limits: bool, check: bool = True) -> Solutions:
    """Run the compiled family ``code`` on ``T`` (N, 4, 4): its :class:`Solutions`.

    ``packed`` is the robot's DH chain for the check (:attr:`dhkin.Robot.packed_chain`);
    ``check=False`` skips the forward-kinematics check of each solution (``error`` is
    then NaN). Poses that are not rigid are ``delicate`` with no solution, and ``ok``
    is False.
    """
    solver = _compiled if _compiled is not None else kernel()
    N = T.shape[0]
    out_q = np.empty((N, 8, 6))  # the kernel writes every entry, NaN past the count
    out_codes = np.empty((N, 8), dtype=np.int64)
    out_error = np.empty((N, 8))
    out_inside = np.empty((N, 8), dtype=np.bool_)
    out_count = np.zeros(N, dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    near = _NO_NEAR if q_near is None else np.ascontiguousarray(q_near, dtype=float)
    T = np.ascontiguousarray(T)
    if N > CHUNK:  # in parallel chunks
        ok = solver[0](code, consts, T, near, q_near is not None, limits, out_q, out_codes,
                       out_error, out_inside, out_count, delicate, packed, check)
    else:
        ok = solver[1](code, consts, T, near, q_near is not None, limits, out_q, out_codes,
                       out_error, out_inside, out_count, delicate, 0, N, packed, check)
    return Solutions(out_q, out_codes, out_error, out_inside, out_count, delicate, bool(ok))
