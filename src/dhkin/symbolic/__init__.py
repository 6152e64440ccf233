r"""Symbolic forward kinematics in the seed's notation (seed §3.2–3.3).

The link transforms :math:`A_i` (3.10) of a robot's DH table are multiplied as
SymPy matrices, :math:`T_n^0 = A_1 \cdots A_n` (3.3), and every entry is then
put in the form a reader of the seed writes by hand:

- the joint variables are the symbols ``theta{i}`` (revolute joint i) and
  ``d{i}`` (prismatic joint i), with the joint's offset added;
- the twists 0, ±π/2 and π (and any multiple of π/4 or π/6) are exact, so no
  ``6.12e-17`` or ``cos(pi/2)`` is
  left over; a twist or offset within 1e-6 rad of a multiple of π/2 (a file that
  prints π/2 as ``1.570796325``) is taken as that multiple, and :func:`snaps` and a
  warning say so, and numeric link lengths are exact rationals (``0.4318`` is
  ``2159/5000``), so no ``1.0*`` either;
- products of the cosines and sines of *parallel* joints collapse into the
  cosine or sine of the sum of their angles: ``c1 c2 - s1 s2`` is ``c12``
  (3.25), a twist of π gives differences such as ``cos(θ1 + θ2 − θ4)`` (3.49).

The collapse is exact and fast: every entry of a product of A-matrices is
multilinear in :math:`(\cos\theta_i, \sin\theta_i)` for each joint, so the
products of a run of parallel joints can be rewritten, with the
product-to-sum identities, in the basis :math:`\cos(\sigma\cdot\theta)`,
:math:`\sin(\sigma\cdot\theta)` of that run, :math:`\sigma \in \{-1, 0, 1\}`.
That basis is unique, so the terms that cancel do cancel, without a general
``simplify`` (which takes minutes on a six-joint arm).

:func:`to_text` and :func:`to_latex` print the result in the seed's notation,
:math:`c_i = \cos\theta_i`, :math:`s_{23} = \sin(\theta_2 + \theta_3)`, one
entry per line as in (3.43)–(3.44); :func:`lambdify` turns an expression into
a vectorized NumPy function.

SymPy is imported here only (``pip install dhkin[symbolic]``); ``import dhkin``
never imports it.

Examples
--------
>>> from dhkin import Robot
>>> elbow = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
>>> print(to_text(fk(elbow, constants="symbols"), entry="dx"))
dx = a1 c1 + a2 c12
"""

from __future__ import annotations

try:
    import sympy  # noqa: F401  (the modules of this package use it)
except ImportError as error:  # pragma: no cover - exercised only without SymPy
    raise ImportError(
        "dhkin.symbolic needs SymPy; install it with `pip install dhkin[symbolic]`."
    ) from error

# _derive (its cache: tests, benchmarks), ANGLE_TOL and LENGTH_TOL are not in __all__
# but stay reachable as dhkin.symbolic.<name>, as before the split into modules.
from dhkin.symbolic.derivation import (
    A,
    Constants,
    T,
    _derive,  # noqa: F401
    fk,
    joint_symbols,
    lambdify,
    position,
    rotation,
    snaps,  # noqa: F401  (issue 14; outside __all__, which lists the former module's names)
)
from dhkin.symbolic.exact import ANGLE_TOL, LENGTH_TOL  # noqa: F401
from dhkin.symbolic.printer import to_latex, to_text

__all__ = [
    "A",
    "Constants",
    "T",
    "fk",
    "joint_symbols",
    "lambdify",
    "position",
    "rotation",
    "to_latex",
    "to_text",
]
