r"""The calibrated solver's compiled twin (numba, optional) of :mod:`dhkin.ik.calibrated.reference`.

The same functions with the same signatures — :func:`nominal_candidates`, :func:`carry`,
:func:`well_conditioned`, :func:`converged_together`, :func:`tidy` — run pose after pose
in compiled loops (``*_range``), with a Cholesky test of :math:`J^TJ - b^2 I` instead of
an SVD; the carry gathers the rows of all poses for two compiled loops, not one call per
row: Newton on the true arm from the nominal solutions (:func:`_carry_rows`) and the
missing branches' miss and descent on the nominal arm (:func:`_descend_rows`).

**The carry's Newton** is the iteration of :func:`dhkin.ik.polish.newton_polish` (the
general 6R's steps, tolerances, stall rules) specialised to a 6-joint chain and written
for its cost (measured on a UR10, CPU time: 5.2 → 2.8 µs per carried solution, 3 steps
and 4 evaluations each, the conditioning test included): each evaluation's frame and
Jacobian in one pass (:func:`_chain_at`) with the twelve sines and cosines in a loop of
their own (:func:`_links`), after a step advanced by their series in the move
(:func:`_turn_links`, to a few units in the last place); the step by elimination with
partial pivoting on [J | e] (:func:`_newton_step`), the damped normal equations of the
shared kernel (:func:`_damped_step`) only where a pivot is tiny, which is where the
damping changes the step by more than rounding; the conditioning test's Cholesky on the
last evaluation's Jacobian in the same loop; work arrays allocated once per call, not per
row. The descent of a missing branch keeps the damped step (its damping is real),
measures the clamp's miss at its first evaluation and takes its last evaluation without
the Jacobian (:func:`_frame`). The decisions are the shared kernel's: on 2,000 poses each
of five calibrated arms at two calibrations the hand-off bits and misses are equal pose for
pose and every certified solution agrees to 1e-12 (only rows that do not converge, which
hand their pose on either way, end elsewhere).
:func:`solve_pass` runs the three stages of a batch in one compiled call
(:func:`_solve_range`, its constants packed by :func:`pack`; more than :data:`CHUNK`
poses in chunks over the threads); the reference has no such function: there the
stages run one after the other. The
tolerances and the bits of :data:`~dhkin.ik.calibrated.reference.WHY` are the
reference's. :func:`runs` says which stage is compiled in this process, and
:mod:`dhkin.ik.calibrated` (``_backend``) picks between the twins by it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions, entry_point
from dhkin._compiled.chain import (
    KIND,
    LINKS,
    PRISMATIC,
    apply_joint_at,
    apply_tool,
    base_frame,
    jacobian,
    jacobian_columns,
    joint_link,
    pose_distance,
    pose_error,
    write_pose,
)
from dhkin._compiled.linalg import cholesky
from dhkin._compiled.ordering import nearest_turn
from dhkin._compiled.transforms import is_rigid
from dhkin._validate import MAX_LENGTH
from dhkin.ik import general6r
from dhkin.ik.calibrated.reference import (
    DELICATE,
    DESCENT_DAMPING,
    DESCENT_STEPS,
    FAR,
    ILL,
    MARGIN_FACTOR,
    MARGIN_RADIUS,
    NEAR_MISS,
    SEPARATION,
    SINGULAR_FACTOR,
    STEP_LIMIT,
    TOGETHER,
    UNCONVERGED,
)
from dhkin.ik.closed_form import compiled as closed_form_compiled
from dhkin.ik.closed_form.compiled import CHUNK
from dhkin.ik.polish import STALL_ERROR, polish_constants
from dhkin.tolerances import RIGID_TOL

if TYPE_CHECKING:
    from dhkin.ik.calibrated import _Setup
    from dhkin.ik.structure import Plan
    from dhkin.robot import Robot

__all__ = ["CHUNK", "carry", "converged_together", "family_constants", "nominal_candidates",
           "pack", "runs", "solve_one", "solve_pass", "tidy", "well_conditioned"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

_NO_NEAR = np.zeros((1, 6))
"""The compiled tidy's ``near`` when there is none (read only with ``has_near``)."""


def runs(stage: str) -> bool:
    """Whether the compiled ``stage`` runs in this process: ``"candidates"``,
    ``"carry"``, ``"checks"`` (:func:`well_conditioned`, :func:`converged_together`,
    :func:`tidy`) or ``"solve"`` (:func:`solve_pass`); compiles it on first use."""
    key = _STAGES[stage]
    if key in _raw_state:  # decided: each robot.ik of one pose asks (a dict look-up)
        return _raw_state[key] is not None
    kernel = {"candidates": _raw_kernel, "carry": _carry_kernel, "checks": _check_kernels,
              "solve": _solve_kernel}[stage]
    return kernel() is not None


_STAGES = {"candidates": "kernel", "carry": "carry", "checks": "checks", "solve": "solve"}
"""The key of each stage's compiled kernel in ``_raw_state``."""


def family_constants(arm: Robot, plan: Plan) -> tuple[int, FloatArray] | None:
    """The compiled family and constants of the nominal arm, or None (NumPy path)."""
    code = closed_form_compiled.family_code(plan)
    if code is None or _raw_kernel() is None:
        return None
    return code, closed_form_compiled.constants(plan, np.asarray(arm.qlim))


# ---------------------------------------------------------------------- raw candidates


def _raw_range(family: int, c: Any, T: Any, q_near: Any, has_near: bool, cand: Any,
               valid: Any, codes: Any, delicate: Any) -> None:  # pragma: no cover - numba
    """Every branch of every pose, also those that do not exist (clamped): the closed
    form's compiled candidates."""
    q_ref = np.zeros(6)
    for n in range(T.shape[0]):
        if has_near:
            for j in range(6):
                q_ref[j] = q_near[n, j]
        delicate[n] = _candidates(family, c, T, n, q_ref, cand[n], valid[n], codes[n])


_candidates: Any = None
_raw_state: dict[str, Any] = {}


