"""The command group ``dhkin`` and what its commands share: the ROBOT argument, options."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click

import dhkin


def _error(message: str, where: str = "dhkin") -> None:
    """``message`` as one line on stderr: ``WHERE: error: MESSAGE``."""
    line = " ".join(str(message).split())
    click.echo(f"{where}: error: {line}", err=True)



SET_HELP = ("Change a link constant of a built-in model, named as in its table (for example "
            "'dhkin fk articulated --set a2=0.5 --q 0 0 0 0 0 0'; the real arms take none, and "
            "a wrong name lists the model's constants).")
"""The help of ``--set``: its example runs (tests/test_cli.py runs every example of --help)."""


def examples(*commands: str) -> str:
    """A command's ``--help`` epilog: one example command line per line, each of which runs
    as written (the tests run them)."""
    return "\b\nExamples:\n" + "\n".join(f"  {command}" for command in commands)


def robot_argument(command: Callable[..., Any]) -> Callable[..., Any]:
    """The ROBOT argument and the ``--set NAME=VALUE`` option of every robot command."""
    command = click.option(
        "--set", "constants", multiple=True, metavar="NAME=VALUE", help=SET_HELP,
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
