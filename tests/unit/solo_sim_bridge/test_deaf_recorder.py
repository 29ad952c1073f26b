"""The launcher restarts a recorder process that hears no clock while the launcher does."""

from __future__ import annotations

import json
import time
from types import SimpleNamespace

import pytest

from solo_sim_bridge import launch
from solo_sim_bridge.launch import (
    DEAF_GRACE_S,
    RECORDER,
    Supervisor,
    recorder_status_path,
)

S = 1_000_000_000  # ns per s


@pytest.fixture(autouse=True)
def every_call_checks(monkeypatch):
    """The launcher looks once per flush interval; these tests look on every call."""
    monkeypatch.setattr(launch, "DEAF_CHECK_PERIOD_S", 0.0)


@pytest.fixture
def recorder_process(stand_in_process):
    return stand_in_process  # conftest.py: stopped by SIGINT like a real node


def _supervisor_with(process, tmp_path, monitor):
    supervisor = Supervisor((), tmp_path / "params.yaml", tmp_path, monitor)
    child = SimpleNamespace(
        spec=RECORDER,
        process=process,
        incarnation=1,
        started_at=time.monotonic() - DEAF_GRACE_S - 1.0,
        monitor_ns_at_start=None,
        log_path=tmp_path / "recorder.1.log",
        poll=process.poll,
    )
    supervisor.children.append(child)
    return supervisor, child


def _status(tmp_path, latest_stamp_ns):
    path = recorder_status_path(tmp_path, 1)
    path.write_text(json.dumps({"counts": {}, "latest_stamp_ns": latest_stamp_ns}))


def test_a_recorder_that_never_heard_the_clock_is_stopped_and_the_fault_says_why(
    tmp_path, recorder_process
):
    monitor = SimpleNamespace(latest_stamp_ns=3 * S)
    supervisor, child = _supervisor_with(recorder_process, tmp_path, monitor)
    _status(tmp_path, None)
    supervisor.stop_deaf_recorder()  # first look: notes where the clock was
    assert child.monitor_ns_at_start == 3 * S and recorder_process.poll() is None
    monitor.latest_stamp_ns = int(3.5 * S)  # half a second of sim later: still within the lag
    supervisor.stop_deaf_recorder()
    assert recorder_process.poll() is None
    monitor.latest_stamp_ns = int(4.5 * S)
    supervisor.stop_deaf_recorder()
    assert recorder_process.wait(timeout=10.0) != 0  # SIGINT
    supervisor.check()
    fault = supervisor.faults[0]
    assert fault["node"] == RECORDER.name and "heard no clock" in fault["reason"]


def test_a_recorder_that_keeps_up_is_left_alone(tmp_path, recorder_process):
    monitor = SimpleNamespace(latest_stamp_ns=10 * S)
    supervisor, _ = _supervisor_with(recorder_process, tmp_path, monitor)
    _status(tmp_path, int(9.5 * S))
    for _ in range(3):
        supervisor.stop_deaf_recorder()
    assert recorder_process.poll() is None
    assert supervisor.faults == []


def test_a_recorder_behind_whose_clock_still_moves_is_left_alone(tmp_path, recorder_process):
    """Starved of CPU, not deaf: restarting it would throw its backlog away."""
    monitor = SimpleNamespace(latest_stamp_ns=10 * S)
    supervisor, _ = _supervisor_with(recorder_process, tmp_path, monitor)
    for k in range(4):  # 2-3.5 s behind, a little further on at every look
        monitor.latest_stamp_ns = (10 + k) * S
        _status(tmp_path, int((8 + 0.5 * k) * S))
        supervisor.stop_deaf_recorder()
    assert recorder_process.poll() is None
    assert supervisor.faults == []


def test_the_progress_of_a_recorder_that_ended_is_forgotten(tmp_path, recorder_process):
    monitor = SimpleNamespace(latest_stamp_ns=10 * S)
    supervisor, _ = _supervisor_with(recorder_process, tmp_path, monitor)
    _status(tmp_path, 8 * S)
    supervisor.stop_deaf_recorder()  # behind: its progress is noted
    assert set(supervisor._recorder_progress) == {recorder_process.pid}
    supervisor.children.clear()  # it ended and was replaced (by nothing here)
    monitor.latest_stamp_ns = 11 * S
    supervisor.stop_deaf_recorder()
    assert supervisor._recorder_progress == {}


def test_a_recorder_whose_clock_stopped_is_stopped_after_the_stall_time(
    tmp_path, recorder_process, monkeypatch
):
    monitor = SimpleNamespace(latest_stamp_ns=10 * S)
    supervisor, _ = _supervisor_with(recorder_process, tmp_path, monitor)
    _status(tmp_path, 8 * S)
    supervisor.stop_deaf_recorder()  # first look at its clock
    monitor.latest_stamp_ns = 12 * S
    supervisor.stop_deaf_recorder()  # unchanged, but not for DEAF_STALL_S yet
    assert recorder_process.poll() is None
    monkeypatch.setattr(launch, "DEAF_STALL_S", 0.0)
    supervisor.stop_deaf_recorder()
    assert recorder_process.wait(timeout=10.0) != 0  # SIGINT
    supervisor.check()
    assert "heard no clock" in supervisor.faults[0]["reason"]
