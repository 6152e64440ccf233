r"""Near-structured (calibrated) 6-joint arms at closed-form speed (issue 14, point 2).

A calibrated arm — a UR10e from its factory calibration, a KUKA after laser-tracker
identification — has axes that are parallel or intersecting only to 1e-4..1e-2 rad
and 0.1..2 mm. It has no exact closed form (:func:`dhkin.ik.closed_form.plan_of` raises), so
it would go to the general 6R (:mod:`dhkin.ik.general6r`), 50–100× slower than the
closed form of the same arm. This module solves it as follows.

1. **Nominal arm** (:func:`nominal`): the DH table is snapped to the nearest
   structured one. A twist α (and the constant θ of a prismatic joint) within
   :data:`ANGLE_BOUND` of a multiple of π/2 goes to it; a length a (and the constant
   d of a revolute joint) below :data:`LENGTH_BOUND` × the arm's size (its largest
   length) goes to 0. Base, tool, offsets and limits are kept. The snapped arm must
   have a closed form; then every snap that is not needed for it is undone again
   (largest first), so the nominal arm is as close to the true one as the structure
   allows. The snap works on the DH table: a table whose nearly parallel axes were
   given a far-away common normal (large d) is not near a structured *table* and keeps
   the general 6R.
2. **Closed form** on the nominal arm, every branch of every pose — also the branches
   that do not exist at the pose, whose subproblems the compiled kernel
   (:mod:`dhkin.ik.closed_form.compiled`) clamps to their closest approach.
3. **Newton** on the true arm's exact forward kinematics from every nominal solution
   (:func:`dhkin.ik.polish.newton_polish`, compiled with numba where installed, in
   NumPy otherwise).
4. **Certificate**, per pose: every solution reproduces the pose to
   :data:`dhkin.ik.general6r.ACCEPT_TOL` (1e-10 per metre of size), moved by at most
   :data:`STEP_LIMIT` from its nominal start and is not near-singular
   (:data:`SINGULAR_FACTOR`), no two converged to the same solution, the nominal pose
   is not singular, and no branch missing at the nominal arm comes
   within :data:`MARGIN_FACTOR` × the perturbation ε of the pose. ε is how far the
   true arm's pose is from the nominal arm's at the same q (position [m] + angle
   [rad]), measured once per robot on sampled configurations (:func:`_perturbation`,
   with a safety factor, and never above the worst-case bound
   :math:`\sum |\delta\ell| + (1 + \text{reach}) \sum |\delta\alpha|` over the snapped
   lengths ℓ and angles α, which it undercuts by 1.3–1.8×). Near a branch boundary the
   nominal arm has fewer solutions than the true one (a UR10 perturbed by 0.5 mm /
   1 mrad: 5 of 60 random poses, e.g. 2 against 0, 4 against 2). A pose that fails the
   certificate goes to the general 6R, batched on the subset: nothing is missed;
   :func:`handed_on` says which checks a pose failed (:data:`WHY`). Where numba is
   installed, steps 2–4 and the wrapping into the limits and ordering of the
   solutions are one compiled call (:func:`_solve_range`; batches of more than
   :data:`CHUNK` poses in chunks over the threads), with a Cholesky test of
   :math:`J^TJ - b^2 I` instead of an SVD.

The result's ``method`` says what happened; labels are the nominal arm's branch
labels (``"root k of m"`` for the poses of the general 6R).

Examples
--------
>>> from dhkin import models
>>> ur10 = models.ur10()
>>> joints = list(ur10.joints)
>>> joints[1] = joints[1].__class__(a=joints[1].a + 5e-4, alpha=1e-3)  # a2 + 0.5 mm, α2 1 mrad
>>> calibrated = ur10.replace(joints=tuple(joints))
>>> arm, what = nominal(calibrated)
>>> what
'UR type, snapped: α2 by 1.0e-03 rad'
>>> q = np.array([0.3, -1.1, 1.4, -0.6, 1.2, 0.4])
>>> result = calibrated.ik(calibrated.fk(q))
>>> result.method.startswith("closed-form on the nominal arm")
True
>>> bool(np.allclose(result.nearest(q), q, atol=1e-9))
True
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dhkin import _kernels
from dhkin._validate import as_near_values, as_transform
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik import general6r
from dhkin.ik.closed_form import label_names, plan_of
from dhkin.ik.polish import (
    compiled_running,
    newton_polish,
    polish_constants,
    polish_kernel,
    pose_distance,
)
from dhkin.ik.result import BranchTable, IKBatchResult, IKResult, ReasonTable, joint_distance
from dhkin.joints import Convention

if TYPE_CHECKING:
    from dhkin.ik.structure import Plan
    from dhkin.robot import Robot

__all__ = ["ANGLE_BOUND", "LENGTH_BOUND", "MARGIN_FACTOR", "SINGULAR_FACTOR", "STEP_LIMIT", "WHY",
           "Nominal", "applies", "handed_on", "nominal", "solve", "solve_valid"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

ANGLE_BOUND = 2e-2
"""Largest deviation [rad] of a twist from a multiple of π/2 that is snapped to it
(covers calibrations to 10 mrad with room)."""
LENGTH_BOUND = 2e-2
"""Largest length, as a fraction of the arm's size (its largest DH length), snapped to 0
(20 mm on a 1 m arm: covers calibrations to 2 mm with room)."""
MARGIN_FACTOR = 10.0
"""A missing nominal branch closer to the pose than this × the perturbation ε
(position [m] + angle [rad], :func:`_perturbation`) sends the pose to the general 6R.
Chosen from measurement: where the general 6R found a pair that the nominal arm misses,
the miss was up to 5.6 ε (UR5, UR10, PUMA 560, KR 16, IRB 140 perturbed by σ 0.5 mm /
1 mrad, 3 calibrations of each, 2,500 poses each)."""
STEP_LIMIT = 0.1
"""Largest move [rad or m, any joint] of a solution from its nominal start; a larger one
means an ill-conditioned (near-singular) solution, and the pose goes to the general 6R."""
SINGULAR_FACTOR = 1.5
"""A solution whose Jacobian's smallest singular value is below this × the perturbation
ε is near-singular within it (a stretched elbow and a shoulder boundary at once, s5 near
0): there the true arm can have more solutions than the nominal one without a nominal
branch missing nearby, and the pose goes to the general 6R. Chosen from measurement:
those poses had ratios up to 0.74 (the calibrations of :data:`MARGIN_FACTOR`; only the
PUMA 560 and the IRB 140 had any)."""
PERTURBATION_SAMPLES = 1024
"""Configurations sampled to measure the perturbation (:func:`_perturbation`)."""
PERTURBATION_SAFETY = 1.5
"""Factor on the largest sampled perturbation, for the configurations between samples."""
SEPARATION = 1e-6
"""Solutions of one pose closer than this in every joint converged to the same one."""

HALF_PI = 0.5 * np.pi
_NO_NEAR = np.zeros((1, 6))
"""The compiled tidy's ``near`` when there is none (read only with ``has_near``)."""


