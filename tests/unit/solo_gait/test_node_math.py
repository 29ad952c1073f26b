"""The gait node's per-tick helpers reproduce the library calls they replace exactly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solo_gait._node_math import foot_positions_base, rotation_and_yaw
from solo_msgs_py.robot import STANDING_JOINT_POSITIONS
from solo_swing.kinematics import all_foot_positions


def random_quaternions(n: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    quats = rng.standard_normal((n, 4)) * rng.uniform(0.5, 2.0, (n, 1))  # not unit norm
    near_level = np.column_stack([1e-2 * rng.standard_normal((n, 3)), np.ones(n)])
    return np.vstack([quats, near_level, [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]]])


def test_rotation_and_yaw_equal_scipy():
    for quat in random_quaternions(2000):
        rotation = Rotation.from_quat(quat)
        matrix, yaw = rotation_and_yaw(quat)
        np.testing.assert_array_equal(matrix, rotation.as_matrix())
        assert yaw == float(rotation.as_euler("ZYX")[0])


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_rotation_and_yaw_gimbal_lock_equal_scipy(pitch):
    quat = Rotation.from_euler("ZYX", [0.4, pitch, -0.3]).as_quat()
    with pytest.warns(UserWarning, match="Gimbal lock") as expected:
        scipy_yaw = float(Rotation.from_quat(quat).as_euler("ZYX")[0])
    assert expected
    with pytest.warns(UserWarning, match="Gimbal lock"):
        _, yaw = rotation_and_yaw(quat)
    assert yaw == scipy_yaw


def test_rotation_and_yaw_rejects_zero_quaternion():
    with pytest.raises(ValueError, match="zero norm"):
        rotation_and_yaw(np.zeros(4))


def test_foot_positions_equal_swing_kinematics():
    rng = np.random.default_rng(12)
    for q in [STANDING_JOINT_POSITIONS, *STANDING_JOINT_POSITIONS + rng.uniform(-1, 1, (500, 12))]:
        np.testing.assert_array_equal(foot_positions_base(q), all_foot_positions(q))


@pytest.mark.parametrize("q", [np.zeros(11), np.full(12, np.nan)])
def test_foot_positions_reject_bad_joints_like_swing_kinematics(q):
    with pytest.raises(ValueError, match="q12") as expected:
        all_foot_positions(q)
    with pytest.raises(ValueError, match="q12") as got:
        foot_positions_base(q)
    assert str(got.value) == str(expected.value)
