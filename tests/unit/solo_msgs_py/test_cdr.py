"""The CDR readers against rclpy's own deserializer, and the ``*_from_cdr`` converters against
their ``*_from_msg`` twins: the same values, the same errors."""

from __future__ import annotations

import array
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu, JointState

from solo_msgs_py import cdr, convert
from solo_msgs_py.robot import JOINT_NAMES, STANDING_JOINT_POSITIONS

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
NAMES = st.lists(st.text(max_size=12), max_size=16)
VALUES = st.lists(ANY_FLOAT, max_size=16)
STAMPS = st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1))


def same_floats(a, b) -> bool:
    """Equal bit for bit (NaN equal to itself)."""
    return array.array("d", a).tobytes() == array.array("d", b).tobytes()


def joint_state(stamp=(1, 2), frame_id="", names=(), position=(), velocity=(), effort=()):
    msg = JointState(name=list(names), position=list(position), velocity=list(velocity))
    msg.effort = list(effort)
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    return msg


def joint_states_msg(stamp_ns=2_000_000, position=STANDING_JOINT_POSITIONS):
    zeros = np.zeros(12)
    return convert.joint_state_to_msg(stamp_ns, position, zeros, zeros)


@settings(max_examples=200, deadline=None)
@given(STAMPS, st.text(max_size=10), NAMES, VALUES, VALUES, VALUES)
def test_joint_state_reads_what_rclpy_wrote(stamp, frame_id, names, position, velocity, effort):
    data = serialize_message(joint_state(stamp, frame_id, names, position, velocity, effort))
    fields = cdr.read_joint_state(data)
    reference = deserialize_message(data, JointState)  # (a C string ends at a NUL, in both)
    assert fields.header.stamp == stamp
    assert fields.header.frame_id == reference.header.frame_id
    assert fields.name == tuple(reference.name)
    for got, sent in zip(fields[2:], (position, velocity, effort), strict=True):
        assert isinstance(got, array.array)
        assert same_floats(got, sent)


def test_a_names_sequence_seen_before_is_matched_not_reused_blindly():
    # Same count and offset, different names: the second must not come back as the first.
    first = cdr.read_joint_state(serialize_message(joint_state(names=["aa", "bb"])))
    second = cdr.read_joint_state(serialize_message(joint_state(names=["aa", "bc"])))
    again = cdr.read_joint_state(serialize_message(joint_state(names=["aa", "bb"])))
    assert (first.name, second.name, again.name) == (("aa", "bb"), ("aa", "bc"), ("aa", "bb"))


def test_padding_bytes_do_not_matter():
    # The serializer does not initialise alignment padding: garbage there is the same message.
    data = bytearray(serialize_message(joints := joint_states_msg()))
    cdr.read_joint_state(bytes(data))  # the names sequence is now known
    pad = data.index(b"FL_HAA\x00") + 7  # 4 + 7 bytes: one byte of padding follows
    data[pad] = 0xAB
    fields = cdr.read_joint_state(bytes(data))
    assert fields.name == JOINT_NAMES
    assert same_floats(fields.position, joints.position)


@pytest.mark.parametrize("cut", [0, 1, 4, 7, 11, 20, 60, 200, -1])
def test_truncated_bytes_are_a_value_error(cut):
    data = serialize_message(joint_states_msg())
    with pytest.raises(ValueError):
        convert.joint_state_from_cdr(data[: len(data) - 1 if cut < 0 else cut])


@pytest.mark.parametrize(
    "decode", [convert.odometry_from_cdr, convert.imu_from_cdr, convert.joint_state_from_cdr]
)
def test_every_truncation_is_a_value_error(decode):
    msg_type = {convert.odometry_from_cdr: Odometry, convert.imu_from_cdr: Imu}.get(decode)
    data = serialize_message(msg_type() if msg_type else joint_states_msg())
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            decode(data[:cut])


def test_joint_state_converter_matches_the_typed_one():
    msg = joint_states_msg()
    ours = convert.joint_state_from_cdr.__wrapped__(serialize_message(msg))  # not shared
    theirs = convert.joint_state_from_msg(msg)
    assert ours.stamp_ns == theirs.stamp_ns
    for a, b in zip(ours[1:], theirs[1:], strict=True):
        np.testing.assert_array_equal(a, b)
        assert a.flags.writeable  # the caller owns the arrays, as with a deserialized message
    # The shared decoder's result is the same, read-only (test_decoded_once.py).


