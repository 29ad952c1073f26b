"""Supervision: a controller process killed mid-run is restarted, and the robot recovers.

``solo-launch`` runs the walk graph one process per node on a stand scenario. Once the run is
going, the stance controller (owner of ``joint_commands``) is killed with SIGKILL. The sim
bridge's watchdog damps the joints (the robot sits down), the launcher restarts the node, and
the stance MPC stands the robot up again.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from solo_msgs_py.qos import CLOCK_QOS

RUN_TIMEOUT_S = 240.0  # s wall for the whole launch on a loaded machine
START_TIMEOUT_S = 90.0  # s wall until the simulation runs


def _children_running(parent: int, module: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(stat[1]) == parent and module.encode() in cmdline:
            pids.append(int(entry.name))
    return pids


def _wait_for(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


SCENARIOS = {
    "stand": "duration: 6.0\ngait: stand\n",
    # 9 s: room for a restarted node that DDS left unmatched to be restarted once more.
    "trot": "duration: 9.0\ngait: trot\ncommands:\n  - {t: 0.0, vx: 0.0}\n  - {t: 0.3, vx: 0.3}\n",
}


def _log_tails(logs: Path, lines: int = 6) -> str:
    """The last lines of every node log of a run, for a failure message."""
    return "\n".join(
        f"--- {log.name}\n" + "\n".join(log.read_text().splitlines()[-lines:])
        for log in sorted(logs.glob("*.log"))
    )


@pytest.mark.parametrize(
    ("gait", "module", "node", "layout"),
    [
        ("stand", "solo_mpc.node", "stance_controller", "nodes"),
        ("trot", "solo_mpc.node", "stance_controller", "nodes"),
        ("trot", "solo_estimator.node", "state_estimator", "nodes"),
        ("trot", "solo_swing.node", "swing_controller", "nodes"),
        # The four controllers in one process (the realtime default) go down and come back
        # together.
        ("trot", "solo_sim_bridge.controllers", "controllers", "controllers"),
    ],
)
def test_killed_node_is_restarted_and_the_robot_recovers(tmp_path, gait, module, node, layout):
    scenario = tmp_path / f"{gait}.yaml"
    scenario.write_text(SCENARIOS[gait])
    logs, bag, summary = tmp_path / "logs", tmp_path / "run.mcap", tmp_path / "summary.json"
    launch = subprocess.Popen(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--record", str(bag), "--summary-json", str(summary), "--log-dir", str(logs),
            "--layout", layout,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )  # fmt: skip
    try:
        bridge_log = logs / "sim_bridge.log"
        assert _wait_for(
            lambda: bridge_log.exists() and "simulation running" in bridge_log.read_text(),
            START_TIMEOUT_S,
        ), "the simulation never started"
        time.sleep(2.0)  # let it stand for a while
        victims = _children_running(launch.pid, module)
        assert len(victims) == 1
        os.kill(victims[0], signal.SIGKILL)
        output, _ = launch.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        if launch.poll() is None:
            launch.kill()
    assert launch.returncode == 0, output
    result = json.loads(summary.read_text())
    faults = result["nodes"]["faults"]
    assert {"node": node, "exit_code": -9} == {k: faults[0][k] for k in ("node", "exit_code")}
    assert any(f.get("restarted") for f in faults)
    # The outage reached the driver: ticks went by without a command. Whether it lasted the
    # watchdog's 50 ms depends on how fast the process came back.
    assert result["bridge"]["lockstep_timeouts"] >= 1
    assert not result["bridge"]["fell"]
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        truth = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/sim/ground_truth"])]
    z = np.array([m.pose.pose.position.z for m in truth])
    quat = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y] for m in truth])
    tilt = np.arccos(np.clip(1.0 - 2.0 * (quat**2).sum(axis=1), -1.0, 1.0))
    assert tilt.max() < np.pi / 4, "the robot tipped over"
    assert z[-100:].min() > 0.22, "the robot did not stand up again"
    if gait == "trot":
        x = np.array([m.pose.pose.position.x for m in truth])
        speed = (x[-1] - x[-1000]) / (999 * 0.002)  # the last 2 s of sim, ticks of 2 ms
        assert speed > 0.2, (
            f"walking at {speed:.3f} m/s after the recovery, commanded 0.3; faults {faults}\n"
            + _log_tails(logs)
        )


def test_recorder_killed_mid_run_keeps_its_file_and_a_new_one_continues(tmp_path):
    """SIGKILL on the recorder process: the partial MCAP stays readable with the official
    reader up to its last chunk, and the restarted recorder goes on in ``run.1.mcap``."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader

    scenario = tmp_path / "stand.yaml"
    scenario.write_text("duration: 16.0\ngait: stand\n")  # time for the restart to record
    logs, bag, summary = tmp_path / "logs", tmp_path / "run.mcap", tmp_path / "summary.json"
    launch = subprocess.Popen(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--graph", "stand", "--record", str(bag), "--summary-json", str(summary),
            "--log-dir", str(logs),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )  # fmt: skip
    try:
        bridge_log = logs / "sim_bridge.log"
        assert _wait_for(
            lambda: bridge_log.exists() and "simulation running" in bridge_log.read_text(),
            START_TIMEOUT_S,
        ), "the simulation never started"
        time.sleep(5.0)  # mid-run
        victims = _children_running(launch.pid, "solo_sim_bridge.recorder")
        assert len(victims) == 1
        os.kill(victims[0], signal.SIGKILL)
        output, _ = launch.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        if launch.poll() is None:
            launch.kill()
    assert launch.returncode == 0, output
    result = json.loads(summary.read_text())
    kill = next(
        f for f in result["nodes"]["faults"] if f["node"] == "recorder" and "exit_code" in f
    )
    assert kill["exit_code"] == -9
    # The launcher notices the death up to one poll later, so this counts a few clocks that
    # came after the kill: a bound on the loss from above.
    clocks_before_kill = int(kill["sim_time_s"] / 0.002) + 1

    partial_clocks = set()
    with open(bag, "rb") as f:
        # The official reader in streaming mode (a killed file has no footer or summary, so the
        # seeking reader cannot open it); file order, so nothing waits for the end to sort.
        try:
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == "/clock":
                    partial_clocks.add(message.log_time)
        except McapError:
            pass  # EndOfFile: the cut at the end of the killed file
    assert len(partial_clocks) >= 0.9 * clocks_before_kill, (
        len(partial_clocks),
        clocks_before_kill,
    )

    # The run goes on in run.1.mcap, or in a later file if the launcher had to restart a
    # recorder that DDS never matched with the sim bridge (the fault list then says so).
    continued = sorted(tmp_path.glob("run.*.mcap"))
    assert continued and continued[0].name == "run.1.mcap"
    clocks, counts = [], []
    for path in continued:
        with open(path, "rb") as f:
            reader = make_reader(f)
            counts.append(reader.get_summary().statistics.message_count)
            in_file = [m.log_time for _, _, m in reader.iter_messages(topics=["/clock"])]
            assert len(set(in_file)) == len(in_file), f"a clock recorded twice in {path.name}"
            clocks += in_file
    deaf = [f for f in result["nodes"]["faults"] if "heard no clock" in f.get("reason", "")]
    assert len(continued) <= 1 + len(deaf)
    # Only a recorder restarted for hearing nothing may leave an empty (but complete) file
    # (seen on a slow machine: run.1.mcap empty, the run went on in run.2.mcap); the last
    # file always holds the rest of the run.
    assert counts.count(0) <= len(deaf), (counts, deaf)
    assert counts[-1] > 0, counts
    # The restarted recorder starts with the writers' history (CLOCK_QOS.depth clocks, 1 s of
    # sim time): it may overlap the killed file, by the very same samples, and fill in what the
    # kill cut off; it holds nothing older.
    history_s = CLOCK_QOS.depth * 0.002
    assert clocks and min(clocks) / 1e9 >= kill["sim_time_s"] - history_s - 1e-9
    overlap = [c for c in clocks if c <= max(partial_clocks)]
    assert set(overlap) <= partial_clocks, "history holds samples the killed file did not"
