"""Forward kinematics, Jacobians and inverse kinematics over files of any size, in chunks.

:func:`run` reads joint values (``fk``, ``jacobian``) or poses (``ik``) from a file one
chunk at a time (:mod:`dhkin.batch_io`), evaluates each chunk with the same batched calls
as in memory (``robot.fk``, ``robot.jacobian``, ``robot.ik``), and writes the results to
the output file, so that memory stays bounded by the chunk size. Chunked results equal
one-shot results bit for bit, because every row is computed independently.

Bad rows (a non-finite value, a wrong number of values, a pose that is not a rigid
transform) are reported with their row numbers: with ``skip_bad=False`` the run stops at
the first chunk that has one and leaves no output; with ``skip_bad=True`` their results
are NaN (and ``count`` 0 for IK), so the output stays row-aligned with the input and
nothing is silently dropped.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin._validate import as_flag
from dhkin.batch_io import Chunk, Column, open_reader, open_writer
from dhkin.errors import DHKinError
from dhkin.ik.result import BranchTable, IKBatchResult
from dhkin.robot import Robot
from dhkin.tolerances import POSE_TOL
from dhkin.transforms import DEFAULT_TOL, pose_defects

__all__ = ["DEFAULT_CHUNK", "BadRowsError", "BatchSummary", "Job", "run"]

DEFAULT_CHUNK = 100_000
"""Rows per chunk: about 13 MB of poses, a good trade between overhead and memory."""

FloatArray = npt.NDArray[np.float64]


class Job(StrEnum):
    """What :func:`run` computes for each row."""

    FK = "fk"
    JACOBIAN = "jacobian"
    IK = "ik"


class BadRowsError(DHKinError):
    """An input has bad rows and ``skip_bad`` was not set.

    Attributes
    ----------
    rows : dict of int to str
        Row index (0-based) to what is wrong with it.
    """

    def __init__(self, message: str, rows: dict[int, str]) -> None:
        super().__init__(message)
        self.rows = rows


@dataclass
class BatchSummary:
    """What a run did: rows read and written, bad rows, time taken."""

    rows: int = 0
    bad_rows: dict[int, str] = field(default_factory=dict)
    seconds: float = 0.0
    solutions: int = 0

    @property
    def rows_per_second(self) -> float:
        """Throughput of the run."""
        return self.rows / self.seconds if self.seconds > 0 else float("nan")


def describe_bad_rows(rows: dict[int, str], limit: int = 10) -> str:
    """``row 3: joint 2 is nan; row 17: ...`` for the first ``limit`` bad rows."""
    shown = [f"row {row}: {problem}" for row, problem in sorted(rows.items())[:limit]]
    more = len(rows) - limit
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "")


def _row_problems(job: Job, values: FloatArray, tol: float,
                  rotation_tol: float) -> dict[int, str]:
    """Rows of a parsed chunk that cannot be evaluated, with the reason: a pose's bottom row
    off by more than ``tol``, its rotation off orthonormal by more than ``rotation_tol``
    (below it robot.ik projects it, as for one pose)."""
    problems: dict[int, str] = {}
    finite: npt.NDArray[np.bool_] = np.isfinite(values)
    for row in np.flatnonzero(~np.all(finite, axis=1)):
        column = int(np.flatnonzero(~finite[row])[0])
        what = f"joint {column + 1}" if job is not Job.IK else f"entry {column + 1} of the pose"
        problems[int(row)] = f"{what} is {values[row, column]}"
    if job is Job.IK:
        defects = pose_defects(values.reshape(-1, 4, 4))
        for row in np.flatnonzero(defects.bottom_error > tol):
            problems[int(row)] = "bottom row of the pose is not [0, 0, 0, 1]"
        for row in np.flatnonzero(defects.gram_error > rotation_tol):
            gram = defects.gram_error[row]
            problems[int(row)] = (f"rotation part is not orthonormal (|RᵀR − I| = {gram:.2g} > "
                                  f"{rotation_tol:.2g}; a larger pose_tol accepts it, "
                                  "--pose-tol in the CLI)")
        for row in np.flatnonzero((defects.gram_error <= rotation_tol) & (defects.determinant < 0)):
            problems[int(row)] = "rotation part has determinant −1"
    return problems


def _columns(
    job: Job, robot: Robot, nearest: bool, max_solutions: int, coded: bool
) -> tuple[Column, ...]:
    n = robot.n
    if job is Job.FK:
        return (Column("T", (4, 4)),)
    if job is Job.JACOBIAN:
        return (Column("J", (6, n)),)
    if nearest:
        return (Column("q", (n,)), Column("found", (), "bool"))
    return (
        Column("q", (max_solutions, n)),
        Column("valid", (max_solutions,), "bool"),
        Column("count", (), "int64"),
        Column("branch", (max_solutions,), "int16" if coded else "str"),
    )


class _Vocabulary:
    """Branch labels as small integer codes, for array outputs (``branch_names[code]``)."""

    def __init__(self) -> None:
        self.codes: dict[str, int] = {}
        self.names: list[str] = []

    def encode(self, index: npt.NDArray[np.int64], names: list[str]) -> npt.NDArray[np.int16]:
        """Global codes of a chunk's ``names[index]`` (-1 stays -1: no solution)."""
        for name in names:
            if name not in self.codes:
                self.codes[name] = len(self.names)
                self.names.append(name)
        lookup = np.array([self.codes[name] for name in names] + [-1], dtype=np.int16)
        return lookup[index]


