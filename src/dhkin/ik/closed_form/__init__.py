"""The closed-form solver: every solution of a structured arm by kinematic decoupling.

Its NumPy reference is :mod:`~dhkin.ik.closed_form.reference` (the candidates of each
family, from the seed's formulas in :mod:`dhkin.ik.position`, :mod:`dhkin.ik.parallel` and
:mod:`dhkin.ik.decoupling`) with :mod:`~dhkin.ik.closed_form.assemble` (checking, merging,
ordering); its compiled twin is :mod:`~dhkin.ik.closed_form.compiled`.

:func:`solve` is the one entry: :func:`dhkin.ik.solve` calls it with the plan of
:func:`plan_of`. Each pose goes through the compiled kernel once, where one runs; it
finishes the singular poses too (flags, merged double roots), and the reason of a pose
that needs words — singular, or without a solution — is written by the NumPy reference
for that pose alone when it is read. The few poses the kernel cannot finish (not rigid,
or singular in a way the reference solves differently) go to the NumPy reference once,
and their answers are spliced into the kernel's.

Examples
--------
>>> from dhkin import models
>>> puma = models.puma560()
>>> plan = plan_of(puma)
>>> plan.family, plan.max_solutions
('spherical-wrist', 8)
>>> result = solve(puma, plan, puma.fk(np.array([0.1, 0.2, -0.3, 0.4, 0.5, 0.6])))
>>> len(result) <= plan.max_solutions, float(np.max(result.error)) < 1e-9
(True, True)
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin._validate import (
    as_near_values,
    as_tolerance,
    as_transform,
    check_translation,
    one_pose_near,
)
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik.poses import rigid, with_defect
from dhkin.ik.result import BranchTable, IKBatchResult, IKResult, ReasonTable
from dhkin.tolerances import EXACT_TOL, GEOMETRY_TOL

if TYPE_CHECKING:
    from dhkin.ik.closed_form.assemble import Packed
    from dhkin.ik.closed_form.compiled import Solutions
    from dhkin.ik.structure import Plan
    from dhkin.robot import Robot

__all__ = ["CompiledPlan", "compiled_plan", "label_names", "plan_of", "solve", "solve_one",
           "structure_tol"]

FloatArray = npt.NDArray[np.float64]
Names = tuple[tuple[str, str], ...]
"""``(when_false, when_true)`` of each branch label, in bit order."""


def structure_tol(tol: float | None) -> float:
    """The structure tolerance: ``tol`` checked, or :data:`~dhkin.tolerances.GEOMETRY_TOL`."""
    if tol is None:
        return GEOMETRY_TOL
    return as_tolerance(tol, "structure_tol", positive=True)


class CompiledPlan(NamedTuple):
    """What the compiled kernel (:func:`dhkin.ik.closed_form.compiled.run`) needs of a robot."""

    code: int
    """The compiled family (:data:`dhkin.ik.closed_form.compiled.FAMILY_CODES`)."""
    constants: FloatArray
    """The plan's constants (:func:`dhkin.ik.closed_form.compiled.constants`)."""
    packed_chain: FloatArray
    """The robot's DH chain packed for the kernels' check (:attr:`dhkin.Robot.packed_chain`)."""


class _Prepared:
    """One robot's closed form at one structure tolerance: its plan (or why there is
    none), its compiled constants and, where there are some, the branch labels that
    the kernel's bit codes stand for (``names`` in bit order, ``by_code`` per code)."""

    __slots__ = ("by_code", "compiled", "labels", "method", "names", "one", "plan", "robot")

    def __init__(self, robot: Robot, plan: Plan | NoClosedFormError,
                 compiled: CompiledPlan | None) -> None:
        self.robot = weakref.ref(robot)
        self.plan = plan
        self.compiled = compiled
        self.names: Names = ()
        self.by_code: tuple[tuple[str, ...], ...] = ()
        self.one: FloatArray | None = None
        """The plan of the one-pose kernel (:func:`solve_one`), where it applies."""
        self.method = ""
        self.labels: dict[int, tuple[tuple[str, ...], ...]] = {}
        """The branch labels of a pose by the one-pose kernel's status (:func:`solve_one`)."""
        if compiled is not None and not isinstance(plan, NoClosedFormError):
            self.names = names = label_names(plan)
            self.by_code = tuple(tuple(pair[(bits >> j) & 1] for j, pair in enumerate(names))
                                 for bits in range(1 << len(names)))
            self.method = f"closed-form: {plan.description}"
            kernels = _kernels()
            if plan.deviation <= EXACT_TOL and len(names) <= kernels.CODE_BITS:
                self.one = kernels.one_plan(*compiled)

    def label(self, status: int) -> tuple[tuple[str, ...], ...]:
        """The branch labels of the one-pose kernel's ``status``, kept for the next pose
        with the same branches in the same order (the table starts again past
        :data:`LABEL_CACHE` of them)."""
        bits = _kernels().CODE_BITS
        mask = (1 << bits) - 1
        codes = status >> 4
        labels = tuple(self.by_code[(codes >> (bits * k)) & mask] for k in range(status & 15))
        if len(self.labels) >= LABEL_CACHE:
            self.labels.clear()
        self.labels[status] = labels
        return labels


