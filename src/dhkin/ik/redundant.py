r"""The solution nearest to ``q_near`` over the whole self-motion of a 7-joint arm (issue 18).

A 7-joint arm reaches a pose along a one-parameter family of configurations, the
self-motion. With one end joint k (1 or 7) locked at a value v the arm is a 6-joint
chain with finitely many solutions (:mod:`dhkin.ik.locked`), so the self-motion is a
set of branch curves :math:`q_b(v)`. :func:`nearest` minimises
:math:`\lVert q_b(v) - q_{near}\rVert` over every branch and v:

1. a coarse grid of v over joint k's range, every solution at each value, in one
   batch (locked values at the end of the chain batch as poses);
2. the best grid points of each pose as candidates; each is linked to its branch at
   the neighbouring grid values (the solution nearest to it in joint space) and the
   minimum of the squared distance along the branch is located by the vertex of
   the parabola through the three values (one step of Brent's parabolic
   interpolation), solved there, and followed on its branch;
3. polished on the self-motion itself: steps along the null space of the Jacobian
   (the tangent of the curve) towards ``q_near`` together with Newton steps
   :math:`\Delta q = J^{+} e` on the pose, kept only where they end nearer with the
   pose reproduced.

Where the chain left by joint k has a compiled closed form, steps 1-3 are one call of
:mod:`dhkin.ik.redundant_compiled` instead: each candidate walked down its branch on the
grid, then Brent's minimisation along it (every value solved in closed form, so the
configuration kept reaches the pose exactly), and the polish of step 3 only where no
search converged. Then, either way:

4. compared with the numerical solver's answer from the same ``q_near``
   (:func:`dhkin.ik.numeric.solve`), which is returned instead wherever it is nearer,
   so the result is never farther than that.

The result has one solution per pose; its ``method`` says which joint was swept and,
for one pose, the value and branch chosen.
"""

from __future__ import annotations

import dataclasses
import functools
import weakref
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin.errors import NoClosedFormError
from dhkin.ik.polish import newton_polish, pose_distance
from dhkin.ik.result import LIMIT_TOL, IKBatchResult, IKResult, ReasonTable, joint_distance
from dhkin.tolerances import EXACT_TOL, POSE_TOL

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["GRID", "applies", "nearest", "sweep_joint"]

FloatArray = npt.NDArray[np.float64]

GRID = 24
"""Values of the swept joint in the coarse grid."""

CANDIDATES = 4
"""Grid solutions per pose refined on their branch."""

POLISH_STEPS = 8
"""Steps along the self-motion in the polish."""

POLISH_TOL = 1e-10
"""Largest pose error [m + rad] of a polished configuration."""

MAX_STEP = 0.3
"""Largest joint-space step [rad] along the self-motion per polish step."""

FINISH_STEPS = 2
"""Newton steps on the pose that end the polish."""

SEARCH_CONVERGED = 1e-4
"""Step along the self-motion [rad] below which the compiled search's answer is taken as
the branch's minimum (the distance would shrink by about its square): no polish steps."""

TANGENT_CONDITION = 1e6
"""Largest |J₆⁻¹ j₇| for which the tangent is taken from the solve, not from an SVD."""

NEWTON_DAMPING = 1e-12
"""Damping of the compiled Newton step, relative to trace(J Jᵀ): none in effect, a finite
step at a singular J (:func:`dhkin.ik.numeric.newton_polish`)."""


def applies(robot: Robot) -> bool:
    """Whether :func:`nearest` handles ``robot``: 7 joints, an end joint whose locking
    leaves a 6-joint chain with every solution in closed form (or the general 6R)."""
    return robot.n == 7 and sweep_joint(robot) is not None


_SWEEP: dict[int, tuple[Any, int | None]] = {}


def sweep_joint(robot: Robot) -> int | None:
    """The end joint (1 or n) to sweep: the one whose locking leaves a structured closed
    form (compiled first), else one that leaves the general 6R; None if neither."""
    entry = _SWEEP.get(id(robot))
    if entry is not None and entry[0]() is robot:
        return entry[1]
    chosen = _choose(robot)
    _SWEEP[id(robot)] = (weakref.ref(robot), chosen)
    weakref.finalize(robot, _SWEEP.pop, id(robot), None)
    return chosen


