"""Tests of the reference trajectory and the foot prediction (solo_mpc.reference)."""

import numpy as np
import pytest

from solo_mpc.reference import (
    add_flight_arcs,
    clamp_reference_start,
    predict_foot_positions,
    reference_trajectory,
)

K = 16
DT = 0.02
HEIGHT = 0.24  # m


def state(x=0.0, y=0.0, z=HEIGHT, yaw=0.0) -> np.ndarray:
    s = np.zeros(12)
    s[2] = yaw
    s[3:6] = [x, y, z]
    return s


def test_straight_line_forward():
    ref = reference_trajectory(state(1.0, 2.0), (0.4, 0.0), 0.0, K, DT, HEIGHT)
    t = DT * np.arange(1, K + 1)
    assert ref.shape == (K, 12)
    np.testing.assert_allclose(ref[:, 3], 1.0 + 0.4 * t)
    np.testing.assert_allclose(ref[:, 4], 2.0)
    np.testing.assert_allclose(ref[:, 5], HEIGHT)
    np.testing.assert_allclose(ref[:, 9:12], np.tile([0.4, 0.0, 0.0], (K, 1)))
    np.testing.assert_allclose(ref[:, 0:3], 0.0)
    np.testing.assert_allclose(ref[:, 6:9], 0.0)


@pytest.mark.parametrize("yaw", [np.pi / 2, -2.5])
def test_command_is_in_the_heading_frame(yaw):
    v = np.array([0.3, -0.1])
    ref = reference_trajectory(state(yaw=yaw), v, 0.0, K, DT, HEIGHT)
    c, s = np.cos(yaw), np.sin(yaw)
    v_world = np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
    np.testing.assert_allclose(ref[:, 9:11], np.tile(v_world, (K, 1)), atol=1e-12)
    np.testing.assert_allclose(ref[-1, 3:5], K * DT * v_world, atol=1e-12)
    np.testing.assert_allclose(ref[:, 2], yaw)


def test_turning_follows_the_circle():
    v, wz, yaw0 = 0.4, 1.2, 0.3
    ref = reference_trajectory(state(yaw=yaw0), (v, 0.0), wz, K, DT, HEIGHT)
    t = DT * np.arange(1, K + 1)
    yaw = yaw0 + wz * t
    np.testing.assert_allclose(ref[:, 2], yaw)
    radius = v / wz
    x = radius * (np.sin(yaw) - np.sin(yaw0))
    y = -radius * (np.cos(yaw) - np.cos(yaw0))
    np.testing.assert_allclose(ref[:, 3], x, atol=1e-5)
    np.testing.assert_allclose(ref[:, 4], y, atol=1e-5)
    np.testing.assert_allclose(ref[:, 8], wz)
    np.testing.assert_allclose(ref[:, 9], v * np.cos(yaw))
    np.testing.assert_allclose(ref[:, 10], v * np.sin(yaw))


def test_start_pose_is_clamped_near_the_estimate():
    x0 = state(1.0, 1.0, 0.20, yaw=0.1)
    p, yaw = clamp_reference_start(
        x0, np.array([2.0, 1.0, 0.30]), 0.1 + 2 * np.pi + 0.5, HEIGHT,
        max_xy_error=0.05, max_z_error=0.02, max_yaw_error=0.2,
    )  # fmt: skip
    np.testing.assert_allclose(p, [1.05, 1.0, 0.22])
    np.testing.assert_allclose(yaw, 0.3)  # shortest way round, clamped to 0.2 rad
    ref = reference_trajectory(
        x0, (0.0, 0.0), 0.0, K, DT, HEIGHT, start_position=[2.0, 1.0, 0.30],
        max_xy_error=0.05, max_z_error=0.02,
    )  # fmt: skip
    np.testing.assert_allclose(ref[:, 3:6], np.tile([1.05, 1.0, 0.22], (K, 1)))


