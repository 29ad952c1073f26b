"""The stance node: owns ``joint_commands``.

Each control tick it publishes one torque command for all 12 joints, stamped with the tick it was
computed for:

- legs in stance: the stance MPC's ground reaction forces mapped to joint torques, unless the
  foot is still more than ``stance.late_touchdown_height`` (15 mm) above the floor by the
  estimate and the joints (a late touchdown, :meth:`StanceController.airborne_feet`): then it
  gets no force this tick (the MPC's later steps still count on it) and its leg the standing
  PD, which reaches the foot down;
- legs in swing: the swing node's ``swing/torques`` for that tick;
- any joint without a valid, current input (the ``stand`` controller mode, start-up, a
  missing estimate, plan or swing command): the standing PD controller with gravity
  feed-forward, which is also the safe fallback;
- then the knee branch guard (:mod:`solo_mpc.knee_guard`, ``knee_guard.*``): a knee bent less
  than 0.5 rad on its standing side is pushed back; and the joint speed governor
  (:mod:`solo_mpc.speed_governor`, ``speed_governor.*``): a joint faster than 40 rad/s gets
  only braking torque.

The joints and swing torques are those of the tick; the state estimate and the gait plan are
those of the tick before (``previous`` inputs of :class:`solo_msgs_py.sync.StampSync`, carried
forward to the tick by :mod:`solo_msgs_py.extrapolate`), so this node and the swing node never
wait for the estimator or the gait node, which work on the same tick in parallel. The MPC
solves every 20 ms anyway, so its initial state being one 2 ms tick old changes little.

**Input loss.** When ``joint_states`` keep coming but the estimate, plan or swing torques have
not completed a tick for ``input_timeout`` of sim time (20 ms: ten ticks; the estimator, gait
or swing process died or stalls), every further tick gets the standing controller's command
(all feet in stance, gravity feed-forward at the last estimated orientation) instead of
nothing. The robot then puts its feet down and holds its posture, rather than going limp under
the driver's watchdog damping, until the missing node is back. In a healthy lockstep run the
sim never advances without this node's command, so the fallback never fires and runs stay
deterministic.

In ``stand`` mode only ``joint_states`` and ``imu`` are needed, so the robot stands with nothing
but the sim bridge and this node running.

**Solve times.** ``stance/forces`` carries each tick's wall time of the stance computation
(MPC update and solve, kinematics, torques) in realtime. In lockstep it carries
:data:`solo_msgs_py.gait_plan.SOLVE_TIME_NOT_MEASURED` (-1) instead, by default
(``solve_time_in_forces``): a wall-clock figure is the one thing in a lockstep recording that
would differ between two runs of one scenario. ``python -m solo_mpc.bench`` measures the solve
times; ``solve_time_in_forces: true`` records them in lockstep too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState

from solo_mpc.controller import StanceController, StanceControllerConfig, StanceUpdate
from solo_mpc.convex_mpc import STAND_STATE_WEIGHTS, MpcConfig
from solo_mpc.knee_guard import KneeGuardConfig, guard_knee_branch
from solo_mpc.speed_governor import SpeedGovernorConfig, govern_joint_speeds
from solo_mpc.standing import StandingConfig, StandingController
from solo_msgs_py import convert, topics
from solo_msgs_py.extrapolate import estimate_at, plan_at
from solo_msgs_py.gait_plan import (
    MPC_STATUS_CODES,
    SOLVE_TIME_NOT_MEASURED,
    GaitPlanData,
    StanceForcesData,
    gait_plan_from_cdr,
    plan_serves_until,
    stance_forces_to_cdr,
)
from solo_msgs_py.params import declare_config, described
from solo_msgs_py.qos import CONTROL_QOS, declare_input_qos, offered
from solo_msgs_py.robot import JOINTS_PER_LEG, TORQUE_LIMIT_NM
from solo_msgs_py.rotations import quat_xyzw_to_matrix
from solo_msgs_py.spinning import run_node_process
from solo_msgs_py.sync import StampSync, drop_oldest, previous_window

CONTROLLERS = ("stand", "mpc")
PART_MEMORY = 64  # ticks of computed stance parts / received swing torques kept
MAX_SWING_AGE_NS = 10_000_000  # realtime only: swing torques this much older may be merged
LOCKSTEP_TIME_LIMIT_S = 10.0  # s, OSQP time limit in lockstep: off in practice (max_iter bounds it)


@dataclass(frozen=True)
class _StancePart:
    """The stance MPC's share of one tick, waiting for that tick's swing torques."""

    joints: convert.JointArrays
    estimate: convert.OdometryArrays
    plan: GaitPlanData
    in_stance: np.ndarray  # (4,) bool: the plan's stance legs whose feet are on the floor
    stance_tau: np.ndarray  # (12,) Nm, valid on the stance legs' joints
    update: StanceUpdate  # the held forces and the MPC result
    solve_time_ms: float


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
        input_qos = declare_input_qos(self, control_qos)
        self._latest_inputs_only = input_qos is not control_qos
        self.declare_parameter("controller", "stand")
        self.declare_parameter(
            "input_timeout",
            0.02,
            described("s without a valid input before the standing PD takes over"),
        )
        input_timeout = self.get_parameter("input_timeout").value
        if isinstance(input_timeout, bool) or not (
            isinstance(input_timeout, (int, float)) and 0.0 < input_timeout < 10.0
        ):
            raise ValueError(f"input_timeout must be in (0, 10) s, got {input_timeout!r}")
        self._input_timeout_ns = convert.seconds_to_ns(input_timeout)
        self.mode = self.get_parameter("controller").value
        if self.mode not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {self.mode!r}")
        self.declare_parameter(
            "solve_time_in_forces",
            self._latest_inputs_only,
            described(
                "publish each tick's wall time of the stance computation in stance/forces "
                "(default: in realtime only; in lockstep -1, so that two runs record the same)"
            ),
        )
        # (rclpy refuses a value that is no bool, naming the parameter: the default is one)
        self._solve_time_in_forces = self.get_parameter("solve_time_in_forces").value
        self.standing = StandingController(
            declare_config(self, StandingConfig, defaults=standing, prefix="standing.")
        )
        # OSQP's wall-clock time limit makes a solve's result depend on the machine's load. In
        # lockstep a slow solve only costs wall time, so there the limit is off by default and
        # two runs stay identical (on a VM at a quarter of its speed, 5 ms cut solves short and
        # the determinism test failed); in realtime it keeps MpcConfig's 5 ms.
        time_limit = MpcConfig().time_limit_s if self._latest_inputs_only else LOCKSTEP_TIME_LIMIT_S
        self.stance = StanceController(
            declare_config(self, StanceControllerConfig, prefix="stance."),
            declare_config(
                self, MpcConfig, defaults=MpcConfig(time_limit_s=time_limit), prefix="mpc."
            ),
            declare_config(
                self,
                MpcConfig,
                defaults=MpcConfig(state_weights=STAND_STATE_WEIGHTS, time_limit_s=time_limit),
                prefix="mpc_stand.",
            ),
        )
        self.governor = declare_config(self, SpeedGovernorConfig, prefix="speed_governor.")
        self.knee_guard = declare_config(self, KneeGuardConfig, prefix="knee_guard.")
        self._pub_command = self.create_publisher(
            JointState, topics.JOINT_COMMANDS.name, offered(control_qos)
        )
        # The MPC's forces: only the ``mpc`` mode has any. A publisher that never publishes
        # would make the recorder take the topic for a stalled one and subscribe again.
        self._pub_forces = (
            self.create_publisher(JointState, topics.STANCE_FORCES.name, offered(control_qos))
            if self.mode == "mpc"
            else None
        )
        # In ``mpc`` mode the estimate and the plan are the previous tick's (see the module
        # docstring): the stance part of tick k is computed as soon as its joints come, and
        # merged with the swing node's torques of tick k when those come.
        self._sync = (
            StampSync(("joints", "imu"))
            if self.mode == "stand"
            else StampSync(
                ("joints",),
                previous=("estimate", "plan"),
                previous_window_ns=previous_window(self._latest_inputs_only),
                serves_until={"plan": plan_serves_until},
            )
        )
        self._stance_parts: dict[int, _StancePart] = {}  # stamp -> computed, waiting for swing
        self._swing_parts: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # stamp -> (tau, mask)
        self._last_published_ns = -1  # the newest tick whose command went out
        # Raw subscriptions, decoded by solo_msgs_py.cdr (see there why).
        self.create_subscription(
            JointState, topics.JOINT_STATES.name, self._on_joints, input_qos, raw=True
        )
        if self.mode == "stand":
            self.create_subscription(Imu, topics.IMU.name, self._on_imu, input_qos, raw=True)
        else:
            self.create_subscription(
                Odometry, topics.STATE_ESTIMATE.name, self._on_estimate, input_qos, raw=True
            )
            self.create_subscription(
                JointState, topics.GAIT_PLAN.name, self._on_plan, input_qos, raw=True
            )
            self.create_subscription(
                JointState, topics.SWING_TORQUES.name, self._on_swing, input_qos, raw=True
            )
        self.mpc_failures = 0
        self.input_loss_ticks = 0  # ticks answered by the standing fallback for lost inputs
        self._last_orientation_xyzw: np.ndarray | None = None  # of the last estimate used
        self._last_command: bytes | None = None  # serialized, republished for a repeat

    def _on_joints(self, data: bytes) -> None:
        try:
            joints = convert.joint_state_from_cdr(data)
        except ValueError as exc:
            self.get_logger().warning(f"joint_states rejected: {exc}")
            return
        self._offer("joints", joints.stamp_ns, joints)
        if self.mode == "mpc" and self._inputs_lost(joints.stamp_ns):
            self._hold_posture(joints)

    def _inputs_lost(self, stamp_ns: int) -> bool:
        """No complete tick for ``input_timeout`` of sim time up to ``stamp_ns``."""
        last = self._last_published_ns
        return last >= 0 and stamp_ns - last > self._input_timeout_ns

    def _hold_posture(self, joints: convert.JointArrays) -> None:
        self.input_loss_ticks += 1
        missing = self._sync.missing(joints.stamp_ns)
        if joints.stamp_ns not in self._swing_parts:
            missing.insert(0, "swing")
        missing = ", ".join(missing)
        silent_s = convert.seconds(joints.stamp_ns - self._last_published_ns)
        self.get_logger().warning(
            f"no {missing} for {silent_s:.3f} s at t = {convert.seconds(joints.stamp_ns):.3f} s: "
            "standing controller holds",
            throttle_duration_sec=1.0,
        )
        torques = self.standing.torques(
            joints.position, joints.velocity, self._last_orientation_xyzw
        )
        self._publish(joints.stamp_ns, torques)

    def _on_imu(self, data: bytes) -> None:
        try:
            imu = convert.imu_from_cdr(data)
        except ValueError as exc:
            self.get_logger().warning(f"imu rejected: {exc}")
            return
        self._offer("imu", imu.stamp_ns, imu)

    def _offer(self, key: str, stamp_ns: int, value: object) -> None:
        ready = self._sync.add(key, stamp_ns, value)
        if ready is not None:  # the tick is the joints' (an estimate or plan may be older)
            self._compute(ready["joints"].stamp_ns, ready)
        elif self._sync.is_repeat(key, stamp_ns) and self._last_command is not None:
            self._pub_command.publish(self._last_command)

    def _on_estimate(self, data: bytes) -> None:
        self._decode("estimate", convert.odometry_from_cdr, data)

    def _on_plan(self, data: bytes) -> None:
        self._decode("plan", gait_plan_from_cdr, data)

    def _on_swing(self, data: bytes) -> None:
        try:
            stamp, torques, mask = convert.partial_torques_from_cdr(data)
        except ValueError as exc:
            self.get_logger().warning(f"swing/torques rejected: {exc}", throttle_duration_sec=1.0)
            return
        if stamp <= self._last_published_ns and not self._latest_inputs_only:
            return  # that tick's command went out already (a repeat, or too late)
        self._swing_parts[stamp] = (torques, mask)
        drop_oldest(self._swing_parts, PART_MEMORY)
        self._merge(stamp)

    def _decode(self, key: str, decoder, data: bytes) -> None:
        try:
            value = decoder(data)
        except ValueError as exc:
            self.get_logger().warning(f"{key} rejected: {exc}", throttle_duration_sec=1.0)
            return
        self._offer(key, value.stamp_ns, value)

    def _compute(self, stamp_ns: int, inputs: dict) -> None:
        joints: convert.JointArrays = inputs["joints"]
        if self.mode == "stand":
            imu: convert.ImuArrays = inputs["imu"]
            torques = self.standing.torques(joints.position, joints.velocity, imu.orientation_xyzw)
            self._publish_tick(stamp_ns, torques)
            return
        estimate = estimate_at(inputs["estimate"], stamp_ns)
        plan = plan_at(inputs["plan"], stamp_ns)
        t = convert.seconds(stamp_ns)
        self._last_orientation_xyzw = estimate.orientation_xyzw
        R = quat_xyzw_to_matrix(estimate.orientation_xyzw)
        started = time.perf_counter()
        in_stance = np.asarray(plan.in_stance, dtype=bool)
        schedule = plan.contact_schedule
        try:
            # The joints and the base pose of this tick: the kinematics once, for the touchdown
            # check and the torques (the MPC solve in between uses its own).
            kinematics = self.stance.kinematics(
                joints.position, estimate.position, estimate.orientation_xyzw
            )
            airborne = self.stance.airborne_feet_at(kinematics, in_stance)
            if airborne.any():
                # A late touchdown: the schedule says stance, the foot is still in the air.
                # No force on it now (the MPC's later steps still count on it), and its leg
                # is left to the standing PD, which reaches the foot down toward the floor.
                in_stance = in_stance & ~airborne
                schedule = np.array(schedule, dtype=bool)
                schedule[0] &= ~airborne
            update = self.stance.update(
                t,
                estimate.position,
                estimate.orientation_xyzw,
                R @ estimate.linear_velocity_body,
                R @ estimate.angular_velocity_body,
                joints.position,
                schedule,
                plan.foothold,
                plan.command,
                plan.body_height,
            )
            stance = self.stance.torques_at(kinematics, in_stance)
        except ValueError as exc:
            self.mpc_failures += 1
            self.get_logger().warning(
                f"stance MPC failed at t = {t:.3f} s ({exc}); standing controller holds",
                throttle_duration_sec=1.0,
            )
            self._publish_tick(stamp_ns, self._fallback(joints, estimate, plan))
            return
        self._stance_parts[stamp_ns] = _StancePart(
            joints, estimate, plan, in_stance, stance.tau, update,
            (time.perf_counter() - started) * 1e3,
        )  # fmt: skip
        drop_oldest(self._stance_parts, PART_MEMORY)
        self._merge(stamp_ns)

    def _merge(self, stamp_ns: int) -> None:
        """Tick ``stamp_ns``'s command, once both its stance part and swing torques are in.

        With ``latest_inputs_only`` (realtime) a node that fell behind skips ticks, and the
        swing node and this one skip different ones: waiting for the same tick's swing torques
        would then answer only the few ticks both computed (measured: 5 % of them). There the
        stance part goes out at once with the newest swing torques of at most
        ``MAX_SWING_AGE_NS`` before it.
        """
        part = self._stance_parts.get(stamp_ns)
        if part is None:
            return
        swing_stamp = stamp_ns
        if stamp_ns not in self._swing_parts:
            older = [s for s in self._swing_parts if stamp_ns - MAX_SWING_AGE_NS <= s < stamp_ns]
            # (in lockstep the same tick's swing torques always come: wait for them)
            if not self._latest_inputs_only or not older:
                return
            swing_stamp = max(older)
        swing_torques, swing_mask = self._swing_parts[swing_stamp]
        stance_joints = np.repeat(part.in_stance, JOINTS_PER_LEG)
        swing_joints = swing_mask & ~stance_joints
        covered = stance_joints | swing_joints
        # The standing controller holds any joint that neither the MPC nor the swing node
        # covers this tick (it costs a pinocchio pass, so only when needed).
        torques = (
            np.zeros(covered.size)
            if covered.all()
            else self._fallback(part.joints, part.estimate, part.plan)
        )
        torques[stance_joints] = part.stance_tau[stance_joints]
        torques[swing_joints] = swing_torques[swing_joints]
        if self.knee_guard.min_bend > 0.0:
            torques = guard_knee_branch(torques, part.joints.position, self.knee_guard)
        if self.governor.speed_limit < np.inf:
            torques = govern_joint_speeds(torques, part.joints.velocity, self.governor)
        # Same values as np.clip, without its Python wrapper (a few us per call).
        self._publish_tick(
            stamp_ns,
            np.minimum(np.maximum(torques, -TORQUE_LIMIT_NM), TORQUE_LIMIT_NM),
            swing_stamp,
        )
        mpc = part.update.mpc
        self._pub_forces.publish(
            stance_forces_to_cdr(
                StanceForcesData(
                    stamp_ns=stamp_ns,
                    forces=part.update.forces,
                    status=MPC_STATUS_CODES["fallback" if mpc.used_fallback else "solved"],
                    solve_time_ms=(
                        part.solve_time_ms
                        if self._solve_time_in_forces
                        else SOLVE_TIME_NOT_MEASURED
                    ),
                    used_fallback=bool(mpc.used_fallback),
                )
            )
        )

    def _publish_tick(
        self, stamp_ns: int, torques: np.ndarray, swing_stamp_ns: int | None = None
    ) -> None:
        """The command of tick ``stamp_ns``. Stance parts up to it are dropped, and swing parts
        older than the one used (``swing_stamp_ns``), which may serve a later tick in realtime."""
        self._publish(stamp_ns, torques)
        self._last_published_ns = max(self._last_published_ns, stamp_ns)
        for old in [s for s in self._stance_parts if s <= stamp_ns]:
            del self._stance_parts[old]
        keep_from = stamp_ns if swing_stamp_ns is None else swing_stamp_ns
        for old in [s for s in self._swing_parts if s < keep_from]:
            del self._swing_parts[old]

    def _fallback(self, joints, estimate, plan) -> np.ndarray:
        return self.standing.torques(
            joints.position, joints.velocity, estimate.orientation_xyzw, plan.in_stance
        )

    def _publish(self, stamp_ns: int, torques: np.ndarray) -> None:
        self._last_command = convert.joint_command_to_cdr(stamp_ns, torques)
        self._pub_command.publish(self._last_command)


def main(args: list[str] | None = None) -> None:
    run_node_process([StanceNode], args)


if __name__ == "__main__":
    main()
