r"""The NumPy iteration of :mod:`dhkin.ik.numeric`, and what both of its kernels read.

Every target and attempt advances together: one batched ``fk_all`` and Jacobian per
step (:func:`dhkin.robot.pose_and_jacobian`), stacked ``np.linalg.solve`` and
per-attempt damping; finished attempts are compacted away, and when few remain the
unsolved targets get more attempts side by side (:data:`PARALLEL_ATTEMPTS`). The
iteration, its constants and its random restarts are described in
:mod:`dhkin.ik.numeric`; :mod:`dhkin.ik.numeric.compiled` runs the same iteration
compiled, with the same names (:func:`run`) and the constants imported from here.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin.ik.polish import pose_error
from dhkin.joints import Convention
from dhkin.robot import pose_and_jacobian
from dhkin.transforms import wrap_angle

if TYPE_CHECKING:
    from dhkin.ik.numeric import _Options
    from dhkin.robot import Robot

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DAMPING_START = 0.1
DAMPING_DOWN = 5.0
DAMPING_UP = 10.0
DAMPING_MIN = 1e-12
DAMPING_MAX = 1e6
STALL_STEPS = 3
STALL_RATIO = 0.3
STALL_FLOOR = 1e-8
"""An attempt whose cost E, still above STALL_FLOOR [m²], fell by less than this factor
over STALL_STEPS steps restarts."""
PRISMATIC_RANGE = 1.0
"""Unlimited prismatic joints restart uniformly in ±this [m]."""
PARALLEL_ATTEMPTS = 64
"""The NumPy kernel runs at least this many attempts side by side (several per target
in a small batch), so that one target does not pay the per-iteration overhead alone."""


# --------------------------------------------------------------------------- the robot


def _bounds(robot: Robot, limits: bool) -> tuple[FloatArray, FloatArray]:
    """The box the iteration stays in: the limits, or unbounded."""
    if limits:
        return np.asarray(robot.qlim[0], dtype=float), np.asarray(robot.qlim[1], dtype=float)
    return np.full(robot.n, -np.inf), np.full(robot.n, np.inf)


@dataclass(frozen=True)
class _Chain:
    """What the kernels read of a robot, computed once per robot."""

    revolute: BoolArray  # (n,)
    unlimited: BoolArray  # (n,) revolute joints without limits
    links: FloatArray  # (n, 5): a, cos α, sin α, d, θ
    kinds: npt.NDArray[np.int64]  # (n,): 1 prismatic, 0 revolute
    modified: bool
    base: FloatArray
    tool: FloatArray
    boxes: tuple[tuple[FloatArray, FloatArray, FloatArray, FloatArray], ...]
    """(lower, upper, seed low, seed high) without and with the joint limits."""


_CHAINS: dict[int, tuple[weakref.ref[Robot], _Chain]] = {}


def _chain(robot: Robot) -> _Chain:
    """The robot's :class:`_Chain`, built on first use and kept while the robot lives."""
    entry = _CHAINS.get(id(robot))
    if entry is not None and entry[0]() is robot:
        return entry[1]
    chain = _build_chain(robot)
    key = id(robot)
    _CHAINS[key] = (weakref.ref(robot, lambda _, key=key: _CHAINS.pop(key, None)), chain)  # type: ignore[misc]
    return chain


def _build_chain(robot: Robot) -> _Chain:
    links, kinds = _link_constants(robot)
    boxes = []
    for limits in (False, True):
        lower, upper = _bounds(robot, limits)
        low, high = _seed_box(robot, lower, upper)
        boxes.append((lower, upper, low, high))
    revolute = np.array([kind == "R" for kind in robot.kinds])
    lower, upper = robot.qlim
    return _Chain(
        revolute=revolute, unlimited=revolute & ~np.isfinite(lower) & ~np.isfinite(upper),
        links=links, kinds=kinds,
        modified=robot.convention is Convention.MODIFIED,
        base=np.ascontiguousarray(robot.base), tool=np.ascontiguousarray(robot.tool),
        boxes=tuple(boxes),
    )


