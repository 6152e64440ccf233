"""Arguments of the command-line tool (:mod:`dhkin.cli`): numbers, robots, poses.

Each helper turns the text of one kind of argument into what the library takes,
or raises a click usage error (exit status 2) that names the option.
"""

from __future__ import annotations

import difflib
import importlib
import math
import re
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
from dhkin.tolerances import POSE_TOL, QUATERNION_TOL
from dhkin.transforms import (
    check_pose,
    homogeneous,
    rotation_from_axis_angle,
    rotation_from_quaternion,
    rotation_from_rpy,
    rotation_from_zyz,
    zyz_from_rotation,
)

__all__ = [
    "FINITE",
    "FiniteFloat",
    "Unavailable",
    "gather_numbers",
    "image_file",
    "in_cli_terms",
    "joint_values",
    "library",
    "load_robot",
    "numbers",
    "optional",
    "target_pose",
    "warn",
    "warnings",
    "zyz_angles",
]

NUMBER_OPTIONS = ("--q", "--pose", "--xyz", "--zyz", "--rpy", "--quat", "--axis-angle",
                  "--from-q", "--near", "--nearest")
"""Options followed by several numbers (``--q 0 0.3 -0.2``)."""

CONFIGURATION_OPTIONS = ("--q", "--from-q", "--near")
"""Options that also take a named configuration of a built-in model (``--q qr``)."""

ORIENTATION_OPTIONS = {
    "--zyz": "PHI THETA PSI: ZYZ Euler angles, R = Rz(phi) Ry(theta) Rz(psi) (default 0 0 0).",
    "--rpy": "R P Y: roll, pitch, yaw about the fixed x, y, z axes, R = Rz(Y) Ry(P) Rx(R) "
             "(as URDF's rpy).",
    "--quat": "W X Y Z: a unit quaternion, scalar first (scipy's as_quat() is X Y Z W); "
              "normalised if within 1e-5 of unit norm.",
    "--axis-angle": "X Y Z ANGLE: a rotation by ANGLE about the axis (X, Y, Z), right-handed; "
                    "the axis need not be unit.",
}
"""The orientation that goes with ``--xyz``, one of these, and the help of each."""

DEGREE_LIKE = 2.0 * np.pi
"""A revolute joint value or an orientation angle beyond this [rad] without ``--deg``
looks like degrees: the CLI warns (one turn either way is what radians need)."""

ROBOT_FILE_SUFFIXES = (".toml", ".json")

CLI_NAMES = {"tip_link": "--tip", "base_link": "--base", "arm_angle": "--arm-angle",
             "q_near": "--near", "skip_bad": "--skip-bad", "limits=False": "--no-limits",
             "`fixed`": "`--fixed`", "degrees=True": "--deg"}
# pose_tol stays: messages that name it say "--pose-tol in the CLI" themselves (dhkin.batch)
"""The library's keywords that its messages name, and the command line's option for each
(issue 14: a message names the option of the interface in use)."""

_QUOTED = re.compile(r"('[^']*')")
_KEYWORD = re.compile("|".join(  # a word of its own: not part of a name or a file's path
    rf"(?<![\w\-/\\.]){re.escape(name)}(?![\w=/\\-]|\.\w)(?! / --)"
    if name[-1].isalnum() or name[-1] == "_" else rf"(?<![\w\-/\\.]){re.escape(name)}"
    for name in sorted(CLI_NAMES, key=len, reverse=True)))


def in_cli_terms(message: str) -> str:
    """``message`` from the library with the Python keywords it names written as the
    command line's options (:data:`CLI_NAMES`); quoted names (a link called 'base_link')
    and a keyword already followed by its option (``skip_bad / --skip-bad``) stay.

    >>> in_cli_terms("the tree below 'base_link' branches; pass tip_link.")
    "the tree below 'base_link' branches; pass --tip."
    >>> in_cli_terms("outside its limits; pass limits=False to solve anyway.")
    'outside its limits; pass --no-limits to solve anyway.'
    >>> in_cli_terms("/tmp/base_link.urdf: pass tip_link")
    '/tmp/base_link.urdf: pass --tip'
    """
    parts = _QUOTED.split(message)
    for i in range(0, len(parts), 2):  # the even parts lie outside quotes
        parts[i] = _KEYWORD.sub(lambda found: CLI_NAMES[found.group(0)], parts[i])
    return "".join(parts)

