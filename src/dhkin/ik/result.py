"""Results of inverse kinematics: every solution of one pose, or of a batch of poses.

:class:`IKResult` holds the solutions of one pose (4.2), :class:`IKBatchResult`
those of ``N`` poses, padded with NaN to the largest count. Both are frozen;
pick one solution with :meth:`IKResult.nearest`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, overload

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_float_array, as_joint_values
from dhkin.errors import DHKinError

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = [
    "LIMIT_TOL", "BranchTable", "IKBatchResult", "IKResult", "joint_distance", "nearest_turns",
    "wrap_into_limits",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def joint_distance(q: FloatArray, q_ref: FloatArray) -> FloatArray:
    """Euclidean distance in joint space between ``q`` (..., n) and ``q_ref`` (..., n)."""
    return np.sqrt(np.sum((q - q_ref) ** 2, axis=-1))


def configuration_distance(q: FloatArray, q_ref: FloatArray,
                           revolute: tuple[bool, ...] | None) -> FloatArray:
    """:func:`joint_distance` with the revolute joints' differences taken modulo 2π (into
    (-π, π]): q and q + 2π are one configuration. ``revolute`` None: every joint as given.

    >>> configuration_distance(np.array([0.0, 0.1 - 2 * np.pi]), np.array([0.0, 0.1]),
    ...                        (True, True)).round(12)
    np.float64(0.0)
    """
    difference = q - q_ref
    if revolute is not None and any(revolute):
        with np.errstate(invalid="ignore"):
            wrapped = np.pi - np.mod(np.pi - difference, 2.0 * np.pi)
        difference = np.where(np.asarray(revolute, dtype=bool), wrapped, difference)
    return np.sqrt(np.sum(difference**2, axis=-1))


def nearest_turns(q: FloatArray, q_ref: FloatArray, revolute: npt.ArrayLike,
                  lower: npt.ArrayLike, upper: npt.ArrayLike, slack: float = 0.0) -> FloatArray:
    """``q`` (..., n) with each revolute angle moved by whole turns (2π) to the value
    nearest ``q_ref`` that lies within [lower - slack, upper + slack]; an angle that no
    turn brings inside, or none brings nearer (by 1e-9: a tie, as the flipped wrist's
    angle π from q_ref, keeps it), stays as it is. The same configuration, the copy
    nearest q_ref.

    >>> nearest_turns(np.array([0.1]), np.array([6.0]), [True], [-7.0], [7.0]).round(4)
    array([6.3832])
    >>> nearest_turns(np.array([0.1]), np.array([6.0]), [True], [-3.2], [3.2])
    array([0.1])
    """
    lower = np.asarray(lower, dtype=float) - slack
    upper = np.asarray(upper, dtype=float) + slack
    turn = 2.0 * np.pi
    with np.errstate(invalid="ignore"):
        y = q + turn * np.round((q_ref - q) / turn)
        y = np.where(y > upper, y - turn * np.ceil((y - upper) / turn), y)
        y = np.where(y < lower, y + turn * np.ceil((lower - y) / turn), y)
    fits = (y >= lower) & (y <= upper) & np.isfinite(y)
    nearer = np.abs(y - q_ref) < np.abs(q - q_ref) - 1e-9  # a tie (π away) keeps q
    return np.where(np.asarray(revolute, dtype=bool) & fits & nearer, y, q)


LIMIT_TOL = 1e-12
"""Slack on joint limits [rad or m] of every closed-form solver's results."""


def wrap_into_limits(robot: Robot, q: FloatArray) -> FloatArray:
    """Revolute angles of ``q`` (..., n) wrapped into (-π, π], then moved by one turn (±2π)
    where that brings one below (above) its limits inside them (within :data:`LIMIT_TOL`);
    prismatic values untouched.

    >>> from dhkin import Robot, Revolute
    >>> arm = Robot([Revolute(a=1.0, qlim=(0.0, 6.0))])
    >>> wrap_into_limits(arm, np.array([[7.0], [-0.5]])).round(4).tolist()
    [[0.7168], [5.7832]]
    """
    from dhkin.ik.subproblems import constant, namespace

    xp = namespace(q)  # NumPy, or the array library of dhkin.xp.ik (issue 21)
    revolute = np.array([kind == "R" for kind in robot.kinds])
    lower, upper = (constant(xp, limit, q) for limit in robot.qlim)
    if xp is not np:
        revolute = constant(xp, revolute, q) > 0.5
    turn = 2.0 * np.pi
    wrapped = np.pi - xp.remainder(np.pi - q, turn)
    up = wrapped + turn
    down = wrapped - turn
    shifted = xp.where((wrapped < lower) & (up <= upper + LIMIT_TOL), up,
                       xp.where((wrapped > upper) & (down >= lower - LIMIT_TOL), down, wrapped))
    return xp.where(revolute, shifted, q)


