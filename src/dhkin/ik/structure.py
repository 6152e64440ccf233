r"""Which closed form a robot admits, decided from its DH table alone (seed §4.1–4.2).

The DH table is turned into the joint axes of the zero configuration
(product-of-exponentials form): joint i turns (or slides) about the line through
``points[i]`` along ``axes[i]``, both in world coordinates after ``base``, so that

.. math:: T(q) = e^{[\xi_1] q_1} \cdots e^{[\xi_n] q_n}\, M,\qquad M = T(0).

Standard DH puts the axis of joint i on :math:`z_{i-1}`, modified DH on
:math:`z_i`; once in this form the two conventions, the link offsets and every
choice of frames give the same lines, so the structure tests below see the
geometry, not the table: a spherical wrist is three axes through one point
(Pieper's condition, the seed's §4.2), an elbow is two parallel axes, a SCARA
is a chain of parallel axes. :func:`closed_form` returns the plan (which
family, with its constants) and caches it per robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from dhkin.errors import NoClosedFormError
from dhkin.joints import Convention
from dhkin.robot import Robot
from dhkin.tolerances import EXACT_TOL, GEOMETRY_TOL
from dhkin.transforms import inverse

__all__ = ["GEOMETRY_TOL", "SPLIT_MAX", "Chain", "Check", "Finding", "Plan", "Survey", "chain_of",
           "closed_form", "intersection", "survey", "wrist_offset"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain as lines in space at q = 0: ``T(q) = E_1(q_1) ... E_n(q_n) M``.

    Attributes
    ----------
    axes : (n, 3) ndarray
        Unit direction of each joint axis (world).
    points : (n, 3) ndarray
        A point on each axis (world) [m].
    kinds : str
        ``"R"``/``"P"`` per joint.
    M : (4, 4) ndarray
        Tool pose at q = 0 (world).
    """

    axes: FloatArray
    points: FloatArray
    kinds: str
    M: FloatArray

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.kinds)

    def parallel(self, i: int, j: int, tol: float = GEOMETRY_TOL) -> bool:
        """Axes i and j (0-based) are parallel."""
        return bool(np.linalg.norm(np.cross(self.axes[i], self.axes[j])) <= tol)

    def perpendicular(self, i: int, j: int, tol: float = GEOMETRY_TOL) -> bool:
        """Axes i and j (0-based) are perpendicular."""
        return bool(abs(float(self.axes[i] @ self.axes[j])) <= tol)

    def reversed(self) -> Chain:
        r"""The chain seen from the tool: :math:`T^{-1}(q) = E'_n(-q_n)\cdots E'_1(-q_1) M^{-1}`.

        With :math:`E'_i = M^{-1} E_i M` (the axes expressed in the tool frame at q = 0).
        """
        M_inv = inverse(self.M)
        axes = self.axes[::-1] @ M_inv[:3, :3].T
        points = self.points[::-1] @ M_inv[:3, :3].T + M_inv[:3, 3]
        return Chain(axes, points, self.kinds[::-1], M_inv)


def chain_of(robot: Robot) -> Chain:
    """The joint lines of ``robot`` at q = 0 (both DH conventions, base and tool included)."""
    zero = np.zeros(robot.n)
    frames = robot.fk_all(zero)
    axis_frames = frames[1:] if robot.convention is Convention.MODIFIED else frames[:-1]
    axes = axis_frames[:, :3, 2].copy()
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    points = axis_frames[:, :3, 3].copy()
    return Chain(axes, points, robot.kinds, robot.fk(zero))


def _size(chain: Chain) -> float:
    """The arm's size for distance tolerances: its largest coordinate at q = 0, at least 1 m."""
    return max(1.0, float(np.max(np.abs(chain.points))))


