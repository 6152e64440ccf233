"""Tests of dhkin.files: robot files in TOML and JSON (issue 2, part 5)."""

from __future__ import annotations

import json
import math
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import dhkin
from dhkin import Prismatic, Revolute, Robot, RobotDefinitionError, UnitWarning
from dhkin.files import dumps, load, loads, save
from dhkin.transforms import homogeneous, rotation_from_zyz

# ---------------------------------------------------------------------- strategies

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
angles = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
names = st.none() | st.text(max_size=12)
# A robot file holds angles within what radians allow (|α| <= 2π, revolute limits within
# ±4π, issue 14) and lengths that add up to less than ARM_LENGTH_WARNING (20 m) for up
# to 7 joints; prismatic limits are any floats.
lengths = st.floats(-1.4, 1.4, allow_nan=False)
# the unit heuristics (UnitWarning: a 21 m slide, a twist of 1.5708°; tested on their own)
# may fire on random tables, whose round trip is what these properties check
UNIT_HEURISTICS_OFF = pytest.mark.filterwarnings("ignore::dhkin.errors.UnitWarning")
revolute_limits = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)


@st.composite
def limits(draw: st.DrawFn, values: st.SearchStrategy[float]) -> tuple[float, float] | None:
    if draw(st.booleans()):
        return None
    low, high = sorted((draw(values), draw(values)))
    return (draw(st.sampled_from([low, -math.inf])), draw(st.sampled_from([high, math.inf])))


@st.composite
def joints(draw: st.DrawFn) -> Revolute | Prismatic:
    a, alpha = draw(lengths), draw(angles)
    if draw(st.booleans()):
        return Revolute(a, alpha, draw(lengths), draw(angles), draw(limits(revolute_limits)),
                        draw(names))
    return Prismatic(a, alpha, draw(angles), draw(lengths), draw(limits(finite)), draw(names))


@st.composite
def frames(draw: st.DrawFn) -> np.ndarray:
    R = rotation_from_zyz(draw(angles), draw(angles), draw(angles))
    p = [draw(st.floats(-10, 10)) for _ in range(3)]
    return homogeneous(R, p)


@st.composite
def robots(draw: st.DrawFn) -> Robot:
    return Robot(
        tuple(draw(st.lists(joints(), min_size=1, max_size=7))),
        draw(st.sampled_from(["standard", "modified"])),
        draw(st.none() | frames()),
        draw(st.none() | frames()),
        draw(st.text(max_size=20)),
    )


def joint_file(*fields: str, head: str = "") -> str:
    """A TOML robot file with one joint table per entry of ``fields``."""
    return head + "".join(f"\n[[joint]]\n{body}\n" for body in fields)


# ---------------------------------------------------------------------- round trips


@UNIT_HEURISTICS_OFF
@given(robots())
def test_toml_round_trip_is_bit_identical(robot: Robot) -> None:
    """dumps then loads gives back the same robot, every float bit for bit (TOML)."""
    assert loads(dumps(robot)) == robot


@UNIT_HEURISTICS_OFF
@given(robots())
def test_json_round_trip_is_bit_identical(robot: Robot) -> None:
    """The JSON form reads back bit for bit too, unbounded limits written as null."""
    text = dumps(robot, "json")
    json.loads(text, parse_constant=lambda word: pytest.fail(f"non-JSON constant {word}"))
    assert loads(text, "json") == robot


@UNIT_HEURISTICS_OFF
@given(robots())
def test_degree_files_read_back_to_rounding(robot: Robot) -> None:
    """Files written in degrees read back to within rounding of the radian values."""
    back = loads(dumps(robot, angle_unit="deg"))
    assert back.kinds == robot.kinds
    for joint, read in zip(robot.joints, back.joints):
        for field in ("a", "alpha", "offset", "d", "theta"):
            assert_allclose(getattr(read, field), getattr(joint, field), rtol=4e-16, atol=0)
        if joint.qlim is None:
            assert read.qlim is None
        else:
            assert_allclose(read.qlim, joint.qlim, rtol=4e-16, atol=0)