def _raw_kernel() -> Any:
    """The compiled raw-candidate loop, or None without numba."""
    if "kernel" in _raw_state:
        return _raw_state["kernel"]
    numba = _kernels.numba_module()
    compiled = None
    if numba is not None and closed_form_compiled.kernel() is not None:
        global _candidates
        _candidates = closed_form_compiled._candidates  # compiled by its kernel()
        compiled = numba.njit(cache=True, nogil=True)(_raw_range)
    _raw_state["kernel"] = compiled
    return compiled


def nominal_candidates(setup: _Setup, T: FloatArray, near: FloatArray | None) -> tuple[
        FloatArray, BoolArray, npt.NDArray[np.int64], BoolArray]:
    """:func:`dhkin.ik.calibrated.reference.nominal_candidates`, compiled (:func:`_raw_range`;
    the nominal arm's family must be compiled: ``setup.compiled``)."""
    assert setup.compiled is not None
    N = T.shape[0]
    code, constants = setup.compiled
    cand = np.full((N, 8, 6), np.nan)
    valid = np.zeros((N, 8), dtype=np.bool_)
    codes = np.zeros((N, 8), dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    has_near = near is not None
    _raw_kernel()(code, constants, np.ascontiguousarray(T),
                  np.ascontiguousarray(near) if has_near else np.zeros((1, 6)), has_near,
                  cand, valid, codes, delicate)
    return cand, valid, codes, delicate


# ---------------------------------------------------------------------- carrying and certifying


def carry(robot: Robot, setup: _Setup, T: FloatArray, cand: FloatArray, valid: BoolArray,
          delicate: BoolArray) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64],
                                        FloatArray]:
    """:func:`dhkin.ik.calibrated.reference.carry`, compiled: one pass (:func:`_carry_range`)."""
    kernel = _carry_kernel()
    N, m, n = cand.shape
    x = np.empty((N, m, n))
    errors = np.empty((N, m))
    why = np.empty(N, dtype=np.int64)
    missed = np.empty(N)
    bound = SINGULAR_FACTOR * setup.margin
    kernel(np.ascontiguousarray(T), np.ascontiguousarray(cand), valid, delicate, setup.revolute,
           general6r.NEWTON_STEPS, general6r.CONVERGED_TOL * setup.size, general6r.STALL_STEPS,
           general6r.STALL_RATIO, general6r.NEWTON_DAMPING, general6r.ACCEPT_TOL * setup.size,
           STEP_LIMIT, bound * bound, SEPARATION, MARGIN_FACTOR, setup.margin,
           robot._chain.packed, setup.nominal.robot._chain.packed, x, errors, why, missed)
    return x, errors, why, missed


def _carry_range(T: Any, cand: Any, valid: Any, delicate: Any, revolute: Any,
                 steps: int, converged: float, stall_steps: int, stall_ratio: float,
                 damping: float, accept: float, step_limit: float, bound_sq: float,
                 separation: float, margin_factor: float, margin: float, chain: Any,
                 nominal_chain: Any, x: Any, errors: Any, why: Any,
                 missed: Any) -> None:  # pragma: no cover - numba
    """:func:`~dhkin.ik.calibrated.reference.carry`: the rows of all poses gathered, Newton
    on the true arm (``chain``, packed) from the nominal solutions (:func:`_carry_rows`),
    the missing branches' miss on the nominal arm (``nominal_chain``) at their clamped
    candidates and after the descent from them (:func:`_descend_rows`), then the
    certificate pose after pose (the Cholesky and duplicate tests of :func:`_psd_range` and
    :func:`_together_range`)."""
    N, m, n = cand.shape
    # gather: rows carried on the true arm, and rows of missing branches (nominal arm)
    carried = 0
    absent = 0
    finite_rows = np.empty((N, m), dtype=np.bool_)
    for k in range(N):
        for s in range(m):
            finite = True
            for j in range(n):
                finite = finite and cand[k, s, j] - cand[k, s, j] == 0.0
            finite_rows[k, s] = finite
            valid[k, s] = valid[k, s] and finite
            errors[k, s] = np.inf
            for j in range(n):
                x[k, s, j] = np.nan
            if finite:
                if valid[k, s]:
                    carried += 1
                else:
                    absent += 1
    rows, targets = np.empty((carried, n)), np.empty((carried, 4, 4))
    owner = np.empty(carried, dtype=np.int64)
    slot = np.empty(carried, dtype=np.int64)
    gaps, gap_targets = np.empty((absent, n)), np.empty((absent, 4, 4))
    gap_owner = np.empty(absent, dtype=np.int64)
    a = 0
    b = 0
    for k in range(N):
        for s in range(m):
            if not finite_rows[k, s]:
                continue
            if valid[k, s]:
                for j in range(n):
                    rows[a, j] = cand[k, s, j]
                for i in range(4):
                    for j in range(4):
                        targets[a, i, j] = T[k, i, j]
                owner[a], slot[a] = k, s
                a += 1
            else:
                for j in range(n):
                    gaps[b, j] = cand[k, s, j]
                for i in range(4):
                    for j in range(4):
                        gap_targets[b, i, j] = T[k, i, j]
                gap_owner[b] = k
                b += 1
    found, jacobians = np.empty(carried), np.empty((carried, 6, n))
    conditioned = np.empty(carried, dtype=np.bool_)  # (the Cholesky test of _psd_range)
    _carry_rows(targets, rows, chain, steps, converged, stall_steps, stall_ratio, damping,
                bound_sq, found, jacobians, conditioned)
    # the missing branches' clamp miss, and a few damped steps down the nominal residual
    # from it (reference.DESCENT_STEPS)
    gap_found, descended, down = np.empty(absent), gaps.copy(), np.empty(absent)
    _descend_rows(gap_targets, descended, nominal_chain, gap_found, down)
    # those below the global bound: against their own, SINGULAR_FACTOR × the local margin
    J, work, q, pose = np.empty((6, n)), np.empty((n, 6)), np.empty(n), np.empty((1, 4, 4))
    factor_sq = bound_sq / (margin * margin) if margin > 0.0 else 0.0
    for r in range(carried):
        if conditioned[r]:
            continue
        for j in range(n):
            q[j] = rows[r, j]
        write_pose(pose[0], jacobian(q, nominal_chain, J, work))
        local = pose_distance(jacobian(q, chain, J, work), pose, 0) + MARGIN_RADIUS * margin
        _psd(jacobians[r:r + 1], factor_sq * local * local, conditioned[r:r + 1])
    for k in range(N):
        why[k] = DELICATE if delicate[k] else 0
        missed[k] = np.inf
    for r in range(carried):
        k, s = owner[r], slot[r]
        step = 0.0
        for j in range(n):
            x[k, s, j] = rows[r, j]
            step = max(step, abs(rows[r, j] - cand[k, s, j]))
        errors[k, s] = found[r]
        if not found[r] < accept:
            why[k] |= UNCONVERGED
        elif not step <= step_limit:
            why[k] |= FAR
        elif not conditioned[r]:
            why[k] |= ILL
    together = np.empty(N, dtype=np.bool_)
    _together(x, valid, revolute, separation, together)
    for k in range(N):
        if together[k]:
            why[k] |= TOGETHER
    # the missing branches: each against its own margin δ(q_c) + MARGIN_RADIUS ε (reference)
    for r in range(absent):
        k = gap_owner[r]
        lower = down[r] < gap_found[r]  # (inf where the descent ran off)
        best = down[r] if lower else gap_found[r]
        missed[k] = min(missed[k], best)
        for j in range(n):
            q[j] = descended[r, j] if lower else gaps[r, j]
        write_pose(pose[0], jacobian(q, nominal_chain, J, work))
        local = pose_distance(jacobian(q, chain, J, work), pose, 0) + MARGIN_RADIUS * margin
        if best <= margin_factor * local:
            why[k] |= NEAR_MISS




