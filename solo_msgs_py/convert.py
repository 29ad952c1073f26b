"""Pure numpy <-> message converters. Each checks shape and finiteness and raises ``ValueError``
naming the field, so bad data is stopped at the boundary and never reaches a core or a motor.

Time is carried as integer nanoseconds of sim time (``stamp_ns``) so that stamps compare exactly
(a float tick time would drift); :func:`seconds` converts for the cores.
"""

from __future__ import annotations

import array
import functools
import math
from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from solo_msgs_py import cdr
from solo_msgs_py.robot import FOOT_NAMES, JOINT_NAMES, N_JOINTS

NS_PER_S = 1_000_000_000
# ns: the last instant builtin_interfaces/Time holds (int32 seconds, nanosec < 1 s); a larger
# stamp would wrap silently in DDS serialisation.
MAX_STAMP_NS = 2**31 * NS_PER_S - 1
_REAL_KINDS = "biuf"  # numpy dtype kinds of real numbers: bool, int, unsigned int, float
_FLOAT64 = np.dtype(np.float64)  # native byte order: a big-endian '>f8' does not compare equal
_SUM_CHECK_MAX = 64  # values: up to this many, a Python sum checks finiteness fastest
_PREVIEW_CHARS = 80  # characters of an offending value quoted in an error message
# Payloads remembered per shared decoder (see decoded_once): a tick brings one message per
# topic, so a few cover the nodes of a process reading the same tick in any order.
DECODE_CACHE_SIZE = 4


def _preview(value: object) -> str:
    """A short repr for an error message (the repr of a huge int can itself raise)."""
    try:
        text = repr(value)
    except ValueError:
        return f"<{type(value).__name__}>"
    return text[:_PREVIEW_CHARS]


# --------------------------------------------------------------------------- time
def seconds_to_ns(t: float) -> int:
    """Sim time in seconds -> integer nanoseconds (rounded); ``ValueError`` naming ``stamp``.

    ``t`` must be a real number >= 0 whose stamp fits ``MAX_STAMP_NS`` (a message stamp).
    """
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, float, np.integer, np.floating)):
        raise ValueError(f"stamp must be a time in seconds, got {_preview(t)}")
    try:
        seconds_f = float(t)
    except OverflowError:  # a Python int beyond float range
        raise ValueError(f"stamp must be a finite, non-negative time, got {_preview(t)}") from None
    stamp_f = seconds_f * NS_PER_S  # inf for a finite t beyond ~1.8e299 s
    if not (math.isfinite(stamp_f) and stamp_f >= 0.0):
        raise ValueError(f"stamp must be a finite, non-negative time, got {t}")
    stamp_ns = int(round(stamp_f))
    if stamp_ns > MAX_STAMP_NS:
        raise ValueError(f"stamp must be at most {MAX_STAMP_NS / NS_PER_S:.0f} s, got {t}")
    return stamp_ns


def seconds(stamp_ns: int) -> float:
    """Integer nanoseconds -> seconds."""
    return stamp_ns / NS_PER_S


def _check_stamp(stamp_ns: object) -> int:
    """``stamp_ns`` as a Python int in [0, ``MAX_STAMP_NS``]; ``ValueError`` naming ``stamp``."""
    if type(stamp_ns) is not int:  # the common case first: this runs for every message
        # A float stamp would build a Time that DDS cannot serialise; bool is an int subclass.
        if isinstance(stamp_ns, (bool, np.bool_)) or not isinstance(stamp_ns, (int, np.integer)):
            raise ValueError(f"stamp must be integer nanoseconds, got {_preview(stamp_ns)}")
        stamp_ns = int(stamp_ns)
    if not 0 <= stamp_ns <= MAX_STAMP_NS:
        raise ValueError(f"stamp must be in [0, {MAX_STAMP_NS}] ns, got {stamp_ns}")
    return stamp_ns