def _evaluate(
    job: Job, robot: Robot, values: FloatArray, good: npt.NDArray[np.bool_],
    nearest: FloatArray | None, max_solutions: int, ik_options: dict[str, Any],
) -> dict[str, npt.NDArray[Any]]:
    """Results of one chunk; rows that are not ``good`` get NaN / invalid."""
    count = len(values)
    n = robot.n
    safe = np.where(good[:, None], values, 0.0)
    if job is Job.FK:
        T = robot.fk(safe)
        T[~good] = np.nan
        return {"T": T}
    if job is Job.JACOBIAN:
        J = robot.jacobian(safe)
        J[~good] = np.nan
        return {"J": J}
    poses = np.where(good[:, None, None], values.reshape(count, 4, 4), np.eye(4))
    result = solve_batch(robot, poses, **ik_options)
    if nearest is not None:
        chosen = result.nearest(nearest)
        found = (result.count > 0) & good
        chosen[~found] = np.nan
        return {"q": chosen, "found": found}
    m = result.q.shape[1]
    if m > max_solutions:
        raise DHKinError(
            f"a pose has {m} solutions, more than the {max_solutions} the output holds; "
            "raise max_solutions."
        )
    q = np.full((count, max_solutions, n), np.nan)
    valid = np.zeros((count, max_solutions), dtype=bool)
    q[:, :m] = result.q
    valid[:, :m] = result.valid & good[:, None]
    q[~valid] = np.nan
    index, names = branch_index(result)
    branch = np.full((count, max_solutions), -1, dtype=np.int64)
    branch[:, :m] = np.where(valid[:, :m], index, -1)
    return {"q": q, "valid": valid, "count": valid.sum(axis=1), "branch": branch,
            "branch_names": np.array(names, dtype=object)}


def solve_batch(robot: Robot, poses: FloatArray, **options: Any) -> IKBatchResult:
    """``robot.ik`` of a stack of poses (N, 4, 4), which is always a batch result."""
    result = robot.ik(poses, **options)
    if not isinstance(result, IKBatchResult):  # pragma: no cover - the solvers' contract
        raise DHKinError(f"robot.ik of {len(poses)} poses did not return a batch result.")
    return result


