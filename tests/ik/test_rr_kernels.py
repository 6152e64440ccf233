"""The compiled stages of the Raghavan–Roth solver (dhkin.ik.general6r.compiled) against their
NumPy forms in dhkin.ik.general6r.reference, on random arms and poses of every joint mix."""

from __future__ import annotations

import numpy as np
import pytest

from dhkin import models
from dhkin.ik import general6r
from dhkin.ik.general6r import compiled as _rr_kernels
from dhkin.ik.general6r import pencil
from dhkin.ik.general6r import reference as rr
from dhkin.transforms import inverse

from .test_general6r import random_arm, random_q

pytestmark = pytest.mark.skipif(_rr_kernels.kernel() is None, reason="numba is not installed")


@pytest.fixture
def numpy_only(monkeypatch: pytest.MonkeyPatch):
    """Run the NumPy forms, as where numba is missing."""
    def without() -> None:
        return None

    def run(function, *args, **options):
        with monkeypatch.context() as patch:
            patch.setattr(_rr_kernels, "kernel", without)
            patch.setattr(_rr_kernels, "running", without)  # what the stages take (issue 15)
            return function(*args, **options)

    return run


def loop_and_chain(seed: int, joints: str, poses: int = 20):
    rng = np.random.default_rng(seed)
    robot = random_arm(rng, joints)
    chain = general6r._plan(robot).chain
    T = robot.fk(random_q(rng, robot, poses))
    K = general6r._plan(robot).closing @ inverse(T) @ chain.base
    return robot, chain, T, K


