r"""Numerical inverse kinematics for any serial chain: damped least squares (Levenberg–Marquardt).

Where no closed form exists (redundant 7-joint arms, 6R arms without a spherical
wrist, robots read from a file) the inverse kinematics problem (4.2),
:math:`T_{world,tool}(q) = T`, is solved numerically.

Pose error and metric
---------------------
The error of a configuration q is the twist :math:`e = [e_p;\ e_R]`, both in the
world frame (the frame ``fk`` is expressed in):

.. math::
    e_p = p - p(q), \qquad e_R = \log\!\big(R\, R(q)^T\big)^\vee,

the position error [m] and the rotation vector [rad] of the rotation that carries
the tool's orientation onto the target's. :math:`|e_R|` is the angle between the
two orientations. A configuration solves the target when :math:`|e_p| \le`
``tol`` [m] and :math:`|e_R| \le` ``orientation_tol`` [rad]. The solver minimises
:math:`E = \tfrac12 e^T e` (one radian weighs as one metre).

Iteration
---------
With the geometric Jacobian :math:`J(q)` (``robot.jacobian``, from the frame
quantities of the seed's eqs. 3.8–3.9), the Levenberg–Marquardt step is

.. math::
    \Delta q = J^T (J J^T + \lambda I)^{-1} e
             = (J^T J + \lambda I)^{-1} J^T e,

solved as a 6×6 system (n ≥ 6) or an n×n one (n < 6). Joint limits are kept by
projection: a joint at a limit whose descent direction :math:`J^T e` points
outwards leaves the step (its column of J is zeroed: an active set), and the
candidate :math:`q + \Delta q` is clipped into the limits (prismatic joints are
clipped, never wrapped). A candidate that lowers E is accepted and divides the
damping λ of its attempt by :data:`DAMPING_DOWN`; a rejected one multiplies λ by
:data:`DAMPING_UP`. An attempt ends when it converges, after ``iterations``
steps, when λ exceeds :data:`DAMPING_MAX`, or when E, still above
:data:`STALL_FLOOR`, fell by less than :data:`STALL_RATIO` over
:data:`STALL_STEPS` steps (a local minimum, or a limit that blocks). A target
not yet solved then restarts from a random configuration drawn uniformly inside
the limits, up to ``restarts`` attempts; converged targets leave the active set.

Two kernels run this iteration:

- NumPy (``kernel="numpy"``): every target and attempt advances together, with
  one batched ``fk_all`` and Jacobian per step, stacked ``np.linalg.solve`` and
  per-attempt damping; finished attempts are compacted away, and when few remain
  the unsolved targets get more attempts side by side (:data:`PARALLEL_ATTEMPTS`).
- numba (``kernel="numba"``, the default where numba is installed,
  ``pip install dhkin[fast]``): the same iteration compiled, target after target,
  attempt after attempt, with a Cholesky solve and no allocation in the loop. It
  is faster for every batch size (``DHKIN_NUMBA=0`` disables it).

Random restarts are reproducible: the start of attempt r of target k is a hash of
(``seed``, k, r), the same in both kernels. With numba, a target's solution
depends on nothing else; the NumPy kernel runs several attempts of a target side
by side in small batches, so which attempt succeeds first may differ.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin.errors import DHKinError
from dhkin.ik.result import IKBatchResult, IKResult
from dhkin.joints import Convention
from dhkin.manipulability import singularity
from dhkin.transforms import wrap_angle

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = [
    "DAMPING_DOWN",
    "DAMPING_MAX",
    "DAMPING_START",
    "DAMPING_UP",
    "DEFAULT_ITERATIONS",
    "DEFAULT_RESTARTS",
    "DEFAULT_TOL",
    "newton_polish",
    "pose_error",
    "solve",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DEFAULT_TOL = 1e-9
"""Position [m] and orientation [rad] tolerance of a solution."""
DEFAULT_ITERATIONS = 40
"""Levenberg–Marquardt steps per attempt."""
DEFAULT_RESTARTS = 100
"""Attempts per target (the first from ``q_near`` when given, the others random)."""
DEFAULT_DISTINCT = 1e-3
"""Two solutions are distinct when some joint differs by more than this [rad or m]."""
DAMPING_START = 0.1
DAMPING_DOWN = 5.0
DAMPING_UP = 10.0
DAMPING_MIN = 1e-12
DAMPING_MAX = 1e6
SINGULAR_TOL = 1e-6
"""A solution whose smallest Jacobian singular value is below this is reported singular."""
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

_KERNELS = ("auto", "numpy", "numba")
METHOD = "numeric: damped least squares (Levenberg–Marquardt)"
"""The ``method`` of every result of this solver."""


# --------------------------------------------------------------------------- public


def solve(
    robot: Robot,
    T: npt.ArrayLike,
    *,
    q_near: npt.ArrayLike | None = None,
    limits: bool = True,
    tol: float = DEFAULT_TOL,
    orientation_tol: float | None = None,
    iterations: int = DEFAULT_ITERATIONS,
    restarts: int = DEFAULT_RESTARTS,
    solutions: int = 1,
    distinct: float = DEFAULT_DISTINCT,
    seed: int = 0,
    kernel: str = "auto",
) -> IKResult | IKBatchResult:
    r"""Joint values that place the tool at ``T``, by damped least squares.

    Parameters
    ----------
    robot : Robot
    T : (4, 4) or (N, 4, 4) array_like
        Target pose(s) of the tool in the world, validated by the caller
        (:func:`dhkin.ik.solve`).
    q_near : (n,) or (N, n) array_like, optional
        Start of the first attempt (clipped into the limits); solutions are
        ordered nearest to it first.
    limits : bool
        Respect the joint limits ``robot.qlim`` (by projection).
    tol : float
        Position tolerance [m].
    orientation_tol : float, optional
        Orientation tolerance [rad]; ``tol`` by default.
    iterations : int
        Steps per attempt.
    restarts : int
        Attempts per target, at most.
    solutions : int
        How many distinct solutions to look for (restarts continue until that
        many are found or the attempts run out).
    distinct : float
        Solutions closer than this in every joint (revolute angles compared
        modulo 2π) count as one.
    seed : int
        Seed of the random restarts.
    kernel : {"auto", "numpy", "numba"}
        ``"auto"`` uses numba when it is installed.

    Returns
    -------
    IKResult or IKBatchResult
        For one pose, up to ``solutions`` rows with their pose error
        (:math:`|e_p| + |e_R|`); an empty result whose ``reason`` gives the
        attempts, iterations, best error reached and the limits that blocked
        when none converged. For N poses, the same per pose, padded with NaN.

    Raises
    ------
    DHKinError
        For a bad option or ``q_near``.

    Examples
    --------
    >>> from dhkin import Robot
    >>> arm = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0), (0.5, 0, 0, 0)], joints="RRR")
    >>> target = arm.fk([0.3, -0.5, 0.9])
    >>> result = solve(arm, target)
    >>> len(result), bool(np.allclose(arm.fk(result.q[0]), target, atol=1e-9))
    (1, True)
    """
    T = np.asarray(T, dtype=float)
    single = T.ndim == 2
    targets = T.reshape(-1, 4, 4)
    count = targets.shape[0]
    options = _Options.parse(
        tol, orientation_tol, iterations, restarts, solutions, distinct, seed, kernel, count
    )
    near = _as_near(q_near, robot.n, count)
    outcome = _run(robot, targets, near, bool(limits), options)
    q, valid, singular, reasons, errors, inside = _results(
        robot, outcome, targets, near, options, bool(limits)
    )
    if single:
        rows = valid[0]
        return IKResult(
            q=q[0][rows], method=METHOD, singular=bool(singular[0]), reason=reasons[0],
            error=errors[0][rows], within_limits=inside[0][rows],
        )
    return IKBatchResult(
        q=q, valid=valid, method=METHOD, singular=singular, reason=tuple(reasons),
        error=errors, within_limits=inside,
    )


def pose_error(T_target: npt.ArrayLike, T: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""The pose error twist :math:`[e_p;\ e_R]` of ``T`` with respect to ``T_target``.

    Parameters
    ----------
    T_target, T : (..., 4, 4) array_like
        Poses in one frame; leading shapes broadcast.

    Returns
    -------
    e_p : (..., 3) ndarray
        :math:`p_{target} - p` [m].
    e_R : (..., 3) ndarray
        Rotation vector of :math:`R_{target} R^T` [rad], in the same frame; its
        norm is the angle between the orientations, in [0, π].

    Examples
    --------
    >>> from dhkin.transforms import rot_z
    >>> e_p, e_R = pose_error(rot_z(0.25), np.eye(4))
    >>> e_R.round(12).tolist()
    [0.0, 0.0, 0.25]
    """
    T_target = np.asarray(T_target, dtype=float)
    T = np.asarray(T, dtype=float)
    e_p = T_target[..., :3, 3] - T[..., :3, 3]
    M = T_target[..., :3, :3] @ np.swapaxes(T[..., :3, :3], -1, -2)
    return e_p, _rotation_vector(M)