@pytest.mark.parametrize(
    "broken",
    [
        {"names": list(reversed(JOINT_NAMES))},  # reordered by name: still valid
        {"names": JOINT_NAMES[:11]},
        {"position": [0.0] * 11},
        {"velocity": [math.nan] + [0.0] * 11},
        {"effort": [math.inf] * 12},
    ],
)
def test_joint_state_converter_errors_match_the_typed_one(broken):
    fields = {"names": JOINT_NAMES, "position": [0.1] * 12, "velocity": [0.0] * 12}
    fields["effort"] = [0.0] * 12
    fields.update(broken)
    msg = joint_state(**fields)
    try:
        expected = convert.joint_state_from_msg(msg)
    except ValueError as exc:
        with pytest.raises(ValueError) as ours:
            convert.joint_state_from_cdr(serialize_message(msg))
        assert str(ours.value) == str(exc)
    else:
        got = convert.joint_state_from_cdr(serialize_message(msg))
        np.testing.assert_array_equal(got.position, expected.position)


def test_commands_and_partial_torques_match_the_typed_ones():
    command = convert.joint_command_to_msg(4_000_000, np.linspace(-1, 1, 12))
    stamp, torques = convert.joint_command_from_cdr(serialize_message(command), 2.7)
    assert stamp == 4_000_000
    np.testing.assert_array_equal(torques, np.linspace(-1, 1, 12))
    mask = np.array([True, True, True] + [False] * 6 + [True] * 3)
    partial = convert.partial_torques_to_msg(6_000_000, np.arange(12.0), mask)
    ours = convert.partial_torques_from_cdr(serialize_message(partial))
    theirs = convert.partial_torques_from_msg(partial)
    assert ours[0] == theirs[0]
    np.testing.assert_array_equal(ours[1], theirs[1])
    np.testing.assert_array_equal(ours[2], theirs[2])
    too_big = convert.joint_command_to_msg(0, np.full(12, 3.0))
    with pytest.raises(ValueError, match="exceeds"):
        convert.joint_command_from_cdr(serialize_message(too_big), 2.7)


@settings(max_examples=200, deadline=None)
@given(STAMPS, st.lists(ANY_FLOAT, min_size=13, max_size=13), st.text(max_size=8))
def test_odometry_reads_what_rclpy_wrote(stamp, values, frame_id):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id, msg.child_frame_id = frame_id, frame_id + "_child"
    p, o, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = values[:7]
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = values[7:]
    msg.pose.covariance = np.full(36, 7.0)
    data = serialize_message(msg)
    header, pose, twist = cdr.read_odometry(data)
    assert header == (stamp, deserialize_message(data, Odometry).header.frame_id)
    assert same_floats(pose + twist, values)


@settings(max_examples=200, deadline=None)
@given(STAMPS, st.lists(ANY_FLOAT, min_size=10, max_size=10))
def test_imu_reads_what_rclpy_wrote(stamp, values):
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    o.x, o.y, o.z, o.w = values[:4]
    w.x, w.y, w.z = values[4:7]
    a.x, a.y, a.z = values[7:]
    msg.angular_velocity_covariance = np.full(9, 3.0)
    header, orientation, angular, linear = cdr.read_imu(serialize_message(msg))
    assert header.stamp == stamp
    assert same_floats(orientation + angular + linear, values)


@pytest.mark.parametrize("bad", [None, "nan_position", "zero_quaternion", "inf_twist"])
def test_odometry_and_imu_converters_match_the_typed_ones(bad):
    quat = [0.0, 0.0, 0.0, 0.0] if bad == "zero_quaternion" else [0.0, 0.0, 0.6, 0.8]
    odometry = Odometry()
    p, o = odometry.pose.pose.position, odometry.pose.pose.orientation
    p.x, p.y, p.z = (math.nan if bad == "nan_position" else 1.0), 2.0, 0.24
    o.x, o.y, o.z, o.w = quat
    odometry.twist.twist.linear.x = math.inf if bad == "inf_twist" else 0.3
    imu = Imu()
    o = imu.orientation
    o.x, o.y, o.z, o.w = quat
    imu.angular_velocity.z = math.inf if bad == "inf_twist" else 0.1
    for msg, typed, raw in (
        (odometry, convert.odometry_from_msg, convert.odometry_from_cdr),
        (imu, convert.imu_from_msg, convert.imu_from_cdr),
    ):
        try:
            expected = typed(msg)
        except ValueError as exc:
            with pytest.raises(ValueError) as ours:
                raw(serialize_message(msg))
            assert str(ours.value) == str(exc)
            continue
        got = raw(serialize_message(msg))
        assert got.stamp_ns == expected.stamp_ns
        for a, b in zip(got[1:], expected[1:], strict=True):
            np.testing.assert_array_equal(a, b)


