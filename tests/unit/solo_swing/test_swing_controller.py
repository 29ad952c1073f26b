"""SwingController facade: masks, clipping, gravity hold, adaptation only in swing."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solo_msgs_py.robot import STANDING_JOINT_POSITIONS, TORQUE_LIMIT_NM
from solo_swing import adaptive as ad
from solo_swing import controller as ctl
from solo_swing import dynamics as dyn


def _tick(controller, mask, q=None, rot=None, foot_offset=None, dq=None):
    q = STANDING_JOINT_POSITIONS.copy() if q is None else q
    rot = np.eye(3) if rot is None else rot
    foot_offset = np.zeros(3) if foot_offset is None else foot_offset
    base_pos = np.array([0.1, -0.2, 0.24])
    feet = ctl.foot_positions_world(q, base_pos, rot) + foot_offset
    return controller.step(
        0.002, q, np.zeros(12) if dq is None else dq, base_pos, rot, np.zeros(3), np.zeros(3),
        np.asarray(mask, dtype=bool), feet, np.zeros((4, 3)), np.zeros((4, 3)),
    )  # fmt: skip


def test_stance_legs_get_zero_torque_and_hold_measured_q():
    controller = ctl.SwingController()
    cmd = _tick(controller, [True, False, False, True])
    np.testing.assert_array_equal(cmd.torques[3:9], 0.0)
    np.testing.assert_array_equal(cmd.q_des[3:9], STANDING_JOINT_POSITIONS[3:9])
    np.testing.assert_array_equal(cmd.dq_des[3:9], 0.0)
    assert cmd.leg_status == ("ok", "stance", "stance", "ok")
    assert cmd.status == "ok"


def test_swing_leg_at_its_reference_gets_gravity_torque(pin_model, floating_q):
    """Foot reference = current foot, zero velocity, true model: tau = gravity hold."""
    controller = ctl.SwingController()
    rot = pin.exp3(np.array([0.1, -0.2, 0.3]))
    cmd = _tick(controller, [True] * 4, rot=rot)
    np.testing.assert_allclose(cmd.q_des, STANDING_JOINT_POSITIONS, atol=1e-12)
    data = pin_model.createData()
    qf = floating_q(STANDING_JOINT_POSITIONS)
    qf[3:7] = pin.Quaternion(rot).coeffs()
    grav = pin.computeGeneralizedGravity(pin_model, data, qf)[6:]
    np.testing.assert_allclose(cmd.torques, grav, atol=1e-9)


def test_torques_are_clipped_and_saturation_reported():
    controller = ctl.SwingController()
    cmd = _tick(controller, [False, True, False, False], dq=np.full(12, 100.0))
    assert np.max(np.abs(cmd.torques)) <= TORQUE_LIMIT_NM
    assert np.isclose(np.max(np.abs(cmd.torques)), TORQUE_LIMIT_NM)
    assert cmd.leg_status[1].endswith("+saturated")
    assert cmd.status.startswith("FR:")


def test_adaptation_only_for_legs_in_swing():
    truth = np.stack([dyn.urdf_parameters(i) for i in range(4)])
    controller = ctl.SwingController(initial_params=2.0 * truth)
    q = STANDING_JOINT_POSITIONS.copy()
    for _ in range(20):
        _tick(controller, [True, False, True, False], q=q, foot_offset=np.array([0, 0, 0.01]),
              dq=np.full(12, 0.5))  # fmt: skip
    params = controller.params
    assert np.any(params[0] != 2.0 * truth[0]) and np.any(params[2] != 2.0 * truth[2])
    np.testing.assert_array_equal(params[1], 2.0 * truth[1])
    np.testing.assert_array_equal(params[3], 2.0 * truth[3])
    controller.reset()
    np.testing.assert_array_equal(controller.params, 2.0 * truth)


def test_frozen_configuration_never_adapts():
    truth = np.stack([dyn.urdf_parameters(i) for i in range(4)])
    cfg = ctl.SwingControllerConfig(adapt_in_swing=False)
    controller = ctl.SwingController(cfg, initial_params=2.0 * truth)
    for _ in range(5):
        _tick(controller, [True] * 4, foot_offset=np.array([0, 0, 0.01]), dq=np.full(12, 0.5))
    np.testing.assert_array_equal(controller.params, 2.0 * truth)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"q": np.zeros(11)}, "q"),
        ({"dq": np.full(12, np.nan)}, "dq"),
        ({"swing_mask": np.ones(4)}, "swing_mask"),
        ({"swing_mask": np.ones(3, dtype=bool)}, "swing_mask"),
        ({"foot_pos_ref": np.zeros((3, 3))}, "foot_pos_ref"),
        ({"dt": 0.0}, "dt"),
        ({"base_R": np.zeros((3, 3))}, "base_R"),
    ],
)
def test_bad_input_raises(change, match):
    args = {
        "dt": 0.002, "q": STANDING_JOINT_POSITIONS, "dq": np.zeros(12),
        "base_pos": np.array([0.0, 0.0, 0.24]), "base_R": np.eye(3),
        "base_lin_vel_world": np.zeros(3), "base_ang_vel_world": np.zeros(3),
        "swing_mask": np.ones(4, dtype=bool), "foot_pos_ref": np.zeros((4, 3)),
        "foot_vel_ref": np.zeros((4, 3)), "foot_acc_ref": np.zeros((4, 3)),
    }  # fmt: skip
    args["foot_pos_ref"] = ctl.foot_positions_world(
        STANDING_JOINT_POSITIONS, args["base_pos"], np.eye(3)
    )
    args.update(change)
    with pytest.raises(ValueError, match=match):
        ctl.SwingController().step(**args)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"adaptive": None}, "adaptive"),
        ({"ik": ad.AdaptiveConfig()}, "ik"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ctl.SwingControllerConfig(**kwargs)


def test_bad_initial_params_raise():
    with pytest.raises(ValueError, match="initial_params"):
        ctl.SwingController(initial_params=np.zeros((4, 29)))
