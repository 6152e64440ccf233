"""Packing candidates into results (dhkin.ik.closed_form.assemble): errors, wrapping,
merging, order."""

import numpy as np

from dhkin import Robot
from dhkin.ik.closed_form.assemble import pack
from dhkin.ik.closed_form.candidates import Candidates, Label


def _two_link():
    return Robot.from_table([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], qlim=[(0.0, 2 * np.pi), None])


def test_pack_wraps_merges_and_orders():
    """Candidates are wrapped into the limits, duplicates merged, nearest to q_near first."""
    robot = _two_link()
    q_true = np.array([2 * np.pi - 0.5, 0.6])
    T = robot.fk(q_true)[None]
    candidates = np.array([[[-0.5, 0.6], [-0.5 + 1e-13, 0.6], [0.1, -0.6]]])
    found = Candidates(candidates, np.ones((1, 3), dtype=bool),
                       [Label(np.array([[True, True, False]]), "up", "down")],
                       may_repeat=np.array([True]))
    packed = pack(robot, found, T, None, False, "test")
    assert packed.valid.sum() == 1  # the third candidate misses the pose
    np.testing.assert_allclose(packed.q[0, 0], q_true, atol=1e-12)
    assert packed.codes[0, 0] == 1


def test_pack_drops_outside_limits_and_explains():
    """With limits=True a candidate outside the limits is dropped and the reason names it."""
    robot = Robot.from_table([(1.0, 0, 0, 0)], qlim=[(0.0, 0.5)])
    T = robot.fk([1.0])[None]
    found = Candidates(np.array([[[1.0]]]), np.ones((1, 1), dtype=bool))
    packed = pack(robot, found, T, None, True, "test")
    assert packed.valid.sum() == 0
    assert "q1 = 1" in packed.reason[0]


def test_an_arm_of_fewer_than_six_joints_says_what_it_can_set():
    """Issue 14: a pose a SCARA, a positioning arm or a wrist cannot take says that n joints
    cannot set a 6-D pose and what this arm sets (not a limit, not a bare miss)."""
    from dhkin import models
    from dhkin.transforms import rot_x

    cases = {"scara": "x, y, z and the rotation about its (parallel) joint axes",
             "cylindrical": "the position of the tool (x, y, z) only",
             "spherical_wrist": "the orientation only",
             "planar_elbow": "the position in the plane normal to its joint axes"}
    for name, sets in cases.items():
        robot = models.get(name)
        T = robot.fk(np.full(robot.n, 0.3)) @ rot_x(0.4)
        T[:3, 3] += 0.01 if name == "spherical_wrist" else 0.0
        result = robot.ik(T, limits=False)
        assert len(result) == 0, name
        assert f"{robot.n} joints cannot set a 6-D pose" in result.reason, name
        assert sets in result.reason, (name, result.reason)
        assert "limit" not in result.reason