def branch_index(result: IKBatchResult) -> tuple[npt.NDArray[np.int64], list[str]]:
    """Branch labels of a batch as ``names[index]`` (N, m), such as "left/elbow-up/no-flip";
    index -1 where there is no solution.

    Closed-form results carry their labels as bit codes (:class:`BranchTable`): each
    distinct code is spelled once, with no loop over poses.
    """
    count, m = (int(size) for size in result.valid.shape)
    table = result.branches
    if isinstance(table, BranchTable):
        codes = np.asarray(table.codes)[:count, :m]
        distinct, index = np.unique(codes, return_inverse=True)
        names = ["/".join(table.labels(int(code))) for code in distinct.tolist()]
        index = index.reshape(codes.shape)
    else:  # solvers that label each pose themselves
        positions: dict[str, int] = {}
        index = np.full((count, m), -1, dtype=np.int64)
        for k, pose_labels in enumerate(table):
            rows = np.flatnonzero(result.valid[k])
            for row, label in zip(rows, pose_labels):
                index[k, row] = positions.setdefault("/".join(label), len(positions))
        names = list(positions)
    return np.where(result.valid, index, -1), names


def run(
    job: str | Job,
    robot: Robot,
    input_path: str | os.PathLike[str],
    output_path: str | os.PathLike[str],
    *,
    chunk: int = DEFAULT_CHUNK,
    skip_bad: bool = False,
    nearest: npt.ArrayLike | None = None,
    max_solutions: int | None = None,
    progress: bool | None = None,
    tol: float = DEFAULT_TOL,
    on_chunk: Callable[[int], None] | None = None,
    dask: str | None = None,
    degrees: bool = False,
    **ik_options: Any,
) -> BatchSummary:
    """Evaluate ``job`` on every row of ``input_path`` and write ``output_path``, in chunks.

    Parameters
    ----------
    job : {"fk", "jacobian", "ik"}
        fk: rows of n joint values → poses ``T`` (4, 4). jacobian: → ``J`` (6, n).
        ik: rows of 16 numbers (a pose, row-major) → every solution ``q`` (m, n) with
        ``valid``, ``count`` and ``branch`` labels, or with ``nearest`` one solution
        ``q`` (n,) and ``found``. In ``.npz`` outputs ``branch`` holds integer codes
        into the member ``branch_names`` (-1 where there is no solution); CSV and
        Parquet hold the labels themselves.
    robot : Robot
    input_path, output_path : path
        ``.npy``, ``.npz``, ``.csv`` or ``.parquet``. A ``.npy`` output holds the first
        result only (``T``, ``J`` or ``q``); the others hold every result.
    chunk : int
        Rows per chunk; memory use is proportional to it, not to the file.
    skip_bad : bool
        Write NaN for bad rows and go on, instead of stopping.
    nearest : (n,) array_like, optional
        IK: keep only the solution nearest to these joint values.
    max_solutions : int, optional
        IK: solutions kept per pose (default: the most the solver can return).
    progress : bool, optional
        Show a progress bar on stderr; by default only when stderr is a terminal.
    tol : float
        Tolerance of the rigidity check of input poses: their bottom row, and their
        rotation where it is larger than ``pose_tol`` (an ik option: rotations rounded
        within it are projected by ``robot.ik``, default
        :data:`dhkin.tolerances.POSE_TOL`, which covers 6 printed decimals).
    on_chunk : callable, optional
        Called with the number of rows done after each chunk (for tests and callers).
    dask : str, optional
        Evaluate the chunks on a Dask cluster: ``"local"`` starts one with two worker
        processes, anything else is a scheduler address. Rows are still read and
        written here, in order, with a few chunks in flight.
    degrees : bool
        fk, jacobian: the revolute joint values of the input rows are in degrees
        (prismatic ones stay in metres); the results are as for radians. The ik job
        refuses it: its rows are poses, and ``nearest`` and the solutions are radians.
    **ik_options
        ik: passed to ``robot.ik`` (``method``, ``limits``, ``q_near``, ``check`` and
        the numerical solver's options). Any other name, or any option for fk and
        jacobian, is a :class:`~dhkin.DHKinError`.

    Returns
    -------
    BatchSummary

    Raises
    ------
    BadRowsError
        If a row is bad and ``skip_bad`` is False; no output is written.
    DHKinError
        An unknown option, an input that cannot be read (named with its line or row),
        before any output is begun.

    Notes
    -----
    Rows are numbered from 0, in the order of the data: the index into the input, and
    the ``row`` column of CSV and Parquet outputs. For a CSV input a bad row's message
    also names its file line, counted from 1 (see :mod:`dhkin.batch_io` for the CSV
    dialect). An interruption (Ctrl-C, SIGINT, or SIGTERM, which is turned into
    ``SystemExit(143)`` while a run is in progress) removes the temporary files and
    leaves an earlier output as it was.
    """
    try:
        job = Job(job)
    except ValueError:
        raise DHKinError(
            f"`job` must be one of {', '.join(Job)}, got {job!r}."
        ) from None
    skip_bad, degrees = as_flag(skip_bad, "skip_bad"), as_flag(degrees, "degrees")
    if progress is not None:
        progress = as_flag(progress, "progress")
    _check_options(job, ik_options, degrees)
    if chunk < 1:
        raise DHKinError(f"`chunk` must be a positive number of rows, got {chunk}.")
    width = 16 if job is Job.IK else robot.n
    near = None
    if nearest is not None:
        near = np.asarray(nearest, dtype=float)
        if near.shape != (robot.n,):
            raise DHKinError(f"`nearest` must have {robot.n} joint values, got shape {near.shape}.")
    if max_solutions is None:
        max_solutions = most_solutions(robot, ik_options)
    names = ("T", "poses") if job is Job.IK else ("q",)
    pose_tol = ik_options.get("pose_tol")  # robot.ik projects rotations rounded within it
    rotation_tol = max(tol, POSE_TOL if pose_tol is None else float(pose_tol))
    with _terminate_as_exit():
        return _run(job, robot, input_path, output_path, width, names, chunk, skip_bad, near,
                    max_solutions, progress, tol, rotation_tol, on_chunk, dask, degrees,
                    ik_options)


