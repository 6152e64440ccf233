"""Tests of dhkin.urdf: from_urdf through yourdfpy and frames.assign, and to_urdf. Issue 6.

The reference forward kinematics is yourdfpy's own (its scene graph, meshes off): dhkin
must give the same pose of the tip link in the base link at every q.
"""

from __future__ import annotations

import io
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import Robot, RobotDefinitionError
from dhkin.ik import general6r
from dhkin.transforms import rot_x, rot_z, translation
from dhkin.urdf import from_urdf, to_urdf

yourdfpy = pytest.importorskip("yourdfpy")

DATA = Path(__file__).parent / "data"


def parser_fk(source, q, names, tip, base=None):
    """Poses (m, 4, 4) of ``tip`` in ``base`` by yourdfpy, for q (m, len(names))."""
    if isinstance(source, str) and source.lstrip().startswith("<"):
        source = io.BytesIO(source.encode())
    else:
        source = str(source)
    model = yourdfpy.URDF.load(source, build_scene_graph=True, load_meshes=False)
    poses = []
    for values in np.atleast_2d(q):
        model.update_cfg(dict(zip(names, values)))
        poses.append(model.get_transform(tip, base or model.base_link))
    return np.array(poses)


def random_q(robot, rng, m=8):
    """Random joint values (m, n) inside finite limits, ±π or ±0.5 m elsewhere."""
    low = np.where(np.isfinite(robot.qlim[0]), robot.qlim[0], -np.pi)
    high = np.where(np.isfinite(robot.qlim[1]), robot.qlim[1], np.pi)
    return rng.uniform(low, high, (m, robot.n))


def joint_names(robot):
    """The robot's joint names, in order."""
    return [joint.name for joint in robot.joints]


# ------------------------------------------------------------------ from_urdf: files we wrote


def test_from_urdf_ur5_matches_the_parser_and_the_published_table():
    """UR5 (axes along y, rpy origins): fk equals yourdfpy's; |a|, |α|, d are UR's DH table."""
    path = DATA / "ur5.urdf"
    robot = from_urdf(path, tip_link="tool0")
    assert robot.kinds == "RRRRRR"
    assert joint_names(robot) == [
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
        "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
    ]
    q = random_q(robot, np.random.default_rng(1))
    expected = parser_fk(path, q, joint_names(robot), "tool0")
    assert_allclose(robot.fk(q), expected, atol=1e-8)
    # Universal Robots' published DH parameters of the UR5.
    assert_allclose(np.abs(robot.table[:, 0]), [0, 0.425, 0.39225, 0, 0, 0], atol=1e-7)
    assert_allclose(np.abs(robot.table[:, 1]), np.array([1, 0, 0, 1, 1, 0]) * np.pi / 2, atol=1e-7)
    assert_allclose(robot.table[:, 2], [0.089159, 0, 0, 0.10915, 0.09465, 0.0823], atol=1e-7)
    assert_allclose(robot.qlim[:, 2], [-np.pi, np.pi], atol=1e-10)


def test_from_urdf_ur5_is_the_builtin_ur5():
    """The hand-written UR5 URDF moves like dhkin.models.ur5: same q, same sign, same tool.

    ROS's base_link is turned by π about z from the DH frame 0; tool0 is DH frame 6. The
    URDF prints π/2 as 1.570796325, which costs a few nanometres.
    """
    robot = from_urdf(DATA / "ur5.urdf", tip_link="tool0")
    model = dhkin.models.ur5()
    q = random_q(robot, np.random.default_rng(9))
    assert_allclose(robot.fk(q), rot_z(np.pi) @ model.fk(q), atol=1e-8)


