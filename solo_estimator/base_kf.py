"""Linear Kalman filter for base position, base velocity and stance-foot positions.

This is the MIT Cheetah estimator (Bledt et al., "MIT Cheetah 3: Design and Control of a Robust,
Dynamic Quadruped Robot", IROS 2018, and the Mini Cheetah ``LinearKFPositionVelocityEstimator``
of Cheetah-Software), which the paper's §VI ("a Kalman filter for the state of the body")
leaves unspecified. Re-derived and written for this project on ``filterpy.kalman.KalmanFilter``:

- state x (18,), world frame: base position p (3) m, base velocity v (3) m/s, foot ball-centre
  positions p_f,i (4 × 3) m, leg order FL FR HL HR;
- process: p' = p + v dt + ½ a dt², v' = v + a dt, feet constant, driven by the IMU
  acceleration a = R f_imu + g in the world frame (the control input u, matrix B);
- measurement z (28,): for each foot i, with R the base orientation (body → world), r_i the
  foot position relative to the base in base_link and ṙ_i its velocity, ω the body rate:
    z[3i:3i+3]       = R r_i                 = p_f,i − p          (4 × 3, m)
    z[12+3i:12+3i+3] = v_roll,i − R (ṙ_i + ω × r_i)   = v         (4 × 3, m/s)
    z[24+i]          = ground + foot radius            = p_f,i,z   (4, m)
  where v_roll,i = R (ω + ω_i) × (radius ẑ) is the velocity of the ball centre of a foot that
  rolls without slipping on the flat floor (ω_i the lower-leg angular velocity relative to the
  base, body frame; zero for point feet). The contact point is what stays still, not the ball
  centre: ignoring the rolling biases v by ~radius × shank rate, a few cm/s in a trot. The foot
  state is moved by trust · v_roll dt each step for the same reason.

Contact trust c_i ∈ [0, 1] (1 = firmly in stance, 0 = swing; ramps near switches) scales
covariances by ``1 + (1 − c_i) · untrusted_inflation``: the foot's process noise (so a swing
foot's state follows the kinematic position measurement instead of dragging the base) and its
velocity and height measurement noise (so a moving or lifted foot says nothing about v and z).
The relative-position measurement keeps its nominal noise, as in the Cheetah filter: it is what
re-anchors the foot state at touchdown.

Outlier gate (not in the Cheetah filter; the standard chi-square innovation test): a trusted
foot whose velocity and height measurements lie further from the prediction than
``velocity_gate`` (a squared Mahalanobis distance over its 4 rows, against S = H P Hᵀ + R) is
treated as untrusted for that update, its state variance included. A foot that slips, or one
the schedule calls stance while it is still swinging in (a late touchdown under late
commands), otherwise pulls the base velocity by metres per second for a few ticks (measured
in realtime trots: foot velocity innovations of 2–10 m/s at the tick the trust ramp reached
1, estimate spikes of 1–3 m/s, which the MPC answered at the torque limit). Once the gate
has rejected every trusted foot for ``gate_blackout_s`` of updates (summed until some foot
agrees again, across stance phases) it stands aside until one does, provided at least two
feet are trusted and they agree with each other (each pair's velocity difference within
``agreement_gate``, a 3-dof chi-square test against their two measurement noises): then it is
the prediction that is off (an unmodelled push, a corrupted estimate), and the legs are what
brings it back. A lone foot, or feet that disagree among themselves, are no evidence against
the prediction: in a realtime trot a bouncing robot had one foot left trusted (its pair partner
was found lifted), still in the air; releasing the gate for it after 50 ms took the estimate
from the truth to 6 m/s off within 40 ms, while the IMU-driven prediction alone (the
accelerometer's mean over each tick) had followed the truth within 0.05 m/s.
``gated_velocity_measurements`` counts the rejected foot updates.

Unlike the Cheetah code, B integrates the position with ½ dt², noise parameters are continuous
densities scaled by dt, and no ad-hoc shrinking of the x-y covariance is done (x, y are
unobservable and their variance grows as a random walk, as it should for odometry).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import lapack

from solo_estimator._validation import as_finite_array, as_finite_float, check_config_fields
from solo_msgs_py.robot import FOOT_RADIUS, STANDING_BASE_HEIGHT

N_FEET = 4
DIM_X = 18  # p 3, v 3, feet 4 × 3
DIM_Z = 28  # 4 × 3 relative positions, 4 × 3 velocities, 4 heights
DIM_U = 3  # world acceleration
_P = slice(0, 3)
_V = slice(3, 6)
_getrf, _getri = lapack.dgetrf, lapack.dgetri
_REL_POS_ROW = 0
_VEL_ROW = 12
_HEIGHT_ROW = 24
# Measurement rows whose noise is inflated by the trust (velocities, heights), and their foot.
_FOOT_OF_ROW = np.concatenate([np.repeat(np.arange(N_FEET), 3), np.arange(N_FEET)])
# Diagonal entries are addressed through ``matrix.flat`` with a stride of n + 1: a basic slice,
# several times cheaper per tick than the equivalent ``matrix[rows, rows]`` fancy indexing, and
# in place whatever the matrix layout. ``_INFLATED_DIAGONAL``: R[k, k] for the inflated rows.
_INFLATED_DIAGONAL = slice(_VEL_ROW * (DIM_Z + 1), None, DIM_Z + 1)


def _foot(i: int) -> slice:
    """State slice of foot i's world position."""
    return slice(6 + 3 * i, 9 + 3 * i)


