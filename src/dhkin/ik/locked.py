r"""Inverse kinematics with joints locked (issue 18): fold them into the chain, solve, unfold.

A locked joint k held at :math:`q_k = v` has a constant link transform
:math:`A_k(v)` (3.10, or Craig's for modified DH). With it the forward kinematics of
the arm (3.3)

.. math:: T(q) = \text{base}\, A_1(q_1) \cdots A_n(q_n)\, \text{tool}

is that of a chain with one joint fewer. :func:`fold` builds that chain:

- locked joints at the start (1, 2, ...) go into a constant on the left,
  :math:`L = \text{base}\, A_1(v_1) \cdots`, and locked joints at the end (n, n − 1, ...)
  into one on the right, :math:`R = \cdots A_n(v_n)\, \text{tool}`; the chain between
  keeps its DH rows unchanged, so its structure (and its compiled closed form) is
  found once per robot, and any batch of locked values is a batch of target poses
  :math:`L^{-1} T R^{-1}`;
- a locked joint between free ones changes the distances and twists between its
  neighbours' axes, which a DH row cannot absorb: the free axes at the locked value
  are read off :meth:`~dhkin.Robot.fk_all` and given to :func:`dhkin.frames.assign`,
  which lays the DH frames of an equivalent chain on them (§3.2.3), with ``base`` and
  ``tool`` absorbing the rest. Its ``fk`` equals the arm's with the joint locked
  (checked by forward kinematics when it is built); it is kept per locked value.

The free chain goes through :func:`dhkin.ik.solve` like any robot: structure
detection and its closed form, a calibrated arm's, the general 6R, or the numerical
solver, whichever that picks. Every solution comes back as a full (m, n)
configuration with the locked values in their columns.

Examples
--------
>>> from dhkin import models
>>> panda = models.panda()
>>> q = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.6, 0.3])
>>> result = panda.ik(panda.fk(q), fixed={7: 0.3}, q_near=q)
>>> bool(np.allclose(result.q[0], q)), bool(np.all(result.q[:, 6] == 0.3))
(True, True)
"""

from __future__ import annotations

import dataclasses
import functools
import weakref
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_float_array, as_joint_values, as_near_values
from dhkin.errors import DHKinError, NoClosedFormError, RobotDefinitionError
from dhkin.ik.result import LIMIT_TOL, IKBatchResult, IKResult, ReasonTable, wrap_into_limits

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["Folded", "as_fixed", "fold", "reversed_chain", "solve"]

FloatArray = npt.NDArray[np.float64]

FOLD_TOL = 1e-12
"""First tolerance handed to :func:`dhkin.frames.assign` for a fold [rad, m]: far below
the structure tolerance, so the folded chain is the locked arm to rounding and the
structure detection of :func:`dhkin.ik.solve` (with its own tolerance and refinement)
decides what it is."""

FOLD_TOLERANCES = (FOLD_TOL, 1e-11, 1e-10, 1e-9)
"""The tolerances a fold tries in turn, keeping the first whose chain passes
:data:`FOLD_CHECK`. Axes that a file's rounded angles leave parallel to a few 1e-12 rad
(pybullet_data's ``panda.urdf``: 5e-12) have a common normal 1e10 m away at
:data:`FOLD_TOL`, a chain that is no chain; snapping them moves the chain by about the
angle times the arm's size, below :data:`FOLD_CHECK` up to the last tolerance here."""

FOLD_CHECK = 1e-9
"""Largest difference [m, and entries of the rotation] allowed between the folded
chain's ``fk`` and the arm's with the joints locked, at the configurations checked."""