# --------------------------------------------------------------------------- options


@dataclass(frozen=True)
class _Options:
    tol: float
    orientation_tol: float
    iterations: int
    restarts: int
    solutions: int
    distinct: float
    key: int
    kernel: str

    @classmethod
    def parse(
        cls, tol: Any, orientation_tol: Any, iterations: Any, restarts: Any, solutions: Any,
        distinct: Any, seed: Any, kernel: Any, count: int = 1,
    ) -> _Options:
        tol = _positive(tol, "tol")
        orientation_tol = tol if orientation_tol is None else _positive(
            orientation_tol, "orientation_tol"
        )
        if kernel not in _KERNELS:
            raise DHKinError(f"`kernel` must be 'auto', 'numpy' or 'numba', got {kernel!r}.")
        if kernel == "auto":  # compiled where running, or where the size rule says it pays
            compiled = _kernels.ready("numeric") or _kernels.wanted("numeric", count)
            kernel = "numba" if compiled and _numba_solver() is not None else "numpy"
        elif kernel == "numba" and _numba_solver() is None:
            raise DHKinError("`kernel='numba'` needs numba: pip install dhkin[fast].")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise DHKinError(f"`seed` must be an integer, got {seed!r}.")
        key = _seed_key(int(seed))
        return cls(
            tol, orientation_tol, _count(iterations, "iterations"), _count(restarts, "restarts"),
            _count(solutions, "solutions"), _positive(distinct, "distinct"), key, kernel,
        )


