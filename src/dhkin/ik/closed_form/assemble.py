r"""From candidate branches to results: wrap, check, filter, merge, order (issue 3, item 5).

All steps work on the whole (N, m) block of candidates with masks and end in one
compaction, so a batch of poses costs array operations, not a Python loop:

1. revolute angles are wrapped into (-π, π] and shifted by ±2π into their limits
   where that lands inside;
2. each candidate's pose error :math:`|p - p^*| + \angle(R^T R^*)` is measured by
   forward kinematics, and candidates that miss the pose are dropped (an
   orientation that a 4-joint arm cannot reach, (4.56));
3. solutions outside the joint limits are dropped (``limits=True``) or flagged;
4. duplicates (branches that coincide at a singular pose) are merged;
5. the rest are ordered by distance to ``q_near`` (else by branch) and packed; with
   ``q_near``, each revolute angle is the turn (2π) of itself nearest to ``q_near``
   within the limits, so that "nearest" means the nearest configuration.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dhkin.ik.closed_form.candidates import Candidates, Note
from dhkin.ik.polish import polish, pose_distance
from dhkin.ik.result import LIMIT_TOL, ReasonTable, nearest_turns, wrap_into_limits
from dhkin.robot import Robot

__all__ = [
    "ACCEPT_TOL", "DUPLICATE_TOL", "NEAR_DUPLICATE_TOL", "Packed", "pack", "reasons_of_subset",
    "splice",
]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

ACCEPT_TOL = 1e-6
"""Pose error (m + rad) above which a candidate does not solve the pose."""

DUPLICATE_TOL = 1e-9
"""Joint-space distance below which two solutions of one pose are the same."""

NEAR_DUPLICATE_TOL = 1e-6
"""Largest joint gap [rad or m] below which two solutions mark the pose as singular.

Branches of a closed form meet only on a singular set, so two solutions this close
are a double root seen through rounding; the pose is flagged ``singular`` (with a
reason) even where no structural test of the family caught it.
"""

TWO_PI = 2.0 * np.pi


@dataclass
class Packed:
    """Solutions packed per pose: ``q`` (N, m_max, n) NaN-padded, with per-row data."""

    q: FloatArray
    valid: BoolArray
    codes: npt.NDArray[np.int64]
    error: FloatArray
    within_limits: BoolArray
    singular: BoolArray
    reason: Sequence[str]


def splice(q: FloatArray, codes: npt.NDArray[np.int64], error: FloatArray, inside: BoolArray,
           count: npt.NDArray[np.int64], singular: BoolArray, rows: npt.NDArray[np.intp],
           sub: Packed) -> int:
    """Write ``sub``, the NumPy answer for poses ``rows``, over a compiled kernel's arrays
    (poses it handed over: singular, unreachable, rounding-damaged); returns sub's width."""
    m = sub.q.shape[1]
    count[rows] = sub.valid.sum(axis=1)
    q[rows] = np.nan
    q[rows, :m] = sub.q
    codes[rows] = 0
    codes[rows, :m] = sub.codes
    error[rows] = np.nan
    error[rows, :m] = sub.error
    inside[rows] = False
    inside[rows, :m] = sub.within_limits
    singular[rows] = sub.singular
    return m


def reasons_of_subset(reasons: Sequence[str], rows: npt.NDArray[np.intp], N: int
                      ) -> ReasonTable:
    """The reasons of N poses, of which ``rows`` were solved as a subset with ``reasons``."""
    position = np.full(N, -1)
    position[rows] = np.arange(rows.size)
    due = position >= 0
    if isinstance(reasons, ReasonTable):
        due[rows] = reasons.due
    return ReasonTable(due, lambda k: reasons[int(position[k])])


POLISH_TOL = 1e-11
"""Pose error above which a candidate gets Newton steps (near-singular poses lose digits)."""

POLISH_MAX = 1e-3
"""Pose error above which a candidate is not a rounding-damaged solution and is left alone."""


def _angle_difference(robot: Robot, q: FloatArray) -> FloatArray:
    revolute = np.array([kind == "R" for kind in robot.kinds])
    return np.where(revolute, np.pi - np.abs(np.pi - np.mod(q, TWO_PI)), np.abs(q))


