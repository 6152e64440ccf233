r"""Closed-form solutions of a structure accepted within tolerance, made exact on the arm.

A robot file that prints π/2 as ``1.570796325`` has axes parallel or perpendicular
only to 1.8e-9 rad. :mod:`dhkin.ik.structure` accepts such a structure within
:data:`dhkin.tolerances.GEOMETRY_TOL` and the closed form runs on the arm as it is.
A spherical wrist's twists and a split of its centre along axis 5 it solves exactly
(:attr:`dhkin.ik.structure.Check.exact`: not refined); for any other deviation (axes 2
and 3 parallel only to 1e-7, say) it runs as if the structure were exact, and its
solutions may then miss the pose by about the deviation times the arm's size.
:func:`refine` takes every solution that misses by more than
:data:`dhkin.tolerances.SOLUTION_TOL` the rest of the way with Newton steps
:math:`\Delta q = J^{-1} e` on the exact forward kinematics (the compiled polish of
:func:`dhkin.ik.polish.newton_polish` where it runs, else
:func:`dhkin.ik.polish.polish`), and certifies them: every solution must reproduce
the pose to :data:`dhkin.tolerances.SOLUTION_TOL` (per metre of the arm's size). A
pose where one does not is solved by the general 6R (:mod:`dhkin.ik.general6r`)
instead, so the tolerance costs neither a solution nor its precision.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar, overload

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._compiled import compile_functions
from dhkin.ik.polish import (
    compiled_running,
    newton_polish,
    polish,
    polish_constants,
    polish_kernel,
    pose_distance,
)
from dhkin.ik.result import IKBatchResult, IKResult, ReasonTable
from dhkin.ik.structure import Plan, _size
from dhkin.robot import Robot
from dhkin.tolerances import EXACT_TOL, SOLUTION_TOL

__all__ = ["NEWTON_STEPS", "needed", "refine"]

FloatArray = npt.NDArray[np.float64]
Item = TypeVar("Item")

NEWTON_STEPS = 6
"""Most Newton steps per solution (one or two suffice from a deviation of 1e-6)."""


def needed(plan: Plan) -> bool:
    """The plan tolerated a deviation from its structure beyond rounding that the closed
    form does not solve as it is (:attr:`dhkin.ik.structure.Plan.deviation`)."""
    return plan.deviation > EXACT_TOL


def method_of(plan: Plan) -> str:
    """The ``method`` string of a refined closed form: what ran, and the deviation."""
    return _constants(plan)[1]


def _constants(plan: Plan) -> tuple[float, str]:
    """The arm's size [m] and the method string of ``plan``, computed once per plan."""
    cached = plan.extra.get("refine")
    if cached is None:
        cached = plan.extra["refine"] = (
            _size(plan.chain),
            f"closed-form: {plan.description}, refined by Newton on the exact arm "
            f"(structure within {plan.deviation:.2g} of exact)")
    return cached  # type: ignore[return-value]


def refine(robot: Robot, plan: Plan, T: FloatArray, result: IKResult | IKBatchResult,
           q_near: Any, limits: bool) -> IKResult | IKBatchResult:
    """``result`` of the closed form of ``plan`` on poses ``T``, refined and certified.

    Parameters
    ----------
    robot : Robot
    plan : Plan
        The closed form that produced ``result``, with ``plan.deviation`` above
        :data:`~dhkin.tolerances.EXACT_TOL`.
    T : (4, 4) or (N, 4, 4) ndarray
        The target poses (world).
    result : IKResult or IKBatchResult
    q_near, limits
        As given to :func:`dhkin.ik.solve`, for the poses handed to the general 6R.

    Returns
    -------
    IKResult or IKBatchResult
        The same solutions, each reproducing its pose to ``SOLUTION_TOL`` × size, with
        their errors; poses where that failed solved by the general 6R.
    """
    size, method = _constants(plan)
    kernel = _kernel(robot)
    if kernel is not None:  # one compiled pass: polish the rough rows, say which pose failed
        return _refine_compiled(robot, kernel, size, method, T, result, q_near, limits)
    if isinstance(result, IKResult):
        x, error = np.array(result.q), np.array(result.error)
        rough = ~(error <= SOLUTION_TOL * size)  # the closed form may be exact regardless
        if np.any(rough):
            x[rough], error[rough] = _newton(robot, np.repeat(T[None], int(rough.sum()), axis=0),
                                             x[rough], size, error[rough])
        if not np.all(error <= SOLUTION_TOL * size):
            return _general(robot, T, q_near, limits)
        return IKResult(q=x, branches=result.branches, method=method, singular=result.singular,
                        reason=result.reason, error=error, within_limits=result.within_limits,
                        owned=True)
    pose_index, slot = np.nonzero(result.valid & ~(result.error <= SOLUTION_TOL * size))
    q = np.array(result.q)
    errors = np.array(result.error)
    x, error = _newton(robot, T[pose_index], q[pose_index, slot], size,
                       errors[pose_index, slot])
    q[pose_index, slot] = x
    errors[pose_index, slot] = error
    failed = np.zeros(result.valid.shape[0], dtype=bool)
    failed[pose_index[~(error <= SOLUTION_TOL * size)]] = True
    return _refined_batch(robot, method, T, result, q, errors, failed, q_near, limits)


