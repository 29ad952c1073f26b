import numpy as np
import pinocchio as pin
import pytest

from solo_estimator.kinematics import LegKinematics
from solo_msgs_py.robot import (
    FOOT_NAMES,
    FOOT_RADIUS,
    STANDING_BASE_HEIGHT,
    STANDING_JOINT_POSITIONS,
    load_pinocchio_model,
)

FD_STEP = 1e-7  # s


def test_standing_feet_put_the_base_at_the_standing_height():
    feet = LegKinematics().feet(STANDING_JOINT_POSITIONS, np.zeros(12))
    np.testing.assert_allclose(-feet.positions[:, 2] + FOOT_RADIUS, STANDING_BASE_HEIGHT, atol=1e-4)
    np.testing.assert_allclose(feet.velocities, 0.0, atol=1e-15)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_positions_match_floating_base_model_at_a_random_pose(seed):
    rng = np.random.default_rng(seed)
    model = load_pinocchio_model()
    data = model.createData()
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    q[3:7] = pin.Quaternion(pin.SE3.Random().rotation).coeffs()
    q[7:] = STANDING_JOINT_POSITIONS + rng.uniform(-0.5, 0.5, 12)
    pin.framesForwardKinematics(model, data, q)
    base = data.oMi[1]
    expected = np.array(
        [
            base.rotation.T @ (data.oMf[model.getFrameId(n)].translation - base.translation)
            for n in FOOT_NAMES
        ]
    )
    got = LegKinematics().feet(q[7:], np.zeros(12)).positions
    np.testing.assert_allclose(got, expected, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_velocities_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    kin = LegKinematics()
    q = STANDING_JOINT_POSITIONS + rng.uniform(-0.5, 0.5, 12)
    dq = rng.uniform(-5.0, 5.0, 12)
    plus = kin.feet(q + FD_STEP * dq, np.zeros(12)).positions
    minus = kin.feet(q - FD_STEP * dq, np.zeros(12)).positions
    np.testing.assert_allclose(
        kin.feet(q, dq).velocities, (plus - minus) / (2 * FD_STEP), atol=1e-6
    )
