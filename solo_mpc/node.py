"""The stance node: owns ``joint_commands``.

Each control tick it publishes one torque command for all 12 joints, stamped with the tick it was
computed for:

- legs in stance: the stance MPC's ground reaction forces mapped to joint torques;
- legs in swing: the swing node's ``swing/torques`` for that tick;
- any joint without a valid, current input (the ``stand`` controller mode, start-up, a
  missing estimate, plan or swing command): the standing PD controller with gravity
  feed-forward, which is also the safe fallback.

In ``stand`` mode only ``joint_states`` and ``imu`` are needed, so the robot stands with nothing
but the sim bridge and this node running.
"""

from __future__ import annotations

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState

from solo_mpc.standing import StandingConfig, StandingController
from solo_msgs_py import convert, topics
from solo_msgs_py.local_dds import configure_local_dds
from solo_msgs_py.params import declare_config
from solo_msgs_py.qos import CONTROL_QOS
from solo_msgs_py.spinning import make_executor, spin_until
from solo_msgs_py.sync import StampSync


class StanceNode(Node):
    """Stance MPC + command mux. See the module docstring."""

    def __init__(
        self,
        standing: StandingConfig | None = None,
        *,
        control_qos: QoSProfile = CONTROL_QOS,
        **node_kwargs,
    ) -> None:
        super().__init__(topics.STANCE_NODE, **node_kwargs)
        self.declare_parameter("controller", "stand")
        self.standing = StandingController(
            declare_config(self, StandingConfig, defaults=standing, prefix="standing.")
        )
        self._pub_command = self.create_publisher(
            JointState, topics.JOINT_COMMANDS.name, control_qos
        )
        self._sync = StampSync(("joints", "imu"))
        self.create_subscription(JointState, topics.JOINT_STATES.name, self._on_joints, control_qos)
        self.create_subscription(Imu, topics.IMU.name, self._on_imu, control_qos)
        self.ticks = 0

    def _on_joints(self, msg: JointState) -> None:
        try:
            joints = convert.joint_state_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warning(f"joint_states rejected: {exc}")
            return
        self._offer("joints", joints.stamp_ns, joints)

    def _on_imu(self, msg: Imu) -> None:
        try:
            imu = convert.imu_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warning(f"imu rejected: {exc}")
            return
        self._offer("imu", imu.stamp_ns, imu)

    def _offer(self, key: str, stamp_ns: int, value: object) -> None:
        ready = self._sync.add(key, stamp_ns, value)
        if ready is not None:
            self._compute(stamp_ns, ready)

    def _compute(self, stamp_ns: int, inputs: dict) -> None:
        joints: convert.JointArrays = inputs["joints"]
        imu: convert.ImuArrays = inputs["imu"]
        torques = self.standing.torques(joints.position, joints.velocity, imu.orientation_xyzw)
        self._publish(stamp_ns, torques)

    def _publish(self, stamp_ns: int, torques: np.ndarray) -> None:
        self._pub_command.publish(convert.joint_command_to_msg(stamp_ns, torques))
        self.ticks += 1


def main(args: list[str] | None = None) -> None:
    configure_local_dds()
    rclpy.init(args=args)
    node = None
    try:
        node = StanceNode()
        executor = make_executor()
        executor.add_node(node)
        spin_until(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
