r"""Built-in robots: the seed's worked examples and real arms from published DH tables.

Two families of models, each a function that returns a new :class:`~dhkin.robot.Robot`:

- **The seed's examples** (chapters 3 and 4), built from its link tables with the
  same frames, twists and joint variables: :func:`planar_elbow` (Example 3.1),
  :func:`cylindrical` (3.2), :func:`spherical_wrist` (3.3), :func:`cylindrical_wrist`
  (3.4), :func:`stanford` (3.5), :func:`scara` (3.6), :func:`articulated` (Table 4.1
  with a spherical wrist, Examples 4.2–4.3) and :func:`spherical_arm` (Figure 4.10
  with a spherical wrist). Their link constants are keyword arguments named as in
  the tables (``a1``, ``d6``, ...) [m]; they have no joint limits.
- **Real arms** with the DH parameters, joint limits and named configurations of a
  cited source: :func:`puma560`, :func:`stanford_arm`, :func:`irb140`, :func:`kr5`,
  :func:`ur3`, :func:`ur5`, :func:`ur10`, :func:`cobra600`, :func:`panda` (modified
  DH), :func:`iiwa14`, :func:`gen3` and :func:`jaco`.

Each robot's ``name`` is its name here, so ``get(robot.name)`` rebuilds it. Lengths
are metres and angles radians; the tables below are written in degrees where that
reads better and converted by :meth:`Robot.from_table`.

Named configurations (``"qz"`` for every model, plus the source's own such as the
PUMA's ``"qr"``, ``"qs"``, ``"qn"``) come from :func:`configuration` and
:func:`configurations`.

Examples
--------
>>> from dhkin import models
>>> robot = models.get("scara", a1=0.4)
>>> robot.kinds
'RRPR'
>>> models.configuration("puma560", "qr").round(4)
array([ 0.    ,  1.5708, -1.5708,  0.    ,  0.    ,  0.    ])
"""

from __future__ import annotations

from dhkin.models.real_arms import (
    cobra600,
    gen3,
    iiwa14,
    irb140,
    jaco,
    kr5,
    panda,
    puma560,
    stanford_arm,
    ur3,
    ur5,
    ur10,
)
from dhkin.models.registry import (
    configuration,
    configurations,
    constants,
    get,
    names,
    summary,
)
from dhkin.models.seed_examples import (
    articulated,
    cylindrical,
    cylindrical_wrist,
    planar_elbow,
    scara,
    spherical_arm,
    spherical_wrist,
    stanford,
)

__all__ = [
    "articulated",
    "cobra600",
    "configuration",
    "configurations",
    "constants",
    "cylindrical",
    "cylindrical_wrist",
    "gen3",
    "get",
    "iiwa14",
    "irb140",
    "jaco",
    "kr5",
    "names",
    "panda",
    "planar_elbow",
    "puma560",
    "scara",
    "spherical_arm",
    "spherical_wrist",
    "stanford",
    "stanford_arm",
    "summary",
    "ur3",
    "ur5",
    "ur10",
]
