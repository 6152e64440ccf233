"""URDF import and export: a chain of a URDF tree as a DH robot, and a robot as URDF.

:func:`from_urdf` reads a URDF through yourdfpy (the ``urdf`` extra; meshes are
never loaded), walks the joints from ``base_link`` to ``tip_link``, folds the fixed
joints into their neighbours, and hands the movable joint axes at the URDF's zero
configuration to :func:`dhkin.frames.assign`, which finds the DH frames (seed
§3.2.3). :func:`to_urdf` writes any robot as a URDF whose forward kinematics is the
robot's.
"""

from __future__ import annotations

import io
import math
import os
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import MAX_LENGTH
from dhkin.errors import DHKinError, RobotDefinitionError
from dhkin.frames import AXIS_TOL, assign
from dhkin.joints import Convention, Prismatic
from dhkin.robot import Robot
from dhkin.transforms import rot_x, rot_z, trans_x, trans_z

__all__ = ["from_urdf", "to_urdf"]

FloatArray = npt.NDArray[np.float64]

_MOVABLE = {"revolute": "R", "continuous": "R", "prismatic": "P"}


@dataclass(frozen=True, slots=True)
class _Joint:
    """What :func:`from_urdf` needs of one URDF joint."""

    name: str
    type: str
    parent: str
    child: str
    origin: FloatArray
    axis: FloatArray
    limit: tuple[float, float] | None
    mimic: str | None


def from_urdf(
    path_or_xml: str | os.PathLike[str],
    base_link: str | None = None,
    tip_link: str | None = None,
    *,
    convention: str | Convention = "standard",
    tol: float = AXIS_TOL,
) -> Robot:
    """The DH robot of the chain from ``base_link`` to ``tip_link`` of a URDF.

    Parameters
    ----------
    path_or_xml : str or path-like
        A URDF file, or the URDF text itself (a string starting with ``<``).
    base_link : str, optional
        The link the robot stands on; by default the root of the URDF tree.
    tip_link : str, optional
        The tool link; by default the end link below ``base_link`` with the most
        movable joints on its way, where that link is unique.
    convention : {"standard", "modified"}
        The DH table to produce (see :func:`dhkin.frames.assign`).
    tol : float
        Tolerance for parallel and intersecting axes, as in :func:`dhkin.frames.assign`
        (default :data:`dhkin.tolerances.GEOMETRY_TOL`, the structure tolerance of the
        inverse kinematics too). If you loosen it here, pass the same value as
        ``structure_tol`` to :meth:`dhkin.Robot.ik` (or ``tol`` to :func:`dhkin.ik.plan`)
        so that the closed forms accept what the import snapped.

    Returns
    -------
    Robot
        One joint per revolute, continuous or prismatic URDF joint on the chain, in
        order from base to tip, named as in the URDF. ``q`` is measured as the URDF
        measures it (same zero, same sign), limits carry over (continuous joints are
        unlimited), and ``fk(q)`` is the pose of ``tip_link`` in ``base_link``.

    Raises
    ------
    RobotDefinitionError
        For text that is not XML or not a URDF, an unknown link, a tip that cannot be
        reached from the base, a floating or planar joint on the chain, a mimic joint
        on the chain, or a chain with no movable joint, naming the file and element.
    ImportError
        If yourdfpy (``pip install dhkin[urdf]``) is missing.

    Examples
    --------
    >>> robot = from_urdf('''<robot name="arm">
    ...   <link name="base"/><link name="upper"/>
    ...   <joint name="shoulder" type="continuous">
    ...     <parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    ...   </joint>
    ... </robot>''')
    >>> robot.n, robot.joints[0].name
    (1, 'shoulder')
    """
    text, label = _read(path_or_xml)
    name, joints, links = _parse(text, label)
    chain = _chain(joints, links, base_link, tip_link, label)
    pose = np.eye(4)
    points, directions, kinds, limits, names = [], [], "", [], []
    for joint in chain:
        pose = pose @ joint.origin
        if joint.type == "fixed":
            continue
        if joint.type not in _MOVABLE:
            raise RobotDefinitionError(
                f"{label}: joint '{joint.name}' is {joint.type}; dhkin handles revolute, "
                "continuous, prismatic and fixed joints.",
                file=label, field=joint.name,
            )
        if joint.mimic is not None:
            raise RobotDefinitionError(
                f"{label}: joint '{joint.name}' mimics joint '{joint.mimic}'; a DH robot has "
                "one independent variable per joint, so mimic joints on the chain are not "
                "supported (choose a tip_link before it).",
                file=label, field=joint.name,
            )
        points.append(pose[:3, 3])
        directions.append(pose[:3, :3] @ joint.axis)
        kinds += _MOVABLE[joint.type]
        limits.append(None if joint.type == "continuous" else joint.limit)
        names.append(joint.name)
    if not kinds:
        raise RobotDefinitionError(
            f"{label}: no revolute, continuous or prismatic joint between "
            f"'{chain[0].parent}' and '{chain[-1].child}'.",
            file=label,
        )
    try:
        return assign(
            np.array(points), np.array(directions), kinds, tool=pose, convention=convention,
            tol=tol, qlim=limits, names=names, name=name,
        )
    except RobotDefinitionError:
        raise
    except DHKinError as error:  # a pose of the chain that no robot holds (issue 19)
        raise RobotDefinitionError(f"{label}: {error}", file=label) from None


