"""The command-line tool ``dhkin``: forward and inverse kinematics from a shell.

``dhkin COMMAND ROBOT [options]``, where ROBOT is a built-in model name
(``dhkin models`` lists them; ``--set a2=0.5`` changes a link constant) or a
robot file (``.toml`` or ``.json``, see :mod:`dhkin.files`). Joint values follow
``--q`` as separate numbers, in radians, or in degrees with ``--deg`` (prismatic
joints stay in metres either way). ``--json`` prints machine-readable JSON,
always in radians and metres. Errors print one line on stderr: exit status 2 for
a bad command line, 1 for a kinematics failure (no IK solution, a bad robot file).

=========  ==============================================================
models     the built-in robots (``dhkin.models``)
show       the DH table of a robot; ``--json``/``--toml`` print its robot file
fk         the tool pose at ``--q`` (3.5), ``--frames`` for frames 0..n
ik         every solution for ``--pose``, ``--xyz`` or ``--from-q`` (4.2)
jacobian   the geometric Jacobian at ``--q`` and its manipulability
symbolic   T_n^0 in the seed's c1, s12 notation (``--latex``, ``--entry r13``)
urdf       import a URDF chain as a DH robot (``--out robot.toml``)
plot       a picture of the arm, its workspace or its IK solutions
view       an interactive HTML page
serve      the DH playground: a local page with the table live and every IK solution
bench      timings of forward kinematics
batch      fk, jacobian or ik over the rows of a file, chunk by chunk
compile    build the numba kernels into numba's cache, use by use
path       the joint path along poses of a file or a ``--line`` (ik_path)
=========  ==============================================================

This module only parses arguments and calls the library; the kinematics live in
:class:`dhkin.Robot`, :mod:`dhkin.ik`, :mod:`dhkin.symbolic` and the others.

Examples
--------
>>> main(["--version"])
dhkin, version 0.1.0
0
"""

from __future__ import annotations

import difflib
import inspect
import json
import logging
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np

import dhkin
from dhkin import _cli_args as parse
from dhkin import _cli_format as fmt
from dhkin.errors import DHKinError
from dhkin.ik.result import IKResult
from dhkin.robot import Robot
from dhkin.tolerances import POSE_TOL

__all__ = ["main"]

_ENTRIES = {f"r{i + 1}{j + 1}": (i, j) for j in range(3) for i in range(3)} | {
    "dx": (0, 3), "dy": (1, 3), "dz": (2, 3),
}
"""Entries of T_n^0 by the seed's names, in its order (3.43)-(3.44): r11, r21, ..., dz."""


