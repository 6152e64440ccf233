r"""How well a configuration moves the tool: manipulability and singularities.

Both measures read the singular values :math:`\sigma_1 \ge \dots \ge \sigma_k`,
:math:`k = \min(6, n)`, of the geometric Jacobian :math:`J(q)` (``robot.jacobian``,
seed eqs. 3.8–3.9 give the frames it is built from).

- Yoshikawa's manipulability :math:`w = \sqrt{\det(J J^T)} = \prod_i \sigma_i`
  (for n < 6, :math:`\sqrt{\det(J^T J)}`, the same product).
- A configuration is singular where :math:`\operatorname{rank} J < k`, that is,
  :math:`\sigma_k` falls below a tolerance; the left singular vectors of the
  vanished singular values are the tool twists ``[v; ω]`` that no joint velocity
  produces, and the joints whose columns depend linearly on the others are the
  ones that lose a direction (at the wrist singularity of a spherical wrist,
  joints 4 and 6 turn about one axis).

The Jacobian mixes metres and radians: singular values are in the units of a
column (m/rad for the linear rows of a revolute joint, 1 for its angular rows).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_tolerance
from dhkin.errors import DHKinError

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["DEFAULT_RANK_TOL", "SingularityReport", "manipulability", "singularity"]

FloatArray = npt.NDArray[np.float64]

DEFAULT_RANK_TOL = 1e-8
"""Singular values below this count as zero."""

_TWIST_NAMES = ("vx", "vy", "vz", "wx", "wy", "wz")
_ROWS = {"all": slice(0, 6), "linear": slice(0, 3), "angular": slice(3, 6)}


def manipulability(robot: Robot, q: npt.ArrayLike, *, rows: str = "all") -> FloatArray:
    r"""Yoshikawa's manipulability :math:`w = \sqrt{\det(J J^T)}` of ``q``.

    Parameters
    ----------
    robot : Robot
    q : (..., n) array_like
        Joint values [rad or m].
    rows : {"all", "linear", "angular"}
        Which rows of J count: all six, the linear velocity ``v`` only (the
        measure of a positioning arm, [m/rad]) or the angular velocity only.

    Returns
    -------
    w : (...) ndarray
        The product of the min(rows, n) singular values of those rows of
        ``robot.jacobian(q)``; zero at a singularity.

    Raises
    ------
    DHKinError
        If ``rows`` is not one of the three names.

    Examples
    --------
    The planar two-link arm with unit links moves its tip with
    :math:`w = |\sin q_2|` [m²]:

    >>> from dhkin import Robot
    >>> arm = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> round(float(manipulability(arm, [0.3, np.pi / 6], rows="linear")), 12)
    0.5
    """
    J = robot.jacobian(q)
    if rows not in _ROWS:
        raise DHKinError(f"`rows` must be 'all', 'linear' or 'angular', got {rows!r}.")
    sigma = np.linalg.svd(J[..., _ROWS[rows], :], compute_uv=False)
    return np.prod(sigma, axis=-1)


@dataclass(frozen=True, eq=False)
class SingularityReport:
    """The singular structure of the Jacobian at one configuration or a batch.

    Attributes
    ----------
    rank : (...) ndarray of int
        Rank of J (singular values above ``tol``).
    full_rank : int
        min(6, n): the rank of J away from singularities.
    singular : (...) ndarray of bool
        ``rank < full_rank``.
    singular_values : (..., k) ndarray
        σ in decreasing order, k = min(6, n).
    smallest_singular_value : (...) ndarray
        σ_k, the distance to the nearest singularity in the 2-norm.
    lost_directions : (..., 6, k) ndarray
        Left singular vectors, column i belonging to ``singular_values[..., i]``:
        the columns whose σ is below ``tol`` are tool twists ``[v; ω]`` (world
        frame) that no joint velocity produces.
    lost : (..., k) ndarray of bool
        Which columns of ``lost_directions`` are lost (σ below ``tol``).
    coupled_joints : (..., n) ndarray of bool
        Joints whose Jacobian column depends linearly on the others (removing it
        keeps the rank): at a singularity these are the joints that lose a
        direction. A redundant arm (n > 6) couples joints even when regular.
    tol : float
    """

    rank: npt.NDArray[np.int64]
    full_rank: int
    singular: npt.NDArray[np.bool_]
    singular_values: FloatArray
    smallest_singular_value: FloatArray
    lost_directions: FloatArray
    lost: npt.NDArray[np.bool_]
    coupled_joints: npt.NDArray[np.bool_]
    tol: float

    def describe(self) -> str:
        """One line of text for a single configuration (for the CLI and the REPL)."""
        if self.rank.ndim != 0:
            return f"SingularityReport of {self.rank.size} configurations"
        sigma = float(self.smallest_singular_value)
        if not bool(self.singular):
            return f"regular: rank {int(self.rank)} of {self.full_rank}, smallest σ {sigma:.3g}"
        joints = ", ".join(str(i + 1) for i in np.flatnonzero(self.coupled_joints))
        lost = [
            _twist_text(self.lost_directions[:, i]) for i in np.flatnonzero(self.lost)
        ]
        return (
            f"singular: rank {int(self.rank)} of {self.full_rank}, smallest σ {sigma:.3g}; "
            f"joints {joints} lose a direction; lost tool twist(s): {'; '.join(lost)}"
        )


def singularity(
    robot: Robot, q: npt.ArrayLike, *, tol: float = DEFAULT_RANK_TOL
) -> SingularityReport:
    r"""Rank, smallest singular value and lost directions of ``robot.jacobian(q)``.

    Parameters
    ----------
    robot : Robot
    q : (..., n) array_like
        Joint values [rad or m].
    tol : float
        Singular values below ``tol`` count as zero; a finite number >= 0.

    Returns
    -------
    SingularityReport

    Raises
    ------
    DHKinError
        ``tol`` is negative, NaN or infinite, or ``q`` is not a valid joint vector.

    Examples
    --------
    The spherical wrist (seed Example 3.3) is singular where θ5 = 0: joints 4
    and 6 turn about one axis and the tool loses one rotation.

    >>> from dhkin import Robot
    >>> wrist = Robot.from_table([(0, -np.pi / 2, 0, 0), (0, np.pi / 2, 0, 0), (0, 0, 0.1, 0)])
    >>> report = singularity(wrist, [0.3, 0.0, -0.2])
    >>> bool(report.singular), int(report.rank), report.coupled_joints.tolist()
    (True, 2, [True, False, True])
    """
    tol = as_tolerance(tol)
    J = robot.jacobian(q)
    n = J.shape[-1]
    k = min(6, n)
    U, sigma, _ = np.linalg.svd(J)
    sigma = sigma[..., :k]
    rank = np.sum(sigma > tol, axis=-1)
    # rank of J with column i removed, for every i: (..., n)
    if n > 1:
        others = np.stack([np.delete(J, i, axis=-1) for i in range(n)], axis=-3)
        sigma_without = np.linalg.svd(others, compute_uv=False)
        rank_without = np.sum(sigma_without > tol, axis=-1)
    else:
        rank_without = np.zeros((*J.shape[:-2], 1), dtype=np.int64)
    coupled = rank_without == rank[..., None]
    return SingularityReport(
        rank=rank,
        full_rank=k,
        singular=rank < k,
        singular_values=sigma,
        smallest_singular_value=sigma[..., -1],
        lost_directions=U[..., :, :k],
        lost=sigma <= tol,
        coupled_joints=coupled,
        tol=float(tol),
    )


def _twist_text(direction: FloatArray) -> str:
    """A unit twist as text, for example ``+0.71 vx -0.71 wz``."""
    terms = [
        f"{value:+.2f} {name}"
        for value, name in zip(direction, _TWIST_NAMES)
        if abs(value) > 5e-3
    ]
    return " ".join(terms)
