"""Tests of the GaitPlanner facade on an ideal robot whose feet follow the references."""

import math

import numpy as np
import pytest

from solo_gait.footstep import DEFAULT_HIP_OFFSETS
from solo_gait.planner import TEMPLATE_WIDTH_SCALE, GaitPlan, GaitPlanner
from solo_gait.scheduler import GaitConfig
from solo_msgs_py.robot import FOOT_RADIUS

DT = 0.002  # s
HEIGHT = 0.24  # m


def simulate(planner, duration, cmd=(0.3, 0.0, 0.0), t0=0.0, changes=None):
    """Base moves exactly at the command; swing feet follow the reference, stance feet stay."""
    feet = np.array([[x, y, FOOT_RADIUS] for x, y in DEFAULT_HIP_OFFSETS])
    p, yaw = np.array([0.0, 0.0, HEIGHT]), 0.0
    plans, feet_log = [], []
    for k in range(int(round(duration / DT))):
        t = t0 + k * DT
        if changes and k in changes:
            planner.set_params(**changes[k])
        c, s = math.cos(yaw), math.sin(yaw)
        v = np.array([c * cmd[0] - s * cmd[1], s * cmd[0] + c * cmd[1], 0.0])
        plan = planner.step(t, p, yaw, v, np.array(cmd), feet)
        feet = np.where(plan.state.in_stance[:, None], feet, plan.foot_position_ref)
        plans.append(plan)
        feet_log.append(feet.copy())
        p = p + v * DT
        yaw += cmd[2] * DT
    return plans, np.array(feet_log)


def test_plan_fields():
    plans, _ = simulate(GaitPlanner(), 0.5)
    plan = plans[-1]
    assert isinstance(plan, GaitPlan)
    assert plan.contact_schedule.shape == (16, 4)
    np.testing.assert_array_equal(plan.contact_schedule[0], plan.state.in_stance)
    for arr in (plan.foot_position_ref, plan.foot_velocity_ref, plan.foot_acceleration_ref,
                plan.footholds):  # fmt: skip
        assert arr.shape == (4, 3)
    assert plan.status == plan.state.status


def test_stance_reference_is_latched_and_still():
    plans, feet = simulate(GaitPlanner(), 1.2)
    for k, plan in enumerate(plans[1:], start=1):
        st = plan.state.in_stance
        np.testing.assert_allclose(plan.foot_velocity_ref[st], 0.0)
        np.testing.assert_allclose(plan.foot_acceleration_ref[st], 0.0)
        np.testing.assert_allclose(plan.foot_position_ref[st], feet[k - 1][st])


def test_swing_starts_at_foot_and_lands_on_foothold():
    plans, feet = simulate(GaitPlanner(), 1.5)
    landings = 0
    for k in range(1, len(plans)):
        prev, cur = plans[k - 1], plans[k]
        lift = prev.state.in_stance & ~cur.state.in_stance
        np.testing.assert_allclose(cur.foot_position_ref[lift], feet[k - 1][lift], atol=1e-12)
        touch = ~prev.state.in_stance & cur.state.in_stance
        for i in np.flatnonzero(touch):
            # the foot reaches the (locked) target the planner announced the tick before
            np.testing.assert_allclose(feet[k - 1][i], prev.footholds[i], atol=2e-3)
            assert feet[k - 1][i][2] == pytest.approx(FOOT_RADIUS, abs=1e-4)
            landings += 1
    assert landings >= 8


def test_steady_trot_footholds_follow_the_law():
    # At touchdown the foot lands at hip + (t_stance / 2) v ahead of the base (v = v_cmd).
    vx = 0.3
    planner = GaitPlanner()
    plans, feet = simulate(planner, 1.5, cmd=(vx, 0.0, 0.0))
    k = len(plans) - 1
    for j in range(len(plans) - 1, 0, -1):
        if (~plans[j - 1].state.in_stance & plans[j].state.in_stance).any():
            k = j
            break
    leg = int(np.flatnonzero(~plans[k - 1].state.in_stance & plans[k].state.in_stance)[0])
    base_x = vx * k * DT
    expected = base_x + DEFAULT_HIP_OFFSETS[leg][0] + 0.5 * 0.15 * vx
    assert feet[k][leg][0] == pytest.approx(expected, abs=2 * vx * DT)


