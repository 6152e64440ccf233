"""Tests of dhkin.cli: the command-line tool (issue 2, part 6, and the later commands)."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import dhkin
from dhkin.cli import main

EXAMPLES = Path(__file__).parents[1] / "examples"
PUMA_Q = [0.0, 0.3, -0.2, 0.0, 0.5, 0.0]


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    """``main(args)`` with its exit code, stdout and stderr."""
    code = main([str(arg) for arg in args])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *args: object) -> dict:
    """``main([*args, "--json"])``, which must succeed, parsed."""
    code, out, err = run(capsys, *args, "--json")
    assert (code, err) == (0, "")
    return json.loads(out)


def assert_one_line_error(err: str, *fragments: str) -> None:
    """stderr holds exactly one line, an error that mentions every fragment, no traceback."""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "error:" in lines[0]
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0]


# ---------------------------------------------------------------------- fk


def test_readme_quick_start_prints_the_puma_pose(capsys: pytest.CaptureFixture[str]) -> None:
    """`dhkin fk puma560 --q 0 0.3 -0.2 0 0.5 0` exits 0 and prints fk's position."""
    code, out, err = run(capsys, "fk", "puma560", "--q", *PUMA_Q)
    assert (code, err) == (0, "")
    T = dhkin.models.puma560().fk(PUMA_Q)
    for value in T[:3, 3]:
        assert f"{value:.6f}" in out
    assert "zyz [rad]" in out


def test_fk_json_pose_equals_robot_fk(capsys: pytest.CaptureFixture[str]) -> None:
    """--json prints q, the pose, xyz and ZYZ angles; the pose is robot.fk(q) exactly."""
    data = run_json(capsys, "fk", "puma560", "--q", *PUMA_Q)
    robot = dhkin.models.puma560()
    T = robot.fk(PUMA_Q)
    assert np.array_equal(data["pose"], T)
    assert data["q"] == PUMA_Q
    assert np.array_equal(data["xyz"], T[:3, 3])
    assert_allclose(dhkin.transforms.rotation_from_zyz(*data["zyz"]), T[:3, :3], atol=1e-12)
    assert data["frames"] is None


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.floats(-10, 10), min_size=6, max_size=6))
def test_fk_json_matches_fk_for_any_q(capsys: pytest.CaptureFixture[str], q: list[float]) -> None:
    """For any joint values, the printed pose is robot.fk(q) bit for bit (floats as repr)."""
    data = run_json(capsys, "fk", "stanford", "--q", *(repr(x) for x in q))
    assert np.array_equal(data["pose"], dhkin.models.stanford().fk(q))


def test_fk_degrees_convert_revolute_joints_only(capsys: pytest.CaptureFixture[str]) -> None:
    """--deg reads revolute joints in degrees and leaves the prismatic joint in metres."""
    data = run_json(capsys, "fk", "stanford", "--deg", "--q", 90, -45, 0.3, 30, 60, 0)
    q = np.array([np.pi / 2, -np.pi / 4, 0.3, np.pi / 6, np.pi / 3, 0.0])
    assert_allclose(data["q"], q, rtol=1e-15, atol=0)
    assert_allclose(data["pose"], dhkin.models.stanford().fk(q), atol=1e-15)
    code, out, _ = run(capsys, "fk", "stanford", "--deg", "--q", 90, -45, 0.3, 30, 60, 0)
    assert code == 0
    assert "q = [90, -45, 0.3, 30, 60, 0] (deg, m)" in out
    assert "zyz [deg]" in out


def test_fk_frames_are_every_frame(capsys: pytest.CaptureFixture[str]) -> None:
    """--frames adds frames 0..n, as robot.fk_all gives them; the text lists them all."""
    robot = dhkin.models.scara()
    q = [0.2, -0.4, 0.1, 0.3]
    data = run_json(capsys, "fk", "scara", "--frames", "--q", *q)
    assert np.array_equal(data["frames"], robot.fk_all(q))
    code, out, _ = run(capsys, "fk", "scara", "--frames", "--q", *q)
    assert code == 0
    assert [line.split()[0] for line in out.splitlines() if line.split()[:1] in (
        ["0"], ["1"], ["2"], ["3"], ["4"], ["tool"])] == ["0", "1", "2", "3", "4", "tool"]


def test_fk_reads_robot_files(capsys: pytest.CaptureFixture[str]) -> None:
    """ROBOT may be a robot file; its fk is that of the robot the file holds."""
    path = EXAMPLES / "planar_elbow.toml"
    data = run_json(capsys, "fk", path, "--q", 0.5, -1.0)
    assert np.array_equal(data["pose"], dhkin.load(path).fk([0.5, -1.0]))


def test_comma_and_equals_forms_of_joint_values(capsys: pytest.CaptureFixture[str]) -> None:
    """--q=0.5,-1 is the same as --q 0.5 -1."""
    first = run_json(capsys, "fk", "planar_elbow", "--q=0.5,-1")
    second = run_json(capsys, "fk", "planar_elbow", "--q", "0.5", "-1")
    assert first == second