def _meeting(chain: Chain, joints: tuple[int, ...]) -> tuple[FloatArray, float] | None:
    """Least-squares common point of the axes ``joints`` and the largest distance of an
    axis from it [m]; None where the axes are all parallel (exactly: no unique point)."""
    A = np.zeros((3, 3))
    rhs = np.zeros(3)
    for j in joints:
        P = np.eye(3) - np.outer(chain.axes[j], chain.axes[j])
        A += P
        rhs += P @ chain.points[j]
    if np.linalg.cond(A) > 1e14:
        return None
    point = np.linalg.solve(A, rhs)
    miss = 0.0
    for j in joints:
        offset = point - chain.points[j]
        miss = max(miss, float(np.linalg.norm(offset - (offset @ chain.axes[j]) * chain.axes[j])))
    return np.asarray(point, dtype=np.float64), miss


def intersection(
    chain: Chain, joints: tuple[int, ...], tol: float = GEOMETRY_TOL
) -> FloatArray | None:
    """The common point of the axes ``joints`` (0-based), or None if they do not meet.

    Least squares over the lines; accepted when every line passes within ``tol``
    (scaled by the size of the arm) and the lines are not all parallel (to ``tol``).
    Two of them may coincide, as axes 4 and 6 of a spherical wrist do at θ5 = 0.
    """
    if all(chain.parallel(joints[0], j, tol) for j in joints[1:]):
        return None
    found = _meeting(chain, joints)
    if found is None or found[1] > tol * _size(chain):
        return None
    return found[0]


SPLIT_MAX = 1e-9
"""Largest split of a wrist centre along axis 5 [m per metre of the arm's size] that the
closed form solves as it is (:func:`dhkin.ik.decoupling.offset_centre`: one first-order
step per solution in the compiled kernel, a second pass per solution in NumPy, each exact
to about the split squared over the arm's size). A larger split within the structure
tolerance is refined by Newton (:mod:`dhkin.ik.refine`)."""


def _nearest_on(p: FloatArray, h: FloatArray, q: FloatArray,
                k: FloatArray) -> tuple[FloatArray, float]:
    """The point of the line (p, h) nearest the line (q, k) (unit directions, not
    parallel), and the distance between the lines [m]."""
    w = p - q
    b = float(h @ k)
    t = (b * float(k @ w) - float(h @ w)) / (1.0 - b * b)
    u = float(k @ w) + t * b
    point = p + t * h
    return point, float(np.linalg.norm(point - (q + u * k)))


def wrist_offset(chain: Chain) -> tuple[float, FloatArray, FloatArray, float]:
    r"""Where axes 4 and 6 cross axis 5: ``(d, o4, o5, miss)`` (q = 0, world).

    ``o4`` is the point of axis 5 nearest axis 4 and ``o5`` the one nearest axis 6,
    ``d`` = :math:`h_5 \cdot (o_5 - o_4)` [m] how far apart they lie along axis 5 (the
    :math:`d_5` of a standard DH table; 1e-10 m where rtb-data's PUMA 560 file prints
    π/2 as ``1.570796325``) and ``miss`` the larger distance of axes 4 and 6 from
    axis 5 [m] (:math:`a_4`, :math:`a_5`). A seed wrist (§4.4) has all of them 0. With
    ``miss`` 0 and ``d`` small, the closed form takes the centre :math:`o_4` that joints
    1–3 place where the target puts it given θ6 (:func:`dhkin.ik.decoupling.offset_centre`).
    """
    h4, h5, h6 = chain.axes[3:6]
    p4, p5, p6 = chain.points[3:6]
    o4, miss4 = _nearest_on(p5, h5, p4, h4)
    o5, miss6 = _nearest_on(p5, h5, p6, h6)
    return float(h5 @ (o5 - o4)), o4, o5, max(miss4, miss6)


def _names(joints: tuple[int, ...]) -> str:
    numbers = [str(j + 1) for j in joints]
    return ", ".join(numbers[:-1]) + " and " + numbers[-1]


