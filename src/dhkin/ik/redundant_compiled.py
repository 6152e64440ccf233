r"""The global nearest solution of a 7-joint arm, compiled (numba, optional): one pose at a time.

The search of :mod:`dhkin.ik.redundant` in scalar code. With the end joint k locked at
v the arm is a 6-joint chain whose compiled closed form
(:mod:`dhkin.ik.closed_form.compiled`, its ``_candidates``) gives every solution; its
target is the pose with the locked link folded out (:func:`dhkin.ik.locked.fold`)

.. math:: X\, A_k(v)^{\pm 1} \quad\text{or}\quad A_k(v)^{\pm 1} X,

with :math:`X = \text{base}^{-1}\, T\, \text{tool}^{-1}` (or its inverse, for a chain run
from the tool) computed once per pose and :math:`A_k(v)` (3.10, or Craig's) built from
the arm's packed chain here. Per pose:

1. every solution at each of the G values of the grid, wrapped into the limits as the
   closed form wraps them, checked by the chain's forward kinematics, and its distance
   to ``q_near`` (joint k's value at the turn nearest ``q_near``);
2. the :data:`CANDIDATES` best grid solutions, each followed on its branch (at each
   value the solution nearest the candidate) by Brent's minimisation (golden sections
   and parabolic steps) over the two grid steps around it, moved on where the minimum
   lies at an end of that bracket (a candidate whose walk ends where an earlier one's
   did is skipped: its search would repeat exactly);
3. the nearest of every solution evaluated on the way;
4. where no search converged to it (a grid value, a search stopped after
   :data:`BRENT_STEPS`), the polish of :func:`dhkin.ik.redundant._polish` along the
   self-motion, compiled (:func:`_polish`): tangent steps towards ``q_near``, each
   followed by a Newton step on the pose (the compiled loop of
   :func:`dhkin.ik.polish.newton_polish`), kept where it ends nearer with the pose
   reproduced and within the limits;
5. the arm's pose error at the answer (its own forward kinematics against the pose, so
   no check is left to NumPy).

Every solution evaluated is a closed-form one at its own locked value, exact to
rounding, so one a search converged to needs no polish on the pose; Brent's tolerance
(:data:`VALUE_TOL`) leaves its distance within rounding of the branch's minimum. The
numba cache of this module is dropped where it is older than the kernels of other
modules it compiles in (:func:`_drop_stale_cache`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions
from dhkin._compiled.chain import apply_joint, apply_tool, base_frame, pose_distance
from dhkin._compiled.ordering import into_limits, row_into_limits, within_limits
from dhkin._compiled.transforms import inverse, transform_product
from dhkin.ik.closed_form import compiled as closed_form_compiled
from dhkin.ik.closed_form.assemble import ACCEPT_TOL
from dhkin.ik.numeric import compiled as numeric_compiled
from dhkin.ik.redundant import (
    FINISH_STEPS,
    MAX_STEP,
    NEWTON_DAMPING,
    POLISH_STEPS,
    POLISH_TOL,
    SEARCH_CONVERGED,
)
from dhkin.ik.result import LIMIT_TOL

__all__ = ["CANDIDATES", "VALUE_TOL", "kernel", "run"]

FloatArray = npt.NDArray[np.float64]

CANDIDATES = 4
"""Grid solutions per pose followed on their branch."""

VALUE_TOL = 1e-6
"""Brent's tolerance on the locked value [rad, m]: the distance is then within
rounding of its minimum along the branch (it is quadratic there)."""

BRENT_STEPS = 20
"""Most evaluations of one Brent search."""

MOVES = 1
"""Times a search whose minimum lies at an end of its bracket moves on along the branch."""

MATCH = 1.0
"""Largest joint-space gap [rad, m] between a candidate and the solution taken as its
branch at a neighbouring value (as :func:`dhkin.ik.redundant._vertex` links them)."""

_GOLDEN = 0.3819660112501051  # (3 - sqrt(5)) / 2
_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
_LO, _HI, _REV = closed_form_compiled._LO, closed_form_compiled._HI, closed_form_compiled._REV
_candidates: Any = None  # the closed forms' compiled candidates, bound by kernel()
_newton: Any = None  # the compiled loop of dhkin.ik.polish.newton_polish, bound by kernel()


def _evaluate(v: float, eager: bool, family: int, c: Any, chain: Any, packed: Any, k: int,
              X: Any, left: bool, invert: bool, ref: Any, near_k: float, lo: float,
              hi: float, revolute_k: bool, limits: bool, revolute: Any, tgt: Any, cand: Any,
              valid: Any, codes: Any, dist: Any, checked: Any
              ) -> float:  # pragma: no cover - compiled by numba
    """Every solution of the pose with joint ``k`` (0-based) locked at v, ``X`` its top
    three rows (12,) with base and tool folded out (see the module): the chain's
    values into ``cand`` (8, 6), their distance to q_near into ``dist`` (8,) (inf where
    there is none, or outside the limits); returns the locked value as held (wrapped).
    ``eager``: each solution checked by the chain's forward kinematics here; else only
    where it is used (:func:`_check`), ``checked`` (8,) saying which are."""
    held = v
    if revolute_k:
        held = into_limits(v, lo, hi, near_k, True, LIMIT_TOL)
    for s in range(8):
        dist[s] = np.inf
        checked[s] = eager
    if limits and (held < lo - LIMIT_TOL or held > hi + LIMIT_TOL):
        return held
    f = apply_joint(_IDENTITY, packed, k, held)  # columns x, y, z, p
    A = (f[0], f[3], f[6], f[9], f[1], f[4], f[7], f[10], f[2], f[5], f[8], f[11])
    if invert:
        A = inverse(A)
    P = transform_product(A, X) if left else transform_product(X, A)
    for i in range(3):
        for j in range(4):
            tgt[0, i, j] = P[4 * i + j]
    _candidates(family, c, tgt, 0, ref, cand, valid, codes)
    offset = (held - near_k) ** 2
    for s in range(8):
        if not valid[s]:
            continue
        if not row_into_limits(cand, s, c, _LO, _HI, revolute, ref, True, LIMIT_TOL):
            continue
        if limits and not within_limits(cand, s, c, _LO, _HI, LIMIT_TOL):
            continue
        if eager and not _reaches(chain, tgt, cand, s):
            continue
        total = offset
        for j in range(6):
            total += (cand[s, j] - ref[j]) ** 2
        dist[s] = math.sqrt(total)
    return held


def _reaches(chain: Any, tgt: Any, cand: Any, s: int) -> bool:  # pragma: no cover - numba
    """Whether solution s of ``cand`` reaches the chain's target ``tgt[0]`` (its forward
    kinematics within the closed forms' acceptance tolerance)."""
    state = base_frame(chain)
    for j in range(6):
        state = apply_joint(state, chain, j, cand[s, j])
    if chain[1] == 1.0:
        state = apply_tool(state, chain)
    return pose_distance(state, tgt, 0) <= ACCEPT_TOL