def _choose(robot: Robot) -> int | None:
    from dhkin.ik import general6r
    from dhkin.ik.closed_form import compiled_plan, plan_of
    from dhkin.ik.locked import fold

    best, score = None, -1
    for k in (robot.n, 1):
        chain = fold(robot, {k: np.array(0.0)}).chain
        try:
            plan = plan_of(chain)
            value = 3 if compiled_plan(chain, plan) is not None else 2
        except NoClosedFormError:
            value = 1 if general6r.applies(chain) else -1
        if value > score:
            best, score = k, value
    return best if score > 0 else None


@functools.cache
def _revolute(kinds: str) -> np.ndarray:
    return np.array([kind == "R" for kind in kinds])


def nearest(robot: Robot, T: FloatArray, q_near: FloatArray, limits: bool
            ) -> IKResult | IKBatchResult:
    """The configuration nearest to ``q_near`` (Euclidean in joint space) among all that
    reach ``T`` (4, 4) or (N, 4, 4), checked and rigid; ``q_near`` (n,) or (N, n)."""
    single = T.ndim == 2
    poses = T[None] if single else T
    N, n = poses.shape[0], robot.n
    near = q_near if type(q_near) is np.ndarray and q_near.shape == (N, n) \
        and q_near.dtype == np.float64 else \
        np.broadcast_to(np.asarray(q_near, dtype=float).reshape(-1, n), (N, n))
    k = sweep_joint(robot)
    assert k is not None
    values, swept = _grid_fold(robot, k, limits)
    G = values.size
    searched = _compiled_search(robot, k, values, swept.part, poses, near, limits)
    label: Callable[[int], tuple[str, ...]]
    found_error = None
    if searched is not None:  # steps 1-3 in one compiled call
        best, best_distance, label, found_error = searched
    else:
        best, best_distance, label = _nearest_numpy(robot, k, values, swept, poses, near,
                                                    limits)
    # 4. never farther than the numerical solver from the same q_near
    if single:
        return _nearest_one(robot, T, near[0], limits, k, G, best[0],
                            float(best_distance[0]), label,
                            None if found_error is None else float(found_error[0]))
    answer = _numeric_answer(robot, poses, near, limits)
    q_numeric = answer.q
    numeric_distance = np.where(answer.found, joint_distance(q_numeric, near), np.inf)
    use_numeric = numeric_distance < best_distance
    q = np.where(use_numeric[:, None], q_numeric, best)
    ok = np.isfinite(np.minimum(best_distance, numeric_distance))
    if found_error is None:
        error = np.where(ok, pose_distance(robot.fk(np.where(ok[:, None], q, 0.0)), poses),
                         np.nan)
    else:  # the errors the compiled search and the numerical solver measured
        error = np.where(ok, np.where(use_numeric, answer.error, found_error), np.nan)
    if limits and found_error is not None:  # the search keeps only solutions inside them
        inside = ok & np.where(use_numeric, answer.within_limits, True)
    else:
        inside = ok & robot.within_limits(np.where(ok[:, None], q, 0.0), tol=LIMIT_TOL)
    branch = _Branches(label, use_numeric, ok)
    described = f"global nearest over the self-motion (q{k} swept, {G} values, polished)"

    def explain(i: int) -> str:
        return answer.reason(i) or f"no configuration reaches the pose at any of {G} " \
            f"values of q{k}."

    return IKBatchResult(q=np.where(ok[:, None], q, np.nan)[:, None], valid=ok[:, None],
                         branches=branch, method=described, error=error[:, None],
                         within_limits=inside[:, None],
                         reason=ReasonTable(~ok, explain))  # type: ignore[arg-type]


