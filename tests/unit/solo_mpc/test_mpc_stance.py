"""Tests of the stance torque mapping (solo_mpc.stance) against pinocchio."""

import numpy as np
import pinocchio as pin
import pytest

from solo_mpc.stance import StanceTorqueMapper
from solo_msgs_py.robot import (
    FOOT_NAMES,
    GRAVITY,
    TORQUE_LIMIT_NM,
    load_pinocchio_model,
    standing_configuration,
)

FD_STEP = 1e-6  # rad


@pytest.fixture(scope="module")
def mapper() -> StanceTorqueMapper:
    return StanceTorqueMapper()


def base_acceleration(q_pin, tau_joints, forces_world):
    """Generalized acceleration (18,) from pinocchio ABA with the foot forces as fext."""
    model = load_pinocchio_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_pin)
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for name, f_world in zip(FOOT_NAMES, forces_world, strict=True):
        frame = model.frames[model.getFrameId(name)]
        joint_rot = data.oMi[frame.parentJoint].rotation
        f_local = joint_rot.T @ f_world
        lever = frame.placement.translation  # foot centre in the parent joint frame
        fext[frame.parentJoint] += pin.Force(f_local, np.cross(lever, f_local))
    tau = np.concatenate([np.zeros(6), tau_joints])
    return pin.aba(model, data, q_pin, np.zeros(model.nv), tau, fext)


def equilibrium_forces(q_pin):
    """(4, 3) foot forces, world, that balance the floating base (min-norm solution)."""
    model = load_pinocchio_model()
    data = model.createData()
    gravity = pin.computeGeneralizedGravity(model, data, q_pin)
    pin.computeJointJacobians(model, data, q_pin)
    pin.updateFramePlacements(model, data)
    jac = np.vstack(
        [
            pin.getFrameJacobian(model, data, model.getFrameId(n), pin.LOCAL_WORLD_ALIGNED)[:3]
            for n in FOOT_NAMES
        ]
    )
    lam, *_ = np.linalg.lstsq(jac[:, :6].T, gravity[:6], rcond=None)
    return lam.reshape(4, 3)


def test_standing_with_quarter_weight_per_foot_is_static(mapper):
    q = standing_configuration()
    mass = pin.computeTotalMass(load_pinocchio_model())
    forces = np.tile([0.0, 0.0, mass * GRAVITY / 4], (4, 1))
    out = mapper.torques(q, forces, np.ones(4, dtype=bool))
    assert not out.clipped
    accel = base_acceleration(q, out.tau, forces)
    np.testing.assert_allclose(accel, 0.0, atol=1e-8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tilted_base_equilibrium_is_static(mapper, seed):
    rng = np.random.default_rng(seed)
    q = standing_configuration()
    rpy = rng.uniform([-0.15, -0.15, -np.pi], [0.15, 0.15, np.pi])
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(rpy)).coeffs()
    q[:3] += rng.uniform(-1.0, 1.0, 3)
    q[7:] += rng.uniform(-0.2, 0.2, 12)
    forces = equilibrium_forces(q)
    out = mapper.torques(q, forces, np.ones(4, dtype=bool))
    accel = base_acceleration(q, out.tau_unclipped, forces)
    np.testing.assert_allclose(accel, 0.0, atol=1e-8)


def test_sign_matches_virtual_work_by_finite_differences():
    """τ·δq = −λ·δp: the leg pushes the ground with −λ (no gravity term)."""
    mapper = StanceTorqueMapper(gravity_compensation=False)
    rng = np.random.default_rng(3)
    q = standing_configuration()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.05, 0.7)).coeffs()
    forces = rng.uniform(-3.0, 3.0, (4, 3))
    forces[:, 2] += 6.0
    tau = mapper.torques(q, forces, np.ones(4, dtype=bool)).tau_unclipped
    feet0 = mapper.foot_positions(q)
    expected = np.zeros(12)
    for j in range(12):
        dq = q.copy()
        dq[7 + j] += FD_STEP
        jac_col = (mapper.foot_positions(dq) - feet0) / FD_STEP  # (4, 3) foot motions
        expected[j] = -np.sum(jac_col * forces)
    np.testing.assert_allclose(tau, expected, atol=1e-4)