def test_from_urdf_stanford_gives_the_seeds_table_3_4():
    """A hand-written URDF of Example 3.5 (rpy-turned frames, y and z axes, a fixed joint
    between joints 3 and 4) gives Table 3.4 itself and moves like dhkin.models.stanford."""
    path = DATA / "stanford.urdf"
    robot = from_urdf(path)
    d2, d6 = 0.15, 0.1
    expected = np.array([(0, -90, 0, 0), (0, 90, d2, 0), (0, 0, 0, 0),
                         (0, -90, 0, 0), (0, 90, 0, 0), (0, 0, d6, 0)], float)
    expected[:, 1] *= np.pi / 180
    assert robot.kinds == "RRPRRR"
    assert_allclose(robot.table, expected, atol=1e-12)
    assert_allclose(robot.qlim[:, 2], [0.0, 0.8])
    q = random_q(robot, np.random.default_rng(10))
    assert_allclose(robot.fk(q), dhkin.models.stanford(d2=d2, d6=d6).fk(q), atol=1e-12)
    assert_allclose(robot.fk(q), parser_fk(path, q, joint_names(robot), "tool"), atol=1e-12)


def test_from_urdf_hand_written_arm_with_fixed_joints_and_tilted_axes():
    """Prismatic and continuous joints, fixed joints between them, rpy origins, a non-unit axis."""
    path = DATA / "gantry_gripper.urdf"
    robot = from_urdf(path, tip_link="palm")
    assert robot.kinds == "PRRRR"
    assert joint_names(robot) == ["rail", "turn", "shoulder", "elbow", "wrist_roll"]
    assert_allclose(robot.qlim, [[-0.5, -np.inf, -2, -3, -3.1], [1.5, np.inf, 2.5, 3, 3.1]])
    q = random_q(robot, np.random.default_rng(2))
    assert_allclose(robot.fk(q), parser_fk(path, q, joint_names(robot), "palm"), atol=1e-10)


def test_from_urdf_includes_a_finger_that_is_not_a_mimic():
    """The chain to the left finger ends in its prismatic joint; the right finger is rejected."""
    path = DATA / "gantry_gripper.urdf"
    robot = from_urdf(path, tip_link="finger_left")
    assert robot.kinds == "PRRRRP"
    q = random_q(robot, np.random.default_rng(3))
    expected = parser_fk(path, q, joint_names(robot), "finger_left")
    assert_allclose(robot.fk(q), expected, atol=1e-10)
    with pytest.raises(RobotDefinitionError, match="'finger_right_joint' mimics"):
        from_urdf(path, tip_link="finger_right")


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_from_urdf_with_base_link_and_convention(convention):
    """A base_link inside the tree gives the pose of the tip in that link."""
    path = DATA / "ur5.urdf"
    robot = from_urdf(path, base_link="shoulder_link", tip_link="wrist_2_link",
                      convention=convention)
    assert robot.convention == convention
    assert joint_names(robot) == ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                  "wrist_2_joint"]
    full = from_urdf(path, tip_link="tool0")
    names = joint_names(full)
    q_full = random_q(full, np.random.default_rng(4))
    expected = parser_fk(path, q_full, names, "wrist_2_link", base="shoulder_link")
    assert_allclose(robot.fk(q_full[:, 1:5]), expected, atol=1e-8)


def test_from_urdf_measures_q_as_the_urdf_does():
    """A joint about -z turning by q moves its child by R_z(-q): the URDF's sign and zero."""
    text = """<robot name="one">
      <link name="a"/><link name="b"/>
      <joint name="j" type="revolute">
        <parent link="a"/><child link="b"/>
        <origin xyz="0 0 0.5" rpy="0 0 0.3"/><axis xyz="0 0 -1"/>
        <limit lower="-1" upper="2" effort="1" velocity="1"/>
      </joint></robot>"""
    robot = from_urdf(text)
    for q in (0.0, 0.7):
        expected = translation([0, 0, 0.5]) @ rot_z(0.3) @ rot_z(-q)
        assert_allclose(robot.fk([q]), expected, atol=1e-12)
    assert_allclose(robot.qlim, [[-1.0], [2.0]])
    assert robot.name == "one"


