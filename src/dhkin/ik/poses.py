"""Target poses of the IK solvers: the rounding bound, checking and projecting, the defect.

Every solver behind :func:`dhkin.ik.solve` takes a target that is a rigid transform to
within ``pose_tol`` (:data:`dhkin.tolerances.POSE_TOL` by default) and projects a rounded
rotation onto the nearest one (:func:`dhkin.transforms.rigid_pose`); the result then
says how far the given pose was (``pose_defect``). These three helpers are shared by the
dispatcher and the solvers (closed form, locked joints, S-R-S, the self-motion family).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from dhkin._validate import as_pose_array
from dhkin.errors import DHKinError
from dhkin.ik.result import IKBatchResult, IKResult
from dhkin.tolerances import POSE_TOL
from dhkin.transforms import rigid_pose

__all__ = ["checked_pose_tol", "rigid", "with_defect"]

HINT = ("pass robot.ik a `pose_tol=` at least that large to accept it "
        "(it is then projected onto the nearest rotation)")
"""What the error for a pose beyond ``pose_tol`` tells the caller to do."""


def checked_pose_tol(pose_tol: float | None) -> float:
    """The bound on ``|RᵀR − I|`` of a target: ``pose_tol``, checked, or POSE_TOL.

    >>> checked_pose_tol(None) == POSE_TOL
    True
    """
    if pose_tol is None:
        return POSE_TOL
    if isinstance(pose_tol, bool) or not isinstance(pose_tol, (int, float, np.floating)) \
            or not 0.0 <= float(pose_tol) < 1.0:
        raise DHKinError(f"`pose_tol` must be a number in [0, 1), got {pose_tol!r}.")
    return float(pose_tol)


def rigid(T: Any, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """``T`` checked, its rounded rotations projected (:func:`dhkin.transforms.rigid_pose`),
    and the (...) defect of each pose (0 where it was rigid)."""
    return rigid_pose(as_pose_array(T), "T", tol, hint=HINT)


def with_defect(result: IKResult | IKBatchResult, defect: np.ndarray
                ) -> IKResult | IKBatchResult:
    """``result`` carrying ``pose_defect`` (unchanged where every pose was exact)."""
    if not np.any(defect):
        return result
    if isinstance(result, IKResult):
        return dataclasses.replace(result, pose_defect=float(defect))
    return dataclasses.replace(result, pose_defect=defect.reshape(len(result)))
