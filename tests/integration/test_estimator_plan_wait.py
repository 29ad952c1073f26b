"""The estimator node takes the plan of the tick before, in lockstep whatever the arrival order.

Tick k's estimate needs the gait plan of tick k-1. Under load the sensors of tick k+1 can reach
the estimator before that plan (they come from the sim bridge, the plan from the gait node), and
going on with an older plan made two lockstep runs differ. These tests drive the node's input
handlers directly, in the orders DDS may deliver.
"""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from solo_estimator.node import PLAN_WAIT_TICKS, EstimatorNode
from solo_msgs_py import convert
from solo_msgs_py.gait_plan import GaitPlanData, gait_plan_to_msg
from solo_msgs_py.robot import STANDING_JOINT_POSITIONS

PERIOD_NS = 2_000_000
LEVEL_XYZW = np.array([0.0, 0.0, 0.0, 1.0])
AT_REST = np.array([0.0, 0.0, 9.81])


def plan_msg(tick: int):
    four = np.full(4, 0.5)
    plan = GaitPlanData(
        stamp_ns=tick * PERIOD_NS,
        phase=four,
        in_stance=np.ones(4, dtype=bool),
        stance_progress=four,
        swing_progress=np.zeros(4),
        time_to_switch=four,
        contact_schedule=np.ones((2, 4), dtype=bool),
        horizon_dt=0.02,
        foot_position_ref=np.zeros((4, 3)),
        foot_velocity_ref=np.zeros((4, 3)),
        foot_acceleration_ref=np.zeros((4, 3)),
        foothold=np.zeros((4, 3)),
        command=np.zeros(3),
        body_height=0.24,
        step_period=0.3,
        duty_factor=0.5,
        swing_height=0.05,
    )
    return serialize_message(gait_plan_to_msg(plan))


@pytest.fixture
def node(ros_context):
    estimator = EstimatorNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("use_sim_time", value=True),
            Parameter("gait_plan_expected", value=True),
        ],
    )
    estimator.used_plans = []  # (tick, tick of the plan used or None)
    original = estimator._estimate

    def recording(stamp_ns, inputs, plan):
        estimator.used_plans.append(
            (stamp_ns // PERIOD_NS, None if plan is None else plan.stamp_ns // PERIOD_NS)
        )
        original(stamp_ns, inputs, plan)

    estimator._estimate = recording
    yield estimator
    estimator.destroy_node()


def sensors(node, tick: int) -> None:
    stamp = tick * PERIOD_NS
    zeros = np.zeros(12)
    node._on_imu(serialize_message(convert.imu_to_msg(stamp, LEVEL_XYZW, np.zeros(3), AT_REST)))
    joints = convert.joint_state_to_msg(stamp, STANDING_JOINT_POSITIONS, zeros, zeros)
    node._on_joints(serialize_message(joints))


def test_each_tick_waits_for_the_plan_of_the_tick_before_even_when_overtaken(node):
    sensors(node, 0)  # no plan before tick 0: every foot trusted
    node._on_plan(plan_msg(0))
    sensors(node, 1)
    sensors(node, 2)  # plan 1 is not here yet: tick 2 waits for it
    assert node.used_plans == [(0, None), (1, 0)]
    sensors(node, 3)  # overtakes plan 1: tick 3 waits behind tick 2
    node._on_plan(plan_msg(1))
    assert node.used_plans[-1] == (2, 1)
    node._on_plan(plan_msg(2))
    assert node.used_plans == [(0, None), (1, 0), (2, 1), (3, 2)]


def test_from_the_second_tick_on_the_first_plan_is_waited_for(node):
    sensors(node, 0)
    sensors(node, 1)  # plan 0 not here yet (it overtook nothing: it is late)
    assert node.used_plans == [(0, None)]
    node._on_plan(plan_msg(0))
    assert node.used_plans == [(0, None), (1, 0)]


def test_a_lost_plan_or_a_gait_node_that_is_down_stops_the_wait(node):
    sensors(node, 0)
    node._on_plan(plan_msg(0))
    sensors(node, 1)
    sensors(node, 2)  # waits for plan 1
    node._on_plan(plan_msg(2))  # plan 1 was lost: a newer one came
    assert node.used_plans[-1] == (2, 2)
    sensors(node, 3)  # waits for plan 2... it is here
    assert node.used_plans[-1] == (3, 2)
    for tick in range(4, 5 + PLAN_WAIT_TICKS):  # the gait node is down from here
        sensors(node, tick)
    done = [tick for tick, _ in node.used_plans]
    assert done == list(range(0, 5))  # tick 4 gave up waiting when tick 4 + 3 came
    assert node.used_plans[-1] == (4, 2)  # with the newest plan there is
