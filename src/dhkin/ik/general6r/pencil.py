r"""The elimination and the eigenproblem of the general 6R, compiled (numba, optional).

Per pose, in one compiled loop: the right side's SVD, the 12×12 matrix polynomial, the
best conditioned Möbius rotation, the companion matrix with its spurious eigenvalues
tan(θ/2) = ±i deflated, and LAPACK's dgeev on the rest, called through numba's own
entry points (which numba caches, unlike scipy's function pointers). The NumPy form is
:func:`dhkin.ik.general6r.reference._eliminate` with ``_hidden_roots``; the other
compiled stages are in :mod:`dhkin.ik.general6r.compiled`, which compiles this one with
them.
"""

from __future__ import annotations

import cmath
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._compiled import compile_functions

__all__ = ["SPURIOUS_RANK_TOL", "SPURIOUS_RESIDUAL_TOL", "Pencil", "jacobi_kernel", "kernel",
           "pencil", "singular_values_kernel"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_GEEV: Any = None
_GESDD: Any = None

SPURIOUS_RANK_TOL = 1e-11
"""Pivot (relative to the largest entry) below which the matrix polynomial at y = i counts as
singular: the spurious roots tan(θ/2) = ±i that the half-angle substitution brings in."""
SPURIOUS_RESIDUAL_TOL = 1e-10
"""Largest relative residual |P(i) v| / (|P(i)| |v|) of a null vector that is deflated."""


def _lapack() -> tuple[Any, Any]:
    """numba's own LAPACK entry points (dgeev, dgesdd; workspace handled), cacheable."""
    import numba
    from numba.np.linalg import _LAPACK

    return _LAPACK().numba_ez_rgeev(numba.float64), _LAPACK().numba_ez_gesdd(numba.float64)


Pencil = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, BoolArray]


def pencil(left: FloatArray, f_right: FloatArray, Q_right: FloatArray, weight: FloatArray,
           hidden_prismatic: bool, angles: FloatArray, good_condition: float,
           imaginary_tol: float, roots: bool = True) -> Pencil | None:
    """The elimination and the eigenproblem of
    :func:`~dhkin.ik.general6r.reference._eliminate` and ``_hidden_roots`` in one
    compiled loop over the poses, for two revolute dialytic joints (12×12) and a regular
    pencil; None without numba.

    ``left`` (1 or N, 14, 27) is the left side's tensor, ``f_right`` (N, 9, 14) the right
    side's samples (:func:`right_side`). Per pose: the right side's coefficients and the
    SVD of its 8 non-constant columns (left null space, pseudo-inverse, condition), the
    matrix polynomial M (3, 12, 12), the best conditioned Möbius rotation of
    ``angles``, the companion matrix, its spurious eigenvalues y = ±i deflated (the null
    space of the polynomial at y = i spans an invariant subspace, removed by an
    orthogonal similarity: 16×16 left of 24×24), then LAPACK's dgeev on the rest.

    Returns M (N, 3, 12, 12), b0 (N, 14), pinv (N, 8, 14), right_cond (N,), the
    leading condition (N,), the hidden roots (N, R) with their mask (N, R): real roots
    first, R the most real roots of any pose (at least 1). ``roots=False`` stops before
    the companion matrix (the set-up's ranking needs the conditions only): no roots.
    """
    from dhkin.ik.general6r.compiled import running

    compiled = running()
    if compiled is None or len(compiled) < 6:
        return None
    N = f_right.shape[0]
    M = np.empty((N, 3, 12, 12))
    b0, pinv = np.empty((N, 14)), np.empty((N, 8, 14))
    right_cond, cond = np.empty(N), np.empty(N)
    value, real = np.zeros((N, 24)), np.zeros((N, 24), dtype=np.bool_)
    compiled[5](np.ascontiguousarray(left), np.ascontiguousarray(f_right),
                np.ascontiguousarray(Q_right), np.ascontiguousarray(weight), hidden_prismatic,
                np.ascontiguousarray(angles, dtype=float), good_condition, imaginary_tol,
                SPURIOUS_RANK_TOL, SPURIOUS_RESIDUAL_TOL, roots, M, b0, pinv, right_cond, cond,
                value, real)
    width = max(int(real.sum(axis=1).max(initial=0)), 1)
    return M, b0, pinv, right_cond, cond, value[:, :width], real[:, :width]