class Nominal(NamedTuple):
    """The structured arm nearest a calibrated one, and what was snapped."""

    robot: Robot
    """The nominal arm: the true one with the snapped DH constants (same base, tool, limits)."""
    description: str
    """Its closed-form family and each snapped constant with its deviation, e.g.
    ``"UR type, snapped: α2 by 1.0e-03 rad, a5 by 5.0e-04 m"``."""


class _Setup(NamedTuple):
    """What :func:`solve` needs of a robot, found once (:func:`_setup`)."""

    nominal: Nominal
    plan: Plan
    margin: float
    """The pose difference of the true and the nominal arm at the same q [m + rad]:
    :func:`_perturbation`."""
    size: float
    """The size [m] of the true arm's tolerances (:func:`dhkin.ik.general6r` ``_size``)."""
    compiled: tuple[int, FloatArray] | None
    """The nominal arm's compiled family code and constants, or None (NumPy path)."""
    names: tuple[tuple[str, str], ...]
    """The branch label pairs of the nominal arm's family, in bit order."""
    revolute: BoolArray
    """Which joints are revolute (compared modulo 2π)."""
    by_code: tuple[tuple[str, ...], ...]
    """The label tuple of every bit code of ``names``."""
    limits: tuple[FloatArray, FloatArray, bool]
    """The true arm's lower and upper joint limits (n,) and whether any is finite."""


def applies(robot: Robot) -> bool:
    """Whether ``robot`` is a calibrated arm that :func:`solve` takes: 6 joints, no exact
    closed form, and a structured nominal arm within the bounds (:func:`nominal`)."""
    return _setup(robot) is not None


def nominal(robot: Robot) -> Nominal | None:
    """The nearest structured arm of a calibrated ``robot`` and what was snapped, or None.

    None where the robot has not 6 joints, already has a closed form, or no snap within
    :data:`ANGLE_BOUND` and :data:`LENGTH_BOUND` gives one. Cached per robot.

    Examples
    --------
    >>> from dhkin import Robot, models
    >>> nominal(models.puma560()) is None  # exact: nothing to snap
    True
    >>> rows = models.puma560().table.copy()
    >>> rows[3, 1] += 2e-3  # α4 off by 2 mrad: axes 4 and 5 no longer perpendicular
    >>> arm, what = nominal(Robot.from_table(rows))
    >>> what
    'articulated arm (axes 2 ∥ 3) + spherical wrist, snapped: α4 by 2.0e-03 rad'
    """
    setup = _setup(robot)
    return None if setup is None else setup.nominal


_SETUPS: dict[int, tuple[Any, _Setup | None]] = {}


def _setup(robot: Robot) -> _Setup | None:
    """The set-up of ``robot`` (or None), cached by identity until the robot is collected."""
    entry = _SETUPS.get(id(robot))
    if entry is not None and entry[0]() is robot:
        return entry[1]
    setup = _build(robot)
    key = id(robot)
    _SETUPS[key] = (weakref.ref(robot), setup)
    weakref.finalize(robot, _SETUPS.pop, key, None)
    return setup


def _closed_form(robot: Robot) -> Plan | None:
    try:
        return plan_of(robot)
    except NoClosedFormError:
        return None


def _build(robot: Robot) -> _Setup | None:
    if robot.n != 6 or _closed_form(robot) is not None:
        return None
    table = np.asarray(robot.table, dtype=float)
    size = float(np.max(np.abs(table[:, [0, 2]]), initial=0.0))
    if size == 0.0:
        return None
    # every snap within the bounds: (row, column, deviation); columns a, alpha, d, theta
    snaps: list[tuple[int, int, float]] = []
    for i, kind in enumerate(robot.kinds):
        angles = (1, 3) if kind == "P" else (1,)
        lengths = (0, 2) if kind == "R" else (0,)
        for column in angles:
            deviation = table[i, column] - HALF_PI * np.round(table[i, column] / HALF_PI)
            if 0.0 < abs(deviation) <= ANGLE_BOUND:
                snaps.append((i, column, float(deviation)))
        for column in lengths:
            if 0.0 < abs(table[i, column]) <= LENGTH_BOUND * size:
                snaps.append((i, column, float(table[i, column])))
    if not snaps:
        return None
    chosen = list(snaps)
    candidate = _snapped(robot, table, chosen)
    plan = _closed_form(candidate)
    if plan is None:
        return None
    # undo the snaps that the same closed form does not need, largest deviation first
    for snap in sorted(snaps, key=lambda s: -abs(s[2]) * (1.0 if s[1] in (0, 2) else size)):
        trial = [s for s in chosen if s != snap]
        arm = _snapped(robot, table, trial)
        found = _closed_form(arm)
        if found is not None and (found.family, found.position, found.reversed) == (
                plan.family, plan.position, plan.reversed):
            chosen, candidate, plan = trial, arm, found
    names = _describe(robot, chosen)
    description = f"{_family(plan)}, snapped: {names}"
    bound = _worst_case(robot, table, chosen)
    margin = _perturbation(robot, candidate, bound)
    compiled = _compile(candidate, plan)
    labels = label_names(plan)  # the reference's, which the kernel's branch codes follow
    size_of_tolerances = general6r._plan(robot).size
    revolute = np.array([kind == "R" for kind in robot.kinds])
    by_code = tuple(tuple(pair[(code >> bit) & 1] for bit, pair in enumerate(labels))
                    for code in range(1 << len(labels)))
    low, high = (np.ascontiguousarray(limit, dtype=float) for limit in robot.qlim)
    limited = bool(np.any(np.isfinite(low) | np.isfinite(high)))
    return _Setup(Nominal(candidate, description), plan, margin, size_of_tolerances, compiled,
                  labels, revolute, by_code, (low, high, limited))


