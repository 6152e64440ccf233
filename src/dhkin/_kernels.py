r"""The product of DH link transforms, :math:`T_n^0 = A_1 \cdots A_n` (3.5), fast.

Two implementations of one computation, which give the same numbers:

- NumPy: the pose is carried as its three rotation columns and its origin, each a
  ``(3, N)`` array, and each A-matrix is applied in closed form. Sines and cosines
  are taken once per joint, and twists of 0 and ±π/2, zero lengths and zero
  offsets are folded away when the chain is compiled (:func:`compile_chain`).
- numba (optional, ``pip install dhkin[fast]``): the same recurrence on scalars,
  one configuration at a time, compiled to machine code (the primitives of
  :mod:`dhkin._compiled.chain`, the drivers below). Used when numba imports and
  ``DHKIN_NUMBA`` is not ``0``.

Recurrence for a standard-DH link with columns x, y, z and origin p:

.. math::
    u = x c_\theta + y s_\theta,\quad w = y c_\theta - x s_\theta,\quad
    p \leftarrow p + a u + d z,\quad
    (x, y, z) \leftarrow (u,\ w c_\alpha + z s_\alpha,\ z c_\alpha - w s_\alpha)

and for a modified-DH link, first :math:`R_x(\alpha_{i-1}) T_x(a_{i-1})`, then
:math:`R_z(\theta_i) T_z(d_i)`.

This module also decides when compiling pays (:func:`wanted`) and says when it
happens (:func:`announce`), for every kernel family of :data:`USES`.
"""

from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._compiled import compile_functions, numba_module
from dhkin._compiled.chain import (
    COS_ALPHA,
    KIND,
    PRISMATIC,
    SIN_ALPHA,
    THETA,
    A,
    D,
    apply_joint,
    apply_tool,
    base_frame,
    write_frame,
    write_pose,
)
from dhkin.xp import _frames, _with_tool

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Chain:
    """A robot's link constants, compiled for the kernels.

    ``links`` has one row per joint: kind (0 revolute, 1 prismatic), a, cos α,
    sin α, d (the constant d of a revolute joint, the offset of a prismatic one),
    θ (the offset of a revolute joint, the constant θ of a prismatic one).
    """

    links: FloatArray
    modified: bool
    base: FloatArray
    tool: FloatArray
    has_base: bool
    has_tool: bool
    packed: FloatArray
    """Everything above in one flat array for the numba kernels (one argument is cheaper
    to pass than seven): ``[modified, has_tool, base (16), tool (16), links (6 n)]``."""
    terms: tuple[tuple[bool, float, float, float, float, float], ...]
    """The rows of ``links`` as Python numbers, prismatic a bool: what the recurrence of
    :mod:`dhkin.xp` reads (Python numbers 0 and ±1 fold away there)."""


def compile_chain(
    rows: FloatArray, kinds: str, modified: bool, base: FloatArray, tool: FloatArray
) -> Chain:
    """Compile a DH table ``rows`` (n, 4) of (a, alpha, d, theta) into a :class:`Chain`."""
    n = len(kinds)
    links = np.zeros((n, 6))
    links[:, KIND] = [PRISMATIC if k == "P" else 0.0 for k in kinds]
    links[:, A] = rows[:, 0]
    links[:, COS_ALPHA] = _exact_cos(rows[:, 1])
    links[:, SIN_ALPHA] = _exact_sin(rows[:, 1])
    links[:, D] = rows[:, 2]
    links[:, THETA] = rows[:, 3]
    identity = np.eye(4)
    has_tool = not np.array_equal(tool, identity)
    packed = np.concatenate(
        [[float(modified), float(has_tool)], base.ravel(), tool.ravel(), links.ravel()]
    )
    return Chain(
        links=links,
        modified=modified,
        base=np.ascontiguousarray(base),
        tool=np.ascontiguousarray(tool),
        has_base=not np.array_equal(base, identity),
        has_tool=has_tool,
        packed=packed,
        terms=tuple((kind == PRISMATIC, a, ca, sa, d, theta)
                    for kind, a, ca, sa, d, theta in links.tolist()),
    )