def _readonly(array: npt.ArrayLike, dtype: type = float, copy: bool = True) -> npt.NDArray[Any]:
    """A read-only array; ``copy=False`` keeps arrays that a solver just made."""
    out: npt.NDArray[Any] = np.array(array, dtype=dtype) if copy else np.asarray(array, dtype=dtype)
    out.setflags(write=False)
    return out


class ReasonTable(Sequence[str]):
    """Reasons of a batch, one sentence per pose, written when first read.

    ``explain(k)`` writes pose k's sentence; ``due`` (N,) marks the poses that have
    one (no solution, or a singularity); the others read "". A batch of 100,000
    unreachable poses so costs nothing until somebody asks why.
    """

    def __init__(self, due: npt.ArrayLike, explain: Callable[[int], str]) -> None:
        self.due = _readonly(due, bool)
        self._explain = explain
        self._written: dict[int, str] = {}

    def __len__(self) -> int:
        return int(self.due.shape[0])

    @overload
    def __getitem__(self, k: int) -> str: ...

    @overload
    def __getitem__(self, k: slice) -> Sequence[str]: ...

    def __getitem__(self, k: int | slice) -> object:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        k = range(len(self))[k]  # bounds and negative indices as for a tuple
        if not self.due[k]:
            return ""
        if k not in self._written:
            self._written[k] = self._explain(k)
        return self._written[k]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"ReasonTable({int(self.due.sum())} of {len(self)} poses with a reason)"


class BranchTable(Sequence[tuple[tuple[str, ...], ...]]):
    """Branch labels of a batch, built per pose on demand from bit codes.

    ``codes`` (N, m) holds one bit per label family; ``names[j]`` is the pair
    ``(when_bit_clear, when_bit_set)`` of bit j. Item k is the tuple of labels of
    pose k's valid rows, as :attr:`IKResult.branches` has them. Building the
    labels lazily keeps a batch of 100,000 poses free of Python loops.
    """

    def __init__(self, codes: npt.ArrayLike, valid: npt.ArrayLike,
                 names: tuple[tuple[str, str], ...]) -> None:
        self.codes = _readonly(codes, np.int64)
        self.valid = _readonly(valid, bool)
        self.names = tuple(names)
        self._by_code = tuple(
            tuple(pair[(code >> bit) & 1] for bit, pair in enumerate(self.names))
            for code in range(1 << len(self.names))
        ) if len(self.names) <= 8 else ()

    def __len__(self) -> int:
        return int(self.codes.shape[0])

    def labels(self, code: int) -> tuple[str, ...]:
        """The labels of one bit code."""
        if self._by_code:
            return self._by_code[code]
        return tuple(pair[(code >> bit) & 1] for bit, pair in enumerate(self.names))

    @overload
    def __getitem__(self, k: int) -> tuple[tuple[str, ...], ...]: ...

    @overload
    def __getitem__(self, k: slice) -> Sequence[tuple[tuple[str, ...], ...]]: ...

    def __getitem__(self, k: int | slice) -> object:
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        codes = self.codes[k][self.valid[k]]
        return tuple(self.labels(int(code)) for code in codes)


_SOLVED = {"singular": False, "reason": "", "pose_defect": 0.0, "owned": True, "asked": None}
"""The fields of :meth:`IKResult._of` that every result of a solved, exact pose shares."""