def _nearest_one(robot: Robot, T: FloatArray, near: FloatArray, limits: bool, k: int, G: int,
                 best: FloatArray, best_distance: float, label: Callable[[int], tuple[str, ...]],
                 found_error: float | None) -> IKResult:
    """Step 4 of :func:`nearest` for one pose ``T`` (4, 4) with the search's nearest
    ``best`` (n,) at ``best_distance`` (inf: none) and its pose error (None: not
    measured): the numerical solver's answer instead where it is nearer, in plain
    floats rather than arrays of one."""
    answer = _numeric_answer(robot, T[None], near[None], limits)
    numeric_distance = float(joint_distance(answer.q[0], near)) if answer.found[0] else np.inf
    described = f"global nearest over the self-motion (q{k} swept, {G} values, polished)"
    if numeric_distance < best_distance:
        return IKResult._from_solver(
            answer.q[:1], ((),), f"{described}; the numerical solver's answer was nearer",
            answer.error[:1], answer.within_limits[:1])
    if not best_distance < np.inf:
        return IKResult(q=np.zeros((0, robot.n)), method=described,
                        reason=answer.reason(0) or "no configuration reaches the pose at any "
                        f"of {G} values of q{k}.")
    q = best[None].copy()
    error = pose_distance(robot.fk(q), T[None]) if found_error is None \
        else np.array([found_error])
    if limits and found_error is not None:  # the search keeps only solutions inside them
        inside = np.ones(1, dtype=bool)
    else:
        inside = np.asarray(robot.within_limits(q, tol=LIMIT_TOL)).reshape(1)
    branch = label(0)
    return IKResult._from_solver(
        q, (branch,), f"{described}: q{k} = {best[k - 1]:.6g} on branch "
        f"{'/'.join(branch) or '-'}", error, inside)


@dataclasses.dataclass(frozen=True)
class _Answer:
    """The numerical solver's answer from q_near for N poses (step 4 of the module)."""

    q: FloatArray
    """(N, n) its solution, NaN where it found none."""
    found: np.ndarray
    """(N,) whether it found one."""
    error: FloatArray
    """(N,) the pose error of each [m + rad], NaN where none."""
    within_limits: np.ndarray
    """(N,) whether each lies within the joint limits."""
    reason: Callable[[int], str]
    """Why pose i has none, as the solver says it ("" where it has one)."""


def _numeric_answer(robot: Robot, poses: FloatArray, near: FloatArray, limits: bool
                    ) -> _Answer:
    """:func:`dhkin.ik.numeric.solve` of ``poses`` (N, 4, 4) from ``near`` (N, n) with its
    defaults, one solution each: its iteration (``_run``) and wrapping
    (``_wrap_into_limits``), and its reason where it found none, as the solver's result
    has them, without the singularity report of its results (an SVD of the Jacobian of
    each answer; the nearest's result does not carry it): the same q, errors and limit
    flags, in about half the time of one pose's call."""
    from dhkin.ik import numeric

    N = poses.shape[0]
    tol, orientation_tol, iterations, restarts, solutions, distinct, seed, kernel = \
        _numeric_defaults()
    options = numeric._Options.parse(tol, orientation_tol, iterations, restarts, solutions,
                                     distinct, seed, kernel, N)
    start = np.array(near, dtype=float)  # the iteration may write into it
    outcome = numeric._run(robot, poses, start, limits, options)
    q = numeric._wrap_into_limits(outcome.found, numeric._chain(robot), robot.qlim,
                                  limits)[:, 0]
    found = outcome.count > 0
    inside = found if limits else found & np.all((q >= robot.qlim[0]) & (q <= robot.qlim[1]),
                                                 axis=-1)
    q.setflags(write=False)
    inside.setflags(write=False)
    error = outcome.found_error[:, 0]
    error.setflags(write=False)

    def reason(i: int) -> str:
        if found[i]:
            return ""
        return numeric._failure_reason(robot, outcome, poses[i], i, options, limits)

    return _Answer(q, found, error, inside, reason)


@functools.cache
def _numeric_defaults() -> tuple[Any, ...]:
    """The defaults of :func:`dhkin.ik.numeric.solve`'s options, in the order its
    ``_Options.parse`` takes them (tol .. kernel)."""
    import inspect

    from dhkin.ik import numeric

    parameters = inspect.signature(numeric.solve).parameters
    return tuple(parameters[name].default for name in (
        "tol", "orientation_tol", "iterations", "restarts", "solutions", "distinct", "seed",
        "kernel"))