# ---------------------------------------------------------------------- entry point


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dhkin`` command line with ``argv`` (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        0 on success, 1 when the kinematics fail (``DHKinError``), 2 for a bad
        command line. Errors are printed as one line on stderr, never a traceback.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        args = ["--help"]
    _say_compiling()
    try:
        result = cli.main(args=parse.gather_numbers(args), prog_name="dhkin", standalone_mode=False)
    except click.UsageError as error:
        where = error.ctx.command_path if error.ctx is not None else "dhkin"
        _error(f"{error.format_message()} (see '{where} --help')", where)
        return 2
    except click.ClickException as error:
        _error(error.format_message())
        return error.exit_code
    except click.Abort:
        _error("aborted")
        return 1
    except DHKinError as error:
        _error(str(error))
        return 1
    except _StdoutClosed:  # stdout closed early (`dhkin ... | head`)
        fmt.silence_stdout()
        _error("standard output was closed before all of the output was written (broken pipe).")
        return 1
    except OSError as error:
        what = error.strerror or str(error)
        _error(f"{what}: {error.filename}" if error.filename else what)
        return 1
    except Exception as error:  # a bug: one line, unless DHKIN_DEBUG asks for the traceback
        if os.environ.get("DHKIN_DEBUG"):
            raise
        _error(f"internal error: {type(error).__name__}: {error} "
               "(set DHKIN_DEBUG=1 to see the traceback, and please report it)")
        return 1
    return result if isinstance(result, int) else 0


class _Notes(logging.Handler):
    """dhkin's notes (compiling kernels: seconds, once per machine) as lines on stderr."""

    def emit(self, record: logging.LogRecord) -> None:
        context = click.get_current_context(silent=True)
        if context is not None and context.params.get("as_json"):
            parse.warn(record.getMessage())  # with --json: in its "warnings", stderr stays empty
            return
        click.echo(f"dhkin: note: {record.getMessage()}", err=True)


def _say_compiling() -> None:
    """Print the library's WARNING notes on stderr as ``dhkin: note: ...`` (once)."""
    logger = logging.getLogger("dhkin")
    if not any(isinstance(handler, _Notes) for handler in logger.handlers):
        logger.addHandler(_Notes(logging.WARNING))


def _error(message: str, where: str = "dhkin") -> None:
    line = " ".join(str(message).split())
    click.echo(f"{where}: error: {line}", err=True)


# ---------------------------------------------------------------------- the commands


def robot_argument(command: Callable[..., Any]) -> Callable[..., Any]:
    """The ROBOT argument and the ``--set NAME=VALUE`` option of every robot command."""
    command = click.option(
        "--set", "constants", multiple=True, metavar="NAME=VALUE",
        help="Change a link constant of a built-in model (for example --set a2=0.5).",
    )(command)
    return click.argument("robot", metavar="ROBOT")(command)


deg_option = click.option("--deg", "degrees", is_flag=True,
                          help="Angles in degrees (prismatic joints stay in metres).")
json_option = click.option("--json", "as_json", is_flag=True,
                           help="Machine-readable JSON (radians and metres).")


class _StdoutClosed(Exception):
    """Standard output was closed while a command wrote to it."""


class _Group(click.Group):
    """The command group; a broken pipe leaves it as _StdoutClosed, since click would
    turn it into a silent exit with status 1 (issue 19)."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except BrokenPipeError:
            raise _StdoutClosed() from None


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(dhkin.__version__, prog_name="dhkin")
def cli() -> None:
    """Kinematics of serial manipulators in the Denavit-Hartenberg convention.

    ROBOT is a built-in model (see 'dhkin models') or a robot file (.toml/.json).
    Joint values follow --q as numbers: radians, or degrees with --deg.
    """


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


@cli.command()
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


@cli.command()
@robot_argument
@click.option("--q", "q_text", metavar="Q1 Q2 ...", help="Joint values, one per joint.")
@deg_option
@click.option("--frames", is_flag=True, help="Print every frame 0..n as well.")
@json_option
def fk(robot: str, constants: tuple[str, ...], q_text: str | None, degrees: bool,
       frames: bool, as_json: bool) -> int:
    """Forward kinematics: the pose of the tool of ROBOT at --q (3.5)."""
    arm = parse.load_robot(robot, constants)
    q = parse.joint_values(arm, q_text, "--q", degrees)
    T = arm.fk(q)
    angles, singular = parse.zyz_angles(T)
    every = arm.fk_all(q) if frames else None
    if as_json:
        click.echo(fmt.json_text({
            "robot": arm.name or robot, "q": q, "pose": T, "xyz": T[:3, 3], "zyz": angles,
            "zyz_singular": bool(singular), "frames": every, "warnings": parse.warnings(),
        }))
        return 0
    out = fmt.console()
    unit = fmt.angle_unit(degrees)
    out.print(f"{arm.name or robot} at q = [{', '.join(fmt.joint_text(arm, q, degrees))}]"
              f" ({unit}, m)")
    if every is not None:
        poses = np.concatenate([every, T[None]], axis=0)
        labels = [str(i) for i in range(arm.n + 1)] + ["tool"]
        out.print(fmt.frame_table(labels, poses, parse.zyz_angles(poses)[0], degrees))
    out.print("pose of the tool in the world:")
    out.print(fmt.matrix_table(T))
    shown = np.degrees(angles) if degrees else angles
    out.print(f"xyz [m]     {'  '.join(fmt.fixed(x) for x in T[:3, 3])}")
    out.print(f"zyz [{unit}]   {'  '.join(fmt.fixed(x) for x in shown)}"
              + ("   (singular: only φ ± ψ is fixed)" if singular else ""))
    click.echo(f"for dhkin ik (exact): --pose {fmt.pose_words(T)}")  # one line, unwrapped
    return 0


@cli.command()
@robot_argument
@click.option("--pose", metavar="T11 ... T44", help="The pose as 16 numbers, row by row.")
@click.option("--xyz", metavar="X Y Z", help="The position of the tool [m]; its orientation "
              "by one of the next four options (angles in rad, or deg with --deg).")
@click.option("--zyz", metavar="PHI THETA PSI", help=parse.ORIENTATION_OPTIONS["--zyz"])
@click.option("--rpy", metavar="R P Y", help=parse.ORIENTATION_OPTIONS["--rpy"])
@click.option("--quat", metavar="W X Y Z", help=parse.ORIENTATION_OPTIONS["--quat"])
@click.option("--axis-angle", "axis_angle", metavar="X Y Z ANGLE",
              help=parse.ORIENTATION_OPTIONS["--axis-angle"])
@click.option("--from-q", "from_q", metavar="Q1 ...", help="The pose that fk gives at these q.")
@click.option("--pose-tol", "pose_tol", type=click.FloatRange(0.0, 1.0, max_open=True),
              metavar="TOL", help="Accept a --pose whose rotation is orthonormal to within TOL "
              "(largest entry of abs(RᵀR − I)) and solve for the nearest rotation, or a "
              "--quat whose norm is within TOL of 1 "
              f"[default: {POSE_TOL:g}, which covers 6 printed decimals].")
@click.option("--method", type=click.Choice(["auto", "analytic", "numeric"]), default="auto",
              show_default=True, help="Closed form, numerical, or closed form where it exists.")
@click.option("--near", metavar="Q1 ...", help="Order solutions by distance to these q.")
@click.option("--no-limits", is_flag=True, help="Keep solutions outside the joint limits.")
@click.option("--fixed", "fixed_specs", metavar="K=V", multiple=True,
              help="Hold joint K at V (rad, or deg with --deg; m for a slide) and give every "
              "solution of the others; repeatable (a 7-joint arm: one joint).")
@click.option("--arm-angle", "arm_angle", type=float, metavar="PSI",
              help="For a 7-joint S-R-S arm (iiwa14): every solution at this arm angle "
              "(rad, or deg with --deg), the elbow's place on its circle about the "
              "shoulder-wrist line.")
@deg_option
@json_option
@click.option("--csv", "as_csv", is_flag=True, help="The solutions as CSV: q1..qn (radians "
              "and metres), branch, error, within_limits; one row per solution.")
@click.option("-o", "--output", metavar="FILE.csv", help="With --csv: write it here, not to "
              "stdout.")
def ik(robot: str, constants: tuple[str, ...], pose: str | None, xyz: str | None,
       zyz: str | None, rpy: str | None, quat: str | None, axis_angle: str | None,
       from_q: str | None, pose_tol: float | None, method: str, near: str | None,
       no_limits: bool, fixed_specs: tuple[str, ...], arm_angle: float | None,
       degrees: bool, as_json: bool, as_csv: bool, output: str | None) -> int:
    """Inverse kinematics: every joint solution of ROBOT for a pose (4.2)."""
    if as_json and as_csv:
        raise click.UsageError("give at most one of --json and --csv.")
    if output is not None and not as_csv:
        raise click.UsageError("--output goes with --csv.")
    arm = parse.load_robot(robot, constants)
    T = parse.target_pose(arm, pose, xyz, zyz, from_q, degrees, rpy=rpy, quat=quat,
                          axis_angle=axis_angle, pose_tol=pose_tol)
    q_near = parse.joint_values(arm, near, "--near", degrees) if near is not None else None
    fixed = parse.fixed_joints(arm, fixed_specs, degrees)
    parse.optional("dhkin.ik")
    if arm_angle is not None and degrees:
        arm_angle = float(np.radians(arm_angle))
    result = arm.ik(T, q_near=q_near, limits=not no_limits, method=method, pose_tol=pose_tol,
                    fixed=fixed, **({} if arm_angle is None else {"arm_angle": arm_angle}))
    if not isinstance(result, IKResult):  # one pose gives one IKResult
        raise DHKinError(f"expected one IKResult for one pose, got {type(result).__name__}.")
    error = np.asarray(getattr(result, "error", np.zeros(len(result))))
    within = np.asarray(getattr(result, "within_limits", np.ones(len(result), dtype=bool)))
    if as_json:
        click.echo(fmt.json_text({
            "robot": arm.name or robot, "pose": T, "method": result.method,
            "singular": bool(result.singular), "reason": result.reason, "count": len(result),
            "pose_defect": result.pose_defect,
            **({"fixed": {str(k): v for k, v in fixed.items()}} if fixed else {}),
            **({} if arm_angle is None else {"arm_angle": arm_angle}),
            "solutions": [
                {"q": q, "branch": list(branch), "error": e, "within_limits": ok}
                for q, branch, e, ok in zip(result.q, result.branches, error, within)
            ],
            "warnings": parse.warnings(),
        }))
    elif as_csv:
        text = fmt.ik_csv(arm, result.q, result.branches, error, within)
        if output is None:
            click.echo(text, nl=False)
        else:
            Path(output).write_text(text, encoding="utf-8")
            click.echo(f"wrote {len(result)} solution(s) to {output}", err=True)
    else:
        out = fmt.console()
        out.print(f"{arm.name or robot}: {len(result)} solution(s) by {result.method}"
                  + (" (singular pose)" if result.singular else ""))
        if len(result):
            out.print(fmt.ik_table(arm, result.q, result.branches, error, within, degrees))
        if result.reason and len(result):
            out.print(f"note: {result.reason}")
        if result.pose_defect:
            out.print(f"note: the rotation of the pose is off orthonormal by |RᵀR − I| = "
                      f"{result.pose_defect:.2g}; solved for the nearest rotation")
    if not len(result):
        _error(f"no solution: {result.reason or 'the solver found none.'}", "dhkin ik")
        return 1
    return 0


@cli.command()
@robot_argument
@click.option("--q", "q_text", metavar="Q1 Q2 ...", help="Joint values, one per joint.")
@deg_option
@json_option
def jacobian(robot: str, constants: tuple[str, ...], q_text: str | None, degrees: bool,
             as_json: bool) -> int:
    """The geometric Jacobian (6 x n, rows v; ω in the world) of ROBOT at --q."""
    arm = parse.load_robot(robot, constants)
    q = parse.joint_values(arm, q_text, "--q", degrees)
    J = arm.jacobian(q)
    measure = float(arm.manipulability(q))
    report = arm.singularity(q)
    if as_json:
        click.echo(fmt.json_text({
            "robot": arm.name or robot, "q": q, "jacobian": J, "manipulability": measure,
            "rank": int(report.rank), "singular": bool(report.singular),
            "coupled_joints": [int(i) + 1 for i in np.flatnonzero(report.coupled_joints)],
            "warnings": parse.warnings(),
        }))
        return 0
    out = fmt.console()
    columns = [f"q{i}" for i in range(1, arm.n + 1)]
    rows = ["vx", "vy", "vz", "ωx", "ωy", "ωz"]
    out.print(f"J(q) of {arm.name or robot}, rows [v; ω] in the world, "
              "per rad (revolute) or per m (prismatic):")
    out.print(fmt.matrix_table(J, rows, columns))
    out.print(f"manipulability w = sqrt(det(J Jᵀ)) = {fmt.number(measure)}")
    out.print(report.describe())
    return 0


@cli.command()
@robot_argument
@click.option("--latex", is_flag=True, help="LaTeX instead of c1, s1, c12 text.")
@click.option("--entry", metavar="NAME", help="Only one entry: r11 ... r33, dx, dy or dz.")
@click.option("--symbols", is_flag=True, help="Link lengths and twists as symbols a2, d6, ...")
@json_option
def symbolic(robot: str, constants: tuple[str, ...], latex: bool, entry: str | None,
             symbols: bool, as_json: bool) -> int:
    """The forward kinematics T_n^0 of ROBOT in symbols, entry by entry (3.42)."""
    arm = parse.load_robot(robot, constants)
    if entry is not None and entry.lower() not in _ENTRIES:
        close = difflib.get_close_matches(entry.lower(), list(_ENTRIES), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise click.BadParameter(f"must be r11 ... r33, dx, dy or dz, got {entry!r}{hint}",
                                 param_hint="--entry")
    module = parse.optional("dhkin.symbolic")
    T = module.fk(arm, constants="symbols" if symbols else "numeric")
    render = module.to_latex if latex else module.to_text
    if as_json:
        names = [entry.lower()] if entry is not None else list(_ENTRIES)
        texts = {name: str(render(T, entry=name)).split(" = ", 1)[-1] for name in names}
        click.echo(fmt.json_text({"robot": arm.name or robot, "entries": texts}))
    else:
        click.echo(render(T, entry=entry.lower() if entry is not None else None))
    return 0


@cli.command()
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
              help="Change a link constant of a built-in model (for example --set a2=0.5).")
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


@cli.command()
@click.argument("job", type=click.Choice(["fk", "jacobian", "ik"]))
@robot_argument
@click.argument("input_path", metavar="INPUT")
@click.option("-o", "--output", metavar="FILE",
              help="The results (.npy, .npz, .csv, .parquet); default beside INPUT.")
@click.option("--chunk", type=click.IntRange(1), help="Rows per chunk (bounds the memory).")
@click.option("--skip-bad", is_flag=True, help="Write NaN for bad rows instead of stopping.")
@click.option("--nearest", "near", metavar="Q1 ...",
              help="ik: keep only the solution nearest to these q.")
@click.option("--max-solutions", type=click.IntRange(1), help="ik: solutions kept per pose.")
@click.option("--method", type=click.Choice(["auto", "analytic", "numeric"]), default="auto",
              show_default=True, help="ik: which solver.")
@click.option("--no-limits", is_flag=True, help="ik: keep solutions outside the joint limits.")
@click.option("--progress/--no-progress", default=None,
              help="A progress bar on stderr (default: when stderr is a terminal).")
@click.option("--dask", metavar="[ADDRESS]", is_flag=False, flag_value="local", default=None,
              help="Run the chunks on Dask: alone, a local cluster of two workers; "
                   "with ADDRESS, that scheduler.")
@deg_option
@json_option
def batch(job: str, robot: str, constants: tuple[str, ...], input_path: str,
          output: str | None, chunk: int | None, skip_bad: bool, near: str | None,
          max_solutions: int | None, method: str, no_limits: bool, progress: bool | None,
          dask: str | None, degrees: bool, as_json: bool) -> int:
    """Run JOB (fk, jacobian, ik) of ROBOT on every row of INPUT, chunk by chunk.

    Rows of INPUT are n joint values (fk, jacobian; radians, or degrees with --deg)
    or 16 numbers, a pose row by row (ik). CSV: comma-separated, '#' comments, an
    optional header of names (see the batch how-to).
    """
    arm = parse.load_robot(robot, constants)
    module = parse.optional("dhkin.batch")
    target = output or str(module.default_output(input_path, job))
    options: dict[str, Any] = {"skip_bad": skip_bad, "progress": progress, "dask": dask}
    if chunk is not None:
        options["chunk"] = chunk
    if job == "ik":
        if degrees:
            raise click.UsageError("--deg goes with the fk and jacobian jobs (joint values "
                                   "in degrees); ik rows are poses, and --nearest and the "
                                   "solutions are in radians.")
        options |= {"method": method, "limits": not no_limits, "max_solutions": max_solutions}
        if near is not None:
            options["nearest"] = parse.joint_values(arm, near, "--nearest", False)
    elif near is not None or max_solutions is not None:
        raise click.UsageError("--nearest and --max-solutions go with the ik job.")
    else:
        options["degrees"] = degrees
    summary = module.run(job, arm, input_path, target, **options)
    record = {"job": job, "robot": arm.name or robot, "input": input_path, "output": target,
              "rows": summary.rows, "bad_rows": summary.bad_rows, "seconds": summary.seconds,
              "rows_per_second": summary.rows_per_second, "solutions": summary.solutions}
    if as_json:
        click.echo(fmt.json_text(record))
        return 0
    click.echo(f"{job}: {summary.rows:,} rows of {input_path} -> {target} in "
               f"{fmt.duration(summary.seconds)} ({summary.rows_per_second:,.0f} rows/s)"
               + (f", {summary.solutions:,} solutions" if job == "ik" else ""))
    if summary.bad_rows:
        click.echo(f"{len(summary.bad_rows)} bad row(s) written as NaN: "
                   + module.describe_bad_rows(summary.bad_rows))
    return 0


@cli.command()
@robot_argument
@click.argument("poses_path", metavar="[POSES]", required=False)
@click.option("--line", "line_ends", nargs=12, type=float, default=None,
              metavar="X Y Z A B C X Y Z A B C",
              help="A straight line from one pose to another instead of POSES: positions [m] "
                   "and KUKA-style angles, R = Rz(A) Ry(B) Rx(C) [rad, or --deg].")
@click.option("--steps", type=click.IntRange(1), default=100, show_default=True,
              help="With --line: pieces of the line (steps + 1 waypoints).")
@click.option("--q", "q_text", metavar="Q1 Q2 ...",
              help="Where the arm starts (default: free, any solution of the first pose).")
@click.option("--max-step", type=click.FloatRange(0.0, min_open=True), default=None,
              help="The largest joint step that is not a break [rad] (default 0.5).")
@click.option("--branch", "branch", multiple=True, metavar="LABEL",
              help="A branch label every waypoint must have (elbow-up, no-flip, ...); "
                   "repeat for several.")
@click.option("--method", type=click.Choice(["auto", "analytic", "numeric"]), default="auto",
              show_default=True, help="Which IK solver.")
@click.option("--no-limits", is_flag=True, help="Ignore the joint limits.")
@click.option("-o", "--out", "output", metavar="FILE",
              help="Write the joint path here (.csv, .npy, .npz, .parquet): one row per "
                   "waypoint, q1..qn in radians (NaN where there is no solution).")
@click.option("--progress/--no-progress", default=None,
              help="A progress bar on stderr (default: when stderr is a terminal).")
@deg_option
@json_option
def path(robot: str, constants: tuple[str, ...], poses_path: str | None,
         line_ends: tuple[float, ...] | None, steps: int, q_text: str | None,
         max_step: float | None, branch: tuple[str, ...], method: str, no_limits: bool,
         output: str | None, progress: bool | None, degrees: bool, as_json: bool) -> int:
    """The joint path of ROBOT through POSES (a file as for 'dhkin batch ik') or --line.

    Every IK solution of every waypoint is considered and the path of least joint
    motion chosen; breaks (a step beyond --max-step, no solution) go to stderr, one
    per line, and make the exit status 1. Joint values are written in radians.
    """
    arm = parse.load_robot(robot, constants)
    module = parse.optional("dhkin.path")
    if (poses_path is None) == (line_ends is None):
        raise click.UsageError("give either POSES (a file) or --line X Y Z A B C X Y Z A B C.")
    if poses_path is not None:
        poses = module.read(poses_path)
    else:
        assert line_ends is not None
        ends = np.array(line_ends, dtype=float).reshape(2, 6)
        angles = np.radians(ends[:, 3:]) if degrees else ends[:, 3:]
        from dhkin.transforms import rotation_from_rpy

        T = np.broadcast_to(np.eye(4), (2, 4, 4)).copy()
        T[:, :3, :3] = rotation_from_rpy(angles[:, 2], angles[:, 1], angles[:, 0])
        T[:, :3, 3] = ends[:, :3]
        poses = module.line(T[0], T[1], steps + 1)
    q_start = None if q_text is None else parse.joint_values(arm, q_text, "--q", degrees)
    from dhkin.batch import _progress_bar

    started = time.perf_counter()
    with _progress_bar(progress, len(poses), "path") as advance:
        result = arm.ik_path(poses, q_start=q_start, max_step=max_step,
                             branch=branch or None, method=method, limits=not no_limits,
                             progress=advance)
    seconds = time.perf_counter() - started
    if output is not None:
        from dhkin.batch_io import Column, open_writer

        writer = open_writer(output, (Column("q", (arm.n,)), Column("step", ())), len(poses))
        try:
            writer.write(0, {"q": result.q, "step": result.step})
            writer.commit()
        except BaseException:
            writer.abort()
            raise
    for k, reason in result.breaks:
        click.echo(f"dhkin path: break at waypoint {k}: {reason}", err=True)
    record: dict[str, Any] = {
        "robot": arm.name or robot, "waypoints": len(result), "seconds": seconds,
        "breaks": [{"waypoint": k, "reason": reason} for k, reason in result.breaks],
        "crossings": [{"waypoint": k, "what": text} for k, text in result.crossings],
        "max_step": result.max_step, "max_step_at": result.max_step_at,
        "total_motion": result.total_motion, "method": result.method, "output": output,
    }
    if as_json:
        if output is None:
            record["q"] = result.q.tolist()
            record["branches"] = [list(labels) for labels in result.branches]
        click.echo(fmt.json_text(record))
    else:
        if output is None:
            with np.printoptions(precision=6, suppress=True, linewidth=200):
                for k, (q, labels) in enumerate(zip(result.q, result.branches)):
                    click.echo(f"{k:6d}  {np.array2string(q)}  {'/'.join(labels)}")
        click.echo(f"path: {len(result)} waypoints in {fmt.duration(seconds)}, "
                   f"{len(result.breaks)} break(s), largest step {result.max_step:.4g} rad "
                   f"at waypoint {result.max_step_at}, total motion {result.total_motion:.4g}"
                   + (f" -> {output}" if output else ""))
    return 1 if result.breaks else 0


@cli.command()
@robot_argument
@click.option("--n", "count", type=click.IntRange(1, 10_000_000), default=100_000,
              show_default=True, help="Configurations in the batch.")
@json_option
def bench(robot: str, constants: tuple[str, ...], count: int, as_json: bool) -> int:
    """Time forward kinematics of ROBOT: one configuration, and a batch of --n."""
    arm = parse.load_robot(robot, constants)
    rng = np.random.default_rng(0)
    low = np.where(np.isfinite(arm.qlim[0]), arm.qlim[0], -math.pi)
    high = np.where(np.isfinite(arm.qlim[1]), arm.qlim[1], math.pi)
    batch = rng.uniform(low, high, (count, arm.n))
    one = batch[0].copy()
    cases = [
        ("fk, one configuration", 1, lambda: arm.fk(one)),
        (f"fk, batch of {count}", count, lambda: arm.fk(batch)),
        (f"jacobian, batch of {count}", count, lambda: arm.jacobian(batch)),
    ]
    from dhkin import _kernels  # which FK path runs: a diagnostic, not an API

    kernel = "numba" if getattr(_kernels, "numba_kernels", lambda: None)() else "numpy"
    rows: list[dict[str, Any]] = []
    for label, poses, call in cases:
        seconds = _best_time(call)
        rows.append({"case": label, "poses": poses, "seconds": seconds,
                     "per_pose_s": seconds / poses})
    if as_json:
        click.echo(fmt.json_text({"robot": arm.name or robot, "kernel": kernel,
                                  "results": rows, "warnings": parse.warnings()}))
        return 0
    out = fmt.console()
    out.print(f"{arm.name or robot}: forward kinematics ({kernel} kernel), best of 5 runs")
    out.print(fmt.bench_table(rows))
    return 0


@cli.command(name="compile")
@click.argument("uses", nargs=-1, metavar="[USE]...")
@click.option("--progress/--no-progress", default=None,
              help="A progress bar on stderr (default: when stderr is a terminal).")
@json_option
def compile_kernels(uses: tuple[str, ...], progress: bool | None, as_json: bool) -> int:
    """Compile the numba kernels into numba's cache, for Docker images and CI.

    USE is fk, closed-form, numeric or general-6r (default: all four), each compiled on
    its own; a use already in the cache only loads. Later processes then load them in
    a fraction of a second instead of compiling.
    """
    from dhkin import compilation

    names = list(uses) or list(compilation.USES)
    for name in names:
        if name not in compilation.USES:
            close = difflib.get_close_matches(name, compilation.USES, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise click.BadParameter(f"must be one of {', '.join(compilation.USES)}, "
                                     f"got {name!r}{hint}", param_hint="USE")
    show = sys.stderr.isatty() if progress is None else progress
    with fmt.steps(len(names), enabled=show) as step:
        try:
            seconds = compilation.compile(names, on_start=lambda use, label: step(
                f"compiling {label} ({use})"))
        except ImportError as error:
            raise parse.Unavailable(str(error)) from None
    if as_json:
        click.echo(fmt.json_text({"compiled": seconds}))
        return 0
    for name, took in seconds.items():
        click.echo(f"{name:12} {fmt.duration(took)}")
    return 0


def _best_time(call: Callable[[], Any], repeats: int = 5) -> float:
    call()  # warm-up (compiles the numba kernel on first use)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        calls = 0
        while True:
            call()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed > 0.02:
                break
        best = min(best, elapsed / calls)
    return best


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
