r"""Symbolic forward kinematics: :func:`A` (3.10), :func:`T` (3.3), :func:`fk`, :func:`lambdify`.

The link transforms of a robot's DH table as polynomial matrices in the cosines and
sines of the joint angles, multiplied exactly, each entry then collapsed into the
seed's form (:mod:`dhkin.symbolic.collapse`); see :mod:`dhkin.symbolic`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from dhkin._validate import as_joint_values
from dhkin.errors import DHKinError, DHKinWarning
from dhkin.joints import Convention
from dhkin.robot import Robot
from dhkin.symbolic.collapse import _cartesian, _chop, _parallel_groups, _product_to_sum
from dhkin.symbolic.exact import (
    LENGTH_TOL,
    SNAP_TOL,
    _exact_angle,
    _exact_entry,
    _exact_number,
    _quarter_turns,
    quarter_turns_text,
    snap_angle,
    snap_unit,
)

__all__ = [
    "A",
    "Constants",
    "T",
    "fk",
    "joint_symbols",
    "lambdify",
    "position",
    "rotation",
    "snaps",
]

FloatArray = npt.NDArray[np.float64]


class Constants(StrEnum):
    """How the constant link parameters appear: ``"numeric"`` or ``"symbols"``."""

    NUMERIC = "numeric"
    """Lengths and twists are exact numbers taken from the table."""
    SYMBOLS = "symbols"
    """Non-zero lengths are ``a{i}``, ``d{i}``; twists other than multiples of π/2, ``alpha{i}``."""

    @classmethod
    def parse(cls, value: object) -> Constants:
        """The choice named by ``value``, or a :class:`DHKinError`."""
        if isinstance(value, str) and value in {member.value for member in cls}:
            return cls(value)
        raise DHKinError(f"`constants` must be 'numeric' or 'symbols', got {value!r}.")


# ---------------------------------------------------------------------- link parameters


@dataclass(frozen=True)
class _Snapped:
    """A robot's table and frames with the values near exact ones made exact (SNAP_TOL)."""

    fields: tuple[dict[str, float], ...]
    """Per joint, the snapped value of each field that moved (``alpha``, ``offset``, ...)."""
    base: FloatArray
    tool: FloatArray
    notes: tuple[str, ...]


@lru_cache(maxsize=128)
def _snapped(robot: Robot) -> _Snapped:
    size = max(1.0, sum(abs(joint.a) + abs(joint.d) for joint in robot.joints))
    fields: list[dict[str, float]] = []
    notes: list[str] = []
    for i, joint in enumerate(robot.joints, start=1):
        moved: dict[str, float] = {}
        angles = ["alpha", "offset" if joint.kind == "R" else "theta"]
        lengths = ["a", "d" if joint.kind == "R" else "offset"]
        for name in angles:
            value = float(getattr(joint, name))
            snapped, k = snap_angle(value)
            if k is not None:
                moved[name] = snapped
                notes.append(f"joint {i}: {name} = {value!r} rad as {quarter_turns_text(k)} "
                             f"(by {abs(value - snapped):.2g})")
        for name in lengths:
            value = float(getattr(joint, name))
            if LENGTH_TOL <= abs(value) <= SNAP_TOL * size:
                moved[name] = 0.0
                notes.append(f"joint {i}: {name} = {value:.3g} m as 0")
        fields.append(moved)
    frames = []
    for name in ("base", "tool"):
        frame = np.asarray(getattr(robot, name), dtype=float)
        exact = frame.copy()
        exact[:3, :3] = np.vectorize(snap_unit)(frame[:3, :3])
        exact[:3, 3] = np.where(np.abs(frame[:3, 3]) <= SNAP_TOL * size, 0.0, frame[:3, 3])
        change = float(np.max(np.abs(exact - frame)))
        if change > LENGTH_TOL:
            notes.append(f"{name}: entries near 0 or ±1 as exact (by at most {change:.2g})")
        frames.append(exact)
    return _Snapped(tuple(fields), frames[0], frames[1], tuple(notes))


