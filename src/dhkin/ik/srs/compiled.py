r"""The S-R-S closed form at an arm angle, compiled (numba, optional): one pose at a time.

The same mathematics as :mod:`dhkin.ik.srs` — the elbow by subproblem 3, the
shoulder rotation :math:`\mathrm{rot}(\hat v, \psi) R_{03}(0)`, the ZYZ angles of the
shoulder and the wrist — with the same branch order, labels, wrapping into the
limits, forward-kinematics check and ordering as :func:`dhkin.ik.closed_form.assemble.pack`, as
scalar code per pose (the compiled 6-joint families of :mod:`dhkin.ik.closed_form.compiled`, whose
scalar helpers it calls). Poses that need words or care — out of reach, stretched,
singular, on axis 1, a solution that misses the pose by more than rounding — are
flagged and solved again by the NumPy path, which explains them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin.ik.closed_form import compiled as _fast
from dhkin.ik.closed_form.assemble import NEAR_DUPLICATE_TOL, POLISH_TOL
from dhkin.ik.position import NEAR_SINGULAR
from dhkin.ik.result import LIMIT_TOL

__all__ = ["constants", "kernel", "run"]

FloatArray = npt.NDArray[np.float64]

NEAR = NEAR_SINGULAR
LIMIT = LIMIT_TOL
NEAR_SAME = NEAR_DUPLICATE_TOL
EXACT = POLISH_TOL
TWO_PI = 2.0 * math.pi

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
    na = math.sqrt(_fast._dot(a, a))
    x = _fast._scale(1.0 / na, a)
    y = _fast._sub(b, _fast._scale(_fast._dot(b, x), x))
    y = _fast._scale(1.0 / math.sqrt(_fast._dot(y, y)), y)
    z = _fast._cross(x, y)
    return (x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2])


def _euler(X: Any, beta: float, phi_free: float, out: Any, row: int, first: int) -> float:
    """Both ZYZ rows of X into out[row], out[row + 1] at columns first..first+2; sin θ."""
    phi, theta, psi, sin_t = _fast._zyz(X, phi_free)
    out[row, first] = _fast._wrap(phi)
    out[row, first + 1] = _fast._wrap(theta) - beta
    out[row, first + 2] = _fast._wrap(psi)
    out[row + 1, first] = _fast._wrap(phi + math.pi)
    out[row + 1, first + 1] = _fast._wrap(-theta) - beta
    out[row + 1, first + 2] = _fast._wrap(psi + math.pi)
    return sin_t


def _candidates(c: Any, T: Any, n: int, psi: float, q_ref: Any, cand: Any,
                shoulder: Any, wrist: Any) -> bool:
    """The 8 branches of pose T[n] at ψ into cand (8, 7); True where the pose is delicate."""
    line_tol = c[_TOL]
    g = np.empty(12)  # G = T M⁻¹, rows 0..2
    for i in range(3):
        for j in range(4):
            x = T[n, i, 3] if j == 3 else 0.0
            for k in range(3):
                x += T[n, i, k] * c[_MINV + 4 * k + j]
            g[4 * i + j] = x
    RG = (g[0], g[1], g[2], g[4], g[5], g[6], g[8], g[9], g[10])
    pG = (g[3], g[7], g[11])
    S = _fast._v(c, _S)
    W0 = _fast._v(c, _W)
    w = _fast._add(_fast._mv(RG, W0), pG)
    v = _fast._sub(w, S)
    dist = math.sqrt(_fast._dot(v, v))
    if not dist > 0.0:
        return True
    vh = _fast._scale(1.0 / dist, v)
    h4 = _fast._v(c, _AXES + 9)
    p4 = _fast._v(c, _POINTS + 9)
    plus, minus, real, margin = _fast._sp3(h4, _fast._sub(W0, p4), _fast._sub(S, p4), dist)
    if not real or margin < NEAR:
        return True
    ref = _fast._v(c, _REF)
    along = _fast._sub(ref, _fast._scale(_fast._dot(ref, vh), vh))
    size = math.sqrt(_fast._dot(along, along))
    if size < line_tol:
        return True
    r = _fast._scale(1.0 / size, along)
    turn = _fast._rot(vh, psi)
    e0 = _fast._sub(_fast._v(c, _E), S)
    ne0 = math.sqrt(_fast._dot(e0, e0))
    for e in range(2):
        q4 = plus if e == 0 else minus
        R4 = _fast._rot(h4, q4)
        u = _fast._sub(_fast._add(_fast._mv(R4, _fast._sub(W0, p4)), p4), S)
        nu = math.sqrt(_fast._dot(u, u))
        s = _fast._cross(u, e0)
        if math.sqrt(_fast._dot(s, s)) < line_tol * nu * ne0:
            return True  # stretched: the NumPy path measures ψ from a second point
        a = _fast._dot(e0, u) / dist
        b = math.sqrt(max(_fast._dot(e0, e0) - a * a, 0.0))
        target = _fast._add(_fast._scale(a, vh), _fast._scale(b, r))
        R_ref = _fast._matmult(_frame(v, target), _frame(u, e0))
        R03 = _fast._matmul(turn, R_ref)
        X1 = _fast._tmatmul(_fast._m(c, _F1), _fast._matmul(R03, _fast._m(c, _F1Y)))
        if _euler(X1, c[_B1], q_ref[0], shoulder, 0, 0) < NEAR:
            return True
        R47 = _fast._tmatmul(_fast._matmul(R03, R4), RG)
        X2 = _fast._tmatmul(_fast._m(c, _F2), _fast._matmul(R47, _fast._m(c, _F2Y)))
        if _euler(X2, c[_B2], q_ref[4], wrist, 0, 0) < NEAR:
            return True
        for sh in range(2):
            for wr in range(2):
                row = 4 * e + 2 * sh + wr
                for j in range(3):
                    cand[row, j] = shoulder[sh, j]
                    cand[row, 4 + j] = wrist[wr, j]
                cand[row, 3] = q4
    return False


def _solve_range(c: Any, T: Any, psi: Any, q_near: Any, has_near: bool, limits: bool,
                 out_q: Any, out_codes: Any, out_error: Any, out_inside: Any,
                 out_count: Any, delicate: Any, start: int, stop: int, packed: Any) -> bool:
    """Poses start..stop-1; returns False if one is not a rigid transform."""
    cand = np.empty((8, 7))
    shoulder = np.empty((2, 3))
    wrist = np.empty((2, 3))
    key = np.empty(8)
    inside = np.empty(8, dtype=np.bool_)
    error = np.empty(8)
    q_ref = np.zeros(7)
    all_ok = True
    for n in range(start, stop):
        out_count[n] = 0
        for s in range(8):
            for j in range(7):
                out_q[n, s, j] = np.nan
            out_codes[n, s] = 0
            out_error[n, s] = np.nan
            out_inside[n, s] = False
        if not _fast._pose_ok(T, n):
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
            key[s] = np.inf
            for j in range(7):
                lo, hi = c[_LO + j], c[_HI + j]
                x = _fast._wrap(cand[s, j])
                if x < lo and x + TWO_PI <= hi + LIMIT:
                    x += TWO_PI
                elif x > hi and x - TWO_PI >= lo - LIMIT:
                    x -= TWO_PI
                if has_near:  # the turn nearest q_near within the limits, as assemble.pack
                    x = _fast._nearest_turn(x, q_ref[j], lo - LIMIT, hi + LIMIT)
                cand[s, j] = x
            ins = True
            for j in range(7):
                if cand[s, j] < c[_LO + j] - LIMIT or cand[s, j] > c[_HI + j] + LIMIT:
                    ins = False
            inside[s] = ins
            state = _kernels._start(packed)
            for j in range(7):
                state = _kernels._advance(state, packed, j, cand[s, j])
            if packed[1] == 1.0:
                state = _kernels._with_tool(state, packed)
            err = _fast._state_error(state, T, n)
            error[s] = err
            if not err <= EXACT:
                flag = True  # rounding-damaged: NumPy polishes it
            if limits and not ins:
                continue
            if has_near:
                dist = 0.0
                for j in range(7):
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
            for j in range(7):
                out_q[n, count, j] = cand[best, j]
            out_codes[n, count] = ((best >> 2) & 1) | (((best >> 1) & 1) << 1) | ((best & 1) << 2)
            out_error[n, count] = error[best]
            out_inside[n, count] = inside[best]
            key[best] = np.inf
            count += 1
        out_count[n] = count
        for i in range(count):  # two nearly equal solutions: a singular pose, for NumPy
            for k in range(i + 1, count):
                gap = 0.0
                for j in range(7):
                    gap = max(gap, abs(_fast._wrap(out_q[n, i, j] - out_q[n, k, j])))
                if gap < NEAR_SAME:
                    flag = True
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


prange = range  # numba.prange once compiled
_compiled: Any = None
_failed = False


def kernel_for(count: int) -> Any:
    """The compiled solvers for a call of ``count`` poses, or None: the NumPy path, by the
    closed forms' start-up rule (:func:`dhkin.ik.closed_form.compiled.kernel_for`:
    compiling pays back only for large batches or many calls)."""
    if _compiled is not None:
        return _compiled
    return kernel() if _fast.kernel_for(count) is not None else None


def kernel() -> Any:
    """The compiled (batch, range) solvers, or None where numba is missing or disabled."""
    global _compiled, _failed
    if _compiled is not None or _failed:
        return _compiled
    numba = _kernels.numba_module()
    if numba is None or _fast.kernel() is None:  # compiles the helpers called here
        _failed = True
        return None
    for helper in ("_frame", "_euler", "_candidates"):
        globals()[helper] = numba.njit(cache=True)(globals()[helper])
    globals()["_solve_range"] = numba.njit(cache=True, nogil=True)(_solve_range)
    globals()["prange"] = numba.prange
    _compiled = (numba.njit(cache=True, nogil=True, parallel=True)(_solve_batch),
                 globals()["_solve_range"])
    return _compiled


_NO_NEAR = np.zeros((1, 7))


def run(consts: FloatArray, packed: FloatArray, T: FloatArray, psi: FloatArray,
        q_near: FloatArray | None, limits: bool) -> tuple[Any, ...]:
    """The compiled solver on T (N, 4, 4) at ψ (N,): ``q`` (N, 8, 7) NaN-padded, ``codes``,
    ``error``, ``inside`` (N, 8), ``count``, ``delicate`` (N,) and whether all were rigid."""
    batch, single = kernel()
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
