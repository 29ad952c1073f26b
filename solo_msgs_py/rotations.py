"""Rotation helpers shared by the control cores (no ROS imports)."""

from __future__ import annotations

import math

import numpy as np


def quat_xyzw_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (x, y, z, w), normalised first.

    Bit for bit ``scipy.spatial.transform.Rotation.from_quat(q).as_matrix()`` (the same
    operations in the same order as scipy's compiled code), without building a Rotation
    object, which costs ten times the arithmetic for one quaternion per control tick."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=float).tolist()
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not norm > 0.0:
        raise ValueError(f"quaternion has no direction (norm {norm})")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )
