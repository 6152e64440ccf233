"""Validation of inputs at the public boundary: one helper per kind of input.

Each helper returns a float64 array or raises a :class:`~dhkin.errors.DHKinError`
whose message names the argument, what was expected and what arrived. Internal
code trusts what these return.
"""

from __future__ import annotations

import math
import operator
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin.errors import DHKinError, InvalidPoseError, RobotDefinitionError, UnitWarning
from dhkin.transforms import DEFAULT_TOL, check_pose

FloatArray = npt.NDArray[np.float64]

MAX_LENGTH = 1e6
"""Largest magnitude of a constant length of a robot (a, d, a prismatic offset, a base
or tool translation) [m]. Nothing built is a thousand kilometres long, and below it the
squares and sums of forward and inverse kinematics stay far from float overflow (a
length of 1e308 made ``fk`` return inf)."""

MAX_TWIST = 2 * math.pi
"""Largest |α|, |revolute offset| and |prismatic θ| of a table in radians [rad]; a
larger one is an angle written in degrees."""

MAX_REVOLUTE_LIMIT = 4 * math.pi
"""Largest |finite revolute limit| in radians (two turns each way) [rad]; a larger one
is a limit written in degrees."""

ARM_LENGTH_WARNING = 20.0
"""Sum of the constant lengths of a table (every |a|, and |d| of the revolute joints)
above which :class:`~dhkin.errors.UnitWarning` says the table may be in millimetres
[m]. The largest industrial arms reach about 4.7 m; 20 m leaves room for gantries and
long-reach arms, while any arm in millimetres read as metres exceeds it by far."""

_ANGLE_SLACK = 1e-9
"""Rounding allowed beyond MAX_TWIST and MAX_REVOLUTE_LIMIT (360 degrees is 2π)."""


