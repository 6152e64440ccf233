r"""DH frame assignment from joint axes (seed §3.2.2–3.2.3); DH parameters of a transform (§3.2.1).

:func:`assign` carries out Steps 1–9 of the seed's summary (§3.2.3) on joint axes
given as lines in the world at the zero configuration, and returns a
:class:`~dhkin.robot.Robot` whose forward kinematics is the tool pose for every q.
Every frame i is set up from two consecutive lines, the axis of joint i and the
axis of joint i+1 (the tool's approach axis after the last joint), by one of the
cases of §3.2.2:

- **skew** (not coplanar): x along the unique common normal, a = its length;
- **parallel**: the normal through the previous origin, so that d = 0;
- **intersecting**: x normal to the plane of the two axes, o at the intersection, a = 0;
- **coincident** (one line): no normal is defined; the previous x and origin are kept.

The same construction serves both conventions. With a common normal
:math:`N_k` between the axes of joints k and k+1, the standard frame k has
:math:`x_k = N_k` and its origin on the axis of joint k+1 (:math:`z_k`), the modified
(Craig) frame k has :math:`x_k = N_k` and its origin on the axis of joint k. The link
parameters are those of the same normals, indexed differently.

:func:`explain` says, for each frame, which case applied and why; :func:`dh_params`
recovers :math:`(a, \alpha, d, \theta)` of a transform that satisfies (DH1) and (DH2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_float_array, as_limits, as_transform
from dhkin.errors import DHKinError, NotDHError
from dhkin.joints import Convention, Joint, Prismatic, Revolute
from dhkin.robot import Robot
from dhkin.tolerances import DH_TOL, GEOMETRY_TOL
from dhkin.transforms import homogeneous, inverse

__all__ = ["AXIS_TOL", "DEFAULT_TOL", "AxisCase", "FrameStep", "assign", "dh_params", "explain"]

FloatArray = npt.NDArray[np.float64]

DEFAULT_TOL = DH_TOL
"""Default tolerance of :func:`dh_params` on (DH1) and (DH2) (:data:`dhkin.tolerances.DH_TOL`)."""

AXIS_TOL = GEOMETRY_TOL
"""Default tolerance of :func:`assign` and :func:`explain` (:data:`dhkin.tolerances.GEOMETRY_TOL`,
which the structure tests of :mod:`dhkin.ik.structure` use too): axes whose directions
differ by a sine below it are parallel, axes closer than it (in the units of the points, metres)
meet. Robot descriptions print angles such as π/2 to a handful of digits; a tighter
tolerance would turn such axes into skew ones with common normals kilometres away."""


class AxisCase(StrEnum):
    """How two consecutive joint axes lie, which decides how a frame is set up (§3.2.2)."""

    BASE = "base"
    """Frame 0, Step 2 of §3.2.3: origin on the first joint axis."""
    SKEW = "skew"
    """The axes are not coplanar: x along their unique common normal."""
    PARALLEL = "parallel"
    """The axes are parallel and apart: the normal through the previous origin."""
    INTERSECTING = "intersecting"
    """The axes meet in one point: x normal to their plane, a = 0."""
    COINCIDENT = "coincident"
    """The axes lie on one line: x and the origin carried over, a = 0."""


@dataclass(frozen=True, slots=True)
class FrameStep:
    """One step of the frame assignment: how frame ``frame`` was set up, and why.

    Attributes
    ----------
    frame : int
        The frame set up by this step, 0..n. Frame i (i >= 1) carries row i of the
        link table.
    case : AxisCase
        How the two axes that decide the frame lie.
    angle : float
        Angle between the directions of the two axes, in [0, π] [rad] (0 for the base).
    distance : float
        Shortest distance between the two axes (for the base: from the world origin
        to the first axis) [m].
    reason : str
        The step in words, with the numbers a student can check against the seed.
    """

    frame: int
    case: AxisCase
    angle: float
    distance: float
    reason: str

    def __str__(self) -> str:
        return f"{self.case}: {self.reason}"


# ---------------------------------------------------------------------------- dh_params


def dh_params(
    A: npt.ArrayLike, tol: float = DEFAULT_TOL, *, convention: str | Convention = "standard"
) -> tuple[Any, Any, Any, Any]:
    r"""The DH parameters ``(a, alpha, d, theta)`` of a transform (§3.2.1).

    For ``convention="standard"``, ``A`` is frame 1 in frame 0 and must satisfy

    - (DH1) :math:`x_1 \perp z_0`, that is :math:`r_{31} = 0` (3.13–3.15);
    - (DH2) the line :math:`x_1` meets the line :math:`z_0`, that is
      :math:`o_1 = d\, z_0 + a\, x_1` (3.19).

    Then :math:`(r_{11}, r_{21}) = (c_\theta, s_\theta)` and
    :math:`(r_{33}, r_{32}) = (c_\alpha, s_\alpha)` (3.18), :math:`d = o_z` and
    :math:`a = o \cdot x_1` (3.21), and :math:`A = R_z(\theta) T_z(d) T_x(a) R_x(\alpha)`
    (3.10). For ``convention="modified"``, :math:`A = R_x(\alpha) T_x(a) R_z(\theta) T_z(d)`
    (Craig), and the conditions read :math:`z_1 \perp x_0` and "the line :math:`z_1`
    meets the line :math:`x_0`".

    Parameters
    ----------
    A : (..., 4, 4) array_like
        Rigid transforms.
    tol : float
        Largest violation accepted: :math:`|x_1 \cdot z_0|` for DH1, the distance
        between the two lines [m] for DH2.
    convention : {"standard", "modified"}
        Which product ``A`` is to be written as.

    Returns
    -------
    a, alpha, d, theta : (...) ndarray or float
        Link length [m], twist [rad], offset [m] and angle [rad]; angles in (-π, π].
        Scalars (``numpy.float64``) for a single transform.

    Raises
    ------
    NotDHError
        Naming the condition that fails (``"DH1"`` or ``"DH2"``) and by how much.
    InvalidPoseError
        If ``A`` is not a rigid transform.

    Examples
    --------
    >>> from dhkin.joints import dh_transform
    >>> a, alpha, d, theta = dh_params(dh_transform(0.5, np.pi / 2, 0.1, 0.3))
    >>> [round(float(x), 12) for x in (a, alpha, d, theta)]
    [0.5, 1.570796326795, 0.1, 0.3]
    """
    A = as_transform(A, name="A")
    modified = Convention.parse(convention) is Convention.MODIFIED
    tol = _as_tol(tol)
    R, p = A[..., :3, :3], A[..., :3, 3]
    if modified:
        # z1 in frame 0 is R[:, 2] = (0, -sα, cα); its x-component must vanish.
        dh1 = np.abs(R[..., 0, 2])
        a, alpha, d, theta = _modified_row(A)
        z1 = R[..., :, 2]
        # The line z1 through o1 must meet the line x0: o1 - a x0 must lie along z1.
        offset = p - a[..., None] * np.array([1.0, 0.0, 0.0])
        dh2 = np.linalg.norm(offset - np.sum(offset * z1, axis=-1)[..., None] * z1, axis=-1)
        names = ("z1 is not perpendicular to x0", "z1 does not meet x0")
        measures = ("|z1 · x0| = |r13|", "distance between z1 and x0")
    else:
        dh1 = np.abs(R[..., 2, 0])
        a, alpha, d, theta = _standard_row(A)
        x1 = R[..., :, 0]
        # o1 - d z0 must lie along x1 (DH2): what is left over is the distance.
        offset = p - d[..., None] * np.array([0.0, 0.0, 1.0])
        dh2 = np.linalg.norm(offset - np.sum(offset * x1, axis=-1)[..., None] * x1, axis=-1)
        names = ("x1 is not perpendicular to z0", "x1 does not meet z0")
        measures = ("|x1 · z0| = |r31|", "distance between x1 and z0")
    for condition, violation, name, measure in zip(
        ("DH1", "DH2"), (dh1, dh2), names, measures
    ):
        if np.any(violation > tol):
            worst = np.unravel_index(np.argmax(violation), violation.shape)
            value = float(violation[worst])
            where = f" (at index {tuple(int(i) for i in worst)})" if violation.ndim else ""
            raise NotDHError(
                f"{condition} fails{where}: {name}; {measure} is {value:.3g}, tol {tol:g}.",
                condition=condition,
                violation=value,
            )
    return a[()], alpha[()], d[()], theta[()]


def _standard_row(A: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(a, alpha, d, theta)`` of ``A`` read as (3.10), without checking DH1 and DH2."""
    R, p = A[..., :3, :3], A[..., :3, 3]
    theta = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    alpha = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    d = p[..., 2]
    a = p[..., 0] * np.cos(theta) + p[..., 1] * np.sin(theta)
    return a, alpha, d, theta


