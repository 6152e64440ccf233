r"""Which solver ``robot.ik`` uses, and why: :func:`plan` (DESIGN.md: ``dhkin.ik.plan``).

:func:`dhkin.ik.solve` decides from the DH table alone (:mod:`dhkin.ik.structure`):
the first closed-form family whose structure the arm has, within the structure
tolerance (:data:`dhkin.tolerances.GEOMETRY_TOL`), else every solution of the
general 6R for a 6-joint chain, else the numerical solver. :func:`plan` runs the
same decision and keeps its numbers: for the family found, the properties it rests
on and the deviation it tolerated; for every family that does not apply, the
property that is missing and by how much ("axes 4 and 5 are perpendicular only to
1.8e-09 rad; the structure tolerance is 1e-09 rad").

Examples
--------
>>> import dhkin
>>> found = dhkin.ik.plan(dhkin.models.puma560())
>>> found.solver, found.family
('closed-form', 'spherical-wrist/elbow')
>>> print(str(found).splitlines()[1])
  solver: closed form, articulated arm (axes 2 ∥ 3) + spherical wrist
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dhkin.ik.structure import Finding, survey
from dhkin.robot import Robot
from dhkin.tolerances import EXACT_TOL, SOLUTION_TOL

__all__ = ["SolverPlan", "plan"]


@dataclass(frozen=True, eq=False)
class SolverPlan:
    """The solver ``robot.ik`` uses for a robot, and why; ``str()`` explains it.

    Attributes
    ----------
    robot : str
        The robot's name (or ``"robot"``), joint count and kinds, for the text.
    solver : str
        ``"closed-form"`` (a structured family), ``"calibrated"`` (the closed form of
        the nearest structured arm carried onto this one, :mod:`dhkin.ik.calibrated`),
        ``"general-6r"`` (every solution of a 6-joint chain, :mod:`dhkin.ik.general6r`)
        or ``"numeric"``.
    method : str
        The ``method`` string the results of ``robot.ik`` carry.
    family : str or None
        The closed-form family and how its positioning joints work
        (``"spherical-wrist/elbow"``), None without one.
    tol : float
        The structure tolerance the decision was made at.
    deviation : float or None
        The largest deviation from the family's structure that was tolerated and that
        the closed form does not solve as it is [rad, or m per metre of the arm's size];
        above :data:`dhkin.tolerances.EXACT_TOL` every solution is refined by Newton on
        the exact arm.
    refined : bool
        The closed-form solutions are refined (the structure holds within ``tol``,
        not exactly).
    findings : tuple of Finding
        One per family tried, in order: whether it applies, and the measured
        properties (:class:`dhkin.ik.structure.Check`) behind the answer.
    calibrated : object or None
        The near-structured (calibrated) path: what
        :func:`dhkin.ik.calibrated.nominal` returns (the nominal structured arm and
        what was snapped), else None.
    redundant : dict of str to str
        For an arm of more than six joints, the closed forms ``robot.ik`` offers on
        request (issue 18): ``"arm_angle"`` (``robot.ik(T, arm_angle=psi)``, CLI
        ``--arm-angle``: an S-R-S arm, or why not), ``"fixed k"`` for each joint k of a
        7-joint arm (``fixed={k: value}``, CLI ``--fixed K=V``: the method of the
        6-joint chain left), and ``"q_near"`` (what ``"auto"`` does given ``q_near``).
        Empty for six joints or fewer.
    exact_deviation : float
        The largest deviation from the family's structure that the closed form solves
        as it is, with no refinement (a wrist's twists off 90°, its centre split along
        axis 5: :attr:`dhkin.ik.structure.Check.exact`) [rad, or m per metre of size].
    """

    robot: str
    solver: str
    method: str
    family: str | None
    tol: float
    deviation: float | None
    refined: bool
    findings: tuple[Finding, ...]
    calibrated: Any = None
    redundant: dict[str, str] = field(default_factory=dict)
    exact_deviation: float = 0.0

    def __str__(self) -> str:
        lines = [f"IK plan for {self.robot}, structure tolerance {self.tol:.2g}:"]
        used = next((finding for finding in self.findings if finding.applies), None)
        if used is not None:
            lines.append(f"  solver: closed form, {self.method.removeprefix('closed-form: ')}")
            lines.append(f"  found: {used}")
            assert self.deviation is not None
            if self.refined:
                lines.append(
                    f"  tolerated deviation {self.deviation:.2g} (above {EXACT_TOL:g}): every "
                    f"solution is refined by Newton on the exact arm to {SOLUTION_TOL:g}; "
                    "a pose where that fails goes to the general 6R")
            elif self.exact_deviation > EXACT_TOL:
                lines.append(
                    f"  structure within {self.exact_deviation:.2g} of exact, solved as it is by "
                    "the closed form (no refinement)")
            else:
                lines.append(f"  exact structure (deviation {self.deviation:.2g})")
        else:
            lines.append("  no closed-form family applies:")
            lines.extend(f"    {finding}" for finding in self.findings)
            lines.append(f"  runs instead: {self.method}")
        if self.calibrated is not None:
            lines.append(f"  near-structured: {_describe(self.calibrated)}; poses it cannot "
                         "certify go to the general 6R")
        if self.redundant:
            lines.append("  on request, for this redundant arm:")
            if "arm_angle" in self.redundant:
                lines.append("    arm angle (arm_angle=psi; CLI --arm-angle PSI): "
                             f"{self.redundant['arm_angle']}")
            locked = [(key.removeprefix("fixed "), text) for key, text in self.redundant.items()
                      if key.startswith("fixed ")]
            if locked:
                lines.append("    a locked joint (fixed={k: value}; CLI --fixed K=V), the "
                             "joints left solved by:")
                lines.extend(f"      joint {k} locked: {text}" for k, text in locked)
            if "q_near" in self.redundant:
                lines.append(f"    given q_near, \"auto\": {self.redundant['q_near']}")
        return "\n".join(lines)

    def as_dict(self) -> dict[str, object]:
        """The plan as plain data (``dhkin show --json``)."""
        return {
            "solver": self.solver, "method": self.method, "family": self.family,
            "tol": self.tol, "deviation": self.deviation, "refined": self.refined,
            "exact_deviation": self.exact_deviation,
            "findings": [finding.as_dict() for finding in self.findings],
            "calibrated": None if self.calibrated is None else _describe(self.calibrated),
            "redundant": dict(self.redundant),
        }


def plan(robot: Robot, *, tol: float | None = None) -> SolverPlan:
    """Which solver ``robot.ik(T, structure_tol=tol)`` uses, and why.

    Parameters
    ----------
    robot : Robot
    tol : float, optional
        The structure tolerance [rad, or m per metre of the arm's size]; default
        :data:`dhkin.tolerances.GEOMETRY_TOL`.

    Returns
    -------
    SolverPlan
        ``str()`` says it in words, with numbers; the attributes hold it as data.

    Examples
    --------
    A 6R arm whose wrist axes miss each other by 1 cm has no spherical wrist; it is
    near enough to one to be solved through it, and 5 cm is too far:

    >>> from dhkin import Robot
    >>> import numpy as np
    >>> rows = [(0, np.pi / 2, 0.5, 0), (0.4, 0, 0, 0), (0, np.pi / 2, 0, 0),
    ...         (0, -np.pi / 2, 0.4, 0), (0.01, np.pi / 2, 0, 0), (0, 0, 0.1, 0)]
    >>> found = plan(Robot.from_table(rows))
    >>> found.solver, found.calibrated.description
    ('calibrated', 'articulated arm (axes 2 ∥ 3) + spherical wrist, snapped: a5 by 1.0e-02 m')
    >>> rows[4] = (0.05, np.pi / 2, 0, 0)
    >>> plan(Robot.from_table(rows)).solver
    'general-6r'
    >>> print(found.findings[0])  # doctest: +NORMALIZE_WHITESPACE
    spherical wrist: the last three axes do not meet in a point (no spherical wrist)
    (axes 4, 5 and 6 meet in a point only to 0.0067 m; the structure tolerance is 1e-06 m)
    """
    tol = _structure_tol(tol)
    chosen = _plan(robot, tol)
    if robot.n > 6:
        return replace(chosen, redundant=_redundant(robot, tol))
    return chosen


def _structure_tol(tol: float | None) -> float:
    from dhkin.ik.closed_form import structure_tol

    return structure_tol(tol)


def _plan(robot: Robot, tol: float) -> SolverPlan:
    """:func:`plan` without the closed forms a redundant arm offers on request."""
    found = survey(robot, tol)
    name = f"{robot.name!r}" if robot.name else "robot"
    label = f"{name} ({robot.n} joints, {robot.kinds})"
    # nominal() answers None for an arm with a closed form: not imported for those
    calibrated = None if found.plan is not None else _calibrated(robot)
    if found.plan is not None:
        from dhkin.ik import refine

        chosen = found.plan
        refined = refine.needed(chosen)
        method = refine.method_of(chosen) if refined else f"closed-form: {chosen.description}"
        return SolverPlan(label, "closed-form", method, f"{chosen.family}/{chosen.position}",
                          tol, chosen.deviation, refined, found.findings, calibrated,
                          exact_deviation=chosen.exact_deviation)
    from dhkin.ik import general6r

    if calibrated is not None:
        return SolverPlan(label, "calibrated",
                          f"closed-form on the nominal arm ({calibrated.description}) + Newton",
                          None, tol, None, False, found.findings, calibrated)
    if general6r.applies(robot):
        from dhkin.ik.general6r import METHOD

        return SolverPlan(label, "general-6r", METHOD, None, tol, None, False, found.findings,
                          calibrated)
    from dhkin.ik.numeric import METHOD as NUMERIC

    return SolverPlan(label, "numeric", NUMERIC, None, tol, None, False, found.findings,
                      calibrated)


LOCKED_VALUE = 0.3
"""The value [rad or m] a joint is locked at to find the method of the chain left (the
structure of that chain does not depend on it, except at special values)."""


def _redundant(robot: Robot, tol: float) -> dict[str, str]:
    """The closed forms of a redundant arm on request (:attr:`SolverPlan.redundant`): the
    arm angle of an S-R-S arm, each locked joint of a 7-joint arm, and ``q_near``."""
    from dhkin.errors import DHKinError, NoClosedFormError
    from dhkin.ik import redundant, srs
    from dhkin.ik.locked import fold

    out: dict[str, str] = {}
    if robot.n == 7:
        try:
            srs.detect(robot, tol)
        except NoClosedFormError as error:
            out["arm_angle"] = f"none: {error}"
        else:
            out["arm_angle"] = ("S-R-S arm (spherical shoulder, elbow, spherical wrist): every "
                                "solution, up to 8, at that arm angle")
        for k in range(1, robot.n + 1):
            try:
                chain = fold(robot, {k: np.array(LOCKED_VALUE)}).chain
            except DHKinError as error:  # the plan says why; robot.ik(fixed=) raises it
                out[f"fixed {k}"] = f"none: {error}"
                continue
            out[f"fixed {k}"] = _plan(chain, tol).method
        if redundant.applies(robot):
            swept = redundant.sweep_joint(robot)
            out["q_near"] = (f"the solution nearest to q_near over the whole self-motion "
                             f"(joint {swept} swept, each value in closed form)")
    else:
        out["fixed"] = (f"lock {robot.n - 6} joints (fixed={{k: value, ...}}) to leave a "
                        "6-joint chain, solved as any 6-joint robot")
    return out


def _calibrated(robot: Robot) -> Any:
    """``dhkin.ik.calibrated.nominal(robot)``: the nominal arm of a near-structured one."""
    from dhkin.ik.calibrated import nominal

    return nominal(robot)


def _describe(value: Any) -> str:
    """A one-line account of the near-structured path's answer."""
    for attribute in ("description", "method"):
        text = getattr(value, attribute, None)
        if isinstance(text, str) and text:
            return text
    if isinstance(value, Robot):
        return f"nominal structured arm {value.name or ''}".rstrip()
    return str(value)
