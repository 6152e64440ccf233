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
   (:func:`dhkin.ik.polish.newton_polish` in NumPy; where numba is installed its
   iteration specialised to a 6-joint chain, :func:`dhkin.ik.calibrated.compiled._carry_rows`:
   the same stopping rules, tolerances and certificate, 2.8 µs per solution instead of
   the shared kernel's 5.2, the conditioning test included).
4. **Certificate**, per pose: every solution reproduces the pose to
   :data:`dhkin.ik.general6r.ACCEPT_TOL` (1e-10 per metre of size), moved by at most
   :data:`STEP_LIMIT` from its nominal start and is not near-singular
   (σ_min of its Jacobian at least :data:`SINGULAR_FACTOR` × ε, or × its local margin
   δ(x) + :data:`~dhkin.ik.calibrated.reference.MARGIN_RADIUS` × ε where that is less:
   the argument of the missing branches below, at the solution x),
   no two converged to the same solution, the nominal pose
   is not singular, and no branch missing at the nominal arm comes within its own margin
   of the pose (below). ε is how far the true arm's pose is from the nominal arm's at the
   same q (position [m] + angle [rad]), measured once per robot on sampled
   configurations (:func:`_perturbation`, with a safety factor, and never above the
   worst-case bound :math:`\sum |\delta\ell| + (1 + \text{reach}) \sum |\delta\alpha|`
   over the snapped lengths ℓ and angles α, which it undercuts by 1.3–1.8×). Near a
   branch boundary the nominal arm has fewer solutions than the true one (a UR10
   perturbed by 0.5 mm / 1 mrad: 5 of 60 random poses, e.g. 2 against 0, 4 against 2). A
   pose that fails the certificate goes to the general 6R, batched on the subset:
   nothing is missed; :func:`handed_on` says which checks a pose failed (:data:`WHY`).
   Where numba is installed, steps 2–4 and the wrapping into the limits and ordering of
   the solutions are one compiled call (:func:`dhkin.ik.calibrated.compiled.solve_pass`;
   batches of more than :data:`~dhkin.ik.calibrated.compiled.CHUNK` poses in chunks
   over the threads), with a Cholesky test of :math:`J^TJ - b^2 I` instead of an SVD;
   ``robot.ik`` of one pose calls it directly (:func:`solve_one`, as the closed form's
   one-pose call), and only a pose it hands back takes the general path.

**The margin of a missing branch.** Let :math:`q_c` be the clamped candidate of a
branch that the nominal arm lacks at T (its subproblems at their closest approach), and
:math:`r = d(F_0(q_c), T)` its miss (but see below), :math:`F_0` and :math:`F` the
nominal and the true arm's forward kinematics, :math:`d` :func:`~dhkin.ik.polish.pose_distance` and
:math:`\delta(q) = d(F(q), F_0(q))`. Suppose the true arm has a solution :math:`q^*` on
that branch, :math:`F(q^*) = T`. Then :math:`d(F_0(q^*), T) = \delta(q^*)`: the nominal
arm misses T by δ(q*) at q*, and its closest approach on the branch misses it by no
more than κ δ(q*), κ ≥ 1 the factor by which the clamp's closest approach can exceed
the branch's true minimum. Near a fold :math:`q^*` lies within a Newton step of
:math:`q_c`, :math:`|q^* - q_c| \le \rho`, and δ varies over that step by at most its
Lipschitz constant times ρ; the derivative of δ is of the size of δ itself (both come
from the same calibration errors: measured, at most 0.47 ε per radian of the largest
joint move, on 4,000 configurations of each of 10 calibrations of the five arms below),
so :math:`\delta(q^*) \le \delta(q_c) + \rho\,\varepsilon`. Hence a true solution on the
branch implies :math:`r \le \kappa\,(\delta(q_c) + \rho\,\varepsilon)`, and a pose is
handed on where :math:`r \le` :data:`MARGIN_FACTOR` :math:`\times (\delta(q_c) +`
:data:`~dhkin.ik.calibrated.reference.MARGIN_RADIUS` :math:`\times\,\varepsilon)`. δ(q_c)
is the calibration's effect at this configuration, not its maximum over all of them: a
third to two thirds of ε (which carries the safety factor 1.5) at the clamped candidates
measured, so the band of poses handed on for a near miss shrinks by 20–55 % (UR10,
KR 16, UR5, IRB 140; on the PUMA 560 every near miss is a real one). κ and the factor
were measured: where the general 6R had a pair that the nominal arm misses, the miss was
up to 5.7 local margins (UR5), 3.7 (PUMA 560), below 1.8 on the UR10, KR 16 and IRB 140
(σ 0.5 mm / 1 mrad and 1 mm / 5 mrad, 2,000 poses each).

**The clamp is not always the closest approach.** At the UR's wrist clamp (s5 = 0) the
clamped candidate missed a pose by ~100 local margins where the branch's true closest
approach (a local minimum of the nominal residual) misses by less than one, and the
pose's two solutions near s5 = 0, which the nominal arm lacks, were lost (one pose in
10,000 of a UR10 at σ 0.5 mm / 1 mrad). So r is the smaller of the miss at q_c and the
miss after :data:`~dhkin.ik.calibrated.reference.DESCENT_STEPS` damped Newton steps down
the nominal residual from q_c, with δ taken at whichever of the two points gave it: a
smaller r only hands more poses on.