LABEL_CACHE = 4096
"""Most label tuples kept per robot by :meth:`_Prepared.label`."""


_PREPARED: dict[tuple[int, float], _Prepared] = {}
_ONE: dict[int, _Prepared] = {}
"""The entries of :data:`_PREPARED` at the default structure tolerance with a one-pose
kernel (:func:`solve_one`), by ``id(robot)`` alone."""


def _prepared(robot: Robot, tol: float) -> _Prepared:
    """The closed form of ``robot`` at structure tolerance ``tol``, cached by identity.

    Hashing a Robot hashes its whole table; one IK call should not pay that, so the
    structure found for a robot object is kept until that object is collected.
    """
    entry = _PREPARED.get((id(robot), tol))
    if entry is not None and entry.robot() is robot:
        return entry
    from dhkin.ik.structure import closed_form as detect

    try:
        plan = detect(robot, tol)
    except NoClosedFormError as error:
        entry = _Prepared(robot, error, None)
    else:
        entry = _Prepared(robot, plan, _compile_plan(robot, plan))
    key = (id(robot), tol)
    _PREPARED[key] = entry
    weakref.finalize(robot, _PREPARED.pop, key, None)
    if entry.one is not None and tol == GEOMETRY_TOL:
        _ONE[id(robot)] = entry
        weakref.finalize(robot, _ONE.pop, id(robot), None)
    return entry


def plan_of(robot: Robot, tol: float | None = None) -> Plan:
    """The closed-form plan of ``robot`` at structure tolerance ``tol`` (cached), or
    :class:`~dhkin.NoClosedFormError` naming the missing structure."""
    plan = _prepared(robot, structure_tol(tol)).plan
    if isinstance(plan, NoClosedFormError):
        raise plan
    return plan


def label_names(plan: Plan) -> Names:
    """``(when_false, when_true)`` of each branch label of ``plan``, in bit order: the
    NumPy reference's own (:meth:`~dhkin.ik.closed_form.candidates.Candidates.label_names`),
    which the compiled kernel's branch codes follow bit for bit."""
    from dhkin.ik.closed_form.reference import candidates

    n = plan.chain.n
    return candidates(plan, plan.chain.M[None], np.zeros((1, n))).label_names()


def _kernels() -> Any:
    """:mod:`dhkin.ik.closed_form.compiled`, imported on first use (an import statement
    per call costs a microsecond on the single-pose path)."""
    global _KERNELS
    if _KERNELS is None:
        from dhkin.ik.closed_form import compiled

        _KERNELS = compiled
    return _KERNELS


_KERNELS: Any = None


def compiled_plan(robot: Robot, plan: Plan, count: int | None = None) -> CompiledPlan | None:
    """The compiled family and constants of ``robot``, or None (no numba, other family, or
    the NumPy path: a call of ``count`` poses that compiling would not pay back, see
    :func:`dhkin._kernels.wanted`; ``count`` None: only kernels already running)."""
    compiled = _prepared(robot, plan.tol).compiled
    if compiled is None:
        return None
    kernels = _kernels()
    if count is None:
        return compiled if kernels._compiled is not None else None
    return compiled if kernels.kernel_for(count) is not None else None


def _compile_plan(robot: Robot, plan: Plan) -> CompiledPlan | None:
    """The compiled family and constants of ``robot`` (NumPy only: nothing is compiled
    here), or None where no compiled family fits or compiled kernels cannot run."""
    from dhkin import _kernels as kernel_state

    kernels = _kernels()
    code = kernels.family_code(plan)
    if code is None or kernel_state.mode() == "numpy" or not kernel_state.numba_installed():
        return None
    return CompiledPlan(code, kernels.constants(plan, np.asarray(robot.qlim)), robot.packed_chain)


