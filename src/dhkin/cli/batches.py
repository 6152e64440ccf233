"""The commands over many rows: ``batch`` (fk, jacobian, ik of a file) and ``path``."""

from __future__ import annotations

import time
from typing import Any

import click
import numpy as np

from dhkin.cli import args as parse
from dhkin.cli import output as fmt
from dhkin.cli.group import cli, deg_option, examples, json_option, robot_argument
from dhkin.tolerances import POSE_TOL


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
@click.option("--pose-tol", "pose_tol", type=parse.FiniteFloat(0.0, 1.0, max_open=True),
              metavar="TOL", help="ik: accept poses whose rotation is orthonormal to within TOL "
              "(largest entry of abs(RᵀR − I)) and solve for the nearest rotation "
              f"[default: {POSE_TOL:g}, which covers 6 printed decimals].")
@click.option("--progress/--no-progress", default=None,
              help="A progress bar on stderr (default: when stderr is a terminal).")
@click.option("--dask", metavar="[ADDRESS]", is_flag=False, flag_value="local", default=None,
              help="Run the chunks on Dask: alone, a local cluster of two workers; "
                   "with ADDRESS, that scheduler.")
@deg_option
@json_option
def batch(job: str, robot: str, constants: tuple[str, ...], input_path: str,
          output: str | None, chunk: int | None, skip_bad: bool, near: str | None,
          max_solutions: int | None, method: str, no_limits: bool, pose_tol: float | None,
          progress: bool | None, dask: str | None, degrees: bool, as_json: bool) -> int:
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
        if pose_tol is not None:
            options["pose_tol"] = pose_tol
        if near is not None:
            options["nearest"] = parse.joint_values(arm, near, "--nearest", False)
    elif near is not None or max_solutions is not None or pose_tol is not None:
        raise click.UsageError("--nearest, --max-solutions and --pose-tol go with the ik job.")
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


@cli.command(epilog=examples(
    "dhkin path puma560 --line 0.5 0.1 0.3 0 180 0 0.6 0.1 0.3 0 180 0 --deg --steps 10"))
@robot_argument
@click.argument("poses_path", metavar="[POSES]", required=False)
@click.option("--line", "line_ends", nargs=12, type=parse.FINITE, default=None,
              metavar="X Y Z A B C X Y Z A B C",
              help="A straight line from one pose to another instead of POSES: positions [m] "
                   "and KUKA-style angles, R = Rz(A) Ry(B) Rx(C) [rad, or --deg].")
@click.option("--steps", type=click.IntRange(1), default=100, show_default=True,
              help="With --line: pieces of the line (steps + 1 waypoints).")
@click.option("--q", "q_text", metavar="Q1 Q2 ...",
              help="Where the arm starts (default: free, any solution of the first pose).")
@click.option("--max-step", type=parse.FiniteFloat(0.0, min_open=True), default=None,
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
        "max_step": result.max_step,  # null: no step (no two consecutive waypoints solved)
        "max_step_at": result.max_step_at if result.max_step_at >= 0 else None,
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
        largest = (f"largest step {result.max_step:.4g} rad at waypoint {result.max_step_at}"
                   if result.max_step_at >= 0 else
                   "no step measured (no two consecutive waypoints have solutions)")
        click.echo(f"path: {len(result)} waypoints in {fmt.duration(seconds)}, "
                   f"{len(result.breaks)} break(s), {largest}, total motion "
                   f"{result.total_motion:.4g}" + (f" -> {output}" if output else ""))
    return 1 if result.breaks else 0
