"""The state estimator node: ``joint_states`` + ``imu`` (+ the gait plan's contact trust) ->
``state_estimate``.

Tick t's estimate uses the sensors of tick t and the contact trust of the gait plan of tick
t − period (the plan of tick t is computed *from* this estimate); a gait node that plans only
every ``plan_period`` leaves that tick to its newest plan, carried forward
(:func:`solo_msgs_py.extrapolate.plan_at`). In lockstep the node waits for
that plan once it has seen the gait node's first one, or from the second tick on with the
``gait_plan_expected`` parameter (``solo-launch`` sets it in the walking graph), so the
estimate does not depend on message timing (see ``_estimate_waiting_ticks``). Before any plan
arrives (start-up, ``stand``) every foot is trusted.

In realtime (``latest_inputs_only``) the node reads the newest joint sample but every IMU
sample (:data:`~solo_msgs_py.qos.RECENT_IMU_QOS`): when it falls behind and skips ticks, the IMU
samples of the skipped ticks are integrated (``StateEstimator.propagate``) before the newest
tick's full step. In lockstep no tick is skipped, so there is nothing to propagate.

Bad input is rejected with a logged reason and the last estimate stands: NaN or wrong-length data
in the converters, implausible samples (:class:`~solo_estimator.estimator.SensorRejected`) in the
core. A reset re-initialises the filter from the current sensors: the ``reset`` parameter (set
it to true) or the ``~/reset`` service (std_srvs/Trigger).

With the ``ground_truth_passthrough`` parameter (a cheat mode for controller tests only) the
node republishes ``sim/ground_truth`` as ``state_estimate`` instead, with the same stamps, so the
controllers can be tested on perfect state.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from solo_estimator.estimator import (
    SensorRejected,
    StateEstimator,
    StateEstimatorConfig,
    contact_trust_from_schedule,
)
from solo_msgs_py import convert, topics
from solo_msgs_py.extrapolate import plan_at
from solo_msgs_py.gait_plan import GaitPlanData, gait_plan_from_cdr, plan_serves_until
from solo_msgs_py.params import described
from solo_msgs_py.qos import CONTROL_QOS, RECENT_IMU_QOS, declare_input_qos, offered
from solo_msgs_py.spinning import run_node_process
from solo_msgs_py.sync import DEFAULT_KEEP, StampSync, drop_oldest, held_stamp

FULL_TRUST = np.ones(4)
PLAN_MEMORY = 32  # plans kept, keyed by stamp
PLAN_WAIT_TICKS = 3  # newer complete ticks after which a tick stops waiting for its plan


class EstimatorNode(Node):
    """See the module docstring."""

    def __init__(
        self,
        config: StateEstimatorConfig | None = None,
        *,
        control_qos: QoSProfile = CONTROL_QOS,
        **node_kwargs,
    ) -> None:
        super().__init__(topics.ESTIMATOR_NODE, **node_kwargs)
        input_qos = declare_input_qos(self, control_qos)
        self.declare_parameter("control_period", 0.002)
        self.declare_parameter("reset", False, described("true: re-initialise from the sensors"))
        self.declare_parameter(
            "ground_truth_passthrough",
            False,
            described("cheat mode for controller tests: publish the ground truth as the estimate"),
        )
        self.declare_parameter("gait_plan_expected", False)
        self._plan_expected = bool(self.get_parameter("gait_plan_expected").value)
        self.passthrough = bool(self.get_parameter("ground_truth_passthrough").value)
        self._period_ns = convert.seconds_to_ns(self.get_parameter("control_period").value)
        self.estimator = StateEstimator(config)
        self._pub = self.create_publisher(
            Odometry, topics.STATE_ESTIMATE.name, offered(control_qos)
        )
        self._sync = StampSync(("joints", "imu"))
        self._recent_imu: dict[int, convert.ImuArrays] = {}  # stamp -> sample not yet fused
        self._plans: dict[int, GaitPlanData] = {}
        self._seen_plan = False
        # Complete ticks waiting for the plan of the tick before, by stamp (lockstep: see
        # _estimate_waiting_ticks; realtime: at most the newest).
        self._pending: dict[int, dict] = {}
        self._latest_inputs_only = input_qos is not control_qos
        self._reset_requested = False
        self._last_output: bytes | None = None  # serialized, republished for a repeat
        self._last_estimated_ns = -1
        self.rejected = 0
        if self.passthrough:
            self.get_logger().warning(
                "ground_truth_passthrough: publishing the simulator's ground truth as the "
                "state estimate (cheat mode, for controller tests only)"
            )
            self.create_subscription(
                Odometry, topics.GROUND_TRUTH.name, self._on_ground_truth, input_qos
            )
        else:
            # Raw subscriptions, decoded by solo_msgs_py.cdr (see there why).
            self.create_subscription(
                JointState, topics.JOINT_STATES.name, self._on_joints, input_qos, raw=True
            )
            imu_qos = RECENT_IMU_QOS if self._latest_inputs_only else control_qos
            self.create_subscription(Imu, topics.IMU.name, self._on_imu, imu_qos, raw=True)
            self.create_subscription(
                JointState, topics.GAIT_PLAN.name, self._on_plan, input_qos, raw=True
            )
        self.create_service(Trigger, "~/reset", self._on_reset_service)
        self.add_on_set_parameters_callback(self._on_parameters)

    # ------------------------------------------------------------------ inputs
    def _on_ground_truth(self, msg: Odometry) -> None:
        msg.header.frame_id = topics.ODOM_FRAME  # odom starts equal to world
        self._pub.publish(msg)

    def _on_joints(self, data: bytes) -> None:
        try:
            joints = convert.joint_state_from_cdr(data)
        except ValueError as exc:
            return self._warn(f"joint_states rejected: {exc}")
        self._offer("joints", joints.stamp_ns, joints)

    def _on_imu(self, data: bytes) -> None:
        try:
            imu = convert.imu_from_cdr(data)
        except ValueError as exc:
            return self._warn(f"imu rejected: {exc}")
        if imu.stamp_ns > self._last_estimated_ns:
            self._recent_imu[imu.stamp_ns] = imu
            drop_oldest(self._recent_imu, DEFAULT_KEEP)
        self._offer("imu", imu.stamp_ns, imu)

    def _on_plan(self, data: bytes) -> None:
        try:
            plan = gait_plan_from_cdr(data)
        except ValueError as exc:
            return self._warn(f"gait/plan rejected: {exc}")
        self._seen_plan = True
        self._plans[plan.stamp_ns] = plan
        while len(self._plans) > PLAN_MEMORY:
            del self._plans[min(self._plans)]
        self._estimate_waiting_ticks()

    def _offer(self, key: str, stamp_ns: int, value: object) -> None:
        ready = self._sync.add(key, stamp_ns, value)
        if ready is None:
            if self._sync.is_repeat(key, stamp_ns) and self._last_output is not None:
                self._pub.publish(self._last_output)
            return
        if self._latest_inputs_only and self._pending:
            # Realtime: a newer tick came while one waited for its plan; go on from the newest.
            for old_stamp, old_inputs in sorted(self._pending.items()):
                self._estimate(old_stamp, old_inputs, self._latest_plan())
            self._pending.clear()
        self._pending[stamp_ns] = ready
        self._estimate_waiting_ticks()

    def _estimate_waiting_ticks(self) -> None:
        """Estimate the complete ticks, oldest first, each with the plan of the tick before,
        while that plan is here or can no longer come.

        The gait node answers every tick this node answered, so after tick k-1 the plan of
        tick k-1 will come, unless a newer plan came first (it was lost) or the gait node is
        not keeping up: in lockstep the sim waits for the stance node, which needs plan k-1
        for tick k, so by the time tick k + PLAN_WAIT_TICKS is here plan k-1 was sent long ago
        (the gait node is down). Until then a tick waits, even when newer ticks come: the
        sensors of tick k+1 can overtake plan k-1 under load, and going on with an older plan
        then made two lockstep runs differ.
        """
        while self._pending:
            stamp_ns = min(self._pending)
            plan = self._plan_for(stamp_ns - self._period_ns)
            if plan is None:
                newest_plan = max(self._plans, default=-1)
                can_come = (
                    (self._seen_plan or self._plan_expected)
                    and self._last_estimated_ns == stamp_ns - self._period_ns
                    and newest_plan < stamp_ns - self._period_ns
                    and max(self._pending) - stamp_ns < PLAN_WAIT_TICKS * self._period_ns
                )
                if can_come:
                    return
                plan = self._latest_plan()
            self._estimate(stamp_ns, self._pending.pop(stamp_ns), plan)

    def _plan_for(self, tick_ns: int) -> GaitPlanData | None:
        """The plan of tick ``tick_ns``: its own, or the newest older one carried to it when
        the gait node's next plan was not due by then (a gait node with a ``plan_period``)."""
        plan = self._plans.get(tick_ns)
        if plan is not None:
            return plan
        held = held_stamp(self._plans, tick_ns, plan_serves_until)
        return None if held is None else plan_at(self._plans[held], tick_ns)

    def _latest_plan(self) -> GaitPlanData | None:
        return self._plans[max(self._plans)] if self._plans else None

    # ------------------------------------------------------------------ estimate
    def _estimate(self, stamp_ns: int, inputs: dict, plan: GaitPlanData | None) -> None:
        joints: convert.JointArrays = inputs["joints"]
        imu: convert.ImuArrays = inputs["imu"]
        self._last_estimated_ns = stamp_ns
        trust = (
            FULL_TRUST
            if plan is None
            else contact_trust_from_schedule(
                plan.in_stance, plan.stance_progress, plan.swing_progress
            )
        )
        t = convert.seconds(stamp_ns)
        args = (joints.position, joints.velocity, imu.orientation_xyzw, imu.angular_velocity)
        self._propagate_skipped_ticks(stamp_ns)
        try:
            if self._reset_requested:
                self._reset_requested = False
                estimate = self.estimator.reset(t, *args)
                self.get_logger().info(f"estimator reset at t = {t:.3f} s")
            else:
                estimate = self.estimator.step(t, *args, imu.linear_acceleration, trust)
        except SensorRejected as exc:
            last = self.estimator.last_estimate
            if exc.field == "t" and last is not None and t > last.t:
                # A gap (this node or its inputs stalled): integrating over it would be wrong
                # and every later sample would be rejected too, so start again from the
                # sensors, keeping the last known position in odom.
                try:
                    estimate = self.estimator.reset(t, *args, base_xy=last.position[:2])
                except ValueError as reset_exc:
                    self.rejected += 1
                    return self._warn(f"re-initialisation at t = {t:.3f} s failed: {reset_exc}")
                self.get_logger().warning(
                    f"no sensor sample for {t - last.t:.3f} s: estimator re-initialised at "
                    f"t = {t:.3f} s"
                )
            else:
                self.rejected += 1
                return self._warn(f"sensor sample at t = {t:.3f} s rejected: {exc}")
        except ValueError as exc:
            self.rejected += 1
            return self._warn(f"sensor sample at t = {t:.3f} s rejected: {exc}")
        self._last_output = convert.odometry_to_cdr(
            stamp_ns,
            topics.ODOM_FRAME,
            estimate.position,
            estimate.quaternion_xyzw,
            estimate.linear_velocity_body,
            estimate.angular_velocity_body,
            pose_covariance_diag=np.concatenate([estimate.covariance_diag[:3], [1e-4] * 3]),
            twist_covariance_diag=np.concatenate([estimate.covariance_diag[3:6], [1e-4] * 3]),
        )
        self._pub.publish(self._last_output)

    def _propagate_skipped_ticks(self, stamp_ns: int) -> None:
        """Integrate the IMU samples older than ``stamp_ns`` that no estimate used (ticks this
        node skipped), oldest first, and forget every sample up to ``stamp_ns``."""
        skipped = sorted(s for s in self._recent_imu if s < stamp_ns)
        for stamp in skipped:
            imu = self._recent_imu.pop(stamp)
            if self._reset_requested or self.estimator.last_estimate is None:
                continue  # the next estimate starts from the sensors anyway
            try:
                self.estimator.propagate(
                    convert.seconds(stamp),
                    imu.orientation_xyzw,
                    imu.angular_velocity,
                    imu.linear_acceleration,
                )
            except ValueError as exc:  # SensorRejected included; a gap is handled by the step
                self._warn(f"imu sample at t = {convert.seconds(stamp):.3f} s not fused: {exc}")
        self._recent_imu.pop(stamp_ns, None)

    # ------------------------------------------------------------------ reset
    def _on_reset_service(self, request: Trigger.Request, response: Trigger.Response):
        self._reset_requested = True
        response.success = True
        response.message = "the estimator re-initialises from the next sensor sample"
        return response

    def _on_parameters(self, params: list) -> SetParametersResult:
        for p in params:
            if p.name == "reset" and p.value:
                self._reset_requested = True
            if p.name == "control_period":
                return SetParametersResult(
                    successful=False, reason="control_period is fixed at start-up"
                )
        return SetParametersResult(successful=True)

    def _warn(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=1.0)


def main(args: list[str] | None = None) -> None:
    run_node_process([EstimatorNode], args)


if __name__ == "__main__":
    main()
