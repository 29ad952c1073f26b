"""Carrying the previous tick's plan and estimate forward, checked against the planner itself:
the plan of tick k-1 carried to tick k must match the plan the gait planner computes for tick k
(the ``trot`` fixture of tests/conftest.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from solo_msgs_py.convert import JointArrays, OdometryArrays
from solo_msgs_py.extrapolate import estimate_at, joints_at, plan_at
from solo_msgs_py.rotations import quat_xyzw_to_matrix

DT = 0.002  # s, one control tick
DT_NS = 2_000_000


def test_the_carried_plan_matches_the_planners_next_one(trot) -> None:
    switch_ticks, later_rows_agree = 0, []
    for before, now in zip(trot[250:-1], trot[251:], strict=True):  # past the gait's start
        carried = plan_at(before, now.stamp_ns)
        assert carried.stamp_ns == now.stamp_ns
        np.testing.assert_array_equal(carried.in_stance, now.in_stance)
        np.testing.assert_array_equal(carried.contact_schedule[0], now.contact_schedule[0])
        later_rows_agree.append((carried.contact_schedule[1:] == now.contact_schedule[1:]).mean())
        switch_ticks += bool((carried.in_stance != before.in_stance).any())
        swinging = ~now.in_stance & ~before.in_stance
        # second-order carry of a smooth curve over 2 ms: well under a millimetre
        np.testing.assert_allclose(
            carried.foot_position_ref[swinging], now.foot_position_ref[swinging], atol=2e-4
        )
        np.testing.assert_allclose(
            carried.foot_velocity_ref[swinging], now.foot_velocity_ref[swinging], atol=0.05
        )
        np.testing.assert_allclose(carried.time_to_switch, now.time_to_switch, atol=1e-6)
        np.testing.assert_allclose(carried.swing_progress, now.swing_progress, atol=1e-6)
        np.testing.assert_allclose(carried.stance_progress, now.stance_progress, atol=1e-6)
        np.testing.assert_allclose(carried.phase, now.phase, atol=1e-6)
    assert switch_ticks >= 5  # lift-offs and touchdowns inside the gap (a pair every 0.15 s)
    # the later rows are kept: off only for a row within 2 ms of a switch
    assert np.mean(later_rows_agree) > 0.9


def test_a_switching_leg_starts_its_new_phase_at_rest(trot) -> None:
    for before, now in zip(trot[250:-1], trot[251:], strict=True):
        carried = plan_at(before, now.stamp_ns)
        lifts = before.in_stance & ~carried.in_stance
        lands = ~before.in_stance & carried.in_stance
        np.testing.assert_array_equal(carried.foot_velocity_ref[lifts | lands], 0.0)
        np.testing.assert_array_equal(carried.foot_position_ref[lands], before.foothold[lands])
        np.testing.assert_array_equal(
            carried.foot_position_ref[lifts], before.foot_position_ref[lifts]
        )


def test_a_switch_due_a_rounding_error_after_the_gap_happens_in_it(trot) -> None:
    plan = trot[300]
    gap = DT_NS * 1e-9
    nearly = plan.time_to_switch.copy()
    nearly[0] = gap + 1e-9  # the float difference of two times, a few ns past the tick
    nearly[1] = gap + 1e-4  # clearly after the tick
    carried = plan_at(dataclasses.replace(plan, time_to_switch=nearly), plan.stamp_ns + DT_NS)
    assert carried.in_stance[0] != plan.in_stance[0]
    assert carried.in_stance[1] == plan.in_stance[1]
    assert carried.stance_progress[0] == 0.0 and carried.swing_progress[0] == 0.0


def test_a_plan_of_this_tick_or_later_is_returned_as_it_is(trot) -> None:
    plan = trot[300]
    assert plan_at(plan, plan.stamp_ns) is plan
    assert plan_at(plan, plan.stamp_ns - DT_NS) is plan


def test_a_held_standing_leg_stays_in_stance(make_trot) -> None:
    standing = make_trot(0.1, cmd=(0.0, 0.0, 0.0))[-1]
    held = dataclasses.replace(standing, time_to_switch=np.full(4, -1.0))
    carried = plan_at(held, held.stamp_ns + DT_NS)
    np.testing.assert_array_equal(carried.in_stance, held.in_stance)
    np.testing.assert_array_equal(carried.time_to_switch, -1.0)
    np.testing.assert_array_equal(carried.foot_position_ref, held.foot_position_ref)


def test_the_estimate_moves_with_its_velocity() -> None:
    q = np.array([0.0, 0.0, math.sin(0.4), math.cos(0.4)])  # yawed 0.8 rad
    estimate = OdometryArrays(
        stamp_ns=10 * DT_NS,
        position=np.array([1.0, 2.0, 0.24]),
        orientation_xyzw=q,
        linear_velocity_body=np.array([0.5, 0.1, 0.0]),
        angular_velocity_body=np.array([0.0, 0.0, 1.0]),
    )
    carried = estimate_at(estimate, 12 * DT_NS)
    expected = estimate.position + quat_xyzw_to_matrix(q) @ estimate.linear_velocity_body * 2 * DT
    np.testing.assert_allclose(carried.position, expected, rtol=0, atol=1e-15)
    assert carried.stamp_ns == 12 * DT_NS
    np.testing.assert_array_equal(carried.orientation_xyzw, q)
    assert estimate_at(estimate, estimate.stamp_ns) is estimate


def test_the_joints_move_with_their_velocities() -> None:
    rng = np.random.default_rng(3)
    joints = JointArrays(10 * DT_NS, rng.normal(size=12), rng.normal(size=12) * 5, np.ones(12))
    carried = joints_at(joints, 13 * DT_NS)
    np.testing.assert_allclose(
        carried.position, joints.position + joints.velocity * 3 * DT, rtol=0, atol=1e-15
    )
    assert carried.stamp_ns == 13 * DT_NS
    assert carried.velocity is joints.velocity and carried.effort is joints.effort
    assert joints_at(joints, joints.stamp_ns) is joints
    assert joints_at(joints, joints.stamp_ns - DT_NS) is joints


def _swing_plan(plan, leg: int, swing, t: float, with_curve: bool = True):
    """``plan`` with leg ``leg`` swinging along ``swing`` (a ``SwingTrajectory``) at time ``t``
    (lift-off at 0), its base vertical curve in the plan unless ``with_curve`` is False."""
    reference = swing.evaluate(t)
    arrays = {
        name: np.array(getattr(plan, name), dtype=float)
        for name in ("foot_position_ref", "foot_velocity_ref", "foot_acceleration_ref", "foothold")
    }
    arrays["foot_position_ref"][leg] = reference.position
    arrays["foot_velocity_ref"][leg] = reference.velocity
    arrays["foot_acceleration_ref"][leg] = reference.acceleration
    arrays["foothold"][leg] = swing.target
    in_stance = np.array(plan.in_stance, dtype=bool)
    in_stance[leg] = False
    switch = np.array(plan.time_to_switch, dtype=float)
    switch[leg] = swing.touchdown_time - t
    curve = np.array(plan.swing_curve, dtype=float)
    start, duration, z0, z1, bump = swing.vertical_curve
    curve[leg] = (t - start, duration, z0, z1, bump)
    return dataclasses.replace(
        plan,
        in_stance=in_stance,
        time_to_switch=switch,
        swing_curve=curve if with_curve else None,
        **arrays,
    )


def test_a_swing_foot_moves_along_the_gait_nodes_own_curve(trot) -> None:
    """Over a long gap (12 ms, realtime's) a fast swing foot's reference is the gait's own
    trajectory evaluated there, in all three axes, where second order is far off."""
    from solo_gait.swing_trajectory import SwingTrajectory

    swing = SwingTrajectory()
    target = np.array([0.45, 0.1, 0.035])  # a 1.5 m/s stride onto a 1.5 cm step
    swing.start(np.array([0.0, 0.1, 0.02]), 0.0, 0.15, target)
    plan = trot[300]
    gap = 0.012
    for t in (0.0, 0.02, 0.05, 0.08, 0.12):
        carried = plan_at(_swing_plan(plan, 1, swing, t), plan.stamp_ns + int(round(gap * 1e9)))
        truth = swing.evaluate(t + gap)
        np.testing.assert_allclose(carried.foot_position_ref[1], truth.position, atol=1e-9)
        np.testing.assert_allclose(carried.foot_velocity_ref[1], truth.velocity, atol=1e-8)
        np.testing.assert_allclose(carried.foot_acceleration_ref[1], truth.acceleration, atol=1e-6)
        # what second order would have given: centimetres per second off at mid-swing
        now = swing.evaluate(t)
        second_order = now.velocity + now.acceleration * gap
        if 0.04 < t < 0.11:
            assert np.linalg.norm(second_order[:2] - truth.velocity[:2]) > 0.1
            assert abs(second_order[2] - truth.velocity[2]) > 0.01


def test_the_vertical_carry_follows_a_re_targeted_swing_too(trot) -> None:
    """After the gait node re-targets a swing (new foothold, new touchdown time), the vertical
    curve is the base curve plus a correction fitted then: carried exactly as well."""
    from solo_gait.swing_trajectory import SwingTrajectory

    swing = SwingTrajectory()
    swing.start(np.array([0.0, 0.1, 0.02]), 0.0, 0.15, np.array([0.3, 0.1, 0.02]))
    swing.evaluate(0.04)
    assert swing.update_target(np.array([0.33, 0.12, 0.05]), 0.04, 0.16)
    plan = trot[300]
    gap = 0.016  # 8 ms realtime ticks, the plan one tick old
    # the last ends past the base curve's own end (0.15 s), before the new touchdown (0.16 s)
    for t in (0.05, 0.09, 0.13, 0.14):
        carried = plan_at(_swing_plan(plan, 3, swing, t), plan.stamp_ns + int(round(gap * 1e9)))
        truth = swing.evaluate(t + gap)
        np.testing.assert_allclose(carried.foot_position_ref[3], truth.position, atol=1e-9)
        np.testing.assert_allclose(carried.foot_velocity_ref[3], truth.velocity, atol=1e-8)
        np.testing.assert_allclose(carried.foot_acceleration_ref[3], truth.acceleration, atol=1e-6)


def test_near_touchdown_and_vertically_without_the_curve_a_foot_moves_to_second_order(
    trot,
) -> None:
    from solo_gait.swing_trajectory import SwingTrajectory

    swing = SwingTrajectory()
    target = np.array([0.3, 0.1, 0.02])
    swing.start(np.array([0.0, 0.1, 0.02]), 0.0, 0.15, target)
    plan = trot[300]
    gap = 0.004
    # mid-swing in a plan without the curve (recorded before round 14), and 5 ms before
    # touchdown (the gait node's target lock) in one with it
    for t, with_curve, axes in ((0.06, False, [2]), (0.145, True, [0, 1, 2])):
        now = swing.evaluate(t)
        carried = plan_at(
            _swing_plan(plan, 2, swing, t, with_curve), plan.stamp_ns + int(round(gap * 1e9))
        )
        expected = now.position + now.velocity * gap + 0.5 * now.acceleration * gap**2
        np.testing.assert_allclose(carried.foot_position_ref[2, axes], expected[axes], atol=1e-12)
        np.testing.assert_allclose(
            carried.foot_velocity_ref[2, axes],
            (now.velocity + now.acceleration * gap)[axes],
            atol=1e-12,
        )
        np.testing.assert_array_equal(
            carried.foot_acceleration_ref[2, axes], now.acceleration[axes]
        )


def _shared(value):
    """A copy of ``value`` as a decoded message reaches the nodes of one process: read-only
    (copied first: the ``trot`` fixture's plans are shared by the whole session)."""

    def frozen(item):
        if not isinstance(item, np.ndarray):
            return item
        item = item.copy()
        item.flags.writeable = False
        return item

    if dataclasses.is_dataclass(value):
        return dataclasses.replace(value, **{k: frozen(v) for k, v in vars(value).items()})
    return type(value)(*(frozen(v) for v in value))


def _estimate(stamp_ns: int) -> OdometryArrays:
    return OdometryArrays(
        stamp_ns, np.array([0.0, 0.0, 0.24]), np.array([0.0, 0.0, 0.0, 1.0]),
        np.array([0.3, 0.1, 0.0]), np.array([0.0, 0.0, 0.2]),
    )  # fmt: skip


def test_a_shared_input_is_carried_once_per_stamp(trot) -> None:
    plan = _shared(trot[300])
    estimate = _shared(_estimate(plan.stamp_ns))
    for carry, value in ((plan_at, plan), (estimate_at, estimate)):
        first = carry(value, value.stamp_ns + DT_NS)  # the swing node's call
        second = carry(value, value.stamp_ns + DT_NS)  # the stance node's, same tick
        assert second is first
        fresh = carry.__wrapped__(value, value.stamp_ns + DT_NS)
        assert fresh is not first
        for name in ("position",) if carry is estimate_at else ("foot_position_ref", "phase"):
            np.testing.assert_array_equal(getattr(first, name), getattr(fresh, name))
            assert not getattr(first, name).flags.writeable  # shared: nobody may write it
        ahead = carry(value, value.stamp_ns + 2 * DT_NS)  # another stamp: its own carry
        assert ahead is not first and ahead.stamp_ns == value.stamp_ns + 2 * DT_NS
        assert carry(value, value.stamp_ns + DT_NS) is first


def test_an_input_the_caller_can_write_is_carried_every_time(trot) -> None:
    plan, estimate = trot[300], _estimate(trot[300].stamp_ns)
    for carry, value in ((plan_at, plan), (estimate_at, estimate)):
        first = carry(value, value.stamp_ns + DT_NS)
        second = carry(value, value.stamp_ns + DT_NS)
        assert second is not first  # it could have changed in between
        assert second.stamp_ns == first.stamp_ns


def test_the_carry_memory_is_bounded(trot) -> None:
    plans = [_shared(trot[300 + k]) for k in range(12)]
    for plan in plans:
        plan_at(plan, plan.stamp_ns + DT_NS)
    assert len(plan_at.memory) <= 4
    assert plan_at.memory[0][0] is plans[-1]


def test_a_plan_carried_over_a_plan_period_matches_the_planners_plan_then(trot) -> None:
    """The gait node with a 10 ms plan_period: its plan carried over up to 5 ticks (+ the tick
    the swing and stance nodes are behind) against the plan the planner makes for that tick."""
    worst_position, worst_velocity, switches = 0.0, 0.0, 0
    for k in range(250, len(trot) - 6, 5):
        for ahead in range(1, 6):
            before, now = trot[k], trot[k + ahead]
            carried = plan_at(before, now.stamp_ns)
            np.testing.assert_array_equal(carried.in_stance, now.in_stance)
            np.testing.assert_allclose(carried.time_to_switch, now.time_to_switch, atol=1e-6)
            np.testing.assert_allclose(carried.phase, now.phase, atol=1e-6)
            swinging = ~now.in_stance & ~before.in_stance
            worst_position = max(
                worst_position,
                float(
                    np.abs(carried.foot_position_ref - now.foot_position_ref)[swinging].max(
                        initial=0.0
                    )
                ),
            )
            worst_velocity = max(
                worst_velocity,
                float(
                    np.abs(carried.foot_velocity_ref - now.foot_velocity_ref)[swinging].max(
                        initial=0.0
                    )
                ),
            )
            switches += bool((carried.in_stance != before.in_stance).any())
    assert switches >= 5  # lift-offs and touchdowns inside the carry
    # The quintic carry is exact for the planner's own curve; what is left is the planner's
    # re-targeting over those ticks and the second-order carry near touchdown (measured:
    # 0.22 mm and 0.089 m/s at worst).
    assert worst_position < 5e-4 and worst_velocity < 0.15


def test_the_carried_plan_counts_its_next_plan_and_swing_curves_from_the_new_stamp(trot) -> None:
    plan = dataclasses.replace(trot[300], next_plan_in=0.0099)
    gap_ns = 3 * DT_NS
    carried = plan_at(plan, plan.stamp_ns + gap_ns)
    assert math.isclose(carried.next_plan_in, 0.0099 - gap_ns * 1e-9)
    assert plan_at(plan, plan.stamp_ns + 6 * DT_NS).next_plan_in == 0.0  # overdue: never < 0
    swinging = plan.swing_curve[:, 1] > 0.0
    still = swinging & ~carried.in_stance
    assert still.any()
    np.testing.assert_allclose(
        carried.swing_curve[still, 0], plan.swing_curve[still, 0] + gap_ns * 1e-9
    )
    np.testing.assert_array_equal(carried.swing_curve[still, 1:], plan.swing_curve[still, 1:])