def test_small_errors_are_kept():
    x0 = state(1.0, 1.0, 0.23)
    p, yaw = clamp_reference_start(x0, np.array([1.01, 0.99, 0.24]), -0.05, HEIGHT)
    np.testing.assert_allclose(p, [1.01, 0.99, 0.24])
    np.testing.assert_allclose(yaw, -0.05)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x0": np.zeros(11)}, "x0"),
        ({"x0": np.full(12, np.nan)}, "x0"),
        ({"cmd_velocity_heading": (0.1, 0.2, 0.3)}, "cmd_velocity_heading"),
        ({"cmd_yaw_rate": float("inf")}, "cmd_yaw_rate"),
        ({"horizon_steps": 0}, "horizon_steps"),
        ({"dt": 0.0}, "dt"),
        ({"body_height": float("nan")}, "body_height"),
        ({"start_position": [0.0, 0.0]}, "start_position"),
        ({"max_xy_error": -1.0}, "max_xy_error"),
    ],
)
def test_reference_rejects_bad_input(kwargs, match):
    args = {
        "x0": state(),
        "cmd_velocity_heading": (0.1, 0.0),
        "cmd_yaw_rate": 0.0,
        "horizon_steps": K,
        "dt": DT,
        "body_height": HEIGHT,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        reference_trajectory(**args)


def test_foot_prediction_stance_fixed_swing_at_foothold():
    feet = np.array([[0.2, 0.15, 0.0], [0.2, -0.15, 0.0], [-0.2, 0.15, 0.0], [-0.2, -0.15, 0.0]])
    footholds = feet + np.array([0.05, 0.0, 0.0])
    contact = np.zeros((6, 4), dtype=bool)
    contact[:, 0] = True  # FL stance all along
    contact[:3, 1] = True  # FR lifts off at step 3
    contact[3:, 2] = True  # HL in swing, lands at step 3
    contact[:2, 3] = True  # HR: stance, swing, lands again at step 4
    contact[4:, 3] = True
    com = np.column_stack([0.01 * np.arange(6), np.zeros(6), np.full(6, 0.2)])
    rel = predict_foot_positions(feet, footholds, contact, com)
    world = rel + com[:, None, :]
    np.testing.assert_allclose(world[:, 0], np.tile(feet[0], (6, 1)))
    np.testing.assert_allclose(world[:3, 1], np.tile(feet[1], (3, 1)))
    np.testing.assert_allclose(world[3:, 1], np.tile(footholds[1], (3, 1)))
    np.testing.assert_allclose(world[:, 2], np.tile(footholds[2], (6, 1)))
    np.testing.assert_allclose(world[:2, 3], np.tile(feet[3], (2, 1)))
    np.testing.assert_allclose(world[4:, 3], np.tile(footholds[3], (2, 1)))


def test_foot_prediction_second_touchdown_moves_with_the_body():
    feet = np.zeros((4, 3))
    footholds = np.array([[1.0, 0.0, 0.0]] * 4)
    contact = np.ones((8, 4), dtype=bool)
    contact[0:2, 0] = False  # swing, touchdown at 2
    contact[4:6, 0] = False  # second swing, touchdown at 6
    com = np.column_stack([0.1 * np.arange(8), np.zeros(8), np.full(8, 0.2)])
    world = predict_foot_positions(feet, footholds, contact, com) + com[:, None, :]
    np.testing.assert_allclose(world[2:4, 0], [[1.0, 0.0, 0.0]] * 2)
    np.testing.assert_allclose(world[6:, 0], [[1.4, 0.0, 0.0]] * 2)  # moved by 0.1 m × 4


def test_foot_prediction_rejects_bad_shapes():
    with pytest.raises(ValueError, match="com_world"):
        predict_foot_positions(
            np.zeros((4, 3)), np.zeros((4, 3)), np.ones((3, 4), bool), np.zeros((4, 3))
        )
    with pytest.raises(ValueError, match="contact"):
        predict_foot_positions(np.zeros((4, 3)), np.zeros((4, 3)), np.ones(4, bool), np.zeros(3))


# --------------------------------------------------------------------------- flight phases
G = 9.81  # m/s^2


def _contact(flight: range, steps: int = K) -> np.ndarray:
    """(steps, 4) all feet in stance except during ``flight`` (no foot)."""
    contact = np.ones((steps, 4), dtype=bool)
    contact[list(flight)] = False
    return contact


def test_no_flight_phase_leaves_the_reference_as_it_is():
    ref = reference_trajectory(state(), (0.3, 0.0), 0.2, K, DT, HEIGHT)
    trot = np.tile([[True, False, False, True], [False, True, True, False]], (K // 2, 1))
    assert add_flight_arcs(ref, trot, DT, G) is ref


def test_a_flight_follows_the_ballistic_arc_from_take_off_to_touchdown():
    ref = reference_trajectory(state(), (0.25, 0.0), 0.0, K, DT, HEIGHT)
    arc = add_flight_arcs(ref, _contact(range(4, 12)), DT, G)  # airborne from 0.08 to 0.24 s
    flight = 8 * DT
    v0 = 0.5 * G * flight
    tau = DT * np.arange(1, 9)  # rows 4..11 are the states at 0.10 .. 0.24 s
    np.testing.assert_allclose(arc[3, [5, 11]], [HEIGHT, v0])  # take-off, at 0.08 s
    np.testing.assert_allclose(arc[4:12, 5], HEIGHT + v0 * tau - 0.5 * G * tau**2)
    np.testing.assert_allclose(arc[4:12, 11], v0 - G * tau)
    np.testing.assert_allclose(arc[11, [5, 11]], [HEIGHT, -v0], atol=1e-12)  # touchdown
    np.testing.assert_allclose(arc[:3], ref[:3])  # before and after: unchanged
    np.testing.assert_allclose(arc[12:], ref[12:])
    untouched = [i for i in range(12) if i not in (5, 11)]
    np.testing.assert_allclose(arc[:, untouched], ref[:, untouched])  # x, y, yaw, rates
    assert ref[5:12, 5].tolist() == [HEIGHT] * 7  # the input is not changed


@pytest.mark.parametrize("flight", [range(0, 5), range(10, K)], ids=["under way", "past horizon"])
def test_a_flight_under_way_or_landing_past_the_horizon_is_left_alone(flight):
    ref = reference_trajectory(state(), (0.0, 0.0), 0.0, K, DT, HEIGHT)
    np.testing.assert_array_equal(add_flight_arcs(ref, _contact(flight), DT, G), ref)


def test_two_flights_get_an_arc_each():
    ref = reference_trajectory(state(), (0.0, 0.0), 0.0, K, DT, HEIGHT)
    arc = add_flight_arcs(ref, _contact([2, 3, 4, 9, 10]), DT, G)
    np.testing.assert_allclose(arc[1, 11], 0.5 * G * 3 * DT)
    np.testing.assert_allclose(arc[8, 11], 0.5 * G * 2 * DT)
    np.testing.assert_allclose(arc[[4, 10], 5], HEIGHT, atol=1e-12)  # back down at touchdown
    assert np.all(arc[[2, 3, 9], 5] > HEIGHT)
