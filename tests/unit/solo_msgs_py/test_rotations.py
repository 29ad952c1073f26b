"""The quaternion helper of the swing node equals scipy's Rotation bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solo_msgs_py.rotations import quat_xyzw_to_matrix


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
