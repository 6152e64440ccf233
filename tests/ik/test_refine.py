"""Closed-form solutions of a structure accepted within tolerance, exact on the true arm."""

from __future__ import annotations

import numpy as np
import pytest

from dhkin import Robot, models
from dhkin.ik import general6r, refine
from dhkin.ik.closed_form import plan_of
from dhkin.ik.polish import polish_kernel


@pytest.fixture(scope="module")
def arm():
    """The PUMA 560 with axes 2 and 3 parallel only to 5e-7 rad (α2 = 5e-7)."""
    rows = np.array(models.puma560().table)
    rows[1, 1] = 5e-7
    return Robot.from_table(rows)


def test_every_solution_of_a_tolerated_structure_is_exact_and_none_is_missed(arm):
    """Axes 2 ∥ 3 to 5e-7 rad: the closed form, refined, reproduces each pose to 1e-10 with the
    solutions of the general 6R (none missed, none extra)."""
    rng = np.random.default_rng(1)
    q = rng.uniform(-2.5, 2.5, size=(30, 6))
    T = arm.fk(q)
    result = arm.ik(T, limits=False)
    assert "refined by Newton" in result.method
    rows = np.nonzero(result.valid)
    assert np.max(np.abs(arm.fk(result.q[rows]) - T[rows[0]])) <= 1e-10
    general = general6r.solve(arm, T[:6], limits=False)
    assert np.array_equal(general.count, result.count[:6])
    for k in range(6):
        ours, theirs = result.q[k][result.valid[k]], general.q[k][general.valid[k]]
        gaps = np.abs(np.angle(np.exp(1j * (theirs[:, None] - ours[None]))))
        assert np.all(np.min(np.max(gaps, axis=-1), axis=1) < 1e-7)


def test_unrefined_closed_form_misses_by_the_deviation(arm):
    """Without the refinement the closed form of this arm misses the pose: the step matters.

    The raw candidates of the nominal structure (the reference formulas, before any Newton
    step of either backend) miss by about the deviation."""
    from dhkin.ik.closed_form.reference import candidates

    T = arm.fk(np.full(6, 0.4))
    raw = candidates(plan_of(arm), T[None], np.zeros((1, 6)))
    q = raw.q[0][raw.valid[0]]
    assert len(q) == 8
    assert np.max(np.abs(arm.fk(q) - T)) > 1e-9
    assert np.max(arm.ik(T, limits=False).error) <= 1e-10


def test_a_pose_that_cannot_be_certified_goes_to_the_general_6r(arm, monkeypatch):
    """If a refined solution does not reach SOLUTION_TOL, its pose is solved by the general
    6R, single and in a batch, and the batch's method says how many."""
    T = arm.fk(np.random.default_rng(2).uniform(-2, 2, size=(3, 6)))
    monkeypatch.setattr(refine, "SOLUTION_TOL", 1e-30)
    single = arm.ik(T[0], limits=False)
    assert single.method == general6r.METHOD
    assert len(single) >= 1
    batch = arm.ik(T, limits=False)
    assert batch.method.endswith("3 pose(s) by the general 6R")
    assert np.array_equal(batch.count, general6r.solve(arm, T, limits=False).count)
    assert len(batch.branches[1]) == batch.count[1]


def test_compiled_refinement_agrees_with_the_numpy_one(arm, monkeypatch):
    """The one compiled pass (where numba runs) and the NumPy steps give the same
    solutions to 1e-9, single and batched, each reproducing its pose to 1e-10."""
    pytest.importorskip("numba")
    if polish_kernel() is None:  # DHKIN_NUMBA=0: the reference is tested as itself
        pytest.skip("the compiled kernels are disabled")
    monkeypatch.setenv("DHKIN_NUMBA", "1")  # the compiled kernels whatever the call's size
    T = arm.fk(np.random.default_rng(3).uniform(-2, 2, size=(20, 6)))
    first = arm.ik(T, limits=False)
    one = arm.ik(T[4], limits=False)
    assert refine._kernel(arm) is not None  # the compiled pass ran
    monkeypatch.setitem(refine._state, "kernel", False)  # the NumPy refinement
    second = arm.ik(T, limits=False)
    other = arm.ik(T[4], limits=False)
    assert np.array_equal(first.valid, second.valid)
    assert np.allclose(first.q[first.valid], second.q[second.valid], atol=1e-9)
    assert np.allclose(one.q, other.q, atol=1e-9)
    assert np.max(first.error[first.valid]) <= 1e-10
    assert np.max(one.error) <= 1e-10
    assert "refined by Newton" in second.method
