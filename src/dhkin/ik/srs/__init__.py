r"""Seven-joint S-R-S arms in closed form: every solution at a chosen arm angle (issue 18).

An S-R-S arm (the KUKA LBR iiwa, :func:`dhkin.models.iiwa14`) has a spherical
shoulder (axes 1–3 meet in the shoulder point S), an elbow (joint 4) and a
spherical wrist (axes 5–7 meet in the wrist point W). It is detected from the
joint lines of the DH table (:func:`dhkin.ik.structure.chain_of`), in either
convention, with base and tool. One redundant degree of freedom remains, the
*arm angle* ψ of Shimizu et al. [1]_: for a pose the elbow can only swing on a
circle about the shoulder–wrist line, and ψ says where.

The solution at ψ, with :math:`G = T M^{-1} = e^{[\xi_1]q_1}\cdots e^{[\xi_7]q_7}`:

1. the wrist point must go to :math:`w = G\,W` (the wrist turns about lines through W,
   as (4.10)), and the shoulder joints keep S in place, so the elbow alone sets
   :math:`|e^{[\xi_4]q_4}W - S| = |w - S|`: subproblem 3
   (:func:`~dhkin.ik.subproblems.rotation_at_distance`), two roots θ4 ("elbow-up",
   "elbow-down"), independent of ψ;
2. the elbow point E (the point of axis 4 nearest to S, fixed in links 3 and 4) must
   land on the circle about :math:`\hat v = (w - S)/|w - S|`; its place on the circle,
   measured from the *reference plane* (through S, containing :math:`\hat v` and axis 1:
   for the iiwa, the plane of the elbow at θ3 = 0, Shimizu's reference) about
   :math:`\hat v`, is ψ. The shoulder rotation :math:`R_{03} = R_1R_2R_3` is the one that
   carries the pair :math:`(e^{[\xi_4]q_4}W - S,\ E - S)` at q = 0 to
   :math:`(w - S,\ E(\psi) - S)`; it is :math:`R_{03}(\psi) = \mathrm{rot}(\hat v,\psi)\,R_{03}(0)`,
   so every entry is :math:`a\sin\psi + b\cos\psi + c` (Shimizu's (15));
3. θ1, θ2, θ3 and θ5, θ6, θ7 are the ZYZ angles of :math:`R_{03}` and of
   :math:`R_{47} = (R_{03}R_4)^T R_G` in the frames of the spherical shoulder and wrist
   (:func:`dhkin.ik.decoupling.wrist_angles`, (4.37)–(4.44)): two each ("shoulder-no-flip"
   / "shoulder-flip", "no-flip" / "flip"), so up to 8 solutions, the eight global
   configurations of Faria et al. [2]_.

Each joint is then a function of ψ of Shimizu's *tangent type*
:math:`\operatorname{atan2}(a_n\sin\psi + b_n\cos\psi + c_n,\ a_d\sin\psi + b_d\cos\psi + c_d)`
(θ1, θ3, θ5, θ7) or *cosine type* :math:`\pm\arccos(a\sin\psi + b\cos\psi + c)` (θ2, θ6).
A joint meets a limit L where a sinusoid :math:`\alpha\sin\psi + \beta\cos\psi + \gamma`
vanishes (subproblem 4, :func:`~dhkin.ik.subproblems.rotation_in_plane`, with the
sinusoid as a dot product); :func:`arm_angle_intervals` computes those crossings
exactly and tests one angle between each pair of them, so the feasible intervals
of ψ are exact, not sampled.

References
----------
.. [1] M. Shimizu, H. Kakuya, W.-K. Yoon, K. Kitagaki and K. Kosuge, "Analytical
   inverse kinematic computation for 7-DOF redundant manipulators with joint limits
   and its application to redundancy resolution", *IEEE Trans. Robotics* 24(5),
   1131–1142 (2008).
.. [2] M. Faria, F. Ferreira, W. Erlhagen and E. Bicho, "Position-based kinematics for
   7-DoF serial manipulators with global configuration control, joint limit and
   singularity avoidance", *Mechanism and Machine Theory* 121 (2018).

Examples
--------
>>> import dhkin
>>> iiwa = dhkin.models.iiwa14()
>>> q = np.array([0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1])
>>> psi = float(arm_angle(iiwa, q))
>>> result = iiwa.ik(iiwa.fk(q), arm_angle=psi)
>>> len(result) <= 8, bool(np.allclose(result.nearest(q), q))
(True, True)
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_joint_values, as_near_values, check_translation, one_pose_near
from dhkin.errors import DHKinError, NoClosedFormError
from dhkin.ik.closed_form.assemble import Packed, pack, reasons_of_subset, splice
from dhkin.ik.closed_form.candidates import Candidates, Label, Note
from dhkin.ik.decoupling import axis_rotation, wrist_angles, wrist_centre, wrist_frame
from dhkin.ik.position import NEAR_SINGULAR
from dhkin.ik.result import (
    LIMIT_TOL,
    BranchTable,
    IKBatchResult,
    IKResult,
    ReasonTable,
    wrap_into_limits,
)
from dhkin.ik.structure import Chain, chain_of, intersection
from dhkin.ik.subproblems import rotation_at_distance, rotation_in_plane
from dhkin.robot import Robot
from dhkin.tolerances import GEOMETRY_TOL, POSE_TOL
from dhkin.transforms import DEFAULT_TOL, inverse

__all__ = ["BRANCH_NAMES", "SRS", "ArmAngleIntervals", "PoseGeometry", "applies", "arm_angle",
           "arm_angle_intervals", "branch_angles", "candidates", "detect", "pose_geometry",
           "solve", "solve_one"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DESCRIPTION = "S-R-S arm at a given arm angle (spherical shoulder, elbow, spherical wrist)"

BRANCH_NAMES = (("elbow-up", "elbow-down"), ("shoulder-no-flip", "shoulder-flip"),
                ("no-flip", "flip"))
"""``(when_false, when_true)`` of the three labels, in bit order: elbow root of
subproblem 3 ("+" root is "elbow-up"), the shoulder's and the wrist's ZYZ flip."""

STRETCHED_REASON = ("the arm is stretched or folded (elbow on the shoulder–wrist line): the "
                    "arm angle is measured from a second point of axis 4")
"""The reason of a pose whose elbow (subproblem 3) has a margin below ``NEAR_SINGULAR``."""

LINE_TOL = 1e-9
"""Sine below which two directions of the construction count as parallel: the elbow
on the shoulder–wrist line, or that line along axis 1 (ψ's reference is undefined)."""


@dataclass(frozen=True, eq=False)
class SRS:
    """The geometry of an S-R-S arm at q = 0 (world coordinates, after ``base``).

    Attributes
    ----------
    chain : Chain
        The joint lines (:func:`dhkin.ik.structure.chain_of`).
    shoulder, wrist, elbow : (3,) ndarray
        S (axes 1–3 meet), W (axes 5–7 meet), and E, the point of axis 4 nearest to S [m].
    elbow_far : (3,) ndarray
        A second point of axis 4 (E moved along it by the arm's size), used where E
        lies on the shoulder–wrist line (a stretched or folded arm).
    reference : (3,) ndarray
        Axis 1: the reference plane of ψ contains it and the shoulder–wrist line.
    fallback : (3,) ndarray
        Axis 2 at q = 0: the reference direction where the shoulder–wrist line lies
        along axis 1.
    """

    chain: Chain
    shoulder: FloatArray
    wrist: FloatArray
    elbow: FloatArray
    elbow_far: FloatArray
    reference: FloatArray
    fallback: FloatArray
    qlim: FloatArray

    @functools.cached_property
    def compiled(self) -> FloatArray | None:
        """The constants of the compiled solver (:mod:`dhkin.ik.srs.compiled`), or None
        where numba is missing or disabled (``DHKIN_NUMBA=0``)."""
        from dhkin import _kernels
        from dhkin.ik.srs import compiled as _srs_fast

        if _kernels.mode() == "numpy" or not _kernels.numba_installed():
            return None
        return _srs_fast.constants(self, self.qlim, LINE_TOL)  # compiled when worth it

    @functools.cached_property
    def M_inverse(self) -> FloatArray:
        """The inverse of the tool pose at q = 0, which turns a target T into G = T M⁻¹."""
        return inverse(self.chain.M)

    @functools.cached_property
    def frames(self) -> tuple[FloatArray, float, FloatArray, float]:
        """(F, β) of the shoulder (axes 1–3) and of the wrist (axes 5–7), see ``wrist_frame``."""
        axes = self.chain.axes
        return (*wrist_frame(axes[0], axes[1], axes[2]), *wrist_frame(axes[4], axes[5], axes[6]))


def _why_not(chain: Chain, tol: float) -> str | None:
    """Why ``chain`` is not an S-R-S arm, or None where it is."""
    if chain.n != 7 or chain.kinds != "R" * 7:
        return f"not a 7-joint all-revolute arm (joints {chain.kinds!r})"
    if intersection(chain, (0, 1, 2), tol) is None:
        return "axes 1, 2 and 3 do not meet (no spherical shoulder)"
    if intersection(chain, (4, 5, 6), tol) is None:
        return "axes 5, 6 and 7 do not meet (no spherical wrist)"
    for i, j in ((0, 1), (1, 2), (4, 5), (5, 6)):
        if not chain.perpendicular(i, j, tol):
            return f"axes {i + 1} and {j + 1} are not perpendicular"
    return None


def detect(robot: Robot, tol: float = GEOMETRY_TOL) -> SRS:
    """The S-R-S geometry of ``robot``, or :class:`~dhkin.NoClosedFormError` saying why not.

    Cached per robot object (and tolerance).
    """
    key = (id(robot), tol)
    entry = _DETECTED.get(key)
    if entry is not None and entry[0]() is robot:
        if isinstance(entry[1], NoClosedFormError):
            raise entry[1]
        return entry[1]
    try:
        found: SRS | NoClosedFormError = _detect(robot, tol)
    except NoClosedFormError as error:
        found = error
    _DETECTED[key] = (weakref.ref(robot), found)
    weakref.finalize(robot, _DETECTED.pop, key, None)
    if isinstance(found, NoClosedFormError):
        raise found
    return found


_DETECTED: dict[tuple[int, float], tuple[Any, Any]] = {}


def _detect(robot: Robot, tol: float) -> SRS:
    chain = chain_of(robot)
    why = _why_not(chain, tol)
    if why is not None:
        raise NoClosedFormError(f"{robot.name or 'the robot'} is not an S-R-S arm: {why}; "
                                "`arm_angle` needs a spherical shoulder, an elbow and a "
                                "spherical wrist.")
    shoulder = intersection(chain, (0, 1, 2), tol)
    wrist = intersection(chain, (4, 5, 6), tol)
    assert shoulder is not None
    assert wrist is not None
    h4, p4 = chain.axes[3], chain.points[3]
    elbow = p4 + ((shoulder - p4) @ h4) * h4
    size = max(1.0, float(np.linalg.norm(wrist - shoulder)))
    for point, name in ((shoulder, "shoulder"), (wrist, "wrist")):
        offset = point - p4
        if np.linalg.norm(offset - (offset @ h4) * h4) <= tol * size:
            raise NoClosedFormError(f"the {name} point lies on axis 4: the elbow cannot "
                                    "change the shoulder–wrist distance.")
    return SRS(chain, shoulder, wrist, elbow, elbow + size * h4, chain.axes[0].copy(),
               chain.axes[1].copy(), np.array(robot.qlim, dtype=float))


def applies(robot: Robot, tol: float = GEOMETRY_TOL) -> bool:
    """Whether ``robot`` is an S-R-S arm (see :func:`detect`)."""
    try:
        detect(robot, tol)
    except NoClosedFormError:
        return False
    return True


# ---------------------------------------------------------------- construction


def _unit(x: FloatArray) -> FloatArray:
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    return np.einsum("...i,...i->...", u, v)


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    """u × v for (..., 3) arrays (``np.cross``'s axis handling costs several times more)."""
    u, v = np.broadcast_arrays(u, v)
    return np.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
                     u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                     u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)


