"""``solo-replay``: republish an MCAP recording (see :mod:`.bag`) with its recorded timing.

The messages go out as the raw CDR bytes of the recording (no deserialisation), one publisher
per recorded topic, in log-time order; the wall delay between two messages is their log-time
difference divided by ``--rate``. Log time is sim time (the header stamps), and ``/clock`` is a
recorded topic like any other, so nodes running with ``use_sim_time`` follow the replay.

Layers, so the reading and the timing are testable without ROS:

- :func:`load_recording` -> :class:`Recording`: topics, counts, and the messages in log-time
  order (streamed through the chunk index of a complete file; a truncated file, writer killed,
  is read up to its last complete record, sorted in memory, and flagged);
- :func:`select_topics`: the ``--topics`` filter (relative or absolute names);
- :func:`schedule`: messages -> :class:`ScheduledMessage` ``(wall_offset_s, topic, data)``;
- :class:`ReplayNode`: the publishers, the wait for subscribers and the timed publishing loop.
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import rclpy
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from solo_msgs_py.definitions import message_class
from solo_msgs_py.local_dds import configure_local_dds
from solo_sim_bridge.bag import RawMessage, absolute_topic, iter_raw_messages

PROG = "solo-replay"
REPLAY_NODE = "replay"
EXIT_OK = 0
EXIT_USAGE = 2  # bad arguments, missing or unreadable file (argparse uses 2 as well)
EXIT_INTERRUPTED = 130  # Ctrl-C, the shell convention 128 + SIGINT
NS_PER_S = 1_000_000_000  # ns per s
DEFAULT_RATE = 1.0  # sim seconds per wall second
DEFAULT_WAIT_TIMEOUT_S = 5.0  # s wall: longest wait for subscribers before starting anyway
SUBSCRIBER_POLL_S = 0.05  # s wall between two checks of the subscription counts
ACK_TIMEOUT_S = 1.0  # s wall: longest wait, at the end, for reliable readers to acknowledge
REPLAY_QUEUE_DEPTH = 1000  # messages per publisher: ~2 s of the 500 Hz topics at rate 1
CLOCK_TOPIC = "/clock"

REPLAY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=REPLAY_QUEUE_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Reliable and deep: a subscriber that stalls for a few tens of ms loses nothing. Compatible
with reliable and best-effort (rclpy's ``/clock`` time source) readers."""

# What a damaged file can raise from the mcap library besides McapError.
_READ_ERRORS = (McapError, struct.error, EOFError, ValueError, RuntimeError, OSError)


class RecordingError(Exception):
    """A recording that cannot be replayed (missing, not MCAP, no readable message)."""


class ScheduledMessage(NamedTuple):
    """One message of a replay pass."""

    wall_offset_s: float  # s wall time after the start of the pass
    topic: str  # absolute topic name
    data: bytes  # raw CDR bytes as recorded


@dataclass(frozen=True)
class Recording:
    """An opened recording. ``topic_types``/``counts`` cover topics with at least one message.

    ``truncated`` is True when the file ends before its footer (writer killed): then only
    ``counts`` messages were readable and ``problem`` says why reading stopped.
    """

    path: Path
    topic_types: dict[str, str]  # absolute topic -> ``pkg/msg/Name``
    counts: dict[str, int]  # absolute topic -> messages in the (readable part of the) file
    truncated: bool = False
    problem: str = ""
    _sorted: tuple[RawMessage, ...] | None = field(default=None, repr=False)

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(sorted(self.topic_types))

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """The messages of ``topics`` (absolute names; default all) in log-time order.

        Ties keep file order. May be called again for another pass (``--loop``). Raises
        :class:`RecordingError` if a complete file turns out damaged while streaming.
        """
        wanted = set(self.topic_types if topics is None else topics)
        if self._sorted is not None:
            yield from (m for m in self._sorted if m.topic in wanted)
            return
        try:
            with open(self.path, "rb") as stream:
                reader = SeekingReader(stream)
                for schema, channel, record in reader.iter_messages(
                    topics=sorted(wanted), log_time_order=True
                ):
                    yield RawMessage(
                        channel.topic,
                        schema.name if schema else "",
                        record.log_time,
                        record.publish_time,
                        bytes(record.data),
                    )
        except _READ_ERRORS as exc:
            raise RecordingError(f"{self.path}: damaged MCAP while reading: {exc}") from exc


