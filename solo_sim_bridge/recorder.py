"""The recorder node: every topic of the graph into one MCAP file (see :mod:`.bag`).

By default messages are written as CDR, serialised again from the received message (decoded
values are what is recorded, with zero padding: :func:`solo_msgs_py.cdr.canonical_writer`, the
very bytes the graph's nodes publish, where rclpy's serializer leaves the padding undefined and
two identical runs recorded different bytes). Raw subscriptions (``raw=True``: the CDR bytes as
they came, no deserialisation) cost far less: in the single-process graph they cut 0.4 ms of a
2 ms tick, and a recorder process used 4.1-4.9 s of CPU on an 8 s trot against 7.6-7.8 s
typed (round 20). ``solo-launch`` records raw in every layout; the graph's nodes publish
canonical bytes, so a multi-process recording is the same, byte for byte, either way (all 11
topics of that trot).

Raw subscriptions and a writer in another process: with rclpy 7.1.6 / Fast DDS 2.14 from PyPI a
raw reader now and then never hears one writer (in an earlier round about half of the
multi-process stand runs recorded no ``joint_commands`` while the bridge got every one; in
round 20, 4 of 48 runs had a reader go silent). The self-healing below subscribes such a topic
again, and the writer's history (500 samples of every per-tick topic, :mod:`solo_msgs_py.qos`)
brings back what the silent reader missed: those runs recorded every message. The launch tests
check every topic's count in both layouts. Without a path the node only counts messages (the
launcher's summary uses the counts either way).

Self-healing subscriptions: with Fast DDS 2.14 from PyPI a reader now and then never matches
one writer (raw ones more often, above; seen for typed subscriptions too: a whole run without
``joint_commands``, or a restarted recorder that heard nothing from the sim bridge). Every
topic but ``cmd_vel`` is published every tick, so a topic that stays silent for
``STALL_CHECK_S`` while others flow and the graph still lists a publisher for it is
re-subscribed (a new reader matches afresh), with a warning; ``resubscriptions`` counts them.

History: every publisher of the graph offers its recent samples to a reader that matches late
(transient-local, :func:`solo_msgs_py.qos.offered`), and the recorder asks for them, so what it
records does not hang on how fast discovery was (a reader matched after tick 0's command was
sent used to miss it). A topic with a writer that offers no history (an outside tool such as
``ros2 topic pub``) is subscribed again without asking for it (the incompatible-QoS event), so
that writer is recorded too. A sample that comes twice (tick 0 sent again at start-up, history
given once more to a new reader) is recorded once: same topic, same stamp, same bytes.

Status file: with ``status_path`` set the node writes its counts and the latest ``clock`` stamp
there as JSON (replaced atomically) with every flush and when it closes. ``solo-launch`` reads
it instead of subscribing to every topic a second time when a separate recorder process runs.
"""

from __future__ import annotations

import functools
import json
import os
import time
from collections import OrderedDict
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message

from solo_msgs_py import topics
from solo_msgs_py.cdr import canonical_writer
from solo_msgs_py.definitions import message_class
from solo_msgs_py.qos import RECORDER_QOS, with_history
from solo_msgs_py.spinning import run_node_process
from solo_sim_bridge.bag import (
    DEFAULT_FLUSH_INTERVAL_S,
    STAMPED_TYPES,
    BagWriter,
    absolute_topic,
    stamp_ns_from_cdr,
)