def _nearest_numpy(robot: Robot, k: int, values: FloatArray, swept: _Swept, poses: FloatArray,
                   near: FloatArray, limits: bool
                   ) -> tuple[FloatArray, FloatArray, Callable[[int], tuple[str, ...]]]:
    """Steps 1-3 of the module in NumPy: the nearest found (N, n), its distance (N,; inf
    where none) and the branch label of pose i."""
    N, n, G = poses.shape[0], robot.n, values.size
    # 1. every solution at every grid value, one batch of N * G locked poses
    found, valid, _ = _solve_at(robot, k, swept.part, swept.target(poses),
                                np.repeat(near, G, axis=0), np.tile(swept.held, N),
                                np.tile(swept.outside, N), limits)
    m = found.shape[1]
    if m == 0:  # no value of the grid reaches any pose: the numerical solver alone
        return np.full((N, n), np.nan), np.full(N, np.inf), lambda i: ()
    Q = found.reshape(N, G, m, n)
    distance = np.where(valid.reshape(N, G, m), joint_distance(Q, near[:, None, None]), np.inf)
    # 2. the best grid solutions, followed along their branch to the parabola's vertex
    best, best_distance, pick, K, refined = _refine(robot, poses, near, Q, distance, values,
                                                    k, limits)
    rows = np.arange(N) * K + pick

    def label(i: int) -> tuple[str, ...]:
        labels = refined.branches[int(rows[i])]
        return labels[0] if labels else ()

    return best, best_distance, label


def _compiled_nearest(robot: Robot, k: int, values: FloatArray, part: Any, poses: FloatArray,
                      near: FloatArray, limits: bool
                      ) -> tuple[FloatArray, FloatArray, Callable[[int], tuple[str, ...]]] | None:
    """Steps 1-3 of the module in one call of the compiled search
    (:mod:`dhkin.ik.redundant_compiled`), where the chain left by locking joint k has a
    compiled, exact closed form and its kernels run; else None. Returns as
    :func:`_nearest_numpy`; the poses whose nearest is not a minimum that a search
    converged to (a grid value, or a search stopped at its step limit) are polished in
    the kernel (:func:`dhkin.ik.redundant_compiled._polish`, the twin of :func:`_polish`)."""
    searched = _compiled_search(robot, k, values, part, poses, near, limits)
    return None if searched is None else searched[:3]


def _compiled_search(robot: Robot, k: int, values: FloatArray, part: Any, poses: FloatArray,
                     near: FloatArray, limits: bool
                     ) -> tuple[FloatArray, FloatArray, Callable[[int], tuple[str, ...]],
                                FloatArray] | None:
    """:func:`_compiled_nearest` and the pose error (N,) of each configuration it returns
    (by the arm's forward kinematics: in the kernel, or after the polish; NaN where none)."""
    from dhkin.ik import closed_form

    chain = part.chain
    try:
        plan = closed_form.plan_of(chain)
    except NoClosedFormError:
        return None
    fast = closed_form.compiled_plan(chain, plan, poses.shape[0] * values.size) \
        if plan.deviation <= EXACT_TOL else None
    if fast is None:
        return None
    from dhkin.ik import redundant_compiled as kernels

    if kernels.kernel() is None:  # pragma: no cover - the closed forms' kernels run
        return None
    (base_inverse, tool_inverse, _, free_columns, lower, upper, revolute, periodic, arm,
     arm_lower, arm_upper) = _search_setup(robot, k, part, limits)
    # the chain's target is X A_k(v)^{+-1} or A_k(v)^{+-1} X, X = base^-1 T tool^-1 (or its
    # inverse for a chain run from the tool), made per pose in the kernel; 3. the polish
    # there where no search converged to the answer
    q, distance, codes, _, error = kernels.run(
        fast.code, fast.constants, fast.packed_chain, robot.packed_chain, k - 1, poses,
        base_inverse, tool_inverse, part.inverted, (k == robot.n) == part.inverted,
        not part.inverted, near, lower, upper, revolute, limits, values, periodic,
        free_columns, arm, arm_lower, arm_upper)
    by_code = closed_form._prepared(chain, plan.tol).by_code
    return q, distance, lambda i: by_code[int(codes[i])], error


_SETUPS: dict[tuple[int, int, bool], tuple[Any, tuple[Any, ...]]] = {}