def _modified_row(A: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(a, alpha, d, theta)`` of ``A`` read as Craig's product, without checking."""
    R, p = A[..., :3, :3], A[..., :3, 3]
    theta = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    alpha = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    a = p[..., 0]
    d = -p[..., 1] * np.sin(alpha) + p[..., 2] * np.cos(alpha)
    return a, alpha, d, theta


# ---------------------------------------------------------------------------- assign


@dataclass(frozen=True, slots=True)
class _Assignment:
    """Frames 0..n in the world at q = 0 for each convention, and the steps taken."""

    standard: list[FloatArray]
    modified: list[FloatArray]
    steps: list[FrameStep]


def assign(
    points: npt.ArrayLike,
    directions: npt.ArrayLike,
    kinds: str,
    tool: npt.ArrayLike | None = None,
    convention: str | Convention = "standard",
    *,
    tol: float = AXIS_TOL,
    qlim: Sequence[Sequence[float] | None] | None = None,
    names: Sequence[str | None] | None = None,
    name: str = "",
) -> Robot:
    r"""A robot from its joint axes, by the DH procedure of §3.2.3 (Steps 1–9).

    Parameters
    ----------
    points, directions : (n, 3) array_like
        Joint i's axis at the zero configuration, in world coordinates: a point on
        it and its positive direction (any length but zero).
    kinds : str
        One letter per joint, ``"R"`` (revolute) or ``"P"`` (prismatic).
    tool : (4, 4) array_like, optional
        The tool pose in the world at the zero configuration. By default, frame n
        of Step 6: :math:`z_n` along :math:`z_{n-1}`, with the origin and x-axis of the
        frame before it.
    convention : {"standard", "modified"}
        The table to produce: the seed's (3.10), or Craig's.
    tol : float
        Axes whose directions differ by a sine below ``tol`` are parallel; axes closer
        than ``tol`` [m] intersect (or coincide). Such axes are snapped to exactly
        parallel or intersecting, which moves the rest of the chain by at most about
        ``tol`` times its length.
    qlim : sequence of (low, high) or None, optional
        Limits of each joint's q, carried onto the joints.
    names : sequence of str or None, optional
        Joint names.
    name : str
        The robot's name.

    Returns
    -------
    Robot
        Joint i's q is its displacement from the zero configuration, measured by the
        right-hand rule about (or along) the given direction: each :math:`z_{i-1}`
        (standard) or :math:`z_i` (modified) points along the given direction, so that
        θ = q + offset (or d = q + offset). ``fk(q)`` is the tool pose for every q;
        ``base`` is frame 0 in the world (Step 2) and ``tool`` what remains between
        frame n and the tool.

    Raises
    ------
    DHKinError
        For arrays of the wrong shape, a zero direction, or unknown kinds.

    See Also
    --------
    explain : which case of §3.2.2 set up each frame, and why.

    Examples
    --------
    The planar elbow arm of Example 3.1: two vertical axes 1 m apart, tool 1 m further.

    >>> from dhkin.transforms import trans_x
    >>> robot = assign([[0, 0, 0], [1, 0, 0]], [[0, 0, 1], [0, 0, 1]], "RR", tool=trans_x(2.0))
    >>> robot.table.round(12).tolist()
    [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    """
    points_, directions_, kinds, tool_ = _check_axes(points, directions, kinds, tool)
    convention = Convention.parse(convention)
    tol = _as_tol(tol)
    n = len(kinds)
    limits = _per_joint(qlim, n, "qlim")
    labels = _per_joint(names, n, "names")
    result = _assignment(points_, directions_, kinds, tool_, convention, tol)
    frames = result.modified if convention is Convention.MODIFIED else result.standard
    read = _modified_row if convention is Convention.MODIFIED else _standard_row
    joints: list[Joint] = []
    for i, kind in enumerate(kinds, start=1):
        link = inverse(frames[i - 1]) @ frames[i]
        a, alpha, d, theta = (float(value) for value in read(link))
        a, d, alpha, theta = _tidy(a), _tidy(d), _tidy(alpha, angle=True), _tidy(theta, angle=True)
        limit = as_limits(limits[i - 1], joint=i)
        if kind == "R":
            joints.append(Revolute(a, alpha, d, theta, limit, labels[i - 1]))
        else:
            joints.append(Prismatic(a, alpha, theta, d, limit, labels[i - 1]))
    tool_frame = np.eye(4) if tool_ is None else inverse(frames[n]) @ tool_
    return Robot(tuple(joints), convention, frames[0], _clean(tool_frame), name)


def explain(robot: Robot, *, tol: float = AXIS_TOL) -> tuple[FrameStep, ...]:
    """How :func:`assign` sets up each frame of ``robot`` from its joint axes (§3.2.2).

    The robot's joint axes and tool pose at q = 0 are read from its own forward
    kinematics and put through the procedure of §3.2.3, in the robot's convention.
    The case of each frame (skew, parallel, intersecting, coincident) depends only on
    how the axes lie, so it holds for any DH table of the same arm.

    Parameters
    ----------
    robot : Robot
        Any robot.
    tol : float
        As for :func:`assign`.

    Returns
    -------
    steps : tuple of FrameStep
        ``n + 1`` steps, for frames 0 (the base) to n; ``steps[i].case`` is the case
        behind row i of the link table, ``str(steps[i])`` a sentence.

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> [str(step.case) for step in explain(robot)]
    ['base', 'parallel', 'parallel']
    """
    if not isinstance(robot, Robot):
        raise DHKinError(f"`robot` must be a Robot, got {type(robot).__name__}.")
    tol = _as_tol(tol)
    zero = np.zeros(robot.n)
    frames = robot.fk_all(zero)
    axes = frames[1:] if robot.convention is Convention.MODIFIED else frames[:-1]
    result = _assignment(
        axes[:, :3, 3], axes[:, :3, 2], robot.kinds, robot.fk(zero), robot.convention, tol
    )
    return tuple(result.steps)


def _assignment(
    points: FloatArray,
    directions: FloatArray,
    kinds: str,
    tool: FloatArray | None,
    convention: Convention,
    tol: float,
) -> _Assignment:
    """The frames of both conventions at q = 0, following Steps 2–6 of §3.2.3.

    Line k is the axis of joint k (k = 1..n), line n+1 the tool's approach axis. Step k
    finds the normal :math:`N_k` between lines k and k+1 and its feet ``F`` (on line k)
    and ``G`` (on line k+1). ``foot`` is where the previous normal meets line k.
    """
    n = len(kinds)
    points = points.copy()
    directions = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    modified = convention is Convention.MODIFIED
    text = _ModifiedText() if modified else _StandardText()

    # Step 2: o0 on z0, nearest the world origin; x0 the world x-axis turned with z0.
    z0 = directions[0]
    o0 = points[0] - (points[0] @ z0) * z0
    R0 = _rotation_from_z(z0)
    base = homogeneous(R0, o0)
    standard, modified_frames = [base], [base]
    steps = [FrameStep(0, AxisCase.BASE, 0.0, float(np.linalg.norm(o0)), text.base(z0, o0))]
    foot, x_prev = o0, R0[:, 0]

    for k in range(1, n + 1):
        u = directions[k - 1]
        at_tool = k == n and tool is not None
        if k < n:
            p_next, v = points[k], directions[k]
        elif tool is not None:
            p_next, v = tool[:3, 3], tool[:3, 2]
        else:
            p_next, v = foot, u
        w = p_next - foot
        cross = np.cross(u, v)
        sine = float(np.linalg.norm(cross))
        angle = math.atan2(sine, float(u @ v))
        if sine <= tol:
            v = u if u @ v > 0 else -u  # snap to exactly parallel
            radial = w - (w @ u) * u
            distance = float(np.linalg.norm(radial))
            if distance <= tol:
                case = AxisCase.COINCIDENT
                if at_tool:
                    assert tool is not None
                    F = foot + ((tool[:3, 3] - foot) @ u) * u
                    x = _unit(tool[:3, 0] - (tool[:3, 0] @ u) * u)
                else:
                    F, x = foot, x_prev
                G = F
            else:
                case = AxisCase.PARALLEL
                x = radial / distance
                F = foot
                if at_tool:
                    assert tool is not None
                    F = foot + ((tool[:3, 3] - foot) @ u) * u
                G = F + radial
        else:
            normal = cross / sine
            F = foot + (np.cross(w, v) @ cross) / sine**2 * u
            G = p_next + (np.cross(w, u) @ cross) / sine**2 * v
            distance = float(np.linalg.norm(G - F))
            if distance <= tol:
                case = AxisCase.INTERSECTING
                G = F  # snap: the next axis passes through the intersection
                x = normal if normal @ x_prev >= -tol else -normal
            else:
                case = AxisCase.SKEW
                x = (G - F) / distance
        if k < n:
            points[k], directions[k] = G, v
        twist = math.atan2(float(np.cross(u, v) @ x), float(u @ v))
        standard.append(_frame(x, v, G))
        modified_frames.append(_frame(x, u, F))
        steps.append(
            FrameStep(
                k, case, angle, distance,
                text.step(k, n, case, twist, distance, tol, tool is not None),
            )
        )
        foot, x_prev = G, x
    return _Assignment(standard, modified_frames, steps)


# ---------------------------------------------------------------------------- explanations


def _deg(angle: float) -> str:
    return f"{math.degrees(angle):.6g}°"


def _vector(v: FloatArray) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in np.where(np.abs(v) < 5e-13, 0.0, v)) + ")"


