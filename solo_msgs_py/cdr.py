"""Read and write the graph's per-tick messages straight as serialized (CDR) bytes.

Why: rclpy turns every received message into instances of the generated Python classes, whose
field setters check each value. An ``Odometry`` (two 36-value covariances the controllers never
read) takes 40 µs to deserialize, an ``Imu`` 20 µs, a ``JointState`` 12-20 µs, and every
control tick delivers about 14 of them to the controllers: about 0.3 ms of a 3 ms lockstep
tick. The controllers subscribe raw instead, and this module reads the fields they use with
``struct``. The converters of :mod:`solo_msgs_py.convert` then check the values exactly as for
a deserialized message (``*_from_cdr`` there), so what is accepted and rejected is the same.

The bytes are the plain (XCDR1) CDR that ROS 2's Fast DDS writes: a 4-byte encapsulation header
(``00 01 00 00`` for little-endian), then the fields in order, each aligned to its own size
(4 for lengths and 32-bit ints, 8 for doubles) counted from the end of that header. A string
is a uint32 length that counts its terminating NUL, then the bytes; a sequence is a uint32
count, then the elements. Another encapsulation (a big-endian sender) is handed to rclpy's
deserializer, so every valid message is read.

Alignment padding is not initialised by the serializer (two runs differ in it), so a names
sequence seen before is recognised by comparing its bytes outside the padding only.

Publishing is the same story the other way: building an ``Odometry`` object costs 10 µs before
rclpy converts and serializes it. The nodes publish the bytes of :func:`write_joint_state`,
:func:`write_odometry` and :func:`write_imu` instead (``Publisher.publish`` takes bytes), built
by the ``*_to_cdr`` converters after the same checks as their ``*_to_msg`` twins. The writers
zero their padding, so equal messages are equal bytes.

Recording is the third use: a recorder that deserializes what it receives (a typed
subscription) must serialize it again, and rclpy's ``serialize_message`` leaves the padding
bytes uninitialised, so two runs that published the very same values recorded different
bytes. :func:`canonical_bytes` serializes the graph's padded types (``JointState``,
``Odometry``, ``Imu``) with the writers here instead, so what is recorded is what was published.
"""

from __future__ import annotations

import array
import struct
from typing import NamedTuple

import numpy as np

# The CDR_LE encapsulation id. Any other (big-endian, parameter lists, XCDR2) goes to rclpy.
_LITTLE_ENDIAN_CDR = b"\x00\x01"
_HEADER_BYTES = 4  # encapsulation header before the payload
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_MAX_NAME_LAYOUTS = 64  # names sequences remembered (the graph uses about a dozen)


class MalformedMessage(ValueError):
    """Bytes that are not a message of the expected type (truncated, or a length beyond them)."""


class Stamp(NamedTuple):
    sec: int
    nanosec: int


class Header(NamedTuple):
    stamp: Stamp
    frame_id: str


class JointStateFields(NamedTuple):
    """The fields of a ``sensor_msgs/JointState``, as the converters read them (``name`` a tuple,
    the values ``array('d')``, as rclpy gives them)."""

    header: Header
    name: tuple[str, ...]
    position: array.array
    velocity: array.array
    effort: array.array


def is_little_endian_cdr(data: bytes) -> bool:
    """True when ``data`` carries the little-endian encapsulation this module reads."""
    return data[:2] == _LITTLE_ENDIAN_CDR


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) & -size


def read_header(payload: memoryview) -> tuple[Header, int]:
    """``std_msgs/Header`` at the start of ``payload`` and the offset after it."""
    sec, nanosec = _STAMP.unpack_from(payload, 0)
    frame_id, offset = read_string(payload, _STAMP.size)
    return Header(Stamp(sec, nanosec), frame_id), offset


def read_string(payload: memoryview, offset: int) -> tuple[str, int]:
    """A CDR string at ``offset`` (aligned to 4 first) and the offset after it."""
    offset = _align(offset, 4)
    (length,) = _U32.unpack_from(payload, offset)
    offset += 4
    end = offset + length
    if length == 0 or end > len(payload):
        raise MalformedMessage(f"a string of {length} bytes at {offset} runs past the message")
    return str(payload[offset : end - 1], "utf-8"), end


