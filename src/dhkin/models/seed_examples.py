"""The robots of the seed's worked examples (chapters 3 and 4), from its link tables.

Same frames, twists and joint variables as the seed; link constants are keyword
arguments named as in its tables [m]; no joint limits (see :mod:`dhkin.models`).
"""

from __future__ import annotations

from dhkin.models.registry import Row, _lengths, _model
from dhkin.robot import Robot

__all__ = [
    "articulated",
    "cylindrical",
    "cylindrical_wrist",
    "planar_elbow",
    "scara",
    "spherical_arm",
    "spherical_wrist",
    "stanford",
]



def _cylindrical_rows(d1: float) -> list[Row]:
    """Table 3.2: base rotation θ1, vertical slide d2, horizontal slide d3."""
    return [
        #  a     alpha [deg]  d     theta [deg]
        (0.0,    0.0,        d1,    0.0),
        (0.0,  -90.0,        0.0,   0.0),
        (0.0,    0.0,        0.0,   0.0),
    ]


def _wrist_rows(d6: float) -> list[Row]:
    """Table 3.3, links 4–6: the spherical wrist, z3, z4, z5 meeting at one point."""
    return [
        #  a     alpha [deg]  d     theta [deg]
        (0.0,  -90.0,        0.0,   0.0),
        (0.0,   90.0,        0.0,   0.0),
        (0.0,    0.0,        d6,    0.0),
    ]


_WRIST_NAMES = ("theta4", "theta5", "theta6")


@_model()
def planar_elbow(*, a1: float = 0.5, a2: float = 0.4) -> Robot:
    r"""The two-link planar elbow arm of Example 3.1 (Table 3.1, Figure 3.6).

    Both joints revolute about axes normal to the plane; frame 2 sits at the end
    of link 2, so :math:`T_2^0` (3.25) puts it at
    :math:`(a_1 c_1 + a_2 c_{12},\ a_1 s_1 + a_2 s_{12},\ 0)` (3.26).

    Parameters
    ----------
    a1, a2 : float
        Link lengths [m].

    Examples
    --------
    >>> import numpy as np
    >>> planar_elbow(a1=1.0, a2=0.5).fk([0.0, np.pi / 2])[:3, 3].round(12)
    array([1. , 0.5, 0. ])
    """
    a1, a2 = _lengths("planar_elbow", a1=a1, a2=a2)
    rows = [
        #  a    alpha [deg]  d     theta [deg]
        (a1,    0.0,        0.0,   0.0),
        (a2,    0.0,        0.0,   0.0),
    ]
    return Robot.from_table(
        rows, joints="RR", degrees=True, names=("theta1", "theta2"), name="planar_elbow"
    )


@_model()
def cylindrical(*, d1: float = 0.5) -> Robot:
    r"""The three-link cylindrical robot of Example 3.2 (Table 3.2, Figure 3.7).

    Joint 1 turns about the vertical z0; joint 2 slides along it (d2); joint 3
    slides horizontally (d3). :math:`T_3^0` is (3.28), the origin
    :math:`o_3 = (-s_1 d_3,\ c_1 d_3,\ d_1 + d_2)`.

    Parameters
    ----------
    d1 : float
        Height of frame 1 above the base frame [m].

    Examples
    --------
    >>> cylindrical(d1=0.5).fk([0.0, 0.2, 0.3])[:3, 3].round(12)
    array([0. , 0.3, 0.7])
    """
    (d1,) = _lengths("cylindrical", d1=d1)
    return Robot.from_table(
        _cylindrical_rows(d1), joints="RPP", degrees=True,
        names=("theta1", "d2", "d3"), name="cylindrical",
    )