def _links(q: Any, packed: Any, links: Any) -> None:  # pragma: no cover - numba
    """d, cos θ and sin θ of each joint of a 6-joint packed chain at ``q`` (6,) into
    ``links`` (6, 3) (:func:`~dhkin._compiled.chain.joint_link`): the twelve sines and
    cosines of an evaluation in one loop of their own, where the processor overlaps them
    (inside the recurrence each waits for the frame before it: measured, 0.36 against
    0.60 µs per forward kinematics of a UR10)."""
    for j in range(6):
        d, theta = joint_link(packed, j, q[j])
        links[j, 0] = d
        links[j, 1] = math.cos(theta)
        links[j, 2] = math.sin(theta)


def _frame(packed: Any, links: Any) -> Any:  # pragma: no cover - numba
    """The tool frame of a packed 6-joint chain at the joints' d, cos θ, sin θ in ``links``
    (6, 3) (:func:`_links` or :func:`_turn_links`), without its Jacobian: the frame of
    :func:`_chain_at` (the same operations, so the same bits)."""
    frame = base_frame(packed)
    for j in range(6):
        frame = apply_joint_at(frame, packed, j, links[j, 0], links[j, 1], links[j, 2])
    if packed[1] == 1.0:
        frame = apply_tool(frame, packed)
    return frame


def _turn_links(q: Any, previous: Any, packed: Any, links: Any) -> None:  # pragma: no cover
    r"""``links`` (6, 3) of :func:`_links` moved from the joint values ``previous`` (6,) to
    ``q`` (6,) without a sine or cosine where a revolute joint moved by at most
    :data:`TURN_BOUND`: with δ = q − previous (exact, the two are that close),
    :math:`\cos(\theta + \delta) = c - (c h + s \sin\delta)`,
    :math:`\sin(\theta + \delta) = s + (c \sin\delta - s h)`, h = 1 − cos δ, both by
    their series (to δ⁴ and δ⁵: below 1e-21 at |δ| ≤ 1e-3), so each value is within a few
    units in the last place of the sine and cosine themselves; a larger move takes
    :func:`_links`'s. The Newton steps after the first move the joints by 1e-6 and less."""
    for j in range(6):
        delta = q[j] - previous[j]
        if packed[LINKS + 6 * j + KIND] == PRISMATIC or not abs(delta) <= TURN_BOUND:
            d, theta = joint_link(packed, j, q[j])
            links[j, 0] = d
            links[j, 1] = math.cos(theta)
            links[j, 2] = math.sin(theta)
            continue
        square = delta * delta
        sine = delta * (1.0 - square / 6.0 * (1.0 - square / 20.0))
        versine = 0.5 * square * (1.0 - square / 12.0)
        c, s = links[j, 1], links[j, 2]
        links[j, 1] = c - (c * versine + s * sine)
        links[j, 2] = s + (c * sine - s * versine)


def _chain_at(packed: Any, J: Any, work: Any, links: Any) -> Any:  # pragma: no cover - numba
    """:func:`~dhkin._compiled.chain.jacobian` of a 6-joint chain in one pass: the tool
    frame, its Jacobian into ``J`` (6, 6) and each joint's z and o into ``work`` (6, 6), at
    the joints' d, cos θ, sin θ in ``links`` (6, 3) (:func:`_links`, or :func:`_turn_links`
    after a step): the same operations as :func:`~dhkin._compiled.chain.jacobian` (so the
    same bits from the same sines), with the sines and cosines out of the recurrence (0.45
    instead of 0.71 µs per evaluation, UR10)."""
    modified = packed[0] == 1.0
    frame = base_frame(packed)
    for j in range(6):
        if not modified:
            for r in range(3):
                work[j, r] = frame[6 + r]
                work[j, 3 + r] = frame[9 + r]
        frame = apply_joint_at(frame, packed, j, links[j, 0], links[j, 1], links[j, 2])
        if modified:
            for r in range(3):
                work[j, r] = frame[6 + r]
                work[j, 3 + r] = frame[9 + r]
    if packed[1] == 1.0:
        frame = apply_tool(frame, packed)
    jacobian_columns(frame, packed, work, J, 6)
    return frame


