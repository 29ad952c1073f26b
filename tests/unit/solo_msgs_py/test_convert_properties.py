"""Property tests of every converter in ``solo_msgs_py.convert`` and ``solo_msgs_py.gait_plan``.

- ``*_to_msg`` with one argument replaced by arbitrary data (wrong lengths, NaN/inf, huge values,
  strings, None, nested and ragged lists, arrays of any dtype) either raises ValueError whose
  message starts with that argument's field name, or succeeds; a success decodes back to the
  value given (as float64) and survives DDS serialisation.
- ``*_from_msg`` on the real message classes with arbitrary name lists and float values either
  raises ValueError naming the message field, or decodes exactly what a by-name lookup gives.
- Valid data round-trips to 1e-12.

Regression tests of the bugs these properties found (huge ints, complex arrays, ragged flags,
bad stamps, non-string labels, unnamed scalar errors) are at the end of the file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState

from solo_msgs_py import convert
from solo_msgs_py.gait_plan import (
    STANCE_FORCE_LABELS,
    GaitPlanData,
    StanceForcesData,
    gait_plan_from_msg,
    gait_plan_labels,
    gait_plan_to_msg,
    stance_forces_from_msg,
    stance_forces_to_msg,
)
from solo_msgs_py.robot import FOOT_NAMES, JOINT_NAMES, LEGS

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ROUND_TRIP_TOL = 1e-12
MAX_STAMP_NS = convert.MAX_STAMP_NS  # ns, int32 seconds of builtin_interfaces/Time
INT64_BOUND = 2**64  # most drawn integers stay below: what a sensor or a driver produces
MAX_INT = 10**400  # beyond float range (OverflowError in float()), rarer

# --------------------------------------------------------------------------- strategies
any_float = st.floats(allow_nan=True, allow_infinity=True)
finite = st.floats(-1e6, 1e6)
huge_ints = st.integers(-INT64_BOUND, INT64_BOUND) | st.integers(-MAX_INT, MAX_INT)
junk_scalars = st.none() | st.booleans() | huge_ints | any_float | st.text(max_size=4)
junk_scalars |= st.sampled_from(["1.5", "nan", "inf", "", "x"]) | st.complex_numbers(
    max_magnitude=5
)
arbitrary = st.recursive(
    junk_scalars,
    lambda children: (
        st.lists(children, max_size=14)
        | st.tuples(children, children)
        | st.dictionaries(st.text(max_size=2), children, max_size=2)
    ),
    max_leaves=30,
)
arrays = hnp.arrays(
    st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.dtype("U3"), np.complex128]),
    hnp.array_shapes(min_dims=0, max_dims=3, max_side=13),
)
vector_lists = st.integers(0, 14).flatmap(lambda n: st.lists(any_float, min_size=n, max_size=n))
bad_values = arbitrary | arrays | vector_lists | st.lists(vector_lists, max_size=5)


def _vector(n: int, elements: st.SearchStrategy = finite) -> st.SearchStrategy:
    return hnp.arrays(np.float64, n, elements=elements)


def _matrix(shape: tuple[int, ...]) -> st.SearchStrategy:
    return hnp.arrays(np.float64, shape, elements=finite)


@st.composite
def _unit_quaternions(draw) -> np.ndarray:
    q = draw(hnp.arrays(np.float64, 4, elements=st.floats(-1.0, 1.0)))
    assume(np.linalg.norm(q) > 0.1)
    return q / np.linalg.norm(q)


stamps = st.integers(0, MAX_STAMP_NS)


# --------------------------------------------------------------------------- to_msg cases
_PLAN_SCALARS = ("horizon_dt", "body_height", "step_period", "duty_factor", "swing_height")


@st.composite
def valid_plans(draw) -> dict:
    k = draw(st.integers(1, 6))
    flags = hnp.arrays(np.bool_, 4)
    return {
        "stamp_ns": draw(stamps),
        "phase": draw(_vector(4)),
        "in_stance": draw(flags),
        "stance_progress": draw(_vector(4)),
        "swing_progress": draw(_vector(4)),
        "time_to_switch": draw(_vector(4)),
        "contact_schedule": draw(hnp.arrays(np.bool_, (k, 4))),
        "horizon_dt": draw(finite),
        "foot_position_ref": draw(_matrix((4, 3))),
        "foot_velocity_ref": draw(_matrix((4, 3))),
        "foot_acceleration_ref": draw(_matrix((4, 3))),
        "foothold": draw(_matrix((4, 3))),
        "command": draw(_vector(3)),
        "body_height": draw(finite),
        "step_period": draw(finite),
        "duty_factor": draw(finite),
        "swing_height": draw(finite),
    }


def _f(value: Any) -> np.ndarray:
    return np.asarray(value, dtype=np.float64)


def _check_joint_state(kw: dict, msg: JointState) -> None:
    decoded = convert.joint_state_from_msg(msg)
    assert decoded.stamp_ns == kw["stamp_ns"]
    for name in ("position", "velocity", "effort"):
        np.testing.assert_allclose(getattr(decoded, name), _f(kw[name]), rtol=ROUND_TRIP_TOL)


def _check_joint_command(kw: dict, msg: JointState) -> None:
    stamp, effort = convert.joint_command_from_msg(msg)
    assert stamp == kw["stamp_ns"]
    np.testing.assert_allclose(effort, _f(kw["effort"]), rtol=ROUND_TRIP_TOL)


def _check_partial(kw: dict, msg: JointState) -> None:
    stamp, effort, mask = convert.partial_torques_from_msg(msg)
    expected_mask = np.asarray(kw["joint_mask"], dtype=bool)
    assert stamp == kw["stamp_ns"]
    np.testing.assert_array_equal(mask, expected_mask)
    np.testing.assert_allclose(effort, np.where(expected_mask, _f(kw["effort"]), 0.0))


def _check_imu(kw: dict, msg: Imu) -> None:
    decoded = convert.imu_from_msg(msg)
    q = _f(kw["orientation_xyzw"])
    np.testing.assert_allclose(decoded.orientation_xyzw, q / np.linalg.norm(q), rtol=1e-12)
    np.testing.assert_allclose(decoded.angular_velocity, _f(kw["angular_velocity"]))
    np.testing.assert_allclose(decoded.linear_acceleration, _f(kw["linear_acceleration"]))


def _check_odometry(kw: dict, msg: Odometry) -> None:
    decoded = convert.odometry_from_msg(msg)
    q = _f(kw["orientation_xyzw"])
    np.testing.assert_allclose(decoded.position, _f(kw["position"]), rtol=ROUND_TRIP_TOL)
    np.testing.assert_allclose(decoded.orientation_xyzw, q / np.linalg.norm(q), rtol=1e-12)
    np.testing.assert_allclose(decoded.linear_velocity_body, _f(kw["linear_velocity_body"]))
    np.testing.assert_allclose(decoded.angular_velocity_body, _f(kw["angular_velocity_body"]))
    for name, cov in (
        ("pose_covariance_diag", msg.pose.covariance),
        ("twist_covariance_diag", msg.twist.covariance),
    ):
        if kw[name] is not None:
            np.testing.assert_allclose(np.diag(np.reshape(cov, (6, 6))), _f(kw[name]))


def _check_contacts(kw: dict, msg: JointState) -> None:
    stamp, forces = convert.foot_contacts_from_msg(msg)
    assert stamp == kw["stamp_ns"]
    np.testing.assert_allclose(forces, _f(kw["normal_forces"]), rtol=ROUND_TRIP_TOL)


def _check_twist(kw: dict, msg: Twist) -> None:
    limits = convert.VelocityCommand(math.inf, math.inf, math.inf)
    decoded = convert.twist_from_msg(msg, limits)
    np.testing.assert_allclose(decoded, [kw["vx"], kw["vy"], kw["wz"]], rtol=ROUND_TRIP_TOL)


LABELS = ("a", "b/c", "FL_HAA")


def _check_labelled(kw: dict, msg: JointState) -> None:
    stamp, values = convert.labelled_vector_from_msg(msg, kw["labels"], "v")
    assert stamp == kw["stamp_ns"]
    np.testing.assert_allclose(values, _f(kw["values"]), rtol=ROUND_TRIP_TOL)


def _check_plan(kw: dict, msg: JointState) -> None:
    decoded = gait_plan_from_msg(msg)
    for name, value in kw.items():
        got = getattr(decoded, name)
        if name in ("in_stance", "contact_schedule"):
            np.testing.assert_array_equal(got, np.asarray(value, dtype=bool))
        elif name == "stamp_ns":
            assert got == value
        else:
            np.testing.assert_allclose(got, _f(value), rtol=ROUND_TRIP_TOL)


def _check_stance(kw: dict, msg: JointState) -> None:
    decoded = stance_forces_from_msg(msg)
    assert decoded.stamp_ns == kw["stamp_ns"]
    np.testing.assert_allclose(decoded.forces, _f(kw["forces"]), rtol=ROUND_TRIP_TOL)
    assert decoded.status == float(kw["status"])
    assert decoded.solve_time_ms == float(kw["solve_time_ms"])
    assert decoded.used_fallback is bool(kw["used_fallback"])


@dataclasses.dataclass(frozen=True)
class ToMsgCase:
    """``build(**kwargs)`` -> message; ``valid`` draws valid kwargs; ``check(kwargs, msg)``."""

    build: Callable[..., Any]
    valid: st.SearchStrategy[dict]
    check: Callable[[dict, Any], None]
    vector_args: tuple[str, ...]  # arguments whose ValueError starts with their own name


TO_MSG: dict[str, ToMsgCase] = {
    "joint_state": ToMsgCase(
        convert.joint_state_to_msg,
        st.fixed_dictionaries(
            {
                "stamp_ns": stamps,
                "position": _vector(12),
                "velocity": _vector(12),
                "effort": _vector(12),
            }
        ),  # fmt: skip
        _check_joint_state,
        ("position", "velocity", "effort"),
    ),
    "joint_command": ToMsgCase(
        convert.joint_command_to_msg,
        st.fixed_dictionaries({"stamp_ns": stamps, "effort": _vector(12)}),
        _check_joint_command,
        ("effort",),
    ),
    "partial_torques": ToMsgCase(
        convert.partial_torques_to_msg,
        st.fixed_dictionaries(
            {"stamp_ns": stamps, "effort": _vector(12), "joint_mask": hnp.arrays(np.bool_, 12)}
        ),
        _check_partial,
        ("effort", "joint_mask"),
    ),
    "imu": ToMsgCase(
        convert.imu_to_msg,
        st.fixed_dictionaries(
            {
                "stamp_ns": stamps,
                "orientation_xyzw": _unit_quaternions(),
                "angular_velocity": _vector(3),
                "linear_acceleration": _vector(3),
            }
        ),  # fmt: skip
        _check_imu,
        ("orientation_xyzw", "angular_velocity", "linear_acceleration"),
    ),
    "odometry": ToMsgCase(
        convert.odometry_to_msg,
        st.fixed_dictionaries(
            {
                "stamp_ns": stamps,
                "frame_id": st.sampled_from(["odom", "world"]),
                "position": _vector(3),
                "orientation_xyzw": _unit_quaternions(),
                "linear_velocity_body": _vector(3),
                "angular_velocity_body": _vector(3),
                "pose_covariance_diag": st.none() | _vector(6),
                "twist_covariance_diag": st.none() | _vector(6),
            }
        ),  # fmt: skip
        _check_odometry,
        (
            "position",
            "orientation_xyzw",
            "linear_velocity_body",
            "angular_velocity_body",
            "pose_covariance_diag",
            "twist_covariance_diag",
        ),
    ),  # fmt: skip
    "foot_contacts": ToMsgCase(
        convert.foot_contacts_to_msg,
        st.fixed_dictionaries({"stamp_ns": stamps, "normal_forces": _vector(4)}),
        _check_contacts,
        ("normal_forces",),
    ),
    "twist": ToMsgCase(
        convert.twist_to_msg,
        st.fixed_dictionaries({"vx": finite, "vy": finite, "wz": finite}),
        _check_twist,
        ("vx", "vy", "wz"),
    ),
    "labelled_vector": ToMsgCase(
        convert.labelled_vector_to_msg,
        st.fixed_dictionaries(
            {"stamp_ns": stamps, "labels": st.just(LABELS), "values": _vector(len(LABELS))}
        ),
        _check_labelled,
        ("values",),
    ),
    "gait_plan": ToMsgCase(
        lambda **kw: gait_plan_to_msg(GaitPlanData(**kw)),
        valid_plans(),
        _check_plan,
        tuple(f.name for f in dataclasses.fields(GaitPlanData) if f.name != "stamp_ns"),
    ),
    "stance_forces": ToMsgCase(
        lambda **kw: stance_forces_to_msg(StanceForcesData(**kw)),
        st.fixed_dictionaries(
            {
                "stamp_ns": stamps,
                "forces": _matrix((4, 3)),
                "status": finite,
                "solve_time_ms": finite,
                "used_fallback": st.booleans(),
            }
        ),  # fmt: skip
        _check_stance,
        ("forces", "status", "solve_time_ms"),
    ),
}

# The field name an error must start with: the argument's own, except the twist components,
# which are checked together as "cmd_vel".
ERROR_FIELD = {"vx": "cmd_vel", "vy": "cmd_vel", "wz": "cmd_vel", "orientation_xyzw": "orientation"}


def _serialises(msg: Any) -> None:
    """A message a converter returned can be sent over DDS unchanged."""
    assert deserialize_message(serialize_message(msg), type(msg)) == msg


@SETTINGS
@given(st.data())
def test_valid_data_round_trips(data):
    name = data.draw(st.sampled_from(sorted(TO_MSG)), label="converter")
    case = TO_MSG[name]
    kwargs = data.draw(case.valid, label="kwargs")
    msg = case.build(**kwargs)
    case.check(kwargs, msg)
    _serialises(msg)


@SETTINGS
@given(st.data())
def test_one_bad_argument_is_a_value_error_naming_it(data):
    name = data.draw(st.sampled_from(sorted(TO_MSG)), label="converter")
    case = TO_MSG[name]
    kwargs = data.draw(case.valid, label="valid kwargs")
    argument = data.draw(st.sampled_from(case.vector_args), label="argument")
    bad = data.draw(bad_values, label="value")
    kwargs[argument] = bad
    try:
        msg = case.build(**kwargs)
    except ValueError as exc:
        field = ERROR_FIELD.get(argument, argument)
        assert str(exc).startswith(f"{field}:"), f"{field} not named first: {exc}"
        return
    # Accepted: it was numeric data of the right shape, and the message carries it exactly.
    case.check(kwargs, msg)
    _serialises(msg)


@SETTINGS
@given(st.data(), st.integers(-INT64_BOUND, -1) | st.integers(-MAX_INT, -1))
def test_negative_stamps_are_rejected_by_name(data, stamp):
    name = data.draw(st.sampled_from(sorted(set(TO_MSG) - {"twist"})), label="converter")
    case = TO_MSG[name]
    kwargs = data.draw(case.valid, label="kwargs")
    kwargs["stamp_ns"] = stamp
    with pytest.raises(ValueError, match=r"^stamp"):
        case.build(**kwargs)


@SETTINGS
@given(
    st.floats(0.0, 2.0e9)
    | st.sampled_from([math.nan, math.inf, -math.inf])
    | st.floats(max_value=-1e-9, allow_infinity=True)
)
def test_seconds_to_ns_is_exact_or_a_named_error(t):
    try:
        ns = convert.seconds_to_ns(t)
    except ValueError as exc:
        assert str(exc).startswith("stamp"), str(exc)
        assert not (math.isfinite(t) and t >= 0.0)
        return
    assert isinstance(ns, int) and ns >= 0
    assert abs(convert.seconds(ns) - t) <= 0.5e-9 + 1e-15 * t
    assert convert.stamp_ns_of(convert.time_msg(ns)) == ns


@SETTINGS
@given(
    st.data(),
    junk_scalars
    | stamps.map(np.int64)
    | st.integers(MAX_STAMP_NS + 1, MAX_INT)
    | st.sampled_from([MAX_STAMP_NS, MAX_STAMP_NS + 1, 0.0, np.float64(3.0), np.True_]),
)
def test_any_stamp_is_exact_or_a_named_error(data, stamp):
    name = data.draw(st.sampled_from(sorted(set(TO_MSG) - {"twist"})), label="converter")
    case = TO_MSG[name]
    kwargs = data.draw(case.valid, label="kwargs")
    kwargs["stamp_ns"] = stamp
    valid = (
        isinstance(stamp, (int, np.integer))
        and not isinstance(stamp, (bool, np.bool_))
        and 0 <= stamp <= MAX_STAMP_NS
    )
    try:
        msg = case.build(**kwargs)
    except ValueError as exc:
        assert str(exc).startswith("stamp"), str(exc)
        assert not valid
        return
    assert valid
    assert convert.stamp_ns_of(msg.header.stamp) == stamp
    _serialises(msg)


# --------------------------------------------------------------------------- from_msg
@st.composite
def name_lists(draw, expected: tuple[str, ...]) -> list[str]:
    """Permutations of ``expected``, sometimes with a name dropped, duplicated or replaced."""
    names = list(draw(st.permutations(expected)))
    edit = draw(st.sampled_from(["none", "none", "drop", "duplicate", "replace", "extra", "any"]))
    if edit == "drop" and names:
        names.pop(draw(st.integers(0, len(names) - 1)))
    elif edit == "duplicate" and len(names) > 1:
        names[0] = names[1]
    elif edit == "replace" and names:
        names[draw(st.integers(0, len(names) - 1))] = draw(st.text(max_size=8))
    elif edit == "extra":
        names.append(draw(st.sampled_from(expected) | st.text(max_size=8)))
    elif edit == "any":
        names = draw(st.lists(st.text(max_size=8), max_size=len(expected) + 2))
    return names


def _float_lists(n: int) -> st.SearchStrategy[list[float]]:
    """Mostly ``n`` values (finite, sometimes NaN/inf/huge), sometimes another length."""
    length = st.sampled_from([n, n, n, 0, n - 1, n + 1]).filter(lambda m: m >= 0)
    values = st.floats(-1e3, 1e3) | any_float
    return length.flatmap(lambda m: st.lists(values, min_size=m, max_size=m))


def _by_name(names: list[str], values: list[float], expected: tuple[str, ...]) -> np.ndarray | None:
    """Reference decode: ``values`` in ``expected`` order, or None if not decodable."""
    if sorted(names) != sorted(expected) or len(set(names)) != len(names):
        return None
    if len(values) != len(names) or not all(math.isfinite(v) for v in values):
        return None
    lookup = dict(zip(names, values, strict=True))
    return np.array([lookup[n] for n in expected])


def _message(names: list[str], stamp_ns: int, **arrays: list[float]) -> JointState:
    msg = JointState()
    msg.header.stamp = convert.time_msg(stamp_ns)
    msg.name = names
    for field, values in arrays.items():
        setattr(msg, field, values)
    return msg


def _expect_named_error(call: Callable[[], Any], prefix: str) -> Any:
    """call(); a ValueError must start with ``prefix``; returns the result or None."""
    try:
        return call()
    except ValueError as exc:
        assert str(exc).startswith(prefix), f"{prefix!r} not named first: {exc}"
        return None


@SETTINGS
@given(
    names=name_lists(JOINT_NAMES),
    position=_float_lists(12),
    velocity=_float_lists(12),
    effort=_float_lists(12),
    stamp=stamps,
)
def test_joint_state_from_msg(names, position, velocity, effort, stamp):
    msg = _message(names, stamp, position=position, velocity=velocity, effort=effort)
    decoded = _expect_named_error(lambda: convert.joint_state_from_msg(msg), "joint_states.")
    pos = _by_name(names, position, JOINT_NAMES)
    vel = _by_name(names, velocity, JOINT_NAMES)
    eff = np.zeros(12) if not effort else _by_name(names, effort, JOINT_NAMES)
    if decoded is None:
        assert pos is None or vel is None or eff is None
        return
    assert decoded.stamp_ns == stamp
    np.testing.assert_array_equal(decoded.position, pos)
    np.testing.assert_array_equal(decoded.velocity, vel)
    np.testing.assert_array_equal(decoded.effort, eff)


@SETTINGS
@given(
    names=name_lists(JOINT_NAMES),
    effort=_float_lists(12),
    limit=st.none() | st.floats(0.0, 10.0),
)
def test_joint_command_from_msg(names, effort, limit):
    msg = _message(names, 7, effort=effort)
    decoded = _expect_named_error(
        lambda: convert.joint_command_from_msg(msg, limit), "joint_commands."
    )
    expected = _by_name(names, effort, JOINT_NAMES)
    if expected is not None and limit is not None and np.any(np.abs(expected) > limit * 1.01):
        expected = None
    if decoded is None:
        assert expected is None or (limit is not None and np.any(np.abs(expected) > limit))
        return
    np.testing.assert_array_equal(decoded[1], expected)


@SETTINGS
@given(
    names=st.lists(st.sampled_from(JOINT_NAMES) | st.text(max_size=6), max_size=14),
    effort=_float_lists(6),
)
def test_partial_torques_from_msg(names, effort):
    msg = _message(names, 3, effort=effort)
    decoded = _expect_named_error(lambda: convert.partial_torques_from_msg(msg), "torques.")
    ok = (
        len(names) == len(effort)
        and len(set(names)) == len(names)
        and set(names) <= set(JOINT_NAMES)
        and all(math.isfinite(v) for v in effort)
    )
    assert (decoded is not None) == ok
    if decoded is not None:
        _, torques, mask = decoded
        lookup = dict(zip(names, effort, strict=True))
        np.testing.assert_array_equal(mask, [n in lookup for n in JOINT_NAMES])
        np.testing.assert_array_equal(torques, [lookup.get(n, 0.0) for n in JOINT_NAMES])


@SETTINGS
@given(names=name_lists(FOOT_NAMES), forces=_float_lists(4))
def test_foot_contacts_from_msg(names, forces):
    msg = _message(names, 3, effort=forces)
    decoded = _expect_named_error(lambda: convert.foot_contacts_from_msg(msg), "foot_contacts.")
    expected = _by_name(names, forces, FOOT_NAMES)
    assert (decoded is None) == (expected is None)
    if decoded is not None:
        np.testing.assert_array_equal(decoded[1], expected)


@SETTINGS
@given(names=name_lists(STANCE_FORCE_LABELS), values=_float_lists(len(STANCE_FORCE_LABELS)))
def test_stance_forces_from_msg(names, values):
    msg = _message(names, 3, position=values)
    decoded = _expect_named_error(lambda: stance_forces_from_msg(msg), "stance/forces.")
    expected = _by_name(names, values, STANCE_FORCE_LABELS)
    assert (decoded is None) == (expected is None)
    if decoded is not None:
        np.testing.assert_array_equal(decoded.forces.ravel(), expected[:12])
        assert decoded.status == expected[12]
        assert decoded.solve_time_ms == expected[13]
        assert decoded.used_fallback is bool(expected[14] > 0.5)


@st.composite
def plan_messages(draw) -> tuple[list[str], list[float], int]:
    k = draw(st.integers(1, 4))
    labels = tuple(gait_plan_labels(k))
    return draw(name_lists(labels)), draw(_float_lists(len(labels))), k


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plan_messages())
def test_gait_plan_from_msg(case):
    names, values, k = case
    msg = _message(names, 11, position=values)
    decoded = _expect_named_error(lambda: gait_plan_from_msg(msg), "gait/plan")
    # A name list of another (valid) horizon is fine too: decode against its own labels.
    k_names = (len(names) - len(gait_plan_labels(0))) // 4
    expected = _by_name(names, values, tuple(gait_plan_labels(k_names))) if k_names > 0 else None
    if expected is not None and expected[-1] < 0.0:  # next_plan_in: a time ahead, never back
        expected = None
    assert (decoded is None) == (expected is None)
    if decoded is None:
        return
    d = dict(zip(gait_plan_labels(k_names), expected, strict=True))
    assert decoded.next_plan_in == d["next_plan_in"]
    assert decoded.horizon_steps == k_names
    for i, leg in enumerate(LEGS):
        assert decoded.phase[i] == d[f"{leg}/phase"]
        assert decoded.in_stance[i] == (d[f"{leg}/in_stance"] > 0.5)
        assert decoded.time_to_switch[i] == d[f"{leg}/time_to_switch"]
        for a, axis in enumerate("xyz"):
            assert decoded.foothold[i, a] == d[f"{leg}/foothold/{axis}"]
            assert decoded.foot_velocity_ref[i, a] == d[f"{leg}/foot_velocity_ref/{axis}"]
        for step in range(k_names):
            assert decoded.contact_schedule[step, i] == (d[f"schedule/k{step:02d}/{leg}"] > 0.5)
    assert decoded.horizon_dt == d["horizon_dt"]
    assert decoded.swing_height == d["swing_height"]
    np.testing.assert_array_equal(decoded.command, [d["cmd/vx"], d["cmd/vy"], d["cmd/wz"]])


@SETTINGS
@given(
    quat=st.lists(any_float | st.floats(-1, 1), min_size=4, max_size=4),
    vectors=st.lists(any_float | finite, min_size=12, max_size=12),
)
# Found by hypothesis: an inf where only the IMU reads it (the odometry does not use 3..5).
@example(quat=[0.0, 0.0, 0.5, 0.75], vectors=[0.0] * 5 + [math.inf] + [0.0] * 6)
def test_imu_and_odometry_from_msg(quat, vectors):
    imu = Imu()
    o = imu.orientation
    o.x, o.y, o.z, o.w = quat
    w, a = imu.angular_velocity, imu.linear_acceleration
    w.x, w.y, w.z, a.x, a.y, a.z = vectors[:6]
    odom = Odometry()
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    p.x, p.y, p.z = vectors[6:9]
    q.x, q.y, q.z, q.w = quat
    t = odom.twist.twist
    t.linear.x, t.linear.y, t.linear.z = vectors[9:12]
    t.angular.x, t.angular.y, t.angular.z = vectors[:3]
    norm = float(np.linalg.norm(quat)) if all(map(math.isfinite, quat)) else math.nan
    quat_ok = 0.9 < norm < 1.1
    imu_out = _expect_named_error(lambda: convert.imu_from_msg(imu), "imu.")
    odom_out = _expect_named_error(lambda: convert.odometry_from_msg(odom), "odometry.")
    imu_finite = all(map(math.isfinite, vectors[0:6]))
    # The odometry reads vectors 6..11 and, for its angular velocity, 0..2 (not 3..5).
    odom_finite = all(map(math.isfinite, vectors[0:3] + vectors[6:12]))
    assert (imu_out is not None) == (quat_ok and imu_finite)
    assert (odom_out is not None) == (quat_ok and odom_finite)
    if imu_out is not None:
        np.testing.assert_allclose(imu_out.orientation_xyzw, np.array(quat) / norm, rtol=1e-12)
        np.testing.assert_array_equal(imu_out.angular_velocity, vectors[:3])
        np.testing.assert_array_equal(imu_out.linear_acceleration, vectors[3:6])
    if odom_out is not None:
        np.testing.assert_array_equal(odom_out.position, vectors[6:9])
        np.testing.assert_array_equal(odom_out.linear_velocity_body, vectors[9:12])


@SETTINGS
@given(st.lists(any_float | st.floats(-3.5, 3.5), min_size=6, max_size=6))
def test_twist_from_msg(values):
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z = values[:3]
    msg.angular.x, msg.angular.y, msg.angular.z = values[3:]
    decoded = _expect_named_error(lambda: convert.twist_from_msg(msg), "cmd_vel")
    vx, vy, wz = values[0], values[1], values[5]
    limits = convert.MAX_COMMAND
    ok = all(map(math.isfinite, (vx, vy, wz))) and (
        abs(vx) <= limits.vx and abs(vy) <= limits.vy and abs(wz) <= limits.wz
    )
    assert (decoded is not None) == ok
    if decoded is not None:
        assert tuple(decoded) == (vx, vy, wz)


# --------------------------------------------------------------------------- regressions
def _joint_state_kwargs() -> dict:
    return {"stamp_ns": 0, "position": np.zeros(12), "velocity": np.zeros(12),
            "effort": np.zeros(12)}  # fmt: skip


def test_huge_integer_is_a_named_value_error():
    with pytest.raises(ValueError, match=r"^position:"):
        convert.joint_state_to_msg(**{**_joint_state_kwargs(), "position": [10**400] + [0] * 11})


def test_complex_array_is_a_named_value_error():
    with np.testing.suppress_warnings() as sup:
        sup.filter(np.exceptions.ComplexWarning)
        with pytest.raises(ValueError, match=r"^effort:"):
            convert.joint_command_to_msg(0, np.full(12, 1 + 2j))


def test_ragged_joint_mask_is_named():
    with pytest.raises(ValueError, match=r"^joint_mask:"):
        convert.partial_torques_to_msg(0, np.zeros(12), [True, [True, False]] + [True] * 10)


def test_float_stamp_is_a_named_value_error():
    with pytest.raises(ValueError, match=r"^stamp"):
        convert.joint_state_to_msg(**{**_joint_state_kwargs(), "stamp_ns": 1.5})


def test_stamp_beyond_int32_seconds_is_a_named_value_error():
    with pytest.raises(ValueError, match=r"^stamp"):
        convert.joint_state_to_msg(**{**_joint_state_kwargs(), "stamp_ns": 2**40 * 10**9})


def test_none_stamp_is_a_named_value_error():
    with pytest.raises(ValueError, match=r"^stamp"):
        convert.joint_state_to_msg(**{**_joint_state_kwargs(), "stamp_ns": None})


@pytest.mark.parametrize("t", ["a", None, 1e300, 10**400, True, [1.0], 2.0**31])
def test_seconds_to_ns_rejects_non_numbers_and_overflow_by_name(t):
    with pytest.raises(ValueError, match=r"^stamp"):
        convert.seconds_to_ns(t)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: convert.labelled_vector_to_msg(0, [1, 2], [0.0, 1.0]), "labels"),
        (lambda: convert.labelled_vector_to_msg(0, ["a", None], [0.0, 1.0]), "labels"),
        (lambda: convert.labelled_vector_to_msg(0, "ab", [0.0, 1.0]), "labels"),
        (lambda: convert.labelled_vector_to_msg(0, 3, [0.0, 1.0]), "labels"),
        (
            lambda: convert.odometry_to_msg(0, 5, [0] * 3, [0, 0, 0, 1], [0] * 3, [0] * 3),
            "frame_id",
        ),
        (
            lambda: convert.odometry_to_msg(
                0, "odom", [0] * 3, [0, 0, 0, 1], [0] * 3, [0] * 3, child_frame_id=b"base"
            ),
            "child_frame_id",
        ),
        (
            lambda: convert.imu_to_msg(0, [0, 0, 0, 1], [0] * 3, [0] * 3, frame_id=None),
            "frame_id",
        ),
    ],
)
def test_non_string_labels_and_frame_ids_are_named_value_errors(build, field):
    with pytest.raises(ValueError, match=rf"^{field}:"):
        _serialises(build())


def test_numpy_string_labels_serialise():
    msg = convert.labelled_vector_to_msg(np.int64(5), np.array(["a", "b"]), [0.0, 1.0])
    _serialises(msg)
    assert convert.labelled_vector_from_msg(msg, ("b", "a"), "v")[1].tolist() == [1.0, 0.0]


def _stance(**changes: Any) -> StanceForcesData:
    return StanceForcesData(
        **{"stamp_ns": 0, "forces": np.zeros((4, 3)), "status": 0.0, "solve_time_ms": 1.0,
           "used_fallback": False, **changes}
    )  # fmt: skip


@pytest.mark.parametrize(
    ("field", "value"),
    [("status", math.nan), ("status", None), ("solve_time_ms", "x"), ("solve_time_ms", math.inf)],
)
def test_stance_forces_scalars_are_checked_by_name(field, value):
    with pytest.raises(ValueError, match=rf"^{field}:"):
        stance_forces_to_msg(_stance(**{field: value}))


@pytest.mark.parametrize("value", [None, "x", [0.1, 0.2]])
def test_gait_plan_scalars_are_checked_by_name(value):
    plan = {
        "stamp_ns": 0, "phase": np.zeros(4), "in_stance": np.ones(4, bool),
        "stance_progress": np.zeros(4), "swing_progress": np.zeros(4),
        "time_to_switch": np.zeros(4), "contact_schedule": np.ones((2, 4), bool),
        "horizon_dt": value, "foot_position_ref": np.zeros((4, 3)),
        "foot_velocity_ref": np.zeros((4, 3)), "foot_acceleration_ref": np.zeros((4, 3)),
        "foothold": np.zeros((4, 3)), "command": np.zeros(3), "body_height": 0.24,
        "step_period": 0.3, "duty_factor": 0.5, "swing_height": 0.05,
    }  # fmt: skip
    with pytest.raises(ValueError, match=r"^horizon_dt:"):
        gait_plan_to_msg(GaitPlanData(**plan))


@pytest.mark.parametrize("field", ["in_stance", "contact_schedule"])
def test_gait_plan_flag_arrays_are_checked_by_name(field):
    plan = {
        "stamp_ns": 0, "phase": np.zeros(4), "in_stance": np.ones(4, bool),
        "stance_progress": np.zeros(4), "swing_progress": np.zeros(4),
        "time_to_switch": np.zeros(4), "contact_schedule": np.ones((2, 4), bool),
        "horizon_dt": 0.02, "foot_position_ref": np.zeros((4, 3)),
        "foot_velocity_ref": np.zeros((4, 3)), "foot_acceleration_ref": np.zeros((4, 3)),
        "foothold": np.zeros((4, 3)), "command": np.zeros(3), "body_height": 0.24,
        "step_period": 0.3, "duty_factor": 0.5, "swing_height": 0.05,
        field: [True, [True, False], True, True],
    }  # fmt: skip
    with pytest.raises(ValueError, match=rf"^{field}:"):
        gait_plan_to_msg(GaitPlanData(**plan))
