r"""Inverse kinematics (seed chapter 4): every closed-form solution, or a numerical one.

:func:`solve` is what :meth:`dhkin.Robot.ik` calls, and it only chooses the solver.
The DH table decides which closed form applies (:mod:`dhkin.ik.structure`:
a spherical wrist with an elbow, a spherical or Stanford shoulder, cylindrical or
Cartesian slides; three parallel axes; planar and SCARA chains), and
:func:`dhkin.ik.closed_form.solve` computes every branch of every pose (its compiled
kernel, or its NumPy reference and :mod:`dhkin.ik.closed_form.assemble`); the targets
are checked by :mod:`dhkin.ik.poses`. Calibrated arms, within calibration tolerances of a
structured one, get its closed form carried onto them by Newton
(:mod:`dhkin.ik.calibrated`); other robots without a closed form go to the solver
of all solutions of the general 6R (``dhkin.ik.general6r``) or the numerical one
(:mod:`dhkin.ik.numeric`).

Examples
--------
>>> from dhkin import Robot
>>> arm = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
>>> result = arm.ik(arm.fk([0.3, 0.6]))  # as a pose problem: only one elbow fits θ1 + θ2
>>> len(result), result.method
(1, 'closed-form: planar 2R (all axes parallel)')
>>> bool(np.allclose(result.nearest([0.3, 0.6]), [0.3, 0.6]))
True
"""

from __future__ import annotations

import functools
import importlib
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_flag, as_near_values, check_translation
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik import closed_form
from dhkin.ik.poses import checked_pose_tol, rigid, with_defect
from dhkin.ik.result import IKBatchResult, IKResult

if TYPE_CHECKING:
    from dhkin.ik.planning import SolverPlan
    from dhkin.robot import Robot

__all__ = ["METHODS", "IKBatchResult", "IKResult", "SolverPlan", "plan", "solve"]

METHODS = ("auto", "analytic", "numeric")
"""Accepted values of ``method``."""


