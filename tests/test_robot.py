"""Tests of dhkin.robot: construction, validation and forward kinematics."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from dhkin import DHKinError, Prismatic, Revolute, Robot, RobotDefinitionError, UnitWarning
from dhkin.joints import Convention
from dhkin.transforms import homogeneous, inverse, rot_x, rot_z, rotation_from_zyz, trans_x, trans_z

PUMA_TABLE = [
    (0.0, np.pi / 2, 0.0, 0.0),
    (0.4318, 0.0, 0.0, 0.0),
    (0.0203, -np.pi / 2, 0.15005, 0.0),
    (0.0, np.pi / 2, 0.4318, 0.0),
    (0.0, -np.pi / 2, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0),
]


def random_pose(rng):
    return homogeneous(rotation_from_zyz(*rng.uniform(-3, 3, 3)), rng.normal(size=3))


def random_robot(rng, n, convention, kinds=None, frames=True):
    """A robot with random DH constants (some twists exactly 0 or ±π/2), base and tool."""
    kinds = kinds or "".join(rng.choice(["R", "P"], n))
    twists = rng.choice([0.0, np.pi / 2, -np.pi / 2, np.pi, 0.0], n) + (
        rng.random(n) < 0.4
    ) * np.clip(rng.normal(size=n), -2.0, 2.0)  # |α| < 2π: beyond it from_table suspects degrees
    rows = np.column_stack([rng.normal(size=n), twists, rng.normal(size=n), rng.normal(size=n)])
    rows[rng.random(n) < 0.3, 0] = 0.0
    base, tool = (random_pose(rng), random_pose(rng)) if frames else (None, None)
    return Robot.from_table(rows, joints=kinds, convention=convention, base=base, tool=tool)


def reference_fk(robot, q):
    """FK by multiplying the basic transforms of each row, one configuration at a time."""
    T = robot.base.copy()
    for joint, qi in zip(robot.joints, q):
        a, alpha, d, theta = joint.dh_row(qi)
        if robot.convention is Convention.MODIFIED:
            T = T @ rot_x(alpha) @ trans_x(a) @ rot_z(theta) @ trans_z(d)
        else:
            T = T @ rot_z(theta) @ trans_z(d) @ trans_x(a) @ rot_x(alpha)
    return T @ robot.tool


class TestConstruction:
    def test_from_table_builds_the_joints(self):
        """Rows and joint letters become Revolute/Prismatic joints with offsets."""
        robot = Robot.from_table([(1.0, 0.5, 0.2, 0.3), (0.0, 0.0, 0.4, 0.1)], joints="RP")
        assert robot.joints == (
            Revolute(a=1.0, alpha=0.5, d=0.2, offset=0.3),
            Prismatic(a=0.0, alpha=0.0, theta=0.1, offset=0.4),
        )
        assert robot.kinds == "RP"
        assert robot.n == 2

    def test_from_table_converts_degrees(self):
        """degrees=True converts twists, revolute offsets and revolute limits."""
        robot = Robot.from_table(
            [(0, 90, 0, 45), (0, -90, 0.5, 0)],
            joints="RP",
            degrees=True,
            qlim=[(-180, 180), (0.0, 1.0)],
        )
        assert_allclose([j.alpha for j in robot.joints], [np.pi / 2, -np.pi / 2])
        assert_allclose(robot.joints[0].offset, np.pi / 4)
        assert_allclose(robot.qlim, [[-np.pi, 0.0], [np.pi, 1.0]])

    def test_qlim_is_infinite_where_unlimited(self):
        """Joints without limits get ±inf in the (2, n) limits array."""
        robot = Robot([Revolute(qlim=(-1, 1)), Prismatic()])
        assert_allclose(robot.qlim, [[-1, -np.inf], [1, np.inf]])

    @pytest.mark.parametrize(
        ("rows", "joints", "message"),
        [
            ([(0, 0, 0)], "R", "joint 1: a DH row must have 4 entries"),
            ([(0, 0, 0, 0), (0, float("nan"), 0, 0)], "RR", "joint 2: `alpha` must be finite"),
            ([(0, 0, 0, 0)], "X", "joint 1: kind must be 'R'"),
            ([(0, 0, 0, 0)], "RR", "one letter per row"),
            ([], "", "at least one joint"),
        ],
    )
    def test_bad_tables_raise_naming_joint_and_field(self, rows, joints, message):
        """A malformed table raises RobotDefinitionError naming the joint and field."""
        with pytest.raises(RobotDefinitionError, match=message):
            Robot.from_table(rows, joints=joints)

    def test_reversed_limits_name_the_joint(self):
        """Reversed limits in from_table name the joint."""
        with pytest.raises(RobotDefinitionError, match=r"joint 2: `qlim` is reversed") as info:
            Robot.from_table([(0, 0, 0, 0)] * 2, qlim=[None, (1, 0)])
        assert info.value.joint == 2
        assert info.value.field == "qlim"

    def test_bad_base_is_rejected(self):
        """A base that is not a rigid transform is a definition error."""
        with pytest.raises(RobotDefinitionError, match="base"):
            Robot([Revolute()], base=np.diag([2.0, 1, 1, 1]))

    def test_robot_is_immutable_and_equal_by_value(self):
        """Robots compare by value, hash, and cannot be mutated."""
        a = Robot.from_table(PUMA_TABLE, name="puma")
        b = Robot.from_table(PUMA_TABLE, name="puma")
        assert a == b
        assert hash(a) == hash(b)
        assert a != a.replace(name="other")
        with pytest.raises(AttributeError):
            a.name = "x"  # type: ignore[misc]
        with pytest.raises(ValueError, match="read-only"):
            a.base[0, 0] = 2.0

    def test_repr_evaluates_to_an_equal_robot(self):
        """repr(robot) is an evaluable call that rebuilds the robot."""
        rng = np.random.default_rng(4)
        robot = random_robot(rng, 4, "modified").replace(name="arm")
        rebuilt = eval(repr(robot), {"Robot": Robot, "Revolute": Revolute, "Prismatic": Prismatic})
        assert rebuilt == robot


class TestForwardKinematics:
    @pytest.mark.parametrize("convention", ["standard", "modified"])
    def test_fk_equals_product_of_basic_transforms(self, convention):
        """fk(q) = base A_1 ... A_n tool for random chains, both conventions (3.5)."""
        rng = np.random.default_rng(5)
        for n in (1, 3, 6, 7):
            robot = random_robot(rng, n, convention)
            q = rng.uniform(-3, 3, n)
            assert_allclose(robot.fk(q), reference_fk(robot, q), atol=1e-12)

    @pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
    def test_fk_shapes_follow_leading_axes(self, shape):
        """q (..., n) gives (..., 4, 4) and fk_all (..., n+1, 4, 4)."""
        robot = Robot.from_table(PUMA_TABLE)
        q = np.zeros((*shape, 6))
        assert robot.fk(q).shape == (*shape, 4, 4)
        assert robot.fk_all(q).shape == (*shape, 7, 4, 4)

    def test_batch_equals_one_configuration_at_a_time(self):
        """A batch gives exactly what each row gives alone."""
        rng = np.random.default_rng(6)
        robot = random_robot(rng, 6, "standard")
        q = rng.uniform(-3, 3, (2, 5, 6))
        batch = robot.fk(q)
        rows = np.array([[robot.fk(q[i, j]) for j in range(5)] for i in range(2)])
        assert_allclose(batch, rows, atol=1e-15)

    def test_fk_accepts_lists_and_integers(self):
        """Joint values may be any array-like of numbers."""
        robot = Robot.from_table(PUMA_TABLE)
        assert_allclose(robot.fk([0, 0, 0, 0, 0, 0]), robot.fk(np.zeros(6)))

    def test_fk_does_not_mutate_its_input(self):
        """q is left untouched."""
        robot = Robot.from_table(PUMA_TABLE)
        q = np.linspace(0, 1, 6)
        robot.fk(q)
        assert_allclose(q, np.linspace(0, 1, 6))

    @pytest.mark.parametrize(
        ("q", "message"),
        [
            (np.zeros(5), r"shape \(\.\.\., 6\) for a 6-joint robot, got \(5,\)"),
            (np.zeros((3, 5)), r"got \(3, 5\)"),
            ([0, 0, np.nan, 0, 0, 0], "joint 3 must be finite, got nan"),
            (np.array([[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, np.inf, 0]]), r"at index \(1,\): joint 5"),
            (["a"] * 6, "must be an array of numbers"),
            (3.0, r"got \(\)"),
        ],
    )
    def test_bad_joint_values_raise(self, q, message):
        """Wrong length, NaN, inf or non-numbers raise a DHKinError saying which."""
        robot = Robot.from_table(PUMA_TABLE)
        with pytest.raises(DHKinError, match=message):
            robot.fk(q)
        with pytest.raises(DHKinError, match=message):
            robot.fk_all(q)

    @pytest.mark.parametrize("convention", ["standard", "modified"])
    def test_fk_all_last_frame_and_tool(self, convention):
        """fk = fk_all[..., n] @ tool and fk_all[..., 0] = base."""
        rng = np.random.default_rng(7)
        robot = random_robot(rng, 5, convention)
        q = rng.uniform(-3, 3, (4, 5))
        frames = robot.fk_all(q)
        assert_allclose(frames[:, 0], np.broadcast_to(robot.base, (4, 4, 4)))
        assert_allclose(frames[:, -1] @ robot.tool, robot.fk(q), atol=1e-14)

    @given(st.integers(0, 2**32 - 1))
    def test_fk_all_frames_are_T_0_i_composed_with_base(self, seed):
        """fk_all(q)[..., i] = base @ T(0, i, q) for every frame i."""
        rng = np.random.default_rng(seed)
        robot = random_robot(
            rng, int(rng.integers(1, 8)), str(rng.choice(["standard", "modified"]))
        )
        q = rng.uniform(-3, 3, (2, robot.n))
        frames = robot.fk_all(q)
        for i in range(robot.n + 1):
            assert_allclose(frames[:, i], robot.base @ robot.T(0, i, q), atol=1e-12)


class TestLinkAndChainTransforms:
    def test_A_is_the_link_transform_of_joint_i(self):
        """A(i, qi) is the i-th factor: T(i-1, i, q) = A(i, q_i) (3.3)."""
        robot = Robot.from_table(PUMA_TABLE)
        q = np.linspace(-1, 1, 6)
        for i in range(1, 7):
            assert_allclose(robot.T(i - 1, i, q), robot.A(i, q[i - 1]), atol=1e-15)

    def test_T_composes_and_inverts(self):
        """T_j^i = T_k^i T_j^k, T_i^i = I and T_i^j = (T_j^i)^-1 (3.3)."""
        robot = Robot.from_table(PUMA_TABLE)
        q = np.linspace(-1, 1, 6)
        assert_allclose(robot.T(1, 5, q), robot.T(1, 3, q) @ robot.T(3, 5, q), atol=1e-14)
        assert_allclose(robot.T(2, 2, q), np.eye(4))
        assert_allclose(robot.T(5, 1, q), inverse(robot.T(1, 5, q)), atol=1e-14)

    def test_T_ignores_base_and_tool(self):
        """T(0, n, q) is A_1 ... A_n without base and tool."""
        rng = np.random.default_rng(8)
        robot = random_robot(rng, 4, "standard")
        q = rng.uniform(-3, 3, 4)
        assert_allclose(robot.base @ robot.T(0, 4, q) @ robot.tool, robot.fk(q), atol=1e-13)

    @pytest.mark.parametrize("convention", ["standard", "modified"])
    def test_T_and_A_share_fk_recurrence(self, convention):
        """T(0, n, q) of a robot without base and tool is fk(q) bit for bit, and A(i, q_i)
        of a quarter-turn twist has exact zeros: one DH recurrence (issue 16), over leading
        axes (), (1,) and (2, 3); and every factor matches the seed's A-matrix (3.10)."""
        from dhkin.joints import dh_transform, mdh_transform

        rng = np.random.default_rng(21)
        robot = random_robot(rng, 5, convention, frames=False)
        transform = dh_transform if convention == "standard" else mdh_transform
        for shape in [(), (1,), (2, 3)]:
            q = rng.uniform(-3, 3, (*shape, 5))
            assert np.array_equal(robot.T(0, 5, q), robot.fk(q))
            product = np.broadcast_to(np.eye(4), (*shape, 4, 4))
            for i, (joint, kind) in enumerate(zip(robot.joints, robot.kinds, strict=True)):
                a, alpha, d, theta = joint.dh_row(0.0)
                A = (transform(a, alpha, d, q[..., i] + theta) if kind == "R"
                     else transform(a, alpha, d + q[..., i], theta))
                assert_allclose(robot.A(i + 1, q[..., i]), A, atol=1e-15)
                product = product @ A
            assert_allclose(robot.T(0, 5, q), product, atol=1e-13)
        twisted = Robot.from_table([(0.3, np.pi / 2, 0.2, 0.0)], convention=convention)
        A = twisted.A(1, 0.4)
        assert np.count_nonzero(A[:3, :3] == 0.0) == 4  # cos(π/2) exactly 0, not 6e-17

    @pytest.mark.parametrize(
        ("i", "message"), [(0, r"joint number in 1\.\.6"), (7, "got 7"), (1.5, "integer")]
    )
    def test_A_rejects_bad_joint_numbers(self, i, message):
        """Joint numbers run 1..n, as in the seed."""
        robot = Robot.from_table(PUMA_TABLE)
        with pytest.raises(DHKinError, match=message):
            robot.A(i, 0.0)

    def test_T_rejects_bad_frame_numbers(self):
        """Frame numbers run 0..n."""
        robot = Robot.from_table(PUMA_TABLE)
        with pytest.raises(DHKinError, match=r"frame number in 0\.\.6, got 7"):
            robot.T(0, 7, np.zeros(6))


