"""3-vectors as tuples ``(x, y, z)``, compiled (numba): the arithmetic of every kernel.

The scalar twins of NumPy's ``a + b``, ``a - b``, ``s * a``, ``np.dot`` and ``np.cross``
on ``(3,)`` arrays, and :func:`vector_at`, the vector stored at ``c[i:i + 3]`` of a
packed constants array.
"""

from __future__ import annotations

from typing import Any

__all__ = ["add", "cross", "dot", "scale", "subtract", "vector_at"]

Vector = tuple[float, float, float]


def vector_at(c: Any, i: int) -> Vector:
    """The vector stored at ``c[i:i + 3]``."""
    return (c[i], c[i + 1], c[i + 2])


def subtract(a: Any, b: Any) -> Vector:
    """a - b."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a: Any, b: Any) -> Vector:
    """a + b."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(s: float, a: Any) -> Vector:
    """s a."""
    return (s * a[0], s * a[1], s * a[2])


def dot(a: Any, b: Any) -> float:
    """a · b."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Any, b: Any) -> Vector:
    """a × b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
