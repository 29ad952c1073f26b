"""The estimator node re-initialises after a gap in its sensor stream instead of going dead.

A stall (a paused process, a realtime run that fell behind) leaves a gap longer than the
filter's largest time step. Integrating over it would be wrong, and rejecting it alone would
reject every later sample too; the node starts again from the sensors, keeping x, y.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from solo_estimator.node import EstimatorNode
from solo_msgs_py import convert, topics
from solo_msgs_py.qos import CONTROL_QOS
from solo_msgs_py.robot import STANDING_JOINT_POSITIONS
from solo_msgs_py.spinning import make_executor

LEVEL_XYZW = np.array([0.0, 0.0, 0.0, 1.0])
AT_REST_ACCEL = np.array([0.0, 0.0, 9.81])  # specific force of a level IMU at rest


def test_a_gap_in_the_sensors_reinitialises_the_estimate(ros_context, ros_spin_until):
    spin_until = ros_spin_until
    estimator = EstimatorNode(
        context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True)]
    )
    driver = Node("fake_driver", context=ros_context)
    pub_joints = driver.create_publisher(convert.JointState, topics.JOINT_STATES.name, CONTROL_QOS)
    pub_imu = driver.create_publisher(convert.Imu, topics.IMU.name, CONTROL_QOS)
    stamps: list[int] = []
    driver.create_subscription(
        Odometry,
        topics.STATE_ESTIMATE.name,
        lambda msg: stamps.append(convert.stamp_ns_of(msg.header.stamp)),
        CONTROL_QOS,
    )
    executor = make_executor(context=ros_context)
    for node in (estimator, driver):
        executor.add_node(node)

    def send(stamp_ns: int) -> None:
        zeros = np.zeros(12)
        pub_imu.publish(convert.imu_to_msg(stamp_ns, LEVEL_XYZW, np.zeros(3), AT_REST_ACCEL))
        pub_joints.publish(
            convert.joint_state_to_msg(stamp_ns, STANDING_JOINT_POSITIONS, zeros, zeros)
        )

    try:
        assert spin_until(executor, lambda: pub_joints.get_subscription_count() > 0, 10.0)
        before_gap = [k * 2_000_000 for k in range(5)]  # 0..8 ms
        after_gap = [1_000_000_000 + k * 2_000_000 for k in range(5)]  # 1 s later
        for stamp in before_gap:
            send(stamp)
            assert spin_until(executor, lambda s=stamp: s in stamps, 5.0)
        for stamp in after_gap:
            send(stamp)
            assert spin_until(executor, lambda s=stamp: s in stamps, 5.0), (
                f"no estimate for {stamp} ns after the gap (estimates: {stamps})"
            )
        assert estimator.rejected == 0
    finally:
        executor.shutdown()
        for node in (estimator, driver):
            node.destroy_node()
