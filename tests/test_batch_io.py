"""Tests of dhkin.batch_io: chunked readers and atomic writers of .npy, .npz, CSV, Parquet."""

import zipfile

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from dhkin import DHKinError
from dhkin.batch_io import Column, open_reader, open_writer


def read_all(path, width, size, names=()):
    reader = open_reader(path, width, names)
    try:
        chunks = list(reader.chunks(size))
    finally:
        reader.close()
    return reader, chunks


@pytest.fixture
def rows():
    return np.random.default_rng(20).normal(size=(23, 3))


@pytest.mark.parametrize("suffix", [".npy", ".npz", ".csv", ".parquet"])
def test_readers_return_every_row_in_chunks(tmp_path, rows, suffix):
    """Each format gives back the rows exactly, in chunks of the asked size."""
    path = tmp_path / f"rows{suffix}"
    if suffix == ".npy":
        np.save(path, rows)
    elif suffix == ".npz":
        np.savez_compressed(path, other=np.zeros(2), q=rows)
    elif suffix == ".csv":
        np.savetxt(path, rows, delimiter=",", header="a,b,c", comments="", fmt="%.17g")
    else:
        pa = pytest.importorskip("pyarrow")
        import pyarrow.parquet as pq

        pq.write_table(pa.table({name: rows[:, k] for k, name in enumerate("abc")}), path)
    reader, chunks = read_all(path, 3, 10, names=("q",))
    assert reader.rows == 23
    assert [chunk.start for chunk in chunks] == [0, 10, 20]
    assert [len(chunk.values) for chunk in chunks] == [10, 10, 3]
    assert_array_equal(np.concatenate([chunk.values for chunk in chunks]), rows)


def test_npy_poses_are_flattened_rows(tmp_path):
    """A (N, 4, 4) .npy reads as rows of 16 numbers, row-major."""
    poses = np.random.default_rng(21).normal(size=(5, 4, 4))
    np.save(tmp_path / "T.npy", poses)
    _, chunks = read_all(tmp_path / "T.npy", 16, 2)
    assert_array_equal(np.concatenate([c.values for c in chunks]), poses.reshape(5, 16))


def test_csv_malformed_rows_are_named_by_line(tmp_path):
    """Short rows and non-numbers become NaN rows with their line numbers."""
    path = tmp_path / "q.csv"
    path.write_text("q1,q2\n1,2\n\n3\n4,x\n5,6\n")
    _, chunks = read_all(path, 2, 100)
    (chunk,) = chunks
    assert chunk.values.shape == (4, 2)
    assert chunk.problems == {
        1: "line 4: 1 values, expected 2",
        2: "line 5: not a number in '4,x'",
    }
    assert_array_equal(chunk.values[[0, 3]], [[1, 2], [5, 6]])


def test_width_mismatch_names_the_file(tmp_path):
    """A file whose rows have the wrong width is rejected as a whole."""
    np.save(tmp_path / "q.npy", np.zeros((3, 5)))
    with pytest.raises(DHKinError, match=r"q\.npy: rows have 5 values, expected 6"):
        open_reader(tmp_path / "q.npy", 6)


@pytest.mark.parametrize(
    ("name", "message"),
    [("q.txt", "unknown file format '.txt'"), ("missing.npy", "no such file")],
)
def test_reader_errors(tmp_path, name, message):
    """Unknown extensions and missing files give one clear error."""
    (tmp_path / "q.txt").write_text("1,2\n")
    with pytest.raises(DHKinError, match=message):
        open_reader(tmp_path / name, 2)