def test_save_and_load_files_of_both_formats(tmp_path: Path) -> None:
    """save writes by extension and load reads it back equal, in TOML and in JSON."""
    robot = Robot.from_table(
        [(0.0, 90, 0.5, 0), (0.4, 0, 0, 30), (0.0, -90, 0.2, 0)], joints="RRP", degrees=True,
        qlim=[(-170, 170), None, (0.0, 0.5)], names=["waist", "shoulder", None],
        tool=homogeneous(np.eye(3), [0.0, 0.0, 0.1]), name="demo",
    )
    for suffix in ("toml", "json"):
        path = tmp_path / f"robot.{suffix}"
        save(robot, path)
        assert load(path) == robot
        assert dhkin.load(str(path)) == robot


def test_written_toml_is_valid_toml_with_the_schema_fields() -> None:
    """The writer's output parses with tomllib into the documented fields."""
    robot = Robot.from_table([(1.0, 0, 0, 0), (0.0, 0, 0.5, 0)], joints="RP",
                             convention="modified", name='quote " and \\ and \n')
    data = tomllib.loads(dumps(robot))
    assert data["name"] == robot.name
    assert data["convention"] == "modified"
    assert (data["angle_unit"], data["length_unit"]) == ("rad", "m")
    assert [j["type"] for j in data["joint"]] == ["revolute", "prismatic"]
    assert data["joint"][1]["offset"] == 0.5
    assert "base" not in data
    assert "tool" not in data


# ---------------------------------------------------------------------- units and frames


def test_degree_file_equals_the_radian_robot() -> None:
    """angle_unit = "deg" converts twists, revolute offsets and limits (not prismatic ones)."""
    robot = loads(joint_file(
        'type = "revolute"\nalpha = 90\noffset = -90\nqlim = [-45, 180]',
        'type = "prismatic"\nalpha = -90\ntheta = 180\noffset = 0.25\nqlim = [0, 0.5]',
        head='angle_unit = "deg"\n',
    ))
    first, second = robot.joints
    assert first.alpha == math.pi / 2
    assert first.offset == -math.pi / 2
    assert first.qlim == (-math.pi / 4, math.pi)
    assert second.alpha == -math.pi / 2
    assert second.theta == math.pi
    assert second.offset == 0.25
    assert second.qlim == (0.0, 0.5)


def test_millimetre_file_is_read_in_metres() -> None:
    """length_unit = "mm" divides a, d, prismatic offsets and limits and base xyz by 1000."""
    robot = loads(joint_file(
        'type = "revolute"\na = 431.8\nd = 150.05\nqlim = [-1, 1]',
        'type = "prismatic"\na = 20.3\noffset = 100\nqlim = [0, 500]',
        head='length_unit = "mm"\nbase = { xyz = [0, 0, 660.4] }\n',
    ))
    first, second = robot.joints
    assert first.a == 0.4318
    assert first.d == 0.15005
    assert first.qlim == (-1.0, 1.0)
    assert second.a == 0.0203
    assert second.offset == 0.1
    assert second.qlim == (0.0, 0.5)
    assert_allclose(robot.base[:3, 3], [0.0, 0.0, 0.6604], rtol=0, atol=1e-16)


def test_millimetre_matrix_base_scales_only_its_translation() -> None:
    """A 4x4 base in a mm file has its translation divided by 1000, its rotation kept."""
    robot = loads(joint_file(
        'type = "revolute"',
        head='length_unit = "mm"\nbase = [0, -1, 0, 10, 1, 0, 0, 20, 0, 0, 1, 30, 0, 0, 0, 1]\n',
    ))
    expected = np.array([[0, -1, 0, 0.01], [1, 0, 0, 0.02], [0, 0, 1, 0.03], [0, 0, 0, 1.0]])
    assert_allclose(robot.base, expected, rtol=0, atol=1e-17)


def test_frame_tables_give_rpy_and_zyz_rotations() -> None:
    """base/tool as xyz + rpy (Rz(yaw) Ry(pitch) Rx(roll)) or xyz + zyz (seed 2.51)."""
    robot = loads(joint_file(
        'type = "revolute"',
        head=(
            'angle_unit = "deg"\n'
            "base = { xyz = [1, 2, 3], rpy = [90, 0, 0] }\n"
            "tool = { zyz = [90, 90, 0] }\n"
        ),
    ))
    # roll 90° about x: y -> z, z -> -y
    roll = np.array([[1, 0, 0, 1], [0, 0, -1, 2], [0, 1, 0, 3], [0, 0, 0, 1.0]])
    assert_allclose(robot.base, roll, atol=1e-15)
    # Rz(90) Ry(90): x -> (0, 0, -1) then rotated about z: still -z; z -> x -> y
    tool = np.array([[0, -1, 0, 0], [0, 0, 1, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]])
    assert_allclose(robot.tool, tool, atol=1e-15)


