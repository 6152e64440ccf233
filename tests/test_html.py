"""Tests of dhkin._html: the Jupyter tables of robots and IK results."""

import numpy as np

from dhkin import Robot
from dhkin._html import ik_plan, ik_table, robot_table
from dhkin.ik.result import IKResult


def test_robot_table_shows_the_link_table_in_degrees_with_variables_marked():
    """One row per link; α and θ in degrees; the variable (θ or d) carries a star."""
    robot = Robot.from_table(
        [(0.5, 90, 0.1, 0), (0.0, -90, 0.2, 30)], joints="RP", degrees=True,
        qlim=[(-170, 170), (0.0, 0.5)], name="arm",
    )
    html = robot._repr_html_()
    assert html.startswith(robot_table(robot))  # the IK plan follows the table
    assert html.count("<tr>") == 3  # header and two links
    assert "<td style='padding:2px 8px'>90°</td>" in html
    assert "<td style='padding:2px 8px'>0° *</td>" in html  # θ1 is variable
    assert "<td style='padding:2px 8px'>0.2 *</td>" in html  # d2 is variable
    assert "[-170, 170]°" in html
    assert "[0, 0.5] m" in html
    assert "<b>arm</b>: 2 joints RP, standard DH" in html


def test_ik_table_lists_every_solution():
    """Each solution is a row with its branch, error and limits flag."""
    result = IKResult(
        q=np.array([[0.1, 0.2], [0.3, -0.4]]), branches=(("elbow-up",), ("elbow-down",)),
        method="closed-form: planar 2R", error=np.array([1e-16, 2e-16]),
        within_limits=np.array([True, False]),
    )
    html = ik_table(result)
    assert result._repr_html_() == html
    assert html.count("<tr>") == 3
    assert "elbow-down" in html
    assert "-0.400000" in html
    assert "2 solution(s), closed-form: planar 2R" in html


def test_robot_repr_shows_the_ik_plan_under_the_table():
    """Jupyter shows which solver robot.ik uses and why, escaped, after the DH table."""
    from dhkin import models

    robot = models.puma560()
    html = robot._repr_html_()
    assert html == robot_table(robot) + ik_plan(robot)
    assert "<pre" in html
    assert "closed form, articulated arm (axes 2 ∥ 3)" in html
    assert "&#x27;puma560&#x27;" in html  # the name's quotes are escaped
