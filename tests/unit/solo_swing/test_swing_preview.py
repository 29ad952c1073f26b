"""Dead-time compensation of the swing node: the inputs of the moment the torque acts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solo_msgs_py.convert import JointArrays, OdometryArrays
from solo_msgs_py.extrapolate import estimate_at, plan_at
from solo_swing.preview import MAX_LATENCY_S, check_latency, swing_inputs

TICK_NS = 2_000_000  # the trot fixture's plans are 2 ms apart


def _inputs(plan, stamp_ns: int):
    rng = np.random.default_rng(stamp_ns % 1000)
    joints = JointArrays(stamp_ns, rng.normal(size=12) * 0.3, rng.normal(size=12) * 8.0,
                         np.zeros(12))  # fmt: skip
    estimate = OdometryArrays(
        stamp_ns=plan.stamp_ns,
        position=np.array([0.1, 0.0, 0.24]),
        orientation_xyzw=np.array([0.0, 0.0, math.sin(0.2), math.cos(0.2)]),
        linear_velocity_body=np.array([0.3, 0.05, 0.0]),
        angular_velocity_body=np.zeros(3),
    )
    return joints, estimate


def test_without_latency_the_inputs_are_the_ticks_own(trot) -> None:
    plan = trot[300]
    stamp = plan.stamp_ns + TICK_NS  # the plan is the tick before's, as in the node
    joints, estimate = _inputs(plan, stamp)
    out = swing_inputs(joints, estimate, plan, stamp)
    now = plan_at(plan, stamp)
    assert out.joints is joints
    np.testing.assert_array_equal(out.estimate.position, estimate_at(estimate, stamp).position)
    np.testing.assert_array_equal(out.in_swing, ~now.in_stance)
    for field in ("swing_progress", "foot_position_ref", "foot_velocity_ref",
                  "foot_acceleration_ref", "foothold"):  # fmt: skip
        np.testing.assert_array_equal(getattr(out, field), getattr(now, field))


@pytest.mark.parametrize(
    ("latency_s", "atol"),
    [(0.004, 5e-4), (0.006, 1e-3), (0.012, 2.5e-3)],  # carried 6, 8 and 14 ms
)
def test_with_latency_the_references_are_those_of_the_moment_the_torque_acts(
    trot, latency_s, atol
) -> None:
    """Checked against the planner's own plan of that moment, over a second of trotting."""
    ahead_ticks = round(latency_s * 1e9 / TICK_NS)
    compared = landed = 0
    for k in range(250, len(trot) - ahead_ticks - 1):
        plan, stamp = trot[k], trot[k + 1].stamp_ns
        joints, estimate = _inputs(plan, stamp)
        out = swing_inputs(joints, estimate, plan, stamp, latency_s)
        then = trot[k + 1 + ahead_ticks]  # the planner at the moment the torque acts
        np.testing.assert_array_equal(out.in_swing, ~plan_at(plan, stamp).in_stance)
        np.testing.assert_allclose(
            out.joints.position, joints.position + joints.velocity * latency_s, atol=1e-12
        )
        assert out.joints.stamp_ns == out.estimate.stamp_ns == stamp + round(latency_s * 1e9)
        still = out.in_swing & ~then.in_stance
        # second-order carry of the swing curve: its error grows with the cube of the gap
        np.testing.assert_allclose(
            out.foot_position_ref[still], then.foot_position_ref[still], atol=atol
        )
        lands = out.in_swing & then.in_stance  # touchdown inside the latency
        np.testing.assert_array_equal(out.foot_position_ref[lands], plan.foothold[lands])
        np.testing.assert_array_equal(out.foot_velocity_ref[lands], 0.0)
        np.testing.assert_array_equal(out.swing_progress[lands], 1.0)
        compared += int(still.sum())
        landed += int(lands.sum())
    assert compared > 500 and landed > 10


@pytest.mark.parametrize(
    "bad", [-0.001, MAX_LATENCY_S + 1e-6, math.nan, math.inf, True, "0.006", None]
)
def test_a_bad_latency_is_refused_by_name(bad) -> None:
    with pytest.raises(ValueError, match="latency_s"):
        check_latency(bad)


def test_an_integer_latency_is_accepted() -> None:
    assert check_latency(0) == 0.0 and isinstance(check_latency(0), float)