def _search_setup(robot: Robot, k: int, part: Any, limits: bool) -> tuple[Any, ...]:
    """What :func:`_compiled_search` hands the kernel besides the poses, kept per robot:
    base⁻¹ and tool⁻¹, the free chain's columns (list and int64 array), joint k's limits,
    whether it is revolute and whether its range is periodic; for the polish, the arm's
    :func:`~dhkin.ik.polish.polish_constants` and its limits (lower, upper)."""
    from dhkin.ik import locked
    from dhkin.ik.polish import polish_constants

    key = (id(robot), k, limits)
    entry = _SETUPS.get(key)
    if entry is None or entry[0]() is not robot:
        free = list(part.free)
        lower, upper = robot.qlim[:, k - 1]
        setup = (locked._inverse(robot.base), locked._inverse(robot.tool), free,
                 np.array(free, dtype=np.int64), float(lower), float(upper),
                 robot.kinds[k - 1] == "R", _periodic(robot, k, limits),
                 polish_constants(robot), np.ascontiguousarray(robot.qlim[0]),
                 np.ascontiguousarray(robot.qlim[1]))
        entry = (weakref.ref(robot), setup)
        _SETUPS[key] = entry
        weakref.finalize(robot, _SETUPS.pop, key, None)
    return entry[1]


@dataclasses.dataclass(frozen=True, eq=False)
class _Swept:
    """End joint k folded at M values: the fold (:func:`dhkin.ik.locked.fold`), the values
    as the solver returns them (wrapped) and which lie outside joint k's limits."""

    part: Any
    held: FloatArray
    outside: np.ndarray

    def target(self, poses: FloatArray) -> FloatArray:
        """The free chain's targets (N * M, 4, 4) of poses (N, 4, 4) at each of the M values."""
        from dhkin.ik import locked

        return locked._solve_frame(self.part, poses[:, None]).reshape(-1, 4, 4)


def _swept(robot: Robot, k: int, values: FloatArray) -> _Swept:
    """:class:`_Swept` of end joint k at ``values`` (M,)."""
    from dhkin.ik import locked

    column = np.array([k - 1])
    lower, upper = robot.qlim[:, k - 1]
    held = values
    if not np.all((values > -np.pi) & (values <= np.pi) & (values >= lower) & (values <= upper)):
        held = locked._wrap(robot, column, values[:, None])[:, 0]
    return _Swept(locked.fold(robot, {k: values}), held,
                  locked._outside(robot, column, held[:, None]))


_GRIDS: dict[tuple[int, int, bool], tuple[Any, FloatArray, _Swept]] = {}


def _grid_fold(robot: Robot, k: int, limits: bool) -> tuple[FloatArray, _Swept]:
    """The grid of joint k (:func:`_grid`) and its :class:`_Swept`, kept per robot."""
    key = (id(robot), k, limits)
    entry = _GRIDS.get(key)
    if entry is None or entry[0]() is not robot:
        values = _grid(robot, k, limits)
        entry = (weakref.ref(robot), values, _swept(robot, k, values))
        _GRIDS[key] = entry
        weakref.finalize(robot, _GRIDS.pop, key, None)
    return entry[1], entry[2]


def _solve_at(robot: Robot, k: int, part: Any, targets: FloatArray, near: FloatArray,
              held: FloatArray, outside: np.ndarray, limits: bool
              ) -> tuple[FloatArray, np.ndarray, IKBatchResult]:
    """Every solution of the free chain of ``part`` (end joint k folded) for ``targets``
    (M, 4, 4), ordered by the distance to ``near`` (M, n), as the arm's: ``q`` (M, m, n)
    NaN-padded with ``held`` (M,) in column k, ``valid`` (M, m), and the chain's batch
    result (its labels). The free chain's solver of :mod:`dhkin.ik.locked`, without its
    checks of the arguments and of the poses (made once by :func:`dhkin.ik.solve`)."""
    from dhkin.ik import locked

    free = list(part.free)
    result = locked._solve_chain(part.chain, targets, near[:, free], limits, "auto", True,
                                 POSE_TOL, None, {})
    assert isinstance(result, IKBatchResult)
    valid = result.valid
    if limits:
        valid = valid & ~outside[:, None]
    q = np.full((*valid.shape, robot.n), np.nan)
    q[:, :, free] = result.q
    q[:, :, k - 1] = held[:, None]
    return np.where(valid[..., None], q, np.nan), valid, result