def _size(e0: float, e1: float, e2: float, e3: float, e4: float,
          e5: float) -> float:  # pragma: no cover - numba
    """|e_p| + |e_R| of a pose error twist [m + rad], as :func:`dhkin.ik.polish.newton_polish`."""
    return math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) + math.sqrt(e3 * e3 + e4 * e4 + e5 * e5)


def _damped_step(J: Any, e: Any, damping: float, A: Any, q: Any) -> bool:  # pragma: no cover
    r"""One step :math:`\Delta q = J^T (J J^T + \mu I)^{-1} e` of a (6, 6) ``J``, μ =
    ``damping`` × trace(J Jᵀ), added to ``q`` (6,) where every entry of it is finite
    (returns whether it was): the step of :func:`dhkin.ik.polish.newton_polish` (its
    compiled loop's operations in its order, without joint limits), in ``A`` (6, 6) and
    ``e`` (6,: overwritten), no allocation."""
    trace = 0.0
    for r in range(6):
        for j in range(6):
            trace += J[r, j] * J[r, j]
    mu = damping * trace
    for r in range(6):
        for c in range(r + 1):
            total = 0.0
            for i in range(6):
                total += J[r, i] * J[c, i]
            A[r, c] = total
        A[r, r] += mu
    # Cholesky A = L Lᵀ in the lower triangle (a pivot that is not positive: 1e-300)
    for c in range(6):
        total = A[c, c]
        for k in range(c):
            total -= A[c, k] * A[c, k]
        diagonal = math.sqrt(total) if total > 0.0 else 1e-300
        A[c, c] = diagonal
        for r in range(c + 1, 6):
            total = A[r, c]
            for k in range(c):
                total -= A[r, k] * A[c, k]
            A[r, c] = total / diagonal
    for r in range(6):
        total = e[r]
        for k in range(r):
            total -= A[r, k] * e[k]
        e[r] = total / A[r, r]
    for r in range(5, -1, -1):
        total = e[r]
        for k in range(r + 1, 6):
            total -= A[k, r] * e[k]
        e[r] = total / A[r, r]
    finite = True
    for i in range(6):
        step = 0.0
        for r in range(6):
            step += J[r, i] * e[r]
        A[0, i] = q[i] + step  # row 0 of A is free once the solves are done
        finite = finite and A[0, i] - A[0, i] == 0.0
    if finite:
        for i in range(6):
            q[i] = A[0, i]
    return finite


TURN_BOUND = 1e-3
"""The largest move [rad] of a revolute joint between two evaluations of the carry whose
sine and cosine :func:`_turn_links` advances by series instead of computing them."""
PIVOT_FLOOR = 1e-6
"""A pivot of :func:`_newton_step`'s elimination below this × the largest entry of J
sends the step to :func:`_damped_step`: only near a singular J does the damping of
:func:`dhkin.ik.polish.newton_polish` (1e-14 × trace(J Jᵀ)) change the step by more than
rounding."""


def _newton_step(J: Any, e: Any, damping: float, A: Any, G: Any,
                 q: Any) -> bool:  # pragma: no cover - numba
    r"""The Newton step :math:`\Delta q = J^{-1} e` of a (6, 6) ``J`` by Gaussian
    elimination with partial pivoting on ``A`` = [J | e] (6, 7), added to ``q`` (6,)
    where it is finite (returns whether it was), no allocation: a third of the work of
    the damped normal equations of :func:`_damped_step`, whose step it is up to rounding
    (relative :math:`\mu / \sigma_{min}^2`, μ = ``damping`` × trace(J Jᵀ), 1e-14 of it);
    where a pivot falls below :data:`PIVOT_FLOOR` × the largest entry of J (near a
    singular J, where the damping keeps the step finite) it is :func:`_damped_step`'s, in
    ``G`` (6, 6)."""
    largest = 0.0
    for r in range(6):
        for c in range(6):
            A[r, c] = J[r, c]
            largest = max(largest, abs(J[r, c]))
        A[r, 6] = e[r]
    floor = PIVOT_FLOOR * largest
    for c in range(6):
        pivot = c
        for r in range(c + 1, 6):
            if abs(A[r, c]) > abs(A[pivot, c]):
                pivot = r
        if not abs(A[pivot, c]) > floor:
            return _damped_step(J, e, damping, G, q)
        if pivot != c:
            for k in range(c, 7):
                A[c, k], A[pivot, k] = A[pivot, k], A[c, k]
        inverse = 1.0 / A[c, c]
        for r in range(c + 1, 6):
            factor = A[r, c] * inverse
            if factor != 0.0:
                for k in range(c + 1, 7):
                    A[r, k] -= factor * A[c, k]
    finite = True
    for r in range(5, -1, -1):
        total = A[r, 6]
        for k in range(r + 1, 6):
            total -= A[r, k] * A[k, 6]
        A[r, 6] = total / A[r, r]
        finite = finite and A[r, 6] - A[r, 6] == 0.0
    if finite:
        for i in range(6):
            q[i] += A[i, 6]
    return finite


