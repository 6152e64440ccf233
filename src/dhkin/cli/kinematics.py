"""The kinematics commands: ``fk`` (3.5), ``ik`` (4.2), ``jacobian``, ``symbolic`` (3.42)."""

from __future__ import annotations

import difflib
import math
import re
from pathlib import Path

import click
import numpy as np

from dhkin.cli import args as parse
from dhkin.cli import output as fmt
from dhkin.cli.group import _error, cli, deg_option, examples, json_option, robot_argument
from dhkin.errors import DHKinError
from dhkin.ik.result import IKResult
from dhkin.robot import Robot
from dhkin.tolerances import POSE_TOL

_ENTRIES = {f"r{i + 1}{j + 1}": (i, j) for j in range(3) for i in range(3)} | {
    "dx": (0, 3), "dy": (1, 3), "dz": (2, 3),
}
"""Entries of T_n^0 by the seed's names, in its order (3.43)-(3.44): r11, r21, ..., dz."""


@cli.command(epilog=examples("dhkin fk puma560 --q 0 0.3 -0.2 0 0.5 0",
                             "dhkin fk stanford --q 0 30 0.2 0 45 0 --deg",
                             "dhkin fk articulated --set a2=0.5 --q 0 0 0 0 0 0"))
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


@cli.command(epilog=examples(
    "dhkin ik puma560 --from-q 0 0.3 -0.2 0 0.5 0",
    "dhkin ik puma560 --xyz 0.5 0.1 0.3 --rpy 0 180 0 --deg",
    "dhkin ik panda --from-q 0.1 -0.4 0.2 -2 0.3 1.6 0.3 --fixed 7=0.3",
    "dhkin ik iiwa14 --from-q 0.3 0.5 -0.4 1.2 0.2 -0.7 0.1 --arm-angle 0.5"))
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
@click.option("--pose-tol", "pose_tol", type=parse.FiniteFloat(0.0, 1.0, max_open=True),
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
@click.option("--arm-angle", "arm_angle", type=parse.FINITE, metavar="PSI",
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
    reason = parse.in_cli_terms(result.reason)  # names --no-limits, not limits=False
    error = np.asarray(getattr(result, "error", np.zeros(len(result))))
    within = np.asarray(getattr(result, "within_limits", np.ones(len(result), dtype=bool)))
    if as_json:
        click.echo(fmt.json_text({
            "robot": arm.name or robot, "pose": T, "method": result.method,
            "singular": bool(result.singular), "reason": reason, "count": len(result),
            "pose_defect": result.pose_defect, "outside_limits": result.outside_limits,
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
        method = _in_unit(result.method, arm, fixed, degrees)
        dropped = result.limits_note("--no-limits")  # issue 14: what the limits dropped
        out.print(f"{arm.name or robot}: {len(result)} solution(s)"
                  + (f" ({dropped})" if dropped else "") + f" by {method}"
                  + (" (singular pose)" if result.singular else ""))
        if len(result):
            out.print(fmt.ik_table(arm, result.q, result.branches, error, within, degrees))
        if reason and len(result):
            out.print(f"note: {reason}")
        if result.pose_defect:
            out.print(f"note: the rotation of the pose is off orthonormal by |RᵀR − I| = "
                      f"{result.pose_defect:.2g}; solved for the nearest rotation")
    if not len(result):
        _error(f"no solution: {reason or 'the solver found none.'}", "dhkin ik")
        return 1
    return 0


def _in_unit(method: str, arm: Robot, fixed: dict[int, float] | None, degrees: bool) -> str:
    """``method`` with the locked values of ``--fixed`` that it states (``locked q7 =
    0.523599``, in radians) in the unit they were given in: degrees with ``--deg`` for a
    revolute joint (issue 18). JSON keeps radians, as all of its angles."""
    if not fixed or not degrees:
        return method
    for k, value in fixed.items():
        if arm.kinds[k - 1] == "R":
            method = re.sub(rf"\bq{k} = {re.escape(f'{value:.6g}')}(?=[,;]|$)",
                            f"q{k} = {math.degrees(value):.6g}°", method, count=1)
    return method


@cli.command(epilog=examples("dhkin jacobian puma560 --q 0 0.3 -0.2 0 0.5 0"))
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


@cli.command(epilog=examples("dhkin symbolic planar_elbow",
                             "dhkin symbolic stanford --entry dz --symbols"))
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
        click.echo(fmt.json_text({"robot": arm.name or robot, "entries": texts,
                                  "warnings": parse.warnings()}))
    else:
        click.echo(render(T, entry=entry.lower() if entry is not None else None))
    return 0
