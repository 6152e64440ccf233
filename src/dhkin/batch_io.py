"""Reading and writing large arrays of rows in chunks: ``.npy``, ``.npz``, CSV and Parquet.

The batch pipeline (:mod:`dhkin.batch`) reads joint values or poses one chunk of rows at a
time and writes results the same way, so memory stays bounded by the chunk size whatever
the file size. Each row of an input holds one configuration (n numbers) or one pose
(16 numbers, the 4x4 matrix row-major; a ``.npy`` of shape (N, 4, 4) is accepted too).

- ``.npy``: integers or floating-point numbers, read a chunk at a time with plain reads
  (its size is checked against its header when it is opened); written the same way.
- ``.npz``: the first array of the archive (or the one named ``q`` / ``T``) is streamed
  from the zip member; outputs are written as ``.npy`` members one after another.
- CSV: read with the standard library's :mod:`csv`, streaming, in this dialect:

  - UTF-8 text (a byte-order mark is allowed); lines end in ``\\n`` or ``\\r\\n``.
  - The delimiter is a comma and the decimal mark a point. A first record that holds a
    semicolon or a tab, or one field of numbers separated by spaces, is an error (no
    other delimiter is guessed).
  - A field is a number as Python's ``float`` reads it (``1``, ``-2.5e-3``, ``nan``,
    ``inf``), spaces around it allowed; fields may be quoted (``"1.5"``).
  - A line whose first character other than a space is ``#`` is a comment; empty lines
    and lines of spaces are blank. Both are skipped wherever they are, and are not rows.
  - The header: the first record (after comments and blank lines) is a header if and
    only if every field of it is a name, i.e. starts with a letter or ``_`` and is not a
    number (``nan`` and ``inf`` are numbers). It must have as many names as a row has
    values. Any other first record is data: a malformed first row is a bad row 0, never
    a dropped header.
  - Rows are numbered from 0 in the order of the data, header, comments and blank
    lines not counted: the index into the input array, the ``row`` column of CSV and
    Parquet outputs. Messages about a CSV row also give its file line, counted from 1
    with every line of the file, as an editor counts them (``row 7: line 10: ...``).
  - A row with the wrong number of values or a field that is not a number is a bad row
    (:mod:`dhkin.batch` stops, or writes NaN with ``skip_bad``). What is not CSV of one
    record per line (a quote that is not closed on its line, so that a record or a
    comment runs on to later lines; bytes that are not UTF-8) is an error naming the
    line, raised when the file is opened, before any output is begun: the file is
    read once then to count its rows.

- Parquet (``pip install dhkin[batch]``, through pyarrow): one column per number,
  integer or floating-point (any other type is an error naming the column and its
  type; a null is a bad row), read and written one row group per chunk.

Every writer writes into a temporary file beside the output and renames it over the
output only when :meth:`Writer.commit` is called, so an interrupted run never leaves a
complete-looking file.
"""

from __future__ import annotations

import csv
import itertools
import operator
import os
import tempfile
import tokenize
import zipfile
from collections.abc import Generator, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from dhkin.errors import DHKinError

__all__ = ["FORMATS", "Chunk", "Reader", "Writer", "open_reader", "open_writer"]

FloatArray = npt.NDArray[np.float64]
FORMATS = (".npy", ".npz", ".csv", ".parquet")


def file_format(path: Path) -> str:
    """The format of ``path`` from its extension, or a DHKinError listing the known ones."""
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise DHKinError(
            f"{path}: unknown file format {suffix or '(no extension)'!r}; "
            f"use one of {', '.join(FORMATS)}."
        )
    return suffix


@dataclass
class Chunk:
    """Rows ``start .. start + len(values)`` of an input.

    ``problems`` maps a row index (0-based, over the whole input) to what is wrong
    with it; such rows hold NaN in ``values``.
    """

    start: int
    values: FloatArray
    problems: dict[int, str] = field(default_factory=dict)
    lines: Sequence[int] | None = None
    """The file line (from 1) of each row, where the format has lines (CSV)."""


# --------------------------------------------------------------------------- readers


class Reader:
    """Chunks of rows of a fixed width from one input file."""

    def __init__(self, path: Path, width: int) -> None:
        self.path = path
        self.width = width
        self.rows: int = 0

    def chunks(self, size: int) -> Iterator[Chunk]:  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        """Release the file."""

    def _check_width(self, width: int) -> None:
        if width != self.width:
            raise DHKinError(f"{self.path}: rows have {width} values, expected {self.width}.")


