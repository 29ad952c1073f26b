"""Tests of the stance controller facade (solo_mpc.controller)."""

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from solo_mpc import bench
from solo_mpc.controller import StanceController, StanceControllerConfig, quat_xyzw_to_rpy
from solo_mpc.convex_mpc import GRAVITY, STAND_STATE_WEIGHTS, MpcConfig
from solo_msgs_py.robot import standing_configuration

K = 16
HEIGHT = 0.2389  # m, standing base height
UNTIMED = MpcConfig(time_limit_s=10.0)  # results independent of the machine load


@pytest.fixture
def controller() -> StanceController:
    return StanceController(StanceControllerConfig(), UNTIMED)


def standing_inputs(controller, t=0.0, cmd=(0.0, 0.0, 0.0)):
    q = standing_configuration()
    return {
        "t": t,
        "base_pos": q[:3],
        "base_quat_xyzw": q[3:7],
        "base_lin_vel_world": np.zeros(3),
        "base_ang_vel_world": np.zeros(3),
        "q": q[7:],
        "contact_schedule": np.ones((K, 4), dtype=bool),
        "footholds_world": controller.mapper.foot_positions(q),
        "cmd": cmd,
        "body_height": HEIGHT,
    }


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_to_zyx_euler_matches_pinocchio(seed):
    rng = np.random.default_rng(seed)
    rpy = rng.uniform([-1.0, -1.2, -np.pi], [1.0, 1.2, np.pi])
    quat = pin.Quaternion(pin.rpy.rpyToMatrix(rpy)).coeffs()
    np.testing.assert_allclose(quat_xyzw_to_rpy(quat), rpy, atol=1e-12)


def test_standing_forces_carry_the_weight(controller):
    out = controller.update(**standing_inputs(controller))
    assert out.solved
    assert out.mpc.status == "solved"
    # A cold start at eps 1e-4 is within 6 % of the weight (the joint-torque rows, inactive
    # here, slow ADMM's first solve: 2 % without them); the warm-started next solve within 2 %.
    np.testing.assert_allclose(out.forces.sum(axis=0), [0.0, 0.0, 2.5 * GRAVITY], atol=1.5)
    warm = controller.update(**standing_inputs(controller, t=0.02))
    assert warm.solved
    np.testing.assert_allclose(warm.forces.sum(axis=0), [0.0, 0.0, 2.5 * GRAVITY], atol=0.5)
    tau = controller.torques(
        standing_configuration()[7:], [0.0, 0.0, HEIGHT], [0, 0, 0, 1], np.ones(4, bool)
    )
    assert tau.tau.shape == (12,)
    assert not tau.clipped
    # Front/hind symmetry of the stand: mirrored legs get mirrored HAA torques.
    np.testing.assert_allclose(tau.tau[0], -tau.tau[3], atol=0.02)


@pytest.mark.parametrize("ticks", [10, 5])
def test_solves_at_the_configured_rate_and_holds_between(ticks):
    cfg = StanceControllerConfig(solve_every_ticks=ticks)
    controller = StanceController(cfg, UNTIMED)
    solved_at = []
    first = None
    for tick in range(25):
        t = tick * cfg.control_dt
        out = controller.update(**standing_inputs(controller, t=t, cmd=(0.2, 0.0, 0.0)))
        if out.solved:
            solved_at.append(tick)
            first = out.forces
        else:
            np.testing.assert_array_equal(out.forces, first)
    assert solved_at == list(range(0, 25, ticks))


def test_a_change_of_the_stance_flags_solves_at_once():
    """Held forces belong to their contact set: a touchdown between two solves must not leave
    the new stance foot without force until the next one."""
    cfg = StanceControllerConfig(solve_every_ticks=10)
    controller = StanceController(cfg, UNTIMED)
    trot = np.ones((K, 4), dtype=bool)
    trot[:, [1, 2]] = False  # FL and HR in stance
    solved_at = []
    for tick in range(25):
        inputs = standing_inputs(controller, t=tick * cfg.control_dt)
        # All four feet down from tick 3 on (the swing legs touched down between solves).
        inputs["contact_schedule"] = trot if tick < 3 else np.ones((K, 4), dtype=bool)
        out = controller.update(**inputs)
        if out.solved:
            solved_at.append(tick)
        if tick < 3:
            assert np.all(out.forces[[1, 2]] == 0.0)
        else:  # the feet that touched down carry load from that very tick
            assert np.all(out.forces[:, 2] > 1.0), tick
    # The regular rate restarts from the event solve.
    assert solved_at == [0, 3, 13, 23]


