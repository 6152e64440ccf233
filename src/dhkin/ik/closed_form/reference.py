r"""The closed-form solver: every branch of N poses for a detected structure.

:func:`candidates` removes base and tool (:math:`G = T M^{-1}`, §4.2), runs the
family of the robot's :class:`~dhkin.ik.structure.Plan` and returns every branch
with its masks. A spherical wrist at joints 1–3 is solved on the reversed chain
(:meth:`~dhkin.ik.structure.Chain.reversed`) and mapped back.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from dhkin.ik import position
from dhkin.ik.closed_form.candidates import Candidates, Label, Note
from dhkin.ik.decoupling import (
    FREE_TOL,
    offset_centre,
    wrist_angles,
    wrist_centre,
    wrist_frame,
    wrist_tilt,
)
from dhkin.ik.parallel import planar, three_parallel
from dhkin.ik.position import NEAR_SINGULAR
from dhkin.ik.structure import Plan
from dhkin.ik.subproblems import constant, namespace, owned
from dhkin.transforms import inverse

__all__ = ["candidates", "spherical_wrist"]

FloatArray = npt.NDArray[np.float64]


def spherical_wrist(plan: Plan, G: FloatArray, q_ref: FloatArray) -> Candidates:
    r"""Kinematic decoupling (§4.2): wrist centre (4.10), inverse position, then ZYZ (4.13).

    Every positioning branch (up to 4) times both wrist solutions: up to 8. A wrist
    whose centre is split along axis 5 (``plan.wrist_offset``) solves each of them once
    more from the centre its θ6 gives (:func:`_resolved`).
    """
    chain = plan.chain
    N = G.shape[0]
    xp = namespace(G)
    pw = wrist_centre(G, plan.point)
    arm = position.solve(plan, pw, q_ref)
    m = arm.q.shape[1]
    R_wrist = xp.matrix_transpose(arm.R) @ G[:, None, :3, :3]  # (N, m, 3, 3), (4.13)
    F, beta = wrist_frame(*chain.axes[3:])
    tilt = wrist_tilt(*chain.axes[3:])
    angles, _, sin5 = wrist_angles(R_wrist, F, beta, xp.broadcast_to(q_ref[:, None, 3], (N, m)),
                                   tilt)
    q = xp.concat([xp.broadcast_to(arm.q[:, :, None, :], (N, m, 2, 3)), angles], axis=-1)
    valid = xp.broadcast_to(arm.valid[:, :, None], (N, m, 2))
    if plan.wrist_offset is not None:
        q, valid = _resolved(plan, G, q_ref, q, valid, F, beta, tilt)
    q = xp.reshape(q, (N, 2 * m, 6))
    valid = xp.reshape(valid, (N, 2 * m))
    labels = [Label(xp.reshape(xp.broadcast_to(label.mask[:, :, None], (N, m, 2)), (N, 2 * m)),
                    label.when_true, label.when_false) for label in arm.labels]
    flip = constant(xp, [0.0, 1.0], G) > 0.5
    labels.append(Label(xp.reshape(xp.broadcast_to(flip, (N, m, 2)), (N, 2 * m)),
                        "flip", "no-flip"))
    near = xp.any((sin5 < NEAR_SINGULAR) & arm.valid, axis=1)
    singular = [*arm.singular, Note(near, lambda k: _wrist_text(float(np.min(sin5[k])), "5"))]
    return Candidates(q, owned(xp, valid), labels, singular, arm.failures)


def _resolved(plan: Plan, G: FloatArray, q_ref: FloatArray, q: FloatArray, valid: FloatArray,
               F: FloatArray, beta: float, tilt: tuple[float, float]
               ) -> tuple[FloatArray, FloatArray]:
    r"""Each solution ``q`` (N, m, 2, 6) of a wrist split along axis 5, solved again on its
    own branch with joints 1–3 placing :math:`o_4` where its θ6 puts it
    (:func:`dhkin.ik.decoupling.offset_centre`); the new ``q`` and ``valid`` (N, m, 2)."""
    chain = plan.chain
    xp = namespace(G)
    N, m = q.shape[:2]
    d, o4, o5 = plan.wrist_offset  # type: ignore[misc]
    pw = offset_centre(G, o5, d, chain.axes[4], chain.axes[5], q[..., 5])  # (N, m, 2, 3)
    rows = N * m * 2
    repeated = xp.reshape(xp.broadcast_to(q_ref[:, None, None, :], (N, m, 2, q_ref.shape[-1])),
                          (rows, q_ref.shape[-1]))
    arm = position.solve(replace(plan, point=o4), xp.reshape(pw, (rows, 3)), repeated)
    # row (k, b, w) keeps branch b of its own solve
    own = xp.reshape(xp.broadcast_to(
        (xp.arange(m)[:, None] == xp.arange(m)[None, :])[None, :, None, :], (N, m, 2, m)),
        (rows, m))
    arm_q = xp.sum(xp.where(own[..., None], arm.q, 0.0), axis=1)  # (rows, 3)
    arm_R = xp.sum(xp.where(own[..., None, None], arm.R, 0.0), axis=1)  # (rows, 3, 3)
    arm_valid = xp.any(own & arm.valid, axis=1)
    G_rows = xp.reshape(xp.broadcast_to(G[:, None, None, :3, :3], (N, m, 2, 3, 3)), (rows, 3, 3))
    R_wrist = xp.matrix_transpose(arm_R) @ G_rows
    angles, _, _ = wrist_angles(R_wrist, F, beta, repeated[:, 3], tilt)  # (rows, 2, 3)
    flip = xp.reshape(xp.broadcast_to(constant(xp, [0.0, 1.0], G)[None, None, :] > 0.5,
                                      (N, m, 2)), (rows,))
    wrist = xp.where(flip[:, None], angles[:, 1], angles[:, 0])
    q = xp.reshape(xp.concat([arm_q, wrist], axis=-1), (N, m, 2, 6))
    return q, valid & xp.reshape(arm_valid, (N, m, 2))


def positioning_arm(plan: Plan, G: FloatArray, q_ref: FloatArray) -> Candidates:
    """A 3-joint arm: the tool origin placed by §4.3; the orientation is checked by the caller."""
    arm = position.solve(plan, wrist_centre(G, plan.point), q_ref)
    return Candidates(arm.q, arm.valid, arm.labels, arm.singular, arm.failures)


def wrist_only(plan: Plan, G: FloatArray, q_ref: FloatArray) -> Candidates:
    """A spherical wrist alone (Example 3.3): ZYZ angles of the target rotation, two solutions."""
    N = G.shape[0]
    xp = namespace(G)
    F, beta = wrist_frame(*plan.chain.axes)
    angles, _, sin5 = wrist_angles(G[:, :3, :3], F, beta, q_ref[:, 0],
                                   wrist_tilt(*plan.chain.axes))
    flip = Label(xp.broadcast_to(constant(xp, [0.0, 1.0], G) > 0.5, (N, 2)), "flip", "no-flip")
    singular = [Note(sin5 < NEAR_SINGULAR, lambda k: _wrist_text(float(sin5[k]), "2"))]
    return Candidates(angles, xp.ones_like(angles[..., 0]) > 0.5 if xp is not np
                      else np.ones((N, 2), dtype=bool), [flip], singular, [])


def _wrist_text(sine: float, middle: str) -> str:
    """Why a wrist with middle joint ``middle`` and |sin| ``sine`` is singular."""
    first, last = ("4", "6") if middle == "5" else ("1", "3")
    text = (f"the wrist is singular (s{middle} = {sine:.2g}): axes {first} and {last} line up, "
            f"only θ{first} + θ{last} (or θ{first} − θ{last}) is determined")
    if sine < FREE_TOL:
        return text + f"; θ{first} set to its value in q_near"
    return text


_FAMILIES = {"spherical-wrist": spherical_wrist, "three-parallel": three_parallel, "planar": planar,
             "arm": positioning_arm, "wrist": wrist_only}


def candidates(plan: Plan, T: FloatArray, q_ref: FloatArray) -> Candidates:
    """Every branch for targets ``T`` (N, 4, 4) (world); ``q_ref`` (N, n) sets free joints."""
    solver = _FAMILIES[plan.family]
    xp = namespace(T)
    M_inverse = constant(xp, inverse(plan.chain.M), T)
    if not plan.reversed:
        G = T @ M_inverse
        return solver(plan, G, q_ref)
    # reversed chain: T^-1 = E'_n(-q_n) ... E'_1(-q_1) M^-1, with plan.chain.M = M^-1
    G = inverse(T) @ M_inverse
    found = solver(plan, G, -xp.flip(q_ref, axis=-1))
    found.q = -xp.flip(found.q, axis=-1)
    return found