def _read_npy_header(stream: Any, path: Path) -> tuple[tuple[int, ...], np.dtype[Any]]:
    """Shape and dtype of the ``.npy`` data that follows in ``stream``."""
    try:
        version = np.lib.format.read_magic(stream)
        read_header = (
            np.lib.format.read_array_header_1_0
            if version == (1, 0)
            else np.lib.format.read_array_header_2_0
        )
        shape, fortran, dtype = read_header(stream)
    except (ValueError, SyntaxError, TypeError, tokenize.TokenError) as error:  # a Python header
        raise DHKinError(f"{path}: not a .npy array: {error}") from None
    if fortran or dtype.hasobject or dtype.kind not in "iuf":
        raise DHKinError(
            f"{path}: the array must hold integers or floating-point numbers in C order, "
            f"got {dtype}{' in Fortran order' if fortran else ''}."
        )
    return tuple(shape), dtype


class _NpyStreamReader(Reader):
    """Rows of a ``.npy`` array read from a stream with plain reads, chunk by chunk.

    Plain reads (not a memory map) keep the resident memory at one chunk, however
    large the file.
    """

    def __init__(
        self, path: Path, width: int, stream: Any, closers: tuple[Any, ...], size: int
    ) -> None:
        super().__init__(path, width)
        self._stream = stream
        self._closers = closers
        try:
            shape, self._dtype = _read_npy_header(stream, path)
            self.rows = shape[0] if shape else 0
            self._check_width(int(np.prod(shape[1:])) if len(shape) > 1 else 1)
            rows_bytes = self.rows * self.width * self._dtype.itemsize
            if size - stream.tell() < rows_bytes:
                whole = (size - stream.tell()) // max(self.width * self._dtype.itemsize, 1)
                raise DHKinError(
                    f"{path}: the file ends early: its header promises {self.rows} rows, "
                    f"it holds {whole}."
                )
        except BaseException:
            self.close()
            raise

    def chunks(self, size: int) -> Iterator[Chunk]:
        row_bytes = self._dtype.itemsize * self.width
        for start in range(0, self.rows, size):
            count = min(size, self.rows - start)
            data = self._stream.read(count * row_bytes)
            if len(data) != count * row_bytes:
                raise DHKinError(f"{self.path}: the file ends early, at row {start}.")
            block = np.frombuffer(data, dtype=self._dtype).astype(float)
            yield Chunk(start, block.reshape(count, self.width))

    def close(self) -> None:
        for closer in self._closers:
            closer.close()


def _npy_reader(path: Path, width: int) -> Reader:
    try:
        stream = open(path, "rb")  # noqa: SIM115 - closed by the reader
    except OSError as error:
        raise DHKinError(f"{path}: cannot open: {error.strerror}.") from None
    return _NpyStreamReader(path, width, stream, (stream,), os.fstat(stream.fileno()).st_size)


def _npz_reader(path: Path, width: int, names: tuple[str, ...]) -> Reader:
    """Streams one member of an ``.npz`` archive (compressed or not): ``names`` first."""
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as error:
        raise DHKinError(f"{path}: cannot read as .npz: {error}") from None
    members = [name for name in archive.namelist() if name.endswith(".npy")]
    if not members:
        archive.close()
        raise DHKinError(f"{path}: the archive holds no arrays.")
    preferred = [f"{name}.npy" for name in names if f"{name}.npy" in members]
    member = (preferred or members)[0]
    try:
        stream = archive.open(member)
    except (OSError, zipfile.BadZipFile, NotImplementedError, RuntimeError) as error:
        archive.close()
        raise DHKinError(f"{path}: cannot read the member {member}: {error}") from None
    return _NpyStreamReader(
        path, width, stream, (stream, archive), archive.getinfo(member).file_size
    )


_Batches = Generator[tuple[Sequence[int], list[list[str]]], None, None]
"""Lists of (file line, fields) of CSV data rows."""
_CSV_SCAN_ROWS = 65_536
"""Rows per batch of the counting pass over a CSV file (bounds its memory)."""