def _refine_compiled(robot: Robot, kernel: tuple[Any, Any], size: float, method: str,
                     T: FloatArray, result: IKResult | IKBatchResult, q_near: Any,
                     limits: bool) -> IKResult | IKBatchResult:
    """:func:`refine` by the compiled :func:`_refine_range` (one call for every pose)."""
    run, chain = kernel
    if isinstance(result, IKResult):
        q = np.array(result.q[None], dtype=float)
        error = np.array(result.error[None], dtype=float)
        valid = np.ones(q.shape[:2], dtype=np.bool_)
    else:
        q = np.array(result.q, dtype=float)
        error = np.array(result.error, dtype=float)
        valid = np.ascontiguousarray(result.valid)
    failed = np.empty(q.shape[0], dtype=np.bool_)
    run(np.ascontiguousarray(T.reshape(-1, 4, 4), dtype=float), q, error, valid,
        SOLUTION_TOL * size, chain.links, chain.kinds, chain.modified, chain.base, chain.tool,
        NEWTON_STEPS, 1e-14 * size, failed)
    if isinstance(result, IKResult):
        if failed[0]:
            return _general(robot, T, q_near, limits)
        return IKResult(q=q[0], branches=result.branches, method=method,
                        singular=result.singular, reason=result.reason, error=error[0],
                        within_limits=result.within_limits, owned=True)
    return _refined_batch(robot, method, T, result, q, error, failed, q_near, limits)


def _refined_batch(robot: Robot, method: str, T: FloatArray, result: IKBatchResult,
                   q: FloatArray, error: FloatArray, failed: npt.NDArray[np.bool_], q_near: Any,
                   limits: bool) -> IKBatchResult:
    """The batch ``result`` with its refined rows ``q`` and ``error``, the poses ``failed``
    (N,) solved by the general 6R instead."""
    refined = IKBatchResult(q=q, valid=result.valid, branches=result.branches, method=method,
                            singular=result.singular, reason=result.reason, error=error,
                            within_limits=result.within_limits, owned=True)
    redo = np.flatnonzero(failed)
    if redo.size == 0:
        return refined
    near = None if q_near is None else np.broadcast_to(
        np.asarray(q_near, dtype=float).reshape(-1, robot.n), (T.shape[0], robot.n))[redo]
    other = _general(robot, T[redo], near, limits)
    assert isinstance(other, IKBatchResult)
    return _merge(refined, other, redo)


_polish: Any = None
_state: dict[str, Any] = {}


def _kernel(robot: Robot) -> tuple[Any, Any] | None:
    """The compiled :func:`_refine_range` and the robot's chain constants, or None: without
    numba, or where no compiled kernels run yet in this process (as
    :func:`dhkin.ik.numeric.newton_polish`)."""
    kernel = _state.get("kernel")
    if kernel is None:
        if not any(map(_kernels.ready, ("numeric", "general-6r", "closed-form"))):
            return None
        kernel = _state["kernel"] = _compile()
    if kernel is False:
        return None
    return kernel, polish_constants(robot)


def _compile() -> Any:
    """Compile :func:`_refine_range` (it calls numeric's compiled polish); False without
    numba (decided: no kernel)."""
    global _polish
    _polish = polish_kernel()
    if _polish is None:
        return False
    compiled = compile_functions(globals(), ("_refine_range",), nogil=True)
    return False if compiled is None else compiled[0]