def _worst_case(robot: Robot, table: FloatArray, snaps: Sequence[tuple[int, int, float]]
                ) -> float:
    r"""A bound on :math:`|T_{true}(q) - T_{nominal}(q)|` [m + rad] over all q.

    :math:`\sum |\delta\ell| + (1 + \text{reach}) \sum |\delta\alpha|`, the sums over
    the snapped lengths ℓ and angles α; reach is the sum of the DH lengths and the tool's.
    """
    reach = float(np.sum(np.abs(table[:, [0, 2]])) + np.linalg.norm(robot.tool[:3, 3]))
    return sum(abs(d) for _, c, d in snaps if c in (0, 2)) + (1.0 + reach) * sum(
        abs(d) for _, c, d in snaps if c in (1, 3))


def _perturbation(robot: Robot, arm: Robot, bound: float) -> float:
    """How far the true arm's pose is from the nominal arm's at the same q [m + rad].

    The largest :func:`~dhkin.ik.polish.pose_distance` over :data:`PERTURBATION_SAMPLES`
    configurations (revolute joints uniform over a turn, whatever their limits: the
    solutions outside them are certified too; prismatic ones in their limits, or over
    ±the arm's size), times :data:`PERTURBATION_SAFETY`, and never
    above the worst-case ``bound`` (:func:`_worst_case`), which it undercuts by 1.3–1.8×
    on the arms measured (UR10, PUMA 560, KR 16 at σ 0.5 mm / 1 mrad): the errors of a
    calibration do not all add up at any one configuration.
    """
    rng = np.random.default_rng(0)
    low, high = (np.asarray(limit, dtype=float) for limit in robot.qlim)
    revolute = np.array([kind == "R" for kind in robot.kinds])
    size = float(np.max(np.abs(np.asarray(robot.table)[:, [0, 2]])))
    low = np.where(revolute, -np.pi, np.where(np.isfinite(low), low, -size))
    high = np.where(revolute, np.pi, np.where(np.isfinite(high), high, size))
    q = low + (high - low) * rng.random((PERTURBATION_SAMPLES, robot.n))
    sampled = float(np.max(pose_distance(robot.fk(q), arm.fk(q))))
    return min(bound, PERTURBATION_SAFETY * sampled)


def _family(plan: Plan) -> str:
    if plan.family == "three-parallel":
        return "UR type"
    return plan.description


def _snapped(robot: Robot, table: FloatArray, snaps: Sequence[tuple[int, int, float]]) -> Robot:
    """``robot`` with the snapped constants: angles to the multiple of π/2, lengths to 0."""
    rows = table.copy()
    for i, column, deviation in snaps:
        rows[i, column] -= deviation
    joints = []
    for joint, row in zip(robot.joints, rows, strict=True):
        fields = {name: getattr(joint, name) for name in joint.__slots__}
        fields.update(a=float(row[0]), alpha=float(row[1]))
        if joint.kind == "R":
            fields["d"] = float(row[2])
        else:
            fields["theta"] = float(row[3])
        joints.append(type(joint)(**fields))
    return robot.replace(joints=tuple(joints))


def _describe(robot: Robot, snaps: Sequence[tuple[int, int, float]]) -> str:
    """``"α2 by 1.0e-03 rad, a5 by 5.0e-04 m"``: DH names as in the robot's convention."""
    modified = robot.convention is Convention.MODIFIED
    parts = []
    for i, column, deviation in sorted(snaps):
        symbol = "aαdθ"[column]
        index = i if modified and column in (0, 1) else i + 1  # Craig: a_{i-1}, α_{i-1}
        unit = "m" if column in (0, 2) else "rad"
        parts.append(f"{symbol}{index} by {abs(deviation):.1e} {unit}")
    return ", ".join(parts)


def _compile(arm: Robot, plan: Plan) -> tuple[int, FloatArray] | None:
    """The compiled family and constants of the nominal arm, or None (NumPy path)."""
    from dhkin.ik.closed_form import compiled as _fast

    code = _fast.family_code(plan)
    if code is None or _raw_kernel() is None:
        return None
    return code, _fast.constants(plan, np.asarray(arm.qlim))


# ---------------------------------------------------------------------- raw candidates


def _raw_range(family: int, c: Any, T: Any, q_near: Any, has_near: bool, cand: Any,
               valid: Any, codes: Any, delicate: Any) -> None:  # pragma: no cover - numba
    """Every branch of every pose, also those that do not exist (clamped): _fast's kernel."""
    q_ref = np.zeros(6)
    for n in range(T.shape[0]):
        if has_near:
            for j in range(6):
                q_ref[j] = q_near[n, j]
        delicate[n] = _candidates(family, c, T, n, q_ref, cand[n], valid[n], codes[n])


_candidates: Any = None
_raw_state: dict[str, Any] = {}


def _raw_kernel() -> Any:
    """The compiled raw-candidate loop, or None without numba."""
    if "kernel" in _raw_state:
        return _raw_state["kernel"]
    from dhkin.ik.closed_form import compiled as _fast

    numba = _kernels.numba_module()
    compiled = None
    if numba is not None and _fast.kernel() is not None:
        global _candidates
        _candidates = _fast._candidates  # compiled by _fast.kernel()
        compiled = numba.njit(cache=True, nogil=True)(_raw_range)
    _raw_state["kernel"] = compiled
    return compiled