# The outlier gate's states per foot: base velocity (3) and that foot's height; (4, 4).
_GATE_STATES = np.array([[3, 4, 5, 8 + 3 * i] for i in range(N_FEET)])
_GATE_DIAGONAL = (slice(None), np.arange(4), np.arange(4))  # S[:, k, k] of the (4, 4, 4) stack
# P[k, k] for the 12 foot coordinates (states 6..17), and the foot (0..3) each belongs to.
_FOOT_DIAGONAL = slice(6 * (DIM_X + 1), None, DIM_X + 1)
_FOOT_OF_STATE = np.repeat(np.arange(N_FEET), 3)
# The dt-dependent entries as flat slices: F[p_k, v_k], B[p_k, k] and B[v_k, k], k = x, y, z
# (each a diagonal of a 3 × 3 block), and the diagonal of Q.
_F_POS_VEL = slice(3, 3 * DIM_X, DIM_X + 1)
_B_POS = slice(0, 3 * DIM_U, DIM_U + 1)
_B_VEL = slice(3 * DIM_U, 6 * DIM_U, DIM_U + 1)
_Q_DIAGONAL = slice(None, None, DIM_X + 1)


def _lu_inverse(matrix: np.ndarray) -> np.ndarray:
    """Inverse of a square matrix by LAPACK LU (getrf + getri), for ``KalmanFilter.inv``.

    The same factorisation as ``np.linalg.inv`` (LU with partial pivoting), called directly:
    for the 28 × 28 innovation covariance it takes half the time, the wrapper's dispatch
    being most of ``np.linalg.inv``'s cost at this size. Raises ``np.linalg.LinAlgError`` on a
    singular matrix, as ``np.linalg.inv`` does.
    """
    lu, piv, info = _getrf(matrix)
    if info == 0:
        inverse, info = _getri(lu, piv, overwrite_lu=True)  # lu is ours: no copy
    if info != 0:
        raise np.linalg.LinAlgError(f"singular innovation covariance (LAPACK info {info})")
    return inverse


