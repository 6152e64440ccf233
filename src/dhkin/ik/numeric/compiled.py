r"""The numba iteration of :mod:`dhkin.ik.numeric`: the twin of :mod:`.reference`.

The same Levenberg–Marquardt iteration with restarts, compiled, target after target and
attempt after attempt, with a Cholesky solve and no allocation in the loop; and the
compiled :func:`newton_polish` of :mod:`dhkin.ik.polish`. The functions the solver calls
have the names and signatures of the reference (:func:`run`), the constants are the
reference's, and :func:`kernel` compiles (or loads from numba's cache) on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions
from dhkin._compiled.chain import BASE, LINKS, TOOL, jacobian, pose_error
from dhkin._compiled.linalg import cholesky
from dhkin.ik.numeric.reference import (
    _ATTEMPT_STRIDE,
    _S11,
    DAMPING_DOWN,
    DAMPING_MAX,
    DAMPING_MIN,
    DAMPING_START,
    DAMPING_UP,
    STALL_FLOOR,
    STALL_RATIO,
    STALL_STEPS,
    Outcome,
    _Chain,
    _chain,
    _splitmix,
)
from dhkin.ik.polish import STALL_ERROR

if TYPE_CHECKING:
    from dhkin.ik.numeric import _Options
    from dhkin.robot import Robot

__all__ = ["kernel", "newton_polish", "polish_kernel", "run"]

FloatArray = npt.NDArray[np.float64]

_numba_state: dict[str, Any] = {}


def kernel() -> Any:
    """The compiled per-target kernel, or None where numba is missing or disabled."""
    if "kernel" in _numba_state:
        return _numba_state["kernel"]
    solver = polisher = None
    if _kernels.numba_module() is not None:
        _kernels.announce("numeric")
        namespace = globals()
        compile_functions(namespace, ("_splitmix", "_nb_packed", "_nb_cost", "_nb_step",
                                      "_nb_attempt_seed", "_nb_record", "_nb_sigma_bound"),
                          nogil=True)
        compiled = compile_functions(namespace, ("_nb_solve", "_nb_polish"), nogil=True)
        if compiled is not None:
            solver, polisher = compiled
    _numba_state["kernel"] = solver
    _numba_state["polish"] = polisher
    if solver is not None:
        _kernels.acquired("numeric")
    return solver


def polish_kernel() -> Any:
    """The compiled loop of :func:`newton_polish` (``_nb_polish``), for compiled kernels of
    other solvers to call; None where numba is missing or disabled."""
    kernel()
    return _numba_state["polish"]


def newton_polish(
    robot: Robot, targets: FloatArray, q: FloatArray, *, steps: int, converged: float,
    stall_steps: int, stall_ratio: float, damping: float,
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """:func:`dhkin.ik.polish.newton_polish`, compiled: the same rows, errors and Jacobians,
    or None where numba is missing or disabled (compiles, or loads, on first use).
    """
    kernel()
    polisher = _numba_state["polish"]
    if polisher is None:
        return None
    chain = _chain(robot)
    x = np.array(q, dtype=float, order="C")
    error = np.empty(x.shape[0])
    jacobians = np.empty((x.shape[0], 6, robot.n))
    polisher(np.ascontiguousarray(targets, dtype=float), x, chain.links, chain.kinds,
             chain.modified, chain.base, chain.tool, steps, converged, stall_steps, stall_ratio,
             damping, error, jacobians)
    return x, error, jacobians


def run(
    robot: Robot, chain: _Chain, targets: FloatArray, near: FloatArray | None, limits: bool,
    options: _Options,
) -> Outcome:
    """The iteration of :func:`dhkin.ik.numeric.reference.run`, compiled, one target after
    another."""
    solver = kernel()
    N, n = targets.shape[0], robot.n
    lower, upper, low, high = chain.boxes[limits]
    found = np.full((N, options.solutions, n), np.nan)
    found_error = np.full((N, options.solutions), np.nan)
    sigma_bound = np.full((N, options.solutions), np.nan)
    count = np.zeros(N, dtype=np.int64)
    best_q = np.zeros((N, n))
    best = np.full((N, 2), np.inf)
    iterations = np.zeros(N, dtype=np.int64)
    attempts = np.zeros(N, dtype=np.int64)
    solver(
        np.ascontiguousarray(targets),
        np.empty((0, n)) if near is None else np.ascontiguousarray(near),
        lower, upper, low, high, robot.packed_chain, chain.kinds, np.uint64(options.key),
        options.tol, options.orientation_tol, options.iterations, options.restarts,
        options.distinct,
        np.array([DAMPING_START, DAMPING_DOWN, DAMPING_UP, DAMPING_MIN, DAMPING_MAX,
                  STALL_RATIO, STALL_FLOOR]),
        STALL_STEPS, found, found_error, sigma_bound, count, best_q, best, iterations, attempts,
    )
    return Outcome(
        found, found_error, count, best_q, best[:, 0], best[:, 1], iterations, attempts,
        sigma_bound,
    )


def _nb_polish(
    targets: FloatArray, x: FloatArray, links: FloatArray, kinds: Any, modified: bool,
    base: FloatArray, tool: FloatArray, steps: int, converged: float, stall_steps: int,
    stall_ratio: float, damping: float, error: FloatArray, jacobians: FloatArray,
) -> None:  # pragma: no cover - compiled by numba
    """:func:`newton_polish`, row after row, in place on ``x``."""
    K, n = x.shape
    packed = _nb_packed(links, kinds, modified, base, tool)
    A, e, b = np.empty((6, 6)), np.empty(6), np.empty(6)
    work = np.empty((n, 6))
    q, moved, free = np.empty(n), np.empty(n), np.empty(n)
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    J = np.empty((6, n))
    for k in range(K):
        for j in range(n):
            q[j] = x[k, j]
        previous = np.inf
        size = np.inf
        for step in range(steps + 1):
            frame = jacobian(q, packed, J, work)
            e[0], e[1], e[2], e[3], e[4], e[5] = pose_error(frame, targets, k)
            size = (np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
                    + np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]))
            moving = size > converged
            if step >= stall_steps:  # not converging: a spurious root, or stagnation
                moving = moving and size < STALL_ERROR and size < stall_ratio * previous
            previous = size
            if step == steps or not moving:
                break
            trace = 0.0
            for r in range(6):
                for j in range(n):
                    trace += J[r, j] * J[r, j]
            _nb_step(J, e, q, lower, upper, damping * trace, A, b, free, moved)
            finite = True
            for j in range(n):
                finite = finite and moved[j] - moved[j] == 0.0
            if finite:
                for j in range(n):
                    q[j] = moved[j]
        for j in range(n):
            x[k, j] = q[j]
        error[k] = size if size - size == 0.0 else np.inf
        for r in range(6):
            for j in range(n):
                jacobians[k, r, j] = J[r, j]


def _nb_packed(links: FloatArray, kinds: Any, modified: bool, base: FloatArray,
               tool: FloatArray) -> FloatArray:  # pragma: no cover - compiled by numba
    """The packed chain (:attr:`dhkin._kernels.Chain.packed`, the layout of
    :mod:`dhkin._compiled.chain`) of the constants of :func:`dhkin.ik.polish.polish_constants`."""
    n = kinds.shape[0]
    packed = np.empty(LINKS + 6 * n)
    packed[0] = 1.0 if modified else 0.0
    packed[1] = 1.0
    for r in range(4):
        for c in range(4):
            packed[BASE + 4 * r + c] = base[r, c]
            packed[TOOL + 4 * r + c] = tool[r, c]
    for j in range(n):
        packed[LINKS + 6 * j] = 1.0 if kinds[j] == 1 else 0.0
        for c in range(5):
            packed[LINKS + 6 * j + 1 + c] = links[j, c]
    return packed


def _nb_cost(e: FloatArray) -> float:  # pragma: no cover - compiled by numba
    total = 0.0
    for r in range(6):
        total += e[r] * e[r]
    return 0.5 * total


def _nb_step(
    J: FloatArray, e: FloatArray, q: FloatArray, lower: FloatArray, upper: FloatArray,
    damping: float, A: FloatArray, b: FloatArray, free: FloatArray, out: FloatArray,
) -> None:  # pragma: no cover - compiled by numba
    """The damped least-squares step from q, projected onto the limits, into ``out``."""
    n = q.shape[0]
    for i in range(n):
        gradient = 0.0
        for r in range(6):
            gradient += J[r, i] * e[r]
        held = (q[i] <= lower[i] and gradient < 0.0) or (q[i] >= upper[i] and gradient > 0.0)
        free[i] = 0.0 if held else 1.0
    m = 6 if n >= 6 else n
    # A = J J^T + λ I (6x6) or J^T J + λ I (n x n) over the free joints; b the right side
    if n >= 6:
        for r in range(6):
            for c in range(r + 1):
                total = 0.0
                for i in range(n):
                    total += J[r, i] * J[c, i] * free[i]
                A[r, c] = total
            A[r, r] += damping
            b[r] = e[r]
    else:
        for r in range(n):
            for c in range(r + 1):
                total = 0.0
                for k in range(6):
                    total += J[k, r] * J[k, c]
                A[r, c] = total * free[r] * free[c]
            A[r, r] += damping
            total = 0.0
            for k in range(6):
                total += J[k, r] * e[k]
            b[r] = total * free[r]
    # Cholesky A = L L^T in the lower triangle, then the two triangular solves
    for c in range(m):
        total = A[c, c]
        for k in range(c):
            total -= A[c, k] * A[c, k]
        diagonal = np.sqrt(total) if total > 0.0 else 1e-300
        A[c, c] = diagonal
        for r in range(c + 1, m):
            total = A[r, c]
            for k in range(c):
                total -= A[r, k] * A[c, k]
            A[r, c] = total / diagonal
    for r in range(m):
        total = b[r]
        for k in range(r):
            total -= A[r, k] * b[k]
        b[r] = total / A[r, r]
    for r in range(m - 1, -1, -1):
        total = b[r]
        for k in range(r + 1, m):
            total -= A[k, r] * b[k]
        b[r] = total / A[r, r]
    for i in range(n):
        if n >= 6:
            step = 0.0
            for r in range(6):
                step += J[r, i] * b[r]
            step *= free[i]
        else:
            step = b[i]
        value = q[i] + step
        out[i] = min(max(value, lower[i]), upper[i])


def _nb_attempt_seed(
    key: Any, target: int, attempt: int, low: FloatArray, high: FloatArray, out: FloatArray
) -> None:  # pragma: no cover - compiled by numba
    """The random start of attempt ``attempt`` of ``target`` (as the reference's
    :func:`~dhkin.ik.numeric.reference._seeds`)."""
    n = low.shape[0]
    base = (np.uint64(target) * _ATTEMPT_STRIDE + np.uint64(attempt)) * np.uint64(n)
    for j in range(n):
        bits = _splitmix((base + np.uint64(j)) ^ key)
        unit = float(bits >> _S11) * 2.0**-53
        out[j] = low[j] + (high[j] - low[j]) * unit


def _nb_record(
    found: FloatArray, found_error: FloatArray, count: Any, k: int, q: FloatArray, error: float,
    kinds: Any, distinct: float,
) -> bool:  # pragma: no cover - compiled by numba
    """Add q to the solutions of target k if it is new; whether it was."""
    n = q.shape[0]
    for s in range(count[k]):
        same = True
        for j in range(n):
            difference = found[k, s, j] - q[j]
            if kinds[j] == 0:
                difference = np.pi - np.mod(np.pi - difference, 2.0 * np.pi)
            if abs(difference) > distinct:
                same = False
                break
        if same:
            return False
    for j in range(n):
        found[k, count[k], j] = q[j]
    found_error[k, count[k]] = error
    count[k] += 1
    return True


def _nb_sigma_bound(J: FloatArray, A: FloatArray) -> float:  # pragma: no cover - numba
    """A lower bound on the smallest singular value of J: 1 / sqrt(trace((J J^T)^-1)).

    (J^T J for n < 6.) Zero where the Cholesky factorisation fails (J rank deficient).
    """
    n = J.shape[1]
    m = A.shape[0]
    for r in range(m):
        for c in range(r + 1):
            total = 0.0
            if n >= 6:
                for i in range(n):
                    total += J[r, i] * J[c, i]
            else:
                for i in range(6):
                    total += J[i, r] * J[i, c]
            A[r, c] = total
    if not cholesky(A, m):
        return 0.0
    # trace of A^-1 = squared Frobenius norm of L^-1, column by column
    trace = 0.0
    column = np.zeros(m)
    for c in range(m):
        for r in range(m):
            if r < c:
                column[r] = 0.0
                continue
            total = 1.0 if r == c else 0.0
            for k in range(c, r):
                total -= A[r, k] * column[k]
            column[r] = total / A[r, r]
            trace += column[r] * column[r]
    return 1.0 / np.sqrt(trace)


def _nb_solve(
    targets: FloatArray, near: FloatArray, lower: FloatArray, upper: FloatArray,
    low: FloatArray, high: FloatArray, packed: FloatArray, kinds: Any, key: Any, tol: float,
    orientation_tol: float,
    iterations: int, restarts: int, distinct: float, constants: FloatArray, stall_steps: int,
    found: FloatArray, found_error: FloatArray, sigma_bound: FloatArray, count: Any,
    best_q: FloatArray, best: FloatArray, total_steps: Any,
    attempts: Any,
) -> None:  # pragma: no cover - compiled by numba
    """Levenberg–Marquardt with restarts for every target, one after another."""
    start, down, up, smallest, largest, stall_ratio, stall_floor = (
        constants[0], constants[1], constants[2], constants[3], constants[4], constants[5],
        constants[6],
    )
    N = targets.shape[0]
    n = lower.shape[0]
    k_max = found.shape[1]
    m = 6 if n >= 6 else n
    q = np.empty(n)
    candidate = np.empty(n)
    J = np.empty((6, n))
    J_candidate = np.empty((6, n))
    e = np.empty(6)
    e_candidate = np.empty(6)
    A = np.empty((m, m))
    b = np.empty(m)
    free = np.empty(n)
    work = np.empty((n, 6))
    best_cost = np.empty(N)
    for k in range(N):
        best_cost[k] = np.inf
        for attempt in range(restarts):
            attempts[k] += 1
            if attempt == 0 and near.shape[0] == N:
                for j in range(n):
                    q[j] = min(max(near[k, j], lower[j]), upper[j])
            else:
                _nb_attempt_seed(key, k, attempt, low, high, q)
            frame = jacobian(q, packed, J, work)
            e[0], e[1], e[2], e[3], e[4], e[5] = pose_error(frame, targets, k)
            cost = _nb_cost(e)
            reference = cost
            damping = start
            for step in range(iterations + 1):
                position = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
                orientation = np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])
                if cost < best_cost[k]:
                    best_cost[k] = cost
                    best[k, 0], best[k, 1] = position, orientation
                    for j in range(n):
                        best_q[k, j] = q[j]
                if position <= tol and orientation <= orientation_tol:
                    if _nb_record(
                        found, found_error, count, k, q, position + orientation, kinds, distinct
                    ):
                        sigma_bound[k, count[k] - 1] = _nb_sigma_bound(J, A)
                    break
                if step == iterations or damping > largest:
                    break
                if step > 0 and step % stall_steps == 0:
                    if cost > stall_ratio * reference and cost > stall_floor:
                        break
                    reference = cost
                _nb_step(J, e, q, lower, upper, damping, A, b, free, candidate)
                total_steps[k] += 1
                frame = jacobian(candidate, packed, J_candidate, work)
                (e_candidate[0], e_candidate[1], e_candidate[2], e_candidate[3], e_candidate[4],
                 e_candidate[5]) = pose_error(frame, targets, k)
                cost_candidate = _nb_cost(e_candidate)
                if cost_candidate < cost:
                    cost = cost_candidate
                    for j in range(n):
                        q[j] = candidate[j]
                    for r in range(6):
                        e[r] = e_candidate[r]
                        for j in range(n):
                            J[r, j] = J_candidate[r, j]
                    damping = max(damping / down, smallest)
                else:
                    damping *= up
            if count[k] >= k_max:
                break