def _check(chain: Any, tgt: Any, cand: Any, dist: Any, checked: Any, s: int
           ) -> bool:  # pragma: no cover - compiled by numba
    """Whether solution s of the last evaluation (an unchecked one checked now, and
    dropped, its distance inf, where it does not reach the target) is one."""
    if not checked[s]:
        checked[s] = True
        if dist[s] < np.inf and not _reaches(chain, tgt, cand, s):
            dist[s] = np.inf
    return dist[s] < np.inf


def _keep_checked(held: float, cand: Any, codes: Any, dist: Any, best: Any, best_q: Any,
                  chain: Any, tgt: Any, checked: Any) -> None:  # pragma: no cover - numba
    """:func:`_keep` of a lazily checked evaluation: a solution nearer than the one kept
    is checked before it is taken."""
    for s in range(8):
        if dist[s] < best[0] and _check(chain, tgt, cand, dist, checked, s):
            best[0], best[1], best[2] = dist[s], held, codes[s]
            for j in range(6):
                best_q[j] = cand[s, j]


def _on_branch_checked(held: float, cand: Any, dist: Any, anchor: Any, chain: Any, tgt: Any,
                       checked: Any) -> tuple[float, int]:  # pragma: no cover - numba
    """:func:`_on_branch` of a lazily checked evaluation: the solution it picks is
    checked, and the next nearest taken where that one does not reach the target."""
    for _ in range(8):
        fu, slot = _on_branch(held, cand, dist, anchor)
        if slot < 0 or _check(chain, tgt, cand, dist, checked, slot):
            return fu, slot
    return np.inf, -1


