"""Per-tick arithmetic of the gait node (``solo_gait.node``), free of ROS imports.

Each function computes what the node computed before with general-purpose library calls, with
the same floating-point operations in the same order, so the results are identical; they exist
because at 500 Hz those calls' overhead (a scipy ``Rotation`` built for one quaternion, the
per-leg validation and small arrays of ``solo_swing.kinematics.all_foot_positions``) was a
large part of the node's tick. ``tests/unit/solo_gait/test_node_math.py`` checks the identity.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from solo_swing.kinematics import (
    LATERAL_OFFSET,
    SHANK_LENGTH,
    THIGH_LENGTH,
    check_vector,
    hip_position,
    leg_signs,
)

N_LEGS = 4
_HIPS = np.array([hip_position(i) for i in range(N_LEGS)])  # (4, 3) m, HAA origins, base_link
_LATERAL = tuple(leg_signs(i)[1] * LATERAL_OFFSET for i in range(N_LEGS))  # m, sy d per leg
_GIMBAL_EPS = 1e-7  # rad, scipy's singularity threshold on the middle Euler angle


def rotation_and_yaw(quat_xyzw: np.ndarray) -> tuple[np.ndarray, float]:
    """(3, 3) rotation matrix and yaw [rad] of an xyzw quaternion (any non-zero norm).

    The values of ``Rotation.from_quat(q).as_matrix()`` and ``.as_euler("ZYX")[0]`` (scipy's
    normalisation, matrix formula and Euler-angle algorithm, including its gimbal-lock case and
    warning), for one quaternion without building a ``Rotation``.
    """
    x, y, z, w = np.asarray(quat_xyzw, dtype=float).tolist()
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm == 0.0:
        raise ValueError("Found zero norm quaternions in `quat`.")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    matrix = np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )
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
    return matrix, yaw


def foot_positions_base(q12: np.ndarray) -> np.ndarray:
    """(4, 3) foot ball centres in base_link [m] for the 12 joint angles [rad]: the values of
    ``solo_swing.kinematics.all_foot_positions``, evaluated for the four legs at once.

    Per leg ``p = hip + Rx(q1) u`` with ``u`` the sagittal chain (see ``solo_swing.kinematics``):
    ``u`` in Python floats with the same operations, the four ``Rx(q1) u`` as one stacked
    (4, 3, 3) @ (4, 3, 1) product, which numpy evaluates as the four separate products.
    """
    q = check_vector("q12", q12, 12).tolist()
    rotations: list[float] = []  # row-major Rx(q1) per leg
    sagittal: list[float] = []  # u per leg
    for leg in range(N_LEGS):
        q1, q2, q3 = q[3 * leg : 3 * leg + 3]
        c1, s1 = math.cos(q1), math.sin(q1)
        rotations += (1.0, 0.0, 0.0, 0.0, c1, -s1, 0.0, s1, c1)
        s2, c2 = math.sin(q2), math.cos(q2)
        s23, c23 = math.sin(q2 + q3), math.cos(q2 + q3)
        sagittal += (
            -THIGH_LENGTH * s2 - SHANK_LENGTH * s23,
            _LATERAL[leg],
            -THIGH_LENGTH * c2 - SHANK_LENGTH * c23,
        )
    rotated = np.array(rotations).reshape(N_LEGS, 3, 3) @ np.array(sagittal).reshape(N_LEGS, 3, 1)
    return _HIPS + rotated[:, :, 0]