def test_from_urdf_default_tip_skips_branches_without_joints():
    """ROS-Industrial files hang a fixed 'base' frame off base_link; the tip is the arm's end."""
    text = """<robot name="r">
      <link name="base_link"/><link name="base"/><link name="link_1"/><link name="tool0"/>
      <joint name="base_link-base" type="fixed">
        <parent link="base_link"/><child link="base"/></joint>
      <joint name="joint_1" type="continuous"><parent link="base_link"/><child link="link_1"/>
        <axis xyz="0 0 1"/></joint>
      <joint name="flange" type="fixed"><parent link="link_1"/><child link="tool0"/>
        <origin xyz="0 0 0.2"/></joint></robot>"""
    robot = from_urdf(text)
    assert_allclose(robot.fk([0.0]), translation([0, 0, 0.2]), atol=1e-12)


def test_from_urdf_accepts_text_path_and_string_path():
    """A path (str or Path) and the XML text give the same robot."""
    text = (DATA / "ur5.urdf").read_text()
    reference = from_urdf(text, tip_link="tool0")
    q = random_q(reference, np.random.default_rng(5))
    for source in (DATA / "ur5.urdf", str(DATA / "ur5.urdf")):
        assert_allclose(from_urdf(source, tip_link="tool0").fk(q), reference.fk(q), atol=1e-14)


# ------------------------------------------------------------------ from_urdf: errors

