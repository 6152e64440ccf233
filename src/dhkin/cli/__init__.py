"""The command-line tool ``dhkin``: forward and inverse kinematics from a shell.

``dhkin COMMAND ROBOT [options]``, where ROBOT is a built-in model name
(``dhkin models`` lists them; ``--set a2=0.5`` changes a link constant of the models
that have one, such as ``articulated``) or a
robot file (``.toml`` or ``.json``, see :mod:`dhkin.files`). Joint values follow
``--q`` as separate numbers, in radians, or in degrees with ``--deg`` (prismatic
joints stay in metres either way). ``--json`` prints machine-readable JSON,
always in radians and metres. Errors print one line on stderr that names the option:
exit status 2 for a bad command line (text that is not what the option takes: a word,
NaN or inf for a number, the wrong count, a non-unit quaternion), 1 for a kinematics
failure (well-formed numbers refused or unanswered: a --pose that is not a rigid
transform, a bad robot file, no IK solution); see docs/cli.md.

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

This package only parses arguments and calls the library; the kinematics live in
:class:`dhkin.Robot`, :mod:`dhkin.ik`, :mod:`dhkin.symbolic` and the others. Its
parts: ``group`` (the command group and the options its commands share), ``args``
(reading numbers, robots and poses), ``output`` (tables, JSON, CSV), and one module
per group of commands: ``robots`` (models, show, urdf), ``kinematics`` (fk, ik,
jacobian, symbolic), ``pictures`` (plot, view, serve), ``batches`` (batch, path)
and ``speed`` (bench, compile).

Examples
--------
>>> main(["--version"])
dhkin, version 0.1.0
0
"""

from __future__ import annotations

import logging
import os
import sys
import warnings
from collections.abc import Sequence

import click

from dhkin.cli import args as parse

# The commands register themselves with the group when their modules are imported.
from dhkin.cli import batches, kinematics, pictures, robots, speed  # noqa: F401
from dhkin.cli import output as fmt
from dhkin.cli.group import _error, _StdoutClosed, cli
from dhkin.errors import DHKinError, DHKinWarning

__all__ = ["main"]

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
    with warnings.catch_warnings():
        # the library's warnings (a unit slip in a robot file, ...) as one line each
        warnings.simplefilter("always", DHKinWarning)
        warnings.showwarning = _show_warning
        return _run(args)


def _show_warning(message: Warning | str, category: type[Warning], filename: str,
                  lineno: int, file: object = None, line: str | None = None) -> None:
    """A Python warning as the command's one-line warning (:func:`dhkin.cli.args.warn`)."""
    parse.warn(str(message))


def _run(args: list[str]) -> int:
    """:func:`main` for the arguments ``args``, its library warnings already redirected."""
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
        _error(parse.in_cli_terms(str(error)))  # the options, not the Python keywords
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