def read_doubles(payload: memoryview, offset: int, count: int) -> tuple[tuple[float, ...], int]:
    """``count`` float64 at ``offset`` (aligned to 8 first) and the offset after them."""
    offset = _align(offset, 8)
    return struct.unpack_from(f"<{count}d", payload, offset), offset + 8 * count


def _read_double_sequence(payload: memoryview, offset: int) -> tuple[array.array, int]:
    offset = _align(offset, 4)
    (count,) = _U32.unpack_from(payload, offset)
    offset += 4
    values = array.array("d")
    if count:
        offset = _align(offset, 8)
        end = offset + 8 * count
        if end > len(payload):
            raise MalformedMessage(f"{count} doubles at {offset} run past the message")
        values.frombytes(payload[offset:end])
        offset = end
    return values, offset


def _names_block(names: tuple[str, ...]) -> tuple[bytes, bytes]:
    """A names sequence serialized (it starts 4-aligned, so its inner padding depends on the
    names only): its bytes, with the padding zeroed, and a mask that is 1 on each byte that is
    not padding."""
    block, mask = bytearray(_U32.pack(len(names))), bytearray(b"\x01" * 4)
    for name in names:
        padding = -len(block) % 4
        encoded = name.encode("utf-8") + b"\x00"
        block += bytes(padding) + _U32.pack(len(encoded)) + encoded
        mask += bytes(padding) + b"\x01" * (4 + len(encoded))
    return bytes(block), bytes(mask)


class _NameLayout:
    """A names sequence seen before, to recognise it in later messages."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self._zero_padded, mask = _names_block(names)
        self.length = len(self._zero_padded)
        self._mask = np.frombuffer(mask, dtype=bool)
        self._expected = np.frombuffer(self._zero_padded, dtype=np.uint8)[self._mask]

    def matches(self, payload: memoryview, start: int) -> bool:
        if start + self.length > len(payload):
            return False
        if bytes(payload[start : start + self.length]) == self._zero_padded:
            return True  # the common case: padding written as zeros, one bytes comparison
        seen = np.frombuffer(payload, dtype=np.uint8, count=self.length, offset=start)
        return bool(np.array_equal(seen[self._mask], self._expected))


_name_layouts: dict[int, list[_NameLayout]] = {}  # names count -> layouts, newest first


def _read_names(payload: memoryview, start: int) -> tuple[tuple[str, ...], int]:
    """The names sequence at ``start``; a sequence seen before is matched, not parsed."""
    start = _align(start, 4)
    (count,) = _U32.unpack_from(payload, start)
    known = _name_layouts.get(count, ())
    for layout in known:
        if layout.matches(payload, start):
            return layout.names, start + layout.length
    names, offset = [], start + 4
    for _ in range(count):
        name, offset = read_string(payload, offset)
        names.append(name)
    names_tuple = tuple(names)
    if sum(map(len, _name_layouts.values())) >= _MAX_NAME_LAYOUTS:  # a misbehaving sender
        _name_layouts.clear()
    _name_layouts.setdefault(count, []).insert(0, _NameLayout(names_tuple))
    return names_tuple, offset


def read_joint_state(data: bytes) -> JointStateFields:
    """The fields of a serialized little-endian ``sensor_msgs/JointState``;
    :class:`MalformedMessage` when the bytes are not one."""
    payload = memoryview(data)[_HEADER_BYTES:]
    try:
        header, offset = read_header(payload)
        names, offset = _read_names(payload, offset)
        position, offset = _read_double_sequence(payload, offset)
        velocity, offset = _read_double_sequence(payload, offset)
        effort, _ = _read_double_sequence(payload, offset)
    except (struct.error, UnicodeDecodeError) as exc:
        raise MalformedMessage(f"not a JointState: {exc}") from None
    return JointStateFields(header, names, position, velocity, effort)


_COVARIANCE_BYTES = 36 * 8  # a 6 x 6 float64 covariance
_COVARIANCE3_BYTES = 9 * 8  # a 3 x 3 one


def _check_end(payload: memoryview, offset: int, type_name: str) -> None:
    if offset > len(payload):
        raise MalformedMessage(f"not a {type_name}: {len(payload)} bytes, {offset} needed")


def read_odometry(data: bytes) -> tuple[Header, tuple[float, ...], tuple[float, ...]]:
    """(header, pose (7,) position xyz and orientation xyzw, twist (6,) linear and angular) of
    a serialized little-endian ``nav_msgs/Odometry``; the covariances are skipped."""
    payload = memoryview(data)[_HEADER_BYTES:]
    try:
        header, offset = read_header(payload)
        _, offset = read_string(payload, offset)  # child_frame_id
        pose, offset = read_doubles(payload, offset, 7)
        twist, offset = read_doubles(payload, offset + _COVARIANCE_BYTES, 6)
    except (struct.error, UnicodeDecodeError) as exc:
        raise MalformedMessage(f"not an Odometry: {exc}") from None
    _check_end(payload, offset + _COVARIANCE_BYTES, "Odometry")
    return header, pose, twist


def read_imu(data: bytes) -> tuple[Header, tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(header, orientation xyzw, angular velocity, linear acceleration) of a serialized
    little-endian ``sensor_msgs/Imu``; the covariances are skipped."""
    payload = memoryview(data)[_HEADER_BYTES:]
    try:
        header, offset = read_header(payload)
        orientation, offset = read_doubles(payload, offset, 4)
        angular, offset = read_doubles(payload, offset + _COVARIANCE3_BYTES, 3)
        linear, offset = read_doubles(payload, offset + _COVARIANCE3_BYTES, 3)
    except (struct.error, UnicodeDecodeError) as exc:
        raise MalformedMessage(f"not an Imu: {exc}") from None
    _check_end(payload, offset + _COVARIANCE3_BYTES, "Imu")
    return header, orientation, angular, linear


