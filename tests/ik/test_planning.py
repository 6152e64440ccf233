"""dhkin.ik.plan: which solver robot.ik uses and why, in words and as data."""

from __future__ import annotations

import json

import numpy as np
import pytest

import dhkin
from dhkin import Robot, models
from dhkin.ik.closed_form import plan_of

WRIST_OFFSET = [(0, np.pi / 2, 0.5, 0), (0.4, 0, 0, 0), (0, np.pi / 2, 0, 0),
                (0, -np.pi / 2, 0.4, 0), (0.01, np.pi / 2, 0, 0), (0, 0, 0.1, 0)]


def puma_with_twist_error(error: float) -> Robot:
    """The PUMA 560 with |α| of joints 3–5 short of π/2 by ``error`` (as rtb-data's file,
    which prints π/2 as 1.570796325)."""
    rows = np.array(models.puma560().table)
    rows[2:5, 1] -= error * np.sign(rows[2:5, 1])
    return Robot.from_table(rows)


def test_plan_of_a_structured_arm_names_the_family_and_its_method():
    """The built-in PUMA: closed form, exact, the method string robot.ik reports."""
    robot = models.puma560()
    found = dhkin.ik.plan(robot)
    assert (found.solver, found.family, found.refined) == (
        "closed-form", "spherical-wrist/elbow", False)
    assert found.method == robot.ik(robot.fk(np.full(6, 0.3))).method
    assert found.findings[0].applies
    assert "axes 2 and 3 are parallel" in str(found)


def test_plan_without_closed_form_gives_each_missing_property_in_numbers():
    """A 1 cm wrist offset: every family's reason, the distance, and what runs instead
    (the nominal arm's closed form, within the calibrated bound; the general 6R behind it)."""
    found = dhkin.ik.plan(Robot.from_table(WRIST_OFFSET))
    assert found.solver == "calibrated"
    assert not any(finding.applies for finding in found.findings)
    wrist = found.findings[0].failed[0]
    assert wrist.unit == "m"
    assert 0.001 < wrist.value < 0.01
    text = str(found)
    assert "meet in a point only to" in text
    assert "runs instead: closed-form on the nominal arm" in text
    assert "poses it cannot certify go to the general 6R" in text


def test_plan_of_a_redundant_arm_is_the_numerical_solver():
    found = dhkin.ik.plan(models.panda())
    assert found.solver == "numeric"
    assert found.family is None
    assert "a spherical wrist needs 6 joints, this robot has 7" in str(found)


def test_tolerated_deviation_is_reported_and_the_tight_tolerance_says_why_not():
    """α off by 2e-9: closed form within the default tolerance (deviation 2e-9, at the wrist,
    which the closed form solves as it is: not refined, issue 14); at tol=1e-9 the plan names
    the property and both numbers."""
    robot = puma_with_twist_error(2e-9)
    loose = dhkin.ik.plan(robot)
    assert not loose.refined
    assert loose.exact_deviation == pytest.approx(2e-9, rel=1e-3)
    assert loose.deviation <= 1e-12
    assert "structure within 2e-09 of exact, solved as it is" in str(loose)
    tight = dhkin.ik.plan(robot, tol=1e-9)
    assert tight.solver == "general-6r"
    assert "axes 4 and 5 are perpendicular only to 2e-09 rad; the structure tolerance is 1e-09" \
        in str(tight)


def test_plan_as_dict_is_json_and_carries_every_finding():
    found = dhkin.ik.plan(Robot.from_table(WRIST_OFFSET))
    data = json.loads(json.dumps(found.as_dict(), allow_nan=True))
    assert data["solver"] == "calibrated"  # the 1 cm wrist offset is within the snap bound
    assert len(data["findings"]) == len(found.findings)
    assert data["calibrated"] == found.calibrated.description
    assert "snapped: a5 by 1.0e-02 m" in data["calibrated"]
    far = [*WRIST_OFFSET[:4], (0.05, np.pi / 2, 0, 0), WRIST_OFFSET[5]]
    data = dhkin.ik.plan(Robot.from_table(far)).as_dict()
    assert data["solver"] == "general-6r"
    assert data["calibrated"] is None