def _refine(robot: Robot, poses: FloatArray, near: FloatArray, Q: FloatArray,
            distance: FloatArray, values: FloatArray, k: int, limits: bool
            ) -> tuple[FloatArray, FloatArray, np.ndarray, int, IKBatchResult]:
    """Steps 2 and 3 of the module: the best grid candidates refined on their branch and
    polished; (best q (N, n), its distance (N,), candidate picked, K, the refined batch)."""
    from dhkin.ik import locked

    N, G, m, n = Q.shape
    K = min(CANDIDATES, G * m)
    flat = distance.reshape(N, G * m)
    order = np.argsort(flat, axis=1)[:, :K]  # (N, K)
    found = np.take_along_axis(flat, order, axis=1) < np.inf
    j, s = np.divmod(order, m)
    rows = np.arange(N)[:, None]
    q0 = np.where(found[..., None], Q[rows, j, s], near[:, None])  # (N, K, n)
    periodic = _periodic(robot, k, limits)
    v_star = _vertex(Q, distance, values, j, q0, periodic)
    M = N * K
    at = _swept(robot, k, np.where(found, v_star, values[j]).reshape(M))
    solutions, _, refined = _solve_at(robot, k, at.part,
                                      locked._solve_frame(at.part, np.repeat(poses, K, axis=0)),
                                      q0.reshape(M, n), at.held, at.outside, limits)
    # the refined solution of each candidate on its branch: the one nearest the candidate
    # (solutions are ordered by distance to the q_near given, the candidate)
    q1 = (solutions[:, 0] if solutions.shape[1] else np.full((M, n), np.nan)).reshape(N, K, n)
    q1 = np.where(np.isfinite(q1).all(axis=-1, keepdims=True)
                  & (joint_distance(q1, near[:, None]) < joint_distance(q0, near[:, None]))
                  [..., None], q1, q0)
    # 3. polish on the self-motion
    polished = _polish(robot, q1.reshape(M, n), np.repeat(poses, K, axis=0),
                       np.repeat(near, K, axis=0), limits).reshape(N, K, n)
    d = np.where(found, joint_distance(polished, near[:, None]), np.inf)
    pick = np.argmin(d, axis=1)
    best = polished[np.arange(N), pick]
    best_distance = d[np.arange(N), pick]
    return best, best_distance, pick, K, refined


def _grid(robot: Robot, k: int, limits: bool) -> FloatArray:
    """GRID values of joint k over its range (its limits, or one turn)."""
    lower, upper = robot.qlim[:, k - 1]
    revolute = robot.kinds[k - 1] == "R"
    if not limits or not (np.isfinite(lower) and np.isfinite(upper)):
        lower, upper = (-np.pi, np.pi) if revolute else (0.0, 1.0)
    if _periodic(robot, k, limits):
        return lower + (upper - lower) * np.arange(GRID) / GRID
    return np.linspace(lower, upper, GRID)


def _periodic(robot: Robot, k: int, limits: bool) -> bool:
    lower, upper = robot.qlim[:, k - 1]
    return robot.kinds[k - 1] == "R" and (not limits or not upper - lower < 2 * np.pi)


def _vertex(Q: FloatArray, distance: FloatArray, values: FloatArray, j: np.ndarray,
            q0: FloatArray, periodic: bool) -> FloatArray:
    """For each candidate (grid index j, configuration q0) the value of the swept joint at
    the vertex of the parabola through the squared distances at j − 1, j, j + 1 along its
    branch (the neighbours' solutions nearest q0), clipped between them."""
    N, G = Q.shape[:2]
    rows = np.arange(N)[:, None]
    step = values[1] - values[0]
    sides = []
    for shift in (-1, 1):
        jj = (j + shift) % G if periodic else np.clip(j + shift, 0, G - 1)
        neighbour = Q[rows, jj]  # (N, K, m, n)
        gap = np.where(np.isfinite(neighbour).all(axis=-1),
                       joint_distance(neighbour, q0[:, :, None]), np.inf)
        s = np.argmin(gap, axis=-1)
        d = distance[rows, jj, s]
        sides.append(np.where((jj != j) & np.isfinite(d) & (gap.min(axis=-1) < 1.0), d, np.nan))
    left, right = sides
    centre = np.take_along_axis(distance.min(axis=2), j, axis=1)
    f0, fl, fr = centre ** 2, left ** 2, right ** 2
    curvature = fl - 2 * f0 + fr
    offset = np.where(np.isfinite(curvature) & (curvature > 0),
                      0.5 * (fl - fr) / np.where(curvature > 0, curvature, 1.0), 0.0)
    return values[j] + step * np.clip(offset, -1.0, 1.0)


