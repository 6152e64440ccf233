"""Structure detection from the DH table alone (dhkin.ik.structure), issue 3 item 4."""

import numpy as np
import pytest

from dhkin import NoClosedFormError, Robot, models
from dhkin.ik.structure import chain_of, closed_form, intersection, wrist_offset
from tests.ik.arms import as_modified, elbow_arm, pieper_arm, scara_arm, shoulder_arm, ur_arm

DEG = np.pi / 180

# PUMA 560 as published in three tables: Corke's standard DH (dhkin.models), Craig's
# modified DH (Introduction to Robotics, Table 3.4), and Lee/Fu's standard DH with the
# shoulder height d1 and the tool flange d6 in the table.
PUMA_CRAIG = [
    (0.0, 0.0, 0.0, 0.0),
    (0.0, -90 * DEG, 0.0, 0.0),
    (0.4318, 0.0, 0.15005, 0.0),
    (0.0203, -90 * DEG, 0.4318, 0.0),
    (0.0, 90 * DEG, 0.0, 0.0),
    (0.0, -90 * DEG, 0.0, 0.0),
]
PUMA_LEE = [
    (0.0, -90 * DEG, 0.6604, 90 * DEG),
    (0.4318, 0.0, 0.1491, 0.0),
    (-0.0203, 90 * DEG, 0.0, 90 * DEG),
    (0.0, -90 * DEG, 0.4331, 0.0),
    (0.0, 90 * DEG, 0.0, 0.0),
    (0.0, 0.0, 0.0563, 0.0),
]


@pytest.mark.parametrize(
    ("robot", "family", "position"),
    [
        (models.puma560(), "spherical-wrist", "elbow"),
        (Robot.from_table(PUMA_CRAIG, convention="modified"), "spherical-wrist", "elbow"),
        (Robot.from_table(PUMA_LEE), "spherical-wrist", "elbow"),
        (models.irb140(), "spherical-wrist", "elbow"),
        (models.kr5(), "spherical-wrist", "elbow"),
        (models.stanford(), "spherical-wrist", "shoulder"),
        (models.ur5(), "three-parallel", "elbow"),
        (models.scara(), "planar", "SCARA"),
        (models.planar_elbow(), "planar", "planar 2R"),
        (models.cylindrical(), "arm", "prismatic"),
        (models.spherical_wrist(), "wrist", "wrist"),
    ],
)
def test_closed_form_family_is_found_from_the_table(robot, family, position):
    """Each arm's family is recognised whatever its parameter set and convention."""
    plan = closed_form(robot)
    assert (plan.family, plan.position) == (family, position)


@pytest.mark.parametrize("make", [elbow_arm, shoulder_arm, ur_arm, scara_arm, pieper_arm])
def test_random_arms_keep_their_family_in_both_conventions(make):
    """A random arm of a family and its modified-DH re-entry get the same plan.

    Where the plan's point is a meeting point of axes (wrist centre, axes 5 and 6)
    it is a property of the geometry, the same in both tables.
    """
    rng = np.random.default_rng(5)
    robot = make(rng)
    standard, modified = closed_form(robot), closed_form(as_modified(robot))
    assert (standard.family, standard.position) == (modified.family, modified.position)
    if standard.family != "planar":
        np.testing.assert_allclose(standard.point, modified.point, atol=1e-12)


def test_chain_axes_are_the_dh_z_axes():
    """Standard DH: joint i turns about z_{i-1}; the chain's axes match fk_all at q = 0."""
    robot = models.puma560()
    chain = chain_of(robot)
    frames = robot.fk_all(np.zeros(6))
    np.testing.assert_allclose(chain.axes, frames[:-1, :3, 2], atol=1e-15)
    np.testing.assert_allclose(chain.M, robot.fk(np.zeros(6)), atol=1e-15)


def test_wrist_centre_is_where_the_last_axes_meet():
    """The PUMA's wrist centre at q = 0 is the origin of frame 4 (standard DH)."""
    robot = models.puma560()
    centre = intersection(chain_of(robot), (3, 4, 5))
    expected = robot.fk_all(np.zeros(6))[4, :3, 3]
    np.testing.assert_allclose(centre, expected, atol=1e-12)


def test_reversed_chain_solves_a_wrist_at_the_base():
    """A 6R arm with its spherical wrist at joints 1-3 is solved from the tool."""
    rng = np.random.default_rng(6)
    arm = elbow_arm(rng, frames=False)
    # the same chain entered backwards: its first three axes meet
    chain = chain_of(arm).reversed()
    assert intersection(chain, (0, 1, 2)) is not None