@dataclass(frozen=True)
class Check:
    """One structural property measured on a chain, for :func:`dhkin.ik.plan`.

    Attributes
    ----------
    name : str
        The property, as a sentence: ``"axes 2 and 3 are parallel"``.
    value : float
        How far the chain is from it: the sine of the angle between two axes
        (parallel), the cosine of their angle (perpendicular) [rad, to first order],
        or the largest distance of an axis from the common point [m]. The tolerance
        is applied to it; the text and ``--json`` report :attr:`measure`.
    unit : str
        ``"rad"`` or ``"m"``.
    tol : float
        The tolerance ``value`` is held to, in the same unit (for distances, the
        structure tolerance times the arm's size).
    wanted : bool
        True where the family needs the property, False where it needs its absence
        (axes 1 and 2 of an elbow arm must not be parallel).
    exact : bool
        The closed form solves the arm as it is, whatever ``value`` (within ``tol``):
        the wrist's twists (a tilted middle axis, :func:`dhkin.ik.decoupling.wrist_tilt`)
        and a wrist centre split along axis 5 (:func:`wrist_offset`). Such a deviation
        costs no refinement.
    """

    name: str
    value: float
    unit: str
    tol: float
    wanted: bool = True
    exact: bool = False

    @property
    def holds(self) -> bool:
        """The property holds within the tolerance."""
        return self.value <= self.tol

    @property
    def measure(self) -> float:
        """How far the chain is from the property, as reported: for two axes the angle
        [rad] by which they miss being parallel or perpendicular (the arcsine of
        :attr:`value`, in [0, π/2]: axes at right angles are π/2 from parallel, not "1"),
        for a common point the distance [m] (issue 14).

        >>> round(Check("axes 1 and 2 are parallel", 1.0, "rad", 1e-6).measure, 4)
        1.5708
        """
        if self.unit != "rad" or not np.isfinite(self.value):
            return self.value
        return float(np.arcsin(min(self.value, 1.0)))

    @property
    def ok(self) -> bool:
        """The family's condition is met (the property holds, or is absent, as wanted)."""
        return self.holds == self.wanted

    def __str__(self) -> str:
        if self.value == np.inf:
            return f"{self.name}"
        measure = self.measure
        if self.wanted and self.ok and self.exact and self.value > 0:
            return f"{self.name} to {measure:.2g} {self.unit}, solved as it is"
        if self.wanted and self.ok:
            return f"{self.name} to {measure:.2g} {self.unit}"
        if self.wanted:
            return (f"{self.name} only to {measure:.2g} {self.unit}; "
                    f"the structure tolerance is {self.tol:.2g} {self.unit}")
        if self.ok:
            return f"{self.name} fails by {measure:.2g} {self.unit}, as needed"
        return (f"{self.name} fails by only {measure:.2g} {self.unit}, within the "
                f"structure tolerance {self.tol:.2g} {self.unit}: the family degenerates")

    def as_dict(self) -> dict[str, object]:
        """The check as plain data (for ``--json``): ``measure`` in ``unit`` (an angle in
        rad, or a distance in m), and ``value`` as the tolerance is applied to it."""
        return {"property": self.name, "value": self.value, "measure": self.measure,
                "unit": self.unit, "tol": self.tol, "wanted": self.wanted, "ok": self.ok,
                "exact": self.exact}


class _Probe:
    """The structure tests of one chain at one tolerance, each recorded as a :class:`Check`."""

    def __init__(self, chain: Chain, tol: float) -> None:
        self.chain, self.tol, self.size = chain, tol, _size(chain)
        self.checks: list[Check] = []
        self.tried: list[Check] = []

    def _record(self, check: Check) -> bool:
        self.checks.append(check)
        return check.holds

    def parallel(self, i: int, j: int, wanted: bool = True) -> bool:
        sine = float(np.linalg.norm(np.cross(self.chain.axes[i], self.chain.axes[j])))
        return self._record(Check(f"axes {i + 1} and {j + 1} are parallel", sine, "rad",
                                  self.tol, wanted))

    def perpendicular(self, i: int, j: int) -> bool:
        """Axes i and j of a wrist are perpendicular; any twist within the tolerance is
        solved as it is (the tilted wrist of :func:`dhkin.ik.decoupling.wrist_angles`)."""
        cosine = abs(float(self.chain.axes[i] @ self.chain.axes[j]))
        return self._record(Check(f"axes {i + 1} and {j + 1} are perpendicular", cosine, "rad",
                                  self.tol, exact=True))

    def meet(self, joints: tuple[int, ...]) -> FloatArray | None:
        """The common point of the axes ``joints`` (recorded as a check), or None."""
        tol_m = self.tol * self.size
        name = f"axes {_names(joints)} meet in a point"
        found = _meeting(self.chain, joints)
        if found is None or all(np.linalg.norm(np.cross(self.chain.axes[joints[0]],
                                                         self.chain.axes[j])) <= self.tol
                                for j in joints[1:]):
            self._record(Check(name + " (they are parallel)", np.inf, "m", tol_m))
            return None
        point, miss = found
        return point if self._record(Check(name, miss, "m", tol_m)) else None

    def option(self) -> int:
        return len(self.checks)

    def discard(self, start: int) -> None:
        """The checks since ``start`` belong to an option that failed: keep them as tried."""
        self.tried.extend(self.checks[start:])
        del self.checks[start:]

    def deviation(self, exact: bool = False) -> float:
        """Largest tolerated deviation of the checks used, relative (distances / size):
        of those the closed form does not solve as they are (``exact`` False), or of those
        it does."""
        values = [check.value / (self.size if check.unit == "m" else 1.0)
                  for check in self.checks if check.wanted and check.ok and check.exact == exact]
        return max(values, default=0.0)

    def solved_as_is(self, start: int) -> None:
        """The check at ``start`` is solved as it is (marked ``exact``)."""
        self.checks[start] = replace(self.checks[start], exact=True)


