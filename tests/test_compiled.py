"""The compiled core (dhkin._compiled) against the NumPy functions it mirrors (issue 16).

Each primitive is called on random inputs, compiled where numba is installed (as the
kernels call it) and as plain Python otherwise, and compared with its NumPy twin to
1e-12.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dhkin import _compiled, joints, transforms
from dhkin._compiled import chain, linalg, ordering, subproblems, vectors
from dhkin._compiled import transforms as compiled_transforms
from dhkin.ik import subproblems as reference_subproblems
from dhkin.ik.polish import pose_distance as reference_pose_distance
from dhkin.ik.result import nearest_turns
from dhkin.transforms import rotation_log as reference_rotation_log
from tests.test_robot import random_pose, random_robot


@pytest.fixture(scope="module", autouse=True)
def core():
    """The core compiled, where numba is (compile_functions with nothing of its own)."""
    return _compiled.compile_functions({}, ())


def unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def as_tuple(v):
    return tuple(float(x) for x in np.ravel(v))


def rotation(rng):
    return transforms.unit_axis_rotation(unit(rng), rng.uniform(-np.pi, np.pi))


def test_vectors_match_numpy():
    """dot, cross, add, subtract, scale and vector_at are NumPy's on (3,) arrays."""
    rng = np.random.default_rng(160)
    for _ in range(20):
        a, b, s = rng.normal(size=3), rng.normal(size=3), float(rng.normal())
        ta, tb = as_tuple(a), as_tuple(b)
        assert_allclose(vectors.dot(ta, tb), a @ b, atol=1e-12)
        assert_allclose(vectors.cross(ta, tb), np.cross(a, b), atol=1e-12)
        assert_allclose(vectors.add(ta, tb), a + b, atol=1e-12)
        assert_allclose(vectors.subtract(ta, tb), a - b, atol=1e-12)
        assert_allclose(vectors.scale(s, ta), s * a, atol=1e-12)
        packed = np.concatenate([b, a])
        assert_allclose(vectors.vector_at(packed, 3), a, atol=0)


def test_cholesky_matches_numpy_and_refuses_indefinite_matrices():
    """linalg.cholesky is numpy.linalg.cholesky's L on positive definite matrices, and
    False on one with a negative eigenvalue (numpy raises LinAlgError there)."""
    rng = np.random.default_rng(161)
    for n in (1, 3, 6):
        J = rng.normal(size=(n + 2, n))
        A = J.T @ J + 1e-3 * np.eye(n)
        work = A.copy()
        assert linalg.cholesky(work, n)
        assert_allclose(np.tril(work), np.linalg.cholesky(A), atol=1e-12)
        indefinite = A - (np.linalg.eigvalsh(A)[0] + 1.0) * np.eye(n)  # one eigenvalue −1
        assert not linalg.cholesky(indefinite.copy(), n)


def test_rotation_products_match_numpy():
    """rotation_product, transposed_product, product_transposed, rotate_vector and
    inverse_rotate_vector are A B, Aᵀ B, A Bᵀ, A v and Aᵀ v of row-major 9-tuples."""
    rng = np.random.default_rng(161)
    for _ in range(20):
        A, B, v = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
        tA, tB, tv = as_tuple(A), as_tuple(B), as_tuple(v)
        assert_allclose(np.reshape(compiled_transforms.rotation_product(tA, tB), (3, 3)), A @ B,
                        atol=1e-12)
        assert_allclose(np.reshape(compiled_transforms.transposed_product(tA, tB), (3, 3)),
                        A.T @ B, atol=1e-12)
        assert_allclose(np.reshape(compiled_transforms.product_transposed(tA, tB), (3, 3)),
                        A @ B.T, atol=1e-12)
        assert_allclose(compiled_transforms.rotate_vector(tA, tv), A @ v, atol=1e-12)
        assert_allclose(compiled_transforms.inverse_rotate_vector(tA, tv), A.T @ v, atol=1e-12)
        packed = np.concatenate([v, A.ravel()])
        assert_allclose(compiled_transforms.rotation_at(packed, 3), A.ravel(), atol=0)


def test_unit_axis_rotation_and_wrap_angle_match_transforms():
    """Rodrigues' rotation and the wrapping into (-π, π] are dhkin.transforms'."""
    rng = np.random.default_rng(162)
    for _ in range(20):
        k, theta = unit(rng), float(rng.uniform(-7.0, 7.0))
        assert_allclose(np.reshape(compiled_transforms.unit_axis_rotation(as_tuple(k), theta),
                                   (3, 3)),
                        transforms.unit_axis_rotation(k, theta), atol=1e-12)
        assert_allclose(compiled_transforms.wrap_angle(theta), transforms.wrap_angle(theta),
                        atol=1e-12)
    assert compiled_transforms.wrap_angle(-np.pi) == np.pi
    assert compiled_transforms.wrap_angle(3 * np.pi) == transforms.wrap_angle(3 * np.pi)


