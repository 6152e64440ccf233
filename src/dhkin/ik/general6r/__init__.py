r"""Every inverse-kinematics solution of any 6-joint chain: the general 6R (up to 16).

Closed forms (:mod:`dhkin.ik.closed_form.reference`) need a spherical wrist or parallel axes;
many real arms have neither (the Kinova Jaco's 60° wrist twists, offset-wrist
cobots). For those the inverse problem (4.2), :math:`T_6^0(q) = H`, is reduced by
Raghavan and Roth's elimination [1]_ to a univariate problem in one joint,
solved as Manocha and Canny's generalized eigenvalue problem [2]_
(:mod:`dhkin.ik.general6r.reference`). Every real root gives the other joints by
back-substitution, and every candidate is polished by damped Newton steps on
the pose error in joint space to machine precision, then verified and
deduplicated. Revolute and prismatic joints, both DH conventions and any base
and tool are handled.

Which joint is eliminated matters for special geometries: a PUMA or a UR5 makes
the textbook choice (θ3 hidden) degenerate. The solver closes the chain into a
loop, ranks the six cyclic choices per robot by the conditioning of their
eigenproblems and, per pose, falls back to the next choice where the first is
ill conditioned; so special arms get the same (8) solutions as their closed forms.

Speed. Where numba is installed every stage is compiled
(:mod:`dhkin.ik.general6r.compiled`, :func:`dhkin.ik.polish.newton_polish`): the
closing of the loop, the right side's samples, the elimination and eigenproblem of
each pose in one loop (LAPACK through numba's entry points, the spurious roots
tan(θ/2) = ±i deflated first), each root's null vector and back-substitution, the
Newton polish and the sorting-out of the solutions; elsewhere the NumPy forms, which
give the same solutions, run with LAPACK through NumPy.

Certainty. Every solution's hidden joint value is an eigenvalue of the pencil
(its monomial vector is a null vector), so a regular, well-conditioned pencil
misses none; real roots are taken with a generous imaginary tolerance and the
polish decides. Tests check the generating q is always found, against an
independent multi-start search and against the closed forms.

References
----------
.. [1] M. Raghavan and B. Roth, "Inverse kinematics of the general 6R manipulator
   and related linkages", ASME J. Mechanical Design 115(3), 502–508, 1993.
.. [2] D. Manocha and J. F. Canny, "Efficient inverse kinematics for general 6R
   manipulators", IEEE Trans. Robotics and Automation 10(5), 648–657, 1994.

Examples
--------
>>> from dhkin import Robot
>>> arm = Robot.from_table([(0.3, 0.8, 0.2, 0), (0.5, -1.1, 0.1, 0), (0.2, 0.6, -0.2, 0),
...                         (0.1, 1.3, 0.3, 0), (0.3, -0.7, 0.1, 0), (0.1, 0.4, 0.2, 0)])
>>> q = np.array([0.1, -0.4, 0.9, 1.2, -0.3, 0.5])
>>> result = solve(arm, arm.fk(q))
>>> result.method
'closed-form: general 6R (Raghavan–Roth / Manocha–Canny)'
>>> bool(np.allclose(result.nearest(q), q, atol=1e-9))
True
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._validate import as_near_values, as_transform
from dhkin.errors import DHKinError
from dhkin.ik.general6r import compiled as _rr_kernels
from dhkin.ik.general6r import reference as rr
from dhkin.ik.polish import newton_polish
from dhkin.ik.result import BranchTable, IKBatchResult, IKResult, joint_distance, nearest_turns
from dhkin.joints import Convention, dh_transform
from dhkin.robot import pose_and_jacobian
from dhkin.tolerances import JACOBIAN_SINGULAR_TOL
from dhkin.transforms import inverse

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["METHOD", "applies", "solve"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

METHOD = "closed-form: general 6R (Raghavan–Roth / Manocha–Canny)"
"""The ``method`` string of every result of this solver."""
ACCEPT_TOL = 1e-10
"""Largest pose error [m + rad] of an accepted solution, per metre of the robot's size.

