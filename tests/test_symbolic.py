"""dhkin.symbolic: exact forward kinematics, the seed's c/s notation, code generation (issue 4).

Expected matrices are built here from elementary SymPy rotations and translations
(never from the module's own A-matrix code), and compared with a difference
that expands to zero.
"""

import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from dhkin import DHKinError, Robot, models, symbolic
from dhkin.transforms import rot_x, rot_z, translation

ATOL = 1e-12
th = sp.symbols("theta1:8")
a_ = {i: sp.Symbol(f"a{i}") for i in range(8)}
d_ = {i: sp.Symbol(f"d{i}") for i in range(8)}


def is_zero(expr):
    """Whether an expression (or every entry of a matrix) is identically zero."""
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    reduced = sp.expand(sp.expand_trig(expr))
    for angle in reduced.free_symbols:  # sin² = 1 - cos², so that the result is unique
        reduced = sp.expand(reduced.subs(sp.sin(angle) ** 2, 1 - sp.cos(angle) ** 2))
    return reduced == 0


def Rz(t):
    return sp.Matrix([[sp.cos(t), -sp.sin(t), 0, 0], [sp.sin(t), sp.cos(t), 0, 0],
                      [0, 0, 1, 0], [0, 0, 0, 1]])


def Rx(t):
    return sp.Matrix([[1, 0, 0, 0], [0, sp.cos(t), -sp.sin(t), 0],
                      [0, sp.sin(t), sp.cos(t), 0], [0, 0, 0, 1]])


def Tr(x=0, y=0, z=0):
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


def puma():
    """The PUMA 560 of Corke's standard-DH table, built from its rows (6 joints, α2 = 0)."""
    return Robot.from_table(
        [(0, 90, 0.6718, 0), (0.4318, 0, 0, 0), (0.0203, -90, 0.15005, 0),
         (0, 90, 0.4318, 0), (0, -90, 0, 0), (0, 0, 0, 0)], degrees=True,
    )


class TestSymbols:
    def test_joint_symbols_follow_the_design_names(self):
        """Revolute joint i is theta{i}, prismatic joint i is d{i} (DESIGN.md)."""
        robot = Robot.from_table([(0, 0, 0, 0)] * 3, joints="RPR")
        assert symbolic.joint_symbols(robot) == (th[0], d_[2], th[2])

    def test_first_joint_renumbers_every_symbol(self):
        """first_joint=4 numbers a three-joint wrist as joints 4, 5, 6 (Example 3.3)."""
        wrist = models.spherical_wrist(d6=0.1)
        T = symbolic.fk(wrist, "symbols", first_joint=4)
        assert T.free_symbols == {th[3], th[4], th[5], d_[6]}
        assert symbolic.joint_symbols(wrist, first_joint=4) == (th[3], th[4], th[5])

    def test_symbols_mode_names_nonzero_lengths_and_odd_twists(self):
        """Non-zero a, d become a{i}, d{i}; a twist of 0.3 rad becomes alpha{i}; π/2 stays."""
        robot = Robot.from_table([(0.5, np.pi / 2, 0.0, 0.0), (0.0, 0.3, 0.2, 0.0)])
        T = symbolic.fk(robot, "symbols")
        assert T.free_symbols == {th[0], th[1], a_[1], d_[2], sp.Symbol("alpha2")}

    def test_modified_convention_names_craigs_constants(self):
        """In modified DH joint i carries a_{i-1}, alpha_{i-1}: symbols a0, alpha1, ..."""
        robot = Robot.from_table([(0.5, 0.0, 0.0, 0.0), (0.4, 0.3, 0.0, 0.0)],
                                 convention="modified")
        T = symbolic.fk(robot, "symbols")
        assert T.free_symbols == {th[0], th[1], a_[0], a_[1], sp.Symbol("alpha1")}

    def test_offsets_are_added_to_the_joint_symbols(self):
        """θ_i = theta_i + offset: an offset of π/2 turns cos into -sin exactly."""
        robot = Robot.from_table([(1.0, 0, 0, np.pi / 2)], joints="R")
        assert symbolic.fk(robot)[0, 3] == -sp.sin(th[0])
        slide = Robot.from_table([(0, 0, 0.25, 0)], joints="P")
        assert symbolic.fk(slide)[2, 3] == d_[1] + sp.Rational(1, 4)

    def test_bad_constants_choice_is_named(self):
        """An unknown `constants` raises a DHKinError naming the valid choices."""
        with pytest.raises(DHKinError, match="'numeric' or 'symbols'"):
            symbolic.fk(models.planar_elbow(), constants="exact")

    def test_bad_robot_and_index_are_named(self):
        """A non-robot and a link number out of 1..n raise DHKinError."""
        with pytest.raises(DHKinError, match=r"dhkin\.Robot"):
            symbolic.fk("planar_elbow")
        with pytest.raises(DHKinError, match=r"1\.\.2"):
            symbolic.A(models.planar_elbow(), 3)
        with pytest.raises(DHKinError, match="first_joint"):
            symbolic.fk(models.planar_elbow(), first_joint=-1)