_ALL_INSIDE = np.ones(8, dtype=bool)
_ALL_INSIDE.setflags(write=False)
_INSIDE_BY_COUNT = tuple(_ALL_INSIDE[:m] for m in range(9))
"""``within_limits`` of m solutions with ``limits=True``, read-only (all of them are)."""
_NO_NEAR = np.zeros(6)
_FLOAT64 = np.dtype(np.float64)


def _one_call(kernels: Any, entry: _Prepared) -> Any:
    """The one-pose kernel (``compiled._solve_one``) as its compiled entry point for the
    argument types :func:`solve_one` passes (float64 C arrays, two bools), kept in
    :data:`_ONE_CALL`; or its numba dispatcher where numba keeps no entry point.

    The dispatcher works out the types of its six arguments at every call (1.3 µs of a
    one-pose call of 16 here, the entry point 0.6 µs); :func:`solve_one` has checked
    them already (``T`` a C-ordered float64 (4, 4) array, ``q_near`` a float64 (6,) one).
    """
    global _ONE_CALL
    from dhkin._compiled import entry_point

    _ONE_CALL = entry_point(kernels._compiled[2], (entry.one, np.eye(4), _NO_NEAR, False, True,
                                                   np.empty(kernels.ONE_SIZE)))
    return _ONE_CALL


_ONE_CALL: Any = None


def solve_one(robot: Robot, T: Any, q_near: Any = None, limits: bool = True,
              asked: Any = None) -> IKResult | None:
    """``robot.ik(T)`` and ``robot.ik(T, q_near)`` for the common call, or None where
    it does not apply and :func:`dhkin.ik.solve` answers.

    It applies to a float64 (4, 4) ndarray ``T`` (C-ordered, writeable), ``q_near``
    None or joint values for one pose, and a robot whose closed form (at the default
    structure tolerance) runs compiled and exactly (:func:`plan_of` called before, as by
    a first ``robot.ik``). The one-pose kernel (``compiled._solve_one``) checks
    everything the general path checks of such a call — finite, rigid, the translation
    within :data:`dhkin._validate.MAX_LENGTH`, ``q_near`` finite — and hands back every
    pose that needs words (refused, rounded to be projected, singular, no solution),
    which the general path then solves and explains — but for a pose whose solutions all
    violate a joint limit, answered here (:func:`_outside_limits`: ~0.1 ms, the NumPy
    reference's reason ~4 ms). The result is the general path's,
    field for field; ``asked`` is its :attr:`~dhkin.ik.result.IKResult.asked`
    (:meth:`dhkin.Robot.ik` passes it).
    """
    entry = _ONE.get(id(robot))
    if entry is None or entry.robot() is not robot or T.dtype is not _FLOAT64 \
            or T.shape != (4, 4) or not T.flags.carray \
            or (limits is not True and limits is not False):
        return None
    kernels = _KERNELS
    if kernels is None or kernels._compiled is None:
        return None  # the general path decides when to compile
    given = one_pose_near(q_near, 6, _NO_NEAR)
    if given is None:
        return None  # the general path says what is wrong, after checking T
    near, has_near = given
    out = np.empty(kernels.ONE_SIZE)
    call = _ONE_CALL or _one_call(kernels, entry)
    status = call(entry.one, T, near, has_near, limits, out)
    if status < 0:
        return _outside_limits(robot, entry, call, T, near, has_near, out, asked) \
            if limits else None
    out.setflags(write=False)  # and so every view of it below
    m = status & 15
    error = kernels.ONE_ERROR
    inside = _INSIDE_BY_COUNT[m]
    if not limits:
        inside = out[kernels.ONE_INSIDE:kernels.ONE_INSIDE + m] > 0.5
        inside.setflags(write=False)
    return IKResult._of(out[:6 * m].reshape(m, 6), entry.labels.get(status) or entry.label(status),
                        entry.method, out[error:error + m], inside, robot._revolute, asked)


def _outside_limits(robot: Robot, entry: _Prepared, call: Any, T: FloatArray,
                    near: FloatArray, has_near: bool, out: FloatArray, asked: Any
                    ) -> IKResult | None:
    """The empty result of a pose whose every solution violates a joint limit, with the
    reason the NumPy reference writes (:func:`~dhkin.ik.closed_form.assemble.limits_reason`),
    or None (the general path).

    The kernel without the limits tells: where it answers, the pose passed every check
    and is neither singular nor delicate, so the call with them handed it back for having
    no solution inside. The sentence names the solution nearest the limits (least total
    violation) and its worst joint; where several are nearest and would be named
    differently, the candidates' order decides, and the general path writes it.
    """
    status = call(entry.one, T, near, has_near, False, out)
    if status < 0:
        return None
    m = status & 15
    from dhkin.ik.closed_form.assemble import limits_reason
    from dhkin.ik.closed_form.compiled import ONE_ERROR

    reason = limits_reason(robot, out[:6 * m].reshape(m, 6), unique=True)
    if reason is None:
        return None
    out.setflags(write=False)  # and so every view of it below
    result = IKResult._of(out[:0].reshape(0, 6), (), entry.method, out[ONE_ERROR:ONE_ERROR],
                          _INSIDE_BY_COUNT[0], robot._revolute, asked)
    result.__dict__["owned"] = False  # as the general path's IKResult(...) of it
    result.__dict__["reason"] = reason
    return result


