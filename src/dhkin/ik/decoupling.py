r"""Kinematic decoupling (seed §4.2) and the inverse orientation of a spherical wrist (§4.4).

With the last three axes meeting in the wrist centre :math:`o_c`, the pose
equation (4.2) splits into a position problem for the first three joints and an
orientation problem for the last three. In the seed's frames
:math:`o_c^0 = o - d_6 R k` (4.10) and :math:`R_6^3 = (R_3^0)^T R` (4.13); here
the same two steps are written for any frames, with base and tool removed first:
:func:`wrist_centre` maps the wrist centre at q = 0 through the target, and
:func:`wrist_angles` reads θ4, θ5, θ6 as ZYZ Euler angles (4.37)–(4.44) of the
wrist rotation expressed in the wrist's own frame.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from dhkin.ik.subproblems import constant, namespace
from dhkin.transforms import unit_axis_rotation, zyz_from_rotation

__all__ = ["FREE_TOL", "axis_rotation", "wrist_angles", "wrist_centre", "wrist_frame"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FREE_TOL = 1e-11
"""Sine of the wrist's middle angle below which its first angle is taken as free.

Below it the first angle (θ4) is fixed by the pose only to rounding divided by the
sine, while any value reproduces the pose to within twice the sine; it is set to
its value in ``q_near`` and the last angle absorbs the rest (§4.4, Figure 4.12).
The same bound frees θ6 of a UR-type arm when axis 6 lines up with axes 2–4.
"""


def axis_rotation(k: npt.ArrayLike, theta: npt.ArrayLike) -> FloatArray:
    r"""Rotation matrix :math:`\mathrm{rot}(k, \theta)` (Rodrigues), ``(..., 3, 3)``.

    ``k`` (..., 3) is a unit axis; ``theta`` (...) [rad]; shapes broadcast.

    >>> axis_rotation([0.0, 0.0, 1.0], np.pi / 2).round(12)
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    return unit_axis_rotation(k, theta)


def wrist_centre(G: FloatArray, centre: FloatArray) -> FloatArray:
    r"""Where the wrist centre must be: :math:`o_c = G\, c` (the seed's (4.10)).

    Parameters
    ----------
    G : (N, 4, 4) ndarray
        Target pose with the tool at q = 0 removed, :math:`T M^{-1}`, so that
        :math:`G = e^{[\xi_1] q_1}\cdots e^{[\xi_6] q_6}`.
    centre : (3,) ndarray
        The wrist centre at q = 0 (world) [m]. The last three joints turn about
        lines through it and leave it in place, so the first three must carry it
        to :math:`G c`; in the seed's frames this is :math:`o - d_6 R k`.

    Returns
    -------
    (N, 3) ndarray
        The wrist centre of the target [m].
    """
    xp = namespace(G)
    if xp is np:
        return np.einsum("nij,j->ni", G[:, :3, :3], centre) + G[:, :3, 3]
    return G[:, :3, :3] @ constant(xp, centre, G) + G[:, :3, 3]


def wrist_frame(h4: FloatArray, h5: FloatArray, h6: FloatArray) -> tuple[FloatArray, float]:
    r"""The wrist's own frame F = [h5 × h4, h5, h4] and the angle β of axis 6 about h5.

    In F the axes of joints 4 and 5 are z and y; axis 6, perpendicular to axis 5,
    is :math:`R_{y,\beta}\, z`. Requires h4 ⟂ h5 ⟂ h6.
    """
    F = np.stack([np.cross(h5, h4), h5, h4], axis=1)
    g = F.T @ h6
    return F, float(np.arctan2(g[0], g[2]))


def wrist_angles(
    R_wrist: FloatArray, F: FloatArray, beta: float, phi_free: FloatArray
) -> tuple[FloatArray, BoolArray, FloatArray]:
    r"""θ4, θ5, θ6 with rot(h4, θ4) rot(h5, θ5) rot(h6, θ6) = R, both solutions.

    In the wrist frame F this is :math:`F^T R F\, R_{y,\beta} = R_{z,\theta_4} R_{y,\theta_5+\beta}
    R_{z,\theta_6}`, the ZYZ Euler angles of the seed's (4.37)–(4.44) (through
    :func:`dhkin.transforms.zyz_from_rotation`), both solutions: θ5 and the "flip" −θ5.

    Parameters
    ----------
    R_wrist : (..., 3, 3) ndarray
        :math:`R_6^3` in world axes: :math:`(R_1 R_2 R_3)^T R_G` (4.13).
    F, beta
        From :func:`wrist_frame`.
    phi_free : (...) ndarray
        θ4 to use at the singular wrist, where only θ4 + θ6 (or θ4 − θ6) is fixed.

    Returns
    -------
    angles : (..., 2, 3) ndarray
        Rows (θ4, θ5, θ6): "no-flip" (sin of the Euler angle ≥ 0) then "flip" [rad].
    singular : (...) ndarray of bool
        Singular wrist (s5 below :data:`FREE_TOL`): both rows are equal.
    sin5 : (...) ndarray
        ``|sin|`` of the middle Euler angle, to flag nearly singular wrists.
    """
    xp = namespace(R_wrist)
    c, s = np.cos(beta), np.sin(beta)
    Ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    X = constant(xp, F.T, R_wrist) @ R_wrist @ constant(xp, F @ Ry, R_wrist)
    zyz = zyz_from_rotation(X, phi_singular=phi_free, tol=FREE_TOL)
    if xp is np:
        angles = zyz.angles.copy()
        angles[..., 1] -= beta
    else:
        shift = constant(xp, [0.0, beta, 0.0], R_wrist)
        angles = zyz.angles - shift
    sin5 = xp.hypot(X[..., 0, 2], X[..., 1, 2])
    return angles, zyz.singular, sin5
