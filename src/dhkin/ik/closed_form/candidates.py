"""Candidate solutions of a closed form before filtering: every branch, with masks.

A closed-form solver computes every branch of every pose at once as arrays and
records, instead of branching, which candidates are real (``valid``), how each is
labelled, which poses are singular and why a pose has no candidate at all.
:mod:`dhkin.ik.closed_form.assemble` then wraps, filters, merges and orders them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = ["Candidates", "Label", "Note"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class Label:
    """A two-way branch label: ``when_true`` where ``mask`` (N, m) holds, else ``when_false``."""

    mask: BoolArray
    when_true: str
    when_false: str


@dataclass(frozen=True)
class Note:
    """A per-pose condition (``mask`` (N,)) and the sentence that explains it for pose k."""

    mask: BoolArray
    text: Callable[[int], str]


@dataclass
class Candidates:
    """Every branch of N poses: ``q`` (N, m, n), ``valid`` (N, m), labels and notes.

    ``failures`` are tried in order to explain a pose without solutions;
    ``singular`` marks poses on a singular set, with the coupled joints.
    """

    q: FloatArray
    valid: BoolArray
    labels: list[Label] = field(default_factory=list)
    singular: list[Note] = field(default_factory=list)
    failures: list[Note] = field(default_factory=list)

    may_repeat: BoolArray | None = None

    def repeats(self) -> BoolArray:
        """Poses (N,) whose branches may coincide: the singular ones, or all if ``may_repeat``."""
        mask = np.zeros(self.valid.shape[0], dtype=bool)
        for note in self.singular:
            mask |= note.mask
        return mask if self.may_repeat is None else mask | self.may_repeat

    def branch_codes(self) -> npt.NDArray[np.int64]:
        """Bit code per candidate (N, m): bit j set where label j takes ``when_true``."""
        from dhkin.ik.subproblems import namespace

        xp = namespace(self.valid)  # NumPy, or the array library of dhkin.xp.ik (issue 21)
        codes = xp.zeros(self.valid.shape, dtype=xp.int64)
        for bit, label in enumerate(self.labels):
            mask = xp.broadcast_to(label.mask, self.valid.shape)
            codes = codes | xp.astype(mask, xp.int64) << bit
        return codes

    def label_names(self) -> tuple[tuple[str, str], ...]:
        """``(when_false, when_true)`` of each label, in bit order."""
        return tuple((label.when_false, label.when_true) for label in self.labels)


