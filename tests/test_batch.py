"""Tests of dhkin.batch: chunked FK, Jacobian and IK over files, bad rows, interruptions."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import dhkin
from dhkin import DHKinError
from dhkin.batch import BadRowsError, most_solutions, run


@pytest.fixture(scope="module")
def puma():
    return dhkin.models.puma560()


@pytest.fixture
def joints(puma):
    return np.random.default_rng(30).uniform(puma.qlim[0], puma.qlim[1], (1_000, 6))


@pytest.mark.parametrize("suffix", [".npy", ".npz", ".csv", ".parquet"])
def test_chunked_fk_equals_one_shot_bit_for_bit(tmp_path, puma, joints, suffix):
    """A file larger than the chunk gives exactly robot.fk of all rows at once."""
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    np.save(tmp_path / "q.npy", joints)
    output = tmp_path / f"T{suffix}"
    chunks = []
    summary = run("fk", puma, tmp_path / "q.npy", output, chunk=300, on_chunk=chunks.append)
    assert chunks == [300, 600, 900, 1000]
    assert summary.rows == 1000
    expected = puma.fk(joints)
    if suffix == ".npy":
        assert_array_equal(np.load(output), expected)
    elif suffix == ".npz":
        assert_array_equal(np.load(output)["T"], expected)
    elif suffix == ".csv":
        table = np.loadtxt(output, delimiter=",", skiprows=1)
        assert_array_equal(table[:, 0], np.arange(1000))
        assert_array_equal(table[:, 1:].reshape(-1, 4, 4), expected)
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(output)
        assert_array_equal(table.column("T14").to_numpy(), expected[:, 0, 3])


def test_chunked_jacobian_equals_one_shot(tmp_path, puma, joints):
    """Jacobians in chunks equal robot.jacobian of the whole input."""
    np.save(tmp_path / "q.npy", joints)
    run("jacobian", puma, tmp_path / "q.npy", tmp_path / "J.npy", chunk=333)
    assert_array_equal(np.load(tmp_path / "J.npy"), puma.jacobian(joints))


def test_bad_rows_stop_the_run_and_leave_no_output(tmp_path, puma, joints):
    """NaN rows are named; without skip_bad there is no output file at all."""
    joints[[5, 700]] = np.nan
    np.save(tmp_path / "q.npy", joints)
    with pytest.raises(BadRowsError, match="row 5: joint 1 is nan") as info:
        run("fk", puma, tmp_path / "q.npy", tmp_path / "T.npy", chunk=100)
    assert list(info.value.rows) == [5]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.npy"]


def test_skip_bad_writes_nan_rows_and_reports_them(tmp_path, puma, joints):
    """With skip_bad, bad rows are NaN in a row-aligned output and listed in the summary."""
    joints[[5, 700]] = np.nan
    np.save(tmp_path / "q.npy", joints)
    summary = run("fk", puma, tmp_path / "q.npy", tmp_path / "T.npy", chunk=100, skip_bad=True)
    poses = np.load(tmp_path / "T.npy")
    assert sorted(summary.bad_rows) == [5, 700]
    assert np.isnan(poses[[5, 700]]).all()
    good = np.setdiff1d(np.arange(1000), [5, 700])
    assert_array_equal(poses[good], puma.fk(joints[good]))


def test_csv_bad_rows_name_their_lines(tmp_path, puma):
    """A short CSV row is reported with its line number."""
    path = tmp_path / "q.csv"
    path.write_text("0,0,0,0,0,0\n0,0,0\n")
    with pytest.raises(BadRowsError, match="row 1: line 2: 3 values, expected 6"):
        run("fk", puma, path, tmp_path / "T.npy")


def test_interrupted_run_leaves_no_complete_looking_file(tmp_path, puma, joints):
    """An interruption mid-run removes the partial output; an old output stays as it was."""
    np.save(tmp_path / "q.npy", joints)
    (tmp_path / "T.npz").write_bytes(b"previous")

    def interrupt(rows):
        if rows >= 400:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run("fk", puma, tmp_path / "q.npy", tmp_path / "T.npz", chunk=200, on_chunk=interrupt)
    assert (tmp_path / "T.npz").read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["T.npz", "q.npy"]


def test_non_rigid_poses_are_bad_rows(tmp_path, puma):
    """IK input rows that are not rigid transforms are reported, not solved."""
    poses = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
    poses[1, 0, 0] = 2.0
    np.save(tmp_path / "T.npy", poses)
    with pytest.raises(BadRowsError, match="row 1: rotation part is not orthonormal"):
        run("ik", puma, tmp_path / "T.npy", tmp_path / "q.npz", nearest=np.zeros(6))


def test_rounded_poses_are_projected_as_robot_ik_does(tmp_path, puma, joints):
    """Poses printed to 6 decimals (|RᵀR − I| ~ 1e-6) are solved, as by robot.ik (its
    pose_tol, default POSE_TOL); with pose_tol=1e-9 they are bad rows that say so."""
    poses = np.round(puma.fk(joints[:5]), 6)
    np.save(tmp_path / "T.npy", poses)
    summary = run("ik", puma, tmp_path / "T.npy", tmp_path / "q.npz")
    assert not summary.bad_rows
    expected = puma.ik(poses)
    with np.load(tmp_path / "q.npz") as out:
        assert_array_equal(out["count"], expected.count)
    with pytest.raises(BadRowsError, match="a larger pose_tol accepts it"):
        run("ik", puma, tmp_path / "T.npy", tmp_path / "q2.npz", pose_tol=1e-9)


def test_chunked_ik_equals_one_shot(tmp_path, puma, joints):
    """Every IK solution in chunks equals robot.ik of the whole batch."""
    poses = puma.fk(joints[:200])
    np.save(tmp_path / "T.npy", poses)
    summary = run("ik", puma, tmp_path / "T.npy", tmp_path / "q.npz", chunk=64)
    expected = puma.ik(poses)
    archive = np.load(tmp_path / "q.npz")
    m = expected.q.shape[1]
    assert_array_equal(archive["count"], expected.count)
    assert_array_equal(archive["valid"][:, :m], expected.valid)
    assert_array_equal(archive["q"][:, :m][expected.valid], expected.q[expected.valid])
    assert not archive["valid"][:, m:].any()
    assert summary.solutions == int(expected.count.sum())
    names = archive["branch_names"]
    first = archive["branch"][0, 0]
    assert tuple(names[first].split("/")) == expected[0].branches[0]
    assert (archive["branch"][~archive["valid"]] == -1).all()


def test_ik_to_csv_writes_branch_labels(tmp_path, puma, joints):
    """CSV outputs spell the branch labels out."""
    poses = puma.fk(joints[:3])
    np.save(tmp_path / "T.npy", poses)
    run("ik", puma, tmp_path / "T.npy", tmp_path / "q.csv", chunk=2)
    header, first = (tmp_path / "q.csv").read_text().splitlines()[:2]
    columns = header.split(",")
    label = first.split(",")[columns.index("branch1")]
    assert tuple(label.split("/")) == puma.ik(poses[0]).branches[0]


def test_ik_nearest_keeps_one_solution(tmp_path, puma, joints):
    """With nearest, each pose gets the solution nearest to the given joints."""
    poses = puma.fk(joints[:50])
    np.save(tmp_path / "T.npy", poses)
    run("ik", puma, tmp_path / "T.npy", tmp_path / "q.npz", nearest=joints[0], chunk=16)
    archive = np.load(tmp_path / "q.npz")
    assert archive["found"].all()
    assert_array_equal(archive["q"], puma.ik(poses).nearest(joints[0]))


def test_bad_arguments(tmp_path, puma):
    """A zero chunk size and a wrong-length nearest are rejected up front."""
    np.save(tmp_path / "q.npy", np.zeros((2, 6)))
    with pytest.raises(DHKinError, match="positive number of rows"):
        run("fk", puma, tmp_path / "q.npy", tmp_path / "T.npy", chunk=0)
    with pytest.raises(DHKinError, match="`nearest` must have 6 joint values"):
        run("ik", puma, tmp_path / "q.npy", tmp_path / "T.npy", nearest=[0, 0])


@pytest.mark.parametrize("name", ["puma560", "ur5", "stanford", "scara", "cylindrical",
                                  "spherical_wrist", "cylindrical_wrist", "jaco"])
def test_most_solutions_bounds_every_result(name):
    """The output's m is never below the solutions robot.ik returns for a pose."""
    robot = dhkin.models.get(name)
    rng = np.random.default_rng(31)
    low = np.where(np.isfinite(robot.qlim[0]), robot.qlim[0], -np.pi)
    high = np.where(np.isfinite(robot.qlim[1]), robot.qlim[1], np.pi)
    result = robot.ik(robot.fk(rng.uniform(low, high, (100, robot.n))))
    assert int(result.count.max()) <= most_solutions(robot, {})