def _keep(held: float, cand: Any, codes: Any, dist: Any, best: Any, best_q: Any
          ) -> None:  # pragma: no cover - compiled by numba
    """The nearest of the solutions just evaluated into ``best`` ([distance, held, code])
    and ``best_q`` (6,) where it is nearer than the one kept."""
    for s in range(8):
        if dist[s] < best[0]:
            best[0], best[1], best[2] = dist[s], held, codes[s]
            for j in range(6):
                best_q[j] = cand[s, j]


def _on_branch(held: float, cand: Any, dist: Any, anchor: Any) -> tuple[float, int]:
    """(distance to q_near, slot) of the solution nearest ``anchor`` (7,: the chain's six
    values and the held one), where it lies within :data:`MATCH` of it; else (inf, -1)."""
    # pragma: no cover - compiled by numba
    gap, slot = np.inf, -1
    for s in range(8):
        if dist[s] == np.inf:
            continue
        total = (held - anchor[6]) ** 2
        for j in range(6):
            total += (cand[s, j] - anchor[j]) ** 2
        if total < gap:
            gap, slot = total, s
    if slot < 0 or gap > MATCH * MATCH:
        return np.inf, -1
    return dist[slot], slot


def _neighbour(grid_q: Any, grid_held: Any, g: int, s0: int, g0: int, G: int, periodic: bool,
               ref: Any, near_k: float, cand: Any, dist: Any, anchor: Any
               ) -> tuple[float, int, int]:  # pragma: no cover - compiled by numba
    """(distance to q_near, slot, grid index) of grid solution (g0, s0)'s branch at grid
    index g (:func:`_on_branch`); (inf, -1, g) where there is none."""
    if periodic:
        g = g % G
    elif g < 0 or g >= G:
        return np.inf, -1, g
    for j in range(6):
        anchor[j] = grid_q[g0, s0, j]
    anchor[6] = grid_held[g0]
    for s in range(8):
        dist[s] = np.inf if grid_q[g, s, 0] != grid_q[g, s, 0] else 0.0
        for j in range(6):
            cand[s, j] = grid_q[g, s, j]
    _, slot = _on_branch(grid_held[g], cand, dist, anchor)
    if slot < 0:
        return np.inf, -1, g
    return _grid_distance(grid_q, grid_held, g, slot, ref, near_k), slot, g


def _grid_distance(grid_q: Any, grid_held: Any, g: int, s: int, ref: Any, near_k: float
                   ) -> float:  # pragma: no cover - compiled by numba
    """Distance to q_near of grid solution (g, s)."""
    total = (grid_held[g] - near_k) ** 2
    for j in range(6):
        total += (grid_q[g, s, j] - ref[j]) ** 2
    return math.sqrt(total)


def _determinant(M: Any) -> float:  # pragma: no cover - compiled by numba
    """Determinant of the 6 × 6 ``M`` by Gaussian elimination with partial pivoting
    (``M`` overwritten)."""
    det = 1.0
    for c in range(6):
        pivot = c
        for r in range(c + 1, 6):
            if abs(M[r, c]) > abs(M[pivot, c]):
                pivot = r
        if M[pivot, c] == 0.0:
            return 0.0
        if pivot != c:
            det = -det
            for j in range(6):
                M[c, j], M[pivot, j] = M[pivot, j], M[c, j]
        det *= M[c, c]
        for r in range(c + 1, 6):
            f = M[r, c] / M[c, c]
            for j in range(c + 1, 6):
                M[r, j] -= f * M[c, j]
    return det