MAX_SOLUTIONS = {"spherical-wrist": 8, "three-parallel": 8, "arm": 4, "wrist": 2, "planar": 2}
"""The most solutions of one pose for each closed-form family: 4 arm branches (left/right ×
elbow up/down, or Pieper's quartic's four roots) × 2 wrists (flip/no-flip); a positioning
arm alone 4, a wrist alone 2; a planar chain 2 (elbow up/down)."""


@dataclass(frozen=True, eq=False)
class Plan:
    """A closed form chosen for a chain.

    Attributes
    ----------
    family : str
        ``"spherical-wrist"``, ``"three-parallel"`` or ``"planar"``.
    position : str
        For a spherical wrist, how the first three joints place the wrist centre:
        ``"elbow"`` (axes 2 and 3 parallel), ``"shoulder"`` (axes 1 and 2 meet),
        ``"prismatic"`` (one revolute then two prismatic joints, the cylindrical arm),
        ``"cartesian"`` (three prismatic joints), ``"pieper"`` (any other 3R arm:
        Pieper's quartic).
    chain : Chain
        The chain solved (the robot's, or its reverse).
    reversed : bool
        The plan solves the reversed chain (a spherical wrist at joints 1–3).
    point : (3,) ndarray
        Wrist centre (spherical wrist), the meeting point of axes 5 and 6
        (three parallel axes) or the point positioned (planar), at q = 0.
    shoulder : (3,) ndarray or None
        The meeting point of axes 1 and 2 (``position == "shoulder"``).
    description : str
        Human-readable name for :attr:`IKResult.method`.
    tol : float
        The structure tolerance the plan was found at.
    deviation : float
        The largest deviation from the structure that was tolerated and that the
        closed form does not solve as it is [rad, or m per metre of the arm's size];
        above :data:`dhkin.tolerances.EXACT_TOL` the solutions are refined on the
        exact arm (:mod:`dhkin.ik.refine`).
    exact_deviation : float
        The largest deviation the closed form solves as it is, with no refinement
        (the wrist's twists, its centre split along axis 5: :attr:`Check.exact`).
    wrist_offset : (float, (3,) ndarray, (3,) ndarray) or None
        ``(d, o4, o5)`` of :func:`wrist_offset` where the wrist centre is split along
        axis 5 by more than rounding and the closed form takes it as it is.
    checks : tuple of Check
        The structural properties the plan rests on, as measured.
    """

    family: str
    position: str
    chain: Chain
    reversed: bool
    point: FloatArray
    shoulder: FloatArray | None = None
    description: str = ""
    extra: dict[str, object] = field(default_factory=dict)
    tol: float = GEOMETRY_TOL
    deviation: float = 0.0
    checks: tuple[Check, ...] = ()
    exact_deviation: float = 0.0
    wrist_offset: tuple[float, FloatArray, FloatArray] | None = None

    @property
    def max_solutions(self) -> int:
        """The most solutions this closed form gives for one pose (:data:`MAX_SOLUTIONS`)."""
        return MAX_SOLUTIONS[self.family]


