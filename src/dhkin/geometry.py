"""The robot's geometry that the figures and the viewer both draw by.

- :func:`characteristic_length`: a length [m] that sizes a drawing of the robot (its
  frames, joints and the camera of :mod:`dhkin.viewer`, the triads of
  :mod:`dhkin.plotting`);
- :func:`joint_ranges`: the range of each joint, its limits or a default (the
  viewer's sliders, the samples of :func:`dhkin.plotting.plot_workspace`);
- :func:`home`: the zero configuration moved into the joint limits, where a page or
  a figure starts.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dhkin.robot import Robot

__all__ = ["characteristic_length", "home", "joint_ranges"]

FloatArray = npt.NDArray[np.float64]


def characteristic_length(robot: Robot) -> float:
    """A length [m] that sizes the drawing of ``robot``: the sum of its link dimensions.

    The sum over links of :math:`|a_i|` and :math:`|d_i|` at q = 0, the largest
    finite travel of each prismatic joint, and the tool's offset; 1 m for a robot
    with none of these.

    Examples
    --------
    >>> float(characteristic_length(Robot.from_table([(1.0, 0, 0, 0), (0.5, 0, 0, 0)])))
    1.5
    """
    table = np.asarray(robot.table)
    total = float(np.sum(np.abs(table[:, 0])) + np.sum(np.abs(table[:, 2])))
    for i, kind in enumerate(robot.kinds):
        low, high = robot.qlim[:, i]
        if kind == "P" and np.isfinite(low) and np.isfinite(high):
            total += max(abs(float(low)), abs(float(high)))
    total += float(np.linalg.norm(robot.tool[:3, 3]))
    return total if total > 0.0 else 1.0


def joint_ranges(robot: Robot) -> FloatArray:
    """The range of each joint, ``(2, n)`` [rad or m]: its limits, or a default.

    Unlimited revolute joints range over [−π, π]; unlimited prismatic joints over
    [0, L], L the :func:`characteristic_length`. A one-sided limit keeps its finite
    side. Used for the viewer's sliders and for sampling the workspace.

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0), (0, 0, 0, 0)], joints="RP")
    >>> joint_ranges(robot).round(4)
    array([[-3.1416,  0.    ],
           [ 3.1416,  1.    ]])
    """
    low, high = np.array(robot.qlim, dtype=float)
    prismatic = np.array([kind == "P" for kind in robot.kinds])
    width = np.where(prismatic, characteristic_length(robot), 2.0 * np.pi)
    default_low = np.where(prismatic, 0.0, -np.pi)
    low_finite, high_finite = np.isfinite(low), np.isfinite(high)
    low = np.where(low_finite, low, np.where(high_finite, high - width, default_low))
    high = np.where(high_finite, high, low + width)
    return np.stack([low, high])


def home(robot: Robot) -> FloatArray:
    """The zero configuration moved into the joint limits, ``(n,)``.

    Examples
    --------
    >>> robot = Robot.from_table([(0, 0, 0, 0)], joints="P", qlim=[(0.2, 1.0)])
    >>> home(robot)
    array([0.2])
    """
    return np.clip(np.zeros(robot.n), robot.qlim[0], robot.qlim[1])