def snaps(robot: Robot) -> tuple[str, ...]:
    """What the derivations of ``robot`` take as exact that its table holds only nearly:
    a twist or offset within :data:`~dhkin.symbolic.exact.SNAP_TOL` (1e-6 rad,
    :data:`dhkin.tolerances.GEOMETRY_TOL`) of a multiple of π/2, a length within it
    (times the arm's size) of 0, entries of ``base``/``tool`` within it of 0 or ±1. One
    line each; empty where the table is exact. A robot file or URDF that prints π/2 as
    ``1.570796325`` then derives as π/2, without 1.8e-9 terms (issue 14); :func:`fk`,
    :func:`A` and :func:`T` warn (:class:`~dhkin.DHKinWarning`) when they snap.

    Examples
    --------
    >>> from dhkin import Robot
    >>> snaps(Robot.from_table([(0.5, 1.570796325, 0, 0)]))
    ('joint 1: alpha = 1.570796325 rad as π/2 (by 1.8e-09)',)
    """
    return _snapped(_check_robot(robot)).notes


def _say_snapped(robot: Robot) -> None:
    """Warn once per call that values of ``robot`` were taken as exact (:func:`snaps`)."""
    notes = _snapped(robot).notes
    if notes:
        warnings.warn(f"the symbolic derivation takes values within {SNAP_TOL:g} of exact "
                      f"ones as exact: {'; '.join(notes)}", DHKinWarning, stacklevel=3)


def joint_symbols(robot: Robot, *, first_joint: int = 1) -> tuple[Any, ...]:
    """The joint variables ``(theta1, theta2, d3, ...)``: ``theta{i}`` or ``d{i}`` per joint.

    ``first_joint`` is the number of the robot's first joint (see :func:`fk`).

    Examples
    --------
    >>> from dhkin import Robot
    >>> joint_symbols(Robot.from_table([(0, 0, 0, 0), (0, 0, 0, 0)], joints="RP"))
    (theta1, d2)
    """
    return tuple(
        sp.Symbol(f"theta{i}" if kind == "R" else f"d{i}")
        for i, kind in enumerate(robot.kinds, start=_check_first(first_joint))
    )


def _check_first(first_joint: Any) -> int:
    if isinstance(first_joint, bool) or not isinstance(first_joint, (int, np.integer)):
        raise DHKinError(f"`first_joint` must be an integer, got {first_joint!r}.")
    if first_joint < 0:
        raise DHKinError(f"`first_joint` must be 0 or more, got {first_joint}.")
    return int(first_joint)


def _link_parameters(
    robot: Robot, link: int, constants: Constants, first_joint: int
) -> tuple[Any, Any, Any, Any]:
    """Exact ``(a, alpha, d, theta)`` of a link (1..n), the joint variable included."""
    joint = robot.joints[link - 1]
    moved = _snapped(robot).fields[link - 1]
    if moved:  # the values near exact ones, as those (SNAP_TOL)
        joint = dataclasses.replace(joint, **moved)  # type: ignore[arg-type]
    symbolic = constants is Constants.SYMBOLS
    i = link + first_joint - 1  # the number the symbols carry
    # In a modified-DH robot, joint i carries Craig's a_{i-1} and alpha_{i-1}.
    k = i - 1 if robot.convention is Convention.MODIFIED else i

    a = _exact_number(joint.a)
    if symbolic and a != 0:
        a = sp.Symbol(f"a{k}")
    alpha = _exact_angle(joint.alpha)
    if symbolic and _quarter_turns(joint.alpha) is None:
        alpha = sp.Symbol(f"alpha{k}")
    if joint.kind == "R":
        theta = sp.Symbol(f"theta{i}") + _exact_angle(joint.offset)
        d = _exact_number(joint.d)
        if symbolic and d != 0:
            d = sp.Symbol(f"d{i}")
    else:
        d = sp.Symbol(f"d{i}") + _exact_number(joint.offset)
        theta = _exact_angle(joint.theta)
        if symbolic and _quarter_turns(joint.theta) is None:
            theta = sp.Symbol(f"theta{i}")
    return a, alpha, d, theta


# ---------------------------------------------------------------------- the derivation