# --------------------------------------------------------------------------- writing
_LITTLE_ENDIAN_HEADER = _LITTLE_ENDIAN_CDR + b"\x00\x00"  # encapsulation id, options
_ZERO_COVARIANCE = bytes(_COVARIANCE_BYTES)
_ZERO_COVARIANCE3 = bytes(_COVARIANCE3_BYTES)
_names_written: dict[tuple[str, ...], bytes] = {}  # names -> their serialized sequence


def _pad(buffer: bytearray, size: int) -> None:
    """Zero bytes up to the next multiple of ``size`` of the payload (after the header)."""
    buffer.extend(bytes(-(len(buffer) - _HEADER_BYTES) % size))


def _put_string(buffer: bytearray, text: str) -> None:
    _pad(buffer, 4)
    encoded = text.encode("utf-8")
    buffer.extend(_U32.pack(len(encoded) + 1))
    buffer.extend(encoded)
    buffer.append(0)


def _put_header(buffer: bytearray, sec: int, nanosec: int, frame_id: str) -> None:
    buffer.extend(_STAMP.pack(sec, nanosec))
    _put_string(buffer, frame_id)


def _put_names(buffer: bytearray, names: tuple[str, ...]) -> None:
    """A names sequence; the bytes of one written before are reused (the plan has 140)."""
    _pad(buffer, 4)
    block = _names_written.get(names)
    if block is None:
        block, _ = _names_block(names)
        if len(_names_written) >= _MAX_NAME_LAYOUTS:
            _names_written.clear()
        _names_written[names] = block
    buffer.extend(block)


def _put_double_sequence(buffer: bytearray, values: np.ndarray | None) -> None:
    _pad(buffer, 4)
    count = 0 if values is None else len(values)
    buffer.extend(_U32.pack(count))
    if count:
        _pad(buffer, 8)
        buffer.extend(values.tobytes())


def write_joint_state(
    sec: int,
    nanosec: int,
    frame_id: str,
    names: tuple[str, ...],
    position: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
    effort: np.ndarray | None = None,
) -> bytes:
    """A serialized ``sensor_msgs/JointState``; the values are float64 arrays (``None``: an
    empty sequence). The caller has checked them (the ``*_to_cdr`` converters)."""
    buffer = bytearray(_LITTLE_ENDIAN_HEADER)
    _put_header(buffer, sec, nanosec, frame_id)
    _put_names(buffer, names)
    for values in (position, velocity, effort):
        _put_double_sequence(buffer, values)
    return bytes(buffer)