The pose error of a solution is its position error plus its orientation error; the
tolerances on it scale with the robot's size (its largest length, at least 1), so a
robot in millimetres is held to the same relative precision."""
DEDUPLICATE_TOL = 1e-6
"""Solutions closer than this in every joint [rad or m] are one solution."""
NEWTON_STEPS = 24
"""Most Newton iterations of the polish (rows leave once converged)."""
CONVERGED_TOL = 1e-14
"""Pose error [m + rad] per metre of size below which a row stops iterating."""
STALL_STEPS = 3
"""From this Newton step on, rows that do not contract by :data:`STALL_RATIO` stop."""
STALL_RATIO = 0.7
NEWTON_DAMPING = 1e-14
"""Relative damping of the Newton steps (keeps steps finite at double roots)."""
CONDITION_LIMIT = 1e9
"""Condition number above which an elimination is ill-posed and the next one is tried."""
SINGULAR_TOL = JACOBIAN_SINGULAR_TOL
"""Relative smallest singular value of the Jacobian that marks a solution singular
(:data:`dhkin.tolerances.JACOBIAN_SINGULAR_TOL`)."""
CONTINUUM_TOL = 1e-7
"""Relative size of J (q_j − q_i) below which two singular solutions lie on one continuum."""
PREFER_CONSTANT_LEFT = 100.0
"""Conditioning factor traded for an elimination whose left side is the same for every pose."""
CHUNK = 2048
"""Poses solved together (bounds memory; no effect on results)."""


def applies(robot: Robot) -> bool:
    """Whether :func:`solve` handles ``robot``: six joints, at least one revolute.

    Examples
    --------
    >>> from dhkin import Robot
    >>> applies(Robot.from_table([(0.1, 0.2, 0.3, 0.0)] * 6))
    True
    >>> applies(Robot.from_table([(0.1, 0.2, 0.3, 0.0)] * 5))
    False
    """
    return robot.n == 6 and "R" in robot.kinds and _moves_freely(robot)


@lru_cache(maxsize=64)
def _moves_freely(robot: Robot) -> bool:
    """The arm reaches six independent directions of motion: its Jacobian has rank 6 at
    generic configurations (at least one of three random ones). A degenerate table
    (coincident axes, say) has no finite set of solutions to find, and its elimination
    is singular at every pose; such arms go to the numerical solver."""
    rng = np.random.default_rng(6)
    q = rng.uniform(-np.pi, np.pi, (3, robot.n))
    return bool(np.max(np.linalg.matrix_rank(robot.jacobian(q))) == 6)


def solve(
    robot: Robot,
    T: npt.ArrayLike,
    *,
    q_near: npt.ArrayLike | None = None,
    limits: bool = True,
) -> IKResult | IKBatchResult:
    """Every solution of ``robot.fk(q) = T`` for a 6-joint robot (4.2).

    Parameters
    ----------
    robot : Robot
        Six joints (revolute or prismatic, at least one revolute), either convention.
    T : (4, 4) or (N, 4, 4) array_like
        Target tool pose(s) in the world frame (``base`` and ``tool`` included).
    q_near : (6,) or (N, 6) array_like, optional
        Orders the solutions by joint-space distance, nearest first.
    limits : bool
        Drop solutions outside the joint limits; revolute joints are first shifted
        by ±2π into them where possible (else wrapped into (−π, π]).

    Returns
    -------
    IKResult or IKBatchResult
        For (4, 4) an :class:`~dhkin.ik.result.IKResult` with up to 16 solutions;
        for (N, 4, 4) an :class:`~dhkin.ik.result.IKBatchResult`.

    Raises
    ------
    DHKinError
        The robot has not six joints, or ``q_near`` has the wrong shape.
    InvalidPoseError
        ``T`` is not a rigid transform.
    """
    if not applies(robot):
        raise DHKinError(
            f"the general 6R solver needs six joints with at least one revolute, "
            f"got {robot.n} joint(s) {robot.kinds!r}."
        )
    T = as_transform(T)
    if T.ndim not in (2, 3):
        raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
    single = T.ndim == 2
    poses = T[None] if single else T
    N = poses.shape[0]
    near = as_near_values(q_near, 6, N)
    if N == 0:  # an empty batch, as the closed forms give (issue 19)
        empty = np.zeros((0, 0), dtype=bool)
        return IKBatchResult(
            q=np.zeros((0, 0, 6)), valid=empty, branches=_RootLabels(np.zeros((0, 0), int),
                                                                     empty, ()),
            method=METHOD, singular=np.zeros(0, dtype=bool), reason=(), error=np.zeros((0, 0)),
            within_limits=empty,
        )
    if not _rr_kernels.running() and _kernels.wanted("general-6r", N):
        _rr_kernels.kernel()  # compiles, or loads from numba's cache (_kernels.wanted says when)
    parts = [_solve_chunk(robot, poses[k:k + CHUNK], None if near is None else near[k:k + CHUNK],
                          limits) for k in range(0, N, CHUNK)]
    if len(parts) == 1:
        q, valid, error, within, singular, reasons = parts[0]
        reason = tuple(reasons)
    else:
        width = max(part[0].shape[1] for part in parts)
        q = np.concatenate([_pad(part[0], width, np.nan) for part in parts])
        valid = np.concatenate([_pad(part[1], width, False) for part in parts])
        error = np.concatenate([_pad(part[2], width, np.nan) for part in parts])
        within = np.concatenate([_pad(part[3], width, False) for part in parts])
        singular = np.concatenate([part[4] for part in parts])
        reason = tuple(text for part in parts for text in part[5])
    count = valid.sum(axis=1)
    if single:
        rows = valid[0]
        m = int(count[0])
        return IKResult(
            q=q[0][rows], branches=tuple(_RootLabels.label(k + 1, m) for k in range(m)),
            method=METHOD, singular=bool(singular[0]), reason=reason[0], error=error[0][rows],
            within_limits=within[0][rows], owned=True,  # rows picked by a mask are copies
        )
    codes = np.where(valid, (np.arange(valid.shape[1]) + 1) * 64 + count[:, None], 0)
    return IKBatchResult(
        q=q, valid=valid, branches=_RootLabels(codes, valid, ()), method=METHOD,
        singular=singular, reason=reason, error=error, within_limits=within,
    )


class _RootLabels(BranchTable):
    """Labels ``("root k of m",)``: the code of a row is 64 k + m."""

    def labels(self, code: int) -> tuple[str, ...]:
        """The label of one code."""
        return self.label(code >> 6, code & 63)

    @staticmethod
    def label(k: int, m: int) -> tuple[str, ...]:
        """The label of root k (from 1) of m."""
        return (f"root {k} of {m}",)


def _pad(array: npt.NDArray[Any], width: int, fill: Any) -> npt.NDArray[Any]:
    extra = width - array.shape[1]
    if extra == 0:
        return array
    pad = np.full((array.shape[0], extra, *array.shape[2:]), fill, dtype=array.dtype)
    return np.concatenate([array, pad], axis=1)


# ---------------------------------------------------------------------- robot set-up


def standard_chain(robot: Robot) -> rr.StandardChain:
    r"""The robot as ``base' @ A_1 ... A_6`` in standard DH (3.10), tool not included.

    A modified-DH link :math:`R_x(\alpha_{i-1}) T_x(a_{i-1}) R_z(\theta_i) T_z(d_i)`
    regroups, since :math:`R_x` and :math:`T_x` commute, into standard links
    :math:`R_z(\theta_i) T_z(d_i) T_x(a_i) R_x(\alpha_i)` taking (a, α) of the next
    row, with :math:`T_x(a_0) R_x(\alpha_0)` moved into the base and no twist after
    the last joint.
    """
    table = np.asarray(robot.table, dtype=float)
    a, alpha, d, theta = (table[:, k].copy() for k in range(4))
    base = np.asarray(robot.base, dtype=float)
    if robot.convention is Convention.MODIFIED:
        base = base @ dh_transform(a[0], alpha[0], 0.0, 0.0)
        a = np.append(a[1:], 0.0)
        alpha = np.append(alpha[1:], 0.0)
    prismatic = np.array([kind == "P" for kind in robot.kinds])
    return rr.StandardChain(a, alpha, d, theta, prismatic, base)


class _Setup(NamedTuple):
    """What :func:`solve` needs of a robot, computed once (:func:`_plan`)."""

    chain: rr.StandardChain
    order: tuple[tuple[int, int], ...]
    """The cyclic eliminations ranked best first, each ``(shift, missing)``: the
    relabelling and the rank its pencil lacks."""
    size: float
    """The robot's size [m] for tolerances (:func:`_size`)."""
    closing: FloatArray
    """``X_6 @ tool``: with ``chain.base`` it turns a target T into the loop's
    ``K = X_6 H^{-1} = X_6 tool T^{-1} base``."""
    regular: _Regular | None = None
    """The constants of the compiled path through the first elimination
    (:func:`_regular_setup`), or None where it does not apply."""


