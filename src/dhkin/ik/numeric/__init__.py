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
These constants are those of :mod:`dhkin.ik.numeric.reference`.

Two kernels run this iteration, each a module with the same functions
(:func:`select_backend` picks one):

- NumPy (``kernel="numpy"``, :mod:`dhkin.ik.numeric.reference`): every target and
  attempt advances together, with one batched ``fk_all`` and Jacobian per step,
  stacked ``np.linalg.solve`` and per-attempt damping; finished attempts are
  compacted away, and when few remain the unsolved targets get more attempts side
  by side (:data:`PARALLEL_ATTEMPTS`). The iteration's
  constants live there.
- numba (``kernel="numba"``, :mod:`dhkin.ik.numeric.compiled`, the default where
  numba is installed, ``pip install dhkin[fast]``): the same iteration compiled,
  target after target, attempt after attempt, with a Cholesky solve and no
  allocation in the loop. It is faster for every batch size (``DHKIN_NUMBA=0``
  disables it).

This module is the interface: options, the choice of kernel, and the results
(wrapping into the limits, singular flags, the reason of a failure).

Random restarts are reproducible: the start of attempt r of target k is a hash of
(``seed``, k, r), the same in both kernels. With numba, a target's solution
depends on nothing else; the NumPy kernel runs several attempts of a target side
by side in small batches, so which attempt succeeds first may differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin.errors import DHKinError
from dhkin.ik.numeric import compiled as compiled_backend
from dhkin.ik.numeric import reference as numpy_backend
from dhkin.ik.numeric.reference import (
    DAMPING_DOWN,
    DAMPING_MAX,
    DAMPING_START,
    DAMPING_UP,
    Outcome,
    _Chain,
    _chain,
)
from dhkin.ik.result import IKBatchResult, IKResult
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
    "select_backend",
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
SINGULAR_TOL = 1e-6
"""A solution whose smallest Jacobian singular value is below this is reported singular."""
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
            kernel = "numba" if compiled and compiled_backend.kernel() is not None else "numpy"
        elif kernel == "numba" and compiled_backend.kernel() is None:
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


# --------------------------------------------------------------------------- backends


def select_backend(kernel: str) -> ModuleType:
    """The module that runs the iteration for ``kernel`` ("numpy" or "numba"): both have
    :func:`~dhkin.ik.numeric.reference.run` with one signature."""
    return compiled_backend if kernel == "numba" else numpy_backend


def _run(
    robot: Robot, targets: FloatArray, near: FloatArray | None, limits: bool, options: _Options
) -> Outcome:
    outcome: Outcome = select_backend(options.kernel).run(
        robot, _chain(robot), targets, near, limits, options)
    return outcome


# --------------------------------------------------------------------------- results


def _results(
    robot: Robot, outcome: Outcome, targets: FloatArray, near: FloatArray | None,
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
    robot: Robot, outcome: Outcome, target: FloatArray, index: int, options: _Options,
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
        if blocked and robot.n < 6:  # the count of joints, not a limit, is the cause
            text += f" (where joint(s) {', '.join(blocked)} sit at a limit)"
        elif blocked:
            text += f"; joint(s) {', '.join(blocked)} blocked it"
    if robot.n < 6:  # issue 14: say why first, in terms a user can act on
        joints = f"{robot.n} joint{'s' if robot.n != 1 else ''}"
        text = (f"{joints} cannot set a 6-D pose (position and orientation) in general: a "
                f"{robot.n}-joint arm reaches only a {robot.n}-dimensional set of poses, such "
                f"as those of robot.fk(q); {text}")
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