def _carry_rows(targets: Any, rows: Any, chain: Any, steps: int, converged: float,
                stall_steps: int, stall_ratio: float, damping: float, bound_sq: float,
                found: Any, jacobians: Any,
                conditioned: Any) -> None:  # pragma: no cover - numba
    """Newton on the true arm (``chain``, packed) from each row of ``rows`` (K, 6) towards
    ``targets`` (K, 4, 4), in place: the carry of :func:`_carry_range`, specialised to a
    6-joint chain. The iteration of :func:`dhkin.ik.polish.newton_polish` (its stopping
    rules, damping and step, operation for operation its compiled loop's, so the same
    rows, errors and Jacobians to the bit), with each evaluation's frame and Jacobian in
    one pass (each joint's sine and cosine once) and the pose error from that frame, the
    step by :func:`_newton_step`, and no allocation per row: ``found`` (K,) the pose
    errors (inf where not finite), ``jacobians`` (K, 6, 6) the Jacobian at the last
    evaluation, and ``conditioned`` (K,) the certificate's conditioning test on it while it
    is at hand: JᵀJ − ``bound_sq`` I positive definite (the Cholesky of :func:`_psd_range`,
    the same operations)."""
    J, work, A, G = np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 7)), np.empty((6, 6))
    e, q, before, links = np.empty(6), np.empty(6), np.empty(6), np.empty((6, 3))
    for k in range(rows.shape[0]):
        for j in range(6):
            q[j] = rows[k, j]
        previous = np.inf
        size = np.inf
        _links(q, chain, links)
        for step in range(steps + 1):
            frame = _chain_at(chain, J, work, links)
            e[0], e[1], e[2], e[3], e[4], e[5] = pose_error(frame, targets, k)
            size = _size(e[0], e[1], e[2], e[3], e[4], e[5])
            moving = size > converged
            if step >= stall_steps:  # not converging: a spurious root, or stagnation
                moving = moving and size < STALL_ERROR and size < stall_ratio * previous
            previous = size
            if step == steps or not moving:
                break
            for j in range(6):
                before[j] = q[j]
            if _newton_step(J, e, damping, A, G, q):
                _turn_links(q, before, chain, links)
        for j in range(6):
            rows[k, j] = q[j]
        found[k] = size if size - size == 0.0 else np.inf
        for r in range(6):
            for j in range(6):
                jacobians[k, r, j] = J[r, j]
        for i in range(6):
            for j in range(i + 1):
                total = 0.0
                for r in range(6):
                    total += J[r, i] * J[r, j]
                G[i, j] = total
            G[i, i] -= bound_sq
        conditioned[k] = cholesky(G, 6)


def _descend_rows(targets: Any, rows: Any, chain: Any, clamp: Any,
                  down: Any) -> None:  # pragma: no cover - numba
    """The missing branches of :func:`_carry_range`: the nominal arm's (``chain``, packed)
    pose error at each clamped candidate of ``rows`` (K, 6) against ``targets`` (K, 4, 4)
    into ``clamp`` (K,), then :data:`~dhkin.ik.calibrated.reference.DESCENT_STEPS` damped
    steps (:data:`~dhkin.ik.calibrated.reference.DESCENT_DAMPING`) down that residual, in
    place on ``rows``, their errors into ``down`` (K,; inf where not finite): what
    :func:`~dhkin.ik.calibrated.reference.closest_approach` and
    :func:`~dhkin.ik.calibrated.reference.descend` compute (Newton's rules with
    ``converged`` 0, ``stall_ratio`` 1), the clamp's error being the descent's first
    evaluation, and the last evaluation the frame alone (its Jacobian is not read)."""
    J, work, A, e, q = np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6)), np.empty(6), \
        np.empty(6)
    links = np.empty((6, 3))
    for k in range(rows.shape[0]):
        for j in range(6):
            q[j] = rows[k, j]
        previous = np.inf
        size = np.inf
        for step in range(DESCENT_STEPS + 1):
            _links(q, chain, links)  # (damped steps: larger moves than _turn_links is for)
            frame = (_frame(chain, links) if step == DESCENT_STEPS
                     else _chain_at(chain, J, work, links))
            e[0], e[1], e[2], e[3], e[4], e[5] = pose_error(frame, targets, k)
            size = _size(e[0], e[1], e[2], e[3], e[4], e[5])
            if step == 0:
                clamp[k] = size if size - size == 0.0 else np.inf
            moving = size > 0.0
            if step >= DESCENT_STEPS:
                moving = moving and size < STALL_ERROR and size < previous
            previous = size
            if step == DESCENT_STEPS or not moving:
                break
            _damped_step(J, e, DESCENT_DAMPING, A, q)
        for j in range(6):
            rows[k, j] = q[j]
        down[k] = size if size - size == 0.0 else np.inf


_psd: Any = None
_together: Any = None
_CARRY = ("_carry_rows", "_descend_rows")
"""The carry's loops, compiled for :func:`_carry_range` (:func:`_carry_kernel`)."""
_CARRY_INLINE = ("_links", "_turn_links", "_chain_at", "_frame", "_size", "_damped_step",
                 "_newton_step")
"""Their per-row pieces, inlined into them (a call passing arrays costs reference counting
on each: :data:`dhkin._compiled.chain.INLINE`)."""


def _carry_kernel() -> Any:
    """The compiled :func:`_carry_range`, or None (no numba, or no compiled kernels yet in
    this process: as :func:`dhkin.ik.polish.newton_polish`)."""
    if "carry" in _raw_state:
        return _raw_state["carry"]
    if not any(map(_kernels.ready, ("numeric", "general-6r", "closed-form"))):
        return None
    checks = _check_kernels()
    compiled = None
    if checks is not None:
        global _psd, _together
        _psd, _together = checks[0], checks[1]
        compile_functions(globals(), _CARRY_INLINE, nogil=True, inline="always")
        compile_functions(globals(), _CARRY, nogil=True)
        compiled = _kernels.numba_module().njit(cache=True, nogil=True)(_carry_range)
    _raw_state["carry"] = compiled
    return compiled


def well_conditioned(J: FloatArray, bound: float) -> BoolArray:
    """:func:`dhkin.ik.calibrated.reference.well_conditioned`, compiled: σ_min(J) ≥ b
    exactly when JᵀJ − b²I is positive semidefinite, a Cholesky factorization per matrix
    (:func:`_psd_range`), not an SVD."""
    if J.shape[0] == 0:
        return np.ones(0, dtype=bool)
    out = np.empty(J.shape[0], dtype=np.bool_)
    _check_kernels()[0](np.ascontiguousarray(J), bound * bound, out)
    return out


def converged_together(x: FloatArray, valid: BoolArray, revolute: BoolArray) -> BoolArray:
    """:func:`dhkin.ik.calibrated.reference.converged_together`, compiled
    (:func:`_together_range`)."""
    out = np.empty(x.shape[0], dtype=np.bool_)
    _check_kernels()[1](np.ascontiguousarray(x), np.ascontiguousarray(valid), revolute,
                        SEPARATION, out)
    return out


