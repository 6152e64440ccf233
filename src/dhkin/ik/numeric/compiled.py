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
    numba = _kernels.numba_module()
    if numba is not None:
        _kernels.announce("numeric")
        jit = numba.njit(cache=True, nogil=True)
        for helper in (
            "_splitmix", "_nb_chain", "_nb_error", "_nb_cost", "_nb_step", "_nb_attempt_seed",
            "_nb_record", "_nb_sigma_bound",
        ):
            globals()[helper] = jit(globals()[helper])
        solver = jit(_nb_solve)
        polisher = jit(_nb_polish)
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
        lower, upper, low, high, chain.links, chain.kinds, chain.modified, chain.base, chain.tool,
        np.uint64(options.key), options.tol, options.orientation_tol, options.iterations,
        options.restarts, options.distinct,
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
    R, M, A = np.empty((3, 3)), np.empty((3, 3)), np.empty((6, 6))
    p, e, b = np.empty(3), np.empty(6), np.empty(6)
    axes, origins = np.empty((n, 3)), np.empty((n, 3))
    q, moved, free = np.empty(n), np.empty(n), np.empty(n)
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    J = np.empty((6, n))
    for k in range(K):
        for j in range(n):
            q[j] = x[k, j]
        previous = np.inf
        size = np.inf
        for step in range(steps + 1):
            _nb_chain(q, links, kinds, modified, base, tool, R, p, J, axes, origins)
            _nb_error(targets[k], R, p, e, M)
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


def _nb_chain(
    q: FloatArray, links: FloatArray, kinds: Any, modified: bool, base: FloatArray,
    tool: FloatArray, R: FloatArray, p: FloatArray, J: FloatArray, axes: FloatArray,
    origins: FloatArray,
) -> None:  # pragma: no cover - compiled by numba
    """Tool pose (R, p) and geometric Jacobian J (6, n) of one configuration.

    ``axes`` and ``origins`` (n, 3) are work space: the joint axes and frame origins.
    """
    n = q.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
        p[r] = base[r, 3]
    for i in range(n):
        a, ca, sa = links[i, 0], links[i, 1], links[i, 2]
        if kinds[i] == 1:
            d = q[i] + links[i, 3]
            theta = links[i, 4]
        else:
            d = links[i, 3]
            theta = q[i] + links[i, 4]
        ct, st = np.cos(theta), np.sin(theta)
        if modified:
            for r in range(3):
                p[r] += a * R[r, 0]
                y, z = R[r, 1], R[r, 2]
                R[r, 1] = y * ca + z * sa
                R[r, 2] = z * ca - y * sa
                x, y = R[r, 0], R[r, 1]
                R[r, 0] = x * ct + y * st
                R[r, 1] = y * ct - x * st
                p[r] += d * R[r, 2]
                axes[i, r] = R[r, 2]
                origins[i, r] = p[r]
        else:
            for r in range(3):
                axes[i, r] = R[r, 2]
                origins[i, r] = p[r]
                x, y = R[r, 0], R[r, 1]
                R[r, 0] = x * ct + y * st
                w = y * ct - x * st
                p[r] += d * R[r, 2] + a * R[r, 0]
                z = R[r, 2]
                R[r, 1] = w * ca + z * sa
                R[r, 2] = z * ca - w * sa
    for r in range(3):
        x, y, z = R[r, 0], R[r, 1], R[r, 2]
        p[r] += x * tool[0, 3] + y * tool[1, 3] + z * tool[2, 3]
        for c in range(3):
            R[r, c] = x * tool[0, c] + y * tool[1, c] + z * tool[2, c]
    for i in range(n):
        zx, zy, zz = axes[i, 0], axes[i, 1], axes[i, 2]
        if kinds[i] == 1:
            J[0, i], J[1, i], J[2, i] = zx, zy, zz
            J[3, i] = J[4, i] = J[5, i] = 0.0
        else:
            rx, ry, rz = p[0] - origins[i, 0], p[1] - origins[i, 1], p[2] - origins[i, 2]
            J[0, i] = zy * rz - zz * ry
            J[1, i] = zz * rx - zx * rz
            J[2, i] = zx * ry - zy * rx
            J[3, i], J[4, i], J[5, i] = zx, zy, zz