class _Regular(NamedTuple):
    """What :func:`~dhkin.ik.general6r.compiled.solve_regular` reads of a robot, for its
    best elimination (regular, both dialytic joints revolute)."""

    order: tuple[int, ...]
    samples: FloatArray
    left: FloatArray | None
    """The left side's tensor (1, 14, 27) where it is the same for every pose, else None."""
    Q_right: FloatArray
    weight: FloatArray
    shifts: tuple[float, float]
    tolerances: FloatArray
    probe: FloatArray
    polish: Any
    revolute: BoolArray
    qlim: FloatArray


@lru_cache(maxsize=64)
def _plan(robot: Robot) -> _Setup:
    """The standard chain and the cyclic eliminations ranked best first (cached per robot)."""
    chain = standard_chain(robot)
    rng = np.random.default_rng(20240611)
    q = rng.uniform(-np.pi, np.pi, (4, 6))
    q[:, chain.prismatic] = rng.uniform(-0.5, 0.5, (4, int(chain.prismatic.sum()))) * _scale(chain)
    H = _chain_pose(chain, q)
    loop = rr.closed_loop(chain, H)
    scores = []
    for shift in range(6):
        free = (shift + 5) % 6
        if chain.prismatic[free]:
            continue
        elimination = rr.eliminate(loop, chain.prismatic, shift)  # formed once for both
        missing = rr.deficiency(loop, chain.prismatic, shift, elimination)
        lead, right = rr.shift_quality(loop, chain.prismatic, shift, missing, elimination)
        worst = float(np.max(np.maximum(lead, right)))
        # shifts 0 and 5 keep the pose out of the left side (computed once): worth a
        # factor PREFER_CONSTANT_LEFT in conditioning
        bonus = np.log(PREFER_CONSTANT_LEFT) if shift in (0, 5) else 0.0
        scores.append((worst > CONDITION_LIMIT, missing, np.log(worst) - bonus, shift))
    order = tuple((shift, missing) for _, missing, _, shift in sorted(scores))
    closing = rr.closing(chain) @ np.asarray(robot.tool, dtype=float)
    closing.setflags(write=False)
    size = _size(robot, chain)
    return _Setup(chain, order, size, closing, _regular_setup(robot, chain, order[0], size))