class _CsvReader(Reader):
    """Rows of a CSV file in the dialect of the module docstring, read with :mod:`csv`.

    The file is read twice by the same code (:meth:`_batches`): once when it is
    opened, to count its rows and to reject what the dialect does not accept before
    any output is begun, and once chunk by chunk. The row count and the row and line
    numbers of the two passes are the same by construction.
    """

    def __init__(self, path: Path, width: int) -> None:
        super().__init__(path, width)
        self._pass: _Batches | None = None
        self.rows = sum(len(records) for _, records in self._batches(_CSV_SCAN_ROWS))

    def _batches(self, size: int) -> _Batches:
        """(file lines, fields) of the data rows, ``size`` records at a time.

        Blank lines, comment lines and the header are left out; the first record is
        checked for another delimiter than the comma. A batch of plain rows (each of
        ``width`` fields, no comment, one line each) passes without a Python step per
        row; the others are sorted record by record.
        """
        first = True
        try:
            stream = open(self.path, encoding="utf-8-sig", newline="")  # noqa: SIM115
        except OSError as error:
            raise DHKinError(f"{self.path}: cannot open: {error.strerror}.") from None
        with stream:
            reader = csv.reader(stream, strict=True)
            while True:
                before = reader.line_num
                try:
                    batch = list(itertools.islice(reader, size))
                except (csv.Error, UnicodeDecodeError):
                    raise self._located_error() from None
                if not batch:
                    return
                if reader.line_num - before != len(batch):
                    raise self._located_error()
                if not first and self._plain(batch):
                    yield range(before + 1, before + 1 + len(batch)), batch
                    continue
                numbers: list[int] = []
                records: list[list[str]] = []
                for line, fields in enumerate(batch, before + 1):
                    if _skipped(fields):
                        continue
                    if first:
                        first = False
                        self._check_dialect(line, fields)
                        if _is_header(fields):
                            self._check_header(line, fields)
                            continue
                    numbers.append(line)
                    records.append(fields)
                if records:
                    yield numbers, records

    def _plain(self, batch: list[list[str]]) -> bool:
        """Whether every record of ``batch`` is a row of ``width`` fields, not a comment
        nor blank (checked without a Python step per record)."""
        if set(map(len, batch)) != {self.width}:
            return False
        heads = list(map(operator.itemgetter(0), batch))
        return "#" not in "".join(heads) and (self.width > 1 or all(map(str.strip, heads)))

    def _located_error(self) -> DHKinError:
        """The error of a file that is not CSV of one record per line, at its line.

        The fast reading above knows only the batch; this slower pass, run once on the
        way to the error, finds the record."""
        try:
            with open(self.path, encoding="utf-8-sig", newline="") as stream:
                reader = csv.reader(stream, strict=True)
                previous = 0
                try:
                    for fields in reader:
                        line, previous = previous + 1, reader.line_num
                        if previous != line:
                            what = "comment" if fields and fields[0].lstrip().startswith(
                                "#") else "record"
                            return DHKinError(
                                f"{self.path} line {line}: the {what} runs on to line "
                                f"{previous} (a quote opened in it is not closed on its "
                                "line; a row is one line)."
                            )
                except csv.Error as error:
                    start = previous + 1
                    until = f" (the record runs on to line {reader.line_num})" if (
                        reader.line_num > start) else ""
                    return DHKinError(f"{self.path} line {start}: not CSV: {error}{until}.")
        except UnicodeDecodeError:
            line = _undecodable_line(self.path)
            return DHKinError(f"{self.path} line {line}: not UTF-8 text.")
        return DHKinError(f"{self.path}: the file changed while it was read.")

    def _check_dialect(self, line: int, fields: list[str]) -> None:
        """The first record shows the delimiter: only a comma is accepted."""
        text = ",".join(fields)
        for mark, name in ((";", "semicolons"), ("\t", "tabs")):
            if mark in text:
                raise DHKinError(
                    f"{self.path} line {line}: values separated by {name}; dhkin reads "
                    "comma-separated values with a decimal point."
                )
        if len(fields) == 1 and self.width > 1 and len(fields[0].split()) > 1:
            raise DHKinError(
                f"{self.path} line {line}: values separated by spaces; dhkin reads "
                "comma-separated values."
            )

    def _check_header(self, line: int, fields: list[str]) -> None:
        if len(fields) != self.width:
            names = ", ".join(field.strip() for field in fields[:8])
            more = ", ..." if len(fields) > 8 else ""
            hint = ""
            if len(fields) == self.width + 1 and fields[0].strip() == "row":
                hint = (" Its first column, 'row', numbers the rows of a dhkin batch output: "
                        "drop it to read the file back (for example `cut -d, -f2-`).")
            raise DHKinError(
                f"{self.path} line {line}: the header names {len(fields)} column(s) "
                f"({names}{more}); the rows of this job have {self.width} values.{hint}"
            )

    def chunks(self, size: int) -> Iterator[Chunk]:
        row = 0
        self._pass = self._batches(size)
        numbers: Sequence[int] = []
        records: list[list[str]] = []
        for more_numbers, more_records in self._pass:
            if records:  # rows left over from a batch that had skipped lines
                numbers = [*numbers, *more_numbers]
                records += more_records
            else:
                numbers, records = more_numbers, more_records
            while len(records) >= size:
                yield self._parse(row, numbers[:size], records[:size])
                row += size
                numbers, records = numbers[size:], records[size:]
        if records:
            yield self._parse(row, numbers, records)
            row += len(records)
        if row != self.rows:
            raise DHKinError(
                f"{self.path}: the file changed while it was read ({self.rows} rows "
                f"when opened, {row} now)."
            )

    def _parse(self, start: int, numbers: Sequence[int], records: list[list[str]]) -> Chunk:
        if set(map(len, records)) == {self.width}:
            try:
                flat = np.fromiter(
                    map(float, itertools.chain.from_iterable(records)),
                    dtype=float, count=len(records) * self.width,
                )
                return Chunk(start, flat.reshape(len(records), self.width), lines=numbers)
            except ValueError:
                pass
        # a malformed row somewhere in this chunk: parse record by record to name it
        values = np.full((len(records), self.width), np.nan)
        problems: dict[int, str] = {}
        for k, (number, fields) in enumerate(zip(numbers, records)):
            if len(fields) != self.width:
                problems[start + k] = (
                    f"line {number}: {len(fields)} values, expected {self.width}"
                )
                continue
            try:
                values[k] = [float(value) for value in fields]
            except ValueError:
                text = ",".join(fields)
                problems[start + k] = f"line {number}: not a number in {text[:60]!r}"
        return Chunk(start, values, problems, lines=numbers)

    def close(self) -> None:
        if self._pass is not None:
            self._pass.close()


