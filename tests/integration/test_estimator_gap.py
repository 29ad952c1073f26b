"""Gaps in the estimator node's input.

A stall (a paused process, a realtime run that fell behind) leaves a gap longer than the
filter's largest time step. Integrating over it would be wrong, and rejecting it alone would
reject every later sample too; the node starts again from the sensors, keeping x, y.

A realtime node that skipped ticks (it reads the newest joint sample only) still integrates
the IMU sample of every skipped tick before the newest tick's step.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from solo_estimator.estimator import StateEstimator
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


def test_a_realtime_node_integrates_the_imu_samples_of_the_ticks_it_skipped(
    ros_context, ros_spin_until
):
    spin_until = ros_spin_until
    estimator = EstimatorNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("use_sim_time", value=True),
            Parameter("latest_inputs_only", value=True),
        ],
    )
    driver = Node("fake_driver", context=ros_context)
    pub_joints = driver.create_publisher(convert.JointState, topics.JOINT_STATES.name, CONTROL_QOS)
    pub_imu = driver.create_publisher(convert.Imu, topics.IMU.name, CONTROL_QOS)
    estimates: dict[int, Odometry] = {}
    driver.create_subscription(
        Odometry,
        topics.STATE_ESTIMATE.name,
        lambda msg: estimates.setdefault(convert.stamp_ns_of(msg.header.stamp), msg),
        CONTROL_QOS,
    )
    executor = make_executor(context=ros_context)
    for node in (estimator, driver):
        executor.add_node(node)
    zeros = np.zeros(12)
    period_ns = 2_000_000

    def imu_of(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # a base that rolls and bounces: every sample differs
        gyro = np.array([0.5 * np.sin(0.7 * k), 0.0, 0.2])
        accel = AT_REST_ACCEL + [0.0, 0.0, 3.0 * np.cos(0.9 * k)]
        return LEVEL_XYZW, gyro, accel

    def publish_imu(k: int) -> None:
        pub_imu.publish(convert.imu_to_msg(k * period_ns, *imu_of(k)))

    def publish_joints(k: int) -> None:
        pub_joints.publish(
            convert.joint_state_to_msg(k * period_ns, STANDING_JOINT_POSITIONS, zeros, zeros)
        )

    try:
        assert spin_until(executor, lambda: pub_joints.get_subscription_count() > 0, 10.0)
        for k in range(5):
            publish_imu(k)
            publish_joints(k)
            assert spin_until(executor, lambda s=k * period_ns: s in estimates, 5.0)
        for k in range(5, 15):  # ticks 5-13 reach the node as IMU samples only
            publish_imu(k)
        publish_joints(14)
        assert spin_until(executor, lambda: 14 * period_ns in estimates, 5.0)
        assert estimator.rejected == 0
        assert sorted(estimates) == [k * period_ns for k in (0, 1, 2, 3, 4, 14)]
    finally:
        executor.shutdown()
        for node in (estimator, driver):
            node.destroy_node()

    def offline(propagate: bool):
        core = StateEstimator()
        for k in range(15):
            t = k * period_ns * 1e-9
            if 5 <= k < 14:
                if propagate:
                    core.propagate(t, *imu_of(k))
                continue
            estimate = core.step(t, STANDING_JOINT_POSITIONS, zeros, *imu_of(k), np.ones(4))
        return estimate

    got = estimates[14 * period_ns].twist.twist
    got_velocity = [got.linear.x, got.linear.y, got.linear.z]
    got_rate = [got.angular.x, got.angular.y, got.angular.z]
    expected = offline(propagate=True)
    np.testing.assert_allclose(got_velocity, expected.linear_velocity_body, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got_rate, expected.angular_velocity_body, rtol=0, atol=1e-12)
    dropped = offline(propagate=False)
    assert np.abs(np.subtract(got_velocity, dropped.linear_velocity_body)).max() > 1e-4