def solve(
    robot: Robot, plan: Plan, T: npt.ArrayLike, q_near: npt.ArrayLike | None = None,
    limits: bool = True, check: bool = True, *, pose_tol: float | None = None,
) -> IKResult | IKBatchResult:
    """Every solution of ``robot.fk(q) = T`` (4.2) by the closed form ``plan``
    (:func:`plan_of`); the arguments are those of :func:`dhkin.ik.solve`.

    ``pose_tol`` None: ``T`` is a checked (4, 4) or (N, 4, 4) float array
    (:func:`dhkin.ik.poses.rigid`). Given: ``T`` is as the caller passed it, checked
    here to that bound and projected where rounded; the compiled kernel checks rigidity
    and the translation bound itself, so a pose it accepts pays no check in Python.
    """
    if pose_tol is None:
        return _solve(robot, plan, np.asarray(T), q_near, limits, check)
    if type(T) is np.ndarray and T.dtype == np.float64 and T.ndim in (2, 3) \
            and T.shape[-2:] == (4, 4):
        entry = _PREPARED.get((id(robot), plan.tol))
        fast = entry.compiled if entry is not None and entry.robot() is robot else None
        if fast is not None and _kernels()._compiled is not None:
            # the kernel checks the rotation, the bottom row and the translation
            return _solve(robot, plan, T, q_near, limits, check, pose_tol, entry)
    T, defect = rigid(T, pose_tol)
    check_translation(T)
    if T.ndim not in (2, 3):
        raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
    return with_defect(_solve(robot, plan, T, q_near, limits, check), defect)


def _solve(
    robot: Robot, plan: Plan, T: FloatArray, q_near: Any, limits: bool, check: bool = True,
    tol: float | None = None, entry: _Prepared | None = None,
) -> IKResult | IKBatchResult:
    """:func:`solve`; ``tol`` given: ``T`` is unchecked, and the poses the compiled kernel
    refuses as not rigid are checked, projected and solved. ``entry`` given: the robot's
    cache entry, whose compiled kernel is running."""
    if plan.deviation > EXACT_TOL:  # a structure accepted within tolerance (refine.needed)
        from dhkin.ik import refine

        defect = None
        if tol is not None:
            T, defect = rigid(T, tol)
        result = refine.refine(robot, plan, T, _solve_as_is(robot, plan, T, q_near, limits, True),
                               q_near, limits)
        return result if defect is None else with_defect(result, defect)
    return _solve_as_is(robot, plan, T, q_near, limits, check, tol, entry)


def _solve_as_is(
    robot: Robot, plan: Plan, T: FloatArray, q_near: Any, limits: bool, check: bool = True,
    tol: float | None = None, entry: _Prepared | None = None,
) -> IKResult | IKBatchResult:
    """:func:`_solve` without refinement (exact structures, or its first pass)."""
    single = T.ndim == 2
    poses = T[None] if single else T
    N = poses.shape[0]
    near = as_near_values(q_near, robot.n, N)
    method = f"closed-form: {plan.description}"
    fast = compiled_plan(robot, plan, N) if entry is None else entry.compiled
    defect = None
    if fast is None:
        packed, names = _run_numpy(robot, plan, poses, near, limits)
    else:
        found = _kernels().run(*fast, poses, near, limits, check)  # the one pass of the kernel
        if not found.ok:
            if tol is None:
                as_transform(T)  # raises, naming the defect
            else:  # rounded rotations: projected, and solved (the kernel only refused them)
                check_translation(T)  # or a translation beyond MAX_LENGTH: raises, naming it
                T, defect = rigid(T, tol)
                poses = T[None] if single else T
                found = _resolved(fast, found, poses, defect.reshape(N), near, limits, check)
        if entry is None:
            entry = _prepared(robot, plan.tol)
        m = found.counts.item() if single else 0
        if m > 0 and not found.delicate.item() and not found.singular.item():  # else words
            clear = IKResult._from_solver(
                found.q[0, :m], tuple(map(entry.by_code.__getitem__, found.codes[0].tolist()[:m])),
                method, found.error[0, :m], found.within_limits[0, :m])
            return clear if defect is None else with_defect(clear, defect)
        packed, names = _merged(robot, plan, found, poses, near, limits), entry.names
    result: IKResult | IKBatchResult
    if single:
        rows = packed.valid[0]
        table = BranchTable(packed.codes[:1], packed.valid[:1], names)
        result = IKResult(
            q=packed.q[0][rows], branches=table[0], method=method,
            singular=bool(packed.singular[0]), reason=packed.reason[0],
            error=packed.error[0][rows], within_limits=packed.within_limits[0][rows],
        )
    else:
        result = IKBatchResult(
            q=packed.q, valid=packed.valid,
            branches=BranchTable(packed.codes, packed.valid, names), method=method,
            singular=packed.singular, reason=packed.reason,  # type: ignore[arg-type]
            error=packed.error,
            within_limits=packed.within_limits, owned=True,
        )
    return result if defect is None else with_defect(result, defect)


