"""The compiled stages of the Raghavan–Roth solver (dhkin.ik.general6r.compiled) against their
NumPy forms in dhkin.ik.general6r.reference, on random arms and poses of every joint mix."""

from __future__ import annotations

import numpy as np
import pytest

from dhkin import models
from dhkin.ik import general6r
from dhkin.ik.general6r import compiled as _rr_kernels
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
