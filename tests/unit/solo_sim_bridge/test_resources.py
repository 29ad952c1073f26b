"""RSS sampling of the graph's processes."""

from __future__ import annotations

import os

from solo_sim_bridge.resources import ResourceMonitor, rss_bytes


def test_rss_of_this_process_and_of_a_missing_one():
    assert rss_bytes(os.getpid()) > 10_000_000  # a Python with numpy is well above 10 MB
    assert rss_bytes(2**22 + 12345) is None  # beyond pid_max: never a live process


def test_an_exited_process_not_yet_reaped_counts_as_gone():
    import subprocess
    import time

    child = subprocess.Popen(["true"])
    try:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:  # until it has exited (a zombie: not waited for)
            with open(f"/proc/{child.pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    break
            time.sleep(0.01)
        assert rss_bytes(child.pid) is None
    finally:
        child.wait()


def test_growth_is_measured_from_the_settled_sample():
    monitor = ResourceMonitor(settle_s=30.0)
    for t, rss in [(0.0, 100e6), (10.0, 150e6), (30.0, 200e6), (60.0, 210e6)]:
        monitor.record("stance_controller", 42, t, int(rss))
    s = monitor.summary()["stance_controller"]
    assert s["rss_mb_first"] == 100.0 and s["rss_mb_settled"] == 200.0
    assert s["rss_mb_end"] == 210.0 and s["rss_mb_max"] == 210.0
    assert s["growth_after_settle_pct"] == 5.0


def test_a_short_lived_process_has_no_growth_figure_and_restarts_are_separate():
    monitor = ResourceMonitor(settle_s=30.0)
    monitor.record("gait_scheduler", 1, 0.0, 100)
    monitor.record("gait_scheduler", 1, 5.0, 100)
    monitor.record("gait_scheduler", 2, 6.0, 120)  # restarted: a new pid
    s = monitor.summary()
    assert s["gait_scheduler"]["growth_after_settle_pct"] is None
    assert s["gait_scheduler (pid 2)"]["rss_mb_first"] == 0.0


def test_poll_samples_at_most_once_per_period():
    now = [0.0]
    monitor = ResourceMonitor(period_s=1.0, clock=lambda: now[0])
    for step in range(25):
        now[0] = step * 0.1
        monitor.poll({"me": os.getpid()})
    assert monitor.summary()["me"]["samples"] == 3  # at 0.0, 1.0 and 2.0 s