def _resolved(fast: CompiledPlan, found: Solutions, poses: FloatArray, defect: FloatArray,
              near: FloatArray | None, limits: bool, check: bool) -> Solutions:
    """``found`` with the poses that were projected (``defect`` > 0) solved by the kernel:
    the only poses it refused, since :func:`~dhkin.ik.poses.rigid` accepted the rest."""
    rows = np.flatnonzero(defect > 0)
    if rows.size == 0:
        return found._replace(ok=True)
    again = _kernels().run(*fast, poses[rows], None if near is None else near[rows],
                           limits, check)
    for name in ("q", "codes", "error", "within_limits", "counts", "delicate", "singular"):
        getattr(found, name)[rows] = getattr(again, name)
    return found._replace(ok=again.ok)


def _run_numpy(robot: Robot, plan: Plan, poses: FloatArray, near: FloatArray | None,
               limits: bool) -> tuple[Packed, Names]:
    """The NumPy reference for ``poses`` (N, 4, 4): packed solutions and label names."""
    from dhkin.ik.closed_form.assemble import pack
    from dhkin.ik.closed_form.reference import candidates

    q_ref = near if near is not None else np.zeros((poses.shape[0], robot.n))
    found = candidates(plan, poses, q_ref)
    return pack(robot, found, poses, near, limits, plan.description), found.label_names()


def _run_compiled(robot: Robot, plan: Plan, fast: CompiledPlan, poses: FloatArray,
                  near: FloatArray | None, limits: bool, check: bool = True
                  ) -> tuple[Packed, Names]:
    """The compiled kernel for checked ``poses``, merged with the reference (:func:`_merged`)."""
    found = _kernels().run(*fast, poses, near, limits, check)
    if not found.ok:
        as_transform(poses)  # raises, naming the defect
    return _merged(robot, plan, found, poses, near, limits), _prepared(robot, plan.tol).names


def _merged(robot: Robot, plan: Plan, found: Solutions, poses: FloatArray,
            near: FloatArray | None, limits: bool) -> Packed:
    """The kernel's solutions, with the poses it could not finish from the NumPy reference:
    the delicate ones solved there once; those without a solution and the singular ones
    (finished by the kernel) explained there, one pose alone, when their reason is read."""
    from dhkin.ik.closed_form.assemble import Packed, reasons_of_subset, splice

    q, codes, error, inside, count = (found.q, found.codes, found.error, found.within_limits,
                                      found.counts)
    delicate = found.delicate
    N = poses.shape[0]
    singular = found.singular.copy()  # the kernel's, as the reference flags them
    reason: Sequence[str] = ("",) * N
    redo = np.flatnonzero(delicate)
    width = int(count.max()) if N else 0
    if redo.size:
        sub, _ = _run_numpy(robot, plan, poses[redo], None if near is None else near[redo], limits)
        width = max(width, splice(q, codes, error, inside, count, singular, redo, sub))
        reason = reasons_of_subset(sub.reason, redo, N)
    # poses the kernel found no solution for (unreachable, or outside the limits), or
    # finished on a singularity, are final; NumPy writes why for one when it is read
    silent = np.flatnonzero(((count == 0) | found.singular) & ~delicate)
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
        reason = ReasonTable(due, lambda k: earlier[k] if delicate[k] else explain(k))
    valid = np.arange(width) < count[:, None]
    return Packed(q[:, :width], valid, codes[:, :width], error[:, :width],
                  inside[:, :width] & valid, singular, reason)