class _StandardText:
    """Sentences for the seed's convention: frame k sits on the axis of joint k+1."""

    def base(self, z0: FloatArray, o0: FloatArray) -> str:
        return (
            f"Step 2: z0 is the axis of joint 1, direction {_vector(z0)}. o0 is the point "
            f"of z0 nearest the world origin, {_vector(o0)}; x0 is the world x-axis turned "
            "onto z0 by the smallest rotation. This frame is the robot's `base`."
        )

    def step(
        self, k: int, n: int, case: AxisCase, alpha: float, distance: float,
        tol: float, has_tool: bool,
    ) -> str:
        a, b = f"z{k - 1}", f"z{k}"
        if k < n:
            pair = f"{a} (axis of joint {k}) and {b} (axis of joint {k + 1})"
        elif has_tool:
            pair = f"{a} (axis of joint {k}) and {b}, the tool's approach direction a (Step 6)"
        else:
            pair = f"{a} (axis of joint {k}) and {b}"
        twist = _deg(abs(alpha)) if abs(alpha) > 1.0 else "0°"
        if case is AxisCase.SKEW:
            return (
                f"{pair} are not coplanar: {_deg(abs(alpha))} apart in direction and "
                f"{distance:.6g} apart at their closest. §3.2.2, non-coplanar axes (Steps 3-4): "
                f"x{k} lies along their unique common normal, pointing from {a} to {b}, and "
                f"o{k} is where it meets {b}; so a{k} = {distance:.6g}, the length of the "
                f"normal, and α{k} = {_deg(alpha)}."
            )
        if case is AxisCase.PARALLEL:
            where = "the tool origin" if k == n and has_tool else f"o{k - 1}"
            dk = "" if k == n and has_tool else f"d{k} = 0, "
            return (
                f"{pair} are parallel (their directions differ by less than tol = {tol:g}) "
                f"and {distance:.6g} apart. §3.2.2, parallel axes: the common normal is not "
                f"unique; x{k} is taken along the one through {where}, pointing from "
                f"{a} to {b}; so {dk}a{k} = {distance:.6g} and α{k} = {twist}."
            )
        if case is AxisCase.INTERSECTING:
            return (
                f"{pair} intersect (closest distance {distance:.3g}, below tol = {tol:g}) "
                f"at {_deg(abs(alpha))}. §3.2.2, intersecting axes: o{k} is at the intersection "
                f"and x{k} is normal to the plane of {a} and {b}, its sign chosen so that "
                f"θ{k} at q = 0 lies within ±90°; so a{k} = 0 and α{k} = {_deg(alpha)}."
            )
        if k == n and has_tool:
            return (
                f"{pair} lie on one line (Step 6: z{n} = a along z{n - 1}). o{n} is put at "
                f"the tool origin and x{n} along the tool's normal n, so a{n} = 0, "
                f"α{n} = {twist} and d{n} is the tool's distance along z{n - 1}."
            )
        if k == n:
            return (
                f"no tool was given: Step 6 sets z{n} along z{n - 1}, with o{n} = o{n - 1} "
                f"and x{n} = x{n - 1}, so a{n} = d{n} = 0 and α{n} = 0°."
            )
        return (
            f"{pair} lie on one line (within tol = {tol:g}): every line normal to it is a "
            f"common normal (§3.2.2, parallel axes, with a{k} = 0). o{k} = o{k - 1} and "
            f"x{k} = x{k - 1} are kept, so a{k} = 0, α{k} = {twist}, and d{k} = 0 and "
            f"θ{k} = 0 at q = 0."
        )


