"""The launcher's counting monitor runs in a low-priority thread of its own."""

from __future__ import annotations

import os
import threading
import time

import pytest

from solo_sim_bridge.launch import DRAIN_MAX_S, DRAIN_S, MonitorThread
from solo_sim_bridge.recorder import RecorderNode


def _thread_niceness() -> int:
    return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())


def test_monitor_thread_lowers_only_itself_and_drains_an_idle_graph(ros_context):
    seen: dict[str, int] = {}

    def make_node() -> RecorderNode:
        seen["niceness"] = _thread_niceness()
        return RecorderNode(path="", node_name="observer_test_monitor", context=ros_context)

    before = _thread_niceness()
    monitor = MonitorThread(make_node, 7, context=ros_context)
    try:
        assert seen["niceness"] == min(before + 7, 19)
        assert _thread_niceness() == before  # the launcher's main thread keeps its priority
        assert isinstance(monitor.node, RecorderNode)
        start = time.monotonic()
        monitor.drain()  # nothing flows: settled right after the minimum wait
        assert DRAIN_S <= time.monotonic() - start < DRAIN_MAX_S
    finally:
        monitor.stop()
        monitor.node.destroy_node()


def test_a_failing_monitor_factory_raises_in_the_caller(ros_context):
    def broken() -> RecorderNode:
        raise RuntimeError("no monitor today")

    with pytest.raises(RuntimeError, match="no monitor today"):
        MonitorThread(broken, 0, context=ros_context)