class TestExactness:
    def test_numeric_puma_has_no_float_and_no_leftover_trig_of_constants(self):
        """Twists ±π/2 and lengths like 0.4318 are exact: no Float, cos(pi/2), 6.12e-17."""
        T = symbolic.fk(puma())
        assert T.atoms(sp.Float) == set()
        assert not T.has(sp.pi)
        assert sp.Rational(2159, 5000) in T.atoms(sp.Rational)  # 0.4318 m
        assert "e-17" not in sp.srepr(T)

    def test_float_twists_give_short_floats_without_residue(self):
        """A numeric twist of 0.3 rad gives cos(0.3), sin(0.3) as floats, no 1e-17 terms."""
        robot = Robot.from_table([(0.1, 0.3, 0.2, 0.1), (0.2, -0.7, 0.0, 0.0)])
        T = symbolic.fk(robot)
        floats = {abs(float(f)) for f in T.atoms(sp.Float)}
        assert min(floats) > 1e-6
        assert sp.Float(np.cos(0.3)) in T.atoms(sp.Float)
        q = np.array([0.4, -1.1])
        assert_allclose(symbolic.lambdify(robot)(q), robot.fk(q), atol=ATOL)

    def test_sixths_and_quarters_of_pi_are_exact(self):
        """A 60° twist has cosine 1/2 and sine √3/2 exactly; an offset of 30° prints as pi/6."""
        robot = Robot.from_table([(0.0, 60.0, 0.0, 30.0)], degrees=True)
        T = symbolic.fk(robot)
        assert T[2, 1] == sp.sqrt(3) / 2
        assert T[2, 2] == sp.Rational(1, 2)
        assert T[0, 0] == sp.cos(th[0] + sp.pi / 6)
        assert symbolic.to_text(T, entry="r11") == "r11 = cos(theta1 + pi/6)"
        assert symbolic.to_text(T, entry="r32") == "r32 = sqrt(3)/2"

    def test_base_and_tool_are_applied_like_robot_fk(self):
        """fk is base @ T_n^0 @ tool; a quarter-turn base leaves no 6.12e-17 behind."""
        robot = models.planar_elbow(a1=1.0, a2=1.0).replace(
            base=translation([0.0, 0.0, 0.5]) @ rot_z(np.pi / 2), tool=rot_x(np.pi / 4))
        T = symbolic.fk(robot)
        assert T[2, 3] == sp.Rational(1, 2)
        assert T[0, 3] == -sp.sin(th[0]) - sp.sin(th[0] + th[1])
        assert is_zero(T[1, 2] - sp.sqrt(2) / 2 * sp.sin(th[0] + th[1]))  # Rot_x(π/4) z-axis
        q = np.array([0.3, -0.8])
        assert_allclose(symbolic.lambdify(robot)(q), robot.fk(q), atol=ATOL)