def _exact_cos(angle: FloatArray) -> FloatArray:
    """cos, exact (0, ±1) at multiples of π/2 so that those twists fold away."""
    quarter = angle / (np.pi / 2)
    nearest = np.round(quarter)
    exact = np.abs(quarter - nearest) < 1e-15
    return np.where(exact, np.cos(nearest * np.pi / 2).round(), np.cos(angle))


def _exact_sin(angle: FloatArray) -> FloatArray:
    """sin, exact (0, ±1) at multiples of π/2."""
    quarter = angle / (np.pi / 2)
    nearest = np.round(quarter)
    exact = np.abs(quarter - nearest) < 1e-15
    return np.where(exact, np.sin(nearest * np.pi / 2).round(), np.sin(angle))


# --------------------------------------------------------------------------- numpy


def chain_numpy(q: FloatArray, chain: Chain, all_frames: bool) -> FloatArray:
    """Poses ``(N, 4, 4)`` (tool included) or frames ``(N, n+1, 4, 4)`` (no tool) of q (N, n).

    The recurrence of :mod:`dhkin.xp` (:func:`dhkin.xp._frames`) with ``xp = numpy``, the
    columns of each frame ``(3, N)``, written into one array."""
    count = q.shape[0]
    base = chain.base
    start = tuple(np.broadcast_to(base[:3, c : c + 1], (3, count)) for c in range(4))
    frames = _frames(np, q, chain.terms, chain.modified, start, all_frames)  # type: ignore[arg-type]
    if all_frames:
        out = np.zeros((count, len(frames), 4, 4))
        for k, columns in enumerate(frames):
            for j, column in enumerate(columns):
                out[:, k, :3, j] = column.T
        out[:, :, 3, 3] = 1.0
        return out
    columns = _with_tool(frames[0], chain.tool) if chain.has_tool else frames[0]
    out = np.empty((count, 4, 4))
    for j, column in enumerate(columns):
        out[:, :3, j] = column.T
    out[:, 3, :3] = 0.0
    out[:, 3, 3] = 1.0
    return out


# --------------------------------------------------------------------------- numba

compiled: tuple[Any, Any, Any] | None = None
"""The compiled ``(batch, single, parallel batch)`` kernels once :func:`numba_kernels` made them."""
PARALLEL_MIN = 20_000
"""Batches at least this large are shared among the CPU cores (numba's threads); the
rows are independent, so the numbers are the same as on one core."""
prange = range  # numba.prange once numba is imported (a plain range for Python)
_numba_failed = False


def fk_kernels(count: int) -> tuple[Any, Any, Any] | None:
    """The compiled FK kernels for a call of ``count`` configurations, or None: the NumPy
    path (see :func:`wanted`)."""
    if compiled is not None:
        return compiled
    return numba_kernels() if wanted("fk", count) else None


def numba_kernels() -> tuple[Any, Any, Any] | None:
    """The compiled ``(batch, single, parallel batch)`` kernels, or None without numba.

    Compiles (or loads from numba's cache) now, whatever the size rule says: this is
    what :func:`dhkin.compile` and ``DHKIN_NUMBA=1`` use."""
    global compiled, _numba_failed
    if compiled is not None or _numba_failed:
        return compiled
    if numba_module() is None:
        _numba_failed = True
        return None
    announce("fk")
    namespace = globals()
    compile_functions(namespace, ("_chain_row",))
    batch = compile_functions(namespace, ("_chain_batch", "_chain_single"), nogil=True)
    parallel = compile_functions(namespace, ("_chain_batch_parallel",), nogil=True, parallel=True)
    if batch is None or parallel is None:  # numba cannot be imported
        _numba_failed = True
        return None
    compiled = (batch[0], batch[1], parallel[0])
    acquired("fk")
    return compiled


# --------------------------------------------------------------------------- when to compile

logger = logging.getLogger("dhkin")
"""dhkin's logger: says (WARNING, shown by Python's default handler) when kernels are
compiled, which takes seconds once per machine, and (INFO) when they are loaded."""


@dataclass(frozen=True)
class Use:
    """One family of compiled kernels: what it is, and what compiling it costs and saves.

    The figures are wall times measured on 2 shared cores (``benchmarks/startup.py`` and
    the notes of :data:`USES`); only their ratios matter for :func:`wanted`.
    """

    label: str
    probe: tuple[str, str]
    """(file under ``dhkin/``, function) of a kernel whose numba cache entry stands for
    the whole family."""
    saved_per_call: float
    """Seconds the compiled path saves per call [s]."""
    saved_per_pose: float
    """Seconds it saves per pose (or configuration) of a batch [s]."""
    load: float
    """Seconds to load the family from numba's cache once numba runs [s]."""
    compile: float
    """Seconds to compile it with an empty cache [s]."""