def to_urdf(robot: Robot, path: str | os.PathLike[str] | None = None) -> str:
    """A URDF of ``robot`` whose pose of link ``tool`` in ``base_link`` is ``robot.fk(q)``.

    Links ``link0`` .. ``link{n}`` are the DH frames 0..n; ``base_link`` is the world
    and ``tool`` the tool. Each joint turns (or slides) about the z-axis of its
    parent's URDF frame, as the DH joint variable does. In the standard convention a
    DH link is a movable joint (:math:`R_z(\\theta) T_z(d)`, eq. 3.10) into an extra link
    ``link{i}_z``, then a fixed joint (:math:`T_x(a) R_x(\\alpha)`) into ``link{i}``.
    Joint names, kinds and limits carry over; unlimited revolute joints become
    continuous, and unlimited prismatic joints have no ``<limit>``.

    Parameters
    ----------
    robot : Robot
    path : str or path-like, optional
        Where to write the file as well.

    Returns
    -------
    str
        The URDF text.
    """
    names = _joint_names(robot)
    root = ElementTree.Element("robot", name=robot.name or "dhkin_robot")
    links = ["base_link", *(f"link{i}" for i in range(robot.n + 1)), "tool"]
    _fixed(root, "base_joint", "base_link", "link0", robot.base)
    modified = robot.convention is Convention.MODIFIED
    for i, (joint, label) in enumerate(zip(robot.joints, names), start=1):
        a, alpha, d, theta = joint.dh_row(0.0)
        if modified:
            origin = rot_x(alpha) @ trans_x(a) @ rot_z(theta) @ trans_z(d)
            _movable(root, label, joint, f"link{i - 1}", f"link{i}", origin)
        else:
            links.append(f"link{i}_z")
            _movable(root, label, joint, f"link{i - 1}", f"link{i}_z", rot_z(theta) @ trans_z(d))
            _fixed(root, f"{label}_x", f"link{i}_z", f"link{i}", trans_x(a) @ rot_x(alpha))
    _fixed(root, "tool_joint", f"link{robot.n}", "tool", robot.tool)
    for position, link in enumerate(sorted(set(links), key=links.index)):
        root.insert(position, ElementTree.Element("link", name=link))
    ElementTree.indent(root)
    text = ElementTree.tostring(root, encoding="unicode") + "\n"
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


# ---------------------------------------------------------------------------- reading


def _read(path_or_xml: Any) -> tuple[str, str]:
    """The URDF text and a label for messages (the file name, or ``"URDF text"``)."""
    if isinstance(path_or_xml, str) and path_or_xml.lstrip().startswith("<"):
        return path_or_xml, "URDF text"
    if not isinstance(path_or_xml, (str, os.PathLike)):
        raise RobotDefinitionError(
            f"`path_or_xml` must be a file name or URDF text, got {type(path_or_xml).__name__}."
        )
    label = os.fspath(path_or_xml)
    try:
        return Path(label).read_text(encoding="utf-8"), label
    except OSError as error:
        raise RobotDefinitionError(
            f"cannot read URDF file {label!r}: {error.strerror or error}.", file=label
        ) from None
    except UnicodeDecodeError:
        raise RobotDefinitionError(f"{label}: not a text file.", file=label) from None