@dataclass(frozen=True, eq=False)
class IKResult:
    """Every solution found for one pose.

    Attributes
    ----------
    q : (m, n) ndarray
        The solutions, one per row, in a deterministic order (nearest to
        ``q_near`` first when it was given); m may be 0.
    branches : tuple of tuple of str
        One label per solution, such as ``("left", "elbow-up", "no-flip")``.
    method : str
        Which solver ran, for example ``"closed-form: articulated + spherical wrist"``.
    singular : bool
        The pose lies on a singularity; the solutions represent a continuum.
    reason : str
        Why there is no solution (m == 0), or which joints are coupled when singular.
    error : (m,) ndarray
        Pose error of each solution: position error [m] plus orientation error [rad]
        (NaN where it was not measured: ``robot.ik(T, check=False)``).
    within_limits : (m,) ndarray of bool
        Whether each solution lies within the joint limits.
    pose_defect : float
        How far the given rotation was from orthonormal: the largest entry of
        ``|RᵀR − I|`` of the target's rotation part R, which was then projected onto
        the nearest rotation before solving (``robot.ik(T, pose_tol=...)``); 0.0
        where it was orthonormal to 1e-9 and used as given.
    outside_limits : int or None
        How many more solutions lie outside the joint limits, dropped by
        ``limits=True`` (a property, counted when first read; see
        :attr:`outside_limits`). ``limits=False`` returns them, flagged in
        ``within_limits``.
    """

    q: FloatArray
    branches: tuple[tuple[str, ...], ...] = ()
    method: str = ""
    singular: bool = False
    reason: str = ""
    error: FloatArray = None  # type: ignore[assignment]
    within_limits: BoolArray = None  # type: ignore[assignment]
    pose_defect: float = 0.0
    owned: bool = field(default=False, repr=False)
    """The arrays were made for this result by a solver, with the right shapes and
    dtypes, and the labels as tuples: keep them instead of copying and checking."""
    revolute: tuple[bool, ...] | None = field(default=None, repr=False)
    """Which joints are revolute (set by :meth:`dhkin.Robot.ik`): :meth:`nearest` compares
    their angles modulo 2π. None: every joint as given."""
    asked: Any = field(default=None, repr=False)
    """How :meth:`dhkin.Robot.ik` was called with ``limits=True`` (the robot, ``method``,
    ``fixed``, ``arm_angle``, options), for :attr:`outside_limits`; None otherwise."""

    def __post_init__(self) -> None:
        if self.owned:
            for array in (self.q, self.error, self.within_limits):
                array.setflags(write=False)
            return
        q = np.array(self.q, dtype=float)
        if q.ndim != 2:
            raise DHKinError(f"IKResult.q must have shape (m, n), got {q.shape}.")
        m = q.shape[0]
        q.setflags(write=False)
        object.__setattr__(self, "q", q)
        branches = tuple(tuple(b) for b in self.branches) if self.branches else ((),) * m
        if len(branches) != m:
            raise DHKinError(
                f"IKResult needs one branch label per solution ({m}), got {len(branches)}."
            )
        object.__setattr__(self, "branches", branches)
        error = np.zeros(m) if self.error is None else self.error
        limits = np.ones(m, dtype=bool) if self.within_limits is None else self.within_limits
        object.__setattr__(self, "error", _readonly(error))
        object.__setattr__(self, "within_limits", _readonly(limits, bool))

    @classmethod
    def _from_solver(cls, q: FloatArray, branches: tuple[tuple[str, ...], ...], method: str,
                     error: FloatArray, within_limits: BoolArray,
                     revolute: tuple[bool, ...] | None = None) -> IKResult:
        """``IKResult(q, branches, method, error=error, within_limits=within_limits,
        owned=True, revolute=revolute)`` of a pose that is neither singular nor
        defective, without the dataclass ``__init__``: its nine frozen-field assignments
        are 3 µs of the compiled closed form's one-pose call."""
        for array in (q, error, within_limits):
            array.setflags(write=False)
        return cls._of(q, branches, method, error, within_limits, revolute)

    @classmethod
    def _of(cls, q: FloatArray, branches: tuple[tuple[str, ...], ...], method: str,
            error: FloatArray, within_limits: BoolArray,
            revolute: tuple[bool, ...] | None, asked: Any = None) -> IKResult:
        """:meth:`_from_solver` of arrays that are read-only already; ``asked`` is
        :attr:`asked` (set here: a second assignment costs the one-pose call 0.2 µs)."""
        result = object.__new__(cls)
        fields = result.__dict__
        fields.update(_SOLVED)
        fields["q"] = q
        fields["branches"] = branches
        fields["method"] = method
        fields["error"] = error
        fields["within_limits"] = within_limits
        fields["revolute"] = revolute
        if asked is not None:
            fields["asked"] = asked
        return result

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def outside_limits(self) -> int | None:
        """How many more solutions the pose has outside the joint limits, which
        ``robot.ik(T)`` (``limits=True``) dropped (issue 14): "2 solutions, 6 more outside
        the joint limits" instead of a silent 2 where ``limits=False`` gives 8.

        Counted when first read (then kept), by solving the same pose again with
        ``limits=False``; the pose is ``fk`` of the first solution. None where it is not
        counted: ``limits=False`` (every solution is returned, ``within_limits`` flags
        them), no solution (:attr:`reason` says why, limits included), a solver that
        gives one solution rather than every one (the numerical solver, the global
        nearest of a 7-joint arm), or a result not made by :meth:`dhkin.Robot.ik`.

        Examples
        --------
        >>> from dhkin import models
        >>> puma = models.puma560()
        >>> T = puma.fk([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
        >>> result = puma.ik(T)
        >>> len(result), result.outside_limits, len(puma.ik(T, limits=False))
        (4, 4, 8)
        >>> result.limits_note()
        '4 more outside the joint limits; limits=False shows them'
        """
        known = self.__dict__.get("_outside_limits", False)
        if known is not False:
            return known
        count: int | None = None
        if self.asked is not None and len(self) and "closed-form" in self.method \
                and not self.method.startswith("global nearest"):
            robot, method, fixed, arm_angle, options = self.asked
            if fixed is not None:  # the same locked values, as the first solution holds them
                fixed = {k: self.q[0, k - 1] for k in fixed}
            everything = robot.ik(robot.fk(self.q[0]), limits=False, method=method,
                                  fixed=fixed, arm_angle=arm_angle, **options)
            count = int(np.count_nonzero(~np.asarray(everything.within_limits)))
        object.__setattr__(self, "_outside_limits", count)
        return count

    def limits_note(self, option: str = "limits=False") -> str:
        """"N more outside the joint limits; ``option`` shows them" where
        :attr:`outside_limits` is N > 0, else "" (``option``: how the interface in use
        says it, ``--no-limits`` in the CLI)."""
        count = self.outside_limits
        if not count:
            return ""
        return f"{count} more outside the joint limits; {option} shows them"

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def __bool__(self) -> bool:
        return len(self) > 0

    def __iter__(self) -> Iterator[FloatArray]:
        return iter(self.q)

    def __getitem__(self, index: int) -> FloatArray:
        return self.q[index]

    def nearest(self, q: npt.ArrayLike) -> FloatArray:
        """The solution nearest to ``q`` (n,) in joint space: revolute angles compared
        modulo 2π where the result knows its joints (a result of :meth:`dhkin.Robot.ik`), so
        that a solution stored as q6 − 2π is the configuration q.

        Raises
        ------
        DHKinError
            If there is no solution (the message carries :attr:`reason`).
        """
        q = as_float_array(q, "q")
        if q.shape != (self.n,):
            raise DHKinError(f"`q` must have shape ({self.n},), got {q.shape}.")
        q = as_joint_values(q, self.n)
        if len(self) == 0:
            raise DHKinError(f"no IK solution to choose from: {self.reason}")
        return self.q[int(np.argmin(configuration_distance(self.q, q, self.revolute)))].copy()

    def __repr__(self) -> str:
        note = self.limits_note()
        lines = [
            f"IKResult({len(self)} solution(s)" + (f" ({note})" if note else "")
            + f", method={self.method!r}" + (", singular" if self.singular else "") + ")"
        ]
        if self.reason:
            lines.append(f"  reason: {self.reason}")
        with np.printoptions(precision=4, suppress=True):
            for q, branch, ok in zip(self.q, self.branches, self.within_limits):
                lines.append(f"  {q}  {'/'.join(branch)}" + ("" if ok else "  (outside limits)"))
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        """The solutions as an HTML table (branch, error, limits), for Jupyter."""
        from dhkin._html import ik_table

        return ik_table(self)