CACHE_SIZE = 64
"""Folded chains kept per robot for interior locked values (least recently used first out)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Folded:
    """An arm with joints locked, as a free chain between two constants.

    ``robot.fk(q) == left @ chain.fk(q[free]) @ right`` for every q whose locked
    entries hold their values; ``left`` and ``right`` are (4, 4), or (N, 4, 4) for
    N locked values at the ends of the chain. With ``inverted``, ``chain`` is the free
    chain run from the tool to the base (:func:`reversed_chain`) and ``chain.fk(q[free])``
    is the inverse of the middle factor.
    """

    chain: Robot
    free: tuple[int, ...]
    """0-based indices, in ``robot``'s q, of the chain's joints."""
    left: FloatArray
    right: FloatArray
    inverted: bool = False

    @functools.cached_property
    def outer(self) -> tuple[FloatArray, FloatArray]:
        """The two factors of the free chain's target ``A @ T @ B`` (:func:`_solve_frame`):
        :math:`(L^{-1}, R^{-1})`, or :math:`(R, L)` and ``T`` inverted for a chain run
        from the tool; computed once per fold."""
        if self.inverted:
            return self.right, self.left
        return _inverse(self.left), _inverse(self.right)

    @functools.cached_property
    def plain(self) -> tuple[bool, bool]:
        """Whether each factor of :attr:`outer` is the identity (its product skipped)."""
        identity = np.eye(4)
        return tuple(bool(F.shape == (4, 4) and np.array_equal(F, identity))  # type: ignore
                     for F in self.outer)


def as_fixed(robot: Robot, fixed: Any) -> dict[int, FloatArray]:
    """``fixed`` checked: {joint number 1..n: value (finite, a number or an (N,) array)}.

    Raises
    ------
    DHKinError
        Not a mapping, a joint number out of range, a value that is not finite or of
        another shape, or no joint left free.
    """
    if not isinstance(fixed, Mapping):
        raise DHKinError(f"`fixed` must be a dict {{joint: value}} with joints 1..{robot.n}, "
                         f"got {type(fixed).__name__}.")
    if not fixed:
        raise DHKinError("`fixed` is empty: name at least one joint to lock, as {7: 0.3}.")
    out: dict[int, FloatArray] = {}
    for k, value in fixed.items():
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= robot.n:
            raise DHKinError(f"`fixed`: joint numbers run 1..{robot.n} for a {robot.n}-joint "
                             f"robot, got {k!r}.")
        v = as_float_array(value, f"fixed[{int(k)}]")
        if v.ndim > 1:
            raise DHKinError(f"`fixed[{int(k)}]` must be a number or an (N,) array, "
                             f"got shape {v.shape}.")
        if not np.isfinite(v).all():
            raise DHKinError(f"`fixed[{int(k)}]` (joint {int(k)}) must be finite, got {value!r}.")
        out[int(k)] = v
    if len(out) >= robot.n:
        raise DHKinError(f"`fixed` locks all {robot.n} joints; leave at least one free.")
    return dict(sorted(out.items()))


def fold(robot: Robot, fixed: Mapping[int, npt.ArrayLike]) -> Folded:
    """The free chain of ``robot`` with the joints of ``fixed`` locked (see the module).

    ``fixed`` as :func:`as_fixed` returns it. Values of joints at the ends may be (N,)
    arrays; values of interior joints must be numbers (:func:`solve` groups them).

    Examples
    --------
    >>> from dhkin import models
    >>> panda = models.panda()
    >>> folded = fold(panda, {4: np.array(-1.5)})
    >>> q = np.array([0.1, 0.2, 0.3, -1.5, 0.5, 0.6, 0.7])
    >>> T = folded.left @ folded.chain.fk(q[list(folded.free)]) @ folded.right
    >>> folded.inverted, bool(np.allclose(T, panda.fk(q), atol=1e-12))
    (False, True)
    """
    n = robot.n
    locked = {k: np.asarray(v, dtype=float) for k, v in fixed.items()}
    first = 1
    while first in locked:
        first += 1
    last = n
    while last in locked:
        last -= 1
    left = robot.base
    for k in range(1, first):
        left = left @ robot._link(k, locked[k])
    right = robot.tool
    for k in range(n, last, -1):
        right = robot._link(k, locked[k]) @ right
    interior = {k: float(v) for k, v in locked.items() if first < k < last}
    free = tuple(k - 1 for k in range(first, last + 1) if k not in interior)
    chain, reverse = _middle(robot, first, last, interior)
    if reverse is not None:
        return Folded(reverse, free[::-1], np.asarray(left), np.asarray(right), inverted=True)
    return Folded(chain, free, np.asarray(left), np.asarray(right))


_Cache = OrderedDict[tuple[tuple[int, float], ...], Any]
_CHAINS: dict[tuple[int, int, int], tuple[Any, _Cache]] = {}


def _middle(robot: Robot, first: int, last: int, interior: dict[int, float]
            ) -> tuple[Robot, Robot | None]:
    """Joints ``first``..``last`` of ``robot`` (1-based) as a robot with identity base and
    tool, with the ``interior`` joints locked, and its :func:`reversed_chain` where that
    is the faster to solve; cached by robot identity and locked values."""
    key = (id(robot), first, last)
    entry = _CHAINS.get(key)
    if entry is None or entry[0]() is not robot:
        entry = (weakref.ref(robot), OrderedDict())
        _CHAINS[key] = entry
        weakref.finalize(robot, _CHAINS.pop, key, None)
    chains = entry[1]
    values = tuple(interior.items())
    chain = chains.get(values)
    if chain is not None:
        chains.move_to_end(values)
        return chain
    from dhkin.robot import Robot as RobotClass

    middle = RobotClass(robot.joints[first - 1:last], robot.convention,
                        name=f"{robot.name or 'robot'} joints {first}-{last}")
    if interior:
        middle = _assigned(robot, middle, first, interior)
    pair = (middle, _faster_reversed(middle))
    chains[values] = pair
    if len(chains) > CACHE_SIZE:
        chains.popitem(last=False)
    return pair


def _faster_reversed(chain: Robot) -> Robot | None:
    """:func:`reversed_chain` of ``chain`` where ``chain``'s closed form solves it from the
    tool (NumPy only) and the reversed chain has a compiled kernel; else None."""
    from dhkin.ik.closed_form import compiled_plan, plan_of

    try:
        plan = plan_of(chain)
    except NoClosedFormError:
        return None
    if not plan.reversed or compiled_plan(chain, plan) is not None:
        return None
    reverse = reversed_chain(chain)
    try:
        reverse_plan = plan_of(reverse)
    except NoClosedFormError:  # pragma: no cover - the reversed chain has the structure
        return None
    return reverse if compiled_plan(reverse, reverse_plan) is not None else None


def reversed_chain(chain: Robot) -> Robot:
    r"""The chain run from its tool to its base: ``reversed_chain(chain).fk(q[::-1])`` is
    ``inverse(chain.fk(q))`` for every q.

    The joint axes at q = 0, in the tool frame and in reverse order, with reversed
    directions (the base turns by −q about an axis relative to the tool when the tool
    turns by q relative to the base), given to :func:`dhkin.frames.assign`.

    Examples
    --------
    >>> from dhkin import models
    >>> from dhkin.transforms import inverse
    >>> puma = models.puma560()
    >>> q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    >>> bool(np.allclose(reversed_chain(puma).fk(q[::-1]), inverse(puma.fk(q)), atol=1e-12))
    True
    """
    from dhkin.frames import assign
    from dhkin.transforms import inverse

    zero = np.zeros(chain.n)
    frames = chain.fk_all(zero)
    axis = frames[:-1] if chain.convention == "standard" else frames[1:]
    M_inverse = inverse(chain.fk(zero))
    points = axis[:, :3, 3] @ M_inverse[:3, :3].T + M_inverse[:3, 3]
    directions = -axis[:, :3, 2] @ M_inverse[:3, :3].T
    qlim = [None if not np.isfinite(chain.qlim[:, i]).any() else
            tuple(float(x) for x in chain.qlim[:, i]) for i in range(chain.n)]
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (4, chain.n))
    expected = inverse(chain.fk(q))
    return _exact_assignment(
        functools.partial(assign, points[::-1], directions[::-1], chain.kinds[::-1],
                          tool=M_inverse, convention=chain.convention, qlim=qlim[::-1],
                          names=[joint.name for joint in chain.joints][::-1],
                          name=f"{chain.name or 'robot'} reversed"),
        lambda reverse: float(np.abs(reverse.fk(q[:, ::-1]) - expected).max()),
        f"reversing {chain.name or 'the chain'}")


def _exact_assignment(assign_at: Any, gap_of: Any, what: str) -> Robot:
    """``assign_at(tol=t)`` for the first t of :data:`FOLD_TOLERANCES` whose chain is off
    by at most :data:`FOLD_CHECK` (``gap_of(chain)``); a :class:`DHKinError` naming
    ``what`` and the smallest gap where none is."""
    gaps = []
    for tol in FOLD_TOLERANCES:
        try:
            chain = assign_at(tol=tol)
        except RobotDefinitionError as error:  # a common normal beyond any arm's size
            gaps.append(f"{tol:g}: {error}")
            continue
        gap = gap_of(chain)
        if gap <= FOLD_CHECK:
            return chain
        gaps.append(f"{tol:g}: off by {gap:.2g}")
    raise DHKinError(f"{what} failed: no DH chain within {FOLD_CHECK:g} of it at the "
                     f"fold tolerances tried ({'; '.join(gaps)}).")


def _assigned(robot: Robot, middle: Robot, first: int, interior: dict[int, float]) -> Robot:
    """``middle`` (joints ``first``.. of ``robot``) with its ``interior`` joints locked, as
    the DH chain that :func:`dhkin.frames.assign` lays on its free axes."""
    from dhkin.frames import assign

    q0 = np.zeros(middle.n)
    for k, v in interior.items():
        q0[k - first] = v
    frames = middle.fk_all(q0)
    free = [i for i in range(middle.n) if i + first not in interior]
    # joint i's axis is z_{i-1} (standard DH) or z_i (Craig's), in frames 0..n of fk_all
    axis = [frames[i] if middle.convention == "standard" else frames[i + 1] for i in free]
    joints = [middle.joints[i] for i in free]
    qlim = [None if not np.isfinite(middle.qlim[:, i]).any() else
            tuple(float(x) for x in middle.qlim[:, i]) for i in free]
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (4, middle.n))
    q[:, [k - first for k in interior]] = [v for v in interior.values()]
    expected = middle.fk(q)
    return _exact_assignment(
        functools.partial(assign, np.array([F[:3, 3] for F in axis]),
                          np.array([F[:3, 2] for F in axis]),
                          "".join(middle.kinds[i] for i in free), tool=middle.fk(q0),
                          convention=middle.convention, qlim=qlim,
                          names=[joint.name for joint in joints],
                          name=f"{robot.name or 'robot'} with joint(s) "
                               f"{', '.join(f'{k} = {v:g}' for k, v in interior.items())} "
                               "locked"),
        lambda chain: float(np.abs(chain.fk(q[:, free]) - expected).max()),
        f"folding joint(s) {', '.join(map(str, interior))} of {robot.name or 'the robot'}")


def solve(
    robot: Robot,
    T: FloatArray,
    fixed: Any,
    q_near: Any,
    limits: bool,
    method: str,
    check: bool,
    pose_tol: float | None,
    structure_tol: float | None,
    options: dict[str, Any],
) -> IKResult | IKBatchResult:
    """Every solution of ``robot.fk(q) = T`` with the joints of ``fixed`` held.

    ``T`` (4, 4) or (N, 4, 4) is checked and rigid (:func:`dhkin.ik.solve` projected
    it). ``fixed[k]`` is a number or an (N,) array (one locked value per pose; a single
    pose is then solved for each value). Other arguments as :func:`dhkin.ik.solve`.
    The locked revolute values are wrapped as the solver wraps the others; with
    ``limits``, a value outside its joint's limits leaves no solution, and says so.

    One number per locked joint is folded once per robot and values (kept, see
    :func:`_folded_one`), for one pose or a batch; locked values at the ends of the
    chain given per pose fold into (N, 4, 4) constants, one batch for the chain's solver.
    """
    key = _plain_key(fixed)
    folded = None if key is None else _cached_one(robot, key)
    if folded is None:  # first call with these values, or values given as arrays
        locked = as_fixed(robot, fixed)
        sizes = {v.shape[0] for v in locked.values() if v.ndim == 1}
        if len(sizes) > 1:
            raise DHKinError(f"`fixed`: the arrays of locked values differ in length "
                             f"({', '.join(map(str, sorted(sizes)))}).")
        N = T.shape[0] if T.ndim == 3 else (next(iter(sizes)) if sizes else 1)
        if T.ndim == 3 and sizes and sizes != {N}:
            raise DHKinError(f"`fixed`: {sizes.pop()} locked values for {N} poses; give one "
                             f"per pose or a single number.")
        if sizes:
            return _solve_values(robot, T, locked, N, q_near, limits, method, check,
                                 pose_tol, structure_tol, options)
        folded = _folded_one(robot, tuple((k, float(v)) for k, v in locked.items()), locked)
    if T.ndim == 2:
        return _solve_one(robot, T, folded, q_near, limits, method, check, pose_tol,
                          structure_tol, options)
    return _solve_poses(robot, T, folded, q_near, limits, method, check, pose_tol,
                        structure_tol, options)


def _solve_values(robot: Robot, T: FloatArray, locked: dict[int, FloatArray], N: int,
                  q_near: Any, limits: bool, method: str, check: bool,
                  pose_tol: float | None, structure_tol: float | None,
                  options: dict[str, Any]) -> IKBatchResult:
    """:func:`solve` with an (N,) array of values for some locked joint: N poses, or one
    pose solved for each value."""
    poses = np.broadcast_to(T, (N, 4, 4)) if T.ndim == 2 else T
    values = {k: np.broadcast_to(v, (N,)) for k, v in locked.items()}
    near = as_near_values(q_near, robot.n, N)
    columns = np.array([k - 1 for k in locked])
    wrapped = _wrap(robot, columns, np.stack(list(values.values()), axis=-1))  # (N, K)
    outside = _outside(robot, columns, wrapped) if limits else np.zeros(N, dtype=bool)
    first, last = 1, robot.n
    while first in locked:
        first += 1
    while last in locked:
        last -= 1
    interior = [k for k in locked if first < k < last]
    groups: list[np.ndarray]
    if interior:
        keys = np.stack([values[k] for k in interior], axis=-1)
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        groups = [np.flatnonzero(inverse == g) for g in range(int(inverse.max()) + 1)]
    else:
        groups = [np.arange(N)]
    parts = []
    for rows in groups:  # one group per distinct interior value (each a distinct chain)
        part = fold(robot, {k: v[rows[0]] if k in interior else v[rows]
                            for k, v in values.items()})
        target = _solve_frame(part, poses[rows])
        chain_near = None if near is None else near[rows][:, list(part.free)]
        result = _solve_chain(part.chain, target, chain_near, limits, method, check, pose_tol,
                              structure_tol, options)
        parts.append((rows, part, result))
    return _unfold_batch(robot, parts, columns, wrapped, outside, N, _describe(locked, False))


def _solve_poses(robot: Robot, T: FloatArray, folded: _FoldedOne, q_near: Any,
                 limits: bool, method: str, check: bool, pose_tol: float | None,
                 structure_tol: float | None, options: dict[str, Any]) -> IKBatchResult:
    """:func:`solve` for N poses with one number per locked joint: one fold (4, 4)
    constants), one batch for the chain's solver."""
    N = T.shape[0]
    near = as_near_values(q_near, robot.n, N)
    chain_near = None if near is None else near[:, folded.free]
    result = _solve_chain(folded.part.chain, _solve_frame(folded.part, T), chain_near, limits,
                          method, check, pose_tol, structure_tol, options)
    if not (folded.outside and limits):
        assert isinstance(result, IKBatchResult)
        return _unfold_poses(robot, folded, result)
    wrapped = np.broadcast_to(folded.wrapped, (N, folded.wrapped.size))
    outside = np.full(N, folded.outside and limits)
    return _unfold_batch(robot, [(np.arange(N), folded.part, result)], folded.columns, wrapped,
                         outside, N, folded.described_batch)


