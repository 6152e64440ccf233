"""The commands about speed: ``bench`` (timings of fk) and ``compile`` (numba's cache)."""

from __future__ import annotations

import difflib
import math
import sys
import time
from collections.abc import Callable
from typing import Any

import click
import numpy as np

from dhkin.cli import args as parse
from dhkin.cli import output as fmt
from dhkin.cli.group import cli, json_option, robot_argument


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
