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

ANGLE_TOL = 1e-12
"""A float within this of a multiple of π/4 or π/6 [rad] is taken as that exact multiple."""

LENGTH_TOL = 1e-12
"""A float smaller than this in magnitude [m], or this close to an integer, is exact."""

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