Seeding Newton from :math:`q_c \pm h v` (v the null direction of the nominal Jacobian
at the fold) to settle a fold by its pair was tried and is not used: at the UR's wrist
clamp (s5 = 0) the fold is not simple (its null direction is θ4 − θ6, and four
solutions appear, not two), the seeds run off instead of stopping at the residual
minimum, and the pairs it did find settled 0.3 % of the poses.

The package has the shape of every solver: this module (the interface, the nominal
arm and the results), :mod:`dhkin.ik.calibrated.reference` (the NumPy carry,
certificate and tidy, with their tolerances) and :mod:`dhkin.ik.calibrated.compiled`
(their numba twins, the same names and signatures); ``_backend`` picks between them.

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

from dhkin._validate import as_near_values, as_transform, one_pose_near
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik import general6r
from dhkin.ik.calibrated import compiled, reference
from dhkin.ik.calibrated.reference import DELICATE as DELICATE
from dhkin.ik.calibrated.reference import FAR as FAR
from dhkin.ik.calibrated.reference import ILL as ILL
from dhkin.ik.calibrated.reference import MARGIN_FACTOR, SINGULAR_FACTOR, STEP_LIMIT, WHY
from dhkin.ik.calibrated.reference import NEAR_MISS as NEAR_MISS
from dhkin.ik.calibrated.reference import SEPARATION as SEPARATION
from dhkin.ik.calibrated.reference import TOGETHER as TOGETHER
from dhkin.ik.calibrated.reference import UNCONVERGED as UNCONVERGED
from dhkin.ik.closed_form import label_names, plan_of
from dhkin.ik.polish import pose_distance
from dhkin.ik.result import BranchTable, IKBatchResult, IKResult, ReasonTable
from dhkin.joints import Convention

if TYPE_CHECKING:
    from dhkin.ik.structure import Plan
    from dhkin.robot import Robot