@_model()
def spherical_wrist(*, d6: float = 0.1) -> Robot:
    r"""The spherical wrist of Example 3.3 (Table 3.3, Figure 3.8) as a robot of its own.

    Its joints are joints 4, 5, 6 of the seed's tables and its frames 0, 1, 2, 3
    are the seed's frames 3, 4, 5, 6: ``robot.A(1, q)`` is :math:`A_4` (3.29),
    ``robot.A(3, q)`` is :math:`A_6` (3.31), and ``robot.fk(q)`` is
    :math:`T_6^3` (3.32) for ``q = (θ4, θ5, θ6)``. The three axes meet at the
    origin of frame 0 (the wrist centre); frame 3 lies ``d6`` beyond it along the
    approach axis. The joint names keep the seed's numbering (``theta4``...).
    Its rotation is the ZYZ Euler rotation of (θ4, θ5, θ6).

    Parameters
    ----------
    d6 : float
        Distance from the wrist centre to the tool frame along z5 [m].

    Examples
    --------
    >>> spherical_wrist(d6=0.1).fk([0.0, 0.0, 0.0])[:3, 3].round(12)
    array([0. , 0. , 0.1])
    """
    (d6,) = _lengths("spherical_wrist", d6=d6)
    return Robot.from_table(
        _wrist_rows(d6), joints="RRR", degrees=True, names=_WRIST_NAMES, name="spherical_wrist"
    )


@_model()
def cylindrical_wrist(*, d1: float = 0.5, d6: float = 0.1) -> Robot:
    r"""The cylindrical robot with a spherical wrist of Example 3.4 (Figure 3.9).

    Table 3.2 followed by Table 3.3: joint 4 turns about z3, the axis of the
    horizontal slide d3, and :math:`T_6^0 = T_3^0 T_6^3` (3.33–3.34).

    Parameters
    ----------
    d1 : float
        Height of frame 1 above the base frame [m].
    d6 : float
        Distance from the wrist centre to the tool frame [m].
    """
    d1, d6 = _lengths("cylindrical_wrist", d1=d1, d6=d6)
    return Robot.from_table(
        _cylindrical_rows(d1) + _wrist_rows(d6), joints="RPPRRR", degrees=True,
        names=("theta1", "d2", "d3", *_WRIST_NAMES), name="cylindrical_wrist",
    )


@_model()
def stanford(*, d2: float = 0.15, d6: float = 0.1) -> Robot:
    r"""The Stanford manipulator of Example 3.5 (Table 3.4, Figure 3.10).

    A spherical (RRP) arm with a shoulder offset ``d2`` and a spherical wrist;
    :math:`T_6^0` is (3.41–3.44). Table 3.4 has no base height (d1 = 0).

    Parameters
    ----------
    d2 : float
        Shoulder offset along z1 [m].
    d6 : float
        Distance from the wrist centre to the tool frame [m].

    Examples
    --------
    >>> stanford(d2=0.15, d6=0.1).fk([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])[:3, 3].round(12)
    array([0.  , 0.15, 0.6 ])
    """
    d2, d6 = _lengths("stanford", d2=d2, d6=d6)
    rows = [
        #  a     alpha [deg]  d     theta [deg]
        (0.0,  -90.0,        0.0,   0.0),
        (0.0,   90.0,        d2,    0.0),
        (0.0,    0.0,        0.0,   0.0),
        *_wrist_rows(d6),
    ]
    return Robot.from_table(
        rows, joints="RRPRRR", degrees=True,
        names=("theta1", "theta2", "d3", *_WRIST_NAMES), name="stanford",
    )


@_model()
def scara(*, a1: float = 0.35, a2: float = 0.3, d4: float = 0.1) -> Robot:
    r"""The SCARA manipulator of Example 3.6 (Table 3.5, Figure 3.11).

    Two revolute joints about vertical axes, a vertical slide d3 and a roll θ4;
    the twist of 180° on link 2 points z2, z3 down, so the tool descends as d3
    grows. :math:`T_4^0` is (3.49).

    Parameters
    ----------
    a1, a2 : float
        Link lengths [m].
    d4 : float
        Offset of the tool frame below frame 3 [m].

    Examples
    --------
    >>> scara(a1=0.35, a2=0.3, d4=0.1).fk([0.0, 0.0, 0.2, 0.0])[:3, 3].round(12)
    array([ 0.65,  0.  , -0.3 ])
    """
    a1, a2, d4 = _lengths("scara", a1=a1, a2=a2, d4=d4)
    rows = [
        #  a    alpha [deg]  d     theta [deg]
        (a1,    0.0,        0.0,   0.0),
        (a2,  180.0,        0.0,   0.0),
        (0.0,   0.0,        0.0,   0.0),
        (0.0,   0.0,        d4,    0.0),
    ]
    return Robot.from_table(
        rows, joints="RRPR", degrees=True,
        names=("theta1", "theta2", "d3", "theta4"), name="scara",
    )


