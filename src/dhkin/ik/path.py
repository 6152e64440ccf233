r"""Inverse kinematics along a path: the joint path of least motion over every solution.

:func:`solve` is what :meth:`dhkin.Robot.ik_path` calls. For N poses it solves
every waypoint at once (the batched closed form, or the general 6R), then chooses
one solution per waypoint by dynamic programming over the solutions of
consecutive waypoints (Viterbi): the chosen path minimises, lexicographically,

1. the number of *breaks*: steps larger than ``max_step``, and
2. the total joint motion :math:`\sum_k \lVert W (q_k - q_{k-1}) \rVert` (the L∞
   norm by default, ``weights`` W per joint),

so that a path that can be followed continuously is, and one that cannot breaks
as few times as possible. Each DP step is one operation on an (m, m) array of
the m solutions of two consecutive waypoints; there is no loop over solutions.

Revolute joints are compared modulo 2π where the joint can turn a full turn
(unlimited, or limits 2π apart or more): a step is the short way round, and the
chosen path is then *unwrapped* (:func:`numpy.unwrap`) and shifted by multiples of
2π into the joint limits, so that no step is a 2π flip. Where an unwrapped joint
would pass its limit the path breaks there (the joint has to unwind) and the
break says which joint and which limit. Joints whose limits are less than 2π
apart have one value per solution inside them and are compared as they are.

Arms without all-solution inverse kinematics (7 joints, or ``method="numeric"``)
go to :mod:`dhkin.ik.continuation`, with the same result.

Examples
--------
>>> import numpy as np, dhkin
>>> robot = dhkin.models.puma560()
>>> poses = dhkin.path.line(robot.fk([0, 0.2, -0.3, 0.4, 0.6, 0.1]),
...                         robot.fk([0.5, 0.4, -0.5, 0.1, 0.9, -0.2]), 50)
>>> path = robot.ik_path(poses, q_start=[0, 0.2, -0.3, 0.4, 0.6, 0.1])
>>> path.breaks, bool(path.max_step < 0.05)
([], True)
>>> bool(np.allclose(robot.fk(path.q), poses, atol=1e-10))
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_flag, as_float_array, as_joint_values
from dhkin.errors import DHKinError, InvalidPoseError, NoClosedFormError
from dhkin.ik.result import BranchTable, IKBatchResult

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["DEFAULT_MAX_STEP", "PathResult", "StepNorm", "nearest_representative", "solve"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DEFAULT_MAX_STEP = 0.5
"""The largest step between consecutive waypoints that is not a break, by default
[rad for revolute joints, m for prismatic ones, in the measure of ``norm`` and
``weights``]. About 29°: far above the step of any densely sampled path, far below
the ~π jump of a branch flip."""

CHUNK = 4096
"""Waypoints solved per IK call (and per progress report)."""

MAX_STATES = 64
"""At most this many states per waypoint (solutions times values inside the limits of
the joints that must be kept from unwinding) in the dynamic programme."""

PAIRS = 4096
"""Pairs of transition matrices multiplied per array operation (bounds the memory)."""

TWO_PI = 2.0 * math.pi



class StepNorm(StrEnum):
    """How a joint step is measured: ``"max"`` (L∞, the default), ``"euclidean"`` (L2),
    ``"sum"`` (L1) of the weighted joint differences."""

    MAX = "max"
    EUCLIDEAN = "euclidean"
    SUM = "sum"


@dataclass(frozen=True, eq=False)
class PathResult:
    """The joint path chosen for N waypoints.

    Attributes
    ----------
    q : (N, n) ndarray
        The joint values at each waypoint; NaN rows where there is no solution.
        Revolute joints are unwrapped (continuous, no 2π flips) inside their limits.
    branches : tuple of tuple of str
        The branch labels of each waypoint's solution (``()`` where there is none).
    breaks : list of (int, str)
        Each waypoint where the path cannot continue within ``max_step`` (from the
        waypoint before it), with the reason in numbers: it leaves the workspace, it
        crosses a singularity (which one), a joint reaches a limit (which one).
        Empty where the whole path is continuous.
    max_step : float
        The largest step between consecutive waypoints that have solutions (and from
        ``q_start`` to the first), in the measure of the limit (weighted L∞ by
        default) [rad, m]; 0.0 for a path of one waypoint.
    max_step_at : int
        The waypoint k at whose arrival that step happens (from waypoint k - 1, or
        from ``q_start`` when k = 0); -1 where there is no step.
    total_motion : float
        The sum of the steps (breaks included; nothing across waypoints without a
        solution).
    step : (N,) ndarray
        The step arriving at each waypoint; NaN where there is none.
    singular : (N,) ndarray of bool
        Waypoints whose pose is singular, or where the path crosses a singularity
        (its branch label changes there, with or without a break).
    crossings : list of (int, str)
        The waypoints where the path passes continuously from one branch to another
        (through or near a singularity), and which labels change.
    method : str
        How the solutions were found and chosen.
    max_step_limit : float
        The step limit that was applied.
    """

    q: FloatArray
    branches: tuple[tuple[str, ...], ...]
    breaks: list[tuple[int, str]]
    max_step: float
    max_step_at: int
    total_motion: float
    step: FloatArray
    singular: BoolArray
    crossings: list[tuple[int, str]] = field(default_factory=list)
    method: str = ""
    max_step_limit: float = DEFAULT_MAX_STEP

    def __post_init__(self) -> None:
        for name in ("q", "step", "singular"):
            getattr(self, name).setflags(write=False)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @property
    def reached(self) -> BoolArray:
        """(N,) bool: the waypoints that have a solution."""
        return np.asarray(~np.isnan(self.q).any(axis=1))

    @property
    def continuous(self) -> bool:
        """No break: every step is within the limit and every waypoint has a solution."""
        return not self.breaks

    def __repr__(self) -> str:
        lines = [f"PathResult({len(self)} waypoints, {len(self.breaks)} break(s), "
                 f"max_step={self.max_step:.4g} at waypoint {self.max_step_at}, "
                 f"total_motion={self.total_motion:.4g}, method={self.method!r})"]
        lines += [f"  break at waypoint {k}: {reason}" for k, reason in self.breaks]
        lines += [f"  crossing at waypoint {k}: {text}" for k, text in self.crossings]
        return "\n".join(lines)


# ---------------------------------------------------------------------- validation


@dataclass(frozen=True)
class Options:
    """The validated options of a path problem, shared by both solvers."""

    q_start: FloatArray | None
    max_step: float
    weights: FloatArray
    norm: StepNorm
    branch: tuple[str, ...]
    limits: bool


def as_poses(poses: Any) -> FloatArray:
    """``poses`` as an (N, 4, 4) float array with N >= 1 (rigidity is checked by the IK)."""
    poses = as_float_array(poses, "poses")
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or poses.shape[0] == 0:
        raise InvalidPoseError(
            f"`poses` must have shape (N, 4, 4) with N >= 1 (one pose per waypoint), "
            f"got {poses.shape}.")
    return poses


def options(robot: Robot, q_start: Any, max_step: Any, weights: Any, norm: Any,
            branch: Any, limits: bool) -> Options:
    """Check the options of :func:`solve`, naming the bad one."""
    start = None
    if q_start is not None:
        start = as_joint_values(q_start, robot.n, "q_start")
        if start.shape != (robot.n,):
            raise DHKinError(f"`q_start` must have shape ({robot.n},), got {start.shape}.")
    if max_step is None:
        limit = DEFAULT_MAX_STEP
    else:
        if isinstance(max_step, bool) or not isinstance(max_step, (int, float, np.number)) \
                or not float(max_step) > 0.0:
            raise DHKinError(f"`max_step` must be a number > 0 (math.inf for no limit), "
                             f"got {max_step!r}.")
        limit = float(max_step)
    if weights is None:
        w = np.ones(robot.n)
    else:
        w = as_float_array(weights, "weights")
        if w.shape != (robot.n,):
            raise DHKinError(f"`weights` must have one value per joint, shape ({robot.n},), "
                             f"got {w.shape}.")
        if not (np.isfinite(w).all() and (w >= 0).all() and (w > 0).any()):
            raise DHKinError(f"`weights` must be finite, >= 0 and not all 0, got {w.tolist()}.")
    try:
        step_norm = StepNorm(norm)
    except ValueError:
        raise DHKinError(f"`norm` must be one of {', '.join(StepNorm)}, got {norm!r}.") from None
    if branch is None:
        labels: tuple[str, ...] = ()
    elif isinstance(branch, str):
        labels = (branch,)
    elif isinstance(branch, Sequence) and all(isinstance(label, str) for label in branch):
        labels = tuple(branch)
    else:
        raise DHKinError(f"`branch` must be a label or a sequence of labels such as "
                         f"('left', 'elbow-up'), got {branch!r}.")
    return Options(start, limit, w, step_norm, labels, as_flag(limits, "limits"))


# ---------------------------------------------------------------------- joint values


def nearest_representative(q: npt.ArrayLike, x: npt.ArrayLike, lower: npt.ArrayLike,
                           upper: npt.ArrayLike) -> FloatArray:
    """The value ``q + 2πk`` inside ``[lower, upper]`` nearest to ``x``, per entry.

    Where no such value exists (limits less than 2π apart that miss ``q`` modulo
    2π) the nearest value to ``x`` regardless of the limits; where the limits are
    infinite, ``x + wrap(q - x)``. Everything broadcasts.

    >>> round(float(nearest_representative(-0.1, 6.0, -2 * np.pi, 2 * np.pi)), 12)
    6.18318530718
    >>> round(float(nearest_representative(0.1, 6.0, -2 * np.pi, 2 * np.pi)), 12)  # 6.38 is out
    0.1
    """
    q, x, lower, upper = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                               for v in (q, x, lower, upper)))
    free = x + (np.pi - np.mod(np.pi - (q - x), TWO_PI))
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(lower) & np.isfinite(upper)
        low = np.where(finite, lower, 0.0)
        first = low + np.mod(q - low, TWO_PI)  # the lowest value >= lower
        last = np.floor((np.where(finite, upper, 0.0) - first) / TWO_PI)
        turns = np.clip(np.round((x - first) / TWO_PI), 0.0, np.maximum(last, 0.0))
        bounded = first + TWO_PI * turns
    ok = finite & (last >= 0)
    return np.where(ok, bounded, free)


def _joint_classes(robot: Robot, limits: bool) -> tuple[BoolArray, BoolArray]:
    """(turning, bounded): revolute joints compared modulo 2π, and those of them whose
    finite limits the unwrapped path must be fitted into."""
    revolute = np.array([kind == "R" for kind in robot.kinds])
    low, high = robot.qlim
    finite = np.isfinite(low) & np.isfinite(high)
    narrow = finite & (high - low < TWO_PI) & limits
    turning: BoolArray = revolute & ~narrow
    return turning, np.asarray(turning & finite & limits)


def step_sizes(diff: FloatArray, weights: FloatArray, norm: StepNorm) -> FloatArray:
    """The size of joint steps ``diff`` (..., n) in the weighted ``norm``."""
    scaled = np.abs(diff)
    if not (weights == 1.0).all():
        scaled *= weights
    if norm is StepNorm.MAX:
        out: FloatArray = scaled.max(axis=-1)
    elif norm is StepNorm.SUM:
        out = scaled.sum(axis=-1)
    else:
        out = np.sqrt(np.einsum("...i,...i->...", scaled, scaled))
    return out


def _difference(a: FloatArray, b: FloatArray, turning: BoolArray) -> FloatArray:
    """``b - a``, the short way round for the joints that turn."""
    diff = b - a
    if turning.all():
        diff -= TWO_PI * np.round(diff / TWO_PI)
    elif turning.any():
        part = diff[..., turning]
        diff[..., turning] = part - TWO_PI * np.round(part / TWO_PI)
    return diff


# ---------------------------------------------------------------------- the solver


def solve(
    robot: Robot,
    poses: npt.ArrayLike,
    q_start: npt.ArrayLike | None = None,
    max_step: float | None = None,
    weights: npt.ArrayLike | None = None,
    *,
    norm: str = "max",
    branch: str | Sequence[str] | None = None,
    limits: bool = True,
    method: str = "auto",
    progress: Callable[[int], None] | None = None,
    **numeric_options: Any,
) -> PathResult:
    """The joint path through ``poses`` of least joint motion, over every IK solution.

    Parameters
    ----------
    robot : Robot
    poses : (N, 4, 4) array_like
        The tool poses of the waypoints, in the world frame (:mod:`dhkin.path`
        makes lines, arcs and paths through waypoints).
    q_start : (n,) array_like, optional
        Where the arm starts: the step from it to the first waypoint counts (in the
        motion and against ``max_step``), and revolute joints are unwrapped from
        it. None: the start is free (any solution of the first waypoint).
    max_step : float, optional
        The largest step between consecutive waypoints that is not a break [rad, m,
        in the weighted ``norm``]; :data:`DEFAULT_MAX_STEP` by default, ``math.inf``
        for none.
    weights : (n,) array_like, optional
        Per-joint weights of the steps (>= 0); ones by default.
    norm : {"max", "euclidean", "sum"}
        How a step is measured (:class:`StepNorm`); L∞ by default.
    branch : str or sequence of str, optional
        Labels every chosen solution must carry, such as ``("elbow-up",)`` or
        ``("left", "no-flip")``; waypoints without such a solution are breaks.
    limits : bool
        Respect the joint limits (the IK's ``limits``, and the unwrapping).
    method : {"auto", "analytic", "numeric"}
        As for :meth:`dhkin.Robot.ik`; ``"numeric"``, or an arm without a closed form
        or general-6R solver, follows the path by continuation
        (:func:`dhkin.ik.continuation.solve`).
    progress : callable, optional
        Called with the number of waypoints done after each chunk.
    **numeric_options
        Passed to the numerical solver by continuation (``tol``, ``iterations``, ...).

    Returns
    -------
    PathResult

    Raises
    ------
    InvalidPoseError
        ``poses`` is not (N, 4, 4), or holds a pose that is not rigid.
    DHKinError
        A bad option, naming it; a ``branch`` label that no solution carries.
    """
    poses = as_poses(poses)
    checked = options(robot, q_start, max_step, weights, norm, branch, limits)
    if method not in ("auto", "analytic", "numeric"):
        raise DHKinError(f"`method` must be one of auto, analytic, numeric, got {method!r}.")
    if method == "numeric" or numeric_options or not _all_solutions(robot, method):
        from dhkin.ik import continuation

        return continuation.solve(robot, poses, checked, progress, **numeric_options)
    result = _solve_chunks(robot, poses, limits, progress)
    return choose(robot, poses, result, checked)


def _all_solutions(robot: Robot, method: str) -> bool:
    """Whether robot.ik gives every solution (a closed form, calibrated, the general 6R)."""
    from dhkin.ik import general6r
    from dhkin.ik.closed_form import plan_of

    try:
        plan_of(robot)
    except NoClosedFormError:
        if method == "analytic":
            if not general6r.applies(robot):
                raise
            return True
        return robot.n == 6 and bool(general6r.applies(robot))
    return True


def _solve_chunks(robot: Robot, poses: FloatArray, limits: bool,
                  progress: Callable[[int], None] | None) -> IKBatchResult:
    """``robot.ik(poses)`` in chunks of :data:`CHUNK`, reporting progress."""
    N = poses.shape[0]
    if N <= CHUNK:
        result = robot.ik(poses, limits=limits, method="analytic")
        if progress is not None:
            progress(N)
        assert isinstance(result, IKBatchResult)
        return result
    parts = []
    for start in range(0, N, CHUNK):
        part = robot.ik(poses[start:start + CHUNK], limits=limits, method="analytic")
        assert isinstance(part, IKBatchResult)
        parts.append(part)
        if progress is not None:
            progress(part.q.shape[0])
    return _concatenate(parts)


def _concatenate(parts: list[IKBatchResult]) -> IKBatchResult:
    """One batch result of consecutive chunks (padded to the widest)."""
    m = max(part.q.shape[1] for part in parts)
    n = parts[0].q.shape[2]

    def pad(array: npt.NDArray[Any], fill: Any) -> npt.NDArray[Any]:
        out = np.full((array.shape[0], m, *array.shape[2:]), fill, dtype=array.dtype)
        out[:, :array.shape[1]] = array
        return out

    q = np.concatenate([pad(part.q, np.nan) for part in parts]) if m else \
        np.zeros((sum(len(p) for p in parts), 0, n))
    valid = np.concatenate([pad(part.valid, False) for part in parts])
    reasons = [reason for part in parts for reason in part.reason]
    if all(isinstance(part.branches, BranchTable) for part in parts):
        tables = [part.branches for part in parts if isinstance(part.branches, BranchTable)]
        branches: Sequence[Any] = BranchTable(
            np.concatenate([pad(t.codes, 0) for t in tables]), valid, tables[0].names)
    else:
        branches = [b for part in parts for b in part.branches]
    return IKBatchResult(q=q, valid=valid, branches=branches, method=parts[0].method,
                         singular=np.concatenate([part.singular for part in parts]),
                         reason=tuple(reasons))


def _codes(result: IKBatchResult) -> tuple[npt.NDArray[np.int64], list[tuple[str, ...]], bool]:
    """(codes (N, m), labels of each code, structural): the branch of every solution as an
    integer; ``structural`` where the labels name closed-form branches (bit codes)."""
    table = result.branches
    if isinstance(table, BranchTable):
        count = 1 << len(table.names)
        return (np.array(table.codes, dtype=np.int64),
                [table.labels(code) for code in range(count)], True)
    N, m = result.valid.shape
    codes = np.zeros((N, m), dtype=np.int64)
    index: dict[tuple[str, ...], int] = {}
    for k in range(N):  # labels of solvers without bit codes (the general 6R's roots)
        for j, label in enumerate(table[k]):
            codes[k, np.flatnonzero(result.valid[k])[j]] = index.setdefault(tuple(label),
                                                                            len(index))
    return codes, list(index), False


def _branch_mask(codes: npt.NDArray[np.int64], labels: list[tuple[str, ...]],
                 required: tuple[str, ...]) -> BoolArray:
    """Which solutions carry every label of ``required``."""
    known = {label for labels_of in labels for label in labels_of}
    unknown = [label for label in required if label not in known]
    if unknown:
        raise DHKinError(
            f"`branch`: {', '.join(map(repr, unknown))} is not a branch label of this arm's "
            f"solutions; they are {', '.join(sorted(known)) or '(none)'}.")
    table = np.array([all(label in labels_of for label in required) for labels_of in labels],
                     dtype=bool)
    return table[codes] if codes.size else np.zeros(codes.shape, dtype=bool)


def choose(robot: Robot, poses: FloatArray, result: IKBatchResult,
           checked: Options) -> PathResult:
    """The path of least motion through the solutions ``result`` of ``poses``."""
    N, _m, n = result.q.shape
    turning, bounded = _joint_classes(robot, checked.limits)
    codes, labels, structural = _codes(result)
    usable = result.valid.copy()
    Q = _tune_singular(robot, poses, result, codes, usable, turning, checked)
    if checked.branch:
        usable &= _branch_mask(codes, labels, checked.branch)
    reached = usable.any(axis=1)
    rows = np.flatnonzero(reached)
    low, high = robot.qlim
    expanded = np.zeros(n, dtype=bool)
    while True:
        # joints that had to unwind at a limit get one state per value inside their limits
        joints = np.flatnonzero(expanded)
        Qx, usable_x, codes_x = _expand(Q, usable, codes, joints, low, high)
        choice = np.zeros(N, dtype=np.int64)
        if rows.size:
            choice[rows] = _viterbi(Qx, usable_x, rows, turning & ~expanded, checked)
        q = np.full((N, n), np.nan)
        q[rows] = Qx[rows, choice[rows]]
        limit_breaks: dict[int, str] = {}
        unwound = np.zeros(n, dtype=bool)
        if rows.size:
            q[rows] = _unwrap(robot, q[rows], rows, turning & ~expanded, bounded & ~expanded,
                              checked, limit_breaks, unwound)
        more = expanded | unwound
        if not unwound.any() or usable.shape[1] << int(more.sum()) > MAX_STATES:
            break
        expanded = more
    codes = codes_x
    chosen = codes[np.arange(N), choice] if codes.shape[1] else np.zeros(N, dtype=np.int64)
    flags: list[bool] = np.asarray(reached, dtype=bool).tolist()
    branches = tuple([labels[c] if ok else () for c, ok in zip(chosen.tolist(), flags)])
    from dhkin.ik._path_breaks import finish

    return finish(robot, q, rows, branches, chosen, structural, result, usable, limit_breaks,
                  checked, f"{result.method}; path: least motion over every solution")


def _viterbi(Q: FloatArray, usable: BoolArray, rows: npt.NDArray[np.intp], turning: BoolArray,
             checked: Options) -> npt.NDArray[np.int64]:
    """The solution index at each waypoint of ``rows`` on the path of fewest breaks, then
    least motion (dynamic programming over consecutive waypoints)."""
    T = rows.size
    sub = Q[rows]
    ok = usable[rows]
    m = sub.shape[1]
    adjacent = np.diff(rows) == 1  # a gap (waypoints without solution) is a break anyway
    # the step cost of every pair of solutions of consecutive waypoints, in blocks
    first = np.where(ok[0], 0.0, np.inf)
    if checked.q_start is not None:
        size = step_sizes(_difference(checked.q_start, sub[0], turning), checked.weights,
                          checked.norm)
        first = np.where(ok[0], size, np.inf)
    cost = np.empty((T - 1, m, m))
    largest = 0.0
    # joints first, so that the norm over the joints is an operation on whole (m, m)
    # blocks rather than a reduction over a short trailing axis
    by_joint = np.ascontiguousarray(np.where(ok[..., None], sub, np.nan).transpose(2, 0, 1))
    for start in range(0, T - 1, CHUNK):
        stop = min(start + CHUNK, T - 1)
        size = _pair_sizes(by_joint[:, start:stop + 1], turning, checked)
        largest = max(largest, float(np.fmax.reduce(size, axis=None, initial=0.0)))
        np.copyto(cost[start:stop], size)
    np.nan_to_num(cost, copy=False, nan=np.inf)  # pairs with a missing solution
    big = largest * T + float(np.fmax.reduce(first[np.isfinite(first)], initial=0.0)) + 1.0
    # a break costs more than any motion: fewest breaks first, then least motion
    cost += big * ((cost > checked.max_step) & adjacent[:, None, None])
    if checked.q_start is not None:
        first = first + big * (first > checked.max_step)
    return _least_path(first, cost)


def _pair_sizes(by_joint: FloatArray, turning: BoolArray, checked: Options) -> FloatArray:
    """The step sizes (T - 1, m, m) between every solution of consecutive waypoints, from
    solutions laid out joint first (n, T, m); NaN where one is missing."""
    total: FloatArray | None = None
    for joint in range(by_joint.shape[0]):
        values = by_joint[joint]
        diff = values[1:, None, :] - values[:-1, :, None]
        if turning[joint]:
            diff -= TWO_PI * np.round(diff / TWO_PI)
        np.abs(diff, out=diff)
        if checked.weights[joint] != 1.0:
            diff *= checked.weights[joint]
        if total is None:
            total = diff if checked.norm is not StepNorm.EUCLIDEAN else diff * diff
        elif checked.norm is StepNorm.MAX:
            np.maximum(total, diff, out=total)
        elif checked.norm is StepNorm.SUM:
            total += diff
        else:
            total += diff * diff
    assert total is not None
    return np.sqrt(total) if checked.norm is StepNorm.EUCLIDEAN else total


def _least_path(first: FloatArray, cost: FloatArray) -> npt.NDArray[np.int64]:
    """The state sequence of least total cost: ``first`` (m,) the cost of each state at
    the first waypoint, ``cost`` (T - 1, m, m) that of each transition.

    The path costs are min-plus products of the transition matrices, and that product
    is associative: instead of T - 1 dependent steps, consecutive matrices are paired
    and multiplied all at once, log2(T) times (recording each pair's best middle
    state), and the path is read back from the whole product down to single steps.
    Each level is one array operation over (pairs, m, m, m).
    """
    steps, m = cost.shape[0], first.shape[0]
    if steps == 0:
        return np.array([int(np.argmin(first))], dtype=np.int64)
    size = 1 << (steps - 1).bit_length()
    identity = np.full((m, m), np.inf)
    np.fill_diagonal(identity, 0.0)
    level = np.concatenate([cost, np.broadcast_to(identity, (size - steps, m, m))])
    middles = []
    while level.shape[0] > 1:
        pairs = level.shape[0] // 2
        middle = np.empty((pairs, m, m), dtype=np.int64)
        product = np.empty((pairs, m, m))
        for begin in range(0, pairs, PAIRS):
            end = min(begin + PAIRS, pairs)
            total = level[2 * begin:2 * end:2, :, :, None] + level[2 * begin + 1:2 * end:2,
                                                                   None, :, :]
            best = total.argmin(axis=2)
            middle[begin:end] = best
            product[begin:end] = np.take_along_axis(total, best[:, :, None, :], axis=2)[:, :, 0]
        middles.append(middle)
        level = product
    start, end = divmod(int(np.argmin(first[:, None] + level[0])), m)
    states = np.array([start, end], dtype=np.int64)
    for middle in reversed(middles):
        inner = middle[np.arange(middle.shape[0]), states[:-1], states[1:]]
        finer = np.empty(2 * states.size - 1, dtype=np.int64)
        finer[0::2] = states
        finer[1::2] = inner
        states = finer
    return states[:steps + 1]


def _tune_singular(robot: Robot, poses: FloatArray, result: IKBatchResult,
                   codes: npt.NDArray[np.int64], valid: BoolArray, turning: BoolArray,
                   checked: Options) -> FloatArray:
    """The solutions (N, m, n) with those of singular waypoints (a continuum each) tuned
    to the waypoint before: the solution of each branch is the one of that continuum
    nearest to the same branch's solution there (to ``q_start`` at the first waypoint),
    so that the path can pass through the singularity without a jump. ``codes`` and
    ``valid`` are updated in place."""
    Q = np.array(result.q)
    _, m, n = Q.shape
    singular = np.flatnonzero(np.asarray(result.singular) & valid.any(axis=1))
    if not singular.size or not m:
        return Q
    first = singular == 0
    if first.any() and checked.q_start is None:
        singular, first = singular[~first], first[~first]
        if not singular.size:
            return Q
    before = np.where(first, 0, singular - 1)
    reference = np.where(first[:, None, None], np.broadcast_to(
        checked.q_start if checked.q_start is not None else np.zeros(n), (singular.size, m, n)),
        Q[before])
    known = np.where(first[:, None], True, result.valid[before])
    again = robot.ik(np.repeat(poses[singular], m, axis=0),
                     q_near=np.where(known[..., None], reference, 0.0).reshape(-1, n),
                     limits=checked.limits, method="analytic")
    assert isinstance(again, IKBatchResult)
    if again.q.shape[1] == 0:
        return Q
    tuned = again.q.reshape(singular.size, m, -1, n)
    tuned_codes = np.asarray(again.branches.codes if isinstance(again.branches, BranchTable)
                             else np.zeros(again.valid.shape, dtype=np.int64)
                             ).reshape(singular.size, m, -1)
    tuned_valid = again.valid.reshape(singular.size, m, -1)
    wanted = np.where(first[:, None], codes[singular], codes[before])  # (S, m): branch of i
    # for predecessor i: the tuned solution of its branch, else the nearest tuned one
    distance = step_sizes(_difference(reference[:, :, None, :], tuned, turning),
                          checked.weights, checked.norm)
    distance = np.where(tuned_valid, distance, np.inf)
    same = tuned_valid & (tuned_codes == wanted[:, :, None])
    pick = np.where(same.any(axis=2), same.argmax(axis=2), distance.argmin(axis=2))
    picked = np.take_along_axis(tuned, pick[:, :, None, None], axis=2)[:, :, 0]
    picked_code = np.take_along_axis(tuned_codes, pick[:, :, None], axis=2)[:, :, 0]
    fine = known & np.take_along_axis(tuned_valid, pick[:, :, None], axis=2)[:, :, 0]
    # column i of the singular waypoint: the solution that continues from solution i
    # before it (or, where that one is missing, the solution that was there)
    rows_s, rows_i = np.nonzero(fine)
    Q[singular[rows_s], rows_i] = picked[rows_s, rows_i]
    codes[singular[rows_s], rows_i] = picked_code[rows_s, rows_i]
    valid[singular[rows_s], rows_i] = True
    return Q


def _expand(Q: FloatArray, usable: BoolArray, codes: npt.NDArray[np.int64],
            joints: npt.NDArray[np.intp], low: FloatArray, high: FloatArray,
            ) -> tuple[FloatArray, BoolArray, npt.NDArray[np.int64]]:
    """Each solution repeated once per combination of the values of ``joints`` inside
    their limits (the two lowest 2π-equivalents of each): up to (N, m·2^J, n) states,
    packed to the largest number inside the limits at one waypoint."""
    if not joints.size:
        return Q, usable, codes
    N, m, n = Q.shape
    combinations = 1 << joints.size
    out = np.repeat(Q[:, :, None, :], combinations, axis=2)
    ok = np.repeat(usable[:, :, None], combinations, axis=2)
    for bit, joint in enumerate(joints.tolist()):
        turn = (np.arange(combinations) >> bit) & 1
        lowest = low[joint] + np.mod(Q[:, :, joint] - low[joint], TWO_PI)
        value = lowest[:, :, None] + TWO_PI * turn
        out[:, :, :, joint] = value
        with np.errstate(invalid="ignore"):
            ok &= value <= high[joint] + 1e-9
    out, ok = out.reshape(N, m * combinations, n), ok.reshape(N, m * combinations)
    # packed: the states inside the limits first, as many columns as the most of them
    order = np.argsort(~ok, axis=1, kind="stable")[:, :max(int(ok.sum(axis=1).max()), 1)]
    return (np.take_along_axis(out, order[:, :, None], axis=1),
            np.take_along_axis(ok, order, axis=1),
            np.take_along_axis(np.repeat(codes, combinations, axis=1), order, axis=1))


def _unwrap(robot: Robot, q: FloatArray, rows: npt.NDArray[np.intp], turning: BoolArray,
            bounded: BoolArray, checked: Options, limit_breaks: dict[int, str],
            unwound: BoolArray) -> FloatArray:
    """The chosen solutions (T, n) made continuous: joints that turn are unwrapped from
    ``q_start`` (or the first solution) and shifted by 2π into their limits; where one
    cannot stay inside them the path breaks (recorded in ``limit_breaks``, and the joint
    marked in ``unwound``)."""
    q = q.copy()
    low, high = robot.qlim
    for joint in np.flatnonzero(turning):
        values = np.unwrap(q[:, joint])
        if checked.q_start is not None:
            anchor = float(checked.q_start[joint])
        else:
            anchor = float(q[0, joint])
        if not bounded[joint]:
            values += float(nearest_representative(values[0], anchor, -np.inf, np.inf)) \
                - values[0]
            q[:, joint] = values
            continue
        before = len(limit_breaks)
        fitted = _fit(values, float(low[joint]), float(high[joint]), anchor, int(joint), rows,
                      checked.q_start is not None, limit_breaks)
        unwound[joint] = bool(np.any(np.abs(np.diff(fitted - values)) > 1.0)) or \
            len(limit_breaks) > before
        q[:, joint] = fitted
    return q


def _fit(values: FloatArray, low: float, high: float, anchor: float, joint: int,
         rows: npt.NDArray[np.intp], anchored: bool, limit_breaks: dict[int, str]
         ) -> FloatArray:
    """``values`` (an unwrapped joint) shifted by multiples of 2π into [low, high], in
    stretches as long as possible; a new stretch begins where the joint would pass a limit."""
    out = values.copy()
    start = 0
    previous = anchor
    tol = 1e-9
    while start < values.size:
        rest = values[start:]
        lowest = math.ceil((low - tol - rest[0]) / TWO_PI)
        highest = math.floor((high + tol - rest[0]) / TWO_PI)
        shifts = np.arange(lowest, highest + 1) * TWO_PI
        if not shifts.size:  # no value of this joint inside its limits (cannot happen
            return out  # with limits: the IK keeps solutions inside them)
        moved = rest[None, :] + shifts[:, None]
        outside = (moved < low - tol) | (moved > high + tol)
        length = np.where(outside.any(axis=1), outside.argmax(axis=1), rest.size)
        if start == 0 and anchored:
            pick = int(np.argmin(np.abs(rest[0] + shifts - previous)))
        else:
            longest = length == length.max()
            pick = int(np.argmin(np.where(longest, np.abs(rest[0] + shifts - previous),
                                          np.inf)))
        stop = start + int(length[pick])
        out[start:stop] = rest[:stop - start] + shifts[pick]
        if stop < values.size:
            side = "upper" if moved[pick, stop - start] > high else "lower"
            bound = high if side == "upper" else low
            limit_breaks.setdefault(int(rows[stop]), (
                f"joint {joint + 1} reaches its {side} limit {bound:.6g} rad (it is at "
                f"{out[stop - 1]:.6g} at waypoint {int(rows[stop - 1])} and turns on); "
                "it unwinds by 2π here"))
        previous = float(out[stop - 1])
        start = stop
    return out
