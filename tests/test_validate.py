"""Tests of dhkin._validate: one validator per kind of input, with precise messages."""

import numpy as np
import pytest

from dhkin import DHKinError, InvalidPoseError, RobotDefinitionError
from dhkin._validate import (
    as_dh_row,
    as_flag,
    as_joint_values,
    as_length,
    as_limits,
    as_rotation,
    as_transform,
    as_vector3,
)


def test_as_joint_values_returns_float64_of_same_shape():
    """Integers and lists become float64 arrays with the same shape."""
    q = as_joint_values([[1, 2, 3]], 3)
    assert q.dtype == np.float64
    assert q.shape == (1, 3)


def test_as_joint_values_passes_float_arrays_through_unchanged():
    """A valid float64 array is returned as is (no copy)."""
    q = np.zeros((2, 4))
    assert as_joint_values(q, 4) is q


@pytest.mark.parametrize(
    ("q", "message"),
    [
        (np.zeros(2), r"`q` must have shape \(\.\.\., 3\) for a 3-joint robot, got \(2,\)"),
        ([1, None, 2], "joint 2 must be finite"),
        ({"a": 1}, "must be an array of numbers"),
    ],
)
def test_as_joint_values_rejects_bad_values(q, message):
    """Wrong shape, missing values and non-numbers raise DHKinError."""
    with pytest.raises(DHKinError, match=message):
        as_joint_values(q, 3)


def test_as_transform_and_as_rotation_check_rigidity():
    """Poses and rotations must be rigid; the error names the argument."""
    assert as_transform(np.eye(4)).shape == (4, 4)
    assert as_rotation(np.eye(3)).shape == (3, 3)
    with pytest.raises(InvalidPoseError, match="`H`"):
        as_transform(np.ones((4, 4)), name="H")
    with pytest.raises(InvalidPoseError, match=r"`R` must have shape \(\.\.\., 3, 3\)"):
        as_rotation(np.eye(4))


def test_as_vector3():
    """Vectors need a last axis of 3 and finite entries."""
    assert as_vector3([1, 2, 3]).tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(DHKinError, match=r"`o` must have shape \(\.\.\., 3\)"):
        as_vector3([1, 2], name="o")
    with pytest.raises(DHKinError, match="must be finite"):
        as_vector3([1, np.inf, 2])


def test_as_length_rejects_booleans_strings_and_nan():
    """DH fields must be real numbers; the joint and field are named."""
    assert as_length(2, "a") == 2.0
    for bad, message in (
        (True, "must be a number"),
        ("x", "must be a number"),
        (np.nan, "must be finite"),
    ):
        with pytest.raises(RobotDefinitionError, match=f"joint 4: `d` {message}"):
            as_length(bad, "d", joint=4)


def test_as_limits():
    """Limits are a (low, high) pair with low <= high, None for unlimited."""
    assert as_limits(None) is None
    assert as_limits([-1, 2]) == (-1.0, 2.0)
    assert as_limits([-np.inf, np.inf]) == (-np.inf, np.inf)
    with pytest.raises(RobotDefinitionError, match="not be NaN"):
        as_limits([np.nan, 1])


def test_as_dh_row():
    """A DH row has four numbers; errors name the joint."""
    assert as_dh_row((1, 0, 0, 0), 1) == (1.0, 0.0, 0.0, 0.0)
    with pytest.raises(RobotDefinitionError, match="joint 2: a DH row must be"):
        as_dh_row(5, 2)
    with pytest.raises(RobotDefinitionError, match="joint 3: `theta` must be a number"):
        as_dh_row((0, 0, 0, "x"), 3)


@pytest.mark.parametrize("value", [True, False, np.True_, np.False_])
def test_as_flag_accepts_booleans(value):
    """Issue 14: True, False and NumPy's booleans are flags, returned as bool."""
    assert as_flag(value, "limits") is bool(value)


@pytest.mark.parametrize("value", ["no", "False", 0, 1, None, 1.0, [True]])
def test_as_flag_refuses_anything_else_naming_the_keyword(value):
    """Issue 14: 'no' is not True: any non-boolean is an error naming the keyword."""
    with pytest.raises(DHKinError, match=r"`limits` must be True or False, got "):
        as_flag(value, "limits")


def test_public_flags_are_validated():
    """Issue 14: robot.ik(T, limits='no') and the other public functions that take flags
    raise an error naming the keyword instead of reading a string as True."""
    import dhkin

    robot = dhkin.models.puma560()
    T = robot.fk(np.full(6, 0.2))
    calls = {
        "limits": lambda: robot.ik(T, limits="no"),
        "check": lambda: robot.ik(T, check="no"),
        "degrees": lambda: dhkin.Robot.from_table([(1.0, 90, 0, 0)], degrees="no"),
        "rotate": lambda: dhkin.path.arc(T, [0, 0, 0], [0, 0, 1], 1.0, 3, rotate="no"),
    }
    for name, call in calls.items():
        with pytest.raises(DHKinError, match=f"`{name}` must be True or False, got 'no'"):
            call()
    with pytest.raises(DHKinError, match="`limits` must be True or False"):
        robot.ik_path(dhkin.path.line(T, T, 3), limits="no")
    with pytest.raises(DHKinError, match="`limits` must be True or False"):
        robot.reachable(T, limits="no")
    assert len(robot.ik(T, limits=np.False_)) == len(robot.ik(T, limits=False))
