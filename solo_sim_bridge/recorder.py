"""The recorder node: every topic of the graph into one MCAP file (see :mod:`.bag`).

By default messages are written as CDR, serialised again from the received message (decoded
values are what is recorded; rclpy leaves CDR padding bytes undefined anyway). Raw
subscriptions (``raw=True``: the CDR bytes as they came, no deserialisation) cost far less — in
the single-process graph they cut 0.4 ms of a 2 ms tick — but with rclpy 7.1.6 / Fast DDS 2.14
from PyPI they now and then received nothing at all from one writer *in another process* for a
whole run (seen in about half of the multi-process stand runs: no ``joint_commands`` in the
recording while the bridge got every one); typed subscriptions never showed it. So raw is used
only where every writer lives in the recorder's own process (``solo-launch --single-process``),
and the launch tests check every topic's count in both layouts. Without a path the node only
counts messages (the launcher's summary uses the counts either way).

Self-healing subscriptions: with Fast DDS 2.14 from PyPI a reader now and then never matches
one writer (seen for typed subscriptions too: a whole run without ``joint_commands``, or a
restarted recorder that heard nothing from the sim bridge). Every topic but ``cmd_vel`` is
published every tick, so a topic that stays silent for ``STALL_CHECK_S`` while others flow and
the graph still lists a publisher for it is re-subscribed (a new reader matches afresh), with
a warning; ``resubscriptions`` counts them.

Status file: with ``status_path`` set the node writes its counts and the latest ``clock`` stamp
there as JSON (replaced atomically) with every flush and when it closes. ``solo-launch`` reads
it instead of subscribing to every topic a second time when a separate recorder process runs.
"""

from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message

from solo_msgs_py import topics
from solo_msgs_py.definitions import message_class
from solo_msgs_py.qos import RECORDER_QOS
from solo_msgs_py.spinning import run_node_process
from solo_sim_bridge.bag import (
    DEFAULT_FLUSH_INTERVAL_S,
    BagWriter,
    absolute_topic,
    stamp_ns_from_cdr,
)

FLUSH_TIMER_S = DEFAULT_FLUSH_INTERVAL_S  # s wall: flush even when no message arrives
STALL_CHECK_S = 1.0  # s wall: a per-tick topic silent this long (others flowing) is re-subscribed
EVENT_TOPICS = (topics.CMD_VEL.name,)  # published only now and then: silence is normal


class RecorderNode(Node):
    """Records ``topic_specs`` to ``path`` (or only counts them when ``path`` is empty)."""

    def __init__(
        self,
        path: str = "",
        topic_specs: tuple[topics.TopicSpec, ...] = topics.ALL_TOPICS,
        *,
        qos: QoSProfile = RECORDER_QOS,
        node_name: str = topics.RECORDER_NODE,
        raw: bool = False,
        **node_kwargs,
    ) -> None:
        super().__init__(node_name, **node_kwargs)
        self.declare_parameter("path", path)
        path = self.get_parameter("path").value
        self.declare_parameter("raw", raw)
        raw = bool(self.get_parameter("raw").value)
        self.declare_parameter("status_path", "")
        self._status_path = self.get_parameter("status_path").value
        self.writer = BagWriter(path) if path else None
        self.counts: dict[str, int] = {}
        self.resubscriptions = 0
        self._readers: dict[str, tuple] = {}  # topic -> (subscription, how to make it)
        self._counts_at_check: dict[str, int] = {}
        self.latest_stamp_ns: int | None = None  # sim time of the last /clock seen
        self._clock_topic = absolute_topic(self.resolve_topic_name(topics.CLOCK.name))
        for spec in topic_specs:
            name = absolute_topic(self.resolve_topic_name(spec.name))
            self.counts[name] = 0
            if self.writer is not None:
                self.writer.add_topic(name, spec.type_name)
            if raw:
                callback = functools.partial(self._on_message, name)
            else:
                callback = functools.partial(self._on_typed_message, name)
            make = (message_class(spec.type_name), spec.name, callback, qos)
            self._readers[name] = (self.create_subscription(*make, raw=raw), make, raw)
        self._watched = [
            name
            for name in self._readers
            if name not in {absolute_topic(self.resolve_topic_name(t)) for t in EVENT_TOPICS}
        ]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(FLUSH_TIMER_S, self._flush, clock=steady)
        self.create_timer(STALL_CHECK_S, self._resubscribe_stalled, clock=steady)
        self.get_logger().info(
            f"recording {len(topic_specs)} topics to {path}" if path else "counting messages"
        )

    def _on_typed_message(self, topic: str, msg: object) -> None:
        self._on_message(topic, serialize_message(msg))

    def _on_message(self, topic: str, data: bytes) -> None:
        self.counts[topic] += 1
        if topic == self._clock_topic:
            self.latest_stamp_ns = stamp_ns_from_cdr(data)
        if self.writer is not None and not self.writer.closed:
            self.writer.write(topic, data, receive_time_ns=time.time_ns())

    def stalled_topics(self, publishers: dict[str, int]) -> list[str]:
        """Per-tick topics without a message since the last check while others got some and
        ``publishers[topic]`` (the graph's publisher count) is not zero."""
        before = self._counts_at_check
        self._counts_at_check = dict(self.counts)
        if not before or not any(self.counts[t] > before[t] for t in self.counts):
            return []  # nothing flows (start-up, a paused or finished run): no judgement
        return [
            t for t in self._watched if self.counts[t] == before[t] and publishers.get(t, 0) > 0
        ]

    def _resubscribe_stalled(self) -> None:
        publishers = {t: self.count_publishers(t) for t in self._watched}
        for topic in self.stalled_topics(publishers):
            subscription, make, raw = self._readers[topic]
            self.destroy_subscription(subscription)
            self._readers[topic] = (self.create_subscription(*make, raw=raw), make, raw)
            self.resubscriptions += 1
            self.get_logger().warning(
                f"{topic}: no message for {STALL_CHECK_S} s although "
                f"{publishers[topic]} publisher(s) exist: subscribed again",
                throttle_duration_sec=5.0,
            )

    def _flush(self) -> None:
        if self.writer is not None and not self.writer.closed:
            self.writer.flush()
        self.write_status()

    def write_status(self) -> None:
        """Counts and latest clock stamp to ``status_path`` (if set), replaced atomically."""
        if not self._status_path:
            return
        path = Path(self._status_path)
        scratch = path.with_name(path.name + ".tmp")
        status = {"counts": self.counts, "latest_stamp_ns": self.latest_stamp_ns}
        scratch.write_text(json.dumps(status))
        os.replace(scratch, path)

    def close(self) -> None:
        """Finish the MCAP file (summary and footer) and the status file. Safe to call twice."""
        if self.writer is not None:
            self.writer.close()
        self.write_status()


def main(args: list[str] | None = None) -> None:
    """``python -m solo_sim_bridge.recorder --ros-args -p path:=run.mcap``."""
    run_node_process([RecorderNode], args, announce=False, close=lambda node: node.close())


if __name__ == "__main__":
    main()
