r"""The product-to-sum collapse of the symbolic derivation (seed (3.25), (3.49)).

Every entry of a product of A-matrices is multilinear in
:math:`(\cos\theta_i, \sin\theta_i)` for each joint, so the products of a run of
parallel joints (:func:`_parallel_groups`) can be rewritten, with the
product-to-sum identities (:func:`_product_to_sum`), in the basis
:math:`\cos(\sigma\cdot\theta)`, :math:`\sin(\sigma\cdot\theta)` of that run,
:math:`\sigma \in \{-1, 0, 1\}`: ``c1 c2 - s1 s2`` is ``c12``. That basis is unique,
so the terms that cancel do cancel, without a general ``simplify``.
:meth:`dhkin.symbolic.derivation._Chain.collapse` applies it entry by entry.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import sympy as sp

from dhkin.joints import Convention
from dhkin.robot import Robot
from dhkin.symbolic.exact import LENGTH_TOL, _quarter_turns


def _chop(expr: Any) -> Any:
    """``expr`` without the terms whose float coefficient is below :data:`LENGTH_TOL`."""
    if not expr.has(sp.Float):
        return expr
    return sp.Add(*(
        term for term in sp.Add.make_args(sp.expand(expr))
        if not (term.as_coeff_Mul()[0].is_Float and abs(term.as_coeff_Mul()[0]) < LENGTH_TOL)
    ))


def _parallel_groups(robot: Robot) -> list[tuple[int, ...]]:
    """Runs of two or more revolute joints whose axes stay parallel (twists 0 or π between)."""
    groups: list[list[int]] = [[]]
    for i in range(1, robot.n + 1):
        if robot.kinds[i - 1] == "R":
            groups[-1].append(i)
        if i < robot.n:
            # z_{i-1} ∥ z_i in standard DH iff alpha_i is k·π; in modified DH,
            # joint i+1 carries alpha_i.
            modified = robot.convention is Convention.MODIFIED
            joint = robot.joints[i] if modified else robot.joints[i - 1]
            turns = _quarter_turns(joint.alpha)
            if turns is None or turns % 2:
                groups.append([])
    return [tuple(group) for group in groups if len(group) >= 2]


def _product_to_sum(
    part: Sequence[tuple[int, str]], group: tuple[int, ...]
) -> list[tuple[Fraction, tuple[Any, ...]]]:
    """∏ cos or sin of the angles in ``part`` as Σ w · cos/sin(σ·θ) over the ``group``.

    Each result is ``(w, (kind, sigma))``; sigma holds -1, 0 or 1 per joint of the
    group, its first non-zero entry positive. An empty product is ``(1, (None, ()))``.
    """
    if not part:
        return [(Fraction(1), (None, ()))]
    index = {joint: n for n, joint in enumerate(group)}
    # Start from cos(0) = 1 and multiply by one factor at a time:
    # cos x cos y = (cos(x+y) + cos(x-y))/2,  cos x sin y = (sin(x+y) - sin(x-y))/2,
    # sin x cos y = (sin(x+y) + sin(x-y))/2,  sin x sin y = (cos(x-y) - cos(x+y))/2.
    terms: dict[tuple[str, tuple[int, ...]], Fraction] = {("c", (0,) * len(group)): Fraction(1)}
    for joint, factor in part:
        updated: dict[tuple[str, tuple[int, ...]], Fraction] = {}
        for (kind, sigma), weight in terms.items():
            for sign in (1, -1):
                shifted = list(sigma)
                shifted[index[joint]] = sign
                if kind == "c" and factor == "c":
                    new_kind, w = "c", weight / 2
                elif kind == "c":
                    new_kind, w = "s", sign * weight / 2
                elif factor == "c":
                    new_kind, w = "s", weight / 2
                else:
                    new_kind, w = "c", -sign * weight / 2
                if all(x == 0 for x in sigma):  # cos(0) times a factor is the factor itself
                    if sign == -1:
                        continue
                    w *= 2
                normal, flip = _normalise(shifted)
                if new_kind == "s" and flip:
                    w = -w
                key = (new_kind, normal)
                updated[key] = updated.get(key, Fraction(0)) + w
        terms = {key: w for key, w in updated.items() if w != 0}
    return [(w, key) for key, w in terms.items()]


def _normalise(sigma: list[int]) -> tuple[tuple[int, ...], bool]:
    """``sigma`` with its first non-zero entry positive, and whether it was flipped."""
    first = next(x for x in sigma if x != 0)
    if first < 0:
        return tuple(-x for x in sigma), True
    return tuple(sigma), False


def _cartesian(
    expansions: list[list[tuple[Fraction, tuple[Any, ...]]]],
) -> list[tuple[Fraction, tuple[Any, ...]]]:
    combined: list[tuple[Fraction, tuple[Any, ...]]] = [(Fraction(1), ())]
    for expansion in expansions:
        combined = [(w * v, (*keys, key)) for w, keys in combined for v, key in expansion]
    return combined