@pytest.mark.parametrize("suffix", [".npy", ".npz", ".csv", ".parquet"])
def test_writers_commit_exact_values(tmp_path, suffix):
    """Written chunks read back bit for bit once committed."""
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    values = np.random.default_rng(22).normal(size=(7, 2, 2))
    flags = values[:, 0, 0] > 0
    path = tmp_path / f"out{suffix}"
    writer = open_writer(path, (Column("T", (2, 2)), Column("ok", (), "bool")), 7)
    writer.write(0, {"T": values[:4], "ok": flags[:4]})
    writer.write(4, {"T": values[4:], "ok": flags[4:]})
    assert not path.exists()
    writer.commit()
    if suffix == ".npy":
        assert_array_equal(np.load(path), values)
    elif suffix == ".npz":
        archive = np.load(path)
        assert_array_equal(archive["T"], values)
        assert_array_equal(archive["ok"], flags)
    elif suffix == ".csv":
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        assert path.read_text().splitlines()[0] == "row,T11,T12,T21,T22,ok"
        assert_array_equal(table[:, 1:5].reshape(7, 2, 2), values)
        assert_array_equal(table[:, 5].astype(bool), flags)
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        assert_array_equal(table.column("T21").to_numpy(), values[:, 1, 0])
    assert list(tmp_path.iterdir()) == [path]


def test_aborted_writer_leaves_nothing(tmp_path):
    """abort() removes the temporary file and leaves any old output untouched."""
    path = tmp_path / "out.npz"
    path.write_bytes(b"old")
    writer = open_writer(path, (Column("T", (4, 4)),), 3)
    writer.write(0, {"T": np.zeros((1, 4, 4))})
    writer.abort()
    assert path.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [path]
    assert not zipfile.is_zipfile(path)


# ----------------------------------------------------------------- issue 19: every row counted

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def csv_lines(rows):
    """Rows as CSV lines, each float exactly (repr)."""
    return [",".join(repr(value) for value in row) for row in np.asarray(rows).tolist()]


def read_values(path, width, size=7):
    reader, chunks = read_all(path, width, size)
    values = np.concatenate([c.values for c in chunks]) if chunks else np.empty((0, width))
    problems = {row: text for c in chunks for row, text in c.problems.items()}
    return reader, values, problems


def test_csv_malformed_first_row_without_header_is_a_bad_row_not_a_header(tmp_path, rows):
    """Issue 19: a malformed first data row of a headerless file is row 0 (line 1), bad;
    it is not taken as a header and dropped: 23 rows in, 23 rows out."""
    lines = csv_lines(rows)
    lines[0] = lines[0].replace(lines[0].split(",")[1], "x", 1)
    (tmp_path / "q.csv").write_text("\n".join(lines) + "\n")
    reader, values, problems = read_values(tmp_path / "q.csv", 3)
    assert reader.rows == len(values) == 23
    assert list(problems) == [0]
    assert problems[0].startswith("line 1: not a number in ")
    assert_array_equal(values[1:], rows[1:])


@pytest.mark.parametrize(
    "first", ["q1,q2,q3", "_a, b ,c", '"q1","q2","q3"', "θ1,θ2,θ3"]
)
def test_csv_header_of_names_is_skipped(tmp_path, rows, first):
    """A first record of names only (a letter or _ first, not a number) is the header."""
    (tmp_path / "q.csv").write_text("\n".join([first, *csv_lines(rows)]) + "\n")
    reader, values, problems = read_values(tmp_path / "q.csv", 3)
    assert (reader.rows, problems) == (23, {})
    assert_array_equal(values, rows)


@pytest.mark.parametrize("first", ["nan,inf,-inf", "q1,2,q3", "1q,q2,q3", "q1,,q3", "a,b,3"])
def test_csv_first_records_that_are_not_all_names_are_data(tmp_path, rows, first):
    """A first record with a number, an empty field or a field not starting with a letter
    is data (row 0), so a malformed data row can never pass for a header."""
    (tmp_path / "q.csv").write_text("\n".join([first, *csv_lines(rows)]) + "\n")
    reader, values, problems = read_values(tmp_path / "q.csv", 3)
    assert reader.rows == len(values) == 24
    assert_array_equal(values[1:], rows)
    if first == "nan,inf,-inf":
        assert problems == {}
        assert_array_equal(values[0], [np.nan, np.inf, -np.inf])
    else:
        assert list(problems) == [0]