@dataclass(frozen=True, eq=False)
class IKBatchResult:
    """Every solution found for each of N poses, padded with NaN.

    Attributes
    ----------
    q : (N, m_max, n) ndarray
        Solutions; rows beyond ``count[k]`` are NaN.
    valid : (N, m_max) ndarray of bool
        Which rows hold a solution.
    count : (N,) ndarray of int
        Number of solutions of each pose.
    branches : sequence of tuple of tuple of str
        Labels per pose and solution (a :class:`BranchTable` from the closed forms).
    method : str
        Which solver ran.
    singular : (N,) ndarray of bool
    reason : tuple of str
        One per pose.
    error : (N, m_max) ndarray
        Pose error of each solution (NaN where not valid).
    within_limits : (N, m_max) ndarray of bool
        Whether each solution lies within the joint limits (False where not valid).
    pose_defect : (N,) ndarray
        Per pose, the largest entry of ``|RᵀR − I|`` of its rotation where it was
        projected onto the nearest rotation before solving, else 0.0 (see
        :attr:`IKResult.pose_defect`).
    """

    q: FloatArray
    valid: BoolArray
    count: npt.NDArray[np.int64] = None  # type: ignore[assignment]
    branches: Sequence[tuple[tuple[str, ...], ...]] = ()
    method: str = ""
    singular: BoolArray = None  # type: ignore[assignment]
    reason: tuple[str, ...] = ()
    error: FloatArray = None  # type: ignore[assignment]
    within_limits: BoolArray = None  # type: ignore[assignment]
    pose_defect: FloatArray = None  # type: ignore[assignment]
    owned: bool = field(default=False, repr=False)
    """The arrays were made for this result (by a solver): keep them instead of copying."""
    revolute: tuple[bool, ...] | None = field(default=None, repr=False)
    """Which joints are revolute (set by :meth:`dhkin.Robot.ik`): :meth:`nearest` compares
    their angles modulo 2π. None: every joint as given."""

    def __post_init__(self) -> None:
        copy = not self.owned
        q = _readonly(self.q, float, copy)
        valid = _readonly(self.valid, bool, copy)
        if q.ndim != 3 or valid.shape != q.shape[:2]:
            raise DHKinError(
                "IKBatchResult needs q (N, m, n) and valid (N, m), "
                f"got {q.shape} and {valid.shape}."
            )
        N = q.shape[0]
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "valid", valid)
        object.__setattr__(self, "count", _readonly(valid.sum(axis=1), np.int64))
        singular = np.zeros(N, dtype=bool) if self.singular is None else self.singular
        object.__setattr__(self, "singular", _readonly(singular, bool))
        reason: Sequence[str]
        if isinstance(self.reason, ReasonTable):
            reason = self.reason
        else:
            reason = tuple(self.reason) if self.reason else ("",) * N
        object.__setattr__(self, "reason", reason)
        branches: Sequence[tuple[tuple[str, ...], ...]]
        if isinstance(self.branches, BranchTable):
            branches = self.branches
        elif self.branches:
            branches = tuple(self.branches)
        else:
            branches = tuple(((),) * int(c) for c in self.count)
        object.__setattr__(self, "branches", branches)
        error = np.where(valid, 0.0, np.nan) if self.error is None else self.error
        object.__setattr__(self, "error", _readonly(error, float, copy))
        limits = valid if self.within_limits is None else self.within_limits
        object.__setattr__(self, "within_limits", _readonly(limits, bool, copy))
        defect = np.zeros(N) if self.pose_defect is None else self.pose_defect
        object.__setattr__(self, "pose_defect", _readonly(defect))
        if self.pose_defect.shape != (N,):
            raise DHKinError(f"IKBatchResult.pose_defect must have shape ({N},), "
                             f"got {self.pose_defect.shape}.")

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def __getitem__(self, k: int) -> IKResult:
        """The result of pose ``k`` as an :class:`IKResult`."""
        rows = self.valid[k]
        return IKResult(
            q=self.q[k][rows],
            branches=self.branches[k],
            method=self.method,
            singular=bool(self.singular[k]),
            reason=self.reason[k],
            error=self.error[k][rows],
            within_limits=self.within_limits[k][rows],
            pose_defect=float(self.pose_defect[k]),
        )

    def nearest(self, q: npt.ArrayLike) -> FloatArray:
        """For each pose, the solution nearest to ``q`` ((n,) or (N, n)); NaN rows where none.
        Revolute angles are compared modulo 2π as in :meth:`IKResult.nearest`.

        Raises
        ------
        DHKinError
            If ``q`` is not of shape (n,) or (N, n), or holds NaN or inf.
        """
        N, n = len(self), self.q.shape[2]
        q = as_joint_values(q, n)
        if q.shape not in ((n,), (N, n)):
            raise DHKinError(
                f"`q` must have shape ({n},) or ({N}, {n}) for {N} poses, got {q.shape}."
            )
        q = np.broadcast_to(q, (N, n))
        if self.q.shape[1] == 0:
            return np.full((N, n), np.nan)
        distance = np.where(self.valid, configuration_distance(self.q, q[:, None, :],
                                                               self.revolute), np.inf)
        best = np.argmin(distance, axis=1)
        chosen = self.q[np.arange(len(self)), best].copy()
        chosen[self.count == 0] = np.nan
        return chosen

    def __repr__(self) -> str:
        return (
            f"IKBatchResult({len(self)} poses, {int(self.count.sum())} solutions, "
            f"method={self.method!r})"
        )
