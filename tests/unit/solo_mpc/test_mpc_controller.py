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
    # cold start at eps 1e-4: within 2 % of the weight
    np.testing.assert_allclose(out.forces.sum(axis=0), [0.0, 0.0, 2.5 * GRAVITY], atol=0.5)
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
