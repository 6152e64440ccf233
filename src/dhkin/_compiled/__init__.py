"""The compiled core: each numba primitive once, and the one helper that compiles.

Every compiled solver of dhkin is scalar code, one pose at a time, built from the
same primitives. Each lives here once, under the name of the NumPy function it
mirrors, so that a reader who finds ``rotation_to`` in :mod:`dhkin.ik.subproblems`
finds ``rotation_to`` here:

=================================  ===================================================
:mod:`dhkin._compiled.vectors`     3-vectors as tuples: ``dot``, ``cross``, ``add`` ...
:mod:`dhkin._compiled.transforms`  3×3 rotations as row-major 9-tuples and their
                                   products, ``unit_axis_rotation``, ``wrap_angle``,
                                   ``zyz_from_rotation``, ``rotation_log``,
                                   ``is_rigid`` (twins of :mod:`dhkin.transforms`)
:mod:`dhkin._compiled.chain`       the DH recurrence (3.5) on a pose carried as 12
                                   scalars, its geometric Jacobian, ``pose_distance``
:mod:`dhkin._compiled.subproblems` subproblems 1–4 (twins of :mod:`dhkin.ik.subproblems`)
:mod:`dhkin._compiled.ordering`    wrapping into the limits, the turn nearest a
                                   reference, the ordering of a pose's solutions
                                   (:func:`dhkin.ik.closed_form.assemble.pack`)
=================================  ===================================================

The primitives are plain Python functions until :func:`compile_functions` runs; it
compiles them, and the functions of the caller's module, with numba (``pip install
dhkin[fast]``), where numba imports and ``DHKIN_NUMBA`` is not ``0``. Tuples keep
small vectors and matrices in registers: array views would cost reference counting
(atomic), more than the arithmetic.

numba's cache keys a compiled function on its own file: a kernel that calls a
primitive keeps its cache entry when only the primitive's file changes (clear the
``__pycache__`` ``*.nbi`` files when editing the core).
"""

from __future__ import annotations

import importlib
import os
import types
from collections.abc import Iterable, MutableMapping
from typing import Any

__all__ = ["CORE", "compile_functions", "entry_point", "numba_module"]

CORE = ("vectors", "transforms", "chain", "subproblems", "ordering", "linalg")
"""The modules of the core, compiled together the first time any kernel is."""

_compiled: dict[types.FunctionType, Any] = {}
"""Each core primitive (its Python function) and its compiled dispatcher."""


def numba_module() -> Any:
    """The numba module, or None where it is not installed or ``DHKIN_NUMBA=0``."""
    if os.environ.get("DHKIN_NUMBA", "") == "0":
        return None
    try:
        import numba
    except ImportError:
        return None
    return numba


def compile_functions(namespace: MutableMapping[str, Any], names: Iterable[str],
                      **options: Any) -> tuple[Any, ...] | None:
    """Compile the functions ``names`` of a module's ``namespace`` (its ``globals()``) in place.

    Each becomes ``numba.njit(cache=True, **options)`` of itself (``nogil=True`` for a
    kernel called from Python, ``parallel=True`` for one with a ``prange`` loop); a
    name compiled before keeps its first compilation. Before that, the core is
    compiled, and every core primitive the namespace imported (``from
    dhkin._compiled.vectors import dot``), and its ``prange``, are replaced by their
    compiled versions, which the functions look up when numba compiles them (at their
    first call).

    Returns the compiled functions in the order of ``names``, or None without numba.
    """
    numba = numba_module()
    if numba is None:
        return None
    if not _compiled:
        _compile_core(numba)
    _link(namespace, numba)
    return tuple(_jit(namespace, name, numba, options) for name in names)


def entry_point(dispatcher: Any, args: tuple[Any, ...]) -> Any:
    """The compiled entry point of numba ``dispatcher`` for the types of ``args`` (called
    with them once, so compiled or loaded), or the dispatcher where this numba keeps none.

    A dispatcher works out the types of its arguments at every call (0.6–1.3 µs of a
    one-pose call here); a caller that always passes the same types (checked by it) calls
    the entry point instead: the one-pose calls of the closed form, the calibrated arms and
    the S-R-S arm angle.
    """
    dispatcher(*args)
    try:
        key = tuple(dispatcher.typeof_pyval(a) for a in args)
        return dispatcher.overloads[key].entry_point
    except (AttributeError, KeyError, TypeError):  # another numba: the dispatcher
        return dispatcher


def _jit(namespace: MutableMapping[str, Any], name: str, numba: Any,
         options: dict[str, Any]) -> Any:
    """``namespace[name]`` compiled (once: a dispatcher is returned as it is)."""
    function = namespace[name]
    if isinstance(function, types.FunctionType):
        function = numba.njit(cache=True, **options)(function)
        namespace[name] = function
    return function


def _compile_core(numba: Any) -> None:
    """Compile every primitive of :data:`CORE` (those its module lists in ``INLINE`` to be
    inlined into their callers) and link the core's modules to each other."""
    modules = [importlib.import_module(f"{__name__}.{name}") for name in CORE]
    for module in modules:
        inline = getattr(module, "INLINE", ())
        for name in module.__all__:
            function = getattr(module, name)
            if isinstance(function, types.FunctionType):
                options = {"inline": "always"} if name in inline else {}
                _compiled[function] = _jit(vars(module), name, numba, options)
    for module in modules:
        _link(vars(module), numba)


def _link(namespace: MutableMapping[str, Any], numba: Any) -> None:
    """Replace the core primitives and ``prange`` in ``namespace`` by their compiled versions."""
    for name, value in list(namespace.items()):
        if isinstance(value, types.FunctionType) and value in _compiled:
            namespace[name] = _compiled[value]
    if namespace.get("prange") is range:
        namespace["prange"] = numba.prange
