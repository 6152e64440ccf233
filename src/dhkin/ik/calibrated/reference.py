r"""The calibrated solver's NumPy reference: carry, certify, tidy (:mod:`dhkin.ik.calibrated`).

Steps 2–4 of :mod:`dhkin.ik.calibrated` in NumPy, batched over the poses: the nominal
arm's candidates (:func:`nominal_candidates`), Newton on the true arm and the
certificate (:func:`carry`, with :func:`well_conditioned` and :func:`converged_together`),
and the wrapping into the limits and ordering of the solutions (:func:`tidy`). The
tolerances of the certificate and the bits of :data:`WHY` are defined here;
:mod:`dhkin.ik.calibrated.compiled` (numba) has the same functions with the same
signatures and imports them from here. :mod:`dhkin.ik.calibrated` picks between the two.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dhkin.ik import general6r
from dhkin.ik.polish import compiled_running, newton_polish, pose_distance
from dhkin.ik.result import joint_distance, nearest_turns

if TYPE_CHECKING:
    from dhkin.ik.calibrated import _Setup
    from dhkin.robot import Robot

__all__ = ["MARGIN_FACTOR", "MARGIN_RADIUS", "SEPARATION", "SINGULAR_FACTOR", "STEP_LIMIT",
           "WHY", "carry", "converged_together", "local_margin", "nominal_candidates", "tidy",
           "well_conditioned"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

MARGIN_FACTOR = 10.0
"""A missing nominal branch closer to the pose than this × its local margin
(:func:`local_margin`: δ(q_c) + :data:`MARGIN_RADIUS` × ε, position [m] + angle [rad];
derived in the module docstring of :mod:`dhkin.ik.calibrated`) sends the pose to the
general 6R. Chosen from measurement: where the general 6R found a pair that the nominal
arm misses, the miss was up to 5.7 local margins (UR5, UR10, PUMA 560, KR 16, IRB 140
perturbed by σ 0.5 mm / 1 mrad and 1 mm / 5 mrad, 2,000 poses each); against the
global ε it had been up to 5.6 ε."""
STEP_LIMIT = 0.1
"""Largest move [rad or m, any joint] of a solution from its nominal start; a larger one
means an ill-conditioned (near-singular) solution, and the pose goes to the general 6R."""
SINGULAR_FACTOR = 1.5
"""A solution x whose Jacobian's smallest singular value is below this × the perturbation
at x is near-singular within it (a stretched elbow and a shoulder boundary at once, s5
near 0): there the true arm can have more solutions than the nominal one without a
nominal branch missing nearby, and the pose goes to the general 6R. The perturbation at x
is the global ε, and where σ_min falls below SINGULAR_FACTOR × ε, the local margin
:func:`local_margin` δ(x) + :data:`MARGIN_RADIUS` × ε instead: what separates the two arms
near x is their pose difference there, δ(x), plus its change over the neighbourhood in
which the extra solutions would lie (a Newton step, at most :data:`STEP_LIMIT` =
:data:`MARGIN_RADIUS`, over which δ changes by at most 0.47 ε per radian, measured: the
module docstring of :mod:`dhkin.ik.calibrated`), the argument of the missing branches'
margin. Chosen from measurement: those poses had ratios up to 0.74 against ε (the
calibrations of :data:`MARGIN_FACTOR`; only the PUMA 560 and the IRB 140 had any); the
local margin is a third to two thirds of ε at the solutions, so 20–45 % fewer poses go to
the general 6R for this check, with the same solution sets on 10,000 poses of each arm
(``benchmarks/ik_calibrated.py``)."""
MARGIN_RADIUS = 0.1
"""The allowance [rad or m] for the move from a missing branch's closest approach q_c to
a solution of the true arm near it: the local margin of that branch is
δ(q_c) + MARGIN_RADIUS × ε (module docstring of :mod:`dhkin.ik.calibrated`)."""
DESCENT_STEPS = 3
"""Damped Newton steps down the nominal arm's residual from a missing branch's clamped
candidate before its miss is measured: the clamp is not the branch's closest approach
everywhere (at the UR's wrist clamp, s5 = 0, it missed a pose by ~100 local margins where
three steps reach below one), and the miss is the smaller of the two (module docstring of
:mod:`dhkin.ik.calibrated`)."""
DESCENT_DAMPING = 1e-4
"""The damping of :data:`DESCENT_STEPS` (× trace(J Jᵀ), as
:func:`~dhkin.ik.polish.newton_polish`): enough for steps towards a pose the nominal arm
cannot reach (its Jacobian near singular there) to stay short."""
SEPARATION = 1e-6
"""Solutions of one pose closer than this in every joint converged to the same one."""

WHY = ("nominal pose singular", "Newton did not converge", "Newton moved too far",
       "near-singular solution", "two solutions converged together",
       "a missing nominal branch comes near")
"""Why a pose is handed to the general 6R: bit k of :func:`carry`'s ``why`` is ``WHY[k]``
(the certificate's checks in the module docstring's order)."""
DELICATE, UNCONVERGED, FAR, ILL, TOGETHER, NEAR_MISS = (1 << k for k in range(len(WHY)))


def nominal_candidates(setup: _Setup, T: FloatArray, near: FloatArray | None) -> tuple[
        FloatArray, BoolArray, npt.NDArray[np.int64], BoolArray]:
    """Every branch of the nominal arm's closed form at each pose, also those that do not
    exist (clamped): candidates (N, m, 6), valid (N, m), codes (N, m), delicate (N,)."""
    from dhkin.ik.closed_form.reference import candidates

    N = T.shape[0]
    found = candidates(setup.plan, T, near if near is not None else np.zeros((N, 6)))
    delicate = np.zeros(N, dtype=bool)
    for note in found.singular:
        delicate |= note.mask
    return found.q, found.valid.copy(), found.branch_codes(), delicate


def carry(robot: Robot, setup: _Setup, T: FloatArray, cand: FloatArray, valid: BoolArray,
          delicate: BoolArray) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64],
                                        FloatArray]:
    """Newton from the nominal solutions on the true arm: x (N, m, 6), pose error (N, m),
    why (N,) and missed (N,); ``valid`` loses the rows that are not finite (in place).

    ``why`` is the bit mask of the failed checks (:data:`WHY`), 0 for a certified pose;
    ``missed`` is how far the closest missing branch of the nominal arm misses the pose
    (inf where none is missing). The polish is :func:`dhkin.ik.polish.newton_polish`
    (the general 6R's tolerances).
    """
    N = cand.shape[0]
    finite = np.all(np.isfinite(cand), axis=-1)
    valid &= finite
    pose_index, slot = np.nonzero(valid)
    start = cand[pose_index, slot]
    target = T[pose_index]
    size = setup.size
    moved, error, jacobians = newton_polish(
        robot, target, start, steps=general6r.NEWTON_STEPS,
        converged=general6r.CONVERGED_TOL * size, stall_steps=general6r.STALL_STEPS,
        stall_ratio=general6r.STALL_RATIO, damping=general6r.NEWTON_DAMPING)
    step = np.max(np.abs(moved - start), axis=-1)
    converged = error < general6r.ACCEPT_TOL * size
    near = converged & (step <= STEP_LIMIT)
    # near-singular solutions: the true arm may have more there
    well = near.copy()
    well[near] = well_conditioned(jacobians[near], SINGULAR_FACTOR * setup.margin)
    # those below the global bound: against their own, SINGULAR_FACTOR × local_margin
    retry = near & ~well
    if np.any(retry):
        well[retry] = well_conditioned(jacobians[retry], SINGULAR_FACTOR * local_margin(
            robot, setup, moved[retry]))

    def some(rows: BoolArray) -> npt.NDArray[np.int64]:
        return (np.bincount(pose_index[rows], minlength=N) > 0).astype(np.int64)

    why = (delicate.astype(np.int64) * DELICATE + some(~converged) * UNCONVERGED
           + some(converged & ~near) * FAR + some(near & ~well) * ILL)
    x = np.full_like(cand, np.nan)
    x[pose_index, slot] = moved
    errors = np.full(valid.shape, np.inf)
    errors[pose_index, slot] = error
    # two rows of one pose that converged to one solution
    why += converged_together(x, valid, setup.revolute).astype(np.int64) * TOGETHER
    # the branches that do not exist at the nominal arm: how closely they miss the pose
    # each against its own margin: δ(q_c) + MARGIN_RADIUS ε (module docstring)
    missed = np.full(N, np.inf)
    absent = ~valid & finite
    if np.any(absent):
        pose_absent, slot_absent = np.nonzero(absent)
        gaps = cand[pose_absent, slot_absent]
        clamp = closest_approach(setup.nominal.robot, T[pose_absent], gaps)
        descended, down = descend(setup.nominal.robot, T[pose_absent], gaps)
        lower = down < clamp  # (inf where the descent ran off)
        best = np.where(lower, down, clamp)
        miss = np.full(absent.shape, np.inf)
        miss[pose_absent, slot_absent] = best
        missed = miss.min(axis=1)
        local = local_margin(robot, setup, np.where(lower[:, None], descended, gaps))
        near = best <= MARGIN_FACTOR * local
        why += (np.bincount(pose_absent[near], minlength=N) > 0).astype(np.int64) * NEAR_MISS
    return x, errors, why, missed


def local_margin(robot: Robot, setup: _Setup, q: FloatArray) -> FloatArray:
    r"""The margin [m + rad] of a missing branch whose closest approach is at ``q`` (K, 6):
    :math:`\delta(q) + r\,\varepsilon`, δ(q) the pose difference of the true and the
    nominal arm at q (:func:`~dhkin.ik.polish.pose_distance`), r :data:`MARGIN_RADIUS`,
    ε the robot's perturbation (the module docstring of :mod:`dhkin.ik.calibrated`)."""
    return np.asarray(pose_distance(robot.fk(q), setup.nominal.robot.fk(q))
                      + MARGIN_RADIUS * setup.margin)


def closest_approach(arm: Robot, T: FloatArray, q: FloatArray) -> FloatArray:
    """Pose error [m + rad] of ``arm`` at each row of ``q`` (K, 6) against ``T`` (K, 4, 4):
    the compiled evaluation of :func:`~dhkin.ik.polish.newton_polish` (no step) where it
    runs, else :func:`~dhkin.ik.polish.pose_distance` of the forward kinematics."""
    if compiled_running():
        return newton_polish(arm, T, q, steps=0, converged=0.0, stall_steps=0,
                             stall_ratio=1.0, damping=general6r.NEWTON_DAMPING)[1]
    return pose_distance(arm.fk(q), T)


def descend(arm: Robot, T: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """:data:`DESCENT_STEPS` damped Newton steps of ``arm`` from each row of ``q`` (K, 6)
    towards ``T`` (K, 4, 4): the rows reached and their pose errors [m + rad]
    (:func:`~dhkin.ik.polish.newton_polish`, compiled where it runs)."""
    moved, error, _ = newton_polish(arm, T, q, steps=DESCENT_STEPS, converged=0.0,
                                    stall_steps=DESCENT_STEPS, stall_ratio=1.0,
                                    damping=DESCENT_DAMPING)
    return moved, error


def well_conditioned(J: FloatArray, bound: float | FloatArray) -> BoolArray:
    """Whether the smallest singular value of each J (K, 6, 6) is at least ``bound``
    (one for all, or (K,): one each; its SVD; the compiled twin factors JᵀJ − b²I instead)."""
    if J.shape[0] == 0:
        return np.ones(0, dtype=bool)
    return np.linalg.svd(J, compute_uv=False)[:, -1] >= bound


def converged_together(x: FloatArray, valid: BoolArray, revolute: BoolArray) -> BoolArray:
    """Poses (N,) with two valid rows of ``x`` (N, m, 6) within :data:`SEPARATION` in every
    joint (revolute joints modulo 2π): two nominal solutions carried onto one."""
    m = x.shape[1]
    gap = x[:, :, None, :] - x[:, None, :, :]
    gap = np.where(revolute, np.abs(gap - 2.0 * np.pi * np.round(gap / (2.0 * np.pi))),
                   np.abs(gap))
    same = np.all(gap < SEPARATION, axis=-1) & valid[:, :, None] & valid[:, None, :]
    same &= ~np.eye(m, dtype=bool)
    return np.asarray(np.any(same, axis=(1, 2)))


def tidy(robot: Robot, setup: _Setup, x: FloatArray, error: FloatArray, valid: BoolArray,
         codes: npt.NDArray[np.int64], near: FloatArray | None, limits: bool) -> tuple[
        FloatArray, FloatArray, BoolArray, BoolArray, npt.NDArray[np.int64]]:
    """Wrap into the limits (to the turn nearest ``near`` where given), drop (``limits``)
    and order (by ``near``, else by branch):
    q (N, w, 6), error (N, w), within limits (N, w), valid (N, w), codes (N, w)."""
    m = x.shape[1]
    q = general6r._wrap(robot, np.where(valid[..., None], x, 0.0))
    low, high = robot.qlim
    if near is not None:  # the turn of each revolute angle nearest q_near, as the closed forms
        q = nearest_turns(q, near[:, None, :], [kind == "R" for kind in robot.kinds], low, high)
    within = valid & np.all((q >= low) & (q <= high), axis=-1)
    keep = within if limits else valid
    if near is not None:
        key = np.where(keep, joint_distance(q, near[:, None, :]), np.inf)
    else:
        key = np.where(keep, np.arange(m, dtype=float), np.inf)
    width = int(keep.sum(axis=1).max(initial=0))
    order = np.argsort(key, axis=1, kind="stable")[:, :width]
    rows = np.arange(order.shape[0])[:, None]
    keep = keep[rows, order]
    q = q[rows, order]
    q[~keep] = np.nan
    error = np.where(keep, error[rows, order], np.nan)
    return q, error, within[rows, order] & keep, keep, codes[rows, order]
