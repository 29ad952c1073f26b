"""The foundation graph over real DDS, in one process: sim bridge + standing controller + recorder.

Each test builds its nodes in a fresh rclpy Context on its own domain (``ros_context``), spins an
EventsExecutor with ``spin_once`` until the bridge reports the run done (bounded by a deadline)
and tears everything down in ``finally``. Runs are short (0.4-2 s of sim time).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import pytest
import rclpy
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from solo_mpc.node import StanceNode
from solo_mpc.standing import StandingController
from solo_msgs_py import convert, topics
from solo_msgs_py.qos import CLOCK_QOS, CONTROL_QOS
from solo_msgs_py.robot import JOINT_NAMES, TORQUE_LIMIT_NM
from solo_msgs_py.spinning import make_executor
from solo_sim_bridge.node import SimBridgeNode
from solo_sim_bridge.recorder import RecorderNode

RUN_DEADLINE_S = 60.0  # s wall: longest a run may take before the test fails
DRAIN_S = 0.3  # s wall: keep spinning after the run so the last messages reach the recorder
TICK_NS = 2_000_000  # ns: the bridge's default control period
HEIGHT_TOLERANCE_M = 0.015  # m: a standing base stays within this of its start height
SIM_TOPICS = (
    "/clock",
    "/joint_states",
    "/imu",
    "/sim/ground_truth",
    "/sim/foot_contacts",
    "/joint_commands",
)
WATCHDOG_ANSWER_S = 0.2  # s sim: the test node answers ticks until then, then falls silent
WATCHDOG_DAMPING = 0.2  # Nm s/rad, the bridge default


def _scenario(tmp_path: Path, duration: float, extra: str = "") -> Path:
    path = tmp_path / f"stand_{duration:g}.yaml"
    path.write_text(f"duration: {duration}\ngait: stand\n{extra}")
    return path


def _bridge(
    context: Context, scenario: Path, expected: str, lockstep_timeout: float = 2.0
) -> SimBridgeNode:
    return SimBridgeNode(
        context=context,
        parameter_overrides=[
            Parameter("scenario_path", value=str(scenario)),
            Parameter("expected_nodes", value=expected),
            Parameter("lockstep_timeout", value=lockstep_timeout),
            Parameter("startup_timeout", value=RUN_DEADLINE_S / 2),
        ],
    )


def _run(
    context: Context,
    nodes: Iterable[Node],
    bridge: SimBridgeNode,
    spin_until: Callable,
    deadline_s: float = RUN_DEADLINE_S,
) -> None:
    """Spin ``nodes`` until the bridge is done (or the deadline), then drain; asserts done."""
    executor = make_executor(context=context)
    try:
        for node in nodes:
            executor.add_node(node)
        finished = spin_until(executor, lambda: bridge.done, deadline_s)
        spin_until(executor, lambda: False, DRAIN_S)
    finally:
        executor.shutdown()
    assert finished, f"the run did not finish within {deadline_s} s: {bridge.summary()}"


def _destroy(nodes: Iterable[Node | None]) -> None:
    for node in nodes:
        if node is None:
            continue
        if isinstance(node, RecorderNode):
            node.close()
        node.destroy_node()


def _read_bag(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of the recording, decoded by the official MCAP ROS 2 decoder."""
    out: dict[str, list[tuple[int, object]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _stamp(msg: object) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


# --------------------------------------------------------------------------- the stand run
def test_robot_stands_and_everything_is_recorded(
    ros_context: Context, tmp_path: Path, ros_spin_until
) -> None:
    duration = 2.0
    bag = tmp_path / "stand.mcap"
    nodes: list[Node] = []
    try:
        nodes.append(StanceNode(context=ros_context))
        nodes.append(RecorderNode(path=str(bag), context=ros_context))
        bridge = _bridge(ros_context, _scenario(tmp_path, duration), "stance_controller,recorder")
        nodes.append(bridge)
        _run(ros_context, nodes, bridge, ros_spin_until)
        nodes[1].close()
        summary = bridge.summary()
        # The standing controller computes no forces: it offers no /stance/forces, which the
        # recorder would otherwise take for a stalled topic and subscribe to again and again.
        forces_writers = nodes[0].count_publishers("/stance/forces")
        resubscriptions = nodes[1].resubscriptions
    finally:
        _destroy(nodes)

    assert forces_writers == 0
    assert resubscriptions == 0
    n_ticks = round(duration * 1e9 / TICK_NS)
    assert summary["ticks"] == n_ticks
    assert summary["sim_time_s"] == pytest.approx(duration)
    assert not summary["fell"]
    assert summary["commands_rejected"] == 0
    assert summary["lockstep_timeouts"] == 0
    assert summary["watchdog_activations"] == 0

    messages = _read_bag(bag)
    for topic in SIM_TOPICS:
        assert messages.get(topic), f"{topic} missing from the recording"

    # Standing: the true base height stays within 1.5 cm of its start for the whole run.
    truth = messages["/sim/ground_truth"]
    z = np.array([m.pose.pose.position.z for _, m in truth])
    assert truth[-1][0] == round(duration * 1e9)  # the recording covers the whole run
    assert np.max(np.abs(z - z[0])) < HEIGHT_TOLERANCE_M, (z.min(), z.max())

    # joint_states at every tick (500 Hz of sim time), log time = header stamp.
    joint_states = messages["/joint_states"]
    stamps = np.array([_stamp(m) for _, m in joint_states])
    np.testing.assert_array_equal(stamps, [t for t, _ in joint_states])
    assert np.all(np.diff(stamps) == TICK_NS), "joint_states has a gap or a duplicate"
    rate_hz = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / 1e9)
    assert rate_hz >= 500.0 and stamps[-1] - stamps[0] >= (duration - 2 * TICK_NS / 1e9) * 1e9
    assert all(list(m.name) == list(JOINT_NAMES) for _, m in joint_states)

    # Every command the motors saw: 12 finite torques within the limit, one per tick.
    commands = messages["/joint_commands"]
    efforts = np.array([m.effort for _, m in commands])
    assert efforts.shape == (len(commands), 12) and len(commands) >= n_ticks
    assert np.all(np.isfinite(efforts))
    assert np.max(np.abs(efforts)) <= TORQUE_LIMIT_NM
    assert len({_stamp(m) for _, m in commands}) == len(commands)


# --------------------------------------------------------------------------- bad commands
class BadCommander(Node):
    """Publishes malformed joint_commands (NaN, 11 values, wrong names) stamped with the latest
    sim time, from a wall-clock timer that races the real controller."""

    PERIOD_S = 0.004  # s wall

    def __init__(self, **kwargs) -> None:
        super().__init__("bad_commander", **kwargs)
        self._pub = self.create_publisher(JointState, topics.JOINT_COMMANDS.name, CONTROL_QOS)
        self.create_subscription(Clock, topics.CLOCK.name, self._on_clock, CLOCK_QOS)
        self._stamp_ns = 0
        self.sent = 0
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.PERIOD_S, self._publish_bad, clock=steady)

    def _on_clock(self, msg: Clock) -> None:
        self._stamp_ns = convert.stamp_ns_of(msg.clock)

    def _publish_bad(self) -> None:
        msg = JointState()
        msg.header.stamp = convert.time_msg(self._stamp_ns)
        kind = self.sent % 3
        if kind == 0:
            msg.name = list(JOINT_NAMES)
            msg.effort = [0.0] * 5 + [float("nan")] + [0.0] * 6
        elif kind == 1:
            msg.name = list(JOINT_NAMES[:11])
            msg.effort = [2.0] * 11
        else:
            msg.name = ["FL_HAA"] * 12
            msg.effort = [2.0] * 12
        self._pub.publish(msg)
        self.sent += 1