class _Chain:
    """A robot's links as polynomial matrices, then each entry in the seed's form.

    Every cosine and sine is a generator of a polynomial ring over the
    rationals: ``C_i``, ``S_i`` for each revolute joint, and placeholders for
    the cosines and sines of the other angles that are not exact numbers (a
    twist of 0.3 rad, the symbol ``alpha2``), together with the length symbols.
    Products are then exact and fast; the placeholders get their values at the end.
    """

    def __init__(self, robot: Robot, constants: Constants, first_joint: int) -> None:
        self.robot = robot
        self.numeric = constants is Constants.NUMERIC
        self.parameters = [
            _link_parameters(robot, i, constants, first_joint) for i in range(1, robot.n + 1)
        ]
        self.revolute = [i for i, kind in enumerate(robot.kinds, start=1) if kind == "R"]
        self.groups = _parallel_groups(robot)
        self.grouped = {i for group in self.groups for i in group}
        self.joint_trig = {i: (sp.Dummy(f"c{i}"), sp.Dummy(f"s{i}")) for i in self.revolute}
        self.values: dict[Any, Any] = {}  # placeholder -> its value
        for i in self.revolute:
            theta = self.parameters[i - 1][3]
            c, s = self.joint_trig[i]
            self.values[c], self.values[s] = sp.cos(theta), sp.sin(theta)
        self.links = [self._link_entries(i) for i in range(1, robot.n + 1)]
        snapped = _snapped(robot)
        self.base = self._frame(snapped.base)
        self.tool = self._frame(snapped.tool)
        symbols: set[Any] = set(self.values)
        matrices = [matrix for link in self.links for matrix in link]
        for matrix in (*matrices, self.base, self.tool):
            for row in matrix:
                for entry in row:
                    symbols |= sp.sympify(entry).free_symbols
        trig = [g for i in self.revolute for g in self.joint_trig[i]]
        others = sorted(symbols - set(trig), key=lambda symbol: symbol.name)
        self.ring = sp.ring([*trig, *others], sp.QQ)[0]
        self.generators = [*trig, *others]
        self.trig_count = len(trig)
        self.slot = {i: 2 * k for k, i in enumerate(self.revolute)}

    # -- building
    def _placeholder(self, value: Any, name: str) -> Any:
        if value.is_Rational:
            return value
        symbol = sp.Dummy(name)
        self.values[symbol] = value
        return symbol

    def _constant_trig(self, angle: Any) -> tuple[Any, Any]:
        """cos, sin of a constant angle: exact numbers (1/2, √3/2, ...), or placeholders.

        In numeric mode a twist such as 0.3 rad has float cosine and sine.
        """
        c, s = sp.cos(angle), sp.sin(angle)
        if self.numeric and angle.is_number and (c.has(sp.cos, sp.sin) or s.has(sp.cos, sp.sin)):
            c, s = sp.Float(math.cos(float(angle))), sp.Float(math.sin(float(angle)))
        return self._placeholder(c, "cos"), self._placeholder(s, "sin")

    def _link_entries(self, i: int) -> tuple[list[list[Any]], list[list[Any]]]:
        """:math:`A_i` (3.10) and its inverse, as nested lists in the placeholders."""
        a, alpha, d, theta = self.parameters[i - 1]
        c, s = self.joint_trig[i] if i in self.joint_trig else self._constant_trig(theta)
        ca, sa = self._constant_trig(alpha)
        if self.robot.convention is Convention.MODIFIED:
            R = [[c, -s, 0], [s * ca, c * ca, -sa], [s * sa, c * sa, ca]]
            p, p_inverse = [a, -sa * d, ca * d], [-a * c, a * s, -d]
        else:
            R = [[c, -s * ca, s * sa], [s, c * ca, -c * sa], [0, sa, ca]]
            p, p_inverse = [a * c, a * s, d], [-a, -d * sa, -d * ca]
        R_inverse = [list(column) for column in zip(*R)]
        return _homogeneous(R, p), _homogeneous(R_inverse, p_inverse)

    def _frame(self, frame: npt.ArrayLike) -> list[list[Any]]:
        """A constant transform (base, tool) with exact entries, irrational ones as placeholders."""
        values = [_exact_entry(x) for x in np.asarray(frame, dtype=float).ravel()]
        entries = [self._placeholder(v, "frame") for v in values]
        return [entries[4 * r: 4 * r + 4] for r in range(4)]

    # -- multiplying
    def _ring_matrix(self, entries: list[list[Any]]) -> list[list[Any]]:
        return [[self.ring.from_expr(sp.sympify(e)) if e != 0 else self.ring.zero for e in row]
                for row in entries]

    def product(self, i: int, j: int, world: bool) -> list[list[Any]]:
        r""":math:`T_j^i` (3.3) in the ring; with ``world``, base @ T @ tool."""
        if i <= j:
            factors = [self.links[k - 1][0] for k in range(i + 1, j + 1)]
        else:
            factors = [self.links[k - 1][1] for k in range(i, j, -1)]
        if world:
            factors = [self.base, *factors, self.tool]
        one, zero = self.ring.one, self.ring.zero
        result = [[one if r == c else zero for c in range(4)] for r in range(4)]
        for factor in factors:
            right = self._ring_matrix(factor)
            result = [
                [sum((result[r][k] * right[k][c] for k in range(4)), zero) for c in range(4)]
                for r in range(4)
            ]
        return result

    # -- the seed's form
    def finish(self, matrix: list[list[Any]]) -> Any:
        return sp.Matrix([[self.collapse(entry) for entry in row] for row in matrix])

    def collapse(self, poly: Any) -> Any:
        """One entry with the products of parallel joints collapsed (see its module, collapse)."""
        terms = list(poly.terms())
        collected: dict[tuple[Any, ...], Fraction] = {}
        for monomial, coefficient in terms:
            factors: dict[int, str] = {}
            for i in self.revolute:
                c_power, s_power = monomial[self.slot[i]], monomial[self.slot[i] + 1]
                if c_power + s_power > 1:
                    return self._plain(terms)  # not multilinear: leave it as it is
                if c_power or s_power:
                    factors[i] = "c" if c_power else "s"
            single = tuple(
                (i, kind) for i, kind in sorted(factors.items()) if i not in self.grouped
            )
            rest = tuple(monomial[self.trig_count:])
            weight = Fraction(int(coefficient.numerator), int(coefficient.denominator))
            expansions = [
                _product_to_sum([(i, factors[i]) for i in group if i in factors], group)
                for group in self.groups
            ]
            for w, keys in _cartesian(expansions):
                key = (single, keys, rest)
                collected[key] = collected.get(key, Fraction(0)) + weight * w
        collected = {key: w for key, w in collected.items() if w != 0}
        if len(collected) > len(terms):
            return self._plain(terms)  # the sums would not read better than the products
        expressions = []
        for (single, keys, rest), weight in collected.items():
            atoms = [self.values[self.joint_trig[i][0 if kind == "c" else 1]] for i, kind in single]
            for group, (kind, sigma) in zip(self.groups, keys):
                if kind is not None:
                    angle = sp.Add(*(s * self.parameters[i - 1][3] for i, s in zip(group, sigma)))
                    atoms.append(sp.cos(angle) if kind == "c" else sp.sin(angle))
            expressions.append(
                sp.Rational(weight.numerator, weight.denominator)
                * self._others(rest) * sp.Mul(*atoms)
            )
        return _chop(sp.Add(*expressions))

    def _others(self, exponents: Sequence[int]) -> Any:
        generators = self.generators[self.trig_count:]
        return sp.Mul(*(
            self.values.get(g, g) ** e for g, e in zip(generators, exponents) if e
        ))

    def _plain(self, terms: Sequence[tuple[Any, Any]]) -> Any:
        return _chop(sp.Add(*(
            sp.Rational(int(c.numerator), int(c.denominator))
            * sp.Mul(*(self.values.get(g, g) ** e for g, e in zip(self.generators, m) if e))
            for m, c in terms
        )))


