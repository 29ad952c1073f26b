"""Converters of solo_msgs_py.convert: round trips, reordering by name, and bad input.

Every bad input must raise ``ValueError`` whose message names the offending field, so a rejected
message in a node log says what was wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from solo_msgs_py import convert
from solo_msgs_py.robot import FOOT_NAMES, JOINT_NAMES

RNG = np.random.default_rng(7)
Q = RNG.uniform(-1.0, 1.0, 12)  # rad
DQ = RNG.uniform(-5.0, 5.0, 12)  # rad/s
TAU = RNG.uniform(-2.0, 2.0, 12)  # Nm
STAMP_NS = 12_345_678_901  # ns: 12.345678901 s
QUAT = np.array([0.1, -0.2, 0.3, 0.9]) / np.linalg.norm([0.1, -0.2, 0.3, 0.9])  # xyzw, unit
BAD_VALUES = [float("nan"), float("inf"), float("-inf")]


# --------------------------------------------------------------------------- time
@pytest.mark.parametrize("t", [0.0, 1e-9, 0.002, 1.5, 12.345678901, 3600.0])
def test_seconds_ns_time_msg_round_trip(t: float) -> None:
    ns = convert.seconds_to_ns(t)
    assert ns == round(t * 1e9)
    msg = convert.time_msg(ns)
    assert 0 <= msg.nanosec < 1_000_000_000
    assert convert.stamp_ns_of(msg) == ns
    assert convert.seconds(ns) == pytest.approx(t, abs=1e-12)


def test_clock_to_msg_carries_the_stamp() -> None:
    assert convert.stamp_ns_of(convert.clock_to_msg(STAMP_NS).clock) == STAMP_NS


@pytest.mark.parametrize("t", [-1e-3, -1.0, float("nan"), float("inf")])
def test_seconds_to_ns_rejects_negative_or_non_finite(t: float) -> None:
    with pytest.raises(ValueError, match="stamp"):
        convert.seconds_to_ns(t)


def test_time_msg_rejects_negative() -> None:
    with pytest.raises(ValueError, match="stamp"):
        convert.time_msg(-1)


def test_stamp_ns_of_plain_time() -> None:
    assert convert.stamp_ns_of(Time(sec=3, nanosec=7)) == 3_000_000_007


# --------------------------------------------------------------------------- checks
@pytest.mark.parametrize("bad", BAD_VALUES)
def test_as_vector_names_field_and_index(bad: float) -> None:
    values = np.zeros(5)
    values[3] = bad
    with pytest.raises(ValueError, match=r"my_field: value 3 is not finite"):
        convert.as_vector(values, 5, "my_field")


@pytest.mark.parametrize("values", [np.zeros(4), np.zeros(6), np.zeros((5, 1)), 1.0])
def test_as_vector_rejects_wrong_shape(values: object) -> None:
    with pytest.raises(ValueError, match="my_field: expected 5 values"):
        convert.as_vector(values, 5, "my_field")


def test_as_array_checks_shape_and_finiteness() -> None:
    np.testing.assert_array_equal(convert.as_array(np.ones((4, 3)), (4, 3), "f"), np.ones((4, 3)))
    with pytest.raises(ValueError, match=r"feet: expected shape \(4, 3\)"):
        convert.as_array(np.ones((3, 4)), (4, 3), "feet")
    bad = np.ones((4, 3))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="feet: contains a non-finite"):
        convert.as_array(bad, (4, 3), "feet")


# --------------------------------------------------------------------------- joint states
def test_joint_state_round_trip() -> None:
    msg = convert.joint_state_to_msg(STAMP_NS, Q, DQ, TAU)
    assert list(msg.name) == list(JOINT_NAMES)
    out = convert.joint_state_from_msg(msg)
    assert out.stamp_ns == STAMP_NS
    np.testing.assert_array_equal(out.position, Q)
    np.testing.assert_array_equal(out.velocity, DQ)
    np.testing.assert_array_equal(out.effort, TAU)


def _shuffled(msg: JointState, perm: np.ndarray, fields: tuple[str, ...]) -> JointState:
    out = JointState()
    out.header = msg.header
    out.name = [msg.name[i] for i in perm]
    for f in fields:
        setattr(out, f, [getattr(msg, f)[i] for i in perm])
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_joint_state_from_msg_reorders_by_name(seed: int) -> None:
    perm = np.random.default_rng(seed).permutation(12)
    msg = _shuffled(
        convert.joint_state_to_msg(STAMP_NS, Q, DQ, TAU), perm, ("position", "velocity", "effort")
    )
    assert list(msg.name) != list(JOINT_NAMES)
    out = convert.joint_state_from_msg(msg)
    np.testing.assert_array_equal(out.position, Q)
    np.testing.assert_array_equal(out.velocity, DQ)
    np.testing.assert_array_equal(out.effort, TAU)


def test_joint_state_without_effort_reads_zero_effort() -> None:
    msg = convert.joint_state_to_msg(STAMP_NS, Q, DQ, TAU)
    msg.effort = []
    np.testing.assert_array_equal(convert.joint_state_from_msg(msg).effort, np.zeros(12))


@pytest.mark.parametrize("field", ["position", "velocity", "effort"])
@pytest.mark.parametrize("bad", BAD_VALUES)
def test_joint_state_to_msg_rejects_non_finite(field: str, bad: float) -> None:
    arrays = {"position": Q.copy(), "velocity": DQ.copy(), "effort": TAU.copy()}
    arrays[field][5] = bad
    with pytest.raises(ValueError, match=f"^{field}: value 5 is not finite"):
        convert.joint_state_to_msg(STAMP_NS, **arrays)


@pytest.mark.parametrize("field", ["position", "velocity", "effort"])
@pytest.mark.parametrize("length", [0, 11, 13])
def test_joint_state_to_msg_rejects_wrong_length(field: str, length: int) -> None:
    arrays = {"position": Q, "velocity": DQ, "effort": TAU}
    arrays[field] = np.zeros(length)
    with pytest.raises(ValueError, match=f"^{field}: expected 12 values"):
        convert.joint_state_to_msg(STAMP_NS, **arrays)


@pytest.mark.parametrize("field", ["position", "velocity", "effort"])
def test_joint_state_from_msg_rejects_bad_field(field: str) -> None:
    msg = convert.joint_state_to_msg(STAMP_NS, Q, DQ, TAU)
    values = list(getattr(msg, field))
    values[2] = float("nan")
    setattr(msg, field, values)
    with pytest.raises(ValueError, match=f"joint_states.{field}: value 2 is not finite"):
        convert.joint_state_from_msg(msg)
    setattr(msg, field, values[:11])
    with pytest.raises(ValueError, match=f"joint_states.{field}: expected 12 values"):
        convert.joint_state_from_msg(msg)


def _names_wrong() -> list[tuple[str, list[str]]]:
    names = list(JOINT_NAMES)
    duplicate = names.copy()
    duplicate[4] = duplicate[3]
    unknown = names.copy()
    unknown[0] = "FL_XYZ"
    return [
        ("missing", names[:11]),
        ("extra", names + ["TAIL"]),
        ("duplicate", duplicate),
        ("unknown", unknown),
    ]


@pytest.mark.parametrize(("case", "names"), _names_wrong())
def test_joint_state_from_msg_rejects_bad_names(case: str, names: list[str]) -> None:
    msg = convert.joint_state_to_msg(STAMP_NS, Q, DQ, TAU)
    msg.name = names
    with pytest.raises(ValueError, match=r"joint_states\.name"):
        convert.joint_state_from_msg(msg)


# --------------------------------------------------------------------------- joint commands
def test_joint_command_round_trip_and_reorder() -> None:
    msg = convert.joint_command_to_msg(STAMP_NS, TAU)
    assert list(msg.position) == [] and list(msg.velocity) == []
    stamp, eff = convert.joint_command_from_msg(msg)
    assert stamp == STAMP_NS
    np.testing.assert_array_equal(eff, TAU)
    perm = np.arange(12)[::-1]
    stamp, eff = convert.joint_command_from_msg(_shuffled(msg, perm, ("effort",)))
    np.testing.assert_array_equal(eff, TAU)


@pytest.mark.parametrize("bad", BAD_VALUES)
def test_joint_command_rejects_non_finite(bad: float) -> None:
    with pytest.raises(ValueError, match="^effort: value 0"):
        convert.joint_command_to_msg(STAMP_NS, [bad] + [0.0] * 11)
    msg = convert.joint_command_to_msg(STAMP_NS, TAU)
    msg.effort = [0.0] * 11 + [bad]
    with pytest.raises(ValueError, match="joint_commands.effort: value 11 is not finite"):
        convert.joint_command_from_msg(msg)


@pytest.mark.parametrize("length", [0, 11, 13])
def test_joint_command_rejects_wrong_length(length: int) -> None:
    msg = convert.joint_command_to_msg(STAMP_NS, TAU)
    msg.effort = [0.0] * length
    with pytest.raises(ValueError, match="joint_commands.effort: expected 12 values"):
        convert.joint_command_from_msg(msg)


@pytest.mark.parametrize(("case", "names"), _names_wrong())
def test_joint_command_rejects_bad_names(case: str, names: list[str]) -> None:
    msg = convert.joint_command_to_msg(STAMP_NS, TAU)
    msg.name = names
    with pytest.raises(ValueError, match=r"joint_commands\.name"):
        convert.joint_command_from_msg(msg)


def test_joint_command_torque_limit() -> None:
    tau = np.zeros(12)
    tau[7] = -2.7
    _, eff = convert.joint_command_from_msg(convert.joint_command_to_msg(0, tau), 2.7)
    np.testing.assert_array_equal(eff, tau)
    tau[7] = -2.8
    with pytest.raises(ValueError, match="joint_commands.effort: HL_HFE = -2.800 Nm exceeds"):
        convert.joint_command_from_msg(convert.joint_command_to_msg(0, tau), 2.7)


# --------------------------------------------------------------------------- partial torques
@pytest.mark.parametrize("legs", [(0,), (1, 2), (0, 1, 2, 3), ()])
def test_partial_torques_round_trip(legs: tuple[int, ...]) -> None:
    mask = np.zeros(12, dtype=bool)
    for leg in legs:
        mask[3 * leg : 3 * leg + 3] = True
    msg = convert.partial_torques_to_msg(STAMP_NS, TAU, mask)
    assert len(msg.name) == int(mask.sum())
    stamp, eff, got_mask = convert.partial_torques_from_msg(msg)
    assert stamp == STAMP_NS
    np.testing.assert_array_equal(got_mask, mask)
    np.testing.assert_array_equal(eff, np.where(mask, TAU, 0.0))


def test_partial_torques_bad_input() -> None:
    with pytest.raises(ValueError, match="joint_mask: expected 12 flags"):
        convert.partial_torques_to_msg(0, TAU, np.ones(11, dtype=bool))
    msg = convert.partial_torques_to_msg(0, TAU, np.ones(12, dtype=bool))
    bad = JointState(name=["FL_HAA", "FL_HAA"], effort=[1.0, 2.0])
    with pytest.raises(ValueError, match="torques.name: joint 'FL_HAA' appears twice"):
        convert.partial_torques_from_msg(bad)
    bad = JointState(name=["FL_XYZ"], effort=[1.0])
    with pytest.raises(ValueError, match="torques.name: unknown joint 'FL_XYZ'"):
        convert.partial_torques_from_msg(bad)
    msg.effort = list(msg.effort)[:11]
    with pytest.raises(ValueError, match="torques.effort: 11 values for 12 names"):
        convert.partial_torques_from_msg(msg)
    bad = JointState(name=["FL_HAA"], effort=[float("nan")])
    with pytest.raises(ValueError, match="torques.effort: value 0 is not finite"):
        convert.partial_torques_from_msg(bad)


# --------------------------------------------------------------------------- imu
def test_imu_round_trip() -> None:
    gyro, acc = np.array([0.1, -0.2, 0.3]), np.array([0.5, -0.4, 9.81])
    msg = convert.imu_to_msg(STAMP_NS, QUAT, gyro, acc)
    assert msg.header.frame_id == "base_link"
    out = convert.imu_from_msg(msg)
    assert out.stamp_ns == STAMP_NS
    np.testing.assert_allclose(out.orientation_xyzw, QUAT, atol=1e-15)
    np.testing.assert_array_equal(out.angular_velocity, gyro)
    np.testing.assert_array_equal(out.linear_acceleration, acc)


def test_imu_normalises_a_nearly_unit_quaternion() -> None:
    out = convert.imu_from_msg(convert.imu_to_msg(0, 1.05 * QUAT, np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(out.orientation_xyzw, QUAT, atol=1e-15)


@pytest.mark.parametrize("scale", [0.0, 0.5, 2.0])
def test_imu_rejects_non_unit_quaternion(scale: float) -> None:
    with pytest.raises(ValueError, match="orientation: not a unit quaternion"):
        convert.imu_to_msg(0, scale * QUAT, np.zeros(3), np.zeros(3))
    msg = convert.imu_to_msg(0, QUAT, np.zeros(3), np.zeros(3))
    msg.orientation.w = 2.0
    with pytest.raises(ValueError, match="imu.orientation: not a unit quaternion"):
        convert.imu_from_msg(msg)


@pytest.mark.parametrize(
    ("argument", "attribute"),
    [("angular_velocity", "angular_velocity"), ("linear_acceleration", "linear_acceleration")],
)
@pytest.mark.parametrize("bad", BAD_VALUES)
def test_imu_rejects_non_finite(argument: str, attribute: str, bad: float) -> None:
    values = {"angular_velocity": np.zeros(3), "linear_acceleration": np.zeros(3)}
    values[argument] = np.array([0.0, bad, 0.0])
    with pytest.raises(ValueError, match=f"^{argument}: value 1 is not finite"):
        convert.imu_to_msg(0, QUAT, **values)
    msg = convert.imu_to_msg(0, QUAT, np.zeros(3), np.zeros(3))
    getattr(msg, attribute).y = bad
    with pytest.raises(ValueError, match=f"imu.{argument}: value 1 is not finite"):
        convert.imu_from_msg(msg)


def test_imu_rejects_nan_orientation_and_wrong_length() -> None:
    with pytest.raises(ValueError, match="orientation: value 3 is not finite"):
        convert.imu_to_msg(0, [0.0, 0.0, 0.0, float("nan")], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="orientation: expected 4 values"):
        convert.imu_to_msg(0, [0.0, 0.0, 1.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="angular_velocity: expected 3 values"):
        convert.imu_to_msg(0, QUAT, np.zeros(4), np.zeros(3))


# --------------------------------------------------------------------------- odometry
def test_odometry_round_trip_with_covariance() -> None:
    pos, lin, ang = (
        np.array([1.0, -2.0, 0.24]),
        np.array([0.3, 0.1, -0.05]),
        np.array([0.0, 0.1, 1.2]),
    )
    pose_cov, twist_cov = np.arange(1.0, 7.0), np.arange(7.0, 13.0)
    msg = convert.odometry_to_msg(
        STAMP_NS, "odom", pos, QUAT, lin, ang, pose_cov, twist_cov, child_frame_id="base_link"
    )
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    np.testing.assert_array_equal(np.reshape(msg.pose.covariance, (6, 6)), np.diag(pose_cov))
    np.testing.assert_array_equal(np.reshape(msg.twist.covariance, (6, 6)), np.diag(twist_cov))
    out = convert.odometry_from_msg(msg)
    assert out.stamp_ns == STAMP_NS
    np.testing.assert_array_equal(out.position, pos)
    np.testing.assert_allclose(out.orientation_xyzw, QUAT, atol=1e-15)
    np.testing.assert_array_equal(out.linear_velocity_body, lin)
    np.testing.assert_array_equal(out.angular_velocity_body, ang)


def test_odometry_without_covariance_leaves_zeros() -> None:
    msg = convert.odometry_to_msg(0, "world", np.zeros(3), QUAT, np.zeros(3), np.zeros(3))
    assert not np.any(msg.pose.covariance) and not np.any(msg.twist.covariance)


@pytest.mark.parametrize(
    "argument",
    [
        "position",
        "linear_velocity_body",
        "angular_velocity_body",
        "pose_covariance_diag",
        "twist_covariance_diag",
    ],
)
def test_odometry_to_msg_rejects_bad_arrays(argument: str) -> None:
    n = 6 if "covariance" in argument else 3
    kwargs = {
        "position": np.zeros(3),
        "orientation_xyzw": QUAT,
        "linear_velocity_body": np.zeros(3),
        "angular_velocity_body": np.zeros(3),
    }
    kwargs[argument] = np.full(n, np.nan)
    with pytest.raises(ValueError, match=f"^{argument}: value 0 is not finite"):
        convert.odometry_to_msg(0, "world", **kwargs)
    kwargs[argument] = np.zeros(n + 1)
    with pytest.raises(ValueError, match=f"^{argument}: expected {n} values"):
        convert.odometry_to_msg(0, "world", **kwargs)


def test_odometry_rejects_non_unit_quaternion() -> None:
    with pytest.raises(ValueError, match="^orientation: not a unit quaternion"):
        convert.odometry_to_msg(0, "world", np.zeros(3), 3 * QUAT, np.zeros(3), np.zeros(3))
    msg = Odometry()
    msg.pose.pose.orientation.w = 0.0  # all-zero quaternion (the default is the identity)
    with pytest.raises(ValueError, match="odometry.orientation: not a unit quaternion"):
        convert.odometry_from_msg(msg)


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ("pose.pose.position", "odometry.position"),
        ("twist.twist.linear", "odometry.linear"),
        ("twist.twist.angular", "odometry.angular"),
    ],
)
def test_odometry_from_msg_rejects_non_finite(path: str, field: str) -> None:
    msg = convert.odometry_to_msg(0, "world", np.zeros(3), QUAT, np.zeros(3), np.zeros(3))
    obj = msg
    for part in path.split("."):
        obj = getattr(obj, part)
    obj.z = math.inf
    with pytest.raises(ValueError, match=f"{field}: value 2 is not finite"):
        convert.odometry_from_msg(msg)


# --------------------------------------------------------------------------- foot contacts
def test_foot_contacts_round_trip_and_reorder() -> None:
    forces = np.array([5.0, 6.5, 0.0, 7.25])
    msg = convert.foot_contacts_to_msg(STAMP_NS, forces)
    assert list(msg.name) == list(FOOT_NAMES)
    stamp, out = convert.foot_contacts_from_msg(msg)
    assert stamp == STAMP_NS
    np.testing.assert_array_equal(out, forces)
    msg.name, msg.effort = list(msg.name)[::-1], list(msg.effort)[::-1]
    np.testing.assert_array_equal(convert.foot_contacts_from_msg(msg)[1], forces)


def test_foot_contacts_bad_input() -> None:
    with pytest.raises(ValueError, match="normal_forces: expected 4 values"):
        convert.foot_contacts_to_msg(0, np.zeros(3))
    with pytest.raises(ValueError, match="normal_forces: value 2 is not finite"):
        convert.foot_contacts_to_msg(0, [0.0, 0.0, np.nan, 0.0])
    msg = convert.foot_contacts_to_msg(0, np.zeros(4))
    msg.name = ["FL_FOOT", "FL_FOOT", "HL_FOOT", "HR_FOOT"]
    with pytest.raises(ValueError, match="foot_contacts.name"):
        convert.foot_contacts_from_msg(msg)
    msg = convert.foot_contacts_to_msg(0, np.zeros(4))
    msg.effort = [0.0, math.inf, 0.0, 0.0]
    with pytest.raises(ValueError, match="foot_contacts.effort: value 1 is not finite"):
        convert.foot_contacts_from_msg(msg)


# --------------------------------------------------------------------------- cmd_vel
@pytest.mark.parametrize(
    "command", [(0.0, 0.0, 0.0), (0.5, -0.2, 0.3), (2.0, 1.0, 3.0), (-2.0, -1.0, -3.0)]
)
def test_twist_round_trip(command: tuple[float, float, float]) -> None:
    out = convert.twist_from_msg(convert.twist_to_msg(*command))
    assert out == convert.VelocityCommand(*command)


def test_twist_ignores_non_planar_components() -> None:
    msg = convert.twist_to_msg(0.1, 0.2, 0.3)
    msg.linear.z, msg.angular.x, msg.angular.y = 5.0, 6.0, 7.0
    assert convert.twist_from_msg(msg) == convert.VelocityCommand(0.1, 0.2, 0.3)


@pytest.mark.parametrize(
    ("attribute", "axis", "value"),
    [
        ("linear", "x", 2.01),
        ("linear", "x", -2.5),
        ("linear", "y", 1.5),
        ("angular", "z", -3.5),
    ],
)
def test_twist_rejects_beyond_limits(attribute: str, axis: str, value: float) -> None:
    msg = Twist()
    setattr(getattr(msg, attribute), axis, value)
    with pytest.raises(ValueError, match=rf"cmd_vel\.{attribute}\.{axis}: .* beyond the limit"):
        convert.twist_from_msg(msg)


def test_twist_custom_limits() -> None:
    limits = convert.VelocityCommand(0.1, 0.1, 0.1)
    with pytest.raises(ValueError, match=r"cmd_vel\.linear\.x"):
        convert.twist_from_msg(convert.twist_to_msg(0.2, 0.0, 0.0), limits)


@pytest.mark.parametrize("bad", BAD_VALUES)
def test_twist_rejects_non_finite(bad: float) -> None:
    msg = Twist()
    msg.angular.z = bad
    with pytest.raises(ValueError, match="cmd_vel: value 2 is not finite"):
        convert.twist_from_msg(msg)
    with pytest.raises(ValueError, match="cmd_vel: value 0 is not finite"):
        convert.twist_to_msg(bad, 0.0, 0.0)


# --------------------------------------------------------------------------- labelled vector
def test_labelled_vector_round_trip_and_reorder() -> None:
    labels = ["a", "b/c", "d"]
    msg = convert.labelled_vector_to_msg(STAMP_NS, labels, [1.0, 2.0, 3.0])
    stamp, values = convert.labelled_vector_from_msg(msg, labels, "thing")
    assert stamp == STAMP_NS
    np.testing.assert_array_equal(values, [1.0, 2.0, 3.0])
    _, values = convert.labelled_vector_from_msg(msg, ["d", "a", "b/c"], "thing")
    np.testing.assert_array_equal(values, [3.0, 1.0, 2.0])


def test_labelled_vector_bad_input() -> None:
    with pytest.raises(ValueError, match="values: expected 2 values"):
        convert.labelled_vector_to_msg(0, ["a", "b"], [1.0])
    msg = convert.labelled_vector_to_msg(0, ["a", "b"], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"thing\.name"):
        convert.labelled_vector_from_msg(msg, ["a", "c"], "thing")
    msg.position = [1.0, float("nan")]
    with pytest.raises(ValueError, match=r"thing\.position: value 1 is not finite"):
        convert.labelled_vector_from_msg(msg, ["a", "b"], "thing")