def _raw(setup: _Setup, T: FloatArray, near: FloatArray | None) -> tuple[
        FloatArray, BoolArray, npt.NDArray[np.int64], BoolArray]:
    """Nominal candidates (N, m, 6), valid (N, m), codes (N, m), delicate (N,)."""
    N = T.shape[0]
    if setup.compiled is not None:
        code, constants = setup.compiled
        cand = np.full((N, 8, 6), np.nan)
        valid = np.zeros((N, 8), dtype=np.bool_)
        codes = np.zeros((N, 8), dtype=np.int64)
        delicate = np.zeros(N, dtype=np.bool_)
        has_near = near is not None
        _raw_kernel()(code, constants, np.ascontiguousarray(T),
                      np.ascontiguousarray(near) if has_near else np.zeros((1, 6)), has_near,
                      cand, valid, codes, delicate)
        return cand, valid, codes, delicate
    from dhkin.ik.closed_form.reference import candidates

    found = candidates(setup.plan, T, near if near is not None else np.zeros((N, 6)))
    delicate = np.zeros(N, dtype=bool)
    for note in found.singular:
        delicate |= note.mask
    return found.q, found.valid.copy(), found.branch_codes(), delicate


# ---------------------------------------------------------------------- solving


def solve(
    robot: Robot,
    T: npt.ArrayLike,
    *,
    q_near: npt.ArrayLike | None = None,
    limits: bool = True,
) -> IKResult | IKBatchResult:
    """Every solution of ``robot.fk(q) = T`` for a calibrated 6-joint arm (4.2).

    The nominal arm's closed form carried onto the true arm by Newton and certified
    per pose; uncertified poses are solved by :func:`dhkin.ik.general6r.solve`
    (module docstring). Parameters and results as :func:`dhkin.ik.general6r.solve`.

    Raises
    ------
    DHKinError
        ``robot`` is not a calibrated arm (:func:`applies`), or ``q_near`` has the
        wrong shape.
    InvalidPoseError
        ``T`` is not a rigid transform.
    """
    T = as_transform(T)
    if T.ndim not in (2, 3):
        raise DHKinError(f"`T` must have shape (4, 4) or (N, 4, 4), got {T.shape}.")
    return solve_valid(robot, T, q_near, limits)


def solve_valid(robot: Robot, T: FloatArray, q_near: Any, limits: bool
                ) -> IKResult | IKBatchResult:
    """:func:`solve` for a validated ``T`` (4, 4) or (N, 4, 4) (what ``dhkin.ik.solve`` calls)."""
    setup = _setup(robot)
    if setup is None:
        raise DHKinError("the robot is not a calibrated arm near a structured one: "
                         "it has an exact closed form, or no snap within the bounds gives one.")
    single = T.ndim == 2
    poses = T[None] if single else T
    N = poses.shape[0]
    near = as_near_values(q_near, 6, N)
    solved = _solved(robot, setup, poses, near, limits)
    if solved is not None:  # the whole pass compiled: _solve_range
        q, error, within, keep, codes, count, valid, why, missed = solved
        handed = np.flatnonzero(why)
    else:
        cand, valid, codes, delicate = _raw(setup, poses, near)
        x, error, why, missed = _carry(robot, setup, poses, cand, valid, delicate)
        handed = np.flatnonzero(why)
    method = f"closed-form on the nominal arm ({setup.nominal.description}) + Newton"
    if single and handed.size:
        result = general6r.solve(robot, T, q_near=q_near, limits=limits)
        assert isinstance(result, IKResult)
        return dataclasses.replace(
            result, method=f"{general6r.METHOD} (calibrated arm near a branch boundary of its "
                           f"nominal arm: {setup.nominal.description})")
    if solved is None:
        q, error, within, keep, codes = _tidy(robot, setup, x, error, valid & (why == 0)[:, None],
                                              codes, near, limits)
        count = keep.sum(axis=1)
    if single:
        m = int(count[0])
        labels = tuple(map(setup.by_code.__getitem__, codes[0, :m].tolist()))
        return IKResult(q=q[0, :m], branches=labels, method=method,
                        reason=_reason(valid[0], count[0], missed[0]), error=error[0, :m],
                        within_limits=within[0, :m], owned=True)
    singular = np.zeros(N, dtype=bool)
    reasons: Any = ReasonTable(
        count == 0, lambda k: _reason(valid[k], int(count[k]), float(missed[k])))
    if handed.size:
        method += f"; {handed.size} of {N} poses by the general 6R"
        other = general6r.solve(robot, poses[handed], q_near=None if near is None
                                else near[handed], limits=limits)
        assert isinstance(other, IKBatchResult)
        width = max(q.shape[1], other.q.shape[1])
        q, error, within, keep, codes = (_widen(a, width, f) for a, f in (
            (q, np.nan), (error, np.nan), (within, False), (keep, False), (codes, 0)))
        m = other.q.shape[1]
        q[handed] = np.nan
        q[handed, :m] = other.q
        error[handed] = np.nan
        error[handed, :m] = other.error
        within[handed] = False
        within[handed, :m] = other.within_limits
        keep[handed] = False
        keep[handed, :m] = other.valid
        codes[handed] = 0
        assert isinstance(other.branches, BranchTable)
        codes[handed, :m] = other.branches.codes
        singular[handed] = other.singular
        reasons = _merged_reasons(reasons, other.reason, handed, N)
    return IKBatchResult(
        q=q, valid=keep, branches=_Labels(codes, keep, setup.names), method=method,
        singular=singular, reason=reasons, error=error, within_limits=within, owned=True)


WHY = ("nominal pose singular", "Newton did not converge", "Newton moved too far",
       "near-singular solution", "two solutions converged together",
       "a missing nominal branch comes near")
"""Why a pose is handed to the general 6R: bit k of :func:`_carry`'s ``why`` is ``WHY[k]``
(the certificate's checks in the module docstring's order)."""
DELICATE, UNCONVERGED, FAR, ILL, TOGETHER, NEAR_MISS = (1 << k for k in range(len(WHY)))


