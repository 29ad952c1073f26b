"""Full ros2msg definitions: every nested type once, parsable by the official MCAP decoder."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from solo_msgs_py import convert, topics
from solo_msgs_py.definitions import (
    SEPARATOR,
    full_definition,
    message_class,
    msg_text,
    type_name_of,
)
from solo_sim_bridge.bag import BagWriter

ODOMETRY_NESTED = {
    "std_msgs/Header",
    "builtin_interfaces/Time",
    "geometry_msgs/PoseWithCovariance",
    "geometry_msgs/Pose",
    "geometry_msgs/Point",
    "geometry_msgs/Quaternion",
    "geometry_msgs/TwistWithCovariance",
    "geometry_msgs/Twist",
    "geometry_msgs/Vector3",
}
QUAT = [0.0, 0.0, 0.0, 1.0]


def _sections(definition: str) -> list[str]:
    return re.findall(r"^MSG: (\S+)$", definition, flags=re.MULTILINE)


def test_odometry_lists_every_nested_type_exactly_once() -> None:
    definition = full_definition("nav_msgs/msg/Odometry")
    sections = _sections(definition)
    assert sorted(sections) == sorted(ODOMETRY_NESTED)
    assert definition.count(SEPARATOR) == len(ODOMETRY_NESTED)
    # The root definition comes first, before any separator.
    assert definition.startswith(msg_text("nav_msgs/msg/Odometry").rstrip("\n"))
    # Each section carries that type's own .msg text.
    for block in definition.split(SEPARATOR + "\n")[1:]:
        header, _, body = block.partition("\n")
        name = header.removeprefix("MSG: ")
        assert body.strip() == msg_text(name).strip()


@pytest.mark.parametrize(
    ("type_name", "nested"),
    [
        ("rosgraph_msgs/msg/Clock", {"builtin_interfaces/Time"}),
        ("geometry_msgs/msg/Twist", {"geometry_msgs/Vector3"}),
        ("sensor_msgs/msg/JointState", {"std_msgs/Header", "builtin_interfaces/Time"}),
        (
            "sensor_msgs/msg/Imu",
            {
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/Quaternion",
                "geometry_msgs/Vector3",
            },
        ),
    ],
)
def test_nested_types_of_contract_messages(type_name: str, nested: set[str]) -> None:
    sections = _sections(full_definition(type_name))
    assert len(sections) == len(set(sections))
    assert set(sections) == nested


def _sample(type_name: str) -> object:
    samples = {
        "rosgraph_msgs/msg/Clock": convert.clock_to_msg(1_500_000_000),
        "sensor_msgs/msg/JointState": convert.joint_state_to_msg(
            2_000_000, np.arange(12.0), -np.arange(12.0), 0.1 * np.arange(12.0)
        ),
        "sensor_msgs/msg/Imu": convert.imu_to_msg(
            4_000_000, QUAT, [0.1, 0.2, 0.3], [0.0, 0.0, 9.81]
        ),
        "nav_msgs/msg/Odometry": convert.odometry_to_msg(
            6_000_000,
            "world",
            [1.0, 2.0, 0.24],
            QUAT,
            [0.5, 0.0, 0.0],
            [0.0, 0.0, 0.2],
            pose_covariance_diag=np.arange(1.0, 7.0),
        ),
        "geometry_msgs/msg/Twist": convert.twist_to_msg(0.5, -0.1, 0.25),
    }
    return samples[type_name]


@pytest.mark.parametrize(
    "spec",
    [topics.CLOCK, topics.JOINT_STATES, topics.IMU, topics.GROUND_TRUTH, topics.CMD_VEL],
    ids=lambda s: s.name,
)
def test_definition_decodes_with_mcap_ros2(spec: topics.TopicSpec, tmp_path: Path) -> None:
    msg = _sample(spec.type_name)
    path = tmp_path / "one.mcap"
    writer = BagWriter(path)
    writer.add_topic(spec.name, spec.type_name)
    writer.write(spec.name, serialize_message(msg))
    writer.close()
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages())
    assert len(decoded) == 1
    schema, channel, _, value = decoded[0]
    assert schema.encoding == "ros2msg" and schema.name == spec.type_name
    assert channel.topic == "/" + spec.name and channel.message_encoding == "cdr"
    _assert_same(value, msg)


def _assert_same(decoded: object, original: object) -> None:
    """Compare a decoded (dynamic) message with the rclpy original field by field."""
    for field in original.get_fields_and_field_types():
        a, b = getattr(decoded, field), getattr(original, field)
        if hasattr(b, "get_fields_and_field_types"):
            _assert_same(a, b)
        elif isinstance(b, str):
            assert a == b, field
        else:
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=field)


@pytest.mark.parametrize("spec", topics.ALL_TOPICS, ids=lambda s: s.name)
def test_message_class_and_type_name_round_trip(spec: topics.TopicSpec) -> None:
    cls = message_class(spec.type_name)
    assert type_name_of(cls) == spec.type_name


@pytest.mark.parametrize("name", ["Odometry", "nav_msgs/msg/Odometry/x", ""])
def test_bad_type_names(name: str) -> None:
    with pytest.raises(ValueError, match="not a message type name"):
        msg_text(name)


def test_unknown_types() -> None:
    with pytest.raises(FileNotFoundError, match="nav_msgs/msg/NoSuchThing"):
        msg_text("nav_msgs/msg/NoSuchThing")
    with pytest.raises(ValueError, match="unknown message type"):
        message_class("nav_msgs/msg/NoSuchThing")
