"""Arguments of the command-line tool (:mod:`dhkin.cli`): numbers, robots, poses.

Each helper turns the text of one kind of argument into what the library takes,
or raises a click usage error (exit status 2) that names the option.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import click
import numpy as np
import numpy.typing as npt

import dhkin
from dhkin.errors import DHKinError, RobotDefinitionError
from dhkin.robot import Robot
from dhkin.transforms import check_pose, homogeneous, rotation_from_zyz, zyz_from_rotation

__all__ = [
    "Unavailable",
    "gather_numbers",
    "image_file",
    "joint_values",
    "library",
    "load_robot",
    "numbers",
    "optional",
    "target_pose",
    "zyz_angles",
]

NUMBER_OPTIONS = ("--q", "--pose", "--xyz", "--zyz", "--from-q", "--near", "--nearest")
"""Options followed by several numbers (``--q 0 0.3 -0.2``)."""

CONFIGURATION_OPTIONS = ("--q", "--from-q", "--near")
"""Options that also take a named configuration of a built-in model (``--q qr``)."""

ROBOT_FILE_SUFFIXES = (".toml", ".json")

class Unavailable(DHKinError):
    """A part of dhkin that a command needs cannot be imported."""



# ---------------------------------------------------------------------- numbers


def gather_numbers(args: list[str]) -> list[str]:
    """Join the numbers after each option of NUMBER_OPTIONS into one argument.

    click takes a fixed number of values per option; this lets ``--q`` take one
    per joint. Negative numbers are numbers, not options.

    Examples
    --------
    >>> gather_numbers(["fk", "puma560", "--q", "0", "-0.2", "1e-3", "--deg"])
    ['fk', 'puma560', '--q', '0 -0.2 1e-3', '--deg']
    >>> gather_numbers(["fk", "puma560", "--q", "qr"])
    ['fk', 'puma560', '--q', 'qr']
    """
    out: list[str] = []
    i = 0
    while i < len(args):
        name, equals, value = args[i].partition("=")
        if args[i] == "--":
            out.extend(args[i:])
            break
        if name not in NUMBER_OPTIONS:
            out.append(args[i])
            i += 1
            continue
        values = [value] if equals else []
        i += 1
        while i < len(args) and (_is_number(args[i]) or _is_typo(args, i, values)):
            values.append(args[i])
            i += 1
        if not values and name in CONFIGURATION_OPTIONS and i < len(args) and \
                _is_label(args[i]):
            values.append(args[i])  # a named configuration, such as --q qr
            i += 1
        out.append(name)
        if values:
            out.append(" ".join(values))
    return out


def _is_typo(args: list[str], i: int, values: list[str]) -> bool:
    """Whether ``args[i]`` is a mistyped number among numbers (``--q 0 0.3 x 0``): a
    word that is no option, after a number and before one. It is kept with the numbers
    so that the option says "expects numbers" instead of click's "extra arguments"."""
    return (bool(values) and not args[i].startswith("-") and i + 1 < len(args)
            and _is_number(args[i + 1]))


def _is_label(text: str) -> bool:
    return text.isidentifier() and not _is_number(text)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def numbers(text: str | None, option: str, count: int | None = None) -> list[float] | None:
    """The numbers of an option of NUMBER_OPTIONS, or a usage error naming it."""
    if text is None:
        return None
    words = text.replace(",", " ").split()
    wrong = [word for word in words if not _is_number(word)]
    if wrong:
        raise click.BadParameter(f"expects numbers, got {text!r} ({wrong[0]!r} is not a number).",
                                 param_hint=option)
    values = [float(word) for word in words]
    if count is not None and len(values) != count:
        raise click.BadParameter(f"takes {count} numbers, got {len(values)}.", param_hint=option)
    return values


def image_file(path: str, option: str) -> None:
    """Refuse an image file name whose extension matplotlib cannot write (before drawing)."""
    from matplotlib.backend_bases import FigureCanvasBase

    suffix = Path(path).suffix.lstrip(".").lower()
    formats = FigureCanvasBase.get_supported_filetypes()
    if suffix and suffix not in formats:
        raise click.BadParameter(
            f"cannot write a '.{suffix}' image; use one of "
            f"{', '.join('.' + name for name in sorted(formats))}.", param_hint=option)


# ---------------------------------------------------------------------- robots and values


