"""The swing node: legs in swing follow the planned foot trajectory under the adaptive
computed-torque controller (:class:`solo_swing.controller.SwingController`).

Inputs of tick t: ``joint_states`` of that tick, ``state_estimate`` and ``gait/plan`` of the tick
before (``previous`` inputs of :class:`solo_msgs_py.sync.StampSync`; on the first tick, or after a
skipped one, those of tick t itself), carried forward to t by :mod:`solo_msgs_py.extrapolate`. The
node thus starts on tick t as soon as the joints come, in parallel with the estimator and the gait
node, not after them. With ``latency_s`` > 0 (set by the launcher in realtime) it computes the
torques for the moment they reach the motors (:mod:`solo_swing.preview`).

Output: ``swing/torques`` stamped t, with the torques of the joints of the legs in swing only
(``name`` lists just those joints; an empty message when no leg swings, so the stance node knows
this tick's swing part is done). The stance node merges it into ``joint_commands``.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from solo_msgs_py import convert, topics
from solo_msgs_py.gait_plan import gait_plan_from_cdr, plan_serves_until
from solo_msgs_py.params import declare_config, described
from solo_msgs_py.qos import CONTROL_QOS, declare_input_qos, offered
from solo_msgs_py.robot import JOINTS_PER_LEG
from solo_msgs_py.rotations import quat_xyzw_to_matrix
from solo_msgs_py.spinning import run_node_process
from solo_msgs_py.sync import StampSync, previous_window
from solo_swing.adaptive import AdaptiveConfig
from solo_swing.controller import SwingController, SwingControllerConfig, foot_positions_world
from solo_swing.preview import check_latency, swing_inputs
from solo_swing.touchdown import EarlyTouchdown, SwingReferences, TouchdownConfig

DEFAULT_DT = 0.002  # s, used for the first tick (no previous stamp yet) and after a gap
MAX_ADAPT_DT = 0.01  # s: a longer gap between two ticks counts as one DEFAULT_DT


def adaptation_step(last_t: float | None, t: float) -> tuple[float, bool]:
    """(dt for the controller, whether a gap came before ``t``).

    The adaptation law integrates over the time it ran: after a gap longer than
    ``MAX_ADAPT_DT`` (this node's inputs stopped, e.g. while the estimator restarted) it takes one
    nominal tick, not the gap, which would move the inertia estimates by hundreds of ticks' worth
    at once (measured: swing torques near the 2.7 Nm limit right after an estimator restart).
    """
    if last_t is None or t <= last_t:
        return DEFAULT_DT, False
    gap = t - last_t
    return (gap, False) if gap <= MAX_ADAPT_DT else (DEFAULT_DT, True)


class SwingNode(Node):
    """See the module docstring."""

    def __init__(
        self,
        config: SwingControllerConfig | None = None,
        *,
        control_qos: QoSProfile = CONTROL_QOS,
        **node_kwargs,
    ) -> None:
        super().__init__(topics.SWING_NODE, **node_kwargs)
        input_qos = declare_input_qos(self, control_qos)
        self.declare_parameter("adapt", True)
        base = config or SwingControllerConfig()
        # One parameter per adaptive-law field (``adaptive.kp``, ``adaptive.lambda_``, ...);
        # the projection box stays the config's (30 numbers, rarely set by hand).
        adaptive = declare_config(
            self,
            AdaptiveConfig,
            defaults=base.adaptive,
            prefix="adaptive.",
            skip=("lower_bounds", "upper_bounds"),
        )
        base = replace(base, adaptive=adaptive)
        if not self.get_parameter("adapt").value:
            base = replace(base, adapt_in_swing=False)
        self.controller = SwingController(base)
        # Dead time from a tick's joints to its torque at the motors (solo_swing.preview); 0 in
        # lockstep, the launcher sets it in realtime.
        self.declare_parameter("latency_s", 0.0)
        self.latency_s = check_latency(self.get_parameter("latency_s").value)
        self.declare_parameter(
            "early_touchdown",
            True,
            described("hold a foot that lands early (solo_swing.touchdown)"),
        )
        touchdown = declare_config(self, TouchdownConfig, prefix="touchdown.")
        self.touchdown = (
            EarlyTouchdown(touchdown) if self.get_parameter("early_touchdown").value else None
        )
        self._sync = StampSync(
            ("joints",),
            previous=("estimate", "plan"),
            previous_window_ns=previous_window(input_qos is not control_qos),
            serves_until={"plan": plan_serves_until},
        )
        self._last_t: float | None = None
        self._last_output: bytes | None = None  # serialized, republished for a repeat
        self._pub = self.create_publisher(
            JointState, topics.SWING_TORQUES.name, offered(control_qos)
        )
        # Raw subscriptions, decoded by solo_msgs_py.cdr (see there why).
        for msg_type, topic, key, decoder in (
            (JointState, topics.JOINT_STATES.name, "joints", convert.joint_state_from_cdr),
            (Odometry, topics.STATE_ESTIMATE.name, "estimate", convert.odometry_from_cdr),
            (JointState, topics.GAIT_PLAN.name, "plan", gait_plan_from_cdr),
        ):
            self.create_subscription(
                msg_type, topic, functools.partial(self._decode, key, decoder), input_qos, raw=True
            )

    def _decode(self, key: str, decoder, data: bytes) -> None:
        try:
            value = decoder(data)
        except ValueError as exc:
            self.get_logger().warning(f"{key} rejected: {exc}", throttle_duration_sec=1.0)
            return
        ready = self._sync.add(key, value.stamp_ns, value)
        if ready is not None:  # the tick is the joints' (an estimate or plan may be older)
            self._control(ready["joints"].stamp_ns, ready)
        elif self._sync.is_repeat(key, value.stamp_ns) and self._last_output is not None:
            self._pub.publish(self._last_output)

    def _control(self, stamp_ns: int, inputs: dict) -> None:
        now = swing_inputs(
            inputs["joints"], inputs["estimate"], inputs["plan"], stamp_ns, self.latency_s
        )
        joints, estimate, swing = now.joints, now.estimate, now.in_swing
        t = convert.seconds(stamp_ns)
        dt, after_gap = adaptation_step(self._last_t, t)
        if after_gap:
            self.controller.restart_filters()  # a velocity difference over the gap is no rate
        self._last_t = t
        mask = np.repeat(swing, JOINTS_PER_LEG)
        torques = np.zeros(mask.size)
        if swing.any():
            R = quat_xyzw_to_matrix(estimate.orientation_xyzw)
            references = SwingReferences(
                now.foot_position_ref, now.foot_velocity_ref, now.foot_acceleration_ref
            )
            try:
                if self.touchdown is not None:
                    feet = (
                        foot_positions_world(joints.position, estimate.position, R)
                        if self.touchdown.wants_feet(swing, now.swing_progress)
                        else None
                    )
                    references = self.touchdown.update(
                        swing, now.swing_progress, feet, now.foothold, references
                    )
                command = self.controller.step(
                    dt,
                    joints.position,
                    joints.velocity,
                    estimate.position,
                    R,
                    R @ estimate.linear_velocity_body,
                    R @ estimate.angular_velocity_body,
                    swing,
                    *references,
                )
                torques = command.torques
            except ValueError as exc:
                # No swing torques this tick: the stance node holds those joints (standing PD).
                self.get_logger().warning(f"swing control failed: {exc}", throttle_duration_sec=1.0)
                mask[:] = False
        elif self.touchdown is not None:
            # No leg in swing (a stand, or between the swings of a slow walk): every hold ends
            # here, or a leg held at its last landing would stay held through its next swing.
            self.touchdown.reset()
        self._last_output = convert.partial_torques_to_cdr(stamp_ns, torques, mask)
        self._pub.publish(self._last_output)


def main(args: list[str] | None = None) -> None:
    run_node_process([SwingNode], args)


if __name__ == "__main__":
    main()