def _parse(text: str, label: str) -> tuple[str, list[_Joint], set[str]]:
    """The robot name, its joints and its link names, through yourdfpy."""
    try:
        element = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise RobotDefinitionError(f"{label}: not XML ({error}).", file=label) from None
    # ${...} in an attribute or element text (the parser drops comments, where generated
    # URDFs keep their xacro arguments: pybullet_data's xarm6_with_gripper.urdf)
    expression = any("${" in value for node in element.iter()
                     for value in (*node.attrib.values(), node.text or ""))
    if any("xacro" in node.tag for node in element.iter()) or expression:
        raise RobotDefinitionError(
            f"{label}: this is a xacro file (macros or ${{...}} expressions); expand it to "
            "plain URDF first, for example with the `xacro` command.",
            file=label,
        )
    if element.tag != "robot":
        raise RobotDefinitionError(
            f"{label}: not a URDF: the root element is <{element.tag}>, not <robot>.", file=label
        )
    for index, node in enumerate(element.findall("joint"), start=1):
        joint_name = node.get("name")
        what = f"joint '{joint_name}'" if joint_name else f"<joint> number {index}"
        if not joint_name:
            raise RobotDefinitionError(f"{label}: {what} has no name.", file=label)
        for tag in ("parent", "child"):
            part = node.find(tag)
            if part is None or not part.get("link"):
                raise RobotDefinitionError(
                    f"{label}: {what} has no <{tag} link=...>.", file=label, field=joint_name
                )
    for index, node in enumerate(element.findall("link"), start=1):
        if not node.get("name"):
            raise RobotDefinitionError(f"{label}: <link> number {index} has no name.", file=label)
    try:
        import yourdfpy
    except ImportError as error:  # pragma: no cover - the extra is part of the test setup
        raise ImportError(
            "dhkin.from_urdf needs yourdfpy: pip install 'dhkin[urdf]'"
        ) from error
    try:
        model = yourdfpy.URDF.load(
            io.BytesIO(text.encode("utf-8")),
            build_scene_graph=False, build_collision_scene_graph=False,
            load_meshes=False, load_collision_meshes=False,
        )
    except Exception as error:  # yourdfpy raises many kinds; name the file
        raise RobotDefinitionError(
            f"{label}: the URDF parser rejected it: {type(error).__name__}: {error}.", file=label
        ) from None
    joints = [_joint(joint, label) for joint in model.robot.joints]
    return model.robot.name or "", joints, {link.name for link in model.robot.links}


def _joint(joint: Any, label: str) -> _Joint:
    try:
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    except (TypeError, ValueError):
        raise RobotDefinitionError(
            f"{label}: joint '{joint.name}' has an origin or axis that is not numbers.",
            file=label, field=joint.name,
        ) from None
    if axis.shape != (3,):
        raise RobotDefinitionError(
            f"{label}: joint '{joint.name}': <axis xyz=...> must hold 3 numbers, got "
            f"{axis.size}.",
            file=label, field=joint.name,
        )
    if origin.shape != (4, 4):  # pragma: no cover - yourdfpy builds origins itself
        raise RobotDefinitionError(
            f"{label}: joint '{joint.name}' has a malformed <origin>.",
            file=label, field=joint.name,
        )
    if not (np.isfinite(origin).all() and np.isfinite(axis).all()):
        raise RobotDefinitionError(
            f"{label}: joint '{joint.name}' has a non-finite origin or axis.",
            file=label, field=joint.name,
        )
    if np.abs(origin[:3, 3]).max() > MAX_LENGTH:
        raise RobotDefinitionError(
            f"{label}: joint '{joint.name}' has an origin {np.abs(origin[:3, 3]).max():g} m "
            f"away, beyond the {MAX_LENGTH:g} m that dhkin accepts for a length.",
            file=label, field=joint.name,
        )
    if joint.type in _MOVABLE:
        length = float(np.linalg.norm(axis))
        if length < 1e-12:
            raise RobotDefinitionError(
                f"{label}: joint '{joint.name}' has a zero axis.", file=label, field=joint.name
            )
        axis = axis / length
    limit = None
    if joint.limit is not None:
        low = 0.0 if joint.limit.lower is None else float(joint.limit.lower)
        high = 0.0 if joint.limit.upper is None else float(joint.limit.upper)
        if math.isnan(low) or math.isnan(high) or low > high or (
                low == high and math.isinf(low)):
            raise RobotDefinitionError(
                f"{label}: joint '{joint.name}' has limits lower={low}, upper={high}"
                + (" (an empty range)." if low == high else "."),
                file=label, field=joint.name,
            )
        limit = (low, high)
    mimic = None if joint.mimic is None else str(joint.mimic.joint)
    return _Joint(
        joint.name, str(joint.type), joint.parent, joint.child, origin, axis, limit, mimic
    )