def _regular_setup(robot: Robot, chain: rr.StandardChain, best: tuple[int, int],
                   size: float) -> _Regular | None:
    """The constants of the compiled path for the elimination ``best`` (shift, missing),
    or None where that elimination has a singular pencil or a prismatic dialytic joint
    (the NumPy forms handle those)."""
    shift, missing = best
    order = tuple((shift + i) % 6 for i in range(6))
    slides = tuple(bool(chain.prismatic[j]) for j in order)
    if missing or slides[3] or slides[4]:
        return None
    shifts = (rr.DIALYTIC_SHIFT, rr.DIALYTIC_SHIFT)
    _, Q_right, weight = rr._basis(slides[2:5], slides[:2])
    left = None
    if not {order[2], order[3], order[4]} & {0, 5}:  # the left side holds no pose
        constants = tuple(tuple(float(field[j]) for j in order[2:5])
                          for field in (chain.a, chain.alpha, chain.d, chain.theta))
        left = rr._constant_left_tensor((constants, slides[2:5], shifts))[None]
    from dhkin.ik.general6r.pencil import SPURIOUS_RANK_TOL, SPURIOUS_RESIDUAL_TOL
    from dhkin.ik.polish import polish_constants

    tolerances = np.array([rr.GOOD_CONDITION, rr.IMAGINARY_TOL, SPURIOUS_RANK_TOL,
                           SPURIOUS_RESIDUAL_TOL, *shifts, rr.PLANE_TOL, rr.DOUBLE_NULL_TOL,
                           CONDITION_LIMIT, CONVERGED_TOL * size, STALL_RATIO, NEWTON_DAMPING,
                           ACCEPT_TOL * size])
    return _Regular(order, np.ascontiguousarray(rr._right_samples(slides[0], slides[1])), left,
                    np.ascontiguousarray(Q_right), np.ascontiguousarray(weight), shifts,
                    tolerances, rr._probe(12), polish_constants(robot), ~chain.prismatic,
                    np.ascontiguousarray(robot.qlim, dtype=float))