def _psd_range(J: Any, bound_sq: float, out: Any) -> None:  # pragma: no cover - numba
    """out[k]: JᵀJ − bound_sq·I of J[k] is positive semidefinite (Cholesky, in place)."""
    n = J.shape[2]
    A = np.empty((n, n))
    for k in range(J.shape[0]):
        for i in range(n):
            for j in range(i + 1):
                total = 0.0
                for r in range(J.shape[1]):
                    total += J[k, r, i] * J[k, r, j]
                A[i, j] = total
            A[i, i] -= bound_sq
        out[k] = cholesky(A, n)


def _together_range(x: Any, valid: Any, revolute: Any, separation: float,
                    out: Any) -> None:  # pragma: no cover - numba
    """out[n]: two valid rows of x[n] closer than ``separation`` in every joint."""
    N, m, n = x.shape
    two_pi = 2.0 * np.pi
    for k in range(N):
        found = False
        for a in range(m):
            if not valid[k, a] or found:
                continue
            for b in range(a + 1, m):
                if not valid[k, b]:
                    continue
                close = True
                for j in range(n):
                    d = x[k, a, j] - x[k, b, j]
                    if revolute[j]:
                        d -= two_pi * np.round(d / two_pi)
                    if not abs(d) < separation:
                        close = False
                        break
                if close:
                    found = True
                    break
        out[k] = found


def _tidy_range(x: Any, error: Any, valid: Any, codes: Any, near: Any, has_near: bool,
                limits: bool, revolute: Any, low: Any, high: Any, limited: bool, out_q: Any,
                out_error: Any, out_inside: Any, out_keep: Any, out_codes: Any,
                count: Any) -> None:  # pragma: no cover - numba
    """:func:`~dhkin.ik.calibrated.reference.tidy`, pose after pose: general6r._wrap, the
    turn nearest q_near, the limits, a stable sort by key."""
    N, m, n = x.shape
    two_pi = 2.0 * np.pi
    q = np.empty((m, n))
    key = np.empty(m)
    inside = np.empty(m, dtype=np.bool_)
    for k in range(N):
        for s in range(m):
            ins = True
            for j in range(n):
                value = x[k, s, j] if valid[k, s] else 0.0
                if revolute[j]:
                    wrapped = np.pi - (np.pi - value) % two_pi
                    best = wrapped
                    if limited:
                        for turn in (0.0, two_pi, -two_pi):
                            shifted = wrapped + turn
                            if low[j] <= shifted <= high[j]:
                                best = shifted
                                break
                    value = best
                    if has_near:  # the turn nearest q_near within the limits
                        value = nearest_turn(value, near[k, j], low[j], high[j])
                q[s, j] = value
                if not (low[j] <= value <= high[j]):
                    ins = False
            inside[s] = valid[k, s] and ins
            kept = inside[s] if limits else valid[k, s]
            if not kept:
                key[s] = np.inf
            elif has_near:
                total = 0.0
                for j in range(n):
                    total += (q[s, j] - near[k, j]) ** 2
                key[s] = np.sqrt(total)
            else:
                key[s] = s
        used = 0
        for _ in range(m):
            chosen = -1
            for s in range(m):  # the smallest key, the first of equal ones (stable)
                if key[s] < np.inf and (chosen < 0 or key[s] < key[chosen]):
                    chosen = s
            if chosen < 0:
                break
            for j in range(n):
                out_q[k, used, j] = q[chosen, j]
            out_error[k, used] = error[k, chosen]
            out_inside[k, used] = inside[chosen]
            out_keep[k, used] = True
            out_codes[k, used] = codes[k, chosen]
            key[chosen] = np.inf
            used += 1
        count[k] = used
        for s in range(used, m):
            for j in range(n):
                out_q[k, s, j] = np.nan
            out_error[k, s] = np.nan
            out_inside[k, s] = False
            out_keep[k, s] = False
            out_codes[k, s] = codes[k, s]


def _check_kernels() -> Any:
    """The compiled certificate checks (Cholesky test, duplicate test) and :func:`tidy`,
    or None."""
    if "checks" in _raw_state:
        return _raw_state["checks"]
    numba = _kernels.numba_module() if _raw_kernel() is not None else None
    compiled = None
    if numba is not None:
        compiled = compile_functions(globals(), ("_psd_range", "_together_range", "_tidy_range"),
                                     nogil=True)
    _raw_state["checks"] = compiled
    return compiled


def tidy(robot: Robot, setup: _Setup, x: FloatArray, error: FloatArray, valid: BoolArray,
         codes: npt.NDArray[np.int64], near: FloatArray | None, limits: bool) -> tuple[
        FloatArray, FloatArray, BoolArray, BoolArray, npt.NDArray[np.int64]]:
    """:func:`dhkin.ik.calibrated.reference.tidy`, compiled: one pass per pose
    (:func:`_tidy_range`)."""
    N, m, n = x.shape
    low, high, limited = setup.limits
    out_q, out_error = np.empty((N, m, n)), np.empty((N, m))
    out_inside, out_keep = np.empty((N, m), dtype=np.bool_), np.empty((N, m), dtype=np.bool_)
    out_codes = np.empty((N, m), dtype=np.int64)
    count = np.empty(N, dtype=np.int64)
    _check_kernels()[2](x, error, valid, codes,
                        _NO_NEAR if near is None else np.ascontiguousarray(near),
                        near is not None, limits, setup.revolute, low, high, limited, out_q,
                        out_error, out_inside, out_keep, out_codes, count)
    width = int(count.max(initial=0))
    return (out_q[:, :width], out_error[:, :width], out_inside[:, :width],
            out_keep[:, :width], out_codes[:, :width])


# ---------------------------------------------------------------------- the whole pass