def _spherical_wrist(probe: _Probe) -> tuple[Plan | None, str]:
    chain = probe.chain
    if chain.n != 6:
        return None, f"a spherical wrist needs 6 joints, this robot has {chain.n}"
    if chain.kinds[3:] != "RRR":
        return None, "the last three joints are not revolute"
    meet = probe.option()
    centre = probe.meet((3, 4, 5))
    if centre is None:
        return None, "the last three axes do not meet in a point (no spherical wrist)"
    if not (probe.perpendicular(3, 4) and probe.perpendicular(4, 5)):
        return None, "the wrist axes are not mutually perpendicular (axis 5 ⟂ axes 4 and 6)"
    plan, why = _positioner(probe, centre, "spherical-wrist", " + spherical wrist")
    if plan is None:
        return plan, why
    d, o4, o5, miss = wrist_offset(chain)
    rounding = EXACT_TOL * probe.size
    as_is = []
    tilt = max(probe.checks[meet + 1].value, probe.checks[meet + 2].value)
    if tilt > EXACT_TOL:
        as_is.append(f"twists {tilt:.2g} rad off 90°")
    if miss <= rounding and (abs(d) <= rounding
                             or (plan.position == "elbow" and abs(d) <= SPLIT_MAX * probe.size)):
        probe.solved_as_is(meet)  # axes 4 and 6 cross axis 5, maybe at two points
        if abs(d) > rounding:
            plan = replace(plan, wrist_offset=(d, o4, o5))
            as_is.append(f"centre split by {abs(d):.2g} m along axis 5")
    if as_is:
        plan = replace(plan, description=f"{plan.description} ({' and '.join(as_is)}, "
                                         "solved as they are)")
    return plan, why


def _positioner(
    probe: _Probe, centre: FloatArray, family: str, suffix: str
) -> tuple[Plan | None, str]:
    """How joints 1–3 carry the point ``centre``: the inverse position problem of §4.3."""
    chain, tol = probe.chain, probe.tol
    kinds = chain.kinds[:3]
    start = probe.option()
    if kinds == "RRR" and probe.parallel(1, 2) and not probe.parallel(0, 1, wanted=False):
        return Plan(family, "elbow", chain, False, centre,
                    description=f"articulated arm (axes 2 ∥ 3){suffix}"), ""
    probe.discard(start)
    if kinds[:2] == "RR" and not probe.parallel(0, 1, wanted=False):
        shoulder = probe.meet((0, 1))
        if shoulder is not None and _moves_distance(probe, 2, shoulder, centre):
            arm = "Stanford/spherical arm" if kinds[2] == "P" else "arm with intersecting axes 1, 2"
            return Plan(family, "shoulder", chain, False, centre, shoulder,
                        description=f"{arm}{suffix}"), ""
    probe.discard(start)
    if kinds == "RPP":
        h1 = chain.axes[0]
        a2, a3 = float(h1 @ chain.axes[1]), float(h1 @ chain.axes[2])
        if max(abs(a2), abs(a3)) > tol and not probe.parallel(1, 2, wanted=False):
            return Plan(family, "prismatic", chain, False, centre,
                        description=f"cylindrical arm{suffix}"), ""
    probe.discard(start)
    if kinds == "PPP" and abs(np.linalg.det(chain.axes[:3])) > tol:
        return Plan(family, "cartesian", chain, False, centre,
                    description=f"Cartesian arm{suffix}"), ""
    if kinds == "RRR" and family == "spherical-wrist" and _pieper_ok(probe, centre):
        return Plan(family, "pieper", chain, False, centre,
                    description=f"general 3R arm (Pieper's quartic){suffix}"), ""
    probe.discard(start)
    return None, ("the first three joints have neither axes 2 ∥ 3, nor axes 1 and 2 meeting, "
                  "nor the prismatic joints of a cylindrical or Cartesian arm")


