"""The simulation bridge node: MuJoCo Solo-12 standing in for the robot's motor drivers.

Publishes ``clock``, ``joint_states``, ``imu``, ``sim/ground_truth`` and ``sim/foot_contacts``
(CONTRACT.md) once per control tick; applies ``joint_commands`` like a driver would: torques
clamped to the limit, a NaN/inf/wrong-length command rejected with a logged reason, and a
watchdog that switches to joint damping when no valid command came for ``watchdog_timeout``.

Two modes:

- **lockstep**: after publishing the sensors of tick k, the sim waits for the ``joint_commands``
  stamped with tick k's time (bounded by ``lockstep_timeout``), then steps. A slow machine changes
  only the wall time, never the result: two runs of one scenario give identical recordings.
- **realtime**: a wall-clock timer steps the sim every control period with the newest valid
  command, like hardware would (a late timer catches up; more than ``MAX_CATCH_UP_S`` (50 ms)
  behind, the ticks are given up and counted). The summary's ``realtime`` section counts
  deadline misses (ticks stepped before the command of the state just published came in) and
  the command latency per 30 s window (:mod:`solo_sim_bridge.realtime_stats`). The first
  ``realtime_warmup`` s of sim time (3 s) are stepped as in lockstep and not counted: the
  nodes' first ticks cost far more than later ones (first solves, first calls, discovery still
  settling), and paced by the wall clock from 0.5 s on the trot often fell in its first seconds.

The bridge also plays the scenario (it is the clock master, so it is the one place where events
happen at exact sim times): ``cmd_vel`` set points are published and gait changes are sent to the
gait node's parameter service *between* two ticks — after tick k's command arrived and before tick
k+1's sensors go out — so every node sees them at the same tick in every run. Pushes are applied
to the base from their start time for their duration.

Delayed transport (a test option, ``command_delay_ticks``): each accepted command reaches the
motors that many ticks late, deterministically, to measure how much latency the controllers
tolerate without the noise of a realtime run.

Mid-tick arrival (a test option, ``command_arrival_s``): each command reaches the motors that
far into its tick, and the motors hold the one before until then. That is the realtime graph's
own timing (command latency medians of 3.4-5.5 ms at 6 ms ticks), which a whole-tick
``command_delay_ticks`` overstates.

Late commands (a test option, ``late_command_fraction``): that fraction of the commands comes
a further 1 to ``late_command_max_ticks`` ticks late (uniform, seeded), and the motors apply the
newest command that has come; one overtaken by a newer one is never applied. That is how
realtime transport delivers (the soak measured 60 % of the commands in time, 26 % one tick
late, 13 % two to four), reproduced in lockstep so a fall can be replayed.

Lossy transport (a test option, ``message_loss``): that fraction of ticks publishes no
``joint_states``/``imu`` (the controllers never see the tick), and independently that fraction of
received ``joint_commands`` is thrown away (the motors hold the last command). The draws come
from a generator seeded with ``seed``, so a lockstep run with loss is still deterministic: the
bridge knows what it dropped and steps on at once instead of waiting for a command that cannot
come.
"""

from __future__ import annotations

import json
import math
import time
from collections import deque
from dataclasses import asdict
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from sensor_msgs.msg import JointState

from solo_msgs_py import convert, topics
from solo_msgs_py.params import declare_config
from solo_msgs_py.qos import CLOCK_QOS, COMMAND_QOS, CONTROL_QOS, declare_input_qos, offered
from solo_msgs_py.robot import TORQUE_LIMIT_NM
from solo_msgs_py.spinning import run_node_process
from solo_sim_bridge.config import SENSOR_NOISE, BridgeConfig
from solo_sim_bridge.mjcf import SimConfig
from solo_sim_bridge.realtime_stats import RealtimeStats
from solo_sim_bridge.scenario import Scenario, load_scenario
from solo_sim_bridge.sim import SimReading, SoloSim

