"""Reachability: which poses an arm reaches, why not, and a map of a plane or a box.

:func:`reachable` is what :meth:`dhkin.Robot.reachable` calls: one batched IK call
(:func:`dhkin.ik.solve`, ``check=False`` where the compiled closed form is exact
by construction) and its solution counts, so it costs what that IK costs; the
reason of an unreachable pose is the IK's, written when first read.
:func:`reachability_map` counts the solutions of one orientation over a grid of
positions (the figure of it is drawn by :mod:`dhkin.plotting`).

Examples
--------
>>> import numpy as np, dhkin
>>> robot = dhkin.models.puma560()
>>> T = robot.fk(np.zeros((2, 6)))
>>> T[1, 0, 3] = 5.0  # 5 m away
>>> result = robot.reachable(T)
>>> result.mask, result.count
(array([ True, False]), array([4, 0]))
>>> result.reason[1][:33], result.reason[0]
('unreachable: the wrist centre is ', '')
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_float_array, as_rotation
from dhkin.errors import DHKinError, InvalidPoseError
from dhkin.ik.result import IKBatchResult, ReasonTable

if TYPE_CHECKING:
    from dhkin.robot import Robot

__all__ = ["Reachability", "ReachabilityMap", "reachability_map", "reachable"]

FloatArray = npt.NDArray[np.float64]

_CHUNK = 65536
"""Poses per IK call of a reachability map (bounds the memory)."""


@dataclass(frozen=True, eq=False)
class Reachability:
    """Which of a batch of poses the arm reaches.

    ``np.asarray(result)`` is the mask, so the result stands in for it.

    Attributes
    ----------
    mask : (...) ndarray of bool
        True where the pose has at least one solution (inside the joint limits,
        with ``limits=True``); the leading shape of the poses.
    count : (...) ndarray of int
        The number of solutions of each pose.
    reason : sequence of str
        Flat over the poses (index ``np.ravel_multi_index``): why each unreachable
        pose is unreachable, in numbers; "" where it is reached.
    """

    mask: npt.NDArray[np.bool_]
    count: npt.NDArray[np.int64]
    reason: Sequence[str]

    def __array__(self, dtype: Any = None, copy: Any = None) -> npt.NDArray[Any]:
        return self.mask if dtype is None else self.mask.astype(dtype)

    def __len__(self) -> int:
        return len(self.mask)

    def __getitem__(self, index: Any) -> Any:
        return self.mask[index]

    def __invert__(self) -> npt.NDArray[np.bool_]:
        return ~self.mask

    def __bool__(self) -> bool:
        return bool(self.mask.all())

    def __repr__(self) -> str:
        return f"Reachability({int(self.mask.sum())} of {self.mask.size} poses reached)"


def reachable(robot: Robot, T: npt.ArrayLike, *, limits: bool = True,
              method: str = "auto", **options: Any) -> Reachability:
    """Which poses ``T`` (..., 4, 4) the arm reaches, with a reason for each it does not.

    Parameters
    ----------
    robot : Robot
    T : (..., 4, 4) array_like
        Tool poses in the world frame.
    limits : bool
        Count only solutions inside the joint limits.
    method : {"auto", "analytic", "numeric"}
        As for :meth:`dhkin.Robot.ik` (arms without a closed form are tried
        numerically: a pose reported unreachable then is one that did not converge).
    **options
        Passed to :meth:`dhkin.Robot.ik`.

    Returns
    -------
    Reachability
    """
    poses = as_float_array(T, "T")
    if poses.ndim < 2 or poses.shape[-2:] != (4, 4):
        raise InvalidPoseError(f"`T` must have shape (..., 4, 4), got {poses.shape}.")
    shape = poses.shape[:-2]
    flat = poses.reshape(-1, 4, 4)
    if method != "numeric" and not options:  # the compiled closed forms: exact, no fk check
        result = robot.ik(flat, limits=limits, method=method, check=False)
    else:
        result = robot.ik(flat, limits=limits, method=method, **options)
    assert isinstance(result, IKBatchResult)
    count = np.asarray(result.count, dtype=np.int64)
    reasons = result.reason
    unreached = ReasonTable(count == 0, lambda k: reasons[k])  # written when read
    count = count.reshape(shape)
    return Reachability(mask=np.asarray(count > 0), count=count, reason=unreached)


@dataclass(frozen=True, eq=False)
class ReachabilityMap:
    """The solutions of one tool orientation over a grid of positions.

    Attributes
    ----------
    x, y, z : (nx,), (ny,), (nz,) ndarray
        The grid coordinates [m, world frame]; one of them of length 1 for a plane.
    orientation : (3, 3) ndarray
        The tool rotation of every pose.
    count : (nx, ny, nz) ndarray of int
        The number of solutions at each grid point (0: unreachable).
    """

    x: FloatArray
    y: FloatArray
    z: FloatArray
    orientation: FloatArray
    count: npt.NDArray[np.int64]

    @property
    def mask(self) -> npt.NDArray[np.bool_]:
        """(nx, ny, nz) bool: the reached grid points."""
        return self.count > 0

    @property
    def points(self) -> FloatArray:
        """(nx, ny, nz, 3): the position of every grid point."""
        return np.stack(np.meshgrid(self.x, self.y, self.z, indexing="ij"), axis=-1)

    @property
    def fraction(self) -> float:
        """The fraction of grid points reached."""
        return float(self.mask.mean())


def reachability_map(robot: Robot, orientation: npt.ArrayLike, x: npt.ArrayLike,
                     y: npt.ArrayLike, z: npt.ArrayLike, *, limits: bool = True,
                     ) -> ReachabilityMap:
    """Which positions of a grid the arm reaches with the tool held at ``orientation``.

    Parameters
    ----------
    robot : Robot
    orientation : (3, 3) array_like
        The tool rotation in the world frame.
    x, y, z : array_like
        Grid coordinates along each world axis [m]; a single number for a plane
        (``z=0.3``: the horizontal plane at 0.3 m), three arrays for a box.
    limits : bool
        Count only solutions inside the joint limits.

    Returns
    -------
    ReachabilityMap

    Examples
    --------
    >>> import numpy as np, dhkin
    >>> grid = reachability_map(dhkin.models.puma560(), np.diag([1.0, -1.0, -1.0]),
    ...                         np.linspace(-1, 1, 21), np.linspace(-1, 1, 21), 0.2)
    >>> grid.count.shape, int(grid.count.max()), round(grid.fraction, 3)  # tool pointing down
    ((21, 21, 1), 4, 0.381)
    """
    R = as_rotation(orientation, "orientation")
    if R.shape != (3, 3):
        raise DHKinError(f"`orientation` must be one (3, 3) rotation, got {R.shape}.")
    axes = []
    for name, values in (("x", x), ("y", y), ("z", z)):
        array = np.atleast_1d(as_float_array(values, name))
        if array.ndim != 1 or not array.size or not np.isfinite(array).all():
            raise DHKinError(f"`{name}` must be a finite number or a 1-D array of them, "
                             f"got shape {array.shape}.")
        axes.append(array)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    counts = np.zeros(grid.shape[0], dtype=np.int64)
    for start in range(0, grid.shape[0], _CHUNK):
        part = grid[start:start + _CHUNK]
        poses = np.broadcast_to(np.eye(4), (part.shape[0], 4, 4)).copy()
        poses[:, :3, :3] = R
        poses[:, :3, 3] = part
        counts[start:start + part.shape[0]] = reachable(robot, poses, limits=limits).count
    shape = tuple(axis.size for axis in axes)
    return ReachabilityMap(x=axes[0], y=axes[1], z=axes[2], orientation=R,
                           count=counts.reshape(shape))