def test_bad_commands_are_rejected_and_the_robot_keeps_standing(
    ros_context: Context, tmp_path: Path, ros_spin_until
) -> None:
    nodes: list[Node] = []
    try:
        nodes.append(StanceNode(context=ros_context))
        bad = BadCommander(context=ros_context)
        nodes.append(bad)
        bridge = _bridge(ros_context, _scenario(tmp_path, 1.0), "stance_controller,bad_commander")
        nodes.append(bridge)
        _run(ros_context, nodes, bridge, ros_spin_until)
        summary = bridge.summary()
    finally:
        _destroy(nodes)

    assert bad.sent > 30
    assert summary["commands_rejected"] > 0
    reasons = " | ".join(summary["rejection_reasons"])
    assert "joint_commands.effort: value 5 is not finite" in reasons
    assert "joint_commands.name" in reasons
    assert not summary["fell"]
    assert summary["watchdog_activations"] == 0
    assert summary["commands_accepted"] >= summary["ticks"]
    assert summary["base_height_max_m"] - summary["base_height_min_m"] < HEIGHT_TOLERANCE_M


# --------------------------------------------------------------------------- watchdog
class TickAnswerer(Node):
    """Answers each joint_states tick with standing torques until ``answer_until_ns``, then
    stays silent; keeps every joint_states it sees."""

    def __init__(self, answer_until_ns: int, **kwargs) -> None:
        super().__init__("tick_answerer", **kwargs)
        self._until = answer_until_ns
        self._standing = StandingController()
        self._pub = self.create_publisher(JointState, topics.JOINT_COMMANDS.name, CONTROL_QOS)
        self.create_subscription(JointState, topics.JOINT_STATES.name, self._on_joints, CONTROL_QOS)
        self.states: dict[int, convert.JointArrays] = {}
        self.answered = 0

    def _on_joints(self, msg: JointState) -> None:
        state = convert.joint_state_from_msg(msg)
        self.states[state.stamp_ns] = state
        if state.stamp_ns < self._until:
            tau = self._standing.torques(state.position, state.velocity)
            self._pub.publish(convert.joint_command_to_msg(state.stamp_ns, tau))
            self.answered += 1


