"""HTML tables for Jupyter: a robot's link table and the solutions of an IK result."""

from __future__ import annotations

from html import escape
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dhkin.ik.result import IKResult
    from dhkin.robot import Robot

_STYLE = "border-collapse:collapse;font-family:monospace;text-align:right"


def _table(caption: str, header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th style='padding:2px 8px'>{cell}</th>" for cell in header)
    body = "".join(
        "<tr>" + "".join(f"<td style='padding:2px 8px'>{cell}</td>" for cell in row) + "</tr>"
        for row in rows
    )
    return (f"<table style='{_STYLE}'><caption style='text-align:left'>{caption}</caption>"
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def _number(value: float, digits: int = 6) -> str:
    return f"{value:.{digits}g}" if np.isfinite(value) else ("∞" if value > 0 else "−∞")


def robot_table(robot: Robot) -> str:
    """The link table in the seed's layout (Tables 3.1–3.5): ``*`` marks the joint variable.

    Lengths in metres, angles in degrees; limits in the joint's units (degrees or metres).

    >>> from dhkin import Robot
    >>> "<td" in robot_table(Robot.from_table([(1.0, 0, 0, 0)]))
    True
    """
    rows = []
    for i, (joint, (a, alpha, d, theta)) in enumerate(zip(robot.joints, robot.table), start=1):
        revolute = joint.kind == "R"
        d_text = _number(d) + ("" if revolute else " *")
        theta_text = _number(np.degrees(theta)) + ("°" + (" *" if revolute else ""))
        if joint.qlim is None:
            limits = ""
        else:
            scale = np.degrees if revolute else (lambda x: x)
            low, high = (scale(x) for x in joint.qlim)
            limits = f"[{_number(low, 4)}, {_number(high, 4)}]" + ("°" if revolute else " m")
        rows.append([str(i), _number(a), f"{_number(np.degrees(alpha))}°", d_text, theta_text,
                     limits, escape(joint.name or "")])
    extras = [label for label in ("base", "tool")
              if not np.array_equal(getattr(robot, label), np.eye(4))]
    caption = (f"<b>{escape(robot.name or 'Robot')}</b>: {robot.n} joints {robot.kinds}, "
               f"{robot.convention} DH" + (f", with {' and '.join(extras)}" if extras else "")
               + "; * variable")
    return _table(caption, ["link", "a [m]", "α", "d [m]", "θ", "limits", "name"], rows)


def ik_plan(robot: Robot) -> str:
    """Which solver ``robot.ik`` uses and why (:func:`dhkin.ik.plan`), as a ``<pre>`` block.

    >>> from dhkin import models
    >>> "solver: closed form" in ik_plan(models.puma560())
    True
    """
    from dhkin.ik import plan

    text = escape(str(plan(robot)))
    return f"<pre style='font-family:monospace;white-space:pre-wrap'>{text}</pre>"


def ik_table(result: IKResult) -> str:
    """The solutions of an IK result, one row each, with branch, error and limits."""
    rows = [
        [str(k + 1), *(f"{value:.6f}" for value in q), escape("/".join(branch)),
         f"{error:.1e}", "yes" if inside else "no"]
        for k, (q, branch, error, inside) in enumerate(
            zip(result.q, result.branches, result.error, result.within_limits)
        )
    ]
    caption = f"{len(result)} solution(s), {escape(result.method)}"
    if result.singular:
        caption += ", <b>singular</b>"
    if result.reason:
        caption += f": {escape(result.reason)}"
    header = ["#", *(f"q{i + 1}" for i in range(result.n)), "branch", "error", "in limits"]
    return _table(caption, header, rows)