STARTUP_REPUBLISH_S = 0.5  # s wall: re-send tick 0 while no controller has answered it
# s wall: once every expected node is in the graph, wait this long before tick 0 so that their
# endpoints have matched each other too (a tick-0 message sent to an unmatched reader is lost,
# and the chain would stall on it).
GRAPH_SETTLE_S = 1.0
SUPERVISION_PERIOD_S = 0.01  # s wall: how often timeouts are checked
PARAMETER_CALL_TIMEOUT_S = 2.0  # s wall: longest wait for the gait node to accept a change
LATE_SEED_OFFSET = 104729  # the late-command generator's: seed + this
LOSS_SEED_OFFSET = 7919  # the loss generator's seed is seed + this (independent of sensor noise)
# s of sim time: the scenario's cmd_vel set point in force is sent again this often (10 Hz,
# a teleop node's usual rate). A user driving with solo-cmd uses a scenario without commands.
CMD_VEL_REPEAT_S = 0.1
LOG_THROTTLE_S = 1.0  # s: repeated rejections are logged at most this often
BEHIND_WINDOW_S = 1.0  # s wall: realtime deadline misses are judged per window this long
BEHIND_WARN_FRACTION = 0.5  # more misses than this in a window -> a warning
# realtime: a bridge further behind the wall clock than this drops ticks. It was 25 ticks, 50 ms
# at 2 ms but 150 ms at the realtime default of 6 ms, where soaks on this VM saw the bridge up to
# 74-146 ms behind: that much physics on a stale command (its last part under the watchdog's
# damping) before the controllers see a sensor again.
MAX_CATCH_UP_S = 0.05


def _parameter_msg(name: str, value: object) -> ParameterMsg:
    pv = ParameterValue()
    if isinstance(value, str):
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, value
    elif isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    else:
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, float(value)
    return ParameterMsg(name=name, value=pv)