def _pieper_ok(probe: _Probe, centre: FloatArray) -> bool:
    """Joint 3 moves the wrist centre both radially and along axis 2 (M3 invertible)."""
    chain = probe.chain
    h2, h3 = chain.axes[1], chain.axes[2]
    p2, p3 = chain.points[1], chain.points[2]
    if probe.parallel(0, 1, wanted=False):
        return False
    v = centre - p3
    along = (h3 @ v) * h3
    rows = np.array([[(p3 - p2) @ (v - along), (p3 - p2) @ np.cross(h3, v)],
                     [h2 @ (v - along), h2 @ np.cross(h3, v)]])
    return bool(abs(np.linalg.det(rows)) > probe.tol * probe.size * probe.size)


def _three_joints(probe: _Probe) -> tuple[Plan | None, str]:
    """A 3-joint positioning arm (tool origin placed) or a spherical wrist alone."""
    chain = probe.chain
    if chain.n != 3:
        return None, "not a 3-joint arm"
    if chain.kinds == "RRR":
        start = probe.option()
        centre = probe.meet((0, 1, 2))
        if centre is not None and probe.perpendicular(0, 1) and probe.perpendicular(1, 2):
            return Plan("wrist", "wrist", chain, False, centre,
                        description="spherical wrist alone (ZYZ angles)"), ""
        probe.discard(start)
    return _positioner(probe, chain.M[:3, 3].copy(), "arm", " (positioning only)")


def _moves_distance(probe: _Probe, joint: int, shoulder: FloatArray, centre: FloatArray) -> bool:
    """Whether joint ``joint`` changes the distance from ``shoulder`` to ``centre``."""
    chain = probe.chain
    if chain.kinds[joint] == "P":
        return True
    offset = shoulder - chain.points[joint]
    off_axis = np.linalg.norm(offset - (offset @ chain.axes[joint]) * chain.axes[joint])
    lever = centre - chain.points[joint]
    lever_off = np.linalg.norm(lever - (lever @ chain.axes[joint]) * chain.axes[joint])
    least = probe.tol * probe.size
    return bool(off_axis > least and lever_off > least)


def _three_parallel(probe: _Probe) -> tuple[Plan | None, str]:
    chain = probe.chain
    if chain.n != 6 or chain.kinds != "RRRRRR":
        return None, "not a 6R arm"
    if not (probe.parallel(1, 2) and probe.parallel(2, 3)):
        return None, "axes 2, 3 and 4 are not parallel"
    if (probe.parallel(0, 1, wanted=False) or probe.parallel(4, 1, wanted=False)
            or probe.parallel(4, 5, wanted=False)):
        return None, "axes 1 or 5 are parallel to axes 2–4, or axis 6 to axis 5"
    wrist = probe.meet((4, 5))
    if wrist is None:
        return None, "axes 5 and 6 do not meet"
    return Plan("three-parallel", "elbow", chain, False, wrist,
                description="three parallel axes 2 ∥ 3 ∥ 4 (UR type)"), ""


def _planar(probe: _Probe) -> tuple[Plan | None, str]:
    chain = probe.chain
    h = chain.axes[0]
    if not all([probe.parallel(0, i) for i in range(1, chain.n)]):
        return None, "not every axis is parallel to axis 1 (not planar or SCARA)"
    revolute = [i for i, kind in enumerate(chain.kinds) if kind == "R"]
    prismatic = [i for i, kind in enumerate(chain.kinds) if kind == "P"]
    if not 1 <= len(revolute) <= 3 or len(prismatic) > 1:
        return None, (f"a chain of parallel axes with {len(revolute)} revolute and "
                      f"{len(prismatic)} prismatic joints is redundant or immobile")
    point = chain.points[revolute[2]] if len(revolute) == 3 else chain.M[:3, 3]
    kind = "SCARA" if prismatic and len(revolute) >= 2 else f"planar {len(revolute)}R"
    plan = Plan("planar", kind, chain, False, point.copy(),
                description=f"{kind} (all axes parallel)")
    plan.extra["normal"] = h
    return plan, ""


_FAMILIES = (("spherical wrist", _spherical_wrist), ("three parallel axes", _three_parallel),
             ("planar / SCARA", _planar), ("three-joint arm or wrist", _three_joints))
