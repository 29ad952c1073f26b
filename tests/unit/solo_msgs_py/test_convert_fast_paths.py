"""The fast paths of solo_msgs_py.convert give what the general paths give.

Converters take shortcuts for their common inputs (a native float64 ndarray, a received message's
``array('d')``, names already in order, a cheap finiteness check that overflows for huge values);
these tests pin the edge cases of those shortcuts.
"""

from __future__ import annotations

import array

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from solo_msgs_py import convert
from solo_msgs_py.gait_plan import StanceForcesData, stance_forces_from_msg, stance_forces_to_msg

RNG = np.random.default_rng(3)
Q = RNG.uniform(-1.0, 1.0, 12)  # rad
HUGE = 1e300  # finite, but the sum of a few of these is inf


def _received(msg):
    """The message as a subscriber gets it."""
    return deserialize_message(serialize_message(msg), type(msg))


@pytest.mark.parametrize("huge", [HUGE, -HUGE, np.finfo(np.float64).max])
def test_huge_finite_values_are_accepted(huge: float) -> None:
    values = Q.copy()
    values[[2, 3, 7]] = huge  # their sum overflows: the exact check must decide
    msg = convert.joint_state_to_msg(0, values, values, values)
    out = convert.joint_state_from_msg(_received(msg))
    np.testing.assert_array_equal(out.position, values)
    forces = np.full((4, 3), huge)
    decoded = stance_forces_from_msg(stance_forces_to_msg(StanceForcesData(0, forces, 0, 1, True)))
    np.testing.assert_array_equal(decoded.forces, forces)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_next_to_huge_values_is_rejected(bad: float) -> None:
    values = np.full(12, HUGE)
    values[9] = bad
    with pytest.raises(ValueError, match="^position: value 9 is not finite"):
        convert.joint_state_to_msg(0, values, Q, Q)
    with pytest.raises(ValueError, match="^values: value 1 is not finite"):
        convert.labelled_vector_to_msg(0, ("a", "b"), [HUGE, bad])


def test_infinities_that_cancel_in_a_sum_are_rejected() -> None:
    with pytest.raises(ValueError, match="^effort: value 3 is not finite"):
        convert.joint_command_to_msg(0, [0.0] * 3 + [np.inf, -np.inf] + [0.0] * 7)


@pytest.mark.parametrize("dtype", [">f8", "<f4", "int64", "O"])
def test_other_dtypes_take_the_general_path(dtype: str) -> None:
    values = np.arange(12).astype(dtype)
    msg = convert.joint_command_to_msg(5, values)
    assert msg.effort.typecode == "d"
    np.testing.assert_array_equal(convert.joint_command_from_msg(msg)[1], np.arange(12.0))


def test_non_contiguous_input_is_sent_in_order() -> None:
    values = np.arange(24.0)[::2]
    msg = convert.joint_state_to_msg(0, values, values[::-1], values)
    assert list(msg.position) == values.tolist()
    assert list(msg.velocity) == values[::-1].tolist()


def test_float_sequences_are_double_arrays() -> None:
    msg = convert.joint_state_to_msg(0, Q, Q, Q)
    assert all(getattr(msg, f).typecode == "d" for f in ("position", "velocity", "effort"))
    assert msg.position is not msg.velocity


@pytest.mark.parametrize("reordered", [False, True])
def test_decoded_arrays_are_the_callers(reordered: bool) -> None:
    msg = _received(convert.joint_state_to_msg(0, Q, Q + 1, Q + 2))
    if reordered:
        msg.name = list(msg.name)[::-1]
        for f in ("position", "velocity", "effort"):
            setattr(msg, f, array.array("d", reversed(getattr(msg, f))))
    sent = [list(getattr(msg, f)) for f in ("position", "velocity", "effort")]
    out = convert.joint_state_from_msg(msg)
    for arr in (out.position, out.velocity, out.effort):
        assert arr.flags.owndata and arr.flags.writeable
        arr[:] = -7.0
    assert [list(getattr(msg, f)) for f in ("position", "velocity", "effort")] == sent
    stamp, values = convert.labelled_vector_from_msg(
        convert.labelled_vector_to_msg(0, ("a", "b"), [1.0, 2.0]), ("a", "b"), "v"
    )
    assert values.flags.owndata


def test_joint_state_from_a_plain_list_message() -> None:
    msg = JointState()
    msg.name = list(convert.JOINT_NAMES)
    msg.position = Q.tolist()
    msg.velocity = Q.tolist()
    np.testing.assert_array_equal(convert.joint_state_from_msg(msg).position, Q)


def test_covariance_diagonal_is_set_on_a_fresh_message() -> None:
    quat = np.array([0.0, 0.0, 0.0, 1.0])
    diag = np.arange(1.0, 7.0)
    first = convert.odometry_to_msg(0, "odom", np.zeros(3), quat, np.zeros(3), np.zeros(3), diag)
    second = convert.odometry_to_msg(0, "odom", np.zeros(3), quat, np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(first.pose.covariance.reshape(6, 6), np.diag(diag))
    assert not second.pose.covariance.any() and not first.twist.covariance.any()


def test_partial_torques_of_no_joint() -> None:
    msg = JointState()
    stamp, effort, mask = convert.partial_torques_from_msg(msg)
    assert stamp == 0 and not effort.any() and not mask.any()
    assert effort.dtype == np.float64 and mask.dtype == bool