def _homogeneous(R: list[list[Any]], p: list[Any]) -> list[list[Any]]:
    return [[*R[0], p[0]], [*R[1], p[1]], [*R[2], p[2]], [0, 0, 0, 1]]


@lru_cache(maxsize=128)
def _derive(
    robot: Robot, constants: Constants, i: int, j: int, world: bool, first_joint: int
) -> Any:
    chain = _Chain(robot, constants, first_joint)
    return sp.ImmutableMatrix(chain.finish(chain.product(i, j, world)))


# ---------------------------------------------------------------------- public derivations


def _check_robot(robot: Any) -> Robot:
    if not isinstance(robot, Robot):
        raise DHKinError(f"`robot` must be a dhkin.Robot, got {type(robot).__name__}.")
    return robot


def A(robot: Robot, i: int, constants: str = "numeric", *, first_joint: int = 1) -> Any:
    r"""The link transform :math:`A_i` (3.10) as a SymPy 4×4 matrix; i in 1..n.

    Parameters
    ----------
    robot : Robot
    i : int
        Link number, 1..n as in the seed's tables.
    constants : {"numeric", "symbols"}
        Link constants as exact numbers, or as the symbols ``a{i}``, ``d{i}``,
        ``alpha{i}`` (see :func:`fk`).

    Returns
    -------
    sympy.Matrix
        :math:`A_i` in the joint variable ``theta{i}`` or ``d{i}``.

    Examples
    --------
    >>> from dhkin import Robot
    >>> wrist = Robot.from_table([(0, -np.pi / 2, 0, 0)], joints="R")
    >>> A(wrist, 1)
    Matrix([
    [cos(theta1),  0, -sin(theta1), 0],
    [sin(theta1),  0,  cos(theta1), 0],
    [          0, -1,            0, 0],
    [          0,  0,            0, 1]])
    """
    robot = _check_robot(robot)
    i = robot._check_index(i, 1, "i")
    first = _check_first(first_joint)
    _say_snapped(robot)
    return sp.Matrix(_derive(robot, Constants.parse(constants), i - 1, i, False, first))