def test_general_positioner_with_wrist_uses_pieper():
    """A spherical wrist after three arbitrary links is solved by Pieper's quartic."""
    plan = closed_form(pieper_arm(np.random.default_rng(13)))
    assert (plan.family, plan.position) == ("spherical-wrist", "pieper")


@pytest.mark.parametrize("name", ["jaco", "panda", "iiwa14"])
def test_no_closed_form_names_the_missing_property(name):
    """Arms outside every family raise NoClosedFormError saying what is missing."""
    robot = models.get(name)
    with pytest.raises(NoClosedFormError, match="no closed-form") as error:
        closed_form(robot)
    assert "spherical wrist" in error.value.missing or "not revolute" in error.value.missing


def _with_split(robot: Robot, d5: float) -> Robot:
    rows = np.array(robot.table)
    rows[4, 2] = d5
    return Robot.from_table(rows, joints=robot.kinds, base=robot.base, tool=robot.tool)


@pytest.mark.parametrize("numba", [True, False])
def test_wrist_centre_split_along_axis_5_is_solved_as_it_is(numba, monkeypatch):
    """d5 = 1e-10 m (rtb-data's PUMA file, issue 14): axes 4 and 6 cross axis 5 1e-10 m
    apart; wrist_offset measures it, the elbow plan takes it as it is (no refinement: the
    meet check is exact, the method says by how much) and every solution is exact to 1e-12."""
    if not numba:
        monkeypatch.setenv("DHKIN_NUMBA", "0")
    robot = _with_split(models.puma560(), 1e-10)
    d, o4, o5, miss = wrist_offset(chain_of(robot))
    assert abs(d) == pytest.approx(1e-10, rel=1e-6)
    assert miss < 1e-15
    np.testing.assert_allclose(o5 - o4, d * chain_of(robot).axes[4], atol=1e-16)
    plan = closed_form(robot)
    assert plan.wrist_offset is not None
    assert plan.wrist_offset[0] == d
    assert plan.deviation <= 1e-12
    assert plan.exact_deviation == pytest.approx(5e-11, rel=0.1)  # the centre's miss
    assert plan.checks[0].exact
    assert plan.checks[0].name == "axes 4, 5 and 6 meet in a point"
    assert "centre split by 1e-10 m along axis 5" in plan.description
    q = np.random.default_rng(3).uniform(-2, 2, size=(40, 6))
    T = robot.fk(q)
    result = robot.ik(T, limits=False)
    assert np.all(result.count == 8)
    rows = np.nonzero(result.valid)
    assert np.max(np.abs(robot.fk(result.q[rows]) - T[rows[0]])) <= 1e-12


def test_wrist_centre_split_beyond_what_the_closed_form_takes_is_refined():
    """A split the closed form does not take as it is keeps its deviation (refined): 1e-6 m
    on the elbow arm (above SPLIT_MAX), 1e-10 m on the Stanford arm (no elbow)."""
    far = closed_form(_with_split(models.puma560(), 1e-6))
    assert far.wrist_offset is None
    assert far.deviation == pytest.approx(5e-7, rel=0.1)
    stanford = closed_form(_with_split(models.stanford(), 1e-10))
    assert stanford.position == "shoulder"
    assert stanford.wrist_offset is None
    assert stanford.deviation == pytest.approx(5e-11, rel=0.1)
    assert not stanford.checks[0].exact


def test_wrist_twists_off_90_degrees_are_exact_checks():
    """The perpendicular checks of a wrist are solved as they are (the tilted wrist): they
    count in exact_deviation, not in deviation, and say so in words."""
    rows = np.array(models.puma560().table)
    rows[3, 1] += 3e-9
    plan = closed_form(Robot.from_table(rows))
    perpendicular = [check for check in plan.checks if "perpendicular" in check.name]
    assert perpendicular
    assert all(check.exact for check in perpendicular)
    assert plan.deviation <= 1e-12
    assert plan.exact_deviation == pytest.approx(3e-9, rel=1e-3)
    assert "solved as it is" in str(perpendicular[0])
    assert "twists 3e-09 rad off 90°" in plan.description
    assert closed_form(models.puma560()).exact_deviation == 0.0
    assert closed_form(models.puma560()).description == \
        "articulated arm (axes 2 ∥ 3) + spherical wrist"