def pack(robot: Robot, arm: Robot, margin: float, size: float) -> tuple[FloatArray, IntArray]:
    """The constants of :func:`_solve_range` of a true ``robot`` and its nominal ``arm``,
    packed into one float and one integer array (:data:`PACKED`), so that a call passes 8
    arguments, not 30 (numba's dispatch costs per argument: one pose per call)."""
    true, nominal = polish_constants(robot), polish_constants(arm)
    low, high = (np.asarray(limit, dtype=float) for limit in robot.qlim)
    bound = SINGULAR_FACTOR * margin
    floats = np.concatenate([
        true.links.ravel(), nominal.links.ravel(), true.base.ravel(), true.tool.ravel(),
        nominal.base.ravel(), nominal.tool.ravel(), low, high,
        [general6r.CONVERGED_TOL * size, general6r.STALL_RATIO, general6r.NEWTON_DAMPING,
         general6r.ACCEPT_TOL * size, STEP_LIMIT, bound * bound, SEPARATION,
         MARGIN_FACTOR, margin], robot._chain.packed, arm._chain.packed])
    revolute = [kind == "R" for kind in robot.kinds]
    limited = bool(np.any(np.isfinite(low) | np.isfinite(high)))
    ints = np.concatenate([true.kinds, nominal.kinds, np.array(revolute, dtype=np.int64),
                           [int(true.modified), int(nominal.modified), general6r.NEWTON_STEPS,
                            general6r.STALL_STEPS, int(limited)]]).astype(np.int64)
    assert floats.shape == (_FLOATS,)
    assert ints.shape == (_INTS,)
    return np.ascontiguousarray(floats), np.ascontiguousarray(ints)


_FLOATS = 2 * 30 + 4 * 16 + 2 * 6 + 9 + 2 * 70
_INTS = 3 * 6 + 5
PACKED = ("floats: links of the true and the nominal arm (6, 5) each, base and tool of the "
          "true arm, of the nominal arm (4, 4) each, lower and upper limits (6,) each, then "
          "converged, stall ratio, damping, accept, step limit, bound², separation, margin "
          "factor, ε, then the packed chains (70,) of the true and the nominal arm; "
          "ints: kinds of the true and nominal arm, revolute (6,) each, then the two "
          "conventions (1: modified), steps, stall steps, limited")
"""The layout of :func:`pack`."""


def solve_pass(robot: Robot, setup: _Setup, T: FloatArray, near: FloatArray | None,
               limits: bool) -> tuple[Any, ...]:
    """:func:`nominal_candidates`, :func:`carry` and :func:`tidy` (of the certified poses) in
    one compiled call (:func:`_solve_range`): q, error, within limits, valid, codes (N, w),
    count (N,), the nominal valid (N, 8), why (N,), missed (N,). The nominal arm's family
    must be compiled (``setup.compiled``) and :func:`runs` ``("solve")``."""
    kernel = _solve_kernel()
    code, constants = setup.compiled  # type: ignore[misc]
    floats, ints = setup.packed
    out = kernel[T.shape[0] > CHUNK](code, constants, floats, ints, T if T.flags.c_contiguous
                                     else np.ascontiguousarray(T),
                                     _NO_NEAR if near is None else np.ascontiguousarray(near),
                                     near is not None, limits)
    q, error, inside, keep, codes, count, valid, why, missed = out
    width = int(count.max(initial=0))
    if width == q.shape[1]:
        return out
    return (q[:, :width], error[:, :width], inside[:, :width], keep[:, :width],
            codes[:, :width], count, valid, why, missed)