def pack(
    robot: Robot, found: Candidates, T: FloatArray, q_near: FloatArray | None, limits: bool,
    describe: str,
) -> Packed:
    """Filter, merge and order the candidates of N poses (see the module docstring)."""
    N, m, _ = found.q.shape
    valid = found.valid & np.all(np.isfinite(found.q), axis=-1)
    q = wrap_into_limits(robot, np.where(valid[..., None], found.q, 0.0))
    if q_near is not None:  # each revolute angle as the turn nearest q_near in the limits
        lower, upper = robot.qlim
        q = nearest_turns(q, q_near[:, None, :], [kind == "R" for kind in robot.kinds],
                          lower, upper, LIMIT_TOL)
    inside = robot.within_limits(q, tol=LIMIT_TOL)
    error = np.full((N, m), np.inf)
    rows = np.nonzero(valid)
    if rows[0].size:
        error[rows] = pose_distance(robot.fk(q[rows]), T[rows[0]])
        rough = np.nonzero(valid & (error > POLISH_TOL) & (error <= POLISH_MAX))
        if rough[0].size:
            q[rough], error[rough] = polish(robot, q[rough], T[rough[0]], error[rough])
            inside = robot.within_limits(q, tol=LIMIT_TOL)
    solves = valid & (error <= ACCEPT_TOL)
    keep = solves & inside if limits else solves
    # merge duplicates (branches meet only at singular poses): a candidate equal to an
    # earlier kept one is dropped; nearly equal ones mark the pose as singular
    meeting = np.zeros(N, dtype=bool)
    meeting_gap = np.full(N, np.inf)
    repeat = np.flatnonzero(keep.sum(axis=1) > 1)
    if repeat.size:
        qr = q[repeat]
        gaps = _angle_difference(robot, qr[:, :, None, :] - qr[:, None, :, :])
        difference = np.max(gaps, axis=-1)
        earlier = np.tril(np.ones((m, m), dtype=bool), k=-1)
        kept = keep[repeat]
        pairs = earlier & kept[:, None, :] & kept[:, :, None]
        same = (difference < DUPLICATE_TOL) & pairs
        keep[repeat] = kept & ~np.any(same, axis=-1)
        near = np.where(pairs & ~same, difference, np.inf).min(axis=(1, 2))
        meeting[repeat] = near < NEAR_DUPLICATE_TOL
        meeting_gap[repeat] = near
    if q_near is not None:
        key = np.sqrt(np.sum((q - q_near[:, None, :]) ** 2, axis=-1))
    else:
        key = np.broadcast_to(np.arange(m, dtype=float), (N, m))
    order = np.argsort(np.where(keep, key, np.inf), axis=1, kind="stable")
    count = keep.sum(axis=1)
    m_max = int(count.max()) if N else 0
    order = order[:, :m_max]
    packed_valid = np.take_along_axis(keep, order, axis=1)
    packed_q = np.take_along_axis(q, order[..., None], axis=1)
    packed_q[~packed_valid] = np.nan
    packed_error = np.where(packed_valid, np.take_along_axis(error, order, axis=1), np.nan)
    packed_inside = np.take_along_axis(inside, order, axis=1) & packed_valid
    codes = np.take_along_axis(found.branch_codes(), order, axis=1)
    singular = np.zeros(N, dtype=bool)
    for note in found.singular:
        singular |= note.mask
    unexplained = meeting & ~singular
    if unexplained.any():
        found.singular.append(Note(unexplained, lambda k: (
            f"two solutions coincide to {meeting_gap[k]:.2g} (rad or m): the pose is at a "
            "singularity where two branches meet")))
        singular |= unexplained
    singular &= count > 0
    reason = _reasons(robot, found, count, singular, valid, solves, inside, error, q, describe,
                      q_near is not None)
    return Packed(packed_q, packed_valid, codes, packed_error, packed_inside, singular, reason)


def _reasons(
    robot: Robot, found: Candidates, count: npt.NDArray[np.int64], singular: BoolArray,
    valid: BoolArray, solves: BoolArray, inside: BoolArray, error: FloatArray, q: FloatArray,
    describe: str, has_near: bool = True,
) -> ReasonTable:
    """One sentence per pose without solutions or on a singularity, written when read.

    The notes say a free joint is "set to its value in q_near"; without ``q_near`` it
    was set to 0, and the sentence says so.
    """
    none = count == 0

    def explain(k: int) -> str:
        if none[k]:
            return _why_none(robot, found, k, valid, solves, inside, error, q, describe)
        text = "; ".join(note.text(k) for note in found.singular if note.mask[k])
        return text if has_near else text.replace("its value in q_near", "0 (no q_near given)")

    return ReasonTable(none | singular, explain)