def T(
    robot: Robot, i: int, j: int, constants: str = "numeric", *, first_joint: int = 1
) -> Any:
    r"""The transform :math:`T_j^i` (3.3) as a SymPy 4×4 matrix: frame j in frame i.

    :math:`T_j^i = A_{i+1} \cdots A_j` for i < j, the identity for i = j and
    :math:`(T_i^j)^{-1}` for j < i; frames 0..n; neither ``base`` nor ``tool``
    is applied (as :meth:`Robot.T`). Entries are simplified as in :func:`fk`.

    Examples
    --------
    >>> from dhkin import Robot
    >>> elbow = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> T(elbow, 2, 0)[0, 3]
    -cos(theta2) - 1
    """
    robot = _check_robot(robot)
    i = robot._check_index(i, 0, "i")
    j = robot._check_index(j, 0, "j")
    first = _check_first(first_joint)
    _say_snapped(robot)
    return sp.Matrix(_derive(robot, Constants.parse(constants), i, j, False, first))


def fk(robot: Robot, constants: str = "numeric", *, first_joint: int = 1) -> Any:
    r"""Forward kinematics ``base @ T_n^0 @ tool`` (3.3), (3.5) as a SymPy 4×4 matrix.

    Parameters
    ----------
    robot : Robot
        Standard or modified DH.
    constants : {"numeric", "symbols"}
        ``"numeric"``: the table's numbers, exact (angles within
        :data:`ANGLE_TOL` of a multiple of π/4 or π/6 become that multiple,
        so a twist of 60° has cosine 1/2; lengths become rationals of their
        shortest decimal form). ``"symbols"``: every non-zero length becomes
        ``a{i}`` or ``d{i}`` and every twist that is not a multiple of π/2
        becomes ``alpha{i}`` (Craig's ``a{i-1}``, ``alpha{i-1}`` for a
        modified-DH robot); offsets stay numbers. The cosine and sine of a
        numeric twist such as 0.3 rad are floats.
    first_joint : int
        The number of the robot's first joint in the symbols: a robot that is
        part of a larger arm, like the spherical wrist of Example 3.3, keeps the
        seed's numbering with ``first_joint=4`` (``theta4``, ``d6``, ``c4 c5 c6``).

    Returns
    -------
    sympy.Matrix
        4×4, in the joint variables ``theta{i}`` (revolute) and ``d{i}``
        (prismatic) of :func:`joint_symbols`, offsets added: :math:`\theta_i` is
        ``theta{i} + offset_i``. Products of parallel joints are collapsed to
        sums of angles, ``cos(theta1 + theta2)`` (``c12``).

    Notes
    -----
    Derivations are cached per robot; a six-joint arm takes well under a second.

    Examples
    --------
    >>> from dhkin import Robot
    >>> elbow = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> fk(elbow, constants="symbols")[0, 3]
    a1*cos(theta1) + a2*cos(theta1 + theta2)
    """
    robot = _check_robot(robot)
    first = _check_first(first_joint)
    _say_snapped(robot)
    return sp.Matrix(_derive(robot, Constants.parse(constants), 0, robot.n, True, first))