class SimBridgeNode(Node):
    """MuJoCo Solo-12 behind the CONTRACT topics. See the module docstring."""

    def __init__(
        self,
        config: BridgeConfig | None = None,
        *,
        control_qos: QoSProfile = CONTROL_QOS,
        clock_qos: QoSProfile = CLOCK_QOS,
        command_qos: QoSProfile = COMMAND_QOS,
        **node_kwargs,
    ) -> None:
        super().__init__(topics.SIM_BRIDGE_NODE, **node_kwargs)
        input_qos = declare_input_qos(self, control_qos)
        self.config = declare_config(self, BridgeConfig, defaults=config)
        cfg = self.config
        self.scenario: Scenario | None = (
            load_scenario(cfg.scenario_path) if cfg.scenario_path else None
        )
        scenario = self.scenario
        noise = SENSOR_NOISE if (cfg.sensor_noise or (scenario and scenario.sensor_noise)) else {}
        friction = scenario.friction if scenario and scenario.friction != 1.0 else cfg.friction
        seed = cfg.seed or (scenario.seed if scenario else 0)
        self.sim = SoloSim(
            SimConfig(physics_dt=cfg.physics_dt, friction=friction, seed=seed, **noise)
        )
        self.duration = cfg.duration or (scenario.duration if scenario else 0.0)
        self._period_ns = cfg.control_period_ns

        # Offered with history (transient-local): a recorder that matches late still records
        # every tick (solo_msgs_py.qos.offered).
        out_qos, clock_qos, command_qos = map(offered, (control_qos, clock_qos, command_qos))
        self._pub_clock = self.create_publisher(convert.Clock, topics.CLOCK.name, clock_qos)
        self._pub_joints = self.create_publisher(JointState, topics.JOINT_STATES.name, out_qos)
        self._pub_imu = self.create_publisher(convert.Imu, topics.IMU.name, out_qos)
        self._pub_truth = self.create_publisher(convert.Odometry, topics.GROUND_TRUTH.name, out_qos)
        self._pub_contacts = self.create_publisher(JointState, topics.FOOT_CONTACTS.name, out_qos)
        self._pub_cmd_vel = self.create_publisher(convert.Twist, topics.CMD_VEL.name, command_qos)
        # Raw: decoded by solo_msgs_py.cdr (see there why).
        self.create_subscription(
            JointState, topics.JOINT_COMMANDS.name, self._on_command, input_qos, raw=True
        )
        self._gait_client = self.create_client(SetParameters, f"{topics.GAIT_NODE}/set_parameters")

        # Tick state. ``tick`` is the index of the state last published (sim time tick * period).
        self.tick = 0
        self.phase = "startup"  # startup -> running -> done
        self.done = False
        self.finished = Future()  # done with ``done``: an executor can spin until then
        self._torques = np.zeros(12)  # last valid command, Nm
        # Delayed transport (test options): commands on their way as
        # (index of the accept they reach the motors at, index accepted at, torques).
        self._in_transit: deque[tuple[int, int, np.ndarray]] = deque()
        # the torques of the tick before (held into the next until command_arrival_s)
        self._applied_before: np.ndarray | None = None
        self._accepts = 0
        self._late_rng = np.random.default_rng(cfg.seed + LATE_SEED_OFFSET)
        self._last_valid_tick: int | None = None
        self._watchdog_active = False
        self._awaiting_since = time.monotonic()
        self._startup_began = time.monotonic()
        self._last_tick0_publish = 0.0
        self._tick_messages: list[tuple[object, object]] = []  # (publisher, message) last sent
        self._graph_complete_since: float | None = None
        self._missed_tick = False
        self._last_reading: SimReading = self.sim.read()
        self._pending_parameter_call = None
        self._pending_since = 0.0
        self._next_command = 0
        self._cmd_vel_sent_at = -math.inf  # sim time of the last cmd_vel sent
        self._next_gait_change = 0
        self._next_push = 0
        self._last_log: dict[str, float] = {}

        # Run statistics for the summary.
        self.stats = {
            "ticks": 0,
            "commands_accepted": 0,
            "commands_rejected": 0,
            "commands_stale": 0,
            "lockstep_timeouts": 0,
            "watchdog_activations": 0,
            "torque_clamped_ticks": 0,
            "gait_changes_sent": 0,
            "gait_changes_failed": 0,
            "pushes_applied": 0,
        }
        self.stats["sensor_ticks_dropped"] = 0
        self.stats["commands_dropped"] = 0
        self._loss_rng = np.random.default_rng(cfg.seed + LOSS_SEED_OFFSET)
        self._drop_sensors = False
        self.rejection_reasons: dict[str, int] = {}
        self.fell = False
        self.fall_time: float | None = None
        self._base_height_range = [math.inf, -math.inf]
        self._wall_start: float | None = None
        self._wall_end: float | None = None

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._supervisor = self.create_timer(SUPERVISION_PERIOD_S, self._supervise, clock=steady)
        self._realtime_timer = None
        self.realtime_stats: RealtimeStats | None = None
        self._newest_command_ns = -1  # realtime: stamp of the newest command accepted
        self._realtime_origin = 0.0  # realtime: wall time [s] at which sim time was 0
        self._paced_start: tuple[float, float] | None = None  # realtime: (wall, sim) [s]
        self._behind_window = (time.monotonic(), 0, 0)  # (wall s, steps, misses) at its start
        # realtime: step like lockstep until realtime_warmup s of sim time have passed
        self._warming_up = cfg.mode == "realtime" and cfg.realtime_warmup > 0.0
        if cfg.mode == "realtime":
            self.realtime_stats = RealtimeStats(cfg.control_period)
            self._realtime_timer = self.create_timer(
                cfg.control_period, self._realtime_tick, clock=steady, autostart=False
            )
        self.get_logger().info(
            f"sim bridge ready: mode {cfg.mode}, control period {cfg.control_period * 1e3:.1f} ms, "
            f"duration {self.duration or 'unbounded'} s, scenario {cfg.scenario_path or 'none'}"
        )

    # ------------------------------------------------------------------ helpers
    @property
    def sim_time(self) -> float:
        return self.tick * self.config.control_period

    @property
    def stamp_ns(self) -> int:
        return self.tick * self._period_ns

    def _log_throttled(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_log.get(key, -math.inf) >= LOG_THROTTLE_S:
            self._last_log[key] = now
            self.get_logger().warning(text)

    def _reject(self, reason: str) -> None:
        self.stats["commands_rejected"] += 1
        self.rejection_reasons[reason] = self.rejection_reasons.get(reason, 0) + 1
        self._log_throttled("reject", f"joint_commands rejected: {reason}")

    # ------------------------------------------------------------------ publishing
    def _publish_state(self) -> None:
        reading: SimReading = self.sim.read()
        self._last_reading = reading
        stamp = self.stamp_ns
        if self.realtime_stats is not None:
            self.realtime_stats.on_publish(self.tick, time.monotonic())
        loss = self.config.message_loss
        self._drop_sensors = (
            loss > 0.0 and self.phase == "running" and self._loss_rng.random() < loss
        )
        # The controllers' inputs first: every node starts on the tick when its joint_states
        # come, so the topics only the recorder and the launcher read go out after them.
        messages = []
        if self._drop_sensors:
            self.stats["sensor_ticks_dropped"] += 1
        else:
            joints = convert.joint_state_to_cdr(
                stamp, reading.joint_positions, reading.joint_velocities, reading.joint_torques
            )
            imu = convert.imu_to_cdr(
                stamp,
                reading.imu_quaternion_xyzw,
                reading.imu_angular_velocity,
                reading.imu_linear_acceleration,
            )
            messages += [(self._pub_joints, joints), (self._pub_imu, imu)]
        messages += [
            (self._pub_clock, convert.clock_to_msg(stamp)),
            (self._pub_contacts, convert.foot_contacts_to_cdr(stamp, reading.foot_contact_forces)),
            (
                self._pub_truth,
                convert.odometry_to_cdr(
                    stamp,
                    topics.WORLD_FRAME,
                    reading.base_position,
                    reading.base_quaternion_xyzw,
                    reading.base_linear_velocity_body,
                    reading.base_angular_velocity_body,
                ),
            ),
        ]
        for publisher, message in messages:
            publisher.publish(message)
        self._tick_messages = messages
        self._track_fall(reading)

    def _publish_state_again(self) -> None:
        """Start-up: the state of tick 0 once more, the very messages sent before. A new
        ``read`` would draw new sensor noise, so how often tick 0 went out (how fast the
        controllers came up) would change the noise of the whole run, and the recording."""
        for publisher, message in self._tick_messages:
            publisher.publish(message)

    def _track_fall(self, reading: SimReading) -> None:
        z = float(reading.base_position[2])
        lo, hi = self._base_height_range
        self._base_height_range = [min(lo, z), max(hi, z)]
        x, y, _, w = reading.base_quaternion_xyzw
        # Tilt = angle between the base z axis and the world z axis.
        cos_tilt = 1.0 - 2.0 * (x * x + y * y)
        tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
        if not self.fell and (z < self.config.fall_height or tilt > self.config.fall_tilt):
            self.fell = True
            self.fall_time = self.sim_time
            self.get_logger().error(
                f"robot fell at t = {self.sim_time:.3f} s (height {z:.3f} m, tilt {tilt:.2f} rad)"
            )

    # ------------------------------------------------------------------ commands
    def _on_command(self, data: bytes) -> None:
        if self.phase == "done":
            return
        try:
            stamp, torques = convert.joint_command_from_cdr(data)
        except ValueError as exc:
            self._reject(str(exc))
            return
        if self.config.mode == "realtime" and not self._warming_up:
            if stamp > self.stamp_ns:
                self._reject(f"stamp {stamp} ns is ahead of the sim time {self.stamp_ns} ns")
                return
            if stamp <= self._newest_command_ns:
                self.stats["commands_stale"] += 1  # overtaken by a newer one: keep the newer
                return
            self._newest_command_ns = stamp
            self.realtime_stats.on_command(stamp // self._period_ns, time.monotonic())
            self._accept(torques)
            return
        if stamp < self.stamp_ns:
            self.stats["commands_stale"] += 1
            # A command for a tick already stepped on, after a missed tick: the controllers are
            # back but slower than the degraded pace (one control period of wall time per tick).
            # Wait for them again, or a controller restarted on a slow machine never catches
            # up: seen, the sim stepped on every 2 ms for the rest of the run while the
            # restarted controllers answered 4 ms late, and the robot sat in the watchdog's
            # damping to the end.
            self._missed_tick = False
            return
        if stamp > self.stamp_ns:
            self._reject(f"stamp {stamp} ns is ahead of the awaited tick {self.stamp_ns} ns")
            return
        if self._last_valid_tick == self.tick:
            return  # a second answer for the same tick (e.g. tick 0 re-sent at start-up)
        loss = self.config.message_loss
        if loss > 0.0 and self.phase == "running" and self._loss_rng.random() < loss:
            self.stats["commands_dropped"] += 1
            self._between_ticks()  # lost on the way: the motors hold the last command
            return
        self._accept(torques)
        if self.phase == "startup":
            self._begin_running()
        if self._warming_up and self.sim_time >= self.config.realtime_warmup - 1e-9:
            self._start_realtime_pacing()
            return
        self._between_ticks()

    def _accept(self, torques: np.ndarray) -> None:
        self._missed_tick = False
        if self.config.command_delay_ticks or self.config.late_command_fraction > 0.0:
            torques = self._through_slow_transport(torques)
        self._torques = torques
        self._last_valid_tick = self.tick
        self.stats["commands_accepted"] += 1
        if self._watchdog_active:
            self._watchdog_active = False
            self.get_logger().info(f"valid commands again at t = {self.sim_time:.3f} s")

    def _through_slow_transport(self, torques: np.ndarray) -> np.ndarray:
        """Test options: what reaches the motors at this accept when each command takes
        ``command_delay_ticks`` (+ 1..``late_command_max_ticks`` for a ``late_command_fraction``
        of them) accepts to arrive: the newest arrived; before the first one, the oldest sent."""
        cfg, index = self.config, self._accepts
        self._accepts += 1
        delay = cfg.command_delay_ticks
        if cfg.late_command_fraction > 0.0 and self._late_rng.random() < cfg.late_command_fraction:
            delay += int(self._late_rng.integers(1, cfg.late_command_max_ticks + 1))
        self._in_transit.append((index + delay, index, torques))
        arrived = [sent for at, sent, _ in self._in_transit if at <= index]
        if not arrived:
            return self._torques if self._last_valid_tick is not None else self._in_transit[0][2]
        newest = max(arrived)
        applied = next(t for _, sent, t in self._in_transit if sent == newest)
        # Older ones still on their way are overtaken: dropped, like a stale realtime command.
        self._in_transit = deque(c for c in self._in_transit if c[1] > newest)
        return applied

    # ------------------------------------------------------------------ stepping
    def _begin_running(self) -> None:
        self.phase = "running"
        self._wall_start = time.monotonic()
        self.get_logger().info("first command received: simulation running")
        if self._realtime_timer is not None and not self._warming_up:
            self._start_realtime_pacing()

    def _start_realtime_pacing(self) -> None:
        """From now on the wall clock paces the ticks (after the warm-up, if any)."""
        if self._warming_up:
            self._warming_up = False
            self.get_logger().info(
                f"realtime warm-up done at t = {self.sim_time:.3f} s: paced by the wall clock"
            )
        self._realtime_origin = time.monotonic() - self.tick * self.config.control_period
        self._paced_start = (time.monotonic(), self.sim_time)
        self._realtime_timer.reset()

    def _between_ticks(self) -> None:
        """Tick k's command is in: play scenario events due before tick k+1, then step."""
        if self._send_gait_changes():
            return  # resumes from the parameter call's done-callback
        self._step_and_publish()

    def _send_gait_changes(self) -> bool:
        """Send the next due gait change; True when a call is now pending (wait for it)."""
        if self.scenario is None:
            return False
        changes = self.scenario.gait_changes
        next_time = (self.tick + 1) * self.config.control_period
        if self._next_gait_change >= len(changes):
            return False
        change = changes[self._next_gait_change]
        if change.t > next_time + 1e-9:
            return False
        self._next_gait_change += 1
        if not self._gait_client.service_is_ready():
            self.stats["gait_changes_failed"] += 1
            self.get_logger().error(
                f"gait change at t = {change.t} s not applied: {topics.GAIT_NODE} is not running"
            )
            return self._send_gait_changes()
        request = SetParameters.Request(
            parameters=[_parameter_msg(k, v) for k, v in change.parameters.items()]
        )
        future = self._gait_client.call_async(request)
        self._pending_parameter_call = (future, change)
        self._pending_since = time.monotonic()
        if self.config.mode == "realtime":
            future.add_done_callback(lambda f: self._gait_change_done(f, change, resume=False))
            self._pending_parameter_call = None
            return self._send_gait_changes()
        future.add_done_callback(lambda f: self._gait_change_done(f, change, resume=True))
        return True

    def _gait_change_done(self, future, change, resume: bool) -> None:
        if resume and (
            self._pending_parameter_call is None or self._pending_parameter_call[0] is not future
        ):
            return  # already timed out and resumed
        self._pending_parameter_call = None
        results = future.result().results if future.result() is not None else []
        rejected = [r.reason for r in results if not r.successful]
        if rejected:
            self.stats["gait_changes_failed"] += 1
            self.get_logger().error(f"gait change at t = {change.t} s rejected: {rejected}")
        else:
            self.stats["gait_changes_sent"] += 1
            self.get_logger().info(f"gait change at t = {change.t} s: {change.parameters}")
        if resume:
            self._between_ticks()

    def _publish_due_commands(self) -> None:
        """The scenario's ``cmd_vel`` set points: each at its time, and the one in force again
        every ``CMD_VEL_REPEAT_S`` of sim time, as a joystick's teleop node keeps sending, so a
        restarted gait node (alone, or with the other controllers in one process) takes up the
        scenario's command instead of standing. The same value again changes nothing."""
        if self.scenario is None:
            return
        commands = self.scenario.commands
        due = self._next_command
        while due < len(commands) and commands[due].t <= self.sim_time + 1e-9:
            due += 1
        repeat = (
            self._next_command > 0
            and self.sim_time + 1e-9 >= self._cmd_vel_sent_at + CMD_VEL_REPEAT_S
        )
        if due > self._next_command or repeat:
            self._next_command = due
            c = commands[due - 1]
            self._pub_cmd_vel.publish(convert.twist_to_msg(c.vx, c.vy, c.wz))
            self._cmd_vel_sent_at = self.sim_time

    def _apply_due_pushes(self) -> None:
        if self.scenario is None:
            return
        pushes = self.scenario.pushes
        step_end = self.sim_time + self.config.control_period
        while self._next_push < len(pushes) and pushes[self._next_push].t < step_end - 1e-9:
            p = pushes[self._next_push]
            self.sim.apply_base_force(np.array(p.force), until_time=p.t + p.duration)
            self.stats["pushes_applied"] += 1
            self.get_logger().info(f"push {p.force} N for {p.duration} s at t = {p.t} s")
            self._next_push += 1

    def _torques_for_step(self) -> np.ndarray:
        last = -1 if self._last_valid_tick is None else self._last_valid_tick
        silent_ticks = self.tick - last
        if silent_ticks * self.config.control_period > self.config.watchdog_timeout + 1e-12:
            if not self._watchdog_active:
                self._watchdog_active = True
                self.stats["watchdog_activations"] += 1
                self.get_logger().error(
                    f"watchdog: no valid joint_commands for "
                    f"{self.config.watchdog_timeout * 1e3:.0f} ms at t = {self.sim_time:.3f} s; "
                    "damping the joints"
                )
            # Damp on the velocities last published (what a driver's encoders read), so the
            # watchdog neither draws extra sensor noise nor runs an extra forward pass.
            velocities = self._last_reading.joint_velocities
            return -self.config.watchdog_damping * np.asarray(velocities)
        return self._torques

    def _step_and_publish(self) -> None:
        while True:
            torques = self._torques_for_step()
            if np.any(np.abs(torques) > TORQUE_LIMIT_NM):
                self.stats["torque_clamped_ticks"] += 1
            self._apply_due_pushes()
            arrival = self.config.arrival_steps
            if arrival and self._applied_before is not None:
                self.sim.step(self._applied_before, arrival)
                self.sim.step(torques, self.config.substeps - arrival)
            else:
                self.sim.step(torques, self.config.substeps)
            self._applied_before = torques
            self.tick += 1
            self.stats["ticks"] += 1
            self._publish_due_commands()
            self._publish_state()
            self._awaiting_since = time.monotonic()
            if self.duration and self.sim_time >= self.duration - 1e-9:
                self._finish()
                return
            # A tick whose sensors were dropped gets no command: in lockstep step on at once.
            if not (self._drop_sensors and self.config.mode == "lockstep"):
                return

    def _realtime_tick(self) -> None:
        """Step as many ticks as the wall clock says are due (a late timer catches up)."""
        if self.phase != "running":
            return
        period = self.config.control_period
        now = time.monotonic()
        due = int((now - self._realtime_origin) / period) - self.tick
        if due * period > MAX_CATCH_UP_S + 1e-9:
            # Too far behind to catch up: give those ticks up, so sim time follows the wall
            # clock again instead of running fast for a while. Counted in the summary.
            skipped = due - 1
            self.realtime_stats.skipped_ticks += skipped
            self._realtime_origin += skipped * period
            due = 1
        for _ in range(due):
            lag = now - (self._realtime_origin + (self.tick + 1) * period)
            newest = (
                self._newest_command_ns // self._period_ns if self._newest_command_ns >= 0 else None
            )
            self.realtime_stats.on_step(self.tick, newest, lag)
            self._send_gait_changes()
            self._step_and_publish()
            if self.phase != "running":
                return

    # ------------------------------------------------------------------ supervision
    def _graph_ready(self) -> bool:
        present = set(self.get_node_names())
        if any(n not in present for n in self.config.expected_node_names):
            self._graph_complete_since = None
            return False
        now = time.monotonic()
        if self._graph_complete_since is None:
            self._graph_complete_since = now
        settle = GRAPH_SETTLE_S if self.config.expected_node_names else 0.0
        matched = (
            self._pub_joints.get_subscription_count() >= 1
            and self.count_publishers(topics.JOINT_COMMANDS.name) >= 1
        )
        return matched and now - self._graph_complete_since >= settle

    def _supervise(self) -> None:
        now = time.monotonic()
        if self.phase == "startup":
            if now - self._startup_began > self.config.startup_timeout:
                self.get_logger().error(
                    f"no controller answered within {self.config.startup_timeout} s; giving up"
                )
                self.stats["startup_failed"] = 1
                self._finish()
                return
            if self._last_tick0_publish == 0.0:
                if not self._graph_ready():
                    return
                self._publish_due_commands()
            if now - self._last_tick0_publish > STARTUP_REPUBLISH_S:
                if self._last_tick0_publish == 0.0:
                    self._publish_state()
                else:
                    self._publish_state_again()
                self._last_tick0_publish = now
            if self.config.mode == "realtime" and self._last_tick0_publish and not self._warming_up:
                # Realtime does not wait for a command: the watchdog protects the start.
                self._begin_running()
            return
        if self.phase == "running" and self.realtime_stats is not None and not self._warming_up:
            self._warn_if_behind(now)
        if self.phase != "running" or (self.config.mode != "lockstep" and not self._warming_up):
            return
        if self._pending_parameter_call is not None:
            if now - self._pending_since > PARAMETER_CALL_TIMEOUT_S:
                future, change = self._pending_parameter_call
                self._pending_parameter_call = None
                self.stats["gait_changes_failed"] += 1
                self.get_logger().error(f"gait change at t = {change.t} s timed out")
                self._step_and_publish()
            return
        # After a missed tick (a controller died or stalls) pace at real time instead of the
        # long wait, so the watchdog engages after 50 ms of sim time, not after 25 long waits.
        # A late answer ends that pace (see _on_command) even under the watchdog: keeping it
        # while the watchdog damped left a restarted controllers process on a loaded machine
        # answering every tick 2-4 ms late, the sim stepping on each time, to the end of the run.
        limit = self.config.control_period if self._missed_tick else self.config.lockstep_timeout
        if now - self._awaiting_since > limit:
            self._missed_tick = True
            self.stats["lockstep_timeouts"] += 1
            self._log_throttled(
                "timeout",
                f"no joint_commands for t = {self.sim_time:.3f} s within {limit} s; stepping on",
            )
            self._step_and_publish()

    def _warn_if_behind(self, now: float) -> None:
        """Realtime: warn (at most once per window) when most ticks of the last window stepped
        on an old command: the controllers cannot keep up."""
        stats = self.realtime_stats
        since, steps, misses = self._behind_window
        if now - since < BEHIND_WINDOW_S:
            return
        new_steps, new_misses = stats.steps - steps, stats.deadline_misses - misses
        self._behind_window = (now, stats.steps, stats.deadline_misses)
        enough = new_steps >= 0.5 * BEHIND_WINDOW_S / self.config.control_period
        if enough and new_misses / new_steps > BEHIND_WARN_FRACTION:
            self.get_logger().warning(
                f"realtime: {new_misses} of the last {new_steps} ticks stepped before their "
                "command came in: the controllers cannot keep up with the wall clock on this "
                "machine (--mode lockstep runs them at their own pace)"
            )

    # ------------------------------------------------------------------ end
    def summary(self) -> dict:
        wall_start = self._wall_start or time.monotonic()
        wall_end = self._wall_end or time.monotonic()
        wall = max(wall_end - wall_start, 1e-9)
        lo, hi = self._base_height_range
        return {
            "mode": self.config.mode,
            "sim_time_s": round(self.sim_time, 6),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round(self.sim_time / wall, 3),
            "paced": self._paced_summary(wall_end),
            "fell": self.fell,
            "fall_time_s": self.fall_time,
            "base_height_min_m": lo if math.isfinite(lo) else None,
            "base_height_max_m": hi if math.isfinite(hi) else None,
            "watchdog_active_at_end": self._watchdog_active,
            "rejection_reasons": self.rejection_reasons,
            "config": asdict(self.config),
            **self.stats,
            "realtime": self.realtime_stats.summary() if self.realtime_stats else None,
        }

    def _paced_summary(self, wall_end: float) -> dict | None:
        """Realtime: the real-time factor from the end of the warm-up on, where the wall clock
        paced the ticks (``real_time_factor`` also counts the warm-up, stepped as fast as the
        nodes answer, so it can exceed 1). ``None`` in lockstep or before pacing began."""
        if self._paced_start is None:
            return None
        wall_start, sim_start = self._paced_start
        wall = max(wall_end - wall_start, 1e-9)
        return {
            "from_sim_time_s": round(sim_start, 6),
            "sim_time_s": round(self.sim_time - sim_start, 6),
            "wall_time_s": round(wall, 3),
            "real_time_factor": round((self.sim_time - sim_start) / wall, 3),
        }

    def _finish(self) -> None:
        if self.phase == "done":
            return
        self.phase = "done"
        self._wall_end = time.monotonic()
        if self._realtime_timer is not None:
            self._realtime_timer.cancel()
        if self.config.summary_path:
            path = Path(self.config.summary_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(self.summary(), indent=2))
        self.get_logger().info(
            f"run finished at t = {self.sim_time:.3f} s ({'fell' if self.fell else 'no fall'})"
        )
        self.done = True
        if not self.finished.done():
            self.finished.set_result(True)


def main(args: list[str] | None = None) -> None:
    run_node_process(
        [SimBridgeNode],
        args,
        stop=lambda nodes: nodes[0].done,
        announce=False,
        close=lambda node: node._finish(),  # writes the summary even when interrupted
    )


if __name__ == "__main__":
    main()
