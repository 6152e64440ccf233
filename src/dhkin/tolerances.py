"""Named tolerances of dhkin, each with its unit, in one place.

Every tolerance that a user may meet in a message or set per call is defined
here once and imported where it is used, never restated.
"""

from __future__ import annotations

__all__ = ["POSE_TOL", "QUATERNION_TOL"]

# ---------------------------------------------------------------------- rounded poses (issue 14)

POSE_TOL = 1e-5
"""Largest entry of ``|RᵀR − I|`` [dimensionless] of a target rotation that
:meth:`dhkin.Robot.ik` accepts by default and projects onto the nearest rotation.

It covers poses printed with 6 decimals: rounding a rotation's entries to 6
decimals leaves ``|RᵀR − I|`` up to 1.6e-6 (measured over 200,000 random
rotations; 5 decimals leave up to 1.7e-5, which it does not cover). Set per call
with ``robot.ik(T, pose_tol=...)``, or ``dhkin ik --pose-tol``. A rotation within
``dhkin.transforms.DEFAULT_TOL`` (1e-9) of orthonormal is used as given.
"""

QUATERNION_TOL = 1e-5
"""Largest ``|‖q‖ − 1|`` [dimensionless] of a quaternion that
:func:`dhkin.transforms.rotation_from_quaternion` (and ``dhkin ik --quat``) normalises;
beyond it the quaternion is an error. Covers 6 printed decimals (at most 2e-6 off).
"""