# ----------------------------------------------------------------- issue 19: every row counted

import os  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import textwrap  # noqa: E402
from pathlib import Path  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tests.test_batch_io import write_rows  # noqa: E402


def csv_text(rows):
    return "".join(",".join(repr(v) for v in row) + "\n" for row in np.asarray(rows).tolist())


def test_headerless_csv_with_a_malformed_first_row_loses_no_row(tmp_path, puma, joints):
    """Issue 19: 50 rows in, a bad first row: an error naming row 0 (line 1) and no output;
    with skip_bad 50 rows out, row 0 NaN (it was taken as a header: 49 rows, exit 0)."""
    text = csv_text(joints[:50]).split("\n")
    text[0] = "0.1,0.2,x,0.4,0.5,0.6"
    (tmp_path / "q.csv").write_text("\n".join(text))
    with pytest.raises(BadRowsError, match="row 0: line 1: not a number") as info:
        run("fk", puma, tmp_path / "q.csv", tmp_path / "T.npy")
    assert list(info.value.rows) == [0]
    assert not (tmp_path / "T.npy").exists()
    summary = run("fk", puma, tmp_path / "q.csv", tmp_path / "T.npy", skip_bad=True)
    poses = np.load(tmp_path / "T.npy")
    assert (summary.rows, len(poses), list(summary.bad_rows)) == (50, 50, [0])
    assert np.isnan(poses[0]).all()
    assert_array_equal(poses[1:], puma.fk(joints[1:50]))