def _perpendicular(x: FloatArray, v_hat: FloatArray) -> FloatArray:
    """The part of x (..., 3) normal to the unit v_hat (..., 3)."""
    return x - _dot(x, v_hat)[..., None] * v_hat


def _reference(srs: SRS, v_hat: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Unit reference direction r ⟂ v̂ of ψ = 0 (axis 1 projected), and where the
    shoulder–wrist line lies along axis 1 (axis 2 at q = 0 projected instead)."""
    along = _perpendicular(np.broadcast_to(srs.reference, v_hat.shape), v_hat)
    size = np.linalg.norm(along, axis=-1)
    degenerate = size < LINE_TOL
    spare = _perpendicular(np.broadcast_to(srs.fallback, v_hat.shape), v_hat)
    return _unit(np.where(degenerate[..., None], spare, along)), degenerate


def _frame(a: FloatArray, b: FloatArray) -> FloatArray:
    """Rotation whose columns are â, the part of b normal to â (unit), and their cross product."""
    x = _unit(a)
    y = _unit(b - _dot(b, x)[..., None] * x)
    return np.stack([x, y, _cross(x, y)], axis=-1)


@dataclass
class PoseGeometry:
    """What a pose fixes independently of ψ: wrist target, elbow roots, R_03(0)."""

    v_hat: FloatArray        # (N, 3)
    R_ref: FloatArray        # (N, 2, 3, 3): R_03 at ψ = 0 per elbow root
    R4: FloatArray           # (N, 2, 3, 3)
    q4: FloatArray           # (N, 2)
    valid: BoolArray         # (N,)
    roots: Any               # subproblem 3's Roots
    stretched: BoolArray     # (N, 2): E on the shoulder–wrist line (ψ from another axis-4 point)
    on_axis_1: BoolArray     # (N,): the reference plane is undefined


def pose_geometry(srs: SRS, G: FloatArray) -> PoseGeometry:
    """Everything of the poses G (N, 4, 4) (tool and base removed) that ψ does not change."""
    chain = srs.chain
    S = srs.shoulder
    w = wrist_centre(G, srs.wrist)
    v = w - S
    distance = np.linalg.norm(v, axis=-1)
    v_hat = v / np.maximum(distance, 1e-300)[..., None]
    h4, p4 = chain.axes[3], chain.points[3]
    roots = rotation_at_distance(h4, srs.wrist - p4, S - p4, distance)
    q4 = roots.theta                                              # (N, 2)
    R4 = axis_rotation(h4, q4)                                    # (N, 2, 3, 3)
    u = np.einsum("nkij,j->nki", R4, srs.wrist - p4) + (p4 - S)   # E4 W - S at q1..3 = 0
    r, on_axis_1 = _reference(srs, v_hat)
    e0 = np.broadcast_to(srs.elbow - S, u.shape)
    stretched = np.linalg.norm(_cross(_unit(u), _unit(e0)), axis=-1) < LINE_TOL
    e0 = np.where(stretched[..., None], srs.elbow_far - S, e0)
    # the elbow target at ψ = 0: same angle to v as e0 to u, on the side of r
    along = _dot(e0, u) / np.maximum(distance, 1e-300)[:, None]
    across = np.sqrt(np.maximum(_dot(e0, e0) - along * along, 0.0))
    target = along[..., None] * v_hat[:, None, :] + across[..., None] * r[:, None, :]
    R_ref = _frame(np.broadcast_to(v[:, None, :], u.shape), target) @ np.swapaxes(
        _frame(u, e0), -1, -2)
    valid = roots.valid[:, 0] & (distance > 0.0)
    return PoseGeometry(v_hat, R_ref, R4, q4, valid, roots, stretched, on_axis_1)


def _euler_matrices(srs: SRS, G: FloatArray, geometry: PoseGeometry, psi: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """R_03 and R_47 (N, 2, 3, 3) at arm angles ψ (N,), and their matrices X of the
    ZYZ decomposition in the shoulder's and wrist's frames (for the intervals)."""
    turn = axis_rotation(geometry.v_hat, psi)                     # (N, 3, 3)
    R03 = turn[:, None] @ geometry.R_ref
    R47 = np.swapaxes(R03 @ geometry.R4, -1, -2) @ G[:, None, :3, :3]
    return R03, R47, *_zyz_matrices(srs, R03, R47)


def _zyz_matrices(srs: SRS, R03: FloatArray, R47: FloatArray) -> tuple[FloatArray, FloatArray]:
    """X = Fᵀ R F R_y(β) of the shoulder and the wrist (see ``wrist_angles``)."""
    F1, beta1, F2, beta2 = srs.frames
    return (F1.T @ R03 @ (F1 @ _rotation_y(beta1)), F2.T @ R47 @ (F2 @ _rotation_y(beta2)))


def _rotation_y(beta: float) -> FloatArray:
    c, s = np.cos(beta), np.sin(beta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def branch_angles(srs: SRS, G: FloatArray, geometry: PoseGeometry, psi: FloatArray,
                      q_ref: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Raw q (N, 8, 7) in the order elbow × shoulder flip × wrist flip, and the absolute
    sines of the shoulder's and the wrist's middle angles, (N, 2) each (per elbow root)."""
    N = G.shape[0]
    R03, R47, _, _ = _euler_matrices(srs, G, geometry, psi)
    F1, beta1, F2, beta2 = srs.frames
    shoulder, _, sin2 = wrist_angles(R03, F1, beta1, np.broadcast_to(q_ref[:, None, 0], (N, 2)))
    # the wrist depends on the shoulder only through R_03, which both shoulder rows share
    wrist, _, sin6 = wrist_angles(R47, F2, beta2, np.broadcast_to(q_ref[:, None, 4], (N, 2)))
    q = np.empty((N, 2, 2, 2, 7))
    q[..., 0:3] = shoulder[:, :, :, None, :]
    q[..., 3] = geometry.q4[:, :, None, None]
    q[..., 4:7] = wrist[:, :, None, :, :]
    return q.reshape(N, 8, 7), sin2, sin6


def _bits(N: int) -> tuple[BoolArray, BoolArray, BoolArray]:
    index = np.arange(8)
    return tuple(np.broadcast_to(((index >> shift) & 1).astype(bool), (N, 8))  # type: ignore[return-value]
                 for shift in (2, 1, 0))


def candidates(srs: SRS, G: FloatArray, psi: FloatArray, q_ref: FloatArray) -> Candidates:
    """Every branch (N, 8, 7) at arm angles ``psi`` (N,) of the poses G = T M⁻¹ (N, 4, 4)."""
    N = G.shape[0]
    geometry = pose_geometry(srs, G)
    q, sin2, sin6 = branch_angles(srs, G, geometry, psi, q_ref)
    elbow, shoulder, wrist = _bits(N)
    labels = [Label(elbow, *BRANCH_NAMES[0][::-1]), Label(shoulder, *BRANCH_NAMES[1][::-1]),
              Label(wrist, *BRANCH_NAMES[2][::-1])]
    valid = np.broadcast_to(geometry.valid[:, None], (N, 8)).copy()
    roots = geometry.roots
    margin = roots.margin
    far = np.flatnonzero(~geometry.valid)

    def unreachable(k: int) -> str:
        return (f"the wrist centre is {float(roots.value[k]):.6g} m from the shoulder point; "
                f"the elbow reaches {float(roots.low[k]):.6g} to {float(roots.high[k]):.6g} m")

    failures = [Note(~geometry.valid, unreachable)] if far.size else []
    ok = geometry.valid
    stretched = ok & (margin < NEAR_SINGULAR)
    on_axis = ok & geometry.on_axis_1
    shoulder_singular = ok & np.any(sin2 < NEAR_SINGULAR, axis=1)
    wrist_singular = ok & np.any(sin6 < NEAR_SINGULAR, axis=1)
    singular = [
        Note(stretched, lambda k: STRETCHED_REASON),
        Note(on_axis, lambda k: "the wrist centre lies on axis 1: the reference plane of the "
             "arm angle is undefined and ψ is measured from axis 2 at q = 0"),
        Note(shoulder_singular, lambda k: f"the shoulder is singular (s2 = "
             f"{float(np.min(sin2[k])):.2g}): axes 1 and 3 line up"),
        Note(wrist_singular, lambda k: f"the wrist is singular (s6 = "
             f"{float(np.min(sin6[k])):.2g}): axes 5 and 7 line up"),
    ]
    return Candidates(q, valid, labels, [note for note in singular if note.mask.any()],
                      failures)


# ---------------------------------------------------------------- public solver


def _poses_and_angles(T: Any, psi: Any) -> tuple[FloatArray, FloatArray, bool]:
    """Poses (N, 4, 4) and arm angles (N,), and whether the answer is one IKResult."""
    T = np.asarray(T, dtype=float)
    if isinstance(psi, (bool, np.bool_)):
        raise DHKinError(f"`arm_angle` must be a number [rad], got {psi!r}.")
    angles = np.asarray(psi, dtype=float)
    if angles.ndim > 1:
        raise DHKinError(f"`arm_angle` must be a number or an (N,) array, got shape "
                         f"{angles.shape}.")
    if not np.all(np.isfinite(angles)):
        raise DHKinError(f"`arm_angle` must be finite [rad], got {psi!r}.")
    single = T.ndim == 2 and angles.ndim == 0
    poses = T[None] if T.ndim == 2 else T
    if angles.ndim == 1 and poses.shape[0] not in (1, angles.shape[0]):
        raise DHKinError(f"`arm_angle` has {angles.shape[0]} values for {poses.shape[0]} "
                         "poses; give one value, or one per pose.")
    N = max(poses.shape[0], angles.size if angles.ndim == 1 else 1)
    return (np.broadcast_to(poses, (N, 4, 4)), np.broadcast_to(angles, (N,)).astype(float),
            single)


def solve(robot: Robot, T: npt.ArrayLike, arm_angle: npt.ArrayLike,
          q_near: npt.ArrayLike | None = None, limits: bool = True,
          tol: float = GEOMETRY_TOL, *, pose_tol: float = POSE_TOL
          ) -> IKResult | IKBatchResult:
    """Every solution (up to 8) of ``robot.fk(q) = T`` at arm angle ψ = ``arm_angle``.

    Parameters
    ----------
    robot : Robot
        An S-R-S arm (:func:`detect`).
    T : (4, 4) or (N, 4, 4) array_like
        Target pose(s) in the world; a rotation orthonormal to within ``pose_tol``
        is projected onto the nearest one (as :func:`dhkin.ik.solve`).
    arm_angle : float or (N,) array_like
        ψ [rad]; one per pose, or one for all. With one pose and N angles the
        answer is a batch of N (the pose at each angle).
    q_near, limits
        As :func:`dhkin.ik.solve`: order by distance, drop solutions outside the limits.

    Returns
    -------
    IKResult or IKBatchResult
        Branches labelled ``(elbow, shoulder, wrist)``, see :data:`BRANCH_NAMES`.
    """
    from dhkin.ik.poses import rigid, with_defect

    srs = detect(robot, tol)
    if tol == GEOMETRY_TOL:  # one clear pose: the compiled kernel answers at once
        found = solve_one(robot, T, arm_angle, q_near, limits)
        if found is not None:
            return found
    if type(T) is np.ndarray and T.dtype == np.float64 and T.ndim == 3 \
            and T.shape[1:] == (4, 4) and pose_tol >= DEFAULT_TOL and srs.compiled is not None \
            and _fast().kernel_for(T.shape[0]) is not None:
        # a batch as given: the kernel checks rigidity and the translation bound itself,
        # so a batch it accepts pays no check in NumPy (else: checked, projected, again)
        unchecked = _solve_rigid(robot, srs, T, arm_angle, q_near, limits, checked=False)
        if unchecked is not None:
            return unchecked
    T, defect = rigid(T, pose_tol)
    check_translation(T)
    solved = _solve_rigid(robot, srs, T, arm_angle, q_near, limits)
    assert solved is not None  # checked poses: the kernel refuses none
    result = with_defect(solved, defect)
    if tol == GEOMETRY_TOL and srs.compiled is not None and id(robot) not in _ONE \
            and _fast()._compiled is not None:
        _remember(robot, srs)  # the next one-pose call of this robot: solve_one
    return result


class _One:
    """What :func:`solve_one` needs of one S-R-S robot: its plan for the compiled
    one-pose kernel, the kernel and its output layout (attributes here: a module's
    attribute costs the call a lookup more), the label tuples by kernel status, the
    method string."""

    __slots__ = ("error", "kernel", "labels", "method", "plan", "robot", "size")

    def __init__(self, robot: Robot, plan: FloatArray) -> None:
        fast = _fast()
        self.robot = weakref.ref(robot)
        self.plan = plan
        self.kernel = _entry_point(fast._compiled[2], plan, fast.ONE_SIZE)
        self.size, self.error = fast.ONE_SIZE, fast.ONE_ERROR
        self.labels: dict[int, tuple[tuple[tuple[str, ...], ...], BoolArray]] = {}
        self.method = f"closed-form: {DESCRIPTION}"

    def label(self, status: int) -> tuple[tuple[tuple[str, ...], ...], BoolArray]:
        """The branch labels and ``within_limits`` (read-only) of the one-pose kernel's
        ``status``, kept for the next pose with the same branches in the same order
        (the table starts again past :data:`LABEL_CACHE` of them)."""
        fast = _fast()
        bits = fast.CODE_BITS
        mask = (1 << bits) - 1
        m = status & 15
        codes = status >> 4
        labels = tuple(_LABELS_BY_CODE[(codes >> (bits * k)) & mask] for k in range(m))
        inside = np.array([(status >> (fast.INSIDE_SHIFT + k)) & 1 == 1 for k in range(m)],
                          dtype=bool)
        inside.setflags(write=False)
        if len(self.labels) >= LABEL_CACHE:
            self.labels.clear()
        self.labels[status] = (labels, inside)
        return labels, inside


def _entry_point(dispatcher: Any, plan: FloatArray, size: int) -> Any:
    """The one-pose kernel (``compiled._solve_one``) as its compiled entry point for the
    argument types :func:`solve_one` passes — float64 C arrays (``plan``; ``T`` (4, 4),
    C-ordered and writeable; ``q_near`` (7,); the output), a float ψ, two bools — which
    it has checked; or its numba dispatcher where numba keeps no entry point. As
    :func:`dhkin.ik.closed_form._one_call`: the dispatcher works out the types of its
    seven arguments at every call (about 0.6 µs of the one-pose call).
    """
    from dhkin._compiled import entry_point

    return entry_point(dispatcher, (plan, np.eye(4), 0.5, _NO_NEAR, False, True, np.empty(size)))


LABEL_CACHE = 4096
"""Most (labels, within_limits) kept per robot by :meth:`_One.label`."""

_ONE: dict[int, _One] = {}
"""The S-R-S robots (at the default structure tolerance) whose compiled kernel runs, by
``id(robot)``: the entries of :func:`solve_one`."""


def _remember(robot: Robot, srs: SRS) -> None:
    """Make ``robot`` an entry of :data:`_ONE` (until it is collected)."""
    assert srs.compiled is not None
    _ONE[id(robot)] = _One(robot, _fast().one_plan(srs.compiled, robot.packed_chain))
    weakref.finalize(robot, _ONE.pop, id(robot), None)


def _fast() -> Any:
    """:mod:`dhkin.ik.srs.compiled`, imported on first use (an import statement per call
    costs a microsecond on the one-pose path)."""
    global _FAST
    if _FAST is None:
        from dhkin.ik.srs import compiled

        _FAST = compiled
    return _FAST


_FAST: Any = None
_FLOAT64 = np.dtype(np.float64)
_NO_NEAR = np.zeros(7)


def solve_one(robot: Robot, T: Any, arm_angle: Any, q_near: Any = None, limits: bool = True,
              asked: Any = None) -> IKResult | None:
    """``robot.ik(T, arm_angle=psi)`` (and with ``q_near``) for the common call, or None
    where it does not apply and :func:`solve` answers.

    It applies to a float64 (4, 4) ndarray ``T`` (C-ordered), a float ``arm_angle``,
    ``q_near`` None or joint values for one pose, and an S-R-S robot whose compiled
    kernel runs (after a first call of :func:`solve` for it). The one-pose kernel
    (``compiled._solve_one``) checks everything the general path checks of such a
    call — finite, rigid, the translation within :data:`dhkin._validate.MAX_LENGTH`,
    ψ and ``q_near`` finite — solves, checks every solution by forward kinematics,
    wraps into the limits and orders by ``q_near``, and hands back every pose that
    needs words (refused, rounded to be projected, singular, stretched, no solution),
    which the general path then solves and explains. The result is the general
    path's, field for field; ``asked`` is its :attr:`~dhkin.IKResult.asked` (set by
    :meth:`dhkin.Robot.ik` with limits, for ``outside_limits``).
    """
    entry = _ONE.get(id(robot))
    if entry is None or entry.robot() is not robot or type(T) is not np.ndarray \
            or T.dtype is not _FLOAT64 or T.shape != (4, 4) or not T.flags.carray \
            or not isinstance(arm_angle, float) or (limits is not True and limits is not False):
        return None
    if q_near is None:  # the common call: no function call for it
        near, has_near = _NO_NEAR, False
    else:
        given = one_pose_near(q_near, 7, _NO_NEAR)
        if given is None:
            return None  # the general path says what is wrong, after checking T
        near, has_near = given
    out = np.empty(entry.size)
    status = entry.kernel(entry.plan, T, arm_angle, near, has_near, limits, out)
    if status < 0:
        return None
    out.setflags(write=False)  # and so every view of it below
    m = status & 15
    error = entry.error
    labels, inside = entry.labels.get(status) or entry.label(status)
    return IKResult._of(out[:7 * m].reshape(m, 7), labels, entry.method, out[error:error + m],
                        inside, robot._revolute, asked)


_LABELS_BY_CODE = tuple(tuple(BRANCH_NAMES[j][(code >> j) & 1] for j in range(3))
                        for code in range(8))
"""The branch label of each code of the compiled kernel (bit j: label j takes its second name)."""


def _solve_rigid(robot: Robot, srs: SRS, T: FloatArray, arm_angle: npt.ArrayLike,
                 q_near: npt.ArrayLike | None, limits: bool, checked: bool = True
                 ) -> IKResult | IKBatchResult | None:
    """:func:`solve` for poses already checked (and projected); ``checked`` False: a float64
    (N, 4, 4) batch as given, and None where the compiled kernel refuses one of them
    (see :func:`_compiled`)."""
    poses, psi, single = _poses_and_angles(T, arm_angle)
    N = poses.shape[0]
    near = as_near_values(q_near, robot.n, N)
    method = f"closed-form: {DESCRIPTION}"
    names = BRANCH_NAMES
    consts = srs.compiled
    from dhkin.ik.srs import compiled as _srs_fast

    if consts is not None and _srs_fast.kernel_for(N) is not None:
        found = _compiled(robot, srs, consts, poses, psi, near, limits, checked)
        if found is None:
            return None
        packed = found
    else:
        packed = _numpy(robot, srs, poses, psi, near, limits)
    if single:
        rows = packed.valid[0]
        table = BranchTable(packed.codes[:1], packed.valid[:1], names)
        return IKResult(q=packed.q[0][rows], branches=table[0], method=method,
                        singular=bool(packed.singular[0]), reason=packed.reason[0],
                        error=packed.error[0][rows], within_limits=packed.within_limits[0][rows])
    return IKBatchResult(q=packed.q, valid=packed.valid,
                         branches=BranchTable(packed.codes, packed.valid, names), method=method,
                         singular=packed.singular,
                         reason=cast("tuple[str, ...]", packed.reason),  # a lazy ReasonTable
                         error=packed.error,
                         within_limits=packed.within_limits, owned=True)


def _numpy(robot: Robot, srs: SRS, poses: FloatArray, psi: FloatArray,
           near: FloatArray | None, limits: bool) -> Packed:
    """The NumPy path: every branch (:func:`candidates`) packed by ``assemble.pack``."""
    q_ref = near if near is not None else np.zeros((poses.shape[0], robot.n))
    found = candidates(srs, poses @ srs.M_inverse, psi, q_ref)
    return pack(robot, found, np.ascontiguousarray(poses), near, limits, DESCRIPTION)


def _compiled(robot: Robot, srs: SRS, consts: FloatArray, poses: FloatArray, psi: FloatArray,
              near: FloatArray | None, limits: bool, checked: bool = True) -> Packed | None:
    """The compiled path (:mod:`dhkin.ik.srs.compiled`); the poses it flags are redone in
    NumPy, the stretched ones it solved are singular (:data:`STRETCHED_REASON`).

    ``checked`` False: ``poses`` are as the caller gave them, and None where the kernel
    refused one (not rigid to ``DEFAULT_TOL``, or beyond the translation bound): the
    caller checks and projects them, and solves again."""
    from dhkin.ik.srs import compiled as _srs_fast

    q, codes, error, inside, count, delicate, stretched, ok = _srs_fast.run(
        consts, robot.packed_chain, poses, psi, near, limits)
    if not ok and not checked:
        return None
    N = poses.shape[0]
    redo = np.flatnonzero(delicate) if ok else np.arange(N)
    singular = stretched.copy() if ok else np.zeros(N, dtype=bool)
    reason: Any = ("",) * N
    width = int(count.max()) if N else 0
    if redo.size:
        sub = _numpy(robot, srs, poses[redo], psi[redo], None if near is None else near[redo],
                     limits)
        width = max(width, splice(q, codes, error, inside, count, singular, redo, sub))
        reason = reasons_of_subset(sub.reason, redo, N)
    if ok and stretched.any():
        earlier = reason
        due = stretched | earlier.due if isinstance(earlier, ReasonTable) else stretched
        reason = ReasonTable(due, lambda k: STRETCHED_REASON if stretched[k] else earlier[k])
    valid = np.arange(width) < count[:, None]
    return Packed(q[:, :width], valid, codes[:, :width], error[:, :width],
                  inside[:, :width] & valid, singular, reason)


def arm_angle(robot: Robot, q: npt.ArrayLike, tol: float = GEOMETRY_TOL) -> FloatArray:
    r"""The arm angle ψ of configurations ``q`` (..., 7) of an S-R-S arm, in (-π, π].

    The signed angle about the shoulder–wrist line :math:`\hat v` from the reference
    plane (containing :math:`\hat v` and axis 1) to the elbow point E:
    :math:`\psi = \operatorname{atan2}((\hat v\times r)\cdot e_\perp,\ r\cdot e_\perp)`, with
    r the reference direction and :math:`e_\perp` the part of E − S normal to
    :math:`\hat v`. ``robot.ik(robot.fk(q), arm_angle=arm_angle(robot, q))`` has q
    among its solutions.

    Returns
    -------
    (...) ndarray
        [rad].
    """
    srs = detect(robot, tol)
    q = as_joint_values(q, robot.n)
    axes, points = srs.chain.axes, srs.chain.points
    R03 = axis_rotation(axes[0], q[..., 0]) @ axis_rotation(axes[1], q[..., 1]) \
        @ axis_rotation(axes[2], q[..., 2])
    S = srs.shoulder
    R4 = axis_rotation(axes[3], q[..., 3])
    u = np.einsum("...ij,j->...i", R4, srs.wrist - points[3]) + (points[3] - S)
    v = np.einsum("...ij,...j->...i", R03, u)
    v_hat = _unit(v)
    e0 = np.broadcast_to(srs.elbow - S, u.shape)
    stretched = np.linalg.norm(_cross(_unit(u), _unit(e0)), axis=-1) < LINE_TOL
    e0 = np.where(stretched[..., None], srs.elbow_far - S, e0)
    e = _perpendicular(np.einsum("...ij,...j->...i", R03, e0), v_hat)
    r, _ = _reference(srs, v_hat)
    angle: FloatArray = np.arctan2(_dot(_cross(v_hat, r), e), _dot(r, e))
    return angle


# ---------------------------------------------------------------- intervals


@dataclass(frozen=True)
class ArmAngleIntervals:
    """The arm angles at which each branch of one pose lies within the joint limits.

    Attributes
    ----------
    branches : tuple of tuple of str
        The 8 branch labels, in the order of :data:`BRANCH_NAMES`' bits.
    intervals : tuple of (k, 2) ndarray
        Per branch, disjoint closed intervals ``[start, end]`` of ψ in [-π, π], sorted;
        a stretch through ±π is given as two pieces ending at π and starting at -π.
    crossings : (m,) ndarray
        Every arm angle where some joint of some branch reaches a limit, or where a
        shoulder or wrist branch pair meets (sorted; a superset of the endpoints).
    reason : str
        Why there is no interval at all (the pose is out of reach), else "".
    """

    branches: tuple[tuple[str, ...], ...]
    intervals: tuple[FloatArray, ...]
    crossings: FloatArray
    reason: str = ""

    def feasible(self, psi: npt.ArrayLike) -> BoolArray:
        """(8, ...) bool: ψ lies in an interval of each branch."""
        psi = np.asarray(psi, dtype=float)
        wrapped = np.pi - np.mod(np.pi - psi, 2.0 * np.pi)
        out = np.zeros((len(self.intervals), *psi.shape), dtype=bool)
        for b, spans in enumerate(self.intervals):  # loop over the 8 branches, not a batch
            if len(spans):
                out[b] = np.any((wrapped[..., None] >= spans[:, 0] - 1e-12)
                                & (wrapped[..., None] <= spans[:, 1] + 1e-12), axis=-1)
        return out

    def __str__(self) -> str:
        lines = []
        for labels, spans in zip(self.branches, self.intervals):
            text = ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in spans) or "none"
            lines.append(f"{', '.join(labels)}: {text}")
        return "\n".join(lines) if not self.reason else f"no arm angle: {self.reason}"