@pytest.mark.parametrize("singular", [False, True])
def test_zyz_from_rotation_matches_transforms(singular):
    """The first ZYZ solution, and φ as given where sin θ is below the tolerance."""
    rng = np.random.default_rng(163)
    for _ in range(20):
        phi, psi = rng.uniform(-np.pi, np.pi, 2)
        theta = 0.0 if singular else rng.uniform(0.1, 3.0)
        R = transforms.rotation_from_zyz(phi, theta, psi)[:3, :3]
        free = float(rng.uniform(-1.0, 1.0))
        expected = transforms.zyz_from_rotation(R, phi_singular=free, tol=1e-12)
        found = compiled_transforms.zyz_from_rotation(as_tuple(R), free, 1e-12)
        assert_allclose(transforms.wrap_angle(np.array(found[:3])), expected.angles[0],
                        atol=1e-12)
        assert (found[3] < 1e-12) == bool(expected.singular)


@pytest.mark.parametrize("angle", ["random", "near pi", "small"])
def test_rotation_log_matches_the_numpy_rotation_vector(angle):
    """The rotation vector, also near π (the symmetric-part branch) and near 0 (the series)."""
    rng = np.random.default_rng(164)
    for _ in range(30):
        k = unit(rng)
        theta = {"random": rng.uniform(0.0, 3.0), "near pi": np.pi - 10.0 ** rng.uniform(-9, -1),
                 "small": 10.0 ** rng.uniform(-14, -6)}[angle]
        R = transforms.unit_axis_rotation(k, theta)
        found = np.array(compiled_transforms.rotation_log(as_tuple(R)))
        assert_allclose(found, reference_rotation_log(R), atol=1e-12)
        assert_allclose(found, theta * k, atol=1e-7 if angle == "near pi" else 1e-12)


def test_is_rigid_matches_check_pose():
    """A rigid pose passes; a skewed rotation, a bad bottom row, a reflection and NaN fail,
    as transforms._is_rigid says."""
    rng = np.random.default_rng(165)
    tol = transforms.DEFAULT_TOL
    poses = [random_pose(rng) for _ in range(5)]
    skewed = poses[0].copy()
    skewed[0, 1] += 1e-6
    bottom = poses[1].copy()
    bottom[3, 0] = 1e-6
    mirrored = poses[2] @ np.diag([1.0, 1.0, -1.0, 1.0])
    missing = poses[3].copy()
    missing[1, 3] = np.nan
    for T in [*poses, skewed, bottom, mirrored, missing]:
        expected = transforms._is_rigid(T.tolist(), tol)
        assert compiled_transforms.is_rigid(T[None], 0, tol) == expected
    assert not compiled_transforms.is_rigid(skewed[None], 0, tol)


def test_rigid_transform_rows_match_numpy():
    """inverse, transform_product and dh_transform on top-three-row 12-tuples."""
    rng = np.random.default_rng(166)
    for _ in range(20):
        A, B = random_pose(rng), random_pose(rng)
        tA, tB = as_tuple(A[:3]), as_tuple(B[:3])
        assert_allclose(np.reshape(compiled_transforms.inverse(tA), (3, 4)),
                        transforms.inverse(A)[:3], atol=1e-12)
        assert_allclose(np.reshape(compiled_transforms.transform_product(tA, tB), (3, 4)),
                        (A @ B)[:3], atol=1e-12)
        a, alpha, d, theta = (float(x) for x in rng.normal(size=4))
        assert_allclose(np.reshape(chain.dh_transform(a, alpha, d, theta), (3, 4)),
                        joints.dh_transform(a, alpha, d, theta)[:3], atol=1e-12)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_chain_and_jacobian_match_the_robot(convention):
    """The DH recurrence (3.5) with base and tool, and the geometric Jacobian, are
    Robot.fk's and Robot.jacobian's, revolute and prismatic joints alike."""
    rng = np.random.default_rng(167)
    for n in (1, 3, 6, 7):
        robot = random_robot(rng, n, convention)
        packed = robot._chain.packed
        for q in rng.uniform(-3.0, 3.0, (4, n)):
            J = np.empty((6, n))
            frame = chain.jacobian(q, packed, J, np.empty((n, 6)))
            pose = np.empty((4, 4))
            chain.write_pose(pose, frame)
            assert_allclose(pose, robot.fk(q), atol=1e-12)
            assert_allclose(J, robot.jacobian(q), atol=1e-12)
            state = chain.base_frame(packed)
            for j in range(n):
                state = chain.apply_joint(state, packed, j, float(q[j]))
            out = np.empty((1, 1, 4, 4))
            chain.write_frame(out, 0, 0, state)
            assert_allclose(out[0, 0], robot.fk_all(q)[-1], atol=1e-12)


