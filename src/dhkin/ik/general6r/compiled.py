r"""Stages of the general 6R solver, compiled (numba, optional).

The stages of :mod:`dhkin.ik.general6r.reference` and :mod:`dhkin.ik.general6r` that
lie between the LAPACK calls are, in NumPy, long series of small array
operations whose fixed cost, not the arithmetic, sets the time of one pose. Here
they run as loops with the same arithmetic:

- :func:`loop_links`, the closing of the loop
  (:func:`~dhkin.ik.general6r.reference.loop_of_closing`);
- :func:`right_side`, the 14 quantities of the right side on its 3×3 grid of samples;
- :func:`~dhkin.ik.general6r.pencil.pencil` (its own module), the elimination and the eigenproblem
  (:func:`~dhkin.ik.general6r.reference._eliminate` and ``_hidden_roots``) pose after
  pose, LAPACK called through numba's own entry points, the spurious roots
  tan(θ/2) = ±i deflated before the eigenproblem;
- :func:`regular_roots`, per real root of the hidden joint: the null vector of the
  matrix polynomial there (one step of inverse iteration from two fixed vectors, an
  LU solve with partial pivoting as LAPACK's, as
  :func:`~dhkin.ik.general6r.reference._null_space`), the two dialytic joints from the
  ratios of its monomials and the other three by back-substitution. Regular pencils
  only (``missing`` = 0); a zero pivot is replaced by ε times the largest entry, and
  only a value not finite sends the whole call back to NumPy, which falls back to an SVD;
- :func:`tidy` and :func:`rank`, the sorting-out of the polished solutions in
  :mod:`dhkin.ik.general6r` (wrapping, duplicates, limits, order);
- :func:`left_side`, the left side's 14 quantities on its 3×3×3 grid of samples;
- :func:`solve_regular`, every stage above for the best regular elimination, with the
  Newton polish (:func:`dhkin.ik.polish.newton_polish`'s compiled loop) and
  :func:`finish` (tidy, nearest turns, rank, flags), in one call for a batch: the path
  of :func:`dhkin.ik.general6r.solve` where it applies, poses it cannot finish handed
  back to the NumPy forms.

Each returns None where numba is missing or ``DHKIN_NUMBA=0``; the callers then run
the NumPy forms, which give the same solutions.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions
from dhkin._compiled.chain import dh_transform
from dhkin._compiled.ordering import nearest_turn
from dhkin._compiled.transforms import inverse, transform_product

__all__ = ["finish", "kernel", "left_side", "loop_links", "rank", "regular_roots", "right_side",
           "running", "solve_regular", "tidy"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_compiled: Any = None
_failed = False
_pencil_stage: Any = None
_polish_stage: Any = None
_jacobi: Any = None


def running() -> Any:
    """The compiled stages where they already run in this process, else None: the stages
    below take them only then (:func:`dhkin.ik.general6r.solve` decides when to compile)."""
    return _compiled


def kernel() -> Any:
    """The compiled stages, or None where numba is missing or disabled; compiles (or loads
    from numba's cache) now, with the polish of :func:`dhkin.ik.polish.newton_polish`."""
    global _compiled, _failed
    if _compiled is not None or _failed:
        return _compiled
    if _kernels.numba_module() is None:
        _failed = True
        return None
    _kernels.announce("general-6r")
    compile_functions(globals(), ("_fourteen", "_null_vectors", "_back_substitute", "_wrap",
                                  "_precedes", "_root_joints"))
    stages = compile_functions(globals(), ("_solve_roots", "_close_loops", "_right_side",
                                           "_tidy", "_rank"), nogil=True)
    if stages is None:  # numba cannot be imported
        _failed = True
        return None
    from dhkin.ik.general6r import pencil
    from dhkin.ik.numeric import compiled

    global _pencil_stage, _polish_stage, _jacobi
    _pencil_stage = pencil.kernel()
    _polish_stage = compiled.polish_kernel()  # the polish that follows the roots
    _jacobi = pencil.jacobi_kernel()
    fused = compile_functions(globals(), ("_regular_range", "_finish", "_left_side"),
                              nogil=True)
    compile_functions(globals(), ("_conclude",))
    batch = compile_functions(globals(), ("_solve_regular",), nogil=True, parallel=True)
    serial = compile_functions(globals(), ("_solve_serial",), nogil=True)
    assert fused is not None
    assert batch is not None
    assert serial is not None
    fused = (batch[0], *fused[1:], serial[0])
    _compiled = (*stages, _pencil_stage, *fused)
    _kernels.acquired("general-6r")
    return _compiled


TWO_PI = 2.0 * math.pi


def tidy(q: FloatArray, error: FloatArray, smallest: FloatArray, valid: BoolArray,
         revolute: BoolArray, qlim: FloatArray, tol: float) -> tuple[FloatArray, BoolArray] | None:
    """The valid candidates (N, C) of each pose moved to the front, as rows (N, W, 8) of
    q (revolute joints wrapped, into the limits where a turn brings them there), error and
    σ ratio, with duplicates (closer than ``tol`` in every joint) left to the most accurate:
    general6r's ``_wrap``, ``_compact`` and ``_deduplicate``. None without numba."""
    compiled = running()
    if compiled is None:
        return None
    width = max(int(valid.sum(axis=1).max(initial=0)), 1)
    rows = np.empty((valid.shape[0], width, 8))
    kept = np.empty((valid.shape[0], width), dtype=np.bool_)
    limited = bool(np.any(np.isfinite(qlim)))
    compiled[3](q, error, smallest, valid, revolute, np.ascontiguousarray(qlim), limited, tol,
                rows, kept)
    return rows, kept


Ranked = tuple[FloatArray, FloatArray, FloatArray, BoolArray, BoolArray, npt.NDArray[np.int64]]


def rank(rows: FloatArray, valid: BoolArray, qlim: FloatArray, near: FloatArray | None,
         limits: bool) -> Ranked | None:
    """The rows of :func:`tidy` in their final order: within the limits (all of them
    unless ``limits``), nearest to ``near`` first or else in lexicographic order of q
    rounded to 1e-9 (general6r's ``_order``). Returns q, error, σ ratio, within the
    limits, valid (trimmed to the widest pose) and the count before the limits; None
    without numba."""
    compiled = running()
    if compiled is None:
        return None
    N, width = valid.shape
    q, error = np.empty((N, width, 6)), np.empty((N, width))
    smallest, within = np.empty((N, width)), np.empty((N, width), dtype=np.bool_)
    kept, found = np.empty((N, width), dtype=np.bool_), np.empty(N, dtype=np.int64)
    reference = np.zeros((1, 6)) if near is None else np.ascontiguousarray(near, dtype=float)
    compiled[4](rows, valid, np.ascontiguousarray(qlim), reference, near is not None, limits,
                q, error, smallest, within, kept, found)
    trimmed = max(int(kept.sum(axis=1).max(initial=0)), 1)
    return (q[:, :trimmed], error[:, :trimmed], smallest[:, :trimmed], within[:, :trimmed],
            kept[:, :trimmed], found)


def _wrap(x: float, low: float, high: float, limited: bool) -> float:  # pragma: no cover
    """An angle into (−π, π], then by a turn (+2π first, then −2π) into [low, high] if
    that lands inside."""
    wrapped = math.pi - ((math.pi - x) % TWO_PI)
    if not limited or (wrapped >= low and wrapped <= high):
        return wrapped
    if wrapped + TWO_PI >= low and wrapped + TWO_PI <= high:
        return wrapped + TWO_PI
    if wrapped - TWO_PI >= low and wrapped - TWO_PI <= high:
        return wrapped - TWO_PI
    return wrapped


def _tidy(q: FloatArray, error: FloatArray, smallest: FloatArray, valid: BoolArray,
          revolute: Any, qlim: FloatArray, limited: bool, tol: float, rows: FloatArray,
          kept: BoolArray) -> None:  # pragma: no cover - numba
    """:func:`tidy`, pose after pose."""
    N, C = valid.shape
    width = rows.shape[1]
    loses = np.empty(width, dtype=np.bool_)
    for n in range(N):
        m = 0
        for c in range(C):
            if not valid[n, c]:
                continue
            for j in range(6):
                x = q[n, c, j]
                rows[n, m, j] = _wrap(x, qlim[0, j], qlim[1, j], limited) if revolute[j] else x
            rows[n, m, 6], rows[n, m, 7] = error[n, c], smallest[n, c]
            m += 1
        for i in range(m, width):
            for k in range(8):
                rows[n, i, k] = np.nan
        # row i loses to k if they are close and k is better (lower error, ties by index)
        for i in range(m):
            loses[i] = False
            for k in range(m):
                if k == i:
                    continue
                if not (rows[n, k, 6] < rows[n, i, 6]
                        or (rows[n, k, 6] == rows[n, i, 6] and k < i)):
                    continue
                close = True
                for j in range(6):
                    difference = rows[n, i, j] - rows[n, k, j]
                    if revolute[j]:
                        difference = math.pi - abs(math.pi - difference % TWO_PI)
                    else:
                        difference = abs(difference)
                    if not difference < tol:
                        close = False
                        break
                if close:
                    loses[i] = True
                    break
        for i in range(width):
            kept[n, i] = i < m and not loses[i]


def _precedes(rows: FloatArray, n: int, a: int, b: int, reference: FloatArray,
              has_near: bool) -> bool:  # pragma: no cover - numba
    """Whether row a of pose n sorts strictly before row b."""
    if has_near:
        r = n if reference.shape[0] > 1 else 0
        da = db = 0.0
        for j in range(6):
            da += (rows[n, a, j] - reference[r, j]) ** 2
            db += (rows[n, b, j] - reference[r, j]) ** 2
        return math.sqrt(da) < math.sqrt(db)
    for j in range(6):
        ka = np.rint(rows[n, a, j] * 1e9) / 1e9
        kb = np.rint(rows[n, b, j] * 1e9) / 1e9
        if ka != kb:
            return ka < kb
    return False


def _rank(rows: FloatArray, valid: BoolArray, qlim: FloatArray, reference: FloatArray,
          has_near: bool, limits: bool, q: FloatArray, error: FloatArray, smallest: FloatArray,
          within: BoolArray, kept: BoolArray, found: Any) -> None:  # pragma: no cover - numba
    """:func:`rank`, pose after pose (a stable insertion sort of at most W rows)."""
    N, width = valid.shape
    order = np.empty(width, dtype=np.int64)
    inside = np.empty(width, dtype=np.bool_)
    for n in range(N):
        m = 0
        found[n] = 0
        for i in range(width):
            inside[i] = valid[n, i]
            for j in range(6):
                inside[i] = inside[i] and qlim[0, j] <= rows[n, i, j] <= qlim[1, j]
            if valid[n, i]:
                found[n] += 1
                if inside[i] or not limits:
                    order[m] = i
                    m += 1
        for s in range(1, m):
            row, t = order[s], s
            while t > 0 and _precedes(rows, n, row, order[t - 1], reference, has_near):
                order[t] = order[t - 1]
                t -= 1
            order[t] = row
        for s in range(width):
            if s < m:
                i = order[s]
                for j in range(6):
                    q[n, s, j] = rows[n, i, j]
                error[n, s], smallest[n, s] = rows[n, i, 6], rows[n, i, 7]
                within[n, s], kept[n, s] = inside[i], True
            else:
                for j in range(6):
                    q[n, s, j] = np.nan
                error[n, s], smallest[n, s] = np.nan, 1.0
                within[n, s], kept[n, s] = False, False


def right_side(links: FloatArray, prismatic: BoolArray, order: tuple[int, ...],
               samples: FloatArray) -> FloatArray | None:
    r"""The 14 quantities (N, 9, 14) of :math:`A_{j_2}^{-1} A_{j_1}^{-1} A_{j_6}^{-1}` with
    joint :math:`j_1` at ``samples[0, a]`` and :math:`j_2` at ``samples[1, b]`` (row
    3a + b), :math:`j_6` at 0; ``links`` (4, N, 6) the loop links. None without numba."""
    compiled = running()
    if compiled is None:
        return None
    out = np.empty((links.shape[1], 9, 14))
    compiled[2](np.ascontiguousarray(links), prismatic.astype(np.bool_),
                np.array(order, dtype=np.int64), np.ascontiguousarray(samples), out)
    return out


def _right_side(links: FloatArray, prismatic: Any, order: Any, samples: FloatArray,
                out: FloatArray) -> None:  # pragma: no cover - numba
    """:func:`right_side`, pose after pose."""
    j1, j2, j6 = order[0], order[1], order[5]
    for n in range(links.shape[1]):
        last = inverse(dh_transform(links[0, n, j6], links[1, n, j6], links[2, n, j6],
                                    links[3, n, j6]))
        for a in range(3):
            slide = samples[0, a] if prismatic[j1] else 0.0
            turn = 0.0 if prismatic[j1] else samples[0, a]
            first = transform_product(
                inverse(dh_transform(links[0, n, j1], links[1, n, j1], links[2, n, j1] + slide,
                                     links[3, n, j1] + turn)),
                last)
            for b in range(3):
                slide = samples[1, b] if prismatic[j2] else 0.0
                turn = 0.0 if prismatic[j2] else samples[1, b]
                second = inverse(dh_transform(links[0, n, j2], links[1, n, j2],
                                              links[2, n, j2] + slide, links[3, n, j2] + turn))
                _fourteen(transform_product(second, first), out[n, 3 * a + b])


def left_side(links: FloatArray, prismatic: BoolArray, joints: tuple[int, int, int],
              samples: FloatArray) -> FloatArray | None:
    r"""The 14 quantities (N, 27, 14) of :math:`A_{j_3} A_{j_4} A_{j_5}` with the three
    joints at ``samples[0, a]``, ``samples[1, b]``, ``samples[2, c]`` (row 9a + 3b + c);
    ``links`` (4, N, 6) the loop links. None without numba."""
    compiled = running()
    if compiled is None:
        return None
    out = np.empty((links.shape[1], 27, 14))
    compiled[8](np.ascontiguousarray(links), prismatic.astype(np.bool_),
                np.array(joints, dtype=np.int64), np.ascontiguousarray(samples, dtype=float),
                out)
    return out


def _left_side(links: FloatArray, prismatic: Any, joints: Any, samples: FloatArray,
               out: FloatArray) -> None:  # pragma: no cover - numba
    """:func:`left_side`, pose after pose."""
    j3, j4, j5 = joints[0], joints[1], joints[2]
    for n in range(links.shape[1]):
        for a in range(3):
            slide = samples[0, a] if prismatic[j3] else 0.0
            turn = 0.0 if prismatic[j3] else samples[0, a]
            first = dh_transform(links[0, n, j3], links[1, n, j3], links[2, n, j3] + slide,
                                 links[3, n, j3] + turn)
            for b in range(3):
                slide = samples[1, b] if prismatic[j4] else 0.0
                turn = 0.0 if prismatic[j4] else samples[1, b]
                second = transform_product(first, dh_transform(
                    links[0, n, j4], links[1, n, j4], links[2, n, j4] + slide,
                    links[3, n, j4] + turn))
                for c in range(3):
                    slide = samples[2, c] if prismatic[j5] else 0.0
                    turn = 0.0 if prismatic[j5] else samples[2, c]
                    _fourteen(transform_product(second, dh_transform(
                        links[0, n, j5], links[1, n, j5], links[2, n, j5] + slide,
                        links[3, n, j5] + turn)), out[n, 9 * a + 3 * b + c])


def loop_links(K: FloatArray, a: FloatArray, alpha: FloatArray, d: FloatArray,
               theta: FloatArray) -> tuple[FloatArray, ...] | None:
    """The loop links (a, α, d, θ), each (N, 6), of ``K = X_6 H^{-1}`` (N, 4, 4) for a
    chain whose constants are ``a, alpha, d, theta`` (6,); None without numba."""
    compiled = running()
    if compiled is None:
        return None
    N = K.shape[0]
    out = np.empty((4, N, 6))
    out[0], out[1], out[2], out[3] = a, alpha, d, theta
    compiled[1](np.ascontiguousarray(K), out)
    return out[0], out[1], out[2], out[3]


def _close_loops(K: FloatArray, out: FloatArray) -> None:  # pragma: no cover - numba
    """:func:`~dhkin.ik.general6r.reference.loop_of_closing`, pose after pose: the common
    normal of axis 6 (z of K's left frame) and axis 1 (z of its right frame) changes
    link 6 (its a, α, d, θ) and link 1 (its d, θ) of ``out`` (4, N, 6) in place."""
    for n in range(K.shape[0]):
        xr0, xr1, xr2 = K[n, 0, 0], K[n, 1, 0], K[n, 2, 0]
        z0, z1, z2 = K[n, 0, 2], K[n, 1, 2], K[n, 2, 2]
        o0, o1, o2 = K[n, 0, 3], K[n, 1, 3], K[n, 2, 3]
        size = math.sqrt(z0 * z0 + z1 * z1)  # |e3 × z|: sine of the twist
        parallel = size < 1e-12
        # x along the common normal e3 × z, or (parallel axes) towards axis 1, or e1
        if not parallel:
            x0, x1, x2 = -z1 / size, z0 / size, 0.0
        else:
            radial = math.sqrt(o0 * o0 + o1 * o1)
            if radial > 1e-12:
                x0, x1, x2 = o0 / radial, o1 / radial, 0.0
            else:
                x0, x1, x2 = 1.0, 0.0, 0.0
        oz = o0 * z0 + o1 * z1 + o2 * z2
        # feet of the common normal: (0, 0, δ) on axis 6 and o + u z on axis 1
        delta = 0.0 if parallel else (o2 - z2 * oz) / (size * size)
        u = delta * z2 - oz
        c0, c1, c2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0  # z × x
        out[0, n, 5] = o0 * x0 + o1 * x1 + o2 * x2
        out[1, n, 5] = math.atan2(size, z2)
        out[2, n, 5] += delta
        out[3, n, 5] += math.atan2(x1, x0)
        out[2, n, 0] -= u
        out[3, n, 0] += math.atan2(xr0 * c0 + xr1 * c1 + xr2 * c2, xr0 * x0 + xr1 * x1 + xr2 * x2)


def regular_roots(
    M: FloatArray, value: FloatArray, hidden_prismatic: bool, probe: FloatArray,
    grid: tuple[int, int], dialytic: tuple[bool, bool], dialytic_shift: tuple[float, float],
    links: FloatArray, prismatic: BoolArray, order: tuple[int, ...], b0: FloatArray,
    pinv: FloatArray, plane_tol: float, double_null_tol: float,
) -> tuple[FloatArray, BoolArray] | None:
    """Joint values (K, 6) and the plane mask (K,) of K roots, or None (no numba, or a
    matrix exactly singular at some root: the NumPy path decides).

    ``M`` (K, 3, S, S) is the matrix polynomial of each root's pose, ``value`` (K,)
    the root, ``links`` (K, 4, 6) that pose's loop links (a, α, d, θ), ``b0`` (K, 14)
    and ``pinv`` (K, 8, 14) its eliminated right side.
    """
    compiled = running()
    if compiled is None:
        return None
    K = value.shape[0]
    joints = np.empty((K, 6))
    planar = np.zeros(K, dtype=np.bool_)
    ok = compiled[0](np.ascontiguousarray(M), value, hidden_prismatic, probe, grid[0], grid[1],
                dialytic[0], dialytic[1], dialytic_shift[0], dialytic_shift[1],
                np.ascontiguousarray(links), prismatic.astype(np.bool_),
                np.array(order, dtype=np.int64), np.ascontiguousarray(b0),
                np.ascontiguousarray(pinv), plane_tol, double_null_tol, joints, planar)
    return (joints, planar) if ok else None


def _fourteen(T: Any, out: FloatArray) -> None:  # pragma: no cover - numba
    """Raghavan and Roth's 14 quantities of l = T's z column and p = its origin."""
    l1, l2, l3 = T[2], T[6], T[10]
    p1, p2, p3 = T[3], T[7], T[11]
    pp = p1 * p1 + p2 * p2 + p3 * p3
    pl = p1 * l1 + p2 * l2 + p3 * l3
    out[0], out[1], out[2], out[3], out[4], out[5] = p1, p2, p3, l1, l2, l3
    out[6], out[7] = pp, pl
    out[8], out[9], out[10] = p2 * l3 - p3 * l2, p3 * l1 - p1 * l3, p1 * l2 - p2 * l1
    out[11], out[12], out[13] = pp * l1 - 2.0 * pl * p1, pp * l2 - 2.0 * pl * p2, \
        pp * l3 - 2.0 * pl * p3


def _null_vectors(
    matrix: FloatArray, probe: FloatArray, z: FloatArray
) -> bool:  # pragma: no cover - numba
    """z (S, 2) = matrix⁻¹ probe by LU with partial pivoting, columns normalised; False
    if a value is not finite. A pivot exactly zero (a matrix exactly singular in floating
    point, at a root) is replaced by ε times the largest entry, as LAPACK's inverse
    iteration (dlaein) does: the solution is then a null vector."""
    S = matrix.shape[0]
    largest = 0.0
    for i in range(S):
        z[i, 0], z[i, 1] = probe[i, 0], probe[i, 1]
        for j in range(S):
            largest = max(largest, abs(matrix[i, j]))
    for c in range(S):
        pivot, best = c, abs(matrix[c, c])
        for r in range(c + 1, S):
            if abs(matrix[r, c]) > best:
                pivot, best = r, abs(matrix[r, c])
        if best == 0.0 and largest > 0.0:
            matrix[c, c] = 2.220446049250313e-16 * largest
        elif not best > 0.0:
            return False
        if pivot != c:
            for k in range(S):
                matrix[c, k], matrix[pivot, k] = matrix[pivot, k], matrix[c, k]
            z[c, 0], z[pivot, 0] = z[pivot, 0], z[c, 0]
            z[c, 1], z[pivot, 1] = z[pivot, 1], z[c, 1]
        for r in range(c + 1, S):
            factor = matrix[r, c] / matrix[c, c]
            matrix[r, c] = factor
            for k in range(c + 1, S):
                matrix[r, k] -= factor * matrix[c, k]
            z[r, 0] -= factor * z[c, 0]
            z[r, 1] -= factor * z[c, 1]
    for r in range(S - 1, -1, -1):
        for k in range(r + 1, S):
            z[r, 0] -= matrix[r, k] * z[k, 0]
            z[r, 1] -= matrix[r, k] * z[k, 1]
        z[r, 0] /= matrix[r, r]
        z[r, 1] /= matrix[r, r]
    for column in range(2):
        norm = 0.0
        for i in range(S):
            norm += z[i, column] * z[i, column]
        norm = math.sqrt(norm)
        if not (norm > 0.0 and norm < math.inf):
            return False
        for i in range(S):
            z[i, column] /= norm
    return True


def _back_substitute(
    links: FloatArray, prismatic: Any, order: Any, hidden: float, x4: float, x5: float,
    b0: FloatArray, pinv: FloatArray, weights: FloatArray, joints: FloatArray,
) -> None:  # pragma: no cover - numba
    """All six joints of one root from the hidden and the two dialytic values, as
    :func:`~dhkin.ik.general6r.reference._back_substitute`."""
    j1, j2, j3, j4, j5, j6 = order[0], order[1], order[2], order[3], order[4], order[5]
    values = (hidden, x4, x5)
    joint = (j3, j4, j5)
    left = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    for k in range(3):
        j = joint[k]
        slide = values[k] if prismatic[j] else 0.0
        turn = 0.0 if prismatic[j] else values[k]
        left = transform_product(left, dh_transform(links[0, j], links[1, j],
                                                    links[2, j] + slide, links[3, j] + turn))
    _fourteen(left, weights)
    for e in range(14):
        weights[e] -= b0[e]
    monomials = np.zeros(8)
    for m in range(8):
        total = 0.0
        for e in range(14):
            total += pinv[m, e] * weights[e]
        monomials[m] = total
    # monomial (a, b) of (j1, j2) sits at a*3 + b - 1
    v1 = monomials[2] if prismatic[j1] else math.atan2(monomials[5], monomials[2])
    v2 = monomials[0] if prismatic[j2] else math.atan2(monomials[1], monomials[0])
    head = left
    for j, v in ((j2, v2), (j1, v1)):
        slide = v if prismatic[j] else 0.0
        turn = 0.0 if prismatic[j] else v
        head = transform_product(dh_transform(links[0, j], links[1, j], links[2, j] + slide,
                                              links[3, j] + turn), head)
    # A_j6 = head^{-1}: its rotation R_z(θ) R_x(α) has first column (cos θ, sin θ, 0)
    joints[j1], joints[j2], joints[j3], joints[j4], joints[j5] = v1, v2, hidden, x4, x5
    joints[j6] = math.atan2(head[1], head[0]) - links[3, j6]


def _solve_roots(
    M: FloatArray, value: FloatArray, hidden_prismatic: bool, probe: FloatArray, g4: int,
    g5: int, p4: bool, p5: bool, shift4: float, shift5: float, links: FloatArray,
    prismatic: Any, order: Any, b0: FloatArray, pinv: FloatArray, plane_tol: float,
    double_null_tol: float, joints: FloatArray, planar: BoolArray,
) -> bool:  # pragma: no cover - numba
    """:func:`regular_roots`, root after root; False if some matrix is exactly singular."""
    K, S = value.shape[0], M.shape[2]
    matrix = np.empty((S, S))
    z = np.empty((S, 2))
    w = np.empty(S)
    weights = np.empty(14)
    for k in range(K):
        ok, planar[k] = _root_joints(M[k], value[k], hidden_prismatic, probe, g4, g5, p4, p5,
                                     shift4, shift5, links[k], prismatic, order, b0[k], pinv[k],
                                     plane_tol, double_null_tol, matrix, z, w, weights,
                                     joints[k])
        if not ok:
            return False
    return True


def _root_joints(
    M: FloatArray, value: float, hidden_prismatic: bool, probe: FloatArray, g4: int,
    g5: int, p4: bool, p5: bool, shift4: float, shift5: float, links: FloatArray,
    prismatic: Any, order: Any, b0: FloatArray, pinv: FloatArray, plane_tol: float,
    double_null_tol: float, matrix: FloatArray, z: FloatArray, w: FloatArray,
    weights: FloatArray, joints: FloatArray,
) -> tuple[bool, bool]:  # pragma: no cover - numba
    """The six joints of one root (M (3, S, S) its pose's matrix polynomial, ``links``
    (4, 6) its loop links) and whether the null space there is a plane; (False, False)
    if the matrix is exactly singular (work arrays ``matrix``, ``z``, ``w``, ``weights``)."""
    S = M.shape[1]
    if hidden_prismatic:
        h, t = 1.0, value
    else:
        h, t = math.cos(value / 2.0), math.sin(value / 2.0)
    scale = 0.0
    for i in range(S):
        for j in range(S):
            entry = h * h * M[0, i, j] + h * t * M[1, i, j] + t * t * M[2, i, j]
            matrix[i, j] = entry
            scale += entry * entry
    scale = math.sqrt(scale)
    if not _null_vectors(matrix, probe, z):
        return False, False
    # a second null direction: the part of z2 orthogonal to z1, if M nearly kills it
    overlap = 0.0
    for i in range(S):
        overlap += z[i, 0] * z[i, 1]
    w_size = 0.0
    for i in range(S):
        w[i] = z[i, 1] - overlap * z[i, 0]
        w_size += w[i] * w[i]
    w_size = math.sqrt(w_size)
    residual = 0.0
    for i in range(S):  # the matrix again (the LU overwrote it)
        total = 0.0
        for j in range(S):
            total += (h * h * M[0, i, j] + h * t * M[1, i, j] + t * t * M[2, i, j]) * w[j]
        residual += total * total
    residual = math.sqrt(residual)
    planar = w_size > plane_tol and residual <= double_null_tol * scale * w_size
    # the dialytic values from the ratios of neighbouring monomials x4^a x5^b (a*g5 + b)
    low4 = high4 = low5 = high5 = 0.0
    for a in range(g4):
        for b in range(g5):
            v = z[a * g5 + b, 0]
            if a + 1 < g4:
                low4 += v * v
                high4 += v * z[(a + 1) * g5 + b, 0]
            if b + 1 < g5:
                low5 += v * v
                high5 += v * z[a * g5 + b + 1, 0]
    x4 = high4 / max(low4, 1e-300)
    x5 = high5 / max(low5, 1e-300)
    x4 = x4 if p4 else 2.0 * math.atan(x4) + shift4
    x5 = x5 if p5 else 2.0 * math.atan(x5) + shift5
    _back_substitute(links, prismatic, order, value, x4, x5, b0, pinv, weights, joints)
    return True, planar


Regular = tuple[FloatArray, BoolArray, FloatArray, FloatArray, FloatArray, BoolArray,
                tuple[bool, Any] | None]


def solve_regular(T: FloatArray, closing: FloatArray, chain: Any, order: tuple[int, ...],
                  samples: FloatArray, left: FloatArray, Q_right: FloatArray,
                  weight: FloatArray, angles: FloatArray, tolerances: FloatArray,
                  probe: FloatArray, polish: Any, steps: int, stall_steps: int,
                  revolute: BoolArray, qlim: FloatArray, tol: float, near: FloatArray | None,
                  limits: bool, singular_tol: float) -> Regular | None:
    """Every stage of one elimination, ``order`` (two revolute dialytic joints, a regular
    pencil), and the polish, for the poses ``T`` (N, 4, 4) in one compiled call; None
    without numba.

    ``closing`` is ``X_6 @ tool`` and ``chain`` the standard chain (its ``base``), so that
    the loop closes with ``K = closing T^{-1} base``; ``left`` (1 or N, 14, 27),
    ``samples``, ``Q_right`` and ``weight`` are those of
    :func:`~dhkin.ik.general6r.pencil.pencil`; ``tolerances`` (13,) in the order of
    :func:`_solve_regular`; ``polish`` the robot's constants
    (:func:`dhkin.ik.polish.polish_constants`).

    Returns, per pose and candidate (N, 24): the polished q (N, 24, 6), valid (pose error
    below the acceptance), the error, σ_min/σ_max of the Jacobian; per pose the condition
    of the elimination and whether the pose must go the NumPy way (ill-conditioned, a root
    shared by several solutions, an exactly singular matrix at a root); and where no pose
    does, what :func:`finish` returns for the candidates (``revolute`` ... ``singular_tol``
    its arguments), else None.
    """
    compiled = running()
    if compiled is None:
        return None
    N, C = T.shape[0], 24
    q, error = np.empty((N, C, 6)), np.empty((N, C))
    smallest, valid = np.empty((N, C)), np.empty((N, C), dtype=np.bool_)
    cond, fallback = np.empty(N), np.empty(N, dtype=np.bool_)
    reference = np.zeros((1, 6)) if near is None else np.ascontiguousarray(near, dtype=float)
    entry = compiled[6] if N > SERIAL and _threads() > SHARED_THREADS else compiled[9]
    handed_back, (done, rows, tidied, *ranked) = entry(
        T, closing, chain.base, chain.a, chain.alpha, chain.d, chain.theta, chain.prismatic,
        np.array(order, dtype=np.int64), samples, left, Q_right, weight,
        bool(chain.prismatic[order[2]]), angles, tolerances, probe, polish.links, polish.kinds,
        polish.modified, polish.base, polish.tool, steps, stall_steps, q, error, smallest,
        valid, cond, fallback, revolute, qlim, tol, reference, near is not None, limits,
        singular_tol)
    finished = None if handed_back else ((True, tuple(ranked)) if done else
                                         (False, (rows, tidied)))
    return q, valid, error, smallest, cond, fallback, finished


def _solve_regular(
    T: FloatArray, closing: FloatArray, base: FloatArray, a: FloatArray, alpha: FloatArray,
    d: FloatArray, theta: FloatArray, prismatic: Any, order: Any, samples: FloatArray,
    left: FloatArray, Q_right: FloatArray, weight: FloatArray, hidden_prismatic: bool,
    angles: FloatArray, tolerances: FloatArray, probe: FloatArray, links: FloatArray,
    kinds: Any, modified: bool, robot_base: FloatArray, tool: FloatArray, steps: int,
    stall_steps: int, q: FloatArray, error: FloatArray, smallest: FloatArray,
    valid: BoolArray, cond: FloatArray, fallback: BoolArray, revolute: Any, qlim: FloatArray,
    tol: float, reference: FloatArray, has_near: bool, limits: bool, singular_tol: float,
) -> Any:  # pragma: no cover - numba
    """:func:`solve_regular`: the poses in chunks of :data:`CHUNK` spread over the threads
    (:func:`_regular_range` each), then :func:`_finish` of them all (:func:`_conclude`)."""
    N = T.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    for k in prange(chunks):
        _regular_range(T, closing, base, a, alpha, d, theta, prismatic, order, samples, left,
                       Q_right, weight, hidden_prismatic, angles, tolerances, probe, links, kinds,
                       modified, robot_base, tool, steps, stall_steps, q, error, smallest, valid,
                       cond, fallback, k * CHUNK, min(N, (k + 1) * CHUNK))
    return _conclude(q, error, smallest, valid, fallback, revolute, qlim, tol, reference,
                     has_near, limits, singular_tol)


def _solve_serial(
    T: FloatArray, closing: FloatArray, base: FloatArray, a: FloatArray, alpha: FloatArray,
    d: FloatArray, theta: FloatArray, prismatic: Any, order: Any, samples: FloatArray,
    left: FloatArray, Q_right: FloatArray, weight: FloatArray, hidden_prismatic: bool,
    angles: FloatArray, tolerances: FloatArray, probe: FloatArray, links: FloatArray,
    kinds: Any, modified: bool, robot_base: FloatArray, tool: FloatArray, steps: int,
    stall_steps: int, q: FloatArray, error: FloatArray, smallest: FloatArray,
    valid: BoolArray, cond: FloatArray, fallback: BoolArray, revolute: Any, qlim: FloatArray,
    tol: float, reference: FloatArray, has_near: bool, limits: bool, singular_tol: float,
) -> Any:  # pragma: no cover - numba
    """:func:`_solve_regular` on the calling thread alone, for batches of at most
    :data:`SERIAL` poses and wherever numba has at most :data:`SHARED_THREADS` threads:
    numba's threads, woken for a chunk or two, cost more than they share (they spin for
    milliseconds after the loop, in CPU time)."""
    _regular_range(T, closing, base, a, alpha, d, theta, prismatic, order, samples, left,
                   Q_right, weight, hidden_prismatic, angles, tolerances, probe, links, kinds,
                   modified, robot_base, tool, steps, stall_steps, q, error, smallest, valid,
                   cond, fallback, 0, T.shape[0])
    return _conclude(q, error, smallest, valid, fallback, revolute, qlim, tol, reference,
                     has_near, limits, singular_tol)


def _conclude(q: FloatArray, error: FloatArray, smallest: FloatArray, valid: BoolArray,
              fallback: BoolArray, revolute: Any, qlim: FloatArray, tol: float,
              reference: FloatArray, has_near: bool, limits: bool,
              singular_tol: float) -> Any:  # pragma: no cover - numba
    """Whether some pose goes back to NumPy and, where none does, :func:`_finish` of the
    candidates (else of none: the caller finishes, after the NumPy forms)."""
    N = q.shape[0]
    handed_back = False
    for n in range(N):
        handed_back = handed_back or fallback[n]
    if handed_back:  # the caller finishes, after the NumPy forms
        return True, _finish(q[:0], error[:0], smallest[:0], valid[:0], fallback[:0],
                             revolute, qlim, tol, reference, has_near, limits, singular_tol)
    return False, _finish(q, error, smallest, valid, fallback, revolute, qlim, tol, reference,
                          has_near, limits, singular_tol)


CHUNK = 4
"""Poses per task of :func:`_solve_regular`'s parallel loop (a pose takes ~0.2 ms)."""
SERIAL = 8
"""Batches of at most this many poses take :func:`_solve_serial` (no threads)."""
SHARED_THREADS = 2
"""With at most this many numba threads every batch takes :func:`_solve_serial`: on a
2-vCPU machine the second thread saved ~10 % of the wall time of a batch of 500 when the
machine was idle, and cost ~7 % of CPU time (its spinning after the loop) always."""


def _threads() -> int:
    """numba's thread count now (``NUMBA_NUM_THREADS``, ``numba.set_num_threads``)."""
    numba = _kernels.numba_module()
    return 1 if numba is None else int(numba.get_num_threads())
prange = range  # numba.prange once compiled


def _regular_range(
    T: FloatArray, closing: FloatArray, base: FloatArray, a: FloatArray, alpha: FloatArray,
    d: FloatArray, theta: FloatArray, prismatic: Any, order: Any, samples: FloatArray,
    left: FloatArray, Q_right: FloatArray, weight: FloatArray, hidden_prismatic: bool,
    angles: FloatArray, tolerances: FloatArray, probe: FloatArray, links: FloatArray,
    kinds: Any, modified: bool, robot_base: FloatArray, tool: FloatArray, steps: int,
    stall_steps: int, q: FloatArray, error: FloatArray, smallest: FloatArray,
    valid: BoolArray, cond: FloatArray, fallback: BoolArray, first: int, last: int,
) -> None:  # pragma: no cover - numba
    """The poses ``first:last`` of :func:`_solve_regular`, pose after pose: the stages of
    :func:`loop_links`, :func:`right_side`, :func:`~dhkin.ik.general6r.pencil.pencil`,
    :func:`regular_roots` and the Newton polish of :func:`dhkin.ik.polish.newton_polish`
    with σ_min/σ_max of each accepted solution's Jacobian, without leaving compiled code;
    its own scratch arrays, so that ranges run on threads side by side."""
    (good_condition, imaginary_tol, rank_tol, residual_tol, shift4, shift5, plane_tol,
     double_null_tol, condition_limit, converged, stall_ratio, damping, accept) = (
        tolerances[0], tolerances[1], tolerances[2], tolerances[3], tolerances[4],
        tolerances[5], tolerances[6], tolerances[7], tolerances[8], tolerances[9],
        tolerances[10], tolerances[11], tolerances[12])
    C, S = q.shape[1], 12
    shared = left.shape[0] == 1
    K = np.zeros((1, 4, 4))
    loop = np.empty((4, 1, 6))
    pose_links = np.empty((4, 6))
    f_right = np.empty((1, 9, 14))
    M = np.empty((1, 3, S, S))
    b0, pinv = np.empty((1, 14)), np.empty((1, 8, 14))
    right_cond, lead_cond = np.empty(1), np.empty(1)
    value, real = np.empty((1, 2 * S)), np.empty((1, 2 * S), dtype=np.bool_)
    matrix, z, w, weights = np.empty((S, S)), np.empty((S, 2)), np.empty(S), np.empty(14)
    x, targets = np.empty((C, 6)), np.empty((C, 4, 4))
    polished, jacobians, sigma = np.empty(C), np.empty((C, 6, 6)), np.empty(6)
    columns, unused = np.empty((6, 6)), np.empty((6, 6))
    close = (closing[0, 0], closing[0, 1], closing[0, 2], closing[0, 3],
             closing[1, 0], closing[1, 1], closing[1, 2], closing[1, 3],
             closing[2, 0], closing[2, 1], closing[2, 2], closing[2, 3])
    start = (base[0, 0], base[0, 1], base[0, 2], base[0, 3],
             base[1, 0], base[1, 1], base[1, 2], base[1, 3],
             base[2, 0], base[2, 1], base[2, 2], base[2, 3])
    K[0, 3, 3] = 1.0
    for n in range(first, last):
        for c in range(C):
            valid[n, c], error[n, c], smallest[n, c] = False, np.inf, 1.0
            for j in range(6):
                q[n, c, j] = np.nan
        # K = X_6 tool T^{-1} base, the loop's closing (loop_of_closing)
        H = (T[n, 0, 0], T[n, 0, 1], T[n, 0, 2], T[n, 0, 3],
             T[n, 1, 0], T[n, 1, 1], T[n, 1, 2], T[n, 1, 3],
             T[n, 2, 0], T[n, 2, 1], T[n, 2, 2], T[n, 2, 3])
        product = transform_product(transform_product(close, inverse(H)), start)
        for r in range(3):
            for c in range(4):
                K[0, r, c] = product[4 * r + c]
        for j in range(6):
            loop[0, 0, j], loop[1, 0, j], loop[2, 0, j], loop[3, 0, j] = (a[j], alpha[j],
                                                                          d[j], theta[j])
        _close_loops(K, loop)
        for f in range(4):
            for j in range(6):
                pose_links[f, j] = loop[f, 0, j]
        _right_side(loop, prismatic, order, samples, f_right)
        _pencil_stage(left[0:1] if shared else left[n:n + 1], f_right, Q_right, weight,
                      hidden_prismatic, angles, good_condition, imaginary_tol, rank_tol,
                      residual_tol, True, M, b0, pinv, right_cond, lead_cond, value, real)
        cond[n] = max(lead_cond[0], right_cond[0])
        fallback[n] = not cond[n] <= condition_limit  # the next elimination decides
        if fallback[n]:
            continue
        count = 0
        for r in range(2 * S):
            if not real[0, r]:
                break
            ok, planar = _root_joints(M[0], value[0, r], hidden_prismatic, probe, 4, 3, False,
                                      False, shift4, shift5, pose_links, prismatic, order,
                                      b0[0], pinv[0], plane_tol, double_null_tol, matrix, z, w,
                                      weights, x[count])
            if not ok or planar:  # an exactly singular matrix or a shared root: NumPy's path
                fallback[n] = True
                break
            finite = True
            for j in range(6):
                finite = finite and math.isfinite(x[count, j])
            count += 1 if finite else 0
        if fallback[n] or count == 0:
            continue
        for k in range(count):
            for r in range(4):
                for c in range(4):
                    targets[k, r, c] = T[n, r, c]
        _polish_stage(targets[:count], x[:count], links, kinds, modified, robot_base, tool,
                      steps, converged, stall_steps, stall_ratio, damping, polished[:count],
                      jacobians[:count])
        for k in range(count):
            for j in range(6):
                q[n, k, j] = x[k, j]
            error[n, k] = polished[k]
            valid[n, k] = polished[k] < accept
            if valid[n, k]:
                for r in range(6):  # the Jacobian's columns, as rows
                    for j in range(6):
                        columns[j, r] = jacobians[k, r, j]
                _jacobi(columns, unused, False, sigma)
                low, high = sigma[0], sigma[0]
                for j in range(1, 6):
                    low, high = min(low, sigma[j]), max(high, sigma[j])
                smallest[n, k] = low / max(high, 1e-300)


def _finish(q: FloatArray, error: FloatArray, smallest: FloatArray, valid: BoolArray,
            degenerate: BoolArray, revolute: Any, qlim: FloatArray, tol: float,
            reference: FloatArray, has_near: bool, limits: bool,
            singular_tol: float) -> Any:  # pragma: no cover - numba
    """:func:`finish`: :func:`_tidy`, then (where no pose has two singular solutions, which
    :func:`dhkin.ik.general6r._merge_continua` decides) the turns nearest ``reference``,
    :func:`_rank` and each pose's singular flag and case of
    :data:`dhkin.ik.general6r.REASONS`."""
    N, C = valid.shape
    width = 1
    for n in range(N):
        count = 0
        for c in range(C):
            count += 1 if valid[n, c] else 0
        width = max(width, count)
    limited = False
    for j in range(6):
        limited = limited or math.isfinite(qlim[0, j]) or math.isfinite(qlim[1, j])
    rows = np.empty((N, width, 8))
    tidied = np.empty((N, width), dtype=np.bool_)
    _tidy(q, error, smallest, valid, revolute, qlim, limited, tol, rows, tidied)
    out_q, out_error = np.empty((N, width, 6)), np.empty((N, width))
    out_smallest, within = np.empty((N, width)), np.empty((N, width), dtype=np.bool_)
    kept, found = np.empty((N, width), dtype=np.bool_), np.empty(N, dtype=np.int64)
    singular, case = np.empty(N, dtype=np.bool_), np.empty(N, dtype=np.int64)
    for n in range(N):
        count = 0
        for i in range(width):
            count += 1 if tidied[n, i] and rows[n, i, 7] < singular_tol else 0
        if count >= 2:  # a continuum, perhaps: NumPy's _merge_continua decides
            return False, rows, tidied, out_q, out_error, out_smallest, within, kept, found, \
                singular, case
    if has_near:
        for n in range(N):
            r = n if reference.shape[0] > 1 else 0
            for i in range(width):
                for j in range(6):
                    if revolute[j]:
                        rows[n, i, j] = nearest_turn(rows[n, i, j], reference[r, j],
                                                     qlim[0, j], qlim[1, j])
    _rank(rows, tidied, qlim, reference, has_near, limits, out_q, out_error, out_smallest,
          within, kept, found)
    trimmed = 1
    for n in range(N):
        singular[n] = degenerate[n]
        count = 0
        for i in range(width):
            count += 1 if kept[n, i] else 0
            singular[n] = singular[n] or (kept[n, i] and out_smallest[n, i] < singular_tol)
        trimmed = max(trimmed, count)
        if found[n] == 0:
            case[n] = 1
        elif count == 0:
            case[n] = 2
        elif degenerate[n]:
            case[n] = 3
        else:
            case[n] = 4 if singular[n] else 0
    if trimmed < width:  # the valid rows come first: trim to the widest pose
        out_q, out_error = out_q[:, :trimmed].copy(), out_error[:, :trimmed].copy()
        out_smallest, within = out_smallest[:, :trimmed].copy(), within[:, :trimmed].copy()
        kept = kept[:, :trimmed].copy()
    return True, rows, tidied, out_q, out_error, out_smallest, within, kept, found, singular, \
        case


Finished = tuple[FloatArray, FloatArray, FloatArray, BoolArray, BoolArray,
                 npt.NDArray[np.int64], BoolArray, npt.NDArray[np.int64]]


def finish(q: FloatArray, error: FloatArray, smallest: FloatArray, valid: BoolArray,
           degenerate: BoolArray, revolute: BoolArray, qlim: FloatArray, tol: float,
           near: FloatArray | None, limits: bool, singular_tol: float) -> tuple[
               bool, Any] | None:
    """The sorting-out of the polished candidates (N, C) in one compiled call: :func:`tidy`,
    the turns nearest ``near``, :func:`rank`, the singular flags and reason cases; None
    without numba. Returns ``(True, (q, error, σ ratio, within, valid, found, singular,
    case))`` trimmed to the widest pose, or ``(False, (rows, valid))`` of :func:`tidy`
    where some pose has two singular solutions (the caller merges continua, then ranks)."""
    compiled = running()
    if compiled is None:
        return None
    reference = np.zeros((1, 6)) if near is None else np.ascontiguousarray(near, dtype=float)
    done, rows, tidied, *ranked = compiled[7](
        np.ascontiguousarray(q), np.ascontiguousarray(error), np.ascontiguousarray(smallest),
        np.ascontiguousarray(valid), np.ascontiguousarray(degenerate, dtype=np.bool_),
        np.ascontiguousarray(revolute, dtype=np.bool_), np.ascontiguousarray(qlim), tol,
        reference, near is not None, limits, singular_tol)
    if not done:
        return False, (rows, tidied)
    return True, tuple(ranked)
