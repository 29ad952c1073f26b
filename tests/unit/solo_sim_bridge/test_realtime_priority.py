"""SCHED_FIFO for the control loop's processes in realtime runs, and its option."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from solo_sim_bridge.launch import REALTIME_FIFO_PRIORITY, _parser, priority_request
from solo_sim_bridge.realtime_priority import MAX_PRIORITY, FifoScheduling, parse_priority

ARGS = ["--scenario", "s.yaml"]


@pytest.mark.parametrize(("text", "expected"), [("1", 1), (" 99 ", 99), ("OFF", None)])
def test_parse_accepts_a_fifo_priority_and_off(text, expected):
    assert parse_priority(text) == expected


@pytest.mark.parametrize("text", ["", "x", "0", "-1", "1.5", "nan", str(MAX_PRIORITY + 1)])
def test_parse_rejects_anything_else_naming_the_option(text):
    with pytest.raises(ValueError, match="--realtime-priority"):
        parse_priority(text)


def test_the_request_defaults_to_the_realtime_value_and_to_none_in_lockstep():
    parse = _parser().parse_args
    assert priority_request(parse(ARGS + ["--mode", "realtime"])) == REALTIME_FIFO_PRIORITY
    assert priority_request(parse(ARGS)) is None
    assert priority_request(parse(ARGS + ["--realtime-priority", "20"])) == 20
    off = ARGS + ["--mode", "realtime", "--realtime-priority", "off"]
    assert priority_request(parse(off)) is None


def test_a_bad_option_value_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        _parser().parse_args(ARGS + ["--realtime-priority", "0"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    # named once, by argparse (and in the usage line, in brackets)
    assert "argument --realtime-priority: must be in 1..99" in err
    assert err.count("--realtime-priority") == 1 + err.count("[--realtime-priority")


@pytest.mark.parametrize("bad", [0, 100, 2.5, True, "10"])
def test_a_bad_priority_is_refused(bad):
    with pytest.raises(ValueError, match="priority"):
        FifoScheduling(bad)


class FakeKernel:
    """Threads per pid under /proc, their policies, and a switch to refuse like a non-root
    user."""

    def __init__(self, tmp_path, threads: dict[int, list[int]]) -> None:
        self.proc = tmp_path
        self.policy: dict[int, tuple[int, int]] = {}
        self.refuse = False
        self.calls = 0
        for pid, tids in threads.items():
            self.add(pid, tids)

    def add(self, pid: int, tids: list[int]) -> None:
        for tid in tids:
            (self.proc / str(pid) / "task" / str(tid)).mkdir(parents=True)
            self.policy[tid] = (os.SCHED_OTHER, 0)

    def set_policy(self, tid: int, priority: int) -> None:
        self.calls += 1
        if self.refuse:
            raise PermissionError(1, "Operation not permitted")
        self.policy[tid] = (os.SCHED_FIFO, priority)

    def scheduling(self, clock) -> FifoScheduling:
        return FifoScheduling(
            10,
            refresh_s=0.5,
            proc=self.proc,
            set_policy=self.set_policy,
            get_policy=self.policy.__getitem__,
            clock=clock,
        )


def test_every_thread_of_every_process_is_set_and_later_threads_too(tmp_path):
    kernel = FakeKernel(tmp_path, {100: [100, 101, 102], 200: [200]})
    now = [0.0]
    fifo = kernel.scheduling(lambda: now[0])
    fifo.apply({"sim_bridge": 100, "controllers": 200})
    assert all(p == (os.SCHED_FIFO, 10) for p in kernel.policy.values())
    calls = kernel.calls
    kernel.add(200, [203])  # a thread started after the first pass
    now[0] = 0.2
    fifo.apply({"sim_bridge": 100, "controllers": 200})  # too soon: nothing looked at
    assert kernel.policy[203] == (os.SCHED_OTHER, 0)
    now[0] = 0.6
    fifo.apply({"sim_bridge": 100, "controllers": 200, "gone": 999})  # 999 has ended
    assert kernel.policy[203] == (os.SCHED_FIFO, 10)
    assert kernel.calls == calls + 1  # threads already set are not set again
    summary = fifo.summary()
    assert summary["held"] and summary["requested"] == 10
    assert summary["threads"] == {"sim_bridge": 3, "controllers": 2}
    assert "SCHED_FIFO 10" in summary["detail"]


def test_a_refusal_stops_the_attempts_and_says_why(tmp_path):
    kernel = FakeKernel(tmp_path, {100: [100, 101]})
    kernel.refuse = True
    now = [0.0]
    fifo = kernel.scheduling(lambda: now[0])
    fifo.apply({"sim_bridge": 100})
    now[0] = 5.0
    fifo.apply({"sim_bridge": 100})
    assert kernel.calls == 1
    summary = fifo.summary()
    assert not summary["held"]
    assert "sim_bridge" in summary["detail"] and "not permitted" in summary["detail"]


def test_not_requested_does_nothing(tmp_path):
    kernel = FakeKernel(tmp_path, {100: [100]})
    fifo = FifoScheduling(None, proc=kernel.proc, set_policy=kernel.set_policy)
    fifo.apply({"sim_bridge": 100})
    assert kernel.calls == 0
    assert fifo.summary() == {
        "requested": None,
        "held": False,
        "detail": "not requested",
        "threads": {},
    }


def can_set_fifo() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], check=False).returncode == 0


@pytest.mark.skipif(not can_set_fifo(), reason="needs root, CAP_SYS_NICE or an rtprio limit")
def test_the_real_kernel_puts_every_thread_of_a_process_under_the_policy():
    code = (
        "import sys, threading, time\n"
        "for _ in range(3):\n"
        "    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n"
        "print('ready', flush=True)\n"
        "sys.stdin.read()\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        fifo = FifoScheduling(7)
        fifo.apply({"child": child.pid})
        tids = [int(t) for t in os.listdir(f"/proc/{child.pid}/task")]
        assert len(tids) == 4
        for tid in tids:
            assert os.sched_getscheduler(tid) == os.SCHED_FIFO
            assert os.sched_getparam(tid).sched_priority == 7
        assert fifo.summary()["threads"] == {"child": 4}
    finally:
        child.kill()
        child.wait()
