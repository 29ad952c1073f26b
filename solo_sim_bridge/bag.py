"""MCAP recordings in the rosbag2 layout (CONTRACT.md), without rosbag2.

- one schema per message type, encoding ``ros2msg``, data = the full definition text;
- one channel per topic (absolute name), message encoding ``cdr``;
- messages are CDR bytes, written as given (the recorder serialises what it received);
- log time = the sim time of the message's header stamp (or, for ``rosgraph_msgs/Clock``, its
  ``clock`` field); a message without a stamp gets the latest sim time seen.

Crash safety: messages go into LZ4-compressed chunks of at most ``chunk_size`` bytes, and at least
every ``flush_interval_s`` the chunk in progress is finished and the file flushed to the OS. A
chunk still being filled lives only in the writer's memory, so finishing it by time, not only by
size, is what bounds the loss: a writer killed with SIGKILL leaves a file readable up to its
last finished chunk, about one flush interval (0.1 s wall) behind the messages it received.
:func:`recover` turns such a truncated file into a complete one (summary, indexes, footer).
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, BinaryIO

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from solo_msgs_py.definitions import full_definition

PROFILE = "ros2"
LIBRARY = "solo12-locomotion"
DEFAULT_CHUNK_SIZE = 256 * 1024  # bytes: an upper bound; the flush interval finishes most chunks
DEFAULT_FLUSH_INTERVAL_S = 0.1  # s wall between finishing the chunk in progress + file flushes
STAMPED_TYPES = frozenset(
    {
        "sensor_msgs/msg/JointState",
        "sensor_msgs/msg/Imu",
        "nav_msgs/msg/Odometry",
        "geometry_msgs/msg/TwistStamped",
        "rosgraph_msgs/msg/Clock",
    }
)
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time after the 4-byte CDR header (LE)
_STAMP_BE = struct.Struct(">iI")
QOS_METADATA = (
    "- history: 1\n  depth: 20\n  reliability: 1\n  durability: 2\n"
    "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  avoid_ros_namespace_conventions: false\n"
)


def stamp_ns_from_cdr(data: bytes) -> int | None:
    """The leading ``builtin_interfaces/Time`` of a stamped message's CDR bytes, in ns."""
    if len(data) < 12:
        return None
    big_endian = data[1] == 0x00  # CDR_BE = 0x0000, CDR_LE = 0x0001
    sec, nanosec = (_STAMP_BE if big_endian else _STAMP).unpack_from(data, 4)
    if sec < 0:
        return None
    return sec * 1_000_000_000 + nanosec


def absolute_topic(name: str) -> str:
    return name if name.startswith("/") else "/" + name


class BagWriter:
    """Writes raw CDR messages to an MCAP file, rosbag2 style. Not thread-safe."""

    def __init__(
        self,
        path: str | Path,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.LZ4)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._sequence: dict[str, int] = {}
        self._latest_ns = 0
        self._flush_interval = flush_interval_s
        self._last_flush = time.monotonic()
        self.counts: dict[str, int] = {}
        self.closed = False

    def add_topic(self, topic: str, type_name: str) -> None:
        """Register a topic (absolute name) and its type before writing to it."""
        topic = absolute_topic(topic)
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=full_definition(type_name).encode()
            )
        channel_id = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": QOS_METADATA},
        )
        self._channels[topic] = (channel_id, type_name)
        self._sequence[topic] = 0
        self.counts[topic] = 0

    def write(
        self,
        topic: str,
        data: bytes,
        receive_time_ns: int | None = None,
        log_time_ns: int | None = None,
    ) -> int:
        """Write one serialized message; returns the log time used [ns sim time].

        ``log_time_ns`` overrides the stamp-derived log time (used when copying a bag).
        """
        topic = absolute_topic(topic)
        channel_id, type_name = self._channels[topic]
        log_ns = log_time_ns
        if log_ns is None and type_name in STAMPED_TYPES:
            log_ns = stamp_ns_from_cdr(data)
        if log_ns is None:
            log_ns = self._latest_ns
        else:
            self._latest_ns = max(self._latest_ns, log_ns)
        self._sequence[topic] += 1
        publish_ns = receive_time_ns if receive_time_ns is not None else log_ns
        self._writer.add_message(
            channel_id,
            log_time=log_ns,
            data=bytes(data),
            publish_time=publish_ns,
            sequence=self._sequence[topic],
        )
        self.counts[topic] += 1
        if time.monotonic() - self._last_flush > self._flush_interval:
            self.flush()
        return log_ns

    def flush(self) -> None:
        """Finish the chunk in progress (if any) and flush the file to the OS: whatever was
        written so far survives a SIGKILL of this process (not a power cut: no fsync)."""
        self._writer.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finish the file (summary, indexes, footer). Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        self._writer.finish()
        self._file.close()


