"""The gait scheduler node: ``state_estimate`` + ``joint_states`` + ``cmd_vel`` -> ``gait/plan``.

Every control tick it advances the continuous gait generator, plans footholds and evaluates the
swing trajectories (:class:`solo_gait.planner.GaitPlanner`) and publishes one ``gait/plan``
(see :mod:`solo_msgs_py.gait_plan`), stamped with the tick it was computed from. With a
``plan_period`` (``solo-launch`` sets 6 ms in lockstep) it plans only on the first tick at or
after the one its last plan named as due (``next_plan_in``), and the swing, stance and
estimator nodes carry that plan over the ticks between: the planner's output is continuous in
time, and the gait node's cost and the plan's deliveries fall by two thirds. Longer periods
made walk-like gaits rougher (8 and 10 ms, round 19).

Tick k is planned from the joints of tick k and the state estimate of tick k-1 (a ``previous``
input of :class:`solo_msgs_py.sync.StampSync`; the first tick, or one after the estimator
skipped a tick, waits for the estimate of tick k itself). The estimator needs the plan of tick
k-1 for tick k anyway, so with one process per node the gait node and the estimator work on
tick k at the same time, on the two cores, instead of one after the other. The estimate is
carried forward over the 2 ms (:func:`solo_msgs_py.extrapolate.estimate_at`). Runs stay
deterministic (a writer's samples arrive in order).

Gait parameters are ROS parameters of this node, changed at run time through the standard
parameter services: ``gait``, ``duty_factor``, ``crab_angle``, ``step_period``, ``swing_height``
(and ``blend_time``). A rejected value keeps the old one and the reason is returned to the caller
and logged. Changing ``gait`` alone takes that template's nominal duty factor.

Swing-time guard: a leg's swing lasts (1 − β)·T. Raising β at a fixed period shortens the swing
(a walk at β 0.75 and T 0.3 s would swing in 75 ms, beyond what the 2.7 Nm motors can track),
so the period in force keeps the swing at least ``min_swing_duration``:
T = max(T_requested, min_swing_duration / (1 − β)), with β the *blended* duty factor
(``scheduler.period_in_force``), so the period moves with β and no phase jumps; the node warns
when a request runs longer than asked. ``step_period`` reads the requested period, the plan's
``step_period`` the one in force.

Recovery: when the estimated base height stays below ``recovery_low_fraction`` of the body
height for ``recovery_low_time`` (the robot sat down, e.g. under the driver's watchdog while a
controller restarted; a hopping gait's landings dip lower for a few ms), the node holds every
leg in stance (the ``stand`` template) and commands zero velocity, so the stance MPC stands the
robot up; once the height is back above ``recovery_high_fraction`` for
``recovery_hold_time`` the gait in force before resumes. The gait parameters are not changed.
The same happens after ``RESUME_GAP_S`` without a plan (the estimator or this node was down and
the stance node held the robot standing): resuming the gait mid-cycle would start swings from
feet that are on the floor, far from their references (seen: swing torques at the 2.7 Nm limit
and a tip-over right after an estimator restart).

``cmd_vel`` is validated at the boundary and rate-limited (``max_linear_acceleration``,
``max_yaw_acceleration``) so a step in the command does not kick the MPC.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from solo_gait.footstep import FootstepConfig
from solo_gait.planner import GaitPlanner
from solo_gait.scheduler import GaitConfig, period_in_force
from solo_msgs_py import convert, topics
from solo_msgs_py.extrapolate import estimate_at
from solo_msgs_py.gait_plan import gait_plan_data, gait_plan_to_cdr
from solo_msgs_py.params import described, field_comments
from solo_msgs_py.qos import COMMAND_QOS, CONTROL_QOS, declare_input_qos, offered
from solo_msgs_py.rotations import quat_xyzw_to_matrix, quat_xyzw_yaw
from solo_msgs_py.spinning import run_node_process
from solo_msgs_py.sync import StampSync, previous_window
from solo_swing.kinematics import all_foot_positions

GAIT_PARAMETERS = (
    "gait",
    "duty_factor",
    "crab_angle",
    "step_period",
    "swing_height",
    "blend_time",
    "transition",
)


# Parameters whose default is the gait template's (its nominal duty factor), not one value.
TEMPLATE_DEFAULT_PARAMETERS = ("duty_factor",)
# Defaults of the node's own parameters (NODE_PARAMETERS below says what each one is; the
# comments here say why a value was chosen).
HORIZON_STEPS = 16  # the stance MPC's horizon
HORIZON_DT = 0.02
BODY_HEIGHT = 0.24
# sqrt(h/g) at the body height, the capture-point gain of the MIT Cheetah footstep heuristic;
# the planner's smaller default left a 0.1 m/s lateral drift when trotting.
FOOTSTEP_FEEDBACK_GAIN = 0.15
MIN_SWING_DURATION = 0.15  # a 0.3 s trot swings 0.15 s
RECOVERY_LOW_FRACTION = 0.75
RECOVERY_HIGH_FRACTION = 0.92
RECOVERY_HOLD_TIME = 0.3
# A pronk's landings dip below the low mark for 12-42 ms (realtime) and were each taken for a
# collapse; a robot that sat in the driver's damping, or sank in a bound, stays low for hundreds
# of ms.
RECOVERY_LOW_TIME = 0.06
MAX_RECOVERY_LOW_TIME = 1.0  # s: a robot low for longer has sat down, stand it up
# s of sim time without a plan (this node or its inputs were down) after which the gait
# resumes from all feet down instead of mid-cycle
RESUME_GAP_S = 0.1
# s between plans by default: 0 plans every tick. solo-launch sets LOCKSTEP_PLAN_PERIOD_S.
PLAN_PERIOD_S = 0.0
MAX_PLAN_PERIOD_S = 0.05  # s: beyond, the carried footholds and contact rows go stale (rows: 20 ms)
# ns a tick may come early and still be the one a plan is due at: stamps are integers, but the
# sim's clock is a sum of floats, and a due tick 1 ns early would slip a whole tick.
PLAN_DUE_TOLERANCE_NS = 100_000


def next_plan_in_ns(plan_period_ns: int) -> int:
    """ns from a plan to the stamp from which the next is due, for a ``plan_period`` of
    ``plan_period_ns``: the period less :data:`PLAN_DUE_TOLERANCE_NS` (a tick a little early
    still counts); 0 plans every tick."""
    return max(plan_period_ns - PLAN_DUE_TOLERANCE_NS, 0)


# The robot follows this ramp to within a few hundredths of a m/s, so it is the time a command
# step takes: at 1.0 m/s^2 a 0.5 -> -0.3 m/s reversal took 0.8 s and its 1.5 s window averaged
# -0.233 m/s, 1.0 m/s from standing 0.932 over its 3 s; at 2.0 -0.296 and 0.991, with fewer
# ticks at the torque limit at 1.5 m/s (0.8 against 1.1 %) (round 14, lockstep).
MAX_LINEAR_ACCELERATION = 2.0
MAX_YAW_ACCELERATION = 3.0
# The node's own parameters besides the gait's (GaitConfig): name -> (default, description).
NODE_PARAMETERS = {
    "body_height": (BODY_HEIGHT, "m, base height the stance MPC tracks"),
    "horizon_steps": (
        HORIZON_STEPS,
        "MPC horizon rows of the contact schedule (the stance MPC's horizon)",
    ),
    "horizon_dt": (HORIZON_DT, "s per horizon row"),
    "footstep_feedback_gain": (
        FOOTSTEP_FEEDBACK_GAIN,
        "s, k of eq. 26 (capture-point gain of the footstep heuristic)",
    ),
    "min_swing_duration": (
        MIN_SWING_DURATION,
        "s, shortest swing: the period in force follows the blended duty factor",
    ),
    "recovery_low_fraction": (
        RECOVERY_LOW_FRACTION,
        "of body_height: a base lower than this stands the robot up first",
    ),
    "recovery_high_fraction": (RECOVERY_HIGH_FRACTION, "of body_height: standing again above this"),
    "recovery_low_time": (
        RECOVERY_LOW_TIME,
        "s below recovery_low_fraction before the robot stands up",
    ),
    "recovery_hold_time": (
        RECOVERY_HOLD_TIME,
        "s above recovery_high_fraction before walking on",
    ),
    "max_linear_acceleration": (MAX_LINEAR_ACCELERATION, "m/s^2, ramp of the commanded vx, vy"),
    "max_yaw_acceleration": (MAX_YAW_ACCELERATION, "rad/s^2, ramp of the commanded wz"),
    "plan_period": (
        PLAN_PERIOD_S,
        "s between plans (0: every tick); the swing, stance and estimator nodes carry each plan "
        "forward over the ticks between (solo_msgs_py.extrapolate.plan_at); at 8 and 10 ms "
        "walk-like gaits ran rougher",
    ),
}


class GaitNode(Node):
    """See the module docstring."""

    def __init__(
        self,
        config: GaitConfig | None = None,
        *,
        control_qos: QoSProfile = CONTROL_QOS,
        command_qos: QoSProfile = COMMAND_QOS,
        **node_kwargs,
    ) -> None:
        super().__init__(topics.GAIT_NODE, **node_kwargs)
        input_qos = declare_input_qos(self, control_qos)
        base = config or GaitConfig(gait="stand")
        # The template decides the defaults of the others (its nominal duty factor), so it is
        # read first.
        comments = field_comments(GaitConfig)  # the parameters' descriptions
        gait = self.declare_parameter("gait", base.gait, described(comments["gait"])).value
        if gait != base.gait:
            base = GaitConfig(gait=gait)
        for name in GAIT_PARAMETERS[1:]:
            about = comments.get(name, "")
            if name in TEMPLATE_DEFAULT_PARAMETERS:
                about += "; the gait template's own unless set"
            self.declare_parameter(name, getattr(base, name), described(about))
        for name, (default, about) in NODE_PARAMETERS.items():
            self.declare_parameter(name, default, described(about))
        values = {n: self.get_parameter(n).value for n in GAIT_PARAMETERS}
        self._min_swing = float(self.get_parameter("min_swing_duration").value)
        values["min_swing_duration"] = self._min_swing
        footsteps = FootstepConfig(
            feedback_gain=float(self.get_parameter("footstep_feedback_gain").value)
        )
        self.planner = GaitPlanner(GaitConfig(**values), footsteps)
        self._body_height = float(self.get_parameter("body_height").value)
        self._horizon_steps = int(self.get_parameter("horizon_steps").value)
        self._horizon_dt = float(self.get_parameter("horizon_dt").value)
        self._max_lin_acc = float(self.get_parameter("max_linear_acceleration").value)
        self._max_yaw_acc = float(self.get_parameter("max_yaw_acceleration").value)
        self._plan_period_ns = round(float(self.get_parameter("plan_period").value) * 1e9)
        if not 0 <= self._plan_period_ns <= MAX_PLAN_PERIOD_S * 1e9:
            raise ValueError(
                f"plan_period must be in [0, {MAX_PLAN_PERIOD_S}] s, "
                f"got {self.get_parameter('plan_period').value!r}"
            )
        self._next_plan_in_ns = next_plan_in_ns(self._plan_period_ns)  # what each plan announces
        self._next_plan_ns: int | None = None  # stamp from which the next plan is due
        self._syncing_parameters = False
        self._recovery_low = float(self.get_parameter("recovery_low_fraction").value)
        self._recovery_high = float(self.get_parameter("recovery_high_fraction").value)
        self._recovery_hold = float(self.get_parameter("recovery_hold_time").value)
        self._recovery_low_time = float(self.get_parameter("recovery_low_time").value)
        if not 0.0 <= self._recovery_low_time <= MAX_RECOVERY_LOW_TIME:
            raise ValueError(
                f"recovery_low_time must be in [0, {MAX_RECOVERY_LOW_TIME}] s, "
                f"got {self._recovery_low_time!r}"
            )
        self._low_since: float | None = None  # s, when the base went below the low mark
        self._recovering_from: GaitConfig | None = None  # the gait to resume after standing up
        self._height_ok_since: float | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

        self._target_command = np.zeros(3)  # vx, vy [m/s], wz [rad/s], heading frame
        self._command = np.zeros(3)  # rate-limited command in use
        self._last_t: float | None = None
        self._last_output: bytes | None = None  # serialized, republished for a repeat
        self._sync = StampSync(
            ("joints",),
            previous=("estimate",),
            previous_window_ns=previous_window(input_qos is not control_qos),
        )
        self._pub = self.create_publisher(JointState, topics.GAIT_PLAN.name, offered(control_qos))
        # Raw subscriptions, decoded by solo_msgs_py.cdr (see there why).
        self.create_subscription(
            JointState, topics.JOINT_STATES.name, self._on_joints, input_qos, raw=True
        )
        self.create_subscription(
            Odometry, topics.STATE_ESTIMATE.name, self._on_estimate, input_qos, raw=True
        )
        self.create_subscription(Twist, topics.CMD_VEL.name, self._on_cmd_vel, command_qos)

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        if self._syncing_parameters:
            return SetParametersResult(successful=True)
        changes = {p.name: p.value for p in params if p.name in GAIT_PARAMETERS}
        fixed = [p.name for p in params if p.name in ("horizon_steps", "horizon_dt", "plan_period")]
        if fixed:
            return SetParametersResult(successful=False, reason=f"{fixed[0]} is fixed at start-up")
        if not changes:
            return SetParametersResult(successful=True)
        try:
            config = self.planner.set_params(**changes)
        except (ValueError, TypeError) as exc:
            self.get_logger().warning(f"gait parameters {changes} rejected: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        in_force = period_in_force(config, config.duty_factor)
        if in_force != config.step_period:
            self.get_logger().warning(
                f"step_period {config.step_period:g} s runs as {in_force:g} s at duty factor "
                f"{config.duty_factor:g}: a shorter cycle would swing for less than "
                f"min_swing_duration ({self._min_swing:g} s); the period follows the duty "
                "factor as it blends"
            )
        self.get_logger().info(f"gait parameters now {config}")
        return SetParametersResult(successful=True)

    def _recover(self, t: float, height: float, gap: float) -> bool:
        """Stand up before walking when the base is low, or all feet down after ``gap`` s
        without a plan of this node; True while recovering."""
        if self._recovering_from is None:
            below = height < self._recovery_low * self._body_height
            if not below:
                self._low_since = None
            elif self._low_since is None:
                self._low_since = t
            low = below and t - self._low_since >= self._recovery_low_time
            if self.planner.config.gait == "stand" or not (low or gap > RESUME_GAP_S):
                return False
            self._low_since = None
            self._recovering_from = self.planner.config
            self._height_ok_since = None
            self.planner.set_params(gait="stand")
            self.get_logger().warning(
                f"base at {height:.3f} m at t = {t:.3f} s: standing up before walking on"
                if low
                else f"no plan for {gap:.3f} s before t = {t:.3f} s (the robot was held "
                "standing): all feet down before walking on"
            )
            return True
        if height < self._recovery_high * self._body_height:
            self._height_ok_since = None
            return True
        if self._height_ok_since is None:
            self._height_ok_since = t
        if t - self._height_ok_since < self._recovery_hold:
            return True
        resume = self._recovering_from
        self._recovering_from = None
        self.planner.set_params(
            **{n: getattr(resume, n) for n in GAIT_PARAMETERS if n != "transition"}
        )
        self.get_logger().info(f"standing again at t = {t:.3f} s: resuming {resume.gait}")
        return False

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        """Keep the ROS parameters equal to the config in force (a gait change picks its own
        nominal duty factor)."""
        if self._syncing_parameters:
            return
        config = self.planner.config
        stale = [
            Parameter(n, value=getattr(config, n))
            for n in GAIT_PARAMETERS
            if self.get_parameter(n).value != getattr(config, n)
        ]
        if stale:
            self._syncing_parameters = True
            try:
                self.set_parameters(stale)
            finally:
                self._syncing_parameters = False

    # ------------------------------------------------------------------ inputs
    def _on_cmd_vel(self, msg: Twist) -> None:
        try:
            command = convert.twist_from_msg(msg)
        except ValueError as exc:
            self.get_logger().warning(f"{exc}; keeping the previous command")
            return
        self._target_command = np.array(command, dtype=float)

    def _on_joints(self, data: bytes) -> None:
        try:
            joints = convert.joint_state_from_cdr(data)
        except ValueError as exc:
            self.get_logger().warning(f"joint_states rejected: {exc}", throttle_duration_sec=1.0)
            return
        if self._sync.is_repeat("joints", joints.stamp_ns):
            if self._last_output is not None:
                self._pub.publish(self._last_output)
            return
        self._fire(self._sync.add("joints", joints.stamp_ns, joints))

    def _on_estimate(self, data: bytes) -> None:
        try:
            estimate = convert.odometry_from_cdr(data)
        except ValueError as exc:
            self.get_logger().warning(f"state_estimate rejected: {exc}", throttle_duration_sec=1.0)
            return
        self._fire(self._sync.add("estimate", estimate.stamp_ns, estimate))

    def _fire(self, ready: dict | None) -> None:
        if ready is not None:
            joints = ready["joints"]
            if not self._plan_due(joints.stamp_ns):
                return  # the plan in force serves this tick (its next_plan_in says so)
            self._plan(joints.stamp_ns, joints, estimate_at(ready["estimate"], joints.stamp_ns))

    def _plan_due(self, stamp_ns: int) -> bool:
        """Whether tick ``stamp_ns`` gets a plan: every tick without a ``plan_period``, else the
        first tick at or after the due stamp the last plan announced (and any tick once the
        clock went back)."""
        due = self._next_plan_ns
        if self._plan_period_ns == 0 or due is None or stamp_ns >= due:
            return True
        return stamp_ns < due - self._plan_period_ns  # the clock went back

    # ------------------------------------------------------------------ planning
    def _ramp_command(self, t: float) -> np.ndarray:
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        # Three components in Python floats: command + clip(target - command, -step, step).
        steps = (self._max_lin_acc * dt, self._max_lin_acc * dt, self._max_yaw_acc * dt)
        self._command = np.array(
            [
                value + min(max(goal - value, -step), step)
                for value, goal, step in zip(
                    self._command.tolist(), self._target_command.tolist(), steps, strict=True
                )
            ]
        )
        return self._command

    def _plan(
        self, stamp_ns: int, joints: convert.JointArrays, estimate: convert.OdometryArrays
    ) -> None:
        t = convert.seconds(stamp_ns)
        R = quat_xyzw_to_matrix(estimate.orientation_xyzw)
        yaw = quat_xyzw_yaw(estimate.orientation_xyzw)
        v_world = R @ estimate.linear_velocity_body
        feet_world = estimate.position + all_foot_positions(joints.position) @ R.T
        gap = 0.0 if self._last_t is None else t - self._last_t  # before the ramp moves it on
        command = self._ramp_command(t)
        if self._recover(t, float(estimate.position[2]), gap):
            command = np.zeros(3)
            self._command = command
        try:
            plan = self.planner.step(
                t,
                estimate.position,
                yaw,
                v_world,
                command,
                feet_world,
                horizon_steps=self._horizon_steps,
                horizon_dt=self._horizon_dt,
            )
        except ValueError as exc:
            self.get_logger().warning(f"no plan at t = {t:.3f} s: {exc}", throttle_duration_sec=1.0)
            return
        self._next_plan_ns = stamp_ns + self._next_plan_in_ns
        self._last_output = gait_plan_to_cdr(
            gait_plan_data(
                plan,
                stamp_ns,
                horizon_dt=self._horizon_dt,
                command=command,
                body_height=self._body_height,
                swing_height=self.planner.config.swing_height,
                next_plan_in=self._next_plan_in_ns * 1e-9,
            )
        )
        self._pub.publish(self._last_output)


def main(args: list[str] | None = None) -> None:
    run_node_process([GaitNode], args)


if __name__ == "__main__":
    main()