def _tangent(J: Any, t: Any, M: Any) -> bool:  # pragma: no cover - compiled by numba
    r"""The unit null direction of the (6, 7) Jacobian ``J`` into ``t`` (7,), the tangent
    of the self-motion, as :func:`dhkin.ik.redundant._tangent` (up to its sign, which the
    step does not see): the signed 6 × 6 minors of J (Cramer's rule), which are
    :math:`\det J_6\,(-J_6^{-1} j_7, 1)` where the first six columns are regular and
    the null direction wherever J has rank 6. False where J has a lower rank."""
    size = 0.0
    for i in range(7):
        for r in range(6):
            col = 0
            for j in range(7):
                if j != i:
                    M[r, col] = J[r, j]
                    col += 1
        t[i] = _determinant(M) if i % 2 == 0 else -_determinant(M)
        size += t[i] * t[i]
    if not size > 0.0:
        return False
    size = math.sqrt(size)
    for i in range(7):
        t[i] /= size
    return True


def _polish(q: Any, near: Any, poses: Any, n: int, packed: Any, links: Any, kinds: Any,
            modified: bool, base: Any, tool: Any, lower: Any, upper: Any, limits: bool,
            x: Any, error: Any, jacobians: Any, t: Any, M: Any
            ) -> bool:  # pragma: no cover - compiled by numba
    """:func:`dhkin.ik.redundant._polish` of the arm's configuration ``q`` (7,) for pose
    ``n`` of ``poses``, in place: :data:`POLISH_STEPS` steps along the tangent towards
    ``near`` (at most :data:`MAX_STEP`, stopping below :data:`SEARCH_CONVERGED`), each
    followed by a Newton step on the pose, then :data:`FINISH_STEPS` Newton steps (the
    compiled loop of :func:`dhkin.ik.polish.newton_polish` on ``x`` (1, 7), with the
    arm's ``links`` .. ``tool`` of :func:`dhkin.ik.polish.polish_constants`); ``q`` is
    replaced where the end is nearer to ``near``, reproduces the pose to
    :data:`POLISH_TOL` and (``limits``) lies within ``lower``/``upper``. Returns whether
    it was."""
    m = q.shape[0]
    target = poses[n:n + 1]
    for j in range(m):
        x[0, j] = q[j]
    _newton(target, x, links, kinds, modified, base, tool, 1, 0.0, 1, 1.0, NEWTON_DAMPING,
            error, jacobians)
    for _ in range(POLISH_STEPS):
        if not _tangent(jacobians[0], t, M):
            break
        along = 0.0
        for j in range(m):
            along += t[j] * (near[j] - x[0, j])
        along = min(max(along, -MAX_STEP), MAX_STEP)
        if abs(along) < SEARCH_CONVERGED:
            break
        for j in range(m):
            x[0, j] += t[j] * along
        _newton(target, x, links, kinds, modified, base, tool, 1, 0.0, 1, 1.0,
                NEWTON_DAMPING, error, jacobians)
    _newton(target, x, links, kinds, modified, base, tool, FINISH_STEPS, 0.0, FINISH_STEPS,
            1.0, NEWTON_DAMPING, error, jacobians)
    before, after = 0.0, 0.0
    for j in range(m):
        if not math.isfinite(x[0, j]):
            return False
        if limits and (x[0, j] < lower[j] - LIMIT_TOL or x[0, j] > upper[j] + LIMIT_TOL):
            return False
        before += (q[j] - near[j]) ** 2
        after += (x[0, j] - near[j]) ** 2
    if not after < before:
        return False
    state = base_frame(packed)
    for j in range(m):
        state = apply_joint(state, packed, j, x[0, j])
    if packed[1] == 1.0:
        state = apply_tool(state, packed)
    if not pose_distance(state, poses, n) < POLISH_TOL:
        return False
    for j in range(m):
        q[j] = x[0, j]
    return True