def _coefficients(X: FloatArray) -> FloatArray:
    """(a, b, c) of X(ψ) = a sin ψ + b cos ψ + c from X at ψ = 0, π/2, π (axis 0)."""
    C = 0.5 * (X[0] + X[2])
    return np.stack([X[1] - C, 0.5 * (X[0] - X[2]), C], axis=-1)


def _sinusoid_roots(coefficients: FloatArray) -> FloatArray:
    """Every ψ with a sin ψ + b cos ψ + c = 0, for coefficient triples (..., 3); NaN where none.

    Subproblem 4 with the sinusoid as :math:`h^T \\mathrm{rot}(z, \\psi)\\, x`, h = (b, a, 0).
    """
    a, b, c = np.moveaxis(coefficients, -1, 0)
    h = np.stack([b, a, np.zeros_like(a)], axis=-1)
    roots = rotation_in_plane(h, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), -c)
    scale = np.maximum(np.hypot(a, b), np.abs(c))
    keep = roots.valid & ~roots.degenerate[..., None] & (scale > 1e-14)[..., None]
    return np.where(keep, roots.theta, np.nan)


def _crossing_equations(srs: SRS, X_shoulder: FloatArray, X_wrist: FloatArray,
                        qlim: FloatArray) -> FloatArray:
    """Coefficient triples of every sinusoid whose zeros are limit crossings or branch meetings.

    ``X_*`` (3 angles, 2 elbows, 3, 3); returns (..., 3).
    """
    _, beta1, _, beta2 = srs.frames
    equations = []
    for X, (first, middle, last), beta in ((X_shoulder, (0, 1, 2), beta1),
                                           (X_wrist, (4, 5, 6), beta2)):
        K = _coefficients(X)                                       # (2, 3, 3, 3)
        for joint, kind in ((first, "first"), (middle, "middle"), (last, "last")):
            bounds = qlim[:, joint]
            bounds = bounds[np.isfinite(bounds)]
            if bounds.size == 2 and bounds[1] - bounds[0] >= 2.0 * np.pi:
                continue  # every angle lies in the range
            for L in bounds:
                c, s = np.cos(L), np.sin(L)
                if kind == "first":      # atan2(X12, X02) = L
                    equations.append(K[:, 1, 2] * c - K[:, 0, 2] * s)
                elif kind == "last":     # atan2(X21, -X20) = L
                    equations.append(K[:, 2, 1] * c + K[:, 2, 0] * s)
                else:                    # ±arccos(X22) - β = L
                    shift = np.array([0.0, 0.0, np.cos(L + beta)])
                    equations.append(K[:, 2, 2] - shift)
        for end in (1.0, -1.0):          # the two flips meet: X22 = ±1
            equations.append(K[:, 2, 2] - np.array([0.0, 0.0, end]))
    return np.stack(equations)