def _scale(chain: rr.StandardChain) -> float:
    return float(max(np.max(np.abs(chain.a)), np.max(np.abs(chain.d)), 1e-3))


def _size(robot: Robot, chain: rr.StandardChain) -> float:
    """The robot's size [m] for tolerances: its largest length, base or tool offset, at least 1."""
    offsets = (np.abs(robot.base[:3, 3]).max(), np.abs(robot.tool[:3, 3]).max())
    return float(max(1.0, _scale(chain), *offsets))


def _chain_pose(chain: rr.StandardChain, q: FloatArray) -> FloatArray:
    """``A_1 ... A_6`` (no base) of ``q`` (N, 6)."""
    pose = np.broadcast_to(np.eye(4), (q.shape[0], 4, 4)).copy()
    for j in range(6):
        theta = chain.theta[j] + (0.0 if chain.prismatic[j] else q[:, j])
        d = chain.d[j] + (q[:, j] if chain.prismatic[j] else 0.0)
        pose = pose @ dh_transform(chain.a[j], chain.alpha[j], d, theta)
    return pose


# ---------------------------------------------------------------------- solving


def _solve_chunk(robot: Robot, T: FloatArray, near: FloatArray | None, limits: bool) -> tuple[
        FloatArray, BoolArray, FloatArray, BoolArray, BoolArray, list[str]]:
    setup = _plan(robot)
    chain = setup.chain
    regular = _solve_regular(robot, setup, T, near, limits)
    finished = None
    if regular is None:
        q, valid, error, smallest, degenerate = _polished_candidates(robot, setup, T)
    else:  # the compiled path; poses it hands back take the NumPy forms
        q, valid, error, smallest, back, finished = regular
        degenerate = np.zeros(T.shape[0], dtype=bool)
        if finished is None:
            index = np.nonzero(back)[0]
            parts = _polished_candidates(robot, setup, T[index])
            width = max(q.shape[1], parts[0].shape[1])
            q, valid, error, smallest = (_pad(array, width, fill) for array, fill in
                                         ((q, np.nan), (valid, False), (error, np.inf),
                                          (smallest, 1.0)))
            q[index], valid[index], error[index], smallest[index] = (
                _pad(array, width, fill) for array, fill in
                zip(parts[:4], (np.nan, False, np.inf, 1.0), strict=True))
            degenerate[index] = parts[4]
    if finished is None:
        finished = _rr_kernels.finish(q, error, smallest, valid, degenerate, ~chain.prismatic,
                                      robot.qlim, DEDUPLICATE_TOL, near, limits, SINGULAR_TOL)
    if finished is not None and finished[0]:
        q, error, smallest, within, valid, found, singular, case = finished[1]
    else:
        q, error, smallest, within, valid, found, singular, case = _finish(
            robot, q, error, smallest, valid, degenerate, near, limits,
            None if finished is None else finished[1])
    reason = [REASONS[c] % f if c == 2 else REASONS[c]  # one sentence per pose, as a tuple is
              for c, f in zip(case.tolist(), found.tolist(), strict=True)]
    return q, valid, error, within, singular, reason


