"""Tests of dhkin.models: the registry, link constants, limits and real arms' poses.

The expected poses of the real arms are derived by hand from their published
dimensions (frame by frame, as the comments say), never taken from dhkin.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin import DHKinError, Robot, RobotDefinitionError, models
from dhkin.transforms import homogeneous, rot_x, rot_y, rot_z, trans_x, trans_z

DEG = math.pi / 180
SEED_MODELS = (
    "articulated", "cylindrical", "cylindrical_wrist", "planar_elbow", "scara",
    "spherical_arm", "spherical_wrist", "stanford",
)
REAL_ARMS = (
    "cobra600", "gen3", "iiwa14", "irb140", "jaco", "kr5", "panda", "puma560", "stanford_arm",
    "ur10", "ur3", "ur5",
)
# Joints documented as turning without limit (0-based): UR3's wrist 3, Jaco's 1, 4, 5, 6.
CONTINUOUS = {"ur3": (5,), "jaco": (0, 3, 4, 5), "gen3": (0, 2, 4, 6)}


def pose(R, p):
    """The 4x4 transform of a 3x3 rotation and a position."""
    return homogeneous(np.asarray(R, dtype=float), np.asarray(p, dtype=float))


FLIP_X = np.diag([1.0, -1.0, -1.0])  # Rot_x(π): tool pointing down


class TestRegistry:
    def test_names_is_the_sorted_tuple_of_every_model(self):
        """names() lists the seed's examples and the real arms, sorted, as a tuple (issue 2)."""
        found = models.names()
        assert isinstance(found, tuple)
        assert found == tuple(sorted(SEED_MODELS + REAL_ARMS))

    @pytest.mark.parametrize("name", SEED_MODELS + REAL_ARMS)
    def test_every_model_builds_with_its_name(self, name):
        """Each model function returns a Robot named after it, equal to get(name)."""
        robot = getattr(models, name)()
        assert isinstance(robot, Robot)
        assert robot.name == name
        assert models.get(name) == robot
        assert np.isfinite(robot.fk(np.zeros(robot.n))).all()

    def test_models_is_reached_from_a_plain_import(self):
        """dhkin.models is available after `import dhkin` (lazy submodule)."""
        assert dhkin.models.names() == models.names()

    def test_get_passes_the_constants(self):
        """get(name, **constants) is the same as calling the function with them."""
        assert models.get("scara", a1=0.4, d4=0.2) == models.scara(a1=0.4, d4=0.2)
        assert models.get("panda", hand=True) == models.panda(hand=True)

    def test_unknown_name_suggests_the_closest(self):
        """An unknown name raises DHKinError naming the closest model and listing all."""
        message = r"unknown model 'puma'\. Did you mean 'puma560'\?"
        with pytest.raises(DHKinError, match=message) as error:
            models.get("puma")
        for name in models.names():
            assert name in str(error.value)
        with pytest.raises(DHKinError, match="Did you mean 'ur5'"):
            models.get("UR5")

    def test_unknown_name_without_a_close_match(self):
        """A name like no model's lists the valid names without a suggestion."""
        with pytest.raises(DHKinError, match="Valid models: articulated, cobra600") as error:
            models.get("zzzzzzzz")
        assert "Did you mean" not in str(error.value)

    def test_name_must_be_a_string(self):
        """A model name that is not a string raises DHKinError."""
        with pytest.raises(DHKinError, match="must be a string, got 5"):
            models.get(5)

    def test_unknown_constant_names_it_and_the_valid_ones(self):
        """A constant the model lacks raises RobotDefinitionError naming it and the valid ones."""
        with pytest.raises(
            RobotDefinitionError,
            match=r"model 'planar_elbow' has no constant 'a3'; its constants are a1, a2\.",
        ) as error:
            models.get("planar_elbow", a3=1.0)
        assert error.value.field == "a3"
        message = "'puma560' has no constant 'd1'; it takes no constants"
        with pytest.raises(RobotDefinitionError, match=message):
            models.get("puma560", d1=0.5)

    @pytest.mark.parametrize("value", ["long", float("nan"), None, True])
    def test_bad_constant_value_names_the_constant(self, value):
        """A constant that is not a finite number raises RobotDefinitionError naming it."""
        with pytest.raises(RobotDefinitionError, match=r"scara: `a2` must be"):
            models.get("scara", a2=value)

    @pytest.mark.parametrize("name", SEED_MODELS + REAL_ARMS)
    def test_summary_is_one_line(self, name):
        """summary(name) is the first line of the model's docstring, naming its source."""
        line = models.summary(name)
        assert "\n" not in line
        assert line == getattr(models, name).__doc__.strip().splitlines()[0]

    def test_summary_of_a_seed_example_cites_it(self):
        """The seed's examples say which example and table they are."""
        assert "Example 3.6" in models.summary("scara")
        assert "Table 4.1" in models.summary("articulated")

    def test_panda_hand_must_be_a_bool(self):
        """panda(hand=...) accepts only True or False."""
        with pytest.raises(RobotDefinitionError, match="`hand` must be True or False"):
            models.panda(hand="yes")


