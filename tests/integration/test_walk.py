"""The whole locomotion graph in one executor: Solo-12 trots on estimated state.

Each test builds the walk graph (estimator, gait, swing, stance MPC, sim bridge, recorder) in a
fresh rclpy context and runs a short lockstep scenario to its end, bounded by a deadline.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from solo_gait.node import GaitNode
from solo_gait.scheduler import period_in_force
from solo_msgs_py import topics
from solo_msgs_py.gait_plan import SOLVE_TIME_NOT_MEASURED, stance_forces_from_msg
from solo_msgs_py.robot import TORQUE_LIMIT_NM
from solo_msgs_py.spinning import make_executor
from solo_sim_bridge.node import _parameter_msg


def _write_scenario(path: Path, duration: float, vx: float) -> Path:
    path.write_text(
        f"duration: {duration}\ngait: trot\ncommands:\n"
        f"  - {{t: 0.0, vx: 0.0}}\n  - {{t: 0.3, vx: {vx}}}\nsensor_noise: true\n"
    )
    return path


def _read(path: Path, topic: str) -> list[tuple[int, object]]:
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            (msg.log_time, decoded)
            for _, _, msg, decoded in reader.iter_decoded_messages(topics=[topic])
        ]


def test_trot_moves_forward_on_estimated_state(run_walk_graph, tmp_path):
    scenario = _write_scenario(tmp_path / "trot.yaml", duration=2.0, vx=0.3)
    bridge = run_walk_graph(scenario, tmp_path / "trot.mcap")
    assert not bridge.fell
    assert bridge.stats["lockstep_timeouts"] == 0
    truth = _read(tmp_path / "trot.mcap", "/sim/ground_truth")
    x = np.array([m.pose.pose.position.x for _, m in truth])
    y = np.array([m.pose.pose.position.y for _, m in truth])
    z = np.array([m.pose.pose.position.z for _, m in truth])
    assert x[-1] > 0.25, f"moved only {x[-1]:.3f} m forward"
    assert abs(y[-1]) < 0.1
    assert z.min() > 0.2
    estimate = _read(tmp_path / "trot.mcap", "/state_estimate")
    assert len(estimate) == len(truth)
    est_z = np.array([m.pose.pose.position.z for _, m in estimate])
    np.testing.assert_allclose(est_z, z[: len(est_z)], atol=0.01)
    contacts = np.array([m.effort for _, m in _read(tmp_path / "trot.mcap", "/sim/foot_contacts")])
    # Feet really leave the ground: each foot is unloaded for a good part of the run.
    unloaded = (contacts < 1.0).mean(axis=0)
    assert np.all(unloaded > 0.2), f"fraction of time each foot is in the air: {unloaded}"


def test_a_plan_every_3rd_tick_serves_the_ticks_between(run_walk_graph, tmp_path):
    """The gait node plans every 6 ms (plan_period, as solo-launch sets it in lockstep); the
    swing, stance and estimator nodes answer every tick with the newest plan carried forward.
    The same trot with a plan every tick walks the same."""
    scenario = _write_scenario(tmp_path / "trot.yaml", duration=2.0, vx=0.3)
    speeds = {}
    for period in (0.006, 0.0):
        bag = tmp_path / f"plan_{period}.mcap"
        bridge = run_walk_graph(
            scenario, bag, gait_overrides=(Parameter("plan_period", value=period),)
        )
        assert not bridge.fell
        assert bridge.stats["lockstep_timeouts"] == 0
        plans = _read(bag, "/gait/plan")
        commands = _read(bag, "/joint_commands")
        assert len(_read(bag, "/state_estimate")) == len(commands) > 900  # every tick answered
        stamps_ms = [round(t / 1e6) for t, _ in plans]
        if period:
            assert stamps_ms[:3] == [0, 6, 12] and np.all(np.diff(stamps_ms) == 6)
            next_plan = [m.position[list(m.name).index("next_plan_in")] for _, m in plans]
            np.testing.assert_allclose(next_plan, 0.0059)
        else:
            assert np.all(np.diff(stamps_ms) == 2)
        x = np.array([m.pose.pose.position.x for _, m in _read(bag, "/sim/ground_truth")])
        speeds[period] = (x[-1] - x[-500]) / (499 * 0.002)  # the last second
    assert speeds[0.006] == pytest.approx(0.3, rel=0.1)
    assert speeds[0.006] == pytest.approx(speeds[0.0], abs=0.02)


def _every_message(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, serialized data) of every message, per topic, in the file's order."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def test_walk_is_deterministic_in_lockstep(run_walk_graph, tmp_path):
    """Two runs record the same bytes on every topic, the internal ones (gait plan, swing
    torques, stance forces) included."""
    scenario = _write_scenario(tmp_path / "trot.yaml", duration=0.8, vx=0.3)
    runs = []
    for k in range(2):
        bag = tmp_path / f"run{k}.mcap"
        run_walk_graph(scenario, bag)
        runs.append(_every_message(bag))
    assert len(runs[0]["/joint_states"]) > 300
    assert set(runs[0]) == set(runs[1])
    for topic in sorted(runs[0]):
        assert len(runs[0][topic]) == len(runs[1][topic]), topic
        assert runs[0][topic] == runs[1][topic], topic
    for name in ("swing/torques", "stance/forces", "joint_commands", "clock"):
        assert len(runs[0]["/" + name]) > 300, name
    assert len(runs[0]["/gait/plan"]) > 100  # one plan every 3rd tick
    # The one wall-clock figure, the stance computation time, is not recorded in lockstep.
    solve_times = {
        stance_forces_from_msg(deserialize_message(data, JointState)).solve_time_ms
        for _, data in runs[0]["/stance/forces"]
    }
    assert solve_times == {SOLVE_TIME_NOT_MEASURED}


@contextlib.contextmanager
def _gait_node_and_setter(ros_context, ros_spin_until):
    """A trotting gait node and ``set(name, value)``, which calls its set_parameters service
    and returns the result."""
    gait = GaitNode(context=ros_context, parameter_overrides=[Parameter("gait", value="trot")])
    client_node = Node("param_client", context=ros_context)
    client = client_node.create_client(SetParameters, f"{topics.GAIT_NODE}/set_parameters")
    executor = make_executor(context=ros_context)
    executor.add_node(gait)
    executor.add_node(client_node)

    def set_parameter(name, value):
        request = SetParameters.Request(parameters=[_parameter_msg(name, value)])
        future = client.call_async(request)
        assert ros_spin_until(executor, future.done, 10.0)
        return future.result().results[0]

    try:
        assert ros_spin_until(executor, client.service_is_ready, 10.0)
        yield gait, set_parameter
    finally:
        for node in (gait, client_node):
            executor.remove_node(node)
            node.destroy_node()


@pytest.mark.parametrize(
    ("name", "value", "accepted"),
    [
        ("duty_factor", 0.65, True),
        ("duty_factor", 1.5, False),
        ("step_period", 0.01, False),
        ("gait", "gallop", False),
        ("gait", "walk", True),
    ],
)
def test_gait_parameters_through_the_parameter_service(
    ros_context, ros_spin_until, name, value, accepted
):
    with _gait_node_and_setter(ros_context, ros_spin_until) as (gait, set_parameter):
        before = gait.planner.config
        result = set_parameter(name, value)
        assert result.successful is accepted
        if accepted:
            assert getattr(gait.planner.config, name) == value
            if name == "gait":  # a new template brings its nominal duty factor along
                assert gait.get_parameter("duty_factor").value == 0.75
        else:
            assert name in result.reason
            assert gait.planner.config == before
            assert gait.get_parameter(name).value == getattr(before, name)


def test_plan_period_is_fixed_at_start_up(ros_context, ros_spin_until):
    with _gait_node_and_setter(ros_context, ros_spin_until) as (gait, set_parameter):
        result = set_parameter("plan_period", 0.02)
        assert not result.successful and "plan_period" in result.reason
        assert gait.get_parameter("plan_period").value == 0.0


def test_a_step_period_too_short_to_swing_is_lengthened(ros_context, ros_spin_until):
    """A trot (duty factor 0.5) at 0.2 s would swing for 0.1 s, under min_swing_duration
    (0.15 s): the request is accepted and kept as asked, and the period in force (the gait
    state's, which the plan publishes) is lengthened to 0.3 s."""
    with _gait_node_and_setter(ros_context, ros_spin_until) as (gait, set_parameter):
        assert set_parameter("step_period", 0.2).successful
        assert gait.planner.config.step_period == pytest.approx(0.2)
        assert gait.get_parameter("step_period").value == pytest.approx(0.2)
        assert period_in_force(gait.planner.config, 0.5) == pytest.approx(0.3)


def test_trot_degrades_gracefully_with_5_percent_message_loss(run_walk_graph, tmp_path):
    """The bridge drops 5 % of the sensor ticks and 5 % of the commands (seeded): it still
    walks at the commanded speed, and lockstep never waits for a command that cannot come."""
    scenario = _write_scenario(tmp_path / "trot.yaml", duration=2.5, vx=0.3)
    bridge = run_walk_graph(
        scenario, tmp_path / "loss.mcap", bridge_overrides=(Parameter("message_loss", value=0.05),)
    )
    assert not bridge.fell
    assert bridge.stats["lockstep_timeouts"] == 0
    ticks = bridge.stats["ticks"]
    for dropped in (bridge.stats["sensor_ticks_dropped"], bridge.stats["commands_dropped"]):
        assert 0.02 * ticks < dropped < 0.09 * ticks
    truth = _read(tmp_path / "loss.mcap", "/sim/ground_truth")
    x = np.array([m.pose.pose.position.x for _, m in truth])
    speed = (x[-1] - x[-500]) / (499 * 0.002)  # the last second
    assert 0.3 * 0.85 < speed < 0.3 * 1.15


def test_trot_holds_with_commands_three_ticks_late(run_walk_graph, tmp_path):
    """Every command reaches the motors 6 ms late (the bridge's command_delay_ticks), as over a
    slow transport. The adaptation's change box (AdaptiveConfig.max_change_ratio) keeps the
    inertia estimates from drifting under the delay: without it this trot fell at 1.5-1.7 s."""
    scenario = _write_scenario(tmp_path / "trot.yaml", duration=3.0, vx=0.3)
    bridge = run_walk_graph(
        scenario,
        tmp_path / "delay.mcap",
        bridge_overrides=(Parameter("command_delay_ticks", value=3),),
    )
    assert not bridge.fell
    truth = _read(tmp_path / "delay.mcap", "/sim/ground_truth")
    x = np.array([m.pose.pose.position.x for _, m in truth])
    speed = (x[-1] - x[-500]) / (499 * 0.002)  # the last second
    assert 0.3 * 0.85 < speed < 0.3 * 1.15


def test_top_speed_1_5_m_s_without_a_fall(run_walk_graph, tmp_path):
    """The walking issue's moonshot, shortened: 1.0 m/s, then 1.5 m/s from 2.5 s."""
    scenario = tmp_path / "top_speed.yaml"
    scenario.write_text(
        "duration: 5.0\ngait: trot\ncommands:\n  - {t: 0.0, vx: 0.0}\n"
        "  - {t: 0.5, vx: 1.0}\n  - {t: 2.5, vx: 1.5}\nsensor_noise: true\n"
    )
    bridge = run_walk_graph(scenario, tmp_path / "top_speed.mcap")
    assert not bridge.fell
    truth = _read(tmp_path / "top_speed.mcap", "/sim/ground_truth")
    x = np.array([m.pose.pose.position.x for _, m in truth])
    speed = (x[-1] - x[-750]) / (749 * 0.002)  # the last 1.5 s
    assert 1.5 * 0.85 < speed < 1.5 * 1.15, speed
    # The MPC plans within the motors' torque (stance.mpc_torque_limits): 2 % of the ticks
    # have a joint at the limit here, 18 % when the MPC knows only its 25 N normal bound.
    efforts = np.array([m.effort for _, m in _read(tmp_path / "top_speed.mcap", "/joint_commands")])
    at_limit = np.any(np.abs(efforts) >= TORQUE_LIMIT_NM - 1e-9, axis=1).mean()
    assert at_limit < 0.08, at_limit