def test_pose_distance_matches_the_reference():
    """|p - p*| + angle(Rᵀ R*) of a frame, tiny angles (the series) and large ones."""
    rng = np.random.default_rng(168)
    robot = random_robot(rng, 6, "standard")
    for scale in (1e-9, 1e-5, 1.0):
        q = rng.uniform(-3.0, 3.0, 6)
        T = robot.fk(q)
        target = T @ transforms.homogeneous(rotation(rng) if scale == 1.0 else
                                            transforms.unit_axis_rotation(unit(rng), scale),
                                            scale * rng.normal(size=3))
        frame = chain.base_frame(robot._chain.packed)
        for j in range(6):
            frame = chain.apply_joint(frame, robot._chain.packed, j, float(q[j]))
        frame = chain.apply_tool(frame, robot._chain.packed)
        assert_allclose(chain.pose_distance(frame, target[None], 0),
                        reference_pose_distance(T, target), atol=1e-12, rtol=1e-9)


def test_rotation_to_and_rotate_match_subproblems():
    """Subproblem 1 and Rodrigues' formula on vectors."""
    rng = np.random.default_rng(169)
    for _ in range(20):
        k, p, q = unit(rng), rng.normal(size=3), rng.normal(size=3)
        theta = float(rng.uniform(-np.pi, np.pi))
        assert_allclose(subproblems.rotation_to(as_tuple(k), as_tuple(p), as_tuple(q)),
                        reference_subproblems.rotation_to(k, p, q), atol=1e-12)
        assert_allclose(subproblems.rotate(as_tuple(k), theta, as_tuple(p)),
                        reference_subproblems.rotate(k, theta, p), atol=1e-12)


def test_rotation_in_plane_matches_subproblems():
    """Subproblem 4: both roots, whether they are real, the margin, a degenerate case."""
    rng = np.random.default_rng(170)
    cases = [(unit(rng), unit(rng), rng.normal(size=3), float(rng.normal())) for _ in range(30)]
    k = unit(rng)
    cases.append((k, k, k, 1.0))  # every θ: p along k
    degenerate = 0
    for h, k, p, d in cases:
        found = subproblems.rotation_in_plane(as_tuple(h), as_tuple(k), as_tuple(p), d)
        expected = reference_subproblems.rotation_in_plane(h, k, p, d)
        assert found[2] == bool(expected.valid[0])
        assert found[3] == bool(expected.degenerate)
        if found[3]:  # every θ is a root; φ is the atan2 of rounding
            degenerate += 1
        else:
            assert_allclose(found[:2], expected.theta, atol=1e-12)
        assert_allclose(found[4], expected.high, atol=1e-12)
        assert_allclose(found[5], expected.margin, atol=1e-12)
    assert degenerate == 1


def test_rotation_at_distance_matches_subproblems():
    """Subproblem 3: both roots, whether they are real and the margin (inside and out of reach)."""
    rng = np.random.default_rng(171)
    for _ in range(30):
        k, p, q = unit(rng), rng.normal(size=3), rng.normal(size=3)
        d = float(np.linalg.norm(p - q) * rng.uniform(0.2, 2.0))
        found = subproblems.rotation_at_distance(as_tuple(k), as_tuple(p), as_tuple(q), d)
        expected = reference_subproblems.rotation_at_distance(k, p, q, d)
        assert_allclose(found[:2], expected.theta, atol=1e-12)
        assert found[2] == bool(expected.valid[0])
        assert_allclose(found[3], expected.margin, atol=1e-12)


def test_two_rotations_matches_subproblems():
    """Subproblem 2: both (θ1, θ2) pairs, whether they are real, the margin, q on k1."""
    rng = np.random.default_rng(172)
    for trial in range(30):
        k1, k2 = unit(rng), unit(rng)
        p = rng.normal(size=3)
        q = transforms.unit_axis_rotation(k1, rng.uniform(-3, 3)) @ (
            transforms.unit_axis_rotation(k2, rng.uniform(-3, 3)) @ p)
        if trial % 5 == 4:
            q = rng.normal(size=3)  # usually no real root
            q *= np.linalg.norm(p) / np.linalg.norm(q)
        t1p, t2p, t1m, t2m, ok, rest, on_axis = subproblems.two_rotations(
            as_tuple(k1), as_tuple(k2), as_tuple(p), as_tuple(q))
        theta1, theta2, valid, margin, degenerate = reference_subproblems.two_rotations(
            k1, k2, p, q)
        assert_allclose([t1p, t1m], theta1, atol=1e-12)
        assert_allclose([t2p, t2m], theta2, atol=1e-12)
        assert ok == bool(valid[0])
        assert_allclose(rest, margin, atol=1e-12)
        assert on_axis == bool(degenerate)
    k1, k2 = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    assert subproblems.two_rotations(as_tuple(k1), as_tuple(k2), (0.0, 0.0, 1.0),
                                     (0.0, 0.0, 1.0))[6]