def write_odometry(
    sec: int,
    nanosec: int,
    frame_id: str,
    child_frame_id: str,
    pose: tuple[float, ...],
    twist: tuple[float, ...],
    pose_covariance: np.ndarray | None = None,
    twist_covariance: np.ndarray | None = None,
) -> bytes:
    """A serialized ``nav_msgs/Odometry``: ``pose`` position xyz and orientation xyzw,
    ``twist`` linear and angular xyz, covariances (36,) float64 (``None``: zeros)."""
    buffer = bytearray(_LITTLE_ENDIAN_HEADER)
    _put_header(buffer, sec, nanosec, frame_id)
    _put_string(buffer, child_frame_id)
    _pad(buffer, 8)
    buffer.extend(struct.pack("<7d", *pose))
    buffer.extend(_ZERO_COVARIANCE if pose_covariance is None else pose_covariance.tobytes())
    buffer.extend(struct.pack("<6d", *twist))
    buffer.extend(_ZERO_COVARIANCE if twist_covariance is None else twist_covariance.tobytes())
    return bytes(buffer)


def write_imu(
    sec: int,
    nanosec: int,
    frame_id: str,
    orientation: tuple[float, ...],
    angular_velocity: tuple[float, ...],
    linear_acceleration: tuple[float, ...],
    covariances: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> bytes:
    """A serialized ``sensor_msgs/Imu``; ``covariances`` (orientation, angular velocity,
    linear acceleration: (9,) float64 each) are zeros when ``None``."""
    buffer = bytearray(_LITTLE_ENDIAN_HEADER)
    _put_header(buffer, sec, nanosec, frame_id)
    _pad(buffer, 8)
    blocks = (_ZERO_COVARIANCE3,) * 3 if covariances is None else [c.tobytes() for c in covariances]
    buffer.extend(struct.pack("<4d", *orientation))
    buffer.extend(blocks[0])
    buffer.extend(struct.pack("<3d", *angular_velocity))
    buffer.extend(blocks[1])
    buffer.extend(struct.pack("<3d", *linear_acceleration))
    buffer.extend(blocks[2])
    return bytes(buffer)


def _float64(values) -> np.ndarray:
    """A message's float64 sequence or array (``array('d')``, numpy, list) as float64."""
    return np.asarray(values, dtype="<f8")


def _joint_state_bytes(msg) -> bytes:
    stamp = msg.header.stamp
    return write_joint_state(
        stamp.sec,
        stamp.nanosec,
        msg.header.frame_id,
        tuple(msg.name),
        _float64(msg.position),
        _float64(msg.velocity),
        _float64(msg.effort),
    )


def _odometry_bytes(msg) -> bytes:
    stamp, pose, twist = msg.header.stamp, msg.pose.pose, msg.twist.twist
    p, o, v, w = pose.position, pose.orientation, twist.linear, twist.angular
    return write_odometry(
        stamp.sec,
        stamp.nanosec,
        msg.header.frame_id,
        msg.child_frame_id,
        (p.x, p.y, p.z, o.x, o.y, o.z, o.w),
        (v.x, v.y, v.z, w.x, w.y, w.z),
        _float64(msg.pose.covariance),
        _float64(msg.twist.covariance),
    )


def _imu_bytes(msg) -> bytes:
    stamp, o = msg.header.stamp, msg.orientation
    w, a = msg.angular_velocity, msg.linear_acceleration
    return write_imu(
        stamp.sec,
        stamp.nanosec,
        msg.header.frame_id,
        (o.x, o.y, o.z, o.w),
        (w.x, w.y, w.z),
        (a.x, a.y, a.z),
        (
            _float64(msg.orientation_covariance),
            _float64(msg.angular_velocity_covariance),
            _float64(msg.linear_acceleration_covariance),
        ),
    )


# The graph's padded types; the others (Clock, Twist) have no padding.
_CANONICAL_WRITERS = {
    "sensor_msgs/msg/JointState": _joint_state_bytes,
    "nav_msgs/msg/Odometry": _odometry_bytes,
    "sensor_msgs/msg/Imu": _imu_bytes,
}


def canonical_writer(type_name: str):
    """The function that serializes a deserialized message of ``type_name`` (``pkg/msg/Name``)
    with this module's writers, zero padding included; ``None`` for a type without one, which
    the caller serializes as usual. A recorder looks it up once per topic."""
    return _CANONICAL_WRITERS.get(type_name)


def canonical_bytes(msg) -> bytes | None:
    """``msg`` (a deserialized ``sensor_msgs/JointState``, ``nav_msgs/Odometry`` or
    ``sensor_msgs/Imu``) serialized by :func:`canonical_writer`'s function for its type;
    ``None`` for any other type."""
    cls = type(msg)
    writer = canonical_writer(f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}")
    return None if writer is None else writer(msg)
