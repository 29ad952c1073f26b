"""Named QoS profiles. Nodes receive these in their constructors; no literals in nodes.

Why the control chain is *reliable*: in lockstep the simulator waits for the command of each
tick, so a dropped sample would stall the loop until its timeout. Over shared memory on one
machine reliability costs almost nothing. Depths are sized for the ~22 ms subscriber stalls seen
with rclpy (SOLO12_FACTS): at 500 Hz that is ~11 messages.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Sensors, estimate, plan, torques and commands between the graph's nodes."""

MONITOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""For viewers and tools that want only the latest sample (compatible with reliable writers)."""

COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``cmd_vel`` from users and scripts."""

CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``clock`` publisher; rclpy's own time source subscribes best-effort, which matches."""

RECORDER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""The recorder keeps everything: deep, reliable queues so a slow disk loses nothing."""