def _finish(robot: Robot, q: FloatArray, error: FloatArray, smallest: FloatArray,
            valid: BoolArray, degenerate: BoolArray, near: FloatArray | None, limits: bool,
            tidied: tuple[FloatArray, BoolArray] | None) -> tuple[
                FloatArray, FloatArray, FloatArray, BoolArray, BoolArray, Any, BoolArray, Any]:
    """The sorting-out of :func:`~dhkin.ik.general6r.compiled.finish` in NumPy, continua
    merged (:func:`_merge_continua`): q, error, σ ratio, within, valid, found, singular and
    the case of :data:`REASONS`; ``tidied`` the rows of
    :func:`~dhkin.ik.general6r.compiled.tidy` where already formed."""
    # one array per row: q (6), error, smallest singular value ratio (, within limits)
    if tidied is None:
        tidied = _rr_kernels.tidy(q, error, smallest, valid, ~_plan(robot).chain.prismatic,
                                  robot.qlim, DEDUPLICATE_TOL)
    if tidied is not None:
        rows, valid = tidied
    else:
        rows = np.concatenate([_wrap(robot, q), error[..., None], smallest[..., None]], axis=-1)
        rows, valid = _compact(rows, valid)
        valid = _deduplicate(robot, rows[..., :6], valid, rows[..., 6])
    valid = _merge_continua(robot, rows[..., :6], valid, rows[..., 6], rows[..., 7])
    if near is not None:  # each revolute angle as the turn nearest q_near in the limits
        lower, upper = robot.qlim
        rows[..., :6] = nearest_turns(rows[..., :6], near[:, None, :],
                                      [kind == "R" for kind in robot.kinds], lower, upper)
    ranked = _rr_kernels.rank(rows, valid, robot.qlim, near, limits)
    if ranked is not None:
        q, error, smallest, within, valid, found = ranked
    else:
        within = valid & robot.within_limits(np.where(valid[..., None], rows[..., :6], 0.0))
        found = valid.sum(axis=1)
        if limits:
            valid = within
        rows, valid = _order(np.concatenate([rows, within[..., None]], axis=-1), valid, near)
        q = np.where(valid[..., None], rows[..., :6], np.nan)
        error = np.where(valid, rows[..., 6], np.nan)
        smallest, within = rows[..., 7], valid & (rows[..., 8] > 0.5)
    singular = degenerate | np.any(valid & (smallest < SINGULAR_TOL), axis=1)
    kept = valid.sum(axis=1)
    case = np.where(found == 0, 1, np.where(kept == 0, 2, np.where(degenerate, 3, 4 * singular)))
    return q, error, smallest, within, valid, found, singular, case


def _solve_regular(robot: Robot, setup: _Setup, T: FloatArray, near: FloatArray | None,
                   limits: bool) -> tuple[FloatArray, BoolArray, FloatArray, FloatArray,
                                          BoolArray, Any] | None:
    """The candidates of :func:`_polished_candidates` from the compiled path
    (:func:`~dhkin.ik.general6r.compiled.solve_regular`), the poses it hands back and,
    where it hands back none, the candidates sorted out
    (:func:`~dhkin.ik.general6r.compiled.finish`); None where it does not apply (no
    numba, or no regular first elimination)."""
    regular = setup.regular
    if regular is None or _rr_kernels.running() is None:
        return None
    T = np.ascontiguousarray(T, dtype=float)
    left = regular.left
    if left is None:  # the left side holds the pose: formed in NumPy
        chain = setup.chain
        loop = rr.loop_of_closing(chain, setup.closing @ inverse(T) @ chain.base)
        slides = tuple(bool(chain.prismatic[j]) for j in regular.order)
        j3, j4, j5 = regular.order[2:5]
        left = np.ascontiguousarray(rr._left_tensor(
            loop, chain.prismatic, (j3, j4, j5), regular.shifts,
            rr._basis(slides[2:5], slides[:2])[0]))
    out = _rr_kernels.solve_regular(
        T, setup.closing, setup.chain, regular.order, regular.samples, left, regular.Q_right,
        regular.weight, rr.MOBIUS_ANGLES, regular.tolerances, regular.probe, regular.polish,
        NEWTON_STEPS, STALL_STEPS, regular.revolute, regular.qlim, DEDUPLICATE_TOL, near,
        limits, SINGULAR_TOL)
    if out is None:
        return None
    q, valid, error, smallest, _cond, back, finished = out
    return q, valid, error, smallest, back, finished