def _search_range(family: int, c: Any, chain: Any, packed: Any, k: int, poses: Any,
                  base_inverse: Any, tool_inverse: Any, inverted: bool, left: bool,
                  invert: bool, near: Any, lo: float, hi: float, revolute_k: bool,
                  limits: bool, values: Any, periodic: bool, free: Any,
                  links: Any, kinds: Any, modified: bool, base: Any, tool: Any,
                  arm_lower: Any, arm_upper: Any, out_q: Any, out_distance: Any, out_code: Any,
                  out_converged: Any, out_error: Any, start: int, stop: int
                  ) -> None:  # pragma: no cover - compiled by numba
    """Poses start..stop-1 of ``poses`` (N, 4, 4), ``near`` (N, 7) the arm's q_near: the
    nearest solution (the arm's q ``out_q`` (N, 7), its distance and branch code), or an
    infinite distance and NaN; polished (:func:`_polish`, with the arm's ``links`` ..
    ``tool`` and limits ``arm_lower``/``arm_upper``) where no search converged to it
    (``out_converged`` False); ``out_error`` the arm's pose error there (its forward
    kinematics against ``poses``). The chain's joint j is the arm's ``free[j]``, its
    target folds out ``base_inverse`` and ``tool_inverse`` (4, 4), inverted where
    ``inverted`` (a chain run from the tool)."""
    G = values.shape[0]
    step = values[1] - values[0]
    tgt = np.zeros((1, 4, 4))
    tgt[0, 3, 3] = 1.0
    cand = np.empty((8, 6))
    valid = np.empty(8, dtype=np.bool_)
    codes = np.empty(8, dtype=np.int64)
    dist = np.empty(8)
    checked = np.empty(8, dtype=np.bool_)
    grid_q = np.empty((G, 8, 6))
    grid_held = np.empty(G)
    grid_d = np.empty((G, 8))
    anchor = np.empty(7)
    best = np.empty(4)
    best_q = np.empty(6)
    revolute = np.empty(6, dtype=np.bool_)
    arm_q = np.empty(7)
    arm_near = np.empty(7)
    polish_q = np.empty((1, 7))
    polish_error = np.empty(1)
    jacobians = np.empty((1, 6, 7))
    tangent = np.empty(7)
    minor = np.empty((6, 6))
    ends = np.empty((CANDIDATES, 2), dtype=np.int64)
    r = np.empty(6)
    for j in range(6):
        revolute[j] = c[_REV + j] > 0.5
    B = (base_inverse[0, 0], base_inverse[0, 1], base_inverse[0, 2], base_inverse[0, 3],
         base_inverse[1, 0], base_inverse[1, 1], base_inverse[1, 2], base_inverse[1, 3],
         base_inverse[2, 0], base_inverse[2, 1], base_inverse[2, 2], base_inverse[2, 3])
    E = (tool_inverse[0, 0], tool_inverse[0, 1], tool_inverse[0, 2], tool_inverse[0, 3],
         tool_inverse[1, 0], tool_inverse[1, 1], tool_inverse[1, 2], tool_inverse[1, 3],
         tool_inverse[2, 0], tool_inverse[2, 1], tool_inverse[2, 2], tool_inverse[2, 3])
    for n in range(start, stop):
        best[0], best[1], best[2], best[3] = np.inf, np.nan, 0.0, 0.0
        for j in range(6):
            best_q[j] = np.nan
            r[j] = near[n, free[j]]
        nk = near[n, k]
        T = (poses[n, 0, 0], poses[n, 0, 1], poses[n, 0, 2], poses[n, 0, 3],
             poses[n, 1, 0], poses[n, 1, 1], poses[n, 1, 2], poses[n, 1, 3],
             poses[n, 2, 0], poses[n, 2, 1], poses[n, 2, 2], poses[n, 2, 3])
        X = transform_product(transform_product(B, T), E)
        if inverted:
            X = inverse(X)
        args = (family, c, chain, packed, k, X, left, invert, r, nk, lo, hi,
                revolute_k, limits, revolute, tgt, cand, valid, codes, dist, checked)
        # 1. the grid
        for g in range(G):
            grid_held[g] = _evaluate(values[g], True, *args)
            _keep(grid_held[g], cand, codes, dist, best, best_q)
            for s in range(8):
                grid_d[g, s] = dist[s]
                for j in range(6):
                    grid_q[g, s, j] = cand[s, j] if dist[s] < np.inf else np.nan
        # 2. the best grid solutions, each walked down its branch on the grid and
        # followed by Brent's search around the grid minimum it reaches
        searched = 0
        for _ in range(CANDIDATES):
            g0, s0 = -1, -1
            for g in range(G):
                for s in range(8):
                    if grid_d[g, s] < np.inf and (g0 < 0 or grid_d[g, s] < grid_d[g0, s0]):
                        g0, s0 = g, s
            if g0 < 0:
                break
            x, fx = values[g0], grid_d[g0, s0]
            w, v, fw, fv = x, x, fx, fx
            for _walk in range(G):
                grid_d[g0, s0] = np.inf  # taken
                fl, sl, gl = _neighbour(grid_q, grid_held, g0 - 1, s0, g0, G, periodic, r,
                                        nk, cand, dist, anchor)
                fr, sr, gr = _neighbour(grid_q, grid_held, g0 + 1, s0, g0, G, periodic, r,
                                        nk, cand, dist, anchor)
                w, fw, v, fv = x - step, fl, x + step, fr
                if fl < fx and fl <= fr:
                    g0, s0, x, fx = gl, sl, x - step, fl
                elif fr < fx:
                    g0, s0, x, fx = gr, sr, x + step, fr
                else:
                    break
            # a walk that ends where an earlier one did would repeat its search exactly
            repeated = False
            for i in range(searched):
                if ends[i, 0] == g0 and ends[i, 1] == s0:
                    repeated = True
            if repeated:
                continue
            ends[searched, 0], ends[searched, 1] = g0, s0
            searched += 1
            for j in range(6):
                anchor[j] = grid_q[g0, s0, j]
            anchor[6] = grid_held[g0]
            e = 2.0 * step  # Brent's first step: the parabola through the three grid values
            d = step
            before = best[0]
            ended = False
            for _move in range(MOVES + 1):
                ended = False
                a, b = x - step, x + step
                if not periodic:
                    a, b = max(a, values[0]), min(b, values[G - 1])
                a0, b0 = a, b
                # Brent's minimisation of the distance along the branch on [a, b] from x
                if _move > 0:
                    w, v, fw, fv = x, x, fx, fx
                    d, e = 0.0, 0.0
                for _it in range(BRENT_STEPS):
                    xm = 0.5 * (a + b)
                    tol1 = VALUE_TOL
                    tol2 = 2.0 * tol1
                    if abs(x - xm) <= tol2 - 0.5 * (b - a):
                        ended = True
                        break
                    golden = True
                    if abs(e) > tol1 and fx < np.inf and fw < np.inf and fv < np.inf:
                        rr = (x - w) * (fx - fv)
                        qq = (x - v) * (fx - fw)
                        p = (x - v) * qq - (x - w) * rr
                        qq = 2.0 * (qq - rr)
                        if qq > 0.0:
                            p = -p
                        qq = abs(qq)
                        etemp = e
                        e = d
                        if abs(p) < abs(0.5 * qq * etemp) and p > qq * (a - x) \
                                and p < qq * (b - x):
                            d = p / qq
                            u = x + d
                            if u - a < tol2 or b - u < tol2:
                                d = tol1 if xm >= x else -tol1
                            golden = False
                    if golden:
                        e = a - x if x >= xm else b - x
                        d = _GOLDEN * e
                    u = x + d if abs(d) >= tol1 else x + (tol1 if d >= 0.0 else -tol1)
                    held = _evaluate(u, False, *args)
                    _keep_checked(held, cand, codes, dist, best, best_q, chain, tgt, checked)
                    fu, slot = _on_branch_checked(held, cand, dist, anchor, chain, tgt, checked)
                    if fu <= fx:
                        if u >= x:
                            a = x
                        else:
                            b = x
                        v, w, x = w, x, u
                        fv, fw, fx = fw, fx, fu
                        for j in range(6):
                            anchor[j] = cand[slot, j]
                        anchor[6] = held
                    else:
                        if u < x:
                            a = u
                        else:
                            b = u
                        if fu <= fw or w == x:
                            v, w, fv, fw = w, u, fw, fu
                        elif fu <= fv or v in (x, w):
                            v, fv = u, fu
                # at an end of the bracket (not the grid's): the minimum lies beyond
                at_end = x - a0 < 4.0 * VALUE_TOL and (periodic or a0 > values[0])
                at_end = at_end or (b0 - x < 4.0 * VALUE_TOL and (periodic or b0 < values[G - 1]))
                if not at_end or fx == np.inf:
                    break
                ended = False
            if best[0] < before:  # this search found the nearest so far
                best[3] = 1.0 if ended and best[0] == fx else 0.0
        out_converged[n] = best[3] == 1.0
        out_code[n] = np.int64(best[2])
        for j in range(7):
            arm_near[j] = near[n, j]
        for j in range(6):
            arm_q[free[j]] = best_q[j]
        arm_q[k] = best[1]
        # 4. polished along the self-motion where no search converged to it
        if best[0] < np.inf and best[3] != 1.0 and _polish(
                arm_q, arm_near, poses, n, packed, links, kinds, modified, base, tool,
                arm_lower, arm_upper, limits, polish_q, polish_error, jacobians, tangent,
                minor):
            total = 0.0
            for j in range(7):
                total += (arm_q[j] - arm_near[j]) ** 2
            best[0] = math.sqrt(total)
        out_distance[n] = best[0]
        for j in range(7):
            out_q[n, j] = arm_q[j] if best[0] < np.inf else np.nan
        out_error[n] = np.nan
        if best[0] < np.inf:  # the arm's own forward kinematics at the answer
            state = base_frame(packed)
            for j in range(arm_q.shape[0]):
                state = apply_joint(state, packed, j, arm_q[j])
            if packed[1] == 1.0:
                state = apply_tool(state, packed)
            out_error[n] = pose_distance(state, poses, n)


