r"""The seed's notation for symbolic results: :func:`to_text` and :func:`to_latex`.

:math:`c_i = \cos\theta_i`, :math:`s_{23} = \sin(\theta_2 + \theta_3)`, lengths
``a2``, ``d3``, one entry per line in the seed's order (3.43)–(3.44).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import sympy as sp

from dhkin._validate import as_flag
from dhkin.errors import DHKinError

__all__ = ["to_latex", "to_text"]

_THETA = re.compile(r"theta(\d+)$")
_LENGTH = re.compile(r"([ad])(\d+)$")
_ALPHA = re.compile(r"alpha(\d+)$")


def _labels(shape: tuple[int, ...]) -> list[tuple[str, tuple[int, int]]]:
    """Entry names in the seed's order (3.43)–(3.44): r11, r21, r31, r12, ..., dx, dy, dz."""
    rows, cols = shape
    rotation_labels = [(f"r{i + 1}{j + 1}", (i, j)) for j in range(3) for i in range(3)]
    position_labels = [(f"d{axis}", (i, 3)) for i, axis in enumerate("xyz")]
    if (rows, cols) in ((4, 4), (3, 4)):
        return rotation_labels + position_labels
    if (rows, cols) == (3, 3):
        return rotation_labels
    if (rows, cols) == (3, 1):
        return [(f"d{axis}", (i, 0)) for i, axis in enumerate("xyz")]
    if (rows, cols) == (1, 3):
        return [(f"d{axis}", (0, i)) for i, axis in enumerate("xyz")]
    return [(f"m{i + 1}{j + 1}", (i, j)) for i in range(rows) for j in range(cols)]


class _Printer:
    """Prints an expression in the seed's notation, as text or as LaTeX."""

    def __init__(self, latex: bool) -> None:
        self.latex = latex

    # -- atoms
    def number(self, value: Any) -> str:
        if isinstance(value, sp.Float):
            return repr(float(value))
        if isinstance(value, sp.Integer):
            return str(int(value))
        if isinstance(value, sp.Rational):
            q = int(value.q)
            while q % 2 == 0:
                q //= 2
            while q % 5 == 0:
                q //= 5
            if q == 1:  # a terminating decimal: print it exactly
                text = _decimal(Fraction(int(value.p), int(value.q)))
                return text
            if self.latex:
                return rf"\frac{{{int(value.p)}}}{{{int(value.q)}}}"
            return f"({int(value.p)}/{int(value.q)})"
        return self.fallback(value)

    def symbol(self, symbol: Any) -> str:
        name = symbol.name
        if not self.latex:
            return name
        for pattern, head in ((_THETA, r"\theta"), (_ALPHA, r"\alpha")):
            match = pattern.match(name)
            if match:
                return _subscript(head, match.group(1))
        match = _LENGTH.match(name)
        if match:
            return f"{match.group(1)}_{{{match.group(2)}}}"
        return sp.latex(symbol)

    def trig(self, function: Any) -> str:
        kind = "c" if isinstance(function, sp.cos) else "s"
        indices = _angle_indices(function.args[0])
        if indices is not None:
            digits = "".join(indices)
            return f"{kind}_{{{digits}}}" if self.latex else f"{kind}{digits}"
        match = _ALPHA.match(getattr(function.args[0], "name", ""))
        if match and self.latex:  # the seed's c_{alpha_i} of (3.10)
            alpha = _subscript(r"\alpha", match.group(1))
            return f"{kind}_{{{alpha}}}"
        name = "cos" if kind == "c" else "sin"
        if self.latex:
            return rf"\{name}\left({self.expression(function.args[0])}\right)"
        return f"{name}({self.expression(function.args[0])})"

    def fallback(self, expr: Any) -> str:
        return sp.latex(expr) if self.latex else sp.sstr(expr)

    # -- structure
    def factor(self, expr: Any) -> str:
        if isinstance(expr, sp.Symbol):
            return self.symbol(expr)
        if isinstance(expr, (sp.cos, sp.sin)):
            return self.trig(expr)
        if isinstance(expr, (sp.Rational, sp.Float)):
            return self.number(expr)
        if isinstance(expr, sp.Pow) and expr.exp.is_Integer and int(expr.exp) > 0:
            base = self.factor(expr.base)
            if isinstance(expr.base, (sp.Add, sp.Mul)):
                base = rf"\left({base}\right)" if self.latex else f"({base})"
            return f"{base}^{{{int(expr.exp)}}}" if self.latex else f"{base}^{int(expr.exp)}"
        if isinstance(expr, sp.Add):
            inner = self.expression(expr)
            return rf"\left({inner}\right)" if self.latex else f"({inner})"
        if isinstance(expr, sp.Mul):
            return self.product(expr)[1]
        return self.fallback(expr)

    def product(self, term: Any) -> tuple[bool, str]:
        """(negative, text) of a product: number, lengths, other factors, then cos and sin."""
        coefficient, rest = term.as_coeff_Mul()
        negative = bool(coefficient < 0)
        coefficient = -coefficient if negative else coefficient
        if rest != 1 and rest.is_number:  # an exact constant such as pi/6 or sqrt(3)/2
            value = coefficient * rest
            return negative, sp.latex(value) if self.latex else sp.sstr(value).replace("*", " ")
        factors = sp.Mul.make_args(rest) if rest != 1 else ()
        ordered = sorted(factors, key=_factor_key)
        parts = [self.factor(f) for f in ordered]
        if coefficient != 1 or not parts:
            parts.insert(0, self.number(coefficient))
        return negative, " ".join(parts)

    def expression(self, expr: Any) -> str:
        expr = sp.sympify(expr)
        if not isinstance(expr, sp.Add):
            negative, text = self.product(expr)
            return f"-{text}" if negative else text
        return self.join(self.grouped_terms(sp.Add.make_args(expr)))

    def grouped_terms(self, terms: Sequence[Any]) -> list[tuple[tuple[Any, ...], bool, str]]:
        """Terms sorted, those sharing a length monomial of two or more terms factored out."""
        groups: dict[Any, list[Any]] = {}
        for term in terms:
            groups.setdefault(_length_monomial(term), []).append(term)
        items = []
        for monomial, members in groups.items():
            if monomial != 1 and len(members) >= 2:
                inner = sorted((sp.cancel(m / monomial) for m in members), key=_term_key)
                negative = all(m.as_coeff_Mul()[0] < 0 for m in inner)
                if negative:
                    inner = [-m for m in inner]
                body = self.join([(_term_key(m), *self.product(m)) for m in inner])
                head = self.product(monomial)[1]
                body = rf"\left({body}\right)" if self.latex else f"({body})"
                items.append((_term_key(monomial * inner[0]), negative, f"{head} {body}"))
            else:
                items.extend((_term_key(m), *self.product(m)) for m in members)
        return sorted(items, key=lambda item: item[0])

    def join(self, items: Sequence[tuple[Any, bool, str]]) -> str:
        text = ""
        for n, (_, negative, body) in enumerate(items):
            if n == 0:
                text = f"-{body}" if negative else body
            else:
                text += f" - {body}" if negative else f" + {body}"
        return text