def _run(
    job: Job, robot: Robot, input_path: str | os.PathLike[str],
    output_path: str | os.PathLike[str], width: int, names: tuple[str, ...], chunk: int,
    skip_bad: bool, near: FloatArray | None, max_solutions: int, progress: bool | None,
    tol: float, rotation_tol: float, on_chunk: Callable[[int], None] | None, dask: str | None,
    degrees: bool,
    ik_options: dict[str, Any],
) -> BatchSummary:
    """The body of :func:`run`, its arguments checked."""
    reader = open_reader(input_path, width, names)
    revolute = np.array([kind == "R" for kind in robot.kinds]) if degrees else None
    summary = BatchSummary()
    started = time.perf_counter()
    coded = Path(output_path).suffix.lower() in (".npy", ".npz")
    vocabulary = _Vocabulary()
    columns = _columns(job, robot, near is not None, max_solutions, coded)
    try:
        writer = open_writer(output_path, columns, reader.rows)
        try:
            with _progress_bar(progress, reader.rows, f"dhkin {job}") as advance, _executor(
                dask
            ) as submit:
                pending: deque[tuple[int, int, Any]] = deque()

                def drain(keep: int) -> None:
                    while len(pending) > keep:
                        start, rows, results = pending.popleft()
                        results = results() if callable(results) else results
                        if "branch_names" in results:
                            names = list(results.pop("branch_names"))
                            results["branch"] = (
                                vocabulary.encode(results["branch"], names) if coded
                                else np.array([*names, ""], dtype=str)[results["branch"]]
                            )
                        _count_solutions(summary, results)
                        writer.write(start, results)
                        summary.rows += rows
                        advance(rows)
                        if on_chunk is not None:
                            on_chunk(summary.rows)

                for part in reader.chunks(chunk):
                    if revolute is not None:
                        part.values[:, revolute] = np.radians(part.values[:, revolute])
                    good = _good_rows(job, part, skip_bad, tol, rotation_tol, summary)
                    arguments = (job, robot, part.values, good, near, max_solutions, ik_options)
                    pending.append((part.start, len(part.values), submit(_evaluate, *arguments)))
                    drain(keep=_IN_FLIGHT if dask is not None else 0)
                drain(keep=0)
            if coded and job is Job.IK and near is None:
                writer.extras["branch_names"] = np.array(vocabulary.names, dtype=str)
            writer.commit()
        except BaseException:
            writer.abort()
            raise
    finally:
        reader.close()
    summary.seconds = time.perf_counter() - started
    return summary


