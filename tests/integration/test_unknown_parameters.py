"""A parameter that no node declares (a typo in ``--params``) is an error that names it,
everywhere a node gets its parameters: rclpy itself keeps an undeclared override silently, so
``adaptt: false`` would otherwise leave adaptation on without a word."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from solo_msgs_py.params import (
    CONFIG_ERROR_EXIT,
    reject_undeclared_parameters,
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


def test_a_node_process_exits_with_the_config_error_code():
    script = textwrap.dedent(
        """
        from rclpy.node import Node
        from solo_msgs_py.spinning import run_node_process

        class Plain(Node):
            def __init__(self):
                super().__init__("plain")
                self.declare_parameter("gain", 1.0)

        run_node_process([Plain], ["--ros-args", "-p", "gian:=2.0"])
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=RUN_TIMEOUT_S
    )
    assert proc.returncode == CONFIG_ERROR_EXIT, proc.stderr
    assert "unknown parameter 'gian' (did you mean gain?)" in proc.stderr


@pytest.mark.parametrize("layout", ["single", "nodes"])
def test_solo_launch_stops_at_once_naming_the_parameter(tmp_path: Path, layout: str):
    scenario = tmp_path / "stand.yaml"
    scenario.write_text("duration: 1.0\ngait: stand\n")
    params = tmp_path / "params.yaml"
    params.write_text("swing_controller: {ros__parameters: {adaptt: false}}\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "solo_sim_bridge.launch",
            "--scenario",
            str(scenario),
            "--graph",
            "walk",
            "--layout",
            layout,
            "--params",
            str(params),
            "--log-dir",
            str(tmp_path / "logs"),
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == EXIT_ERROR, proc.stdout + proc.stderr
    status = [line for line in proc.stdout.splitlines() if "status:" in line]
    assert status and "swing_controller: unknown parameter 'adaptt'" in status[0], proc.stdout
    assert "did you mean adapt" in status[0]
    if layout == "nodes":  # not restarted: it would fail the same way again
        assert "restarting" not in proc.stderr
