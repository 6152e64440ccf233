r"""The self-motion of a redundant arm: every solution branch as a curve q(ψ) (issue 18).

For one pose an S-R-S arm (:mod:`dhkin.ik.srs`) has a one-parameter family of
solutions: each of its 8 branches (elbow × shoulder flip × wrist flip) is a closed
curve q(ψ) as the arm angle ψ goes once round. :func:`ik_family` samples every
branch on a grid of ψ that includes the exact ends of the feasible intervals
(:func:`dhkin.ik.srs.arm_angle_intervals`), in one vectorized call of the closed
form, and marks where each branch is within the joint limits.
:func:`dhkin.plotting.plot_ik_family` draws the curves.

Only S-R-S arms are traced; another 7-joint arm raises
:class:`~dhkin.NoClosedFormError` (lock a joint with ``robot.ik(T, fixed=...)``).

Examples
--------
>>> import dhkin
>>> iiwa = dhkin.models.iiwa14()
>>> family = iiwa.ik_family(iiwa.fk([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1]), samples=91)
>>> family.q.shape[0], family.q.shape[2], len(family.branches)
(8, 7, 8)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dhkin.errors import DHKinError
from dhkin.ik.polish import pose_distance
from dhkin.ik.result import LIMIT_TOL, wrap_into_limits
from dhkin.ik.srs import (
    ArmAngleIntervals,
    arm_angle_intervals,
    branch_angles,
    detect,
    pose_geometry,
)
from dhkin.robot import Robot
from dhkin.tolerances import GEOMETRY_TOL

__all__ = ["DEFAULT_SAMPLES", "IKFamily", "ik_family"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DEFAULT_SAMPLES = 361
"""Arm angles of the regular grid over [-π, π] (one per degree)."""


@dataclass(frozen=True)
class IKFamily:
    """Every branch of one pose of a redundant arm as a curve over the arm angle.

    Attributes
    ----------
    psi : (K,) ndarray
        The arm angles, sorted, in [-π, π] [rad]: a regular grid and the ends of the
        feasible intervals.
    q : (B, K, n) ndarray
        Branch b at ``psi[k]``: revolute angles wrapped into the joint limits where
        possible, else into (-π, π]; NaN where the pose is out of reach.
    branches : tuple of tuple of str
        The label of each branch (B = 8 for an S-R-S arm).
    within_limits : (B, K) ndarray of bool
        The stretches inside the joint limits.
    error : (B, K) ndarray
        Pose error of each point [m + rad].
    intervals : ArmAngleIntervals
        The exact feasible intervals of ψ of each branch.
    parameter : str
        The name of the redundancy parameter (``"arm angle ψ"``).
    reason : str
        Why there is no curve (the pose is out of reach), else "".
    """

    psi: FloatArray
    q: FloatArray
    branches: tuple[tuple[str, ...], ...]
    within_limits: BoolArray
    error: FloatArray
    intervals: ArmAngleIntervals
    parameter: str = "arm angle ψ"
    reason: str = ""

    def at(self, branch: int, psi: float) -> FloatArray:
        """q (n,) of ``branch`` at the sample of ``psi`` nearest to the given arm angle."""
        return np.asarray(self.q[branch, int(np.argmin(np.abs(self.psi - psi)))])


def ik_family(robot: Robot, T: npt.ArrayLike, *, samples: int = DEFAULT_SAMPLES,
              angles: npt.ArrayLike = (), tol: float = GEOMETRY_TOL) -> IKFamily:
    """Every solution branch of the pose ``T`` as ψ sweeps (-π, π] (the self-motion).

    Parameters
    ----------
    robot : Robot
        A 7-joint S-R-S arm (:func:`dhkin.ik.srs.detect`).
    T : (4, 4) array_like
        One target pose in the world.
    samples : int
        Points of the regular grid of ψ (at least 2); the interval ends are added.
    angles : (k,) array_like
        Further arm angles to include (for example the one of a chosen solution,
        :func:`dhkin.ik.srs.arm_angle`) [rad], wrapped into (-π, π].

    Returns
    -------
    IKFamily

    Raises
    ------
    NoClosedFormError
        ``robot`` is not an S-R-S arm.
    InvalidPoseError
        ``T`` is not one rigid transform.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise DHKinError(f"`samples` must be an integer >= 2, got {samples!r}.")
    extra = np.asarray(angles, dtype=float).ravel()
    if not np.all(np.isfinite(extra)):
        raise DHKinError(f"`angles` must be finite arm angles [rad], got {angles!r}.")
    extra = np.pi - np.mod(np.pi - extra, 2.0 * np.pi)
    srs = detect(robot, tol)
    intervals = arm_angle_intervals(robot, T, tol=tol)
    from dhkin.ik.poses import checked_pose_tol, rigid

    pose, _ = rigid(T, checked_pose_tol(None))
    ends = np.concatenate([span.ravel() for span in intervals.intervals] + [np.zeros(0)])
    psi = np.unique(np.concatenate([np.linspace(-np.pi, np.pi, int(samples)), ends, extra]))
    K = psi.size
    G = np.broadcast_to(pose @ srs.M_inverse, (K, 4, 4))
    geometry = pose_geometry(srs, G)
    raw, _, _ = branch_angles(srs, G, geometry, psi, np.zeros((K, robot.n)))
    q = wrap_into_limits(robot, raw)                                     # (K, 8, n)
    reachable = geometry.valid[:, None]
    finite = np.where(reachable[..., None], q, 0.0)
    error = np.where(reachable, pose_distance(robot.fk(finite), pose), np.nan)
    inside = reachable & robot.within_limits(finite, tol=LIMIT_TOL)
    q = np.where(reachable[..., None], q, np.nan)
    return IKFamily(psi, np.ascontiguousarray(np.swapaxes(q, 0, 1)), intervals.branches,
                    np.ascontiguousarray(inside.T), np.ascontiguousarray(error.T), intervals,
                    reason=intervals.reason)