class TestLimits:
    def test_within_limits(self):
        """within_limits is true exactly when every joint is inside its interval."""
        robot = Robot([Revolute(qlim=(-1, 1)), Prismatic(qlim=(0, 0.5))])
        inside = robot.within_limits([[0.0, 0.2], [1.5, 0.2], [0.0, -0.1]])
        assert inside.tolist() == [True, False, False]


# ---------------------------------------------------------------------- named errors (issue 19)

ROWS = [(1.0, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0)]


def test_from_table_accepts_a_list_of_joint_letters() -> None:
    """Issue 19: joints=["R", "P"] means "RP" (it raised AttributeError)."""
    assert Robot.from_table(ROWS, joints=["R", "p"]).kinds == "RP"
    with pytest.raises(RobotDefinitionError, match="`joints` must be a string"):
        Robot.from_table(ROWS, joints=[1, 2])  # type: ignore[list-item]


@pytest.mark.parametrize("name", ["qlim", "names"])
def test_from_table_refuses_a_scalar_per_joint_option(name: str) -> None:
    """Issue 19: qlim=5 or names=5 is a RobotDefinitionError naming it (it was a TypeError)."""
    with pytest.raises(RobotDefinitionError, match=f"`{name}` must be a sequence with one entry"):
        Robot.from_table(ROWS, **{name: 5})