@_model()
def articulated(
    *, d1: float = 0.5, a2: float = 0.45, a3: float = 0.4, d6: float = 0.1
) -> Robot:
    r"""The articulated (elbow) arm of Table 4.1 with the spherical wrist of Table 3.3.

    The robot of Examples 4.2 and 4.3 (Figure 4.2): no shoulder offset, frame 3
    at the end of the forearm. :math:`R_3^0` is (4.36). Built exactly from the two
    tables, so z3 stays parallel to the elbow axes z1, z2; the wrist is still
    spherical, its axes z3, z4, z5 meeting at :math:`o_3 = o_4 = o_5`, and the
    seed's inverse orientation (4.39)–(4.44) applies as printed.

    Parameters
    ----------
    d1 : float
        Height of the shoulder above the base frame [m].
    a2, a3 : float
        Upper-arm and forearm lengths [m].
    d6 : float
        Distance from the wrist centre to the tool frame [m].

    Examples
    --------
    >>> import numpy as np
    >>> articulated(d1=0.5, a2=0.45, a3=0.4, d6=0.1).fk(np.zeros(6))[:3, 3].round(12)
    array([ 0.85, -0.1 ,  0.5 ])
    """
    d1, a2, a3, d6 = _lengths("articulated", d1=d1, a2=a2, a3=a3, d6=d6)
    rows = [
        #  a    alpha [deg]  d     theta [deg]
        (0.0,  90.0,        d1,    0.0),
        (a2,    0.0,        0.0,   0.0),
        (a3,    0.0,        0.0,   0.0),
        *_wrist_rows(d6),
    ]
    return Robot.from_table(
        rows, joints="RRRRRR", degrees=True,
        names=("theta1", "theta2", "theta3", *_WRIST_NAMES), name="articulated",
    )


@_model()
def spherical_arm(*, d1: float = 0.5, d6: float = 0.1) -> Robot:
    r"""The spherical (RRP) arm of Figure 4.10 with the spherical wrist of Table 3.3.

    The seed gives no table for this arm; this one is derived from §4.3
    ("Spherical Configuration"): θ1 turns the base as for the elbow arm (link 1
    of Table 4.1, twist +90°, height ``d1``), θ2 tilts the arm about the
    horizontal z1 and the prismatic d3 slides along z2 through the shoulder.
    A twist of +90° on link 2 makes z2 point along the arm at the elevation
    :math:`\theta_2 - \pi/2`, which is (4.33),
    :math:`\theta_2 = \mathrm{A\,tan}(r, s) + \pi/2`, and the wrist centre
    :math:`o_3 = (0, 0, d_1) + d_3 z_2` lies at distance :math:`d_3` from the
    shoulder (4.35).

    ==== ===== ====== ====== =====
    link a     alpha  d      theta
    ==== ===== ====== ====== =====
    1    0     +90°   d1     θ1*
    2    0     +90°   0      θ2*
    3    0     0      d3*    0
    ==== ===== ====== ====== =====

    Links 4–6 are Table 3.3.

    Parameters
    ----------
    d1 : float
        Height of the shoulder above the base frame [m].
    d6 : float
        Distance from the wrist centre to the tool frame [m].

    Examples
    --------
    >>> import numpy as np
    >>> q = [0.0, np.pi / 2, 0.6, 0.0, 0.0, 0.0]   # arm horizontal along x0
    >>> spherical_arm(d1=0.5, d6=0.1).fk(q)[:3, 3].round(12)
    array([0.7, 0. , 0.5])
    """
    d1, d6 = _lengths("spherical_arm", d1=d1, d6=d6)
    rows = [
        #  a    alpha [deg]  d     theta [deg]
        (0.0,  90.0,        d1,    0.0),
        (0.0,  90.0,        0.0,   0.0),
        (0.0,   0.0,        0.0,   0.0),
        *_wrist_rows(d6),
    ]
    return Robot.from_table(
        rows, joints="RRPRRR", degrees=True,
        names=("theta1", "theta2", "d3", *_WRIST_NAMES), name="spherical_arm",
    )

