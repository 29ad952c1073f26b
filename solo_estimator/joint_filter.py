"""Per-joint Kalman filter on (q, q̇) from the encoders (paper §VI: "Kalman filter for the
state estimation of joints").

Model per joint: constant velocity driven by white acceleration of density
``acceleration_noise_density`` ((rad/s²)/√Hz); measurements q (std ``position_noise`` rad) and
q̇ (std ``velocity_noise`` rad/s). All 12 joints share the model and the noise, so their
covariances evolve identically whatever the data: one 2 × 2 covariance is propagated and the
twelve states are updated together (exactly the same as 12 separate filters, 12× cheaper).

Measured in ``tests/unit/solo_estimator/test_joint_filter.py`` (1 kHz, encoder noise 1e-3 rad
and 0.05 rad/s, trot-like motion, period 0.3 s): velocity RMSE 0.0495-0.0504 rad/s filtered vs
0.0504 raw at densities 10-100, worse (0.066) at 3 (it lags the accelerations); position RMSE
0.2-0.6 mrad vs 1.0 raw, no measurable lag. It does not help the velocity, so
``StateEstimatorConfig.use_joint_filter`` is False by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from solo_estimator._validation import as_finite_array, as_finite_float, check_config_fields
from solo_msgs_py.robot import N_JOINTS


@dataclass(frozen=True)
class JointFilterConfig:
    """``acceleration_noise_density`` (rad/s²)/√Hz: how fast q̇ may change unannounced;
    ``position_noise`` rad and ``velocity_noise`` rad/s: encoder noise std per sample."""

    acceleration_noise_density: float = 30.0
    position_noise: float = 1e-3
    velocity_noise: float = 0.05

    def __post_init__(self) -> None:
        check_config_fields(
            self,
            positive=("acceleration_noise_density", "position_noise", "velocity_noise"),
            nonneg=(),
        )


class JointState(NamedTuple):
    """``positions`` (12,) rad and ``velocities`` (12,) rad/s, joint order."""

    positions: np.ndarray
    velocities: np.ndarray


class JointKalmanFilter:
    """Twelve constant-velocity KFs on (q, q̇) sharing one covariance."""

    def __init__(self, config: JointFilterConfig | None = None) -> None:
        self.config = config or JointFilterConfig()
        self._x = np.zeros((2, N_JOINTS))  # rows: q rad, q̇ rad/s
        self._p = np.eye(2)
        self._r = np.diag([self.config.position_noise**2, self.config.velocity_noise**2])

    def reset(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Start at the measurement ``q`` (12,) rad, ``dq`` (12,) rad/s with its noise."""
        self._x = np.vstack(
            [
                as_finite_array(q, "q", (N_JOINTS,)),
                as_finite_array(dq, "dq", (N_JOINTS,)),
            ]
        )
        self._p = self._r.copy()

    def step(self, dt: float, q: np.ndarray, dq: np.ndarray) -> JointState:
        """Predict by ``dt`` s, correct with ``q`` (12,) rad and ``dq`` (12,) rad/s."""
        dt = as_finite_float(dt, "dt")
        if dt <= 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        z = np.vstack(
            [as_finite_array(q, "q", (N_JOINTS,)), as_finite_array(dq, "dq", (N_JOINTS,))]
        )
        f = np.array([[1.0, dt], [0.0, 1.0]])
        qa = self.config.acceleration_noise_density**2
        # Discretised white-acceleration noise of the constant-velocity model.
        q_proc = qa * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
        x_pred = f @ self._x
        p_pred = f @ self._p @ f.T + q_proc
        # H = I: both q and q̇ are measured.
        gain = p_pred @ np.linalg.inv(p_pred + self._r)
        self._x = x_pred + gain @ (z - x_pred)
        i_k = np.eye(2) - gain
        self._p = i_k @ p_pred @ i_k.T + gain @ self._r @ gain.T  # Joseph form
        return self.current()

    def current(self) -> JointState:
        """The present estimate."""
        return JointState(self._x[0].copy(), self._x[1].copy())
