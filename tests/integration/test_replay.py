"""solo-replay: reading and scheduling without ROS, then real replays over DDS.

The fixture recording is written with ``BagWriter`` from serialized messages (no simulator):
1 s of sim time, /clock and /joint_states at 100 Hz, /sim/foot_contacts at 100 Hz and
/sim/ground_truth at 50 Hz, the odometry written one tick late so that file order differs from
log-time order. Small chunks, so that a file cut in the middle keeps a readable part.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from solo_msgs_py import convert, topics
from solo_msgs_py.definitions import message_class
from solo_sim_bridge.bag import BagWriter, RawMessage, iter_raw_messages
from solo_sim_bridge.replay import (
    REPLAY_QOS,
    RecordingError,
    ReplayNode,
    ReplayStats,
    load_recording,
    main,
    schedule,
    select_topics,
)

SIM_START_NS = 1_000_000_000  # ns: first stamp of the fixture
TICK_NS = 10_000_000  # ns: 100 Hz
N_TICKS = 101  # 1.0 s of sim time
SIM_SPAN_S = (N_TICKS - 1) * TICK_NS / 1e9  # s
ODOMETRY_EVERY = 2  # ticks: 50 Hz ground truth
SMALL_CHUNK = 4096  # bytes: many chunks, so a cut file keeps a readable part
FIXTURE_TOPICS = (topics.CLOCK, topics.JOINT_STATES, topics.GROUND_TRUTH, topics.FOOT_CONTACTS)
DISCOVERY_TIMEOUT_S = 5.0  # s wall
DELIVERY_MARGIN_S = 8.0  # s wall beyond the expected replay duration
REPLAY_CMD = [sys.executable, "-m", "solo_sim_bridge.replay"]


class Fixture(NamedTuple):
    path: Path
    written: dict[str, list[bytes]]  # absolute topic -> serialized messages in stamp order


def _write_recording(path: Path) -> dict[str, list[bytes]]:
    writer = BagWriter(path, chunk_size=SMALL_CHUNK)
    for spec in FIXTURE_TOPICS:
        writer.add_topic(spec.name, spec.type_name)
    written: dict[str, list[bytes]] = {"/" + spec.name: [] for spec in FIXTURE_TOPICS}

    def put(topic: str, msg: object) -> None:
        data = serialize_message(msg)
        writer.write(topic, data)
        written["/" + topic].append(data)

    delayed = None
    for k in range(N_TICKS):
        t_ns = SIM_START_NS + k * TICK_NS
        phase = 0.1 * k
        put(topics.CLOCK.name, convert.clock_to_msg(t_ns))
        q = np.sin(phase + np.arange(12))
        put(topics.JOINT_STATES.name, convert.joint_state_to_msg(t_ns, q, 0.5 * q, 2.0 * q))
        put(topics.FOOT_CONTACTS.name, convert.foot_contacts_to_msg(t_ns, 5.0 + q[:4]))
        if delayed is not None:  # last tick's odometry, after this tick: out of log order
            put(topics.GROUND_TRUTH.name, delayed)
            delayed = None
        if k % ODOMETRY_EVERY == 0:
            delayed = convert.odometry_to_msg(
                t_ns, "world", [0.01 * k, 0.0, 0.24], [0.0, 0.0, 0.0, 1.0], q[:3], q[3:6]
            )
    if delayed is not None:
        put(topics.GROUND_TRUTH.name, delayed)
    writer.close()
    return written


@pytest.fixture
def recording(tmp_path: Path) -> Fixture:
    path = tmp_path / "run.mcap"
    return Fixture(path, _write_recording(path))


@pytest.fixture
def truncated(recording: Fixture, tmp_path: Path) -> Path:
    cut = tmp_path / "cut.mcap"
    data = recording.path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    return cut


def _decoded(topic: str, data: bytes) -> object:
    spec = topics.topic_by_name(topic)
    return deserialize_message(data, message_class(spec.type_name))


def _raw(topic: str, log_ns: int) -> RawMessage:
    return RawMessage(topic, "rosgraph_msgs/msg/Clock", log_ns, log_ns, b"")


# ----------------------------------------------------------------------------- pure parts
@pytest.mark.parametrize("rate", [0.5, 1.0, 2.0, 4.0])
def test_schedule_offsets_scale_with_one_over_rate(recording: Fixture, rate: float) -> None:
    messages = list(load_recording(recording.path).messages())
    scheduled = list(schedule(messages, rate))
    assert [s.topic for s in scheduled] == [m.topic for m in messages]
    assert [s.data for s in scheduled] == [m.data for m in messages]
    log_s = np.array([m.log_time_ns for m in messages]) / 1e9
    np.testing.assert_allclose(
        [s.wall_offset_s for s in scheduled], (log_s - log_s[0]) / rate, atol=1e-12
    )
    assert scheduled[-1].wall_offset_s == pytest.approx(SIM_SPAN_S / rate)


def test_schedule_rate_zero_is_as_fast_as_possible(recording: Fixture) -> None:
    scheduled = list(schedule(load_recording(recording.path).messages(), 0.0))
    assert len(scheduled) == sum(len(v) for v in recording.written.values())
    assert {s.wall_offset_s for s in scheduled} == {0.0}


@pytest.mark.parametrize("rate", [-1.0, float("nan"), float("inf")])
def test_schedule_rejects_bad_rate(rate: float) -> None:
    with pytest.raises(ValueError, match="rate"):
        list(schedule([_raw("/clock", 0)], rate))


def test_schedule_rejects_messages_out_of_log_order() -> None:
    with pytest.raises(ValueError, match="log-time order"):
        list(schedule([_raw("/clock", 20), _raw("/clock", 10)], 1.0))


@pytest.mark.parametrize("cut", [False, True], ids=["complete", "truncated"])
def test_messages_come_in_log_time_order(recording: Fixture, truncated: Path, cut: bool) -> None:
    path = truncated if cut else recording.path
    with open(path, "rb") as f:
        file_order = [m.log_time_ns for m in iter_raw_messages(f, tolerate_truncation=True)]
    assert file_order != sorted(file_order), "the fixture must have out-of-order messages"
    replayed = [m.log_time_ns for m in load_recording(path).messages()]
    assert replayed == sorted(file_order)


def test_load_complete_recording(recording: Fixture) -> None:
    rec = load_recording(recording.path)
    assert not rec.truncated
    assert rec.topics == tuple(sorted(recording.written))
    assert rec.counts == {t: len(v) for t, v in recording.written.items()}
    assert rec.topic_types["/sim/ground_truth"] == "nav_msgs/msg/Odometry"
    by_topic = [m.data for m in rec.messages(["/sim/ground_truth"])]
    assert by_topic == recording.written["/sim/ground_truth"]


def test_load_truncated_recording_keeps_readable_part(recording: Fixture, truncated: Path) -> None:
    rec = load_recording(truncated)
    assert rec.truncated
    total = sum(len(v) for v in recording.written.values())
    assert 0 < sum(rec.counts.values()) < total
    for topic, n in rec.counts.items():  # what is readable is a prefix of each topic
        assert [m.data for m in rec.messages([topic])] == recording.written[topic][:n]


@pytest.mark.parametrize(
    ("requested", "expected"),
    [
        (None, ("/clock", "/joint_states", "/sim/foot_contacts", "/sim/ground_truth")),
        (["clock", "/joint_states"], ("/clock", "/joint_states")),
        (["sim/ground_truth", "/sim/ground_truth"], ("/sim/ground_truth",)),
    ],
)
def test_select_topics_relative_or_absolute(
    recording: Fixture, requested: list[str] | None, expected: tuple[str, ...]
) -> None:
    assert select_topics(load_recording(recording.path).topics, requested) == expected


def test_select_unknown_topic_names_it_and_lists_the_recording(recording: Fixture) -> None:
    with pytest.raises(ValueError, match=r"not in the recording: imu.*has: /clock, /joint_st"):
        select_topics(load_recording(recording.path).topics, ["clock", "imu"])


def test_cli_unknown_topic_exits_2(recording: Fixture, capsys: pytest.CaptureFixture) -> None:
    assert main([str(recording.path), "--topics", "joint_states", "cmd_vel"]) == 2
    err = capsys.readouterr().err
    assert "cmd_vel" in err and "/sim/ground_truth" in err


@pytest.mark.parametrize("content", [None, b"", b"not an mcap file\n" * 20])
def test_cli_missing_or_corrupt_file_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture, content: bytes | None
) -> None:
    path = tmp_path / "bad.mcap"
    if content is not None:
        path.write_bytes(content)
        with pytest.raises(RecordingError, match="not a readable MCAP"):
            load_recording(path)
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("solo-replay: error:") and "bad.mcap" in err


def test_cli_help_and_error_without_traceback(tmp_path: Path) -> None:
    help_run = subprocess.run([*REPLAY_CMD, "--help"], capture_output=True, text=True, timeout=30)
    assert help_run.returncode == 0
    assert "examples:" in help_run.stdout and "--wait-subscribers" in help_run.stdout
    bad = subprocess.run(
        [*REPLAY_CMD, str(tmp_path / "missing.mcap")], capture_output=True, text=True, timeout=30
    )
    assert bad.returncode == 2
    assert "no such file" in bad.stderr and "Traceback" not in bad.stderr


# ----------------------------------------------------------------------------- over DDS
class Listener(Node):
    """Subscribes to the fixture's topics; keeps every decoded message and its arrival time."""

    def __init__(self, context: Context) -> None:
        super().__init__("replay_listener", context=context)
        self.received: dict[str, list[object]] = {}
        self.arrival_s: dict[str, list[float]] = {}
        for spec in FIXTURE_TOPICS:
            topic = "/" + spec.name
            self.received[topic] = []
            self.arrival_s[topic] = []
            self.create_subscription(
                message_class(spec.type_name),
                topic,
                lambda msg, topic=topic: self._on_message(topic, msg),
                REPLAY_QOS,
            )

    def _on_message(self, topic: str, msg: object) -> None:
        self.received[topic].append(msg)
        self.arrival_s[topic].append(time.monotonic())

    def has(self, expected: dict[str, int]) -> bool:
        return all(len(self.received[t]) >= n for t, n in expected.items())

    def arrival_span_s(self, topic: str) -> float:
        return self.arrival_s[topic][-1] - self.arrival_s[topic][0]