def handed_on(robot: Robot, T: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Why each pose of ``T`` (4, 4) or (N, 4, 4) would go to the general 6R: a bit mask
    (N,) of :data:`WHY`, 0 where the carried nominal solutions are certified.

    Raises
    ------
    DHKinError
        ``robot`` is not a calibrated arm (:func:`applies`).
    """
    setup = _setup(robot)
    if setup is None:
        raise DHKinError("the robot is not a calibrated arm near a structured one: "
                         "it has an exact closed form, or no snap within the bounds gives one.")
    poses = as_transform(T).reshape(-1, 4, 4)
    cand, valid, _codes, delicate = _raw(setup, poses, None)
    return _carry(robot, setup, poses, cand, valid, delicate)[2]


def _carry(robot: Robot, setup: _Setup, T: FloatArray, cand: FloatArray, valid: BoolArray,
           delicate: BoolArray) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64],
                                         FloatArray]:
    """Newton from the nominal solutions on the true arm: x (N, m, 6), pose error (N, m),
    why (N,) and missed (N,); ``valid`` loses the rows that are not finite (in place).

    ``why`` is the bit mask of the failed checks (:data:`WHY`), 0 for a certified pose;
    ``missed`` is how far the closest missing branch of the nominal arm misses the pose
    (inf where none is missing). One compiled pass where numba is installed
    (:func:`_carry_range`), else :func:`_carry_numpy`.
    """
    kernel = _carry_kernel()
    if kernel is None:
        return _carry_numpy(robot, setup, T, cand, valid, delicate)
    true, arm = polish_constants(robot), polish_constants(setup.nominal.robot)
    N, m, n = cand.shape
    x = np.empty((N, m, n))
    errors = np.empty((N, m))
    why = np.empty(N, dtype=np.int64)
    missed = np.empty(N)
    bound = SINGULAR_FACTOR * setup.margin
    kernel(np.ascontiguousarray(T), np.ascontiguousarray(cand), valid, delicate,
           true.links, true.kinds, true.modified, true.base, true.tool,
           arm.links, arm.kinds, arm.modified, arm.base, arm.tool, setup.revolute,
           general6r.NEWTON_STEPS, general6r.CONVERGED_TOL * setup.size, general6r.STALL_STEPS,
           general6r.STALL_RATIO, general6r.NEWTON_DAMPING, general6r.ACCEPT_TOL * setup.size,
           STEP_LIMIT, bound * bound, SEPARATION, MARGIN_FACTOR * setup.margin,
           x, errors, why, missed)
    return x, errors, why, missed


def _carry_numpy(robot: Robot, setup: _Setup, T: FloatArray, cand: FloatArray,
                 valid: BoolArray, delicate: BoolArray) -> tuple[
        FloatArray, FloatArray, npt.NDArray[np.int64], FloatArray]:
    """:func:`_carry` in NumPy (the general 6R's polish where numba is missing)."""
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
    well[near] = _well_conditioned(jacobians[near], SINGULAR_FACTOR * setup.margin)

    def some(rows: BoolArray) -> npt.NDArray[np.int64]:
        return (np.bincount(pose_index[rows], minlength=N) > 0).astype(np.int64)

    why = (delicate.astype(np.int64) * DELICATE + some(~converged) * UNCONVERGED
           + some(converged & ~near) * FAR + some(near & ~well) * ILL)
    x = np.full_like(cand, np.nan)
    x[pose_index, slot] = moved
    errors = np.full(valid.shape, np.inf)
    errors[pose_index, slot] = error
    # two rows of one pose that converged to one solution
    why += _converged_together(x, valid, setup.revolute).astype(np.int64) * TOGETHER
    # the branches that do not exist at the nominal arm: how closely they miss the pose
    missed = np.full(N, np.inf)
    absent = ~valid & finite
    if np.any(absent):
        pose_absent, slot_absent = np.nonzero(absent)
        miss = np.full(absent.shape, np.inf)
        miss[pose_absent, slot_absent] = _miss(setup.nominal.robot, T[pose_absent],
                                               cand[pose_absent, slot_absent])
        missed = miss.min(axis=1)
    why += (missed <= MARGIN_FACTOR * setup.margin).astype(np.int64) * NEAR_MISS
    return x, errors, why, missed


def _carry_range(T: Any, cand: Any, valid: Any, delicate: Any, links: Any, kinds: Any,
                 modified: bool, base: Any, tool: Any, nominal_links: Any, nominal_kinds: Any,
                 nominal_modified: bool, nominal_base: Any, nominal_tool: Any, revolute: Any,
                 steps: int, converged: float, stall_steps: int, stall_ratio: float,
                 damping: float, accept: float, step_limit: float, bound_sq: float,
                 separation: float, near_miss: float, x: Any, errors: Any, why: Any,
                 missed: Any) -> None:  # pragma: no cover - numba
    """:func:`_carry_numpy`, pose after pose: numeric's compiled polish per row, the
    Cholesky and duplicate tests of :func:`_psd_range` and :func:`_together_range`."""
    N, m, n = cand.shape
    target = np.empty((1, 4, 4))
    row = np.empty((1, n))
    found = np.empty(1)
    jacobian = np.empty((1, 6, n))
    conditioned = np.empty(1, dtype=np.bool_)
    together = np.empty(1, dtype=np.bool_)
    for k in range(N):
        for i in range(4):
            for j in range(4):
                target[0, i, j] = T[k, i, j]
        bits = 1 if delicate[k] else 0
        closest = np.inf
        for s in range(m):
            finite = True
            for j in range(n):
                finite = finite and cand[k, s, j] - cand[k, s, j] == 0.0
            valid[k, s] = valid[k, s] and finite
            errors[k, s] = np.inf
            for j in range(n):
                row[0, j] = cand[k, s, j]
                x[k, s, j] = np.nan
            if not finite:
                continue
            if not valid[k, s]:  # a branch missing at the nominal arm: its closest approach
                _polish(target, row, nominal_links, nominal_kinds, nominal_modified,
                        nominal_base, nominal_tool, 0, 0.0, 0, 1.0, damping, found, jacobian)
                closest = min(closest, found[0])
                continue
            _polish(target, row, links, kinds, modified, base, tool, steps, converged,
                    stall_steps, stall_ratio, damping, found, jacobian)
            step = 0.0
            for j in range(n):
                x[k, s, j] = row[0, j]
                step = max(step, abs(row[0, j] - cand[k, s, j]))
            errors[k, s] = found[0]
            if not found[0] < accept:
                bits |= 2
            elif not step <= step_limit:
                bits |= 4
            else:
                _psd(jacobian, bound_sq, conditioned)
                if not conditioned[0]:
                    bits |= 8
        _together(x[k:k + 1], valid[k:k + 1], revolute, separation, together)
        if together[0]:
            bits |= 16
        if closest <= near_miss:
            bits |= 32
        why[k] = bits
        missed[k] = closest


def _solved(robot: Robot, setup: _Setup, T: FloatArray, near: FloatArray | None,
            limits: bool) -> tuple[Any, ...] | None:
    """:func:`_raw`, :func:`_carry` and :func:`_tidy` (of the certified poses) in one compiled
    call (:func:`_solve_range`): q, error, within limits, valid, codes (N, w), count (N,),
    the nominal valid (N, 8), why (N,), missed (N,); None where a part is not compiled."""
    kernel = _solve_kernel() if setup.compiled is not None else None
    if kernel is None:
        return None
    true, arm = polish_constants(robot), polish_constants(setup.nominal.robot)
    code, constants = setup.compiled  # type: ignore[misc]
    low, high, limited = setup.limits
    bound = SINGULAR_FACTOR * setup.margin
    out = kernel[T.shape[0] > CHUNK](code, constants, np.ascontiguousarray(T),
                 _NO_NEAR if near is None else np.ascontiguousarray(near), near is not None,
                 true.links, true.kinds, true.modified, true.base, true.tool,
                 arm.links, arm.kinds, arm.modified, arm.base, arm.tool, setup.revolute,
                 general6r.NEWTON_STEPS, general6r.CONVERGED_TOL * setup.size,
                 general6r.STALL_STEPS, general6r.STALL_RATIO, general6r.NEWTON_DAMPING,
                 general6r.ACCEPT_TOL * setup.size, STEP_LIMIT, bound * bound, SEPARATION,
                 MARGIN_FACTOR * setup.margin, limits, low, high, limited)
    q, error, inside, keep, codes, count, valid, why, missed = out
    width = int(count.max(initial=0))
    return (q[:, :width], error[:, :width], inside[:, :width], keep[:, :width],
            codes[:, :width], count, valid, why, missed)


def _solve_range(family: int, c: Any, T: Any, near: Any, has_near: bool, links: Any,
                 kinds: Any, modified: bool, base: Any, tool: Any, nominal_links: Any,
                 nominal_kinds: Any, nominal_modified: bool, nominal_base: Any,
                 nominal_tool: Any, revolute: Any, steps: int, converged: float,
                 stall_steps: int, stall_ratio: float, damping: float, accept: float,
                 step_limit: float, bound_sq: float, separation: float, near_miss: float,
                 limits: bool, low: Any, high: Any,
                 limited: bool) -> Any:  # pragma: no cover - numba
    """:func:`_raw_range`, :func:`_carry_range` and :func:`_tidy_range` in one call."""
    N = T.shape[0]
    cand = np.full((N, 8, 6), np.nan)
    valid = np.zeros((N, 8), dtype=np.bool_)
    codes = np.zeros((N, 8), dtype=np.int64)
    delicate = np.zeros(N, dtype=np.bool_)
    _raw_nb(family, c, T, near, has_near, cand, valid, codes, delicate)
    x, errors = np.empty((N, 8, 6)), np.empty((N, 8))
    why, missed = np.empty(N, dtype=np.int64), np.empty(N)
    _carry_nb(T, cand, valid, delicate, links, kinds, modified, base, tool, nominal_links,
              nominal_kinds, nominal_modified, nominal_base, nominal_tool, revolute, steps,
              converged, stall_steps, stall_ratio, damping, accept, step_limit, bound_sq,
              separation, near_miss, x, errors, why, missed)
    certified = valid.copy()
    for k in range(N):
        if why[k] != 0:
            for s in range(8):
                certified[k, s] = False
    out_q, out_error = np.empty((N, 8, 6)), np.empty((N, 8))
    out_inside, out_keep = np.empty((N, 8), dtype=np.bool_), np.empty((N, 8), dtype=np.bool_)
    out_codes, count = np.empty((N, 8), dtype=np.int64), np.empty(N, dtype=np.int64)
    _tidy_nb(x, errors, certified, codes, near, has_near, limits, revolute, low, high, limited,
             out_q, out_error, out_inside, out_keep, out_codes, count)
    return out_q, out_error, out_inside, out_keep, out_codes, count, valid, why, missed


CHUNK = 256
"""Poses per task of the parallel batch loop (:func:`_solve_batch`), as the closed form's."""


def _solve_batch(family: int, c: Any, T: Any, near: Any, has_near: bool, links: Any,
                 kinds: Any, modified: bool, base: Any, tool: Any, nominal_links: Any,
                 nominal_kinds: Any, nominal_modified: bool, nominal_base: Any,
                 nominal_tool: Any, revolute: Any, steps: int, converged: float,
                 stall_steps: int, stall_ratio: float, damping: float, accept: float,
                 step_limit: float, bound_sq: float, separation: float, near_miss: float,
                 limits: bool, low: Any, high: Any,
                 limited: bool) -> Any:  # pragma: no cover - numba
    """:func:`_solve_range` in chunks of :data:`CHUNK` poses spread over the threads."""
    N = T.shape[0]
    out_q, out_error = np.empty((N, 8, 6)), np.empty((N, 8))
    out_inside, out_keep = np.empty((N, 8), dtype=np.bool_), np.empty((N, 8), dtype=np.bool_)
    out_codes, count = np.empty((N, 8), dtype=np.int64), np.empty(N, dtype=np.int64)
    valid, why = np.empty((N, 8), dtype=np.bool_), np.empty(N, dtype=np.int64)
    missed = np.empty(N)
    chunks = (N + CHUNK - 1) // CHUNK
    for k in prange(chunks):
        a, b = k * CHUNK, min(N, (k + 1) * CHUNK)
        part = _solve_nb(family, c, T[a:b], near[a:b] if has_near else near, has_near, links,
                         kinds, modified, base, tool, nominal_links, nominal_kinds,
                         nominal_modified, nominal_base, nominal_tool, revolute, steps,
                         converged, stall_steps, stall_ratio, damping, accept, step_limit,
                         bound_sq, separation, near_miss, limits, low, high, limited)
        out_q[a:b], out_error[a:b], out_inside[a:b], out_keep[a:b] = part[0], part[1], part[2], \
            part[3]
        out_codes[a:b], count[a:b], valid[a:b], why[a:b], missed[a:b] = part[4], part[5], \
            part[6], part[7], part[8]
    return out_q, out_error, out_inside, out_keep, out_codes, count, valid, why, missed


prange = range  # numba.prange once compiled
_raw_nb: Any = None
_carry_nb: Any = None
_tidy_nb: Any = None
_solve_nb: Any = None


def _solve_kernel() -> Any:
    """The compiled :func:`_solve_range` and :func:`_solve_batch` (indexed by "more than
    :data:`CHUNK` poses"), or None (as :func:`_carry_kernel`)."""
    if "solve" in _raw_state:
        return _raw_state["solve"]
    carry = _carry_kernel()
    if carry is None:
        return None  # not decided while no compiled kernel runs yet
    global _raw_nb, _carry_nb, _tidy_nb, _solve_nb, prange
    numba = _kernels.numba_module()
    _raw_nb, _carry_nb, _tidy_nb = _raw_kernel(), carry, _check_kernels()[2]
    _solve_nb = numba.njit(cache=True, nogil=True)(_solve_range)
    prange = numba.prange
    compiled = (_solve_nb, numba.njit(cache=True, nogil=True, parallel=True)(_solve_batch))
    _raw_state["solve"] = compiled
    return compiled


_psd: Any = None
_together: Any = None
_polish: Any = None


def _carry_kernel() -> Any:
    """The compiled :func:`_carry_range`, or None (no numba, or no compiled kernels yet in
    this process: as :func:`dhkin.ik.numeric.newton_polish`)."""
    if "carry" in _raw_state:
        return _raw_state["carry"]
    if not any(map(_kernels.ready, ("numeric", "general-6r", "closed-form"))):
        return None
    checks = _check_kernels()
    compiled = None
    if checks is not None and polish_kernel() is not None:
        global _psd, _together, _polish
        _psd, _together = checks[0], checks[1]
        _polish = polish_kernel()
        compiled = _kernels.numba_module().njit(cache=True, nogil=True)(_carry_range)
    _raw_state["carry"] = compiled
    return compiled


def _miss(arm: Robot, T: FloatArray, q: FloatArray) -> FloatArray:
    """Pose error [m + rad] of ``arm`` at each row of ``q`` (K, 6) against ``T`` (K, 4, 4):
    the compiled evaluation of :func:`~dhkin.ik.polish.newton_polish` (no step) where it
    runs, else :func:`~dhkin.ik.polish.pose_distance` of the forward kinematics."""
    if compiled_running():
        return newton_polish(arm, T, q, steps=0, converged=0.0, stall_steps=0,
                             stall_ratio=1.0, damping=general6r.NEWTON_DAMPING)[1]
    return pose_distance(arm.fk(q), T)


def _well_conditioned(J: FloatArray, bound: float) -> BoolArray:
    """Whether the smallest singular value of each J (K, 6, 6) is at least ``bound``.

    σ_min(J) ≥ b exactly when JᵀJ − b²I is positive semidefinite: a Cholesky
    factorization per matrix (compiled where numba is installed), not an SVD.
    """
    if J.shape[0] == 0:
        return np.ones(0, dtype=bool)
    checks = _check_kernels()
    if checks is not None:
        out = np.empty(J.shape[0], dtype=np.bool_)
        checks[0](np.ascontiguousarray(J), bound * bound, out)
        return out
    return np.linalg.svd(J, compute_uv=False)[:, -1] >= bound


def _converged_together(x: FloatArray, valid: BoolArray, revolute: BoolArray) -> BoolArray:
    """Poses (N,) with two valid rows of ``x`` (N, m, 6) within :data:`SEPARATION` in every
    joint (revolute joints modulo 2π): two nominal solutions carried onto one."""
    checks = _check_kernels()
    if checks is not None:
        out = np.empty(x.shape[0], dtype=np.bool_)
        checks[1](np.ascontiguousarray(x), np.ascontiguousarray(valid), revolute, SEPARATION,
                  out)
        return out
    m = x.shape[1]
    gap = x[:, :, None, :] - x[:, None, :, :]
    gap = np.where(revolute, np.abs(gap - 2.0 * np.pi * np.round(gap / (2.0 * np.pi))),
                   np.abs(gap))
    same = np.all(gap < SEPARATION, axis=-1) & valid[:, :, None] & valid[:, None, :]
    same &= ~np.eye(m, dtype=bool)
    return np.asarray(np.any(same, axis=(1, 2)))


def _psd_range(J: Any, bound_sq: float, out: Any) -> None:  # pragma: no cover - numba
    """out[k]: JᵀJ − bound_sq·I of J[k] is positive semidefinite (Cholesky, in place)."""
    n = J.shape[2]
    A = np.empty((n, n))
    for k in range(J.shape[0]):
        for i in range(n):
            for j in range(i + 1):
                total = 0.0
                for r in range(J.shape[1]):
                    total += J[k, r, i] * J[k, r, j]
                A[i, j] = total
            A[i, i] -= bound_sq
        ok = True
        for j in range(n):
            diagonal = A[j, j]
            for p in range(j):
                diagonal -= A[j, p] * A[j, p]
            if not diagonal > 0.0:
                ok = False
                break
            A[j, j] = np.sqrt(diagonal)
            for i in range(j + 1, n):
                total = A[i, j]
                for p in range(j):
                    total -= A[i, p] * A[j, p]
                A[i, j] = total / A[j, j]
        out[k] = ok


def _together_range(x: Any, valid: Any, revolute: Any, separation: float,
                    out: Any) -> None:  # pragma: no cover - numba
    """out[n]: two valid rows of x[n] closer than ``separation`` in every joint."""
    N, m, n = x.shape
    two_pi = 2.0 * np.pi
    for k in range(N):
        found = False
        for a in range(m):
            if not valid[k, a] or found:
                continue
            for b in range(a + 1, m):
                if not valid[k, b]:
                    continue
                close = True
                for j in range(n):
                    d = x[k, a, j] - x[k, b, j]
                    if revolute[j]:
                        d -= two_pi * np.round(d / two_pi)
                    if not abs(d) < separation:
                        close = False
                        break
                if close:
                    found = True
                    break
        out[k] = found


def _tidy_range(x: Any, error: Any, valid: Any, codes: Any, near: Any, has_near: bool,
                limits: bool, revolute: Any, low: Any, high: Any, limited: bool, out_q: Any,
                out_error: Any, out_inside: Any, out_keep: Any, out_codes: Any,
                count: Any) -> None:  # pragma: no cover - numba
    """:func:`_tidy`, pose after pose: general6r._wrap, the limits, a stable sort by key."""
    N, m, n = x.shape
    two_pi = 2.0 * np.pi
    q = np.empty((m, n))
    key = np.empty(m)
    inside = np.empty(m, dtype=np.bool_)
    for k in range(N):
        for s in range(m):
            ins = True
            for j in range(n):
                value = x[k, s, j] if valid[k, s] else 0.0
                if revolute[j]:
                    wrapped = np.pi - (np.pi - value) % two_pi
                    best = wrapped
                    if limited:
                        for turn in (0.0, two_pi, -two_pi):
                            shifted = wrapped + turn
                            if low[j] <= shifted <= high[j]:
                                best = shifted
                                break
                    value = best
                q[s, j] = value
                if not (low[j] <= value <= high[j]):
                    ins = False
            inside[s] = valid[k, s] and ins
            kept = inside[s] if limits else valid[k, s]
            if not kept:
                key[s] = np.inf
            elif has_near:
                total = 0.0
                for j in range(n):
                    total += (q[s, j] - near[k, j]) ** 2
                key[s] = np.sqrt(total)
            else:
                key[s] = s
        used = 0
        for _ in range(m):
            chosen = -1
            for s in range(m):  # the smallest key, the first of equal ones (stable)
                if key[s] < np.inf and (chosen < 0 or key[s] < key[chosen]):
                    chosen = s
            if chosen < 0:
                break
            for j in range(n):
                out_q[k, used, j] = q[chosen, j]
            out_error[k, used] = error[k, chosen]
            out_inside[k, used] = inside[chosen]
            out_keep[k, used] = True
            out_codes[k, used] = codes[k, chosen]
            key[chosen] = np.inf
            used += 1
        count[k] = used
        for s in range(used, m):
            for j in range(n):
                out_q[k, s, j] = np.nan
            out_error[k, s] = np.nan
            out_inside[k, s] = False
            out_keep[k, s] = False
            out_codes[k, s] = codes[k, s]


def _check_kernels() -> Any:
    """The compiled certificate checks (Cholesky test, duplicate test) and :func:`_tidy`,
    or None."""
    if "checks" in _raw_state:
        return _raw_state["checks"]
    numba = _kernels.numba_module() if _raw_kernel() is not None else None
    compiled = None
    if numba is not None:
        compiled = (numba.njit(cache=True, nogil=True)(_psd_range),
                    numba.njit(cache=True, nogil=True)(_together_range),
                    numba.njit(cache=True, nogil=True)(_tidy_range))
    _raw_state["checks"] = compiled
    return compiled


def _tidy(robot: Robot, setup: _Setup, x: FloatArray, error: FloatArray, valid: BoolArray,
          codes: npt.NDArray[np.int64], near: FloatArray | None, limits: bool) -> tuple[
        FloatArray, FloatArray, BoolArray, BoolArray, npt.NDArray[np.int64]]:
    """Wrap into the limits, drop (``limits``) and order (by ``near``, else by branch):
    q (N, w, 6), error (N, w), within limits (N, w), valid (N, w), codes (N, w)."""
    N, m, n = x.shape
    checks = _check_kernels()
    if checks is not None:  # the same, compiled: one pass per pose
        low, high, limited = setup.limits
        out_q, out_error = np.empty((N, m, n)), np.empty((N, m))
        out_inside, out_keep = np.empty((N, m), dtype=np.bool_), np.empty((N, m), dtype=np.bool_)
        out_codes = np.empty((N, m), dtype=np.int64)
        count = np.empty(N, dtype=np.int64)
        checks[2](x, error, valid, codes, _NO_NEAR if near is None else np.ascontiguousarray(near),
                  near is not None, limits, setup.revolute, low, high, limited, out_q, out_error,
                  out_inside, out_keep, out_codes, count)
        width = int(count.max(initial=0))
        return (out_q[:, :width], out_error[:, :width], out_inside[:, :width],
                out_keep[:, :width], out_codes[:, :width])
    q = general6r._wrap(robot, np.where(valid[..., None], x, 0.0))
    low, high = robot.qlim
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


def _widen(array: npt.NDArray[Any], width: int, fill: Any) -> npt.NDArray[Any]:
    extra = width - array.shape[1]
    if extra <= 0:
        return array.copy()
    pad = np.full((array.shape[0], extra, *array.shape[2:]), fill, dtype=array.dtype)
    return np.concatenate([array, pad], axis=1)


def _reason(valid: BoolArray, count: int, missed: float) -> str:
    if count > 0:
        return ""
    if not np.any(valid):
        return ("unreachable: no branch of the nominal arm's closed form has a solution, "
                f"the closest misses the pose by {missed:.3g} (position [m] + orientation "
                "[rad]), beyond the calibration's margin")
    return general6r.REASONS[2] % int(np.count_nonzero(valid))


def _merged_reasons(reasons: Sequence[str], other: Sequence[str], rows: npt.NDArray[np.intp],
                    N: int) -> ReasonTable:
    """The reasons of N poses, of which ``rows`` were solved by the general 6R (``other``)."""
    position = np.full(N, -1)
    position[rows] = np.arange(rows.size)
    return ReasonTable(_due(reasons, other, position),
                       lambda k: reasons[k] if position[k] < 0 else other[int(position[k])])


def _due(reasons: Sequence[str], other: Sequence[str], position: npt.NDArray[np.intp]) -> BoolArray:
    """Which poses have a reason: the calibrated path's, or the general 6R's for its rows."""
    due = np.asarray(reasons.due if isinstance(reasons, ReasonTable) else
                     [bool(text) for text in reasons], dtype=bool).copy()
    mine = np.flatnonzero(position >= 0)
    if isinstance(other, ReasonTable):
        due[mine] = other.due
    else:
        due[mine] = [bool(text) for text in other]
    return due


class _Labels(BranchTable):
    """The nominal arm's branch labels; codes from 64 on are the general 6R's roots."""

    def labels(self, code: int) -> tuple[str, ...]:
        """The labels of one code."""
        if code >= 64:
            return (f"root {code >> 6} of {code & 63}",)
        return super().labels(code)