class _ModifiedText(_StandardText):
    """Sentences for Craig's convention: frame k sits on the axis of joint k."""

    def base(self, z0: FloatArray, o0: FloatArray) -> str:
        return (
            f"frame 0 has z0 along the axis of joint 1, direction {_vector(z0)}, and its "
            f"origin at the point of that axis nearest the world origin, {_vector(o0)}; x0 "
            "is the world x-axis turned onto z0 by the smallest rotation (so a0 = α0 = 0). "
            "This frame is the robot's `base`."
        )

    def step(
        self, k: int, n: int, case: AxisCase, alpha: float, distance: float,
        tol: float, has_tool: bool,
    ) -> str:
        a = f"z{k}"
        b = f"the axis of joint {k + 1}" if k < n else "the tool's approach axis"
        pair = f"{a} (axis of joint {k}) and {b}"
        row = f"row {k + 1} of Craig's table" if k < n else "`tool`"
        twist = _deg(abs(alpha)) if abs(alpha) > 1.0 else "0°"
        if case is AxisCase.SKEW:
            return (
                f"{pair} are not coplanar: {_deg(abs(alpha))} apart in direction and "
                f"{distance:.6g} apart at their closest. x{k} lies along their unique common "
                f"normal, pointing away from {a}, and o{k} is where it meets {a}; so "
                f"a{k} = {distance:.6g} and α{k} = {_deg(alpha)} ({row})."
            )
        if case is AxisCase.PARALLEL:
            return (
                f"{pair} are parallel (their directions differ by less than tol = {tol:g}) "
                f"and {distance:.6g} apart: the common normal is not unique; x{k} is taken "
                f"along the one through the point where x{k - 1} meets {a}, so d{k} = 0; "
                f"a{k} = {distance:.6g} and α{k} = {twist} ({row})."
            )
        if case is AxisCase.INTERSECTING:
            return (
                f"{pair} intersect (closest distance {distance:.3g}, below tol = {tol:g}) at "
                f"{_deg(abs(alpha))}: o{k} is at the intersection and x{k} normal to their plane, "
                f"its sign chosen so that θ{k} at q = 0 lies within ±90°; so a{k} = 0 and "
                f"α{k} = {_deg(alpha)} ({row})."
            )
        if k == n and has_tool:
            return (
                f"{pair} lie on one line: o{n} is put where the tool origin lies on z{n} and "
                f"x{n} along the tool's normal n, so d{n} is the tool's distance along z{n}."
            )
        if k == n:
            return (
                f"no tool was given: o{n} is where x{n - 1} meets z{n} and x{n} = x{n - 1}, "
                f"so d{n} = 0 and θ{n} = 0 at q = 0."
            )
        return (
            f"{pair} lie on one line (within tol = {tol:g}): every line normal to it is a "
            f"common normal; x{k} and the point where x{k - 1} meets {a} are kept, so "
            f"d{k} = 0 and θ{k} = 0 at q = 0, and a{k} = 0, α{k} = {twist} ({row})."
        )