def rotation(robot: Robot, constants: str = "numeric", *, first_joint: int = 1) -> Any:
    """The rotation part, 3×3, of :func:`fk`: the columns are n, s, a (seed §3.2.3)."""
    return fk(robot, constants, first_joint=first_joint)[:3, :3]


def position(robot: Robot, constants: str = "numeric", *, first_joint: int = 1) -> Any:
    """The position part, 3×1, of :func:`fk`: the tool origin in the world (3.26)."""
    return fk(robot, constants, first_joint=first_joint)[:3, 3]


# ---------------------------------------------------------------------- code generation


def lambdify(
    robot: Robot, expr: Any = None, *, first_joint: int = 1
) -> Callable[[npt.ArrayLike], FloatArray]:
    """A vectorized NumPy function of ``q`` computing ``expr`` (by default ``fk(robot)``).

    Parameters
    ----------
    robot : Robot
        Gives the joint variables (:func:`joint_symbols`) and their count n.
    expr : sympy expression or Matrix, optional
        In the joint variables only (derive it with ``constants="numeric"``);
        defaults to :func:`fk`.

    Returns
    -------
    callable
        ``f(q)``: ``q`` of shape ``(..., n)`` [rad or m] gives ``(..., *expr.shape)``
        (``(..., 4, 4)`` for the default), float64, equal to ``robot.fk(q)``.

    Raises
    ------
    DHKinError
        If ``expr`` holds symbols other than the joint variables.

    Examples
    --------
    >>> from dhkin import Robot
    >>> elbow = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> f = lambdify(elbow)
    >>> f([[0.0, 0.0], [0.0, np.pi / 2]])[:, :2, 3].round(12)
    array([[2., 0.],
           [1., 1.]])
    """
    robot = _check_robot(robot)
    if expr is None:
        expr = fk(robot, first_joint=first_joint)
    symbols = joint_symbols(robot, first_joint=first_joint)
    if isinstance(expr, sp.MatrixBase):
        shape: tuple[int, ...] = tuple(expr.shape)
        entries = list(expr)
    else:
        expr = sp.sympify(expr)
        shape, entries = (), [expr]
    free = set().union(*(sp.sympify(e).free_symbols for e in entries)) - set(symbols)
    if free:
        names = ", ".join(sorted(str(s) for s in free))
        raise DHKinError(
            f"`expr` may hold only the joint variables {', '.join(map(str, symbols))}; "
            f"it also holds {names}. Derive it with constants='numeric' or substitute them."
        )
    function = sp.lambdify(symbols, entries, modules="numpy", cse=True)
    n = robot.n

    def evaluate(q: npt.ArrayLike) -> FloatArray:
        values = as_joint_values(q, n)
        batch = values.shape[:-1]
        results = function(*np.moveaxis(values, -1, 0))
        out = np.empty((*batch, len(entries)))
        for k, result in enumerate(results):  # one pass per entry, each over the whole batch
            out[..., k] = result
        return out.reshape((*batch, *shape))

    evaluate.__doc__ = f"NumPy function of q (..., {n}) compiled by dhkin.symbolic.lambdify."
    return evaluate