def time_msg(stamp_ns: int) -> Time:
    """``builtin_interfaces/Time`` of a nanosecond stamp (int or numpy integer, >= 0, int32 s)."""
    sec, nanosec = divmod(_check_stamp(stamp_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def _set_stamp(stamp: Time, stamp_ns: int) -> None:
    """Write a nanosecond stamp (checked as by :func:`time_msg`) into the ``Time`` of a new
    message: cheaper than building another ``Time`` to replace it."""
    stamp.sec, stamp.nanosec = divmod(_check_stamp(stamp_ns), NS_PER_S)


def stamp_ns_of(stamp: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def clock_to_msg(stamp_ns: int) -> Clock:
    msg = Clock()
    _set_stamp(msg.clock, stamp_ns)
    return msg


# --------------------------------------------------------------------------- checks
def _float_array(values: object, field: str) -> np.ndarray:
    """``values`` as float64 (no copy for a float64 array); only real numbers are accepted."""
    try:
        arr = np.asarray(values)
        if arr.dtype.kind not in _REAL_KINDS:
            if arr.dtype.kind != "O":  # complex (its imaginary part would be dropped), text, ...
                raise ValueError(f"{field}: expected real numbers, got dtype {arr.dtype}")
            # Python objects (ints beyond int64, None, ...): float() each, as numpy does.
            if any(isinstance(v, (complex, np.complexfloating)) for v in arr.flat):
                raise ValueError(f"{field}: expected real numbers, got a complex value")
        return arr.astype(np.float64, copy=False)
    except OverflowError as exc:  # a Python int beyond float range
        raise ValueError(f"{field}: a value is too large for a float") from exc
    except (TypeError, ValueError) as exc:
        if str(exc).startswith(f"{field}:"):
            raise
        raise ValueError(f"{field}: expected numbers, got {_preview(values)}") from exc


def as_scalar(value: object, field: str) -> float:
    """``value`` (a real number or 0-d array) as a finite float; ``ValueError`` naming ``field``."""
    if type(value) is float and math.isfinite(value):  # the common case: nothing to convert
        return value
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise ValueError(f"{field}: expected a number, got {_preview(value)}")
    try:
        result = float(value)
    except OverflowError:
        raise ValueError(f"{field}: {type(value).__name__} too large for a float") from None
    if not math.isfinite(result):
        raise ValueError(f"{field}: not finite ({result})")
    return result


def as_flags(values: object, field: str) -> np.ndarray:
    """``values`` as a bool array of its own shape: bools, integers or finite floats (non-zero is
    true); ``ValueError`` naming ``field`` for ragged, non-real or non-finite data."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{field}: expected true/false flags, got {_preview(values)}") from exc
    if arr.dtype.kind != "b":
        if arr.dtype.kind not in "iuf":
            raise ValueError(f"{field}: expected true/false flags, got dtype {arr.dtype}")
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise ValueError(f"{field}: flags must be finite")
    return arr.astype(bool, copy=False)


def _check_text(value: object, field: str) -> str:
    """A frame id or label: DDS serialisation fails on anything but a str."""
    if not isinstance(value, str):
        raise ValueError(f"{field}: expected a string, got {_preview(value)}")
    return value


def _as_float64(values: object, field: str) -> np.ndarray:
    """:func:`_float_array`, skipping its conversions in the common cases, where it returns the
    same: a native float64 ndarray (what the cores produce) unchanged, and a view of an
    ``array('d')`` (a received message's float sequence)."""
    if type(values) is np.ndarray and values.dtype == _FLOAT64:
        return values
    if type(values) is array.array and values.typecode == "d":
        return np.frombuffer(values)
    return _float_array(values, field)


def _all_finite(arr: np.ndarray) -> bool:
    """Whether every value of the float64 array ``arr`` is finite.

    A float sum is finite only if every term is (NaN and inf propagate), and on a few values
    Python's ``sum`` costs a quarter of ``np.isfinite(arr).all()`` (and, unlike numpy
    arithmetic, never warns on overflow). Huge finite values can overflow it, so a non-finite
    sum is checked exactly.
    """
    if arr.size <= _SUM_CHECK_MAX and math.isfinite(sum(arr.ravel().tolist())):
        return True
    return bool(np.isfinite(arr).all())


def as_vector(values: object, length: int, field: str) -> np.ndarray:
    """``values`` as a finite float64 vector of ``length``; ``ValueError`` naming ``field``."""
    arr = _as_float64(values, field)
    if arr.shape != (length,):
        raise ValueError(f"{field}: expected {length} values, got shape {arr.shape}")
    if not _all_finite(arr):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{field}: value {bad} is not finite ({arr[bad]})")
    return arr


def as_array(values: object, shape: tuple[int, ...], field: str) -> np.ndarray:
    """``values`` as a finite float64 array of ``shape``; ``ValueError`` naming ``field``."""
    arr = _as_float64(values, field)
    if arr.shape != shape:
        raise ValueError(f"{field}: expected shape {shape}, got {arr.shape}")
    if not _all_finite(arr):
        raise ValueError(f"{field}: contains a non-finite value")
    return arr


def _doubles(arr: np.ndarray) -> array.array:
    """A float64 array (row-major) as the ``array('d')`` a message's float sequence holds.

    The generated setters store an ``array('d')`` as is; a list they convert, and check element
    by element when ``ROS_PYTHON_CHECK_FIELDS`` is set.
    """
    return array.array("d", arr.tobytes())


def _unit_quaternion(values: object, field: str) -> np.ndarray:
    quat = as_vector(values, 4, field)
    norm = math.sqrt(quat.dot(quat))  # what np.linalg.norm computes, without its overhead
    if not 0.9 < norm < 1.1:
        raise ValueError(f"{field}: not a unit quaternion (norm {norm:.3f})")
    return quat / norm


def _reorder(names: Sequence[str], expected: Sequence[str], field: str) -> np.ndarray | None:
    """Index array mapping ``expected`` order into a message whose ``name`` is ``names``, or
    ``None`` if ``names`` already is ``expected`` (the common case); see :func:`_in_order`."""
    if len(names) != len(expected):
        raise ValueError(f"{field}: expected {len(expected)} names, got {len(names)}")
    if tuple(names) == tuple(expected):
        return None
    lookup = {n: i for i, n in enumerate(names)}
    missing = [n for n in expected if n not in lookup]
    if missing or len(lookup) != len(names):
        raise ValueError(f"{field}: names must be {list(expected)} (missing {missing})")
    return np.array([lookup[n] for n in expected])


def _in_order(arr: np.ndarray, order: np.ndarray | None) -> np.ndarray:
    """``arr`` reindexed by ``order`` (from :func:`_reorder`), always as a new array: ``arr`` may
    be a view of a message's buffer, and the caller owns the result."""
    return arr.copy() if order is None else arr[order]


# --------------------------------------------------------------------------- shared decoding
def array_fields(value: object) -> Iterator[np.ndarray]:
    """The numpy arrays among the fields of a decoded result (a tuple such as
    :class:`JointArrays`, or a dataclass such as ``GaitPlanData``; one level deep)."""
    for item in value if isinstance(value, tuple) else vars(value).values():
        if isinstance(item, np.ndarray):
            yield item


def read_only(value: object) -> None:
    """Make the arrays of a decoded result (:func:`array_fields`) read-only."""
    for item in array_fields(value):
        item.flags.writeable = False


def decoded_once(decode: Callable[[bytes], object]) -> Callable[[bytes], object]:
    """``decode`` shared by the nodes of one process: a payload seen before returns the result
    decoded then.

    With the controllers in one process (``--single-process``, and ``--layout controllers``,
    realtime's default) each node still receives its own copy of each message over DDS, but
    the copies are the same bytes: ``joint_states`` reaches four controllers, the estimate and
    the plan three, and each used to parse and check them again (5 % of a single-process
    tick). The result is shared, so its arrays are made read-only: a node that wrote into
    one would change another's input, and now raises instead. A payload that fails to decode
    is not remembered, so each node logs its own rejection. Only ``bytes`` (what a raw
    subscription delivers) are looked up; another buffer type, mutable or not hashable, is
    decoded each time.
    """

    @functools.lru_cache(maxsize=DECODE_CACHE_SIZE)
    def remembered(data: bytes) -> object:
        result = decode(data)
        read_only(result)
        return result

    @functools.wraps(decode)
    def shared(data: bytes) -> object:
        if type(data) is bytes:
            return remembered(data)
        return decode(data)

    shared.cache_clear = remembered.cache_clear  # type: ignore[attr-defined]
    shared.cache_info = remembered.cache_info  # type: ignore[attr-defined]
    return shared


# --------------------------------------------------------------------------- joint states
class JointArrays(NamedTuple):
    """Joint data in joint order: (12,) each, rad, rad/s, Nm; ``stamp_ns`` sim time."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class _JointStateContent(NamedTuple):
    """A checked JointState-shaped message, ready to build as a message or as CDR bytes:
    ``stamp`` (sec, nanosec); float64 value arrays, ``None`` for an empty sequence."""

    stamp: tuple[int, int]
    names: tuple[str, ...]
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    effort: np.ndarray | None = None


def _joint_state_msg(content: _JointStateContent) -> JointState:
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = content.stamp
    msg.name = list(content.names)
    for field in ("position", "velocity", "effort"):
        values = getattr(content, field)
        if values is not None:
            setattr(msg, field, _doubles(values))
    return msg


def _joint_state_cdr(content: _JointStateContent) -> bytes:
    return cdr.write_joint_state(*content.stamp, "", *content[1:])


def _stamp(stamp_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a stamp checked as by :func:`time_msg`."""
    return divmod(_check_stamp(stamp_ns), NS_PER_S)


def _joint_states(
    stamp_ns: int, position: object, velocity: object, effort: object
) -> _JointStateContent:
    stamp = _stamp(stamp_ns)
    return _JointStateContent(
        stamp,
        JOINT_NAMES,
        as_vector(position, N_JOINTS, "position"),
        as_vector(velocity, N_JOINTS, "velocity"),
        as_vector(effort, N_JOINTS, "effort"),
    )


def joint_state_to_msg(
    stamp_ns: int, position: object, velocity: object, effort: object
) -> JointState:
    """A ``joint_states`` message: 12 names in joint order, q [rad], q̇ [rad/s], τ [Nm]."""
    return _joint_state_msg(_joint_states(stamp_ns, position, velocity, effort))


def joint_state_to_cdr(stamp_ns: int, position: object, velocity: object, effort: object) -> bytes:
    """:func:`joint_state_to_msg`, serialized (see :mod:`solo_msgs_py.cdr`)."""
    return _joint_state_cdr(_joint_states(stamp_ns, position, velocity, effort))


def joint_state_from_msg(msg: JointState) -> JointArrays:
    """Arrays of a ``joint_states`` message, reordered into joint order by name."""
    order = _reorder(tuple(msg.name), JOINT_NAMES, "joint_states.name")
    pos = _in_order(as_vector(msg.position, N_JOINTS, "joint_states.position"), order)
    vel = _in_order(as_vector(msg.velocity, N_JOINTS, "joint_states.velocity"), order)
    eff = (
        _in_order(as_vector(msg.effort, N_JOINTS, "joint_states.effort"), order)
        if len(msg.effort)
        else np.zeros(N_JOINTS)
    )
    return JointArrays(stamp_ns_of(msg.header.stamp), pos, vel, eff)


def _joint_command(stamp_ns: int, effort: object) -> _JointStateContent:
    stamp = _stamp(stamp_ns)
    return _JointStateContent(stamp, JOINT_NAMES, effort=as_vector(effort, N_JOINTS, "effort"))


def joint_command_to_msg(stamp_ns: int, effort: object) -> JointState:
    """A ``joint_commands`` message: 12 names in joint order, torques [Nm] in ``effort``."""
    return _joint_state_msg(_joint_command(stamp_ns, effort))


def joint_command_to_cdr(stamp_ns: int, effort: object) -> bytes:
    """:func:`joint_command_to_msg`, serialized."""
    return _joint_state_cdr(_joint_command(stamp_ns, effort))


def joint_command_from_msg(
    msg: JointState, torque_limit: float | None = None
) -> tuple[int, np.ndarray]:
    """(stamp_ns, torques (12,) Nm in joint order) of a ``joint_commands`` message.

    Rejects wrong names or lengths, non-finite values and, with ``torque_limit``, values beyond
    it (a command that large is a bug upstream, not something to clamp silently).
    """
    order = _reorder(tuple(msg.name), JOINT_NAMES, "joint_commands.name")
    eff = _in_order(as_vector(msg.effort, N_JOINTS, "joint_commands.effort"), order)
    if torque_limit is not None and np.any(np.abs(eff) > torque_limit * (1 + 1e-9)):
        worst = int(np.argmax(np.abs(eff)))
        raise ValueError(
            f"joint_commands.effort: {JOINT_NAMES[worst]} = {eff[worst]:.3f} Nm exceeds "
            f"the limit of {torque_limit} Nm"
        )
    return stamp_ns_of(msg.header.stamp), eff


_JOINT_INDEX = {name: i for i, name in enumerate(JOINT_NAMES)}


def _partial_torques(stamp_ns: int, effort: object, joint_mask: object) -> _JointStateContent:
    eff = as_vector(effort, N_JOINTS, "effort")
    mask = as_flags(joint_mask, "joint_mask")
    if mask.shape != (N_JOINTS,):
        raise ValueError(f"joint_mask: expected 12 flags, got shape {mask.shape}")
    names = tuple(n for n, m in zip(JOINT_NAMES, mask.tolist(), strict=True) if m)
    return _JointStateContent(_stamp(stamp_ns), names, effort=eff[mask] if names else None)


def partial_torques_to_msg(stamp_ns: int, effort: object, joint_mask: object) -> JointState:
    """Torques of a subset of joints (``joint_mask`` (12,) bool): only those names are sent."""
    return _joint_state_msg(_partial_torques(stamp_ns, effort, joint_mask))


def partial_torques_to_cdr(stamp_ns: int, effort: object, joint_mask: object) -> bytes:
    """:func:`partial_torques_to_msg`, serialized."""
    return _joint_state_cdr(_partial_torques(stamp_ns, effort, joint_mask))


def partial_torques_from_msg(msg: JointState) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp_ns, torques (12,) Nm with 0 where absent, mask (12,) bool of present joints)."""
    if len(msg.effort) != len(msg.name):
        raise ValueError(f"torques.effort: {len(msg.effort)} values for {len(msg.name)} names")
    values = as_vector(msg.effort, len(msg.name), "torques.effort")
    index: list[int] = []  # joint index of each name, in message order
    for name in msg.name:
        # isinstance first: an unhashable name is an unknown joint, not a TypeError.
        i = _JOINT_INDEX.get(name) if isinstance(name, str) else None
        if i is None:
            raise ValueError(f"torques.name: unknown joint {name!r}")
        if i in index:
            raise ValueError(f"torques.name: joint {name!r} appears twice")
        index.append(i)
    joints = np.array(index, dtype=int)  # an index array: faster to index with than a list
    eff = np.zeros(N_JOINTS)
    mask = np.zeros(N_JOINTS, dtype=bool)
    eff[joints] = values
    mask[joints] = True
    return stamp_ns_of(msg.header.stamp), eff, mask


# --------------------------------------------------------------------------- imu
class ImuArrays(NamedTuple):
    """IMU data: orientation (4,) xyzw base->world; angular velocity (3,) rad/s body frame;
    linear acceleration (3,) m/s² body frame, specific force (reads +g up at rest)."""

    stamp_ns: int
    orientation_xyzw: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray


def imu_to_msg(
    stamp_ns: int,
    orientation_xyzw: object,
    angular_velocity: object,
    linear_acceleration: object,
    frame_id: str = "base_link",
) -> Imu:
    stamp, frame_id, quat, gyro, acc = _imu_content(
        stamp_ns, orientation_xyzw, angular_velocity, linear_acceleration, frame_id
    )
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    o.x, o.y, o.z, o.w = quat
    w.x, w.y, w.z = gyro
    a.x, a.y, a.z = acc
    return msg


def imu_to_cdr(
    stamp_ns: int,
    orientation_xyzw: object,
    angular_velocity: object,
    linear_acceleration: object,
    frame_id: str = "base_link",
) -> bytes:
    """:func:`imu_to_msg`, serialized (see :mod:`solo_msgs_py.cdr`)."""
    (sec, nanosec), frame_id, quat, gyro, acc = _imu_content(
        stamp_ns, orientation_xyzw, angular_velocity, linear_acceleration, frame_id
    )
    return cdr.write_imu(sec, nanosec, frame_id, quat, gyro, acc)


def _imu_content(stamp_ns, orientation_xyzw, angular_velocity, linear_acceleration, frame_id):
    """The checked fields of an IMU message: (stamp, frame_id, quat, gyro, acc), lists."""
    quat = _unit_quaternion(orientation_xyzw, "orientation")
    gyro = as_vector(angular_velocity, 3, "angular_velocity")
    acc = as_vector(linear_acceleration, 3, "linear_acceleration")
    stamp = _stamp(stamp_ns)
    frame_id = _check_text(frame_id, "frame_id")
    return stamp, frame_id, quat.tolist(), gyro.tolist(), acc.tolist()


def imu_from_msg(msg: Imu) -> ImuArrays:
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return _imu_arrays(
        stamp_ns_of(msg.header.stamp), [o.x, o.y, o.z, o.w], [w.x, w.y, w.z], [a.x, a.y, a.z]
    )


def imu_from_cdr(data: bytes) -> ImuArrays:
    """:func:`imu_from_msg` of a serialized ``Imu`` (a raw subscription's bytes)."""
    if not cdr.is_little_endian_cdr(data):
        return imu_from_msg(_deserialize(data, Imu))
    header, orientation, angular, linear = cdr.read_imu(data)
    return _imu_arrays(stamp_ns_of(header.stamp), orientation, angular, linear)


def _imu_arrays(
    stamp_ns: int, orientation: Sequence, angular: Sequence, linear: Sequence
) -> ImuArrays:
    return ImuArrays(
        stamp_ns,
        _unit_quaternion(list(orientation), "imu.orientation"),
        as_vector(list(angular), 3, "imu.angular_velocity"),
        as_vector(list(linear), 3, "imu.linear_acceleration"),
    )


# --------------------------------------------------------------------------- odometry
class OdometryArrays(NamedTuple):
    """Base pose and twist: position (3,) m and orientation (4,) xyzw in the parent frame;
    linear (3,) m/s and angular (3,) rad/s velocity in ``base_link`` (REP-105)."""

    stamp_ns: int
    position: np.ndarray
    orientation_xyzw: np.ndarray
    linear_velocity_body: np.ndarray
    angular_velocity_body: np.ndarray


def odometry_to_msg(*args: object, **kwargs: object) -> Odometry:
    """``nav_msgs/Odometry`` of :func:`odometry_content`'s arguments: pose in ``frame_id``,
    twist in ``child_frame_id``."""
    c = odometry_content(*args, **kwargs)
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = c.stamp
    msg.header.frame_id = c.frame_id
    msg.child_frame_id = c.child_frame_id
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = c.pose
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = c.twist
    if c.pose_covariance is not None:
        msg.pose.covariance = c.pose_covariance
    if c.twist_covariance is not None:
        msg.twist.covariance = c.twist_covariance
    return msg


def odometry_to_cdr(*args: object, **kwargs: object) -> bytes:
    """:func:`odometry_to_msg` (the same arguments), serialized (see :mod:`solo_msgs_py.cdr`)."""
    c = odometry_content(*args, **kwargs)
    return cdr.write_odometry(*c.stamp, *c[1:])


class _OdometryContent(NamedTuple):
    stamp: tuple[int, int]
    frame_id: str
    child_frame_id: str
    pose: list[float]  # position xyz, orientation xyzw
    twist: list[float]  # linear xyz, angular xyz
    pose_covariance: np.ndarray | None  # (36,) row-major 6 x 6
    twist_covariance: np.ndarray | None


def odometry_content(
    stamp_ns: int,
    frame_id: str,
    position: object,
    orientation_xyzw: object,
    linear_velocity_body: object,
    angular_velocity_body: object,
    pose_covariance_diag: object | None = None,
    twist_covariance_diag: object | None = None,
    child_frame_id: str = "base_link",
) -> _OdometryContent:
    """The checked content of an Odometry message (``ValueError`` naming the field).

    Covariance diagonals (6,) are optional (x y z roll pitch yaw / vx vy vz wx wy wz).
    """
    pos = as_vector(position, 3, "position")
    quat = _unit_quaternion(orientation_xyzw, "orientation")
    lin = as_vector(linear_velocity_body, 3, "linear_velocity_body")
    ang = as_vector(angular_velocity_body, 3, "angular_velocity_body")
    stamp = _stamp(stamp_ns)
    frame_id = _check_text(frame_id, "frame_id")
    child_frame_id = _check_text(child_frame_id, "child_frame_id")
    covariances = []
    for diag, field in (
        (pose_covariance_diag, "pose_covariance_diag"),
        (twist_covariance_diag, "twist_covariance_diag"),
    ):
        if diag is None:
            covariances.append(None)
            continue
        full = np.zeros(36)
        full[::7] = as_vector(diag, 6, field)  # row-major 6 x 6: every 7th is the diagonal
        covariances.append(full)
    return _OdometryContent(
        stamp, frame_id, child_frame_id, pos.tolist() + quat.tolist(),
        lin.tolist() + ang.tolist(), *covariances,
    )  # fmt: skip


def odometry_from_msg(msg: Odometry) -> OdometryArrays:
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    t = msg.twist.twist
    return _odometry_arrays(
        stamp_ns_of(msg.header.stamp),
        [p.x, p.y, p.z, o.x, o.y, o.z, o.w],
        [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z],
    )


@decoded_once
def odometry_from_cdr(data: bytes) -> OdometryArrays:
    """:func:`odometry_from_msg` of a serialized ``Odometry`` (a raw subscription's bytes)."""
    if not cdr.is_little_endian_cdr(data):
        return odometry_from_msg(_deserialize(data, Odometry))
    header, pose, twist = cdr.read_odometry(data)
    return _odometry_arrays(stamp_ns_of(header.stamp), pose, twist)


def _odometry_arrays(stamp_ns: int, pose: Sequence, twist: Sequence) -> OdometryArrays:
    """``pose``: position xyz, orientation xyzw; ``twist``: linear xyz, angular xyz."""
    return OdometryArrays(
        stamp_ns,
        as_vector(list(pose[:3]), 3, "odometry.position"),
        _unit_quaternion(list(pose[3:]), "odometry.orientation"),
        as_vector(list(twist[:3]), 3, "odometry.linear"),
        as_vector(list(twist[3:]), 3, "odometry.angular"),
    )


# --------------------------------------------------------------------------- foot contacts
def _foot_contacts(stamp_ns: int, normal_forces: object) -> _JointStateContent:
    forces = as_vector(normal_forces, len(FOOT_NAMES), "normal_forces")
    return _JointStateContent(_stamp(stamp_ns), FOOT_NAMES, effort=forces)


def foot_contacts_to_msg(stamp_ns: int, normal_forces: object) -> JointState:
    """``sim/foot_contacts``: true normal force [N] per foot in ``effort``, names FL_FOOT..."""
    return _joint_state_msg(_foot_contacts(stamp_ns, normal_forces))


def foot_contacts_to_cdr(stamp_ns: int, normal_forces: object) -> bytes:
    """:func:`foot_contacts_to_msg`, serialized."""
    return _joint_state_cdr(_foot_contacts(stamp_ns, normal_forces))


def foot_contacts_from_msg(msg: JointState) -> tuple[int, np.ndarray]:
    order = _reorder(tuple(msg.name), FOOT_NAMES, "foot_contacts.name")
    forces = _in_order(as_vector(msg.effort, len(FOOT_NAMES), "foot_contacts.effort"), order)
    return stamp_ns_of(msg.header.stamp), forces


# --------------------------------------------------------------------------- cmd_vel
class VelocityCommand(NamedTuple):
    """Desired base velocity in the heading frame: vx, vy [m/s], wz [rad/s]."""

    vx: float
    vy: float
    wz: float


MAX_COMMAND = VelocityCommand(vx=2.0, vy=1.0, wz=3.0)  # m/s, m/s, rad/s: beyond is an input error


def twist_to_msg(vx: float, vy: float, wz: float) -> Twist:
    values = as_vector([vx, vy, wz], 3, "cmd_vel")
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = map(float, values)
    return msg


def twist_from_msg(msg: Twist, limits: VelocityCommand = MAX_COMMAND) -> VelocityCommand:
    """The command of a ``cmd_vel`` message; rejects non-finite or out-of-range values.

    ``linear.z``, ``angular.x`` and ``angular.y`` are not commands of a walking base: non-zero
    values are ignored (a planar command is what every teleop sends).
    """
    vx, vy, wz = as_vector([msg.linear.x, msg.linear.y, msg.angular.z], 3, "cmd_vel")
    for name, value, limit in (
        ("linear.x", vx, limits.vx),
        ("linear.y", vy, limits.vy),
        ("angular.z", wz, limits.wz),
    ):
        if abs(value) > limit:
            raise ValueError(f"cmd_vel.{name}: {value} is beyond the limit of ±{limit}")
    return VelocityCommand(float(vx), float(vy), float(wz))


# --------------------------------------------------------------------------- labelled vector
_CHECKED_LABELS: dict[int, tuple] = {}  # id -> label tuple already checked (kept alive here)
_MAX_CHECKED_LABELS = 64  # tuples remembered: the codecs use a handful of constant ones


def _label_tuple(labels: object) -> tuple[str, ...]:
    """``labels`` as a tuple of str; ``ValueError`` naming ``labels`` (DDS rejects other names)."""
    # A tuple is immutable and the cache holds a reference (its id cannot be reused), so one
    # checked before needs no new pass; the gait/stance codecs send constant tuples at 500 Hz.
    if _CHECKED_LABELS.get(id(labels)) is labels:
        return labels  # type: ignore[return-value]
    try:
        if isinstance(labels, str):  # tuple("abc") would make one label per character
            raise TypeError("a single string")
        names = tuple(labels)  # type: ignore[call-overload]
    except TypeError:
        raise ValueError(
            f"labels: expected a sequence of strings, got {_preview(labels)}"
        ) from None
    # One pass in C over the types, then a subclass check per distinct type only.
    if not all(issubclass(t, str) for t in set(map(type, names))):
        bad = next(n for n in names if not isinstance(n, str))
        raise ValueError(f"labels: expected strings, got {_preview(bad)}")
    if type(labels) is tuple and len(_CHECKED_LABELS) < _MAX_CHECKED_LABELS:
        _CHECKED_LABELS[id(labels)] = labels
    return names


def labelled_vector_to_msg(stamp_ns: int, labels: Sequence[str], values: object) -> JointState:
    """A stamped, self-describing float vector: ``name`` = labels, ``position`` = values.

    Used for internal topics, since only the standard message packages are available from PyPI
    (no custom ``.msg`` can be generated there).
    """
    return _joint_state_msg(_labelled_vector(stamp_ns, labels, values))


def labelled_vector_to_cdr(stamp_ns: int, labels: Sequence[str], values: object) -> bytes:
    """:func:`labelled_vector_to_msg`, serialized."""
    return _joint_state_cdr(_labelled_vector(stamp_ns, labels, values))


def _labelled_vector(stamp_ns: int, labels: Sequence[str], values: object) -> _JointStateContent:
    names = _label_tuple(labels)
    vec = as_vector(values, len(names), "values")
    return _JointStateContent(_stamp(stamp_ns), names, position=vec)


def labelled_vector_from_msg(
    msg: JointState, labels: Sequence[str], field: str
) -> tuple[int, np.ndarray]:
    """(stamp_ns, values (len(labels),)) in the order of ``labels``."""
    order = _reorder(tuple(msg.name), labels, f"{field}.name")
    values = _in_order(as_vector(msg.position, len(labels), f"{field}.position"), order)
    return stamp_ns_of(msg.header.stamp), values


# --------------------------------------------------------------------------- raw (CDR) input
# The controllers subscribe raw and decode with these: the same results and the same
# ValueErrors as the *_from_msg converters on the deserialized message, in a fraction of the
# time (see solo_msgs_py.cdr for why and how).
def _deserialize(data: bytes, msg_type: type):
    """rclpy's deserializer, for bytes :mod:`solo_msgs_py.cdr` does not read (not
    little-endian CDR); ``ValueError`` for bytes that are no message of ``msg_type``."""
    try:
        return deserialize_message(data, msg_type)
    except Exception as exc:  # rclpy raises its own error types for malformed bytes
        raise ValueError(f"not a {msg_type.__name__}: {exc}") from None


def joint_state_fields(data: bytes) -> cdr.JointStateFields | JointState:
    """The fields of a serialized ``JointState`` (header, name, position, velocity, effort), as
    every ``*_from_msg`` converter of a JointState reads them."""
    if cdr.is_little_endian_cdr(data):
        return cdr.read_joint_state(data)
    return _deserialize(data, JointState)


@decoded_once
def joint_state_from_cdr(data: bytes) -> JointArrays:
    return joint_state_from_msg(joint_state_fields(data))


def joint_command_from_cdr(
    data: bytes, torque_limit: float | None = None
) -> tuple[int, np.ndarray]:
    return joint_command_from_msg(joint_state_fields(data), torque_limit)


def partial_torques_from_cdr(data: bytes) -> tuple[int, np.ndarray, np.ndarray]:
    return partial_torques_from_msg(joint_state_fields(data))