def _chain(
    joints: list[_Joint], links: set[str], base_link: str | None, tip_link: str | None,
    label: str,
) -> list[_Joint]:
    """The joints from ``base_link`` down to ``tip_link``, in that order."""
    parent_joint: dict[str, _Joint] = {}
    for joint in joints:
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise RobotDefinitionError(
                    f"{label}: joint '{joint.name}' names {role} link '{link}', which is not "
                    "a <link> of the URDF.",
                    file=label, field=joint.name,
                )
        if joint.child in parent_joint:
            raise RobotDefinitionError(
                f"{label}: link '{joint.child}' is the child of two joints, "
                f"'{parent_joint[joint.child].name}' and '{joint.name}'.",
                file=label, field=joint.name,
            )
        parent_joint[joint.child] = joint
    _check_no_loop(parent_joint, label)
    for link, given in (("base_link", base_link), ("tip_link", tip_link)):
        if given is not None and given not in links:
            raise RobotDefinitionError(
                f"{label}: unknown {link} '{given}'; the links are {_listing(links)}.",
                file=label, field=link,
            )
    if base_link is None:
        roots = sorted(link for link in links if link not in parent_joint)
        if len(roots) != 1:
            raise RobotDefinitionError(
                f"{label}: the URDF has {len(roots)} root links ({_listing(roots)}); "
                "pass base_link.",
                file=label, field="base_link",
            )
        base_link = roots[0]
    if tip_link is None:
        tip_link = _default_tip(joints, base_link, label)
    chain: list[_Joint] = []
    link = tip_link
    while link != base_link:
        if link not in parent_joint:
            raise RobotDefinitionError(
                f"{label}: no path from base_link '{base_link}' to tip_link '{tip_link}': "
                f"'{tip_link}' is not below '{base_link}' in the URDF tree.",
                file=label, field="tip_link",
            )
        joint = parent_joint[link]
        chain.append(joint)
        link = joint.parent
        if len(chain) > len(joints):
            raise RobotDefinitionError(f"{label}: the joints form a loop.", file=label)
    if not chain:
        raise RobotDefinitionError(
            f"{label}: base_link and tip_link are both '{base_link}'.", file=label
        )
    return chain[::-1]


def _check_no_loop(parent_joint: dict[str, _Joint], label: str) -> None:
    """Refuse joints that form a loop (a URDF is a tree), whatever base_link is given."""
    settled: set[str] = set()  # links known to lead up to a root
    for start in parent_joint:
        path: list[str] = []
        on_path: set[str] = set()
        link = start
        while link in parent_joint and link not in settled:
            if link in on_path:
                loop = path[path.index(link):]
                names = " -> ".join(f"'{parent_joint[child].name}'" for child in loop)
                raise RobotDefinitionError(
                    f"{label}: the joints form a loop ({names}); a URDF is a tree.",
                    file=label, field=parent_joint[link].name,
                )
            path.append(link)
            on_path.add(link)
            link = parent_joint[link].parent
        settled.update(path)