def test_flat_and_nested_matrices_are_the_same_frame() -> None:
    """A base given as 16 numbers row by row equals the same four rows."""
    rows = "[[0, 0, 1, 0.5], [0, 1, 0, 0], [-1, 0, 0, 0.25], [0, 0, 0, 1]]"
    flat = "[0, 0, 1, 0.5, 0, 1, 0, 0, -1, 0, 0, 0.25, 0, 0, 0, 1]"
    nested = loads(joint_file('type = "revolute"', head=f"tool = {rows}\n"))
    row_major = loads(joint_file('type = "revolute"', head=f"tool = {flat}\n"))
    assert np.array_equal(nested.tool, row_major.tool)
    assert nested.tool[0, 2] == 1.0
    assert nested.tool[2, 3] == 0.25


def test_unbounded_limits_in_toml_and_json() -> None:
    """inf in TOML and null in JSON mean an unbounded side of qlim."""
    toml_robot = loads(joint_file('type = "revolute"\nqlim = [-inf, 1.5]'))
    json_robot = loads('{"joint": [{"type": "revolute", "qlim": [null, 1.5]}]}', "json")
    assert toml_robot.joints[0].qlim == (-math.inf, 1.5)
    assert json_robot.joints[0].qlim == (-math.inf, 1.5)


def test_modified_file_matches_a_modified_robot() -> None:
    """A modified-DH file builds the same robot, and the same fk, as Robot.from_table."""
    rows = [(0.0, 0.0, 0.3, 0.0), (0.1, -np.pi / 2, 0.0, 0.2), (0.4, 0.0, 0.05, 0.0)]
    expected = Robot.from_table(rows, joints="RRR", convention="modified")
    text = 'convention = "modified"\n' + "".join(
        f"\n[[joint]]\ntype = \"revolute\"\na = {a!r}\nalpha = {alpha!r}\nd = {d!r}\n"
        f"offset = {theta!r}\n"
        for a, alpha, d, theta in rows
    )
    robot = loads(text)
    assert robot == expected
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (5, 3))
    assert_allclose(robot.fk(q), expected.fk(q), rtol=0, atol=0)


# ---------------------------------------------------------------------- bad files


BAD_FILES = [
    (joint_file('type = "revolute"\nalpha = "ninety"'),
     r"robot.toml: joint 1: field 'alpha' must be a number, got \"ninety\""),
    (joint_file('type = "revolute"', 'type = "revolute"\nalhpa = 1'),
     r"robot.toml: joint 2: unknown field 'alhpa' \(did you mean 'alpha'\?\)"),
    (joint_file('type = "revolute"\ntheta = 0.5'),
     r"joint 1: a revolute joint has no field 'theta'.*give the constant part as 'offset'"),
    (joint_file('type = "prismatic"\nd = 0.5'),
     r"joint 1: a prismatic joint has no field 'd'"),
    (joint_file('typ = "revolute"'),
     r"joint 1: unknown field 'typ' \(did you mean 'type'\?\)"),
    (joint_file('type = "prismatic"\nofset = 0.5'),
     r"joint 1: unknown field 'ofset' \(did you mean 'offset'\?\); expected one of type, "
     r"name, a, alpha, theta, offset, qlim\."),
    (joint_file("a = 1.0"),
     r"joint 1: missing required field 'type' \(\"revolute\" or \"prismatic\"\)"),
    (joint_file('type = "revolut"'),
     r"joint 1: field 'type' must be \"revolute\" or \"prismatic\", got \"revolut\" "
     r"\(did you mean 'revolute'\?\)"),
    (joint_file('type = "revolute"\nd = true'),
     r"joint 1: field 'd' must be a number, got true"),
    (joint_file('type = "revolute"\na = nan'),
     r"joint 1: field 'a' must be finite"),
    (joint_file('type = "revolute"\nqlim = [1.0]'),
     r"joint 1: field 'qlim' must be \[low, high\] \(two numbers\), got \[1.0\]"),
    (joint_file('type = "revolute"\nqlim = [1.0, -1.0]'),
     r"joint 1: field 'qlim' is reversed: low 1.0 > high -1.0"),
    (joint_file('type = "revolute"\nname = 3'),
     r"joint 1: field 'name' must be a string, got 3"),
    ('name = "arm"\n', r"robot.toml: missing required field 'joint'"),
    ("joint = 3\n", r"field 'joint' must be a list of joint tables"),
    (joint_file('type = "revolute"', head='convension = "modified"\n'),
     r"robot.toml: unknown field 'convension' \(did you mean 'convention'\?\)"),
    (joint_file('type = "revolute"', head='convention = "craig"\n'),
     r"field 'convention' must be \"standard\" or \"modified\", got \"craig\""),
    (joint_file('type = "revolute"', head='angle_unit = "degrees"\n'),
     r"field 'angle_unit' must be \"rad\" or \"deg\", got \"degrees\" \(did you mean 'deg'\?\)"),
    (joint_file('type = "revolute"', head='length_unit = "cm"\n'),
     r"field 'length_unit' must be \"m\" or \"mm\", got \"cm\""),
    (joint_file('type = "revolute"', head="name = 7\n"),
     r"field 'name' must be a string, got 7"),
    (joint_file('type = "revolute"', head="base = [1, 2, 3]\n"),
     r"field 'base' must be a 4x4 matrix"),
    (joint_file('type = "revolute"', head="tool = [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n"),
     r"field 'tool' must be a rigid transform: rotation part is not orthonormal"),
    (joint_file('type = "revolute"', head="base = { xyz = [0, 0], rpy = [0, 0, 0] }\n"),
     r"field 'base.xyz' must be a list of 3 numbers, got \[0, 0\]"),
    (joint_file('type = "revolute"', head="base = { rpy = [0, 0, 0], zyz = [0, 0, 0] }\n"),
     r"field 'base' takes at most one of 'rpy' and 'zyz'"),
    (joint_file('type = "revolute"', head="base = { rpx = [0, 0, 0] }\n"),
     r"unknown field 'base.rpx' \(did you mean 'rpy'\?\)"),
    ('name = "arm"\n[[joint]\ntype = "revolute"\n', r"robot.toml: invalid TOML: .*line 2"),
]