class TestDerivation:
    def test_A_is_the_product_of_the_four_elementary_transforms(self):
        """A_i = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α) (3.10), for a symbolic twist."""
        robot = Robot.from_table([(0.5, 0.3, 0.2, 0.0)], joints="R")
        alpha = sp.Symbol("alpha1")
        expected = Rz(th[0]) * Tr(z=d_[1]) * Tr(x=a_[1]) * Rx(alpha)
        assert is_zero(symbolic.A(robot, 1, "symbols") - expected)

    def test_modified_A_is_craigs_product(self):
        """Modified DH: A_i = Rot_x(α_{i-1}) Trans_x(a_{i-1}) Rot_z(θ_i) Trans_z(d_i)."""
        robot = Robot.from_table([(0.5, 0.3, 0.2, 0.0)], joints="R", convention="modified")
        alpha = sp.Symbol("alpha0")
        expected = Rx(alpha) * Tr(x=a_[0]) * Rz(th[0]) * Tr(z=d_[1])
        assert is_zero(symbolic.A(robot, 1, "symbols") - expected)

    def test_T_composes_and_inverts(self):
        """T_2^0 T_6^2 = T_6^0 and T_0^3 T_3^0 = I (3.3), for the PUMA."""
        robot = puma()
        assert is_zero(symbolic.T(robot, 0, 2) * symbolic.T(robot, 2, 6) - symbolic.T(robot, 0, 6))
        assert is_zero(symbolic.T(robot, 3, 0) * symbolic.T(robot, 0, 3) - sp.eye(4))
        assert symbolic.T(robot, 4, 4) == sp.eye(4)

    def test_rotation_and_position_are_the_blocks_of_fk(self):
        """rotation() is fk[:3, :3] and position() is fk[:3, 3]."""
        robot = models.scara()
        T = symbolic.fk(robot, "symbols")
        assert symbolic.rotation(robot, "symbols") == T[:3, :3]
        assert symbolic.position(robot, "symbols") == T[:3, 3]
        assert symbolic.rotation(robot).shape == (3, 3)

    def test_parallel_joints_collapse_to_sums_of_angles(self):
        """Three parallel revolute joints give c123 and s123, never c1 c2 c3 products."""
        robot = Robot.from_table([(1.0, 0, 0, 0)] * 3)
        T = symbolic.fk(robot, "symbols")
        assert T[0, 0] == sp.cos(th[0] + th[1] + th[2])
        expected_x = a_[1] * sp.cos(th[0]) + a_[2] * sp.cos(th[0] + th[1]) \
            + a_[3] * sp.cos(th[0] + th[1] + th[2])
        assert sp.expand(T[0, 3] - expected_x) == 0

    def test_modified_parallel_joints_collapse_too(self):
        """Craig's planar 2R (a1 on joint 2): rotation c12, origin a1 c1 (parallel via α1 = 0)."""
        robot = Robot.from_table([(0, 0, 0, 0), (1.0, 0, 0, 0)], convention="modified")
        T = symbolic.fk(robot, "symbols")
        assert T[0, 0] == sp.cos(th[0] + th[1])
        assert T[0, 3] == a_[1] * sp.cos(th[0])

    def test_a_twist_of_pi_gives_differences_of_angles(self):
        """SCARA (3.49): α2 = π makes the rotation depend on θ1 + θ2 − θ4."""
        T = symbolic.fk(models.scara(), "symbols")
        assert T[0, 0] == sp.cos(th[0] + th[1] - th[3])
        assert T[0, 1] == sp.sin(th[0] + th[1] - th[3])

    def test_non_parallel_joints_stay_products(self):
        """Joints with a twist of π/2 between them are not merged (c1 c2, no cos(θ1 ± θ2))."""
        T = symbolic.fk(models.stanford(), "symbols")
        assert not any(
            len(f.args[0].free_symbols) > 1 for f in T.atoms(sp.cos, sp.sin)
        )

    def test_six_joint_arm_is_fast(self):
        """Deriving a six-joint arm (PUMA, Stanford) stays far below a general simplify.

        A loose guard against a regression to `simplify` (minutes); the timing
        itself is reported by benchmarks/symbolic_speed.py.
        """
        for robot in (puma(), models.stanford()):
            symbolic._derive.cache_clear()
            start = time.perf_counter()
            symbolic.fk(robot, "symbols")
            assert time.perf_counter() - start < 10.0


