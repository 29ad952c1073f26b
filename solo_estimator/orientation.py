"""Base orientation from the IMU: a complementary (Mahony-type) filter on SO(3).

The simulated IMU gives a noisy orientation quaternion (``world`` from ``base_link``, xyzw),
the body angular velocity (gyro, ``base_link``, rad/s) and the specific force (``base_link``,
m/s²). The gyro is integrated for the fast motion (it has no lag) and the estimate is pulled
toward the IMU quaternion with time constant ``correction_time_constant_s``, which averages its
white noise away; a slow integral term estimates a constant gyro bias. Between the pull and the
integration the orientation error under noise is a fraction of the raw quaternion's
(see ``tests/unit/solo_estimator/test_orientation.py``).

All quaternions here are ``[x, y, z, w]`` (ROS order), unit norm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

_SMALL_ANGLE = 1e-9  # rad, below this exp/log use the first-order series


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of two xyzw quaternions (4,)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit xyzw quaternion (4,)."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def quat_exp(rotvec: np.ndarray) -> np.ndarray:
    """Unit xyzw quaternion (4,) of the rotation vector ``rotvec`` (3,) rad."""
    angle = float(np.linalg.norm(rotvec))
    if angle < _SMALL_ANGLE:
        q = np.append(0.5 * rotvec, 1.0)
        return q / np.linalg.norm(q)
    axis = rotvec / angle
    return np.append(math.sin(0.5 * angle) * axis, math.cos(0.5 * angle))


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) rad of the unit xyzw quaternion ``q``, angle in [0, π]."""
    if q[3] < 0.0:  # q and -q are the same rotation: take the short way
        q = -q
    vec_norm = float(np.linalg.norm(q[:3]))
    if vec_norm < _SMALL_ANGLE:
        return 2.0 * q[:3]
    angle = 2.0 * math.atan2(vec_norm, q[3])
    return q[:3] * (angle / vec_norm)


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """``quat_multiply`` on float 4-tuples."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _qexp(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """``quat_exp`` of the rotation vector (x, y, z) rad, as a float 4-tuple."""
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < _SMALL_ANGLE:
        hx, hy, hz = 0.5 * x, 0.5 * y, 0.5 * z
        norm = math.sqrt(hx * hx + hy * hy + hz * hz + 1.0)
        return hx / norm, hy / norm, hz / norm, 1.0 / norm
    k = math.sin(0.5 * angle) / angle
    return x * k, y * k, z * k, math.cos(0.5 * angle)


def _qlog(q: tuple[float, ...]) -> tuple[float, float, float]:
    """``quat_log`` of a unit float 4-tuple, rotation vector in rad."""
    x, y, z, w = q
    if w < 0.0:  # q and -q are the same rotation: take the short way
        x, y, z, w = -x, -y, -z, -w
    vec_norm = math.sqrt(x * x + y * y + z * z)
    if vec_norm < _SMALL_ANGLE:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(vec_norm, w) / vec_norm
    return x * k, y * k, z * k


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of the unit xyzw quaternion ``q`` (maps body to world)."""
    # Python floats: cheaper scalar arithmetic
    return _rotation_matrix(*np.asarray(q, dtype=float).tolist())