def _decimal(value: Fraction) -> str:
    """A fraction with a terminating decimal expansion, written out exactly."""
    sign = "-" if value < 0 else ""
    value = abs(value)
    whole, remainder = divmod(value.numerator, value.denominator)
    digits = ""
    while remainder:
        remainder *= 10
        digit, remainder = divmod(remainder, value.denominator)
        digits += str(digit)
    return f"{sign}{whole}.{digits}" if digits else f"{sign}{whole}"


def _subscript(head: str, index: str) -> str:
    return f"{head}_{index}" if len(index) == 1 else f"{head}_{{{index}}}"


def _angle_indices(argument: Any) -> list[str] | None:
    """The joint numbers of θ_i + θ_j + ... (all +1, no constant), or None."""
    terms = sp.Add.make_args(argument)
    indices = []
    for term in terms:
        match = _THETA.match(getattr(term, "name", "")) if isinstance(term, sp.Symbol) else None
        if match is None:
            return None
        indices.append(match.group(1))
    if len(indices) > 1 and any(len(i) > 1 for i in indices):
        return None  # c1 10 would be ambiguous: write cos(theta1 + theta10)
    return sorted(indices, key=int)


def _length_monomial(term: Any) -> Any:
    """The product of the length symbols a{i}, d{i} in a term (1 when there are none)."""
    factors = [f for f in sp.Mul.make_args(term) if _is_length(f)]
    return sp.Mul(*factors)


def _is_length(factor: Any) -> bool:
    base = factor.base if isinstance(factor, sp.Pow) else factor
    return isinstance(base, sp.Symbol) and _LENGTH.match(base.name) is not None


def _factor_key(factor: Any) -> tuple[Any, ...]:
    """Order inside a product: lengths (a1, d1, a2, ...), other factors, then c/s by joint."""
    base = factor.base if isinstance(factor, sp.Pow) else factor
    if isinstance(base, sp.Symbol):
        match = _LENGTH.match(base.name)
        if match:
            return (0, int(match.group(2)), match.group(1))
        match = _THETA.match(base.name)
        if match:
            return (1, int(match.group(1)), "")
        return (1, 0, base.name)
    if isinstance(base, (sp.cos, sp.sin)):
        indices = _angle_indices(base.args[0])
        if indices is not None:
            return (2, tuple(int(i) for i in indices), "c" if isinstance(base, sp.cos) else "s")
        return (1, 0, sp.sstr(base))
    return (1, 0, sp.sstr(base))