def as_float_array(value: Any, name: str) -> FloatArray:
    """``value`` as a float64 array, or a :class:`DHKinError` naming ``name``.

    Complex numbers and masked arrays with masked entries are refused rather than
    losing their imaginary part or mask.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        return value
    if np.ma.isMaskedArray(value):
        if np.ma.is_masked(value):
            count = int(np.ma.count_masked(value))
            raise DHKinError(
                f"`{name}` is a masked array with {count} masked "
                f"entr{'y' if count == 1 else 'ies'}; fill or drop them first (numpy.ma.filled)."
            )
        value = np.ma.getdata(value)
    try:
        raw = np.asarray(value)
        if np.iscomplexobj(raw):
            raise DHKinError(f"`{name}` must hold real numbers, got complex values.")
        array = np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError) as error:
        if isinstance(error, DHKinError):
            raise
        raise DHKinError(f"`{name}` must be an array of numbers, got {_describe(value)}.") from None
    return array


def as_near_values(q_near: Any, n: int, count: int) -> FloatArray | None:
    """``q_near`` for ``count`` poses: (n,) or (1, n) broadcast to (count, n), or
    (count, n); None stays None. A :class:`DHKinError` names any other shape."""
    if q_near is None:
        return None
    near = as_joint_values(q_near, n, name="q_near")
    if near.ndim == 1 or near.shape == (1, n):
        return np.broadcast_to(near.reshape(n), (count, n))
    if near.shape != (count, n):
        raise DHKinError(
            f"`q_near` must have shape ({n},) or ({count}, {n}) for {count} poses, "
            f"got {near.shape}."
        )
    return near


def as_flag(value: Any, name: str) -> bool:
    """A boolean option: True or False (a NumPy bool too), or a :class:`DHKinError` naming
    ``name``; ``limits='no'`` is an error, not True (issue 14).

    >>> as_flag(np.True_, "limits")
    True
    >>> as_flag("no", "limits")
    Traceback (most recent call last):
    ...
    dhkin.errors.DHKinError: `limits` must be True or False, got 'no' (str).
    """
    if value is True or value is False:
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    raise DHKinError(f"`{name}` must be True or False, got {_describe(value)}.")


def as_tolerance(value: Any, name: str = "tol", *, positive: bool = False) -> float:
    """A tolerance: a finite number >= 0 (> 0 if ``positive``), or a :class:`DHKinError`
    naming ``name``."""
    bound = "> 0" if positive else ">= 0"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise DHKinError(f"`{name}` must be a number {bound}, got {_describe(value)}.")
    value = float(value)
    if not (math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)):
        raise DHKinError(f"`{name}` must be a finite number {bound}, got {value}.")
    return value


def as_joint_values(q: Any, n: int, name: str = "q") -> FloatArray:
    """Joint values of shape ``(..., n)``, finite, float64.

    Raises
    ------
    DHKinError
        For non-numbers, a wrong last axis, NaN or inf (naming the joint).
    """
    q = as_float_array(q, name)
    if q.ndim == 0 or q.shape[-1] != n:
        raise DHKinError(
            f"`{name}` must have shape (..., {n}) for a {n}-joint robot, got {q.shape}."
        )
    if not np.isfinite(q).all():
        bad = np.argwhere(~np.isfinite(q))[0]
        where = f" at index {tuple(int(i) for i in bad[:-1])}" if q.ndim > 1 else ""
        raise DHKinError(
            f"`{name}`{where}: joint {int(bad[-1]) + 1} must be finite, got {q[tuple(bad)]}."
        )
    return q


def as_transform(T: Any, name: str = "T", tol: float = DEFAULT_TOL) -> FloatArray:
    """A rigid transform of shape ``(..., 4, 4)`` (see :func:`dhkin.transforms.check_pose`).

    Complex and masked arrays are refused; so is a translation beyond
    :data:`MAX_LENGTH` (whose squares would overflow in the solvers).
    """
    T = check_pose(as_pose_array(T, name), name=name, tol=tol)
    check_translation(T, name)
    return T


def as_pose_array(T: Any, name: str = "T") -> Any:
    """``T`` as a float array for the pose checks: complex and masked arrays refused
    (:class:`~dhkin.InvalidPoseError`); a float64 ndarray passes untouched."""
    if type(T) is np.ndarray and T.dtype == np.float64:
        return T
    try:
        return as_float_array(T, name)
    except DHKinError as error:
        raise InvalidPoseError(str(error)) from None


def check_translation(T: FloatArray, name: str = "T") -> None:
    """Refuse a pose (..., 4, 4) whose finite translation exceeds :data:`MAX_LENGTH`.

    NaN and inf are left to :func:`dhkin.transforms.check_pose`, which names them.
    """
    if T.ndim == 2:
        x, y, z = abs(T[0, 3]), abs(T[1, 3]), abs(T[2, 3])
        if not (x > MAX_LENGTH or y > MAX_LENGTH or z > MAX_LENGTH):  # NaN compares False
            return
    p = np.abs(T[..., :3, 3])
    bad = np.isfinite(p) & (p > MAX_LENGTH)
    if not bad.any():
        return
    where = ""
    if T.ndim > 2:
        index = np.argwhere(bad.any(axis=-1))[0]
        where = f" at index {tuple(int(i) for i in index)}"
    raise InvalidPoseError(
        f"`{name}`{where}: a translation of {float(p[bad].max()):g} m is beyond the "
        f"{MAX_LENGTH:g} m that dhkin accepts for a length."
    )


def as_rotation(R: Any, name: str = "R", tol: float = DEFAULT_TOL) -> FloatArray:
    """A rotation matrix of shape ``(..., 3, 3)``, orthonormal with det +1."""
    try:
        R = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        raise InvalidPoseError(f"`{name}` must be a (..., 3, 3) array of numbers.") from None
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise InvalidPoseError(f"`{name}` must have shape (..., 3, 3), got {R.shape}.")
    T = np.zeros((*R.shape[:-2], 4, 4))
    T[..., :3, :3] = R
    T[..., 3, 3] = 1.0
    check_pose(T, name=name, tol=tol)
    return R


def as_vector3(p: Any, name: str = "p") -> FloatArray:
    """A finite vector of shape ``(..., 3)``."""
    p = as_float_array(p, name)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise DHKinError(f"`{name}` must have shape (..., 3), got {p.shape}.")
    if not np.isfinite(p).all():
        raise DHKinError(f"`{name}` must be finite, got {p.tolist()}.")
    return p


def as_length(
    value: Any, field: str, joint: int | None = None, where: str = "", bound: float = math.inf
) -> float:
    """A finite real number for a DH field, or a :class:`RobotDefinitionError`.

    ``bound`` is the largest magnitude accepted (:data:`MAX_LENGTH` for lengths).
    """
    prefix = _joint_prefix(joint, where)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise RobotDefinitionError(
            f"{prefix}`{field}` must be a number, got {_describe(value)}.",
            joint=joint,
            field=field,
        )
    value = float(value)
    if not math.isfinite(value):
        raise RobotDefinitionError(
            f"{prefix}`{field}` must be finite, got {value}.", joint=joint, field=field
        )
    if abs(value) > bound:
        raise RobotDefinitionError(
            f"{prefix}`{field}` = {value:g} m is beyond the {bound:g} m that dhkin accepts "
            "for a length.",
            joint=joint,
            field=field,
        )
    return value


def as_limits(qlim: Any, joint: int | None = None, where: str = "") -> tuple[float, float] | None:
    """Joint limits ``(low, high)`` with low <= high (either may be ±inf), or None."""
    if qlim is None:
        return None
    prefix = _joint_prefix(joint, where)
    try:
        low, high = (float(x) for x in qlim)
    except (TypeError, ValueError):
        raise RobotDefinitionError(
            f"{prefix}`qlim` must be a pair (low, high), got {_describe(qlim)}.",
            joint=joint,
            field="qlim",
        ) from None
    if math.isnan(low) or math.isnan(high):
        raise RobotDefinitionError(
            f"{prefix}`qlim` must not be NaN, got ({low}, {high}).", joint=joint, field="qlim"
        )
    if low > high:
        raise RobotDefinitionError(
            f"{prefix}`qlim` is reversed: low {low} > high {high}.", joint=joint, field="qlim"
        )
    if low == high and math.isinf(low):
        raise RobotDefinitionError(
            f"{prefix}`qlim` = ({low}, {high}) is an empty range: no value of q lies in it; "
            "use (-inf, inf) or None for an unlimited joint.",
            joint=joint,
            field="qlim",
        )
    return (low, high)


def check_radians(joints: Sequence[Any], where: str, hint: str, file: str | None = None) -> None:
    """Refuse angles of a table in radians that only make sense in degrees (issue 14).

    |α|, a revolute offset or a prismatic θ beyond :data:`MAX_TWIST`, or a finite
    revolute limit beyond :data:`MAX_REVOLUTE_LIMIT`, raises a
    :class:`RobotDefinitionError` naming the joint and the field, ending in ``hint``
    (how to say the table is in degrees). ``where`` prefixes the message; ``file``
    is the robot file, if any.
    """
    prefix = f"{where}: " if where else ""
    for i, joint in enumerate(joints, start=1):
        angles = [("alpha", joint.alpha)]
        angles.append(("offset", joint.offset) if joint.kind == "R" else ("theta", joint.theta))
        for field, value in angles:
            if abs(value) > MAX_TWIST + _ANGLE_SLACK:
                raise RobotDefinitionError(
                    f"{prefix}joint {i}: `{field}` = {value:g} rad is more than a full turn "
                    f"(|{field}| <= 2π); {hint}",
                    file=file,
                    joint=i,
                    field=field,
                )
        if joint.kind == "R" and joint.qlim is not None:
            low, high = joint.qlim
            if any(math.isfinite(x) and abs(x) > MAX_REVOLUTE_LIMIT + _ANGLE_SLACK
                   for x in (low, high)):
                raise RobotDefinitionError(
                    f"{prefix}joint {i}: `qlim` = ({low:g}, {high:g}) rad goes beyond two turns "
                    f"each way (±4π); {hint}",
                    file=file,
                    joint=i,
                    field="qlim",
                )


RADIAN_LIKE = {"π/6": np.pi / 6, "π/4": np.pi / 4, "π/3": np.pi / 3, "π/2": np.pi / 2,
               "2π/3": 2 * np.pi / 3, "3π/4": 3 * np.pi / 4, "π": np.pi}
"""Twists in radians that a table in degrees should not hold: 1.5708° is π/2 typed as
radians, not a twist of any arm."""


def warn_radian_like(joints: Sequence[Any], where: str, hint: str, stacklevel: int) -> None:
    """Warn (:class:`UnitWarning`) when a table given in degrees holds a twist that reads
    as a common angle in radians (within 5e-4 of π/2, π, ...: 1.5708 typed for 90°)."""
    for i, joint in enumerate(joints, start=1):
        typed = math.degrees(joint.alpha)
        for name, value in RADIAN_LIKE.items():
            if abs(abs(typed) - value) <= 5e-4 * value:
                prefix = f"{where}: " if where else ""
                warnings.warn(
                    f"{prefix}joint {i}: `alpha` = {typed:g}° is {name} written in radians, "
                    f"not a twist of an arm; {hint}",
                    UnitWarning,
                    stacklevel=stacklevel + 1,
                )
                return


def warn_length_scale(joints: Sequence[Any], where: str, hint: str, stacklevel: int) -> None:
    """Warn (:class:`UnitWarning`) when the constant lengths add up past
    :data:`ARM_LENGTH_WARNING` (every |a| and the |d| of each revolute joint), or a
    prismatic joint's finite limit lies beyond it."""
    total = sum(abs(joint.a) + (abs(joint.d) if joint.kind == "R" else 0.0) for joint in joints)
    stroke = max((abs(x) for joint in joints if joint.kind == "P" and joint.qlim is not None
                  for x in joint.qlim if math.isfinite(x)), default=0.0)
    prefix = f"{where}: " if where else ""
    for found, what in ((stroke, f"a prismatic joint's limit of {stroke:g} m is longer than "
                                 "any slide"),
                        (total, f"the link lengths add up to {total:g} m, more than any arm "
                                "needs")):
        if found > ARM_LENGTH_WARNING:
            warnings.warn(f"{prefix}{what} (> {ARM_LENGTH_WARNING:g} m); {hint}", UnitWarning,
                          stacklevel=stacklevel + 1)