FLUSH_TIMER_S = DEFAULT_FLUSH_INTERVAL_S  # s wall: flush even when no message arrives
# s wall: a per-tick topic silent this long (others flowing) is re-subscribed. A stall is found
# within two checks, and the writer's 500-sample history must still hold the ticks it missed:
# 0.5 s is 350 ticks for the standing graph, lockstep's fastest (real-time factor up to 1.4).
STALL_CHECK_S = 0.25
EVENT_TOPICS = (topics.CMD_VEL.name,)  # published only now and then: silence is normal
# stamps per topic remembered to spot a sample that comes twice: more than a writer's history
# (500 samples, solo_msgs_py.qos), all of which a new reader may be given
REPEAT_MEMORY = 1024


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
        self.repeats = 0  # samples that came twice, recorded once
        self._readers: dict[str, tuple] = {}  # topic -> (subscription, how to make it)
        # stamped topics: stamp -> the bytes recorded for it, the newest REPEAT_MEMORY
        self._recent: dict[str, OrderedDict[int, bytes]] = {}
        self._without_history: set[str] = set()  # topics re-subscribed without asking for it
        self._fallback_due: set[str] = set()  # topics with a writer that offers no history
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
                # The padded types through solo_msgs_py.cdr's writers: serialize_message
                # leaves the padding uninitialised, and two identical runs would record
                # different bytes.
                serialize = canonical_writer(spec.type_name) or serialize_message
                callback = functools.partial(self._on_typed_message, name, serialize)
            if spec.type_name in STAMPED_TYPES:
                self._recent[name] = OrderedDict()
            make = (message_class(spec.type_name), spec.name, callback, qos)
            self._readers[name] = (self._subscribe(name, make, raw), make, raw)
        self._event_topics = {absolute_topic(self.resolve_topic_name(t)) for t in EVENT_TOPICS}
        self._watched = [name for name in self._readers if name not in self._event_topics]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(FLUSH_TIMER_S, self._flush, clock=steady)
        self.create_timer(STALL_CHECK_S, self._resubscribe_stalled, clock=steady)
        if path:  # a counter alone (the launcher's monitor) says nothing on the user's terminal
            self.get_logger().info(f"recording {len(topic_specs)} topics to {path}")

    def _subscribe(self, topic: str, make: tuple, raw: bool):
        """A reader for ``topic`` asking for the writers' history, unless one of them offered
        none; then without (``make`` holds the profile)."""
        msg_type, name, callback, qos = make
        if topic in self._without_history or qos.durability != DurabilityPolicy.VOLATILE:
            return self.create_subscription(msg_type, name, callback, qos, raw=raw)
        events = SubscriptionEventCallbacks(
            incompatible_qos=lambda status, t=topic: self._fallback_due.add(t)
        )
        return self.create_subscription(
            msg_type, name, callback, with_history(qos), raw=raw, event_callbacks=events
        )

    def _resubscribe_without_history(self) -> None:
        """A writer that offers no history does not match a reader asking for it: subscribe
        that topic again without asking (outside the event callback, which runs on it)."""
        while self._fallback_due:
            topic = self._fallback_due.pop()
            if topic in self._without_history:
                continue
            self._without_history.add(topic)
            subscription, make, raw = self._readers[topic]
            self.destroy_subscription(subscription)
            self._readers[topic] = (self._subscribe(topic, make, raw), make, raw)
            self.get_logger().info(
                f"{topic}: a writer offers no history; recording it without (a reader that "
                "matches late misses what came before)"
            )

    def _on_typed_message(self, topic: str, serialize, msg: object) -> None:
        self._on_message(topic, serialize(msg))

    def _on_message(self, topic: str, data: bytes) -> None:
        recent = self._recent.get(topic)
        stamp = None if recent is None else stamp_ns_from_cdr(data)
        if stamp is not None:
            if recent.get(stamp) == data:
                self.repeats += 1
                return
            recent[stamp] = data
            if len(recent) > REPEAT_MEMORY:
                recent.popitem(last=False)
        self.counts[topic] += 1
        if topic == self._clock_topic:
            self.latest_stamp_ns = stamp
        if self.writer is not None and not self.writer.closed:
            self.writer.write(topic, data, receive_time_ns=time.time_ns(), log_time_ns=stamp)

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
            self._readers[topic] = (self._subscribe(topic, make, raw), make, raw)
            self.resubscriptions += 1
            self.get_logger().warning(
                f"{topic}: no message for {STALL_CHECK_S} s although "
                f"{publishers[topic]} publisher(s) exist: subscribed again",
                throttle_duration_sec=5.0,
            )

    def _flush(self) -> None:
        self._resubscribe_without_history()
        if self.writer is not None and not self.writer.closed:
            self.writer.flush()
        self.write_status()

    def write_status(self) -> None:
        """Counts and latest clock stamp to ``status_path`` (if set), replaced atomically."""
        if not self._status_path:
            return
        path = Path(self._status_path)
        scratch = path.with_name(path.name + ".tmp")
        status = {
            "counts": self.counts,
            "latest_stamp_ns": self.latest_stamp_ns,
            "repeats": self.repeats,
        }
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