def what_it_sets(describe: str, kinds: str) -> str:
    """What a closed form of fewer than six joints controls of the tool pose, from its
    description (:attr:`dhkin.ik.structure.Plan.description`) and the joint kinds.

    >>> what_it_sets("SCARA (all axes parallel)", "RRPR")
    'x, y, z and the rotation about its (parallel) joint axes'
    >>> what_it_sets("spherical wrist alone (ZYZ angles)", "RRR")
    'the orientation only (its centre stays where it is)'
    """
    revolute, prismatic = kinds.count("R"), kinds.count("P")
    if "(positioning only)" in describe:
        return "the position of the tool (x, y, z) only, not its orientation"
    if describe.startswith("spherical wrist alone"):
        return "the orientation only (its centre stays where it is)"
    if "(all axes parallel)" in describe:
        along = " and the position along them" if prismatic else ""
        if describe.startswith("SCARA"):
            about = " and the rotation about its (parallel) joint axes" if revolute >= 3 else \
                " (not the orientation)"
            return f"x, y, z{about}"
        if revolute == 1:
            return f"the rotation about its joint axis{along}"
        if revolute == 2:
            return f"the position in the plane normal to its joint axes{along}"
        return f"the position in the plane normal to its joint axes, the rotation about them{along}"
    return f"at most {len(kinds)} of the pose's 6 coordinates"


def _why_none(
    robot: Robot, found: Candidates, k: int, valid: BoolArray, solves: BoolArray,
    inside: BoolArray, error: FloatArray, q: FloatArray, describe: str,
) -> str:
    if not valid[k].any():
        for note in found.failures:
            if note.mask[k]:
                return "unreachable: " + note.text(k)
        return "unreachable: no branch of the closed form has a real solution"
    if not solves[k].any():
        best = float(np.min(error[k][valid[k]]))
        miss = (f"the closest candidate misses it by {best:.3g} (position [m] + orientation "
                "[rad])")
        if robot.n < 6:  # issue 14: too few joints for a 6-D pose, not a limit or a bug
            joints = f"{robot.n} joint{'s' if robot.n != 1 else ''}"
            return (f"unreachable: the {robot.n}-joint arm ({describe}) cannot reach this "
                    f"pose: {joints} cannot set a 6-D pose (position and orientation) in "
                    f"general, and this arm sets {what_it_sets(describe, robot.kinds)}; {miss}")
        return (f"unreachable: the {robot.n}-joint arm ({describe}) cannot reach this pose; "
                f"{miss}")
    text = limits_reason(robot, q[k][solves[k]])
    assert text is not None  # only unique=True declines
    return text


def limits_reason(robot: Robot, candidates: FloatArray, unique: bool = False) -> str | None:
    """Why a pose whose solutions ``candidates`` (m, n) all lie outside the joint limits has
    none: the solution nearest the limits (least total violation, the first of them) and
    its worst joint. ``unique``: None where the solutions nearest the limits would not all
    name the same joint and value (the candidates' order would decide)."""
    lower, upper = robot.qlim
    # below lower or above upper, never both: the two clipped differences' sum, to the bit
    violation = np.maximum(np.maximum(lower - candidates, candidates - upper), 0.0)
    total = violation.sum(axis=1)
    worst = violation.argmax(axis=1).tolist()
    rows = candidates.tolist()
    nearest = (total == total.min()).tolist()
    names = {(joint, rows[k][joint]) for k, joint in enumerate(worst) if nearest[k]}
    if unique and len(names) != 1:
        return None
    best = nearest.index(True)
    joint, value = worst[best], rows[best][worst[best]]
    return (f"every one of the {len(rows)} solution(s) violates a joint limit; "
            "the closest has "
            f"q{joint + 1} = {value:.6g} outside [{float(lower[joint]):.6g}, "
            f"{float(upper[joint]):.6g}]")
