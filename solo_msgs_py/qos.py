"""Named QoS profiles. Nodes receive these in their constructors; no literals in nodes.

Why the control chain is *reliable*: in lockstep the simulator waits for the command of each
tick, so a dropped sample would stall the loop until its timeout. Over shared memory on one
machine reliability costs almost nothing. The depth is also the *writer's* history: a reliable
reader that falls further behind than that (the recorder on a loaded machine) loses samples, so
it holds 1 s at 500 Hz (a few hundred kB per publisher), far more than the ~22 ms subscriber
stalls seen with rclpy (SOLO12_FACTS).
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
    depth=500,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Sensors, estimate, plan, torques and commands between the graph's nodes."""

LATEST_CONTROL_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Control inputs in realtime mode: only the newest sample waits in a reader.

In realtime the simulator does not wait, so a node that falls behind for a moment (a garbage
collection, a DDS stall, a busy core) must not work through a backlog of old ticks and send
commands later and later: with depth 1 a new sample replaces an unread one, and the node goes on
from the newest state. Its pairing by stamp (``solo_msgs_py.sync``) keeps working, because the
samples it did read stay in its own short history.
"""

RECENT_IMU_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=64,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""The estimator's IMU input in realtime mode: every recent sample (0.38 s at 6 ms ticks).

The estimator reads the newest joint sample only (:data:`LATEST_CONTROL_QOS`) but integrates
every IMU sample, also those of the ticks it skipped (``solo_estimator.node``): an IMU callback
costs tens of microseconds, and dead reckoning over a skipped tick needs its own sample.
"""

LATEST_INPUTS_PARAMETER = "latest_inputs_only"


def declare_input_qos(node, control_qos: QoSProfile = CONTROL_QOS) -> QoSProfile:
    """Declare ``node``'s ``latest_inputs_only`` parameter (false by default; ``solo-launch``
    sets it in realtime mode) and return the profile for its control-input subscriptions:
    ``control_qos`` (every sample) or :data:`LATEST_CONTROL_QOS` (the newest)."""
    latest = node.declare_parameter(LATEST_INPUTS_PARAMETER, False).value
    if not isinstance(latest, bool):
        raise ValueError(f"{LATEST_INPUTS_PARAMETER} must be true or false, got {latest!r}")
    return LATEST_CONTROL_QOS if latest else control_qos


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
    depth=500,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``clock`` publisher (offered transient-local like the other per-tick topics, with the same
1 s of history); rclpy's own time source subscribes best-effort, which matches."""

RECORDER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""The recorder keeps everything: deep, reliable queues so a slow disk loses nothing."""


def offered(profile: QoSProfile) -> QoSProfile:
    """``profile`` as a writer offers it: transient-local, so a reader that matches late gets
    the writer's history (its ``depth`` samples) first. Every per-tick publisher of the graph
    offers this. A volatile reader (every controller) matches it and gets no history; the
    recorder asks for it (:func:`with_history`), so a recording does not depend on how fast
    discovery was: seen, under load, a recorder matched the stance controller only after the
    command of tick 0 was sent, and that command was missing from the file."""
    return QoSProfile(
        history=profile.history,
        depth=profile.depth,
        reliability=profile.reliability,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def with_history(profile: QoSProfile) -> QoSProfile:
    """A reader's ``profile`` asking for the writer's history (transient-local). It matches only
    writers that offer it (:func:`offered`): the recorder falls back to ``profile`` for a topic
    with a volatile writer (an outside tool), see ``solo_sim_bridge.recorder``."""
    return offered(profile)
