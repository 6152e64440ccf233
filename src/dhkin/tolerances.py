r"""Every geometric tolerance of dhkin, in one place, with its unit and what it governs.

One story runs through them: a robot description prints its angles and lengths to
a handful of digits (π/2 as ``1.570796325`` in rtb-data's PUMA 560, 1.8e-9 off;
``1.5708`` in the xArm's URDF, 3.7e-6 off), so the *structure* of an arm (which axes
are parallel, perpendicular or meet) is decided to :data:`GEOMETRY_TOL`, not to the
last bit. The same number serves

- the URDF import and the DH frame assignment (:func:`dhkin.from_urdf`,
  :func:`dhkin.frames.assign`: consecutive axes within it are snapped to exactly
  parallel or intersecting), and
- the structure detection of the inverse kinematics (:func:`dhkin.ik.plan`,
  :mod:`dhkin.ik.structure`: which closed form applies),

so that what ``from_urdf`` accepts as parallel, the structure check accepts too.
A structure accepted within the tolerance but not exactly (a deviation above
:data:`EXACT_TOL`) is solved in closed form on the arm as it is. Where the closed form
takes the deviation exactly (a spherical wrist's twists off 90°, its centre split along
axis 5: :attr:`dhkin.ik.structure.Check.exact`) that is all; otherwise every solution
that misses the pose by more than :data:`SOLUTION_TOL` is refined by Newton steps on
the exact forward kinematics until it reproduces the pose to that; a pose where that
fails is handed to the solver of
the general 6R, so the tolerance never costs a solution or its precision.

The tolerance is set per call: ``robot.ik(T, structure_tol=...)``,
``dhkin.ik.plan(robot, tol=...)``, ``dhkin.from_urdf(path, tol=...)``. The structure
found is cached per robot and per tolerance, so a loop of ``robot.ik`` calls with
the same ``structure_tol`` decides it once.

A target pose is rigid when its rotation is orthonormal to :data:`RIGID_TOL`; one
orthonormal only to :data:`POSE_TOL` (a pose printed with 6 decimals) is projected
onto the nearest rotation before it is solved, and the result says by how much.

Units
-----
Angles between axes are measured by the sine of the angle between their
directions (parallel) or the cosine (perpendicular), which equal the angle's
deviation [rad] to first order. Distances between axes are in metres, and the
structure tests scale them by the size of the arm (its largest coordinate at the
zero configuration, at least 1 m), so that an arm described in millimetres is
held to the same relative precision.

Examples
--------
>>> from dhkin import tolerances
>>> tolerances.GEOMETRY_TOL, tolerances.RIGID_TOL, tolerances.POSE_TOL
(1e-06, 1e-09, 1e-05)
"""

from __future__ import annotations

__all__ = [
    "DH_TOL", "EXACT_TOL", "GEOMETRY_TOL", "JACOBIAN_SINGULAR_TOL", "POSE_TOL", "QUATERNION_TOL",
    "RIGID_TOL", "SOLUTION_TOL",
]

GEOMETRY_TOL = 1e-6
"""Structure tolerance [rad, or m per metre of the arm's size]: axes whose directions
differ by a sine below it are parallel, axes whose twist differs from 90° by a cosine
below it are perpendicular, and axes that pass closer than it (times the arm's size,
at least 1 m) meet. Governs :func:`dhkin.from_urdf` and :func:`dhkin.frames.assign`
(there in metres, unscaled) and the closed-form detection of :mod:`dhkin.ik.structure`
and :func:`dhkin.ik.plan`. It is also the margin of the non-degeneracy tests (axes 1
and 2 of an elbow arm must be further from parallel than it)."""

EXACT_TOL = 1e-12
"""Structure deviation [rad, or m per metre of size] up to which a structure counts as
exact (rounding of a table typed with π/2 as ``np.pi / 2``): the closed-form solutions
are used as computed. Above it, and up to :data:`GEOMETRY_TOL`, each solution that
misses the pose by more than :data:`SOLUTION_TOL` is refined by Newton steps on the
exact forward kinematics, unless the closed form takes the deviation as it is (a
spherical wrist's twists and a split of its centre along axis 5)."""

SOLUTION_TOL = 1e-10
"""Pose error [m + rad, per metre of the arm's size] that every refined closed-form
solution of an inexact structure must reach; a pose where one does not is solved by
the general 6R instead (:mod:`dhkin.ik.general6r`)."""

JACOBIAN_SINGULAR_TOL = 1e-6
"""Smallest singular value of the geometric Jacobian, relative to its largest, below
which a solution of the general 6R is reported ``singular`` [dimensionless]. A member
of a continuum of solutions found by Newton steps lies on it only to about the square
root of rounding, so its Jacobian's smallest singular value reads ~1e-8..1e-7, not 0."""

RIGID_TOL = 1e-9
"""Orthonormality of a pose's rotation [dimensionless]: ``|RᵀR − I|`` (largest entry)
and the bottom row ``[0, 0, 0, 1]`` must be within it (:func:`dhkin.transforms.check_pose`,
every ``T`` argument)."""

DH_TOL = 1e-9
"""Tolerance of :func:`dhkin.frames.dh_params` on the conditions (DH1) and (DH2) of a
link transform [dimensionless, entries of the rotation; m for the position]."""

POSE_TOL = 1e-5
"""Largest entry of ``|RᵀR − I|`` [dimensionless] of a target rotation that
:meth:`dhkin.Robot.ik` accepts by default and projects onto the nearest rotation.

It covers poses printed with 6 decimals: rounding a rotation's entries to 6
decimals leaves ``|RᵀR − I|`` up to 1.6e-6 (measured over 200,000 random
rotations; 5 decimals leave up to 1.7e-5, which it does not cover). Set per call
with ``robot.ik(T, pose_tol=...)``, or ``dhkin ik --pose-tol``. A rotation within
:data:`RIGID_TOL` (1e-9) of orthonormal is used as given.
"""

QUATERNION_TOL = 1e-5
"""Largest ``|‖q‖ − 1|`` [dimensionless] of a quaternion that
:func:`dhkin.transforms.rotation_from_quaternion` (and ``dhkin ik --quat``) normalises;
beyond it the quaternion is an error. Covers 6 printed decimals (at most 2e-6 off).
"""