def test_time_going_back_restarts(controller):
    controller.update(**standing_inputs(controller, t=1.0))
    out = controller.update(**standing_inputs(controller, t=0.5))
    assert out.solved


def test_forward_command_pushes_forward(controller):
    out = controller.update(**standing_inputs(controller, cmd=(0.4, 0.0, 0.0)))
    assert out.forces.sum(axis=0)[0] > 1.0
    assert out.x_ref[-1, 3] > out.x_ref[0, 3]


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("base_pos", np.zeros(2)),
        ("base_quat_xyzw", np.zeros(4)),
        ("base_lin_vel_world", np.full(3, np.nan)),
        ("q", np.zeros(11)),
        ("contact_schedule", np.ones((K - 1, 4), dtype=bool)),
        ("footholds_world", np.zeros((4, 2))),
        ("cmd", (0.1, 0.2)),
        ("body_height", -0.1),
    ],
)
def test_update_rejects_bad_input(controller, name, value):
    inputs = standing_inputs(controller)
    inputs[name] = value
    with pytest.raises(ValueError, match=name):
        controller.update(**inputs)


@pytest.mark.parametrize(
    ("field", "value"),
    [("control_dt", 0.0), ("solve_every_ticks", 0), ("max_xy_error", -1.0), ("torque_limit", 0.0)],
)
def test_config_rejects_bad_field(field, value):
    with pytest.raises(ValueError, match=field):
        StanceControllerConfig(**{field: value})


def test_config_solve_period():
    cfg = StanceControllerConfig(control_dt=0.002, solve_every_ticks=10)
    assert cfg.solve_period_s == pytest.approx(0.02)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.control_dt = 0.001  # type: ignore[misc]