@pytest.mark.parametrize(("text", "message"), BAD_FILES)
def test_bad_files_name_the_file_joint_and_field(text: str, message: str) -> None:
    """Every malformed file raises RobotDefinitionError saying where and what was expected."""
    with pytest.raises(RobotDefinitionError, match=message):
        loads(text, source="robot.toml")


def test_errors_carry_file_joint_and_field_attributes() -> None:
    """The error keeps the file, the joint number (1..n) and the field as attributes."""
    text = joint_file('type = "revolute"', 'type = "revolute"', 'type = "revolute"\nalpha = "x"')
    with pytest.raises(RobotDefinitionError) as caught:
        loads(text, source="arm.toml")
    assert (caught.value.file, caught.value.joint, caught.value.field) == ("arm.toml", 3, "alpha")
    assert isinstance(caught.value, ValueError)


def test_load_names_the_path_and_reports_json_syntax_lines(tmp_path: Path) -> None:
    """load puts the path in messages; JSON syntax errors carry their line and column."""
    path = tmp_path / "broken.json"
    path.write_text('{\n  "joint": [\n    {"type": "revolute",}\n  ]\n}\n')
    with pytest.raises(RobotDefinitionError, match=r"broken.json: invalid JSON: .*line 3"):
        load(path)


def test_json_integers_too_large_for_a_float_are_rejected() -> None:
    """JSON integers have no size limit; one that no float holds is not finite."""
    huge = "1" + "0" * 400
    with pytest.raises(RobotDefinitionError, match=r"joint 1: field 'a' must be finite"):
        loads(f'{{"joint": [{{"type": "revolute", "a": {huge}}}]}}', "json")
    with pytest.raises(RobotDefinitionError, match=r"joint 1: field 'qlim' holds a number too"):
        loads(f'{{"joint": [{{"type": "revolute", "qlim": [0, {huge}]}}]}}', "json")


def test_json_joint_must_be_a_list_of_objects() -> None:
    """A JSON file whose top level is not an object says so."""
    with pytest.raises(RobotDefinitionError, match=r"r.json: a robot file holds a table"):
        loads("[1, 2]", "json", source="r.json")


