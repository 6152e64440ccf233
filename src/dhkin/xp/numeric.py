r"""The batched numerical IK on any array library: PyTorch, JAX, CuPy (issue 21).

:func:`ik_numeric` runs the damped least-squares (Levenberg–Marquardt) iteration of
:mod:`dhkin.ik.numeric` on the target poses' own array library, written once against the
array API standard (``array_api_compat``): every pose advances together, one batched
forward kinematics and Jacobian per step (:mod:`dhkin.xp`'s recurrence), a stacked
``linalg.solve`` of the 6×6 system :math:`(J J^T + \lambda I)\,x = e`,
:math:`\Delta q = J^T x` (an n×n one, :math:`(J^T J + \lambda I)\,\Delta q = J^T e`, for
n < 6), per-pose damping, the same active set at the joint limits, the same pose error
:math:`e = [p - p(q);\ \log(R R(q)^T)^\vee]` (:func:`dhkin.ik.polish.pose_error`) and the
same constants and stopping rules (:mod:`dhkin.ik.numeric.reference`: an attempt ends when
it converges, after ``iterations`` steps, when its damping exceeds ``DAMPING_MAX``, or when
its cost stalls).

What differs from the NumPy solver is only what data-dependent control flow would need:

- the number of steps is fixed: ``restarts`` rounds of ``iterations`` steps, a Python loop
  over rounds and steps (never over poses); a pose that converged, or whose attempt
  ended, is frozen by a mask (``converged``) and no longer moves;
- an ended attempt restarts at the start of the next round (the NumPy solver restarts it
  at once), from the same random configuration as the NumPy solver's attempt of that
  number (:func:`dhkin.ik.numeric.reference._seeds`, a hash of ``seed``, pose and attempt;
  the first attempt from ``q_near`` when it is given);
- one solution per pose (no ``solutions``/``distinct``), and no reasons or singular flags
  (Python strings per pose stay on the NumPy path: ``Robot.ik`` on NumPy arrays).

Outside tracing (eager PyTorch, CuPy, eager JAX) the rounds stop early once every pose has
converged, which changes no result; under ``jax.jit`` and ``torch.compile`` every step
runs. The results are arrays of the poses' library, on their device, in their float dtype;
in float32 the tolerances are raised to 100 machine epsilons where they are below that.

Examples
--------
>>> import array_api_strict as xp
>>> import dhkin
>>> robot = dhkin.models.panda()
>>> T = robot.fk(xp.asarray([[0.1, -0.4, 0.3, -1.9, 0.2, 1.5, -0.6]]))
>>> found = dhkin.xp.ik_numeric(robot, T, q_near=xp.zeros(7))
>>> found.q.shape, bool(found.converged[0]), bool(found.error[0] < 1e-8)
((1, 7), True, True)
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from dhkin.ik.numeric import (
    DAMPING_DOWN,
    DAMPING_MAX,
    DAMPING_START,
    DAMPING_UP,
    DEFAULT_DISTINCT,
    DEFAULT_ITERATIONS,
    DEFAULT_TOL,
    _Options,
)
from dhkin.ik.numeric.reference import (
    DAMPING_MIN,
    STALL_FLOOR,
    STALL_RATIO,
    STALL_STEPS,
    _chain,
    _seeds,
)

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["DEFAULT_RESTARTS", "NumericSolution", "ik_numeric"]

DEFAULT_RESTARTS = 16
"""Rounds (attempts per pose) of the array path. Under tracing every round costs
``iterations`` steps of the whole batch, also for the poses that converged (the NumPy
solver's 100 attempts, which only its unsolved targets pay, would cost 6 times more here);
eagerly the rounds stop once every pose has converged."""

_FLOAT32_EPSILONS = 100.0
"""In float32 a tolerance below this many machine epsilons is raised to it."""

_OPTIONS = frozenset({"tol", "orientation_tol", "iterations", "restarts", "seed"})
"""The keyword options of :meth:`Robot.ik <dhkin.Robot.ik>` that the array path takes."""


class NumericSolution(NamedTuple):
    """One solution per pose ``(...)`` of the numerical IK, arrays of the poses' library."""

    q: Any
    """(..., n) joint values [rad or m]: the converged configuration, else the best reached."""
    converged: Any
    """(...) bool: ``q`` is within ``tol`` [m] and ``orientation_tol`` [rad] of the pose."""
    error: Any
    """(...) position [m] plus orientation [rad] error of ``q`` (as ``IKResult.error``)."""


def ik_numeric(
    robot: Robot,
    T: Any,
    q_near: Any = None,
    *,
    limits: bool = True,
    tol: float = DEFAULT_TOL,
    orientation_tol: float | None = None,
    iterations: int = DEFAULT_ITERATIONS,
    restarts: int = DEFAULT_RESTARTS,
    seed: int = 0,
) -> NumericSolution:
    r"""Joint values that place the tool at ``T`` (4.2), by damped least squares, batched.

    Parameters
    ----------
    robot : Robot
        Any serial chain (redundant 7-joint arms, arms without a closed form).
    T : (..., 4, 4) array
        Target poses (world), an array of any array-API library (NumPy too, which runs
        this same iteration on NumPy arrays); float32 or float64.
    q_near : (..., n) array, optional
        Start of the first attempt (clipped into the limits).
    limits : bool
        Keep the joint limits (by projection, as the NumPy solver).
    tol, orientation_tol : float
        Position [m] and orientation [rad] tolerance (``orientation_tol`` defaults to
        ``tol``).
    iterations : int
        Steps per attempt.
    restarts : int
        Attempts per pose (rounds).
    seed : int
        Seed of the random restarts (the NumPy solver's).

    Returns
    -------
    NumericSolution
        ``q`` (..., n), ``converged`` (...), ``error`` (...).

    Raises
    ------
    DHKinError
        If ``T`` is not of shape (..., 4, 4), not real or (where readable) not finite, or
        an option or ``q_near`` is bad.
    """
    from dhkin import xp as backend
    from dhkin.ik.polish import pose_distance
    from dhkin.xp.ik import _near, _poses

    compat = backend._compat()
    options = _Options.parse(tol, orientation_tol, iterations, restarts, 1, DEFAULT_DISTINCT,
                             seed, "numpy")
    if type(T) is not np.ndarray and not backend.handles(T):
        T = np.asarray(T, dtype=float)
    T = _poses(np if isinstance(T, np.ndarray) else compat.array_namespace(T), T)
    xp = compat.array_namespace(T)
    where = compat.device(T)
    lead, n = tuple(T.shape[:-2]), robot.n
    T = xp.reshape(T, (-1, 4, 4))
    N, dtype = T.shape[0], T.dtype
    near = None
    if q_near is not None:
        given = _near(np if isinstance(T, np.ndarray) else xp, q_near, T, n)
        near = xp.reshape(xp.broadcast_to(given, (*lead, n)), (N, n))
    epsilon = float(xp.finfo(dtype).eps)
    floor = _FLOAT32_EPSILONS * epsilon if epsilon > 1e-10 else 0.0
    position_tol = max(options.tol, floor)
    angle_tol = max(options.orientation_tol, floor)

    chain = _chain(robot)
    lower_np, upper_np, low, high = chain.boxes[bool(limits)]
    lower, upper = (_array(xp, value, dtype, where) for value in (lower_np, upper_np))
    targets = np.arange(N, dtype=np.int64)

    def start(attempt: int) -> Any:
        numbers = np.full(N, attempt, dtype=np.int64)
        return _array(xp, _seeds(options.key, targets, numbers, low, high), dtype, where)

    def evaluate(q: Any) -> tuple[Any, Any, Any]:
        pose, J = backend._pose_and_jacobian(robot, q)
        error = _pose_error(xp, T, pose)
        return error, J, 0.5 * xp.sum(error * error, axis=-1)

    def solved(error: Any) -> Any:
        position = _norm(xp, error[:, :3])
        return (position <= position_tol) & (_norm(xp, error[:, 3:]) <= angle_tol)

    square = n >= 6
    eye = xp.eye(6 if square else n, dtype=dtype, device=where)
    eager = _readable(compat, T)
    q = start(0) if near is None else xp.minimum(xp.maximum(near, lower), upper)
    converged = xp.zeros(N, dtype=xp.bool, device=where)
    best_q, best_cost = q, xp.full(N, float("inf"), dtype=dtype, device=where)
    for attempt in range(options.restarts):
        if attempt:
            if eager and bool(xp.all(converged)):
                break
            q = xp.where(converged[:, None], q, start(attempt))
        error, J, cost = evaluate(q)
        converged = converged | solved(error)
        damping = xp.full(N, DAMPING_START, dtype=dtype, device=where)
        state = (q, error, J, cost, damping, cost, converged, converged)

        def advance(step: Any, state: tuple[Any, ...]) -> tuple[Any, ...]:
            """One Levenberg–Marquardt step of the attempts that have not ended."""
            q, error, J, cost, damping, reference, ended, converged = state
            active = ~ended
            # a joint held at a limit by the descent direction J^T e leaves the step
            gradient = (xp.matrix_transpose(J) @ error[:, :, None])[:, :, 0]
            held = ((q <= lower) & (gradient < 0)) | ((q >= upper) & (gradient > 0))
            J = xp.where(held[:, None, :], 0.0, J)
            Jt = xp.matrix_transpose(J)
            scaled = damping[:, None, None] * eye
            if square:
                solution = xp.linalg.solve(J @ Jt + scaled, error[:, :, None])
                delta = (Jt @ solution)[:, :, 0]
            else:
                delta = xp.linalg.solve(Jt @ J + scaled, Jt @ error[:, :, None])[:, :, 0]
            moved = xp.minimum(xp.maximum(q + delta, lower), upper)
            candidate = xp.where(active[:, None], moved, q)
            error_new, J_new, cost_new = evaluate(candidate)
            accept = active & (cost_new < cost)
            q = xp.where(accept[:, None], candidate, q)
            error = xp.where(accept[:, None], error_new, error)
            J = xp.where(accept[:, None, None], J_new, J)
            cost = xp.where(accept, cost_new, cost)
            damping = xp.where(
                active,
                xp.where(accept, xp.maximum(damping / DAMPING_DOWN, DAMPING_MIN),
                         damping * DAMPING_UP),
                damping,
            )
            now = active & solved(error)
            finished = now | (damping > DAMPING_MAX)
            # every STALL_STEPS steps (the same step for every pose: no data in it)
            stalled = (cost > STALL_RATIO * reference) & (cost > STALL_FLOOR)
            checkpoint = step % STALL_STEPS == 0
            if isinstance(checkpoint, bool):
                finished = finished | stalled if checkpoint else finished
                reference = cost if checkpoint else reference
            else:  # a traced step (jax.lax.fori_loop)
                finished = finished | (stalled & checkpoint)
                reference = xp.where(checkpoint, cost, reference)
            return (q, error, J, cost, damping, reference, ended | (active & finished),
                    converged | now)

        q, error, J, cost, damping, _, _, converged = _steps(
            xp, compat, eager, options.iterations, advance, state)
        better = cost < best_cost
        best_q = xp.where(better[:, None], q, best_q)
        best_cost = xp.where(better, cost, best_cost)
    q = xp.where(converged[:, None], q, best_q)
    q = _wrapped(xp, robot, chain, q, bool(limits))
    error = pose_distance(backend.fk(robot, q), T)
    return NumericSolution(xp.reshape(q, (*lead, n)), xp.reshape(converged, lead),
                           xp.reshape(error, lead))


def _steps(xp: Any, compat: Any, eager: bool, count: int, advance: Any,
           state: tuple[Any, ...]) -> tuple[Any, ...]:
    """``state`` after steps 1..count of ``advance(step, state)``.

    A Python loop, which stops early once every attempt has ended (``state[6]``) where the
    values can be read; on JAX ``jax.lax.fori_loop`` with the same body, so that
    ``jax.jit`` compiles one step instead of ``count`` unrolled ones.
    """
    if compat.is_jax_namespace(xp):
        import jax

        return tuple(jax.lax.fori_loop(1, count + 1, advance, state))
    for step in range(1, count + 1):
        if eager and bool(xp.all(state[6])):
            break
        state = advance(step, state)
    return state


def _array(xp: Any, value: np.ndarray, dtype: Any, where: Any) -> Any:
    """A NumPy array as an array of ``xp`` (dtype, device)."""
    return xp.asarray(np.asarray(value, dtype=np.float64).tolist(), dtype=dtype, device=where)


def _readable(compat: Any, array: Any) -> bool:
    """Whether ``array``'s values can be read without tracing (not a ``jax.jit`` tracer,
    nor another lazy array): the rounds may then stop once every pose has converged."""
    if compat.is_jax_array(array):
        return not isinstance(array, sys.modules["jax"].core.Tracer)
    return not compat.is_lazy_array(array)


def _norm(xp: Any, vectors: Any) -> Any:
    return xp.sqrt(xp.sum(vectors * vectors, axis=-1))


def _pose_error(xp: Any, T_target: Any, T: Any) -> Any:
    """``[e_p; e_R]`` (N, 6) of poses ``T`` against ``T_target`` (N, 4, 4): the error of
    :func:`dhkin.ik.polish.pose_error`, with :func:`rotation_log`."""
    e_p = T_target[:, :3, 3] - T[:, :3, 3]
    M = T_target[:, :3, :3] @ xp.matrix_transpose(T[:, :3, :3])
    return xp.concat([e_p, rotation_log(xp, M)], axis=-1)


def rotation_log(xp: Any, R: Any) -> Any:
    r"""The rotation vector :math:`\theta u` of rotations ``R`` (..., 3, 3), without a branch.

    :func:`dhkin.transforms.rotation_log`'s formula and constants (``SMALL_SINE``,
    ``NEAR_HALF_TURN``), both cases computed for every rotation and chosen by ``where``
    (the NumPy function indexes the rotations near a half turn, which a traced array
    cannot): :math:`\frac{\theta}{\sin\theta} v` with :math:`v = \tfrac12 (R - R^T)^\vee`;
    near a half turn the axis from :math:`R + R^T - 2\cos\theta\, I = 2(1-\cos\theta)\,u u^T`,
    its column of largest diagonal entry, with the sign of v.
    """
    from dhkin.transforms import NEAR_HALF_TURN, SMALL_SINE, _sine_axis_and_cosine

    sine_axis, cosine = _sine_axis_and_cosine(R)
    sine = _norm(xp, sine_axis)
    angle = xp.atan2(sine, cosine)
    small = sine <= SMALL_SINE
    scale = xp.where(small, 1.0 + angle * angle / 6, angle / xp.where(small, 1.0, sine))
    vector = sine_axis * scale[..., None]
    near_pi = cosine < NEAR_HALF_TURN
    c = xp.where(near_pi, cosine, -1.0)[..., None]  # 1 - c >= 1.99 where it is used
    S = R + xp.matrix_transpose(R)
    columns = [(S[..., :, k] - 2 * c * _unit(xp, k, R)) / (2 * (1 - c)) for k in range(3)]
    diagonal = [columns[k][..., k] for k in range(3)]
    first = (diagonal[0] >= diagonal[1]) & (diagonal[0] >= diagonal[2])
    second = diagonal[1] >= diagonal[2]
    axis = xp.where(first[..., None], columns[0],
                    xp.where(second[..., None], columns[1], columns[2]))
    axis = axis / _norm(xp, axis)[..., None]
    signed = xp.where(xp.sum(axis * sine_axis, axis=-1) < 0, -angle, angle)
    return xp.where(near_pi[..., None], axis * signed[..., None], vector)


def _unit(xp: Any, k: int, like: Any) -> Any:
    """The k-th unit vector (3,) in ``like``'s dtype and device."""
    from dhkin.xp import _compat

    values = [1.0 if j == k else 0.0 for j in range(3)]
    return xp.asarray(values, dtype=like.dtype, device=_compat().device(like))


def _wrapped(xp: Any, robot: Robot, chain: Any, q: Any, limits: bool) -> Any:
    """The NumPy solver's wrapping (:func:`dhkin.ik.numeric._wrap_into_limits`): unlimited
    revolute angles into (-π, π]; a limited angle inside its limits keeps its value (always,
    with ``limits``); one outside them moves by turns into them where it can."""
    from dhkin.ik.result import wrap_into_limits
    from dhkin.xp import _compat

    where = _compat().device(q)
    unlimited = xp.asarray(chain.unlimited.tolist(), device=where)
    wrapped = np.pi - xp.remainder(np.pi - q, 2.0 * np.pi)
    out = xp.where(unlimited, wrapped, q)
    if limits:
        return out
    lower, upper = (_array(xp, value, q.dtype, where) for value in robot.qlim)
    revolute = xp.asarray(chain.revolute.tolist(), device=where)
    stray = revolute & ~unlimited & ~((q >= lower) & (q <= upper))
    return xp.where(stray, wrap_into_limits(robot, q), out)