def _solve_chain(chain: Robot, target: FloatArray, near: Any, limits: bool, method: str,
                 check: bool, pose_tol: float | None, structure_tol: float | None,
                 options: dict[str, Any]) -> IKResult | IKBatchResult:
    """:func:`dhkin.ik.solve` of the free chain for ``target`` (L⁻¹ T R⁻¹ of a checked,
    rigid T: rigid itself): a chain with a closed form goes straight to it (as
    :func:`dhkin.ik.solve` would, without checking the pose again; one pose through its
    one-pose kernel, :func:`dhkin.ik.closed_form.solve_one`, where that applies), any
    other through :func:`dhkin.ik.solve`."""
    from dhkin.ik import closed_form

    if method != "numeric" and not options:
        try:
            plan = closed_form.plan_of(chain, structure_tol)
        except NoClosedFormError:
            plan = None
        if plan is not None:
            if target.ndim == 2 and check and structure_tol is None:
                # one pose: the one-pose kernel where it applies (the same result)
                one = closed_form.solve_one(chain, target, near, limits)
                if one is not None:
                    return one
            return closed_form.solve(chain, plan, target, near, limits, check)
    from dhkin.ik import solve as solve_chain

    return solve_chain(chain, target, q_near=near, limits=limits, method=method, check=check,
                       pose_tol=pose_tol, structure_tol=structure_tol, **options)


