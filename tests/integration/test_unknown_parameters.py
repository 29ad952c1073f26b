"""Under ``solo-launch`` a parameter the node does not declare (a typo in ``--params``) is an
error that names it, in every layout: rclpy itself keeps an undeclared override silently, so
``adaptt: false`` would otherwise leave adaptation on without a word. A node process started on
its own keeps ROS semantics."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from solo_msgs_py.params import (
    CONFIG_ERROR_EXIT,
    STRICT_PARAMETERS_VARIABLE,
    reject_undeclared_parameters,
    strict_parameters,
    undeclared_parameters,
)
from solo_sim_bridge.launch import EXIT_ERROR
from solo_swing.node import SwingNode

RUN_TIMEOUT_S = 60.0  # s wall per subprocess


def _node(ros_context, overrides: dict) -> Node:
    node = Node(
        "typo_check",
        context=ros_context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )
    node.declare_parameter("adapt", True)
    node.declare_parameter("latency_s", 0.0)
    return node


def test_declared_overrides_pass(ros_context):
    node = _node(ros_context, {"adapt": False, "latency_s": 0.006})
    try:
        assert undeclared_parameters(node) == []
        reject_undeclared_parameters(node)  # no error
    finally:
        node.destroy_node()


def test_a_misspelt_name_is_named_with_the_closest_declared_one(ros_context):
    node = _node(ros_context, {"adaptt": False, "latency_s": 0.006})
    try:
        with pytest.raises(ValueError, match=r"node typo_check: unknown parameter 'adaptt' "
                           r"\(did you mean adapt\?\)$"):  # fmt: skip
            reject_undeclared_parameters(node)
    finally:
        node.destroy_node()


def test_every_unknown_name_is_listed_and_a_name_like_none_lists_all(ros_context):
    node = _node(ros_context, {"zzz": 1, "latncy_s": 0.0})
    try:
        assert undeclared_parameters(node) == ["latncy_s", "zzz"]
        with pytest.raises(ValueError) as caught:
            reject_undeclared_parameters(node)
        message = str(caught.value)
        assert "unknown parameters 'latncy_s' (did you mean latency_s?), 'zzz'" in message
        assert message.endswith("; it has: adapt, latency_s, start_type_description_service, "
                                "use_sim_time")  # fmt: skip
    finally:
        node.destroy_node()


def test_a_real_node_reports_its_own_typo(ros_context):
    node = SwingNode(context=ros_context, parameter_overrides=[Parameter("adaptt", value=False)])
    try:
        with pytest.raises(ValueError, match="swing_controller: unknown parameter 'adaptt'"):
            reject_undeclared_parameters(node)
    finally:
        node.destroy_node()


NODE_PROCESS = textwrap.dedent(
    """
    from rclpy.node import Node
    from solo_msgs_py.spinning import run_node_process

    class Plain(Node):
        def __init__(self):
            super().__init__("plain")
            self.declare_parameter("gain", 1.0)

    run_node_process(
        [Plain], ["--ros-args", "-p", "gian:=2.0"], stop=lambda nodes: True, announce=False
    )
    print("ran", flush=True)
    """
)


@pytest.mark.parametrize("strict", [True, False], ids=["under-solo-launch", "on-its-own"])
def test_a_node_process_under_solo_launch_exits_with_the_config_error_code(strict: bool):
    """Under solo-launch (its variable set) the typo ends the process; started on its own a
    node keeps ROS semantics (a shared ``/**`` file may hold other nodes' parameters)."""
    env = {k: v for k, v in os.environ.items() if k != STRICT_PARAMETERS_VARIABLE}
    if strict:
        env[STRICT_PARAMETERS_VARIABLE] = "1"
    proc = subprocess.run(
        [sys.executable, "-c", NODE_PROCESS],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        env=env,
    )
    if strict:
        assert proc.returncode == CONFIG_ERROR_EXIT, proc.stderr
        assert "unknown parameter 'gian' (did you mean gain?)" in proc.stderr
        assert "ran" not in proc.stdout
    else:
        assert proc.returncode == 0, proc.stderr
        assert "ran" in proc.stdout


def test_strict_parameters_reads_its_variable():
    assert strict_parameters({STRICT_PARAMETERS_VARIABLE: "1"})
    assert not strict_parameters({})
    assert not strict_parameters({STRICT_PARAMETERS_VARIABLE: "0"})


def _launch_stand(tmp_path: Path, params_yaml: str, *args: str) -> subprocess.CompletedProcess:
    """``solo-launch`` on a 1 s stand with ``params_yaml`` as ``--params``."""
    scenario = tmp_path / "stand.yaml"
    scenario.write_text("duration: 1.0\ngait: stand\n")
    params = tmp_path / "params.yaml"
    params.write_text(params_yaml)
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "solo_sim_bridge.launch",
            "--scenario",
            str(scenario),
            "--params",
            str(params),
            "--log-dir",
            str(tmp_path / "logs"),
            *args,
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        stdin=subprocess.DEVNULL,
    )


@pytest.mark.parametrize("layout", ["single", "nodes"])
def test_solo_launch_stops_at_once_naming_the_parameter(tmp_path: Path, layout: str):
    proc = _launch_stand(
        tmp_path,
        "swing_controller: {ros__parameters: {adaptt: false}}\n",
        "--graph",
        "walk",
        "--layout",
        layout,
    )
    assert proc.returncode == EXIT_ERROR, proc.stdout + proc.stderr
    status = [line for line in proc.stdout.splitlines() if "status:" in line]
    assert status and "swing_controller: unknown parameter 'adaptt'" in status[0], proc.stdout
    assert "did you mean adapt" in status[0]
    if layout == "nodes":  # not restarted: it would fail the same way again
        assert "restarting" not in proc.stderr


def test_solo_launch_refuses_a_wildcard_section_naming_it(tmp_path: Path):
    proc = _launch_stand(tmp_path, "/**: {ros__parameters: {adapt: false}}\n")
    assert proc.returncode == 2
    assert "/**: solo-launch takes one section per node name" in proc.stderr


@pytest.mark.parametrize("layout", ["single", "nodes"])
@pytest.mark.parametrize(
    ("params_yaml", "reason"),
    [
        (
            "stance_controller: {ros__parameters: {input_timeout: -1.0}}\n",
            "node stance_controller: input_timeout must be in (0, 10) s, got -1.0",
        ),
        (  # a value of the wrong type: rclpy refuses it, naming the parameter
            "stance_controller: {ros__parameters: {solve_time_in_forces: 'yes'}}\n",
            "node stance_controller: Trying to set parameter 'solve_time_in_forces' to 'yes'",
        ),
    ],
    ids=["out-of-range", "wrong-type"],
)
def test_solo_launch_stops_at_once_on_a_refused_value(
    tmp_path: Path, layout: str, params_yaml: str, reason: str
):
    """A value the node refuses while it is built ends the run with one status line that says
    which node and why; no restarts (it would fail the same way again), no traceback."""
    proc = _launch_stand(tmp_path, params_yaml, "--layout", layout)
    assert proc.returncode == EXIT_ERROR, proc.stdout + proc.stderr
    status = [line for line in proc.stdout.splitlines() if "status:" in line]
    assert status and reason in status[0], proc.stdout
    assert "restarting" not in proc.stderr
    assert "Traceback" not in proc.stderr