def _default_tip(joints: list[_Joint], base_link: str, label: str) -> str:
    """The end link below ``base_link`` with the most movable joints before it, if unique."""
    children: dict[str, list[_Joint]] = {}
    for joint in joints:
        children.setdefault(joint.parent, []).append(joint)
    leaves: dict[str, int] = {}
    stack, visited = [(base_link, 0)], 0
    while stack:
        link, movable = stack.pop()
        visited += 1
        if visited > len(joints) + 1:
            raise RobotDefinitionError(f"{label}: the joints form a loop.", file=label)
        below = children.get(link, [])
        if not below:
            leaves[link] = movable
        stack.extend((joint.child, movable + (joint.type != "fixed")) for joint in below)
    most = max(leaves.values())
    best = [link for link, movable in leaves.items() if movable == most]
    if len(best) != 1:
        raise RobotDefinitionError(
            f"{label}: the tree below '{base_link}' branches into {len(best)} end links with "
            f"{most} movable joints each ({_listing(best)}); pass tip_link.",
            file=label, field="tip_link",
        )
    return best[0]


def _listing(names: Any) -> str:
    names = sorted(names)
    shown = ", ".join(f"'{name}'" for name in names[:8])
    return shown + (f" and {len(names) - 8} more" if len(names) > 8 else "")


# ---------------------------------------------------------------------------- writing


def _joint_names(robot: Robot) -> list[str]:
    """A unique URDF joint name per joint: its own name where it has a unique one.

    The names ``base_joint``, ``tool_joint`` and the ``<name>_x`` of each fixed joint
    that a standard-DH link adds are kept free.
    """
    names = [joint.name for joint in robot.joints]
    used = {"base_joint", "tool_joint"}
    result = []
    for i, name in enumerate(names, start=1):
        candidate = name if name and names.count(name) == 1 else f"joint{i}"
        while candidate in used or f"{candidate}_x" in used:
            candidate += "_"
        used.update((candidate, f"{candidate}_x"))
        result.append(candidate)
    return result


def _origin(parent: ElementTree.Element, T: FloatArray) -> None:
    roll, pitch, yaw = _rpy_from_rotation(T[:3, :3])
    ElementTree.SubElement(
        parent, "origin",
        xyz=" ".join(_number(x) for x in T[:3, 3]),
        rpy=" ".join(_number(x) for x in (roll, pitch, yaw)),
    )


def _fixed(root: ElementTree.Element, name: str, parent: str, child: str, T: Any) -> None:
    joint = ElementTree.SubElement(root, "joint", name=name, type="fixed")
    ElementTree.SubElement(joint, "parent", link=parent)
    ElementTree.SubElement(joint, "child", link=child)
    _origin(joint, np.asarray(T, dtype=float))


def _movable(
    root: ElementTree.Element, name: str, joint: Any, parent: str, child: str, T: FloatArray
) -> None:
    prismatic = isinstance(joint, Prismatic)
    limited = joint.qlim is not None and not all(math.isinf(x) for x in joint.qlim)
    kind = "prismatic" if prismatic else ("revolute" if limited else "continuous")
    element = ElementTree.SubElement(root, "joint", name=name, type=kind)
    ElementTree.SubElement(element, "parent", link=parent)
    ElementTree.SubElement(element, "child", link=child)
    _origin(element, T)
    ElementTree.SubElement(element, "axis", xyz="0 0 1")
    if limited:
        ElementTree.SubElement(
            element, "limit", lower=_number(joint.qlim[0]), upper=_number(joint.qlim[1]),
            effort="0", velocity="0",
        )


def _number(x: float) -> str:
    """``x`` to full precision (``repr``), with rounding noise below 1e-15 written as 0."""
    x = float(x)
    return "0" if abs(x) < 1e-15 else repr(x)


def _rpy_from_rotation(R: FloatArray) -> tuple[float, float, float]:
    """URDF's roll, pitch, yaw of R = R_z(yaw) R_y(pitch) R_x(roll), exact near gimbal lock.

    Yaw comes from the first column; the rest, :math:`R_z(-yaw) R = R_y(pitch) R_x(roll)`,
    has a second row (0, c_roll, -s_roll) and first column (c_pitch, 0, -s_pitch) for
    every pitch, so roll and pitch are read from it without dividing by c_pitch.
    """
    yaw = math.atan2(R[1, 0], R[0, 0])
    rest = rot_z(-yaw)[:3, :3] @ R
    roll = math.atan2(-rest[1, 2], rest[1, 1])
    pitch = math.atan2(-rest[2, 0], rest[0, 0])
    return roll, pitch, yaw
