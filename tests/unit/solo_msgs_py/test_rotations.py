"""The quaternion helpers of the control nodes equal scipy's Rotation bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solo_msgs_py.rotations import quat_xyzw_to_matrix, quat_xyzw_yaw


def test_quaternion_matrix_is_scipys_bit_for_bit():
    rng = np.random.default_rng(0)
    for n in range(2000):
        quat = rng.normal(size=4) * rng.uniform(0.01, 3.0)
        if n % 2:
            quat /= np.linalg.norm(quat)  # the node's case: a unit quaternion
        np.testing.assert_array_equal(
            quat_xyzw_to_matrix(quat), Rotation.from_quat(quat).as_matrix()
        )


def test_zero_quaternion_is_rejected():
    with pytest.raises(ValueError, match="quaternion"):
        quat_xyzw_to_matrix(np.zeros(4))


def random_quaternions(n: int) -> np.ndarray:
    rng = np.random.default_rng(11)
    quats = rng.standard_normal((n, 4)) * rng.uniform(0.5, 2.0, (n, 1))  # not unit norm
    near_level = np.column_stack([1e-2 * rng.standard_normal((n, 3)), np.ones(n)])
    return np.vstack([quats, near_level, [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]]])


def test_yaw_equals_scipy():
    for quat in random_quaternions(2000):
        assert quat_xyzw_yaw(quat) == float(Rotation.from_quat(quat).as_euler("ZYX")[0])


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_yaw_gimbal_lock_equals_scipy(pitch):
    quat = Rotation.from_euler("ZYX", [0.4, pitch, -0.3]).as_quat()
    with pytest.warns(UserWarning, match="Gimbal lock") as expected:
        scipy_yaw = float(Rotation.from_quat(quat).as_euler("ZYX")[0])
    assert expected
    with pytest.warns(UserWarning, match="Gimbal lock"):
        yaw = quat_xyzw_yaw(quat)
    assert yaw == scipy_yaw


def test_yaw_rejects_zero_quaternion():
    with pytest.raises(ValueError, match="zero norm"):
        quat_xyzw_yaw(np.zeros(4))