def test_big_endian_cdr_goes_to_rclpy():
    """Fast DDS writes little-endian; another sender may not. Those bytes are read too."""
    store = get_typestore(Stores.LATEST)
    msg_type = store.types["sensor_msgs/msg/JointState"]
    header = store.types["std_msgs/msg/Header"](
        stamp=store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=2_000_000), frame_id=""
    )
    values = np.asarray(STANDING_JOINT_POSITIONS, dtype=float)
    msg = msg_type(
        header=header, name=list(JOINT_NAMES), position=values, velocity=np.zeros(12),
        effort=np.zeros(12),
    )  # fmt: skip
    data = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState", little_endian=False))
    assert not cdr.is_little_endian_cdr(data)
    for other in (b"\x00\x03", b"\x00\x07", b"\x00\x09"):  # PL_CDR_LE, XCDR2 encodings
        assert not cdr.is_little_endian_cdr(other + data[2:])
    joints = convert.joint_state_from_cdr(data)
    assert joints.stamp_ns == 2_000_000
    np.testing.assert_array_equal(joints.position, values)
    with pytest.raises(ValueError, match="not a JointState"):
        convert.joint_state_from_cdr(data[:30])


# --------------------------------------------------------------------------- writing
FINITE = st.floats(-1e6, 1e6)
VECTOR12 = st.lists(FINITE, min_size=12, max_size=12)
STAMP_NS = st.integers(0, convert.MAX_STAMP_NS)


def assert_same_message(to_cdr, to_msg, msg_type, *args, **kwargs):
    """``to_cdr`` deserializes to ``to_msg``'s message, or both raise the same ValueError."""
    try:
        expected = to_msg(*args, **kwargs)
    except ValueError as exc:
        with pytest.raises(ValueError) as ours:
            to_cdr(*args, **kwargs)
        assert str(ours.value) == str(exc)
        return
    data = to_cdr(*args, **kwargs)
    assert isinstance(data, bytes)
    assert deserialize_message(data, msg_type) == expected


@settings(max_examples=100, deadline=None)
@given(STAMP_NS, VECTOR12, VECTOR12, VECTOR12, st.lists(st.booleans(), min_size=12, max_size=12))
def test_joint_state_family_writers_match_the_typed_converters(stamp, q, dq, tau, mask):
    assert_same_message(
        convert.joint_state_to_cdr, convert.joint_state_to_msg, JointState, stamp, q, dq, tau
    )
    assert_same_message(
        convert.joint_command_to_cdr, convert.joint_command_to_msg, JointState, stamp, tau
    )
    assert_same_message(
        convert.partial_torques_to_cdr, convert.partial_torques_to_msg, JointState, stamp, tau,
        mask,
    )  # fmt: skip
    assert_same_message(
        convert.foot_contacts_to_cdr, convert.foot_contacts_to_msg, JointState, stamp, q[:4]
    )
    labels = [f"v{i}" for i in range(12)]
    assert_same_message(
        convert.labelled_vector_to_cdr, convert.labelled_vector_to_msg, JointState, stamp, labels,
        q,
    )  # fmt: skip


@settings(max_examples=100, deadline=None)
@given(
    STAMP_NS,
    st.lists(FINITE, min_size=13, max_size=13),
    st.lists(st.floats(0.0, 10.0), min_size=12, max_size=12),
    st.booleans(),
)
def test_odometry_and_imu_writers_match_the_typed_converters(stamp, values, diag, with_cov):
    quat = [values[3], values[4], values[5], abs(values[6]) + 1.0]  # never zero
    covariances = {"pose_covariance_diag": diag[:6], "twist_covariance_diag": diag[6:]}
    assert_same_message(
        convert.odometry_to_cdr, convert.odometry_to_msg, Odometry, stamp, "odom", values[:3],
        quat, values[7:10], values[10:13], **(covariances if with_cov else {}),
    )  # fmt: skip
    assert_same_message(
        convert.imu_to_cdr, convert.imu_to_msg, Imu, stamp, quat, values[7:10], values[:3]
    )


@pytest.mark.parametrize(
    ("to_cdr", "to_msg", "msg_type", "args"),
    [
        (convert.joint_state_to_cdr, convert.joint_state_to_msg, JointState,
         (-1, np.zeros(12), np.zeros(12), np.zeros(12))),
        (convert.joint_state_to_cdr, convert.joint_state_to_msg, JointState,
         (0, np.zeros(11), np.zeros(12), np.zeros(12))),
        (convert.joint_command_to_cdr, convert.joint_command_to_msg, JointState,
         (0, [math.nan] * 12)),
        (convert.partial_torques_to_cdr, convert.partial_torques_to_msg, JointState,
         (0, np.zeros(12), [True] * 11)),
        (convert.foot_contacts_to_cdr, convert.foot_contacts_to_msg, JointState,
         (0.5, np.zeros(4))),
        (convert.labelled_vector_to_cdr, convert.labelled_vector_to_msg, JointState,
         (0, "abc", [1.0, 2.0, 3.0])),
        (convert.odometry_to_cdr, convert.odometry_to_msg, Odometry,
         (0, "odom", np.zeros(3), np.zeros(4), np.zeros(3), np.zeros(3))),
        (convert.odometry_to_cdr, convert.odometry_to_msg, Odometry,
         (0, 7, np.zeros(3), [0, 0, 0, 1], np.zeros(3), np.zeros(3))),
        (convert.imu_to_cdr, convert.imu_to_msg, Imu,
         (0, [0, 0, 0, 1], [math.inf, 0, 0], np.zeros(3))),
    ],
)  # fmt: skip
def test_writers_reject_what_the_typed_converters_reject(to_cdr, to_msg, msg_type, args):
    with pytest.raises(ValueError):
        to_msg(*args)
    assert_same_message(to_cdr, to_msg, msg_type, *args)