@dataclass(frozen=True)
class RawMessage:
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def iter_raw_messages(stream: IO[bytes], tolerate_truncation: bool = False) -> Iterator[RawMessage]:
    """Messages of an MCAP stream in file order, read record by record (no summary needed).

    With ``tolerate_truncation`` a file cut short (writer killed) ends the iteration at the
    last complete record instead of raising.
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    reader = StreamReader(stream, skip_magic=False, emit_chunks=False, validate_crcs=True)
    records = reader.records
    while True:
        try:
            record = next(records)
        except StopIteration:
            return
        except (McapError, struct.error, EOFError, ValueError, RuntimeError) as exc:
            if tolerate_truncation:
                return
            raise McapError(f"corrupt or truncated MCAP: {exc}") from exc
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels[record.channel_id]
            schema = schemas.get(channel.schema_id)
            yield RawMessage(
                channel.topic,
                schema.name if schema else "",
                record.log_time,
                record.publish_time,
                bytes(record.data),
            )


def recover(source: str | Path, destination: str | Path) -> dict[str, int]:
    """Copy every readable message of a (possibly truncated) MCAP into a complete new file.

    Returns the per-topic message counts of the recovered file.
    """
    writer = BagWriter(destination)
    with open(source, "rb") as f:
        for msg in iter_raw_messages(f, tolerate_truncation=True):
            writer.add_topic(msg.topic, msg.type_name)
            writer.write(msg.topic, msg.data, msg.publish_time_ns, log_time_ns=msg.log_time_ns)
        writer.close()
    return dict(writer.counts)


def main(argv: list[str] | None = None) -> int:
    """``python -m solo_sim_bridge.bag recover IN.mcap OUT.mcap`` / ``info FILE.mcap``."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m solo_sim_bridge.bag",
        description="Inspect or recover MCAP recordings of solo-launch.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser(
        "recover", help="rewrite a truncated recording (writer killed) as a complete file"
    )
    rec.add_argument("source", type=Path)
    rec.add_argument("destination", type=Path)
    info = sub.add_parser("info", help="per-topic message counts and time range")
    info.add_argument("path", type=Path)
    args = parser.parse_args(argv)
    if args.command == "recover":
        counts = recover(args.source, args.destination)
        total = sum(counts.values())
        print(f"recovered {total} messages on {len(counts)} topics into {args.destination}")
        for topic, n in sorted(counts.items()):
            print(f"  {topic:24s} {n}")
        return 0
    counts: dict[str, int] = {}
    first = last = None
    with open(args.path, "rb") as f:
        for msg in iter_raw_messages(f, tolerate_truncation=True):
            counts[msg.topic] = counts.get(msg.topic, 0) + 1
            first = msg.log_time_ns if first is None else min(first, msg.log_time_ns)
            last = msg.log_time_ns if last is None else max(last, msg.log_time_ns)
    span = (last - first) / 1e9 if first is not None and last is not None else 0.0
    print(f"{args.path}: {sum(counts.values())} messages, {span:.3f} s of sim time")
    for topic, n in sorted(counts.items()):
        print(f"  {topic:24s} {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
