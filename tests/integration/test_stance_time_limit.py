"""The stance node's OSQP time limit: off in lockstep (results independent of the machine's
load), MpcConfig's 5 ms in realtime, and a user's parameter wins; the late-touchdown
height's, the knee guard's and the speed governor's parameters."""

from __future__ import annotations

import pytest
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.parameter import Parameter

from solo_mpc.convex_mpc import MpcConfig
from solo_mpc.knee_guard import KneeGuardConfig
from solo_mpc.node import LOCKSTEP_TIME_LIMIT_S, StanceNode
from solo_mpc.speed_governor import SpeedGovernorConfig
from solo_msgs_py.qos import LATEST_INPUTS_PARAMETER


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ((), LOCKSTEP_TIME_LIMIT_S),
        ((Parameter(LATEST_INPUTS_PARAMETER, value=True),), MpcConfig().time_limit_s),
        ((Parameter("mpc.time_limit_s", value=0.004),), 0.004),
    ],
)
def test_time_limit_by_mode(ros_context, overrides, expected):
    node = StanceNode(
        context=ros_context,
        parameter_overrides=[Parameter("controller", value="mpc"), *overrides],
    )
    try:
        assert node.stance.mpc_config.time_limit_s == expected
        user_set = any(p.name == "mpc.time_limit_s" for p in overrides)
        if not user_set:  # the standing MPC follows the same mode default
            assert node.stance.stand_mpc.config.time_limit_s == expected
    finally:
        node.destroy_node()


def test_mux_guard_parameters(ros_context):
    """The guards' defaults, a user's override (``.inf``: governor off), bad values named."""
    node = StanceNode(context=ros_context, parameter_overrides=[])
    try:
        assert node.governor == SpeedGovernorConfig()
        assert node.knee_guard == KneeGuardConfig()
    finally:
        node.destroy_node()
    node = StanceNode(
        context=ros_context,
        parameter_overrides=[Parameter("speed_governor.speed_limit", value=float("inf"))],
    )
    try:
        assert node.governor.speed_limit == float("inf")
    finally:
        node.destroy_node()
    with pytest.raises(ValueError, match="late_touchdown_height"):
        StanceNode(
            context=ros_context,
            parameter_overrides=[Parameter("stance.late_touchdown_height", value=-0.01)],
        )
    with pytest.raises(ValueError, match="min_bend"):
        StanceNode(
            context=ros_context,
            parameter_overrides=[Parameter("knee_guard.min_bend", value=-0.5)],
        )
    with pytest.raises(ValueError, match="damping"):
        StanceNode(
            context=ros_context,
            parameter_overrides=[Parameter("speed_governor.damping", value=-1.0)],
        )


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ((), False),  # lockstep: nothing wall-clock in the recording
        ((Parameter(LATEST_INPUTS_PARAMETER, value=True),), True),  # realtime
        ((Parameter("solve_time_in_forces", value=True),), True),  # the user's choice wins
        (
            (
                Parameter(LATEST_INPUTS_PARAMETER, value=True),
                Parameter("solve_time_in_forces", value=False),
            ),
            False,
        ),
    ],
)
def test_solve_time_in_forces_by_mode(ros_context, overrides, expected):
    node = StanceNode(
        context=ros_context,
        parameter_overrides=[Parameter("controller", value="mpc"), *overrides],
    )
    try:
        assert node._solve_time_in_forces is expected
    finally:
        node.destroy_node()
    with pytest.raises(InvalidParameterTypeException, match="solve_time_in_forces"):
        StanceNode(
            context=ros_context,
            parameter_overrides=[Parameter("solve_time_in_forces", value="yes")],
        )