@pytest.mark.parametrize("seed", range(4))
def test_loop_links_match_numpy(seed, numpy_only):
    _, chain, _, K = loop_and_chain(seed, "RRRRRR")
    K[0, :3, :3] = K[1, :3, :3]  # some poses with axes 6 and 1 parallel, or coincident
    K[0, :3, 2] = (0.0, 0.0, 1.0)
    K[1, :3, 2], K[1, :2, 3] = (0.0, 0.0, 1.0), (0.0, 0.0)
    compiled = rr.loop_of_closing(chain, K)
    reference = numpy_only(rr.loop_of_closing, chain, K)
    for got, want in zip(compiled, reference, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


@pytest.mark.parametrize(("seed", "joints"), [(0, "RRRRRR"), (2, "RPRRRR"), (4, "PRRRRR")])
def test_elimination_matches_numpy(seed, joints, numpy_only):
    """The right side of each elimination, from the compiled samples: its constant column
    and the pseudo-inverse of the others (unique, unlike the basis of its null space)."""
    _, chain, _, K = loop_and_chain(seed, joints)
    loop = rr.loop_of_closing(chain, K)
    for shift in range(6):
        got = rr._eliminate(loop, chain.prismatic, shift)
        want = numpy_only(rr._eliminate, loop, chain.prismatic, shift)
        assert got.grid == want.grid
        np.testing.assert_allclose(got.b0, want.b0, rtol=0, atol=1e-12 * np.abs(want.b0).max())
        well_posed = want.right_cond < 1e6
        np.testing.assert_allclose(got.pinv[well_posed], want.pinv[well_posed], rtol=0,
                                   atol=1e-8 * np.abs(want.pinv).max())


@pytest.mark.parametrize(("seed", "joints"), [(0, "RRRRRR"), (1, "RRRRRR"), (2, "RPRRRR"),
                                              (3, "RRRPRR"), (4, "PRRRRR")])
def test_candidates_match_numpy(seed, joints, numpy_only):
    """The candidates of the regular eliminations, compiled and in NumPy, are the same
    near-solutions, pose by pose (their slots may differ: the order of the eigenvalues is
    not stable under rounding; spurious candidates, from roots at infinity, are noise in
    either form and fail the polish)."""
    robot, chain, T, K = loop_and_chain(seed, joints)
    loop = rr.loop_of_closing(chain, K)
    revolute = ~chain.prismatic

    def near_solutions(q, valid, n):
        rows = q[n][valid[n]]
        error = np.max(np.abs(robot.fk(rows) - T[n]), axis=(-2, -1))
        return rows[error < 1e-6]

    def covered(rows, by):
        difference = rows[:, None, :] - by[None, :, :]
        difference = np.where(revolute, np.angle(np.exp(1j * difference)), difference)
        return np.all(np.min(np.max(np.abs(difference), axis=-1), axis=1) < 1e-6)

    checked = 0
    for shift, missing in general6r._plan(robot).order:
        if missing:
            continue
        q, valid, cond = rr.candidates(loop, chain.prismatic, shift)
        q_ref, valid_ref, cond_ref = numpy_only(rr.candidates, loop, chain.prismatic, shift)
        np.testing.assert_allclose(cond, cond_ref, rtol=1e-9)  # rounding × condition
        for n in np.nonzero(cond_ref < general6r.CONDITION_LIMIT)[0]:
            got, want = near_solutions(q, valid, n), near_solutions(q_ref, valid_ref, n)
            assert len(got) > 0
            assert covered(want, got)
            assert covered(got, want)
            checked += 1
    assert checked >= 20  # every pose, by one elimination at least


@pytest.mark.parametrize(("arm", "limits", "near"), [("random", False, False),
                                                     ("random", False, True),
                                                     ("jaco", True, False),
                                                     ("jaco", False, True)])
def test_solve_matches_numpy(arm, limits, near, numpy_only):
    """Whole results, compiled and in NumPy: the same solutions in the same order, the same
    flags, limits and reasons (wrapping, duplicates, ordering included)."""
    rng = np.random.default_rng(8)
    robot = random_arm(rng) if arm == "random" else models.jaco()
    q = random_q(rng, robot, 30)
    T = robot.fk(q)
    q_near = q + 0.1 if near else None
    got = general6r.solve(robot, T, q_near=q_near, limits=limits)
    want = numpy_only(general6r.solve, robot, T, q_near=q_near, limits=limits)
    np.testing.assert_array_equal(got.valid, want.valid)
    np.testing.assert_allclose(got.q[got.valid], want.q[want.valid], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(got.within_limits, want.within_limits)
    np.testing.assert_array_equal(got.singular, want.singular)
    assert tuple(got.reason) == tuple(want.reason)
    assert got.count.sum() >= 60  # the comparison is not of empty results


@pytest.mark.parametrize(("seed", "joints"), [(0, "RRRRRR"), (5, "RRRRRR"), (2, "RRPRRR"),
                                              (4, "PRRRRR")])
def test_pencil_matches_numpy(seed, joints, numpy_only):
    """The compiled elimination and eigenproblem (spurious roots deflated) against
    _eliminate and _hidden_roots in NumPy: the same right side, leading condition and
    real roots of the hidden joint, pose by pose (a prismatic hidden joint included)."""
    _, chain, _, K = loop_and_chain(seed, joints)
    loop = rr.loop_of_closing(chain, K)
    checked = 0
    for shift in range(6):
        compiled = rr._pencil_roots(loop, chain.prismatic, shift)
        order = [(shift + i) % 6 for i in range(6)]
        if chain.prismatic[order[3]] or chain.prismatic[order[4]]:
            assert compiled is None  # a prismatic dialytic joint: the NumPy forms
            continue
        assert compiled is not None
        elimination, hidden, real, cond = compiled
        want = numpy_only(rr._eliminate, loop, chain.prismatic, shift)
        want_hidden, want_real, want_cond = numpy_only(rr._hidden_roots, want,
                                                       bool(chain.prismatic[order[2]]))
        np.testing.assert_allclose(elimination.b0, want.b0, rtol=0,
                                   atol=1e-12 * np.abs(want.b0).max())
        np.testing.assert_allclose(elimination.right_cond, want.right_cond, rtol=1e-6)
        np.testing.assert_allclose(cond, want_cond, rtol=1e-6)
        for n in np.nonzero(want_cond < general6r.CONDITION_LIMIT)[0]:
            got = np.sort(hidden[n][real[n]])
            ref = np.sort(want_hidden[n][want_real[n]])
            if chain.prismatic[order[2]]:  # slides of the arm's size (the rest: at infinity)
                got, ref = got[np.abs(got) < 100], ref[np.abs(ref) < 100]
                assert got.shape == ref.shape
                assert np.all(np.abs(got - ref) <= 1e-6 * (1 + np.abs(ref))), (got, ref)
            else:  # angles: compare on the circle
                assert got.shape == ref.shape
                gap = np.abs(np.angle(np.exp(1j * (got[:, None] - ref[None, :]))))
                assert np.all(gap.min(axis=1, initial=np.inf) < 1e-6)
                assert np.all(gap.min(axis=0, initial=np.inf) < 1e-6)
            checked += 1
    assert checked >= 20


def test_spurious_roots_are_deflated_exactly():
    """At y = ±i the matrix polynomial loses rank 4 (the half-angle's spurious roots); the
    deflated companion keeps every other eigenvalue of the 24×24 one."""
    _, chain, _, K = loop_and_chain(3, "RRRRRR", poses=6)
    loop = rr.loop_of_closing(chain, K)
    elimination = rr._eliminate(loop, chain.prismatic, 0)
    _, psi = rr._leading_condition(elimination)
    constant, middle, lead = rr._mobius(elimination.M, psi)
    for n in range(6):
        companion = np.zeros((24, 24))
        companion[:12, 12:] = np.eye(12)
        companion[12:] = -np.linalg.solve(lead[n], np.concatenate([constant[n], middle[n]], -1))
        full = np.linalg.eigvals(companion)
        null = np.empty((12, 12), complex)
        k = pencil._spurious_null(constant[n], middle[n], lead[n], np.empty((12, 12), complex),
                                       np.empty(12, np.int64), null, 1e-11, 1e-10)
        assert k == 4
        P = constant[n] + 1j * middle[n] - lead[n]
        assert np.linalg.norm(P @ null[:, :k]) < 1e-10 * np.linalg.norm(P)
        turned = companion.copy()
        gone = pencil._deflate(turned, null, k, np.empty((24, 24)), np.empty((24, 24)))
        assert gone == 8
        assert np.abs(turned[gone:, :gone]).max() < 1e-10 * np.abs(companion).max()
        kept = np.linalg.eigvals(turned[gone:, gone:])
        spurious = np.abs(np.abs(full.imag) - 1) + np.abs(full.real) < 1e-8
        assert np.count_nonzero(spurious) == 8
        others = full[~spurious]
        distance = np.abs(others[:, None] - kept[None, :])
        tol = 1e-8 * np.abs(others).max()
        assert distance.min(axis=1).max() < tol
        assert distance.min(axis=0).max() < tol


@pytest.mark.parametrize("n", [1, 2, 3, 7, 16, 24])
def test_compiled_eigenvalues_match_lapack(n):
    """The compiled balancing + Hessenberg + double-shift QR gives numpy's (LAPACK's dgeev)
    eigenvalues, on badly scaled matrices, on deflated companions of real poses, and
    leaves the matrix as it was."""
    rng = np.random.default_rng(n)
    matrices = [rng.normal(size=(n, n)) * np.exp(3 * rng.normal(size=(n, 1)))
                * np.exp(3 * rng.normal(size=(n, 1))).T for _ in range(30)]
    if n == 16:  # the deflated companions of test_spurious_roots_are_deflated_exactly
        _, chain, _, K = loop_and_chain(5, "RRRRRR", poses=6)
        elimination = rr._eliminate(rr.loop_of_closing(chain, K), chain.prismatic, 0)
        constant, middle, lead = rr._mobius(elimination.M, rr._leading_condition(elimination)[1])
        for k in range(6):
            companion = np.zeros((24, 24))
            companion[:12, 12:] = np.eye(12)
            companion[12:] = -np.linalg.solve(lead[k], np.concatenate([constant[k], middle[k]],
                                                                      -1))
            null = np.empty((12, 12), complex)
            nullity = pencil._spurious_null(constant[k], middle[k], lead[k],
                                            np.empty((12, 12), complex), np.empty(12, np.int64),
                                            null, 1e-11, 1e-10)
            assert pencil._deflate(companion, null, nullity, np.empty((24, 24)),
                                   np.empty((24, 24))) == 8
            matrices.append(companion[8:, 8:])
    for matrix in matrices:
        before = matrix.copy()
        wr, wi = np.empty(n), np.empty(n)
        assert pencil._fast_eigenvalues(matrix, np.empty((24, 24)), np.empty(24), wr, wi) == 0
        assert np.array_equal(matrix, before)
        ours, theirs = wr + 1j * wi, np.linalg.eigvals(matrix)
        distance = np.abs(ours[:, None] - theirs[None, :]) / (
            np.abs(theirs[None, :]) + 1e-3 * np.linalg.norm(matrix))
        assert distance.min(axis=1).max() < 1e-10
        assert distance.min(axis=0).max() < 1e-10
        assert np.array_equal(np.sort(wi[wi > 0]), np.sort(-wi[wi < 0]))  # conjugate pairs


def test_compiled_eigenvalues_hand_non_finite_matrices_to_lapack():
    """A matrix with a NaN skips the QR iteration: LAPACK's dgeev answers (its info)."""
    matrix = np.eye(4)
    matrix[1, 2] = np.nan
    wr, wi = np.zeros(4), np.zeros(4)
    info = pencil._fast_eigenvalues(matrix, np.empty((4, 4)), np.empty(4), wr, wi)
    assert info == pencil._eigenvalues(matrix.copy(), np.zeros(4), np.zeros(4))


def test_inverse_iteration_through_an_exactly_zero_pivot():
    """A matrix exactly singular in floating point (a zero pivot) still gives its null
    vector, as LAPACK's inverse iteration does, instead of sending a batch to NumPy."""
    rng = np.random.default_rng(4)
    B = rng.integers(-3, 4, (12, 11)).astype(float)
    matrix = np.column_stack([B, B[:, 0] + B[:, 1]])  # exactly: column 12 = column 1 + 2
    z = np.empty((12, 2))
    assert _rr_kernels._null_vectors(matrix.copy(), rng.normal(size=(12, 2)), z)
    assert np.all(np.isfinite(z))
    assert np.linalg.norm(matrix @ z[:, 0]) < 1e-12 * np.linalg.norm(matrix)


@pytest.mark.parametrize(("seed", "joints"), [(0, "RRRRRR"), (2, "RPRRRR"), (4, "PRRPRR")])
def test_left_tensor_matches_numpy(seed, joints, numpy_only):
    """The left side's tensor from the compiled samples (left_side) against NumPy's, for
    every three consecutive loop joints (those that carry the pose included)."""
    _, chain, _, K = loop_and_chain(seed, joints, poses=5)
    loop = rr.loop_of_closing(chain, K)
    for shift in range(6):
        joints3 = tuple((shift + i) % 6 for i in (2, 3, 4))
        slides = tuple(bool(chain.prismatic[j]) for j in joints3)
        Q_left = rr._basis(slides, (False, False))[0]
        shifts = (0.0 if slides[1] else rr.DIALYTIC_SHIFT, 0.0 if slides[2] else rr.DIALYTIC_SHIFT)
        got = rr._left_tensor(loop, chain.prismatic, joints3, shifts, Q_left)
        want = numpy_only(rr._left_tensor, loop, chain.prismatic, joints3, shifts, Q_left)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("joints", ["RRRRRR", "RRPRRR", "PPPRRR"])
def test_deficiency_from_the_leading_condition(joints, numpy_only):
    """The deficiency of an elimination whose leading condition is known (a regular pencil
    where it is well conditioned) is the one the singular values at two points give."""
    rng = np.random.default_rng(2)
    robot = random_arm(rng, joints)
    chain = general6r._plan(robot).chain
    loop = rr.closed_loop(chain, general6r._chain_pose(chain, random_q(rng, robot, 4)))
    seen = set()
    for shift in range(6):
        elimination = rr.eliminate(loop, chain.prismatic, shift)
        want = numpy_only(rr.deficiency, loop, chain.prismatic, shift)
        assert rr.deficiency(loop, chain.prismatic, shift, elimination) == want
        seen.add(want > 0)
    assert seen == ({True, False} if joints == "PPPRRR" else {False})


def test_handed_back_poses_match_numpy(monkeypatch, numpy_only):
    """Poses the compiled path hands back (here: a condition limit lowered, so that about
    half of them go) take the NumPy forms and join the others in the same results as the
    NumPy path gives for the whole batch."""
    rng = np.random.default_rng(9)
    robot = random_arm(rng)
    T = robot.fk(random_q(rng, robot, 24))
    setup = general6r._plan(robot)
    assert setup.regular is not None
    out = general6r._solve_regular(robot, setup, T, None, True)
    assert out is not None
    assert not out[4].any()
    assert out[5] is not None
    cond = _rr_kernels.solve_regular(
        T, setup.closing, setup.chain, setup.regular.order, setup.regular.samples,
        setup.regular.left, setup.regular.Q_right, setup.regular.weight, rr.MOBIUS_ANGLES,
        setup.regular.tolerances, setup.regular.probe, setup.regular.polish,
        general6r.NEWTON_STEPS, general6r.STALL_STEPS, setup.regular.revolute,
        setup.regular.qlim, general6r.DEDUPLICATE_TOL, None, True, general6r.SINGULAR_TOL)[4]
    tolerances = setup.regular.tolerances.copy()
    tolerances[8] = np.median(cond)  # the condition limit
    lowered = setup._replace(regular=setup.regular._replace(tolerances=tolerances))
    monkeypatch.setattr(general6r, "_plan", lambda robot: lowered)
    back = general6r._solve_regular(robot, lowered, T, None, True)[4]
    assert 0 < back.sum() < len(T)
    for near in (None, random_q(rng, robot, 24)):
        got = general6r.solve(robot, T, q_near=near, limits=False)
        want = numpy_only(general6r.solve, robot, T, q_near=near, limits=False)
        np.testing.assert_array_equal(got.valid, want.valid)
        np.testing.assert_allclose(got.q[got.valid], want.q[want.valid], rtol=0, atol=1e-10)
        np.testing.assert_array_equal(got.singular, want.singular)
        assert tuple(got.reason) == tuple(want.reason)
        assert got.count.sum() >= 48


@pytest.mark.parametrize("threaded", [False, True])
def test_threaded_and_serial_batches_agree(monkeypatch, threaded):
    """A batch over numba's threads (chunks of CHUNK poses) and the same batch on the
    calling thread give the same bits as pose-by-pose calls."""
    rng = np.random.default_rng(12)
    robot = random_arm(rng)
    T = robot.fk(random_q(rng, robot, 2 * _rr_kernels.SERIAL + 3))
    monkeypatch.setattr(_rr_kernels, "SHARED_THREADS", 0 if threaded else 10**6)
    batch = general6r.solve(robot, T, limits=False)
    assert batch.count.sum() >= 2 * len(T)
    for k in range(len(T)):
        one = general6r.solve(robot, T[k], limits=False)  # at most SERIAL: the serial entry
        np.testing.assert_array_equal(one.q, batch[k].q)
        np.testing.assert_array_equal(one.error, batch[k].error)