class FiniteFloat(click.FloatRange):
    """A click float option that refuses NaN and inf (a usage error naming the option and
    the value), optionally within a range as :class:`click.FloatRange`."""

    name = "float"

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> Any:
        number = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"expects a finite number, got {value!r}.", param, ctx)
        return super().convert(number, param, ctx)


FINITE = FiniteFloat()
"""Any finite float (``type=parse.FINITE``)."""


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
    bad = [word for word, value in zip(words, values) if not math.isfinite(value)]
    if bad:
        raise click.BadParameter(f"expects finite numbers, got {text!r} ({bad[0]!r} is not "
                                 "finite).", param_hint=option)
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
    radians whatever ``degrees`` says. Values that look like degrees without
    ``degrees`` (a revolute |q| > 2π), and for ``--q``/``--from-q`` values outside
    a joint's limits, are warned about (:func:`warn`), one line per joint.
    """
    if text is not None and _is_label(text.strip()):
        q = _configuration(robot, text.strip(), option)
        _check_joint_values(robot, q, option, degrees=False, named=True)
        return q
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
    _check_joint_values(robot, q, option, degrees)
    return q


def fixed_joints(robot: Robot, specs: Sequence[str], degrees: bool) -> dict[int, float] | None:
    """The joints of ``--fixed K=V`` (repeatable) as ``{K: V}`` for ``robot.ik(fixed=...)``;
    V in radians (or degrees with ``--deg``, for revolute joints) or metres; None if none.

    Examples
    --------
    >>> from dhkin import models
    >>> fixed_joints(models.panda(), ["7=0.3"], False)
    {7: 0.3}
    """
    if not specs:
        return None
    out: dict[int, float] = {}
    for spec in specs:
        joint, equals, value = spec.partition("=")
        if not equals or not joint.strip().isdigit() or not _is_number(value):
            raise click.BadParameter(f"expects K=V (joint number = value), got {spec!r}.",
                                     param_hint="--fixed")
        k = int(joint)
        if not 1 <= k <= robot.n:
            raise click.BadParameter(f"joint {k} is not a joint of this {robot.n}-joint robot "
                                     f"(1..{robot.n}).", param_hint="--fixed")
        if k in out:
            raise click.BadParameter(f"joint {k} is given twice.", param_hint="--fixed")
        v = float(value)
        if not np.isfinite(v):
            raise click.BadParameter(f"joint {k}: the value must be finite, got {value!r}.",
                                     param_hint="--fixed")
        out[k] = float(np.deg2rad(v)) if degrees and robot.kinds[k - 1] == "R" else v
    return out


def _check_joint_values(robot: Robot, q: np.ndarray, option: str, degrees: bool,
                        named: bool = False) -> None:
    """Warn, one line per joint, where ``q`` [rad, m] is outside the limits or looks like
    degrees (not for a ``named`` configuration, which is in radians)."""
    low, high = robot.qlim
    for i, (kind, value) in enumerate(zip(robot.kinds, q.tolist())):
        unit = "deg" if degrees and kind == "R" else "rad" if kind == "R" else "m"
        shown = math.degrees(value) if unit == "deg" else value
        problems = []
        if option in ("--q", "--from-q") and not low[i] <= value <= high[i]:
            scale = math.degrees if unit == "deg" else float
            problems.append(f"is outside its limits [{scale(low[i]):g}, {scale(high[i]):g}] "
                            f"{unit} (in Python: robot.within_limits(q))")
        if kind == "R" and not degrees and not named and abs(value) > DEGREE_LIKE:
            problems.append("looks like degrees (beyond 2π): give --deg if it is")
        if problems:
            name = robot.joints[i].name
            label = f"joint {i + 1}" + (f" ({name!r})" if name else "")
            warn(f"{option}: {label} = {shown:g} {unit} " + "; it ".join(problems))


def warn(message: str) -> None:
    """A one-line warning: on stderr, or with ``--json`` in the output's ``warnings`` field
    (so that stderr stays empty for machines, as on every success)."""
    context = click.get_current_context(silent=True)
    if context is not None:
        kept = context.find_root().meta.setdefault("dhkin.warnings", [])
        if message in kept:
            return
        kept.append(message)
        if context.params.get("as_json"):
            return
    where = context.command_path if context is not None else "dhkin"
    click.echo(f"{where}: warning: {message}", err=True)


def warnings() -> list[str]:
    """The warnings of the running command so far (the ``warnings`` field of ``--json``)."""
    context = click.get_current_context(silent=True)
    return list(context.find_root().meta.get("dhkin.warnings", [])) if context else []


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
                from_q: str | None, degrees: bool, *, rpy: str | None = None,
                quat: str | None = None, axis_angle: str | None = None,
                pose_tol: float | None = None) -> np.ndarray:
    """The pose of ``--pose``, ``--xyz`` with one orientation of ORIENTATION_OPTIONS, or
    ``--from-q`` (exactly one of them).

    ``--pose`` is checked with ``pose_tol`` on its rotation (default POSE_TOL, which
    accepts poses printed with 6 decimals) and returned as given: ``robot.ik`` projects
    it and reports the defect.
    """
    orientation = {name: text for name, text in
                   (("--zyz", zyz), ("--rpy", rpy), ("--quat", quat), ("--axis-angle", axis_angle))
                   if text is not None}
    if len(orientation) > 1:
        raise click.UsageError(f"give at most one orientation, got {', '.join(orientation)}.")
    if orientation and xyz is None:
        raise click.UsageError(f"{next(iter(orientation))} goes with --xyz.")
    given = [name for name, value in (("--pose", pose), ("--xyz", xyz), ("--from-q", from_q))
             if value is not None]
    if len(given) != 1:
        raise click.UsageError("give the pose with exactly one of --pose (16 numbers), "
                               "--xyz X Y Z [--zyz, --rpy, --quat or --axis-angle] or "
                               f"--from-q Q1 ...; got {', '.join(given) or 'none'}.")
    if pose is not None:
        T = np.array(numbers(pose, "--pose", 16)).reshape(4, 4)
        tol = POSE_TOL if pose_tol is None else pose_tol
        return check_pose(T, name="--pose", rotation_tol=tol,
                          hint="give --pose-tol with a bound at least that large to accept "
                               "it (dhkin then solves for the nearest rotation)")
    if xyz is not None:
        position = np.array(numbers(xyz, "--xyz", 3))
        name, text = next(iter(orientation.items()), ("--zyz", "0 0 0"))
        return homogeneous(_rotation(name, text, degrees, pose_tol), position)
    return robot.fk(joint_values(robot, from_q, "--from-q", degrees))


def _rotation(option: str, text: str, degrees: bool, pose_tol: float | None = None
              ) -> np.ndarray:
    """The rotation of one option of ORIENTATION_OPTIONS; its angles in degrees if asked.

    ``--pose-tol`` also bounds how far a ``--quat`` may be from unit norm (it is
    normalised), beside the default QUATERNION_TOL."""
    values = np.array(numbers(text, option, 4 if option in ("--quat", "--axis-angle") else 3))
    angles = values[3:] if option == "--axis-angle" else values if option != "--quat" else None
    if angles is not None:
        if not degrees and np.any(np.abs(angles) > DEGREE_LIKE):
            warn(f"{option}: angle {float(np.max(np.abs(angles))):g} rad looks like degrees "
                 "(beyond 2π): give --deg if it is")
        if degrees:
            values = np.concatenate([values[:3], np.radians(values[3:])]) \
                if option == "--axis-angle" else np.radians(values)
    try:
        if option == "--zyz":
            return rotation_from_zyz(*values)
        if option == "--rpy":
            return rotation_from_rpy(*values)
        if option == "--quat":
            return rotation_from_quaternion(
                values, tol=QUATERNION_TOL if pose_tol is None else max(pose_tol, QUATERNION_TOL))
        return rotation_from_axis_angle(values[:3], values[3])
    except DHKinError as error:
        hint = (" Give --pose-tol with a bound at least that large to accept it (it is then "
                "normalised)." if option == "--quat" else "")
        raise click.BadParameter(str(error) + hint, param_hint=option) from None


def zyz_angles(T: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    angles = zyz_from_rotation(np.asarray(T)[..., :3, :3])
    return angles.angles[..., 0, :], angles.singular