def test_csv_comments_and_blank_lines_are_not_rows(tmp_path, rows):
    """Issue 19: '#' lines and blank lines anywhere (even first) shift no row number;
    each row's file line is kept for messages."""
    lines = csv_lines(rows)
    text = ["", "# made by hand, with commas", "q1,q2,q3", "   ", *lines[:8],
            "  # a comment, mid-file", "", *lines[8:], "#"]
    (tmp_path / "q.csv").write_text("\r\n".join(text) + "\r\n")
    reader, chunks = read_all(tmp_path / "q.csv", 3, 5)
    values = np.concatenate([c.values for c in chunks])
    assert reader.rows == len(values) == 23
    assert_array_equal(values, rows)
    file_lines = [line for c in chunks for line in c.lines]
    assert file_lines == [*range(5, 13), *range(15, 30)]
    assert [text[line - 1] for line in file_lines] == lines


def test_csv_quoted_fields_are_numbers(tmp_path, rows):
    """Issue 19: a quoted CSV keeps its first row."""
    quoted = [",".join(f'"{v}"' for v in line.split(",")) for line in csv_lines(rows)]
    (tmp_path / "q.csv").write_text("\n".join(quoted) + "\n")
    reader, values, problems = read_values(tmp_path / "q.csv", 3)
    assert (reader.rows, problems) == (23, {})
    assert_array_equal(values, rows)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1;2;3\n4;5;6\n", r"q\.csv line 1: values separated by semicolons"),
        ("# semicolons\nq1;q2;q3\n1;2;3\n", r"q\.csv line 2: values separated by semicolons"),
        ("1,5;2,5;3,5\n", "line 1: values separated by semicolons"),
        ("1\t2\t3\n", "line 1: values separated by tabs"),
        ("1 2 3\n", "line 1: values separated by spaces"),
        ("q1,q2\n1,2\n", r"line 1: the header names 2 column\(s\) \(q1, q2\); the rows of "
                         "this job have 3 values"),
        ("row,q1,q2,q3\n0,1,2,3\n", r"have 3 values\. Its first column, 'row', numbers the "
                                    "rows of a dhkin batch output: drop it"),
        ("1,2,3\n4,5,\"6\n7,8,9\n", r"q\.csv line 2: not CSV"),
        ("1,2,3\n4,\"5\"x,6\n", "line 2: not CSV"),
        ("1,2,3\n#,\"open\n4,5,6\"\n7,8,9\n", "line 2: the comment runs on to line 3"),
    ],
)
def test_csv_outside_the_dialect_is_a_named_error_on_open(tmp_path, text, message):
    """Issue 19: semicolons, tabs, a header of the wrong width, broken quoting are errors
    naming the file and line, raised by open_reader (before any output)."""
    (tmp_path / "q.csv").write_text(text)
    with pytest.raises(DHKinError, match=message):
        open_reader(tmp_path / "q.csv", 3)


def test_csv_that_is_not_utf8_names_the_line(tmp_path):
    """Bytes that are not UTF-8 are an error naming their line, not a UnicodeDecodeError."""
    (tmp_path / "q.csv").write_bytes(b"1,2,3\n4,5,6\n7,\xff,9\n")
    with pytest.raises(DHKinError, match=r"q\.csv line 3: not UTF-8 text"):
        open_reader(tmp_path / "q.csv", 3)


def test_csv_with_a_byte_order_mark_and_no_final_newline(tmp_path, rows):
    """A UTF-8 byte-order mark is not part of the first field; the last line needs no newline."""
    (tmp_path / "q.csv").write_bytes(b"\xef\xbb\xbf" + "\n".join(csv_lines(rows)).encode())
    reader, values, problems = read_values(tmp_path / "q.csv", 3)
    assert (reader.rows, problems) == (23, {})
    assert_array_equal(values, rows)