class TestLambdify:
    @pytest.mark.parametrize("name", ["planar_elbow", "cylindrical_wrist", "stanford", "scara",
                                      "articulated", "spherical_arm", "puma560"])
    def test_round_trip_against_fk_on_random_q(self, name):
        """lambdify(robot)(q) equals robot.fk(q) for random q (seeded)."""
        robot = models.get(name)
        rng = np.random.default_rng(7)
        q = rng.uniform(-np.pi, np.pi, (50, robot.n))
        assert_allclose(symbolic.lambdify(robot)(q), robot.fk(q), atol=ATOL)

    @pytest.mark.parametrize("batch", [(), (1,), (2, 3)])
    def test_shapes_follow_the_leading_axes(self, batch):
        """q of shape (..., n) gives (..., 4, 4), exactly like fk."""
        robot = models.scara()
        q = np.random.default_rng(1).uniform(-1, 1, (*batch, robot.n))
        out = symbolic.lambdify(robot)(q)
        assert out.shape == (*batch, 4, 4)
        assert_allclose(out, robot.fk(q), atol=ATOL)

    def test_any_expression_of_the_joints(self):
        """lambdify(robot, expr) evaluates a derived expression, here the position (3.26)."""
        robot = models.planar_elbow(a1=1.0, a2=0.5)
        f = symbolic.lambdify(robot, symbolic.position(robot))
        q = np.array([[0.0, np.pi / 2], [np.pi, 0.0]])
        assert_allclose(f(q)[..., 0], [[1.0, 0.5, 0.0], [-1.5, 0.0, 0.0]], atol=ATOL)
        scalar = symbolic.lambdify(robot, symbolic.fk(robot)[0, 3])
        assert scalar(np.array([0.0, 0.0])).shape == ()

    def test_extra_symbols_are_refused(self):
        """An expression with link symbols cannot be compiled; the error names them."""
        robot = models.planar_elbow()
        with pytest.raises(DHKinError, match="a1, a2"):
            symbolic.lambdify(robot, symbolic.fk(robot, "symbols"))

    def test_bad_q_is_refused(self):
        """A q of the wrong length raises the library's joint-value error."""
        with pytest.raises(DHKinError, match=r"\(\.\.\., 2\)"):
            symbolic.lambdify(models.planar_elbow())([0.0, 0.0, 0.0])

    @given(
        kinds=st.text(alphabet="RP", min_size=1, max_size=3),
        modified=st.booleans(),
        seed=st.integers(0, 2**32 - 1),
    )
    def test_random_tables_round_trip(self, kinds, modified, seed):
        """Random tables (twists 0, ±π/2, π or arbitrary; both conventions) match fk."""
        rng = np.random.default_rng(seed)
        twists = rng.choice([0.0, np.pi / 2, -np.pi / 2, np.pi, rng.uniform(-3, 3)], len(kinds))
        rows = np.column_stack([rng.uniform(-1, 1, len(kinds)), twists,
                                rng.uniform(-1, 1, (len(kinds), 2))])
        robot = Robot.from_table(rows, joints=kinds,
                                 convention="modified" if modified else "standard")
        q = rng.uniform(-np.pi, np.pi, (5, robot.n))
        assert_allclose(symbolic.lambdify(robot)(q), robot.fk(q), atol=1e-10)