def test_unknown_extension_and_non_utf8_files_are_rejected(tmp_path: Path) -> None:
    """Only .toml and .json are robot files; a file must be UTF-8 text."""
    robot = Robot.from_table([(1.0, 0, 0, 0)], joints="R")
    with pytest.raises(RobotDefinitionError, match=r"robot.yaml: unknown robot-file format"):
        save(robot, tmp_path / "robot.yaml")
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(RobotDefinitionError, match=r"latin.toml: not UTF-8 text"):
        load(latin)


def test_dumps_rejects_unknown_format_and_unit() -> None:
    """dumps takes format 'toml' or 'json' and angle_unit 'rad' or 'deg'."""
    robot = Robot.from_table([(1.0, 0, 0, 0)], joints="R")
    with pytest.raises(dhkin.DHKinError, match=r"`format` must be 'toml' or 'json'"):
        dumps(robot, "yaml")
    with pytest.raises(dhkin.DHKinError, match=r"`angle_unit` must be 'rad' or 'deg'"):
        dumps(robot, angle_unit="grad")
    with pytest.raises(dhkin.DHKinError, match=r"`format` must be 'toml' or 'json'"):
        loads("", "yaml")


# ---------------------------------------------------------------------- example files


EXAMPLES = sorted(
    path for path in (Path(__file__).parents[1] / "examples").iterdir()
    if path.suffix in (".toml", ".json")
)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda path: path.name)
def test_example_files_are_the_built_in_models(path: Path) -> None:
    """Each robot file in examples/ loads to the robot of dhkin.models of its name."""
    robot = load(path)
    model = dhkin.models.get(robot.name)
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (20, robot.n))
    assert robot.kinds == model.kinds
    assert robot.convention == model.convention
    assert_allclose(robot.fk(q), model.fk(q), rtol=0, atol=1e-12)
    assert_allclose(robot.qlim, model.qlim, rtol=1e-15, atol=0)
    assert [joint.name for joint in robot.joints] == [joint.name for joint in model.joints]


def test_every_seed_example_has_a_file() -> None:
    """The seed's worked examples all ship as robot files."""
    seed = {"planar_elbow", "cylindrical", "spherical_wrist", "cylindrical_wrist", "stanford",
            "scara", "articulated", "spherical_arm"}
    assert seed <= {path.stem for path in EXAMPLES}


def test_the_documented_example_file_reads() -> None:
    """The robot file shown in dhkin.files' docstring is a valid file meaning what it says."""
    doc = dhkin.files.__doc__ or ""
    block = doc.split("the base to the tool::\n", 1)[1].split("\nFields of a joint", 1)[0]
    robot = loads(textwrap.dedent(block))
    assert robot.kinds == "RP"
    assert robot.joints[0].qlim == (math.radians(-170.0), math.radians(170.0))
    assert_allclose(robot.base[:3, 3], [0.0, 0.0, 0.5])
    assert_allclose(robot.base[:3, 0], [0.0, 1.0, 0.0], atol=1e-15)  # yaw 90°: x0 along y


# ---------------------------------------------------------------------- named errors (issue 19)


@pytest.mark.parametrize("path", [None, 3, b"robot.toml"])
def test_load_refuses_what_is_not_a_path(path: object) -> None:
    """Issue 19: load(None) and load(3) raised TypeError; now a RobotDefinitionError naming path."""
    with pytest.raises(RobotDefinitionError, match="`path` must be a file name"):
        load(path)  # type: ignore[arg-type]


def test_load_names_a_file_it_cannot_read(tmp_path: Path) -> None:
    """Issue 19: a missing file or a directory raised OSError; now named, as from_urdf does."""
    with pytest.raises(RobotDefinitionError,
                       match=r"cannot read robot file .*missing\.toml") as caught:
        load(tmp_path / "missing.toml")
    assert caught.value.file == str(tmp_path / "missing.toml")
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    with pytest.raises(RobotDefinitionError, match=r"cannot read robot file .*folder\.toml"):
        load(folder)


@pytest.mark.parametrize(("text", "format"), [
    ("a = " + "[" * 5000 + "]" * 5000, "toml"),
    ("a = {" + "b = {" * 3000 + "}" * 3001, "toml"),
    ("[" * 5000 + "]" * 5000, "json"),
])
def test_deep_nesting_is_a_named_error(text: str, format: str) -> None:
    """Issue 19: 5,000 levels of nesting raised RecursionError."""
    with pytest.raises(RobotDefinitionError, match="nested too deeply"):
        loads(text, format)