def _check_options(job: Job, ik_options: dict[str, Any], degrees: bool) -> None:
    """Unknown options, IK options for fk and jacobian, and degrees for ik are errors."""
    if job is not Job.IK:
        if ik_options:
            raise DHKinError(
                f"unknown option(s) for the {job} job: {', '.join(sorted(ik_options))} "
                "(IK options go with the ik job)."
            )
        return
    if degrees:
        raise DHKinError(
            "`degrees` applies to the joint values of fk and jacobian rows; ik rows are "
            "poses, and `nearest` and the solutions are in radians."
        )
    unknown = sorted(set(ik_options) - _ik_option_names())
    if unknown:
        raise DHKinError(
            f"unknown option(s) for the ik job: {', '.join(unknown)} "
            f"(known: {', '.join(sorted(_ik_option_names()))})."
        )


def _ik_option_names() -> set[str]:
    """The keyword options of ``robot.ik``: those of :func:`dhkin.ik.solve` and of the
    numerical solver it passes the rest to (read from their signatures)."""
    import inspect

    from dhkin.ik import numeric, solve

    names = set()
    for function in (solve, numeric.solve):
        for name, parameter in inspect.signature(function).parameters.items():
            if parameter.kind in (parameter.POSITIONAL_OR_KEYWORD, parameter.KEYWORD_ONLY):
                names.add(name)
    return names - {"robot", "T"}


