"""Codecs of the internal labelled-vector topics gait/plan and stance/forces."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from solo_msgs_py.gait_plan import (
    MPC_STATUS_CODES,
    NEXT_PLAN_LABEL,
    STANCE_FORCE_LABELS,
    GaitPlanData,
    StanceForcesData,
    gait_plan_from_cdr,
    gait_plan_from_msg,
    gait_plan_labels,
    gait_plan_to_cdr,
    gait_plan_to_msg,
    plan_serves_until,
    stance_forces_from_msg,
    stance_forces_to_cdr,
    stance_forces_to_msg,
)

STAMP_NS = 4_002_000_000  # ns


def _plan(horizon: int = 8, seed: int = 0) -> GaitPlanData:
    rng = np.random.default_rng(seed)
    return GaitPlanData(
        stamp_ns=STAMP_NS,
        phase=rng.uniform(0, 1, 4),
        in_stance=np.array([True, False, False, True]),
        stance_progress=rng.uniform(0, 1, 4),
        swing_progress=rng.uniform(0, 1, 4),
        time_to_switch=rng.uniform(0, 0.3, 4),
        contact_schedule=rng.uniform(0, 1, (horizon, 4)) > 0.5,
        horizon_dt=0.02,
        foot_position_ref=rng.normal(size=(4, 3)),
        foot_velocity_ref=rng.normal(size=(4, 3)),
        foot_acceleration_ref=rng.normal(size=(4, 3)),
        foothold=rng.normal(size=(4, 3)),
        command=np.array([0.5, -0.1, 0.3]),
        body_height=0.24,
        step_period=0.3,
        duty_factor=0.5,
        swing_height=0.06,
        swing_curve=rng.uniform(0, 0.3, (4, 5)),
        touchdown_velocity=-0.05,
    )


def _assert_plans_equal(a: GaitPlanData, b: GaitPlanData) -> None:
    for f in dataclasses.fields(GaitPlanData):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb, err_msg=f.name)
            assert np.asarray(va).dtype.kind == np.asarray(vb).dtype.kind, f.name
        elif isinstance(vb, np.ndarray):
            raise AssertionError(f"{f.name}: {va!r}, expected an array")
        else:
            assert va == vb, f.name


@pytest.mark.parametrize("horizon", [1, 8, 25])
def test_gait_plan_round_trip(horizon: int) -> None:
    plan = _plan(horizon, seed=horizon)
    msg = gait_plan_to_msg(plan)
    assert list(msg.name) == gait_plan_labels(horizon)
    assert len(msg.position) == len(msg.name)
    out = gait_plan_from_msg(msg)
    assert out.horizon_steps == horizon
    _assert_plans_equal(out, plan)


@pytest.mark.parametrize("horizon", [1, 8, 16])
def test_gait_plan_from_cdr_equals_the_typed_decode(horizon: int) -> None:
    msg = gait_plan_to_msg(_plan(horizon))
    _assert_plans_equal(gait_plan_from_cdr(serialize_message(msg)), gait_plan_from_msg(msg))


@pytest.mark.parametrize("horizon", [1, 16])
def test_gait_plan_to_cdr_serializes_the_typed_message(horizon: int) -> None:
    plan = _plan(horizon)
    assert deserialize_message(gait_plan_to_cdr(plan), JointState) == gait_plan_to_msg(plan)


def test_stance_forces_to_cdr_serializes_the_typed_message() -> None:
    data = StanceForcesData(STAMP_NS, np.arange(12.0).reshape(4, 3), 1.0, 0.5, True)
    assert deserialize_message(stance_forces_to_cdr(data), JointState) == stance_forces_to_msg(data)


def test_gait_plan_labels_are_unique() -> None:
    labels = gait_plan_labels(10)
    assert len(labels) == len(set(labels))
    assert "FL/foot_position_ref/x" in labels and "schedule/k09/HR" in labels


def test_gait_plan_from_msg_reorders_by_label() -> None:
    plan = _plan()
    msg = gait_plan_to_msg(plan)
    perm = np.random.default_rng(3).permutation(len(msg.name))
    msg.name = [msg.name[i] for i in perm]
    msg.position = [msg.position[i] for i in perm]
    _assert_plans_equal(gait_plan_from_msg(msg), plan)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("phase", np.array([0.0, np.nan, 0.0, 0.0])),
        ("phase", np.zeros(3)),
        ("stance_progress", np.full(4, np.inf)),
        ("swing_progress", np.zeros(5)),
        ("time_to_switch", np.array([0.0, 0.0, 0.0, -np.inf])),
        ("command", np.zeros(2)),
        ("command", np.array([np.nan, 0.0, 0.0])),
        ("foot_position_ref", np.zeros((3, 4))),
        ("foot_velocity_ref", np.full((4, 3), np.nan)),
        ("foot_acceleration_ref", np.zeros(12)),
        ("foothold", np.full((4, 3), np.inf)),
        ("contact_schedule", np.ones((8, 3), dtype=bool)),
        ("contact_schedule", np.ones(4, dtype=bool)),
        ("contact_schedule", np.ones((0, 4), dtype=bool)),
        ("in_stance", np.ones(3, dtype=bool)),
        ("swing_curve", np.zeros((4, 4))),
        ("swing_curve", np.full((4, 5), np.nan)),
        ("touchdown_velocity", np.nan),
    ],
)
def test_gait_plan_to_msg_rejects_bad_field(field: str, value: np.ndarray) -> None:
    plan = dataclasses.replace(_plan(), **{field: value})
    with pytest.raises(ValueError, match=f"^{field}"):
        gait_plan_to_msg(plan)


def test_a_plan_without_swing_curves_sends_none_and_an_old_recording_decodes_without():
    plan = dataclasses.replace(_plan(), swing_curve=None)
    msg = gait_plan_to_msg(plan)
    decoded = gait_plan_from_msg(msg)
    np.testing.assert_array_equal(decoded.swing_curve, np.zeros((4, 5)))  # zero duration: none
    # A plan as recorded before round 14: no curve labels after the schedule.
    old = gait_plan_to_msg(plan)
    keep = [
        i for i, n in enumerate(msg.name) if "swing_curve" not in n and n != "touchdown_velocity"
    ]
    old.name = [msg.name[i] for i in keep]
    old.position = [msg.position[i] for i in keep]
    decoded = gait_plan_from_msg(old)
    assert decoded.swing_curve is None and decoded.touchdown_velocity == 0.0
    _assert_plans_equal(dataclasses.replace(decoded, touchdown_velocity=-0.05), plan)


def test_gait_plan_from_msg_rejects_malformed() -> None:
    msg = gait_plan_to_msg(_plan())
    no_schedule = [i for i, n in enumerate(msg.name) if not n.startswith("schedule/")]
    bad = gait_plan_to_msg(_plan())
    bad.name = [msg.name[i] for i in no_schedule]
    bad.position = [msg.position[i] for i in no_schedule]
    with pytest.raises(ValueError, match=r"gait/plan\.name: 0 schedule labels"):
        gait_plan_from_msg(bad)
    bad = gait_plan_to_msg(_plan())
    first_row = msg.name.index("schedule/k00/FL")
    bad.name = [n for i, n in enumerate(msg.name) if i != first_row]
    bad.position = [v for i, v in enumerate(msg.position) if i != first_row]
    with pytest.raises(ValueError, match=r"gait/plan\.name: .* not a multiple of 4"):
        gait_plan_from_msg(bad)
    bad = gait_plan_to_msg(_plan())
    bad.name = ["FL/phase" if n == "FR/phase" else n for n in msg.name]
    with pytest.raises(ValueError, match=r"gait/plan\.name"):
        gait_plan_from_msg(bad)
    bad = gait_plan_to_msg(_plan())
    values = list(msg.position)
    values[3] = float("nan")
    bad.position = values
    with pytest.raises(ValueError, match=r"gait/plan\.position: value 3 is not finite"):
        gait_plan_from_msg(bad)


@pytest.mark.parametrize("status", sorted(MPC_STATUS_CODES))
@pytest.mark.parametrize("used_fallback", [False, True])
def test_stance_forces_round_trip(status: str, used_fallback: bool) -> None:
    forces = np.random.default_rng(1).normal(size=(4, 3)) * 5.0
    data = StanceForcesData(STAMP_NS, forces, MPC_STATUS_CODES[status], 1.25, used_fallback)
    msg = stance_forces_to_msg(data)
    assert tuple(msg.name) == STANCE_FORCE_LABELS
    out = stance_forces_from_msg(msg)
    assert out.stamp_ns == STAMP_NS
    np.testing.assert_array_equal(out.forces, forces)
    assert (out.status, out.solve_time_ms, out.used_fallback) == (
        MPC_STATUS_CODES[status],
        1.25,
        used_fallback,
    )


def test_stance_forces_bad_input() -> None:
    with pytest.raises(ValueError, match=r"^forces: expected shape \(4, 3\)"):
        stance_forces_to_msg(StanceForcesData(0, np.zeros((4, 2)), 0.0, 0.0, False))
    with pytest.raises(ValueError, match="^forces: contains a non-finite"):
        stance_forces_to_msg(StanceForcesData(0, np.full((4, 3), np.nan), 0.0, 0.0, False))
    msg = stance_forces_to_msg(StanceForcesData(0, np.zeros((4, 3)), 0.0, 0.0, False))
    msg.name = list(msg.name)[:-1]
    with pytest.raises(ValueError, match=r"stance/forces\.name"):
        stance_forces_from_msg(msg)


def test_next_plan_in_round_trips_and_an_older_recording_decodes_as_every_tick() -> None:
    plan = dataclasses.replace(_plan(), next_plan_in=0.0099)
    msg = gait_plan_to_msg(plan)
    assert msg.name[-1] == NEXT_PLAN_LABEL
    _assert_plans_equal(gait_plan_from_msg(msg), plan)
    assert plan_serves_until(plan) == STAMP_NS + 9_900_000
    # As recorded in rounds 14-18: the swing curve last, no next_plan_in.
    old = gait_plan_to_msg(plan)
    old.name, old.position = list(msg.name[:-1]), list(msg.position[:-1])
    decoded = gait_plan_from_msg(old)
    assert decoded.next_plan_in == 0.0 and plan_serves_until(decoded) == STAMP_NS
    _assert_plans_equal(dataclasses.replace(decoded, next_plan_in=0.0099), plan)


def test_a_negative_next_plan_in_is_refused_both_ways() -> None:
    with pytest.raises(ValueError, match="next_plan_in"):
        gait_plan_to_msg(dataclasses.replace(_plan(), next_plan_in=-0.01))
    msg = gait_plan_to_msg(_plan())
    msg.position = [*msg.position[:-1], -0.01]
    with pytest.raises(ValueError, match="gait/plan.next_plan_in"):
        gait_plan_from_msg(msg)
