"""Property tests of the closed forms over random arms and configurations (issue 3, item 8).

Random arms of every family, in standard and modified DH, with random base and
tool frames: every returned solution reproduces the pose to 1e-10, the
configuration that generated the pose is among the solutions, and the solution
count matches EAIK where it is installed.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dhkin import models
from tests.ik.arms import (
    CLOSED_FORM_ARMS,
    as_modified,
    joint_gap,
    random_q,
    unlimited,
)

ATOL = 1e-10
FAMILIES = CLOSED_FORM_ARMS


def _pose_gap(robot, q, T):
    found = robot.fk(q)
    return np.max(np.abs(found - T), axis=(-1, -2))


@given(seed=st.integers(0, 2**32 - 1), family=st.sampled_from(sorted(FAMILIES)),
       modified=st.booleans())
def test_every_solution_reproduces_the_pose_and_generator_is_found(seed, family, modified):
    """For random arms and q: all solutions have fk = T to 1e-10 and q is among them."""
    rng = np.random.default_rng(seed)
    robot = FAMILIES[family](rng)
    if modified:
        robot = as_modified(robot)
    q = random_q(robot, rng, 8)
    T = robot.fk(q)
    result = robot.ik(T)
    assert np.all(result.count >= 1)
    rows = result.valid
    gap = _pose_gap(robot, np.where(rows[..., None], result.q, 0.0), T[:, None])
    assert np.all(gap[rows] <= ATOL)
    assert np.all(result.error[rows] <= ATOL)
    assert np.all(np.nanmin(joint_gap(robot, result.q, q[:, None, :]), axis=1) <= 1e-8)


@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(["puma560", "articulated"]),
       modified=st.booleans())
def test_spherical_wrist_arms_without_shoulder_reach_limit_give_eight(seed, name, modified):
    """PUMA-type arms (a1 = 0) have eight solutions at generic poses (§4.3)."""
    rng = np.random.default_rng(seed)
    robot = models.get(name)
    robot = unlimited(robot)
    if modified:
        robot = as_modified(robot)
    q = random_q(robot, rng, 6)
    q[:, 4] = np.where(np.abs(np.sin(q[:, 4])) < 0.05, 0.5, q[:, 4])  # away from s5 = 0
    result = robot.ik(robot.fk(q))
    generic = ~result.singular
    assert np.all(result.count[generic] == 8)


@given(seed=st.integers(0, 2**32 - 1), family=st.sampled_from(["elbow", "ur"]),
       exponent=st.integers(9, 12))
def test_near_singular_wrist_gives_finite_flagged_answers(seed, family, exponent):
    """q5 = ±10^-k (s5 tiny): solutions finite, exact to 1e-10, the pose flagged singular."""
    rng = np.random.default_rng(seed)
    robot = FAMILIES[family](rng)
    q = random_q(robot, rng, 4)
    # DH θ5 = 0 (q5 = -offset5): the elbow arm's axes 4 and 6 line up, the UR's axis 6
    # joins axes 2-4
    q[:, 4] = rng.choice([-1.0, 1.0], 4) * 10.0**-exponent - robot.joints[4].offset
    T = robot.fk(q)
    result = robot.ik(T)
    rows = result.valid
    assert np.all(result.count >= 1)
    assert np.all(np.isfinite(result.q[rows]))
    assert np.all(result.error[rows] <= ATOL)
    assert np.all(result.singular)


def test_solution_count_matches_eaik():
    """On generic poses the closed form finds as many solutions as EAIK (issue 3 target)."""
    hp = pytest.importorskip("eaik.IK_HP")
    from dhkin.ik.structure import chain_of

    rng = np.random.default_rng(11)
    for name in ["puma560", "ur5", "irb140", "kr5"]:
        robot = models.get(name)
        robot = unlimited(robot)
        chain = chain_of(robot)
        P = np.vstack([chain.points[0], np.diff(chain.points, axis=0),
                       chain.M[:3, 3] - chain.points[-1]])
        eaik = hp.HPRobot(chain.axes.copy(), P)
        q = random_q(robot, rng, 40)
        T = robot.fk(q)
        result = robot.ik(T)
        T_eaik = T.copy()
        T_eaik[:, :3, :3] = T[:, :3, :3] @ chain.M[:3, :3].T
        for k in range(len(T)):
            solution = eaik.IK(T_eaik[k])
            exact = ~np.asarray(solution.is_LS, dtype=bool)
            assert result.count[k] == int(exact.sum()), (name, k)
            for q_eaik in np.asarray(solution.Q)[exact]:
                gaps = joint_gap(robot, result.q[k][result.valid[k]], q_eaik)
                assert gaps.min() <= 1e-8, (name, k)