def test_bench_prints_json_last(capsys):
    assert bench.main(["--json", "--n-solves", "20"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary["horizon"] == 16
    assert summary["n_solves"] == 20
    for key in ("solve_ms_median", "solve_ms_p99", "n_fallbacks", "iterations_median"):
        assert key in summary
    assert summary["solve_ms_median"] > 0.0


def _pushed_inputs(controller, contact):
    inputs = standing_inputs(controller)
    inputs["base_lin_vel_world"] = np.array([0.0, 0.6, 0.0])  # just after a side push
    inputs["contact_schedule"] = contact
    return inputs


def test_standing_uses_the_stand_mpc_and_walking_does_not():
    stand = dataclasses.replace(UNTIMED, state_weights=STAND_STATE_WEIGHTS)
    both = StanceController(StanceControllerConfig(), UNTIMED, stand)
    walk_only = StanceController(StanceControllerConfig(), UNTIMED)
    stand_only = StanceController(StanceControllerConfig(), stand)
    all_stance = np.ones((K, 4), dtype=bool)
    f_both = both.update(**_pushed_inputs(both, all_stance)).forces
    np.testing.assert_allclose(
        f_both, stand_only.update(**_pushed_inputs(stand_only, all_stance)).forces, atol=1e-9
    )
    assert not np.allclose(
        f_both, walk_only.update(**_pushed_inputs(walk_only, all_stance)).forces, atol=0.05
    )
    trot = np.zeros((K, 4), dtype=bool)
    trot[:8, [0, 3]] = True
    trot[8:, [1, 2]] = True
    both = StanceController(StanceControllerConfig(), UNTIMED, stand)
    walk_only = StanceController(StanceControllerConfig(), UNTIMED)
    np.testing.assert_allclose(
        both.update(**_pushed_inputs(both, trot)).forces,
        walk_only.update(**_pushed_inputs(walk_only, trot)).forces,
        atol=1e-9,
    )


def test_stand_mpc_must_share_the_horizon():
    with pytest.raises(ValueError, match="stand_mpc_config"):
        StanceController(StanceControllerConfig(), UNTIMED, MpcConfig(horizon_steps=20))


def _held(controller, forces):
    """The controller holding ``forces`` (4, 3), as after a solve."""
    controller.update(**standing_inputs(controller))
    held = controller._last_update
    controller._last_update = dataclasses.replace(held, forces=np.asarray(forces, dtype=float))


def test_latency_prediction_is_free_fall_without_forces():
    controller = StanceController(StanceControllerConfig(), UNTIMED)
    _held(controller, np.zeros((4, 3)))
    q = standing_configuration()
    v, w = np.array([0.3, 0.0, 0.0]), np.zeros(3)
    q_new, w_new, v_new = controller._predict(q, w, v, np.zeros((4, 3)), 0.01)
    np.testing.assert_allclose(v_new, v + [0.0, 0.0, -9.81 * 0.01], atol=1e-12)
    np.testing.assert_allclose(q_new[:3], q[:3] + v * 0.01 + [0, 0, -0.5 * 9.81e-4], atol=1e-12)
    np.testing.assert_allclose(q_new[3:], q[3:], atol=1e-12)  # no moment: attitude kept
    np.testing.assert_allclose(w_new, 0.0)


def test_latency_prediction_turns_the_base_under_a_moment():
    """Weight carried by the left feet only: the body rolls right at I^-1 M (rigid body)."""
    controller = StanceController(StanceControllerConfig(), UNTIMED)
    mass, inertia = controller.mpc_config.mass, np.array(controller.mpc_config.inertia)
    forces = np.zeros((4, 3))
    forces[[0, 2], 2] = mass * 9.81 / 2.0  # FL and HL, y = +0.15 m
    levers = np.array([[0.2, 0.15, -0.24], [0.2, -0.15, -0.24], [-0.2, 0.15, -0.24],
                       [-0.2, -0.15, -0.24]])  # fmt: skip
    _held(controller, forces)
    q = standing_configuration()
    horizon = 0.005
    q_new, w_new, v_new = controller._predict(q, np.zeros(3), np.zeros(3), levers, horizon)
    roll_accel = (0.15 * mass * 9.81) / inertia[0]
    np.testing.assert_allclose(w_new, [roll_accel * horizon, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(v_new, 0.0, atol=1e-12)  # the weight is carried
    rpy = quat_xyzw_to_rpy(q_new[3:7])
    np.testing.assert_allclose(rpy, [0.5 * roll_accel * horizon**2, 0.0, 0.0], atol=1e-9)


def test_latency_moves_the_state_the_mpc_starts_from():
    """With latency_s the solve reacts to where the base will be: a base falling at 0.5 m/s
    asks for more vertical force once that fall is carried 20 ms further."""
    inputs = None
    totals = []
    for latency in (0.0, 0.02):
        controller = StanceController(StanceControllerConfig(latency_s=latency), UNTIMED)
        controller.update(**standing_inputs(controller))  # the held forces to predict with
        inputs = standing_inputs(controller, t=0.02)
        inputs["base_lin_vel_world"] = np.array([0.0, 0.0, -0.5])
        totals.append(controller.update(**inputs).forces[:, 2].sum())
    assert totals[1] > totals[0] + 0.5, totals


def test_latency_must_not_be_negative():
    with pytest.raises(ValueError, match="latency_s"):
        StanceControllerConfig(latency_s=-0.001)


def test_a_coming_flight_phase_makes_the_mpc_push_off(controller):
    """A pronk's flight: the reference arcs over it (``add_flight_arcs``), so the stance before
    it pushes off (after a short crouch) to take off at the arc's vertical velocity."""
    inputs = standing_inputs(controller)
    inputs["contact_schedule"][5:12] = False  # airborne from 0.1 to 0.24 s
    out = controller.update(**inputs)
    weight = controller.mpc_config.mass * GRAVITY
    v0 = 0.5 * GRAVITY * 7 * 0.02
    np.testing.assert_allclose(out.x_ref[4, 11], v0)  # take-off
    push = out.mpc.forces_horizon.sum(axis=1)[:5, 2]  # total normal force before the flight
    assert push.max() > 2.0 * weight
    predicted = out.mpc.states_horizon
    assert predicted[4, 11] > 0.5 * v0  # leaves the ground rising
    assert abs(predicted[11, 5] - HEIGHT) < 0.03  # and lands near the height it left
