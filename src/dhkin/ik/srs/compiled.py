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
    has_near_duplicate,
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
_SIZE = 123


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
    return out


def _frame(a: Any, b: Any) -> Any:
    """Row-major rotation with columns â, (b ⟂ â) normalised, and their cross product."""
    na = math.sqrt(dot(a, a))
    x = scale(1.0 / na, a)
    y = subtract(b, scale(dot(b, x), x))
    y = scale(1.0 / math.sqrt(dot(y, y)), y)
    z = cross(x, y)
    return (x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2])


def _euler(X: Any, beta: float, phi_free: float, out: Any, row: int, first: int) -> float:
    """Both ZYZ rows of X into out[row], out[row + 1] at columns first..first+2; sin θ."""
    phi, theta, psi, sin_t = zyz_from_rotation(X, phi_free, FREE_TOL)
    out[row, first] = wrap_angle(phi)
    out[row, first + 1] = wrap_angle(theta) - beta
    out[row, first + 2] = wrap_angle(psi)
    out[row + 1, first] = wrap_angle(phi + math.pi)
    out[row + 1, first + 1] = wrap_angle(-theta) - beta
    out[row + 1, first + 2] = wrap_angle(psi + math.pi)
    return sin_t


def _g(c: Any, T: Any, n: int, i: int, j: int, start: float) -> float:
    """Entry (i, j) of T[n] M⁻¹ (M⁻¹ in the constants), from ``start`` (T[n, i, 3] for j = 3)."""
    return start + T[n, i, 0] * c[_MINV + j] + T[n, i, 1] * c[_MINV + 4 + j] \
        + T[n, i, 2] * c[_MINV + 8 + j]


def _candidates(c: Any, T: Any, n: int, psi: float, q_ref: Any, cand: Any,
                shoulder: Any, wrist: Any) -> bool:
    """The 8 branches of pose T[n] at ψ into cand (8, 7); True where the pose is delicate."""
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
        return True
    vh = scale(1.0 / dist, v)
    h4 = vector_at(c, _AXES + 9)
    p4 = vector_at(c, _POINTS + 9)
    plus, minus, real, margin = rotation_at_distance(h4, subtract(W0, p4), subtract(S, p4), dist)
    if not real or margin < NEAR_SINGULAR:
        return True
    ref = vector_at(c, _REF)
    along = subtract(ref, scale(dot(ref, vh), vh))
    size = math.sqrt(dot(along, along))
    if size < line_tol:
        return True
    r = scale(1.0 / size, along)
    turn = unit_axis_rotation(vh, psi)
    e0 = subtract(vector_at(c, _E), S)
    ne0 = math.sqrt(dot(e0, e0))
    for e in range(2):
        q4 = plus if e == 0 else minus
        R4 = unit_axis_rotation(h4, q4)
        u = subtract(add(rotate_vector(R4, subtract(W0, p4)), p4), S)
        nu = math.sqrt(dot(u, u))
        s = cross(u, e0)
        if math.sqrt(dot(s, s)) < line_tol * nu * ne0:
            return True  # stretched: the NumPy path measures ψ from a second point
        a = dot(e0, u) / dist
        b = math.sqrt(max(dot(e0, e0) - a * a, 0.0))
        target = add(scale(a, vh), scale(b, r))
        R_ref = product_transposed(_frame(v, target), _frame(u, e0))
        R03 = rotation_product(turn, R_ref)
        X1 = transposed_product(rotation_at(c, _F1), rotation_product(R03, rotation_at(c, _F1Y)))
        if _euler(X1, c[_B1], q_ref[0], shoulder, 0, 0) < NEAR_SINGULAR:
            return True
        R47 = transposed_product(rotation_product(R03, R4), RG)
        X2 = transposed_product(rotation_at(c, _F2), rotation_product(R47, rotation_at(c, _F2Y)))
        if _euler(X2, c[_B2], q_ref[4], wrist, 0, 0) < NEAR_SINGULAR:
            return True
        for sh in range(2):
            for wr in range(2):
                row = 4 * e + 2 * sh + wr
                for j in range(3):
                    cand[row, j] = shoulder[sh, j]
                    cand[row, 4 + j] = wrist[wr, j]
                cand[row, 3] = q4
    return False


def _same_arm(cand: Any, s: int) -> bool:
    """Whether row s of the candidates (8, 7) is a wrist flip (odd) with the q1..q4 of the
    row before: the check's product of the first four links serves both."""
    return (s & 1) == 1 and cand[s, 0] == cand[s - 1, 0] and cand[s, 1] == cand[s - 1, 1] \
        and cand[s, 2] == cand[s - 1, 2] and cand[s, 3] == cand[s - 1, 3]


