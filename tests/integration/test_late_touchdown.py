"""The stance node's late-touchdown check: a foot the plan calls stance but that is still in
the air (from the estimate and the joints) gets no stance force; the parameter is validated."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.parameter import Parameter

from solo_mpc.node import LATE_TOUCHDOWN_HEIGHT_M, StanceNode
from solo_msgs_py import convert
from solo_msgs_py.robot import N_JOINTS, STANDING_BASE_HEIGHT, STANDING_JOINT_POSITIONS

ALL_STANCE = np.ones(4, dtype=bool)


def _inputs(base_height: float, joints: np.ndarray = STANDING_JOINT_POSITIONS):
    zeros = np.zeros(N_JOINTS)
    joint_arrays = convert.JointArrays(0, np.asarray(joints, dtype=float), zeros, zeros)
    estimate = convert.OdometryArrays(
        0, np.array([0.0, 0.0, base_height]), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3),
        np.zeros(3),
    )  # fmt: skip
    return joint_arrays, estimate


@pytest.fixture
def stance_node(ros_context):
    node = StanceNode(
        context=ros_context, parameter_overrides=[Parameter("controller", value="mpc")]
    )
    yield node
    node.destroy_node()


def test_standing_feet_are_on_the_floor(stance_node):
    joints, estimate = _inputs(STANDING_BASE_HEIGHT)
    assert not stance_node._airborne_stance_feet(joints, estimate, ALL_STANCE).any()


def test_feet_above_the_threshold_are_in_the_air(stance_node):
    lifted = _inputs(STANDING_BASE_HEIGHT + LATE_TOUCHDOWN_HEIGHT_M + 0.005)
    assert stance_node._airborne_stance_feet(*lifted, ALL_STANCE).all()
    just_below = _inputs(STANDING_BASE_HEIGHT + LATE_TOUCHDOWN_HEIGHT_M - 0.005)
    assert not stance_node._airborne_stance_feet(*just_below, ALL_STANCE).any()
    # Only legs the plan calls stance are judged: a swing foot is meant to be in the air.
    pair = np.array([True, False, False, True])
    assert stance_node._airborne_stance_feet(*lifted, pair).tolist() == pair.tolist()


def test_one_leg_still_swinging_in(stance_node):
    q = STANDING_JOINT_POSITIONS.copy()
    q[7:9] = [-1.2, 2.2]  # HL folded up: its foot several cm above the floor
    joints, estimate = _inputs(STANDING_BASE_HEIGHT, q)
    assert stance_node._airborne_stance_feet(joints, estimate, ALL_STANCE).tolist() == [
        False, False, True, False,
    ]  # fmt: skip


@pytest.mark.parametrize(
    "value, error", [(0.0, ValueError), (-0.01, ValueError), (True, InvalidParameterTypeException)]
)
def test_bad_threshold_is_named(ros_context, value, error):
    with pytest.raises(error, match="late_touchdown_height"):
        StanceNode(
            context=ros_context,
            parameter_overrides=[Parameter("late_touchdown_height", value=value)],
        )