CHUNK = 16
"""Poses per task of the parallel batch loop (a pose costs a few hundred closed forms)."""


def _search_batch(family: int, c: Any, chain: Any, packed: Any, k: int, poses: Any,
                  base_inverse: Any, tool_inverse: Any, inverted: bool, left: bool,
                  invert: bool, near: Any, lo: float, hi: float, revolute_k: bool,
                  limits: bool, values: Any, periodic: bool, free: Any,
                  links: Any, kinds: Any, modified: bool, base: Any, tool: Any,
                  arm_lower: Any, arm_upper: Any, out_q: Any, out_distance: Any, out_code: Any,
                  out_converged: Any, out_error: Any) -> None:  # pragma: no cover - numba
    """All poses, in chunks spread over the threads."""
    N = poses.shape[0]
    chunks = (N + CHUNK - 1) // CHUNK
    for i in prange(chunks):
        _search_range(family, c, chain, packed, k, poses, base_inverse, tool_inverse,
                      inverted, left, invert, near, lo, hi, revolute_k, limits, values,
                      periodic, free, links, kinds, modified, base, tool, arm_lower,
                      arm_upper, out_q, out_distance, out_code, out_converged, out_error,
                      i * CHUNK, min(N, (i + 1) * CHUNK))


prange = range  # numba.prange once compiled
_compiled: Any = None
_failed = False