def as_dh_row(row: Any, index: int) -> tuple[float, float, float, float]:
    """One row ``(a, alpha, d, theta)`` of a link table; ``index`` is the joint, 1..n."""
    try:
        values = list(row)
    except TypeError:
        raise RobotDefinitionError(
            f"joint {index}: a DH row must be (a, alpha, d, theta), got {_describe(row)}.",
            joint=index,
        ) from None
    if len(values) != 4:
        raise RobotDefinitionError(
            f"joint {index}: a DH row must have 4 entries (a, alpha, d, theta), got {len(values)}.",
            joint=index,
        )
    a, alpha, d, theta = (
        as_length(v, field, joint=index) for v, field in zip(values, ("a", "alpha", "d", "theta"))
    )
    return a, alpha, d, theta


def _joint_prefix(joint: int | None, where: str) -> str:
    parts = []
    if where:
        parts.append(where)
    if joint is not None:
        parts.append(f"joint {joint}")
    return ": ".join(parts) + ": " if parts else ""


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


def as_joint_path(
    path: Any,
    n: int | None = None,
    breaks: Any = None,
    singular: Any = None,
    name: str = "path",
) -> tuple[FloatArray, list[tuple[int, str]], npt.NDArray[np.bool_]]:
    """A joint path ``(q, breaks, singular)`` from a path result or an ``(N, n)`` array.

    ``path`` is read duck-typed: an object with a ``q`` attribute (such as the result
    of ``robot.ik_path``) gives ``q`` and, where it has them, ``breaks`` and
    ``singular``; anything else is the ``(N, n)`` array itself. The keywords, when
    given, take the place of the result's fields. A row of NaN is a waypoint
    without a solution; a row with some NaN, or an inf, is refused.

    Returns
    -------
    q : (N, n) ndarray
    breaks : list of (int, str)
        ``(waypoint, reason)``, waypoints in 0..N-1, in increasing order.
    singular : (N,) bool ndarray
    """
    if hasattr(path, "q"):
        breaks = getattr(path, "breaks", None) if breaks is None else breaks
        singular = getattr(path, "singular", None) if singular is None else singular
        path = path.q
    q = as_float_array(path, name)
    width = "n" if n is None else str(n)
    if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] < 1 or (n is not None and q.shape[1] != n):
        joints = "" if n is None else f" for a {n}-joint robot"
        raise DHKinError(
            f"`{name}` must be a joint path of shape (N, {width}){joints}, got {q.shape}."
        )
    missing = np.isnan(q)
    partial = missing.any(axis=1) & ~missing.all(axis=1)
    if partial.any():
        row = int(np.argmax(partial))
        joint = int(np.argmax(missing[row])) + 1
        raise DHKinError(
            f"`{name}` row {row}: joint {joint} is NaN but others are not; a waypoint "
            "without a solution is a row of NaN."
        )
    if np.isinf(q).any():
        row, joint = (int(i) for i in np.argwhere(np.isinf(q))[0])
        raise DHKinError(
            f"`{name}` row {row}: joint {joint + 1} must be finite, got {q[row, joint]}."
        )
    count = len(q)
    mask = np.zeros(count, dtype=bool)
    if singular is not None:
        raw = np.asarray(singular)
        if raw.shape != (count,) or not (raw.dtype == bool or np.isin(raw, (0, 1)).all()):
            raise DHKinError(
                f"`singular` must be {count} booleans, one per waypoint, got "
                f"{raw.dtype} of shape {raw.shape}."
            )
        mask = raw.astype(bool)
    pairs: list[tuple[int, str]] = []
    for k, entry in enumerate([] if breaks is None else breaks):
        try:
            waypoint, reason = entry
            index = operator.index(waypoint)
        except (TypeError, ValueError):
            raise DHKinError(
                f"`breaks`[{k}] must be a pair (waypoint, reason), got {_describe(entry)}."
            ) from None
        if not 0 <= index < count:
            raise DHKinError(
                f"`breaks`[{k}]: waypoint {index} is not among the path's 0..{count - 1}."
            )
        pairs.append((index, str(reason)))
    pairs.sort(key=lambda pair: pair[0])
    return q, pairs, mask


FLOAT64 = np.dtype(np.float64)
"""NumPy's float64 dtype, compared by identity in the one-pose calls (faster than ``==``)."""


def one_pose_near(q_near: Any, n: int, none: npt.NDArray[np.float64]
                  ) -> tuple[npt.NDArray[np.float64], bool] | None:
    """``q_near`` of a one-pose kernel call (``closed_form``, ``calibrated`` and ``srs``'s
    ``solve_one``): a C-ordered float64 (n,) array and whether there is one, ``none``
    (read only without one) where ``q_near`` is None, or None where it is bad: the
    general path then says what is wrong, after checking T."""
    if q_near is None:
        return none, False
    if type(q_near) is np.ndarray and q_near.dtype is FLOAT64 and q_near.shape == (n,) \
            and q_near.flags.carray:
        return q_near, True
    try:
        return np.array(as_near_values(q_near, n, 1), dtype=float).reshape(n), True
    except DHKinError:
        return None