def _seed_key(seed: int) -> int:
    """64 bits from ``seed`` (SplitMix64 on Python integers), the key of every restart."""
    mask = (1 << 64) - 1
    z = (seed * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) & mask
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
    return z ^ (z >> 31)


def _positive(value: Any, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (number > 0.0 and math.isfinite(number)):
        raise DHKinError(f"`{name}` must be a positive number, got {value!r}.")
    return number


def _count(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise DHKinError(f"`{name}` must be a positive integer, got {value!r}.")
    return int(value)


def _as_near(q_near: Any, n: int, count: int) -> FloatArray | None:
    """``q_near`` as a fresh (count, n) array the iteration may write into, or None."""
    from dhkin._validate import as_near_values

    near = as_near_values(q_near, n, count)
    return None if near is None else near.copy()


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


# --------------------------------------------------------------------------- geometry


def _rotation_vector(M: FloatArray) -> FloatArray:
    r"""Rotation vectors :math:`\log(M)^\vee` of rotations ``M`` (..., 3, 3), angle in [0, π]."""
    axis_sin = 0.5 * np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )
    sine = np.linalg.norm(axis_sin, axis=-1)
    cosine = 0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2] - 1.0)
    angle = np.arctan2(sine, cosine)
    # away from π: axis_sin = sin(angle) * axis
    scale = np.where(sine > 1e-12, angle / np.where(sine > 1e-12, sine, 1.0), 1.0 + angle**2 / 6)
    vector = axis_sin * scale[..., None]
    near_pi = cosine < -0.99
    if np.any(near_pi):
        # from the symmetric part: M + M^T - 2 cos I = 2 (1 - cos) a a^T
        S = M[near_pi] + np.swapaxes(M[near_pi], -1, -2)
        c = cosine[near_pi]
        outer = (S - 2 * c[:, None, None] * np.eye(3)) / (2 * (1 - c))[:, None, None]
        column = np.argmax(np.diagonal(outer, axis1=-2, axis2=-1), axis=-1)
        axis = outer[np.arange(len(c)), :, column]
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        # the sign of the axis follows the skew part (sin > 0 for angle < π)
        sign = np.where(np.sum(axis * axis_sin[near_pi], axis=-1) < 0, -1.0, 1.0)
        vector[near_pi] = axis * (sign * angle[near_pi])[:, None]
    return vector


