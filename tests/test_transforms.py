"""Tests of dhkin.transforms: basic rotations, rigid transforms, ZYZ Euler angles."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from dhkin import InvalidPoseError
from dhkin.transforms import (
    check_pose,
    homogeneous,
    inverse,
    is_rotation,
    nearest_rotation,
    pose_defects,
    rigid_pose,
    rot_x,
    rot_y,
    rot_z,
    rotation_angle,
    rotation_from_axis_angle,
    rotation_from_quaternion,
    rotation_from_rpy,
    rotation_from_zyz,
    rotation_log,
    trans_x,
    trans_y,
    trans_z,
    translation,
    wrap_angle,
    zyz_from_rotation,
)

angles = st.floats(-np.pi, np.pi, allow_nan=False)


def random_pose(rng, shape=()):
    """A random rigid transform from random ZYZ angles and a random origin."""
    phi, theta, psi = rng.uniform(-np.pi, np.pi, (3, *shape))
    return homogeneous(rotation_from_zyz(phi, theta, psi), rng.normal(size=(*shape, 3)))


class TestBasicTransforms:
    def test_rotations_match_the_textbook_matrices(self):
        """rot_x, rot_y, rot_z are the right-handed rotations of the seed's chapter 2."""
        a = 0.7
        c, s = np.cos(a), np.sin(a)
        assert_allclose(rot_x(a)[:3, :3], [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-15)
        assert_allclose(rot_y(a)[:3, :3], [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-15)
        assert_allclose(rot_z(a)[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)

    def test_translations_move_along_their_axis(self):
        """trans_x/y/z put the distance in the matching entry of the last column."""
        for axis, transform in enumerate((trans_x, trans_y, trans_z)):
            expected = np.eye(4)
            expected[axis, 3] = 2.5
            assert_allclose(transform(2.5), expected)
        assert_allclose(translation([1.0, 2.0, 3.0])[:3, 3], [1.0, 2.0, 3.0])

    @pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
    def test_shapes_broadcast_over_leading_axes(self, shape):
        """An angle of shape (...) gives transforms of shape (..., 4, 4)."""
        angle = np.full(shape, 0.3)
        for function in (rot_x, rot_y, rot_z, trans_x, trans_y, trans_z):
            assert function(angle).shape == (*shape, 4, 4)
        assert rotation_from_zyz(angle, angle, angle).shape == (*shape, 3, 3)

    def test_dh_product_equals_rotations_times_translations(self):
        """Rot_z Trans_z Trans_x Rot_x composes as matrices do (3.10)."""
        theta, d, a, alpha = 0.4, 0.2, 0.3, -1.1
        product = rot_z(theta) @ trans_z(d) @ trans_x(a) @ rot_x(alpha)
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        expected = [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
        assert_allclose(product, expected, atol=1e-15)


class TestInverse:
    @pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
    def test_inverse_undoes_the_transform(self, shape):
        """inverse(T) @ T is the identity, for any batch shape."""
        T = random_pose(np.random.default_rng(1), shape)
        assert_allclose(inverse(T) @ T, np.broadcast_to(np.eye(4), T.shape), atol=1e-14)
        assert inverse(T).shape == T.shape

    def test_inverse_equals_the_matrix_inverse(self):
        """The R^T form agrees with a general matrix inverse on a rigid transform."""
        T = random_pose(np.random.default_rng(2))
        assert_allclose(inverse(T), np.linalg.inv(T), atol=1e-13)


class TestChecks:
    def test_is_rotation_accepts_rotations_and_rejects_others(self):
        """SO(3) members pass; a reflection, a scaling and NaN fail."""
        R = rotation_from_zyz(0.1, 0.2, 0.3)
        assert bool(is_rotation(R))
        assert not bool(is_rotation(np.diag([1.0, 1.0, -1.0])))
        assert not bool(is_rotation(2 * R))
        assert not bool(is_rotation(np.full((3, 3), np.nan)))

    def test_check_pose_returns_float_array(self):
        """A valid pose comes back as float64 with its shape."""
        T = check_pose(np.eye(4, dtype=int).tolist())
        assert T.dtype == np.float64
        assert T.shape == (4, 4)

    @pytest.mark.parametrize(
        ("pose", "message"),
        [
            (np.eye(3), r"shape \(\.\.\., 4, 4\), got \(3, 3\)"),
            (np.full((4, 4), np.nan), "non-finite"),
            (np.diag([1.0, 1.0, 1.0, 2.0]), "bottom row"),
            (np.diag([2.0, 1.0, 1.0, 1.0]), "not orthonormal"),
            (np.diag([1.0, 1.0, -1.0, 1.0]), "determinant -1"),
            ("pose", "array of numbers"),
        ],
    )
    def test_check_pose_names_the_defect(self, pose, message):
        """Each kind of bad pose raises InvalidPoseError saying what is wrong."""
        with pytest.raises(InvalidPoseError, match=message):
            check_pose(pose)

    def test_check_pose_names_the_bad_pose_of_a_batch(self):
        """In a batch, the message gives the index of the offending pose."""
        T = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
        T[2, 0, 0] = 3.0
        with pytest.raises(InvalidPoseError, match="at index 2"):
            check_pose(T, name="Ts")


class TestEuler:
    def test_wrap_angle_maps_into_half_open_interval(self):
        """Angles land in (-π, π], with -π mapped to π."""
        wrapped = wrap_angle([-np.pi, np.pi, 3 * np.pi, 0.5, -7.0])
        assert_allclose(wrapped, [np.pi, np.pi, np.pi, 0.5, -7.0 + 2 * np.pi])

    def test_rotation_from_zyz_is_the_product_of_three_rotations(self):
        """R = R_z(φ) R_y(θ) R_z(ψ) (seed 2.51)."""
        phi, theta, psi = 0.3, -1.2, 2.0
        expected = (rot_z(phi) @ rot_y(theta) @ rot_z(psi))[:3, :3]
        assert_allclose(rotation_from_zyz(phi, theta, psi), expected, atol=1e-15)

    @given(angles, st.floats(0.01, np.pi - 0.01), angles)
    def test_both_solutions_reproduce_the_rotation(self, phi, theta, psi):
        """Both ZYZ solutions give back R, and the first is the generating triple."""
        R = rotation_from_zyz(phi, theta, psi)
        result = zyz_from_rotation(R)
        assert not bool(result.singular)
        for solution in result.angles:
            assert_allclose(rotation_from_zyz(*solution), R, atol=1e-13)
        assert_allclose(wrap_angle(result.angles[0] - [phi, theta, psi]), 0.0, atol=1e-9)
        assert result.angles[1, 1] <= 0.0

    @pytest.mark.parametrize("theta", [0.0, np.pi, 1e-13, np.pi - 1e-13])
    def test_singular_rotations_fix_phi_and_stay_exact(self, theta):
        """At sin θ ≈ 0 only φ ± ψ is determined: φ takes the given value, R is kept."""
        R = rotation_from_zyz(0.4, theta, -0.9)
        result = zyz_from_rotation(R, phi_singular=0.25)
        assert bool(result.singular)
        assert_allclose(result.angles[:, 0], 0.25)
        for solution in result.angles:
            assert_allclose(rotation_from_zyz(*solution), R, atol=1e-12)

    @pytest.mark.parametrize("sin_theta", [1e-9, 1e-11])
    def test_nearly_singular_rotations_are_reproduced_to_rounding(self, sin_theta):
        """Just off the singularity the residual ψ keeps the angles exact."""
        R = rotation_from_zyz(1.3, sin_theta, -2.2)
        result = zyz_from_rotation(R)
        for solution in result.angles:
            assert_allclose(rotation_from_zyz(*solution), R, atol=1e-15)

    @pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
    def test_zyz_from_rotation_broadcasts(self, shape):
        """Rotations (..., 3, 3) give angles (..., 2, 3) and a mask (...)."""
        rng = np.random.default_rng(3)
        R = rotation_from_zyz(*rng.uniform(-3, 3, (3, *shape)))
        result = zyz_from_rotation(R)
        assert result.angles.shape == (*shape, 2, 3)
        assert result.singular.shape == shape


def test_pose_defects_measure_each_pose():
    """pose_defects gives per-pose measures: finite, bottom row, |RᵀR − I|, det R."""
    from dhkin.transforms import pose_defects

    T = np.broadcast_to(np.eye(4), (4, 4, 4)).copy()
    T[1, 3, 0] = 0.5
    T[2, 0, 0] = 2.0
    T[3, 2, 2] = -1.0
    defects = pose_defects(np.concatenate([T, np.full((1, 4, 4), np.nan)]))
    assert defects.finite.tolist() == [True] * 4 + [False]
    assert_allclose(defects.bottom_error, [0, 0.5, 0, 0, 0])
    assert_allclose(defects.gram_error, [0, 0, 3.0, 0, 0])
    assert_allclose(defects.determinant, [1, 1, 2, -1, 1])


# ---------------------------------------------------------------------- rounded poses (issue 14)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_nearest_rotation_is_the_polar_factor(shape):
    """nearest_rotation gives a rotation (det +1), is the identity on rotations, and equals
    the polar factor M (MᵀM)^(-1/2) of a perturbed rotation; shapes map exactly."""
    rng = np.random.default_rng(3)
    R = random_pose(rng, shape)[..., :3, :3]
    M = R + 1e-3 * rng.normal(size=R.shape)
    P = nearest_rotation(M)
    assert P.shape == (*shape, 3, 3)
    assert np.all(is_rotation(P, 1e-12))
    assert_allclose(nearest_rotation(R), R, atol=1e-14)
    w, V = np.linalg.eigh(np.swapaxes(M, -1, -2) @ M)
    inverse_root = V @ (V.swapaxes(-1, -2) / np.sqrt(w)[..., :, None])
    assert_allclose(P, M @ inverse_root, atol=1e-12)


def test_nearest_rotation_of_a_reflection_has_det_plus_one():
    """A matrix with negative determinant still gives a proper rotation."""
    P = nearest_rotation(np.diag([1.0, 1.0, -1.01]))
    assert_allclose(np.linalg.det(P), 1.0, atol=1e-14)


@pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
def test_rigid_pose_projects_rounded_rotations_and_reports_the_defect(shape):
    """rigid_pose: exact poses come back unchanged with defect 0, 6-decimal ones are made
    rigid with defect = max |RᵀR − I| of the given rotation; translations are kept."""
    rng = np.random.default_rng(4)
    T = random_pose(rng, shape)
    P, defect = rigid_pose(T)
    assert defect.shape == shape
    assert np.all(defect == 0.0)
    assert_allclose(P, T, atol=0)
    rounded = np.round(T, 6)
    P, defect = rigid_pose(rounded)
    expected = pose_defects(rounded).gram_error.reshape(shape)
    assert_allclose(defect, np.where(expected > 1e-9, expected, 0.0), atol=0)
    assert np.all(is_rotation(P[..., :3, :3], 1e-12))
    assert_allclose(P[..., :3, 3], rounded[..., :3, 3], atol=0)
    assert_allclose(P, rounded, atol=5e-6)


def test_the_default_bound_covers_6_decimals_but_not_3():
    """POSE_TOL accepts every 6-decimal rounding of 2000 random rotations and refuses 3
    decimals, saying the defect and the hint."""
    from dhkin.tolerances import POSE_TOL

    T = random_pose(np.random.default_rng(5), (2000,))
    assert pose_defects(np.round(T, 6)).gram_error.max() < POSE_TOL / 2
    rigid_pose(np.round(T, 6))
    with pytest.raises(InvalidPoseError, match=r"index \d+: rotation .* > 1e-05\); try this"):
        rigid_pose(np.round(T, 3), hint="try this")
    with pytest.raises(InvalidPoseError, match=r"> 1e-05\); try this"):
        rigid_pose(np.round(T[0], 3), hint="try this")


# ------------------------------------------------------------ orientation inputs (issue 14)


class TestOrientationConversions:
    def test_known_values(self):
        """Quarter turns: rpy (0, 0, π/2), the quaternion (cos π/4, 0, 0, sin π/4) and the axis
        (0, 0, 2) with angle π/2 are all Rz(π/2); roll alone is Rx, pitch alone Ry."""
        expected = rot_z(np.pi / 2)[:3, :3]
        assert_allclose(rotation_from_rpy(0, 0, np.pi / 2), expected, atol=1e-15)
        assert_allclose(rotation_from_quaternion([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]),
                        expected, atol=1e-15)
        assert_allclose(rotation_from_axis_angle([0, 0, 2.0], np.pi / 2), expected, atol=1e-15)
        assert_allclose(rotation_from_rpy(0.3, 0, 0), rot_x(0.3)[:3, :3], atol=1e-15)
        assert_allclose(rotation_from_rpy(0, 0.3, 0), rot_y(0.3)[:3, :3], atol=1e-15)

    def test_rpy_is_yaw_pitch_roll_about_fixed_axes(self):
        """R = Rz(yaw) Ry(pitch) Rx(roll)."""
        roll, pitch, yaw = 0.3, -0.7, 1.9
        assert_allclose(rotation_from_rpy(roll, pitch, yaw),
                        (rot_z(yaw) @ rot_y(pitch) @ rot_x(roll))[:3, :3], atol=1e-15)

    @pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
    def test_shapes_and_quaternion_axis_angle_agree(self, shape):
        """Leading shapes map exactly; q = (cos θ/2, sin θ/2 k) and (k, θ) give one rotation."""
        rng = np.random.default_rng(6)
        k = rng.normal(size=(*shape, 3))
        theta = rng.uniform(-np.pi, np.pi, shape)
        unit = k / np.linalg.norm(k, axis=-1, keepdims=True)
        quaternion = np.concatenate([np.cos(theta / 2)[..., None],
                                     np.sin(theta / 2)[..., None] * unit], axis=-1)
        R = rotation_from_axis_angle(k, theta)
        assert R.shape == (*shape, 3, 3)
        assert_allclose(rotation_from_quaternion(quaternion), R, atol=1e-14)
        assert_allclose(rotation_from_quaternion(-quaternion), R, atol=1e-14)
        assert np.all(is_rotation(R, 1e-14))
        roll, pitch, yaw = rng.uniform(-np.pi, np.pi, (3, *shape))
        assert rotation_from_rpy(roll, pitch, yaw).shape == (*shape, 3, 3)

    def test_against_scipy(self):
        """The same rotations as scipy's Rotation (its quaternions are x, y, z, w)."""
        transform = pytest.importorskip("scipy.spatial.transform")
        rng = np.random.default_rng(8)
        angles = rng.uniform(-np.pi, np.pi, (5, 3))
        assert_allclose(rotation_from_rpy(*angles.T),
                        transform.Rotation.from_euler("xyz", angles).as_matrix(), atol=1e-14)
        xyzw = transform.Rotation.from_euler("xyz", angles).as_quat()
        assert_allclose(rotation_from_quaternion(np.roll(xyzw, 1, axis=-1)),
                        transform.Rotation.from_quat(xyzw).as_matrix(), atol=1e-14)
        rotvec = rng.normal(size=(5, 3))
        assert_allclose(rotation_from_axis_angle(rotvec, np.linalg.norm(rotvec, axis=-1)),
                        transform.Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-14)

    def test_quaternion_rounded_to_6_decimals_is_normalised(self):
        """A quaternion off unit norm by less than QUATERNION_TOL is normalised, its rotation
        is exact; one further off is an error naming the norm."""
        q = np.round([0.5, 0.5, 0.5, 0.5 + 3e-6], 7)
        assert np.all(is_rotation(rotation_from_quaternion(q), 1e-14))
        with pytest.raises(InvalidPoseError, match=r"norm 1 .*got 1\.41421"):
            rotation_from_quaternion([1.0, 1.0, 0.0, 0.0])
        with pytest.raises(InvalidPoseError, match=r"index 1.*norm 1"):
            rotation_from_quaternion([[1.0, 0, 0, 0], [0.9, 0, 0, 0]])

    def test_bad_input(self):
        """Wrong shapes, NaN and a zero axis raise InvalidPoseError naming the argument."""
        with pytest.raises(InvalidPoseError, match=r"`quaternion` must have shape \(\.\.\., 4\)"):
            rotation_from_quaternion([1.0, 0.0, 0.0])
        with pytest.raises(InvalidPoseError, match="`quaternion` must be finite"):
            rotation_from_quaternion([np.nan, 0.0, 0.0, 1.0])
        with pytest.raises(InvalidPoseError, match="`axis` must be a non-zero vector"):
            rotation_from_axis_angle([0.0, 0.0, 0.0], 1.0)
        with pytest.raises(InvalidPoseError, match=r"`axis` must have shape"):
            rotation_from_axis_angle([1.0, 0.0], 1.0)
        with pytest.raises(InvalidPoseError, match="finite angle"):
            rotation_from_axis_angle([1.0, 0.0, 0.0], np.inf)


class TestRotationLog:
    """rotation_log: the rotation vector of R with its near-π branch (issue 16)."""

    @pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-6, 0.5, 2.0, 3.0, np.pi - 1e-4,
                                       np.pi - 1e-9, np.pi])
    def test_is_the_inverse_of_rotation_from_axis_angle(self, angle):
        """log(R_{u,θ}) = θ u on [0, π], also at and near a half turn, where the skew part
        vanishes (at exactly π the sign of u is free)."""
        u = np.array([2.0, -1.0, 2.0]) / 3.0
        vector = rotation_log(rotation_from_axis_angle(u, angle))
        if angle == np.pi:
            assert_allclose(np.abs(vector @ u), np.pi, atol=1e-12)
        else:
            assert_allclose(vector, angle * u, atol=1e-12)
        assert_allclose(rotation_angle(rotation_from_axis_angle(u, angle)), angle, atol=1e-12)

    @pytest.mark.parametrize("shape", [(), (1,), (2, 3)])
    def test_shapes_and_round_trip(self, shape):
        """(..., 3, 3) gives (..., 3); from_axis_angle of the log is R again, the angle its
        norm, for random rotations including some near π."""
        rng = np.random.default_rng(12)
        R = random_pose(rng, shape)[..., :3, :3]
        if shape == (2, 3):
            R[1, 2] = rotation_from_axis_angle([0.0, 0.6, 0.8], np.pi - 1e-7)
        vector = rotation_log(R)
        assert vector.shape == (*shape, 3)
        angle = np.linalg.norm(vector, axis=-1)
        assert_allclose(angle, rotation_angle(R), atol=1e-12)
        axis = vector / np.where(angle > 0, angle, 1.0)[..., None]
        assert_allclose(rotation_from_axis_angle(axis, angle), R, atol=1e-12)

    def test_bad_shape_is_refused(self):
        """Not (..., 3, 3): an InvalidPoseError naming `R`."""
        with pytest.raises(InvalidPoseError, match=r"`R` must have shape \(\.\.\., 3, 3\)"):
            rotation_log(np.eye(4))
        with pytest.raises(InvalidPoseError, match="`R`"):
            rotation_angle([1.0, 0.0, 0.0])