@dataclasses.dataclass(frozen=True, eq=False)
class _FoldedOne:
    """A fold for one number per locked joint, with what unfolding its solutions needs."""

    part: Folded
    columns: np.ndarray
    """0-based columns of the locked joints in the arm's q."""
    wrapped: FloatArray
    """(K,) the locked values, wrapped as the solver wraps angles."""
    outside: bool
    """Whether some locked value lies outside its joint's limits."""
    described: str
    described_batch: str
    free: Any
    """The columns of the free chain's joints in q: a slice where they are contiguous."""
    held: Any
    """``columns`` as a slice where they are contiguous."""
    prefix: str
    """The start of the result's ``method``: the values held and how the chain is solved."""


_ONE: dict[int, tuple[Any, OrderedDict[tuple[tuple[int, float], ...], _FoldedOne]]] = {}


def _plain_key(fixed: Any) -> tuple[tuple[int, float], ...] | None:
    """``fixed`` as the key of :func:`_folded_one` where it is a dict of plain numbers
    ``{int: float}`` (the common call, looked up without :func:`as_fixed`), else None."""
    if type(fixed) is not dict:
        return None
    key = []
    for k, v in fixed.items():
        if type(k) is not int or (type(v) is not float and type(v) is not int):
            return None
        key.append((k, float(v)))
    key.sort()
    return tuple(key)