def test_references_continuous_under_live_changes():
    changes = {
        300: {"duty_factor": 0.65},
        600: {"step_period": 0.45},
        900: {"gait": "walk"},
        1200: {"crab_angle": 0.5 * math.pi},
        1500: {"gait": "stand"},
    }
    plans, _ = simulate(GaitPlanner(), 3.6, cmd=(0.2, 0.05, 0.3), changes=changes)
    pos = np.array([p.foot_position_ref for p in plans])
    vel = np.array([p.foot_velocity_ref for p in plans])
    step = np.linalg.norm(np.diff(pos, axis=0), axis=2)
    v_max = np.max(np.linalg.norm(vel, axis=2))
    assert np.max(step) <= 1.05 * v_max * DT + 1e-9
    assert plans[-1].status == "standing"


def test_pace_puts_its_feet_under_the_body():
    planner = GaitPlanner(GaitConfig(gait="pace"))
    plans, feet = simulate(planner, 1.5, cmd=(0.3, 0.0, 0.0))
    scale = TEMPLATE_WIDTH_SCALE["pace"]
    assert scale < 1.0
    hips_y = np.array([y for _, y in DEFAULT_HIP_OFFSETS])
    # No lateral motion is commanded, so every foothold is at the narrowed shoulder y.
    np.testing.assert_allclose(plans[-1].footholds[:, 1], scale * hips_y, atol=1e-12)


def test_stance_width_blends_over_blend_time_on_a_template_change():
    blend = 0.5
    planner = GaitPlanner(GaitConfig(blend_time=blend))
    scale = TEMPLATE_WIDTH_SCALE["pace"]
    widths = []
    changes = {250: {"gait": "pace"}, 1000: {"gait": "stand"}, 1300: {"gait": "trot"}}
    original = planner._footsteps.set_width_scale

    def record(value):
        original(value)
        widths.append((len(widths), value))

    planner._footsteps.set_width_scale = record
    simulate(planner, 3.4, changes=changes)
    assert planner._footsteps.width_scale == 1.0  # back to trot's width at the end
    values = [w for _, w in widths]
    assert min(values) == scale  # reached pace's width
    # Bounded rate: from one width to the other takes blend_time, never less.
    step = np.abs(np.diff([1.0, *values]))
    assert np.max(step) <= (1.0 - scale) / blend * DT + 1e-12
    assert len(values) >= 2 * round(blend / DT) - 2  # down and up again, tick by tick


def test_command_rotated_into_world():
    planner = GaitPlanner(GaitConfig(gait="stand"))
    feet = np.array([[x, y, FOOT_RADIUS] for x, y in DEFAULT_HIP_OFFSETS])
    plan = planner.step(0.0, np.zeros(3), 0.5 * math.pi, np.zeros(3), np.array([0.3, 0, 0.2]), feet)
    np.testing.assert_allclose(plan.base_velocity_cmd_world, [0.0, 0.3, 0.0], atol=1e-12)
    assert plan.yaw_rate_cmd == 0.2
    np.testing.assert_allclose(plan.footholds, feet)


@pytest.mark.parametrize(
    ("arg", "value", "match"),
    [
        ("cmd", np.array([0.1, np.nan, 0.0]), "cmd"),
        ("foot_positions_world", np.zeros((3, 3)), "foot_positions_world"),
        ("base_yaw", np.inf, "base_yaw"),
    ],
)
def test_bad_input(arg, value, match):
    kwargs = {
        "t": 0.0,
        "base_position_world": np.array([0.0, 0.0, HEIGHT]),
        "base_yaw": 0.0,
        "base_velocity_world": np.zeros(3),
        "cmd": np.zeros(3),
        "foot_positions_world": np.zeros((4, 3)),
        arg: value,
    }
    with pytest.raises(ValueError, match=match):
        GaitPlanner().step(**kwargs)