ARM = """<robot name="bad">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="{type}"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{extra}
  </joint>
  <joint name="j2" type="revolute"><parent link="{parent}"/><child link="c"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


@pytest.mark.parametrize(
    ("text", "kwargs", "match"),
    [
        ("<robot name='x'><link name='a'>", {}, "not XML"),
        ("<model name='x'/>", {}, "not a URDF: the root element is <model>"),
        ('<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'
         '<xacro:property name="d" value="1"/><link name="a"/></robot>', {}, "xacro file"),
        ('<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
         '<parent link="a"/><child link="b"/><origin xyz="${d} 0 0"/></joint></robot>', {},
         "xacro file"),
        (ARM.format(type="revolute", extra="", parent="nowhere"), {},
         "joint 'j2' names parent link 'nowhere'"),
        (ARM.format(type="floating", extra="", parent="b"), {}, "joint 'j1' is floating"),
        (ARM.format(type="planar", extra="", parent="b"), {}, "joint 'j1' is planar"),
        (ARM.format(type="continuous", extra='<mimic joint="j2"/>', parent="b"), {},
         "joint 'j1' mimics joint 'j2'"),
        (ARM.format(type="continuous", extra="", parent="b"), {"tip_link": "zz"},
         "unknown tip_link 'zz'"),
        (ARM.format(type="continuous", extra="", parent="b"), {"base_link": "zz"},
         "unknown base_link 'zz'"),
        (ARM.format(type="continuous", extra="", parent="a"), {"base_link": "b", "tip_link": "c"},
         "no path from base_link 'b' to tip_link 'c'"),
        (ARM.format(type="continuous", extra="", parent="a"), {},
         "branches into 2 end links"),
        (ARM.format(type="fixed", extra="", parent="b"), {"tip_link": "b"},
         "no revolute, continuous or prismatic joint"),
        ("<robot name='x'><link name='a'/><joint name='j' type='fixed'><parent link='a'/>"
         "</joint></robot>", {}, r"joint 'j' has no <child link=\.\.\.>"),
    ],
)
def test_from_urdf_errors_name_the_element(text, kwargs, match):
    """Malformed or unsupported URDFs raise RobotDefinitionError naming the element."""
    with pytest.raises(RobotDefinitionError, match=match):
        from_urdf(text, **kwargs)


def test_from_urdf_missing_file_names_it(tmp_path):
    """A file that does not exist raises RobotDefinitionError with the file name."""
    missing = tmp_path / "nothing.urdf"
    with pytest.raises(RobotDefinitionError, match=r"nothing\.urdf") as info:
        from_urdf(missing)
    assert info.value.file == str(missing)


def test_from_urdf_is_reached_from_the_package():
    """dhkin.from_urdf is the same function, reached lazily."""
    assert dhkin.from_urdf is from_urdf


# ------------------------------------------------------------------ to_urdf


@pytest.mark.parametrize("name", dhkin.models.names())
@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_to_urdf_round_trips_every_builtin_model(name, convention):
    """to_urdf of every model: yourdfpy's fk of the text and from_urdf's fk equal robot.fk."""
    rng = np.random.default_rng([dhkin.models.names().index(name), convention == "modified"])
    model = dhkin.models.get(name)
    robot = Robot(model.joints, convention, rot_x(0.4) @ model.base, model.tool, name)
    text = robot.to_urdf()
    q = random_q(robot, rng, m=4)
    urdf_names = [f"joint{i}" if not joint.name else joint.name
                  for i, joint in enumerate(robot.joints, start=1)]
    assert_allclose(parser_fk(text, q, urdf_names, "tool"), robot.fk(q), atol=1e-12)
    back = from_urdf(text, convention=convention)
    assert_allclose(back.fk(q), robot.fk(q), atol=1e-9)
    assert_allclose(back.qlim, robot.qlim)
    assert back.kinds == robot.kinds


def test_to_urdf_writes_the_file_and_keeps_names(tmp_path):
    """path= writes the same text; duplicate or missing names become joint{i}; limits carry
    over, one-sided ones too, and an unlimited revolute joint is continuous."""
    robot = Robot.from_table([(0.3, 0, 0, 0), (0.2, 0, 0, 0), (0, 0, 0, 0), (0, 0, 0, 0)],
                             joints="RRPR", names=["same", "same", None, None],
                             qlim=[(-1, 1), None, (0, np.inf), (-np.inf, np.inf)])
    path = tmp_path / "arm.urdf"
    text = to_urdf(robot, path)
    assert path.read_text() == text
    back = from_urdf(path)
    assert joint_names(back) == ["joint1", "joint2", "joint3", "joint4"]
    assert_allclose(back.qlim, robot.qlim)
    assert text.count('type="continuous"') == 2


def test_to_urdf_handles_gimbal_lock_in_base_and_tool():
    """A base pitched by exactly 90° (where roll and yaw are not unique) round-trips exactly."""
    base = translation([0.1, 0.2, 0.3]) @ rot_z(0.5) @ np.array(
        [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]]) @ rot_x(0.2)
    robot = Robot.from_table([(0.3, 0.5, 0.1, 0.2)], joints="R", base=base, tool=base)
    q = random_q(robot, np.random.default_rng(6))
    assert_allclose(parser_fk(robot.to_urdf(), q, ["joint1"], "tool"), robot.fk(q), atol=1e-14)


# ------------------------------------------------------------------ real robot descriptions


RTB_FILES = [
    ("unimation_puma560_description/urdf/puma560_robot.urdf", None),
    ("kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf", "tool0"),
    ("kuka_description/kuka_kr210/urdf/kr210l150.urdf", "tool0"),
    ("abb_irb140_description/urdf/irb140.urdf", "tool0"),
    ("lynxmotion_al5d_description/urdf/al5d_robot.urdf", None),
]


@pytest.mark.parametrize(("relative", "tip"), RTB_FILES)
def test_from_urdf_real_robots_shipped_with_rtbdata(relative, tip):
    """URDFs that ship in roboticstoolbox's rtbdata: fk equals yourdfpy's at random q."""
    rtbdata = pytest.importorskip("rtbdata")
    path = Path(str(resources.files(rtbdata))) / "xacro" / relative
    robot = from_urdf(path, tip_link=tip)
    q = random_q(robot, np.random.default_rng(7))
    tip = tip or robot_tip(path)
    # al5d prints π/2 with 9 digits; treating such axes as parallel costs ~1e-9 m.
    assert_allclose(robot.fk(q), parser_fk(path, q, joint_names(robot), tip), atol=1e-8)


def robot_tip(path):
    """The single leaf link of a URDF file (for files whose tip we do not name)."""
    model = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    parents = {joint.parent for joint in model.robot.joints}
    (leaf,) = [link.name for link in model.robot.links if link.name not in parents]
    return leaf


@pytest.mark.parametrize(("relative", "tip"), [
    ("kuka_iiwa/model.urdf", "lbr_iiwa_link_7"),
    ("franka_panda/panda.urdf", "panda_hand"),
    ("franka_panda/panda.urdf", "panda_leftfinger"),
])
def test_from_urdf_real_robots_shipped_with_pybullet_data(relative, tip):
    """URDFs that ship in pybullet_data: fk equals yourdfpy's at random q."""
    pybullet_data = pytest.importorskip("pybullet_data")
    path = Path(pybullet_data.getDataPath()) / relative
    robot = from_urdf(path, tip_link=tip)
    q = random_q(robot, np.random.default_rng(8))
    assert_allclose(robot.fk(q), parser_fk(path, q, joint_names(robot), tip), atol=1e-10)