def _cached_one(robot: Robot, key: tuple[tuple[int, float], ...]) -> _FoldedOne | None:
    """The kept fold of ``robot`` for ``key`` (values already checked), or None."""
    entry = _ONE.get(id(robot))
    if entry is None or entry[0]() is not robot:
        return None
    folded = entry[1].get(key)
    if folded is not None:
        entry[1].move_to_end(key)
    return folded


def _folded_one(robot: Robot, key: tuple[tuple[int, float], ...],
                locked: dict[int, FloatArray]) -> _FoldedOne:
    """The fold of ``robot`` for one number per locked joint (``locked`` as
    :func:`as_fixed` returns it, ``key`` its items as floats), kept per robot and values
    (:data:`CACHE_SIZE` of them, least recently used out): a repeated call costs the
    chain's solve."""
    cached = _cached_one(robot, key)
    if cached is not None:
        return cached
    entry = _ONE.get(id(robot))
    if entry is None or entry[0]() is not robot:
        entry = (weakref.ref(robot), OrderedDict())
        _ONE[id(robot)] = entry
        weakref.finalize(robot, _ONE.pop, id(robot), None)
    columns = np.array([k - 1 for k in locked])
    wrapped = _wrap(robot, columns, np.array([[v for _, v in key]]))[0]
    part = fold(robot, locked)
    described = _describe(locked, True)
    folded = _FoldedOne(part=part, columns=columns, wrapped=wrapped,
                        outside=bool(_outside(robot, columns, wrapped[None])[0]),
                        described=described, described_batch=_describe(locked, False),
                        free=_as_slice(list(part.free)), held=_as_slice(columns.tolist()),
                        prefix=f"{described}; {_how(part)}")
    entry[1][key] = folded
    if len(entry[1]) > CACHE_SIZE:
        entry[1].popitem(last=False)
    return folded


