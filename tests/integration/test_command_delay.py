"""The bridge's ``command_delay_ticks`` test option delivers each command exactly that late.

It is how the controllers' latency tolerance is measured deterministically (README, Speed):
the torque the bridge reports applied over tick k -> k+1 (``joint_states`` of tick k+1) is the
command computed for tick k - d.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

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