def test_from_urdf_panda_fingers_need_a_tip():
    """pybullet's Panda ends in two fingers: without tip_link the error lists them."""
    pybullet_data = pytest.importorskip("pybullet_data")
    path = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
    with pytest.raises(RobotDefinitionError, match="'panda_leftfinger', 'panda_rightfinger'"):
        from_urdf(path)


# ------------------------------------------------------------------ IK of files nobody here wrote


def _typed(robot: Robot) -> Robot:
    """The same arm typed as a DH table: twists within 1e-6 of a multiple of π/2 made exact,
    lengths, base and tool rounded to 6 decimals (what a person copying the file writes)."""
    import dataclasses

    def snap(x: float) -> float:
        k = round(x / (np.pi / 2))
        return k * np.pi / 2 if abs(x - k * np.pi / 2) < 1e-6 else x

    joints = tuple(dataclasses.replace(joint, alpha=snap(joint.alpha), a=round(joint.a, 6),
                                       **({"d": round(joint.d, 6)} if joint.kind == "R" else {}))
                   for joint in robot.joints)
    return robot.replace(joints=joints, base=np.round(robot.base, 6), tool=np.round(robot.tool, 6))


def _reachable(robot: Robot, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    low, high = robot.qlim
    q = rng.uniform(np.maximum(low, -2.5), np.minimum(high, 2.5), size=(count, robot.n))
    return q, robot.fk(q)


def _every_solution_exact(robot: Robot, result, T: np.ndarray, tol: float) -> None:
    rows = np.nonzero(result.valid)
    found = robot.fk(result.q[rows])
    assert np.max(np.abs(found - T[rows[0]])) <= tol


def _rtb_path(relative: str) -> Path:
    rtbdata = pytest.importorskip("rtbdata")
    return Path(str(resources.files(rtbdata))) / "xacro" / relative


def test_rtbdata_puma560_urdf_gets_its_closed_form_exact_on_the_file():
    """rtb-data's PUMA writes π/2 as 1.570796325 (1.8e-9 off; its wrist centre splits by
    1e-10 m along axis 5): the closed form of the arm as it is runs, with no refinement (plan
    and method say so and how far off), 8 solutions per generic pose, each exact to 1e-12 on
    the arm of the file, the same count as the arm typed as a DH table and as the general 6R
    (issue 14)."""
    robot = from_urdf(_rtb_path("unimation_puma560_description/urdf/puma560_robot.urdf"))
    plan = dhkin.ik.plan(robot)
    assert plan.solver == "closed-form"
    assert plan.family == "spherical-wrist/elbow"
    assert not plan.refined
    assert plan.deviation <= 1e-12
    assert 1e-9 < plan.exact_deviation < 1e-8
    assert "refined" not in plan.method
    assert "twists 1.8e-09 rad off 90°" in plan.method
    assert "centre split by 1e-10 m along axis 5" in plan.method
    assert "solved as it is by the closed form (no refinement)" in str(plan)
    _q, T = _reachable(robot, 60, 3)
    result = robot.ik(T, limits=False)
    assert result.method == plan.method
    assert np.all(result.count == 8)
    _every_solution_exact(robot, result, T, 1e-12)
    assert np.nanmax(result.error) <= 1e-12
    typed = _typed(robot)
    assert dhkin.ik.plan(typed).family == plan.family
    assert not dhkin.ik.plan(typed).refined
    by_table = typed.ik(T, limits=False)
    assert np.array_equal(by_table.count, result.count)
    general = general6r.solve(robot, T[:5], limits=False)
    assert np.array_equal(general.count, result.count[:5])
    for k in range(5):  # the same solutions as the general 6R of the file's arm
        ours, theirs = result.q[k][result.valid[k]], general.q[k][general.valid[k]]
        gaps = np.abs(np.angle(np.exp(1j * (theirs[:, None] - ours[None]))))
        assert np.all(np.min(np.max(gaps, axis=-1), axis=1) < 1e-6)
    single = robot.ik(T[0], limits=False)
    assert len(single) == 8
    assert np.max(single.error) <= 1e-12


def test_rtbdata_puma560_urdf_at_a_tight_structure_tolerance_says_why_not():
    """At structure_tol=1e-9 the PUMA file's wrist is 'perpendicular only to 1.8e-09 rad':
    the plan says so in numbers, and robot.ik runs the general 6R with the same solutions."""
    robot = from_urdf(_rtb_path("unimation_puma560_description/urdf/puma560_robot.urdf"))
    plan = dhkin.ik.plan(robot, tol=1e-9)
    assert plan.solver == "general-6r"
    text = str(plan)
    assert "perpendicular only to 1.8e-09 rad; the structure tolerance is 1e-09 rad" in text
    _, T = _reachable(robot, 3, 4)
    tight = robot.ik(T, limits=False, structure_tol=1e-9)
    assert tight.method == general6r.METHOD
    assert np.array_equal(tight.count, robot.ik(T, limits=False).count)


def test_rtbdata_irb140_urdf_wrist_is_offset_and_the_plan_says_by_how_much():
    """rtb-data's irb140.urdf puts joint 6 2 cm off axis 4 (joint_6 origin z = 0.02): no
    spherical wrist, which the plan states with the distance; the offset is within the
    calibrated bound, so the nominal arm's closed form runs; every solution is exact."""
    robot = from_urdf(_rtb_path("abb_irb140_description/urdf/irb140.urdf"), tip_link="tool0")
    plan = dhkin.ik.plan(robot)
    assert plan.solver == "calibrated"
    assert "spherical wrist" in plan.calibrated.description
    wrist = plan.findings[0]
    assert not wrist.applies
    assert wrist.failed[0].unit == "m"
    assert 0.005 < wrist.failed[0].value < 0.03
    assert dhkin.ik.plan(dhkin.models.irb140()).solver == "closed-form"  # the catalogue's arm
    _, T = _reachable(robot, 3, 5)
    result = robot.ik(T, limits=False)
    assert np.all(result.count >= 1)
    _every_solution_exact(robot, result, T, 1e-9)


@pytest.mark.parametrize("relative", [
    "kuka_description/kuka_kr16/urdf/kr16_2.urdf",
    "kuka_description/kuka_kr210/urdf/kr210l150.urdf",
    "kuka_description/kuka_kr120/urdf/kr120r2500pro.urdf",
])
def test_rtbdata_kuka_kr_urdfs_solve_in_closed_form(relative):
    """The KUKA KR files: elbow + spherical wrist exactly; 4 or 8 solutions per generic pose
    (limits off; 4 where the shoulder cannot reach over), as many as the general 6R finds,
    each exact, the same count as the arm typed as a DH table."""
    robot = from_urdf(_rtb_path(relative), tip_link="tool0")
    plan = dhkin.ik.plan(robot)
    assert plan.family == "spherical-wrist/elbow"
    assert not plan.refined
    _, T = _reachable(robot, 40, 6)
    result = robot.ik(T, limits=False)
    assert set(result.count.tolist()) <= {4, 8}
    assert 8 in result.count
    assert np.array_equal(general6r.solve(robot, T[:4], limits=False).count, result.count[:4])
    _every_solution_exact(robot, result, T, 1e-9)
    assert np.array_equal(_typed(robot).ik(T, limits=False).count, result.count)


def _pybullet_path(relative: str) -> Path:
    pybullet_data = pytest.importorskip("pybullet_data")
    return Path(pybullet_data.getDataPath()) / relative


def test_pybullet_xarm6_is_a_general_6r_with_every_solution_exact():
    """The xArm 6 (twists printed as 1.5708, 3.7e-6 off; a 7.6 cm wrist offset) has no
    structured closed form: the plan names the wrist offset, the general 6R solves it."""
    robot = from_urdf(_pybullet_path("xarm/xarm6_robot.urdf"))
    plan = dhkin.ik.plan(robot)
    assert plan.solver == "general-6r"
    assert "axes 4, 5 and 6 meet in a point only to" in str(plan)
    q, T = _reachable(robot, 4, 7)
    result = robot.ik(T, limits=False)
    assert np.all(result.count >= 1)
    _every_solution_exact(robot, result, T, 1e-9)
    for k in range(4):  # the pose's own configuration is among the solutions
        found = result.q[k][result.valid[k]]
        gaps = np.abs(np.angle(np.exp(1j * (found - q[k]))))
        assert np.min(np.max(gaps, axis=-1)) < 1e-6


@pytest.mark.parametrize(("relative", "tip", "model"), [
    ("kuka_iiwa/model.urdf", "lbr_iiwa_link_7", "iiwa14"),
    ("franka_panda/panda.urdf", "panda_hand", "panda"),
])
def test_pybullet_redundant_arms_get_the_numerical_solver_like_their_dh_tables(relative, tip,
                                                                              model):
    """7-joint arms: no closed form (the plan says why), the numerical solver, as for the
    built-in model of the same arm; its solution reproduces the pose."""
    robot = from_urdf(_pybullet_path(relative), tip_link=tip)
    plan = dhkin.ik.plan(robot)
    assert plan.solver == "numeric" == dhkin.ik.plan(dhkin.models.get(model)).solver
    assert "6 joints" in str(plan)
    q, T = _reachable(robot, 1, 8)
    result = robot.ik(T[0], q_near=q[0] + 0.05)
    assert len(result) == 1
    assert np.max(np.abs(robot.fk(result.q[0]) - T[0])) <= 1e-9
# ---------------------------------------------------------------------- named errors (issue 19)

LOOP = """<robot name="loop">
  <link name="a"/><link name="b"/><link name="c"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


@pytest.mark.parametrize("kwargs", [{}, {"base_link": "a", "tip_link": "b"},
                                    {"base_link": "b", "tip_link": "c"}])
def test_from_urdf_refuses_joints_that_form_a_loop(kwargs):
    """Issue 19: with base_link/tip_link given, a loop gave a 1-joint robot; now it is named."""
    with pytest.raises(RobotDefinitionError,
                       match=r"the joints form a loop \('j\d' -> 'j\d' -> 'j\d'\)"):
        from_urdf(LOOP, **kwargs)


@pytest.mark.parametrize("axis", ["0 1", "0 0 1 0", "1"])
def test_from_urdf_refuses_an_axis_without_three_numbers(axis):
    """Issue 19: <axis xyz="0 1"/> raised numpy's matmul error; now named with the joint."""
    text = ARM.format(type="continuous", extra="", parent="b").replace(
        'axis xyz="0 0 1"', f'axis xyz="{axis}"')
    with pytest.raises(RobotDefinitionError,
                       match=r"joint 'j1': <axis xyz=\.\.\.> must hold 3 numbers"):
        from_urdf(text)


@pytest.mark.parametrize("bounds", ['lower="inf" upper="inf"', 'lower="-inf" upper="-inf"'])
def test_from_urdf_refuses_an_empty_limit_range(bounds):
    """Issue 19: limits (inf, inf) were accepted; they hold no q, so they are refused."""
    text = ARM.format(type="revolute", extra="", parent="b").replace(
        'lower="-1" upper="1"', bounds)
    with pytest.raises(RobotDefinitionError, match=r"joint 'j2' has limits .*empty range"):
        from_urdf(text)


def test_from_urdf_of_the_test_files_trips_no_unit_check():
    """The URDFs of tests/data import without errors or UnitWarnings (issue 14's bounds)."""
    import warnings

    from dhkin import UnitWarning

    for path, tip in ((DATA / "ur5.urdf", "tool0"), (DATA / "stanford.urdf", None)):
        robot = from_urdf(path, tip_link=tip)
        with warnings.catch_warnings():
            warnings.simplefilter("error", UnitWarning)
            rebuilt = Robot.from_table(robot.table, joints=robot.kinds, qlim=list(robot.qlim.T))
        assert rebuilt.n == robot.n


# ---------------------------------------------------------------------- fuzz (issue 19, point 4)

from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_URDF_NASTY = ["", "x", "nan", "inf", "-inf", "1e308", "0 1", "0 0 0", "1 2 3 4", "nan 0 0",
               "a", "b", "c", "revolute", "prismatic", "floating", "fixed", "continuous"]


@st.composite
def mutated_urdf(draw):
    """The UR5 URDF with attributes garbled and elements dropped or duplicated."""
    import re

    text = (DATA / "ur5.urdf").read_text()
    attributes = list(re.finditer(r'(\w+)="([^"]*)"', text))
    for _ in range(draw(st.integers(1, 4))):
        if draw(st.booleans()):
            match = draw(st.sampled_from(attributes))
            value = draw(st.sampled_from(_URDF_NASTY) | st.text(
                alphabet=st.characters(blacklist_characters='"<>&', blacklist_categories=["Cs"]),
                max_size=6))
            text = text.replace(match.group(0), f'{match.group(1)}="{value}"', 1)
        else:
            elements = list(re.finditer(r"<(joint|link)\b.*?(</\1>|/>)", text, re.S))
            if not elements:
                break
            match = draw(st.sampled_from(elements))
            keep = draw(st.sampled_from(["", match.group(0) * 2]))
            text = text[:match.start()] + keep + text[match.end():]
    return text


@given(mutated_urdf(), st.sampled_from([{}, {"tip_link": "tool0"},
                                        {"base_link": "base_link", "tip_link": "wrist_3_link"}]))
def test_fuzzed_urdfs_give_a_robot_or_a_named_error(text, kwargs):
    """Mutations of a valid URDF give a robot with finite fk or a RobotDefinitionError."""
    import warnings

    from dhkin import UnitWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnitWarning)
        try:
            robot = from_urdf(text, **kwargs)
        except RobotDefinitionError:
            return
    assert np.isfinite(robot.fk(np.zeros(robot.n))).all()


def test_a_xacro_argument_left_in_a_comment_is_plain_urdf():
    """Generated URDFs keep their xacro arguments in comments (pybullet_data's
    xarm6_with_gripper.urdf): not a xacro file."""
    text = ARM.format(type="continuous", extra="", parent="b").replace(
        "<link name=\"a\"/>", "<!-- namespace=\"${ns}\" --><link name=\"a\"/>")
    assert "${ns}" in text
    assert from_urdf(text).n == 2