def _as_slice(columns: list[int]) -> Any:
    """``columns`` as a slice where they are contiguous (ascending, or descending: a chain
    run from the tool), else as they are."""
    if columns == list(range(columns[0], columns[0] + len(columns))):
        return slice(columns[0], columns[0] + len(columns))
    if columns == list(range(columns[0], columns[0] - len(columns), -1)):
        stop = columns[0] - len(columns)
        return slice(columns[0], None if stop < 0 else stop, -1)
    return columns


def _solve_one(robot: Robot, T: FloatArray, folded: _FoldedOne, q_near: Any, limits: bool,
               method: str, check: bool, pose_tol: float | None, structure_tol: float | None,
               options: dict[str, Any]) -> IKResult:
    """:func:`solve` for one pose and one value per locked joint (``folded``)."""
    part = folded.part
    if folded.outside and limits:
        return IKResult(q=np.zeros((0, robot.n)), method=folded.described,
                        reason=_why_outside(robot, folded.columns, folded.wrapped))
    chain_near = None
    if q_near is not None:
        near = as_joint_values(q_near, robot.n, name="q_near")
        if near.shape != (robot.n,):  # (1, n) as one pose, or the error naming its shape
            near = as_near_values(near, robot.n, 1)[0]  # type: ignore[index]
        chain_near = near[folded.free]
    result = _solve_chain(part.chain, _solve_frame(part, T), chain_near, limits, method, check,
                          pose_tol, structure_tol, options)
    assert isinstance(result, IKResult)
    return _unfold_one(robot, folded, result)


def _solve_frame(part: Folded, poses: FloatArray) -> FloatArray:
    """The targets of the free chain: :math:`L^{-1} T R^{-1}` (rigid inverses), inverted
    for a chain run from the tool."""
    before, after = part.outer
    plain_before, plain_after = part.plain
    if part.inverted and poses.ndim == 2:  # one pose: T⁻¹ from its entries as floats
        (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z) = poses.tolist()[:3]
        poses = np.array([[r00, r10, r20, -(r00 * x + r10 * y + r20 * z)],
                          [r01, r11, r21, -(r01 * x + r11 * y + r21 * z)],
                          [r02, r12, r22, -(r02 * x + r12 * y + r22 * z)],
                          [0.0, 0.0, 0.0, 1.0]])
    elif part.inverted:  # (L⁻¹ T R⁻¹)⁻¹ = R T⁻¹ L
        poses = _inverse(poses)
    if not plain_before:
        poses = _times(before, poses, left=True)
    return poses if plain_after else _times(after, poses, left=False)