def _pose_and_jacobian(
    robot: Robot, q: FloatArray, modified: bool, revolute: BoolArray
) -> tuple[FloatArray, FloatArray]:
    """Tool poses (S, 4, 4) and geometric Jacobians (S, 6, n) from one ``fk_all``."""
    frames = robot.fk_all(q)
    pose = frames[:, -1] @ robot.tool
    axes = frames[:, 1:] if modified else frames[:, :-1]
    z = axes[:, :, :3, 2]
    o = axes[:, :, :3, 3]
    linear = np.where(revolute[:, None], np.cross(z, pose[:, None, :3, 3] - o), z)
    angular = np.where(revolute[:, None], z, 0.0)
    J = np.concatenate([linear, angular], axis=-1).transpose(0, 2, 1)
    return pose, J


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


# --------------------------------------------------------------------------- the solver


@dataclass
class _Outcome:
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


def _run(
    robot: Robot, targets: FloatArray, near: FloatArray | None, limits: bool, options: _Options
) -> _Outcome:
    chain = _chain(robot)
    if options.kernel == "numba":
        return _run_numba(robot, chain, targets, near, limits, options)
    return _run_numpy(robot, chain, targets, near, limits, options)


def _run_numpy(
    robot: Robot, chain: _Chain, targets: FloatArray, near: FloatArray | None, limits: bool,
    options: _Options,
) -> _Outcome:
    """Every target and attempt advanced together, one batched fk and Jacobian per step."""
    N, n = targets.shape[0], robot.n
    k_max = options.solutions
    modified = chain.modified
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
        pose, J_new = _pose_and_jacobian(robot, candidate, modified, revolute)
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
    return _Outcome(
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


# --------------------------------------------------------------------------- results


def _results(
    robot: Robot, outcome: _Outcome, targets: FloatArray, near: FloatArray | None,
    options: _Options, limits: bool,
) -> tuple[FloatArray, BoolArray, BoolArray, list[str], FloatArray, BoolArray]:
    """Solutions wrapped and ordered, and per target: singular flag, reason, errors, limits."""
    N, k_max, n = outcome.found.shape
    chain = _chain(robot)
    q = _wrap_into_limits(outcome.found, chain, robot.qlim, limits)
    valid = np.arange(k_max) < outcome.count[:, None]
    errors = outcome.found_error
    if near is not None and k_max > 1:
        distance = np.where(valid, np.linalg.norm(q - near[:, None, :], axis=-1), np.inf)
        order = np.argsort(distance, axis=1, kind="stable")
        q = np.take_along_axis(q, order[..., None], axis=1)
        errors = np.take_along_axis(errors, order, axis=1)
        if outcome.sigma_bound is not None:
            outcome.sigma_bound = np.take_along_axis(outcome.sigma_bound, order, axis=1)
    singular = np.zeros(N, dtype=bool)
    reasons = [""] * N
    # rows whose lower bound on σ_min already clears the tolerance are regular
    check = valid if outcome.sigma_bound is None else valid & ~(
        outcome.sigma_bound >= 2 * SINGULAR_TOL
    )
    if check.any():
        rows = np.flatnonzero(check.reshape(-1))
        flat = q.reshape(-1, n)[rows]
        sigma = np.linalg.svd(robot.jacobian(flat), compute_uv=False)[:, min(6, n) - 1]
        on_singularity = sigma < SINGULAR_TOL
        if on_singularity.any():
            report = singularity(robot, flat[on_singularity], tol=SINGULAR_TOL)
            for row, coupled, smallest in zip(
                rows[on_singularity], report.coupled_joints, report.smallest_singular_value
            ):
                joints = ", ".join(str(j + 1) for j in np.flatnonzero(coupled))
                singular[row // k_max] = True
                reasons[row // k_max] = (
                    f"the solution lies at a singularity (smallest singular value "
                    f"{smallest:.2g}): joints {joints} lose a direction; the solutions "
                    "there form a continuum"
                )
    for index in np.flatnonzero(outcome.count == 0):
        reasons[index] = _failure_reason(
            robot, outcome, targets[index], int(index), options, limits
        )
    if limits:
        inside = valid  # the iteration never leaves the limits
    else:
        inside = valid & np.all((q >= robot.qlim[0]) & (q <= robot.qlim[1]), axis=-1)
    return q, valid, singular, reasons, errors, inside


def _wrap_into_limits(q: FloatArray, chain: _Chain, qlim: FloatArray, limits: bool) -> FloatArray:
    """Revolute angles into the limits by multiples of 2π where possible, else into (-π, π].

    Unlimited revolute joints are wrapped into (-π, π]; a limited one inside its limits
    keeps its value; prismatic joints are never touched.
    """
    out = q.copy()
    if chain.unlimited.any():
        out[..., chain.unlimited] = wrap_angle(q[..., chain.unlimited])
    if limits:
        return out  # the iteration stays inside the limits
    lower, upper = qlim
    stray = chain.revolute & ~chain.unlimited & ~((q >= lower) & (q <= upper)) & np.isfinite(q)
    if np.any(stray):
        wrapped = wrap_angle(q)
        chosen = wrapped
        for shift in (-2 * np.pi, 2 * np.pi, 0.0):
            value = wrapped + shift
            chosen = np.where((value >= lower) & (value <= upper), value, chosen)
        out = np.where(stray, chosen, out)
    return out


def _failure_reason(
    robot: Robot, outcome: _Outcome, target: FloatArray, index: int, options: _Options,
    limits: bool,
) -> str:
    position = outcome.best_position[index]
    orientation = outcome.best_orientation[index]
    text = (
        f"no solution within {options.tol:.3g} m and {options.orientation_tol:.3g} rad after "
        f"{outcome.attempts[index]} attempt(s) and {outcome.iterations[index]} iterations; "
        f"the best reached {position:.3g} m and {orientation:.3g} rad from the target"
    )
    if limits:
        best = outcome.best_q[index]
        lower, upper = robot.qlim
        span = np.maximum(upper - lower, 1.0)
        at_lower = np.isfinite(lower) & (best - lower <= 1e-9 * span)
        at_upper = np.isfinite(upper) & (upper - best <= 1e-9 * span)
        blocked = [
            f"{i + 1} ({'lower' if at_lower[i] else 'upper'} limit "
            f"{lower[i] if at_lower[i] else upper[i]:.4g})"
            for i in np.flatnonzero(at_lower | at_upper)
        ]
        if blocked:
            text += f"; joint(s) {', '.join(blocked)} blocked it"
    distance, reach = _reach(robot, target)
    if distance > reach:
        text += (
            f"; the target is {distance:.4g} m from the base, the arm reaches at most "
            f"{reach:.4g} m"
        )
    return text


def _reach(robot: Robot, T: FloatArray) -> tuple[float, float]:
    """Distance of the tool target from frame 0's origin, and an upper bound on the reach."""
    table = robot.table
    lower, upper = robot.qlim
    length = 0.0
    for i, kind in enumerate(robot.kinds):
        a, _, d, _ = table[i]
        if kind == "P":
            d = max(abs(d + lower[i]), abs(d + upper[i]))
        length += math.hypot(a, d)
    length += float(np.linalg.norm(robot.tool[:3, 3]))
    origin = robot.base[:3, 3]
    return float(np.linalg.norm(T[:3, 3] - origin)), length


# --------------------------------------------------------------------------- numba

_numba_state: dict[str, Any] = {}


def _numba_solver() -> Any:
    """The compiled per-target kernel, or None where numba is missing or disabled."""
    if "kernel" in _numba_state:
        return _numba_state["kernel"]
    kernel = polisher = None
    numba = _kernels.numba_module()
    if numba is not None:
        _kernels.announce("numeric")
        jit = numba.njit(cache=True, nogil=True)
        for helper in (
            "_splitmix", "_nb_chain", "_nb_error", "_nb_cost", "_nb_step", "_nb_attempt_seed",
            "_nb_record", "_nb_sigma_bound",
        ):
            globals()[helper] = jit(globals()[helper])
        kernel = jit(_nb_solve)
        polisher = jit(_nb_polish)
    _numba_state["kernel"] = kernel
    _numba_state["polish"] = polisher
    if kernel is not None:
        _kernels.acquired("numeric")
    return kernel


def newton_polish(
    robot: Robot, targets: FloatArray, q: FloatArray, *, steps: int, converged: float,
    stall_steps: int, stall_ratio: float, damping: float,
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """Newton steps from each row of ``q`` (K, n) towards ``targets`` (K, 4, 4), compiled.

    The polish of :mod:`dhkin.ik.general6r`, which runs the same iteration in NumPy
    where numba is missing: undamped in effect (``damping`` × trace(J Jᵀ) keeps the
    step finite at double roots), no joint limits; a row stops when its pose error
    (position [m] plus orientation [rad]) is at most ``converged``, or, from step
    ``stall_steps`` on, when it is above 1e-3 or did not shrink by ``stall_ratio``.
    Returns the refined rows, their pose errors (inf where not finite) and their
    Jacobians (K, 6, n) at the last evaluation, or None without numba, and where no
    compiled kernels run yet in this process (then one more family only costs its load).
    """
    if not any(map(_kernels.ready, ("numeric", "general-6r", "closed-form"))):
        return None
    _numba_solver()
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
                moving = moving and size < 1e-3 and size < stall_ratio * previous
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


def _link_constants(robot: Robot) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """(n, 5) rows a, cos α, sin α, d, θ (exact at multiples of π/2) and kinds (1 prismatic)."""
    a, alpha, d, theta = np.asarray(robot.table, dtype=float).T
    cos_alpha, sin_alpha = np.cos(alpha), np.sin(alpha)
    cos_alpha = np.where(np.abs(cos_alpha) < 1e-15, 0.0, cos_alpha)
    sin_alpha = np.where(np.abs(sin_alpha) < 1e-15, 0.0, sin_alpha)
    links = np.ascontiguousarray(np.stack([a, cos_alpha, sin_alpha, d, theta], axis=-1))
    kinds = np.array([kind == "P" for kind in robot.kinds], dtype=np.int64)
    return links, kinds


def _run_numba(
    robot: Robot, chain: _Chain, targets: FloatArray, near: FloatArray | None, limits: bool,
    options: _Options,
) -> _Outcome:
    """The same iteration as :func:`_run_numpy`, compiled, one target after another."""
    kernel = _numba_solver()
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
    kernel(
        np.ascontiguousarray(targets),
        np.empty((0, n)) if near is None else np.ascontiguousarray(near),
        lower, upper, low, high, chain.links, chain.kinds, chain.modified, chain.base, chain.tool,
        np.uint64(options.key), options.tol, options.orientation_tol, options.iterations,
        options.restarts, options.distinct,
        np.array([DAMPING_START, DAMPING_DOWN, DAMPING_UP, DAMPING_MIN, DAMPING_MAX,
                  STALL_RATIO, STALL_FLOOR]),
        STALL_STEPS, found, found_error, sigma_bound, count, best_q, best, iterations, attempts,
    )
    return _Outcome(
        found, found_error, count, best_q, best[:, 0], best[:, 1], iterations, attempts,
        sigma_bound,
    )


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
    """The random start of attempt ``attempt`` of ``target`` (as :func:`_seeds`)."""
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