class TestConstants:
    # (row, column) of each constant in the link table: a -> column 0, d -> column 2,
    # link i -> row i - 1 (the standalone wrist's links 4..6 are its rows 0..2).
    @pytest.mark.parametrize("name", SEED_MODELS)
    def test_each_constant_sets_its_table_entry(self, name):
        """Changing one link constant changes exactly its entry of the link table."""
        defaults = models.constants(name)
        assert defaults, name
        base = models.get(name).table
        first_link = 4 if name == "spherical_wrist" else 1
        for constant in defaults:
            changed = models.get(name, **{constant: 0.777}).table
            row, column = int(constant[1:]) - first_link, {"a": 0, "d": 2}[constant[0]]
            expected = base.copy()
            expected[row, column] = 0.777
            assert_allclose(changed, expected, atol=0, err_msg=f"{name}.{constant}")

    @pytest.mark.parametrize("name", SEED_MODELS)
    def test_defaults_are_the_table_values(self, name):
        """constants(name) gives the defaults that the default robot's table holds."""
        table = models.get(name).table
        first_link = 4 if name == "spherical_wrist" else 1
        for constant, value in models.constants(name).items():
            row, column = int(constant[1:]) - first_link, {"a": 0, "d": 2}[constant[0]]
            assert table[row, column] == value
            assert value > 0

    def test_real_arms_take_no_length_constants(self):
        """Real arms have fixed published dimensions: constants() is empty."""
        for name in REAL_ARMS:
            assert models.constants(name) == {}


