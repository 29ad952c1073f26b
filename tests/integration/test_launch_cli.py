"""solo-launch as a user runs it: a subprocess on a short stand scenario, multi- and
single-process, plus its error path (a bad scenario exits 2 naming the key) and ``--help``.

The subprocess inherits the test's own ROS_DOMAIN_ID through ``--domain-id``, so parallel test
sessions on this machine do not see each other.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

LAUNCH = [sys.executable, "-m", "solo_sim_bridge.launch"]
RUN_TIMEOUT_S = 30.0  # s wall per subprocess
DURATION_S = 1.5  # s sim
CONTROL_RATE_HZ = 500.0  # Hz of sim time
SIM_TOPICS = (
    "/clock",
    "/joint_states",
    "/imu",
    "/sim/ground_truth",
    "/sim/foot_contacts",
    "/joint_commands",
)


def _launch(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        LAUNCH + args,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        cwd=cwd,
        stdin=subprocess.DEVNULL,
    )


@pytest.fixture
def stand_scenario(tmp_path: Path) -> Path:
    path = tmp_path / "stand.yaml"
    path.write_text(f"duration: {DURATION_S}\ngait: stand\n")
    return path


@pytest.mark.parametrize("single_process", [False, True], ids=["multi", "single"])
def test_launch_stands_and_records(
    free_domain_id: int, stand_scenario: Path, tmp_path: Path, single_process: bool
) -> None:
    bag = tmp_path / "run.mcap"
    summary_path = tmp_path / "summary.json"
    args = [
        "--scenario",
        str(stand_scenario),
        "--record",
        str(bag),
        "--summary-json",
        str(summary_path),
        "--domain-id",
        str(free_domain_id),
        "--log-dir",
        str(tmp_path / "logs"),
        "--graph",
        "stand",  # the foundation graph: sim bridge + standing controller
    ]
    if single_process:
        args.append("--single-process")
    proc = _launch(args, tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "status: completed" in proc.stdout
    assert "no fall" in proc.stdout

    summary = json.loads(summary_path.read_text())
    assert summary["status"] == "completed"
    assert summary["single_process"] is single_process
    assert summary["graph"] == "stand"
    run = summary["bridge"]
    assert run["fell"] is False
    assert run["sim_time_s"] == pytest.approx(DURATION_S)
    counts = summary["topic_counts"]
    assert counts["/joint_states"] / run["sim_time_s"] >= CONTROL_RATE_HZ
    assert run["commands_accepted"] >= DURATION_S * CONTROL_RATE_HZ  # the bridge got them all
    missing = [topic for topic in SIM_TOPICS if counts[topic] == 0]
    assert not missing, missing

    with open(bag, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        stats = reader.get_summary().statistics
        recorded = {
            reader.get_summary().channels[cid].topic: n
            for cid, n in stats.channel_message_counts.items()
        }
        assert sum(1 for _ in reader.iter_messages()) == stats.message_count
    assert recorded["/joint_states"] == counts["/joint_states"]


def test_unknown_scenario_key_exits_2_naming_it(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 1.0\ncommands:\n  - {t: 0.0, vx: 0.1}\n  - {t: 0.5, vz: 0.2}\n")
    proc = _launch(["--scenario", str(bad)], tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "commands[1].vz" in proc.stderr
    assert "unknown key" in proc.stderr


def test_missing_scenario_exits_2(tmp_path: Path) -> None:
    proc = _launch(["--scenario", str(tmp_path / "nope.yaml")], tmp_path)
    assert proc.returncode == 2
    assert "nope.yaml" in proc.stderr


def test_help(tmp_path: Path) -> None:
    proc = _launch(["--help"], tmp_path)
    assert proc.returncode == 0
    for option in ("--scenario", "--record", "--mode", "--single-process", "--summary-json"):
        assert option in proc.stdout