def kernel() -> Any:
    """The compiled (batch, range) searches, or None where numba is missing or disabled
    (or the closed forms' kernels are)."""
    global _compiled, _failed, _candidates, _newton
    if _compiled is not None or _failed:
        return _compiled
    if _kernels.numba_module() is None or closed_form_compiled.kernel() is None \
            or numeric_compiled.polish_kernel() is None:
        _failed = True
        return None
    _candidates = closed_form_compiled._candidates  # the compiled dispatchers
    _newton = numeric_compiled.polish_kernel()
    _drop_stale_cache()
    namespace = globals()
    helpers = compile_functions(namespace, ("_reaches", "_check", "_evaluate", "_keep",
                                            "_keep_checked", "_on_branch", "_on_branch_checked",
                                            "_grid_distance", "_neighbour", "_determinant",
                                            "_tangent", "_polish"))
    single = compile_functions(namespace, ("_search_range",), nogil=True)
    batch = compile_functions(namespace, ("_search_batch",), nogil=True, parallel=True)
    if helpers is None or single is None or batch is None:  # pragma: no cover
        _failed = True
        return None
    _compiled = (batch[0], single[0])
    return _compiled


def _drop_stale_cache() -> None:
    """Remove numba's cache of this module where it is older than the kernels of other
    modules it compiles in: numba keys a cached function on its own file only, and these
    embed ``_candidates`` of :mod:`dhkin.ik.closed_form.compiled` and the Newton loop of
    :mod:`dhkin.ik.numeric.compiled`."""
    source = Path(__file__)
    try:
        stamp = max(Path(module.__file__).stat().st_mtime  # type: ignore[arg-type]
                    for module in (closed_form_compiled, numeric_compiled))
    except OSError:  # pragma: no cover
        return
    for directory in _kernels._cache_directories(source):
        try:
            stale = [path for path in directory.glob(f"{source.stem}.*.nb[ic]")
                     if path.stat().st_mtime < stamp]
            for path in stale:
                path.unlink()
        except OSError:  # pragma: no cover - a cache we may not touch: numba's own problem
            continue


