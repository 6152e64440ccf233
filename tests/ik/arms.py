"""Random arms of the closed-form families, in both DH conventions, for the IK tests (issue 3).

Every builder takes an ``np.random.Generator`` and returns a standard-DH Robot
with random link constants of the family; :func:`as_modified` re-enters the same
geometry as a modified-DH (Craig) table.
"""

from __future__ import annotations

import numpy as np

from dhkin import Robot
from dhkin.transforms import homogeneous, rot_x, trans_x

HALF_PI = np.pi / 2


def _length(rng: np.random.Generator, low: float = 0.05, high: float = 0.6) -> float:
    return float(rng.uniform(low, high) * rng.choice([-1.0, 1.0]))


def _twist(rng: np.random.Generator) -> float:
    return float(rng.choice([HALF_PI, -HALF_PI]))


def _frame(rng: np.random.Generator) -> np.ndarray:
    """A random rigid transform (base or tool)."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(-np.pi, np.pi)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return homogeneous(R, rng.uniform(-0.3, 0.3, size=3))


def _wrist_rows(rng: np.random.Generator) -> list[tuple[float, float, float, float]]:
    """Rows 4-6 of a spherical wrist: a4 = a5 = d5 = 0, twists ±90°, any d4, d6."""
    return [
        (0.0, _twist(rng), _length(rng), float(rng.uniform(-np.pi, np.pi))),
        (0.0, _twist(rng), 0.0, float(rng.uniform(-np.pi, np.pi))),
        (_length(rng, 0.0, 0.1), float(rng.uniform(-np.pi, np.pi)), _length(rng),
         float(rng.uniform(-np.pi, np.pi))),
    ]


def elbow_arm(rng: np.random.Generator, frames: bool = True) -> Robot:
    """6R: axes 2 ∥ 3 (α2 = 0), arbitrary a1, d1, α1 = ±90°, offsets, then a spherical wrist."""
    rows = [
        (_length(rng, 0.0, 0.3), _twist(rng), _length(rng), float(rng.uniform(-np.pi, np.pi))),
        (_length(rng, 0.2, 0.6), 0.0, _length(rng, 0.0, 0.2), float(rng.uniform(-np.pi, np.pi))),
        (_length(rng, 0.0, 0.2), _twist(rng), _length(rng, 0.0, 0.2),
         float(rng.uniform(-np.pi, np.pi))),
        *_wrist_rows(rng),
    ]
    rows[3] = (0.0, rows[3][1], _length(rng, 0.2, 0.6), rows[3][3])
    return _robot(rows, "RRRRRR", rng, frames)


def pieper_arm(rng: np.random.Generator, frames: bool = True) -> Robot:
    """6R: arbitrary first three links (any twists, lengths, offsets), then a spherical wrist."""
    rows = [(_length(rng), float(rng.uniform(-np.pi, np.pi)), _length(rng),
             float(rng.uniform(-np.pi, np.pi))) for _ in range(3)]
    rows += _wrist_rows(rng)
    rows[3] = (0.0, rows[3][1], _length(rng, 0.2, 0.6), rows[3][3])
    return _robot(rows, "RRRRRR", rng, frames)


def shoulder_arm(rng: np.random.Generator, prismatic: bool = True, frames: bool = True) -> Robot:
    """Axes 1 and 2 meet (a1 = 0, α1 = ±90°), joint 3 prismatic or revolute, spherical wrist."""
    if prismatic:
        third = (0.0, 0.0, 0.5 + 0.3 * float(rng.uniform()), float(rng.uniform(-np.pi, np.pi)))
        second = (0.0, _twist(rng), _length(rng, 0.0, 0.2), float(rng.uniform(-np.pi, np.pi)))
    else:
        third = (_length(rng, 0.0, 0.1), _twist(rng), _length(rng, 0.0, 0.1),
                 float(rng.uniform(-np.pi, np.pi)))
        second = (_length(rng, 0.2, 0.5), _twist(rng), _length(rng, 0.0, 0.2),
                  float(rng.uniform(-np.pi, np.pi)))
    rows = [
        (0.0, _twist(rng), _length(rng), float(rng.uniform(-np.pi, np.pi))),
        second,
        third,
        *_wrist_rows(rng),
    ]
    rows[3] = (0.0, rows[3][1], _length(rng, 0.2, 0.6) if not prismatic else 0.0, rows[3][3])
    return _robot(rows, "RRPRRR" if prismatic else "RRRRRR", rng, frames)


def ur_arm(rng: np.random.Generator, frames: bool = True) -> Robot:
    """6R: axes 2 ∥ 3 ∥ 4 (α2 = α3 = 0), axes 5 and 6 meet (a5 = 0), offsets d4, d5, d6."""
    rows = [
        (_length(rng, 0.0, 0.1), _twist(rng), _length(rng), float(rng.uniform(-np.pi, np.pi))),
        (_length(rng, 0.2, 0.6), 0.0, 0.0, float(rng.uniform(-np.pi, np.pi))),
        (_length(rng, 0.2, 0.6), 0.0, 0.0, float(rng.uniform(-np.pi, np.pi))),
        (0.0, _twist(rng), _length(rng, 0.05, 0.2), float(rng.uniform(-np.pi, np.pi))),
        (0.0, _twist(rng), _length(rng, 0.05, 0.2), float(rng.uniform(-np.pi, np.pi))),
        (0.0, 0.0, _length(rng, 0.05, 0.2), float(rng.uniform(-np.pi, np.pi))),
    ]
    return _robot(rows, "RRRRRR", rng, frames)


def scara_arm(rng: np.random.Generator, frames: bool = True) -> Robot:
    """RRPR with every axis parallel (α = 0 or π)."""
    rows = [
        (_length(rng, 0.2, 0.5), float(rng.choice([0.0, np.pi])), _length(rng), 0.0),
        (_length(rng, 0.2, 0.5), float(rng.choice([0.0, np.pi])), 0.0, 0.0),
        (0.0, 0.0, 0.0, float(rng.uniform(-np.pi, np.pi))),
        (_length(rng, 0.0, 0.1), 0.0, _length(rng), float(rng.uniform(-np.pi, np.pi))),
    ]
    return _robot(rows, "RRPR", rng, frames, tool=False)


def _robot(rows: list[tuple[float, float, float, float]], kinds: str, rng: np.random.Generator,
           frames: bool, tool: bool = True) -> Robot:
    base = _frame(rng) if frames else None
    tool_frame = _frame(rng) if frames and tool else None
    return Robot.from_table(rows, joints=kinds, base=base, tool=tool_frame)


def as_modified(robot: Robot) -> Robot:
    """The same geometry as a modified-DH table (Craig).

    Standard links regroup as :math:`R_z T_z (T_x R_x R_z T_z) \\cdots T_x R_x`, and
    :math:`T_x(a) R_x(\\alpha)` commute, so modified joint i carries
    :math:`(a_{i-1}, \\alpha_{i-1}, d_i, \\theta_i)` and the tool absorbs the last
    :math:`T_x(a_n) R_x(\\alpha_n)`.
    """
    table = np.asarray(robot.table)
    rows = []
    for i in range(robot.n):
        a_prev, alpha_prev = (table[i - 1, 0], table[i - 1, 1]) if i else (0.0, 0.0)
        rows.append((a_prev, alpha_prev, table[i, 2], table[i, 3]))
    last = trans_x(table[-1, 0]) @ rot_x(table[-1, 1])
    return Robot.from_table(rows, joints=robot.kinds, convention="modified",
                            base=robot.base, tool=last @ robot.tool)


CLOSED_FORM_ARMS = {
    "elbow": elbow_arm,
    "stanford": shoulder_arm,
    "shoulder-revolute": lambda rng: shoulder_arm(rng, prismatic=False),
    "ur": ur_arm,
    "scara": scara_arm,
    "pieper": pieper_arm,
}
"""A builder of random arms for each closed-form family."""


def random_q(
    robot: Robot, rng: np.random.Generator, size: int | tuple[int, ...] = ()
) -> np.ndarray:
    """Joint values inside the limits (revolute in (-π, π) where unlimited, slides in (0.3, 1))."""
    shape = (size,) if isinstance(size, int) else size
    lower, upper = robot.qlim
    revolute = np.array([kind == "R" for kind in robot.kinds])
    low = np.where(np.isfinite(lower), lower, np.where(revolute, -np.pi, 0.3))
    high = np.where(np.isfinite(upper), upper, np.where(revolute, np.pi, 1.0))
    return rng.uniform(low, high, size=(*shape, robot.n))


def unlimited(robot: Robot) -> Robot:
    """The same arm with every joint limit removed (solvers then return every solution)."""
    return robot.replace(joints=tuple(
        type(joint)(**{field: getattr(joint, field) for field in ("a", "alpha", "offset", "name")},
                    **({"d": joint.d} if joint.kind == "R" else {"theta": joint.theta}))
        for joint in robot.joints))


def joint_gap(robot: Robot, q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Largest joint difference, revolute joints modulo 2π."""
    revolute = np.array([kind == "R" for kind in robot.kinds])
    diff = q - q_ref
    diff = np.where(revolute, np.angle(np.exp(1j * diff)), diff)
    return np.max(np.abs(diff), axis=-1)


def sample_q(robot, rng, count):
    """Joint values inside the limits (±π or ±0.5 m where unlimited), (count, n)."""
    low, high = robot.qlim
    revolute = np.array([kind == "R" for kind in robot.kinds])
    default = np.where(revolute, np.pi, 0.5)
    low = np.where(np.isfinite(low), low, -default)
    high = np.where(np.isfinite(high), high, default)
    return rng.uniform(low, high, size=(count, robot.n))


def pose_errors(robot, q, T):
    """Position [m] and orientation [rad] error of fk(q) against T, from the rotation angle."""
    F = robot.fk(q)
    position = np.linalg.norm(F[..., :3, 3] - T[..., :3, 3], axis=-1)
    M = T[..., :3, :3] @ np.swapaxes(F[..., :3, :3], -1, -2)
    cosine = np.clip((np.trace(M, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    skew = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0],
                     M[..., 1, 0] - M[..., 0, 1]], axis=-1)
    angle = np.arctan2(np.linalg.norm(skew, axis=-1) / 2, cosine)
    return position, angle