def test_csv_that_changes_between_the_passes_is_an_error(tmp_path, rows):
    """The rows counted on opening must be the rows read: a file changed in between says so."""
    path = tmp_path / "q.csv"
    path.write_text("\n".join(csv_lines(rows)) + "\n")
    reader = open_reader(path, 3)
    path.write_text("\n".join(csv_lines(rows[:5])) + "\n")
    with pytest.raises(DHKinError, match="changed while it was read"):
        list(reader.chunks(10))
    reader.close()


def test_parquet_columns_must_hold_numbers(tmp_path):
    """Issue 19: a Parquet timestamp column is an error naming the column and its type,
    not joint values in nanoseconds; a null is a bad row naming its column."""
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    stamps = pa.array(np.arange(4).astype("datetime64[ns]"))
    pq.write_table(pa.table({"q1": [1.0, 2, 3, 4], "t": stamps}), tmp_path / "t.parquet")
    with pytest.raises(DHKinError, match=r"t\.parquet: column 't' holds timestamp\[ns\]"):
        open_reader(tmp_path / "t.parquet", 2)
    pq.write_table(pa.table({"q1": [1, None, 3], "q2": [0.5, 1.5, None]}), tmp_path / "n.parquet")
    _, values, problems = read_values(tmp_path / "n.parquet", 2)
    assert problems == {1: "column 'q1' is null", 2: "column 'q2' is null"}
    assert_array_equal(values[0], [1.0, 0.5])


@pytest.mark.parametrize(
    ("array", "message"),
    [(np.zeros((3, 2), dtype=bool), "integers or floating-point numbers"),
     (np.zeros((3, 2), dtype=complex), "integers or floating-point numbers"),
     (np.asfortranarray(np.zeros((3, 2))), "in Fortran order")],
)
def test_npy_of_other_dtypes_is_refused(tmp_path, array, message):
    """Booleans, complex numbers and Fortran order are not rows of numbers."""
    np.save(tmp_path / "q.npy", array)
    with pytest.raises(DHKinError, match=message):
        open_reader(tmp_path / "q.npy", 2)


def test_truncated_npy_is_refused_on_open(tmp_path):
    """A .npy shorter than its header promises is an error when opened, not mid-run."""
    np.save(tmp_path / "q.npy", np.zeros((10, 2)))
    data = (tmp_path / "q.npy").read_bytes()
    (tmp_path / "q.npy").write_bytes(data[:-20])
    with pytest.raises(DHKinError, match="header promises 10 rows, it holds 8"):
        open_reader(tmp_path / "q.npy", 2)


def write_rows(path, values, data):
    """``values`` in the format of ``path``; CSV with a drawn header, comments, blank
    lines, quoting and line ends. Returns the file line of each row (CSV) or None."""
    suffix = path.suffix
    if suffix == ".npy":
        np.save(path, values)
        return None
    if suffix == ".npz":
        np.savez(path, q=values)
        return None
    if suffix == ".parquet":
        pa = pytest.importorskip("pyarrow")
        import pyarrow.parquet as pq

        table = pa.table({f"q{k + 1}": values[:, k] for k in range(values.shape[1])})
        pq.write_table(table, path, row_group_size=data.draw(st.integers(1, 8)))
        return None
    quote = data.draw(st.booleans())
    rows = [[repr(v) for v in row] for row in values.tolist()]
    lines = [",".join(f'"{f}"' if quote else f for f in row) for row in rows]
    text: list[str] = []
    numbers = []
    if data.draw(st.booleans()):
        text += data.draw(st.lists(st.sampled_from(["", "  ", "# note", "#,"]), max_size=2))
        text.append(",".join(f"q{k + 1}" for k in range(values.shape[1])))
    filler = st.lists(st.sampled_from(["", " ", "# a, b", "\t#x"]), max_size=2)
    for line in lines:
        text += data.draw(filler)
        text.append(line)
        numbers.append(len(text))
    text += data.draw(filler)
    end = data.draw(st.sampled_from(["\n", "\r\n"]))
    path.write_bytes((end.join(text) + end).encode())
    return numbers