def test_watchdog_damps_the_joints_when_commands_stop(
    ros_context: Context, tmp_path: Path, ros_spin_until
) -> None:
    until_ns = round(WATCHDOG_ANSWER_S * 1e9)
    nodes: list[Node] = []
    try:
        answerer = TickAnswerer(until_ns, context=ros_context)
        nodes.append(answerer)
        # A short lockstep timeout: the 25 silent ticks before the watchdog cost ~25 x 20 ms.
        bridge = _bridge(
            ros_context, _scenario(tmp_path, 0.4), "tick_answerer", lockstep_timeout=0.02
        )
        nodes.append(bridge)
        _run(ros_context, nodes, bridge, ros_spin_until)
        summary = bridge.summary()
    finally:
        _destroy(nodes)

    last_answered = until_ns // TICK_NS - 1  # tick 99 at t = 0.198 s
    assert answerer.answered >= last_answered + 1
    assert summary["watchdog_activations"] == 1
    assert summary["watchdog_active_at_end"]
    assert summary["lockstep_timeouts"] > 25

    ticks = sorted(answerer.states)
    by_tick = {t // TICK_NS: answerer.states[t] for t in ticks}
    assert set(range(last_answered, 200)) <= set(by_tick)
    # The effort reported at tick k+1 is the torque applied over the step k -> k+1.
    held = by_tick[last_answered + 1].effort
    damped_from = None
    for k in range(last_answered + 1, 200):
        applied = by_tick[k + 1].effort
        if damped_from is None and not np.allclose(applied, held, atol=1e-12):
            damped_from = k
        if damped_from is not None:
            expected = np.clip(
                -WATCHDOG_DAMPING * by_tick[k].velocity, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM
            )
            np.testing.assert_allclose(applied, expected, atol=1e-9, err_msg=f"tick {k}")
    # The watchdog engaged 0.05 s (25 ticks) after the last valid command, give or take a tick.
    assert damped_from is not None and abs(damped_from - (last_answered + 26)) <= 1, damped_from
    late = np.array([by_tick[k].effort for k in range(damped_from + 1, 200)])
    assert np.max(np.abs(late)) > 1e-3, "damping torques are all ~0: the check proves nothing"


# --------------------------------------------------------------------------- determinism
def _noisy_run(context: Context, tmp_path: Path, name: str, spin_until: Callable) -> Path:
    bag = tmp_path / f"{name}.mcap"
    nodes: list[Node] = []
    try:
        nodes.append(StanceNode(context=context))
        nodes.append(RecorderNode(path=str(bag), context=context))
        scenario = _scenario(tmp_path, 1.0, "sensor_noise: true\nseed: 3\n")
        bridge = _bridge(context, scenario, "stance_controller,recorder")
        nodes.append(bridge)
        _run(context, nodes, bridge, spin_until)
        assert bridge.summary()["lockstep_timeouts"] == 0
    finally:
        _destroy(nodes)
    return bag


def _joint_arrays(bag: Path, topic: str, fields: tuple[str, ...]) -> dict[str, np.ndarray]:
    msgs = _read_bag(bag)[topic]
    out = {f: np.array([getattr(m, f) for _, m in msgs]) for f in fields}
    out["stamp"] = np.array([_stamp(m) for _, m in msgs])
    return out


def test_two_lockstep_runs_are_identical(
    ros_context: Context, tmp_path: Path, ros_spin_until
) -> None:
    first = _noisy_run(ros_context, tmp_path, "first", ros_spin_until)
    ros_context.try_shutdown()
    second_context = Context()
    rclpy.init(context=second_context)
    try:
        second = _noisy_run(second_context, tmp_path, "second", ros_spin_until)
    finally:
        second_context.try_shutdown()

    fields = ("position", "velocity", "effort")
    a = _joint_arrays(first, "/joint_states", fields)
    b = _joint_arrays(second, "/joint_states", fields)
    assert len(a["stamp"]) >= 500
    for key in ("stamp", *fields):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # Noise is on: positions jitter from tick to tick by about the encoder noise (1e-3 rad).
    assert np.std(np.diff(a["position"], axis=0)) > 3e-4
    # The commands of every tick that was stepped (the answer to the final state may or may not
    # reach the recorder before it closes) are identical too.
    ca = _joint_arrays(first, "/joint_commands", ("effort",))
    cb = _joint_arrays(second, "/joint_commands", ("effort",))
    n = round(1.0 * 1e9 / TICK_NS)
    np.testing.assert_array_equal(ca["stamp"][:n], cb["stamp"][:n])
    np.testing.assert_array_equal(ca["effort"][:n], cb["effort"][:n])