@pytest.mark.parametrize("limit", [(np.inf, np.inf), (-np.inf, -np.inf)])
def test_an_empty_limit_range_is_refused(limit: tuple[float, float]) -> None:
    """Issue 19: qlim = (inf, inf) holds no q; it is refused, not a joint nothing can satisfy."""
    with pytest.raises(RobotDefinitionError, match="empty range"):
        Robot.from_table(ROWS, qlim=[limit, None])
    with pytest.raises(RobotDefinitionError, match="empty range"):
        Revolute(qlim=limit)


def test_lengths_are_bounded_so_fk_stays_finite() -> None:
    """Issue 19: a length of 1e308 made fk return inf; lengths beyond MAX_LENGTH are refused."""
    from dhkin._validate import MAX_LENGTH

    with pytest.raises(RobotDefinitionError, match=r"joint 1: .*`a` = 1e\+308 m is beyond"):
        Robot.from_table([(1e308, 0, 0, 0), (1e308, 0, 0, 0)])
    with pytest.raises(RobotDefinitionError, match="`offset`"):
        Prismatic(offset=-2 * MAX_LENGTH)
    with pytest.raises(RobotDefinitionError, match=r"`base`.*beyond"):
        Robot.from_table(ROWS, base=homogeneous(np.eye(3), [1e308, 0, 0]))
    far = Robot((Revolute(a=MAX_LENGTH), Prismatic(offset=MAX_LENGTH)))
    assert np.isfinite(far.fk([0.3, 0.0])).all()