class TestLimitsAndConfigurations:
    @pytest.mark.parametrize("name", REAL_ARMS)
    def test_real_arms_have_joint_limits(self, name):
        """Every joint of a real arm is limited, except those documented as continuous."""
        robot = models.get(name)
        low, high = robot.qlim
        free = CONTINUOUS.get(name, ())
        for i in range(robot.n):
            if i in free:
                assert low[i] == -np.inf
                assert high[i] == np.inf
            else:
                assert np.isfinite([low[i], high[i]]).all()
                assert low[i] < high[i]

    @pytest.mark.parametrize("name", SEED_MODELS)
    def test_seed_models_are_unlimited(self, name):
        """The seed's tables give no limits, so neither do its models."""
        assert np.all(np.isinf(models.get(name).qlim))

    def test_documented_limits(self):
        """A few limits as published: PUMA joint 2, Panda joint 4, Cobra quill, UR5 ±360°."""
        assert_allclose(models.puma560().qlim[:, 1], [-45 * DEG, 225 * DEG])
        assert_allclose(models.panda().qlim[:, 3], [-3.0718, -0.0698])
        assert_allclose(models.cobra600().qlim[:, 2], [0.0, 0.210])
        assert_allclose(models.ur5().qlim, np.tile([[-2 * np.pi], [2 * np.pi]], 6))
        assert_allclose(models.stanford_arm().qlim[:, 2], [0.3048, 1.27])

    @pytest.mark.parametrize("name", SEED_MODELS + REAL_ARMS)
    def test_configurations_have_one_value_per_joint(self, name):
        """Every model has "qz" (zeros), and every configuration has shape (n,)."""
        n = models.get(name).n
        found = models.configurations(name)
        assert_allclose(found["qz"], np.zeros(n), atol=0)
        for label, q in found.items():
            assert q.shape == (n,), label

    @pytest.mark.parametrize("name", REAL_ARMS)
    def test_configurations_respect_the_limits(self, name):
        """Named configurations lie within the joint limits, except the documented "qz"s."""
        robot = models.get(name)
        outside = {"jaco": "qz", "panda": "qz", "stanford_arm": "qz"}
        for label, q in models.configurations(name).items():
            assert robot.within_limits(q) == (outside.get(name) != label), label

    def test_puma_configurations(self):
        """The PUMA's qr, qs, qn are those of Corke's model."""
        found = models.configurations("puma560")
        assert_allclose(found["qr"], [0, np.pi / 2, -np.pi / 2, 0, 0, 0], atol=0)
        assert_allclose(found["qs"], [0, 0, -np.pi / 2, 0, 0, 0], atol=0)
        assert_allclose(found["qn"], [0, np.pi / 4, -np.pi, 0, np.pi / 4, 0], atol=0)

    def test_configuration_arrays_are_new(self):
        """A returned configuration can be modified without changing the next one."""
        q = models.configuration("puma560", "qr")
        q[:] = 7.0
        assert models.configuration("puma560", "qr")[1] == pytest.approx(np.pi / 2)

    def test_unknown_configuration_lists_the_labels(self):
        """An unknown label raises DHKinError listing the model's labels."""
        message = r"no configuration 'qq'; its configurations are qn, qr, qs, qz\."
        with pytest.raises(DHKinError, match=message):
            models.configuration("puma560", "qq")