def _polished_candidates(robot: Robot, setup: _Setup, T: FloatArray) -> tuple[
        FloatArray, BoolArray, FloatArray, FloatArray, BoolArray]:
    """Candidates of every elimination in the order of the plan (the next one for the
    poses where one is ill-conditioned), polished: q, valid (accepted), pose error, σ
    ratio and whether every elimination was degenerate."""
    chain, order, size, closing = setup.chain, setup.order, setup.size, setup.closing
    N = T.shape[0]
    loop = rr.loop_of_closing(chain, closing @ inverse(T) @ chain.base)
    pieces_q, pieces_valid = [], []
    pending = np.arange(N)
    best_cond = np.full(N, np.inf)
    for shift, missing in order:
        sub = rr.LoopLinks(*(field[pending] for field in loop))
        q, valid, cond = rr.candidates(sub, chain.prismatic, shift, missing)
        full_q = np.full((N, q.shape[1], 6), np.nan)
        full_valid = np.zeros((N, q.shape[1]), dtype=bool)
        full_q[pending], full_valid[pending] = q, valid
        pieces_q.append(full_q)
        pieces_valid.append(full_valid)
        best_cond[pending] = np.minimum(best_cond[pending], cond)
        pending = pending[cond > CONDITION_LIMIT]
        if pending.size == 0:
            break
    degenerate = best_cond > CONDITION_LIMIT
    q = np.concatenate(pieces_q, axis=1)
    valid = np.concatenate(pieces_valid, axis=1)
    q, error, smallest = _polish(robot, T, q, valid, size)
    valid &= error < ACCEPT_TOL * size
    return q, valid, error, smallest, degenerate


REASONS = (
    "",
    "no real solution: every root of the Raghavan–Roth eigenproblem is complex or fails "
    "to reproduce the pose (the pose is out of reach)",
    "all %d solution(s) lie outside the joint limits",
    "every elimination is degenerate at this pose (a continuum of solutions is likely); "
    "the solutions returned are isolated members",
    "a solution lies on a singularity (Jacobian rank-deficient): solutions merge there, or "
    "form a continuum of which one member is returned",
)
"""The ``reason`` of a result: none, unreachable, all outside the limits, degenerate, singular."""


def _polish(robot: Robot, T: FloatArray, q: FloatArray, valid: BoolArray, size: float) -> tuple[
        FloatArray, FloatArray, FloatArray]:
    """Damped Newton steps on the pose error; error [m + rad] and σ_min/σ_max of J per row."""
    pose_index, slot = np.nonzero(valid)
    target = T[pose_index]
    x, error, jacobians = newton_polish(robot, target, q[pose_index, slot], steps=NEWTON_STEPS,
                                        converged=CONVERGED_TOL * size, stall_steps=STALL_STEPS,
                                        stall_ratio=STALL_RATIO, damping=NEWTON_DAMPING)
    ratio = np.ones(x.shape[0])
    accepted = error < ACCEPT_TOL * size
    if np.any(accepted):
        sigma = np.linalg.svd(jacobians[accepted], compute_uv=False)
        ratio[accepted] = sigma[:, -1] / np.maximum(sigma[:, 0], 1e-300)
    out = np.full_like(q, np.nan)
    out[pose_index, slot] = x
    errors = np.full(valid.shape, np.inf)
    errors[pose_index, slot] = error
    smallest = np.ones(valid.shape)
    smallest[pose_index, slot] = ratio
    return out, errors, smallest


def _wrap(robot: Robot, q: FloatArray) -> FloatArray:
    """Revolute values into the limits by ±2π where possible, else into (−π, π]."""
    revolute = np.array([kind == "R" for kind in robot.kinds])
    low, high = robot.qlim
    wrapped = np.pi - np.mod(np.pi - q, 2.0 * np.pi)
    if not np.any(np.isfinite(low) | np.isfinite(high)):
        return np.where(revolute, wrapped, q)
    for turn in (0.0, 2.0 * np.pi, -2.0 * np.pi):
        shifted = wrapped + turn
        inside = (shifted >= low) & (shifted <= high)
        if turn == 0.0:
            best = wrapped.copy()
            placed = inside
        else:
            best = np.where(~placed & inside, shifted, best)
            placed = placed | inside
    return np.where(revolute, best, q)