def test_comment_lines_shift_no_row_number(tmp_path, puma, joints):
    """Issue 19: with '#' lines, a NaN in data row 8 is reported as row 8 (at its file
    line), and a .npy output gets every row (it failed at commit: "10 of 11 rows")."""
    q = joints[:11].copy()
    q[8, 0] = np.nan
    lines = csv_text(q).splitlines()
    text = ["# joints of the test", *lines[:5], "# half way, a comment", *lines[5:]]
    (tmp_path / "q.csv").write_text("\n".join(text) + "\n")
    with pytest.raises(BadRowsError, match="row 8: line 11: joint 1 is nan"):
        run("fk", puma, tmp_path / "q.csv", tmp_path / "T.npy", chunk=4)
    summary = run("fk", puma, tmp_path / "q.csv", tmp_path / "T.npy", chunk=4, skip_bad=True)
    assert summary.bad_rows == {8: "line 11: joint 1 is nan"}
    assert text[10] == lines[8]
    poses = np.load(tmp_path / "T.npy")
    assert len(poses) == 11
    assert_array_equal(np.flatnonzero(np.isnan(poses).any(axis=(1, 2))), [8])


def test_blank_first_line_keeps_the_header_a_header(tmp_path, puma, joints):
    """Issue 19: a blank first line before the header gives N rows out, aligned with the
    input (the header was data row 0: N + 1 rows, misaligned)."""
    header = ",".join(f"q{k}" for k in range(1, 7))
    (tmp_path / "q.csv").write_text("\n" + header + "\n" + csv_text(joints[:20]))
    summary = run("fk", puma, tmp_path / "q.csv", tmp_path / "T.csv", skip_bad=True)
    assert (summary.rows, summary.bad_rows) == (20, {})
    table = np.loadtxt(tmp_path / "T.csv", delimiter=",", skiprows=1)
    assert_array_equal(table[:, 0], np.arange(20))
    assert_array_equal(table[:, 1:].reshape(-1, 4, 4), puma.fk(joints[:20]))