class TestRealArmPoses:
    def test_puma560_zero_pose(self):
        """PUMA at qz: arm an L, wrist up. o = (a2 + a3, -d3, d1 + d4), R = I.

        z1 = -y0 (twist +90°), the upper arm a2 runs along x0, the shoulder offset d3
        along z2 = -y0, a3 along x3 = x0; twist -90° turns z3 up, so the forearm d4
        rises; the wrist twists ±90° cancel. d1 is the 26.45 in pedestal.
        """
        a2, a3, d3, d4, d1 = 0.4318, 0.0203, 0.15005, 0.4318, 26.45 * 0.0254
        expected = pose(np.eye(3), [a2 + a3, -d3, d1 + d4])
        assert_allclose(models.puma560().fk(np.zeros(6)), expected, atol=1e-12)

    def test_puma560_ready_pose(self):
        """PUMA at qr: the upper arm turned up by 90° about -y0, the forearm still vertical.

        Then o3 = (a3, -d3, d1 + a2) and the forearm adds d4 upwards; R = I again
        because θ2 + θ3 = 0.
        """
        a2, a3, d3, d4, d1 = 0.4318, 0.0203, 0.15005, 0.4318, 26.45 * 0.0254
        expected = pose(np.eye(3), [a3, -d3, d1 + a2 + d4])
        q = models.configuration("puma560", "qr")
        assert_allclose(models.puma560().fk(q), expected, atol=1e-12)

    @pytest.mark.parametrize(
        ("name", "a2", "a3", "d1", "d4", "d5", "d6"),
        [
            ("ur3", -0.24365, -0.21325, 0.1519, 0.11235, 0.08535, 0.0819),
            ("ur5", -0.425, -0.39225, 0.089159, 0.10915, 0.09465, 0.0823),
            ("ur10", -0.612, -0.5723, 0.1273, 0.163941, 0.1157, 0.0922),
        ],
    )
    def test_universal_robots_zero_pose(self, name, a2, a3, d1, d4, d5, d6):
        """UR at zero: stretched along -x0; o = (a2 + a3, -(d4 + d6), d1 - d5).

        z1 = z2 = z3 = -y0 (twist 90°) so d4 goes along -y0; twist 90° turns z4 to
        -z0 so d5 goes down; twist -90° turns z5 back to -y0 for d6. Frame 6 is
        frame 1's orientation: x6 = x0, y6 = z0, z6 = -y0.
        """
        R = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]).T  # columns x6, y6, z6
        expected = pose(R, [a2 + a3, -(d4 + d6), d1 - d5])
        assert_allclose(models.get(name).fk(np.zeros(6)), expected, atol=1e-12)

    def test_ur5_zero_pose_in_millimetres(self):
        """UR's own figure: the UR5 flange at zero is at (-817.25, -191.45, -5.491) mm."""
        position = models.ur5().fk(np.zeros(6))[:3, 3] * 1000
        assert_allclose(position, [-817.25, -191.45, -5.491], atol=1e-9)

    def test_panda_zero_pose(self):
        """Panda at zero: flange at (a7, 0, d1 + d3 + d5 - flange), pointing down.

        The ±0.0825 m offsets of joints 4 and 5 cancel; joint 7's twist of 90° after
        joint 6's turns z7 to -z0, and the 0.107 m flange goes down from there.
        """
        expected = pose(FLIP_X, [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107])
        assert_allclose(models.panda().fk(np.zeros(7)), expected, atol=1e-12)

    def test_panda_hand_adds_the_tcp(self):
        """With the Franka Hand the TCP is 0.1034 m further down, turned -45° about z."""
        hand = models.panda(hand=True).fk(np.zeros(7))
        R = FLIP_X @ rot_z(-np.pi / 4)[:3, :3]
        expected = pose(R, [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107 - 0.1034])
        assert_allclose(hand, expected, atol=1e-12)

    def test_iiwa14_stands_straight_up(self):
        """iiwa at zero: every link vertical, the flange 0.36 + 0.42 + 0.40 + 0.126 m up."""
        assert_allclose(models.iiwa14().fk(np.zeros(7)), pose(np.eye(3), [0, 0, 1.306]), atol=1e-12)

    def test_iiwa14_shoulder_tips_the_arm_forward(self):
        """A2 = 90° about +y0 lays the arm along +x0 at shoulder height 0.36 m, R = Rot_y(90°)."""
        q = np.array([0.0, np.pi / 2, 0, 0, 0, 0, 0])
        expected = pose(rot_y(np.pi / 2)[:3, :3], [0.42 + 0.40 + 0.126, 0, 0.36])
        assert_allclose(models.iiwa14().fk(q), expected, atol=1e-12)

    def test_gen3_stands_straight_up(self):
        """Gen3 at zero (issue 18): upright, flange 0.2848 + 0.4208 + 0.3143 + 0.1674 m up
        and 0.0118 + 0.0128 m towards -y0 (the offsets of joints 2 and 4), R = I."""
        expected = pose(np.eye(3), [0.0, -(0.0118 + 0.0128), 0.2848 + 0.4208 + 0.3143 + 0.1674])
        assert_allclose(models.gen3().fk(np.zeros(7)), expected, atol=1e-12)

    def test_gen3_matches_its_published_closed_form(self):
        """Gen3's flange position equals the closed-form fk of the user guide's table as
        printed term by term in libKinovaGen3 (O. Tokatli), at q2 = π/2 (issue 18):
        the arm tips over to +x0 by d3 + d5 + d7 at height d1, shifted by d2 + d4."""
        q = np.array([0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
        position = models.gen3().fk(q)[:3, 3]
        assert_allclose(position, [0.4208 + 0.3143 + 0.1674, -0.0246, 0.2848], atol=1e-12)

    def test_cobra600_zero_and_quill(self):
        """Cobra at zero: links along x0 (0.600 m) at 0.387 m, tool down; the quill lowers it."""
        robot = models.cobra600()
        assert_allclose(robot.fk(np.zeros(4)), pose(FLIP_X, [0.6, 0, 0.387]), atol=1e-12)
        q = np.array([np.pi / 2, 0, 0.1, 0])
        assert_allclose(robot.fk(q)[:3, 3], [0, 0.6, 0.287], atol=1e-12)

    def test_irb140_zero_pose(self):
        """IRB 140 at zero: upper arm along x0, forearm and flange pointing down.

        o = (a1 + a2, 0, d1 - d4 - d6): twists -90° and -90° on links 1 and 3 turn
        z3 to -z0, the wrist twists cancel, R = Rot_x(π).
        """
        expected = pose(FLIP_X, [0.070 + 0.360, 0, 0.352 - 0.380 - 0.065])
        assert_allclose(models.irb140().fk(np.zeros(6)), expected, atol=1e-12)

    def test_kr5_zero_pose(self):
        """KR 5 at zero: o = (a1 + a2 + a3, 0, d1 + d4 + d6), d4, d6 < 0 along upward z3, z5."""
        expected = pose(FLIP_X, [0.18 + 0.6 + 0.12, 0, 0.4 - 0.62 - 0.115])
        assert_allclose(models.kr5().fk(np.zeros(6)), expected, atol=1e-12)

    def test_stanford_arm_boom(self):
        """Stanford arm, boom up: o = (0, d2 - a3, d1 + d3), R = Rot_z(-90°)."""
        q = np.array([0, 0, 0.5, 0, 0, 0])
        expected = pose(rot_z(-np.pi / 2)[:3, :3], [0, 0.154 - 0.0203, 0.412 + 0.5])
        assert_allclose(models.stanford_arm().fk(q), expected, atol=1e-12)

    def test_jaco_follows_kinovas_table(self):
        """Jaco equals Kinova's table with θ1 = -q1 and its offsets, multiplied out by hand."""
        ratio = np.sin(np.pi / 6) / np.sin(np.pi / 3)
        D1, D2, D3, D4, D5, D6, e2 = 0.2755, 0.41, 0.2073, 0.0743, 0.0743, 0.1687, 0.0098
        d4b, d5b, d6b = D3 + ratio * D4, ratio * (D4 + D5), ratio * D5 + D6
        rows = [  # Kinova's alpha, a, d and theta(q)
            (np.pi / 2, 0, D1, lambda q: -q),
            (np.pi, D2, 0, lambda q: q - np.pi / 2),
            (np.pi / 2, 0, -e2, lambda q: q + np.pi / 2),
            (np.pi / 3, 0, -d4b, lambda q: q),
            (np.pi / 3, 0, -d5b, lambda q: q - np.pi),
            (np.pi, 0, -d6b, lambda q: q + 100 * DEG),
        ]
        robot = models.jaco()
        rng = np.random.default_rng(7)
        for q in rng.uniform(-np.pi, np.pi, (5, 6)):
            expected = np.eye(4)
            for (alpha, a, d, theta), qi in zip(rows, q):
                expected = expected @ rot_z(theta(qi)) @ trans_z(d) @ trans_x(a) @ rot_x(alpha)
            assert_allclose(robot.fk(q), expected, atol=1e-12)

    def test_jaco_wrist_is_not_spherical(self):
        """The 60° wrist: the axes of joints 4 and 6 (z3, z5) do not meet."""
        frames = models.jaco().fk_all(np.zeros(6))
        z3, o3 = frames[3, :3, 2], frames[3, :3, 3]
        z5, o5 = frames[5, :3, 2], frames[5, :3, 3]
        normal = np.cross(z3, z5)
        distance = abs(np.dot(o5 - o3, normal)) / np.linalg.norm(normal)
        assert distance > 0.01


def test_every_model_is_exported_by_the_package_from_its_own_module() -> None:
    """Issue 16.3: dhkin.models, now a package (registry, seed_examples, real_arms), exports
    every registered model and registry function in __all__, each the object its module
    defines; the seed's examples and the real arms sit in their own modules."""
    from dhkin.models import real_arms, registry, seed_examples

    registry_functions = {"names", "get", "constants", "summary", "configurations",
                          "configuration"}
    assert set(models.__all__) == set(models.names()) | registry_functions
    for name in models.names():
        home = seed_examples if name in seed_examples.__all__ else real_arms
        assert getattr(models, name) is getattr(home, name), name
    assert set(seed_examples.__all__).isdisjoint(real_arms.__all__)
    assert "puma560" in real_arms.__all__
    assert "stanford" in seed_examples.__all__
    for name in registry_functions:
        assert getattr(models, name) is getattr(registry, name), name
