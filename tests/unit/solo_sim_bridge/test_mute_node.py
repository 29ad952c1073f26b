"""The launcher restarts a restarted controller whose output nobody hears while its inputs flow.

Fast DDS 2.14 now and then never matches a restarted participant with the rest of the graph;
the process is alive but the robot never gets its output. These tests drive
``Supervisor.stop_mute_nodes`` with a sleeping stand-in process and a fake monitor whose counts
and clock the test moves on.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from solo_sim_bridge import launch
from solo_sim_bridge.launch import (
    ESTIMATOR,
    GAIT,
    MUTE_GRACE_S,
    RECORDER,
    Supervisor,
    recorder_status_path,
)

S = 1_000_000_000  # ns per s
TICK_NS = 2_000_000
ESTIMATE, JOINTS, IMU = "/state_estimate", "/joint_states", "/imu"


@pytest.fixture(autouse=True)
def every_call_checks(monkeypatch):
    """The launcher looks twice a second; these tests look on every call."""
    monkeypatch.setattr(launch, "DEAF_CHECK_PERIOD_S", 0.0)


@pytest.fixture
def node_process(stand_in_process):
    return stand_in_process  # conftest.py: stopped by SIGINT like a real node


def _child(spec, process, tmp_path, *, incarnation=1, up_for_s=MUTE_GRACE_S + 1.0):
    """A child process up (spinning) for ``up_for_s`` s; None: not up yet (importing)."""
    now = time.monotonic()
    return SimpleNamespace(
        spec=spec,
        process=process,
        incarnation=incarnation,
        started_at=now - (up_for_s or 0.0) - 3.0,
        up_at=None if up_for_s is None else now - up_for_s,
        monitor_ns_at_start=None,
        counts_at_start={},
        heard=False,
        log_path=tmp_path / f"{spec.name}.{incarnation}.log",
        poll=process.poll,
    )


def _monitor(at_s=2.0):
    return SimpleNamespace(latest_stamp_ns=int(at_s * S), counts={JOINTS: 0, IMU: 0, ESTIMATE: 0})


def _run_on(monitor, seconds, topics=(JOINTS, IMU)):
    """The graph runs ``seconds`` of sim time: the clock and ``topics`` go on."""
    ticks = int(seconds * S) // TICK_NS
    monitor.latest_stamp_ns += ticks * TICK_NS
    for topic in topics:
        monitor.counts[topic] = monitor.counts.get(topic, 0) + ticks


def _supervisor(tmp_path, monitor, *children):
    supervisor = Supervisor((), tmp_path / "params.yaml", tmp_path, monitor)
    supervisor.children.extend(children)
    return supervisor


def test_a_restarted_estimator_nobody_hears_is_stopped_and_the_fault_says_why(
    tmp_path, node_process
):
    monitor = _monitor()
    child = _child(ESTIMATOR, node_process, tmp_path)
    supervisor = _supervisor(tmp_path, monitor, child)
    supervisor.stop_mute_nodes()  # first look: notes the clock and the counts
    assert child.monitor_ns_at_start == 2 * S
    _run_on(monitor, 0.4)  # the sensors flow, but within the lag
    supervisor.stop_mute_nodes()
    assert node_process.poll() is None
    _run_on(monitor, 0.6)
    supervisor.stop_mute_nodes()
    assert node_process.wait(timeout=10.0) != 0  # SIGINT
    supervisor.check()
    fault = supervisor.faults[0]
    assert fault["node"] == ESTIMATOR.name
    assert "state_estimate" in fault["reason"] and "restarted" in fault["reason"]
    assert fault["restart"] == 1


def test_a_restarted_node_that_is_heard_is_left_alone_for_good(tmp_path, node_process):
    monitor = _monitor()
    child = _child(ESTIMATOR, node_process, tmp_path)
    supervisor = _supervisor(tmp_path, monitor, child)
    supervisor.stop_mute_nodes()
    _run_on(monitor, 1.0, (JOINTS, IMU, ESTIMATE))
    supervisor.stop_mute_nodes()
    assert child.heard
    _run_on(monitor, 10.0)  # a later silence is the node's own fault, not DDS's
    supervisor.stop_mute_nodes()
    assert node_process.poll() is None and supervisor.faults == []


def test_a_node_waiting_on_another_dead_node_is_left_alone(tmp_path, node_process):
    """A restarted gait node plans nothing while the estimator is down too."""
    monitor = _monitor()
    supervisor = _supervisor(tmp_path, monitor, _child(GAIT, node_process, tmp_path))
    supervisor.stop_mute_nodes()
    _run_on(monitor, 5.0, (JOINTS,))  # joints flow, no estimate
    supervisor.stop_mute_nodes()
    assert node_process.poll() is None and supervisor.faults == []


@pytest.mark.parametrize(
    ("incarnation", "up_for_s", "run_s"),
    [
        (1, MUTE_GRACE_S - 2.0, 10.0),  # up, but still within its grace
        (1, None, 10.0),  # not up yet (importing)
        (1, MUTE_GRACE_S + 1.0, 0.2),  # the clock hardly moved: the graph is paused
        (0, MUTE_GRACE_S + 1.0, 10.0),  # a first start: the bridge waits for it anyway
    ],
)
def test_no_judgement_too_early_while_paused_or_on_a_first_start(
    tmp_path, node_process, incarnation, up_for_s, run_s
):
    monitor = _monitor()
    child = _child(ESTIMATOR, node_process, tmp_path, incarnation=incarnation, up_for_s=up_for_s)
    supervisor = _supervisor(tmp_path, monitor, child)
    supervisor.stop_mute_nodes()
    _run_on(monitor, run_s)
    supervisor.stop_mute_nodes()
    assert node_process.poll() is None and supervisor.faults == []


def test_with_a_recorder_the_counts_come_from_its_status_files(tmp_path, node_process):
    """When a recorder process records, the monitor hears only the clock."""
    monitor = SimpleNamespace(latest_stamp_ns=2 * S, counts={"/clock": 1000})
    recorder = SimpleNamespace(spec=RECORDER, process=SimpleNamespace(pid=-1))
    child = _child(ESTIMATOR, node_process, tmp_path)
    supervisor = _supervisor(tmp_path, monitor, recorder, child)
    status = recorder_status_path(tmp_path, 0)
    status.write_text(json.dumps({"counts": {ESTIMATE: 400}, "latest_stamp_ns": 2 * S}))
    supervisor.stop_mute_nodes()
    status.write_text(json.dumps({"counts": {ESTIMATE: 650}, "latest_stamp_ns": 3 * S}))
    monitor.latest_stamp_ns = 3 * S
    supervisor.stop_mute_nodes()
    assert child.heard and node_process.poll() is None


def test_a_stopped_node_that_ignores_sigint_is_killed(tmp_path, monkeypatch):
    monkeypatch.setattr(launch, "STOP_GRACE_S", 0.0)
    stubborn = subprocess.Popen(
        [
            sys.executable, "-c",
            "import signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "print('ready', flush=True); time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        assert stubborn.stdout.readline().strip() == "ready"  # SIGINT ignored from here on
        monitor = _monitor()
        supervisor = _supervisor(tmp_path, monitor, _child(ESTIMATOR, stubborn, tmp_path))
        supervisor.stop_mute_nodes()
        _run_on(monitor, 2.0)
        supervisor.stop_mute_nodes()  # SIGINT, ignored
        time.sleep(0.2)
        assert stubborn.poll() is None
        supervisor.check()  # past the grace: SIGKILL
        assert stubborn.wait(timeout=10.0) == -9
        supervisor.check()
        assert supervisor.faults[0]["exit_code"] == -9 and "reason" in supervisor.faults[0]
    finally:
        stubborn.kill()
        stubborn.wait()