def _times(F: FloatArray, poses: FloatArray, left: bool) -> FloatArray:
    """``F @ poses`` (``left``) or ``poses @ F``; a constant (4, 4) ``F`` and a stack of
    poses as one matrix product of all their rows (or columns) — one BLAS call instead of
    NumPy's loop of 4 × 4 products, about 4× less time per pose."""
    if F.shape != (4, 4) or poses.ndim < 3:
        return F @ poses if left else poses @ F
    shape = poses.shape
    if not left:  # the rows of every pose times F
        return (np.ascontiguousarray(poses).reshape(-1, 4) @ F).reshape(shape)
    columns = np.swapaxes(poses, -1, -2).reshape(-1, 4)  # F T = (Tᵀ Fᵀ)ᵀ
    return np.ascontiguousarray(np.swapaxes((columns @ F.T).reshape(shape), -1, -2))


def _inverse(T: FloatArray) -> FloatArray:
    """Inverse of rigid transforms (..., 4, 4)."""
    if T.ndim == 2:  # one pose: fewer array operations
        R = T[:3, :3].T
        one = np.empty((4, 4))
        one[:3, :3] = R
        one[:3, 3] = -(R @ T[:3, 3])
        one[3] = _BOTTOM
        return one
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros(T.shape)
    out[..., :3, :3] = R
    out[..., :3, 3:] = -(R @ T[..., :3, 3:])
    out[..., 3, 3] = 1.0
    return out


_BOTTOM = np.array([0.0, 0.0, 0.0, 1.0])


def _wrap(robot: Robot, columns: np.ndarray, values: FloatArray) -> FloatArray:
    """The locked values (N, K) of joints ``columns``, wrapped as the solver wraps angles
    (revolute ones into the limits where possible, else into (-π, π])."""
    lower, upper = robot.qlim[:, columns]
    if values.shape[0] == 1 and all(  # one pose: plain floats, the common case
            -np.pi < v <= np.pi and lo <= v <= hi
            for v, lo, hi in zip(values[0].tolist(), lower.tolist(), upper.tolist())):
        return values
    keep = (values > -np.pi) & (values <= np.pi) & (values >= lower) & (values <= upper)
    if keep.all():  # every value already wrapped (a grid within the limits, say)
        return values
    full = np.zeros((*values.shape[:-1], robot.n))
    full[..., columns] = values
    wrapped = wrap_into_limits(robot, full)[..., columns]
    return np.where(keep, values, wrapped)  # as given where already wrapped: exact


def _outside(robot: Robot, columns: np.ndarray, values: FloatArray) -> np.ndarray:
    """(N,) whether some locked value lies outside its joint's limits."""
    lower, upper = robot.qlim[:, columns]
    return np.any((values < lower - LIMIT_TOL) | (values > upper + LIMIT_TOL), axis=-1)


def _describe(locked: dict[int, FloatArray], single: bool) -> str:
    if single:
        held = ", ".join(f"q{k} = {float(v):.6g}" for k, v in locked.items())
    else:
        held = ", ".join(f"q{k}" for k in locked)
    return f"locked {held}"


def _why_outside(robot: Robot, columns: np.ndarray, values: FloatArray) -> str:
    lower, upper = robot.qlim[:, columns]
    for c, v, lo, hi in zip(columns, values, lower, upper):
        if not lo - LIMIT_TOL <= v <= hi + LIMIT_TOL:
            return (f"joint {c + 1} is locked at {v:.6g}, outside its limits "
                    f"[{lo:.6g}, {hi:.6g}]; pass limits=False to solve anyway.")
    return ""  # pragma: no cover


def _how(part: Folded) -> str:
    return "free chain solved from the tool; " if part.inverted else ""


def _renumbered(reason: str, part: Folded) -> str:
    """The chain's reason, with a note of how its joints are numbered in the arm's q."""
    if not reason or part.free == tuple(range(len(part.free))):
        return reason
    mapping = ", ".join(f"{i + 1}→{k + 1}" for i, k in enumerate(part.free) if i != k)
    return f"{reason} (joints of the free chain → of the arm: {mapping})"


