r"""Joints and the A-matrix of each DH convention (seed §3.2, eq. 3.10).

A joint holds only kinematics: the three constant DH parameters, the offset of
its joint variable, its limits and a name. Joint variable q (3.1):

- revolute: :math:`\theta_i = q_i + \text{offset}_i`, ``d`` constant;
- prismatic: :math:`d_i = q_i + \text{offset}_i`, ``theta`` constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from dhkin._validate import MAX_LENGTH, as_length, as_limits
from dhkin.errors import RobotDefinitionError

__all__ = [
    "Convention",
    "Joint",
    "Prismatic",
    "Revolute",
    "dh_transform",
    "mdh_transform",
]

FloatArray = npt.NDArray[np.float64]


class Convention(StrEnum):
    """The two DH conventions. Strings ``"standard"`` and ``"modified"`` are accepted."""

    STANDARD = "standard"
    """Seed (3.10): :math:`A_i = R_z(\\theta_i) T_z(d_i) T_x(a_i) R_x(\\alpha_i)`."""
    MODIFIED = "modified"
    """Craig: :math:`A_i = R_x(\\alpha_{i-1}) T_x(a_{i-1}) R_z(\\theta_i) T_z(d_i)`."""

    @classmethod
    def parse(cls, value: object) -> Convention:
        """The convention named by ``value``, or a :class:`RobotDefinitionError`."""
        try:
            return cls(str(value)) if isinstance(value, str) else cls(value)  # type: ignore[arg-type]
        except ValueError:
            raise RobotDefinitionError(
                f"`convention` must be 'standard' or 'modified', got {value!r}.",
                field="convention",
            ) from None


@dataclass(frozen=True, slots=True)
class Revolute:
    """A revolute joint: θ = q + offset is its variable, ``a``, ``alpha``, ``d`` constant.

    Parameters
    ----------
    a : float
        Link length along :math:`x_i` [m].
    alpha : float
        Link twist about :math:`x_i` [rad].
    d : float
        Link offset along :math:`z_{i-1}` [m].
    offset : float
        θ at q = 0 [rad] (the θ column of a link table).
    qlim : (float, float) or None
        Limits of q [rad]; None for unlimited.
    name : str or None
        A label for messages and plots.

    Examples
    --------
    >>> Revolute(a=0.4318).kind
    'R'
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    offset: float = 0.0
    qlim: tuple[float, float] | None = None
    name: str | None = None

    kind: ClassVar[str] = "R"

    def __post_init__(self) -> None:
        _check_joint(self, ("a", "alpha", "d", "offset"), lengths=("a", "d"))

    @property
    def theta(self) -> float:
        """The constant part of θ: its offset."""
        return self.offset

    def dh_row(self, q: float = 0.0) -> tuple[float, float, float, float]:
        """``(a, alpha, d, theta)`` at joint value ``q``."""
        return (self.a, self.alpha, self.d, q + self.offset)


@dataclass(frozen=True, slots=True)
class Prismatic:
    """A prismatic joint: d = q + offset is its variable, ``a``, ``alpha``, ``theta`` constant.

    Parameters
    ----------
    a : float
        Link length along :math:`x_i` [m].
    alpha : float
        Link twist about :math:`x_i` [rad].
    theta : float
        Joint angle about :math:`z_{i-1}` [rad].
    offset : float
        d at q = 0 [m] (the d column of a link table).
    qlim : (float, float) or None
        Limits of q [m]; None for unlimited.
    name : str or None
        A label for messages and plots.
    """

    a: float = 0.0
    alpha: float = 0.0
    theta: float = 0.0
    offset: float = 0.0
    qlim: tuple[float, float] | None = None
    name: str | None = None

    kind: ClassVar[str] = "P"

    def __post_init__(self) -> None:
        _check_joint(self, ("a", "alpha", "theta", "offset"), lengths=("a", "offset"))

    @property
    def d(self) -> float:
        """The constant part of d: its offset."""
        return self.offset

    def dh_row(self, q: float = 0.0) -> tuple[float, float, float, float]:
        """``(a, alpha, d, theta)`` at joint value ``q``."""
        return (self.a, self.alpha, q + self.offset, self.theta)


Joint = Revolute | Prismatic


def _check_joint(
    joint: Revolute | Prismatic, fields: tuple[str, ...], lengths: tuple[str, ...]
) -> None:
    """Each field a finite number (lengths within MAX_LENGTH), the limits a range."""
    where = f"{type(joint).__name__}" + (f" {joint.name!r}" if joint.name else "")
    for field in fields:
        bound = MAX_LENGTH if field in lengths else math.inf
        value = as_length(getattr(joint, field), field, where=where, bound=bound)
        object.__setattr__(joint, field, value)
    object.__setattr__(joint, "qlim", as_limits(joint.qlim, where=where))
    if joint.name is not None and not isinstance(joint.name, str):
        raise RobotDefinitionError(
            f"{where}: `name` must be a string, got {joint.name!r}.", field="name"
        )


def dh_transform(
    a: npt.ArrayLike, alpha: npt.ArrayLike, d: npt.ArrayLike, theta: npt.ArrayLike
) -> FloatArray:
    r"""Standard DH link transform :math:`A_i` (3.10), arguments in link-table order.

    .. math::
        A_i = \begin{bmatrix}
        c_{\theta} & -s_{\theta} c_{\alpha} & s_{\theta} s_{\alpha} & a c_{\theta} \\
        s_{\theta} & c_{\theta} c_{\alpha} & -c_{\theta} s_{\alpha} & a s_{\theta} \\
        0 & s_{\alpha} & c_{\alpha} & d \\ 0 & 0 & 0 & 1 \end{bmatrix}

    Arguments broadcast; the result has shape ``(..., 4, 4)``.

    Examples
    --------
    >>> float(dh_transform(0.0, 0.0, 0.1, 0.0)[2, 3])
    0.1
    """
    a, alpha, d, theta = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (a, alpha, d, theta))
    )
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    A = np.zeros((*a.shape, 4, 4))
    A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, d
    A[..., 3, 3] = 1.0
    return A


def mdh_transform(
    a: npt.ArrayLike, alpha: npt.ArrayLike, d: npt.ArrayLike, theta: npt.ArrayLike
) -> FloatArray:
    r"""Modified (Craig) DH link transform.

    .. math:: A_i = R_x(\alpha_{i-1})\, T_x(a_{i-1})\, R_z(\theta_i)\, T_z(d_i)


    ``a`` and ``alpha`` are :math:`a_{i-1}`, :math:`\alpha_{i-1}` (the row of Craig's table).

    .. math::
        A_i = \begin{bmatrix}
        c_{\theta} & -s_{\theta} & 0 & a \\
        s_{\theta} c_{\alpha} & c_{\theta} c_{\alpha} & -s_{\alpha} & -s_{\alpha} d \\
        s_{\theta} s_{\alpha} & c_{\theta} s_{\alpha} & c_{\alpha} & c_{\alpha} d \\
        0 & 0 & 0 & 1 \end{bmatrix}
    """
    a, alpha, d, theta = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (a, alpha, d, theta))
    )
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    A = np.zeros((*a.shape, 4, 4))
    A[..., 0, 0], A[..., 0, 1], A[..., 0, 3] = ct, -st, a
    A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st * ca, ct * ca, -sa, -sa * d
    A[..., 2, 0], A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = st * sa, ct * sa, ca, ca * d
    A[..., 3, 3] = 1.0
    return A