def _load_indexed(path: Path) -> Recording | None:
    """A complete file with a chunk index: topics and counts from the summary, else None."""
    try:
        with open(path, "rb") as stream:
            summary = SeekingReader(stream).get_summary()
    except _READ_ERRORS:
        return None  # no footer: truncated (or not MCAP, which the linear read will say)
    if summary is None or not summary.chunk_indexes or summary.statistics is None:
        return None
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    for channel_id, n in summary.statistics.channel_message_counts.items():
        channel = summary.channels[channel_id]
        if n == 0:
            continue
        schema = summary.schemas.get(channel.schema_id)
        counts[channel.topic] = counts.get(channel.topic, 0) + n
        types[channel.topic] = schema.name if schema else ""
    return Recording(path, types, counts)


def load_recording(path: str | Path) -> Recording:
    """Open an MCAP recording for replay; :class:`RecordingError` with a clear message if not.

    A complete file is streamed at replay time through its chunk index; any other readable file
    (truncated, no index) is read now up to its last complete record and sorted by log time.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    indexed = _load_indexed(path)
    if indexed is not None:
        return indexed
    messages: list[RawMessage] = []
    problem = ""
    try:
        with open(path, "rb") as stream:
            for msg in iter_raw_messages(stream):
                messages.append(msg)
    except _READ_ERRORS as exc:
        problem = str(exc).rstrip(": ") or type(exc).__name__
    if not messages:
        reason = f" ({problem})" if problem else ""
        raise RecordingError(f"{path}: not a readable MCAP recording, no message found{reason}")
    messages.sort(key=lambda m: m.log_time_ns)  # stable: ties keep file order
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    for msg in messages:
        counts[msg.topic] = counts.get(msg.topic, 0) + 1
        types[msg.topic] = msg.type_name
    # Without an exception the stream reached its footer: a complete file without an index.
    return Recording(path, types, counts, bool(problem), problem, tuple(messages))


def select_topics(available: Iterable[str], requested: Sequence[str] | None) -> tuple[str, ...]:
    """The absolute names of ``requested`` (relative or absolute), all ``available`` if None.

    Raises ``ValueError`` naming the unknown topics and listing the recording's topics.
    """
    available = tuple(sorted(available))
    if not requested:
        return available
    chosen: list[str] = []
    unknown: list[str] = []
    for name in requested:
        topic = absolute_topic(name.strip())
        if topic not in available:
            unknown.append(name)
        elif topic not in chosen:
            chosen.append(topic)
    if unknown:
        raise ValueError(
            f"topics not in the recording: {', '.join(unknown)}; "
            f"the recording has: {', '.join(available)}"
        )
    return tuple(chosen)


def schedule(messages: Iterable[RawMessage], rate: float) -> Iterator[ScheduledMessage]:
    """When to publish each message of one pass, relative to the pass start.

    ``messages`` must be in log-time order (``ValueError`` otherwise). The offset of a message is
    ``(log_time - first log_time) / rate`` [s wall]; ``rate == 0`` means as fast as possible
    (every offset 0).
    """
    if not math.isfinite(rate) or rate < 0.0:
        raise ValueError(f"rate must be finite and >= 0, got {rate}")
    first_ns: int | None = None
    previous_ns: int | None = None
    for msg in messages:
        if first_ns is None:
            first_ns = msg.log_time_ns
        if previous_ns is not None and msg.log_time_ns < previous_ns:
            raise ValueError(
                f"messages not in log-time order: {msg.topic} at {msg.log_time_ns} ns "
                f"after {previous_ns} ns"
            )
        previous_ns = msg.log_time_ns
        offset_s = 0.0 if rate == 0.0 else (msg.log_time_ns - first_ns) / NS_PER_S / rate
        yield ScheduledMessage(offset_s, msg.topic, msg.data)


@dataclass
class ReplayStats:
    """What a replay published (all passes together)."""

    counts: dict[str, int] = field(default_factory=dict)  # absolute topic -> messages published
    first_log_ns: int | None = None  # ns sim time of the first message read
    last_log_ns: int | None = None  # ns sim time of the last message read
    wall_s: float = 0.0  # s wall time spent publishing
    passes: int = 0  # complete passes over the recording

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    @property
    def sim_span_s(self) -> float:
        """s sim time between the first and the last message of a pass."""
        if self.first_log_ns is None or self.last_log_ns is None:
            return 0.0
        return (self.last_log_ns - self.first_log_ns) / NS_PER_S

    def observe(self, messages: Iterable[RawMessage]) -> Iterator[RawMessage]:
        """Pass ``messages`` through, noting their sim-time span."""
        for msg in messages:
            if self.first_log_ns is None or msg.log_time_ns < self.first_log_ns:
                self.first_log_ns = msg.log_time_ns
            if self.last_log_ns is None or msg.log_time_ns > self.last_log_ns:
                self.last_log_ns = msg.log_time_ns
            yield msg

    def summary(self) -> str:
        lines = [
            f"replayed {self.total} messages on {len(self.counts)} topics: "
            f"{self.sim_span_s:.3f} s of sim time in {self.wall_s:.3f} s of wall time"
            + (f" ({self.passes} passes)" if self.passes > 1 else "")
        ]
        lines += [f"  {topic:24s} {n}" for topic, n in sorted(self.counts.items())]
        return "\n".join(lines)


class ReplayNode(Node):
    """One raw publisher per topic of ``topic_types`` (absolute names, recorded types)."""

    def __init__(
        self,
        topic_types: dict[str, str],
        *,
        qos: QoSProfile = REPLAY_QOS,
        node_name: str = REPLAY_NODE,
        **node_kwargs,
    ) -> None:
        super().__init__(node_name, **node_kwargs)
        self._raw_publishers = {
            topic: self.create_publisher(message_class(type_name), topic, qos)
            for topic, type_name in sorted(topic_types.items())
        }

    def missing_subscribers(self, minimum: int) -> list[str]:
        """Topics whose publisher has fewer than ``minimum`` matched subscriptions."""
        return [
            topic
            for topic, pub in self._raw_publishers.items()
            if pub.get_subscription_count() < minimum
        ]

    def wait_for_subscribers(self, minimum: int, timeout_s: float) -> list[str]:
        """Wait until every publisher has ``minimum`` subscribers, at most ``timeout_s`` [s wall].

        Discovery runs in the middleware's threads, so no spinning is needed. Returns the
        topics still short of subscribers (empty on success).
        """
        deadline = time.monotonic() + timeout_s
        missing = self.missing_subscribers(minimum)
        while missing and time.monotonic() < deadline:
            time.sleep(SUBSCRIBER_POLL_S)
            missing = self.missing_subscribers(minimum)
        return missing

    def play(
        self,
        messages: Iterable[RawMessage],
        rate: float,
        stats: ReplayStats | None = None,
        stop: threading.Event | None = None,
    ) -> ReplayStats:
        """Publish one pass of ``messages`` (log-time order) at ``rate``; returns ``stats``.

        Timing is against the pass start (no drift); a late message goes out at once. ``stop``
        ends the pass early (a test or another thread); counts are updated as messages go out.
        """
        stats = ReplayStats() if stats is None else stats
        start = time.monotonic()
        try:
            for item in schedule(stats.observe(messages), rate):
                if stop is not None and stop.is_set():
                    return stats
                delay = start + item.wall_offset_s - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                if not self.context.ok():
                    # rclpy's signal handler shut the context down (SIGINT, SIGTERM) without a
                    # KeyboardInterrupt: so it does when SIGINT was ignored at start-up, as in a
                    # shell's background job. Publishing now would raise "context is invalid".
                    raise ExternalShutdownException()
                self._raw_publishers[item.topic].publish(item.data)
                stats.counts[item.topic] = stats.counts.get(item.topic, 0) + 1
            stats.passes += 1
        finally:
            stats.wall_s += time.monotonic() - start
        return stats

    def wait_for_acknowledgements(self, timeout_s: float = ACK_TIMEOUT_S) -> bool:
        """Wait (bounded, total ``timeout_s`` [s wall]) until reliable readers have every sample.

        Without it the last samples of a pass can be lost when the node is destroyed. Readers
        acknowledge on the writer's periodic heartbeat (seconds in Fast DDS), so the data is
        usually delivered well before this returns False on its timeout; no warning then.
        """
        deadline = time.monotonic() + timeout_s
        acked = True
        for pub in self._raw_publishers.values():
            remaining = max(0.0, deadline - time.monotonic())
            acked &= pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * NS_PER_S)))
        return acked


def _positive_or_zero(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from exc
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f"must be finite and >= 0, got {text}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from exc
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Republish an MCAP recording of solo-launch (or of the recorder node) on ROS 2 with "
            "its recorded timing. Messages go out raw, in log-time (= sim-time) order, "
            "including /clock, so nodes run with use_sim_time follow the replay. DDS stays on "
            "this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); set ROS_DOMAIN_ID to the "
            "domain of the nodes that should receive it."
        ),
        epilog=(
            "examples:\n"
            f"  {PROG} run.mcap                          replay everything in real time\n"
            f"  {PROG} run.mcap --rate 0.5               at half speed\n"
            f"  {PROG} run.mcap --rate 0                 as fast as possible\n"
            f"  {PROG} run.mcap --topics clock joint_states imu --wait-subscribers 1\n"
            f"  {PROG} run.mcap --loop                   until Ctrl-C\n"
            f"  {PROG} run.mcap --ros-args -r /joint_states:=/replayed/joint_states\n"
            "\n"
            "exit status: 0 done, 2 bad arguments or unreadable file, 130 interrupted.\n"
            "A truncated file (recorder killed) is replayed up to its last complete record "
            "with a warning; 'python -m solo_sim_bridge.bag recover' repairs it for good."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("path", type=Path, metavar="PATH.mcap", help="the recording")
    parser.add_argument(
        "--rate",
        type=_positive_or_zero,
        default=DEFAULT_RATE,
        help="sim seconds per wall second (default 1); 0 = as fast as possible",
    )
    parser.add_argument(
        "--fast",
        action="store_true",
        help="as fast as possible (same as --rate 0); subscribers may drop messages",
    )
    parser.add_argument(
        "--topics",
        nargs="+",
        metavar="T",
        help="replay only these topics (relative or absolute names; default all)",
    )
    parser.add_argument(
        "--wait-subscribers",
        type=_non_negative_int,
        default=0,
        metavar="N",
        help="before starting, wait until every replayed topic has N subscribers (default 0)",
    )
    parser.add_argument(
        "--wait-timeout",
        type=_positive_or_zero,
        default=DEFAULT_WAIT_TIMEOUT_S,
        metavar="S",
        help=f"longest wait for subscribers in s, then start anyway (default "
        f"{DEFAULT_WAIT_TIMEOUT_S:g})",
    )
    parser.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    return parser


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _warn(message: str) -> None:
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def main(args: Sequence[str] | None = None) -> int:
    """``solo-replay PATH.mcap [options] [--ros-args ...]``; ``args`` excludes the program name.

    Returns the exit status (0 done, 2 usage or unreadable file, 130 interrupted).
    """
    configure_local_dds()
    argv = list(sys.argv[1:] if args is None else args)
    options = build_parser().parse_args(remove_ros_args([PROG, *argv])[1:])
    rate = 0.0 if options.fast else options.rate
    try:
        recording = load_recording(options.path)
        topics = select_topics(recording.topics, options.topics)
    except (RecordingError, ValueError) as exc:
        return _error(str(exc))
    except KeyboardInterrupt:  # a long read of a big truncated file
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if recording.truncated:
        _warn(
            f"{options.path} is truncated (writer killed?): replaying its "
            f"{sum(recording.counts.values())} readable messages ({recording.problem})"
        )
    if CLOCK_TOPIC in recording.topic_types and CLOCK_TOPIC not in topics:
        _warn("/clock is not replayed: nodes with use_sim_time will not see time advance")

    rclpy.init(args=[PROG, *argv])
    node = None
    stats = ReplayStats()
    status = EXIT_OK
    try:
        node = ReplayNode({t: recording.topic_types[t] for t in topics})
        if options.wait_subscribers > 0:
            missing = node.wait_for_subscribers(options.wait_subscribers, options.wait_timeout)
            if missing:
                _warn(
                    f"after {options.wait_timeout:g} s, fewer than {options.wait_subscribers} "
                    f"subscribers on: {', '.join(missing)}; starting anyway"
                )
        while True:
            node.play(recording.messages(topics), rate, stats)
            if not options.loop:
                break
        node.wait_for_acknowledgements()
    except (KeyboardInterrupt, ExternalShutdownException):
        status = EXIT_INTERRUPTED
        print(f"{PROG}: interrupted", file=sys.stderr)
    except RecordingError as exc:
        _warn(f"stopped early: {exc}")
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    print(stats.summary())
    return status


if __name__ == "__main__":
    raise SystemExit(main())
