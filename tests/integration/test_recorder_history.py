"""What the recorder records does not hang on discovery: it gets the history of a writer it
matched late, records a writer that offers none (an outside tool) too, and records a sample
that came twice once. The sim bridge re-sends tick 0 as the very same messages."""

from __future__ import annotations

import time

import numpy as np
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from solo_msgs_py import convert, topics
from solo_msgs_py.qos import CONTROL_QOS, offered
from solo_sim_bridge.node import SimBridgeNode
from solo_sim_bridge.recorder import RecorderNode

PERIOD_NS = 2_000_000


def _command(tick: int, value: float = 0.0) -> bytes:
    return convert.joint_command_to_cdr(tick * PERIOD_NS, np.full(12, value))


def _spin_until(executor, predicate, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.02)
    return predicate()


def _recorded_stamps(path, topic: str) -> list[int]:
    with open(path, "rb") as f:
        return [m.log_time for _, _, m in make_reader(f).iter_messages(topics=[topic])]


def test_a_recorder_that_matches_late_records_what_came_before(ros_context, tmp_path):
    """The commands of ticks 0-2 were sent before the recorder existed; it records them."""
    writer = Node("late_writer", context=ros_context)
    publisher = writer.create_publisher(
        JointState, topics.JOINT_COMMANDS.name, offered(CONTROL_QOS)
    )
    for tick in range(3):
        publisher.publish(_command(tick))
    bag = tmp_path / "late.mcap"
    recorder = RecorderNode(str(bag), context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(recorder)
    try:
        assert _spin_until(executor, lambda: recorder.counts["/joint_commands"] >= 3)
        publisher.publish(_command(3))
        assert _spin_until(executor, lambda: recorder.counts["/joint_commands"] >= 4)
    finally:
        recorder.close()
        executor.shutdown()
        recorder.destroy_node()
        writer.destroy_node()
    assert _recorded_stamps(bag, "/joint_commands") == [t * PERIOD_NS for t in range(4)]


def test_a_writer_without_history_is_recorded_too(ros_context, tmp_path):
    """A volatile writer (as ``ros2 topic pub`` makes) does not match a reader asking for
    history: the recorder subscribes that topic again without, and records it."""
    recorder = RecorderNode(str(tmp_path / "volatile.mcap"), context=ros_context)
    writer = Node("volatile_writer", context=ros_context)
    publisher = writer.create_publisher(JointState, topics.JOINT_COMMANDS.name, CONTROL_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(recorder)
    try:
        matched = _spin_until(executor, lambda: publisher.get_subscription_count() >= 1)
        assert matched, "the recorder never subscribed again without history"
        assert recorder._without_history == {"/joint_commands"}
        for tick in range(5):
            publisher.publish(_command(tick))
        assert _spin_until(executor, lambda: recorder.counts["/joint_commands"] == 5)
        # The other topics still ask for history.
        assert recorder._without_history == {"/joint_commands"}
    finally:
        recorder.close()
        executor.shutdown()
        recorder.destroy_node()
        writer.destroy_node()


def test_a_sample_that_comes_twice_is_recorded_once(ros_context, tmp_path):
    bag = tmp_path / "repeats.mcap"
    recorder = RecorderNode(str(bag), context=ros_context, raw=True)
    try:
        recorder._on_message("/joint_commands", _command(0))
        recorder._on_message("/joint_commands", _command(0))  # tick 0 sent again: a repeat
        recorder._on_message("/joint_commands", _command(0, 1.0))  # same stamp, other values
        recorder._on_message("/joint_commands", _command(1))
        recorder._on_message("/joint_states", _command(1))  # another topic: not a repeat
        assert recorder.repeats == 1
        assert recorder.counts["/joint_commands"] == 3 and recorder.counts["/joint_states"] == 1
    finally:
        recorder.close()
        recorder.destroy_node()
    assert _recorded_stamps(bag, "/joint_commands") == [0, 0, PERIOD_NS]


def test_a_typed_recorder_records_the_bytes_published_and_knows_a_repeat(ros_context, tmp_path):
    """The default (typed) recorder serializes what it received again, with zero padding: the
    very bytes the node sent, so a sample sent twice is recognised as a repeat (rclpy's own
    serializer leaves the padding undefined: the two copies differed, both were recorded, and
    two identical runs recorded different bytes)."""
    bag = tmp_path / "typed.mcap"
    recorder = RecorderNode(str(bag), context=ros_context)
    writer = Node("typed_writer", context=ros_context)
    publisher = writer.create_publisher(
        JointState, topics.JOINT_COMMANDS.name, offered(CONTROL_QOS)
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(recorder)
    sent = [_command(0, 0.25), _command(0, 0.25), _command(1, -0.5)]
    try:
        assert _spin_until(executor, lambda: publisher.get_subscription_count() >= 1)
        for data in sent:
            publisher.publish(data)
        assert _spin_until(
            executor, lambda: recorder.counts["/joint_commands"] + recorder.repeats >= 3
        )
    finally:
        recorder.close()
        executor.shutdown()
        recorder.destroy_node()
        writer.destroy_node()
    assert recorder.repeats == 1
    with open(bag, "rb") as f:
        recorded = [m.data for _, _, m in make_reader(f).iter_messages(topics=["/joint_commands"])]
    assert recorded == [sent[0], sent[2]]


def test_tick_0_is_sent_again_as_the_same_messages_without_new_noise(ros_context):
    """With sensor noise on, sending tick 0 again must neither draw new noise (that would
    shift the noise of the whole run by how fast the controllers came up) nor send other
    values than the first time."""
    bridge = SimBridgeNode(
        context=ros_context, parameter_overrides=[Parameter("sensor_noise", value=True)]
    )
    try:
        sent = []
        for publisher in (bridge._pub_joints, bridge._pub_imu, bridge._pub_truth):
            publisher.publish = lambda message, sent=sent: sent.append(message)
        bridge._publish_state()
        first = list(sent)
        noise_state = bridge.sim._rng.bit_generator.state
        bridge._publish_state_again()
        assert sent[len(first) :] == first
        assert bridge.sim._rng.bit_generator.state == noise_state
    finally:
        bridge.destroy_node()