# ---------------------------------------------------------------------------- helpers


def _frame(x: FloatArray, z: FloatArray, origin: FloatArray) -> FloatArray:
    """The frame with axes x, z × x, z at ``origin``; x is made exactly normal to z."""
    x = _unit(x - (x @ z) * z)
    return homogeneous(np.column_stack([x, np.cross(z, x), z]), origin)


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v)


def _rotation_from_z(z: FloatArray) -> FloatArray:
    """The smallest rotation that turns the world z-axis onto the unit vector ``z``.

    Rodrigues' formula about :math:`e_z \\times z`; for z = -e_z, a half turn about x.
    """
    c = float(z[2])
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    k = np.array([-z[1], z[0], 0.0])  # e_z × z, of length sin(angle)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = np.eye(3) + K + K @ K / (1.0 + c)
    # Re-orthonormalize: the formula is exact, the rounding is not.
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


def _tidy(value: float, angle: bool = False, eps: float = 1e-14) -> float:
    """A DH parameter with rounding noise removed: below ``eps`` is 0 (and an angle of -π is π)."""
    if abs(value) < eps:
        return 0.0
    if angle and value < -math.pi + eps:
        return math.pi
    return value


def _clean(T: FloatArray, eps: float = 1e-15) -> FloatArray:
    """``T`` with rounding noise below ``eps`` set to zero (keeps tools readable)."""
    T = T.copy()
    T[np.abs(T) < eps] = 0.0
    return T