@dataclass(frozen=True)
class BaseKalmanFilterConfig:
    """Noise model and initial state of the base filter (SI units; densities are per √Hz).

    - ``accel_noise_density``: (m/s²)/√Hz, white acceleration error (IMU noise plus the
      orientation error seen through gravity); velocity process variance σ² dt.
    - ``position_noise_density``: m/√s, extra base-position random walk (model error).
    - ``foot_noise_density``: m/√s, drift of a stance foot (slip, sinking).
    - ``foot_position_noise``: m, std of the kinematic relative foot position (encoder noise,
      link lengths).
    - ``foot_velocity_noise``: m/s, std of the kinematic foot velocity (encoder velocity noise,
      gyro noise, stance-foot rolling).
    - ``foot_height_noise``: m, std of "a stance foot is on the floor" (floor flatness).
    - ``untrusted_inflation``: covariance factor 1 + (1 − trust) · this, dimensionless.
    - ``velocity_gate``: squared Mahalanobis distance (4 degrees of freedom: velocity and
      height) beyond which a trusted foot's measurements are treated as untrusted for that
      update; the default 18.47 is the chi-square 99.9 % quantile; ``inf`` turns the gate off.
    - ``gate_blackout_s``: s of updates in which every trusted foot was rejected, after
      which the measurements are taken as they are until one agrees (the prediction is off),
      if two or more feet are trusted and they agree with each other.
    - ``agreement_gate``: squared velocity difference of two trusted feet over the sum of their
      measurement variances (3 degrees of freedom) beyond which they disagree; the default
      16.27 is the chi-square 99.9 % quantile.
    - ``initial_height``: m, base height used by ``BaseKalmanFilter()`` before any reset.
    - ``foot_radius``: m, foot ball radius (ball centre above the contact point).
    - ``ground_height``: m, floor height in the odom frame.
    - ``initial_position_std`` m, ``initial_velocity_std`` m/s, ``initial_foot_std`` m:
      std of the state after ``reset``.
    """

    accel_noise_density: float = 0.3
    position_noise_density: float = 0.002
    foot_noise_density: float = 0.002
    foot_position_noise: float = 0.003
    foot_velocity_noise: float = 0.05
    foot_height_noise: float = 0.003
    untrusted_inflation: float = 1e6
    velocity_gate: float = 18.47
    gate_blackout_s: float = 0.05
    agreement_gate: float = 16.27
    initial_height: float = STANDING_BASE_HEIGHT
    foot_radius: float = FOOT_RADIUS
    ground_height: float = 0.0
    initial_position_std: float = 0.01
    initial_velocity_std: float = 0.1
    initial_foot_std: float = 0.01

    def __post_init__(self) -> None:
        check_config_fields(
            self,
            positive=(
                "accel_noise_density",
                "position_noise_density",
                "foot_noise_density",
                "foot_position_noise",
                "foot_velocity_noise",
                "foot_height_noise",
                "untrusted_inflation",
                "gate_blackout_s",
                "agreement_gate",
                "initial_height",
                "initial_position_std",
                "initial_velocity_std",
                "initial_foot_std",
            ),
            nonneg=("foot_radius",),
        )
        as_finite_float(self.ground_height, "ground_height")
        gate = self.velocity_gate
        if isinstance(gate, bool) or not isinstance(gate, (int, float)) or not gate > 0.0:
            raise ValueError(f"velocity_gate must be > 0 (inf: no gate), got {gate!r}")