def _skipped(fields: list[str]) -> bool:
    """A blank line, a line of spaces or a comment (first character other than a space ``#``)."""
    if not fields:
        return True
    head = fields[0].lstrip()
    return head.startswith("#") or (len(fields) == 1 and not head)


def _undecodable_line(path: Path) -> int:
    """The number (from 1) of the first line of ``path`` that is not UTF-8."""
    with open(path, "rb") as stream:
        for number, raw in enumerate(stream, 1):
            try:
                raw.decode("utf-8-sig" if number == 1 else "utf-8")
            except UnicodeDecodeError:
                return number
    return 0  # pragma: no cover - only called after a decoding error


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _is_header(fields: list[str]) -> bool:
    """A header: every field a name, that is, it starts with a letter or ``_``, and is
    not a number (``nan``, ``inf``)."""
    for value in fields:
        text = value.strip()
        if not text or not (text[0].isalpha() or text[0] == "_") or _is_number(text):
            return False
    return True


class _ParquetReader(Reader):
    """Rows of a Parquet file: one integer or floating-point column per value."""

    def __init__(self, path: Path, width: int) -> None:
        super().__init__(path, width)
        parquet = _pyarrow_parquet()
        import pyarrow as pa

        try:
            self._file = parquet.ParquetFile(path)
            schema = self._file.schema_arrow
        except Exception as error:  # pyarrow raises its own error types
            raise DHKinError(f"{path}: cannot read as Parquet: {error}") from None
        try:
            for column in schema:
                if not (pa.types.is_integer(column.type) or pa.types.is_floating(column.type)):
                    raise DHKinError(
                        f"{path}: column {column.name!r} holds {column.type}; the values of "
                        "a row must be integer or floating-point columns."
                    )
            self._names = list(schema.names)
            self._check_width(len(self._names))
            self.rows = self._file.metadata.num_rows
        except BaseException:
            self._file.close()
            raise

    def chunks(self, size: int) -> Iterator[Chunk]:
        start = 0
        batches = self._file.iter_batches(batch_size=size)
        while True:
            try:
                batch = next(batches, None)
            except Exception as error:  # pyarrow raises its own error types
                raise DHKinError(f"{self.path}: cannot read rows from {start}: {error}") from None
            if batch is None:
                return
            values = np.empty((batch.num_rows, self.width))
            problems: dict[int, str] = {}
            for k in range(self.width):
                column = batch.column(k)
                values[:, k] = column.to_numpy(zero_copy_only=False)
                if column.null_count:
                    missing = np.asarray(column.is_null().to_numpy(zero_copy_only=False))
                    for row in np.flatnonzero(missing):
                        problems.setdefault(
                            start + int(row), f"column {self._names[k]!r} is null"
                        )
            yield Chunk(start, values, problems)
            start += batch.num_rows

    def close(self) -> None:
        self._file.close()


