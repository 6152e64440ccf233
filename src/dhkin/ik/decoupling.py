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

from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin.ik.subproblems import constant, namespace, rotate
from dhkin.tolerances import EXACT_TOL
from dhkin.transforms import unit_axis_rotation, wrap_angle, zyz_from_rotation

__all__ = ["FREE_TOL", "UNREACHED_TOL", "axis_rotation", "offset_centre",
           "tilt_correction", "tilt_rotation", "wrist_angles",
           "wrist_centre", "wrist_frame", "wrist_tilt"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FREE_TOL = 1e-11
"""Sine of the wrist's middle angle below which its first angle is taken as free.

Below it the first angle (θ4) is fixed by the pose only to rounding divided by the
sine, while any value reproduces the pose to within twice the sine; it is set to
its value in ``q_near`` and the last angle absorbs the rest (§4.4, Figure 4.12).
The same bound frees θ6 of a UR-type arm when axis 6 lines up with axes 2–4.
"""


UNREACHED_TOL = FREE_TOL * FREE_TOL
"""How far below 0 :math:`x_{13}^2 + x_{23}^2 - \\kappa^2` of a tilted wrist may fall by
rounding (:func:`tilt_correction`): the sine of its middle angle squared, so a wrist
within :data:`FREE_TOL` of its singularity still has its (double) solution."""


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


def offset_centre(G: Any, o5: FloatArray, d: float, h5: FloatArray, h6: FloatArray,
                  theta6: Any) -> Any:
    r"""Where joints 1–3 must put :math:`o_4` of a wrist whose centre is split along axis 5.

    Axes 4 and 6 cross axis 5 at :math:`o_4` and :math:`o_5 = o_4 + d\, h_5`
    (:func:`dhkin.ik.structure.wrist_offset`). Joints 4 and 5 leave :math:`o_4` in place
    and joint 6 turns it about axis 6, so :math:`G\, e^{-[\xi_6]\theta_6} o_4
    = G\,(o_5 - d\, \mathrm{rot}(h_6, -\theta_6)\, h_5)` is where joints 1–3 carry it:
    (4.10) with θ6 in it. The decoupling solves the wrist centre :math:`G c` first; its θ6,
    off by about d / (the arm's size), gives this centre to d² / size, exact for d ≲ 1e-8 m.

    Parameters
    ----------
    G : (N, 4, 4) ndarray
        The target with the tool at q = 0 removed (:func:`wrist_centre`).
    o5, d, h5, h6
        The wrist's point on axes 5 and 6, the split [m], and the axes (q = 0, world).
    theta6 : (N, ...) ndarray
        θ6 of each solution [rad].

    Returns
    -------
    (N, ..., 3) ndarray
        :math:`o_4` of each solution in the target [m].
    """
    xp = namespace(G, theta6)
    back = rotate(h6, -theta6, constant(xp, h5, G))  # rot(h6, -θ6) h5, (N, ..., 3)
    local = constant(xp, o5, G) - d * back
    extra = (1,) * (len(theta6.shape) - 1)
    R = xp.reshape(G[:, :3, :3], (G.shape[0], *extra, 3, 3))
    p = xp.reshape(G[:, :3, 3], (G.shape[0], *extra, 3))
    return (R @ local[..., None])[..., 0] + p


def wrist_frame(h4: FloatArray, h5: FloatArray, h6: FloatArray) -> tuple[FloatArray, float]:
    r"""The wrist's own frame F = [y × h4, y, h4] and the angle β of axis 6 about axis 5.

    ``y`` is h5 made perpendicular to h4 (h5 itself where they are perpendicular), so
    F is orthonormal; in F the axis of joint 4 is z and that of joint 5 is
    :math:`R_{x,\epsilon_4}\, y`, tilted towards z by the twist's departure from 90°
    (:func:`wrist_tilt`). Axis 6, tilted back by :math:`R_{x,-\epsilon_4}`, is
    :math:`R_{y,\beta} R_{x,-\epsilon_6}\, z`.
    """
    sine4 = float(h5 @ h4)
    y, cosine4 = h5, 1.0
    if sine4 != 0.0:
        y = h5 - sine4 * h4
        y = y / np.linalg.norm(y)
        cosine4 = float(y @ h5)
    F = np.stack([np.cross(y, h4), y, h4], axis=1)
    g = F.T @ h6
    return F, float(np.arctan2(g[0], cosine4 * g[2] - sine4 * g[1]))


def wrist_tilt(h4: FloatArray, h5: FloatArray, h6: FloatArray) -> tuple[float, float]:
    r"""Sines of the departures :math:`\epsilon_4, \epsilon_6` of the wrist's twists from 90°.

    :math:`\sin\epsilon_4 = h_4 \cdot h_5` and :math:`\sin\epsilon_6 = h_5 \cdot h_6` (0 for
    the seed's wrist, Figure 4.12; 1.8e-9 where a robot file prints π/2 as
    ``1.570796325``). Below :data:`dhkin.tolerances.EXACT_TOL` (rounding) they are 0.
    With them the wrist's rotation is, in the frame of :func:`wrist_frame`,

    .. math:: F^T R\, F\, R_{x,\epsilon_4} R_{y,\beta} R_{x,-\epsilon_6}
              = R_{z,\theta_4} R_{x,\epsilon_4} R_{y,\theta_5+\beta} R_{x,-\epsilon_6}
                R_{z,\theta_6},

    the ZYZ angles of (4.37)–(4.44) with the middle axis tilted, which
    :func:`wrist_angles` solves exactly.
    """
    tilts = (float(h4 @ h5), float(h5 @ h6))
    sine4, sine6 = (0.0 if abs(t) <= EXACT_TOL else t for t in tilts)
    return sine4, sine6


def tilt_rotation(beta: float, tilt: tuple[float, float]) -> FloatArray:
    r""":math:`K = R_{x,\epsilon_4} R_{y,\beta} R_{x,-\epsilon_6}` (3, 3), with
    :math:`\sin\epsilon` = ``tilt`` (:func:`wrist_tilt`); :math:`R_{y,\beta}` without tilt."""
    c, s = np.cos(beta), np.sin(beta)
    K = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    sine4, sine6 = tilt
    if sine4 == 0.0 and sine6 == 0.0:
        return K
    c4, c6 = np.sqrt(1.0 - sine4 * sine4), np.sqrt(1.0 - sine6 * sine6)
    before = np.array([[1.0, 0.0, 0.0], [0.0, c4, -sine4], [0.0, sine4, c4]])
    after = np.array([[1.0, 0.0, 0.0], [0.0, c6, sine6], [0.0, -sine6, c6]])
    return before @ K @ after


def wrist_angles(
    R_wrist: FloatArray, F: FloatArray, beta: float, phi_free: FloatArray,
    tilt: tuple[float, float] = (0.0, 0.0),
) -> tuple[FloatArray, BoolArray, FloatArray]:
    r"""θ4, θ5, θ6 with rot(h4, θ4) rot(h5, θ5) rot(h6, θ6) = R, both solutions.

    In the wrist frame F this is :math:`X = F^T R F\, K = R_{z,\theta_4} R_{x,\epsilon_4}
    R_{y,\theta_5+\beta} R_{x,-\epsilon_6} R_{z,\theta_6}` (:func:`wrist_tilt`,
    :func:`tilt_rotation`); untilted, the ZYZ Euler angles of the seed's (4.37)–(4.44)
    (through :func:`dhkin.transforms.zyz_from_rotation`), both solutions: θ5 and the "flip"
    −θ5. A tilt changes three things, each exactly: the middle angle θ has
    :math:`\cos\theta = (x_{33} - s_4 s_6) / (c_4 c_6)` and :math:`c_6 \sin\theta =
    \sqrt{x_{13}^2 + x_{23}^2 - \kappa^2}`, :math:`\kappa = c_4 s_6 - s_4 c_6 \cos\theta`
    (the image of axis 6, :math:`X e_z`, has these components); θ4 is the ZYZ φ less
    :math:`a = \operatorname{atan2}(\kappa, c_6 \sin\theta)` and θ6 the ZYZ ψ less
    :math:`b = \operatorname{atan2}(c_6 s_4 - s_6 c_4 \cos\theta, c_4 \sin\theta)`; the flip
    adds π + a and π + b to φ and ψ. Untilted, a = b = 0 and θ is the ZYZ θ, bit for bit.

    Parameters
    ----------
    R_wrist : (..., 3, 3) ndarray
        :math:`R_6^3` in world axes: :math:`(R_1 R_2 R_3)^T R_G` (4.13).
    F, beta
        From :func:`wrist_frame`.
    phi_free : (...) ndarray
        θ4 to use at the singular wrist, where only θ4 + θ6 (or θ4 − θ6) is fixed.
    tilt : (float, float)
        :math:`(\sin\epsilon_4, \sin\epsilon_6)` from :func:`wrist_tilt`.

    Returns
    -------
    angles : (..., 2, 3) ndarray
        Rows (θ4, θ5, θ6): "no-flip" (sin of the Euler angle ≥ 0) then "flip" [rad].
    singular : (...) ndarray of bool
        Singular wrist (s5 below :data:`FREE_TOL`): both rows are equal.
    sin5 : (...) ndarray
        ``|sin|`` of the middle Euler angle (θ5 + β), to flag nearly singular wrists;
        tilted, the rows are NaN where no solution reaches R (:func:`tilt_correction`).
    """
    xp = namespace(R_wrist)
    K = tilt_rotation(beta, tilt)
    X = constant(xp, F.T, R_wrist) @ R_wrist @ constant(xp, F @ K, R_wrist)
    zyz = zyz_from_rotation(X, phi_singular=phi_free, tol=FREE_TOL)
    sin5 = xp.hypot(X[..., 0, 2], X[..., 1, 2])
    sine4, sine6 = tilt
    if sine4 != 0.0 or sine6 != 0.0:  # the tilted middle axis; untilted all of this is 0
        theta, a, b, sin5 = tilt_correction(xp, X, sin5, zyz.singular, sine4, sine6)
        first = xp.stack([zyz.angles[..., 0, 0] - a, theta, zyz.angles[..., 0, 2] - b], axis=-1)
        second = xp.stack([zyz.angles[..., 1, 0] + a, xp.where(zyz.singular, theta, -theta),
                           zyz.angles[..., 1, 2] + b], axis=-1)
        angles = wrap_angle(xp.stack([first, second], axis=-2))
    elif xp is np:
        angles = zyz.angles.copy()
    else:
        angles = zyz.angles
    if xp is np:
        angles[..., 1] -= beta
    else:
        angles = angles - constant(xp, [0.0, beta, 0.0], R_wrist)
    return angles, zyz.singular, sin5


def tilt_correction(xp: Any, X: Any, sin5: Any, singular: Any, sine4: float,
                    sine6: float) -> tuple[Any, Any, Any, Any]:
    """(θ, a, b, sin θ) of a tilted wrist (:func:`wrist_angles`): the middle angle, what θ4
    and θ6 differ by from the ZYZ φ and ψ of ``X`` (0 where ``singular``), and the sine of
    the middle angle, 0 at the tilted wrist's singularity (its two θ5 meet). θ is NaN
    where no tilted middle angle reaches X: within the tilt of the singular wrist, where
    axes 4 and 6 cannot line up as X has them."""
    c4, c6 = float(np.sqrt(1.0 - sine4 * sine4)), float(np.sqrt(1.0 - sine6 * sine6))
    cosine = (X[..., 2, 2] - sine4 * sine6) / (c4 * c6)
    kappa = c4 * sine6 - sine4 * c6 * cosine
    rest = sin5 * sin5 - kappa * kappa
    sine = xp.sqrt(xp.clip(rest, 0.0, None)) / c6
    a = xp.where(singular, 0.0, xp.atan2(kappa, c6 * sine))
    b = xp.where(singular, 0.0, xp.atan2(c6 * sine4 - sine6 * c4 * cosine, c4 * sine))
    theta = xp.where(rest < -UNREACHED_TOL, np.nan, xp.atan2(sine, cosine))
    return theta, a, b, sine