START = 1.8
"""Seconds to import numba and make its first call (paid once per process) [s]."""

USES = {
    # FK: NumPy 40-250 µs per call, 0.7 µs per configuration; compiled 5 µs and 0.55 µs
    "fk": Use("forward kinematics", ("_kernels.py", "_chain_single"), 5e-5, 1.5e-7, 0.1, 8.0),
    # closed form (PUMA): NumPy 2-8 ms per call, 85-200 µs per pose; compiled 0.1 ms, 10 µs
    "closed-form": Use("closed-form inverse kinematics",
                       ("ik/closed_form/compiled.py", "_solve_range"), 2e-3, 1e-4, 0.3, 30.0),
    # numerical (Panda): NumPy 27 ms per call, 2 ms per target; compiled 0.3-0.5 ms, 50-100 µs
    "numeric": Use("numerical inverse kinematics", ("ik/numeric/compiled.py", "_nb_solve"),
                   2.5e-2, 1.9e-3, 0.15, 19.0),
    # general 6R (Jaco): NumPy 5 ms per call, 0.8 ms per pose; compiled 2-3 ms, 0.7 ms
    "general-6r": Use("general-6R inverse kinematics",
                      ("ik/general6r/compiled.py", "_regular_range"), 2e-3, 1e-4, 0.4, 30.0),
}
"""The kernel families, compiled per use (:func:`dhkin.compile` names them)."""

_saved: dict[str, float] = {}
_ready: set[str] = set()
_announced: set[str] = set()
_listeners: list[Callable[[str], None]] = []


def mode() -> str:
    """``DHKIN_NUMBA``: "numpy" (``0``), "compiled" (``1``) or "auto" (unset: by size)."""
    value = os.environ.get("DHKIN_NUMBA", "")
    return "numpy" if value == "0" else "compiled" if value == "1" else "auto"


def numba_installed() -> bool:
    """Whether numba can be imported (found without importing it)."""
    if "numba" in sys.modules:
        return True
    return importlib.util.find_spec("numba") is not None


def wanted(use: str, count: int) -> bool:
    """Whether a call of ``use`` with ``count`` poses should run compiled.

    Unset ``DHKIN_NUMBA``, the rule of ski rental: NumPy runs until the time it has cost
    beyond the compiled kernels in this process, this call included, reaches what
    getting the kernels costs — :data:`START` (once per process) plus the family's
    ``load`` where numba's cache holds it, its ``compile`` where it does not. For one
    call of ``count`` poses that is a batch of about ``(cost - saved_per_call) /
    saved_per_pose``; for calls of one pose, about ``cost / saved_per_call`` calls
    (the table in the performance guide). Kernels once running stay in use for every size.
    """
    if use in _ready:
        return True
    chosen = mode()
    if chosen != "auto":
        return chosen == "compiled" and numba_installed()
    spec = USES[use]
    saved = _saved.get(use, 0.0) + spec.saved_per_call + count * spec.saved_per_pose
    _saved[use] = saved
    floor = spec.load + (0.0 if "numba" in sys.modules else START)
    if saved < floor:  # the common case: no file system, no numba
        return False
    return numba_installed() and saved >= cost(use)


def cost(use: str) -> float:
    """Seconds getting the kernels of ``use`` is expected to take in this process [s]."""
    spec = USES[use]
    start = 0.0 if "numba" in sys.modules else START
    return start + (spec.load if cached(use) else spec.compile)


def acquired(use: str) -> None:
    """Record that the kernels of ``use`` are made (they run from now on, at every size)."""
    _ready.add(use)


def ready(use: str) -> bool:
    """Whether the kernels of ``use`` run in this process."""
    return use in _ready