def test_structure_is_cached_per_robot_and_per_tolerance():
    robot = puma_with_twist_error(2e-9)
    assert plan_of(robot) is plan_of(robot)
    with pytest.raises(dhkin.NoClosedFormError, match="perpendicular"):
        plan_of(robot, 1e-9)
    assert plan_of(robot, 1e-8) is plan_of(robot, 1e-8)
    assert plan_of(robot, 1e-8) is not plan_of(robot)


@pytest.mark.parametrize("bad", [0.0, -1e-6, float("nan"), "1e-6", True])
def test_bad_structure_tolerance_is_refused_by_name(bad):
    robot = models.puma560()
    with pytest.raises(dhkin.DHKinError, match="structure_tol"):
        robot.ik(robot.fk(np.zeros(6)), structure_tol=bad)


def test_the_near_structured_line_is_filled_by_calibrated_nominal(monkeypatch):
    """Where the arm has no closed form and dhkin.ik.calibrated.nominal answers, the plan
    carries its answer (and an arm with a closed form is not asked)."""
    import sys
    import types

    asked = []
    module = types.ModuleType("dhkin.ik.calibrated")
    answer = types.SimpleNamespace(description="nominal arm within 0.5 mm")
    module.nominal = lambda robot: asked.append(robot) or answer  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "dhkin.ik.calibrated", module)
    far = [*WRIST_OFFSET[:4], (0.05, np.pi / 2, 0, 0), WRIST_OFFSET[5]]
    found = dhkin.ik.plan(Robot.from_table(far))
    assert found.calibrated is answer
    assert found.solver == "calibrated"
    assert "near-structured: nominal arm within 0.5 mm" in str(found)
    assert dhkin.ik.plan(models.ur10()).calibrated is None
    assert len(asked) == 1


@pytest.mark.parametrize("name", ["iiwa14", "panda", "gen3"])
def test_plan_of_a_seven_joint_arm_lists_the_closed_forms_on_request(name):
    """Issue 18: the plan of a 7-joint arm shows the arm-angle closed form (or why there is
    none) and, for each joint k, the method robot.ik(T, fixed={k: v}) uses for the chain
    left; dhkin show prints them with the CLI's options."""
    robot = models.get(name)
    found = dhkin.ik.plan(robot)
    text = str(found)
    assert "arm_angle=psi; CLI --arm-angle PSI" in text
    assert "fixed={k: value}; CLI --fixed K=V" in text
    q = np.array([0.1, 0.5, 0.3, -1.2, 0.5, 1.0, 0.5])
    T = robot.fk(q)
    for k in range(1, 8):
        method = robot.ik(T, fixed={k: q[k - 1]}).method
        assert method.endswith(found.redundant[f"fixed {k}"]), (k, method)
        assert f"joint {k} locked: {found.redundant[f'fixed {k}']}" in text
    srs = dhkin.ik.srs.applies(robot)
    assert found.redundant["arm_angle"].startswith("S-R-S arm" if srs else "none: ")
    if srs:
        assert len(robot.ik(T, arm_angle=0.3)) > 0
    assert json.loads(json.dumps(found.as_dict()))["redundant"] == found.redundant


def test_plan_of_a_six_joint_arm_has_nothing_on_request():
    """Issue 18: six joints or fewer have no redundancy: no such section."""
    found = dhkin.ik.plan(models.puma560())
    assert found.redundant == {}
    assert "on request" not in str(found)


def test_plan_reports_angles_between_axes_not_their_sines():
    """Issue 14: axes at right angles are "parallel only to 1.6 rad" (π/2), not "to 1 rad"
    (the sine); the JSON's measure is the angle, in rad, beside the value the tolerance is
    applied to."""
    found = dhkin.ik.plan(models.iiwa14())
    planar = next(finding for finding in found.findings if finding.family == "planar / SCARA")
    check = planar.failed[0]
    assert check.name == "axes 1 and 2 are parallel"
    assert check.measure == pytest.approx(np.pi / 2)
    assert check.value == pytest.approx(1.0)
    assert "parallel only to 1.6 rad" in str(found)
    assert "only to 1 rad" not in str(found)
    assert check.as_dict()["measure"] == pytest.approx(np.pi / 2)
    tilted = Robot.from_table([(0.3, 0.0, 0, 0), (0.3, 2.5, 0, 0), (0.2, 0.0, 0, 0)])
    far = next(c for f in dhkin.ik.plan(tilted).findings for c in f.failed
               if c.name == "axes 1 and 3 are parallel")
    assert far.measure == pytest.approx(np.pi - 2.5)  # the angle between the lines