def run(family: int, consts: FloatArray, chain: FloatArray, packed: FloatArray, k: int,
        poses: FloatArray, base_inverse: FloatArray, tool_inverse: FloatArray, inverted: bool,
        left: bool, invert: bool, near: FloatArray, lo: float, hi: float, revolute_k: bool,
        limits: bool, values: FloatArray, periodic: bool, free: npt.NDArray[np.int64],
        arm: Any, arm_lower: FloatArray, arm_upper: FloatArray
        ) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64], npt.NDArray[np.bool_],
                   FloatArray]:
    """The search for ``poses`` (N, 4, 4) from the arm's ``near`` (N, 7) (see the module):
    the arm's configuration (N, 7; NaN where none was found), its distance to q_near (N,;
    inf: none), the branch code (N,) of the locked-joint solution it is (or was polished
    from), (N,) whether it is the minimum a Brent search converged to inside its bracket
    (else it was polished, with the arm's :func:`dhkin.ik.polish.polish_constants`
    ``arm`` and its limits ``arm_lower``/``arm_upper``), and (N,) the arm's pose error
    there (NaN where none). Joint ``k`` (0-based) is swept, the chain's joint j is the
    arm's ``free[j]``; its targets fold out ``base_inverse`` and ``tool_inverse``, and are
    inverted where ``inverted`` (a chain run from the tool)."""
    batch, single = kernel()
    N = poses.shape[0]
    out_q = np.empty((N, 7))
    out_distance = np.empty(N)
    out_code = np.empty(N, dtype=np.int64)
    out_converged = np.empty(N, dtype=np.bool_)
    out_error = np.empty(N)
    args = (family, consts, chain, packed, k, np.ascontiguousarray(poses), base_inverse,
            tool_inverse, inverted, left, invert, np.ascontiguousarray(near), lo, hi,
            revolute_k, limits, values, periodic, free, arm.links, arm.kinds, arm.modified,
            arm.base, arm.tool, arm_lower, arm_upper, out_q, out_distance, out_code,
            out_converged, out_error)
    if N > CHUNK:
        batch(*args)
    else:
        single(*args, 0, N)
    return out_q, out_distance, out_code, out_converged, out_error