def _polish(robot: Robot, q: FloatArray, poses: FloatArray, near: FloatArray, limits: bool,
            converged: float = 1e-10) -> FloatArray:
    r"""Configurations q (M, n) moved along the self-motion towards ``near``, kept on the pose.

    A predictor-corrector continuation: each step moves along the curve's tangent t (the
    null direction of J, from one SVD) by :math:`t\,t^T (q_{near} - q)` (at most MAX_STEP)
    and returns to the pose by a Newton step :math:`\Delta q = J^{+} e`
    (:func:`_corrected`, which also gives J at the point reached); two Newton steps
    finish. A configuration is kept where it ends nearer to ``near`` with its pose error
    below POLISH_TOL (and within the limits), else the one given is. The steps stop
    where every one along the tangent is below ``converged`` [rad].
    """
    finite: np.ndarray = np.asarray(np.isfinite(q).all(axis=-1))
    start = np.where(finite[:, None], q, 0.0)
    q, J = _corrected(robot, start, poses, 1)
    for _ in range(POLISH_STEPS):
        tangent = _tangent(J)
        along = np.clip(np.einsum("mi,mi->m", tangent, near - q), -MAX_STEP, MAX_STEP)
        if np.max(np.abs(along), initial=0.0) < converged:  # [rad]
            break
        q, J = _corrected(robot, q + tangent * along[:, None], poses, 1)
    q, _ = _corrected(robot, q, poses, FINISH_STEPS)
    good = (pose_distance(robot.fk(q), poses) < POLISH_TOL) \
        & (joint_distance(q, near) < joint_distance(start, near))
    if limits:
        good &= robot.within_limits(q, tol=LIMIT_TOL)
    return np.where((good & finite)[:, None], q, np.where(finite[:, None], start, np.nan))


def _tangent(J: FloatArray) -> FloatArray:
    """The unit null direction (M, n) of Jacobians J (M, 6, n) with n = 7, the tangent of
    the self-motion: :math:`t \\propto (-J_6^{-1} j_7, 1)` from one solve with the first six
    columns where they are regular, else J's last right singular vector."""
    tangent = np.ones(J.shape[::2])  # (M, n)
    try:
        tangent[:, :-1] = np.linalg.solve(J[:, :, :-1], -J[:, :, -1:])[..., 0]
    except np.linalg.LinAlgError:  # one of them exactly singular
        tangent[:, :-1] = np.inf
    size = np.sqrt(np.einsum("mi,mi->m", tangent, tangent))
    delicate = ~(size < TANGENT_CONDITION)
    tangent /= np.where(delicate, 1.0, size)[:, None]
    if delicate.any():
        tangent[delicate] = np.linalg.svd(J[delicate])[2][:, -1]
    return tangent


def _corrected(robot: Robot, q: FloatArray, poses: FloatArray, steps: int
               ) -> tuple[FloatArray, FloatArray]:
    r"""``steps`` Newton steps :math:`\Delta q = J^{+} e` on the pose from each row of q
    (M, n), and the Jacobians (M, 6, n) where they end: compiled
    (:func:`dhkin.ik.polish.newton_polish`, the minimum-norm step) where its kernels
    run, else its NumPy twin."""
    q, _, J = newton_polish(robot, poses, q, steps=steps, converged=0.0, stall_steps=steps,
                            stall_ratio=1.0, damping=NEWTON_DAMPING)
    return q, J


class _Branches(Sequence[tuple[tuple[str, ...], ...]]):
    """Per pose, the label of the branch chosen (that of the locked solve), read lazily."""

    def __init__(self, label: Callable[[int], tuple[str, ...]], unlabelled: np.ndarray,
                 ok: np.ndarray) -> None:
        self._label, self._unlabelled, self._ok = label, unlabelled, ok

    def __len__(self) -> int:
        return int(self._ok.shape[0])

    def __getitem__(self, k: Any) -> Any:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        k = range(len(self))[k]
        if not self._ok[k]:
            return ()
        if self._unlabelled[k]:
            return ((),)
        return (self._label(k),)
