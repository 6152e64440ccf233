"""The registry of built-in robots: :func:`names`, :func:`get`, :func:`constants`, ....

A model function registers itself with :func:`_model` under its own name, with its
named configurations; :mod:`dhkin.models.seed_examples` and
:mod:`dhkin.models.real_arms` define them (see :mod:`dhkin.models`).
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_length
from dhkin.errors import DHKinError, RobotDefinitionError
from dhkin.robot import Robot

__all__ = ["configuration", "configurations", "constants", "get", "names", "summary"]

FloatArray = npt.NDArray[np.float64]
Row = tuple[float, float, float, float]
LimitedRow = tuple[float, float, float, float, "tuple[float, float] | None"]
ModelFunction = TypeVar("ModelFunction", bound=Callable[..., Robot])

_MODELS: dict[str, Callable[..., Robot]] = {}
_CONFIGURATIONS: dict[str, dict[str, tuple[float, ...]]] = {}


def _model(
    configurations: Mapping[str, Sequence[float]] | None = None,
) -> Callable[[ModelFunction], ModelFunction]:
    """Register a model function under its own name, with its named configurations."""

    def register(function: ModelFunction) -> ModelFunction:
        _MODELS[function.__name__] = function
        _CONFIGURATIONS[function.__name__] = {
            label: tuple(float(x) for x in q) for label, q in (configurations or {}).items()
        }
        return function

    return register


def _lengths(model: str, **values: Any) -> tuple[float, ...]:
    """The link constants of ``model`` as floats, in the order given; names the bad one."""
    return tuple(as_length(value, name, where=model) for name, value in values.items())


def _arm(
    table: Sequence[LimitedRow],
    name: str,
    *,
    joints: str = "",
    joint_names: Sequence[str] | None = None,
    convention: str = "standard",
    degrees: bool = True,
    base: npt.ArrayLike | None = None,
    tool: npt.ArrayLike | None = None,
) -> Robot:
    """A robot from a table of ``(a [m], alpha [deg], d [m], theta [deg], qlim)`` rows.

    Revolute limits are in degrees, prismatic ones in metres; with ``degrees=False``
    every angle and revolute limit is in radians.
    """
    return Robot.from_table(
        [row[:4] for row in table],
        joints=joints,
        convention=convention,
        degrees=degrees,
        qlim=[row[4] for row in table],
        names=joint_names,
        base=base,
        tool=tool,
        name=name,
    )


def names() -> tuple[str, ...]:
    """The names of every built-in model, sorted.

    Examples
    --------
    >>> "puma560" in names()
    True
    """
    return tuple(sorted(_MODELS))


def get(name: str, **constants: float) -> Robot:
    """The model called ``name``, built with the given link constants.

    ``get("scara", a1=0.4)`` is ``scara(a1=0.4)``.

    Parameters
    ----------
    name : str
        One of :func:`names`.
    **constants : float
        Link constants of the model [m], named as in its table (see :func:`constants`).

    Raises
    ------
    DHKinError
        For an unknown model name; the message lists the valid names and suggests
        the closest one.
    RobotDefinitionError
        For a constant the model does not have (naming it and the valid ones) or a
        value that is not a finite number.

    Examples
    --------
    >>> get("planar_elbow", a2=0.3).table[:, 0]
    array([0.5, 0.3])
    """
    function = _lookup(name)
    valid = tuple(inspect.signature(function).parameters)
    unknown = [key for key in constants if key not in valid]
    if unknown:
        takes = (
            f"its constants are {', '.join(valid)}" if valid else "it takes no constants"
        )
        raise RobotDefinitionError(
            f"model {name!r} has no constant {unknown[0]!r}; {takes}.", field=unknown[0]
        )
    return function(**constants)


def constants(name: str) -> dict[str, float]:
    """The link constants of model ``name`` with their default values [m].

    Examples
    --------
    >>> constants("planar_elbow")
    {'a1': 0.5, 'a2': 0.4}
    """
    function = _lookup(name)
    return {
        key: parameter.default
        for key, parameter in inspect.signature(function).parameters.items()
        if isinstance(parameter.default, float)
    }


def summary(name: str) -> str:
    """A one-line description of model ``name``: the first line of its docstring.

    Examples
    --------
    >>> summary("scara")
    'The SCARA manipulator of Example 3.6 (Table 3.5, Figure 3.11).'
    """
    return (inspect.getdoc(_lookup(name)) or name).splitlines()[0]


def configurations(name: str) -> dict[str, FloatArray]:
    """The named joint configurations of model ``name``, label -> ``(n,)`` array.

    Every model has ``"qz"``, all joints zero; real arms add those of their source.
    The arrays are new on each call.

    Examples
    --------
    >>> sorted(configurations("puma560"))
    ['qn', 'qr', 'qs', 'qz']
    """
    function = _lookup(name)
    found = {"qz": np.zeros(function().n)}
    found.update({label: np.array(q) for label, q in _CONFIGURATIONS[name].items()})
    return found


def configuration(name: str, label: str) -> FloatArray:
    """The joint configuration ``label`` of model ``name``, a new ``(n,)`` array.

    Raises
    ------
    DHKinError
        For an unknown model or label, listing the valid ones.

    Examples
    --------
    >>> configuration("ur5", "qz")
    array([0., 0., 0., 0., 0., 0.])
    """
    found = configurations(name)
    if label not in found:
        raise DHKinError(
            f"model {name!r} has no configuration {label!r}; "
            f"its configurations are {', '.join(sorted(found))}."
        )
    return found[label]


def _lookup(name: Any) -> Callable[..., Robot]:
    if not isinstance(name, str):
        raise DHKinError(f"a model name must be a string, got {name!r}.")
    if name in _MODELS:
        return _MODELS[name]
    close = difflib.get_close_matches(name.lower(), names(), n=1, cutoff=0.5)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise DHKinError(
        f"unknown model {name!r}.{hint} Valid models: {', '.join(names())}."
    )