def _refine_range(T: Any, q: Any, error: Any, valid: Any, tol: float, links: Any, kinds: Any,
                  modified: bool, base: Any, tool: Any, steps: int, converged: float,
                  failed: Any) -> None:  # pragma: no cover - compiled by numba
    """In place: every valid row of ``q`` (N, m, n) whose ``error`` is above ``tol`` polished
    towards ``T`` (N, 4, 4) by :func:`dhkin.ik.numeric.newton_polish`'s compiled loop (the
    same settings as :func:`_newton`, one call for all those rows); failed[k]: a valid row
    of pose k is still above it."""
    N, m, n = q.shape
    rows = 0
    for k in range(N):
        for s in range(m):
            if valid[k, s] and not error[k, s] <= tol:
                rows += 1
    targets, x = np.empty((rows, 4, 4)), np.empty((rows, n))
    owners, slots = np.empty(rows, dtype=np.int64), np.empty(rows, dtype=np.int64)
    r = 0
    for k in range(N):
        failed[k] = False
        for s in range(m):
            if valid[k, s] and not error[k, s] <= tol:
                targets[r] = T[k]
                x[r] = q[k, s]
                owners[r], slots[r] = k, s
                r += 1
    found, jacobians = np.empty(rows), np.empty((rows, 6, n))
    _polish(targets, x, links, kinds, modified, base, tool, steps, converged, 3, 0.7, 1e-14,
            found, jacobians)
    for r in range(rows):
        k, s = owners[r], slots[r]
        q[k, s] = x[r]
        error[k, s] = found[r]
        if not found[r] <= tol:
            failed[k] = True


def _newton(robot: Robot, targets: FloatArray, q: FloatArray, size: float,
            error: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
    """Newton steps from each row of ``q`` (K, n) to ``targets`` (K, 4, 4); rows and errors.

    ``error`` (K,): the rows' pose errors where the closed form measured them (the NumPy
    polish then starts from them instead of measuring again)."""
    if q.shape[0] == 0:
        return q, np.zeros(0)
    if compiled_running():
        x, error, _ = newton_polish(robot, targets, q, steps=NEWTON_STEPS,
                                    converged=1e-14 * size, stall_steps=3, stall_ratio=0.7,
                                    damping=1e-14)
        return x, error
    if error is None or np.isnan(error).any():  # not measured (check=False)
        error = pose_distance(robot.fk(q), targets)
    return polish(robot, q, targets, error)  # the error of each returned row, measured


def _general(robot: Robot, T: FloatArray, q_near: Any, limits: bool) -> IKResult | IKBatchResult:
    from dhkin.ik import general6r

    solved: IKResult | IKBatchResult = general6r.solve(robot, T, q_near=q_near, limits=limits)
    return solved


class _Merged(Sequence[Item]):
    """Per-pose items of a batch of which the poses ``rows`` come from ``other``."""

    def __init__(self, first: Sequence[Item], other: Sequence[Item], rows: np.ndarray) -> None:
        self._first, self._other = first, other
        self._position = np.full(len(first), -1)
        self._position[rows] = np.arange(rows.size)

    def __len__(self) -> int:
        return len(self._first)

    @overload
    def __getitem__(self, k: int) -> Item: ...

    @overload
    def __getitem__(self, k: slice) -> Sequence[Item]: ...

    def __getitem__(self, k: int | slice) -> Any:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        k = int(k) + (len(self) if k < 0 else 0)
        where = int(self._position[k])
        return self._first[k] if where < 0 else self._other[where]


def _merge(first: IKBatchResult, other: IKBatchResult, rows: np.ndarray) -> IKBatchResult:
    """``first`` with the poses ``rows`` replaced by the results ``other``."""
    _N, m1, _n = first.q.shape
    width = max(m1, other.q.shape[1])

    def widen(array: np.ndarray, fill: Any) -> np.ndarray:
        out = np.full((array.shape[0], width, *array.shape[2:]), fill, dtype=array.dtype)
        out[:, :array.shape[1]] = array
        return out

    q, valid = widen(first.q, np.nan), widen(first.valid, False)
    error, within = widen(first.error, np.nan), widen(first.within_limits, False)
    q[rows] = widen(other.q, np.nan)
    valid[rows] = widen(other.valid, False)
    error[rows] = widen(other.error, np.nan)
    within[rows] = widen(other.within_limits, False)
    singular = first.singular.copy()
    singular[rows] = other.singular
    reasons = _Merged(first.reason, other.reason, rows)
    due = singular | ~valid.any(axis=1)
    return IKBatchResult(
        q=q, valid=valid, branches=_Merged(first.branches, other.branches, rows),
        method=f"{first.method}; {rows.size} pose(s) by the general 6R",
        singular=singular, reason=ReasonTable(due, reasons.__getitem__),  # type: ignore[arg-type]
        error=error, within_limits=within, owned=True)