def _term_key(term: Any) -> tuple[Any, ...]:
    """Order of terms in a sum: by their lengths, then by their cosines and sines."""
    rest = term.as_coeff_Mul()[1]
    if rest.is_number:
        return ((), ((3,),))  # a number goes last: theta2 + 0.3, d1 + d2 + 0.1
    keys = sorted(_factor_key(f) for f in sp.Mul.make_args(rest))
    lengths = tuple(k for k in keys if k[0] == 0)
    return (lengths, tuple(keys))


def _entry_lines(expr: Any, entry: str | None, printer: _Printer) -> list[tuple[str, str]]:
    if isinstance(expr, sp.MatrixBase):
        labels = _labels(tuple(expr.shape))
        if entry is not None:
            names = [label for label, _ in labels]
            if entry not in names:
                raise DHKinError(
                    f"`entry` must be one of {', '.join(names)} for a "
                    f"{expr.shape[0]}x{expr.shape[1]} matrix, got {entry!r}."
                )
            labels = [item for item in labels if item[0] == entry]
        return [(label, printer.expression(expr[index])) for label, index in labels]
    if entry is not None:
        raise DHKinError(f"`entry` applies to a matrix; got a scalar expression and {entry!r}.")
    return [("", printer.expression(expr))]


def to_text(expr: Any, entry: str | None = None) -> str:
    r"""``expr`` in the seed's notation: ``c1``, ``s1``, ``c12`` = cos(θ1 + θ2), ``a2``, ``d3``.

    Parameters
    ----------
    expr : sympy expression or Matrix
        A 4×4 transform prints one entry per line in the seed's order (3.43)–(3.44):
        ``r11 ... r33`` column by column, then ``dx``, ``dy``, ``dz`` (the bottom
        row is omitted); a 3×3 matrix prints ``r11 ... r33``, a 3-vector ``dx, dy,
        dz``, other matrices ``m{i}{j}``; a scalar prints as one line.
    entry : str, optional
        Print only this entry (``"r11"``, ``"dz"``, ...).

    Returns
    -------
    str
        Products are written with spaces, numbers and lengths first, then the
        cosines and sines by joint (``a2 c1 c2``); terms sharing a length are
        factored out as the seed does, ``d6 (c1 c2 c4 s5 + c1 s2 c5 - s1 s4 s5)``.
        Numbers are exact decimals; angles that are not a plain sum of joint
        angles print as ``cos(theta1 + theta2 - theta4)``.

    Raises
    ------
    DHKinError
        For an unknown ``entry``.

    Examples
    --------
    >>> from dhkin import Robot
    >>> from dhkin.symbolic import fk
    >>> elbow = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> print(to_text(fk(elbow, constants="symbols")))
    r11 = c12
    r21 = s12
    r31 = 0
    r12 = -s12
    r22 = c12
    r32 = 0
    r13 = 0
    r23 = 0
    r33 = 1
    dx = a1 c1 + a2 c12
    dy = a1 s1 + a2 s12
    dz = 0
    """
    lines = _entry_lines(expr, entry, _Printer(latex=False))
    return "\n".join(f"{label} = {text}" if label else text for label, text in lines)


def to_latex(expr: Any, entry: str | None = None, *, matrix: bool = False) -> str:
    r"""``expr`` in the seed's notation as LaTeX: ``c_{1}``, ``s_{23}``, ``a_{2}``, ``\theta_1``.

    Parameters
    ----------
    expr : sympy expression or Matrix
        As for :func:`to_text`.
    entry : str, optional
        Only this entry (``"r11"``, ``"dz"``, ...).
    matrix : bool
        Write a matrix as a ``bmatrix`` instead of one ``aligned`` line per entry.

    Returns
    -------
    str
        One line ``r_{11} &= ... \\`` per entry inside ``\begin{aligned}``, a
        ``bmatrix``, or the bare expression for a scalar or a single entry.

    Examples
    --------
    >>> from dhkin import Robot
    >>> from dhkin.symbolic import fk
    >>> elbow = Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], joints="RR")
    >>> to_latex(fk(elbow, constants="symbols"), entry="dy")
    'd_{y} = a_{1} s_{1} + a_{2} s_{12}'
    """
    printer = _Printer(latex=True)
    if as_flag(matrix, "matrix") and isinstance(expr, sp.MatrixBase):
        rows = [
            " & ".join(printer.expression(expr[i, j]) for j in range(expr.shape[1]))
            for i in range(expr.shape[0])
        ]
        return "\\begin{bmatrix}\n" + " \\\\\n".join(rows) + "\n\\end{bmatrix}"
    lines = _entry_lines(expr, entry, printer)
    if len(lines) == 1:
        label, text = lines[0]
        return f"{_latex_label(label)} = {text}" if label else text
    body = " \\\\\n".join(f"{_latex_label(label)} &= {text}" for label, text in lines)
    return "\\begin{aligned}\n" + body + "\n\\end{aligned}"


def _latex_label(label: str) -> str:
    return f"{label[0]}_{{{label[1:]}}}"
