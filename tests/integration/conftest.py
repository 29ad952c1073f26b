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
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.parameter import Parameter

from solo_estimator.node import EstimatorNode
from solo_gait.node import GaitNode
from solo_mpc.node import StanceNode
from solo_msgs_py import topics
from solo_msgs_py.local_dds import configure_local_dds
from solo_msgs_py.spinning import make_executor
from solo_sim_bridge.launch import LOCKSTEP_PLAN_PERIOD_S
from solo_sim_bridge.node import SimBridgeNode
from solo_sim_bridge.recorder import RecorderNode
from solo_sim_bridge.scenario import load_scenario
from solo_swing.node import SwingNode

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
def free_domain_id() -> int:
    """A fresh ``ROS_DOMAIN_ID`` for a graph started as subprocesses, with no participant in
    this test process (a context here on the same domain is not needed to drive a launch)."""
    return next_domain_id()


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


RUN_DEADLINE_S = 240.0  # s wall: a 2 s trot takes ~10 s here; generous for a loaded CI machine
LOCKSTEP_TIMEOUT_S = 5.0  # s wall: never step on without a command (keeps runs deterministic)


def _run_walk_graph(
    context: Context,
    scenario: Path,
    record: Path,
    estimator_overrides: tuple[Parameter, ...] = (),
    bridge_overrides: tuple[Parameter, ...] = (),
    gait_overrides: tuple[Parameter, ...] = (),
) -> Any:
    controllers = [
        EstimatorNode(
            context=context,
            parameter_overrides=[
                Parameter("use_sim_time", value=True),
                Parameter("gait_plan_expected", value=True),  # as solo-launch sets it
                *estimator_overrides,
            ],
        ),
        GaitNode(
            context=context,
            parameter_overrides=[
                Parameter("use_sim_time", value=True),
                Parameter("gait", value=load_scenario(scenario).gait),
                Parameter("plan_period", value=LOCKSTEP_PLAN_PERIOD_S),  # as solo-launch sets it
                *gait_overrides,
            ],
        ),
        SwingNode(context=context, parameter_overrides=[Parameter("use_sim_time", value=True)]),
        StanceNode(
            context=context,
            parameter_overrides=[
                Parameter("use_sim_time", value=True),
                Parameter("controller", value="mpc"),
            ],
        ),
    ]
    recorder = RecorderNode(path=str(record), context=context)
    expected = ",".join([n.get_name() for n in controllers] + [topics.RECORDER_NODE])
    bridge = SimBridgeNode(
        context=context,
        parameter_overrides=[
            Parameter("scenario_path", value=str(scenario)),
            Parameter("expected_nodes", value=expected),
            Parameter("lockstep_timeout", value=LOCKSTEP_TIMEOUT_S),
            *bridge_overrides,
        ],
    )
    nodes = [*controllers, recorder, bridge]
    executor = make_executor(context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: bridge.done, RUN_DEADLINE_S), "run did not finish"
        spin_until(executor, lambda: False, 0.3)  # drain the last ticks into the recorder
    finally:
        recorder.close()
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
    return bridge


@pytest.fixture
def run_walk_graph(ros_context: Context) -> Callable[..., Any]:
    """Runs the whole walk graph (estimator, gait, swing, stance MPC, sim bridge, recorder) in
    ``ros_context`` on a scenario to its end; returns the bridge node (``fell``, ``stats``).

    Call as ``run_walk_graph(scenario_path, record_path, estimator_overrides=(),
    bridge_overrides=(), gait_overrides=())`` (tuples of ``rclpy.parameter.Parameter``). The
    gait node plans every ``LOCKSTEP_PLAN_PERIOD_S``, as under ``solo-launch`` in lockstep.
    """

    def run(
        scenario: Path,
        record: Path,
        estimator_overrides: tuple = (),
        bridge_overrides: tuple = (),
        gait_overrides: tuple = (),
    ) -> Any:
        return _run_walk_graph(
            ros_context, scenario, record, estimator_overrides, bridge_overrides, gait_overrides
        )

    return run


@pytest.fixture
def ros_spin_until() -> Callable[[Executor, Callable[[], bool], float], bool]:
    """:func:`spin_until` as a fixture, for test modules (``conftest`` is not a package)."""
    return spin_until
