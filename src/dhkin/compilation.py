"""Compiling dhkin's numba kernels ahead: ``dhkin.compile()`` and ``dhkin compile``.

dhkin runs one pose, one configuration and small batches on its NumPy paths, and
switches to compiled kernels (numba, ``pip install dhkin[fast]``) where compiling pays
back (:func:`dhkin._kernels.wanted`; the rule and its sizes are in the performance
guide). Compiling takes seconds to a minute once per machine; numba keeps the result
in its cache. :func:`compile` builds the kernels of each use into that cache now — for
a Docker image or a CI job — and leaves them running in this process, so that every
later call of those uses, of any size, takes them. Each use is compiled on its own:

================  ================================================================
``fk``            forward kinematics (one configuration, batches, every frame)
``closed-form``   the compiled closed-form IK (spherical wrists, three parallel axes)
``numeric``       the numerical IK (Levenberg–Marquardt) and its Newton polish
``general-6r``    the stages of the general-6R solver between its LAPACK calls
================  ================================================================

Examples
--------
>>> import dhkin
>>> sorted(dhkin.compilation.USES)
['closed-form', 'fk', 'general-6r', 'numeric']
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

import numpy as np

from dhkin import _kernels
from dhkin.errors import DHKinError

__all__ = ["USES", "compile"]

USES = tuple(_kernels.USES)
"""The kernel families, in the order :func:`compile` builds them."""


def compile(
    uses: Iterable[str] | None = None,
    *,
    on_start: Callable[[str, str], None] | None = None,
) -> dict[str, float]:
    """Compile (or load from numba's cache) the kernels of ``uses`` now.

    Parameters
    ----------
    uses : iterable of str, optional
        Names from :data:`USES` (default: all of them).
    on_start : callable, optional
        Called as ``on_start(use, label)`` before each use is built (a progress bar).

    Returns
    -------
    dict
        Seconds each use took [s]: seconds where it compiled, a fraction of one where
        numba's cache held it.

    Raises
    ------
    ImportError
        numba is not installed (``pip install dhkin[fast]``).
    DHKinError
        An unknown use, or ``DHKIN_NUMBA=0``, which turns the compiled kernels off.
    """
    chosen = list(USES if uses is None else uses)
    unknown = [use for use in chosen if use not in _kernels.USES]
    if unknown:
        raise DHKinError(f"unknown kernel use(s) {', '.join(map(repr, unknown))}; "
                         f"they are {', '.join(map(repr, USES))}.")
    if _kernels.mode() == "numpy":
        raise DHKinError("DHKIN_NUMBA=0 turns the compiled kernels off; unset it to compile.")
    if not _kernels.numba_installed():
        raise ImportError("compiling dhkin's kernels needs numba: pip install dhkin[fast].")
    seconds: dict[str, float] = {}
    for use in chosen:
        if on_start is not None:
            on_start(use, _kernels.USES[use].label)
        start = time.perf_counter()
        _BUILDERS[use]()
        seconds[use] = time.perf_counter() - start
    return seconds


def _fk() -> None:
    """Every FK kernel, with the argument types dhkin passes them."""
    from dhkin import models

    kernels = _kernels.numba_kernels()
    if kernels is None:
        raise DHKinError("numba could not be imported to compile the FK kernels.")
    for robot in (models.puma560(), models.get("stanford")):
        q = np.zeros((2, robot.n))
        robot.fk(q[0])
        robot.fk(q)
        robot.fk_all(q)
        out = np.empty((2, 1, 4, 4))
        kernels[2](np.ascontiguousarray(q), robot.packed_chain, out)  # the parallel batch


def _closed_form() -> None:
    """The compiled closed forms: one pose, a batch, and a batch shared among threads."""
    from dhkin import models
    from dhkin.ik.closed_form import compiled as _fast

    if _fast.kernel() is None:
        raise DHKinError("numba could not be imported to compile the closed forms.")
    robot = models.puma560()
    rng = np.random.default_rng(0)
    T = robot.fk(rng.uniform(-1.0, 1.0, (_fast.CHUNK + 1, robot.n)))
    robot.ik(T[0])
    robot.ik(T[:2])
    robot.ik(T[:2], q_near=np.zeros(robot.n))
    robot.ik(T)  # more than one chunk: the parallel loop
    robot.ik(T[0], check=False)


def _numeric() -> None:
    """The numerical solver and the Newton polish, as the solvers call them."""
    from dhkin import models
    from dhkin.ik.numeric import compiled
    from dhkin.ik.polish import newton_polish

    if compiled.kernel() is None:
        raise DHKinError("numba could not be imported to compile the numerical IK.")
    robot = models.panda()
    T = robot.fk(np.full((2, robot.n), 0.3))
    robot.ik(T[0], method="numeric")
    robot.ik(T, method="numeric")
    newton_polish(robot, T, np.full((2, robot.n), 0.25), steps=2, converged=1e-12,
                  stall_steps=2, stall_ratio=0.5, damping=1e-12, kernel="numba")


def _general_6r() -> None:
    """The stages of the general-6R solver (and the polish), on an arm without a closed form."""
    from dhkin import models
    from dhkin.ik import general6r
    from dhkin.ik.general6r import compiled as _rr_kernels

    if _rr_kernels.kernel() is None:
        raise DHKinError("numba could not be imported to compile the general-6R stages.")
    robot = models.jaco()
    T = robot.fk(np.full((2, robot.n), 0.4))
    general6r.solve(robot, T[0])
    general6r.solve(robot, T, q_near=np.zeros(robot.n))


_BUILDERS: dict[str, Callable[[], None]] = {
    "fk": _fk, "closed-form": _closed_form, "numeric": _numeric, "general-6r": _general_6r,
}