@pytest.mark.parametrize("bad", [np.array([0.1, 0.2 + 1j]), [0.1, 1j]])
def test_fk_refuses_complex_joint_values(bad: object) -> None:
    """Issue 19: complex q lost its imaginary part silently; now a DHKinError naming q."""
    robot = Robot.from_table(ROWS)
    with pytest.raises(DHKinError, match="`q` must hold real numbers"):
        robot.fk(bad)
    with pytest.raises(DHKinError, match="`q` must hold real numbers"):
        robot.fk_all(bad)


def test_fk_refuses_masked_joint_values_and_reads_unmasked_ones() -> None:
    """Issue 19: a masked entry was dropped silently; a mask with nothing masked is just data."""
    robot = Robot.from_table(ROWS)
    masked = np.ma.masked_array([0.1, 0.2], mask=[True, False])
    with pytest.raises(DHKinError, match="`q` is a masked array with 1 masked entry"):
        robot.fk(masked)
    with pytest.raises(DHKinError, match="masked"):
        robot.fk(np.ma.masked_array([[0.1, 0.2]] * 3, mask=[[0, 0], [0, 1], [0, 0]]))
    clear = np.ma.masked_array([0.1, 0.2], mask=[False, False])
    assert_allclose(robot.fk(clear), robot.fk(np.array([0.1, 0.2])), atol=0)


