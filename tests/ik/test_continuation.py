"""Paths for arms without every-solution IK: continuation (issue 17.2)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhkin
from dhkin.errors import DHKinError
from dhkin.transforms import trans_x

IIWA = dhkin.models.iiwa14()
QA = np.array([0.1, 0.5, -0.2, -1.2, 0.1, 0.6, 0.2])
QB = QA + np.array([0.3, -0.2, 0.2, 0.3, 0.1, -0.2, 0.3])


def test_a_seven_joint_line_is_followed_continuously() -> None:
    """Each waypoint seeded from the one before: no break, small steps, every waypoint's q
    gives its pose to 1e-10, and the path starts at q_start."""
    poses = dhkin.path.line(IIWA.fk(QA), IIWA.fk(QB), 20)
    path = IIWA.ik_path(poses, q_start=QA)
    assert path.breaks == []
    assert "continuation" in path.method
    assert path.max_step < 0.1
    assert_allclose(IIWA.fk(path.q), poses, atol=1e-10)
    assert_allclose(path.q[0], QA, atol=1e-8)
    assert IIWA.within_limits(path.q).all()


def test_continuation_reports_where_the_path_leaves_the_workspace() -> None:
    """Waypoints 3 m away have no solution: a break saying so, NaN there."""
    poses = dhkin.path.line(IIWA.fk(QA), IIWA.fk(QB), 6)
    poses[4:, 0, 3] += 3.0
    path = IIWA.ik_path(poses, q_start=QA, iterations=20, restarts=2)
    assert [k for k, _ in path.breaks] == [4]
    assert "leaves the workspace" in path.breaks[0][1]
    assert np.isnan(path.q[4:]).all()
    assert not np.isnan(path.q[:4]).any()


def test_the_numeric_method_follows_a_puma_line_as_the_closed_form_does() -> None:
    """method="numeric" on an arm with a closed form: the same path, by continuation."""
    puma = dhkin.models.puma560()
    qa = np.array([0.0, 0.2, -0.3, 0.4, 0.6, 0.1])
    poses = dhkin.path.line(puma.fk(qa), trans_x(0.05) @ puma.fk(qa), 8)
    numeric = puma.ik_path(poses, q_start=qa, method="numeric")
    exact = puma.ik_path(poses, q_start=qa)
    assert numeric.breaks == []
    assert "continuation" in numeric.method
    assert_allclose(numeric.q, exact.q, atol=1e-8)


def test_a_branch_cannot_be_required_of_the_numerical_solver() -> None:
    """The numerical solver gives no branch labels: asking for one is a named error."""
    poses = IIWA.fk(QA)[None]
    with pytest.raises(DHKinError, match="`branch` needs branch labels"):
        IIWA.ik_path(poses, branch="elbow-up")