def open_reader(path: str | os.PathLike[str], width: int, names: tuple[str, ...] = ()) -> Reader:
    """A reader of rows of ``width`` numbers from ``path`` (format by extension).

    ``names`` are the preferred member names in an ``.npz`` archive.
    """
    path = Path(path)
    kind = file_format(path)
    if not path.exists():
        raise DHKinError(f"{path}: no such file.")
    if kind == ".npy":
        return _npy_reader(path, width)
    if kind == ".npz":
        return _npz_reader(path, width, names)
    if kind == ".csv":
        return _CsvReader(path, width)
    return _ParquetReader(path, width)


def _pyarrow_parquet() -> Any:
    try:
        import pyarrow.parquet as parquet
    except ImportError:
        raise ImportError(
            "Parquet files need pyarrow: pip install 'dhkin[batch]'"
        ) from None
    return parquet


# --------------------------------------------------------------------------- writers


@dataclass(frozen=True)
class Column:
    """One output array: its name, its shape per row and its dtype."""

    name: str
    shape: tuple[int, ...]
    dtype: str = "float64"

    @property
    def labels(self) -> list[str]:
        """Flat column labels for CSV and Parquet: ``T11 .. T44``, ``q1 .. qn``, ..."""
        if not self.shape:
            return [self.name]
        index = np.indices(self.shape).reshape(len(self.shape), -1).T + 1
        return [self.name + "".join(str(i) for i in entry) for entry in index]


class Writer:
    """Writes chunks of named result arrays into a temporary file; commit renames it."""

    def __init__(self, path: Path, columns: tuple[Column, ...], rows: int) -> None:
        self.path = path
        self.columns = columns
        self.rows = rows
        handle, name = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=".partial", dir=path.parent or None
        )
        os.close(handle)
        self.temporary = Path(name)
        self.extras = {}

    extras: dict[str, npt.NDArray[Any]]
    """Small arrays written beside the columns at commit (``.npz`` only)."""

    def write(self, start: int, arrays: dict[str, npt.NDArray[Any]]) -> None:  # pragma: no cover
        raise NotImplementedError

    def _finish(self) -> None:
        """Flush and close the temporary file."""

    def commit(self) -> None:
        """Finish the file and move it into place."""
        self._finish()
        os.replace(self.temporary, self.path)

    def abort(self) -> None:
        """Remove the temporary file; the output is left as it was."""
        try:
            self._finish()
        finally:
            self.temporary.unlink(missing_ok=True)


class _NpyWriter(Writer):
    """``.npy`` (the first column) or ``.npz`` (every column, zipped at commit).

    Each array goes to its own temporary ``.npy`` whose header, with the final row
    count, is written first; chunks are appended in order with plain writes, so the
    resident memory stays at one chunk, however large the output.
    """

    def __init__(self, path: Path, columns: tuple[Column, ...], rows: int, archive: bool) -> None:
        super().__init__(path, columns if archive else columns[:1], rows)
        self.archive = archive
        self.extras: dict[str, npt.NDArray[Any]] = {}
        self._files: dict[str, Any] = {}
        self._paths: dict[str, Path] = {}
        self._written = 0
        for column in self.columns:
            target = self.temporary
            if archive:
                handle, name = tempfile.mkstemp(
                    prefix=f".{path.name}.{column.name}.", suffix=".npy", dir=path.parent or None
                )
                os.close(handle)
                target = Path(name)
            self._paths[column.name] = target
            stream = self._files[column.name] = open(target, "wb")  # noqa: SIM115
            header = {
                "descr": np.lib.format.dtype_to_descr(np.dtype(column.dtype)),
                "fortran_order": False,
                "shape": (rows, *column.shape),
            }
            np.lib.format.write_array_header_2_0(stream, header)

    def write(self, start: int, arrays: dict[str, npt.NDArray[Any]]) -> None:
        if start != self._written:
            raise DHKinError(f"chunks must be written in order: got row {start}, "
                             f"expected {self._written}.")
        for column in self.columns:
            block = np.ascontiguousarray(arrays[column.name], dtype=column.dtype)
            self._files[column.name].write(block.tobytes())
        self._written += len(next(iter(arrays.values())))

    def _finish(self) -> None:
        for stream in self._files.values():
            stream.close()
        self._files.clear()

    def commit(self) -> None:
        self._finish()
        if self._written != self.rows:
            raise DHKinError(f"{self.path}: {self._written} of {self.rows} rows were written.")
        if self.archive:
            try:
                with zipfile.ZipFile(self.temporary, "w", allowZip64=True) as archive:
                    for name, member in self._paths.items():
                        archive.write(member, arcname=f"{name}.npy")
                    for name, array in self.extras.items():
                        with archive.open(f"{name}.npy", "w") as stream:
                            np.lib.format.write_array(stream, np.asarray(array))
            finally:
                self._remove_members()
        super().commit()

    def abort(self) -> None:
        try:
            super().abort()
        finally:
            self._remove_members()

    def _remove_members(self) -> None:
        if self.archive:
            for member in self._paths.values():
                member.unlink(missing_ok=True)