def arm_angle_intervals(robot: Robot, T: npt.ArrayLike, *, tol: float = GEOMETRY_TOL
                        ) -> ArmAngleIntervals:
    """The intervals of ψ in which each branch of the pose ``T`` is within the joint limits.

    Every joint is a tangent- or cosine-type function of ψ (module docstring); the ψ
    where one reaches a limit are the zeros of sinusoids
    (:math:`X_{12}\\cos L - X_{02}\\sin L` for a first angle, :math:`X_{21}\\cos L + X_{20}\\sin L`
    for a last, :math:`X_{22} - \\cos(L + \\beta)` for a middle one, with the entries of X
    sinusoids of ψ), found in closed form; between consecutive zeros no joint crosses
    a limit, so one test of the solution at a point between them decides the whole
    stretch. Joint 4 does not depend on ψ.

    Parameters
    ----------
    robot : Robot
        An S-R-S arm.
    T : (4, 4) array_like
        One target pose in the world.

    Returns
    -------
    ArmAngleIntervals
    """
    from dhkin.ik.poses import checked_pose_tol, rigid

    srs = detect(robot, tol)
    pose, _ = rigid(T, checked_pose_tol(None))
    if pose.shape != (4, 4):
        raise DHKinError(f"`T` must be one (4, 4) pose, got shape {pose.shape}.")
    G = (pose @ srs.M_inverse)[None]
    geometry = pose_geometry(srs, G)
    names = tuple(tuple(BRANCH_NAMES[j][(b >> (2 - j)) & 1] for j in range(3)) for b in range(8))
    if not geometry.valid[0]:
        roots = geometry.roots
        reason = (f"the wrist centre is {float(roots.value[0]):.6g} m from the shoulder point; "
                  f"the elbow reaches {float(roots.low[0]):.6g} to {float(roots.high[0]):.6g} m")
        return ArmAngleIntervals(names, tuple(np.zeros((0, 2)) for _ in range(8)),
                                 np.zeros(0), reason)
    three = np.array([0.0, 0.5 * np.pi, np.pi])
    G3 = np.broadcast_to(G, (3, 4, 4))
    geometry3 = pose_geometry(srs, G3)
    _, _, X_shoulder, X_wrist = _euler_matrices(srs, G3, geometry3, three)
    roots = _sinusoid_roots(_crossing_equations(srs, X_shoulder, X_wrist, robot.qlim))
    roots = roots[np.isfinite(roots)]
    crossings = np.unique(np.pi - np.mod(np.pi - roots, 2.0 * np.pi))
    edges = np.unique(np.concatenate([[-np.pi], crossings, [np.pi]]))
    middle = 0.5 * (edges[:-1] + edges[1:])
    K = middle.size
    GK = np.broadcast_to(G, (K, 4, 4))
    q, _, _ = branch_angles(srs, GK, pose_geometry(srs, GK), middle, np.zeros((K, 7)))
    inside = robot.within_limits(wrap_into_limits(robot, q), tol=LIMIT_TOL)   # (K, 8)
    intervals = tuple(_runs(edges, inside[:, b]) for b in range(8))
    return ArmAngleIntervals(names, intervals, crossings)


def _runs(edges: FloatArray, inside: BoolArray) -> FloatArray:
    """Intervals [start, end] (k, 2) of consecutive cells (edges[i], edges[i+1]) that are inside."""
    flags = np.concatenate([[False], inside, [False]]).astype(np.int8)
    change = np.diff(flags)
    starts = np.flatnonzero(change == 1)
    ends = np.flatnonzero(change == -1)
    return np.stack([edges[starts], edges[ends]], axis=-1) if starts.size else np.zeros((0, 2))
