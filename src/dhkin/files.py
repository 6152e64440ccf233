r"""Robot files: a robot's DH table, limits, base and tool in TOML (or JSON).

A robot file holds what a :class:`~dhkin.Robot` holds, in the column order of the
seed's link tables (§3.3). The TOML form, one ``[[joint]]`` table per joint from
the base to the tool::

    name = "planar_elbow"        # optional label
    convention = "standard"      # or "modified" (Craig); default "standard"
    angle_unit = "deg"           # "rad" (default) or "deg": every angle in the file
    length_unit = "m"            # "m" (default) or "mm": every length in the file

    [base]                       # optional: frame 0 in the world
    xyz = [0.0, 0.0, 0.5]        # translation, in length_unit
    rpy = [0.0, 0.0, 90.0]       # roll, pitch, yaw, in angle_unit: R = Rz(yaw) Ry(pitch) Rx(roll)

    [[joint]]                    # joint 1: Table 3.1, link 1
    type = "revolute"            # θ = q + offset is the variable; a, alpha, d are constants
    a = 1.0
    alpha = 0.0
    d = 0.0
    offset = 0.0
    qlim = [-170.0, 170.0]       # limits of q, in the joint's units
    name = "shoulder"

    [[joint]]                    # joint 2
    type = "prismatic"           # d = q + offset is the variable; a, alpha, theta are constants
    theta = 0.0

Fields of a joint: ``type`` (required), ``a``, ``alpha``, ``d`` (revolute) or
``theta`` (prismatic), ``offset`` (all default 0), ``qlim`` and ``name``
(optional). A revolute joint has no ``theta`` field (its θ is the variable; give
the constant part as ``offset``), a prismatic joint no ``d`` field. In a
modified-DH file, ``a`` and ``alpha`` of joint i are :math:`a_{i-1}` and
:math:`\alpha_{i-1}` (Craig's table).

``base`` and ``tool`` are either a 4x4 matrix (four rows of four numbers, or 16
numbers row by row; its translation in ``length_unit``) or a table with ``xyz``
and at most one of ``rpy`` (roll, pitch, yaw: :math:`R_z(\text{yaw}) R_y(\text{pitch})
R_x(\text{roll})`, the URDF convention) and ``zyz`` (:math:`R_z(\phi) R_y(\theta)
R_z(\psi)`, seed (2.51)).

Lengths in millimetres are converted by moving the decimal point (``150.05`` mm
reads as exactly the float ``0.15005``), angles in degrees with :func:`math.radians`;
a :class:`~dhkin.Robot` is always in metres and radians. JSON files (by the
extension ``.json``) have the same fields, with ``"joint"`` a list of objects and
``null`` for an unbounded side of ``qlim`` (Python's ``Infinity`` is read too).

:func:`save` and :func:`dumps` write radians, metres and 4x4 matrices, every float
as its ``repr``, so that ``load(save(robot))`` gives back a robot equal to
``robot`` bit for bit; ``angle_unit="deg"`` writes degrees for reading instead
(exact to rounding).

Examples
--------
>>> text = '''
... name = "arm"
... angle_unit = "deg"
... [[joint]]
... type = "revolute"
... a = 1.0
... alpha = 90.0
... '''
>>> robot = loads(text)
>>> robot.joints[0].alpha == math.pi / 2
True
>>> loads(dumps(robot)) == robot
True
"""

from __future__ import annotations

import difflib
import json
import math
import os
import sys
import tomllib
from collections.abc import Callable, Mapping
from decimal import Decimal
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import numpy.typing as npt

from dhkin._validate import (
    MAX_LENGTH,
    as_transform,
    check_radians,
    warn_length_scale,
    warn_radian_like,
)
from dhkin.errors import DHKinError, RobotDefinitionError
from dhkin.joints import Convention, Joint, Prismatic, Revolute
from dhkin.robot import Robot
from dhkin.transforms import (
    homogeneous,
    rotation_from_rpy,
    rotation_from_zyz,
)

__all__ = ["FORMATS", "dumps", "load", "loads", "save"]

FORMATS = {".toml": "toml", ".json": "json"}
"""Robot-file formats by file extension."""

ANGLE_UNITS = ("rad", "deg")
LENGTH_UNITS = {"m": 1.0, "mm": 1000.0}
"""How many of each length unit make a metre (lengths are divided by it)."""