def _nb_error(
    target: FloatArray, R: FloatArray, p: FloatArray, e: FloatArray, M: FloatArray
) -> None:  # pragma: no cover - compiled by numba
    """The pose error twist e (6,): p_target - p and the rotation vector of R_target R^T."""
    for r in range(3):
        e[r] = target[r, 3] - p[r]
        for c in range(3):
            M[r, c] = target[r, 0] * R[c, 0] + target[r, 1] * R[c, 1] + target[r, 2] * R[c, 2]
    vx = 0.5 * (M[2, 1] - M[1, 2])
    vy = 0.5 * (M[0, 2] - M[2, 0])
    vz = 0.5 * (M[1, 0] - M[0, 1])
    sine = np.sqrt(vx * vx + vy * vy + vz * vz)
    cosine = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    angle = np.arctan2(sine, cosine)
    if cosine >= -0.99:
        scale = angle / sine if sine > 1e-12 else 1.0 + angle * angle / 6.0
        e[3], e[4], e[5] = vx * scale, vy * scale, vz * scale
        return
    # near π: the axis from the symmetric part, its sign from the skew part
    denominator = 2.0 * (1.0 - cosine)
    best, column = -1.0, 0
    for c in range(3):
        value = (2.0 * M[c, c] - 2.0 * cosine) / denominator
        if value > best:
            best, column = value, c
    ax = (M[0, column] + M[column, 0] - (2.0 * cosine if column == 0 else 0.0)) / denominator
    ay = (M[1, column] + M[column, 1] - (2.0 * cosine if column == 1 else 0.0)) / denominator
    az = (M[2, column] + M[column, 2] - (2.0 * cosine if column == 2 else 0.0)) / denominator
    norm = np.sqrt(ax * ax + ay * ay + az * az)
    sign = -1.0 if ax * vx + ay * vy + az * vz < 0.0 else 1.0
    e[3], e[4], e[5] = ax / norm * sign * angle, ay / norm * sign * angle, az / norm * sign * angle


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
    for c in range(m):
        total = A[c, c]
        for k in range(c):
            total -= A[c, k] * A[c, k]
        if not total > 0.0:
            return 0.0
        A[c, c] = np.sqrt(total)
        for r in range(c + 1, m):
            total = A[r, c]
            for k in range(c):
                total -= A[r, k] * A[c, k]
            A[r, c] = total / A[c, c]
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
    low: FloatArray, high: FloatArray, links: FloatArray, kinds: Any, modified: bool,
    base: FloatArray, tool: FloatArray, key: Any, tol: float, orientation_tol: float,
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
    R = np.empty((3, 3))
    p = np.empty(3)
    J = np.empty((6, n))
    J_candidate = np.empty((6, n))
    e = np.empty(6)
    e_candidate = np.empty(6)
    A = np.empty((m, m))
    b = np.empty(m)
    free = np.empty(n)
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    M = np.empty((3, 3))
    best_cost = np.empty(N)
    for k in range(N):
        best_cost[k] = np.inf
        target = targets[k]
        for attempt in range(restarts):
            attempts[k] += 1
            if attempt == 0 and near.shape[0] == N:
                for j in range(n):
                    q[j] = min(max(near[k, j], lower[j]), upper[j])
            else:
                _nb_attempt_seed(key, k, attempt, low, high, q)
            _nb_chain(q, links, kinds, modified, base, tool, R, p, J, axes, origins)
            _nb_error(target, R, p, e, M)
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
                _nb_chain(
                    candidate, links, kinds, modified, base, tool, R, p, J_candidate, axes,
                    origins,
                )
                _nb_error(target, R, p, e_candidate, M)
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