def _assert_same_values(listener: Listener, expected: dict[str, list[bytes]]) -> None:
    """Decoded values equal, in order (bytes may differ: CDR padding is undefined)."""
    for topic, datas in expected.items():
        assert listener.received[topic] == [_decoded(topic, d) for d in datas], topic


def _run_cli_with_listener(
    context: Context, spin_until, args: list[str], expected: dict[str, int], timeout_s: float
) -> tuple[Listener, subprocess.CompletedProcess]:
    """Run solo-replay in a child process (same domain) while a listener spins here."""
    listener = Listener(context)
    executor = EventsExecutor(context=context)
    executor.add_node(listener)
    proc = subprocess.Popen(
        [*REPLAY_CMD, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        spin_until(executor, lambda: proc.poll() is not None and listener.has(expected), timeout_s)
        out, err = proc.communicate(timeout=DISCOVERY_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        listener.destroy_node()
    return listener, subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def test_replay_delivers_every_message_in_order(
    ros_context: Context, recording: Fixture, ros_spin_until
) -> None:
    rec = load_recording(recording.path)
    chosen = select_topics(rec.topics, ["clock", "joint_states", "sim/ground_truth"])
    replay = ReplayNode({t: rec.topic_types[t] for t in chosen}, context=ros_context)
    listener = Listener(ros_context)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(listener)
    stats = ReplayStats()
    stop = threading.Event()
    player = threading.Thread(target=replay.play, args=(rec.messages(chosen), 1.0, stats, stop))
    expected = {t: len(recording.written[t]) for t in chosen}
    try:
        assert replay.wait_for_subscribers(1, DISCOVERY_TIMEOUT_S) == []
        player.start()
        ros_spin_until(executor, lambda: listener.has(expected), SIM_SPAN_S + DELIVERY_MARGIN_S)
        player.join(timeout=DELIVERY_MARGIN_S)
        ros_spin_until(executor, lambda: False, 0.2)  # anything extra would show up now
    finally:
        stop.set()
        if player.is_alive():
            player.join()
        executor.shutdown()
        listener.destroy_node()
        replay.destroy_node()
    assert stats.passes == 1 and stats.counts == expected
    _assert_same_values(listener, {t: recording.written[t] for t in chosen})
    assert listener.received["/sim/foot_contacts"] == []  # filtered out
    # Recorded timing at rate 1: the clock arrives over ~1 s (loose bounds, shared machine).
    assert 0.7 * SIM_SPAN_S < listener.arrival_span_s("/clock") < 2.0 * SIM_SPAN_S
    assert stats.sim_span_s == pytest.approx(SIM_SPAN_S)


def test_cli_rate_two_takes_half_the_sim_span(
    ros_context: Context, recording: Fixture, ros_spin_until
) -> None:
    args = [str(recording.path), "--rate", "2", "--topics", "clock", "/joint_states"]
    args += ["--wait-subscribers", "1", "--wait-timeout", str(DISCOVERY_TIMEOUT_S)]
    expected = {"/clock": N_TICKS, "/joint_states": N_TICKS}
    listener, run = _run_cli_with_listener(
        ros_context, ros_spin_until, args, expected, DISCOVERY_TIMEOUT_S + DELIVERY_MARGIN_S
    )
    assert run.returncode == 0, run.stderr
    assert f"replayed {2 * N_TICKS} messages on 2 topics" in run.stdout
    _assert_same_values(listener, {t: recording.written[t] for t in expected})
    span = listener.arrival_span_s("/clock")
    assert 0.3 * SIM_SPAN_S < span < 0.85 * SIM_SPAN_S, span  # ~0.5 s expected


def test_cli_replays_readable_part_of_truncated_file(
    ros_context: Context, truncated: Path, ros_spin_until
) -> None:
    readable = load_recording(truncated)
    expected = dict(readable.counts)
    args = [str(truncated), "--rate", "0", "--wait-subscribers", "1"]
    listener, run = _run_cli_with_listener(
        ros_context, ros_spin_until, args, expected, DISCOVERY_TIMEOUT_S + DELIVERY_MARGIN_S
    )
    assert run.returncode == 0, run.stderr
    assert "truncated" in run.stderr and "Traceback" not in run.stderr
    assert {t: len(v) for t, v in listener.received.items()} == expected
    _assert_same_values(listener, {t: [m.data for m in readable.messages([t])] for t in expected})


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# SIGINT ignored at start-up, as for a background job of a non-interactive shell: Python then
# raises no KeyboardInterrupt and only rclpy's own handler sees the signal.
@pytest.mark.parametrize("start", [None, _ignore_sigint], ids=["foreground", "sigint_ignored"])
def test_cli_ctrl_c_stops_cleanly(
    ros_context: Context, recording: Fixture, ros_spin_until, start
) -> None:
    listener = Listener(ros_context)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(listener)
    args = [str(recording.path), "--loop", "--topics", "clock", "--wait-subscribers", "1"]
    proc = subprocess.Popen(
        [*REPLAY_CMD, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=start,
    )
    try:
        started = ros_spin_until(
            executor, lambda: len(listener.received["/clock"]) >= 10, 2 * DISCOVERY_TIMEOUT_S
        )
        assert started, "no replayed /clock received"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=DISCOVERY_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        listener.destroy_node()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert "replayed" in out


def test_environment_domain_is_per_test(ros_context: Context) -> None:
    assert 150 <= int(os.environ["ROS_DOMAIN_ID"]) <= 232
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