TOP_FIELDS = ("name", "convention", "angle_unit", "length_unit", "base", "tool", "joint", "ik_plan")
"""Top-level fields of a robot file; ``ik_plan`` (written by ``dhkin show --json``:
:func:`dhkin.ik.plan` as data) is read back and ignored."""
JOINT_FIELDS = {
    "revolute": ("type", "name", "a", "alpha", "d", "offset", "qlim"),
    "prismatic": ("type", "name", "a", "alpha", "theta", "offset", "qlim"),
}
FRAME_FIELDS = ("xyz", "rpy", "zyz")

_HEADER = (
    "# dhkin robot file: one joint table per joint, base to tool, with the columns\n"
    "# of a DH link table (a, alpha, d, theta). See dhkin.files for the fields.\n"
)


# ---------------------------------------------------------------------- reading


def load(path: str | os.PathLike[str]) -> Robot:
    """Read a robot file (``.toml``, or ``.json`` with the same fields).

    Parameters
    ----------
    path : str or path-like
        The file; its extension chooses the format.

    Returns
    -------
    Robot
        In metres and radians, whatever units the file uses.

    Raises
    ------
    RobotDefinitionError
        If ``path`` is not a path, the file cannot be read (missing, a directory,
        no permission), is not valid TOML/JSON or does not describe a robot; the
        message names the file, the joint (1..n) and the field, and says what was
        expected. An angle beyond what radians allow (a twist, a revolute offset or a
        prismatic θ beyond ±2π, a revolute limit beyond ±4π) is refused with a hint
        to add ``angle_unit = "deg"``.

    Warns
    -----
    UnitWarning
        If the lengths add up past ``dhkin._validate.ARM_LENGTH_WARNING`` (20 m): a
        file in millimetres without ``length_unit = "mm"``, usually.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise RobotDefinitionError(
            f"`path` must be a file name (str or path-like), got {_type_of(path)}.",
            field="path",
        )
    source = os.fspath(path)
    if not isinstance(source, str):
        raise RobotDefinitionError(
            f"`path` must be a file name (str or path-like), got {_type_of(source)}.",
            field="path",
        )
    fmt = _format_of(source)
    try:
        raw = Path(source).read_bytes()
    except OSError as error:
        raise RobotDefinitionError(
            f"cannot read robot file {source!r}: {error.strerror or error}.", file=source
        ) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise RobotDefinitionError(
            f"{source}: not UTF-8 text (byte {error.start}).", file=source
        ) from None
    return _loads(text, fmt, source)


def loads(text: str, format: str = "toml", *, source: str = "<string>") -> Robot:
    """Read a robot from the text of a robot file.

    Parameters
    ----------
    text : str
        The contents of a robot file.
    format : {"toml", "json"}
        How ``text`` is written.
    source : str
        The name used in error messages.

    Raises
    ------
    RobotDefinitionError
        As :func:`load`.

    Warns
    -----
    UnitWarning
        As :func:`load`.
    """
    return _loads(text, format, source)


def _loads(text: str, format: str, source: str) -> Robot:
    """:func:`loads`, for it and :func:`load` (a UnitWarning names their caller)."""
    if not isinstance(text, str):
        raise RobotDefinitionError(
            f"{source}: `text` must be a str, got {_type_of(text)}.", file=source
        )
    try:
        if format == "toml":
            data: Any = _parse_toml(text, source)
        elif format == "json":
            data = _parse_json(text, source)
        else:
            raise DHKinError(f"`format` must be 'toml' or 'json', got {format!r}.")
        return _Reader(source).robot(data)
    except RecursionError:
        raise RobotDefinitionError(
            f"{source}: nested too deeply (lists or tables within each other beyond "
            "Python's recursion limit); a robot file is two levels deep.",
            file=source,
        ) from None


def _parse_toml(text: str, source: str) -> Any:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise RobotDefinitionError(f"{source}: invalid TOML: {error}", file=source) from None
    except ValueError:  # tomllib's int() of an integer with thousands of digits
        raise RobotDefinitionError(
            f"{source}: invalid TOML: an integer with more than "
            f"{sys.get_int_max_str_digits()} digits.",
            file=source,
        ) from None


class _DuplicateKey(Exception):
    """Raised inside the JSON parser for a key given twice in one object."""


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object, refusing a key given twice (which TOML refuses too)."""
    table: dict[str, Any] = {}
    for key, value in pairs:
        if key in table:
            raise _DuplicateKey(key)
        table[key] = value
    return table


class _LongInteger(Exception):
    """Raised inside the JSON parser for an integer longer than Python reads."""


