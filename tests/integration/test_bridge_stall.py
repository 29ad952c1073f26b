"""A sim bridge that hangs (here: stopped with SIGSTOP, as a deadlocked DDS write leaves it)
ends the run with an error that says so, instead of a launcher that waits for good."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from solo_sim_bridge.launch import BRIDGE_STALL_S, EXIT_ERROR, ClockStallWatch

START_TIMEOUT_S = 90.0  # s wall until the simulation runs on a loaded machine
STOP_BUDGET_S = BRIDGE_STALL_S + 40.0  # s wall from the hang to the launcher's exit


def test_clock_stall_watch() -> None:
    watch = ClockStallWatch(stall_s=5.0)
    assert watch.update(None, 0.0) is None  # nothing heard yet
    assert watch.update(0, 1.0) is None
    assert watch.update(0, 100.0) is None  # waiting for the first command: not a stall
    assert watch.update(2_000_000, 101.0) is None  # running
    assert watch.update(2_000_000, 105.9) is None
    assert watch.update(2_000_000, 106.0) == 5.0
    assert watch.update(4_000_000, 106.1) is None  # moving again


def _children(parent: int) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == parent:
                pids.append(int(entry.name))
    return pids


def test_a_hung_bridge_ends_the_run_with_an_error(tmp_path: Path) -> None:
    scenario = tmp_path / "stand.yaml"
    scenario.write_text("duration: 120.0\ngait: stand\n")
    logs, bag = tmp_path / "logs", tmp_path / "run.mcap"
    launch = subprocess.Popen(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--graph", "stand", "--record", str(bag), "--log-dir", str(logs),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip
    bridge_pid = None
    try:
        bridge_log = logs / "sim_bridge.log"
        deadline = time.monotonic() + START_TIMEOUT_S
        while not (bridge_log.exists() and "simulation running" in bridge_log.read_text()):
            assert time.monotonic() < deadline, "the simulation never started"
            time.sleep(0.1)
        time.sleep(1.0)
        (bridge_pid,) = [
            pid
            for pid in _children(launch.pid)
            if b"solo_sim_bridge.node" in Path(f"/proc/{pid}/cmdline").read_bytes()
        ]
        os.kill(bridge_pid, signal.SIGSTOP)
        hung_at = time.monotonic()
        out, err = launch.communicate(timeout=STOP_BUDGET_S + 30.0)
        took = time.monotonic() - hung_at
    finally:
        if launch.poll() is None:
            launch.kill()
            launch.wait()
        if bridge_pid is not None:
            for sig in (signal.SIGCONT, signal.SIGKILL):
                try:
                    os.kill(bridge_pid, sig)
                except ProcessLookupError:
                    break
    assert launch.returncode == EXIT_ERROR, out + err
    (status,) = [line for line in out.splitlines() if "status:" in line]
    assert "the sim bridge stopped stepping" in status, out
    assert BRIDGE_STALL_S <= took <= STOP_BUDGET_S, took
    assert (
        not Path(f"/proc/{bridge_pid}").exists()
        or b"zombie" in Path(f"/proc/{bridge_pid}/status").read_bytes()
    )  # SIGKILLed by the launcher, not left behind
    with open(bag, "rb") as f:  # the recorder was stopped properly: the file is complete
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count > 0