@pytest.mark.parametrize("kind", ["semicolons", "quoted"])
def test_semicolon_and_quoted_csv_lose_no_first_row(tmp_path, puma, joints, kind):
    """Issue 19: a semicolon CSV is a named error before any output; a quoted one keeps
    its first row (both lost it as a "header")."""
    text = csv_text(joints[:10])
    if kind == "semicolons":
        (tmp_path / "q.csv").write_text(text.replace(",", ";"))
        with pytest.raises(DHKinError, match=r"q\.csv line 1: values separated by semicolons"):
            run("fk", puma, tmp_path / "q.csv", tmp_path / "T.npy", skip_bad=True)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["q.csv"]
        return
    quoted = "\n".join(",".join(f'"{v}"' for v in line.split(",")) for line in text.split())
    (tmp_path / "q.csv").write_text(quoted + "\n")
    summary = run("fk", puma, tmp_path / "q.csv", tmp_path / "T.npy")
    assert summary.rows == 10
    assert_array_equal(np.load(tmp_path / "T.npy"), puma.fk(joints[:10]))


def test_parquet_timestamps_are_not_joint_values(tmp_path, puma, joints):
    """Issue 19: a timestamp column is a named error, not joint values in nanoseconds."""
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    columns = {f"q{k + 1}": joints[:5, k] for k in range(5)}
    columns["when"] = pa.array(np.arange(5).astype("datetime64[ns]"))
    pq.write_table(pa.table(columns), tmp_path / "q.parquet")
    with pytest.raises(DHKinError, match="column 'when' holds timestamp"):
        run("fk", puma, tmp_path / "q.parquet", tmp_path / "T.npy")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.parquet"]


def test_degrees_apply_to_revolute_joint_values_of_fk_and_jacobian_rows(tmp_path, joints):
    """degrees=True reads revolute values of the rows in degrees, prismatic in metres."""
    stanford = dhkin.models.stanford()
    q = joints[:40].copy()
    q[:, 2] = np.abs(q[:, 2])  # the prismatic d3
    shown = np.where(np.array(list(stanford.kinds)) == "R", np.degrees(q), q)
    np.save(tmp_path / "q.npy", shown)
    run("fk", stanford, tmp_path / "q.npy", tmp_path / "T.npy", degrees=True, chunk=16)
    assert_allclose(np.load(tmp_path / "T.npy"), stanford.fk(q), rtol=0, atol=1e-12)
    run("jacobian", stanford, tmp_path / "q.npy", tmp_path / "J.npy", degrees=True)
    assert_allclose(np.load(tmp_path / "J.npy"), stanford.jacobian(q), rtol=0, atol=1e-12)
    run("fk", stanford, tmp_path / "q.npy", tmp_path / "T.npy")
    assert not np.allclose(np.load(tmp_path / "T.npy"), stanford.fk(q))