def _json_int(digits: str) -> int:
    """A JSON integer; one with more digits than ``int`` reads is refused by name."""
    if len(digits.lstrip("-")) > sys.get_int_max_str_digits():
        raise _LongInteger(len(digits.lstrip("-")))
    return int(digits)


def _parse_json(text: str, source: str) -> Any:
    try:
        return json.loads(text, object_pairs_hook=_json_object, parse_int=_json_int)
    except json.JSONDecodeError as error:
        raise RobotDefinitionError(
            f"{source}: invalid JSON: {error.msg} (at line {error.lineno}, "
            f"column {error.colno})",
            file=source,
        ) from None
    except _LongInteger as error:
        raise RobotDefinitionError(
            f"{source}: invalid JSON: an integer with {error.args[0]} digits (more than "
            f"{sys.get_int_max_str_digits()}); no float holds it.",
            file=source,
        ) from None
    except _DuplicateKey as error:
        raise RobotDefinitionError(
            f"{source}: invalid JSON: the key {_show(error.args[0])} appears twice in one "
            "object; give each field once.",
            file=source, field=str(error.args[0]),
        ) from None


class _Reader:
    """Turns the parsed contents of one file into a Robot, or fails naming the place."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.degrees = False
        self.per_metre = 1.0
        self.stacklevel = 4  # a UnitWarning names the caller of load/loads (robot, _loads)

    def fail(self, message: str, joint: int | None = None, field: str | None = None) -> NoReturn:
        where = f"{self.source}: " + (f"joint {joint}: " if joint is not None else "")
        raise RobotDefinitionError(where + message, file=self.source, joint=joint, field=field)

    def angle(self, value: float) -> float:
        """An angle of the file in radians."""
        return math.radians(value) if self.degrees else float(value)

    def length(self, value: float) -> float:
        """A length of the file in metres: the decimal point of millimetres moved by three."""
        if self.per_metre == 1.0:
            return float(value)
        return float(Decimal(repr(float(value))) / Decimal(self.per_metre))

    # -- fields

    def keys(self, table: Mapping[str, Any], allowed: tuple[str, ...], joint: int | None = None,
             where: str = "") -> None:
        for key in table:
            if key not in allowed:
                self.fail(
                    f"unknown field '{where}{key}'{_did_you_mean(key, allowed)}; expected one of "
                    f"{', '.join(allowed)}.",
                    joint, key,
                )

    def choice(self, table: Mapping[str, Any], key: str, options: tuple[str, ...],
               default: str | None, joint: int | None = None) -> str:
        if key not in table:
            if default is None:
                self.fail(f"missing required field '{key}' ({_alternatives(options)}).",
                          joint, key)
            return str(default)
        value = table[key]
        if not isinstance(value, str) or value not in options:
            hint = _did_you_mean(value, options) if isinstance(value, str) else ""
            self.fail(f"field '{key}' must be {_alternatives(options)}, got {_show(value)}{hint}.",
                      joint, key)
        return str(value)

    def number(self, table: Mapping[str, Any], key: str, convert: Callable[[float], float],
               joint: int | None = None) -> float:
        value = table.get(key, 0.0)
        if not _is_number(value):
            self.fail(f"field '{key}' must be a number, got {_show(value)}.", joint, key)
        if not _is_finite(value):
            self.fail(f"field '{key}' must be finite, got {_show(value)}.", joint, key)
        result = convert(value)
        if convert == self.length:
            self.bounded(result, key, joint)
        return result

    def bounded(self, metres: float, key: str, joint: int | None = None) -> None:
        if abs(metres) > MAX_LENGTH:
            self.fail(f"field '{key}' is {metres:g} m, beyond the {MAX_LENGTH:g} m that dhkin "
                      "accepts for a length.", joint, key)

    def numbers(self, value: Any, key: str, count: int, convert: Callable[[float], float],
                joint: int | None = None) -> list[float]:
        if not (isinstance(value, list) and len(value) == count and all(map(_is_number, value))):
            self.fail(f"field '{key}' must be a list of {count} numbers, got {_show(value)}.",
                      joint, key)
        if not all(map(_is_finite, value)):
            self.fail(f"field '{key}' must be finite, got {_show(value)}.", joint, key)
        return [convert(x) for x in value]

    # -- the robot

    def robot(self, data: Any) -> Robot:
        if not isinstance(data, dict):
            self.fail(f"a robot file holds a table of fields, got {_show(data)}.")
        self.keys(data, TOP_FIELDS)
        name = data.get("name", "")
        if not isinstance(name, str):
            self.fail(f"field 'name' must be a string, got {_show(name)}.", field="name")
        convention = self.choice(data, "convention", tuple(Convention), "standard")
        self.degrees = self.choice(data, "angle_unit", ANGLE_UNITS, "rad") == "deg"
        self.per_metre = LENGTH_UNITS[self.choice(data, "length_unit", tuple(LENGTH_UNITS), "m")]
        entries = data.get("joint")
        if entries is None:
            self.fail("missing required field 'joint': give one [[joint]] table per joint.",
                      field="joint")
        if not isinstance(entries, list) or not entries or not all(
            isinstance(entry, dict) for entry in entries
        ):
            self.fail(f"field 'joint' must be a list of joint tables ([[joint]]), "
                      f"got {_show(entries)}.", field="joint")
        joints = [self.joint(entry, i) for i, entry in enumerate(entries, start=1)]
        base = self.frame(data, "base")
        tool = self.frame(data, "tool")
        check_radians(joints, self.source, 'is the file in degrees? Add angle_unit = "deg".'
                      if not self.degrees else "angle_unit is \"deg\": give angles in degrees.",
                      file=self.source)
        warn_length_scale(joints, self.source, 'is the file in millimetres? Add '
                          'length_unit = "mm".' if self.per_metre == 1.0 else
                          "check the lengths of the file.", stacklevel=self.stacklevel)
        if self.degrees:
            warn_radian_like(joints, self.source, 'angle_unit is "deg": give angles in degrees.',
                             stacklevel=self.stacklevel)
        try:
            return Robot(tuple(joints), Convention(convention), base, tool, name)
        except RobotDefinitionError as error:
            raise RobotDefinitionError(
                f"{self.source}: {error}", file=self.source, joint=error.joint, field=error.field
            ) from None

    def joint(self, entry: dict[str, Any], i: int) -> Joint:
        if "type" not in entry:
            self.keys(entry, _EVERY_JOINT_FIELD, i)  # a misspelt 'type' gets its did-you-mean
        kind = self.choice(entry, "type", tuple(JOINT_FIELDS), None, i)
        constant = "d" if kind == "revolute" else "theta"
        variable = "theta" if kind == "revolute" else "d"
        if variable in entry:
            symbol = "θ" if variable == "theta" else "d"
            self.fail(
                f"a {kind} joint has no field '{variable}': its {symbol} is the joint variable, "
                f"{symbol} = q + offset; give the constant part as 'offset'.",
                i, variable,
            )
        self.keys(entry, JOINT_FIELDS[kind], i)
        name = entry.get("name")
        if name is not None and not isinstance(name, str):
            self.fail(f"field 'name' must be a string, got {_show(name)}.", i, "name")
        unit = self.angle if kind == "revolute" else self.length
        a = self.number(entry, "a", self.length, i)
        alpha = self.number(entry, "alpha", self.angle, i)
        fixed = self.number(entry, constant, self.length if constant == "d" else self.angle, i)
        offset = self.number(entry, "offset", unit, i)
        qlim = self.limits(entry["qlim"], i, unit) if "qlim" in entry else None
        try:
            if kind == "revolute":
                return Revolute(a, alpha, fixed, offset, qlim, name)
            return Prismatic(a, alpha, fixed, offset, qlim, name)
        except RobotDefinitionError as error:  # pragma: no cover - the checks above come first
            self.fail(str(error), i, error.field)

    def limits(self, value: Any, i: int, unit: Callable[[float], float]) -> tuple[float, float]:
        pair = isinstance(value, list) and len(value) == 2
        bounds = [-math.inf if x is None and side == 0 else math.inf if x is None else x
                  for side, x in enumerate(value)] if pair else []
        if not pair or not all(map(_is_number, bounds)):
            self.fail(f"field 'qlim' must be [low, high] (two numbers), got {_show(value)}.",
                      i, "qlim")
        try:
            low, high = (float(x) for x in bounds)
        except OverflowError:
            self.fail(f"field 'qlim' holds a number too large for a float: {_show(value)}.",
                      i, "qlim")
        if math.isnan(low) or math.isnan(high):
            self.fail(f"field 'qlim' must not hold nan, got {_show(value)}.", i, "qlim")
        if low > high:
            self.fail(f"field 'qlim' is reversed: low {low!r} > high {high!r}.", i, "qlim")
        if low == high and math.isinf(low):
            self.fail(f"field 'qlim' is an empty range, [{low!r}, {high!r}]: no value of q lies "
                      "in it; leave qlim out for an unlimited joint.", i, "qlim")
        return (unit(low), unit(high))

    def frame(self, data: dict[str, Any], key: str) -> npt.NDArray[np.float64]:
        if key not in data:
            return np.eye(4)
        value = data[key]
        if isinstance(value, dict):
            return self.frame_from_table(value, key)
        rows = value
        if isinstance(value, list) and len(value) == 16:
            rows = [value[4 * r:4 * r + 4] for r in range(4)]
        if not (isinstance(rows, list) and len(rows) == 4 and all(
            isinstance(row, list) and len(row) == 4 for row in rows
        )):
            self.fail(
                f"field '{key}' must be a 4x4 matrix (four rows of four numbers, or 16 numbers) "
                f"or a table with 'xyz' and 'rpy' or 'zyz', got {_show(value)}.",
                field=key,
            )
        T = np.array([self.numbers(row, key, 4, float) for row in rows], dtype=float)
        T[:3, 3] = [self.length(x) for x in T[:3, 3]]
        return self.pose(T, key)

    def frame_from_table(self, value: dict[str, Any], key: str) -> npt.NDArray[np.float64]:
        self.keys(value, FRAME_FIELDS, where=f"{key}.")
        if "rpy" in value and "zyz" in value:
            self.fail(f"field '{key}' takes at most one of 'rpy' and 'zyz'.", field=key)
        xyz = self.numbers(value.get("xyz", [0, 0, 0]), f"{key}.xyz", 3, self.length)
        R = np.eye(3)
        if "rpy" in value:
            roll, pitch, yaw = self.numbers(value["rpy"], f"{key}.rpy", 3, self.angle)
            R = rotation_from_rpy(roll, pitch, yaw)
        elif "zyz" in value:
            R = rotation_from_zyz(*self.numbers(value["zyz"], f"{key}.zyz", 3, self.angle))
        return self.pose(homogeneous(R, xyz), key)

    def pose(self, T: npt.NDArray[np.float64], key: str) -> npt.NDArray[np.float64]:
        try:
            return as_transform(T, name=key)
        except DHKinError as error:
            detail = str(error).removeprefix(f"`{key}`: ")
            self.fail(f"field '{key}' must be a rigid transform: {detail}", field=key)


_EVERY_JOINT_FIELD = tuple(dict.fromkeys(JOINT_FIELDS["revolute"] + JOINT_FIELDS["prismatic"]))


def _type_of(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})" if len(repr(value)) <= 40 else type(value).__name__


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_finite(value: float) -> bool:
    """Finite as a float (a JSON integer too large for a float is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


# ---------------------------------------------------------------------- writing


def save(robot: Robot, path: str | os.PathLike[str], *, angle_unit: str = "rad") -> None:
    """Write ``robot`` to a robot file (``.toml`` or ``.json`` by the extension).

    Parameters
    ----------
    robot : Robot
    path : str or path-like
    angle_unit : {"rad", "deg"}
        ``"rad"`` (default) reads back bit for bit; ``"deg"`` is for people and reads
        back to within rounding.

    Raises
    ------
    RobotDefinitionError
        For an extension other than ``.toml`` and ``.json``.
    """
    source = os.fspath(path)
    text = dumps(robot, _format_of(source), angle_unit=angle_unit)
    Path(source).write_text(text, encoding="utf-8")


def dumps(robot: Robot, format: str = "toml", *, angle_unit: str = "rad") -> str:
    """The text of a robot file for ``robot``; see :func:`save`.

    Examples
    --------
    >>> robot = Robot.from_table([(1.0, 0, 0, 0)], joints="R", name="one")
    >>> print(dumps(robot).split("[[joint]]")[1].strip())
    # joint 1
    type = "revolute"
    a = 1.0
    alpha = 0.0
    d = 0.0
    offset = 0.0
    """
    if not isinstance(robot, Robot):
        raise DHKinError(f"`robot` must be a dhkin.Robot, got {robot!r}.")
    if angle_unit not in ANGLE_UNITS:
        raise DHKinError(f"`angle_unit` must be 'rad' or 'deg', got {angle_unit!r}.")
    data = _data_from_robot(robot, angle_unit)
    if format == "toml":
        return _toml_from_data(data)
    if format == "json":
        return _json_from_data(data)
    raise DHKinError(f"`format` must be 'toml' or 'json', got {format!r}.")


def _data_from_robot(robot: Robot, angle_unit: str) -> dict[str, Any]:
    to_angle: Callable[[float], float] = math.degrees if angle_unit == "deg" else float
    data: dict[str, Any] = {}
    if robot.name:
        data["name"] = robot.name
    data["convention"] = str(robot.convention)
    data["angle_unit"] = angle_unit
    data["length_unit"] = "m"
    for key in ("base", "tool"):
        frame = getattr(robot, key)
        if not np.array_equal(frame, np.eye(4)):
            data[key] = [[float(x) for x in row] for row in frame]
    joints = []
    for joint in robot.joints:
        revolute = joint.kind == "R"
        unit = to_angle if revolute else float
        entry: dict[str, Any] = {"type": "revolute" if revolute else "prismatic"}
        if joint.name is not None:
            entry["name"] = joint.name
        entry["a"] = float(joint.a)
        entry["alpha"] = to_angle(joint.alpha)
        if isinstance(joint, Revolute):
            entry["d"] = float(joint.d)
        else:
            entry["theta"] = to_angle(joint.theta)
        entry["offset"] = unit(joint.offset)
        if joint.qlim is not None:
            entry["qlim"] = [unit(joint.qlim[0]), unit(joint.qlim[1])]
        joints.append(entry)
    data["joint"] = joints
    return data


def _toml_from_data(data: dict[str, Any]) -> str:
    lines = [_HEADER]
    for key, value in data.items():
        if key == "joint":
            continue
        if isinstance(value, str):
            lines.append(f"{key} = {_toml_string(value)}\n")
        else:  # a 4x4 matrix
            rows = ",\n".join(f"  [{', '.join(_toml_float(x) for x in row)}]" for row in value)
            lines.append(f"{key} = [\n{rows},\n]\n")
    for i, entry in enumerate(data["joint"], start=1):
        lines.append(f"\n[[joint]]  # joint {i}\n")
        for key, value in entry.items():
            if isinstance(value, str):
                text = _toml_string(value)
            elif isinstance(value, list):
                text = f"[{', '.join(_toml_float(x) for x in value)}]"
            else:
                text = _toml_float(value)
            lines.append(f"{key} = {text}\n")
    return "".join(lines)


def _toml_float(value: float) -> str:
    """A float as TOML: its ``repr`` (shortest text that reads back bit for bit)."""
    text = repr(float(value))
    if text == "nan":  # pragma: no cover - robots hold no NaN
        raise DHKinError("cannot write NaN to a robot file.")
    return text


_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n",
                 "\f": "\\f", "\r": "\\r"}