def _solve_range(family: int, c: Any, floats: Any, ints: Any, T: Any, near: Any,
                 has_near: bool, limits: bool) -> Any:  # pragma: no cover - numba
    """:func:`_raw_range`, :func:`_carry_range` and :func:`_tidy_range` in one call, the
    constants unpacked from :func:`pack`."""
    N = T.shape[0]
    low, high = floats[124:130].copy(), floats[130:136].copy()
    converged, stall_ratio, damping, accept = floats[136], floats[137], floats[138], floats[139]
    step_limit, bound_sq, separation, margin_factor = floats[140], floats[141], floats[142], \
        floats[143]
    margin = floats[144]
    chain, nominal_chain = floats[145:215].copy(), floats[215:285].copy()
    revolute = ints[12:18] != 0
    steps, stall_steps, limited = ints[20], ints[21], ints[22] != 0
    cand = np.full((N, 8, 6), np.nan)
    valid = np.zeros((N, 8), dtype=np.bool_)
    codes = np.zeros((N, 8), dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    _raw_nb(family, c, T, near, has_near, cand, valid, codes, delicate)
    x, errors = np.empty((N, 8, 6)), np.empty((N, 8))
    why, missed = np.empty(N, dtype=np.int64), np.empty(N)
    _carry_nb(T, cand, valid, delicate, revolute, steps, converged, stall_steps, stall_ratio,
              damping, accept, step_limit, bound_sq, separation, margin_factor, margin, chain,
              nominal_chain, x, errors, why, missed)
    certified = valid.copy()
    for k in range(N):
        if why[k] != 0:
            for s in range(8):
                certified[k, s] = False
    out_q, out_error = np.empty((N, 8, 6)), np.empty((N, 8))
    out_inside, out_keep = np.empty((N, 8), dtype=np.bool_), np.empty((N, 8), dtype=np.bool_)
    out_codes, count = np.empty((N, 8), dtype=np.int64), np.empty(N, dtype=np.int64)
    _tidy_nb(x, errors, certified, codes, near, has_near, limits, revolute, low, high, limited,
             out_q, out_error, out_inside, out_keep, out_codes, count)
    return out_q, out_error, out_inside, out_keep, out_codes, count, valid, why, missed



def _solve_batch(family: int, c: Any, floats: Any, ints: Any, T: Any, near: Any,
                 has_near: bool, limits: bool) -> Any:  # pragma: no cover - numba
    """:func:`_solve_range` in chunks of :data:`CHUNK` poses spread over the threads."""
    N = T.shape[0]
    out_q, out_error = np.empty((N, 8, 6)), np.empty((N, 8))
    out_inside, out_keep = np.empty((N, 8), dtype=np.bool_), np.empty((N, 8), dtype=np.bool_)
    out_codes, count = np.empty((N, 8), dtype=np.int64), np.empty(N, dtype=np.int64)
    valid, why = np.empty((N, 8), dtype=np.bool_), np.empty(N, dtype=np.int64)
    missed = np.empty(N)
    chunks = (N + CHUNK - 1) // CHUNK
    for k in prange(chunks):
        a, b = k * CHUNK, min(N, (k + 1) * CHUNK)
        part = _solve_nb(family, c, floats, ints, T[a:b], near[a:b] if has_near else near,
                         has_near, limits)
        out_q[a:b], out_error[a:b], out_inside[a:b], out_keep[a:b] = part[0], part[1], part[2], \
            part[3]
        out_codes[a:b], count[a:b], valid[a:b], why[a:b], missed[a:b] = part[4], part[5], \
            part[6], part[7], part[8]
    return out_q, out_error, out_inside, out_keep, out_codes, count, valid, why, missed


ONE_ERROR, ONE_INSIDE, ONE_CODES, ONE_SIZE = 48, 56, 64, 72
"""The layout of :func:`_solve_one`'s ``out``: q (8, 6), then the errors (8,), within the
limits (8,: 1.0 or 0.0) and the nominal branch codes (8,) of the m solutions."""
ONE_CODE_BITS = 6
"""Bits of each branch code in :func:`_solve_one`'s status (codes of up to 6 label pairs):
m in bits 0–3, then the m codes, so that the status is the key of the result's labels."""


def _solve_one(family: int, c: Any, floats: Any, ints: Any, T: Any, near: Any,
               has_near: bool, limits: bool, out: Any) -> int:  # pragma: no cover - numba
    """One pose ``T`` (4, 4) by :func:`_solve_range`, for the one-pose call
    (:func:`dhkin.ik.calibrated.solve_one`): writes the m solutions into ``out``
    (:data:`ONE_SIZE`) and returns its status, m and their branch codes
    (:data:`ONE_CODE_BITS`); or -1 where the pose is for the general path, which
    checks, explains or hands it on: not finite, not rigid to
    :data:`~dhkin.tolerances.RIGID_TOL`, a translation beyond
    :data:`~dhkin._validate.MAX_LENGTH`, ``q_near`` not finite, uncertified (any bit of
    ``why``) or no solution (the general path says why)."""
    if not is_rigid(T.reshape((1, 4, 4)), 0, RIGID_TOL):
        return -1
    for i in range(3):
        if not abs(T[i, 3]) <= MAX_LENGTH:
            return -1
    if has_near:
        for j in range(6):
            if not math.isfinite(near[j]):
                return -1
    q, error, inside, _keep, codes, count, _valid, why, _missed = _solve_nb(
        family, c, floats, ints, T.reshape((1, 4, 4)), near.reshape((1, 6)), has_near, limits)
    m = count[0]
    if why[0] != 0 or m == 0:
        return -1
    status = m
    for s in range(m):
        for j in range(6):
            out[6 * s + j] = q[0, s, j]
        out[ONE_ERROR + s] = error[0, s]
        out[ONE_INSIDE + s] = 1.0 if inside[0, s] else 0.0
        out[ONE_CODES + s] = codes[0, s]
        status |= codes[0, s] << (4 + ONE_CODE_BITS * s)
    return status


def solve_one(setup: _Setup, T: FloatArray, near: FloatArray, has_near: bool,
              limits: bool) -> tuple[int, FloatArray]:
    """:func:`_solve_one` of a float64 C-ordered (4, 4) ``T`` and (6,) ``near``: the status
    (m in its bits 0–3; -1: the general path) and ``out``. ``setup.compiled`` must be set
    and :func:`runs` ``("solve")``."""
    code, constants = setup.compiled  # type: ignore[misc]
    floats, ints = setup.packed
    out = np.empty(ONE_SIZE)
    call = _ONE_CALL[0]
    if call is None:
        call = _one_call((code, constants, floats, ints, T, near, has_near, limits, out))
    return call(code, constants, floats, ints, T, near, has_near, limits, out), out


def _one_call(args: tuple[Any, ...]) -> Any:
    """The one-pose kernel (:func:`_solve_one`) as its compiled entry point for the types
    of ``args``, kept in :data:`_ONE_CALL`; or its numba dispatcher where numba keeps no
    entry point (as :mod:`dhkin.ik.closed_form`'s one-pose call). Every call passes the
    same types: a Python int, C-ordered float64 arrays (the packed constants of
    :func:`pack` and the closed form's, ``T`` (4, 4), ``near`` (6,), ``out``), a C-ordered
    int64 array and two bools, which :func:`dhkin.ik.calibrated.solve_one` checks; the
    dispatcher would work them out again at every call."""
    call = entry_point(_solve_kernel()[2], args)
    _ONE_CALL[0] = call
    return call


_ONE_CALL: list[Any] = [None]
"""The entry point of :func:`_one_call`, once found."""


prange = range  # numba.prange once compiled
_raw_nb: Any = None
_carry_nb: Any = None
_tidy_nb: Any = None
_solve_nb: Any = None


def _solve_kernel() -> Any:
    """The compiled :func:`_solve_range` and :func:`_solve_batch` (indexed by "more than
    :data:`CHUNK` poses"), then :func:`_solve_one`; or None (as :func:`_carry_kernel`)."""
    if "solve" in _raw_state:
        return _raw_state["solve"]
    carry_kernel = _carry_kernel()
    if carry_kernel is None:
        return None  # not decided while no compiled kernel runs yet
    global _raw_nb, _carry_nb, _tidy_nb, _solve_nb, prange
    numba = _kernels.numba_module()
    _raw_nb, _carry_nb, _tidy_nb = _raw_kernel(), carry_kernel, _check_kernels()[2]
    _solve_nb = numba.njit(cache=True, nogil=True)(_solve_range)
    prange = numba.prange
    compiled = (_solve_nb, numba.njit(cache=True, nogil=True, parallel=True)(_solve_batch),
                numba.njit(cache=True, nogil=True)(_solve_one))
    _raw_state["solve"] = compiled
    return compiled


