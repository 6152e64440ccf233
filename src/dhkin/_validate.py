"""Validation of inputs at the public boundary: one helper per kind of input.

Each helper returns a float64 array or raises a :class:`~dhkin.errors.DHKinError`
whose message names the argument, what was expected and what arrived. Internal
code trusts what these return.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin.errors import DHKinError, InvalidPoseError, RobotDefinitionError
from dhkin.transforms import DEFAULT_TOL, check_pose

FloatArray = npt.NDArray[np.float64]


def as_float_array(value: Any, name: str) -> FloatArray:
    """``value`` as a float64 array, or a :class:`DHKinError` naming ``name``."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        return value
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DHKinError(f"`{name}` must be an array of numbers, got {_describe(value)}.") from None
    return array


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


def as_tolerance(value: Any, name: str) -> float:
    """A tolerance: a positive finite number, or a :class:`DHKinError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise DHKinError(f"`{name}` must be a positive number, got {_describe(value)}.")
    tol = float(value)
    if not (math.isfinite(tol) and tol > 0.0):
        raise DHKinError(f"`{name}` must be positive and finite, got {tol}.")
    return tol


def as_transform(T: Any, name: str = "T", tol: float = DEFAULT_TOL) -> FloatArray:
    """A rigid transform of shape ``(..., 4, 4)`` (see :func:`dhkin.transforms.check_pose`)."""
    return check_pose(T, name=name, tol=tol)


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


def as_length(value: Any, field: str, joint: int | None = None, where: str = "") -> float:
    """A finite real number for a DH field, or a :class:`RobotDefinitionError`."""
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
    return (low, high)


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