class BaseKalmanFilter:
    """The 18-state linear KF above; call ``predict`` then ``update`` once per sample."""

    def __init__(self, config: BaseKalmanFilterConfig | None = None) -> None:
        self.config = config or BaseKalmanFilterConfig()
        self._kf = KalmanFilter(dim_x=DIM_X, dim_z=DIM_Z, dim_u=DIM_U)
        # filterpy's documented hook for the innovation-covariance inverse; see _lu_inverse.
        self._kf.inv = _lu_inverse
        self._H = self._measurement_matrix()
        self._last_dt = 0.0
        self._F = np.eye(DIM_X)
        self._B = np.zeros((DIM_X, DIM_U))
        self._Q = np.zeros((DIM_X, DIM_X))
        self._model_dt = 0.0  # s, dt of the cached F, B, Q (0: none yet)
        cfg = self.config
        # Process noise densities squared per state (diag Q = these × dt).
        self._noise_density_sq = np.concatenate(
            [
                np.full(3, cfg.position_noise_density**2),
                np.full(3, cfg.accel_noise_density**2),
                np.full(3 * N_FEET, cfg.foot_noise_density**2),
            ]
        )
        # Measurement buffers reused every update: z (28, 1) and the diagonal R (28, 28). The
        # height measurement and the relative-position noise are constant; update() rewrites
        # the other rows (filterpy copies z and only reads R), through the (4, 3) views below.
        self._z = np.zeros((DIM_Z, 1))
        self._z[_HEIGHT_ROW:, 0] = cfg.ground_height + cfg.foot_radius
        self._z_rel_pos = self._z[_REL_POS_ROW:_VEL_ROW, 0].reshape(N_FEET, 3)
        self._z_vel = self._z[_VEL_ROW:_HEIGHT_ROW, 0].reshape(N_FEET, 3)
        self._R = np.diag(np.full(DIM_Z, cfg.foot_position_noise**2))
        # (ρ, −ρ): the rolling-ball velocity ρ (ω_y, −ω_x) is ω[:, 1::-1] times these.
        self._roll_factors = np.array([cfg.foot_radius, -cfg.foot_radius])
        # Nominal (trusted) variances of the inflated rows: velocities, then heights.
        self._nominal_var = np.concatenate(
            [
                np.full(3 * N_FEET, cfg.foot_velocity_noise**2),
                np.full(N_FEET, cfg.foot_height_noise**2),
            ]
        )
        # The gate's measurement variances per foot: velocity (3), then height.
        self._gate_noise = np.array([cfg.foot_velocity_noise**2] * 3 + [cfg.foot_height_noise**2])
        self.gated_velocity_measurements = 0  # foot updates the outlier gate rejected
        self._rejected_s = 0.0  # s of updates in which the gate rejected every trusted foot
        # Until reset() is called: standing at the origin, feet straight under the base.
        self.reset(
            np.array([0.0, 0.0, self.config.initial_height]),
            np.tile([0.0, 0.0, self.config.ground_height + self.config.foot_radius], (4, 1)),
        )

    @staticmethod
    def _measurement_matrix() -> np.ndarray:
        h = np.zeros((DIM_Z, DIM_X))
        eye = np.eye(3)
        for i in range(N_FEET):
            rows = slice(_REL_POS_ROW + 3 * i, _REL_POS_ROW + 3 * i + 3)
            h[rows, _P] = -eye
            h[rows, _foot(i)] = eye
            h[_VEL_ROW + 3 * i : _VEL_ROW + 3 * i + 3, _V] = eye
            h[_HEIGHT_ROW + i, _foot(i).start + 2] = 1.0
        return h

    def reset(self, base_position: np.ndarray, foot_positions_world: np.ndarray) -> None:
        """Restart at ``base_position`` (3,) m world, at rest, feet at (4, 3) m world."""
        base_position = as_finite_array(base_position, "base_position", (3,))
        feet = as_finite_array(foot_positions_world, "foot_positions_world", (N_FEET, 3))
        cfg = self.config
        x = np.zeros(DIM_X)
        x[_P] = base_position
        x[6:] = feet.ravel()
        self._kf.x = x.reshape(DIM_X, 1)
        std = np.concatenate(
            [
                np.full(3, cfg.initial_position_std),
                np.full(3, cfg.initial_velocity_std),
                np.full(3 * N_FEET, cfg.initial_foot_std),
            ]
        )
        self._kf.P = np.diag(std**2)
        self._last_dt = 0.0
        self._rejected_s = 0.0

    def predict(self, dt: float, accel_world: np.ndarray) -> None:
        """Propagate by ``dt`` s > 0 with the base acceleration ``accel_world`` (3,) m/s²,
        world frame, gravity included (a = R f_imu + g)."""
        dt = as_finite_float(dt, "dt")
        if dt <= 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self._predict(dt, as_finite_array(accel_world, "accel_world", (3,)))

    def _predict(self, dt: float, accel_world: np.ndarray) -> None:
        """``predict`` on validated inputs (``StateEstimator.step`` checks them once)."""
        if dt != self._model_dt:
            self._set_process_model(dt)
        self._kf.predict(u=accel_world.reshape(DIM_U, 1), B=self._B, F=self._F, Q=self._Q)
        self._last_dt = dt

    def _set_process_model(self, dt: float) -> None:
        """Write the dt-dependent entries of the cached F, B and Q for a step of ``dt`` s.

        The matrices are allocated once; only these entries depend on dt (the sample period
        jitters in the last bits, so caching by value would rebuild them every tick anyway).
        filterpy only reads F, B and Q.
        """
        self._F.flat[_F_POS_VEL] = dt
        self._B.flat[_B_POS] = 0.5 * dt**2
        self._B.flat[_B_VEL] = dt
        self._Q.flat[_Q_DIAGONAL] = self._noise_density_sq * dt
        self._model_dt = dt

    def update(
        self,
        rotation: np.ndarray,
        foot_pos_body: np.ndarray,
        foot_vel_body: np.ndarray,
        omega_body: np.ndarray,
        contact_trust: np.ndarray,
        foot_omega_body: np.ndarray | None = None,
    ) -> None:
        """Correct with leg kinematics.

        ``rotation`` (3, 3) base orientation, body → world; ``foot_pos_body`` (4, 3) m foot ball
        centres relative to the base in base_link; ``foot_vel_body`` (4, 3) m/s their velocity
        relative to the base in base_link; ``omega_body`` (3,) rad/s base angular velocity in
        base_link; ``contact_trust`` (4,) in [0, 1]; ``foot_omega_body`` (4, 3) rad/s lower-leg
        angular velocity relative to the base in base_link, for the rolling-ball model (None:
        the ball centre of a stance foot is taken as fixed).
        """
        rot = as_finite_array(rotation, "rotation", (3, 3))
        r = as_finite_array(foot_pos_body, "foot_pos_body", (N_FEET, 3))
        dr = as_finite_array(foot_vel_body, "foot_vel_body", (N_FEET, 3))
        omega = as_finite_array(omega_body, "omega_body", (3,))
        trust = as_finite_array(contact_trust, "contact_trust", (N_FEET,))
        if np.any((trust < 0.0) | (trust > 1.0)):
            raise ValueError(f"contact_trust must lie in [0, 1], got {trust}")
        w_feet = None
        if foot_omega_body is not None:
            w_feet = as_finite_array(foot_omega_body, "foot_omega_body", (N_FEET, 3))
        self._update(rot, r, dr, omega, trust, w_feet)

    def _update(
        self,
        rot: np.ndarray,
        r: np.ndarray,
        dr: np.ndarray,
        omega: np.ndarray,
        trust: np.ndarray,
        w_feet: np.ndarray | None,
    ) -> None:
        """``update`` on validated float arrays (``StateEstimator.step`` checks them once)."""
        cfg = self.config
        # Per-foot covariance inflation, in Python floats (the same operations as the (4,)-array
        # expression 1 + (1 − trust) · inflation; four values do not repay numpy's dispatch).
        k = cfg.untrusted_inflation
        inflation = [1.0 + (1.0 - c) * k for c in trust.tolist()]
        # ω × r_i for the four feet as r @ [ω]ₓᵀ (one product instead of np.cross).
        wx, wy, wz = omega.tolist()
        skew_t = np.array([[0.0, wz, -wy], [-wz, 0.0, wx], [wy, -wx, 0.0]])
        vel = (dr + r @ skew_t) @ rot.T  # (4, 3) world-frame foot velocity rel. to the base
        if w_feet is not None:
            # v_roll = (ω_leg,world) × (0, 0, ρ) = ρ (ω_y, −ω_x, 0): the contact → centre offset
            # is vertical in the world, so the cross product is two scaled components.
            w_world = (w_feet + omega) @ rot.T
            v_roll = np.zeros((N_FEET, 3))
            v_roll[:, :2] = w_world[:, 1::-1] * self._roll_factors
            # A rolling stance foot's centre moves with the ball: a known motion of its state.
            self._kf.x[6:, 0] += (trust[:, None] * v_roll * self._last_dt).ravel()
            np.subtract(v_roll, vel, out=self._z_vel)
        else:
            np.negative(vel, out=self._z_vel)
        np.matmul(r, rot.T, out=self._z_rel_pos)

        if cfg.velocity_gate < np.inf:
            # First: a foot the gate rejects is untrusted in every respect below, its state
            # variance included (anchored, its sliding would drag the base through p_f - p).
            self._gate_velocities(inflation)
        # A foot that is not (yet, still) firmly in stance may move: grow its state variance.
        # Done here rather than in predict() because the trust arrives with the measurement;
        # F is the identity on the feet, so adding it after the prediction is the same. The
        # increment is a multiple of the identity per foot: only diagonal entries change.
        foot_var = cfg.foot_noise_density**2
        extra_foot_var = np.array([(f - 1.0) * foot_var * self._last_dt for f in inflation])
        self._kf.P.flat[_FOOT_DIAGONAL] += extra_foot_var[_FOOT_OF_STATE]

        # R is diagonal and only its velocity and height entries depend on the trust: rewrite
        # those in place, inflation of the row's foot times the row's nominal variance.
        self._R.flat[_INFLATED_DIAGONAL] = np.array(inflation)[_FOOT_OF_ROW] * self._nominal_var
        self._kf.update(self._z, R=self._R, H=self._H)

    def _gate_velocities(self, inflation: list[float]) -> None:
        """Chi-square test of each trusted foot's velocity and height innovation (see the
        module docstring); a rejected foot gets the untrusted inflation in ``inflation``."""
        cfg = self.config
        trusted = [i for i, f in enumerate(inflation) if f < 2.0]  # trust above 1 - 1/k
        if not trusted:
            return
        x = self._kf.x[:, 0]
        # All four feet at once (a stacked 4 × 4 solve costs less than a loop over the trusted).
        s = self._kf.P[_GATE_STATES[:, :, None], _GATE_STATES[:, None, :]]  # (4, 4, 4)
        s[_GATE_DIAGONAL] += np.outer(inflation, self._gate_noise)
        y = np.empty((N_FEET, 4))
        y[:, :3] = self._z_vel - x[_V]  # the velocity rows measure v
        y[:, 3] = self._z[_HEIGHT_ROW:, 0] - x[_GATE_STATES[:, 3]]
        distance = np.einsum("ni,ni->n", y, np.linalg.solve(s, y[:, :, None])[:, :, 0])
        failed = [i for i in trusted if distance[i] > cfg.velocity_gate]
        if len(failed) < len(trusted):
            self._rejected_s = 0.0  # a foot agrees with the prediction: it holds
        else:
            # No trusted foot agrees. Past gate_blackout_s of such updates (summed over the
            # stance phases in between), if the legs agree among themselves, it is the
            # prediction that is off: believe the legs.
            self._rejected_s += self._last_dt
            if self._rejected_s > cfg.gate_blackout_s + 1e-9 and self._feet_agree(
                trusted, inflation
            ):
                return
        for i in failed:
            inflation[i] = 1.0 + cfg.untrusted_inflation
        self.gated_velocity_measurements += len(failed)

    def _feet_agree(self, feet: list[int], inflation: list[float]) -> bool:
        """Whether there are two or more ``feet`` and every pair measures the same base
        velocity within ``agreement_gate`` (the estimate cancels out of the difference)."""
        if len(feet) < 2:
            return False
        vel_var = self.config.foot_velocity_noise**2
        for k, i in enumerate(feet):
            for j in feet[k + 1 :]:
                d = self._z_vel[i] - self._z_vel[j]
                if float(d @ d) > self.config.agreement_gate * vel_var * (
                    inflation[i] + inflation[j]
                ):
                    return False
        return True

    @property
    def state(self) -> np.ndarray:
        """Copy of x (18,): p (3) m, v (3) m/s, feet (4 × 3) m, world frame."""
        return self._kf.x.ravel().copy()

    @property
    def position(self) -> np.ndarray:
        """Base position (3,) m, world (odom) frame."""
        return self._kf.x[_P, 0].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Base linear velocity (3,) m/s, world frame."""
        return self._kf.x[_V, 0].copy()

    @property
    def foot_positions(self) -> np.ndarray:
        """Foot ball-centre positions (4, 3) m, world frame."""
        return self._kf.x[6:, 0].reshape(N_FEET, 3).copy()

    @property
    def variances(self) -> np.ndarray:
        """Copy of the diagonal of P (18,), units of the state squared."""
        return self._kf.P.diagonal().copy()

    @property
    def covariance(self) -> np.ndarray:
        """Copy of P (18, 18), units of the state squared."""
        return self._kf.P.copy()