class TestText:
    def test_transform_prints_one_entry_per_line_in_the_seeds_order(self):
        """r11, r21, r31, r12, ..., r33, dx, dy, dz: the layout of (3.43)–(3.44)."""
        text = symbolic.to_text(symbolic.fk(models.scara(), "symbols"))
        labels = [line.split(" = ")[0] for line in text.splitlines()]
        assert labels == ["r11", "r21", "r31", "r12", "r22", "r32", "r13", "r23", "r33",
                          "dx", "dy", "dz"]

    def test_products_have_lengths_first_and_shared_lengths_factored(self):
        """Stanford dz (3.44): d3 c2 + d6 (c2 c5 - s2 c4 s5)."""
        T = symbolic.fk(models.stanford(), "symbols")
        assert symbolic.to_text(T, entry="dz") == "dz = d3 c2 + d6 (c2 c5 - s2 c4 s5)"

    def test_numbers_are_exact_decimals(self):
        """PUMA lengths print as written in the table, 0.4318 and 0.0203."""
        text = symbolic.to_text(symbolic.fk(puma()), entry="dz")
        assert text == "dz = 0.4318 s2 + 0.4318 c23 + 0.0203 s23 + 0.6718"

    def test_other_angles_print_in_full(self):
        """θ1 + θ2 − θ4 has no c/s shorthand: cos(theta1 + theta2 - theta4)."""
        T = symbolic.fk(models.scara(), "symbols")
        assert symbolic.to_text(T, entry="r22") == "r22 = -cos(theta1 + theta2 - theta4)"

    def test_shapes_scalars_and_entries(self):
        """3x3 prints r's, a 3-vector dx, dy, dz, a scalar just its text."""
        robot = models.planar_elbow()
        assert symbolic.to_text(symbolic.rotation(robot, "symbols")).splitlines()[0] == "r11 = c12"
        assert symbolic.to_text(symbolic.position(robot, "symbols")).splitlines()[0] == (
            "dx = a1 c1 + a2 c12")
        assert symbolic.to_text(sp.cos(th[1] + th[2])) == "c23"

    def test_unknown_entry_lists_the_valid_ones(self):
        """entry='r44' raises a DHKinError listing r11 ... dz."""
        T = symbolic.fk(models.planar_elbow())
        with pytest.raises(DHKinError, match=r"r11, r21.*dz"):
            symbolic.to_text(T, entry="r44")
        with pytest.raises(DHKinError, match="scalar"):
            symbolic.to_text(T[0, 0], entry="r11")


class TestLatex:
    def test_latex_uses_subscripts(self):
        """c_{12}, s_{23}, a_{1}; one aligned line per entry."""
        T = symbolic.fk(models.planar_elbow(), "symbols")
        assert symbolic.to_latex(T, entry="dx") == "d_{x} = a_{1} c_{1} + a_{2} c_{12}"
        full = symbolic.to_latex(T)
        assert full.startswith("\\begin{aligned}\nr_{11} &= c_{12} \\\\")
        assert full.endswith("d_{z} &= 0\n\\end{aligned}")

    def test_latex_writes_theta_for_other_angles(self):
        """cos(θ1 + θ2 − θ4) is written with \\theta_1 ... in LaTeX."""
        T = symbolic.fk(models.scara(), "symbols")
        assert symbolic.to_latex(T, entry="r11") == (
            r"r_{11} = \cos\left(\theta_1 + \theta_2 - \theta_4\right)")

    def test_latex_matrix(self):
        """matrix=True writes a bmatrix of every entry."""
        T = symbolic.fk(models.planar_elbow(), "symbols")
        text = symbolic.to_latex(T, matrix=True)
        first_row = "c_{12} & -s_{12} & 0 & a_{1} c_{1} + a_{2} c_{12}"
        assert text.startswith("\\begin{bmatrix}\n" + first_row)