def _singular_values(matrix: FloatArray, sigma: FloatArray) -> None:  # pragma: no cover
    """Singular values (descending) of a real matrix, by LAPACK's dgesdd (no vectors)."""
    m, n = matrix.shape
    a = np.asfortranarray(matrix)
    u, vt = np.empty(1), np.empty(1)
    _GESDD(ord("d"), ord("N"), m, n, a.ctypes, m, sigma.ctypes, u.ctypes, 1, vt.ctypes, 1)
    _keep_alive(a.size + u.size + vt.size)


def _jacobi(columns: FloatArray, vt: FloatArray, vectors: bool,
            sigma: FloatArray) -> None:  # pragma: no cover - numba
    """Singular values ``sigma`` (n,) of the m×n matrix whose columns are the rows of
    ``columns`` (n, m), by one-sided (Hestenes) Jacobi rotations, in place: the rows end
    as u_j σ_j, and with ``vectors`` the rows of ``vt`` (n, n) as v_j (A v_j = u_j σ_j).
    Unsorted; accurate to a few units of rounding relative to each σ_j."""
    n, m = columns.shape
    if vectors:
        for i in range(n):
            for j in range(n):
                vt[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(64):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = beta = gamma = 0.0
                for i in range(m):
                    x, y = columns[p, i], columns[q, i]
                    alpha += x * x
                    beta += y * y
                    gamma += x * y
                if not abs(gamma) > 1e-15 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                if abs(zeta) > 1e150:
                    t = 0.5 / zeta
                else:
                    t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(m):
                    x, y = columns[p, i], columns[q, i]
                    columns[p, i], columns[q, i] = c * x - s * y, s * x + c * y
                if vectors:
                    for i in range(n):
                        x, y = vt[p, i], vt[q, i]
                        vt[p, i], vt[q, i] = c * x - s * y, s * x + c * y
        if not rotated:
            break
    for j in range(n):
        total = 0.0
        for i in range(m):
            total += columns[j, i] * columns[j, i]
        sigma[j] = math.sqrt(total)


def jacobi_kernel() -> Any:
    """The compiled :func:`_jacobi`, for other compiled stages to call (after :func:`kernel`)."""
    return _jacobi


def _eigenvalues(matrix: FloatArray, wr: FloatArray, wi: FloatArray) -> int:  # pragma: no cover
    """Eigenvalues wr + i wi of a real square matrix by LAPACK's dgeev; LAPACK's info."""
    n = matrix.shape[0]
    a = np.asfortranarray(matrix)
    vl, vr = np.empty(1), np.empty(1)
    info = _GEEV(ord("d"), ord("N"), ord("N"), n, a.ctypes, n, wr.ctypes, wi.ctypes,
                 vl.ctypes, 1, vr.ctypes, 1)
    _keep_alive(a.size + vl.size + vr.size)
    return int(info)


def _balance(a: FloatArray, n: int) -> None:  # pragma: no cover - numba
    """Scale the rows and columns of ``a[:n, :n]`` by powers of 2 (a diagonal similarity,
    exact in floating point) until each row and its column have similar norms: the
    balancing of LAPACK's dgebal (its scaling; no permutations), Parlett and Reinsch's."""
    for _sweep in range(64):
        done = True
        for i in range(n):
            c = r = 0.0
            for j in range(n):
                if j != i:
                    c += abs(a[j, i])
                    r += abs(a[i, j])
            if not (c > 0.0 and r > 0.0 and c + r < math.inf):
                continue
            f, total = 1.0, c + r
            g = r / 2.0
            while c < g:
                f *= 2.0
                c *= 4.0
            g = r * 2.0
            while c > g:
                f /= 2.0
                c /= 4.0
            if (c + r) / f < 0.95 * total:
                done = False
                for j in range(n):
                    a[i, j] /= f
                for j in range(n):
                    a[j, i] *= f
        if done:
            return


def _hessenberg(a: FloatArray, n: int, v: FloatArray) -> None:  # pragma: no cover - numba
    """``a[:n, :n]`` to upper Hessenberg form in place by Householder similarities (as
    LAPACK's dgehrd; entries below the subdiagonal set to zero); ``v`` (n,) scratch."""
    for k in range(n - 2):
        norm = 0.0
        for i in range(k + 1, n):
            norm += a[i, k] * a[i, k]
        norm = math.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -norm if a[k + 1, k] >= 0.0 else norm
        size = 0.0
        for i in range(k + 1, n):
            v[i] = a[i, k]
        v[k + 1] -= alpha
        for i in range(k + 1, n):
            size += v[i] * v[i]
        if not size > 0.0:
            continue
        scale = 2.0 / size
        for j in range(k, n):  # a ← (I − scale v vᵀ) a, rows k+1 .. n−1
            dot = 0.0
            for i in range(k + 1, n):
                dot += v[i] * a[i, j]
            dot *= scale
            for i in range(k + 1, n):
                a[i, j] -= dot * v[i]
        for i in range(n):  # a ← a (I − scale v vᵀ), columns k+1 .. n−1
            dot = 0.0
            for j in range(k + 1, n):
                dot += a[i, j] * v[j]
            dot *= scale
            for j in range(k + 1, n):
                a[i, j] -= dot * v[j]
        a[k + 1, k] = alpha
        for i in range(k + 2, n):
            a[i, k] = 0.0


def _hessenberg_qr(a: FloatArray, n: int, wr: FloatArray,
                   wi: FloatArray) -> bool:  # pragma: no cover - numba
    """Eigenvalues wr + i wi of the upper Hessenberg ``a[:n, :n]`` (destroyed) by Francis'
    double-shift QR iteration without vectors (EISPACK's hqr, the algorithm of LAPACK's
    dlahqr for small matrices), complex pairs conjugate; False where an eigenvalue takes
    more than 60 iterations (the caller then asks LAPACK)."""
    norm = 0.0
    for i in range(n):
        for j in range(max(i - 1, 0), n):
            norm += abs(a[i, j])
    nn, t = n - 1, 0.0
    x = y = z = w = p = q = r = 0.0
    while nn >= 0:
        its = 0
        while True:
            low = nn  # the start of the active block: a negligible subdiagonal above it
            while low >= 1:
                s = abs(a[low - 1, low - 1]) + abs(a[low, low])
                if s == 0.0:
                    s = norm
                if abs(a[low, low - 1]) + s == s:
                    a[low, low - 1] = 0.0
                    break
                low -= 1
            x = a[nn, nn]
            if low == nn:  # one root
                wr[nn], wi[nn] = x + t, 0.0
                nn -= 1
                break
            y = a[nn - 1, nn - 1]
            w = a[nn, nn - 1] * a[nn - 1, nn]
            if low == nn - 1:  # a 2×2 block: two real roots or a complex pair
                p = 0.5 * (y - x)
                q = p * p + w
                z = math.sqrt(abs(q))
                x += t
                if q >= 0.0:
                    z = p + math.copysign(z, p)
                    wr[nn - 1] = wr[nn] = x + z
                    if z != 0.0:
                        wr[nn] = x - w / z
                    wi[nn - 1] = wi[nn] = 0.0
                else:
                    wr[nn - 1] = wr[nn] = x + p
                    wi[nn - 1], wi[nn] = z, -z
                nn -= 2
                break
            if its == 60 or not math.isfinite(x + y + w):
                return False
            if its == 10 or its == 20 or its == 40:  # exceptional shift
                t += x
                for i in range(nn + 1):
                    a[i, i] -= x
                s = abs(a[nn, nn - 1]) + abs(a[nn - 1, nn - 2])
                x = y = 0.75 * s
                w = -0.4375 * s * s
            its += 1
            m = nn - 2  # where two small subdiagonals let the double step start
            while True:
                z = a[m, m]
                r, s = x - z, y - z
                p = (r * s - w) / a[m + 1, m] + a[m, m + 1]
                q = a[m + 1, m + 1] - z - r - s
                r = a[m + 2, m + 1]
                s = abs(p) + abs(q) + abs(r)
                p, q, r = p / s, q / s, r / s
                if m == low:
                    break
                u = abs(a[m, m - 1]) * (abs(q) + abs(r))
                v = abs(p) * (abs(a[m - 1, m - 1]) + abs(z) + abs(a[m + 1, m + 1]))
                if u + v == v:
                    break
                m -= 1
            for i in range(m + 2, nn + 1):
                a[i, i - 2] = 0.0
                if i != m + 2:
                    a[i, i - 3] = 0.0
            for k in range(m, nn):  # the bulge chased down by 3×3 reflectors
                if k != m:
                    p, q = a[k, k - 1], a[k + 1, k - 1]
                    r = a[k + 2, k - 1] if k != nn - 1 else 0.0
                    x = abs(p) + abs(q) + abs(r)
                    if x != 0.0:
                        p, q, r = p / x, q / x, r / x
                s = math.copysign(math.sqrt(p * p + q * q + r * r), p)
                if s == 0.0:
                    continue
                if k == m:
                    if low != m:
                        a[k, k - 1] = -a[k, k - 1]
                else:
                    a[k, k - 1] = -s * x
                p += s
                x, y, z = p / s, q / s, r / s
                q, r = q / p, r / p
                for j in range(k, nn + 1):
                    p = a[k, j] + q * a[k + 1, j]
                    if k != nn - 1:
                        p += r * a[k + 2, j]
                        a[k + 2, j] -= p * z
                    a[k + 1, j] -= p * y
                    a[k, j] -= p * x
                for i in range(low, min(nn, k + 3) + 1):
                    p = x * a[i, k] + y * a[i, k + 1]
                    if k != nn - 1:
                        p += z * a[i, k + 2]
                        a[i, k + 2] -= p * r
                    a[i, k + 1] -= p * q
                    a[i, k] -= p
    return True


def _fast_eigenvalues(matrix: FloatArray, a: FloatArray, v: FloatArray, wr: FloatArray,
                      wi: FloatArray) -> int:  # pragma: no cover - numba
    """Eigenvalues wr + i wi of a small real square ``matrix`` (left unchanged) as
    LAPACK's dgeev without vectors: balancing (:func:`_balance`), Householder reduction
    to Hessenberg form (:func:`_hessenberg`), double-shift QR (:func:`_hessenberg_qr`),
    in compiled loops on the scratch ``a`` (at least n×n) and ``v`` (n,), without
    dgeev's workspace queries and allocations (~4× faster at 16×16). Where the QR
    iteration does not converge, LAPACK's dgeev (:func:`_eigenvalues`) decides; its info
    is returned (0: done)."""
    n = matrix.shape[0]
    finite = True
    for i in range(n):
        for j in range(n):
            a[i, j] = matrix[i, j]
            finite = finite and math.isfinite(matrix[i, j])
    if finite:
        _balance(a, n)
        _hessenberg(a, n, v)
        if _hessenberg_qr(a, n, wr, wi):
            return 0
    return _eigenvalues(matrix, wr, wi)


def _keep_alive(size: int) -> int:  # pragma: no cover - numba
    """Uses the arrays whose ``.ctypes`` pointers LAPACK took (``.ctypes`` keeps none alive)."""
    return size


def _spurious_null(constant: FloatArray, middle: FloatArray, lead: FloatArray,
                   work: Any, perm: Any, null: Any, rank_tol: float,
                   residual_tol: float) -> int:  # pragma: no cover - numba
    """Null vectors ``null[:, :k]`` of P(i) = constant + i middle − lead (complex S×S) by
    Gaussian elimination with complete pivoting; returns k, or 0 where a null vector fails
    its residual check (nothing is deflated then)."""
    S = constant.shape[0]
    scale = 0.0
    for i in range(S):
        perm[i] = i
        for j in range(S):
            work[i, j] = complex(constant[i, j] - lead[i, j], middle[i, j])
            scale = max(scale, abs(work[i, j]))
    if not scale > 0.0:
        return 0
    rank = S
    for c in range(S):
        pr, pc, best = c, c, 0.0
        for r in range(c, S):
            for k in range(c, S):
                size = work[r, k].real ** 2 + work[r, k].imag ** 2  # |·|², no square root
                if size > best:
                    pr, pc, best = r, k, size
        if not best > (rank_tol * scale) ** 2:
            rank = c
            break
        for k in range(S):
            work[c, k], work[pr, k] = work[pr, k], work[c, k]
        for r in range(S):
            work[r, c], work[r, pc] = work[r, pc], work[r, c]
        perm[c], perm[pc] = perm[pc], perm[c]
        for r in range(c + 1, S):
            factor = work[r, c] / work[c, c]
            work[r, c] = 0.0
            for k in range(c + 1, S):
                work[r, k] -= factor * work[c, k]
    nullity = S - rank
    if nullity == 0 or nullity == S:
        return 0
    x = np.empty(S, dtype=np.complex128)
    for v in range(nullity):
        for i in range(rank, S):
            x[i] = 1.0 if i == rank + v else 0.0
        for r in range(rank - 1, -1, -1):
            total = 0.0j
            for k in range(r + 1, S):
                total += work[r, k] * x[k]
            x[r] = -total / work[r, r]
        norm = 0.0
        for i in range(S):
            norm += x[i].real ** 2 + x[i].imag ** 2
        norm = math.sqrt(norm)
        for i in range(S):
            null[perm[i], v] = x[i] / norm
        residual = 0.0  # |P(i) v| with the matrix rebuilt (the elimination overwrote it)
        for i in range(S):
            re = im = 0.0
            for j in range(S):
                p, q = constant[i, j] - lead[i, j], middle[i, j]
                re += p * null[j, v].real - q * null[j, v].imag
                im += p * null[j, v].imag + q * null[j, v].real
            residual += re * re + im * im
        if not math.sqrt(residual) <= residual_tol * scale * S:
            return 0
    return nullity


def _deflate(companion: FloatArray, null: Any, nullity: int, basis: FloatArray,
             reflector: FloatArray) -> int:  # pragma: no cover - numba
    """Turn ``companion`` (2S×2S) by an orthogonal similarity whose first 2k columns span
    the real invariant subspace of the eigenvalues ±i, [v; i v] for the k null vectors v of
    P(i); the eigenvalues of the trailing block are then the others. Returns 2k, or 0
    where the subspace is numerically rank-deficient (``companion`` is then untouched)."""
    S = null.shape[0]
    n, width = 2 * S, 2 * nullity
    for v in range(nullity):  # [v; i v] = [a; −b] + i [b; a]
        for i in range(S):
            a, b = null[i, v].real, null[i, v].imag
            basis[i, 2 * v], basis[S + i, 2 * v] = a, -b
            basis[i, 2 * v + 1], basis[S + i, 2 * v + 1] = b, a
    # Householder QR of the basis first, all or nothing: its columns have unit size
    # (|v| = 1), so a remaining norm below 1e-6 means a dependent one is lost
    if not _householder(basis, n, width, reflector, 1e-6):
        return 0
    dots = np.empty(n)
    for j in range(width):  # companion ← H companion H, reflector after reflector
        for k in range(n):  # uᵀ companion, row after row (contiguous)
            dots[k] = 0.0
        for i in range(j, n):
            u = reflector[j, i]
            for k in range(n):
                dots[k] += u * companion[i, k]
        for i in range(j, n):
            u = 2.0 * reflector[j, i]
            for k in range(n):
                companion[i, k] -= u * dots[k]
        for i in range(n):
            dot = 0.0
            for k in range(j, n):
                dot += companion[i, k] * reflector[j, k]
            for k in range(j, n):
                companion[i, k] -= 2.0 * dot * reflector[j, k]
    return width


def _householder(matrix: FloatArray, m: int, n: int, reflectors: FloatArray,
                 smallest: float) -> bool:  # pragma: no cover - numba
    r"""Householder QR of the first ``n`` columns of ``matrix`` (``m`` rows) in place: it
    becomes R on and above its diagonal, and ``reflectors[j, :m]`` the unit vectors
    :math:`u_j` of :math:`H_j = I - 2 u_j u_j^T` (:math:`Q = H_0 \cdots H_{n-1}`). False,
    the reduction left partway, where a column's remaining norm is not above ``smallest``."""
    for j in range(n):
        norm = 0.0
        for i in range(j, m):
            norm += matrix[i, j] * matrix[i, j]
        norm = math.sqrt(norm)
        if not norm > smallest:
            return False
        alpha = -norm if matrix[j, j] >= 0.0 else norm
        size = 0.0
        for i in range(m):
            reflectors[j, i] = 0.0 if i < j else matrix[i, j]
        reflectors[j, j] -= alpha
        for i in range(j, m):
            size += reflectors[j, i] * reflectors[j, i]
        size = math.sqrt(size)
        if size > 0.0:  # a zero column: H_j = I
            for i in range(j, m):
                reflectors[j, i] /= size
        for k in range(j, n):  # H = I − 2 u uᵀ on the remaining columns
            dot = 0.0
            for i in range(j, m):
                dot += reflectors[j, i] * matrix[i, k]
            for i in range(j, m):
                matrix[i, k] -= 2.0 * dot * reflectors[j, i]
    return True


def _right_inverse(others: FloatArray, U: FloatArray, columns: FloatArray, vt: FloatArray,
                   sigma: FloatArray, pinv: FloatArray) -> float:  # pragma: no cover - numba
    """The right side's 8 non-constant columns ``others`` (14, 8, overwritten): an
    orthogonal ``U`` (14, 14) whose last 6 columns span their left null space, their
    pseudo-inverse ``pinv`` (8, 14; singular values below 1e-14 of the largest dropped,
    as ``numpy.linalg.pinv``) and their condition, returned. Householder QR, then the
    singular values and vectors of the 8×8 triangle by Jacobi rotations (:func:`_jacobi`):
    the same as an SVD of the 14×8 matrix, which numba's would form in full."""
    m, n = 14, 8
    reflectors = np.empty((n, m))
    _householder(others, m, n, reflectors, -1.0)  # every column, zero ones too
    for i in range(m):  # U = H_0 ... H_7, applied to the identity
        for k in range(m):
            U[i, k] = 1.0 if i == k else 0.0
    for j in range(n - 1, -1, -1):
        for k in range(m):
            dot = 0.0
            for i in range(j, m):
                dot += reflectors[j, i] * U[i, k]
            for i in range(j, m):
                U[i, k] -= 2.0 * dot * reflectors[j, i]
    for j in range(n):  # the triangle's columns, as rows
        for i in range(n):
            columns[j, i] = others[i, j] if i <= j else 0.0
    _jacobi(columns, vt, True, sigma)
    largest = 0.0
    smallest = np.inf
    for j in range(n):
        largest = max(largest, sigma[j])
        smallest = min(smallest, sigma[j])
    # pinv = V Σ⁺ (U_8 u_j)ᵀ with u_j σ_j the rows of columns
    for i in range(n):
        for e in range(m):
            pinv[i, e] = 0.0
    for j in range(n):
        if not sigma[j] > 1e-14 * largest:
            continue
        for e in range(m):
            total = 0.0
            for r in range(n):
                total += U[e, r] * columns[j, r]
            total /= sigma[j] * sigma[j]
            for i in range(n):
                pinv[i, e] += vt[j, i] * total
    return largest / max(smallest, 1e-300)


def _pencil(left: FloatArray, f_right: FloatArray, Q_right: FloatArray, weight: FloatArray,
            hidden_prismatic: bool, angles: FloatArray, good_condition: float,
            imaginary_tol: float, rank_tol: float, residual_tol: float, roots: bool,
            M: FloatArray,
            b0: FloatArray, pinv: FloatArray, right_cond: FloatArray, cond: FloatArray,
            value: FloatArray, real: BoolArray) -> None:  # pragma: no cover - numba
    """:func:`pencil`, pose after pose."""
    N, S = f_right.shape[0], 12
    others = np.empty((14, 8))
    lead, constant, middle = np.empty((S, S)), np.empty((S, S)), np.empty((S, S))
    right = np.empty((S, 2 * S))
    companion = np.empty((2 * S, 2 * S))
    sigma = np.empty(S)
    wr, wi = np.empty(2 * S), np.empty(2 * S)
    scratch, v = np.empty((2 * S, 2 * S)), np.empty(2 * S)
    work = np.empty((S, S), dtype=np.complex128)
    null = np.empty((S, S), dtype=np.complex128)
    perm = np.empty(S, dtype=np.int64)
    basis, reflector = np.empty((2 * S, 2 * S)), np.empty((2 * S, 2 * S))
    U, columns, vt, s = np.empty((14, 14)), np.empty((8, 8)), np.empty((8, 8)), np.empty(8)
    shared = left.shape[0] == 1
    for n in range(N):
        L = left[0] if shared else left[n]
        # the right side's coefficients B (14, 9) = (Q_right @ samples)ᵀ
        for e in range(14):
            for m in range(9):
                total = 0.0
                for k in range(9):
                    total += Q_right[m, k] * f_right[n, k, e]
                if m == 0:
                    b0[n, e] = total
                else:
                    others[e, m - 1] = total
        right_cond[n] = _right_inverse(others, U, columns, vt, s, pinv[n])
        # six equations null (6, 14) @ (L − b0 w) in x3^a x4^b x5^c, times 1 and x4
        for a in range(3):
            for i in range(S):
                for j in range(S):
                    M[n, a, i, j] = 0.0
        for e in range(6):
            for index in range(27):
                total = 0.0
                for t in range(14):
                    total += U[t, 8 + e] * (L[t, index] - b0[n, t] * weight[index])
                a, b, c = index // 9, (index // 3) % 3, index % 3
                M[n, a, e, 3 * b + c] = total
                M[n, a, 6 + e, 3 * (b + 1) + c] = total
        # the Möbius rotation with the best conditioned leading coefficient
        best, psi = np.inf, angles[0]
        alternative, alternative_psi = np.inf, angles[0]
        for trial in range(angles.size):
            co, si = math.cos(angles[trial]), math.sin(angles[trial])
            for i in range(S):
                for j in range(S):
                    lead[i, j] = si * si * M[n, 0, i, j] - co * si * M[n, 1, i, j] \
                        + co * co * M[n, 2, i, j]
            _singular_values(lead, sigma)
            ratio = sigma[0] / max(sigma[S - 1], 1e-300)
            if trial == 0:
                best = ratio if sigma[0] > 0.0 else np.inf
                if best < good_condition:
                    break
            elif ratio < alternative:
                alternative, alternative_psi = ratio, angles[trial]
        if alternative < best:
            best, psi = alternative, alternative_psi
        cond[n] = best
        for r in range(2 * S):
            value[n, r], real[n, r] = 0.0, False
        if not roots or not best < 1e15:  # structurally singular: no roots from this one
            continue
        co, si = math.cos(psi), math.sin(psi)
        for i in range(S):
            for j in range(S):
                m0, m1, m2 = M[n, 0, i, j], M[n, 1, i, j], M[n, 2, i, j]
                lead[i, j] = si * si * m0 - co * si * m1 + co * co * m2
                middle[i, j] = -2.0 * si * co * m0 + (co * co - si * si) * m1 + 2.0 * co * si * m2
                constant[i, j] = co * co * m0 + si * co * m1 + si * si * m2
                right[i, j], right[i, S + j] = constant[i, j], middle[i, j]
        solved = np.linalg.solve(lead, right)
        for i in range(2 * S):
            for j in range(2 * S):
                if i < S:
                    companion[i, j] = 1.0 if j == S + i else 0.0
                else:
                    companion[i, j] = -solved[i - S, j]
        nullity = _spurious_null(constant, middle, lead, work, perm, null, rank_tol, residual_tol)
        gone = _deflate(companion, null, nullity, basis, reflector) if nullity else 0
        size = 2 * S - gone
        if _fast_eigenvalues(companion[gone:, gone:], scratch, v, wr[:size], wi[:size]) != 0:
            cond[n] = np.inf  # LAPACK did not converge: as a hopeless pencil
            continue
        count = 0
        for r in range(size):
            y = complex(wr[r], wi[r])
            if hidden_prismatic:
                denominator = co - si * y
                if not abs(denominator) > 1e-12:
                    continue
                root = (co * y + si) / denominator
            elif wi[r] == 0.0:
                root = complex(2.0 * math.atan(wr[r]) + 2.0 * psi, 0.0)
            else:
                root = 2.0 * cmath.atan(y) + 2.0 * psi
            if abs(root.imag) < imaginary_tol and math.isfinite(root.real):
                value[n, count], real[n, count] = root.real, True
                count += 1


def kernel() -> Any:
    """The compiled :func:`pencil` (numba's LAPACK entry points bound as globals first)."""
    global _GEEV, _GESDD
    _GEEV, _GESDD = _lapack()
    compile_functions(globals(), ("_singular_values", "_eigenvalues", "_keep_alive", "_balance",
                                  "_hessenberg", "_hessenberg_qr", "_fast_eigenvalues",
                                  "_spurious_null", "_householder", "_deflate", "_jacobi",
                                  "_right_inverse"))
    compiled = compile_functions(globals(), ("_pencil",), nogil=True)
    assert compiled is not None  # numba imported: the other stages compiled
    return compiled[0]


def singular_values_kernel() -> Any:
    """The compiled singular values by LAPACK's dgesdd, for other compiled stages to call
    (after :func:`kernel`)."""
    return _singular_values
