r"""The DH chain (3.5) compiled (numba): a pose carried through the links as 12 scalars.

A *frame* is the tuple ``(x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2)`` of its
three rotation columns x, y, z and its origin p. The chain's constants come packed
in one flat array (:attr:`dhkin._kernels.Chain.packed`, layout below); a standard-DH
link with columns x, y, z and origin p is applied as

.. math::
    u = x c_\theta + y s_\theta,\quad w = y c_\theta - x s_\theta,\quad
    p \leftarrow p + d z + a u,\quad
    (x, y, z) \leftarrow (u,\ w c_\alpha + z s_\alpha,\ z c_\alpha - w s_\alpha)

and a modified-DH link as :math:`R_x(\alpha_{i-1}) T_x(a_{i-1})`, then
:math:`R_z(\theta_i) T_z(d_i)`. The NumPy twin is :func:`dhkin._kernels.chain_numpy`
(and :meth:`dhkin.Robot.fk`, :meth:`~dhkin.Robot.jacobian`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._compiled.transforms import rotation_log

__all__ = [
    "BASE",
    "KIND",
    "LINKS",
    "PRISMATIC",
    "TOOL",
    "apply_joint",
    "apply_joint_at",
    "apply_link",
    "apply_tool",
    "base_frame",
    "dh_transform",
    "jacobian",
    "jacobian_columns",
    "joint_link",
    "pose_distance",
    "pose_error",
    "write_frame",
    "write_pose",
]

INLINE = ("jacobian", "jacobian_columns", "pose_error")
"""Functions that :func:`dhkin._compiled.compile_functions` inlines into their callers
(at numba's level): a call passing arrays costs reference counting (atomic) on each of
them, once per step of an iteration (measured: +8-10% CPU per target of the numerical
solver, ``benchmarks/ik_numeric.py``)."""

FloatArray = npt.NDArray[np.float64]
Frame = tuple[float, float, float, float, float, float, float, float, float, float, float, float]
Twist = tuple[float, float, float, float, float, float]

# the packed chain: [modified, has_tool, base (16), tool (16), links (6 n)]
BASE, TOOL, LINKS = 2, 18, 34
"""Offsets of the base, the tool and the links in :attr:`dhkin._kernels.Chain.packed`."""
KIND, A, COS_ALPHA, SIN_ALPHA, D, THETA = range(6)
"""Columns of a link row: kind (:data:`PRISMATIC` or 0), a, cos α, sin α, d, θ."""
PRISMATIC = 1.0


def apply_link(frame: Any, modified: bool, a: float, ca: float, sa: float, d: float,
               ct: float, st: float) -> Frame:  # pragma: no cover - compiled by numba
    """``frame`` times one A-matrix (3.10), or Craig's for ``modified``."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = frame
    if modified:
        p0 += a * x0
        p1 += a * x1
        p2 += a * x2
        w0 = y0 * ca + z0 * sa
        w1 = y1 * ca + z1 * sa
        w2 = y2 * ca + z2 * sa
        z0 = z0 * ca - y0 * sa
        z1 = z1 * ca - y1 * sa
        z2 = z2 * ca - y2 * sa
        u0 = x0 * ct + w0 * st
        u1 = x1 * ct + w1 * st
        u2 = x2 * ct + w2 * st
        y0 = w0 * ct - x0 * st
        y1 = w1 * ct - x1 * st
        y2 = w2 * ct - x2 * st
        p0 += d * z0
        p1 += d * z1
        p2 += d * z2
        return (u0, u1, u2, y0, y1, y2, z0, z1, z2, p0, p1, p2)
    u0 = x0 * ct + y0 * st
    u1 = x1 * ct + y1 * st
    u2 = x2 * ct + y2 * st
    w0 = y0 * ct - x0 * st
    w1 = y1 * ct - x1 * st
    w2 = y2 * ct - x2 * st
    p0 = (p0 + d * z0) + a * u0
    p1 = (p1 + d * z1) + a * u1
    p2 = (p2 + d * z2) + a * u2
    return (
        u0,
        u1,
        u2,
        w0 * ca + z0 * sa,
        w1 * ca + z1 * sa,
        w2 * ca + z2 * sa,
        z0 * ca - w0 * sa,
        z1 * ca - w1 * sa,
        z2 * ca - w2 * sa,
        p0,
        p1,
        p2,
    )


def base_frame(packed: Any) -> Frame:  # pragma: no cover - compiled by numba
    """The base frame of a packed chain."""
    b = BASE
    return (
        packed[b + 0],
        packed[b + 4],
        packed[b + 8],
        packed[b + 1],
        packed[b + 5],
        packed[b + 9],
        packed[b + 2],
        packed[b + 6],
        packed[b + 10],
        packed[b + 3],
        packed[b + 7],
        packed[b + 11],
    )


def write_frame(out: Any, k: int, m: int, frame: Any) -> None:  # pragma: no cover
    """``frame`` into ``out[k, m]`` of an (N, M, 4, 4) array."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = frame
    out[k, m, 0, 0], out[k, m, 0, 1], out[k, m, 0, 2], out[k, m, 0, 3] = x0, y0, z0, p0
    out[k, m, 1, 0], out[k, m, 1, 1], out[k, m, 1, 2], out[k, m, 1, 3] = x1, y1, z1, p1
    out[k, m, 2, 0], out[k, m, 2, 1], out[k, m, 2, 2], out[k, m, 2, 3] = x2, y2, z2, p2
    out[k, m, 3, 0], out[k, m, 3, 1], out[k, m, 3, 2], out[k, m, 3, 3] = 0.0, 0.0, 0.0, 1.0


def write_pose(pose: Any, frame: Any) -> None:  # pragma: no cover
    """``frame`` into the (4, 4) array ``pose``."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = frame
    pose[0, 0], pose[0, 1], pose[0, 2], pose[0, 3] = x0, y0, z0, p0
    pose[1, 0], pose[1, 1], pose[1, 2], pose[1, 3] = x1, y1, z1, p1
    pose[2, 0], pose[2, 1], pose[2, 2], pose[2, 3] = x2, y2, z2, p2
    pose[3, 0], pose[3, 1], pose[3, 2], pose[3, 3] = 0.0, 0.0, 0.0, 1.0


def apply_tool(frame: Any, packed: Any) -> Frame:  # pragma: no cover
    """``frame`` composed with the packed chain's tool transform."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = frame
    t = packed[TOOL : TOOL + 16]
    return (
        x0 * t[0] + y0 * t[4] + z0 * t[8],
        x1 * t[0] + y1 * t[4] + z1 * t[8],
        x2 * t[0] + y2 * t[4] + z2 * t[8],
        x0 * t[1] + y0 * t[5] + z0 * t[9],
        x1 * t[1] + y1 * t[5] + z1 * t[9],
        x2 * t[1] + y2 * t[5] + z2 * t[9],
        x0 * t[2] + y0 * t[6] + z0 * t[10],
        x1 * t[2] + y1 * t[6] + z1 * t[10],
        x2 * t[2] + y2 * t[6] + z2 * t[10],
        p0 + x0 * t[3] + y0 * t[7] + z0 * t[11],
        p1 + x1 * t[3] + y1 * t[7] + z1 * t[11],
        p2 + x2 * t[3] + y2 * t[7] + z2 * t[11],
    )


def joint_link(packed: Any, j: int, value: float) -> tuple[float, float]:  # pragma: no cover
    """(d, θ) of joint j at joint value ``value``: θ = q + offset of a revolute joint,
    d = q + offset of a prismatic one."""
    row = LINKS + 6 * j
    if packed[row + KIND] == PRISMATIC:
        return value + packed[row + D], packed[row + THETA]
    return packed[row + D], value + packed[row + THETA]


def apply_joint_at(frame: Any, packed: Any, j: int, d: float, ct: float,
                   st: float) -> Frame:  # pragma: no cover - compiled by numba
    """``frame`` times joint j's A-matrix at its d and cos θ, sin θ (of
    :func:`joint_link`): a caller that needs the sines of many joints computes them
    together, where the processor overlaps them."""
    row = LINKS + 6 * j
    return apply_link(frame, packed[0] == 1.0, packed[row + A], packed[row + COS_ALPHA],
                      packed[row + SIN_ALPHA], d, ct, st)


def apply_joint(frame: Any, packed: Any, j: int, value: float) -> Frame:  # pragma: no cover
    """``frame`` times joint j's A-matrix at joint value ``value`` (θ = q + offset of a
    revolute joint, d = q + offset of a prismatic one)."""
    d, theta = joint_link(packed, j, value)
    return apply_joint_at(frame, packed, j, d, np.cos(theta), np.sin(theta))


def jacobian(q: Any, packed: Any, J: Any, work: Any) -> Frame:  # pragma: no cover - numba
    r"""The tool frame of ``q`` (n,), and its geometric Jacobian into ``J`` (6, n).

    Rows :math:`[v; \omega]` in the world, as :meth:`dhkin.Robot.jacobian`: a revolute
    column :math:`[z \times (o_e - o);\ z]`, a prismatic one :math:`[z;\ 0]`, with z, o
    the axis and a point of joint i (frame i - 1 in standard DH, frame i in modified
    DH) and :math:`o_e` the tool origin. ``work`` (n, 6) receives each joint's z, o.
    """
    n = q.shape[0]
    modified = packed[0] == 1.0
    frame = base_frame(packed)
    for j in range(n):
        if not modified:
            for r in range(3):
                work[j, r] = frame[6 + r]
                work[j, 3 + r] = frame[9 + r]
        frame = apply_joint(frame, packed, j, q[j])
        if modified:
            for r in range(3):
                work[j, r] = frame[6 + r]
                work[j, 3 + r] = frame[9 + r]
    if packed[1] == 1.0:
        frame = apply_tool(frame, packed)
    jacobian_columns(frame, packed, work, J, n)
    return frame


def jacobian_columns(frame: Any, packed: Any, work: Any, J: Any,
                     n: int) -> None:  # pragma: no cover - numba
    r"""The columns of :func:`jacobian` into ``J`` (6, n) from the tool ``frame`` and each
    joint's z and o in ``work`` (n, 6): :math:`[z \times (o_e - o);\ z]` of a revolute
    joint, :math:`[z;\ 0]` of a prismatic one."""
    for j in range(n):
        zx, zy, zz = work[j, 0], work[j, 1], work[j, 2]
        if packed[LINKS + 6 * j + KIND] == PRISMATIC:
            J[0, j], J[1, j], J[2, j] = zx, zy, zz
            J[3, j] = J[4, j] = J[5, j] = 0.0
        else:
            rx, ry, rz = frame[9] - work[j, 3], frame[10] - work[j, 4], frame[11] - work[j, 5]
            J[0, j] = zy * rz - zz * ry
            J[1, j] = zz * rx - zx * rz
            J[2, j] = zx * ry - zy * rx
            J[3, j], J[4, j], J[5, j] = zx, zy, zz


def pose_distance(frame: Any, T: Any, n: int) -> float:  # pragma: no cover - compiled by numba
    """Pose error |p - p*| + angle(Rᵀ R*) of ``frame`` against ``T[n]`` (4, 4), as
    :func:`dhkin.ik.polish.pose_distance`; the angle by its series where it
    is small (below 1e-4 rad: exact)."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = frame
    dp = math.sqrt((p0 - T[n, 0, 3]) ** 2 + (p1 - T[n, 1, 3]) ** 2 + (p2 - T[n, 2, 3]) ** 2)
    # E = R^T T[:3, :3], rows of R^T are the columns x, y, z
    e00 = x0 * T[n, 0, 0] + x1 * T[n, 1, 0] + x2 * T[n, 2, 0]
    e11 = y0 * T[n, 0, 1] + y1 * T[n, 1, 1] + y2 * T[n, 2, 1]
    e22 = z0 * T[n, 0, 2] + z1 * T[n, 1, 2] + z2 * T[n, 2, 2]
    e01 = x0 * T[n, 0, 1] + x1 * T[n, 1, 1] + x2 * T[n, 2, 1]
    e10 = y0 * T[n, 0, 0] + y1 * T[n, 1, 0] + y2 * T[n, 2, 0]
    e02 = x0 * T[n, 0, 2] + x1 * T[n, 1, 2] + x2 * T[n, 2, 2]
    e20 = z0 * T[n, 0, 0] + z1 * T[n, 1, 0] + z2 * T[n, 2, 0]
    e12 = y0 * T[n, 0, 2] + y1 * T[n, 1, 2] + y2 * T[n, 2, 2]
    e21 = z0 * T[n, 0, 1] + z1 * T[n, 1, 1] + z2 * T[n, 2, 1]
    sx, sy, sz = e21 - e12, e02 - e20, e10 - e01
    y = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
    x = 0.5 * (e00 + e11 + e22 - 1.0)
    if y < 1e-4 * x:
        t = y / x
        return dp + t * (1.0 - t * t * (1.0 / 3.0 - 0.2 * t * t))
    return dp + math.atan2(y, x)