def test_non_stance_legs_get_zero_torque(mapper):
    q = standing_configuration()
    forces = np.tile([0.0, 0.0, 12.0], (4, 1))
    mask = np.array([True, False, False, True])
    out = mapper.torques(q, forces, mask)
    np.testing.assert_array_equal(out.tau[3:9], 0.0)
    assert np.all(np.abs(out.tau[0:3]) > 0.0)


def test_large_force_is_clipped_and_flagged(mapper):
    q = standing_configuration()
    forces = np.tile([20.0, 0.0, 60.0], (4, 1))
    out = mapper.torques(q, forces, np.ones(4, dtype=bool))
    assert out.clipped
    assert out.status == "clipped"
    assert np.max(np.abs(out.tau)) == pytest.approx(TORQUE_LIMIT_NM)
    assert np.max(np.abs(out.tau_unclipped)) > TORQUE_LIMIT_NM


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros(18), np.zeros((4, 3)), np.ones(4)), "q_pin"),
        ((np.zeros(19), np.zeros((4, 3)), np.ones(4)), "quaternion"),
        ((standing_configuration(), np.zeros((3, 3)), np.ones(4)), "forces_world"),
        ((standing_configuration(), np.full((4, 3), np.nan), np.ones(4)), "forces_world"),
        ((standing_configuration(), np.zeros((4, 3)), np.ones(3)), "stance_mask"),
    ],
)
def test_rejects_bad_input(mapper, args, match):
    with pytest.raises(ValueError, match=match):
        mapper.torques(*args)


def test_rejects_bad_torque_limit():
    with pytest.raises(ValueError, match="torque_limit"):
        StanceTorqueMapper(torque_limit=0.0)


def test_kinematics_at_is_pinocchios_and_keeps_its_values(mapper):
    """One tick's kinematics (feet, leg Jacobians, gravity) equal pinocchio's own at that
    configuration, and stay so after the mapper computed at another one (copied out)."""
    q_pin = standing_configuration()
    q_pin[7:] += np.random.default_rng(3).uniform(-0.3, 0.3, 12)
    kinematics = mapper.kinematics_at(q_pin)
    model = load_pinocchio_model()
    data = model.createData()
    pin.computeJointJacobians(model, data, q_pin)
    pin.updateFramePlacements(model, data)
    gravity = pin.computeGeneralizedGravity(model, data, q_pin)[6:].copy()
    for leg, name in enumerate(FOOT_NAMES):
        frame = model.getFrameId(name)
        np.testing.assert_allclose(kinematics.feet[leg], data.oMf[frame].translation, atol=1e-12)
        jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        cols = slice(6 + 3 * leg, 9 + 3 * leg)
        np.testing.assert_allclose(kinematics.jacobians[leg], jac[:3, cols], atol=1e-12)
    np.testing.assert_allclose(kinematics.gravity, gravity, atol=1e-12)
    np.testing.assert_allclose(kinematics.feet, mapper.foot_positions(q_pin), atol=1e-12)

    snapshot = (kinematics.feet.copy(), kinematics.jacobians.copy(), kinematics.gravity.copy())
    other = standing_configuration()
    other[2] += 0.05
    other[7:] -= 0.2
    mapper.torques(other, np.zeros((4, 3)), np.ones(4, dtype=bool))  # reuses the mapper's data
    for kept, before in zip(
        (kinematics.feet, kinematics.jacobians, kinematics.gravity), snapshot, strict=True
    ):
        np.testing.assert_array_equal(kept, before)


def test_torques_at_one_ticks_kinematics_equal_torques(mapper):
    from solo_mpc.controller import StanceController

    controller = StanceController()
    base, quat = np.array([0.01, -0.02, 0.24]), np.array([0.02, -0.01, 0.1, 1.0])
    quat /= np.linalg.norm(quat)
    q = standing_configuration()[7:] + np.random.default_rng(4).uniform(-0.2, 0.2, 12)
    kinematics = controller.kinematics(q, base, quat)
    for mask in ([True] * 4, [True, False, False, True], [False] * 4):
        mask = np.array(mask)
        expected = controller.torques(q, base, quat, mask)
        got = controller.torques_at(kinematics, mask)
        np.testing.assert_array_equal(got.tau, expected.tau)
        np.testing.assert_array_equal(
            controller.airborne_feet_at(kinematics, mask),
            controller.airborne_feet(q, base, quat, mask),
        )