def optional(module: str) -> ModuleType:
    """Import a part of dhkin that may not be installed yet, or raise Unavailable."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise Unavailable(f"{module} is not available: {error}") from None


def library(module: str, name: str) -> Callable[..., Any]:
    """The function ``module.name``, or Unavailable saying what is missing."""
    function = getattr(optional(module), name, None)
    if function is None:
        raise Unavailable(f"{module}.{name} is not available in this version of dhkin.")
    return function


def load_robot(spec: str, constants: Sequence[str] = ()) -> Robot:
    """The robot named by ``spec``: a robot file, or a built-in model name.

    Raises
    ------
    click.BadParameter
        If ``spec`` is neither (with a did-you-mean), or a constant is malformed.
    """
    path = Path(spec)
    if path.suffix.lower() in ROBOT_FILE_SUFFIXES or path.is_file():
        if not path.is_file():
            raise click.BadParameter(f"robot file '{spec}' not found.", param_hint="ROBOT")
        if constants:
            raise click.BadParameter("--set changes the constants of built-in models, "
                                     "not of robot files.", param_hint="--set")
        return dhkin.load(path)
    models = optional("dhkin.models")
    names = list(models.names())
    if spec not in names:
        close = difflib.get_close_matches(spec, names, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else "; 'dhkin models' lists them"
        raise click.BadParameter(
            f"'{spec}' is neither a built-in model nor a robot file{hint}", param_hint="ROBOT"
        )
    values = {}
    for item in constants:
        key, equals, text = item.partition("=")
        if not equals or not _is_number(text):
            raise click.BadParameter(f"expects NAME=NUMBER, got {item!r}.", param_hint="--set")
        values[key.strip()] = float(text)
    try:
        return models.get(spec, **values)
    except RobotDefinitionError as error:
        if error.field in values:
            raise click.BadParameter(str(error), param_hint="--set") from None
        raise


def joint_values(robot: Robot, text: str | None, option: str, degrees: bool) -> np.ndarray:
    """The joint vector of ``option``: one value per joint, revolute ones in radians.

    ``text`` is the numbers, or the label of a named configuration of a built-in
    model (``qz``, ``qr``, ...; see ``dhkin.models.configurations``), which is in
    radians whatever ``degrees`` says.
    """
    if text is not None and _is_label(text.strip()):
        return _configuration(robot, text.strip(), option)
    values = numbers(text, option)
    if values is None:
        raise click.UsageError(f"missing option '{option}' (one value per joint).")
    if len(values) != robot.n:
        raise click.BadParameter(
            f"takes {robot.n} values for {_label(robot)} (one per joint: {robot.kinds}), "
            f"got {len(values)}.",
            param_hint=option,
        )
    q = np.array(values)
    if degrees:
        q = np.where(np.array(list(robot.kinds)) == "R", np.radians(q), q)
    return q


def _configuration(robot: Robot, label: str, option: str) -> np.ndarray:
    models = optional("dhkin.models")
    if robot.name not in models.names():
        raise click.BadParameter(f"expects numbers, got {label!r} (named configurations "
                                 "belong to built-in models).", param_hint=option)
    found = models.configurations(robot.name)
    if label not in found or len(found[label]) != robot.n:
        raise click.BadParameter(
            f"{robot.name} has no configuration {label!r}; its configurations are "
            f"{', '.join(sorted(found))}.", param_hint=option)
    return np.asarray(found[label], dtype=float)


def _label(robot: Robot) -> str:
    return robot.name or f"the {robot.n}-joint robot"


def target_pose(robot: Robot, pose: str | None, xyz: str | None, zyz: str | None,
                from_q: str | None, degrees: bool) -> np.ndarray:
    """The pose of ``--pose``, ``--xyz``/``--zyz`` or ``--from-q`` (exactly one of them)."""
    given = [name for name, value in (("--pose", pose), ("--xyz", xyz), ("--from-q", from_q))
             if value is not None]
    if len(given) != 1:
        raise click.UsageError("give the pose with exactly one of --pose (16 numbers), "
                               "--xyz X Y Z [--zyz PHI THETA PSI] or --from-q Q1 ...; "
                               f"got {', '.join(given) or 'none'}.")
    if zyz is not None and xyz is None:
        raise click.UsageError("--zyz goes with --xyz.")
    if pose is not None:
        T = np.array(numbers(pose, "--pose", 16)).reshape(4, 4)
        return check_pose(T, name="--pose")
    if xyz is not None:
        angles = np.array(numbers(zyz, "--zyz", 3) or [0.0, 0.0, 0.0])
        if degrees:
            angles = np.radians(angles)
        return homogeneous(rotation_from_zyz(*angles), np.array(numbers(xyz, "--xyz", 3)))
    return robot.fk(joint_values(robot, from_q, "--from-q", degrees))


def zyz_angles(T: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    angles = zyz_from_rotation(np.asarray(T)[..., :3, :3])
    return angles.angles[..., 0, :], angles.singular