def test_written_padding_is_zero_so_equal_messages_are_equal_bytes():
    first = convert.joint_state_to_cdr(2_000_000, np.ones(12), np.zeros(12), np.zeros(12))
    again = convert.joint_state_to_cdr(2_000_000, np.ones(12), np.zeros(12), np.zeros(12))
    assert first == again
    pad = first.index(b"FL_HAA\x00") + 7  # one byte of padding after the 4 + 7 bytes
    assert first[pad] == 0


def test_written_messages_read_back_through_the_fast_path():
    plan_like = convert.labelled_vector_to_cdr(6_000_000, tuple(f"x{i}" for i in range(140)),
                                               np.arange(140.0))  # fmt: skip
    stamp, values = convert.labelled_vector_from_msg(
        convert.joint_state_fields(plan_like), tuple(f"x{i}" for i in range(140)), "plan"
    )
    assert stamp == 6_000_000
    np.testing.assert_array_equal(values, np.arange(140.0))


# --------------------------------------------------------------------------- canonical bytes
def _published_messages() -> list[tuple[type, bytes]]:
    """Bytes as the graph's nodes publish them, one of each padded type."""
    q = STANDING_JOINT_POSITIONS
    return [
        (JointState, convert.joint_state_to_cdr(2_000_000, q, q * 0.5, q * 0.1)),
        (JointState, convert.partial_torques_to_cdr(4_000_000, q, np.arange(12) % 3 == 0)),
        (JointState, convert.labelled_vector_to_cdr(6_000_000, ("a/b", "cd", "é"), [1.0, 2, 3])),
        (
            Odometry,
            convert.odometry_to_cdr(
                8_000_000, "world", [1, 2, 0.24], [0, 0, 0.6, 0.8], [0.3, 0, 0], [0, 0, 0.5]
            ),
        ),
        (Imu, convert.imu_to_cdr(10_000_000, [0, 0, 0.6, 0.8], [0.1, 0, 0], [0, 0, 9.8])),
    ]


@pytest.mark.parametrize(("msg_type", "published"), _published_messages())
def test_canonical_bytes_of_a_received_message_are_the_bytes_published(msg_type, published):
    """A typed reader's message serialized again gives back what the node sent, byte for byte
    (rclpy's serializer does not: its padding and a tail of 8 bytes are left uninitialised)."""
    received = deserialize_message(published, msg_type)
    assert cdr.canonical_bytes(received) == published


@settings(max_examples=100, deadline=None)
@given(STAMPS, st.text(max_size=10), NAMES, VALUES, VALUES, VALUES)
def test_canonical_bytes_of_any_joint_state_read_back_the_same(
    stamp, frame_id, names, position, velocity, effort
):
    msg = deserialize_message(
        serialize_message(joint_state(stamp, frame_id, names, position, velocity, effort)),
        JointState,
    )
    data = cdr.canonical_bytes(msg)
    assert data == cdr.canonical_bytes(msg)  # no undefined byte in it
    back = deserialize_message(data, JointState)
    assert (back.header, list(back.name)) == (msg.header, list(msg.name))
    received = (back.position, back.velocity, back.effort)
    for got, sent in zip(received, (position, velocity, effort), strict=True):
        assert same_floats(got, sent)


def test_canonical_bytes_keep_the_covariances():
    imu = Imu()
    imu.header.frame_id = "imu_link"
    imu.orientation.w = 1.0
    imu.orientation_covariance = [float(i) for i in range(9)]
    imu.angular_velocity_covariance[4] = 0.5
    imu.linear_acceleration_covariance[8] = -2.0
    odometry = Odometry(child_frame_id="base_link")
    odometry.pose.covariance = [float(i) for i in range(36)]
    odometry.twist.covariance[35] = 7.0
    for msg in (imu, odometry):
        data = cdr.canonical_bytes(msg)
        assert deserialize_message(data, type(msg)) == msg
        assert len(data) == len(serialize_message(msg))


def test_canonical_bytes_leave_the_unpadded_types_to_rclpy():
    from geometry_msgs.msg import Twist
    from rosgraph_msgs.msg import Clock

    assert cdr.canonical_bytes(Twist()) is None
    assert cdr.canonical_bytes(Clock()) is None