__all__ = ["ANGLE_BOUND", "LENGTH_BOUND", "MARGIN_FACTOR", "SINGULAR_FACTOR", "STEP_LIMIT", "WHY",
           "Nominal", "applies", "handed_on", "nominal", "solve", "solve_one", "solve_valid"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

ANGLE_BOUND = 2e-2
"""Largest deviation [rad] of a twist from a multiple of π/2 that is snapped to it
(covers calibrations to 10 mrad with room)."""
LENGTH_BOUND = 2e-2
"""Largest length, as a fraction of the arm's size (its largest DH length), snapped to 0
(20 mm on a 1 m arm: covers calibrations to 2 mm with room)."""
PERTURBATION_SAMPLES = 1024
"""Configurations sampled to measure the perturbation (:func:`_perturbation`)."""
PERTURBATION_SAFETY = 1.5
"""Factor on the largest sampled perturbation, for the configurations between samples."""

HALF_PI = 0.5 * np.pi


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
    packed: tuple[FloatArray, npt.NDArray[np.int64]]
    """The constants of the compiled pass, packed (:func:`dhkin.ik.calibrated.compiled.pack`)."""
    method: str
    """The ``method`` of a pose solved by the nominal arm's closed form and Newton."""
    one_labels: dict[int, tuple[tuple[str, ...], ...]]
    """The labels of :func:`solve_one`'s results, by the kernel's status (their count and
    branch codes: :data:`dhkin.ik.calibrated.compiled.ONE_CODE_BITS`)."""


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
    family = compiled.family_constants(candidate, plan)
    labels = label_names(plan)  # the reference's, which the kernel's branch codes follow
    size_of_tolerances = general6r._plan(robot).size
    revolute = np.array([kind == "R" for kind in robot.kinds])
    by_code = tuple(tuple(pair[(code >> bit) & 1] for bit, pair in enumerate(labels))
                    for code in range(1 << len(labels)))
    low, high = (np.ascontiguousarray(limit, dtype=float) for limit in robot.qlim)
    limited = bool(np.any(np.isfinite(low) | np.isfinite(high)))
    return _Setup(Nominal(candidate, description), plan, margin, size_of_tolerances, family,
                  labels, revolute, by_code, (low, high, limited),
                  compiled.pack(robot, candidate, margin, size_of_tolerances),
                  f"closed-form on the nominal arm ({description}) + Newton", {})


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
    if solved is not None:  # the whole pass compiled: compiled.solve_pass
        q, error, within, keep, codes, count, valid, why, missed = solved
        handed = np.flatnonzero(why)
    else:
        cand, valid, codes, delicate = _raw(setup, poses, near)
        x, error, why, missed = _carry(robot, setup, poses, cand, valid, delicate)
        handed = np.flatnonzero(why)
    method = setup.method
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
        if m:  # the result of a solved pose without the dataclass __init__
            return IKResult._from_solver(q[0, :m], labels, method, error[0, :m],
                                         within[0, :m])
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


_FLOAT64 = np.dtype(np.float64)
_NO_NEAR = np.zeros(6)
"""The one-pose kernel's ``near`` when there is none (read only with ``has_near``)."""
_INSIDE_BY_COUNT = tuple(np.ones(m, dtype=bool) for m in range(9))
"""``within_limits`` of m solutions with ``limits=True`` (read-only: shared)."""
for _inside in _INSIDE_BY_COUNT:
    _inside.setflags(write=False)


def solve_one(robot: Robot, T: Any, q_near: Any = None, limits: bool = True
              ) -> IKResult | None:
    """``robot.ik(T)`` and ``robot.ik(T, q_near)`` of one pose of a calibrated arm in one
    compiled call, or None where it does not apply and :func:`dhkin.ik.solve` answers.

    As :func:`dhkin.ik.closed_form.solve_one`: it applies to a float64 (4, 4) C-ordered
    ndarray ``T``, ``q_near`` None or joint values for one pose, and a robot set up by an
    earlier ``robot.ik`` (:func:`applies`) whose nominal family runs compiled. The kernel
    (:func:`dhkin.ik.calibrated.compiled.solve_one`: the nominal candidates, Newton, the
    certificate and the tidy of :func:`solve`) checks what the general path checks of such
    a call — finite, rigid, the translation within :data:`dhkin._validate.MAX_LENGTH`,
    ``q_near`` finite — and hands back every pose that needs words or the general 6R
    (not rigid, uncertified, no solution); the general path then solves and explains it.
    The result is the general path's, field for field.
    """
    entry = _SETUPS.get(id(robot))
    if entry is None or entry[0]() is not robot:
        return None
    setup = entry[1]
    if setup is None or setup.compiled is None or type(T) is not np.ndarray \
            or T.dtype is not _FLOAT64 or T.shape != (4, 4) or not T.flags.carray \
            or (limits is not True and limits is not False) \
            or _backend("solve", setup) is reference:
        return None
    given = one_pose_near(q_near, 6, _NO_NEAR)
    if given is None:
        return None  # the general path says what is wrong, after checking T
    near, has_near = given
    status, out = compiled.solve_one(setup, T, near, has_near, limits)
    if status <= 0:
        return None
    m = status & 15
    out.setflags(write=False)  # and so every view of it below
    labels = setup.one_labels.get(status)
    if labels is None:  # each combination of branches once per robot (at most 2^8 of them)
        labels = tuple([setup.by_code[int(code)]
                        for code in out[compiled.ONE_CODES:compiled.ONE_CODES + m]])
        setup.one_labels[status] = labels
    if limits:  # every solution kept is within the limits
        inside = _INSIDE_BY_COUNT[m]
    else:
        inside = out[compiled.ONE_INSIDE:compiled.ONE_INSIDE + m] > 0.5
        inside.setflags(write=False)
    return IKResult._of(out[:6 * m].reshape(m, 6), labels, setup.method,
                        out[compiled.ONE_ERROR:compiled.ONE_ERROR + m], inside, robot._revolute)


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



# ---------------------------------------------------------------------- the twins


def _backend(stage: str, setup: _Setup | None = None) -> Any:
    """The one place that picks a stage's twin: :mod:`.compiled` where its kernel runs in
    this process (:func:`~dhkin.ik.calibrated.compiled.runs`; for ``"candidates"`` and
    ``"solve"`` also the nominal arm's family), else :mod:`.reference`."""
    if stage in ("candidates", "solve") and (setup is None or setup.compiled is None):
        return reference
    return compiled if compiled.runs(stage) else reference


def _raw(setup: _Setup, T: FloatArray, near: FloatArray | None) -> tuple[
        FloatArray, BoolArray, npt.NDArray[np.int64], BoolArray]:
    """Nominal candidates (N, m, 6), valid (N, m), codes (N, m), delicate (N,):
    ``nominal_candidates`` of the selected twin."""
    return _backend("candidates", setup).nominal_candidates(setup, T, near)


def _carry(robot: Robot, setup: _Setup, T: FloatArray, cand: FloatArray, valid: BoolArray,
           delicate: BoolArray) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64],
                                         FloatArray]:
    """Newton and the certificate (:func:`dhkin.ik.calibrated.reference.carry`): x (N, m, 6),
    pose error (N, m), why (N,), missed (N,); one compiled pass where numba is installed."""
    return _backend("carry").carry(robot, setup, T, cand, valid, delicate)