def test_integers_with_thousands_of_digits_are_named() -> None:
    """Issue 19: a 5,000-digit integer raised Python's ValueError about int conversion."""
    digits = "1" * 5000
    with pytest.raises(RobotDefinitionError, match="invalid JSON: an integer with 5000 digits"):
        loads(f'{{"joint": [{{"type": "revolute", "a": {digits}}}]}}', "json")
    with pytest.raises(RobotDefinitionError, match="invalid TOML: an integer with more than"):
        loads(joint_file(f'type = "revolute"\na = {digits}'))


def test_json_duplicate_keys_are_refused_as_in_toml() -> None:
    """Issue 19: JSON {"a": 1, "a": 2} read a = 2 silently; TOML refuses it, and now JSON too."""
    with pytest.raises(RobotDefinitionError, match="the key \"a\" appears twice"):
        loads('{"joint": [{"type": "revolute", "a": 1, "a": 2}]}', "json")
    with pytest.raises(RobotDefinitionError, match="invalid TOML"):
        loads(joint_file('type = "revolute"\na = 1\na = 2'))
    assert loads('{"joint": [{"type": "revolute", "a": 1}]}', "json").joints[0].a == 1.0


@pytest.mark.parametrize("qlim", ["[inf, inf]", "[-inf, -inf]"])
def test_an_empty_limit_range_in_a_file_is_refused(qlim: str) -> None:
    """Issue 19: qlim = [inf, inf] was accepted; it is an empty range, named with file and joint."""
    with pytest.raises(RobotDefinitionError, match="<string>: joint 1: field 'qlim' is an empty"):
        loads(joint_file(f'type = "revolute"\nqlim = {qlim}'))


def test_lengths_beyond_the_bound_are_refused_in_files() -> None:
    """Issue 19: a = 1e308 loaded and fk gave inf; lengths are bounded (also after mm)."""
    with pytest.raises(RobotDefinitionError, match="joint 1: field 'a' is 1e\\+308 m, beyond"):
        loads(joint_file('type = "revolute"\na = 1e308'))
    with pytest.raises(RobotDefinitionError, match="field 'base' must be a rigid transform"):
        loads(joint_file('type = "revolute"', head="base = { xyz = [1e300, 0, 0] }\n"))
    robot = loads(joint_file('type = "revolute"\na = 1000.0', head='length_unit = "mm"\n'))
    assert robot.joints[0].a == 1.0


# ---------------------------------------------------------------------- unit slips (issue 14)


@pytest.mark.parametrize(("body", "field"), [
    ('type = "revolute"\nalpha = 90.0', "alpha"),
    ('type = "revolute"\noffset = -90.0', "offset"),
    ('type = "prismatic"\ntheta = 180.0', "theta"),
    ('type = "revolute"\nqlim = [-170.0, 170.0]', "qlim"),
])
def test_a_file_in_degrees_without_angle_unit_is_refused(body: str, field: str) -> None:
    """Issue 14: angles beyond what radians allow name file, joint and field, and suggest
    angle_unit = "deg"; with it, the same file loads."""
    text = joint_file('type = "revolute"', body)
    with pytest.raises(RobotDefinitionError,
                       match=rf'<string>: joint 2: `{field}`.*angle_unit = "deg"') as caught:
        loads(text)
    assert (caught.value.file, caught.value.joint, caught.value.field) == ("<string>", 2, field)
    robot = loads('angle_unit = "deg"\n' + text)
    assert robot.n == 2


def test_a_file_in_millimetres_without_length_unit_warns(tmp_path: Path) -> None:
    """Issue 14: lengths adding up past 20 m warn, naming the file and suggesting length_unit."""
    from dhkin import UnitWarning

    path = tmp_path / "ur5_mm.toml"
    path.write_text(joint_file('type = "revolute"\na = 425.0', 'type = "revolute"\na = 392.0'))
    with pytest.warns(UnitWarning, match='ur5_mm.toml: .*817 m.*length_unit = "mm"') as record:
        load(path)
    assert record[0].filename == __file__  # the warning points at the caller
    robot = loads('length_unit = "mm"\n' + path.read_text())
    assert robot.joints[0].a == 0.425


def test_the_example_files_trip_no_unit_check() -> None:
    """Every robot file in examples/ loads without an error or a UnitWarning."""
    examples = sorted((Path(__file__).parent.parent / "examples").glob("*.[tj][os][mo]*"))
    assert len(examples) >= 10
    for path in examples:
        assert load(path).n >= 1


