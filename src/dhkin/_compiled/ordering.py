r"""The solutions of one pose put in order, compiled (numba), for any number of joints.

The scalar twin of :func:`dhkin.ik.closed_form.assemble.pack` (and
:func:`dhkin.ik.result.nearest_turns`), shared by the compiled closed
forms and the compiled S-R-S arms: each revolute joint wrapped into (-π, π], moved
by a turn into its limits where one brings it there and, given a reference, to the
turn nearest it within the limits; the solutions sorted by distance to the
reference (else kept in branch order); two nearly equal solutions flagged. The
tolerances are the caller's (imported from :mod:`dhkin.ik.closed_form.assemble`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dhkin._compiled.transforms import wrap_angle

__all__ = [
    "clear_rows",
    "distance",
    "has_near_duplicate",
    "into_limits",
    "nearest_turn",
    "order_solutions",
    "row_into_limits",
    "within_limits",
]

TWO_PI = 2.0 * math.pi

INLINE = tuple(__all__)
"""Functions that :func:`dhkin._compiled.compile_functions` inlines into their callers
(at numba's level): each call passing arrays would cost reference counting (atomic)
on each of them, once per candidate."""


def nearest_turn(x: float, reference: float, low: float, high: float) -> float:
    """x moved by whole turns to the value nearest ``reference`` in [low, high], else x
    (also at a tie: a flipped wrist's angle is π from it); nearest_turns for one angle."""
    y = x + TWO_PI * round((reference - x) / TWO_PI)
    if y > high:
        y -= TWO_PI * math.ceil((y - high) / TWO_PI)
    if y < low:
        y += TWO_PI * math.ceil((low - y) / TWO_PI)
    if y >= low and y <= high and abs(y - reference) < abs(x - reference) - 1e-9:
        return y
    return x


def into_limits(x: float, low: float, high: float, reference: float, has_near: bool,
                slack: float) -> float:
    """One revolute joint value wrapped into (-π, π], moved by a turn into [low, high]
    (to within ``slack``) where that lands inside, then (``has_near``) to the turn
    nearest ``reference`` within the limits."""
    x = wrap_angle(x)
    if x < low and x + TWO_PI <= high + slack:
        x += TWO_PI
    elif x > high and x - TWO_PI >= low - slack:
        x -= TWO_PI
    if has_near:
        x = nearest_turn(x, reference, low - slack, high + slack)
    return x


def row_into_limits(cand: Any, s: int, c: Any, low: int, high: int, revolute: Any,
                    q_ref: Any, has_near: bool, slack: float) -> bool:
    """:func:`into_limits` for each revolute joint of row ``s`` of ``cand`` (M, n), the
    limits at ``c[low + j]``, ``c[high + j]``; returns whether the row was finite."""
    finite = True
    for j in range(cand.shape[1]):
        x = cand[s, j]
        if not math.isfinite(x):
            finite = False
        if revolute[j]:
            cand[s, j] = into_limits(x, c[low + j], c[high + j], q_ref[j], has_near, slack)
    return finite


def within_limits(cand: Any, s: int, c: Any, low: int, high: int, slack: float) -> bool:
    """Whether no joint of row ``s`` lies outside [c[low + j], c[high + j]] by more than
    ``slack``."""
    inside = True
    for j in range(cand.shape[1]):
        if cand[s, j] < c[low + j] - slack or cand[s, j] > c[high + j] + slack:
            inside = False
    return inside


def distance(cand: Any, s: int, q_ref: Any) -> float:
    """|cand[s] - q_ref|, the sort key of a solution given a reference."""
    total = 0.0
    for j in range(cand.shape[1]):
        total += (cand[s, j] - q_ref[j]) ** 2
    return math.sqrt(total)


def order_solutions(key: Any, cand: Any, codes: Any, error: Any, inside: Any, n: int,
                    out_q: Any, out_codes: Any, out_error: Any, out_inside: Any) -> int:
    """The rows with a finite ``key`` (M,), smallest first (ties: the first), into row n
    of the outputs; returns their count. ``key`` is spent (set to inf)."""
    count = 0
    for _ in range(key.shape[0]):
        best = -1
        for s in range(key.shape[0]):
            if key[s] < np.inf and (best < 0 or key[s] < key[best]):
                best = s
        if best < 0:
            break
        for j in range(cand.shape[1]):
            out_q[n, count, j] = cand[best, j]
        out_codes[n, count] = codes[best]
        out_error[n, count] = error[best]
        out_inside[n, count] = inside[best]
        key[best] = np.inf
        count += 1
    return count


def clear_rows(n: int, start: int, out_q: Any, out_codes: Any, out_error: Any,
               out_inside: Any) -> None:
    """Rows ``start``.. of pose n of the outputs set to no solution (NaN, 0, NaN, False)."""
    for s in range(start, out_q.shape[1]):
        for j in range(out_q.shape[2]):
            out_q[n, s, j] = np.nan
        out_codes[n, s] = 0
        out_error[n, s] = np.nan
        out_inside[n, s] = False


def has_near_duplicate(out_q: Any, n: int, count: int, revolute: Any, tol: float) -> bool:
    """Whether two of the ``count`` solutions of pose n differ by less than ``tol`` in
    every joint (revolute joints modulo a turn): a singular pose, for NumPy to explain."""
    for i in range(count):
        for k in range(i + 1, count):
            near = True
            for j in range(out_q.shape[2]):  # the first joint apart settles the pair
                d = out_q[n, i, j] - out_q[n, k, j]
                if (abs(wrap_angle(d)) if revolute[j] else abs(d)) >= tol:
                    near = False
                    break
            if near:
                return True
    return False