def _unfold_one(robot: Robot, folded: _FoldedOne, result: IKResult) -> IKResult:
    """The chain's solutions as the arm's (m, n), the locked values in their columns."""
    part = folded.part
    q = np.empty((result.q.shape[0], robot.n))
    q[:, folded.free] = result.q
    q[:, folded.held] = folded.wrapped
    if not (result.singular or result.reason or result.pose_defect):  # the common case
        return IKResult._from_solver(q, result.branches, folded.prefix + result.method,
                                     result.error, result.within_limits)
    return IKResult(q=q, branches=result.branches, method=folded.prefix + result.method,
                    singular=result.singular, reason=_renumbered(result.reason, part),
                    error=result.error, within_limits=result.within_limits,
                    pose_defect=result.pose_defect, owned=True)


def _unfold_poses(robot: Robot, folded: _FoldedOne, result: IKBatchResult) -> IKBatchResult:
    """:func:`_unfold_batch` of one chain's batch with every locked value usable: the
    chain's arrays (flags, errors, labels) kept as they are, only q widened to the arm's."""
    part = folded.part
    valid = result.valid
    q = np.empty((*valid.shape, robot.n))
    q[:, :, folded.free] = result.q
    q[:, :, folded.held] = np.where(valid[:, :, None], folded.wrapped, np.nan)
    chain_reasons = result.reason

    def explain(k: int) -> str:
        return _renumbered(chain_reasons[k], part)

    return IKBatchResult(
        q=q, valid=valid, branches=result.branches,
        method=f"{folded.described_batch}; {_how(part)}{result.method}",
        singular=result.singular, reason=ReasonTable(_due(chain_reasons), explain),  # type: ignore[arg-type]
        error=result.error, within_limits=result.within_limits,
        pose_defect=result.pose_defect, owned=True)


def _unfold_batch(robot: Robot, parts: list[tuple[np.ndarray, Folded, Any]],
                  columns: np.ndarray, values: FloatArray, outside: np.ndarray, N: int,
                  described: str) -> IKBatchResult:
    width = max(result.q.shape[1] for _, _, result in parts)
    q = np.full((N, width, robot.n), np.nan)
    valid = np.zeros((N, width), dtype=bool)
    error = np.full((N, width), np.nan)
    inside = np.zeros((N, width), dtype=bool)
    singular = np.zeros(N, dtype=bool)
    defect = np.zeros(N)
    due = np.zeros(N, dtype=bool)
    where = np.zeros((N, 2), dtype=np.int64)
    methods: list[str] = []
    for g, (rows, part, result) in enumerate(parts):
        m = result.q.shape[1]
        block = np.full((rows.size, m, robot.n), np.nan)
        block[:, :, list(part.free)] = result.q
        block[:, :, columns] = np.where(result.valid[:, :, None], values[rows][:, None, :],
                                        np.nan)
        q[rows, :m] = block
        valid[rows, :m] = result.valid
        error[rows, :m] = result.error
        inside[rows, :m] = result.within_limits
        singular[rows] = result.singular
        defect[rows] = result.pose_defect
        due[rows] = _due(result.reason)
        where[rows, 0], where[rows, 1] = g, np.arange(rows.size)
        if _how(part) + result.method not in methods:
            methods.append(_how(part) + result.method)
    if outside.any():
        q[outside] = np.nan
        valid[outside] = False
        error[outside] = np.nan
        inside[outside] = False
        singular[outside] = False
        due |= outside

    def explain(k: int) -> str:
        if outside[k]:
            return _why_outside(robot, columns, values[k])
        _, part, result = parts[int(where[k, 0])]
        return _renumbered(result.reason[int(where[k, 1])], part)

    tables = [result.branches for _, _, result in parts]
    branches: Any
    if len(parts) == 1 and not outside.any():
        branches = tables[0]  # the chain's own labels (a lazy BranchTable where it has one)
    else:
        branches = tuple(() if outside[k] else tables[int(where[k, 0])][int(where[k, 1])]
                         for k in range(N))
    return IKBatchResult(
        q=q, valid=valid, branches=branches, method=f"{described}; {' / '.join(methods)}",
        singular=singular, reason=ReasonTable(due, explain),  # type: ignore[arg-type]
        error=error, within_limits=inside, pose_defect=defect, owned=True)


def _due(reasons: Sequence[str]) -> np.ndarray:
    """(N,) which poses of a batch result have a reason (read lazily where they can be)."""
    if isinstance(reasons, ReasonTable):
        return reasons.due
    return np.array([bool(reason) for reason in reasons], dtype=bool)
