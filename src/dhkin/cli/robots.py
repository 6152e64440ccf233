"""The commands about robots themselves: ``models``, ``show``, ``urdf``."""

from __future__ import annotations

import inspect
import json
from typing import Any

import click
import numpy as np

import dhkin
from dhkin.cli import args as parse
from dhkin.cli import output as fmt
from dhkin.cli.group import cli, deg_option, examples, json_option, robot_argument
from dhkin.robot import Robot


@cli.command()
@json_option
def models(as_json: bool) -> int:
    """List the built-in robots."""
    module = parse.optional("dhkin.models")
    rows = []
    for name in module.names():
        robot = module.get(name)
        rows.append({"name": name, "joints": robot.kinds, "convention": str(robot.convention),
                     "dof": robot.n, "source": module.summary(name)})
    if as_json:
        click.echo(fmt.json_text(rows))
        return 0
    fmt.console().print(fmt.models_table(rows))
    return 0


@cli.command(epilog=examples("dhkin show stanford", "dhkin show iiwa14 --json"))
@robot_argument
@deg_option
@json_option
@click.option("--toml", "as_toml", is_flag=True, help="Print the robot file (TOML).")
def show(robot: str, constants: tuple[str, ...], degrees: bool, as_json: bool,
         as_toml: bool) -> int:
    """Print the DH table of ROBOT (--json/--toml: the robot file)."""
    arm = parse.load_robot(robot, constants)
    unit = "deg" if degrees else "rad"
    if as_toml:
        click.echo(dhkin.files.dumps(arm, "toml", angle_unit=unit), nl=False)
        return 0
    if as_json:  # the robot file, with the IK plan (ignored when the file is loaded)
        data = json.loads(dhkin.files.dumps(arm, "json", angle_unit=unit))
        data["ik_plan"] = dhkin.ik.plan(arm).as_dict()
        click.echo(fmt.json_text(data))
        return 0
    _print_robot(arm, robot, degrees)
    fmt.console().print(str(dhkin.ik.plan(arm)), markup=False, highlight=False)
    return 0


def _print_robot(arm: Robot, label: str, degrees: bool) -> None:
    """The DH table of ``arm``, and its base and tool where they are not the identity."""
    out = fmt.console()
    out.print(f"{arm.name or label}: {arm.n} joints ({arm.kinds}), {arm.convention} DH")
    out.print(fmt.dh_table(arm, degrees))
    for name in ("base", "tool"):
        frame = getattr(arm, name)
        if not np.array_equal(frame, np.eye(4)):
            out.print(f"{name}:")
            out.print(fmt.matrix_table(frame))


@cli.command(epilog=examples("dhkin urdf examples/ur5.urdf",
                             "dhkin urdf examples/ur5.urdf --tip tool --deg"))
@click.argument("file", metavar="FILE")
@click.option("--base", "base_link", metavar="LINK", help="The base link (default: the root).")
@click.option("--tip", "tip_link", metavar="LINK", help="The tip link (default: the only leaf).")
@click.option("--modified", is_flag=True, help="Modified (Craig) DH instead of standard.")
@click.option("--out", metavar="ROBOT.toml", help="Save the robot file here.")
@deg_option
def urdf(file: str, base_link: str | None, tip_link: str | None, modified: bool,
         out: str | None, degrees: bool) -> int:
    """Import the chain of a URDF FILE as a DH robot and print its table."""
    from_urdf = parse.library("dhkin.urdf", "from_urdf")
    options: dict[str, Any] = {"base_link": base_link, "tip_link": tip_link}
    if modified:
        if "convention" not in inspect.signature(from_urdf).parameters:
            raise parse.Unavailable("dhkin.from_urdf has no modified-DH option in this version.")
        options["convention"] = "modified"
    arm = from_urdf(file, **options)
    if out is not None:  # first, so that a closed stdout (| head) cannot lose the file
        dhkin.save(arm, out)
    _print_robot(arm, file, degrees)
    console = fmt.console()
    explain = getattr(parse.optional("dhkin.frames"), "explain", None)
    if callable(explain):
        for i, step in enumerate(explain(arm)):
            console.print(f"frame {i}: {step}")
    if out is not None:
        console.print(f"wrote {out}")
    return 0