def cached(use: str) -> bool:
    """Whether numba's cache seems to hold the kernels of ``use`` (an index file of its
    probe kernel no older than its source). A guess: a wrong one costs time, never answers."""
    folder, name = USES[use].probe
    source = Path(__file__).parent / folder
    try:
        stamp = source.stat().st_mtime
    except OSError:
        return False
    pattern = f"{source.stem}.{name}-*.py{sys.version_info[0]}{sys.version_info[1]}*.nbi"
    for directory in _cache_directories(source):
        try:
            if any(index.stat().st_mtime >= stamp for index in directory.glob(pattern)):
                return True
        except OSError:
            continue
    return False


def _cache_directories(source: Path) -> list[Path]:
    """Where numba keeps the cache of functions defined in ``source``: NUMBA_CACHE_DIR,
    else ``__pycache__`` beside it, else the user's cache (numba's own locators)."""
    folder = os.path.dirname(os.path.abspath(source))
    subpath = f"{os.path.basename(folder)}_{hashlib.sha1(folder.encode()).hexdigest()}"
    custom = os.environ.get("NUMBA_CACHE_DIR")
    if custom:
        return [Path(custom) / subpath]
    user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
    return [Path(folder) / "__pycache__", user / subpath]


def announce(use: str) -> None:
    """Say, once per process, that the kernels of ``use`` are being made: a WARNING on
    :data:`logger` where they will be compiled (seconds, once per machine), INFO where
    they load from the cache; listeners (a progress bar) get the text either way."""
    if use in _announced:
        return
    _announced.add(use)
    spec = USES[use]
    if cached(use):
        message = f"loading the compiled kernels of {spec.label} (numba cache)"
        logger.info(message)
    else:
        message = (f"compiling the kernels of {spec.label} with numba, about "
                   f"{spec.compile:.0f} s; this happens once per machine "
                   "('dhkin compile' does it ahead)")
        logger.warning(message)
    for listener in tuple(_listeners):
        listener(message)


@contextmanager
def listening(listener: Callable[[str], None]) -> Iterator[None]:
    """Call ``listener(message)`` for each :func:`announce` while the block runs."""
    _listeners.append(listener)
    try:
        yield
    finally:
        _listeners.remove(listener)


def _chain_single(q: FloatArray, packed: FloatArray, pose: FloatArray) -> bool:  # pragma: no cover
    """Tool pose of one configuration ``q`` (n,) into ``pose`` (4, 4); False if q is not
    finite. The caller allocates ``pose``: an array made and returned here costs more
    than the whole chain."""
    state = base_frame(packed)
    finite = True
    for j in range(q.shape[0]):
        finite = finite and q[j] - q[j] == 0.0
        state = apply_joint(state, packed, j, q[j])
    if packed[1] == 1.0:
        state = apply_tool(state, packed)
    write_pose(pose, state)
    return finite


def _chain_row(
    q: FloatArray, packed: FloatArray, out: FloatArray, k: int
) -> int:  # pragma: no cover - compiled by numba
    """Row k of :func:`_chain_batch`; returns its number of non-finite joint values."""
    n = q.shape[1]
    all_frames = out.shape[1] == n + 1
    bad = 0
    state = base_frame(packed)
    if all_frames:
        write_frame(out, k, 0, state)
    for j in range(n):
        if q[k, j] - q[k, j] != 0.0:  # NaN or inf
            bad += 1
        state = apply_joint(state, packed, j, q[k, j])
        if all_frames:
            write_frame(out, k, j + 1, state)
    if not all_frames:
        if packed[1] == 1.0:
            state = apply_tool(state, packed)
        write_frame(out, k, 0, state)
    return bad


def _chain_batch(q: FloatArray, packed: FloatArray, out: FloatArray) -> int:  # pragma: no cover
    """Poses of ``q`` (N, n) into ``out`` (N, m, 4, 4): m = n + 1, every frame (no tool);
    m = 1, the tool pose. Returns the number of non-finite joint values."""
    bad = 0
    for k in range(q.shape[0]):
        bad += _chain_row(q, packed, out, k)
    return bad


def _chain_batch_parallel(
    q: FloatArray, packed: FloatArray, out: FloatArray
) -> int:  # pragma: no cover
    """:func:`_chain_batch` with its rows shared among numba's threads (a function of its
    own, so that numba's cache keeps the two compilations apart)."""
    bad = 0
    for k in prange(q.shape[0]):
        bad += _chain_row(q, packed, out, k)
    return bad