def test_degrees_are_refused_for_ik(tmp_path, puma):
    """ik rows are poses: degrees=True is a named error, not silently ignored."""
    np.save(tmp_path / "T.npy", np.eye(4).reshape(1, 16))
    with pytest.raises(DHKinError, match="`degrees` applies to the joint values of fk"):
        run("ik", puma, tmp_path / "T.npy", tmp_path / "q.npz", degrees=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["T.npy"]


@pytest.mark.parametrize(
    ("job", "options", "message"),
    [("fk", {"foo": 1}, "unknown option.*for the fk job: foo"),
     ("jacobian", {"method": "numeric"}, "for the jacobian job: method"),
     ("ik", {"foo": 1}, r"unknown option\(s\) for the ik job: foo \(known: .*method"),
     ("ik", {"q_nera": [0] * 6}, "for the ik job: q_nera"),
     ("solve", {}, "`job` must be one of fk, jacobian, ik, got 'solve'")],
)
def test_unknown_options_are_named_errors(tmp_path, puma, job, options, message):
    """Issue 19: batch.run(..., foo=1) is a named error (it was ignored), before output."""
    np.save(tmp_path / "in.npy", np.zeros((2, 16 if job == "ik" else 6)))
    with pytest.raises(DHKinError, match=message):
        run(job, puma, tmp_path / "in.npy", tmp_path / "out.npz", **options)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.npy"]


def test_known_ik_options_are_passed_on(tmp_path, puma, joints):
    """The options of robot.ik and of the numerical solver are accepted."""
    poses = puma.fk(joints[:3])
    np.save(tmp_path / "T.npy", poses.reshape(3, 16))
    run("ik", puma, tmp_path / "T.npy", tmp_path / "q.npz", method="numeric", solutions=1,
        seed=3, q_near=joints[0], limits=False)
    solutions = np.load(tmp_path / "q.npz")["q"][:, 0]
    assert_allclose(puma.fk(solutions), poses, atol=1e-8)


CHILD = textwrap.dedent("""
    import sys, time
    import dhkin
    from dhkin.batch import run

    def on_chunk(rows):
        print(rows, flush=True)
        time.sleep(0.1)

    run("fk", dhkin.models.puma560(), sys.argv[1], sys.argv[2], chunk=100,
        on_chunk=on_chunk, progress=False)
""")


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_sigterm_mid_run_removes_the_temporary_files(tmp_path, joints, suffix):
    """Issue 19: SIGTERM during a run exits 143 and leaves no temporary file and the old
    output as it was, as Ctrl-C does."""
    np.save(tmp_path / "q.npy", joints)
    output = tmp_path / f"T{suffix}"
    output.write_text("previous")
    source = str(Path(dhkin.__file__).parents[1])  # this tree's dhkin, not an installed one
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tmp_path / "q.npy"), str(output)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": source},
    )
    try:
        assert child.stdout.readline().strip() == "100"  # the first chunk is written
        child.send_signal(signal.SIGTERM)
        _, err = child.communicate(timeout=60)
    finally:
        child.kill()
    assert child.returncode == 128 + signal.SIGTERM, err
    assert output.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["T" + suffix, "q.npy"]


def test_sigterm_handler_is_restored_after_a_run(tmp_path, puma, joints):
    """run() installs its SIGTERM handler only while it runs."""
    np.save(tmp_path / "q.npy", joints[:10])
    before = signal.getsignal(signal.SIGTERM)
    seen = []
    run("fk", puma, tmp_path / "q.npy", tmp_path / "T.npy",
        on_chunk=lambda rows: seen.append(signal.getsignal(signal.SIGTERM)))
    assert signal.getsignal(signal.SIGTERM) == before
    if before is signal.SIG_DFL:
        assert seen
        assert seen[0] is not signal.SIG_DFL


PLANAR = dhkin.models.planar_elbow()


@pytest.mark.parametrize("suffix", [".npy", ".npz", ".csv", ".parquet"])
@settings(max_examples=20)
@given(data=st.data())
def test_rows_in_equal_rows_out_and_bad_rows_are_named_where_they_are(
    tmp_path_factory, suffix, data
):
    """Property (issue 19), every input format: with skip_bad, the output has one row per
    input row, aligned, and the bad rows reported are exactly the rows holding the bad
    values (with their file line for CSV, whose header, comments and blank lines vary)."""
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")

    count = data.draw(st.integers(1, 25))
    q = np.random.default_rng(count).uniform(-3, 3, (count, 2))
    bad = sorted(data.draw(st.sets(st.integers(0, count - 1), max_size=3)))
    q[bad, data.draw(st.integers(0, 1))] = np.inf
    folder = tmp_path_factory.mktemp("rows")
    lines = write_rows(folder / f"q{suffix}", q, data)
    summary = run("fk", PLANAR, folder / f"q{suffix}", folder / "T.npy", skip_bad=True,
                  chunk=data.draw(st.integers(1, 10)))
    poses = np.load(folder / "T.npy")
    assert summary.rows == len(poses) == count
    assert sorted(summary.bad_rows) == bad
    for row in bad:
        where = f"line {lines[row]}: " if lines is not None else ""
        assert summary.bad_rows[row].startswith(where + "joint")
    good = np.setdiff1d(np.arange(count), bad)
    assert_array_equal(poses[good], PLANAR.fk(q[good]))
    assert np.isnan(poses[bad]).all()
