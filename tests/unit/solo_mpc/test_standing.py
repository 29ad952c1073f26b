"""StandingController: PD + gravity feed-forward, checked against pinocchio's own dynamics.

The independent reference is the static equilibrium of the whole floating-base robot,
``rnea(q, 0, 0) = Sᵀ τ_ff + Σ_i J_iᵀ f_i`` over all 18 rows: the 12 joint rows check the
feed-forward, the 6 base rows check that the foot forces carry the weight with no moment.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solo_mpc.standing import StandingConfig, StandingController, weight_distribution
from solo_msgs_py.robot import (
    FOOT_NAMES,
    GRAVITY,
    STANDING_JOINT_POSITIONS,
    TORQUE_LIMIT_NM,
    load_pinocchio_model,
    standing_configuration,
)

LEVEL = np.array([0.0, 0.0, 0.0, 1.0])  # xyzw
ALL_FEET = np.ones(4, dtype=bool)
MASS = 2.50000279  # kg (SOLO12_FACTS)


@pytest.fixture(scope="module")
def controller() -> StandingController:
    return StandingController()


def _quat_xyzw(roll: float, pitch: float, yaw: float) -> np.ndarray:
    rot = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    return pin.Quaternion(rot).coeffs()  # xyzw


def _equilibrium_residual(
    joint_positions: np.ndarray, quat_xyzw: np.ndarray, stance: np.ndarray, tau_ff: np.ndarray
) -> np.ndarray:
    """rnea(q, 0, 0) − [0; τ_ff] − Σ Jᵀ f (18,), with f the weight split of the stance feet."""
    model = load_pinocchio_model()
    data = model.createData()
    q = standing_configuration()
    q[:3] = [0.3, -0.2, 0.25]  # anywhere: the balance does not depend on the base position
    q[3:7] = quat_xyzw
    q[7:] = joint_positions
    nv = model.nv
    gravity = pin.rnea(model, data, q, np.zeros(nv), np.zeros(nv))
    pin.framesForwardKinematics(model, data, q)
    feet = np.array([data.oMf[model.getFrameId(n)].translation for n in FOOT_NAMES])
    com = pin.centerOfMass(model, data, q)
    fz = weight_distribution(feet, com, stance, pin.computeTotalMass(model) * GRAVITY)
    applied = np.concatenate([np.zeros(6), tau_ff])
    for i, name in enumerate(FOOT_NAMES):
        jac = pin.computeFrameJacobian(
            model, data, q, model.getFrameId(name), pin.LOCAL_WORLD_ALIGNED
        )
        applied += jac[:3].T @ np.array([0.0, 0.0, fz[i]])
    return gravity - applied


def test_zero_pd_error_at_the_standing_pose(controller: StandingController) -> None:
    tau = controller.torques(STANDING_JOINT_POSITIONS, np.zeros(12))
    np.testing.assert_allclose(
        tau, controller.feedforward(STANDING_JOINT_POSITIONS, LEVEL, ALL_FEET)
    )
    assert np.all(np.abs(tau) < TORQUE_LIMIT_NM)  # not clamped: the ff alone is well inside
    # Legs mirror: left and right HAA opposite, front and hind HFE/KFE opposite.
    np.testing.assert_allclose(tau[0], -tau[3], atol=1e-3)
    np.testing.assert_allclose(tau[1:3], -tau[7:9], atol=1e-3)


def test_without_feedforward_the_pose_gives_zero_torque() -> None:
    ctrl = StandingController(StandingConfig(gravity_feedforward=False))
    np.testing.assert_array_equal(ctrl.torques(STANDING_JOINT_POSITIONS, np.zeros(12)), 0.0)


@pytest.mark.parametrize(
    ("stance", "rpy", "joint_offset_seed"),
    [
        (ALL_FEET, (0.0, 0.0, 0.0), None),
        (ALL_FEET, (0.08, -0.05, 0.7), None),
        (ALL_FEET, (0.0, 0.0, 0.0), 3),
        (np.array([True, False, False, True]), (0.0, 0.0, 0.0), None),  # trot pair FL+HR
        (np.array([False, True, True, False]), (0.0, 0.0, 1.2), None),  # trot pair FR+HL
    ],
)
def test_feedforward_balances_the_floating_base(
    controller: StandingController,
    stance: np.ndarray,
    rpy: tuple[float, float, float],
    joint_offset_seed: int | None,
) -> None:
    joints = STANDING_JOINT_POSITIONS.copy()
    if joint_offset_seed is not None:
        joints += np.random.default_rng(joint_offset_seed).uniform(-0.05, 0.05, 12)
    quat = _quat_xyzw(*rpy)
    tau_ff = controller.feedforward(joints, quat, stance)
    residual = _equilibrium_residual(joints, quat, stance, tau_ff)
    np.testing.assert_allclose(residual, 0.0, atol=1e-9)


def test_feedforward_with_wrong_forces_does_not_balance(controller: StandingController) -> None:
    """The check above can fail: gravity compensation alone leaves the base unsupported."""
    tau_gravity_only = pin.computeGeneralizedGravity(
        load_pinocchio_model(), load_pinocchio_model().createData(), standing_configuration()
    )[6:]
    residual = _equilibrium_residual(STANDING_JOINT_POSITIONS, LEVEL, ALL_FEET, tau_gravity_only)
    assert np.max(np.abs(residual[6:])) > 0.1


def _feet_and_com(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    feet = np.array(
        [[0.19, 0.15, 0.0], [0.19, -0.15, 0.0], [-0.19, 0.15, 0.0], [-0.19, -0.15, 0.0]]
    )
    feet += rng.uniform(-0.03, 0.03, (4, 3))
    com = np.array([*rng.uniform(-0.03, 0.03, 2), 0.22])
    return feet, com


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize(
    "stance",
    [ALL_FEET, np.array([True, True, True, False]), np.array([False, True, True, True])],
    ids=["four", "no_HR", "no_FL"],
)
def test_weight_distribution_carries_the_weight_with_no_moment(
    seed: int, stance: np.ndarray
) -> None:
    feet, _ = _feet_and_com(seed)
    # CoM well inside the support polygon: near the centroid of the stance feet.
    com = feet[stance].mean(axis=0) + np.array([0.01, -0.01, 0.22])
    weight = MASS * GRAVITY
    f = weight_distribution(feet, com, stance, weight)
    assert f.shape == (4,)
    np.testing.assert_array_equal(f[~stance], 0.0)
    assert np.all(f[stance] > 0.0)
    np.testing.assert_allclose(f.sum(), weight, rtol=1e-12)
    np.testing.assert_allclose(f @ (feet[:, 0] - com[0]), 0.0, atol=1e-9)
    np.testing.assert_allclose(f @ (feet[:, 1] - com[1]), 0.0, atol=1e-9)


def test_weight_distribution_symmetric_stand_is_even() -> None:
    feet = np.array([[0.2, 0.15, 0.0], [0.2, -0.15, 0.0], [-0.2, 0.15, 0.0], [-0.2, -0.15, 0.0]])
    f = weight_distribution(feet, np.array([0.0, 0.0, 0.2]), ALL_FEET, 20.0)
    np.testing.assert_allclose(f, 5.0)


def test_weight_distribution_com_outside_support_is_clipped() -> None:
    feet, _ = _feet_and_com(0)
    com = np.array([0.5, 0.0, 0.2])  # far ahead of the front feet
    f = weight_distribution(feet, com, ALL_FEET, 10.0)
    assert np.all(f >= 0.0)
    np.testing.assert_allclose(f.sum(), 10.0)
    assert f[0] + f[1] > f[2] + f[3]  # the front feet carry more


def test_weight_distribution_edge_cases() -> None:
    feet, com = _feet_and_com(1)
    np.testing.assert_array_equal(weight_distribution(feet, com, np.zeros(4, bool), 10.0), 0.0)
    one = np.array([False, False, True, False])
    np.testing.assert_allclose(weight_distribution(feet, com, one, 10.0), [0.0, 0.0, 10.0, 0.0])


@pytest.mark.parametrize("limit", [TORQUE_LIMIT_NM, 1.0, 0.1])
def test_torques_are_clamped(limit: float) -> None:
    ctrl = StandingController(StandingConfig(kp=50.0, kd=5.0, torque_limit=limit))
    q = STANDING_JOINT_POSITIONS + np.tile([0.5, -0.5, 0.5], 4)
    tau = ctrl.torques(q, np.tile([10.0, -10.0, 10.0], 4))
    assert np.max(np.abs(tau)) == pytest.approx(limit)
    assert np.all(np.abs(tau) <= limit)
    np.testing.assert_array_equal(np.sign(tau), -np.sign(np.tile([1.0, -1.0, 1.0], 4)))


def test_pd_law() -> None:
    cfg = StandingConfig(kp=2.0, kd=0.3, gravity_feedforward=False)
    ctrl = StandingController(cfg)
    rng = np.random.default_rng(5)
    dq, v = rng.uniform(-0.1, 0.1, 12), rng.uniform(-1.0, 1.0, 12)
    tau = ctrl.torques(STANDING_JOINT_POSITIONS + dq, v)
    np.testing.assert_allclose(tau, -cfg.kp * dq - cfg.kd * v)


def test_level_and_all_feet_are_the_defaults(controller: StandingController) -> None:
    q = STANDING_JOINT_POSITIONS + 0.02
    np.testing.assert_array_equal(
        controller.torques(q, np.zeros(12)),
        controller.torques(q, np.zeros(12), LEVEL, ALL_FEET),
    )


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"kp": -1.0}, "kp"),
        ({"kp": float("nan")}, "kp"),
        ({"kd": -0.1}, "kd"),
        ({"kd": float("inf")}, "kd"),
        ({"joint_positions": (0.0,) * 11}, "joint_positions"),
        ({"joint_positions": (float("nan"),) * 12}, "joint_positions"),
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"torque_limit": TORQUE_LIMIT_NM + 0.1}, "torque_limit"),
    ],
)
def test_config_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=f"^{field}"):
        StandingConfig(**kwargs)