"""The closed-form families, in the order they are tried."""


@dataclass(frozen=True)
class Finding:
    """What one closed-form family found on a chain (one line of :func:`dhkin.ik.plan`).

    Attributes
    ----------
    family : str
        The family's name (``"spherical wrist"``, ...); ``"... (reversed chain)"`` for
        the chain seen from the tool.
    applies : bool
    why : str
        Where it does not apply, the property that is missing, in words.
    checks : tuple of Check
        The properties measured (those the plan rests on where it applies; those that
        failed, and the ones tried before them, where it does not).
    """

    family: str
    applies: bool
    why: str
    checks: tuple[Check, ...]

    @property
    def failed(self) -> tuple[Check, ...]:
        """The checks that decided against the family."""
        return tuple(check for check in self.checks if not check.ok)

    def __str__(self) -> str:
        if self.applies:
            used = "; ".join(str(check) for check in self.checks if check.wanted)
            return f"{self.family}: applies ({used})" if used else f"{self.family}: applies"
        failed = self.failed
        if not failed:
            return f"{self.family}: {self.why}"
        more = f", and {len(failed) - 1} more" if len(failed) > 1 else ""
        return f"{self.family}: {self.why} ({failed[0]}{more})"

    def as_dict(self) -> dict[str, object]:
        """The finding as plain data (for ``--json``)."""
        return {"family": self.family, "applies": self.applies, "why": self.why,
                "checks": [check.as_dict() for check in self.checks]}


@dataclass(frozen=True, eq=False)
class Survey:
    """Every closed-form family tried on a robot at one tolerance, and the plan chosen."""

    plan: Plan | None
    findings: tuple[Finding, ...]
    tol: float
    missing: str = ""


def _try(chain: Chain, tol: float, reversed_chain: bool) -> tuple[Plan | None, list[Finding]]:
    findings = []
    for name, detect in _FAMILIES:
        probe = _Probe(chain, tol)
        plan, why = detect(probe)
        label = name + (" (reversed chain)" if reversed_chain else "")
        if plan is not None:
            if reversed_chain and plan.family == "planar":
                findings.append(Finding(label, False, "a planar chain is solved forwards", ()))
                continue
            checks = tuple(probe.checks)
            findings.append(Finding(label, True, "", checks))
            plan = replace(plan, tol=tol, deviation=probe.deviation(), checks=checks,
                           exact_deviation=probe.deviation(exact=True))
            return plan, findings
        findings.append(Finding(label, False, why, tuple(probe.tried + probe.checks)))
    return None, findings


@lru_cache(maxsize=256)
def survey(robot: Robot, tol: float = GEOMETRY_TOL) -> Survey:
    """Every closed-form family tried on ``robot`` at structure tolerance ``tol``, cached.

    The families are tried in order (spherical wrist, three parallel axes, planar,
    three joints), on the chain and then, for six joints, on the chain seen from the
    tool; the first that applies is the plan.
    """
    chain = chain_of(robot)
    plan, findings = _try(chain, tol, False)
    if plan is None and chain.n == 6:
        plan_reversed, more = _try(chain.reversed(), tol, True)
        findings += more
        if plan_reversed is not None:
            plan = replace(plan_reversed, reversed=True, description=plan_reversed.description
                           + ", solved from the tool (reversed chain)")
    forward = [finding.why for finding in findings if not finding.family.endswith("chain)")]
    return Survey(plan, tuple(findings), tol, "; ".join(dict.fromkeys(forward)))


def closed_form(robot: Robot, tol: float = GEOMETRY_TOL) -> Plan:
    """The closed-form plan of ``robot`` at structure tolerance ``tol``, detected once and cached.

    Raises
    ------
    NoClosedFormError
        Naming, for each family, the structural property the robot lacks.
    """
    found = survey(robot, tol)
    if found.plan is not None:
        return found.plan
    raise NoClosedFormError(
        f"no closed-form inverse kinematics for this {robot.n}-joint {robot.kinds} robot: "
        f"{found.missing}.",
        missing=found.missing,
    )
