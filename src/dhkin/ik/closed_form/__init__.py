"""The closed-form solver: every solution of a structured arm by kinematic decoupling.

Its NumPy reference is :mod:`~dhkin.ik.closed_form.reference` (the candidates of each
family, from the seed's formulas in :mod:`dhkin.ik.position`, :mod:`dhkin.ik.parallel` and
:mod:`dhkin.ik.decoupling`) with :mod:`~dhkin.ik.closed_form.assemble` (checking, merging,
ordering); its compiled twin is :mod:`~dhkin.ik.closed_form.compiled`.
"""

from __future__ import annotations

from typing import Any

from dhkin.robot import Robot


def plan_of(robot: Robot, tol: float | None = None) -> Any:
    """The closed-form plan of ``robot`` (cached), or :class:`~dhkin.NoClosedFormError`."""
    from dhkin.ik import _prepared, _structure_tol

    return _prepared(robot, _structure_tol(tol))[0]
