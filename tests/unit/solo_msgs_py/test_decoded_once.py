"""The shared decoders (:func:`solo_msgs_py.convert.decoded_once`): the nodes of one process that
receive the same payload get one decoded result, read-only, and every rejection still raises."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from solo_msgs_py import convert
from solo_msgs_py.gait_plan import GaitPlanData, gait_plan_from_cdr, gait_plan_to_cdr
from solo_msgs_py.robot import STANDING_JOINT_POSITIONS

SHARED = (convert.joint_state_from_cdr, convert.odometry_from_cdr, gait_plan_from_cdr)


def _joint_states(stamp_ns: int = 2_000_000) -> bytes:
    zeros = np.zeros(12)
    return convert.joint_state_to_cdr(stamp_ns, STANDING_JOINT_POSITIONS, zeros, zeros)


def _estimate(stamp_ns: int = 2_000_000) -> bytes:
    return convert.odometry_to_cdr(
        stamp_ns, "odom", [0.0, 0.0, 0.24], [0.0, 0.0, 0.0, 1.0], [0.3, 0.0, 0.0], [0.0, 0.0, 0.1]
    )


def _plan(trot: list[GaitPlanData], stamp_ns: int) -> bytes:
    return gait_plan_to_cdr(dataclasses.replace(trot[300], stamp_ns=stamp_ns))  # two legs swing


@pytest.fixture
def payload(trot):
    """``payload(decode, stamp_ns=2 ms)``: serialized message that ``decode`` reads."""
    makers = {
        convert.joint_state_from_cdr: _joint_states,
        convert.odometry_from_cdr: _estimate,
        gait_plan_from_cdr: lambda stamp_ns: _plan(trot, stamp_ns),
    }
    return lambda decode, stamp_ns=2_000_000: makers[decode](stamp_ns)


def _arrays(value: object) -> list[np.ndarray]:
    if isinstance(value, np.ndarray):
        return [value]
    if isinstance(value, tuple):
        return [a for item in value for a in _arrays(item)]
    if dataclasses.is_dataclass(value):
        return [a for f in dataclasses.fields(value) for a in _arrays(getattr(value, f.name))]
    return []


@pytest.fixture(autouse=True)
def _fresh_caches():
    for decode in SHARED:
        decode.cache_clear()
    yield
    for decode in SHARED:
        decode.cache_clear()


@pytest.mark.parametrize("decode", SHARED, ids=lambda f: f.__name__)
def test_copies_of_one_payload_decode_once_to_a_read_only_result(decode, payload) -> None:
    data = payload(decode)
    copy = bytes(bytearray(data))  # what a second subscriber receives: equal, not the same
    assert copy is not data
    first, second = decode(data), decode(copy)
    assert second is first
    arrays = _arrays(first)
    assert len(arrays) >= 3
    assert not any(a.flags.writeable for a in arrays)
    with pytest.raises(ValueError, match="read-only"):
        arrays[0][0] = 1.0  # a node writing into its input would change the others'


@pytest.mark.parametrize("decode", SHARED, ids=lambda f: f.__name__)
def test_the_shared_result_equals_a_fresh_decode(decode, payload) -> None:
    data = payload(decode)
    shared = decode(data)
    fresh = decode.__wrapped__(data)  # the decoder itself, nothing remembered
    for a, b in zip(_arrays(shared), _arrays(fresh), strict=True):
        np.testing.assert_array_equal(a, b)
        assert b.flags.writeable  # only the shared result is made read-only
    assert shared.stamp_ns == fresh.stamp_ns


@pytest.mark.parametrize("decode", SHARED, ids=lambda f: f.__name__)
def test_other_payloads_decode_to_their_own_results(decode, payload) -> None:
    older, newer = payload(decode, 2_000_000), payload(decode, 4_000_000)
    assert decode(older).stamp_ns == 2_000_000
    assert decode(newer).stamp_ns == 4_000_000
    assert decode(older).stamp_ns == 2_000_000


@pytest.mark.parametrize("decode", SHARED, ids=lambda f: f.__name__)
def test_a_rejected_payload_raises_for_every_receiver(decode, payload) -> None:
    data = bytearray(payload(decode))
    bad = bytes(data[:-40])  # cut short: the last fields are missing
    for _ in range(3):  # not remembered: each node logs its own rejection
        with pytest.raises(ValueError):
            decode(bad)


def test_a_non_finite_value_is_rejected_naming_the_field_each_time() -> None:
    zeros = np.zeros(12)
    msg = convert.joint_state_to_msg(2_000_000, STANDING_JOINT_POSITIONS, zeros, zeros)
    msg.velocity[3] = float("nan")
    data = serialize_message(msg)
    for _ in range(2):
        with pytest.raises(ValueError, match="velocity: value 3 is not finite"):
            convert.joint_state_from_cdr(data)


def test_only_bytes_are_remembered() -> None:
    data = _joint_states()
    buffer = bytearray(data)  # mutable: its content may change after the lookup
    first = convert.joint_state_from_cdr(buffer)
    assert first.position.flags.writeable  # decoded afresh, the caller's own
    assert convert.joint_state_from_cdr(buffer) is not first
    assert convert.joint_state_from_cdr.cache_info().currsize == 0  # type: ignore[attr-defined]


def test_the_memory_is_bounded() -> None:
    for k in range(3 * convert.DECODE_CACHE_SIZE):
        convert.joint_state_from_cdr(_joint_states(2_000_000 * (k + 1)))
    info = convert.joint_state_from_cdr.cache_info()  # type: ignore[attr-defined]
    assert info.currsize == convert.DECODE_CACHE_SIZE
