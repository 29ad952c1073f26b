"""Fixtures for tests that talk over DDS: a fresh rclpy Context per test, on its own domain.

Every test gets a new ``ROS_DOMAIN_ID`` (set with ``configure_local_dds`` BEFORE ``rclpy.init``,
so discovery stays on localhost) and its own ``rclpy.Context``: nodes are created with
``context=ros_context`` and executors with ``EventsExecutor(context=ros_context)``. Child
processes started from the test inherit the domain through ``os.environ``.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor

from solo_msgs_py.local_dds import configure_local_dds

DOMAIN_ID_BASE = 150  # first test domain, above the per-run ids of solo-launch (1..100)
DOMAIN_ID_COUNT = 83  # ids 150..232; 232 is the highest domain id Fast DDS accepts
SPIN_STEP_S = 0.05  # s wall: longest single spin_once inside spin_until
_DDS_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS")
# Start from the process id so that two test sessions run at the same time on this machine
# (several engineers share it) are unlikely to use the same domains.
_domain_ids = itertools.count(os.getpid() % DOMAIN_ID_COUNT)


def next_domain_id() -> int:
    """A test domain id not used before by this test session (until the range wraps)."""
    return DOMAIN_ID_BASE + next(_domain_ids) % DOMAIN_ID_COUNT


@pytest.fixture
def ros_context() -> Iterator[Context]:
    """A fresh, initialised ``rclpy.Context`` on a unique ``ROS_DOMAIN_ID``; shut down after."""
    saved = {name: os.environ.get(name) for name in _DDS_VARIABLES}
    configure_local_dds(domain_id=next_domain_id())
    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def spin_until(executor: Executor, predicate: Callable[[], bool], timeout_s: float) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout_s`` [s wall] passed.

    Returns the final value of ``predicate()``; never spins unbounded.
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            break
        executor.spin_once(timeout_sec=min(SPIN_STEP_S, remaining))
    return predicate()


@pytest.fixture
def ros_spin_until() -> Callable[[Executor, Callable[[], bool], float], bool]:
    """:func:`spin_until` as a fixture, for test modules (``conftest`` is not a package)."""
    return spin_until