def _solve_range(c: Any, T: Any, psi: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, start: int, stop: int, packed: Any) -> bool:
    """Poses start..stop-1; returns False if one is not a rigid transform."""
    # the scratch arrays: views of three allocations (each costs the one-pose call)
    work = np.empty(243)
    cand = work[0:56].reshape((8, 7))
    shoulder = work[56:62].reshape((2, 3))
    wrist = work[62:68].reshape((2, 3))
    key = work[68:76]
    error = work[76:84]
    q_ref = work[84:91]
    link = work[91:126].reshape((7, 5))  # the check's: a, cos α, sin α, d, θ offset
    cos_t = work[126:182].reshape((8, 7))
    sin_t = work[182:238].reshape((8, 7))
    flags = np.empty(15, dtype=np.bool_)
    inside = flags[0:8]
    revolute = flags[8:15]
    codes = np.empty(8, dtype=np.int64)  # row 4e + 2s + w: elbow e, shoulder s, wrist w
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
        link[j, 4] = packed[row + THETA]
    base = base_frame(packed)
    prefix = base
    all_ok = True
    for n in range(start, stop):
        out_count[n] = 0
        clear_rows(n, 0, out_q, out_codes, out_error, out_inside)
        if not is_rigid(T, n, DEFAULT_TOL):
            all_ok = False
            delicate[n] = True
            continue
        if has_near:
            for j in range(7):
                q_ref[j] = q_near[n, j]
        flag = _candidates(c, T, n, psi[n], q_ref, cand, shoulder, wrist)
        if flag:
            delicate[n] = True
            continue
        for s in range(8):
            # the turn nearest q_near within the limits, as assemble.pack
            row_into_limits(cand, s, c, _LO, _HI, revolute, q_ref, has_near, LIMIT_TOL)
            inside[s] = within_limits(cand, s, c, _LO, _HI, LIMIT_TOL)
            # the sines of the check, all first (the processor overlaps them); a joint
            # value equal to the row before's (q1..q4 of the other wrist flip) or to the
            # row two before's (q4..q7 of the other shoulder flip) takes its sines
            for j in range(7):
                x = cand[s, j]
                if s >= 1 and x == cand[s - 1, j]:
                    cos_t[s, j] = cos_t[s - 1, j]
                    sin_t[s, j] = sin_t[s - 1, j]
                elif s >= 2 and x == cand[s - 2, j]:
                    cos_t[s, j] = cos_t[s - 2, j]
                    sin_t[s, j] = sin_t[s - 2, j]
                else:
                    theta = x + link[j, 4]
                    cos_t[s, j] = math.cos(theta)
                    sin_t[s, j] = math.sin(theta)
        for s in range(8):
            key[s] = np.inf
            # the check: the robot's own forward kinematics (the DH recurrence (3.5))
            if not _same_arm(cand, s):
                prefix = base
                for j in range(4):
                    prefix = apply_link(prefix, modified, link[j, 0], link[j, 1], link[j, 2],
                                        link[j, 3], cos_t[s, j], sin_t[s, j])
            state = prefix
            for j in range(4, 7):
                state = apply_link(state, modified, link[j, 0], link[j, 1], link[j, 2],
                                   link[j, 3], cos_t[s, j], sin_t[s, j])
            if has_tool:
                state = apply_tool(state, packed)
            err = pose_distance(state, T, n)
            error[s] = err
            if not err <= POLISH_TOL:
                flag = True  # rounding-damaged: NumPy polishes it
            if limits and not inside[s]:
                continue
            key[s] = distance(cand, s, q_ref) if has_near else s
        count = order_solutions(key, cand, codes, error, inside, n, out_q, out_codes, out_error,
                                out_inside)
        out_count[n] = count
        if has_near_duplicate(out_q, n, count, revolute, NEAR_DUPLICATE_TOL):
            flag = True  # two nearly equal solutions: a singular pose, for NumPy
        delicate[n] = flag or count == 0
    return all_ok


CHUNK = 256
"""Poses per task of the parallel batch loop."""


def _solve_batch(c: Any, T: Any, psi: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, packed: Any) -> bool:
    """All poses, in chunks spread over the threads; False if a pose is not rigid."""
    N = T.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    ok = np.ones(chunks, dtype=np.bool_)
    for k in prange(chunks):
        ok[k] = _solve_range(c, T, psi, q_near, has_near, limits, out_q, out_codes, out_error,
                             out_inside, out_count, delicate, k * CHUNK,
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
    finite, no solution, or delicate.
    """
    if not math.isfinite(psi):
        return -1
    for i in range(3):
        if not abs(T[i, 3]) <= MAX_LENGTH:  # NaN too
            return -1
    if has_near:
        for j in range(7):
            if not math.isfinite(q_near[j]):
                return -1
    c = plan[:_SIZE]
    packed = plan[_SIZE:]
    angle = np.empty(1)
    angle[0] = psi
    numbers = np.zeros(9, dtype=np.int64)
    codes = numbers[0:8].reshape((1, 8))
    count = numbers[8:9]
    flags = np.zeros(9, dtype=np.bool_)
    inside = flags[0:8].reshape((1, 8))
    delicate = flags[8:9]
    ok = _solve_range(c, T.reshape((1, 4, 4)), angle, q_near.reshape((1, 7)), has_near, limits,
                      out[:ONE_ERROR].reshape((1, 8, 7)), codes,  # q and error in place
                      out[ONE_ERROR:ONE_SIZE].reshape((1, 8)), inside, count, delicate, 0, 1,
                      packed)
    m = count[0]
    if not ok or delicate[0] or m == 0:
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
    inline = compile_functions(namespace, ("_g", "_same_arm"), inline="always")
    helpers = compile_functions(namespace, ("_frame", "_euler", "_candidates"))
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
    ``error``, ``inside`` (N, 8), ``count``, ``delicate`` (N,) and whether all were rigid."""
    batch, single, _ = kernel()
    N = T.shape[0]
    out_q = np.empty((N, 8, 7))
    out_codes = np.empty((N, 8), dtype=np.int64)
    out_error = np.empty((N, 8))
    out_inside = np.empty((N, 8), dtype=np.bool_)
    out_count = np.empty(N, dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    T = np.ascontiguousarray(T, dtype=np.float64)
    psi = np.ascontiguousarray(psi, dtype=np.float64)
    near = _NO_NEAR if q_near is None else np.ascontiguousarray(q_near, dtype=np.float64)
    args = (consts, T, psi, near, q_near is not None, limits, out_q, out_codes, out_error,
            out_inside, out_count, delicate)
    ok = single(*args, 0, N, packed) if N <= CHUNK else batch(*args, packed)
    return out_q, out_codes, out_error, out_inside, out_count, delicate, bool(ok)