@contextmanager
def _terminate_as_exit() -> Iterator[None]:
    """SIGTERM raises ``SystemExit(143)`` while the block runs, so that the writers'
    clean-up (which already runs for Ctrl-C, a KeyboardInterrupt) removes their
    temporary files; a second SIGTERM during the clean-up is ignored.

    Only in the main thread (where Python handles signals) and only where SIGTERM has
    its default action: a handler the caller installed is left alone.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or not hasattr(signal, "SIGTERM")
        or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    ):
        yield
        return

    def terminate(number: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise SystemExit(128 + number)

    signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


_IN_FLIGHT = 4
"""Chunks submitted to a Dask cluster ahead of the one being written (bounds memory)."""


@contextmanager
def _executor(dask: str | None) -> Iterator[Callable[..., Any]]:
    """``submit(function, *arguments)``: here and now, or on a Dask cluster.

    ``dask`` is None (evaluate in this process), ``"local"`` (a local cluster of two
    worker processes) or the address of a Dask scheduler. A submitted chunk comes back
    as a callable that waits for its result.
    """
    if dask is None:
        yield lambda function, *arguments: function(*arguments)
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ImportError("--dask needs Dask distributed: pip install 'dhkin[dask]'") from None
    cluster = LocalCluster(n_workers=2, threads_per_worker=1) if dask == "local" else None
    client = Client(cluster if cluster is not None else dask)
    try:
        yield lambda function, *arguments: client.submit(function, *arguments, pure=False).result
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _count_solutions(summary: BatchSummary, results: dict[str, npt.NDArray[Any]]) -> None:
    if "count" in results:
        summary.solutions += int(results["count"].sum())
    elif "found" in results:
        summary.solutions += int(results["found"].sum())


def _good_rows(
    job: Job, part: Chunk, skip_bad: bool, tol: float, rotation_tol: float,
    summary: BatchSummary,
) -> npt.NDArray[np.bool_]:
    """Which rows of a chunk can be evaluated; raises on bad rows unless ``skip_bad``."""
    problems = dict(part.problems)
    for row, problem in _row_problems(job, part.values, tol, rotation_tol).items():
        if part.start + row not in problems:
            line = f"line {part.lines[row]}: " if part.lines is not None else ""
            problems[part.start + row] = line + problem
    if problems and not skip_bad:
        last = part.start + len(part.values) - 1
        raise BadRowsError(
            f"{len(problems)} bad row(s) in rows {part.start}..{last}: "
            f"{describe_bad_rows(problems)} (skip them with skip_bad / --skip-bad).",
            problems,
        )
    summary.bad_rows.update(problems)
    good = np.ones(len(part.values), dtype=bool)
    good[[row - part.start for row in problems]] = False
    return good


GENERAL_6R_SOLUTIONS = 16
"""The most solutions of a 6-joint arm (the general 6R, Raghavan–Roth)."""


def most_solutions(robot: Robot, ik_options: dict[str, Any]) -> int:
    """The most solutions ``robot.ik`` can return for one pose: the output's m.

    The closed-form plan of the robot (:func:`dhkin.ik.closed_form.plan_of`) bounds it
    (:attr:`~dhkin.ik.structure.Plan.max_solutions`);
    without one, the general 6R has at most 16 and the numerical solver returns
    ``solutions`` (default 1).
    """
    method = ik_options.get("method", "auto")
    numeric = int(ik_options.get("solutions", 1))
    if method == "numeric":
        return numeric
    from dhkin.errors import NoClosedFormError
    from dhkin.ik.closed_form import plan_of

    try:
        plan = plan_of(robot)
    except NoClosedFormError:
        return GENERAL_6R_SOLUTIONS if robot.n == 6 else numeric
    return plan.max_solutions


class _NoProgress:
    def __enter__(self) -> Callable[[int], None]:
        return lambda rows: None

    def __exit__(self, *exc: object) -> None:
        return None


class _RichProgress:
    def __init__(self, total: int, title: str) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TaskProgressColumn(), TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
            transient=False,
        )
        self._task = self._progress.add_task(title, total=total, rate="")
        self._title = title
        self._started = time.perf_counter()
        self._done = 0
        self._listening: Any = None

    def __enter__(self) -> Callable[[int], None]:
        from dhkin import _kernels

        self._progress.start()

        def compiling(message: str) -> None:  # kernels being made: said in the bar (issue 15)
            self._progress.update(self._task, description=f"{self._title}: {message}")

        self._listening = _kernels.listening(compiling)
        self._listening.__enter__()

        def advance(rows: int) -> None:
            self._done += rows
            rate = self._done / max(time.perf_counter() - self._started, 1e-9)
            self._progress.update(self._task, advance=rows, rate=f"{rate:,.0f} rows/s",
                                  description=self._title)

        return advance

    def __exit__(self, *exc: object) -> None:
        self._listening.__exit__(None, None, None)
        self._progress.stop()


def _progress_bar(enabled: bool | None, total: int, title: str) -> Any:
    if enabled is None:
        enabled = sys.stderr.isatty()
    return _RichProgress(total, title) if enabled else _NoProgress()


def default_output(input_path: str | os.PathLike[str], job: str) -> Path:
    """``poses.npy`` → ``poses.ik.npz`` etc.: a name beside the input."""
    path = Path(input_path)
    return path.with_name(f"{path.stem}.{job}{'.npz' if job == 'ik' else path.suffix}")