def _deduplicate(robot: Robot, q: FloatArray, valid: BoolArray, error: FloatArray) -> BoolArray:
    """Keep the most accurate of solutions within :data:`DEDUPLICATE_TOL` of each other."""
    revolute = np.array([kind == "R" for kind in robot.kinds])
    difference = q[:, :, None, :] - q[:, None, :, :]
    difference = np.where(revolute, np.pi - np.abs(np.pi - np.mod(difference, 2.0 * np.pi)),
                          np.abs(difference))
    close = np.all(difference < DEDUPLICATE_TOL, axis=-1) & valid[:, :, None] & valid[:, None, :]
    m = q.shape[1]
    index = np.arange(m)
    # row i loses to j if they are close and j is better (lower error, ties by index)
    better = (error[:, None, :] < error[:, :, None]) | (
        (error[:, None, :] == error[:, :, None]) & (index[None, :] < index[:, None]))
    loses = np.any(close & better & ~np.eye(m, dtype=bool), axis=2)
    return valid & ~loses


def _merge_continua(robot: Robot, q: FloatArray, valid: BoolArray, error: FloatArray,
                    smallest: FloatArray) -> BoolArray:
    """Keep one member of each continuum: singular solutions that differ along a null
    direction of the Jacobian (a PUMA's θ4 − θ6 at s5 = 0, say) are one solution."""
    singular = valid & (smallest < SINGULAR_TOL)
    if np.count_nonzero(singular) < 2:
        return valid
    J = np.zeros((*q.shape[:2], 6, 6))
    J[singular] = pose_and_jacobian(robot, q[singular])[1]
    revolute = np.array([kind == "R" for kind in robot.kinds])
    difference = q[:, None, :, :] - q[:, :, None, :]  # [n, i, j] = q_j − q_i
    difference = np.where(revolute, np.angle(np.exp(1j * difference)), difference)
    motion = np.einsum("nikl,nijl->nijk", J, difference)
    scale = np.linalg.norm(J, axis=(-2, -1))[:, :, None] * np.linalg.norm(difference, axis=-1)
    along = np.linalg.norm(motion, axis=-1) <= CONTINUUM_TOL * scale
    pair = along & singular[:, :, None] & singular[:, None, :]
    m = q.shape[1]
    index = np.arange(m)
    better = (error[:, None, :] < error[:, :, None]) | (
        (error[:, None, :] == error[:, :, None]) & (index[None, :] < index[:, None]))
    return valid & ~np.any(pair & better & ~np.eye(m, dtype=bool), axis=2)


def _compact(rows: FloatArray, valid: BoolArray) -> tuple[FloatArray, BoolArray]:
    """Move the valid rows (N, C, k) of each pose to the front and trim the width."""
    width = max(int(valid.sum(axis=1).max(initial=0)), 1)
    order = np.argsort(~valid, axis=1, kind="stable")[:, :width]
    poses = np.arange(valid.shape[0])[:, None]
    return rows[poses, order], valid[poses, order]


def _order(rows: FloatArray, valid: BoolArray, near: FloatArray | None) -> tuple[
        FloatArray, BoolArray]:
    """Valid rows first; nearest to ``near`` first, else in lexicographic order of q."""
    rows, valid = _compact(rows, valid)
    q = rows[..., :6]
    if near is not None:
        key = np.where(valid, joint_distance(q, near[:, None, :]), np.inf)
        order = np.argsort(key, axis=1, kind="stable")
    else:
        keys = np.where(valid[..., None], np.round(q, 9), np.inf)
        order = np.lexsort(tuple(keys[..., joint] for joint in reversed(range(6))), axis=-1)
    poses = np.arange(valid.shape[0])[:, None]
    return rows[poses, order], valid[poses, order]