def pose_error(frame: Any, T: Any, n: int) -> Twist:  # pragma: no cover - compiled by numba
    r"""The pose error twist :math:`[p^* - p;\ \log(R^* R^T)^\vee]` of ``frame`` against
    ``T[n]`` (4, 4), as :func:`dhkin.ik.polish.pose_error` (the rotation vector of
    :func:`~dhkin._compiled.transforms.rotation_log`)."""
    x0, x1, x2, y0, y1, y2, z0, z1, z2, p0, p1, p2 = frame
    # M = R* R^T, row r: R*[r] against the rows of R (x_r, y_r, z_r)
    M = (T[n, 0, 0] * x0 + T[n, 0, 1] * y0 + T[n, 0, 2] * z0,
         T[n, 0, 0] * x1 + T[n, 0, 1] * y1 + T[n, 0, 2] * z1,
         T[n, 0, 0] * x2 + T[n, 0, 1] * y2 + T[n, 0, 2] * z2,
         T[n, 1, 0] * x0 + T[n, 1, 1] * y0 + T[n, 1, 2] * z0,
         T[n, 1, 0] * x1 + T[n, 1, 1] * y1 + T[n, 1, 2] * z1,
         T[n, 1, 0] * x2 + T[n, 1, 1] * y2 + T[n, 1, 2] * z2,
         T[n, 2, 0] * x0 + T[n, 2, 1] * y0 + T[n, 2, 2] * z0,
         T[n, 2, 0] * x1 + T[n, 2, 1] * y1 + T[n, 2, 2] * z1,
         T[n, 2, 0] * x2 + T[n, 2, 1] * y2 + T[n, 2, 2] * z2)
    rx, ry, rz = rotation_log(M)
    return (T[n, 0, 3] - p0, T[n, 1, 3] - p1, T[n, 2, 3] - p2, rx, ry, rz)


def dh_transform(a: float, alpha: float, d: float, theta: float) -> Any:  # pragma: no cover
    """Standard DH A-matrix (3.10) as its top three rows, 12 scalars row-major
    (:func:`dhkin.joints.dh_transform`)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return (ct, -st * ca, st * sa, a * ct,
            st, ct * ca, -ct * sa, a * st,
            0.0, sa, ca, d)
