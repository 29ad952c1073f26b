"""Tests of the footstep planner (eq. 24-27) against hand-computed footholds."""

import math

import numpy as np
import pinocchio as pin
import pytest

from solo_gait.footstep import (
    DEFAULT_HIP_OFFSETS,
    FootstepConfig,
    FootstepPlanner,
    predict_base_xy,
)
from solo_msgs_py import robot

Z_FOOT = robot.FOOT_RADIUS  # m, ball centre on a floor at z = 0


def plan(planner, leg=0, p=(0.0, 0.0, 0.24), yaw=0.0, v=(0, 0, 0), v_cmd=(0, 0, 0), wz=0.0,
         t_stance=0.15, ttd=0.1, h=0.24):  # fmt: skip
    return planner.plan(leg, np.array(p, float), yaw, np.array(v, float),
                        np.array(v_cmd, float), wz, t_stance, ttd, h)  # fmt: skip


def test_hip_offsets_match_pinocchio_standing_feet():
    model = robot.load_pinocchio_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.standing_configuration())
    for i, name in enumerate(robot.FOOT_NAMES):
        foot = data.oMf[model.getFrameId(name)].translation
        np.testing.assert_allclose(foot[:2], DEFAULT_HIP_OFFSETS[i], atol=1e-9)
        assert foot[2] == pytest.approx(robot.FOOT_RADIUS, abs=1e-3)


@pytest.mark.parametrize("leg", range(4))
def test_standing_still_foot_under_hip(leg):
    result = plan(FootstepPlanner(), leg=leg, p=(1.0, -2.0, 0.24))
    expected = [1.0 + DEFAULT_HIP_OFFSETS[leg][0], -2.0 + DEFAULT_HIP_OFFSETS[leg][1], Z_FOOT]
    np.testing.assert_allclose(result.position, expected, atol=1e-12)
    assert result.status == "planned"


@pytest.mark.parametrize("leg", range(4))
def test_width_scale_moves_footholds_toward_the_midline(leg):
    planner = FootstepPlanner()
    planner.set_width_scale(0.5)
    assert planner.width_scale == 0.5
    x, y = DEFAULT_HIP_OFFSETS[leg]
    np.testing.assert_allclose(plan(planner, leg=leg).position, [x, 0.5 * y, Z_FOOT], atol=1e-12)
    np.testing.assert_allclose(planner.shoulder_point(leg, np.zeros(3), 0.0), [x, 0.5 * y])
    planner.set_width_scale(1.0)
    np.testing.assert_allclose(plan(planner, leg=leg).position, [x, y, Z_FOOT], atol=1e-12)


@pytest.mark.parametrize("scale", [0.0, -0.5, 1.5, float("nan"), float("inf"), "wide"])
def test_width_scale_validation(scale):
    planner = FootstepPlanner()
    with pytest.raises(ValueError, match="width_scale"):
        planner.set_width_scale(scale)
    assert planner.width_scale == 1.0


def test_straight_walking_hand_computed():
    # v = v_cmd = 0.3 m/s, stance 0.15 s, touchdown in 0.1 s:
    # x = 0.1946 (hip) + 0.3 * 0.1 (base until touchdown) + 0.15 / 2 * 0.3 (symmetry)
    result = plan(FootstepPlanner(), v=(0.3, 0, 0), v_cmd=(0.3, 0, 0))
    np.testing.assert_allclose(result.position, [0.1946 + 0.03 + 0.0225, 0.14695, Z_FOOT])


def test_feedback_term():
    # running 0.1 m/s too fast: k (v - v_cmd) = 0.03 * 0.1 further ahead
    cfg = FootstepConfig(feedback_gain=0.03)
    result = plan(FootstepPlanner(cfg), leg=3, v=(0.4, 0, 0), v_cmd=(0.3, 0, 0), ttd=0.0)
    x = -0.1946 + 0.075 * 0.4 + 0.03 * 0.1
    np.testing.assert_allclose(result.position, [x, -0.14695, Z_FOOT], atol=1e-12)