# ---------------------------------------------------------------------- fuzz (issue 19, point 4)

_NASTY = ["nan", "inf", "-inf", "1e308", "-1e999", "1" * 5000, "[]", "{}", '"x"', "true",
          "null", "[1, 2]", "[[1, 2], [3, 4]]", "[" * 3000 + "]" * 3000, '"revolute"',
          '"prismatic"', "0", "-0.0", "1e-320", "9" * 400, "[null, null]", "[inf, inf]",
          "170.0", "4000.0", '"deg"', '"mm"', "NaN", "Infinity"]


@st.composite
def mutated(draw: st.DrawFn, text: str, separator: str) -> str:
    """``text`` with a few of its lines dropped, duplicated or swapped, and values garbled."""
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["drop", "duplicate", "garble", "swap", "cut"]))
        if action == "drop":
            del lines[k]
        elif action == "duplicate":
            lines.insert(k, lines[k])
        elif action == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[k], lines[j] = lines[j], lines[k]
        elif action == "cut":
            lines[k] = lines[k][: draw(st.integers(0, len(lines[k])))]
        elif separator in lines[k]:
            key, _, _ = lines[k].partition(separator)
            value = draw(st.sampled_from(_NASTY) | st.text(max_size=8))
            lines[k] = f"{key}{separator}{value}" + ("," if separator == ": " else "")
        if not lines:
            break
    return "\n".join(lines)


def _loads_or_named_error(text: str, format: str) -> None:
    import warnings

    from dhkin import UnitWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnitWarning)  # lengths past 20 m are allowed, and said
        try:
            robot = loads(text, format)
        except RobotDefinitionError:
            return
    assert isinstance(robot, Robot)
    assert np.isfinite(robot.fk(np.zeros(robot.n))).all()


_PUMA_TOML = dumps(dhkin.models.puma560(), angle_unit="deg")
_STANFORD_JSON = dumps(dhkin.models.stanford(), "json").replace(", ", ",\n")


def test_the_fuzzed_files_are_valid_before_mutation() -> None:
    """The fuzz tests start from files that load (so that mutations reach the reader)."""
    assert loads(_PUMA_TOML).n == 6
    assert loads(_STANFORD_JSON, "json").kinds == "RRPRRR"


@given(mutated(_PUMA_TOML, " = "))
def test_fuzzed_toml_files_give_a_robot_or_a_named_error(text: str) -> None:
    """Mutations of a valid TOML file (lines dropped, duplicated, swapped, cut, values garbled)
    give a robot with finite fk or a RobotDefinitionError; nothing else escapes."""
    _loads_or_named_error(text, "toml")


@given(mutated(_STANFORD_JSON, ": "))
def test_fuzzed_json_files_give_a_robot_or_a_named_error(text: str) -> None:
    """The same for JSON files, split one field per line before mutating."""
    _loads_or_named_error(text, "json")


@given(st.text(max_size=200))
def test_random_text_gives_a_robot_or_a_named_error(text: str) -> None:
    """Any text at all, read as TOML and as JSON, gives a robot or a RobotDefinitionError."""
    _loads_or_named_error(text, "toml")
    _loads_or_named_error(text, "json")


def test_radians_typed_into_a_degree_file_warn():
    """A newcomer's slip: angle_unit = "deg" with alpha = 1.5708 (π/2 in radians)."""
    text = 'angle_unit = "deg"\n[[joint]]\ntype = "revolute"\na = 0.1\nalpha = 1.5708\n'
    with pytest.warns(UnitWarning, match=r"1\.5708° is π/2 written in radians"):
        loads(text)


def test_a_prismatic_limit_in_millimetres_warns():
    text = '[[joint]]\ntype = "prismatic"\nqlim = [0, 2000]\n'
    with pytest.warns(UnitWarning, match="2000 m is longer than any slide"):
        loads(text)


def test_a_urdf_given_as_a_robot_file_says_how_to_read_it(tmp_path: Path) -> None:
    """`dhkin fk arm.urdf ...` (a newcomer's first try) names from_urdf and `dhkin urdf`."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("<robot name='arm'/>")
    with pytest.raises(RobotDefinitionError, match=r"arm.urdf: unknown robot-file format "
                       r"'.urdf'.*dhkin.from_urdf.*dhkin urdf FILE --tip LINK --out"):
        load(urdf)
