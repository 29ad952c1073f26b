"""Rotation helpers shared by the control cores (no ROS imports).

Each returns what scipy's ``Rotation`` returns, bit for bit (the same operations in the same
order as scipy's compiled code), for one quaternion per control tick without building a
``Rotation`` object, which costs ten times the arithmetic.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

_GIMBAL_EPS = 1e-7  # rad, scipy's singularity threshold on the middle Euler angle


def _unit_xyzw(quat_xyzw: np.ndarray) -> tuple[float, float, float, float]:
    """The normalised quaternion as floats, as scipy normalises it."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=float).tolist()
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not norm > 0.0:
        raise ValueError(f"quaternion has zero norm (norm {norm})")
    return x / norm, y / norm, z / norm, w / norm


def quat_xyzw_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (x, y, z, w), normalised first:
    ``Rotation.from_quat(q).as_matrix()``."""
    x, y, z, w = _unit_xyzw(quat_xyzw)
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )


def quat_xyzw_yaw(quat_xyzw: np.ndarray) -> float:
    """Yaw [rad] of a quaternion (x, y, z, w): ``Rotation.from_quat(q).as_euler("ZYX")[0]``,
    including scipy's gimbal-lock case and its warning."""
    x, y, z, w = _unit_xyzw(quat_xyzw)
    # Intrinsic ZYX is extrinsic xyz: axes (i, j, k) = (0, 1, 2), an even permutation (sign +1).
    a, b, c, d = w - y, x + z, y + w, z - x
    half_sum, half_diff = math.atan2(b, a), math.atan2(d, c)
    middle = 2 * math.atan2(math.hypot(c, d), math.hypot(a, b))
    if abs(middle) <= _GIMBAL_EPS or abs(middle - math.pi) <= _GIMBAL_EPS:
        # Pitch at +-90 degrees: scipy's degenerate case (yaw takes the whole z rotation).
        yaw = 2 * half_sum if abs(middle) <= _GIMBAL_EPS else 2 * half_diff
        warnings.warn(
            "Gimbal lock detected. Setting third angle to zero since it is not possible to "
            "uniquely determine all angles.",
            UserWarning,
            stacklevel=2,
        )
    else:
        yaw = half_sum + half_diff
    if yaw < -math.pi:
        yaw += 2 * math.pi
    elif yaw > math.pi:
        yaw -= 2 * math.pi
    return yaw