def test_centrifugal_term_points_out_of_the_turn():
    # forward 0.4 m/s, turning left 1 rad/s, touchdown now: y shifts by -1/2 sqrt(h/g) vx wz
    v = (0.4, 0.0, 0.0)
    result = plan(FootstepPlanner(), v=v, v_cmd=v, wz=1.0, ttd=0.0, h=0.24)
    dy = -0.5 * math.sqrt(0.24 / robot.GRAVITY) * 0.4 * 1.0
    expected = [0.1946 + 0.075 * 0.4, 0.14695 + dy, Z_FOOT]
    np.testing.assert_allclose(result.position, expected, atol=1e-12)


def test_touchdown_prediction_follows_the_arc():
    # Independent reference: integrate the commanded twist with small Euler steps.
    p, yaw, v, wz, dt = np.array([0.5, 0.2]), 0.4, np.array([0.3, 0.1]), 1.5, 0.2
    pos, ang, v_world = p.copy(), yaw, v.copy()
    n = 20000
    for _ in range(n):
        c, s = math.cos(wz * dt / n), math.sin(wz * dt / n)
        pos = pos + v_world * dt / n
        v_world = np.array([[c, -s], [s, c]]) @ v_world
        ang += wz * dt / n
    xy, yaw_td = predict_base_xy(p, yaw, v, wz, dt)
    np.testing.assert_allclose(xy, pos, atol=1e-5)
    assert yaw_td == pytest.approx(ang)
    # full law with yaw: hip rotated by the predicted yaw
    planner = FootstepPlanner(FootstepConfig(feedback_gain=0.0))
    result = plan(planner, leg=1, p=(0.5, 0.2, 0.24), yaw=yaw, v=(0, 0, 0), v_cmd=(*v, 0),
                  wz=wz, ttd=dt)  # fmt: skip
    c, s = math.cos(yaw_td), math.sin(yaw_td)
    hip = np.array([[c, -s], [s, c]]) @ np.array(DEFAULT_HIP_OFFSETS[1])
    np.testing.assert_allclose(result.position[:2], xy + hip, atol=1e-12)


def test_clipped_to_workspace():
    cfg = FootstepConfig(max_step_radius=0.1)
    result = plan(FootstepPlanner(cfg), v=(3.0, 1.0, 0), v_cmd=(3.0, 1.0, 0), ttd=0.0)
    step = result.position[:2] - np.array(DEFAULT_HIP_OFFSETS[0])
    assert np.linalg.norm(step) == pytest.approx(0.1)
    np.testing.assert_allclose(step / np.linalg.norm(step), np.array([3.0, 1.0]) / math.sqrt(10))
    assert result.status == "clipped"


def test_lock_freezes_target_near_touchdown():
    planner = FootstepPlanner(FootstepConfig(lock_time=0.03))
    first = plan(planner, v=(0.3, 0, 0), v_cmd=(0.3, 0, 0), ttd=0.05)
    locked = plan(planner, p=(0.2, 0.1, 0.24), v=(0.5, 0, 0), v_cmd=(0.5, 0, 0), ttd=0.02)
    assert locked.status == "locked"
    np.testing.assert_allclose(locked.position, first.position)
    free = plan(planner, p=(0.2, 0.1, 0.24), ttd=0.2)
    assert free.status == "planned"
    assert not np.allclose(free.position, first.position)
    # the lock is per leg
    other = plan(planner, leg=2, ttd=0.01)
    assert other.status == "planned"


def test_ground_height_sets_z():
    cfg = FootstepConfig(ground_height=0.05)
    np.testing.assert_allclose(plan(FootstepPlanner(cfg)).position[2], 0.05 + Z_FOOT)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"leg": 4}, "leg_index"),
        ({"p": (0.0, 0.0)}, "base_position_world"),
        ({"v": (np.nan, 0, 0)}, "base_velocity_world"),
        ({"wz": np.inf}, "cmd_yaw_rate"),
        ({"ttd": -0.1}, "time_to_touchdown"),
        ({"t_stance": -1.0}, "stance_duration"),
        ({"h": -0.1}, "base_height"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        plan(FootstepPlanner(), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"feedback_gain": -1.0}, "feedback_gain"),
        ({"max_step_radius": 0.0}, "max_step_radius"),
        ({"lock_time": -0.1}, "lock_time"),
        ({"hip_offsets": ((0.0, 0.0),)}, "hip_offsets"),
        ({"gravity": 0.0}, "gravity"),
    ],
)
def test_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FootstepConfig(**kwargs)