def _as_tol(tol: Any) -> float:
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.integer, np.floating)):
        raise DHKinError(f"`tol` must be a positive number, got {tol!r}.")
    value = float(tol)
    if not (math.isfinite(value) and value > 0):
        raise DHKinError(f"`tol` must be positive and finite, got {value}.")
    return value


def _check_axes(
    points: Any, directions: Any, kinds: Any, tool: Any
) -> tuple[FloatArray, FloatArray, str, FloatArray | None]:
    if not isinstance(kinds, str) or not kinds:
        raise DHKinError(f"`kinds` must be a string of 'R' and 'P', one per joint, got {kinds!r}.")
    kinds = kinds.upper()
    n = len(kinds)
    bad = [i for i, kind in enumerate(kinds, start=1) if kind not in "RP"]
    if bad:
        raise DHKinError(
            f"`kinds`: joint {bad[0]} must be 'R' (revolute) or 'P' (prismatic), "
            f"got {kinds[bad[0] - 1]!r}."
        )
    arrays = []
    for label, value in (("points", points), ("directions", directions)):
        array = as_float_array(value, label)
        if array.shape != (n, 3):
            raise DHKinError(
                f"`{label}` must have shape ({n}, 3) for {n} joints, got {array.shape}."
            )
        if not np.isfinite(array).all():
            joint = int(np.argwhere(~np.isfinite(array))[0][0]) + 1
            raise DHKinError(f"`{label}`: joint {joint} must be finite, got {array[joint - 1]}.")
        arrays.append(array.astype(float, copy=True))
    lengths = np.linalg.norm(arrays[1], axis=-1)
    if np.any(lengths <= 1e-12):
        joint = int(np.argmax(lengths <= 1e-12)) + 1
        raise DHKinError(
            f"`directions`: joint {joint} has a zero direction, {arrays[1][joint - 1]}."
        )
    tool_ = None
    if tool is not None:
        tool_ = as_transform(tool, name="tool")
        if tool_.shape != (4, 4):
            raise DHKinError(f"`tool` must be one 4x4 transform, got shape {tool_.shape}.")
    return arrays[0], arrays[1], kinds, tool_


def _per_joint(values: Any, n: int, label: str) -> list[Any]:
    if values is None:
        return [None] * n
    values = list(values)
    if len(values) != n:
        raise DHKinError(f"`{label}` must have one entry per joint ({n}), got {len(values)}.")
    return values
