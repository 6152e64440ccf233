"""IK at and near singular poses of every closed-form family (issue 19, points 1 and 4).

:func:`dhkin.ik.singular_sets.move_onto` aims random configurations of random arms
(both conventions, random base and tool) and of the built-in arms at the wrist, elbow
and shoulder singular sets, at a distance ε ∈ {1e-7, 1e-10, 1e-13, 0}; the properties:

- a reachable pose (every pose here comes from fk) is never empty;
- every solution reproduces the pose to 1e-9;
- a pose whose Jacobian at its q is rank-deficient is flagged ``singular``, with a reason;
- an unflagged result never holds two equal solutions (to 1e-6);
- one pose per call gives what the batch gives.
"""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from dhkin import DHKinError, models
from dhkin.ik.polish import pose_distance
from dhkin.ik.singular_sets import SETS, move_onto, sets_of
from tests.ik.arms import CLOSED_FORM_ARMS, as_modified, joint_gap, random_q, unlimited

RANDOM_ARMS = CLOSED_FORM_ARMS
BUILT_IN = ("puma560", "irb140", "kr5", "articulated", "stanford", "spherical_arm",
            "cylindrical_wrist", "ur3", "ur5", "ur10", "scara", "cobra600", "planar_elbow")
EPSILONS = (1e-7, 1e-10, 1e-13, 0.0)
POSE_TOL = 1e-9


def check_singular_properties(robot, q):
    """The properties of the module docstring for the configurations q (N, n)."""
    T = robot.fk(q)
    result = robot.ik(T, q_near=q, limits=False)
    assert np.all(result.count >= 1), "a reachable pose came back empty"
    rows = np.nonzero(result.valid)
    assert np.max(pose_distance(robot.fk(result.q[rows]), T[rows[0]])) <= POSE_TOL
    deficient = np.linalg.matrix_rank(robot.jacobian(q)) < min(robot.n, 6)
    assert np.all(result.singular[deficient]), "a rank-deficient pose is not flagged"
    for k in np.flatnonzero(result.singular):
        assert result.reason[k], "a singular pose without a reason"
    for k in np.flatnonzero(~result.singular):
        solutions = result.q[k][result.valid[k]]
        gaps = joint_gap(robot, solutions[:, None], solutions[None]) + np.eye(len(solutions))
        assert gaps.min() >= 1e-6, "an unflagged pose holds two equal solutions"
    k = 0  # one pose per call (the compiled single-pose path) agrees with the batch
    alone = robot.ik(T[k], q_near=q[k], limits=False)
    assert len(alone) == result.count[k]
    assert alone.singular == bool(result.singular[k])
    return result


@given(seed=st.integers(0, 2**32 - 1), family=st.sampled_from(sorted(RANDOM_ARMS)),
       which=st.sampled_from(SETS), epsilon=st.sampled_from(EPSILONS),
       modified=st.booleans())
def test_random_arms_at_their_singular_sets(seed, family, which, epsilon, modified):
    rng = np.random.default_rng(seed)
    robot = RANDOM_ARMS[family](rng)
    if modified:
        robot = as_modified(robot)
    assume(which in sets_of(robot))
    q, joint = move_onto(robot, which, random_q(robot, rng, 6), rng)
    assume(len(q) > 0)
    q[:, joint] += epsilon * rng.choice([-1.0, 1.0], len(q))
    check_singular_properties(robot, q)


@pytest.mark.parametrize("name", BUILT_IN)
def test_built_in_arms_at_every_singular_set(name):
    robot = unlimited(models.get(name))
    rng = np.random.default_rng(19)
    for which in sets_of(robot):
        for epsilon in EPSILONS:
            q, joint = move_onto(robot, which, random_q(robot, rng, 12), rng)
            q[:, joint] += epsilon * rng.choice([-1.0, 1.0], len(q))
            result = check_singular_properties(robot, q)
            if epsilon == 0.0:
                assert np.all(result.singular), (name, which)


def test_move_onto_lands_on_the_set():
    """On the set the Jacobian loses rank; ε = 1e-3 away it does not."""
    rng = np.random.default_rng(3)
    for name in ("puma560", "ur5", "stanford"):
        robot = models.get(name)
        for which in sets_of(robot):
            q, joint = move_onto(robot, which, random_q(robot, rng, 5), rng)
            assert np.all(np.linalg.matrix_rank(robot.jacobian(q), tol=1e-9) < 6), (name, which)
            q[:, joint] += 1e-3
            assert np.all(np.linalg.matrix_rank(robot.jacobian(q), tol=1e-9) == 6), (name, which)


def test_move_onto_names_what_it_cannot_do():
    with pytest.raises(DHKinError, match="`which` must be one of"):
        move_onto(models.puma560(), "knee", np.zeros((1, 6)))
    with pytest.raises(DHKinError, match="no 'wrist' singular set"):
        move_onto(models.scara(), "wrist", np.zeros((1, 4)))
    assert "shoulder" in sets_of(models.ur5())