class TestImports:
    def test_import_dhkin_does_not_import_sympy(self):
        """`import dhkin` leaves SymPy unloaded; dhkin.symbolic is reached lazily."""
        code = ("import sys, dhkin; assert 'sympy' not in sys.modules; "
                "dhkin.symbolic; assert 'sympy' in sys.modules")
        subprocess.run([sys.executable, "-c", code], check=True)

    def test_missing_sympy_names_the_extra(self):
        """Without SymPy, importing dhkin.symbolic raises ImportError naming dhkin[symbolic]."""
        code = ("import sys; sys.modules['sympy'] = None\n"
                "try:\n    import dhkin.symbolic\nexcept ImportError as e:\n"
                "    assert 'pip install dhkin[symbolic]' in str(e), e\n"
                "else:\n    raise SystemExit('no ImportError')")
        subprocess.run([sys.executable, "-c", code], check=True)

    def test_the_package_keeps_every_name_of_the_single_module(self):
        """Issue 16.3: dhkin.symbolic, now a package, still gives every name of the former
        module, each the object of the submodule that defines it."""
        from dhkin.symbolic import derivation, exact, printer

        homes = {"A": derivation, "Constants": derivation, "T": derivation, "fk": derivation,
                 "joint_symbols": derivation, "lambdify": derivation, "position": derivation,
                 "rotation": derivation, "_derive": derivation, "to_latex": printer,
                 "to_text": printer, "ANGLE_TOL": exact, "LENGTH_TOL": exact}
        assert set(symbolic.__all__) <= set(homes)
        for name, module in homes.items():
            assert getattr(symbolic, name) is getattr(module, name), name


def _rounded_puma() -> Robot:
    """The PUMA 560 as rtb-data's URDF writes it: π/2 as 1.570796325 (1.8e-9 short), a
    length of 1e-10 m where the table has 0, and a base rotation off by 1.8e-9."""
    rows = np.array(models.puma560().table)
    rows[:, 1] = np.where(np.isclose(np.abs(rows[:, 1]), np.pi / 2),
                          np.sign(rows[:, 1]) * 1.570796325, rows[:, 1])
    rows[4, 2] = -1.0e-10
    base = rot_x(1.8e-9)
    return Robot.from_table(rows, base=base)


def test_values_near_exact_ones_are_snapped_and_said_so():
    """Issue 14: twists within GEOMETRY_TOL (1e-6 rad) of ±π/2, a 1e-10 m length and base
    entries near 0 / ±1 derive as the exact ones: the rounded PUMA's fk equals the exact
    PUMA's, no 1.8e-9 float is left, and a DHKinWarning (and snaps()) says what was taken
    as exact."""
    from dhkin import DHKinWarning
    from dhkin.tolerances import GEOMETRY_TOL

    rounded = _rounded_puma()
    notes = symbolic.snaps(rounded)
    assert "joint 1: alpha = 1.570796325 rad as π/2 (by 1.8e-09)" in notes
    assert "joint 5: d = -1e-10 m as 0" in notes
    assert any(note.startswith("base: ") for note in notes)
    with pytest.warns(DHKinWarning, match="as exact: joint 1: alpha = 1.570796325"):
        T = symbolic.fk(rounded)
    exact = symbolic.fk(models.puma560())
    assert is_zero(T - exact)
    assert all(abs(float(f)) > GEOMETRY_TOL for f in T.atoms(sp.Float))
    assert symbolic.snaps(models.puma560()) == ()


def test_values_beyond_the_snap_tolerance_stay_as_they_are():
    """Issue 14: a twist 1e-5 rad off π/2 is a real twist: not snapped, no warning."""
    arm = Robot.from_table([(0.5, np.pi / 2 - 1e-5, 0, 0), (0.4, 0, 0, 0)])
    assert symbolic.snaps(arm) == ()
    f = symbolic.lambdify(arm)
    assert_allclose(f([0.3, 0.4]), arm.fk([0.3, 0.4]), atol=1e-12)