def test_named_configurations_of_models(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """--q qr takes the model's named configuration; robots of other names have none."""
    qr = dhkin.models.configurations("puma560")["qr"]
    data = run_json(capsys, "fk", "puma560", "--q", "qr")
    assert np.array_equal(data["q"], qr)
    assert np.array_equal(data["pose"], dhkin.models.puma560().fk(qr))
    code, _, err = run(capsys, "fk", "puma560", "--q", "qx")
    assert code == 2
    assert_one_line_error(err, "no configuration 'qx'", "qr")
    path = tmp_path / "custom.toml"
    dhkin.save(dhkin.models.puma560().replace(name="custom"), path)
    code, _, err = run(capsys, "fk", path, "--q", "qr")
    assert code == 2
    assert_one_line_error(err, "--q", "belong to built-in models")


# ---------------------------------------------------------------------- bad arguments


@pytest.mark.parametrize(("args", "code", "fragments"), [
    (["fk", "puma560", "--q", 0, 0.3], 2, ["--q", "takes 6 values", "got 2"]),
    (["fk", "puma560"], 2, ["--q"]),
    (["fk", "puma560", "--q"], 2, ["--q"]),
    (["fk", "puma560", "--q", "1", "zero"], 2, ["zero"]),
    (["fk", EXAMPLES / "scara.toml", "--q", "qr"], 2, ["--q", "no configuration 'qr'"]),
    (["fk", "puma56", "--q", *PUMA_Q], 2, ["puma56", "did you mean 'puma560'"]),
    (["fk", "no_such_file.toml", "--q", 0], 2, ["no_such_file.toml", "not found"]),
    (["fk", "puma560", "--q", *PUMA_Q, "--bogus"], 2, ["--bogus"]),
    (["flyaway", "puma560"], 2, ["flyaway"]),
    (["ik", "puma560", "--pose", *range(15)], 2, ["--pose", "takes 16 numbers, got 15"]),
    (["ik", "puma560", "--pose", *([2.0] * 16)], 1, ["--pose"]),
    (["ik", "puma560"], 2, ["exactly one of --pose"]),
    (["ik", "puma560", "--xyz", 1, 2, 3, "--from-q", *PUMA_Q], 2, ["exactly one of --pose"]),
    (["ik", "puma560", "--xyz", 1, 2], 2, ["--xyz", "takes 3 numbers"]),
    (["ik", "puma560", "--from-q", *PUMA_Q, "--method", "magic"], 2, ["--method", "magic"]),
    (["show", "planar_elbow", "--set", "a9=1"], 2, ["--set", "a9"]),
    (["show", "planar_elbow", "--set", "a1"], 2, ["--set", "NAME=NUMBER"]),
    (["show", EXAMPLES / "scara.toml", "--set", "a1=1"], 2, ["--set", "built-in models"]),
    (["symbolic", "planar_elbow", "--entry", "r14"], 2, ["--entry", "r14"]),
])
def test_bad_arguments_exit_non_zero_with_one_line(
    capsys: pytest.CaptureFixture[str], args: list[object], code: int, fragments: list[str]
) -> None:
    """A bad command line prints one error line on stderr: exit 2 (usage) or 1 (kinematics)."""
    got, out, err = run(capsys, *args)
    assert got == code
    assert_one_line_error(err, *fragments)
    assert "Traceback" not in out


def test_bad_robot_file_exits_1_naming_the_field(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A malformed robot file is a definition error: exit 1 and the file's message."""
    path = tmp_path / "bad.toml"
    path.write_text('[[joint]]\ntype = "revolute"\nalpha = "ninety"\n')
    code, _, err = run(capsys, "show", path)
    assert code == 1
    assert_one_line_error(err, "bad.toml: joint 1: field 'alpha' must be a number")


def test_internal_errors_are_one_line_too(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """An unexpected exception in the library prints one line and exits 1, no traceback."""
    def broken(self: object, q: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(dhkin.Robot, "fk", broken)
    code, _, err = run(capsys, "fk", "planar_elbow", "--q", 0, 0)
    assert code == 1
    assert_one_line_error(err, "internal error", "RuntimeError", "boom")


def test_missing_library_parts_say_so(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A command whose library module cannot be imported names it in one line, exit 1."""
    monkeypatch.setitem(sys.modules, "dhkin.symbolic", None)
    code, _, err = run(capsys, "symbolic", "planar_elbow")
    assert code == 1
    assert_one_line_error(err, "dhkin.symbolic is not available")


def test_help_and_version_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    """--help (and no arguments at all) print the commands; --version prints the version."""
    for args in ([], ["--help"]):
        code, out, _ = run(capsys, *args)
        assert code == 0
        for command in ("models", "show", "fk", "ik", "jacobian", "symbolic", "urdf", "plot",
                        "view", "bench", "batch"):
            assert command in out
    code, out, _ = run(capsys, "--version")
    assert (code, out.strip()) == (0, f"dhkin, version {dhkin.__version__}")


# ---------------------------------------------------------------------- ik


def test_ik_from_q_returns_solutions_reaching_the_pose(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """ik --from-q prints solutions whose fk is the pose, the given q among them."""
    q = [0.4, 0.9]
    robot = dhkin.models.planar_elbow()
    data = run_json(capsys, "ik", "planar_elbow", "--from-q", *q, "--near", *q)
    assert np.array_equal(data["pose"], robot.fk(q))
    assert data["count"] == len(data["solutions"]) >= 1
    solutions = np.array([solution["q"] for solution in data["solutions"]])
    assert_allclose(robot.fk(solutions), np.broadcast_to(robot.fk(q), (len(solutions), 4, 4)),
                    atol=1e-9)
    assert_allclose(solutions[0], q, atol=1e-9)
    assert all(isinstance(solution["branch"], list) for solution in data["solutions"])
    assert all(solution["error"] < 1e-9 for solution in data["solutions"])


def test_ik_arm_angle_gives_every_solution_of_the_iiwa_at_that_angle(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Issue 18: ik iiwa14 --arm-angle PSI lists the solutions at ψ (rad, or deg with --deg);
    each reaches the pose and has that arm angle; a 6-joint arm exits 1 in one line."""
    from dhkin.ik.srs import arm_angle

    robot = dhkin.models.iiwa14()
    q = [0.3, 0.5, -0.4, 1.2, 0.2, -0.7, 0.1]
    data = run_json(capsys, "ik", "iiwa14", "--from-q", *q, "--arm-angle", 0.5, "--no-limits")
    assert data["count"] == len(data["solutions"]) == 8
    assert data["arm_angle"] == 0.5
    solutions = np.array([solution["q"] for solution in data["solutions"]])
    assert_allclose(robot.fk(solutions), np.broadcast_to(robot.fk(q), (8, 4, 4)), atol=1e-10)
    assert_allclose(arm_angle(robot, solutions), 0.5, atol=1e-10)
    degrees = run_json(capsys, "ik", "iiwa14", "--deg", "--from-q", *np.degrees(q),
                       "--arm-angle", 30, "--no-limits")
    assert_allclose(degrees["arm_angle"], np.radians(30.0), atol=1e-15)
    assert_allclose(arm_angle(robot, np.array([s["q"] for s in degrees["solutions"]])),
                    np.radians(30.0), atol=1e-10)
    code, _, err = run(capsys, "ik", "puma560", "--from-q", 0, 0, 0, 0, 0, 0,
                       "--arm-angle", 0.5)
    assert code == 1
    assert_one_line_error(err, "not an S-R-S arm")


def test_ik_pose_and_xyz_forms_give_the_same_target(capsys: pytest.CaptureFixture[str]) -> None:
    """--pose (16 numbers) and --xyz/--zyz describe the target the solver receives."""
    robot = dhkin.models.planar_elbow()
    T = robot.fk([0.3, 0.8])
    angles = dhkin.transforms.zyz_from_rotation(T[:3, :3]).angles[0]
    by_pose = run_json(capsys, "ik", "planar_elbow", "--pose", *T.ravel())
    by_xyz = run_json(capsys, "ik", "planar_elbow", "--xyz", *T[:3, 3], "--zyz", *angles)
    assert np.array_equal(by_pose["pose"], T)
    assert_allclose(by_xyz["pose"], T, atol=1e-12)
    assert by_pose["count"] == by_xyz["count"] >= 1


def test_ik_text_lists_branches_errors_and_limits(capsys: pytest.CaptureFixture[str]) -> None:
    """The text output has one row per solution with its pose error and limit check."""
    code, out, err = run(capsys, "ik", "planar_elbow", "--deg", "--from-q", 20, 50)
    assert (code, err) == (0, "")
    assert "q1 [deg]" in out
    assert "pose error" in out
    assert "within limits" in out
    assert "50" in out


def test_unreachable_pose_prints_the_reason_and_exits_1(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Poses the planar arm cannot take (turned tool, out of reach) exit 1 with the reason."""
    code, _, err = run(capsys, "ik", "planar_elbow", "--xyz", 0.6, 0.2, 0)
    assert code == 1
    assert_one_line_error(err, "no solution")
    code, _, err = run(capsys, "ik", "planar_elbow", "--xyz", 5, 0, 0)  # beyond a1 + a2
    assert code == 1
    assert_one_line_error(err, "no solution")


def test_empty_result_reason_reaches_stderr_and_json(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """An empty IKResult prints its reason as the one error line; --json still prints the result."""
    from dhkin.ik.result import IKResult

    def nothing(self: object, T: object, **options: object) -> IKResult:
        return IKResult(np.zeros((0, 2)), method="test", reason="the wrist is 1.23 m away")

    monkeypatch.setattr(dhkin.Robot, "ik", nothing)
    code, out, err = run(capsys, "ik", "planar_elbow", "--from-q", 0, 0, "--json")
    assert code == 1
    assert_one_line_error(err, "no solution: the wrist is 1.23 m away")
    data = json.loads(out)
    assert (data["count"], data["solutions"], data["reason"]) == (
        0, [], "the wrist is 1.23 m away")


# ---------------------------------------------------------------------- other commands


def test_jacobian_json_equals_robot_jacobian(capsys: pytest.CaptureFixture[str]) -> None:
    """jacobian --json gives robot.jacobian(q) and the manipulability of q."""
    robot = dhkin.models.puma560()
    data = run_json(capsys, "jacobian", "puma560", "--q", *PUMA_Q)
    assert np.array_equal(data["jacobian"], robot.jacobian(PUMA_Q))
    J = robot.jacobian(PUMA_Q)
    assert_allclose(data["manipulability"], np.sqrt(np.linalg.det(J @ J.T)), rtol=1e-9)
    assert (data["rank"], data["singular"]) == (6, False)
    code, out, _ = run(capsys, "jacobian", "puma560", "--q", *PUMA_Q)
    assert code == 0
    assert "manipulability" in out
    assert "ωz" in out
    assert "regular: rank 6 of 6" in out


def test_jacobian_reports_the_wrist_singularity(capsys: pytest.CaptureFixture[str]) -> None:
    """At θ5 = 0 the spherical wrist loses a rotation: joints 4 and 6 turn about one axis."""
    data = run_json(capsys, "jacobian", "articulated", "--q", 0.1, 0.5, -0.3, 0.2, 0, 0.4)
    assert (data["rank"], data["singular"]) == (5, True)
    assert {4, 6} <= set(data["coupled_joints"])
    assert data["manipulability"] < 1e-12


def test_show_prints_the_table_and_the_robot_file(capsys: pytest.CaptureFixture[str]) -> None:
    """show prints the DH table with starred variables; --json/--toml are loadable files."""
    robot = dhkin.models.stanford()
    code, out, _ = run(capsys, "show", "stanford", "--deg")
    assert code == 0
    assert "q3*" in out
    assert "α_i [deg]" in out
    assert "-90" in out
    _, text, _ = run(capsys, "show", "stanford", "--json")
    assert dhkin.files.loads(text, "json") == robot
    _, text, _ = run(capsys, "show", "stanford", "--toml")
    assert dhkin.files.loads(text) == robot


def test_set_changes_model_constants(capsys: pytest.CaptureFixture[str]) -> None:
    """--set a1=2 builds the model with that constant (models.get(name, a1=2))."""
    _, text, _ = run(capsys, "show", "planar_elbow", "--set", "a1=2", "--json")
    assert dhkin.files.loads(text, "json") == dhkin.models.get("planar_elbow", a1=2.0)


def test_models_lists_every_built_in_robot(capsys: pytest.CaptureFixture[str]) -> None:
    """models lists each of dhkin.models.names() with its joints and DOF."""
    rows = run_json(capsys, "models")
    assert [row["name"] for row in rows] == list(dhkin.models.names())
    for row in rows:
        robot = dhkin.models.get(row["name"])
        assert (row["joints"], row["dof"], row["convention"]) == (
            robot.kinds, robot.n, str(robot.convention))
    code, out, _ = run(capsys, "models")
    assert code == 0
    assert "Table 3.5" in out


def test_symbolic_prints_the_seed_entries(capsys: pytest.CaptureFixture[str]) -> None:
    """symbolic --symbols --entry dx of the planar arm is a1 c1 + a2 c12 (3.26)."""
    code, out, _ = run(capsys, "symbolic", "planar_elbow", "--symbols", "--entry", "dx")
    assert (code, out.strip()) == (0, "dx = a1 c1 + a2 c12")
    data = run_json(capsys, "symbolic", "planar_elbow", "--symbols")
    assert data["entries"]["dy"] == "a1 s1 + a2 s12"
    assert list(data["entries"])[:3] == ["r11", "r21", "r31"]  # the seed's order, (3.43)
    code, out, _ = run(capsys, "symbolic", "planar_elbow", "--symbols", "--latex")
    assert code == 0
    assert "c_{12}" in out


def test_urdf_import_round_trips_through_a_robot_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """urdf FILE --out prints the DH table and saves a robot with the URDF's fk."""
    robot = dhkin.models.puma560()
    urdf = tmp_path / "arm.urdf"
    dhkin.urdf.to_urdf(robot, urdf)
    out_file = tmp_path / "arm.toml"
    code, out, err = run(capsys, "urdf", urdf, "--out", out_file)
    assert (code, err) == (0, "")
    assert "q1*" in out
    assert "frame 0" in out
    imported = dhkin.load(out_file)
    q = np.random.default_rng(5).uniform(-1, 1, (10, 6))
    assert_allclose(imported.fk(q), robot.fk(q), atol=1e-9)


def test_plot_and_view_write_their_files(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """plot saves a PNG, view an offline HTML page."""
    image = tmp_path / "arm.png"
    code, _, err = run(capsys, "plot", "planar_elbow", "--q", 0.3, 0.6, "-o", image)
    assert (code, err) == (0, "")
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = tmp_path / "arm.html"
    code, _, err = run(capsys, "view", "planar_elbow", "--q", 0.3, 0.6, "-o", page)
    assert (code, err) == (0, "")
    assert "window.dhkin" in page.read_text(encoding="utf-8")


def test_view_path_embeds_a_joint_path_from_npy_or_csv(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Issue 17.6: view --path FILE puts the joint path (NaN rows: no solution) in the page;
    --deg reads its revolute columns in degrees; a bad row is a one-line error."""
    import re

    q = np.array([[0.1, 0.2], [np.nan, np.nan], [0.3, -0.4]])
    np.save(tmp_path / "q.npy", q)
    (tmp_path / "q.csv").write_text("q1,q2\n10,20\nnan,nan\n30,-40\n", encoding="utf-8")
    for name, extra, expected in [("q.npy", (), q), ("q.csv", ("--deg",), np.radians(q * 100))]:
        page = tmp_path / f"{name}.html"
        code, _, err = run(capsys, "view", "planar_elbow", "--path", tmp_path / name, *extra,
                             "-o", page)
        assert (code, err) == (0, ""), err
        match = re.search(r'<script id="dhkin-model" type="application/json">(.*?)</script>',
                          page.read_text(encoding="utf-8"), re.S)
        assert match is not None
        rows = json.loads(match.group(1))["path"]["q"]
        assert rows[1] is None
        assert_allclose([rows[0], rows[2]], expected[[0, 2]], atol=1e-12)
    (tmp_path / "bad.csv").write_text("1,2\n3\n", encoding="utf-8")
    code, _, err = run(capsys, "view", "planar_elbow", "--path", tmp_path / "bad.csv")
    assert code == 1
    assert "row 1" in err
    assert "1 values, expected 2" in err
    assert len(err.strip().splitlines()) == 1


def test_plot_workspace_saves_a_picture(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """plot --workspace saves the reachable-workspace figure."""
    image = tmp_path / "workspace.png"
    code, _, err = run(capsys, "plot", "scara", "--workspace", "--samples", 200, "-o", image)
    assert (code, err) == (0, "")
    assert image.read_bytes()[:4] == b"\x89PNG"


def test_plot_solutions_draws_the_ik_solutions(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """plot --solutions --from-q saves a picture of every solution of that pose."""
    image = tmp_path / "solutions.png"
    code, _, err = run(capsys, "plot", "planar_elbow", "--solutions", "--from-q", 0.3, 0.6,
                       "-o", image)
    assert (code, err) == (0, "")
    assert image.stat().st_size > 0


def test_bench_times_single_and_batch_fk(capsys: pytest.CaptureFixture[str]) -> None:
    """bench --json reports positive times for one configuration and a batch of --n."""
    data = run_json(capsys, "bench", "planar_elbow", "--n", 50)
    assert [row["poses"] for row in data["results"]] == [1, 50, 50]
    assert data["kernel"] in ("numba", "numpy")
    assert all(row["seconds"] > 0 for row in data["results"])
    assert all(row["per_pose_s"] <= row["seconds"] for row in data["results"])


def test_batch_fk_writes_the_poses_of_every_row(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """batch fk ROBOT q.npy -o T.npy writes robot.fk of each row; --json reports the run."""
    robot = dhkin.models.puma560()
    q = np.random.default_rng(11).uniform(-1, 1, (25, 6))
    source, target = tmp_path / "q.npy", tmp_path / "T.npy"
    np.save(source, q)
    data = run_json(capsys, "batch", "fk", "puma560", source, "-o", target, "--chunk", 10,
                    "--no-progress")
    assert (data["rows"], data["bad_rows"], data["output"]) == (25, {}, str(target))
    assert_allclose(np.load(target).reshape(25, 4, 4), robot.fk(q), rtol=0, atol=1e-15)


def test_batch_ik_near_keeps_one_solution_per_pose(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """batch ik --nearest writes one solution per pose, each reaching its pose."""
    robot = dhkin.models.planar_elbow()
    q = np.random.default_rng(12).uniform(-1, 1, (8, 2))
    source, target = tmp_path / "poses.npy", tmp_path / "q.npz"
    np.save(source, robot.fk(q).reshape(8, 16))
    code, out, err = run(capsys, "batch", "ik", "planar_elbow", source, "-o", target,
                         "--nearest", 0, 0, "--no-progress")
    assert (code, err) == (0, "")
    assert "8 rows" in out
    solutions = np.load(target)["q"]
    assert_allclose(robot.fk(solutions), robot.fk(q), atol=1e-9)


# ---------------------------------------------------------------------- real inputs (issue 14)


def _fk_text_poses(out: str) -> tuple[list[float], list[float]]:
    """The 6-decimal matrix table and the exact '--pose' line of `dhkin fk` text output."""
    lines = out.splitlines()
    start = lines.index("pose of the tool in the world:") + 1
    table = [float(word) for line in lines[start:start + 4] for word in line.split()]
    exact = next(line for line in lines if "--pose " in line).split("--pose ", 1)[1]
    return table, [float(word) for word in exact.split()]


@pytest.mark.parametrize("which", ["table", "exact"])
def test_fk_text_output_pasted_into_ik_pose_round_trips(capsys, which) -> None:
    """Issue 14 point 3: the pose `dhkin fk` prints (its 6-decimal table, or its exact line)
    pasted into `dhkin ik --pose` is accepted and gives back the q it came from."""
    q = [0.3, -0.5, 0.4, 0.9, -0.7, 0.2]
    code, out, err = run(capsys, "fk", "ur5", "--q", *q)
    assert (code, err) == (0, "")
    table, exact = _fk_text_poses(out)
    pose = table if which == "table" else exact
    assert len(pose) == 16
    data = run_json(capsys, "ik", "ur5", "--pose", *(repr(x) for x in pose))
    best = min(data["solutions"], key=lambda s: np.abs(np.subtract(s["q"], q)).max())
    assert_allclose(best["q"], q, atol=1e-5 if which == "table" else 1e-12)
    if which == "exact":
        assert np.array_equal(np.reshape(pose, (4, 4)), dhkin.models.ur5().fk(q))
        assert data["pose_defect"] == 0.0
    else:
        assert 1e-9 < data["pose_defect"] < 1e-5
    code, out, err = run(capsys, "ik", "ur5", "--pose", *(repr(x) for x in pose))
    assert code == 0
    assert err == ""
    assert ("nearest rotation" in out) == (which == "table")


def test_ik_pose_beyond_the_bound_names_pose_tol(capsys) -> None:
    """A pose rounded to 3 decimals is refused with a line that names --pose-tol; with
    --pose-tol it is solved and the JSON says by how much it was off."""
    T = np.round(dhkin.models.puma560().fk(PUMA_Q), 3)
    code, _, err = run(capsys, "ik", "puma560", "--pose", *T.ravel())
    assert code == 1
    assert_one_line_error(err, "not orthonormal", "> 1e-05", "--pose-tol")
    data = run_json(capsys, "ik", "puma560", "--pose", *T.ravel(), "--pose-tol", "0.01")
    assert data["count"] >= 1
    assert 1e-5 < data["pose_defect"] < 1e-2
    code, _, err = run(capsys, "ik", "puma560", "--pose", *T.ravel(), "--pose-tol", "-1")
    assert code == 2
    assert "--pose-tol" in err


@pytest.mark.parametrize("option", ["--rpy", "--quat", "--axis-angle"])
def test_orientation_options_give_the_pose_of_their_rotation(capsys, option) -> None:
    """--xyz with --rpy / --quat / --axis-angle solves the pose of the rotation of
    dhkin.transforms' conversion (radians, and degrees with --deg for angles)."""
    from dhkin import transforms

    rng = np.random.default_rng(14)
    values = {"--rpy": rng.uniform(-3, 3, 3), "--quat": rng.normal(size=4),
              "--axis-angle": np.append(rng.normal(size=3), 2.5)}[option]
    if option == "--quat":
        values /= np.linalg.norm(values)
    R = {"--rpy": lambda v: transforms.rotation_from_rpy(*v),
         "--quat": transforms.rotation_from_quaternion,
         "--axis-angle": lambda v: transforms.rotation_from_axis_angle(v[:3], v[3])}[option](values)
    xyz = [0.4, 0.1, 0.5]
    data = run_json(capsys, "ik", "puma560", "--no-limits", "--xyz", *xyz, option,
                    *(repr(float(v)) for v in values))
    assert_allclose(data["pose"], transforms.homogeneous(R, xyz), atol=1e-15)
    if option != "--quat":
        shown = np.degrees(values) if option == "--rpy" else np.append(values[:3],
                                                                      np.degrees(values[3]))
        in_degrees = run_json(capsys, "ik", "puma560", "--no-limits", "--deg", "--xyz", *xyz,
                              option, *(repr(float(v)) for v in shown))
        assert_allclose(in_degrees["pose"], data["pose"], atol=1e-12)


def test_orientation_options_bad_input(capsys) -> None:
    """A non-unit quaternion, two orientations and an orientation without --xyz are one-line
    usage errors naming the option."""
    code, _, err = run(capsys, "ik", "puma560", "--xyz", 0.4, 0.1, 0.5, "--quat", 0, 1, 1, 0)
    assert code == 2
    assert_one_line_error(err, "--quat", "norm 1")
    code, _, err = run(capsys, "ik", "puma560", "--xyz", 0.4, 0.1, 0.5, "--rpy", 0, 0, 0,
                       "--zyz", 0, 0, 0)
    assert code == 2
    assert_one_line_error(err, "at most one orientation", "--zyz", "--rpy")
    code, _, err = run(capsys, "ik", "puma560", "--axis-angle", 0, 0, 1, 0.5)
    assert code == 2
    assert_one_line_error(err, "--axis-angle goes with --xyz")
    code, _, err = run(capsys, "ik", "puma560", "--xyz", 0.4, 0.1, 0.5, "--axis-angle", 0, 0, 0,
                       1)
    assert code == 2
    assert_one_line_error(err, "--axis-angle", "non-zero")


def test_ik_help_states_the_conventions(capsys) -> None:
    """--help says the RPY product, the quaternion order and the axis-angle layout."""
    code, out, _ = run(capsys, "ik", "--help")
    text = " ".join(out.split())
    assert code == 0
    for fragment in ("Rz(Y) Ry(P) Rx(R)", "W X Y Z", "scalar first", "X Y Z ANGLE", "--csv",
                     "--pose-tol"):
        assert fragment in text


def test_ik_csv_lists_every_solution(capsys, tmp_path) -> None:
    """--csv: header q1..qn, branch, error, within_limits, one exact row per solution, the
    same as --json; -o writes it to a file; --csv with --json is a usage error."""
    args = ("ik", "puma560", "--from-q", *PUMA_Q)
    data = run_json(capsys, *args)
    code, out, err = run(capsys, *args, "--csv")
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0] == "q1,q2,q3,q4,q5,q6,branch,error,within_limits"
    assert len(lines) == 1 + data["count"]
    for line, solution in zip(lines[1:], data["solutions"]):
        cells = line.split(",")
        assert [float(x) for x in cells[:6]] == solution["q"]
        assert cells[6] == "/".join(solution["branch"])
        assert float(cells[7]) == solution["error"]
        assert cells[8] == ("true" if solution["within_limits"] else "false")
    target = tmp_path / "solutions.csv"
    code, out, _ = run(capsys, *args, "--csv", "-o", target)
    assert code == 0
    assert out == ""
    assert target.read_text() == "\n".join(lines) + "\n"
    code, _, err = run(capsys, *args, "--csv", "--json")
    assert code == 2
    assert "--json" in err
    code, _, err = run(capsys, *args, "-o", target)
    assert code == 2
    assert "--csv" in err


def test_q_in_degrees_without_deg_warns_once_per_joint(capsys) -> None:
    """Issue 14 point 4: --q 10 20 30 40 50 60 without --deg warns on stderr, one line per
    joint, naming it and robot.within_limits; --json carries the same lines as warnings
    (stderr empty); with --deg there is nothing to say."""
    args = ("fk", "puma560", "--q", 10, 20, 30, 40, 50, 60)
    code, _, err = run(capsys, *args)
    lines = err.splitlines()
    assert code == 0
    assert len(lines) == 6
    for i, line in enumerate(lines, start=1):
        assert line.startswith(f"dhkin fk: warning: --q: joint {i} ")
        assert "outside its limits" in line
        assert "robot.within_limits" in line
        assert "--deg" in line
    data = run_json(capsys, *args)
    assert [f"dhkin fk: warning: {w}" for w in data["warnings"]] == lines
    code, _, err = run(capsys, *args, "--deg")
    assert (code, err) == (0, "")
    assert run_json(capsys, *args, "--deg")["warnings"] == []


def test_q_outside_the_limits_in_radians_warns_without_the_degree_hint(capsys) -> None:
    """A value inside 2π but outside the limits names the limits only; jacobian warns too."""
    robot = dhkin.models.puma560()
    q = list(PUMA_Q)
    q[4] = float(robot.qlim[1, 4]) + 0.1
    code, _, err = run(capsys, "jacobian", "puma560", "--q", *q)
    assert code == 0
    assert_one_line_error(err.replace("warning:", "error:"), "joint 5", "outside its limits")
    assert "--deg" not in err
    assert not robot.within_limits(q)


def test_orientation_angles_in_degrees_without_deg_warn(capsys) -> None:
    """--zyz 0 180 0 without --deg warns (one line); the JSON carries it."""
    args = ("ik", "puma560", "--xyz", 0.4, 0.1, 0.5, "--zyz", 0, 180, 0)
    _, _, err = run(capsys, *args)
    assert "dhkin ik: warning: --zyz: angle 180 rad looks like degrees" in err.splitlines()[0]
    data = json.loads(run(capsys, *args, "--json")[1])
    assert any("--zyz" in w for w in data["warnings"])
    _, _, err = run(capsys, "ik", "puma560", "--xyz", 0.4, 0.1, 0.5, "--zyz", 0, 180, 0, "--deg")
    assert "warning" not in err


def test_python_fk_stays_silent_for_any_values() -> None:
    """Robot.fk is a math function: values past the limits or in degrees give no warning."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        T = dhkin.models.puma560().fk([10, 20, 30, 40, 50, 60])
    assert T.shape == (4, 4)
# ---------------------------------------------------------------------- named errors (issue 19)


@pytest.mark.parametrize(("args", "code", "fragments"), [
    (["fk", "puma560", "--q", 0, 0.3, "x", 0, 0.5, 0], 2, ["--q", "'x' is not a number"]),
    (["fk", "puma560", "--q", "0,0.3,x,0,0.5,0"], 2, ["--q", "'x' is not a number"]),
    (["ik", "puma560", "--xyz", "1e308", 0, 0], 1, ["1e+308 m is beyond"]),
    (["plot", "puma560", "-o", "arm.unknownext"], 2, ["--output", "'.unknownext'", ".png"]),
])
def test_issue_19_arguments_get_one_line(
    capsys: pytest.CaptureFixture[str], args: list[object], code: int, fragments: list[str]
) -> None:
    """Issue 19: a non-number among --q numbers, a pose 1e308 m away and an image format
    matplotlib cannot write each give one error line, not a numpy message or "extra
    arguments" or "internal error"."""
    got, _, err = run(capsys, *args)
    assert got == code
    assert_one_line_error(err, *fragments)
    assert "internal error" not in err
    assert "RuntimeWarning" not in err


def test_robot_file_in_degrees_without_angle_unit_is_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Issue 14: a file in degrees without angle_unit exits 1 naming the joint and the fix."""
    path = tmp_path / "degrees.toml"
    path.write_text('[[joint]]\ntype = "revolute"\nalpha = 90.0\n')
    code, _, err = run(capsys, "show", path)
    assert code == 1
    assert_one_line_error(err, "degrees.toml", "joint 1", 'angle_unit = "deg"')


def test_urdf_out_with_a_closed_stdout_writes_the_file_and_says_so(tmp_path: Path) -> None:
    """Issue 19: `dhkin urdf ... --out x | head` exited 1 without a message (rich and click
    swallow the broken pipe) and without the file; now the file is written first and one
    line on stderr says that stdout was closed."""
    import os
    import subprocess

    read_end, write_end = os.pipe()
    os.close(read_end)  # a reader that is already gone, as after `head -1`
    out = tmp_path / "stanford.toml"
    src = Path(__file__).parent.parent / "src"
    env = {**os.environ, "PYTHONPATH": str(src)}
    try:
        done = subprocess.run(
            [sys.executable, "-m", "dhkin", "urdf", str(Path(__file__).parent / "data" /
                                                       "stanford.urdf"), "--out", str(out)],
            stdout=write_end, stderr=subprocess.PIPE, env=env, timeout=120, check=False,
        )
    finally:
        os.close(write_end)
    assert done.returncode == 1
    err = done.stderr.decode()
    assert_one_line_error(err, "broken pipe")
    assert dhkin.load(out).kinds == "RRPRRR"
@pytest.mark.parametrize(
    ("name", "text", "fragments"),
    [("first.csv", "0.1,x\n1,2\n", ("row 0: line 1: not a number",)),
     ("semicolons.csv", "1;2\n3;4\n", ("semicolons.csv line 1", "semicolons")),
     ("header.csv", "q1,q2,q3\n1,2,3\n", ("header.csv line 1", "3 column(s)")),
     ("comment.csv", "# c\n1,2\nnan,3\n", ("row 1: line 3: joint 1 is nan",)),
     ("binary.csv", b"1,2\n\xff\xfe,3\n", ("binary.csv line 2: not UTF-8",)),
     ("empty.npy", b"\x93NUMPY", ("empty.npy: not a .npy array",))],
)
def test_batch_bad_files_exit_1_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, name: str, text: str | bytes,
    fragments: tuple[str, ...],
) -> None:
    """Issue 19: each bad input file: exit 1, one line on stderr naming file/row/line,
    no output written."""
    source = tmp_path / name
    if isinstance(text, bytes):
        source.write_bytes(text)
    else:
        source.write_text(text)
    code, out, err = run(capsys, "batch", "fk", "planar_elbow", source, "-o",
                         tmp_path / "T.npy", "--no-progress")
    assert (code, out) == (1, "")
    assert_one_line_error(err, *fragments)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_batch_deg_converts_fk_rows_and_is_refused_for_ik(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Issue 19: --deg reads fk rows in degrees; for ik it is a usage error, not ignored."""
    robot = dhkin.models.planar_elbow()
    q = np.random.default_rng(13).uniform(-1, 1, (6, 2))
    np.save(tmp_path / "q.npy", np.degrees(q))
    code, _, err = run(capsys, "batch", "fk", "planar_elbow", tmp_path / "q.npy", "-o",
                       tmp_path / "T.npy", "--deg", "--no-progress")
    assert (code, err) == (0, "")
    assert_allclose(np.load(tmp_path / "T.npy"), robot.fk(q), rtol=0, atol=1e-12)
    np.save(tmp_path / "poses.npy", robot.fk(q).reshape(6, 16))
    code, out, err = run(capsys, "batch", "ik", "planar_elbow", tmp_path / "poses.npy", "-o",
                         tmp_path / "q.npz", "--deg", "--nearest", 0, 0, "--no-progress")
    assert (code, out) == (2, "")
    assert_one_line_error(err, "--deg goes with the fk and jacobian jobs")
    assert not (tmp_path / "q.npz").exists()


def test_quaternion_with_four_decimals_is_accepted_with_pose_tol(capsys):
    """A quaternion copied with 4 decimals (norm 0.99996) is refused by default with a hint,
    and accepted (normalised) under --pose-tol."""
    args = ("ik", "puma560", "--xyz", "0.5", "0.1", "0.4", "--quat", "0.9553", "0", "-0.2955", "0",
            "--no-limits")
    code, _, err = run(capsys, *args)
    assert code != 0
    assert "--pose-tol" in err
    code, out, _ = run(capsys, *args, "--pose-tol", "1e-3")
    assert code == 0
    assert "solution(s)" in out
def test_light_commands_import_only_what_they_use() -> None:
    """Issue 15: models, show, fk, ik and jacobian on a built-in robot import no SymPy,
    matplotlib, Dask, pyarrow or numba (a fresh process, DHKIN_NUMBA unset)."""
    import os
    import subprocess

    code = (
        "import sys\n"
        "from dhkin.cli import main\n"
        "for argv in (['models'], ['show', 'puma560'], ['fk', 'puma560', '--q', '0', '0.3', "
        "'-0.2', '0', '0.5', '0'], ['ik', 'puma560', '--xyz', '0.5', '0.1', '0.4', '--zyz', '0', "
        "'3.14', '0'], ['jacobian', 'puma560', '--q', '0', '0.3', '-0.2', '0', '0.5', '0']):\n"
        "    assert main(argv) == 0, argv\n"
        "heavy = ('numba', 'sympy', 'matplotlib', 'dask', 'pyarrow')\n"
        "print('IMPORTED', *[name for name in heavy if name in sys.modules])\n"
    )
    env = {key: value for key, value in os.environ.items() if key != "DHKIN_NUMBA"}
    env["PYTHONPATH"] = str(Path(dhkin.__file__).resolve().parents[1])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1].split() == ["IMPORTED"]


def test_compile_builds_the_named_uses_with_a_step_per_use(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Issue 15: 'dhkin compile fk' builds the FK kernels, saying each step on stderr, and
    leaves them running; an unknown use is a usage error with a did-you-mean."""
    pytest.importorskip("numba")
    from dhkin import _kernels

    assert main(["compile", "fk", "--no-progress", "--json"]) == 0
    out, err = capsys.readouterr()
    assert list(json.loads(out)["compiled"]) == ["fk"]
    assert "[1/1] compiling forward kinematics (fk)" in err
    assert _kernels.ready("fk")
    assert main(["compile", "closed_form"]) == 2
    assert "did you mean 'closed-form'" in capsys.readouterr().err
def test_serve_refuses_bad_arguments_in_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 22: `dhkin serve` with an unknown robot or a bad port exits 2 with one line;
    a busy port exits 1 saying so; a good call serves ROBOT on the port asked for."""
    code, out, err = run(capsys, "serve", "pumaa560", "--no-browser")
    assert (code, out) == (2, "")
    assert_one_line_error(err, "did you mean 'puma560'")
    code, out, err = run(capsys, "serve", "puma560", "--port", 70000, "--no-browser")
    assert (code, out) == (2, "")
    assert_one_line_error(err, "70000")
    served = {}

    def fake_serve(robot, port, *, open_browser, echo):
        served.update(name=robot.name, port=port, open_browser=open_browser)

    from dhkin import playground

    monkeypatch.setattr(playground, "serve", fake_serve)
    code, _, err = run(capsys, "serve", "stanford", "--port", 8123, "--no-browser")
    assert (code, err) == (0, "")
    assert served == {"name": dhkin.models.get("stanford").name, "port": 8123,
                      "open_browser": False}

    def busy(robot, port, *, open_browser, echo):
        raise OSError(98, "Address already in use")

    monkeypatch.setattr(playground, "serve", busy)
    code, _, err = run(capsys, "serve", "stanford", "--port", 8123, "--no-browser")
    assert code == 1
    assert_one_line_error(err, "cannot listen on 127.0.0.1:8123: Address already in use")
def test_path_writes_the_joint_path_of_a_pose_file(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    """dhkin path ROBOT poses.npy --out q.csv writes one row per waypoint whose q gives its
    pose; a continuous path exits 0 with a summary and nothing on stderr (issue 17.5)."""
    robot = dhkin.models.puma560()
    qa = np.array([0.0, 0.2, -0.3, 0.4, 0.6, 0.1])
    poses = dhkin.path.line(robot.fk(qa), robot.fk(qa + 0.2), 30)
    np.save(tmp_path / "poses.npy", poses)
    code, out, err = run(capsys, "path", "puma560", tmp_path / "poses.npy", "--out",
                         tmp_path / "q.csv", "--q", *qa)
    assert (code, err) == (0, "")
    assert "30 waypoints" in out
    assert "0 break(s)" in out
    rows = np.loadtxt(tmp_path / "q.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == 30
    assert_allclose(robot.fk(rows[:, -7:-1]), poses, atol=1e-10)


def test_path_line_reports_each_break_on_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    """--line X Y Z A B C X Y Z A B C --steps N: a line running out of reach exits 1 with
    one stderr line per break, and --json carries the breaks and the path."""
    args = ["path", "puma560", "--line", 0.5, 0.1, 0.3, 0, 180, 0, 2.5, 0.1, 0.3, 0, 180, 0,
            "--deg", "--steps", 20]
    code, out, err = run(capsys, *args)
    assert code == 1
    lines = err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("dhkin path: break at waypoint ")
    assert "leaves the workspace" in lines[0]
    code, out, err = run(capsys, *args, "--json")
    record = json.loads(out)
    assert code == 1
    assert record["waypoints"] == 21
    assert len(record["breaks"]) == 1
    first = record["breaks"][0]["waypoint"]
    assert all(value is None for value in record["q"][first])
    assert record["q"][0][0] is not None


def test_path_needs_poses_or_a_line(capsys: pytest.CaptureFixture[str]) -> None:
    """Neither (or both) of POSES and --line is a usage error, exit 2."""
    code, _, err = run(capsys, "path", "puma560")
    assert code == 2
    assert_one_line_error(err, "POSES", "--line")
PANDA_Q = ("0.1", "-0.4", "0.2", "-2.0", "0.3", "1.6", "0.3")


def test_ik_fixed_locks_a_joint_of_a_seven_joint_arm(capsys) -> None:
    """`dhkin ik panda ... --fixed 7=0.3` (issue 18, item 6): every solution holds q7 = 0.3,
    reaches the pose, and one of them is the q the pose came from."""
    data = run_json(capsys, "ik", "panda", "--from-q", *PANDA_Q, "--fixed", "7=0.3")
    robot = dhkin.models.panda()
    q = np.array([float(x) for x in PANDA_Q])
    solutions = np.array([s["q"] for s in data["solutions"]])
    assert data["fixed"] == {"7": 0.3}
    assert data["method"].startswith("locked q7 = 0.3")
    assert_allclose(solutions[:, 6], 0.3, atol=0)
    assert_allclose(robot.fk(solutions), np.broadcast_to(robot.fk(q), (len(solutions), 4, 4)),
                    atol=1e-10)
    assert np.min(np.max(np.abs(solutions - q), axis=1)) < 1e-8


def test_ik_fixed_in_degrees(capsys) -> None:
    """With --deg the locked value is in degrees, like the other joint values."""
    q_deg = [f"{np.rad2deg(float(x)):.12f}" for x in PANDA_Q]
    data = run_json(capsys, "ik", "panda", "--deg", "--from-q", *q_deg,
                    "--fixed", f"7={q_deg[6]}")
    assert_allclose([s["q"][6] for s in data["solutions"]], 0.3, atol=1e-12)


@pytest.mark.parametrize(("spec", "message"), [
    ("7", "expects K=V"), ("x=0.3", "expects K=V"), ("9=0.3", "not a joint of this 7-joint"),
    ("7=nan", "must be finite"),
])
def test_ik_bad_fixed_is_a_usage_error(capsys, spec, message) -> None:
    """A malformed --fixed exits 2 with one line naming --fixed and what is wrong."""
    code, _, err = run(capsys, "ik", "panda", "--from-q", *PANDA_Q, "--fixed", spec)
    assert code == 2
    assert "--fixed" in err
    assert message in err
    assert "Traceback" not in err


def test_json_keeps_compile_notes_off_stderr(capsys, monkeypatch):
    """A compile note under --json goes into the output's warnings, not onto stderr."""
    import logging

    def noisy_bench(*args, **kwargs):
        logging.getLogger("dhkin").warning("compiling the kernels of a test family")
        return original(*args, **kwargs)

    from dhkin.cli import speed as cli_module  # where the bench command lives

    original = cli_module._best_time
    monkeypatch.setattr(cli_module, "_best_time", noisy_bench)
    data = run_json(capsys, "bench", "planar_elbow", "--n", 5)
    assert "compiling the kernels of a test family" in data["warnings"]
    code, _, err = run(capsys, "bench", "planar_elbow", "--n", 5)
    assert code == 0
    assert "dhkin: note: compiling the kernels of a test family" in err


def test_a_library_warning_is_one_line_of_the_command(capsys, tmp_path):
    """A robot file in millimetres under length_unit = "m" warns once, as the command's
    one-line warning (not Python's two-line warning with its source line); --json keeps
    stderr empty."""
    path = tmp_path / "mm.toml"
    path.write_text('name = "mm arm"\nlength_unit = "m"\n'
                    '[[joint]]\ntype = "revolute"\nalpha = 1.5708\nd = 660\n'
                    '[[joint]]\ntype = "revolute"\na = 432\n')
    code, _, err = run(capsys, "show", path)
    assert code == 0
    assert err.splitlines() == [line for line in err.splitlines()
                                if line.startswith("dhkin show: warning: ")]
    assert len(err.splitlines()) == 1
    assert 'length_unit = "mm"' in err
    code, _, err = run(capsys, "show", path, "--json")
    assert (code, err) == (0, "")


def test_batch_ik_takes_pose_tol(capsys, tmp_path):
    """dhkin batch ik solves poses rounded to 6 decimals; --pose-tol 1e-9 refuses them,
    naming the row; --pose-tol is refused for fk."""
    robot = dhkin.models.puma560()
    q = np.random.default_rng(4).uniform(-0.5, 0.5, (3, 6))
    np.save(tmp_path / "T.npy", np.round(robot.fk(q), 6))
    code, _, err = run(capsys, "batch", "ik", "puma560", tmp_path / "T.npy", "-o",
                       tmp_path / "q.npz")
    assert (code, err) == (0, "")
    code, _, err = run(capsys, "batch", "ik", "puma560", tmp_path / "T.npy", "-o",
                       tmp_path / "q2.npz", "--pose-tol", "1e-9")
    assert code == 1
    assert "row 0" in err
    assert "pose_tol" in err
    np.save(tmp_path / "q.npy", q)
    code, _, err = run(capsys, "batch", "fk", "puma560", tmp_path / "q.npy", "--pose-tol", "1e-3")
    assert code == 2
    assert "--pose-tol" in err


# ---------------------------------------------------------------------- newcomer pass, issues 14/18


@pytest.mark.parametrize(("option", "values"), [
    ("--zyz", ["0", "nan", "0"]), ("--rpy", ["0", "inf", "0"]), ("--quat", ["1", "nan", "0", "0"]),
    ("--axis-angle", ["0", "0", "1", "nan"]),
])
def test_non_finite_orientation_names_the_option_and_value(capsys, option, values) -> None:
    """Issue 14: `--zyz 0 nan 0` (and --rpy, --quat, --axis-angle) is a usage error (exit 2)
    whose one line names the option and the value that is not finite."""
    code, _, err = run(capsys, "ik", "puma560", "--xyz", 0.5, 0.1, 0.3, option, *values)
    assert code == 2
    bad = next(value for value in values if value in ("nan", "inf"))
    assert_one_line_error(err, option, f"'{bad}' is not finite")


_POSE_WITH_NAN = ["1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1", "nan", "0", "0", "0", "1"]


@pytest.mark.parametrize(("option", "args"), [
    ("--pose", ("ik", "puma560", "--pose", *_POSE_WITH_NAN)),
    ("--q", ("fk", "puma560", "--q", "0", "nan", "0", "0", "0", "0")),
    ("--from-q", ("ik", "puma560", "--from-q", "0", "0", "inf", "0", "0", "0")),
    ("--xyz", ("ik", "puma560", "--xyz", "0.5", "nan", "0.3")),
    ("--arm-angle", ("ik", "iiwa14", "--xyz", "0.5", "0.1", "0.3", "--arm-angle", "nan")),
    ("--line", ("path", "puma560", "--line", "0.5", "0", "0.3", "0", "0", "0", "0.5", "0.1", "nan",
                "0", "0", "0")),
    ("--pose-tol", ("ik", "puma560", "--xyz", "0.5", "0.1", "0.3", "--pose-tol", "nan")),
])
def test_non_finite_numbers_are_usage_errors_naming_the_option(capsys, option, args) -> None:
    """Issue 14: NaN or inf in any numeric option is a usage error (exit 2, the documented
    rule for a command line that does not say what the option takes) naming the option,
    never a message about `T` or `q` from inside the library."""
    code, _, err = run(capsys, *args)
    assert code == 2
    assert_one_line_error(err, option, "finite")
    assert "`T" not in err
    assert "`q`" not in err


def test_exit_status_rule_for_pose_inputs(capsys) -> None:
    """Issue 14: one rule for exit codes (docs/cli.md): 2 where the command line does not
    say what the option takes (a word or NaN for a number, the wrong count, a quaternion of
    norm ≠ 1), 1 where well-formed numbers are refused by the kinematics (16 numbers that
    are not a rigid transform, no solution)."""
    T = np.round(dhkin.models.puma560().fk(PUMA_Q), 3).ravel()
    cases = [
        (("--pose", *T[:15]), 2), (("--pose", *T[:15], "x"), 2),
        (("--xyz", 0.5, 0.1, 0.3, "--quat", 1, 1, 0, 0), 2),
        (("--xyz", 0.5, 0.1, 0.3, "--zyz", 0, 1), 2),
        (("--pose", *T), 1), (("--xyz", 5, 5, 5), 1),
    ]
    for extra, expected in cases:
        code, _, err = run(capsys, "ik", "puma560", *extra)
        assert code == expected, (extra, err)
        assert len(err.splitlines()) == 1


def test_path_without_any_step_does_not_print_waypoint_minus_one(capsys) -> None:
    """Issue 18: a path none of whose waypoints is solved prints no 'waypoint -1'; the
    summary says that no step was measured and --json's max_step_at is null."""
    args = ["path", "planar_elbow", "--line", 1, 0.5, 0, 0, 0, 0, 5, 0.5, 0, 0, 0, 0,
            "--steps", 2]
    code, out, err = run(capsys, *args)
    assert code == 1
    assert "waypoint -1" not in out + err
    assert "no step measured" in out
    code, out, _ = run(capsys, *args, "--json")
    assert json.loads(out)["max_step_at"] is None


def test_fixed_in_degrees_prints_the_locked_value_in_degrees(capsys) -> None:
    """Issue 18: `--fixed 7=30 --deg` states the locked value as 30° in the method line,
    not as 0.523599 (radians); --json keeps radians as all its angles."""
    q = [5, 10, 20, -60, 30, 90, 30]
    args = ("ik", "panda", "--from-q", *q, "--fixed", "7=30", "--deg")
    code, out, err = run(capsys, *args)
    assert (code, err) == (0, "")
    first = out.splitlines()[0]
    assert "q7 = 30°" in first
    assert f"{np.radians(30):.6g}" not in first
    data = run_json(capsys, *args)
    assert data["fixed"] == {"7": pytest.approx(np.radians(30))}


_FORK_URDF = """<robot name="fork">
  <link name="base_link"/><link name="a"/><link name="b"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="base_link"/><child link="b"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def test_urdf_messages_name_the_cli_options(capsys, tmp_path) -> None:
    """Issue 14: `dhkin urdf` of a branching tree says "pass --tip" (its option), not the
    Python keyword tip_link, and keeps a link's own name ('base_link') as it is; Python's
    message names the keyword."""
    pytest.importorskip("yourdfpy")
    path = tmp_path / "fork.urdf"
    path.write_text(_FORK_URDF, encoding="utf-8")
    code, _, err = run(capsys, "urdf", path)
    assert code == 1
    assert_one_line_error(err, "pass --tip", "'base_link'")
    assert "tip_link" not in err
    with pytest.raises(dhkin.RobotDefinitionError, match="pass tip_link"):
        dhkin.from_urdf(path)
    code, _, err = run(capsys, "urdf", path, "--base", "b", "--tip", "b")
    assert code == 1
    assert_one_line_error(err, "--base and --tip")


def test_ik_reasons_name_the_cli_options(capsys) -> None:
    """Issue 14: a locked joint outside its limits says "pass --no-limits" in the CLI (and
    limits=False in Python); --arm-angle on an arm without it names --arm-angle."""
    robot = dhkin.models.panda()
    q = [0.1, 0.2, 0.3, -1.0, 0.5, 1.0, 0.5]
    assert "limits=False" in robot.ik(robot.fk(q), fixed={7: 3.0}).reason
    code, _, err = run(capsys, "ik", "panda", "--from-q", *q, "--fixed", "7=3.0")
    assert code == 1
    assert_one_line_error(err, "pass --no-limits")
    code, _, err = run(capsys, "ik", "panda", "--from-q", *q, "--arm-angle", 0.5)
    assert code == 1
    assert_one_line_error(err, "`--arm-angle`")
    assert "arm_angle" not in err


def test_show_of_iiwa_lists_arm_angle_and_locked_joint_closed_forms(capsys) -> None:
    """Issue 18: `dhkin show iiwa14` shows the arm-angle (--arm-angle) and locked-joint
    (--fixed K=V) closed forms beside the numerical solver; --json carries them."""
    code, out, err = run(capsys, "show", "iiwa14")
    assert (code, err) == (0, "")
    assert "--arm-angle PSI" in out
    assert "S-R-S arm" in out
    assert "--fixed K=V" in out
    assert "joint 7 locked: closed-form" in out
    data = run_json(capsys, "show", "iiwa14")
    assert data["ik_plan"]["redundant"]["arm_angle"].startswith("S-R-S arm")


def _help_examples(capsys: pytest.CaptureFixture[str]) -> list[str]:
    """Every example command of every command's --help: the lines of its "Examples:"
    epilog, and the commands quoted as "for example 'dhkin ...'" in an option's help."""
    from dhkin.cli.group import cli

    found: list[str] = []
    for name in sorted(cli.commands):
        code, out, _ = run(capsys, name, "--help")
        assert code == 0
        lines = out.splitlines()
        if "  Examples:" in lines:
            start = lines.index("  Examples:") + 1
            found += [line.strip() for line in lines[start:] if line.strip().startswith("dhkin ")]
        flat = " ".join(out.split())
        found += re.findall(r"for example '(dhkin [^']+)'", flat)
    return list(dict.fromkeys(found))


def test_every_example_in_the_help_texts_runs(capsys, monkeypatch) -> None:
    """Issue 14: each example command of a --help text (the epilogs, and --set's example,
    once 'for example --set a2=0.5', which no real arm takes) runs as written from the
    project root: exit 0, nothing on stderr."""
    import shlex

    monkeypatch.chdir(EXAMPLES.parent)
    examples = _help_examples(capsys)
    assert len(examples) >= 10
    assert "dhkin fk articulated --set a2=0.5 --q 0 0 0 0 0 0" in examples
    for example in examples:
        if example.startswith("dhkin urdf"):
            pytest.importorskip("yourdfpy")
        code, _, err = run(capsys, *shlex.split(example)[1:])
        assert (code, err) == (0, ""), example


def test_symbolic_of_a_rounded_table_prints_exact_entries_and_says_so(capsys, tmp_path):
    """Issue 14: `dhkin symbolic` of a file that writes π/2 as 1.570796325 (as rtb-data's
    PUMA 560 URDF) prints the entries of the exact twist, no 1.8e-9 terms, and one
    warning line that says which value was taken as exact; --json carries it."""
    rounded = dhkin.Robot.from_table([(0.5, 1.570796325, 0.1, 0), (0.4, 0, 0, 0)], name="arm")
    exact = dhkin.Robot.from_table([(0.5, np.pi / 2, 0.1, 0), (0.4, 0, 0, 0)], name="arm")
    dhkin.save(rounded, tmp_path / "rounded.toml")
    dhkin.save(exact, tmp_path / "exact.toml")
    code, out, err = run(capsys, "symbolic", tmp_path / "rounded.toml")
    assert code == 0
    assert "e-09" not in out
    assert out == run(capsys, "symbolic", tmp_path / "exact.toml")[1]
    lines = err.splitlines()
    assert len(lines) == 1
    assert "warning:" in lines[0]
    assert "joint 1: alpha = 1.570796325 rad as π/2" in lines[0]
    data = run_json(capsys, "symbolic", tmp_path / "rounded.toml")
    assert any("1.570796325" in warning for warning in data["warnings"])


def test_ik_says_how_many_solutions_the_limits_dropped(capsys) -> None:
    """Issue 14: `dhkin ik puma560 ...` with limits says "N solution(s) (M more outside the
    joint limits; --no-limits shows them)" where --no-limits gives N + M, and --json has
    "outside_limits": M (null with --no-limits, which returns them all)."""
    args = ("ik", "puma560", "--from-q", 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    everything = run_json(capsys, *args, "--no-limits")
    limited = run_json(capsys, *args)
    more = everything["count"] - limited["count"]
    assert more > 0
    assert limited["outside_limits"] == more
    assert everything["outside_limits"] is None
    assert sum(not s["within_limits"] for s in everything["solutions"]) == more
    code, out, err = run(capsys, *args)
    assert (code, err) == (0, "")
    first = out.splitlines()[0]
    assert first.startswith(f"puma560: {limited['count']} solution(s) ({more} more outside the "
                            "joint limits; --no-limits shows them) by closed-form")
    code, out, _ = run(capsys, *args, "--no-limits")
    assert "more outside" not in out
