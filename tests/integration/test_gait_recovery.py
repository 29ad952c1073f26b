"""The gait node stands the robot up when its base stays low for ``recovery_low_time``, not
when it dips for a moment: a hopping gait's landings went below the low mark for 12-42 ms
(realtime pronk) and each was taken for a collapse."""

from __future__ import annotations

import pytest
from rclpy.parameter import Parameter

from solo_gait.node import (
    BODY_HEIGHT,
    PLAN_DUE_TOLERANCE_NS,
    RECOVERY_LOW_FRACTION,
    RECOVERY_LOW_TIME,
    GaitNode,
)

TICK_S = 0.002
LOW = 0.9 * RECOVERY_LOW_FRACTION * BODY_HEIGHT  # m, below the low mark
HIGH = BODY_HEIGHT


def _trotting(ros_context, **parameters) -> GaitNode:
    """A trotting gait node with ``parameters`` overridden."""
    overrides = {"gait": "trot", **parameters}
    return GaitNode(
        context=ros_context,
        parameter_overrides=[Parameter(name, value=value) for name, value in overrides.items()],
    )


@pytest.fixture
def gait_node(ros_context):
    node = _trotting(ros_context)
    yield node
    node.destroy_node()


def _feed(node: GaitNode, t0: float, seconds: float, height: float) -> list[bool]:
    """``_recover`` for every tick of ``seconds`` from ``t0`` at ``height``."""
    ticks = round(seconds / TICK_S)
    return [node._recover(t0 + k * TICK_S, height, TICK_S) for k in range(ticks)]


def test_a_short_dip_below_the_low_mark_is_not_a_collapse(gait_node):
    assert not any(_feed(gait_node, 1.0, 0.8 * RECOVERY_LOW_TIME, LOW))
    assert not any(_feed(gait_node, 1.1, 0.2, HIGH))  # back up: the dip is forgotten
    assert not any(_feed(gait_node, 1.3, 0.8 * RECOVERY_LOW_TIME, LOW))
    assert gait_node.planner.config.gait == "trot"


def test_a_base_that_stays_low_stands_the_robot_up(gait_node):
    recovering = _feed(gait_node, 1.0, 2 * RECOVERY_LOW_TIME, LOW)
    first = recovering.index(True)
    assert first * TICK_S == pytest.approx(RECOVERY_LOW_TIME, abs=TICK_S)
    assert all(recovering[first:])
    assert gait_node.planner.config.gait == "stand"


def test_zero_low_time_acts_on_the_first_low_tick(ros_context):
    node = _trotting(ros_context, recovery_low_time=0.0)
    try:
        assert _feed(node, 1.0, TICK_S, LOW) == [True]
    finally:
        node.destroy_node()


@pytest.mark.parametrize("bad", [-0.01, 1.5])
def test_recovery_low_time_out_of_range_is_refused_naming_it(ros_context, bad):
    with pytest.raises(ValueError, match="recovery_low_time"):
        _trotting(ros_context, recovery_low_time=bad)


@pytest.mark.parametrize("bad", [-0.002, 0.06])
def test_plan_period_out_of_range_is_refused_naming_it(ros_context, bad):
    with pytest.raises(ValueError, match="plan_period"):
        _trotting(ros_context, plan_period=bad)


def test_plan_period_picks_the_ticks_the_plan_announces(ros_context):
    """Planned: the first tick, then the first tick at or after the announced one (10 ms on,
    less a tolerance for a clock 1 ns early); a tick whose clock went back is planned again."""
    node = _trotting(ros_context, plan_period=0.01)
    try:
        planned = []
        for tick in [*range(0, 12), 11, 3]:  # 2 ms ticks; then a repeat and a clock gone back
            stamp = tick * 2_000_000 - (1 if tick == 10 else 0)  # tick 10 comes 1 ns early
            if node._plan_due(stamp):
                planned.append(tick)
                node._next_plan_ns = stamp + 10_000_000 - PLAN_DUE_TOLERANCE_NS  # as _plan
        assert planned == [0, 5, 10, 3]
    finally:
        node.destroy_node()