def _toml_string(value: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for char in value:
        if char in _TOML_ESCAPES:
            out.append(_TOML_ESCAPES[char])
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04X}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _json_from_data(data: dict[str, Any]) -> str:
    def dump(value: Any) -> str:
        return json.dumps(value, ensure_ascii=False)

    lines = []
    for key, value in data.items():
        if key == "joint":
            continue
        if isinstance(value, list):
            text = "[" + ", ".join(dump(row) for row in value) + "]"
        else:
            text = dump(value)
        lines.append(f"  {dump(key)}: {text}")
    joints = []
    for entry in data["joint"]:
        if "qlim" in entry:
            low, high = entry["qlim"]
            entry = {**entry, "qlim": [None if low == -math.inf else low,
                                       None if high == math.inf else high]}
        joints.append("    " + dump(entry))
    lines.append('  "joint": [\n' + ",\n".join(joints) + "\n  ]")
    return "{\n" + ",\n".join(lines) + "\n}\n"


# ---------------------------------------------------------------------- helpers


def _format_of(source: str) -> str:
    suffix = Path(source).suffix.lower()
    if suffix not in FORMATS:
        hint = (" A URDF is read by dhkin.from_urdf(path, tip_link=...) and written by "
                "robot.to_urdf(); on the command line `dhkin urdf FILE --tip LINK --out "
                "ROBOT.toml` makes a robot file of it." if suffix in (".urdf", ".xacro")
                else "")
        raise RobotDefinitionError(
            f"{source}: unknown robot-file format {suffix or '(no extension)'!r}; "
            f"expected a .toml or .json file.{hint}",
            file=source,
        )
    return FORMATS[suffix]


def _did_you_mean(word: str, options: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _alternatives(options: tuple[str, ...]) -> str:
    quoted = [f'"{option}"' for option in options]
    return " or ".join(quoted) if len(quoted) <= 2 else ", ".join(quoted[:-1]) + f" or {quoted[-1]}"


def _show(value: Any) -> str:
    """``value`` as the file spells it: JSON-like, cut to 60 characters."""
    try:
        text = json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