@pytest.mark.parametrize("tol", [np.nan, -1.0, np.inf, "0.1"])
def test_within_limits_refuses_a_bad_tolerance(tol: object) -> None:
    """Issue 19: within_limits(q, tol=nan) answered False; tol must be a finite number >= 0."""
    robot = Robot.from_table(ROWS, qlim=[(-1, 1), None])
    with pytest.raises(DHKinError, match="`tol` must be"):
        robot.within_limits([0.0, 0.0], tol=tol)  # type: ignore[arg-type]
    assert bool(robot.within_limits([1.05, 0.0], tol=0.1))
    assert not bool(robot.within_limits([1.05, 0.0]))


def test_link_transform_refuses_a_non_number() -> None:
    """Issue 19: robot.A(1, "x") raised numpy's ValueError; now a DHKinError naming qi."""
    robot = Robot.from_table(ROWS)
    with pytest.raises(DHKinError, match="`qi` must be an array of numbers, got 'x'"):
        robot.A(1, "x")
    with pytest.raises(DHKinError, match="`qi` must hold real numbers"):
        robot.A(1, 1j)


# ---------------------------------------------------------------------- unit slips (issue 14)


@pytest.mark.parametrize(("row", "kind", "limit", "field"), [
    ((0.0, 90.0, 0.0, 0.0), "R", None, "alpha"),
    ((0.0, 0.0, 0.0, -90.0), "R", None, "offset"),
    ((0.0, 0.0, 0.0, 180.0), "P", None, "theta"),
    ((0.0, 0.0, 0.0, 0.0), "R", (-170.0, 170.0), "qlim"),
])
def test_angles_in_degrees_without_degrees_true_are_refused(
        row: tuple[float, ...], kind: str, limit: tuple[float, float] | None, field: str) -> None:
    """Issue 14: an angle beyond what radians allow names the joint and suggests degrees=True;
    with degrees=True the same table is accepted."""
    rows = [(0.4, 0.0, 0.0, 0.0), row]
    with pytest.raises(RobotDefinitionError, match=f"joint 2: `{field}`.*degrees=True") as caught:
        Robot.from_table(rows, joints="R" + kind, qlim=[None, limit])
    assert (caught.value.joint, caught.value.field) == (2, field)
    robot = Robot.from_table(rows, joints="R" + kind, qlim=[None, limit], degrees=True)
    assert abs(robot.table[1, 1]) <= np.pi
    assert abs(robot.table[1, 3]) <= np.pi


def test_angles_at_the_bounds_are_accepted() -> None:
    """Full turns (|α| = 2π, limits of ±4π) are still radians: the bounds are inclusive."""
    robot = Robot.from_table([(0.0, 2 * np.pi, 0.0, -2 * np.pi)], qlim=[(-4 * np.pi, 4 * np.pi)])
    assert robot.qlim[1, 0] == 4 * np.pi
    with pytest.raises(RobotDefinitionError, match="more than a full turn"):
        Robot.from_table([(0.0, 2 * np.pi + 1e-6, 0.0, 0.0)])


def test_a_table_in_millimetres_warns() -> None:
    """Issue 14: lengths adding up past 20 m give a UnitWarning; 19 m of arm does not."""
    from dhkin import UnitWarning

    with pytest.warns(UnitWarning, match="817 m.*millimetres"):
        robot = Robot.from_table([(425.0, 0, 0, 0), (392.0, 0, 0, 0)])
    assert robot.table[0, 0] == 425.0  # a warning, not a change
    Robot.from_table([(9.5, 0, 0, 0), (0, 0, 9.5, 0)])  # no warning (pytest: warnings are errors)


def test_built_in_models_trip_no_unit_check() -> None:
    """Every built-in model is within the unit bounds: no error, no warning."""
    from dhkin import models

    for name in models.names():
        assert models.get(name).n >= 1


def test_radian_twist_with_degrees_true_warns():
    with pytest.warns(UnitWarning, match="π/2 written in radians"):
        Robot.from_table([(0, 1.5708, 0.3, 0), (0.4, 0, 0, 0)], joints="RR", degrees=True)