FORMATS_TO_TEST = [".npy", ".npz", ".csv", ".parquet"]


@pytest.mark.parametrize("suffix", FORMATS_TO_TEST)
@settings(max_examples=25)
@given(data=st.data())
def test_every_row_in_is_a_row_out_at_its_index(tmp_path_factory, suffix, data):
    """Property (issue 19): whatever the format, header, comments, blank lines and chunk
    size, the reader gives exactly the rows written, in order, and a NaN or a
    non-number sits in the row it was written in (at its file line for CSV)."""
    count = data.draw(st.integers(0, 30))
    width = data.draw(st.integers(1, 4))
    values = np.random.default_rng(count * 10 + width).normal(size=(count, width))
    bad = data.draw(st.integers(0, count - 1)) if count else None
    if bad is not None:
        values[bad, data.draw(st.integers(0, width - 1))] = np.nan
    path = tmp_path_factory.mktemp("rows") / f"q{suffix}"
    numbers = write_rows(path, values, data)
    reader, chunks = read_all(path, width, data.draw(st.integers(1, 12)))
    read = np.concatenate([c.values for c in chunks]) if chunks else np.empty((0, width))
    assert reader.rows == len(read) == count
    assert [c.start for c in chunks] == list(np.cumsum([0] + [len(c.values) for c in chunks]))[
        :len(chunks)]
    assert_array_equal(read, values)
    if numbers is not None:
        assert [line for c in chunks for line in c.lines] == numbers
    if bad is not None:
        assert np.flatnonzero(np.isnan(read).any(axis=1)).tolist() == [bad]


@settings(max_examples=60)
@given(
    text=st.text(
        alphabet=st.sampled_from(list('0123456789.,-+e#"; \t\r\nnaifx_\x00\ufeffé')),
        max_size=120,
    ),
    width=st.integers(1, 4),
)
def test_fuzzed_csv_text_raises_nothing_but_dhkin_errors(tmp_path_factory, text, width):
    """Fuzz (issue 19): any text is rows, bad rows or one DHKinError; rows in = rows out."""
    path = tmp_path_factory.mktemp("fuzz") / "q.csv"
    path.write_bytes(text.encode("utf-8"))
    try:
        reader, chunks = read_all(path, width, 3)
    except DHKinError:
        return
    assert sum(len(c.values) for c in chunks) == reader.rows
    assert all(c.values.shape[1:] == (width,) for c in chunks)


@settings(max_examples=60)
@given(data=st.binary(max_size=200), width=st.integers(1, 4))
def test_fuzzed_csv_bytes_raise_nothing_but_dhkin_errors(tmp_path_factory, data, width):
    """Fuzz (issue 19): any bytes are rows, bad rows or one DHKinError."""
    path = tmp_path_factory.mktemp("fuzz") / "q.csv"
    path.write_bytes(data)
    try:
        reader, chunks = read_all(path, width, 3)
    except DHKinError:
        return
    assert sum(len(c.values) for c in chunks) == reader.rows


@pytest.mark.parametrize("suffix", [".npy", ".npz"])
@settings(max_examples=40)
@given(data=st.binary(max_size=160), keep=st.integers(0, 200))
def test_fuzzed_array_files_raise_nothing_but_dhkin_errors(tmp_path_factory, suffix, data,
                                                           keep):
    """Fuzz: a damaged .npy or .npz (a real one cut short, or random bytes after its
    start) is read or refused with a DHKinError."""
    folder = tmp_path_factory.mktemp("fuzz")
    good = folder / f"good{suffix}"
    (np.save if suffix == ".npy" else np.savez)(good, np.arange(12.0).reshape(6, 2))
    path = folder / f"q{suffix}"
    path.write_bytes(good.read_bytes()[:keep] + data)
    try:
        reader, chunks = read_all(path, 2, 4)
    except DHKinError:
        return
    assert sum(len(c.values) for c in chunks) == reader.rows
