"""Process layouts: the walking controllers in one process command exactly what one process per
node commands (lockstep), and the summary says which layout ran. Also: the scenario's cmd_vel
set point in force is sent again every 0.1 s of sim time (what a restarted gait node needs)."""

from __future__ import annotations

import json
import subprocess
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from solo_sim_bridge.node import CMD_VEL_REPEAT_S

SCENARIO = "duration: 1.5\ngait: trot\ncommands:\n  - {t: 0.0, vx: 0.0}\n  - {t: 0.3, vx: 0.3}\n"
TICKS = 750  # 1.5 s of 2 ms ticks: the answer to the final state may miss the recording


def _cmd_vel(bag) -> list[tuple[float, float]]:
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            (msg.log_time / 1e9, twist.linear.x)
            for _, _, msg, twist in reader.iter_decoded_messages(topics=["/cmd_vel"])
        ]


def _run(tmp_path, layout: str, domain_id: int) -> tuple[dict, list[tuple[int, bytes]]]:
    scenario = tmp_path / "trot.yaml"
    scenario.write_text(SCENARIO)
    bag, summary = tmp_path / f"{layout}.mcap", tmp_path / f"{layout}.json"
    proc = subprocess.run(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--layout", layout, "--record", str(bag), "--summary-json", str(summary),
            "--domain-id", str(domain_id), "--log-dir", str(tmp_path / f"logs-{layout}"),
        ],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    with open(bag, "rb") as f:
        # Decoded, not the CDR bytes: the serializer leaves its alignment padding uninitialised,
        # so two identical messages can differ there (seen under load, at the first command).
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        commands = [
            (
                msg.log_time,
                cmd.header.stamp.sec,
                cmd.header.stamp.nanosec,
                tuple(cmd.name),
                tuple(cmd.position),
                tuple(cmd.velocity),
                tuple(cmd.effort),
            )
            for _, _, msg, cmd in reader.iter_decoded_messages(topics=["/joint_commands"])
        ]
    return json.loads(summary.read_text()), commands


def test_controllers_in_one_process_command_what_one_process_per_node_does(
    tmp_path, free_domain_id
):
    per_node, per_node_commands = _run(tmp_path, "nodes", free_domain_id)
    grouped, grouped_commands = _run(tmp_path, "controllers", free_domain_id)
    assert per_node["layout"] == "nodes" and grouped["layout"] == "controllers"
    assert {"state_estimator", "gait_scheduler", "swing_controller"} <= set(per_node["nodes"])
    assert set(grouped["nodes"]) == {"controllers", "recorder", "sim_bridge"}
    assert "controllers" in grouped["resources"]
    assert not per_node["bridge"]["fell"] and not grouped["bridge"]["fell"]
    assert len(per_node_commands) >= TICKS and len(grouped_commands) >= TICKS
    assert grouped_commands[:TICKS] == per_node_commands[:TICKS]  # stamps and every value

    sent = _cmd_vel(tmp_path / "nodes.mcap")  # (receive time, vx): 0.0 from t 0, 0.3 from 0.3
    assert 1.5 / CMD_VEL_REPEAT_S - 2 <= len(sent) <= 1.5 / CMD_VEL_REPEAT_S + 2
    assert {vx for _, vx in sent[:2]} == {0.0} and {vx for _, vx in sent[-5:]} == {0.3}
