"""Real arms from the DH parameters, joint limits and configurations of a cited source.

See :mod:`dhkin.models`; each model's docstring names its source.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from dhkin.errors import RobotDefinitionError
from dhkin.models.registry import LimitedRow, _arm, _model
from dhkin.robot import Robot
from dhkin.transforms import rot_x, rot_z, trans_z

__all__ = [
    "cobra600",
    "gen3",
    "iiwa14",
    "irb140",
    "jaco",
    "kr5",
    "panda",
    "puma560",
    "stanford_arm",
    "ur3",
    "ur5",
    "ur10",
]

_DEG = math.pi / 180.0
_INCH = 0.0254



# ====================================================================== real arms
#
# Rows are (a [m], alpha [deg], d [m], theta offset [deg], qlim): qlim in degrees
# for revolute joints, metres for prismatic ones, None where the joint turns freely.

_PUMA560: tuple[LimitedRow, ...] = (
    #  a        alpha   d              theta  qlim [deg]
    (0.0,      90.0,   26.45 * _INCH,  0.0,  (-160.0, 160.0)),
    (0.4318,    0.0,   0.0,            0.0,  (-45.0, 225.0)),
    (0.0203,  -90.0,   0.15005,        0.0,  (-225.0, 45.0)),
    (0.0,      90.0,   0.4318,         0.0,  (-110.0, 170.0)),
    (0.0,     -90.0,   0.0,            0.0,  (-100.0, 100.0)),
    (0.0,       0.0,   0.0,            0.0,  (-266.0, 266.0)),
)


@_model(configurations={
    "qr": (0.0, math.pi / 2, -math.pi / 2, 0.0, 0.0, 0.0),
    "qs": (0.0, 0.0, -math.pi / 2, 0.0, 0.0, 0.0),
    "qn": (0.0, math.pi / 4, -math.pi, 0.0, math.pi / 4, 0.0),
})
def puma560() -> Robot:
    r"""Unimation PUMA 560, standard DH, with its pedestal.

    Kinematic parameters of P. Corke and B. Armstrong-Hélouvry, "A search for
    consensus among model parameters reported for the PUMA 560 robot", Proc. IEEE
    ICRA 1994, pp. 1608–1613, with Paul's sign of the twists (the zero angle is a
    right-handed arm) and ``d1`` the 26.45 in (0.67183 m) from the mounting
    surface to the shoulder axis; joint limits from Wang & Chen, IEEE Trans. RA
    7(4), 1991. These are the values of roboticstoolbox-python's ``Puma560``.

    Named configurations: ``"qz"`` zero angles (the L shape), ``"qr"`` the
    vertical READY pose, ``"qs"`` arm stretched along x, ``"qn"`` a nominal
    non-singular table-top pose. Spherical wrist at :math:`o_4`, with a shoulder
    offset ``d3`` = 0.15005 m and a forearm offset ``a3`` = 0.0203 m.

    Examples
    --------
    >>> import numpy as np
    >>> puma560().fk(np.zeros(6))[:3, 3].round(5)
    array([ 0.4521 , -0.15005,  1.10363])
    """
    return _arm(
        _PUMA560, "puma560",
        joint_names=("waist", "shoulder", "elbow", "wrist_roll", "wrist_bend", "flange"),
    )


_STANFORD_ARM: tuple[LimitedRow, ...] = (
    #  a        alpha   d        theta   qlim [deg; m for the slide]
    (0.0,     -90.0,   0.412,    0.0,   (-170.0, 170.0)),
    (0.0,      90.0,   0.154,    0.0,   (-170.0, 170.0)),
    (0.0203,    0.0,   0.0,    -90.0,   (12 * _INCH, 50 * _INCH)),
    (0.0,     -90.0,   0.0,      0.0,   (-170.0, 170.0)),
    (0.0,      90.0,   0.0,      0.0,   (-90.0, 90.0)),
    (0.0,       0.0,   0.0,      0.0,   (-170.0, 170.0)),
)


@_model()
def stanford_arm() -> Robot:
    r"""The Stanford arm (Scheinman, 1969) with its real dimensions, standard DH.

    Kinematics from R. Paul, "Modelling, trajectory calculation and servoing of a
    computer controlled arm", Stanford AI Memo AIM-177 (1972), Figure 2.3, as in
    roboticstoolbox-python's ``Stanford`` model (also the source of the limits):
    base height 0.412 m, shoulder offset 0.154 m, a prismatic boom of travel
    12–50 in (0.3048–1.27 m) with a 0.0203 m offset, and a spherical wrist with no
    tool length. Unlike Table 3.4 (:func:`stanford`) it has a base height and the
    boom frame turned by θ3 = −90°. ``"qz"`` lies outside the boom's travel.
    """
    return _arm(
        _STANFORD_ARM, "stanford_arm", joints="RRPRRR",
        joint_names=("waist", "shoulder", "boom", "wrist_roll", "wrist_bend", "flange"),
    )


_IRB140: tuple[LimitedRow, ...] = (
    #  a       alpha   d       theta  qlim [deg]
    (0.070,  -90.0,   0.352,   0.0,  (-180.0, 180.0)),
    (0.360,    0.0,   0.0,     0.0,  (-100.0, 100.0)),
    (0.0,    -90.0,   0.0,     0.0,  (-220.0, 60.0)),
    (0.0,     90.0,   0.380,   0.0,  (-200.0, 200.0)),
    (0.0,    -90.0,   0.0,     0.0,  (-120.0, 120.0)),
    (0.0,      0.0,   0.065,   0.0,  (-400.0, 400.0)),
)


@_model()
def irb140() -> Robot:
    r"""ABB IRB 140, standard DH: a 6R arm with a shoulder offset and spherical wrist.

    Dimensions of the ABB IRB 140 product specification (base 0.352 m, shoulder
    offset 0.070 m, upper arm 0.360 m, forearm 0.380 m, flange 0.065 m) in the DH
    frames and joint ranges of A. Gil's ARTE toolbox
    (``robots/ABB/IRB140/parameters.m``), as in roboticstoolbox-python's
    ``IRB140``. At ``"qz"`` the upper arm is horizontal and the forearm points
    down; θ2 = −90° raises the upper arm and then θ3 = 0 holds the forearm
    horizontal. The joint values are those of this DH model, not ABB's axis
    angles. (roboticstoolbox-python's ``qr`` and ``qd`` lie outside these joint
    ranges, so they are not offered.)
    """
    return _arm(_IRB140, "irb140", joint_names=tuple(f"axis_{i}" for i in range(1, 7)))


_KR5: tuple[LimitedRow, ...] = (
    #  a      alpha   d        theta  qlim [deg]
    (0.18,  -90.0,   0.4,      0.0,  (-155.0, 155.0)),
    (0.6,     0.0,   0.0,      0.0,  (-180.0, 65.0)),
    (0.12,   90.0,   0.0,      0.0,  (-15.0, 158.0)),
    (0.0,   -90.0,  -0.62,     0.0,  (-350.0, 350.0)),
    (0.0,    90.0,   0.0,      0.0,  (-130.0, 130.0)),
    (0.0,   180.0,  -0.115,    0.0,  (-350.0, 350.0)),
)


@_model(configurations={
    "qk1": (math.pi / 4, math.pi / 3, math.pi / 4, math.pi / 6, math.pi / 4, math.pi / 6),
    "qk2": (math.pi / 4, math.pi / 3, math.pi / 6, math.pi / 3, math.pi / 4, math.pi / 6),
    "qk3": (math.pi / 6, math.pi / 3, math.pi / 6, math.pi / 3, math.pi / 6, math.pi / 3),
})
def kr5() -> Robot:
    r"""KUKA KR 5 arc, standard DH: a 6R arm with a1 ≠ 0, an elbow offset and spherical wrist.

    Dimensions of the KUKA KR 5 arc specification (base 0.400 m, shoulder offset
    a1 = 0.180 m, upper arm 0.600 m, elbow offset 0.120 m, forearm 0.620 m, flange
    0.115 m) and its axis ranges (A1 ±155°, A2 −180°/+65°, A3 −15°/+158°,
    A4 ±350°, A5 ±130°, A6 ±350°), in the DH frames of A. Gil's ARTE toolbox
    (``robots/KUKA/KR5_arc/parameters.m``) as in roboticstoolbox-python's ``KR5``.
    There z3 and z5 point back along the forearm, hence the negative ``d4`` and
    ``d6``, and the twist of 180° on link 6 turns z6 outwards again. The joint
    values are those of this DH model (at ``"qz"`` the upper arm is horizontal and
    the forearm points down), with the ranges applied to them as ARTE does;
    KUKA's axis zeros may differ. ``"qk1"``–``"qk3"`` are ARTE's nominal working
    positions.
    """
    return _arm(_KR5, "kr5", joint_names=tuple(f"A{i}" for i in range(1, 7)))


def _universal_robot(name: str, a2: float, a3: float, d: Sequence[float], free_last: bool) -> Robot:
    d1, d4, d5, d6 = d
    turn = (-360.0, 360.0)
    table: tuple[LimitedRow, ...] = (
        #  a     alpha   d     theta  qlim [deg]
        (0.0,   90.0,   d1,   0.0,   turn),
        (a2,     0.0,   0.0,  0.0,   turn),
        (a3,     0.0,   0.0,  0.0,   turn),
        (0.0,   90.0,   d4,   0.0,   turn),
        (0.0,  -90.0,   d5,   0.0,   turn),
        (0.0,    0.0,   d6,   0.0,   None if free_last else turn),
    )
    joint_names = ("base", "shoulder", "elbow", "wrist_1", "wrist_2", "wrist_3")
    return _arm(table, name, joint_names=joint_names)


_UR_CONFIGURATIONS = {"qr": (math.pi, 0.0, 0.0, 0.0, math.pi / 2, 0.0)}


@_model(configurations=_UR_CONFIGURATIONS)
def ur3() -> Robot:
    r"""Universal Robots UR3 (CB3), standard DH.

    DH parameters of Universal Robots, "DH parameters for calculations of
    kinematics and dynamics" (universal-robots.com), in the maker's joint zero and
    sign, so q is what the controller shows. Joint ranges ±360° from the data
    sheet; the last joint turns without limit. ``"qz"`` stretches the arm along
    −x0, ``"qr"`` (roboticstoolbox-python) along +x0. The wrist is not spherical.
    """
    return _universal_robot("ur3", -0.24365, -0.21325, (0.1519, 0.11235, 0.08535, 0.0819), True)


@_model(configurations=_UR_CONFIGURATIONS)
def ur5() -> Robot:
    r"""Universal Robots UR5 (CB3), standard DH.

    DH parameters of Universal Robots, "DH parameters for calculations of
    kinematics and dynamics" (universal-robots.com; CB3 "series 3"), in the maker's
    joint zero and sign, so q is what the controller shows; d1 = 0.089159 m
    (roboticstoolbox-python's ``UR5`` has 0.089459). Joint ranges ±360° from the
    data sheet. ``"qz"`` stretches the arm along −x0, ``"qr"``
    (roboticstoolbox-python) along +x0. The wrist is not spherical.

    Examples
    --------
    >>> import numpy as np
    >>> ur5().fk(np.zeros(6))[:3, 3].round(6)
    array([-0.81725 , -0.19145 , -0.005491])
    """
    return _universal_robot("ur5", -0.425, -0.39225, (0.089159, 0.10915, 0.09465, 0.0823), False)


@_model(configurations=_UR_CONFIGURATIONS)
def ur10() -> Robot:
    r"""Universal Robots UR10 (CB3), standard DH.

    DH parameters of Universal Robots, "DH parameters for calculations of
    kinematics and dynamics" (universal-robots.com), in the maker's joint zero and
    sign, so q is what the controller shows. Joint ranges ±360° from the data
    sheet. ``"qz"`` stretches the arm along −x0, ``"qr"`` (roboticstoolbox-python)
    along +x0. The wrist is not spherical.
    """
    return _universal_robot("ur10", -0.612, -0.5723, (0.1273, 0.163941, 0.1157, 0.0922), False)


_COBRA600: tuple[LimitedRow, ...] = (
    #  a       alpha   d       theta  qlim [deg; m for the quill]
    (0.325,    0.0,   0.387,   0.0,  (-105.0, 105.0)),
    (0.275,  180.0,   0.0,     0.0,  (-157.5, 157.5)),
    (0.0,      0.0,   0.0,     0.0,  (0.0, 0.210)),
    (0.0,      0.0,   0.0,     0.0,  (-360.0, 360.0)),
)


@_model()
def cobra600() -> Robot:
    r"""Adept (Omron) Cobra 600 SCARA, standard DH: the structure of Table 3.5.

    DH table of roboticstoolbox-python's ``Cobra600`` (P. Corke): inner link
    0.325 m at a height of 0.387 m, outer link 0.275 m, so a 0.600 m reach; the
    quill (joint 3) descends 0–0.210 m. Joint ranges from the Adept Cobra s600
    specification: ±105°, ±157.5°, 210 mm, ±360° (roboticstoolbox-python uses a
    narrower ±50°, ±88°).
    """
    return _arm(
        _COBRA600, "cobra600", joints="RRPR", joint_names=("joint_1", "joint_2", "quill", "roll")
    )


_HALF_PI = math.pi / 2
_PANDA: tuple[LimitedRow, ...] = (
    #  a [m]    alpha [rad]  d [m]   theta [rad]  qlim [rad]
    (0.0,       0.0,        0.333,   0.0,        (-2.8973, 2.8973)),
    (0.0,      -_HALF_PI,   0.0,     0.0,        (-1.7628, 1.7628)),
    (0.0,       _HALF_PI,   0.316,   0.0,        (-2.8973, 2.8973)),
    (0.0825,    _HALF_PI,   0.0,     0.0,        (-3.0718, -0.0698)),
    (-0.0825,  -_HALF_PI,   0.384,   0.0,        (-2.8973, 2.8973)),
    (0.0,       _HALF_PI,   0.0,     0.0,        (-0.0175, 3.7525)),
    (0.088,     _HALF_PI,   0.0,     0.0,        (-2.8973, 2.8973)),
)
_PANDA_FLANGE = 0.107
_PANDA_HAND = 0.1034


@_model(configurations={"qr": (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, math.pi / 4)})
def panda(*, hand: bool = False) -> Robot:
    r"""Franka Emika Panda, MODIFIED (Craig) DH, 7 joints.

    Parameters and joint limits of Franka's documentation, "Robot and interface
    specifications" / "Denavit–Hartenberg parameters" (frankaemika.github.io/docs).
    In Craig's convention joint i carries :math:`a_{i-1}, \alpha_{i-1}`. Franka's
    fixed "flange" row (d = 0.107 m) is the ``tool``, so ``fk`` is the flange
    pose; with ``hand=True`` the tool is the Franka Hand's TCP, a further
    0.1034 m along z and −45° about it.

    Named configurations: ``"qz"`` (outside joint 4's range) and ``"qr"``, the
    ready pose of roboticstoolbox-python.

    Parameters
    ----------
    hand : bool
        End at the Franka Hand's TCP instead of the flange.

    Examples
    --------
    >>> import numpy as np
    >>> panda().fk(np.zeros(7))[:3, 3].round(6)
    array([0.088, 0.   , 0.926])
    """
    if not isinstance(hand, bool):
        raise RobotDefinitionError(f"panda: `hand` must be True or False, got {hand!r}.",
                                   field="hand")
    tool = trans_z(_PANDA_FLANGE)
    if hand:
        tool = tool @ trans_z(_PANDA_HAND) @ rot_z(-math.pi / 4)
    return _arm(
        _PANDA, "panda", convention="modified", degrees=False, tool=tool,
        joint_names=tuple(f"joint_{i}" for i in range(1, 8)),
    )


_IIWA14: tuple[LimitedRow, ...] = (
    #  a     alpha   d       theta  qlim [deg]
    (0.0,  -90.0,   0.360,   0.0,  (-170.0, 170.0)),
    (0.0,   90.0,   0.0,     0.0,  (-120.0, 120.0)),
    (0.0,   90.0,   0.420,   0.0,  (-170.0, 170.0)),
    (0.0,  -90.0,   0.0,     0.0,  (-120.0, 120.0)),
    (0.0,  -90.0,   0.400,   0.0,  (-170.0, 170.0)),
    (0.0,   90.0,   0.0,     0.0,  (-120.0, 120.0)),
    (0.0,    0.0,   0.126,   0.0,  (-175.0, 175.0)),
)


@_model()
def iiwa14() -> Robot:
    r"""KUKA LBR iiwa 14 R820, standard DH, 7 joints (S-R-S: spherical shoulder and wrist).

    Lengths of the KUKA LBR iiwa 14 R820 specification (base to shoulder
    0.360 m, shoulder to elbow 0.420 m, elbow to wrist 0.400 m, wrist to flange
    0.126 m) and axis ranges (A1, A3, A5 ±170°, A2, A4, A6 ±120°, A7 ±175°); the
    DH table of M. Faria et al., "Position-based kinematics for 7-DoF serial
    manipulators with global configuration control, joint limit and singularity
    avoidance", Mechanism and Machine Theory 121 (2018). Joint axes and signs
    agree with ROS-Industrial's ``lbr_iiwa_14_r820`` URDF, so q are KUKA's axis
    angles; at ``"qz"`` the arm stands straight up with the flange at 1.306 m.
    """
    return _arm(_IIWA14, "iiwa14", joint_names=tuple(f"A{i}" for i in range(1, 8)))


_GEN3: tuple[LimitedRow, ...] = (
    #  a     alpha   d                   theta  qlim [deg]
    (0.0,   90.0,  -(0.1564 + 0.1284),   0.0,  None),
    (0.0,   90.0,  -(0.0054 + 0.0064), 180.0,  (-2.41 / _DEG, 2.41 / _DEG)),
    (0.0,   90.0,  -(0.2104 + 0.2104), 180.0,  None),
    (0.0,   90.0,  -(0.0064 + 0.0064), 180.0,  (-2.66 / _DEG, 2.66 / _DEG)),
    (0.0,   90.0,  -(0.2084 + 0.1059), 180.0,  None),
    (0.0,   90.0,   0.0,               180.0,  (-2.23 / _DEG, 2.23 / _DEG)),
    (0.0,  180.0,  -(0.1059 + 0.0615), 180.0,  None),
)


@_model()
def gen3() -> Robot:
    r"""Kinova Gen3 (7 DOF, no vision module, no gripper), standard DH, 7 joints.

    The classic DH table of Kinova's *Kinova Gen3 Ultra lightweight robot User
    Guide* (section "Denavit-Hartenberg parameters", 7-DOF arm): a base frame
    turned by :math:`\alpha = \pi` (``base = Rot_x(π)``), then seven rows with
    :math:`\alpha_i = \pi/2` (π for the last), :math:`a_i = 0`, the lengths
    :math:`d_1 = -(0.1564 + 0.1284)`, :math:`d_2 = -(0.0054 + 0.0064)`,
    :math:`d_3 = -(0.2104 + 0.2104)`, :math:`d_4 = -(0.0064 + 0.0064)`,
    :math:`d_5 = -(0.2084 + 0.1059)`, :math:`d_6 = 0`, :math:`d_7 = -(0.1059 + 0.0615)`
    [m] and :math:`\theta_i = q_i + \pi` for joints 2–7, so q are Kinova's actuator
    angles and ``fk`` is the interface-module (flange) frame. Joints 1, 3, 5 and 7
    turn without limit; joints 2, 4 and 6 are limited to ±2.41, ±2.66 and ±2.23 rad,
    the ranges of Kinova's ``ros_kortex`` description (``kortex_description``,
    ``gen3`` 7-DOF). At zero the arm stands straight up with the flange at
    1.1873 m; the 0.0118 m and 0.0128 m offsets of joints 2 and 4 keep the shoulder
    and wrist from being exactly spherical.

    Examples
    --------
    >>> import numpy as np
    >>> gen3().fk(np.zeros(7))[:3, 3].round(6) + 0.0  # + 0.0: no signed zero
    array([ 0.    , -0.0246,  1.1873])
    """
    return _arm(_GEN3, "gen3", base=rot_x(math.pi),
                joint_names=tuple(f"joint_{i}" for i in range(1, 8)))


# Kinova, "DH Parameters of Jaco", v1.0.8 (2013): lengths [m] and the 60° wrist.
_JACO_D1, _JACO_D2, _JACO_D3 = 0.2755, 0.4100, 0.2073
_JACO_D4, _JACO_D5, _JACO_D6, _JACO_E2 = 0.0743, 0.0743, 0.1687, 0.0098
_JACO_RATIO = math.sin(30 * _DEG) / math.sin(60 * _DEG)  # sin(aa) / sin(2 aa), aa = 30°
_JACO_D4B = _JACO_D3 + _JACO_RATIO * _JACO_D4
_JACO_D5B = _JACO_RATIO * (_JACO_D4 + _JACO_D5)
_JACO_D6B = _JACO_RATIO * _JACO_D5 + _JACO_D6

_JACO: tuple[LimitedRow, ...] = (
    #  a         alpha   d            theta   qlim [deg]
    (0.0,      -90.0,  -_JACO_D1,     0.0,   None),
    (_JACO_D2, 180.0,   0.0,        -90.0,   (47.0, 313.0)),
    (0.0,       90.0,  -_JACO_E2,    90.0,   (19.0, 341.0)),
    (0.0,       60.0,  -_JACO_D4B,    0.0,   None),
    (0.0,       60.0,  -_JACO_D5B,  -180.0,  None),
    (0.0,      180.0,  -_JACO_D6B,   100.0,  None),
)


@_model(configurations={"qr": (270 * _DEG, 180 * _DEG, 180 * _DEG, 0.0, 0.0, 0.0)})
def jaco() -> Robot:
    r"""Kinova Jaco (6 DOF, 60° wrist), standard DH: a 6R arm whose wrist is not spherical.

    Kinova, "DH Parameters of Jaco", version 1.0.8 (2013), with lengths D1–D6, e2
    and the wrist angle aa = 30° (consecutive wrist axes at 2 aa = 60°), as in
    roboticstoolbox-python's ``Jaco``. q are Kinova's actuator angles: the DH
    angles are θ1 = −q1, θ2 = q2 − 90°, θ3 = q3 + 90°, θ4 = q4, θ5 = q5 − 180°,
    θ6 = q6 + 100°. The sign of joint 1 is absorbed by ``base`` = Rot_x(π):
    :math:`R_z(-q_1) T_z(D_1) R_x(90°) = R_x(\pi)\, R_z(q_1) T_z(-D_1) R_x(-90°)`,
    so frame 1 onwards are Kinova's frames and the first row reads
    (0, −90°, −D1, 0). Joints 2 and 3 are limited to 47°–313° and 19°–341°, the
    ranges of Kinova's ``kinova-ros`` description of the JACO² 6-DOF arm (same
    actuator angles); the others turn without limit.
    """
    joint_names = tuple(f"actuator_{i}" for i in range(1, 7))
    return _arm(_JACO, "jaco", base=rot_x(math.pi), joint_names=joint_names)
