"""The breaks, crossings and steps of a chosen joint path, with their reasons in numbers.

:func:`finish` turns the joint path that :mod:`dhkin.ik.path` (or
:mod:`dhkin.ik.continuation`) chose into its :class:`~dhkin.ik.path.PathResult`:
the step arriving at each waypoint, one break per run of waypoints without a
solution, one per step beyond the limit (a singularity crossed, which one; a joint
that unwinds at a limit, which one; σ_min of the Jacobian), and the crossings.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dhkin.ik.path import TWO_PI, Options, PathResult, _difference, step_sizes
from dhkin.ik.result import IKBatchResult

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["finish"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_SINGULARITY_OF = {
    "left": "shoulder", "right": "shoulder",
    "elbow-up": "elbow", "elbow-down": "elbow", "reversed": "elbow", "extended": "elbow",
    "flip": "wrist", "no-flip": "wrist",
}
"""The singularity that a change of each closed-form branch label crosses."""


def finish(robot: Robot, q: FloatArray, rows: npt.NDArray[np.intp],
            branches: tuple[tuple[str, ...], ...], chosen: npt.NDArray[np.int64],
            structural: bool, result: IKBatchResult, usable: BoolArray,
            limit_breaks: dict[int, str], checked: Options, method: str) -> PathResult:
    """Steps, breaks with their reasons, crossings: the result of a chosen path."""
    N, n = q.shape
    turning = np.zeros(n, dtype=bool)  # q is unwrapped: steps are plain differences
    step = np.full(N, np.nan)
    if rows.size > 1:
        step[rows[1:]] = step_sizes(q[rows[1:]] - q[rows[:-1]], checked.weights, checked.norm)
        step[rows[1:][np.diff(rows) > 1]] = np.nan  # nothing is measured across a gap
    if checked.q_start is not None and rows.size and rows[0] == 0:
        step[0] = step_sizes(_difference(checked.q_start, q[0], turning), checked.weights,
                             checked.norm)
    breaks: dict[int, str] = {}
    _gap_breaks(result, usable, rows, checked, breaks)
    singular = np.asarray(result.singular, dtype=bool).copy()
    crossings: list[tuple[int, str]] = []
    if structural and rows.size > 1:
        changed = rows[1:][chosen[rows[1:]] != chosen[rows[:-1]]]
        for k in changed.tolist():
            singular[k] = True
            text = _crossing(branches[_previous(rows, k)], branches[k])
            if not (step[k] > checked.max_step):
                crossings.append((k, text))
    for k in np.flatnonzero(step > checked.max_step).tolist():
        before = _previous(rows, k) if k > rows[0] else -1
        breaks[k] = _step_reason(robot, k, before, q, step, checked, branches, result,
                                 structural, limit_breaks.get(k))
    for k, text in limit_breaks.items():
        breaks.setdefault(k, text)
    if rows.size and np.isfinite(step).any():
        at = int(np.nanargmax(step))
        largest = float(step[at])
    else:
        at, largest = -1, 0.0
    return PathResult(q=q, branches=branches, breaks=sorted(breaks.items()), max_step=largest,
                      max_step_at=at, total_motion=float(np.nansum(step)), step=step,
                      singular=singular, crossings=crossings, method=method,
                      max_step_limit=checked.max_step)


def _previous(rows: npt.NDArray[np.intp], k: int) -> int:
    return int(rows[np.searchsorted(rows, k) - 1])


def _crossing(before: tuple[str, ...], after: tuple[str, ...]) -> str:
    """Which singularity a change of branch labels crosses, in words."""
    parts = []
    for old, new in zip(before, after):
        if old != new:
            name = _SINGULARITY_OF.get(new, "a")
            parts.append(f"the {name} singularity ({old} → {new})")
    return "crosses " + " and ".join(parts) if parts else "changes branch"


def _gap_breaks(result: IKBatchResult, usable: BoolArray, rows: npt.NDArray[np.intp],
                checked: Options, breaks: dict[int, str]) -> None:
    """One break at the first waypoint of every run of waypoints without a solution."""
    missing = ~usable.any(axis=1)
    if not missing.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[False], missing, [False]]).astype(np.int8)))
    for begin, end in zip(edges[::2].tolist(), edges[1::2].tolist()):
        where = f"waypoint {begin} has" if end - begin == 1 else \
            f"waypoints {begin}..{end - 1} have"
        if result.valid[begin].any():
            why = (f"none of its {int(result.valid[begin].sum())} solution(s) is in the "
                   f"branch {'/'.join(checked.branch)}")
        else:
            why = result.reason[begin] or "no solution"
        back = f"; the path resumes at waypoint {end}" if end < usable.shape[0] else ""
        breaks[begin] = f"leaves the workspace ({where} no solution): {why}{back}"


def _step_reason(robot: Robot, k: int, before: int, q: FloatArray, step: FloatArray,
                 checked: Options,
                 branches: tuple[tuple[str, ...], ...], result: IKBatchResult,
                 structural: bool, limit: str | None) -> str:
    """Why the step arriving at waypoint k exceeds the limit, in numbers."""
    origin = checked.q_start if before < 0 else q[before]
    assert origin is not None
    diff = q[k] - origin
    big = np.flatnonzero(np.abs(diff) * checked.weights > checked.max_step)
    if not big.size:
        big = np.array([int(np.argmax(np.abs(diff) * checked.weights))])
    moves = ", ".join(f"joint {j + 1} by {diff[j]:+.4g}" for j in big.tolist())
    text = (f"a step of {step[k]:.4g} (limit {checked.max_step:.4g}) "
            f"{'from q_start' if before < 0 else f'from waypoint {before}'}: {moves}")
    if limit is not None:
        return f"{text}; {limit}"
    turns = np.round(diff / TWO_PI)
    unwinding = [j for j in big.tolist() if turns[j] != 0 and robot.kinds[j] == "R"
                 and abs(diff[j] - TWO_PI * turns[j]) * checked.weights[j] <= checked.max_step]
    if unwinding:
        low, high = robot.qlim
        parts = [f"joint {j + 1} reaches its {'upper' if turns[j] < 0 else 'lower'} limit "
                 f"{(high[j] if turns[j] < 0 else low[j]):.6g} rad (it is at {origin[j]:.6g}) "
                 f"and unwinds by {TWO_PI * turns[j]:+.4g} here" for j in unwinding]
        return f"{text}; " + "; ".join(parts)
    if before >= 0 and structural and branches[before] != branches[k]:
        return f"{text}; {_crossing(branches[before], branches[k])}"
    singular = [j for j in (before, k) if j >= 0 and result.singular[j]]
    if singular:
        return f"{text}; the pose of waypoint {singular[0]} is singular: " \
               f"{result.reason[singular[0]]}"
    ends = np.stack([origin, q[k]])
    sigma = np.asarray(robot.singularity(ends).smallest_singular_value, dtype=float)
    near = f"smallest singular value of J {sigma[0]:.3g} before the step and {sigma[1]:.3g} " \
        "after it"
    source = "q_start" if before < 0 else f"waypoint {before}"
    if _nearest_step(origin, result, k, checked) <= checked.max_step:
        return (f"{text}; the path of fewest breaks changes branch here (the solution that "
                f"continues from {source} would break later, for more motion; {near})")
    return f"{text}; no solution of waypoint {k} is within the limit of {source} ({near})"


def _nearest_step(origin: FloatArray, result: IKBatchResult, k: int, checked: Options) -> float:
    """The smallest step from ``origin`` to a solution of waypoint k (modulo 2π)."""
    solutions = result.q[k][result.valid[k]]
    if not solutions.size:
        return math.inf
    turning = np.ones(origin.shape[0], dtype=bool)
    return float(step_sizes(_difference(origin, solutions, turning), checked.weights,
                            checked.norm).min())
