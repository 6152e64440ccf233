"""A path for arms without every-solution inverse kinematics: numerical continuation.

Redundant arms (7 joints) and ``method="numeric"`` have no finite list of solutions
to choose from, so :func:`solve` follows the path: each waypoint is solved by the
numerical solver (:func:`dhkin.ik.numeric.solve`) seeded from the solution of the
waypoint before, with one attempt and no random restart, so that it stays on the
branch it is on. Where the step to a waypoint exceeds ``max_step``, or the seeded
attempt fails, the Cartesian segment from the previous waypoint is cut in 2, 4, ...
:data:`MAX_HALVINGS` times as many pieces (:func:`dhkin.path.interpolate`) and
followed piece by piece. What still fails is a break, reported as
:func:`dhkin.ik.path.solve` reports them; the path then goes on from a fresh
solution with restarts.

The loop over waypoints is the continuation itself: each waypoint needs the one before.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin.errors import DHKinError
from dhkin.ik.path import (
    Options,
    PathResult,
    StepNorm,
    nearest_representative,
    step_sizes,
)
from dhkin.tolerances import EXACT_TOL

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["MAX_HALVINGS", "solve"]

FloatArray = npt.NDArray[np.float64]

MAX_HALVINGS = 4
"""A segment is cut into at most 2**MAX_HALVINGS pieces before its step is a break."""


def solve(robot: Robot, poses: FloatArray, checked: Options,
          progress: Callable[[int], None] | None = None, **numeric_options: Any) -> PathResult:
    """The joint path through ``poses`` by continuation (see the module's text).

    ``numeric_options`` go to :func:`dhkin.ik.numeric.solve` (``tol`` defaults to
    :data:`dhkin.tolerances.EXACT_TOL` here, so that every waypoint reproduces its
    pose to 1e-10).
    """
    from dhkin.ik import check_options, numeric
    from dhkin.ik._path_breaks import finish
    from dhkin.ik.result import IKBatchResult, IKResult

    check_options(numeric_options)
    if checked.branch:
        raise DHKinError("`branch` needs branch labels, which the numerical solver does not "
                         "give; leave it out for this arm (or method).")
    numeric_options = {"tol": EXACT_TOL} | numeric_options
    numeric_options.pop("q_near", None)
    restarts = int(numeric_options.pop("restarts", numeric.DEFAULT_RESTARTS))
    N, n = poses.shape[0], robot.n
    low, high = robot.qlim if checked.limits else (np.full(n, -np.inf), np.full(n, np.inf))
    revolute = np.array([kind == "R" for kind in robot.kinds])
    q = np.full((N, n), np.nan)
    reasons = [""] * N
    singular = np.zeros(N, dtype=bool)
    previous = checked.q_start
    previous_pose = None if previous is None else robot.fk(previous)

    def attempt(T: FloatArray, seed: FloatArray | None, tries: int) -> tuple[Any, str]:
        result = numeric.solve(robot, T, q_near=seed, limits=checked.limits, restarts=tries,
                               **numeric_options)
        assert isinstance(result, IKResult)
        if not len(result):
            return None, result.reason
        found = result.q[0]
        if seed is not None:  # the value of each revolute joint nearest the seed
            found = np.where(revolute, nearest_representative(found, seed, low, high), found)
        return found, ""

    def follow(T0: FloatArray, T1: FloatArray, seed: FloatArray) -> FloatArray | None:
        """The end of the path from ``seed`` (at T0) to T1, cut into ever more pieces."""
        from dhkin.path import interpolate

        for halvings in range(MAX_HALVINGS + 1):
            pieces = 1 << halvings
            current: FloatArray | None = seed
            for T in interpolate(T0, T1, np.arange(1, pieces + 1) / pieces):
                assert current is not None
                found, _ = attempt(T, current, 1)
                if found is None or _size(found - current, checked) > checked.max_step:
                    current = None
                    break
                current = found
            if current is not None:
                return current
        return None

    for k in range(N):
        found: FloatArray | None = None
        if previous is not None and previous_pose is not None:
            found = follow(previous_pose, poses[k], previous)
        if found is None:  # a first waypoint, or a break: any solution, near the last one
            found, reasons[k] = attempt(poses[k], previous, restarts)
        if found is not None:
            q[k] = found
            previous, previous_pose = found, poses[k]
            report = robot.singularity(found)
            if report.singular:
                singular[k] = True
                reasons[k] = (f"the Jacobian loses rank there (smallest singular value "
                              f"{float(report.smallest_singular_value):.3g})")
        if progress is not None:
            progress(1)
    reached = ~np.isnan(q).any(axis=1)
    rows = np.flatnonzero(reached)
    valid = reached[:, None]
    summary = IKBatchResult(q=q[:, None, :], valid=valid, method=numeric.METHOD,
                            singular=singular, reason=tuple(reasons))
    branches = tuple(() for _ in range(N))
    return finish(robot, q, rows, branches, np.zeros(N, dtype=np.int64), False, summary,
                  valid, {}, checked,
                  f"{numeric.METHOD}; path: continuation from the previous waypoint")


def _size(diff: FloatArray, checked: Options) -> float:
    return float(step_sizes(diff, checked.weights, StepNorm(checked.norm)))
