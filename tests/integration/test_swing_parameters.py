"""The swing node's dead-time parameter: off by default (lockstep), set in realtime, checked."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from solo_swing.node import SwingNode


def test_latency_parameter(ros_context):
    node = SwingNode(context=ros_context, parameter_overrides=[])
    try:
        assert node.latency_s == 0.0
    finally:
        node.destroy_node()
    node = SwingNode(context=ros_context, parameter_overrides=[Parameter("latency_s", value=0.006)])
    try:
        assert node.latency_s == 0.006
    finally:
        node.destroy_node()
    for bad in (-0.001, 0.2, float("nan")):
        with pytest.raises(ValueError, match="latency_s"):
            SwingNode(context=ros_context, parameter_overrides=[Parameter("latency_s", value=bad)])
