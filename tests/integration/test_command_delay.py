"""The bridge's ``command_delay_ticks`` test option delivers each command exactly that late.

It is how the controllers' latency tolerance is measured deterministically (README, Speed):
the torque the bridge reports applied over tick k -> k+1 (``joint_states`` of tick k+1) is the
command computed for tick k - d.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.parameter import Parameter

from solo_sim_bridge.node import SimBridgeNode

PERIOD_NS = 2_000_000


def _efforts(bag, topic):
    out = {}
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, message, msg in reader.iter_decoded_messages(topics=[topic]):
            out[round(message.log_time / PERIOD_NS)] = np.array(msg.effort)
    return out


@pytest.mark.parametrize("delay", [0, 3])
def test_commands_reach_the_motors_delay_ticks_late(tmp_path, free_domain_id, delay):
    scenario, params, bag = tmp_path / "s.yaml", tmp_path / "p.yaml", tmp_path / "run.mcap"
    scenario.write_text("duration: 0.6\ngait: stand\n")
    params.write_text(f"sim_bridge: {{ros__parameters: {{command_delay_ticks: {delay}}}}}\n")
    proc = subprocess.run(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--graph", "stand", "--single-process", "--params", str(params), "--record", str(bag),
            "--domain-id", str(free_domain_id), "--log-dir", str(tmp_path / "logs"),
        ],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    applied = _efforts(bag, "/joint_states")
    commanded = _efforts(bag, "/joint_commands")
    ticks = range(20, 250)
    assert max(np.abs(applied[k + 1] - commanded[k - delay]).max() for k in ticks) == 0.0
    # and not any other lag: the standing torques change a little every tick
    other = delay + 1
    assert max(np.abs(applied[k + 1] - commanded[k - other]).max() for k in ticks) > 0.0


def test_late_commands_arrive_up_to_max_ticks_late_and_never_out_of_order(tmp_path, free_domain_id):
    """``late_command_fraction``: the motors get the newest command that has come; a late one
    never overrides a newer one that came before it."""
    scenario, params, bag = tmp_path / "s.yaml", tmp_path / "p.yaml", tmp_path / "run.mcap"
    scenario.write_text("duration: 0.6\ngait: stand\n")
    params.write_text(
        "sim_bridge: {ros__parameters: {late_command_fraction: 0.5, late_command_max_ticks: 3}}\n"
    )
    proc = subprocess.run(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--graph", "stand", "--single-process", "--params", str(params), "--record", str(bag),
            "--domain-id", str(free_domain_id), "--log-dir", str(tmp_path / "logs"),
        ],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    applied = _efforts(bag, "/joint_states")
    commanded = _efforts(bag, "/joint_commands")
    ticks = range(20, 250)
    lags = []
    for k in ticks:
        matches = [lag for lag in range(0, 8) if np.array_equal(applied[k + 1], commanded[k - lag])]
        assert len(matches) == 1, f"tick {k}: applied torque matches lags {matches}"
        lags.append(matches[0])
    assert max(lags) <= 3  # command k - 3 has come by tick k at the latest
    sources = [k - lag for k, lag in zip(ticks, lags, strict=True)]
    assert all(b >= a for a, b in zip(sources, sources[1:], strict=False)), "out of order"
    on_time = lags.count(0) / len(lags)
    assert 0.3 < on_time < 0.7, f"{on_time:.0%} on time, half expected"


def test_a_mid_tick_arrival_holds_the_previous_command_until_then(ros_context):
    """``command_arrival_s``: each tick's physics steps run the command before for that long,
    then the tick's own (the realtime graph's timing, reproduced in lockstep)."""
    bridge = SimBridgeNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("control_period", value=0.006),
            Parameter("command_arrival_s", value=0.004),
        ],
    )
    try:
        calls = []
        real_step = bridge.sim.step
        bridge.sim.step = lambda torques, n: (calls.append((torques[0], n)), real_step(torques, n))
        for value in (0.1, 0.2, 0.3):
            bridge._accept(np.full(12, value))
            bridge._step_and_publish()
        assert calls == [(0.1, 6), (0.1, 4), (0.2, 2), (0.2, 4), (0.3, 2)]
    finally:
        bridge.destroy_node()


@pytest.mark.parametrize(("behind_ticks", "stepped", "skipped"), [(8, 8, 0), (9, 1, 8)])
def test_a_realtime_bridge_catches_up_at_most_50_ms(ros_context, behind_ticks, stepped, skipped):
    """At 6 ms ticks: 8 ticks (48 ms) behind are caught up, 9 (54 ms) are given up, counted."""
    bridge = SimBridgeNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("mode", value="realtime"),
            Parameter("control_period", value=0.006),
        ],
    )
    try:
        steps = []

        def step() -> None:
            steps.append(bridge.tick)
            bridge.tick += 1

        bridge._step_and_publish = step
        bridge._send_gait_changes = lambda: None
        bridge.phase = "running"
        bridge._realtime_origin = time.monotonic() - (behind_ticks + 0.5) * 0.006
        bridge._realtime_tick()
        assert len(steps) == stepped
        assert bridge.realtime_stats.skipped_ticks == skipped
    finally:
        bridge.destroy_node()


@pytest.mark.parametrize("watchdog_active", [False, True])
def test_a_late_answer_after_a_missed_tick_brings_back_the_lockstep_wait(
    ros_context, watchdog_active
):
    """After a missed tick the bridge paces at one control period per tick; a command for a
    tick already stepped on (a restarted controller, slower than that pace) ends it, so the
    next tick waits for its command again instead of stepping on every 2 ms to the end. Also
    while the watchdog damps the joints: the outage that engaged it is what the restart ends
    (seen: with the watchdog keeping the pace, a restarted controllers process on a loaded
    machine never got a command in on time and the robot fell)."""
    from solo_msgs_py import convert

    bridge = SimBridgeNode(context=ros_context)
    try:
        steps = []
        bridge._step_and_publish = lambda: steps.append(bridge.tick)
        bridge._send_gait_changes = lambda: None
        bridge.phase, bridge.tick = "running", 10
        bridge._missed_tick = True
        bridge._watchdog_active = watchdog_active
        bridge._awaiting_since = time.monotonic() - 0.005  # 5 ms: past the degraded pace
        bridge._supervise()
        assert steps == [10]  # degraded: stepped on after one control period
        bridge._missed_tick = True
        stale = bridge.stats["commands_stale"]
        bridge._on_command(convert.joint_command_to_cdr(7 * PERIOD_NS, np.zeros(12)))
        assert bridge.stats["commands_stale"] == stale + 1
        assert not bridge._missed_tick
        bridge._awaiting_since = time.monotonic() - 0.005
        bridge._supervise()
        assert steps == [10]  # waits again, up to lockstep_timeout
    finally:
        bridge.destroy_node()