def test_snap_double_matches_subproblems():
    """Nearly double roots close to 0 or π, as the NumPy _snap_double."""
    for delta, margin in [(1e-9, 1.0), (1e-7, 0.0), (1e-7, 1.0), (np.pi - 1e-9, 1.0), (0.5, 0.0)]:
        expected = reference_subproblems._snap_double(np.array(delta), np.array(margin),
                                                      np.array(1.0))
        assert subproblems.snap_double(delta, margin, 1.0) == float(expected)


def test_into_limits_matches_the_numpy_wrapping():
    """Wrap, a turn into the limits, the turn nearest the reference: nearest_turns after the
    wrapping of assemble.pack, joint by joint."""
    rng = np.random.default_rng(173)
    slack = 1e-12
    for _ in range(40):
        x, reference = rng.uniform(-9.0, 9.0, 2)
        low = float(rng.uniform(-7.0, 0.0))
        high = low + float(rng.uniform(0.5, 12.0))
        wrapped = float(transforms.wrap_angle(x))
        if wrapped < low and wrapped + 2 * np.pi <= high + slack:
            wrapped += 2 * np.pi
        elif wrapped > high and wrapped - 2 * np.pi >= low - slack:
            wrapped -= 2 * np.pi
        expected = nearest_turns(np.array([wrapped]), np.array([reference]), [True], [low],
                                 [high], slack)[0]
        assert_allclose(ordering.into_limits(x, low, high, reference, True, slack), expected,
                        atol=1e-12)
        assert_allclose(ordering.into_limits(x, low, high, reference, False, slack), wrapped,
                        atol=1e-12)


def test_order_solutions_sorts_by_key_and_pads():
    """Rows with a finite key, smallest first, ties in row order, the rest NaN; near
    duplicates (modulo a turn for revolute joints) are found."""
    rng = np.random.default_rng(174)
    M, n = 8, 7
    cand = rng.normal(size=(M, n))
    key = rng.choice([0.5, 1.0, 2.0, np.inf], M)
    codes = np.arange(M, dtype=np.int64)
    error, inside = rng.random(M), rng.random(M) < 0.5
    out_q = np.zeros((1, M, n))
    out_codes = np.zeros((1, M), dtype=np.int64)
    out_error, out_inside = np.zeros((1, M)), np.zeros((1, M), dtype=np.bool_)
    order = [int(s) for s in np.argsort(key, kind="stable") if np.isfinite(key[s])]
    count = ordering.order_solutions(key.copy(), cand, codes, error, inside, 0, out_q,
                                     out_codes, out_error, out_inside)
    ordering.clear_rows(0, count, out_q, out_codes, out_error, out_inside)
    assert count == len(order)
    assert out_codes[0, :count].tolist() == order
    assert_allclose(out_q[0, :count], cand[order], atol=0)
    assert np.isnan(out_q[0, count:]).all()
    assert not out_inside[0, count:].any()
    twin = np.zeros((1, 2, n))
    twin[0, 1, 0] = 2 * np.pi + 1e-9
    revolute = np.ones(n, dtype=np.bool_)
    assert ordering.has_near_duplicate(twin, 0, 2, revolute, 1e-6)
    revolute[0] = False
    assert not ordering.has_near_duplicate(twin, 0, 2, revolute, 1e-6)


def test_compile_functions_links_the_core_and_prange(monkeypatch):
    """A namespace's own functions are compiled once; imported core primitives and
    prange are swapped for their compiled versions; without numba, None."""
    def _twice(x: float) -> float:
        return vectors.dot((x, 0.0, 0.0), (2.0, 0.0, 0.0))

    namespace = {"_twice": _twice, "dot": getattr(vectors.dot, "py_func", vectors.dot),
                 "prange": range}
    monkeypatch.setenv("DHKIN_NUMBA", "0")
    assert _compiled.compile_functions(dict(namespace), ("_twice",)) is None
    monkeypatch.delenv("DHKIN_NUMBA")
    if _compiled.numba_module() is None:
        pytest.skip("numba is not installed")
    (twice,) = _compiled.compile_functions(namespace, ("_twice",))
    assert namespace["_twice"] is twice
    assert twice(1.5) == 3.0
    assert _compiled.compile_functions(namespace, ("_twice",))[0] is twice
    assert namespace["dot"] is vectors.dot
    assert namespace["prange"] is not range