def _text(value: Any) -> str:
    """A CSV field: floats exactly (repr), booleans as 1/0, strings as they are."""
    if isinstance(value, bool):
        return "1" if value else "0"
    return repr(value) if isinstance(value, float) else str(value)


class _CsvWriter(Writer):
    def __init__(self, path: Path, columns: tuple[Column, ...], rows: int) -> None:
        super().__init__(path, columns, rows)
        self._file = open(self.temporary, "w", encoding="utf-8")  # noqa: SIM115
        labels = ["row"] + [label for column in columns for label in column.labels]
        self._file.write(",".join(labels) + "\n")

    def write(self, start: int, arrays: dict[str, npt.NDArray[Any]]) -> None:
        count = len(next(iter(arrays.values())))
        blocks = [
            np.asarray(arrays[column.name]).reshape(count, -1).tolist() for column in self.columns
        ]
        # repr() of a float is its shortest exact decimal form: the CSV reads back bit for bit
        lines = (
            ",".join([str(start + k), *(",".join(map(_text, block[k])) for block in blocks)])
            for k in range(count)
        )
        self._file.write("\n".join(lines) + "\n")

    def _finish(self) -> None:
        if not self._file.closed:
            self._file.close()


class _ParquetWriter(Writer):
    def __init__(self, path: Path, columns: tuple[Column, ...], rows: int) -> None:
        super().__init__(path, columns, rows)
        import pyarrow as pa

        self._pa = pa
        parquet = _pyarrow_parquet()
        fields = [pa.field("row", pa.int64())]
        for column in columns:
            kind = {"float64": pa.float64(), "bool": pa.bool_(), "int64": pa.int64()}.get(
                column.dtype, pa.string()
            )
            fields += [pa.field(label, kind) for label in column.labels]
        self._schema = pa.schema(fields)
        self._writer = parquet.ParquetWriter(self.temporary, self._schema)

    def write(self, start: int, arrays: dict[str, npt.NDArray[Any]]) -> None:
        count = len(next(iter(arrays.values())))
        data: list[Any] = [np.arange(start, start + count)]
        for column in self.columns:
            block = np.asarray(arrays[column.name]).reshape(count, -1)
            data += [block[:, k] for k in range(block.shape[1])]
        self._writer.write_table(self._pa.Table.from_arrays(data, schema=self._schema))

    def _finish(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def open_writer(path: str | os.PathLike[str], columns: tuple[Column, ...], rows: int) -> Writer:
    """A writer of ``rows`` rows of ``columns`` into ``path`` (format by extension).

    A ``.npy`` output holds the first column only; the others need ``.npz``, CSV or
    Parquet, which hold all of them.
    """
    path = Path(path)
    kind = file_format(path)
    if not path.parent.exists():
        raise DHKinError(f"{path}: the folder {path.parent} does not exist.")
    if kind in (".npy", ".npz"):
        return _NpyWriter(path, columns, rows, archive=kind == ".npz")
    if kind == ".csv":
        return _CsvWriter(path, columns, rows)
    _pyarrow_parquet()
    return _ParquetWriter(path, columns, rows)
