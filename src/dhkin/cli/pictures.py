"""The commands that draw: ``plot`` (a figure), ``view`` (a page), ``serve`` (the playground)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
import numpy as np

from dhkin.cli import args as parse
from dhkin.cli.group import SET_HELP, cli, deg_option, robot_argument
from dhkin.errors import DHKinError
from dhkin.robot import Robot


@cli.command()
@robot_argument
@click.option("--q", "q_text", metavar="Q1 Q2 ...", help="Joint values (default: all zero).")
@click.option("--workspace", is_flag=True, help="Draw the reachable workspace instead.")
@click.option("--samples", type=click.IntRange(1), metavar="N",
              help="With --workspace: how many random configurations to draw.")
@click.option("--solutions", is_flag=True, help="Draw every IK solution of a pose instead.")
@click.option("--from-q", "from_q", metavar="Q1 ...", help="With --solutions: the pose of fk(q).")
@click.option("-o", "--output", default="arm.png", show_default=True, metavar="FILE",
              help="The image file (any format matplotlib writes).")
@deg_option
def plot(robot: str, constants: tuple[str, ...], q_text: str | None, workspace: bool,
         samples: int | None, solutions: bool, from_q: str | None, output: str,
         degrees: bool) -> int:
    """Draw ROBOT (links and frames) at --q and save the picture."""
    arm = parse.load_robot(robot, constants)
    if workspace and solutions:
        raise click.UsageError("give at most one of --workspace and --solutions.")
    parse.optional("matplotlib").use("Agg")
    parse.image_file(output, "--output")
    module = parse.optional("dhkin.plotting")
    if workspace:
        drawn = parse.library("dhkin.plotting", "plot_workspace")(
            arm, **({} if samples is None else {"samples": samples}))
    elif solutions:
        T = parse.target_pose(arm, None, None, None, from_q, degrees)
        drawn = parse.library("dhkin.plotting", "plot_solutions")(arm, T)
    else:
        q = np.zeros(arm.n) if q_text is None else parse.joint_values(arm, q_text, "--q", degrees)
        drawn = module.plot(arm, q)
    figure = _figure_of(drawn)
    figure.savefig(output)
    parse.optional("matplotlib.pyplot").close(figure)
    click.echo(f"wrote {output}")
    return 0


def _figure_of(drawn: Any) -> Any:
    """The matplotlib figure of what a plot function returned: a figure, axes or artists."""
    if isinstance(drawn, dict) and drawn:
        drawn = next(iter(drawn.values()))
    if isinstance(drawn, (list, tuple)) and drawn:
        drawn = drawn[0]
    if hasattr(drawn, "savefig"):
        return drawn
    if hasattr(drawn, "get_figure"):
        return drawn.get_figure()
    return parse.optional("matplotlib.pyplot").gcf()


@cli.command()
@robot_argument
@click.option("-o", "--output", metavar="FILE.html", help="The page (default: ROBOT.html).")
@click.option("--q", "q_text", metavar="Q1 Q2 ...", help="The initial configuration.")
@click.option("--path", "path_file", metavar="FILE",
              help="A joint path to play (.npy, .npz, .csv or .parquet; one row of n joint "
                   "values per waypoint, NaN where none), such as `dhkin path --out`.")
@deg_option
def view(robot: str, constants: tuple[str, ...], output: str | None, q_text: str | None,
         path_file: str | None, degrees: bool) -> int:
    """Write an interactive 3D page of ROBOT (works offline)."""
    arm = parse.load_robot(robot, constants)
    q = parse.joint_values(arm, q_text, "--q", degrees) if q_text is not None else None
    joint_path = None if path_file is None else _joint_path_file(arm, path_file, degrees)
    target = output or f"{Path(arm.name or Path(robot).stem or 'robot').name}.html"
    written = parse.library("dhkin.viewer", "write_html")(arm, target, q=q, joint_path=joint_path)
    click.echo(f"wrote {written}")
    return 0


def _joint_path_file(arm: Robot, path_file: str, degrees: bool) -> np.ndarray:
    """The (N, n) joint path in ``path_file``, through the batch readers (``--deg``: revolute
    columns in degrees)."""
    from dhkin.batch_io import open_reader

    reader = open_reader(path_file, arm.n)
    try:
        chunks = list(reader.chunks(max(reader.rows, 1)))
    finally:
        reader.close()
    for chunk in chunks:
        if chunk.problems:
            row, problem = next(iter(chunk.problems.items()))
            raise DHKinError(f"{path_file}: --path row {row}: {problem}.")
    if not chunks:
        raise DHKinError(f"{path_file}: --path holds no waypoints.")
    rows = np.concatenate([chunk.values for chunk in chunks])
    if degrees:
        rows = np.where([kind == "R" for kind in arm.kinds], np.radians(rows), rows)
    return rows


@cli.command()
@click.argument("robot", metavar="[ROBOT]", default="articulated")
@click.option("--set", "constants", multiple=True, metavar="NAME=VALUE",
              help=SET_HELP)
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="The TCP port on 127.0.0.1 (0: a free one).")
@click.option("--no-browser", is_flag=True, help="Do not open the page in a browser.")
def serve(robot: str, constants: tuple[str, ...], port: int, no_browser: bool) -> int:
    """Serve the DH playground for ROBOT (default: articulated) on 127.0.0.1 until Ctrl-C."""
    arm = parse.load_robot(robot, constants)
    playground = parse.optional("dhkin.playground")
    try:
        playground.serve(arm, port, open_browser=not no_browser,
                         echo=lambda line: click.echo(line, err=False))
    except OSError as error:
        raise DHKinError(f"cannot listen on 127.0.0.1:{port}: {error.strerror or error}") from None
    return 0
