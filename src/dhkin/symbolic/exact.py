"""Exact numbers for the symbolic derivation: link constants and angles as SymPy rationals.

A float of the DH table becomes an exact SymPy number (an integer, the rational of
its shortest decimal form, a multiple of π/4 or π/6 for an angle, ±1/2, ±√2/2 or
±√3/2 for an entry of a constant transform), so that the derivation of
:mod:`dhkin.symbolic` carries no ``6.12e-17`` or ``1.0*``.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import sympy as sp

from dhkin.tolerances import GEOMETRY_TOL

ANGLE_TOL = 1e-12
"""A float within this of a multiple of π/4 or π/6 [rad] is taken as that exact multiple."""

LENGTH_TOL = 1e-12
"""A float smaller than this in magnitude [m], or this close to an integer, is exact."""

SNAP_TOL = GEOMETRY_TOL
"""A twist or offset within this [rad] of a multiple of π/2, a length within this times
the arm's size (at least 1 m) of 0, or an entry of ``base``/``tool`` within this of 0 or
±1, is taken as exact, and the derivation says so (issue 14: a URDF that prints π/2 as
``1.570796325``). The same tolerance as :data:`dhkin.tolerances.GEOMETRY_TOL`, which
:func:`dhkin.from_urdf` and the IK structure tests use."""


def snap_angle(x: float) -> tuple[float, int | None]:
    """``x`` [rad] moved to the nearest multiple k·π/2 within :data:`SNAP_TOL`, and k
    where it moved by more than :data:`ANGLE_TOL` (None where it stays, or was exact).

    >>> snap_angle(1.570796325)
    (1.5707963267948966, 1)
    >>> snap_angle(0.3)
    (0.3, None)
    """
    k = round(float(x) / (math.pi / 2))
    off = abs(float(x) - k * math.pi / 2)
    if off <= ANGLE_TOL or off > SNAP_TOL:
        return float(x), None
    return k * math.pi / 2, k


def quarter_turns_text(k: int) -> str:
    """k·π/2 as text: ``0``, ``π/2``, ``-π/2``, ``π``, ``3π/2``, ..."""
    half, odd = divmod(abs(k), 2)
    sign = "-" if k < 0 else ""
    if odd:
        return f"{sign}{'' if half == 0 else 2 * half + 1}π/2"
    return "0" if half == 0 else f"{sign}{'' if half == 1 else half}π"


def snap_unit(x: float) -> float:
    """``x`` as 0, 1 or -1 where it is within :data:`SNAP_TOL` of one (an entry of a
    constant rotation), else unchanged."""
    for value in (0.0, 1.0, -1.0):
        if abs(float(x) - value) <= SNAP_TOL:
            return value
    return float(x)


def _exact_number(x: float) -> Any:
    """``x`` as an exact SymPy number: 0, an integer, or the rational of its shortest repr."""
    x = float(x)
    if abs(x) < LENGTH_TOL:
        return sp.Integer(0)
    nearest = round(x)
    if abs(x - nearest) <= LENGTH_TOL * max(1.0, abs(x)):
        return sp.Integer(nearest)
    fraction = Fraction(repr(x))
    return sp.Rational(fraction.numerator, fraction.denominator)


def _quarter_turns(x: float) -> int | None:
    """k if ``x`` is k·π/2 within :data:`ANGLE_TOL`, else None."""
    k = round(float(x) / (math.pi / 2))
    return k if abs(float(x) - k * math.pi / 2) <= ANGLE_TOL else None


def _exact_angle(x: float) -> Any:
    """``x`` [rad] exact: k·π/2, k·π/4 or k·π/6 when it is one, else the rational of its repr."""
    for denominator in (2, 4, 6):
        k = round(float(x) / (math.pi / denominator))
        if abs(float(x) - k * math.pi / denominator) <= ANGLE_TOL:
            return sp.pi * sp.Rational(k, denominator)
    return _exact_number(x)


_SPECIAL_VALUES = (sp.sqrt(2) / 2, sp.sqrt(3) / 2, sp.Rational(1, 2))


def _exact_entry(x: float) -> Any:
    """An entry of a constant transform: integers, ±1/2, ±√2/2, ±√3/2 exact, else rational."""
    for value in _SPECIAL_VALUES:
        for signed in (value, -value):
            if abs(float(x) - float(signed)) <= ANGLE_TOL:
                return signed
    return _exact_number(x)
