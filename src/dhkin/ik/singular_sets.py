r"""Configurations on the singular sets of a closed-form arm (seed §4.3–4.4), for testing.

A closed form has a few singular sets, where two of its branches meet or a joint
becomes free; :func:`move_onto` moves configurations onto one of them, found from
the joint lines of :func:`dhkin.ik.structure.chain_of` (so any DH table, either
convention, any offsets):

- ``"wrist"``: axes 4 and 6 line up (s5 = 0, Figure 4.12); on a UR-type arm, axis 6
  lines up with axes 2–4;
- ``"elbow"``: the elbow fully stretched or folded (the double root of (4.29));
- ``"shoulder"``: the wrist centre on axis 1 (Figure 4.4) or, with a shoulder
  offset, at the offset's distance from it, where the left and right arms meet.

Each set is the zero of a sinusoid in one joint angle, :math:`A\cos q + B\sin q + C`,
whose coefficients come from three evaluations of the chain, so a batch of
configurations moves in a few array operations. ``tests/ik`` and
``benchmarks/ik_singular.py`` use it to aim at the sets.

Examples
--------
>>> import dhkin
>>> robot = dhkin.models.puma560()
>>> q, joint = move_onto(robot, "wrist", np.full((1, 6), 0.3))
>>> joint, round(float(robot.manipulability(q[0])), 12)
(4, 0.0)
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dhkin.errors import DHKinError
from dhkin.ik.structure import Chain, Plan
from dhkin.ik.subproblems import rotate, rotation_to
from dhkin.robot import Robot

__all__ = ["SETS", "move_onto", "sets_of"]

FloatArray = npt.NDArray[np.float64]

SETS = ("wrist", "elbow", "shoulder")
"""The singular sets :func:`move_onto` knows."""


def _plan(robot: Robot) -> Plan:
    from dhkin.ik.closed_form import plan_of

    plan: Plan = plan_of(robot)
    if plan.reversed:
        raise DHKinError("singular sets are known for arms solved from the base (not reversed)")
    return plan


def sets_of(robot: Robot) -> tuple[str, ...]:
    """The singular sets of ``robot``'s closed form that :func:`move_onto` can reach."""
    plan = _plan(robot)
    names = []
    if plan.family in ("spherical-wrist", "three-parallel"):
        names.append("wrist")
    if _elbow_joints(plan) is not None:
        names.append("elbow")
    if plan.chain.kinds[:2] == "RR" and (plan.family == "three-parallel" or (
            plan.family == "spherical-wrist" and plan.position in ("elbow", "shoulder"))):
        names.append("shoulder")
    return tuple(names)


def _carry(chain: Chain, joints: list[int], q: FloatArray, x: FloatArray) -> FloatArray:
    """The point x (3,) moved by ``joints`` (0-based, base to tip) at values q (N, n)."""
    point = np.broadcast_to(np.asarray(x, dtype=float), (q.shape[0], 3))
    for j in reversed(joints):
        h, p = chain.axes[j], chain.points[j]
        point = p + rotate(h, q[:, j], point - p) if chain.kinds[j] == "R" \
            else point + q[:, j, None] * h
    return point


def _sinusoid(values: list[FloatArray]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, B, C) of A cos q + B sin q + C from its values at q = 0, π/2, π."""
    at_0, at_90, at_180 = values
    C = 0.5 * (at_0 + at_180)
    return at_0 - C, at_90 - C, C


def _samples(function: object, q: FloatArray, joint: int) -> list[FloatArray]:
    values = []
    for angle in (0.0, 0.5 * np.pi, np.pi):
        trial = q.copy()
        trial[:, joint] = angle
        values.append(function(trial))  # type: ignore[operator]
    return values


def _elbow_joints(plan: Plan) -> tuple[int, int, FloatArray] | None:
    """(joint before the elbow, elbow joint, point the elbow places) or None."""
    chain = plan.chain
    if plan.family == "planar":
        revolute = [i for i, kind in enumerate(chain.kinds) if kind == "R"]
        if len(revolute) < 2:
            return None
        later = revolute[2:]
        point = chain.points[later[0]] if later else plan.point
        return revolute[0], revolute[1], point
    if chain.kinds[2] != "R" or plan.position not in ("elbow", "shoulder"):
        return None
    if plan.position == "shoulder":
        assert plan.shoulder is not None
        return -1, 2, plan.point
    point = chain.points[3] if plan.family == "three-parallel" else plan.point
    return 1, 2, point


def move_onto(robot: Robot, which: str, q: npt.ArrayLike,
              rng: np.random.Generator | None = None) -> tuple[FloatArray, int]:
    """Configurations ``q`` (N, n) moved onto singular set ``which``; returns (q, joint).

    ``joint`` (0-based) is the joint that was set; adding ε to it moves the
    configurations a distance ε off the set. Where a set has two members (the
    stretched and the folded elbow, two roots of the shoulder's sinusoid, axis 6
    with or against axis 4) ``rng`` picks one per configuration (else the first).
    Configurations that cannot reach the shoulder set (the sinusoid has no root for
    their other joints) are dropped, so fewer rows may come back.
    """
    if which not in SETS:
        raise DHKinError(f"`which` must be one of {', '.join(SETS)}, got {which!r}")
    if which not in sets_of(robot):
        raise DHKinError(f"{robot.name or 'the robot'} has no {which!r} singular set here")
    plan = _plan(robot)
    chain = plan.chain
    q = np.array(q, dtype=float, ndmin=2)
    pick = (rng.integers(0, 2, len(q)) if rng is not None else np.zeros(len(q), dtype=int))
    if which == "wrist":
        h4, h5, h6 = chain.axes[3:6]
        partner = chain.axes[1] if plan.family == "three-parallel" else h4
        q[:, 4] = float(rotation_to(h5, h6, partner)) + np.pi * pick
        return q, 4
    if which == "elbow":
        found = _elbow_joints(plan)
        assert found is not None
        before, joint, point = found
        centre = plan.shoulder if before < 0 else chain.points[before]
        assert centre is not None  # a shoulder arm has its shoulder point

        def reach(trial: FloatArray) -> FloatArray:
            moved = _carry(chain, [joint], trial, point)
            return np.asarray(np.sum((moved - centre) ** 2, axis=-1))

        A, B, _ = _sinusoid(_samples(reach, q, joint))
        q[:, joint] = np.arctan2(B, A) + np.pi * pick  # the largest and the smallest reach
        return q, joint
    h1, h2 = chain.axes[:2]
    normal = np.cross(h1, h2)
    normal /= np.linalg.norm(normal)
    carried = [1, 2, 3] if plan.family == "three-parallel" else [1, 2]
    p1 = chain.points[0]

    def across(trial: FloatArray) -> FloatArray:
        return np.asarray((_carry(chain, carried, trial, plan.point) - p1) @ normal)

    q1 = q[:, 0].copy()
    q[:, 0] = 0.0  # the sinusoid in q2 is measured with axis 2 in its home direction
    A, B, C = _sinusoid(_samples(across, q, 1))
    r = np.hypot(A, B)
    reachable = np.abs(C) <= r
    sign = np.where(pick == 1, 1.0, -1.0)
    q[:, 1] = np.arctan2(B, A) + sign * np.arccos(np.clip(-C / np.maximum(r, 1e-300), -1, 1))
    q[:, 0] = q1
    return q[reachable], 1