def _seed_box(robot: Robot, lower: FloatArray, upper: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Where random restarts are drawn: the limits, ±π (revolute) or ±1 m (prismatic)."""
    revolute = np.array([kind == "R" for kind in robot.kinds])
    default = np.where(revolute, np.pi, PRISMATIC_RANGE)
    low = np.where(np.isfinite(upper), upper - 2 * default, -default)
    low = np.where(np.isfinite(lower), lower, low)
    high = np.where(np.isfinite(lower), lower + 2 * default, default)
    high = np.where(np.isfinite(upper), upper, high)
    return low.astype(float), high.astype(float)


def _link_constants(robot: Robot) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """(n, 5) rows a, cos α, sin α, d, θ and kinds (1 prismatic), for the compiled kernels.

    The columns of the robot's compiled chain (:func:`dhkin._kernels.compile_chain`), so
    that the forward kinematics and this solver share one rule for the twists: cos α and
    sin α exact (0, ±1) at multiples of π/2.
    """
    links = robot._chain.links
    columns = [_kernels.A, _kernels.COS_ALPHA, _kernels.SIN_ALPHA, _kernels.D, _kernels.THETA]
    kinds = (links[:, _kernels.KIND] == _kernels.PRISMATIC).astype(np.int64)
    return np.ascontiguousarray(links[:, columns]), kinds


# --------------------------------------------------------------------------- random seeds

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX_1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX_2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_ATTEMPT_STRIDE = np.uint64(1 << 20)


def _splitmix(x: Any) -> Any:
    """SplitMix64 of ``x`` (uint64 array, or a scalar inside numba): 64 random bits."""
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _MIX_1
    z = (z ^ (z >> _S27)) * _MIX_2
    return z ^ (z >> _S31)


def _seeds(
    key: int, target: npt.NDArray[np.int64], attempt: npt.NDArray[np.int64],
    low: FloatArray, high: FloatArray,
) -> FloatArray:
    """Configurations (S, n), uniform in [low, high], of attempts ``attempt`` of ``target``."""
    n = low.shape[0]
    counter: Any = (
        (target.astype(np.uint64) * _ATTEMPT_STRIDE + attempt.astype(np.uint64))[:, None]
        * np.uint64(n) + np.arange(n, dtype=np.uint64)
    )
    bits = _splitmix(counter ^ np.uint64(key))
    unit = (bits >> _S11).astype(float) * 2.0**-53
    return low + (high - low) * unit


# --------------------------------------------------------------------------- the iteration


@dataclass
class Outcome:
    """What the kernels return, per target."""

    found: FloatArray  # (N, k, n), NaN beyond count
    found_error: FloatArray  # (N, k) position plus orientation error of each
    count: npt.NDArray[np.int64]  # (N,)
    best_q: FloatArray  # (N, n) the best configuration reached
    best_position: FloatArray  # (N,) its position error [m]
    best_orientation: FloatArray  # (N,) its orientation error [rad]
    iterations: npt.NDArray[np.int64]  # (N,) total steps
    attempts: npt.NDArray[np.int64]  # (N,)
    sigma_bound: FloatArray | None = None  # (N, k) lower bound on σ_min(J) of each, or NaN


def run(
    robot: Robot, chain: _Chain, targets: FloatArray, near: FloatArray | None, limits: bool,
    options: _Options,
) -> Outcome:
    """Every target and attempt advanced together, one batched fk and Jacobian per step."""
    N, n = targets.shape[0], robot.n
    k_max = options.solutions
    revolute = chain.revolute
    lower, upper, low, high = chain.boxes[limits]
    square = n >= 6
    eye = np.eye(6 if square else n)

    found = np.full((N, k_max, n), np.nan)
    found_error = np.full((N, k_max), np.nan)
    count = np.zeros(N, dtype=np.int64)
    best_q = np.zeros((N, n))
    best_cost = np.full(N, np.inf)
    best_position = np.full(N, np.inf)
    best_orientation = np.full(N, np.inf)
    iterations = np.zeros(N, dtype=np.int64)
    attempts = np.zeros(N, dtype=np.int64)
    done = np.zeros(N, dtype=bool)

    # slots: attempts running side by side, `parallel` per target
    parallel = int(min(options.restarts, max(1, -(-PARALLEL_ATTEMPTS // max(N, 1)))))
    target = np.repeat(np.arange(N), parallel)
    lane = np.tile(np.arange(parallel), N)
    attempt = lane.copy()
    attempts[:] = parallel
    q = _seeds(options.key, target, attempt, low, high)
    if near is not None:
        first = lane == 0
        q[first] = np.clip(near[target[first]], lower, upper)
    S = target.shape[0]
    candidate = q.copy()
    cost = np.full(S, np.inf)
    error = np.zeros((S, 6))
    J = np.zeros((S, 6, n))
    damping = np.full(S, DAMPING_START)
    steps = np.zeros(S, dtype=np.int64)
    reference = np.full(S, np.inf)
    fresh = np.ones(S, dtype=bool)

    while target.size:
        pose, J_new = pose_and_jacobian(robot, candidate)
        e_p, e_R = pose_error(targets[target], pose)
        error_new = np.concatenate([e_p, e_R], axis=-1)
        cost_new = 0.5 * np.sum(error_new**2, axis=-1)
        accept = fresh | (cost_new < cost)
        q = np.where(accept[:, None], candidate, q)
        cost = np.where(accept, cost_new, cost)
        error = np.where(accept[:, None], error_new, error)
        J = np.where(accept[:, None, None], J_new, J)
        damping = np.where(
            fresh, DAMPING_START,
            np.where(accept, np.maximum(damping / DAMPING_DOWN, DAMPING_MIN), damping * DAMPING_UP),
        )
        steps += ~fresh
        iterations += np.bincount(target, weights=~fresh, minlength=N).astype(np.int64)
        fresh[:] = False

        position = np.linalg.norm(error[:, :3], axis=-1)
        orientation = np.linalg.norm(error[:, 3:], axis=-1)
        converged = (position <= options.tol) & (orientation <= options.orientation_tol)
        # the best configuration per target (for the failure report)
        order = np.lexsort((cost, target))
        first_of_target = np.r_[True, target[order][1:] != target[order][:-1]]
        best_slot = order[first_of_target]
        better = cost[best_slot] < best_cost[target[best_slot]]
        improved = best_slot[better]
        best_cost[target[improved]] = cost[improved]
        best_q[target[improved]] = q[improved]
        best_position[target[improved]] = position[improved]
        best_orientation[target[improved]] = orientation[improved]

        checkpoint = (steps % STALL_STEPS == 0) & (steps > 0)
        stalled = checkpoint & (cost > STALL_RATIO * reference) & (cost > STALL_FLOOR)
        reference = np.where(checkpoint | (steps == 0), cost, reference)
        ended = converged | (steps >= options.iterations) | (damping > DAMPING_MAX) | stalled
        if np.any(converged):
            _record(
                found, found_error, count, target[converged], q[converged],
                (position + orientation)[converged], revolute, options.distinct,
            )
            done |= count >= k_max
        if np.any(ended):
            # restart the ended attempts of unfinished targets that have attempts left
            ended_slots = np.flatnonzero(ended & ~done[target])
            rank = _rank_within(target[ended_slots])
            number = attempts[target[ended_slots]] + rank
            allowed = number < options.restarts
            restart = ended_slots[allowed]
            np.add.at(attempts, target[restart], 1)
            attempt[restart] = number[allowed]
            stuck = ended & ~np.isin(np.arange(target.size), restart)
            done |= np.bincount(target[~stuck], minlength=N) == 0
            if restart.size:
                q[restart] = _seeds(options.key, target[restart], attempt[restart], low, high)
                fresh[restart] = True
                steps[restart] = 0
            keep = ~stuck & ~done[target]
        else:
            keep = ~done[target]
        if not np.all(keep):
            target, attempt, q, cost, error, J, damping, steps, fresh, reference = (
                array[keep] for array in (
                    target, attempt, q, cost, error, J, damping, steps, fresh, reference
                )
            )
        if 0 < target.size < PARALLEL_ATTEMPTS:
            # few attempts left running: start more attempts of the unsolved targets
            extra = _more_attempts(target, attempts, options.restarts, PARALLEL_ATTEMPTS)
            if extra[0].size:
                new_target, new_attempt = extra
                size = new_target.size
                target = np.r_[target, new_target]
                attempt = np.r_[attempt, new_attempt]
                q = np.r_[q, _seeds(options.key, new_target, new_attempt, low, high)]
                cost = np.r_[cost, np.full(size, np.inf)]
                error = np.r_[error, np.zeros((size, 6))]
                J = np.r_[J, np.zeros((size, 6, n))]
                damping = np.r_[damping, np.full(size, DAMPING_START)]
                steps = np.r_[steps, np.zeros(size, dtype=np.int64)]
                fresh = np.r_[fresh, np.ones(size, dtype=bool)]
                reference = np.r_[reference, np.full(size, np.inf)]
        if not target.size:
            break
        # Levenberg–Marquardt step of the attempts still running; a joint held at a
        # limit by the descent direction J^T e drops out of the step (active set)
        gradient = np.einsum("sji,sj->si", J, error)
        held = ((q <= lower) & (gradient < 0)) | ((q >= upper) & (gradient > 0))
        if np.any(held):
            J = J * ~held[:, None, :]
        if square:
            A = J @ np.swapaxes(J, -1, -2) + damping[:, None, None] * eye
            step = np.einsum("sji,sj->si", J, np.linalg.solve(A, error[..., None])[..., 0])
        else:
            Jt = np.swapaxes(J, -1, -2)
            A = Jt @ J + damping[:, None, None] * eye
            step = np.linalg.solve(A, (Jt @ error[..., None]))[..., 0]
        candidate = np.where(fresh[:, None], q, np.clip(q + step, lower, upper))
    return Outcome(
        found, found_error, count, best_q, best_position, best_orientation, iterations, attempts
    )


def _more_attempts(
    target: npt.NDArray[np.int64], attempts: npt.NDArray[np.int64], restarts: int, capacity: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """New attempts (targets, attempt numbers) of the running targets, up to ``capacity`` slots.

    Updates ``attempts`` in place.
    """
    running = np.unique(target)
    running = running[attempts[running] < restarts]
    if not running.size:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    new_target = np.resize(running, capacity - target.size)
    number = attempts[new_target] + _rank_within(new_target)
    allowed = number < restarts
    new_target, number = new_target[allowed], number[allowed]
    np.add.at(attempts, new_target, 1)
    return new_target, number


def _rank_within(groups: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """0, 1, 2, ... among equal entries of ``groups``, in order of appearance."""
    order = np.argsort(groups, kind="stable")
    sorted_groups = groups[order]
    starts = np.r_[0, np.flatnonzero(sorted_groups[1:] != sorted_groups[:-1]) + 1]
    run = np.arange(groups.size) - np.repeat(starts, np.diff(np.r_[starts, groups.size]))
    rank = np.empty_like(run)
    rank[order] = run
    return rank


def _record(
    found: FloatArray, found_error: FloatArray, count: npt.NDArray[np.int64],
    target: npt.NDArray[np.int64], q: FloatArray, error: FloatArray, revolute: BoolArray,
    distinct: float,
) -> None:
    """Add converged configurations to ``found`` where they are new (in place)."""
    k_max = found.shape[1]
    # several attempts of one target may converge at once: take them one rank at a time
    rank = _rank_within(target)
    for r in range(int(rank.max()) + 1):
        pick = rank == r
        t, qs, errors = target[pick], q[pick], error[pick]
        difference = found[t] - qs[:, None, :]
        difference = np.where(revolute, wrap_angle(difference), difference)
        same = np.all(np.abs(difference) <= distinct, axis=-1)  # NaN rows compare False
        new = ~np.any(same, axis=-1) & (count[t] < k_max)
        t, qs, errors = t[new], qs[new], errors[new]
        found[t, count[t]] = qs
        found_error[t, count[t]] = errors
        count[t] += 1
