"""BagWriter recordings: readable by the official MCAP reader (CRCs checked) and by rosbags, log
time = sim time of the stamp, and still readable (then recoverable) after the writer was killed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader

from solo_msgs_py import convert, topics
from solo_msgs_py.definitions import message_class
from solo_sim_bridge.bag import (
    BagWriter,
    iter_raw_messages,
    main,
    recover,
    stamp_ns_from_cdr,
)

TICK_NS = 2_000_000  # ns, 500 Hz
START_NS = 3_000_000_000  # ns: the fixture starts at 3 s of sim time
QUAT = [0.0, 0.0, 0.0, 1.0]
SMALL_CHUNK = 2048  # bytes: many chunks, so a killed writer leaves a readable part
BAG_TOPICS = (
    topics.CLOCK,
    topics.JOINT_STATES,
    topics.IMU,
    topics.GROUND_TRUTH,
    topics.CMD_VEL,
)


def _tick_messages(k: int) -> list[tuple[str, object]]:
    """The messages of tick k: (relative topic, message); cmd_vel every 10th tick."""
    t = START_NS + k * TICK_NS
    q = np.sin(0.01 * k + np.arange(12))
    out: list[tuple[str, object]] = [
        (topics.CLOCK.name, convert.clock_to_msg(t)),
        (topics.JOINT_STATES.name, convert.joint_state_to_msg(t, q, 2 * q, 0.5 * q)),
        (topics.IMU.name, convert.imu_to_msg(t, QUAT, q[:3], q[3:6])),
        (
            topics.GROUND_TRUTH.name,
            convert.odometry_to_msg(t, "world", [0.0, 0.0, 0.24], QUAT, q[:3], q[3:6]),
        ),
    ]
    if k % 10 == 5:
        out.append((topics.CMD_VEL.name, convert.twist_to_msg(0.1 * k / 100, 0.0, 0.0)))
    return out


def _write(path: Path, n_ticks: int, chunk_size: int = 256 * 1024, close: bool = True):
    """Write ``n_ticks`` ticks; returns (writer, [(abs topic, expected log ns, bytes)])."""
    writer = BagWriter(path, chunk_size=chunk_size, flush_interval_s=float("inf"))  # size decides
    for spec in BAG_TOPICS:
        writer.add_topic(spec.name, spec.type_name)
    written: list[tuple[str, int, bytes]] = []
    for k in range(n_ticks):
        for topic, msg in _tick_messages(k):
            data = serialize_message(msg)
            log_ns = writer.write(topic, data)
            written.append(("/" + topic, log_ns, data))
    if close:
        writer.close()
    return writer, written


def test_stamp_ns_from_cdr() -> None:
    data = serialize_message(convert.joint_state_to_msg(5_000_000_123, *np.zeros((3, 12))))
    assert stamp_ns_from_cdr(data) == 5_000_000_123
    assert stamp_ns_from_cdr(serialize_message(convert.clock_to_msg(7))) == 7
    assert stamp_ns_from_cdr(b"\x00\x01\x00\x00") is None


def test_log_time_is_the_sim_stamp(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _, written = _write(path, 50)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        records = list(reader.iter_messages(log_time_order=False))
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert sorted(c.topic for c in summary.channels.values()) == sorted(
        "/" + s.name for s in BAG_TOPICS
    )
    assert summary.statistics.message_count == len(written)
    assert len(records) == len(written)
    latest = 0
    for (schema, channel, message), (topic, log_ns, data) in zip(records, written, strict=True):
        assert channel.topic == topic
        assert bytes(message.data) == data
        assert message.log_time == log_ns
        msg = deserialize_message(data, message_class(schema.name))
        if topic == "/clock":
            expected = convert.stamp_ns_of(msg.clock)
        elif topic == "/cmd_vel":
            expected = latest  # an unstamped Twist gets the latest sim time seen
        else:
            expected = convert.stamp_ns_of(msg.header.stamp)
        assert message.log_time == expected, topic
        latest = max(latest, expected)
    twist_times = [m.log_time for _, c, m in records if c.topic == "/cmd_vel"]
    assert twist_times == [START_NS + k * TICK_NS for k in range(5, 50, 10)]
    # Sequence numbers count per channel from 1.
    js = [m.sequence for _, c, m in records if c.topic == "/joint_states"]
    assert js == list(range(1, 51))


def test_unstamped_message_before_any_stamp_gets_zero(tmp_path: Path) -> None:
    path = tmp_path / "twist.mcap"
    writer = BagWriter(path)
    writer.add_topic("cmd_vel", "geometry_msgs/msg/Twist")
    assert writer.write("cmd_vel", serialize_message(convert.twist_to_msg(0.1, 0, 0))) == 0
    writer.close()
    writer.close()  # twice is fine


def test_explicit_log_time_overrides_the_stamp(tmp_path: Path) -> None:
    path = tmp_path / "override.mcap"
    writer = BagWriter(path)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    data = serialize_message(convert.clock_to_msg(1_000))
    assert writer.write("/clock", data, receive_time_ns=55, log_time_ns=99) == 99
    writer.close()
    with open(path, "rb") as f:
        ((_, _, message),) = make_reader(f, validate_crcs=True).iter_messages()
    assert (message.log_time, message.publish_time) == (99, 55)


def test_rosbags_reads_and_deserialises(tmp_path: Path) -> None:
    path = tmp_path / "rosbags.mcap"
    _, written = _write(path, 20)
    expected = {}
    for topic, _, data in written:
        expected.setdefault(topic, []).append(data)
    with AnyReader([path]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            "/" + s.name: s.type_name for s in BAG_TOPICS
        }
        got: dict[str, list] = {}
        for connection, timestamp, raw in reader.messages():
            got.setdefault(connection.topic, []).append(
                (timestamp, reader.deserialize(raw, connection.msgtype))
            )
    assert {t: len(v) for t, v in got.items()} == {t: len(v) for t, v in expected.items()}
    for k, (timestamp, js) in enumerate(got["/joint_states"]):
        original = deserialize_message(
            expected["/joint_states"][k], message_class(topics.JOINT_STATES.type_name)
        )
        assert timestamp == START_NS + k * TICK_NS
        assert list(js.name) == list(original.name)
        np.testing.assert_array_equal(js.position, original.position)
        np.testing.assert_array_equal(js.effort, original.effort)
    z = [odo.pose.pose.position.z for _, odo in got["/sim/ground_truth"]]
    np.testing.assert_array_equal(z, 0.24)


def _killed_copy(
    tmp_path: Path, n_ticks: int = 400, flush: bool = False
) -> tuple[Path, list[tuple[str, int, bytes]]]:
    """A recording whose writer 'died' (no close): the bytes the OS had at that moment, with
    the chunk in progress only in the writer's memory unless ``flush`` finished it."""
    live = tmp_path / "live.mcap"
    writer, written = _write(live, n_ticks, chunk_size=SMALL_CHUNK, close=False)
    if flush:
        writer.flush()
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(live.read_bytes())  # what a SIGKILL leaves: no summary, no footer
    writer.close()
    return killed, written