def _rotation_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """``quat_to_matrix`` of the unit quaternion (x, y, z, w) given as floats."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class OrientationFilterConfig:
    """Gains of the orientation filter.

    ``correction_time_constant_s``: s, time constant of the pull toward the IMU quaternion
    (longer averages more quaternion noise, trusts the gyro for longer).
    ``gyro_bias_time_constant_s``: s, time scale of the gyro bias estimate (≫ correction).
    ``estimate_gyro_bias``: estimate a constant gyro bias from the quaternion residual.
    ``max_gyro_bias_rad_s``: rad/s, clamp of each bias component.
    ``gyro_lowpass_cutoff_hz``: Hz, first-order low-pass of the reported angular velocity;
    0 reports the bias-corrected gyro unfiltered (no lag).
    """

    correction_time_constant_s: float = 0.1
    gyro_bias_time_constant_s: float = 10.0
    estimate_gyro_bias: bool = True
    max_gyro_bias_rad_s: float = 0.2
    gyro_lowpass_cutoff_hz: float = 0.0

    def __post_init__(self) -> None:
        for name in ("correction_time_constant_s", "gyro_bias_time_constant_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if self.gyro_bias_time_constant_s <= self.correction_time_constant_s:
            raise ValueError(
                "gyro_bias_time_constant_s must exceed correction_time_constant_s, got "
                f"{self.gyro_bias_time_constant_s} <= {self.correction_time_constant_s}"
            )
        if not (math.isfinite(self.max_gyro_bias_rad_s) and self.max_gyro_bias_rad_s >= 0.0):
            raise ValueError(
                f"max_gyro_bias_rad_s must be finite and >= 0, got {self.max_gyro_bias_rad_s}"
            )
        if not (math.isfinite(self.gyro_lowpass_cutoff_hz) and self.gyro_lowpass_cutoff_hz >= 0):
            raise ValueError(
                f"gyro_lowpass_cutoff_hz must be finite and >= 0, got {self.gyro_lowpass_cutoff_hz}"
            )


class OrientationEstimate(NamedTuple):
    """``quaternion_xyzw`` (4,) world from base_link; ``rotation`` (3, 3) the same as a matrix
    (body → world); ``angular_velocity_body`` (3,) rad/s in base_link, bias removed;
    ``gyro_bias`` (3,) rad/s in base_link."""

    quaternion_xyzw: np.ndarray
    rotation: np.ndarray
    angular_velocity_body: np.ndarray
    gyro_bias: np.ndarray


class OrientationFilter:
    """Complementary filter: gyro integration corrected toward the IMU quaternion.

    Per step of length dt: predict ``q⁻ = q ⊗ exp((ω̄_gyro − b) dt)`` (ω̄ the mean of this and
    the previous gyro sample); residual
    ``e = log(q⁻⁻¹ ⊗ q_imu)`` (body frame, rad); correct ``q = q⁻ ⊗ exp(dt/τ_c · e)``;
    bias ``b ← b − dt/(τ_c τ_b) · e`` (a gyro reading high makes the estimate run ahead,
    e < 0, so b grows). Inputs are validated by the caller (``StateEstimator``).
    """

    def __init__(self, config: OrientationFilterConfig | None = None) -> None:
        self.config = config or OrientationFilterConfig()
        self._q = np.array([0.0, 0.0, 0.0, 1.0])
        self._bias = np.zeros(3)
        self._omega_filtered = np.zeros(3)
        self._gyro_prev = np.zeros(3)  # rad/s, previous raw gyro sample

    def reset(self, imu_quat_xyzw: np.ndarray, gyro_body: np.ndarray | None = None) -> None:
        """Start from the IMU quaternion (4,) xyzw, zero bias; ``gyro_body`` (3,) rad/s seeds
        the angular-velocity low-pass."""
        self._q = np.asarray(imu_quat_xyzw, dtype=float) / np.linalg.norm(imu_quat_xyzw)
        self._bias = np.zeros(3)
        self._omega_filtered = np.zeros(3) if gyro_body is None else np.array(gyro_body, float)
        self._gyro_prev = self._omega_filtered.copy()

    def update(
        self, dt: float, imu_quat_xyzw: np.ndarray, gyro_body: np.ndarray
    ) -> OrientationEstimate:
        """Advance by ``dt`` s with the IMU quaternion (4,) xyzw and gyro (3,) rad/s body."""
        # The quaternion algebra runs on Python floats (``_q*`` helpers, the same formulas as
        # the public ``quat_*`` functions): a dozen (4,)-array operations per tick cost far
        # more in numpy dispatch than in arithmetic.
        cfg = self.config
        gx, gy, gz = np.asarray(gyro_body, dtype=float).tolist()
        bx, by, bz = self._bias.tolist()
        px, py, pz = self._gyro_prev.tolist()
        omega = np.array([gx - bx, gy - by, gz - bz])  # old bias, rad/s
        self._gyro_prev = np.array([gx, gy, gz])
        # Trapezoidal rule over [t - dt, t]: the mean of the two gyro samples is second-order
        # accurate, the latest sample alone lags by dt/2 (a few mrad at trot roll rates).
        step = _qexp(
            (0.5 * (gx + px) - bx) * dt, (0.5 * (gy + py) - by) * dt, (0.5 * (gz + pz) - bz) * dt
        )
        q_pred = _qmul(tuple(self._q.tolist()), step)
        mx, my, mz, mw = np.asarray(imu_quat_xyzw, dtype=float).tolist()
        m_norm = math.sqrt(mx * mx + my * my + mz * mz + mw * mw)
        q_meas = (mx / m_norm, my / m_norm, mz / m_norm, mw / m_norm)
        qx, qy, qz, qw = q_pred
        ex, ey, ez = _qlog(_qmul((-qx, -qy, -qz, qw), q_meas))  # residual, rad
        gain = min(1.0, dt / cfg.correction_time_constant_s)
        nx, ny, nz, nw = _qmul(q_pred, _qexp(gain * ex, gain * ey, gain * ez))
        n_norm = math.sqrt(nx * nx + ny * ny + nz * nz + nw * nw)
        q_new = (nx / n_norm, ny / n_norm, nz / n_norm, nw / n_norm)
        self._q = np.array(q_new)
        if cfg.estimate_gyro_bias:
            bias_gain = dt / (cfg.correction_time_constant_s * cfg.gyro_bias_time_constant_s)
            limit = cfg.max_gyro_bias_rad_s
            self._bias = np.array(
                [
                    min(max(bx - bias_gain * ex, -limit), limit),
                    min(max(by - bias_gain * ey, -limit), limit),
                    min(max(bz - bias_gain * ez, -limit), limit),
                ]
            )
        if cfg.gyro_lowpass_cutoff_hz > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.gyro_lowpass_cutoff_hz * dt)
            self._omega_filtered = self._omega_filtered + alpha * (omega - self._omega_filtered)
        else:
            self._omega_filtered = omega
        # current(), with the rotation matrix from the floats at hand.
        rotation = _rotation_matrix(*q_new)
        return OrientationEstimate(
            self._q.copy(), rotation, self._omega_filtered.copy(), self._bias.copy()
        )

    def current(self) -> OrientationEstimate:
        """The present estimate, without advancing."""
        return OrientationEstimate(
            self._q.copy(),
            quat_to_matrix(self._q),
            self._omega_filtered.copy(),
            self._bias.copy(),
        )
