r"""Inverse kinematics (seed chapter 4): every closed-form solution, or a numerical one.

:func:`solve` is what :meth:`dhkin.Robot.ik` calls. It validates the target,
decides from the DH table which closed form applies (:mod:`dhkin.ik.structure`:
a spherical wrist with an elbow, a spherical or Stanford shoulder, cylindrical or
Cartesian slides; three parallel axes; planar and SCARA chains), computes every
branch of every pose with array operations and packs the solutions
(:mod:`dhkin.ik.closed_form.assemble`). Calibrated arms, within calibration tolerances of a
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

import dataclasses
import functools
import importlib
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import (
    as_near_values,
    as_pose_array,
    as_tolerance,
    as_transform,
    check_translation,
)
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik.result import BranchTable, IKBatchResult, IKResult, ReasonTable
from dhkin.tolerances import EXACT_TOL, GEOMETRY_TOL, POSE_TOL
from dhkin.transforms import rigid_pose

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
    tol = _pose_tol(pose_tol)
    structure = _structure_tol(structure_tol)
    if options:
        check_options(options)
    if fixed is not None:  # issue 18: locked joints folded into the chain
        from dhkin.ik import locked

        T, defect = _rigid(T, tol)
        check_translation(T)
        if T.ndim not in (2, 3):
            raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
        return _with_defect(locked.solve(robot, T, fixed, q_near, limits, method, check, tol,
                                         structure_tol, options), defect)
    if arm_angle is not None:  # issue 18: a redundant arm at a chosen arm angle
        if method == "numeric" or options:
            raise DHKinError("`arm_angle` takes the closed form of an S-R-S arm; it goes "
                             "with method 'auto' or 'analytic' and no numerical options.")
        from dhkin.ik import srs

        return srs.solve(robot, T, arm_angle, q_near, limits, structure, pose_tol=tol)
    if method == "auto" and not options and q_near is not None and robot.n == 7:
        from dhkin.ik import redundant  # issue 18: the nearest over the whole self-motion

        if redundant.applies(robot):
            T, defect = _rigid(T, tol)
            check_translation(T)
            if T.ndim not in (2, 3):
                raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
            near = as_near_values(q_near, robot.n, 1 if T.ndim == 2 else T.shape[0])
            assert near is not None
            return _with_defect(redundant.nearest(robot, T, near, limits), defect)
    if method != "numeric" and not options:
        try:
            plan = _prepared(robot, structure)[0]  # structure is checked: closed_form without it
        except NoClosedFormError:
            if method == "analytic" and not _general_6r_applies(robot):
                raise
            plan = None
        if plan is not None and type(T) is np.ndarray and T.dtype == np.float64 \
                and T.ndim in (2, 3) and T.shape[-2:] == (4, 4):
            fast = _compiled(robot, plan)  # kernels already running: they check T themselves
            if fast is not None:
                # the compiled kernel checks rigidity itself; a pose it refuses is
                # checked, projected and solved again (_closed_form)
                check_translation(T)
                return _closed_form(robot, plan, T, q_near, limits, check, tol)
    T, defect = _rigid(T, tol)
    check_translation(T)
    return _with_defect(
        _solve_rigid(robot, T, q_near, limits, method, check, options, structure), defect)


def _solve_rigid(robot: Robot, T: np.ndarray, q_near: Any, limits: bool, method: str,
                 check: bool, options: dict[str, Any], structure: float
                 ) -> IKResult | IKBatchResult:
    """:func:`solve` for ``T`` already checked (and projected) by :func:`_rigid`."""
    if T.ndim not in (2, 3):
        raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
    if method == "numeric":
        return _numeric(robot, T, q_near, limits, options)
    if method == "analytic" and options:
        raise DHKinError(f"unknown option(s) for the closed form: {', '.join(sorted(options))}.")
    try:
        plan = _prepared(robot, structure)[0]
    except NoClosedFormError:
        if method == "analytic" and not _general_6r_applies(robot):
            raise
        return _fallback(robot, T, q_near, limits, options)
    return _closed_form(robot, plan, T, q_near, limits, check)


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


def _pose_tol(pose_tol: float | None) -> float:
    """The bound on ``|RᵀR − I|`` of a target: ``pose_tol``, checked, or POSE_TOL."""
    if pose_tol is None:
        return POSE_TOL
    if isinstance(pose_tol, bool) or not isinstance(pose_tol, (int, float, np.floating)) \
            or not 0.0 <= float(pose_tol) < 1.0:
        raise DHKinError(f"`pose_tol` must be a number in [0, 1), got {pose_tol!r}.")
    return float(pose_tol)


def _rigid(T: Any, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """``T`` checked, its rounded rotations projected (:func:`dhkin.transforms.rigid_pose`)."""
    return rigid_pose(as_pose_array(T), "T", tol,
                      hint="pass robot.ik a `pose_tol=` at least that large to accept it "
                      "(it is then projected onto the nearest rotation)")


def _with_defect(result: IKResult | IKBatchResult, defect: np.ndarray
                 ) -> IKResult | IKBatchResult:
    """``result`` carrying ``pose_defect`` (unchanged where every pose was exact)."""
    if not np.any(defect):
        return result
    if isinstance(result, IKResult):
        return dataclasses.replace(result, pose_defect=float(defect))
    return dataclasses.replace(result, pose_defect=defect.reshape(len(result)))


class _NotRigid(Exception):
    """The compiled kernel found a pose that is not rigid to DEFAULT_TOL."""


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


def _structure_tol(tol: float | None) -> float:
    if tol is None:
        return GEOMETRY_TOL
    return as_tolerance(tol, "structure_tol", positive=True)


_FAST: Any = None


def _fast_module() -> Any:
    """:mod:`dhkin.ik.closed_form.compiled`, imported on first use (an import statement
    per call costs a microsecond on the single-pose path)."""
    global _FAST
    if _FAST is None:
        from dhkin.ik.closed_form import compiled as _fast

        _FAST = _fast
    return _FAST


_PREPARED: dict[tuple[int, float], tuple[Any, Any, Any]] = {}


def _prepared(robot: Robot, tol: float) -> tuple[Any, Any]:
    """(plan or None-raising, compiled constants) of ``robot``, cached by identity and
    structure tolerance.

    Hashing a Robot hashes its whole table; one IK call should not pay that, so the
    structure found for a robot object is kept until that object is collected.
    """
    entry = _PREPARED.get((id(robot), tol))
    if entry is not None and entry[0]() is robot:
        if isinstance(entry[1], NoClosedFormError):
            raise entry[1]
        return entry[1], entry[2]
    from dhkin.ik.structure import closed_form as detect

    try:
        plan = detect(robot, tol)
    except NoClosedFormError as error:
        _remember(robot, tol, error, None)
        raise
    fast = _compile_plan(robot, plan)
    _remember(robot, tol, plan, fast)
    return plan, fast


def _remember(robot: Robot, tol: float, plan: Any, fast: Any) -> None:
    key = (id(robot), tol)
    _PREPARED[key] = (weakref.ref(robot), plan, fast)
    weakref.finalize(robot, _PREPARED.pop, key, None)


def _closed_form(
    robot: Robot, plan: Any, T: np.ndarray, q_near: Any, limits: bool, check: bool = True,
    tol: float | None = None,
) -> IKResult | IKBatchResult:
    """The closed form of ``plan`` for ``T``; ``tol`` given: ``T`` is unchecked, and a pose
    the compiled kernel refuses as not rigid is checked, projected and solved again."""
    if plan.deviation > EXACT_TOL:  # a structure accepted within tolerance (refine.needed)
        from dhkin.ik import refine

        defect = None
        if tol is not None:
            T, defect = _rigid(T, tol)
        result = refine.refine(robot, plan, T,
                               _closed_form_as_is(robot, plan, T, q_near, limits, True),
                               q_near, limits)
        return result if defect is None else _with_defect(result, defect)
    return _closed_form_as_is(robot, plan, T, q_near, limits, check, tol)


def _closed_form_as_is(
    robot: Robot, plan: Any, T: np.ndarray, q_near: Any, limits: bool, check: bool = True,
    tol: float | None = None,
) -> IKResult | IKBatchResult:
    """:func:`_closed_form` without refinement (exact structures, or its first pass)."""
    single = T.ndim == 2
    poses = T[None] if single else T
    N = poses.shape[0]
    near = as_near_values(q_near, robot.n, N)
    method = f"closed-form: {plan.description}"
    fast = _compiled(robot, plan, N)
    if fast is not None and single:
        q, codes, error, inside, count, delicate, ok = _fast_module().run(
            *fast, poses, near, limits, check)
        if not ok and tol is not None:
            return _projected(robot, plan, T, q_near, limits, check, tol)
        if ok and not delicate[0] and count[0] > 0:  # else NumPy, which says why
            m = int(count[0])
            labels = _labels_by_code(fast[0])
            branches = tuple(map(labels.__getitem__, codes[0, :m].tolist()))
            return IKResult(q=q[0, :m], branches=branches, method=method, error=error[0, :m],
                            within_limits=inside[0, :m], owned=True)
    if fast is not None:
        try:
            packed, names = _run_compiled(robot, plan, fast, poses, near, limits, T, check,
                                          tol is not None)
        except _NotRigid:
            return _projected(robot, plan, T, q_near, limits, check, tol or POSE_TOL)
    else:
        packed, names = _run_numpy(robot, plan, poses, near, limits)
    if single:
        rows = packed.valid[0]
        table = BranchTable(packed.codes[:1], packed.valid[:1], names)
        return IKResult(
            q=packed.q[0][rows], branches=table[0], method=method,
            singular=bool(packed.singular[0]), reason=packed.reason[0],
            error=packed.error[0][rows], within_limits=packed.within_limits[0][rows],
        )
    return IKBatchResult(
        q=packed.q, valid=packed.valid, branches=BranchTable(packed.codes, packed.valid, names),
        method=method, singular=packed.singular, reason=packed.reason, error=packed.error,
        within_limits=packed.within_limits, owned=True,
    )


def _projected(robot: Robot, plan: Any, T: np.ndarray, q_near: Any, limits: bool,
               check: bool, tol: float) -> IKResult | IKBatchResult:
    """The closed form of ``T`` checked and projected by :func:`_rigid`, with its defect."""
    T, defect = _rigid(T, tol)
    return _with_defect(_closed_form(robot, plan, T, q_near, limits, check), defect)


def _run_numpy(robot: Robot, plan: Any, poses: np.ndarray, near: np.ndarray | None,
               limits: bool) -> tuple[Any, tuple[tuple[str, str], ...]]:
    from dhkin.ik.closed_form.assemble import pack
    from dhkin.ik.closed_form.reference import candidates

    q_ref = near if near is not None else np.zeros((poses.shape[0], robot.n))
    found = candidates(plan, poses, q_ref)
    return pack(robot, found, poses, near, limits, plan.description), found.label_names()


def _compiled(robot: Robot, plan: Any, count: int | None = None
              ) -> tuple[int, np.ndarray, np.ndarray] | None:
    """The compiled family and constants of ``robot``, or None (no numba, other family, or
    the NumPy path: a call of ``count`` poses that compiling would not pay back, see
    :func:`dhkin._kernels.wanted`; ``count`` None: only kernels already running)."""
    fast = _prepared(robot, plan.tol)[1]
    if fast is None:
        return None
    kernels = _fast_module()
    if count is None:
        return fast if kernels._compiled is not None else None
    return fast if kernels.kernel_for(count) is not None else None


def _compile_plan(robot: Robot, plan: Any) -> tuple[int, np.ndarray, np.ndarray] | None:
    """The compiled family and constants of ``robot`` (NumPy only: nothing is compiled
    here), or None where no compiled family fits or compiled kernels cannot run."""
    from dhkin import _kernels
    from dhkin.ik.closed_form import compiled as _fast

    code = _fast.family_code(plan)
    if code is None or _kernels.mode() == "numpy" or not _kernels.numba_installed():
        return None
    chain = robot._chain  # the robot's compiled DH chain: the kernel checks with robot.fk
    return code, _fast.constants(plan, np.asarray(robot.qlim)), chain.packed


_LABELS = {
    0: (("left", "right"), ("elbow-down", "elbow-up"), ("no-flip", "flip")),
    1: (("left", "right"), ("elbow-down", "elbow-up"), ("no-flip", "flip")),
    2: (("left", "right"), ("reversed", "extended"), ("no-flip", "flip")),
    3: (("left", "right"), ("elbow-down", "elbow-up"), ("no-flip", "flip")),
}


@functools.cache
def _labels_by_code(code: int) -> tuple[tuple[str, ...], ...]:
    """The label tuple of every bit code of compiled family ``code``."""
    names = _LABELS[code]
    return tuple(tuple(pair[(bits >> j) & 1] for j, pair in enumerate(names))
                 for bits in range(1 << len(names)))


def _run_compiled(robot: Robot, plan: Any, fast: tuple[int, np.ndarray, np.ndarray],
                  poses: np.ndarray,
                  near: np.ndarray | None, limits: bool,
                  T: np.ndarray, check: bool = True,
                  unchecked: bool = False) -> tuple[Any, tuple[tuple[str, str], ...]]:
    """The compiled kernel for every pose; delicate ones (singular, unreachable) redone in NumPy.

    ``unchecked``: ``T`` has not been checked; a pose that is not rigid raises _NotRigid.
    """
    from dhkin.ik.closed_form import compiled as _fast
    from dhkin.ik.closed_form.assemble import Packed, reasons_of_subset, splice

    code = fast[0]
    q, codes, error, inside, count, delicate, ok = _fast.run(*fast, poses, near, limits, check)
    if not ok:
        if unchecked:
            raise _NotRigid
        as_transform(T)  # raises, naming the defect
    N = poses.shape[0]
    singular = np.zeros(N, dtype=bool)
    reason: Sequence[str] = ("",) * N
    redo = np.flatnonzero(delicate)
    width = int(count.max()) if N else 0
    if redo.size:
        sub, _ = _run_numpy(robot, plan, poses[redo], None if near is None else near[redo], limits)
        width = max(width, splice(q, codes, error, inside, count, singular, redo, sub))
        reason = reasons_of_subset(sub.reason, redo, N)
    # poses the kernel found no solution for (unreachable, or outside the limits) are
    # final; NumPy writes why for one of them when its reason is read
    silent = np.flatnonzero((count == 0) & ~delicate)
    if silent.size:
        def explain(k: int) -> str:
            alone, _ = _run_numpy(robot, plan, poses[k:k + 1],
                                  None if near is None else near[k:k + 1], limits)
            return alone.reason[0]

        due = np.zeros(N, dtype=bool)
        due[silent] = True
        earlier = reason
        if isinstance(earlier, ReasonTable):
            due |= earlier.due
        reason = ReasonTable(due, lambda k: explain(k) if count[k] == 0 and not delicate[k]
                             else earlier[k])
    valid = np.arange(width) < count[:, None]
    packed = Packed(q[:, :width], valid, codes[:, :width], error[:, :width],
                    inside[:, :width] & valid, singular, reason)
    return packed, _LABELS[code]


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