def _raw_list(path: Path, tolerate: bool) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as f:
        return [(m.topic, m.log_time_ns, m.data) for m in iter_raw_messages(f, tolerate)]


def test_killed_writer_leaves_a_readable_prefix(tmp_path: Path) -> None:
    killed, written = _killed_copy(tmp_path)
    got = _raw_list(killed, tolerate=True)
    # Everything up to the last complete chunk is there, in order; the open chunk is lost.
    assert 0.8 * len(written) < len(got) < len(written)
    assert got == written[: len(got)]
    with pytest.raises(McapError):
        _raw_list(killed, tolerate=False)


def test_a_flush_finishes_the_open_chunk_so_a_kill_loses_nothing_written_before(
    tmp_path: Path,
) -> None:
    killed, written = _killed_copy(tmp_path, flush=True)
    assert _raw_list(killed, tolerate=True) == written


def test_writing_finishes_a_chunk_once_the_flush_interval_passed(tmp_path: Path) -> None:
    """A big chunk still being filled is finished by time, so the loss is bounded in time."""
    live = tmp_path / "live.mcap"
    writer = BagWriter(live, chunk_size=1 << 30, flush_interval_s=0.0)  # size never decides
    writer.add_topic(topics.CLOCK.name, topics.CLOCK.type_name)
    clocks = [serialize_message(convert.clock_to_msg(START_NS + k * TICK_NS)) for k in range(20)]
    for data in clocks:
        writer.write(topics.CLOCK.name, data)
    killed = tmp_path / "killed.mcap"
    killed.write_bytes(live.read_bytes())
    writer.close()
    with open(killed, "rb") as f:
        assert [m.data for m in iter_raw_messages(f, tolerate_truncation=True)] == clocks


@pytest.mark.parametrize("fraction", [0.3, 0.55, 0.999])
def test_file_cut_mid_record_is_tolerated(tmp_path: Path, fraction: float) -> None:
    path = tmp_path / "full.mcap"
    _, written = _write(path, 200, chunk_size=SMALL_CHUNK)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    got = _raw_list(cut, tolerate=True)
    assert 0 < len(got) <= len(written)
    assert got == written[: len(got)]


def test_recover_makes_a_complete_file(tmp_path: Path) -> None:
    killed, _ = _killed_copy(tmp_path)
    readable = _raw_list(killed, tolerate=True)
    fixed = tmp_path / "fixed.mcap"
    counts = recover(killed, fixed)
    assert sum(counts.values()) == len(readable)
    with open(fixed, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == len(readable)
        records = [
            (c.topic, m.log_time, bytes(m.data))
            for _, c, m in reader.iter_messages(log_time_order=False)
        ]
    assert records == readable
    with AnyReader([fixed]) as reader:
        assert sum(1 for _ in reader.messages()) == len(readable)


def test_cli_info_and_recover(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    killed, _ = _killed_copy(tmp_path, n_ticks=100)
    readable = _raw_list(killed, tolerate=True)
    assert main(["info", str(killed)]) == 0
    out = capsys.readouterr().out
    assert f"{len(readable)} messages" in out and "/joint_states" in out
    fixed = tmp_path / "cli_fixed.mcap"
    assert main(["recover", str(killed), str(fixed)]) == 0
    assert f"recovered {len(readable)} messages" in capsys.readouterr().out
    assert _raw_list(fixed, tolerate=False) == readable
    proc = subprocess.run(
        [sys.executable, "-m", "solo_sim_bridge.bag", "info", str(fixed)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 0, proc.stderr
    assert f"{len(readable)} messages" in proc.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "solo_sim_bridge.bag", "frobnicate"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert bad.returncode == 2 and "invalid choice" in bad.stderr