def _well_conditioned(J: FloatArray, bound: float) -> BoolArray:
    """Whether σ_min of each J (K, 6, 6) is at least ``bound`` (Cholesky where compiled)."""
    return _backend("checks").well_conditioned(J, bound)


def _converged_together(x: FloatArray, valid: BoolArray, revolute: BoolArray) -> BoolArray:
    """Poses (N,) with two valid rows of ``x`` (N, m, 6) within
    :data:`~dhkin.ik.calibrated.reference.SEPARATION` in every joint."""
    return _backend("checks").converged_together(x, valid, revolute)


def _tidy(robot: Robot, setup: _Setup, x: FloatArray, error: FloatArray, valid: BoolArray,
          codes: npt.NDArray[np.int64], near: FloatArray | None, limits: bool) -> tuple[
        FloatArray, FloatArray, BoolArray, BoolArray, npt.NDArray[np.int64]]:
    """Wrap into the limits, drop (``limits``) and order (by ``near``, else by branch):
    q (N, w, 6), error (N, w), within limits (N, w), valid (N, w), codes (N, w)."""
    return _backend("checks").tidy(robot, setup, x, error, valid, codes, near, limits)


def _solved(robot: Robot, setup: _Setup, T: FloatArray, near: FloatArray | None,
            limits: bool) -> tuple[Any, ...] | None:
    """The three stages in one compiled call
    (:func:`dhkin.ik.calibrated.compiled.solve_pass`), or None where it is not compiled
    (the reference runs them one after the other)."""
    if _backend("solve", setup) is reference:
        return None
    return compiled.solve_pass(robot, setup, T, near, limits)


# ---------------------------------------------------------------------- results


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