def solve(
    robot: Robot,
    T: npt.ArrayLike,
    q_near: npt.ArrayLike | None = None,
    limits: bool = True,
    method: str = "auto",
    *,
    check: bool = True,
    pose_tol: float | None = None,
    structure_tol: float | None = None,
    fixed: dict[int, Any] | None = None,
    arm_angle: npt.ArrayLike | None = None,
    **options: Any,
) -> IKResult | IKBatchResult:
    """Every solution of ``robot.fk(q) = T`` (4.2).

    Parameters
    ----------
    robot : Robot
    T : (4, 4) or (N, 4, 4) array_like
        Target tool pose(s) in the world frame.
    q_near : (n,) or (N, n) array_like, optional
        Orders the solutions by joint-space distance (nearest first) and sets the
        free joints at singular poses (θ1 on axis 1, θ4 at s5 = 0).
    limits : bool
        Drop solutions outside the joint limits (revolute joints are first
        shifted by ±2π into them where possible).
    method : {"auto", "analytic", "numeric"}
        ``"analytic"``: the structured closed form, else every solution of the
        general 6R for any 6-joint chain (:mod:`dhkin.ik.general6r`), else
        :class:`~dhkin.NoClosedFormError` naming the missing structure;
        ``"numeric"``: :func:`dhkin.ik.numeric.solve`; ``"auto"``: as
        ``"analytic"``, with the numerical solver instead of the error; for a 7-joint
        arm given ``q_near``, the solution nearest to it over the whole self-motion
        (:mod:`dhkin.ik.redundant`), never farther than the numerical solver's.
    check : bool
        Verify every closed-form solution by forward kinematics and report its
        pose error (the default). ``False`` skips the check in the compiled
        6-joint closed forms, which are exact by construction, for throughput;
        their ``error`` is then NaN. Arms with fewer joints are always checked
        (the check is what rejects orientations they cannot reach), and so are
        structures accepted within ``structure_tol`` but not exactly.
    structure_tol : float, optional
        Tolerance of the structure tests that choose the closed form [rad, or m per
        metre of the arm's size]; default :data:`dhkin.tolerances.GEOMETRY_TOL`, the
        tolerance :func:`dhkin.from_urdf` snaps axes to. A structure that holds only
        within it is solved in closed form and every solution is refined by Newton
        on the exact arm to :data:`dhkin.tolerances.SOLUTION_TOL`
        (:mod:`dhkin.ik.refine`); :func:`plan` says what was tolerated. The decision
        is cached per robot and tolerance.
    fixed : dict of {int: float or (N,) array_like}, optional
        Joints held at given values, numbered 1..n: ``{7: 0.3}``. The others get every
        solution of the chain that remains, solved as any robot is (for a 7-joint arm
        with one joint locked, a 6-joint chain: its closed form or the general 6R); the
        solutions are full (m, n) configurations with the locked values in place
        (:mod:`dhkin.ik.locked`). An (N,) array of values locks one value per pose, or
        solves one pose for each value.
    pose_tol : float, optional
        Largest entry of ``|RᵀR − I|`` [dimensionless] of a target rotation that is
        accepted and projected onto the nearest rotation (polar decomposition,
        :func:`dhkin.transforms.rigid_pose`) before solving: a pose rounded to a few
        printed decimals. None: :data:`dhkin.tolerances.POSE_TOL` (1e-5, which
        covers 6 decimals). The solutions and their ``error`` are those of the
        projected pose; ``result.pose_defect`` says how far the given one was.
    arm_angle : float or (N,) array_like, optional
        For a 7-joint S-R-S arm (spherical shoulder, elbow, spherical wrist: the KUKA
        iiwa): every solution (up to 8) at this arm angle ψ [rad]
        (:mod:`dhkin.ik.srs`); :class:`~dhkin.NoClosedFormError` for other arms.
    **options
        Passed to the numerical solver (:func:`dhkin.ik.numeric.solve`: ``tol``,
        ``iterations``, ``restarts``, ...); any other name is a :class:`~dhkin.DHKinError`
        that lists the accepted ones.

    Returns
    -------
    IKResult or IKBatchResult
        For one pose (4, 4) an :class:`IKResult`; for (N, 4, 4) an :class:`IKBatchResult`.

    Raises
    ------
    InvalidPoseError
        ``T`` is not a rigid transform (or a stack of them) to within ``pose_tol``, or its
        translation is beyond ``dhkin._validate.MAX_LENGTH``;
        the message says by how much and how to accept it.
    DHKinError
        An unknown keyword option, naming the accepted ones.
    NoClosedFormError
        ``method="analytic"`` and the structure admits no closed form: no structured
        one, and not a 6-joint chain for the general 6R.
    """
    if method not in METHODS:
        raise DHKinError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}.")
    if limits is not True and limits is not False:  # issue 14: 'no' is an error, not True
        limits = as_flag(limits, "limits")
    if check is not True and check is not False:
        check = as_flag(check, "check")
    tol = checked_pose_tol(pose_tol)
    structure = closed_form.structure_tol(structure_tol)
    if options:
        check_options(options)
    if fixed is not None:  # issue 18: locked joints folded into the chain
        from dhkin.ik import locked

        T, defect = rigid(T, tol)
        check_translation(T)
        if T.ndim not in (2, 3):
            raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
        found = locked.solve(robot, T, fixed, q_near, limits, method, check, tol, structure_tol,
                             options)
        return found if defect.ndim == 0 and not defect else with_defect(found, defect)
    if arm_angle is not None:  # issue 18: a redundant arm at a chosen arm angle
        if method == "numeric" or options:
            raise DHKinError("`arm_angle` takes the closed form of an S-R-S arm; it goes "
                             "with method 'auto' or 'analytic' and no numerical options.")
        from dhkin.ik import srs

        return srs.solve(robot, T, arm_angle, q_near, limits, structure, pose_tol=tol)
    if method == "auto" and not options and q_near is not None and robot.n == 7:
        from dhkin.ik import redundant  # issue 18: the nearest over the whole self-motion

        if redundant.applies(robot):
            T, defect = rigid(T, tol)
            check_translation(T)
            if T.ndim not in (2, 3):
                raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
            near = as_near_values(q_near, robot.n, 1 if T.ndim == 2 else T.shape[0])
            assert near is not None
            return with_defect(redundant.nearest(robot, T, near, limits), defect)
    if method != "numeric" and not options:
        try:
            plan = closed_form.plan_of(robot, structure_tol)  # None: GEOMETRY_TOL, unchecked
        except NoClosedFormError:
            if method == "analytic" and not _general_6r_applies(robot):
                raise
        else:  # the closed form checks T itself (its compiled kernel checks rigidity)
            return closed_form.solve(robot, plan, T, q_near, limits, check, pose_tol=tol)
    T, defect = rigid(T, tol)
    check_translation(T)
    return with_defect(
        _solve_rigid(robot, T, q_near, limits, method, check, options, structure), defect)


def _solve_rigid(robot: Robot, T: np.ndarray, q_near: Any, limits: bool, method: str,
                 check: bool, options: dict[str, Any], structure: float
                 ) -> IKResult | IKBatchResult:
    """:func:`solve` for ``T`` already checked (and projected) by
    :func:`~dhkin.ik.poses.rigid`."""
    if T.ndim not in (2, 3):
        raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
    if method == "numeric":
        return _numeric(robot, T, q_near, limits, options)
    if method == "analytic" and options:
        raise DHKinError(f"unknown option(s) for the closed form: {', '.join(sorted(options))}.")
    try:
        plan = closed_form.plan_of(robot, structure)
    except NoClosedFormError:
        if method == "analytic" and not _general_6r_applies(robot):
            raise
        return _fallback(robot, T, q_near, limits, options)
    return closed_form.solve(robot, plan, T, q_near, limits, check)


@functools.cache
def accepted_options() -> tuple[str, ...]:
    """The keyword options of :func:`solve` beyond its own: those of the numerical solver."""
    import inspect

    numeric = importlib.import_module("dhkin.ik.numeric")
    own = set(_own_options())
    return tuple(name for name, parameter in inspect.signature(numeric.solve).parameters.items()
                 if parameter.kind is inspect.Parameter.KEYWORD_ONLY and name not in own)


@functools.cache
def _own_options() -> tuple[str, ...]:
    """The named parameters of :func:`solve` after the robot and the pose."""
    import inspect

    return tuple(name for name, parameter in inspect.signature(solve).parameters.items()
                 if name not in ("robot", "T")
                 and parameter.kind is not inspect.Parameter.VAR_KEYWORD)


def check_options(options: dict[str, Any]) -> None:
    """Refuse keyword options that no solver takes, naming the accepted ones (issue 19)."""
    unknown = sorted(set(options) - set(accepted_options()))
    if unknown:
        raise DHKinError(
            f"unknown option(s) {', '.join(map(repr, unknown))} for ik; it accepts "
            f"{', '.join(_own_options())} and the numerical solver's "
            f"{', '.join(accepted_options())}."
        )


def plan(robot: Robot, *, tol: float | None = None) -> SolverPlan:
    """Which solver ``robot.ik`` uses, and why (see :mod:`dhkin.ik.planning`).

    ``tol`` is the structure tolerance, as ``structure_tol`` of :func:`solve`.
    """
    from dhkin.ik.planning import plan as make

    return make(robot, tol=tol)


def __getattr__(name: str) -> Any:
    if name == "SolverPlan":
        from dhkin.ik.planning import SolverPlan

        return SolverPlan
    raise AttributeError(f"module 'dhkin.ik' has no attribute {name!r}")


def _numeric(robot: Robot, T: np.ndarray, q_near: Any, limits: bool,
             options: dict[str, Any]) -> IKResult | IKBatchResult:
    numeric = importlib.import_module("dhkin.ik.numeric")
    result: IKResult | IKBatchResult = numeric.solve(
        robot, T, q_near=q_near, limits=limits, **options)
    return result


def _fallback(robot: Robot, T: np.ndarray, q_near: Any, limits: bool,
              options: dict[str, Any]) -> IKResult | IKBatchResult:
    """No structured closed form: a calibrated arm's nominal closed form carried onto it
    (:mod:`dhkin.ik.calibrated`), else every solution of the general 6R (any 6-joint
    chain with a revolute joint, :mod:`dhkin.ik.general6r`), else the numerical solver."""
    if not options and robot.n == 6:
        from dhkin.ik import calibrated

        if calibrated.applies(robot):
            return calibrated.solve_valid(robot, T, q_near, limits)
    if not options and _general_6r_applies(robot):
        from dhkin.ik import general6r

        result: IKResult | IKBatchResult = general6r.solve(robot, T, q_near=q_near, limits=limits)
        return result
    return _numeric(robot, T, q_near, limits, options)


def _general_6r_applies(robot: Robot) -> bool:
    from dhkin.ik import general6r

    return bool(general6r.applies(robot))
