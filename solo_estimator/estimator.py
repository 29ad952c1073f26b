"""State estimator facade: joints, base orientation, base position and velocity.

One call per sensor sample, ``StateEstimator.step``, runs

1. the joint stage: raw encoders, or the per-joint KF of ``joint_filter`` when
   ``use_joint_filter`` (the paper's joint KF, §VI; off by default, it does not help at the
   sim's noise levels, see ``joint_filter``);
2. ``orientation.OrientationFilter``: gyro integration corrected toward the IMU quaternion;
3. leg kinematics relative to the base (pinocchio, ``kinematics``);
4. ``base_kf.BaseKalmanFilter``: the MIT Cheetah linear KF (Bledt et al. 2018) on base
   position, velocity and foot positions, driven by the IMU acceleration and corrected by
   stance-leg kinematics weighted with the contact trust.

``StateEstimator.propagate`` runs stages 2 and 4's prediction alone, for the IMU sample of a
tick whose joint sample is missing (a realtime node that fell behind).

Frames: ``odom`` starts equal to ``world`` (z up, floor at z = 0), so the position's z is the
base height above the floor; ``base_link`` x forward, y left, z up. SI units.

Input checking: a NaN/inf or a wrongly shaped array raises ``ValueError`` naming the argument;
a well-formed but implausible sample (time step, acceleration, rate, joint speed, quaternion
norm) raises ``SensorRejected`` with the reason and leaves every filter unchanged, so that a
caller can log it and keep publishing the last estimate. A time gap longer than ``max_dt_s``
is rejected too: the caller then re-initialises with ``reset``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from solo_estimator._validation import (
    as_finite_array,
    as_finite_arrays,
    as_finite_float,
    check_config_fields,
)
from solo_estimator.base_kf import N_FEET, BaseKalmanFilter, BaseKalmanFilterConfig
from solo_estimator.joint_filter import JointFilterConfig, JointKalmanFilter
from solo_estimator.kinematics import LegKinematics
from solo_estimator.orientation import OrientationFilter, OrientationFilterConfig
from solo_msgs_py.robot import GRAVITY, JOINT_VELOCITY_LIMIT, N_JOINTS

GRAVITY_WORLD = np.array([0.0, 0.0, -GRAVITY])  # m/s², world frame
_NO_ACCELERATION = np.zeros(3)  # m/s², world: the velocity is carried over a gap's remainder
DEFAULT_TRUST_WINDOW = 0.2  # fraction of the stance phase over which trust ramps 0 ↔ 1
MIN_STANCE_TRUST = 0.5  # trust above which a foot counts as a stance foot for ``status``


class SensorRejected(ValueError):
    """A well-formed but implausible sensor sample; ``field`` names the input, ``reason``
    says why. The estimator state is unchanged."""

    def __init__(self, field_name: str, reason: str) -> None:
        super().__init__(f"{field_name} rejected: {reason}")
        self.field = field_name
        self.reason = reason


class EstimateStatus(str, enum.Enum):
    """``INITIALISED``: first estimate after a reset; ``OK``: at least one foot trusted in
    stance; ``NO_CONTACT``: no trusted stance foot, position and velocity integrate the IMU
    only (they drift until a foot lands)."""

    INITIALISED = "initialised"
    OK = "ok"
    NO_CONTACT = "no_contact"


@dataclass(frozen=True)
class StateEstimatorConfig:
    """Configuration of the whole estimator.

    ``base``, ``orientation``, ``joint_filter``: the stage configs. ``use_joint_filter``: run
    the joint KF (False: raw encoders). ``rolling_feet``: stance feet are balls rolling on the
    floor (the ball centre moves with the shank rotation), else point feet. Plausibility
    limits of a sample:
    ``max_dt_s`` s (time step; dt must also be > 0), ``max_accel_m_s2`` m/s² (|specific
    force|), ``max_gyro_rad_s`` rad/s (|gyro|), ``max_joint_velocity_rad_s`` rad/s (each
    |q̇|), ``max_quat_norm_error`` (| |q| − 1 | of the IMU quaternion, dimensionless).
    ``max_accel_m_s2`` is the ±16 g range of the VectorNav VN-100 IMU of Solo-12 (with a
    margin): foot impacts reach 13 g in simulation, and a rejected sample stalls the graph.

    ``lifted_foot_height`` m: a foot the schedule calls stance but whose kinematic height (in
    the world frame, from the orientation and the encoders alone) is more than this above the
    lowest foot is not on the flat floor, so its trust is set to 0. The plan says where the
    feet should be, not where they are: when a controller is down (the driver's watchdog holds
    the legs) or a foot lands late, trusting a lifted foot's "on the floor" measurement would
    pull the base estimate down by the foot's height (seen: 5 cm in one tick, 0.2 m within
    0.3 s after a stance-node kill while trotting).

    ``accel_hold_s`` s: the longest a specific-force sample is integrated for. An IMU sample is
    the mean over its own tick (a delta-velocity output), so over a longer step (a realtime
    estimator that fell behind and skipped ticks) the prediction integrates it for this long
    and carries the velocity unchanged for the rest, with the process noise of the whole step,
    so the leg kinematics correct what the skipped ticks did. (A realtime node now integrates
    the IMU samples of the ticks it skipped, ``propagate``; the hold is for IMU samples that
    never came.) Holding one sample over a whole
    90 ms stall put the velocity estimate 1.3 m/s off vertically in a realtime soak, and the
    outlier gate then refused the legs: the height estimate sank 7 cm in 90 ms, the gait node
    stood the robot up from a "sitting" base and the MPC threw it into the air. The default
    is above every control period used (2-8 ms), so a step of one tick is not changed.
    """

    base: BaseKalmanFilterConfig = field(default_factory=BaseKalmanFilterConfig)
    orientation: OrientationFilterConfig = field(default_factory=OrientationFilterConfig)
    joint_filter: JointFilterConfig = field(default_factory=JointFilterConfig)
    use_joint_filter: bool = False
    rolling_feet: bool = True
    max_dt_s: float = 0.1
    max_accel_m_s2: float = 160.0
    max_gyro_rad_s: float = 50.0
    max_joint_velocity_rad_s: float = 2.0 * JOINT_VELOCITY_LIMIT
    max_quat_norm_error: float = 0.1
    lifted_foot_height: float = 0.025
    accel_hold_s: float = 0.01

    def __post_init__(self) -> None:
        for name, kind in (
            ("base", BaseKalmanFilterConfig),
            ("orientation", OrientationFilterConfig),
            ("joint_filter", JointFilterConfig),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}")
        for name in ("use_joint_filter", "rolling_feet"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
        check_config_fields(
            self,
            positive=(
                "max_dt_s",
                "max_accel_m_s2",
                "max_gyro_rad_s",
                "max_joint_velocity_rad_s",
                "max_quat_norm_error",
                "lifted_foot_height",
                "accel_hold_s",
            ),
            nonneg=(),
        )
        if self.max_quat_norm_error >= 1.0:
            raise ValueError(f"max_quat_norm_error must be < 1, got {self.max_quat_norm_error}")


@dataclass(frozen=True)
class Estimate:
    """One state estimate at sim time ``t`` (s).

    - ``position`` (3,) m, base origin in ``odom`` (= world at start; z = height above floor);
    - ``quaternion_xyzw`` (4,) base orientation, odom from base_link;
    - ``linear_velocity_world`` (3,) m/s in odom; ``linear_velocity_body`` (3,) m/s the same
      in base_link; ``angular_velocity_body`` (3,) rad/s in base_link;
    - ``joint_positions`` (12,) rad, ``joint_velocities`` (12,) rad/s, joint order;
    - ``foot_positions_world`` (4, 3) m, foot ball centres in odom, leg order FL FR HL HR;
    - ``covariance_diag`` (18,) variances of the base KF state [p m², v (m/s)², feet m²];
    - ``status``: an ``EstimateStatus``.
    """

    t: float
    position: np.ndarray
    quaternion_xyzw: np.ndarray
    linear_velocity_world: np.ndarray
    linear_velocity_body: np.ndarray
    angular_velocity_body: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    foot_positions_world: np.ndarray
    covariance_diag: np.ndarray
    status: EstimateStatus


class StateEstimator:
    """Runs the joint, orientation and base filters on each sensor sample.

    The first ``step`` (or a ``step`` after construction without ``reset``) initialises from
    that sample as ``reset`` does, standing on a flat floor.
    """

    def __init__(self, config: StateEstimatorConfig | None = None) -> None:
        self.config = config or StateEstimatorConfig()
        self._kinematics = LegKinematics()
        self._orientation = OrientationFilter(self.config.orientation)
        self._base = BaseKalmanFilter(self.config.base)
        self._joints = JointKalmanFilter(self.config.joint_filter)
        self._t: float | None = None  # s, the last IMU sample fused
        self._t_joints: float | None = None  # s, the last joint sample fused (step or reset)
        self._last: Estimate | None = None

    @property
    def last_estimate(self) -> Estimate | None:
        """The most recent estimate (None before the first sample)."""
        return self._last

    def reset(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        imu_quat_xyzw: np.ndarray,
        gyro_body: np.ndarray,
        base_xy: np.ndarray | tuple[float, float] = (0.0, 0.0),
    ) -> Estimate:
        """Initialise from the current sensors, standing on a flat floor, at rest.

        ``t`` s; ``q`` (12,) rad; ``dq`` (12,) rad/s; ``imu_quat_xyzw`` (4,) world from
        base_link; ``gyro_body`` (3,) rad/s; ``base_xy`` (2,) m start position in odom. The base
        height is the mean over the four feet of the height that puts each foot ball on the
        floor (from leg kinematics and the IMU tilt).
        """
        t = as_finite_float(t, "t")
        q = as_finite_array(q, "q", (N_JOINTS,))
        dq = as_finite_array(dq, "dq", (N_JOINTS,))
        quat = as_finite_array(imu_quat_xyzw, "imu_quat_xyzw", (4,))
        gyro = as_finite_array(gyro_body, "gyro_body", (3,))
        xy = as_finite_array(base_xy, "base_xy", (2,))
        self._check_plausible(None, quat, gyro, np.zeros(3), dq)

        self._joints.reset(q, dq)
        self._orientation.reset(quat, gyro)
        orientation = self._orientation.current()
        feet = self._kinematics.feet(q, dq)
        rel_world = feet.positions @ orientation.rotation.T  # (4, 3) R r_i
        cfg = self.config.base
        height = float(np.mean(cfg.ground_height + cfg.foot_radius - rel_world[:, 2]))
        base_position = np.array([xy[0], xy[1], height])
        self._base.reset(base_position, base_position + rel_world)
        self._t = t
        self._t_joints = t
        self._last = self._make_estimate(t, q, dq, orientation, EstimateStatus.INITIALISED)
        return self._last

    def step(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        imu_quat_xyzw: np.ndarray,
        gyro_body: np.ndarray,
        accel_body: np.ndarray,
        contact_trust: np.ndarray,
    ) -> Estimate:
        """Fuse one sensor sample and return the new estimate.

        ``t`` s sim time; ``q`` (12,) rad and ``dq`` (12,) rad/s encoders, joint order;
        ``imu_quat_xyzw`` (4,) IMU orientation, world from base_link; ``gyro_body`` (3,) rad/s
        and ``accel_body`` (3,) m/s² specific force, base_link; ``contact_trust`` (4,) in [0, 1]
        per foot (see ``contact_trust_from_schedule``).
        Raises ``ValueError`` naming the argument on NaN/inf, wrong shape or a trust outside
        [0, 1]; ``SensorRejected`` on an implausible sample (state unchanged).
        """
        t = as_finite_float(t, "t")
        q, dq, quat, gyro, accel, trust = as_finite_arrays(
            (
                (q, "q", (N_JOINTS,)),
                (dq, "dq", (N_JOINTS,)),
                (imu_quat_xyzw, "imu_quat_xyzw", (4,)),
                (gyro_body, "gyro_body", (3,)),
                (accel_body, "accel_body", (3,)),
                (contact_trust, "contact_trust", (N_FEET,)),
            )
        )
        trust_values = trust.tolist()  # four floats: min/max in Python beat numpy's reductions
        if min(trust_values) < 0.0 or max(trust_values) > 1.0:
            raise ValueError(f"contact_trust must lie in [0, 1], got {trust}")
        if self._t is None:
            self._check_plausible(None, quat, gyro, accel, dq)
            return self.reset(t, q, dq, quat, gyro)
        dt = t - self._t
        self._check_plausible(dt, quat, gyro, accel, dq)
        joint_dt = t - self._t_joints
        if not 0.0 < joint_dt <= self.config.max_dt_s:
            raise SensorRejected(
                "t",
                f"{joint_dt:.6g} s since the last joint sample, outside "
                f"(0, {self.config.max_dt_s}] s; call reset() after a gap",
            )

        # Every check has passed: from here on the filters change.
        if self.config.use_joint_filter:
            q, dq = self._joints.step(joint_dt, q, dq)
        orientation = self._predict(dt, quat, gyro, accel)
        feet = self._kinematics.feet(q, dq)
        trust, trust_values = self._lifted_feet_untrusted(orientation.rotation, feet, trust)
        # Every input was validated above: use the base filter's unchecked entry point.
        self._base._update(
            orientation.rotation,
            feet.positions,
            feet.velocities,
            orientation.angular_velocity_body,
            trust,
            feet.angular_velocities if self.config.rolling_feet else None,
        )
        self._t = t
        self._t_joints = t
        status = (
            EstimateStatus.OK if max(trust_values) > MIN_STANCE_TRUST else EstimateStatus.NO_CONTACT
        )
        self._last = self._make_estimate(t, q, dq, orientation, status)
        return self._last

    def propagate(
        self,
        t: float,
        imu_quat_xyzw: np.ndarray,
        gyro_body: np.ndarray,
        accel_body: np.ndarray,
    ) -> None:
        """Fuse the IMU sample of a tick whose joint sample is missing: the orientation filter
        and the base filter's prediction run, the leg kinematics do not (no estimate is made).

        A realtime estimator that fell behind reads only the newest joint sample but every IMU
        sample (``solo_estimator.node``): integrating each tick's IMU sample over its own tick
        keeps the velocity and height through the skipped ticks, where one sample held over
        the whole gap cannot (a realtime soak fell after the height estimate rose 16 cm over
        gaps of up to 24 ms). The next ``step`` then makes the leg update for the newest tick.
        Arguments as for ``step``; the same ``ValueError`` / ``SensorRejected`` (state
        unchanged). Before the first ``step`` or ``reset`` there is nothing to propagate:
        ``SensorRejected`` on ``t``.
        """
        t = as_finite_float(t, "t")
        quat, gyro, accel = as_finite_arrays(
            (
                (imu_quat_xyzw, "imu_quat_xyzw", (4,)),
                (gyro_body, "gyro_body", (3,)),
                (accel_body, "accel_body", (3,)),
            )
        )
        if self._t is None:
            raise SensorRejected("t", "no estimate to propagate yet: step() or reset() first")
        dt = t - self._t
        self._check_plausible(dt, quat, gyro, accel, None)
        self._predict(dt, quat, gyro, accel)
        self._t = t

    def _predict(self, dt: float, quat: np.ndarray, gyro: np.ndarray, accel: np.ndarray):
        """Orientation update and base prediction over ``dt`` s with one validated IMU sample;
        returns the orientation."""
        orientation = self._orientation.update(dt, quat, gyro)
        accel_world = orientation.rotation @ accel + GRAVITY_WORLD
        hold = self.config.accel_hold_s
        if dt <= hold:
            self._base._predict(dt, accel_world)
        else:  # skipped ticks: the sample covers its own tick, not the whole step
            self._base._predict(hold, accel_world)
            self._base._predict(dt - hold, _NO_ACCELERATION)
        return orientation

    def _lifted_feet_untrusted(
        self, rotation: np.ndarray, feet, trust: np.ndarray
    ) -> tuple[np.ndarray, list[float]]:
        """``trust`` with 0 for every foot more than ``lifted_foot_height`` above the lowest
        (see the config), and the result as four floats."""
        heights = (feet.positions @ rotation[2]).tolist()  # world-frame z of R r_i per foot
        ceiling = min(heights) + self.config.lifted_foot_height
        values = trust.tolist()
        if all(h <= ceiling for h, c in zip(heights, values, strict=True) if c > 0.0):
            return trust, values
        values = [0.0 if h > ceiling else c for h, c in zip(heights, values, strict=True)]
        return np.array(values), values

    def _check_plausible(
        self,
        dt: float | None,
        quat: np.ndarray,
        gyro: np.ndarray,
        accel: np.ndarray,
        dq: np.ndarray | None,
    ) -> None:
        cfg = self.config
        if dt is not None and not (0.0 < dt <= cfg.max_dt_s):
            raise SensorRejected(
                "t",
                f"time step {dt:.6g} s outside (0, {cfg.max_dt_s}] s"
                + ("; call reset() after a gap" if dt > 0 else ""),
            )
        # Norms as sqrt(v · v): np.linalg.norm's dispatch costs more than the arithmetic.
        norm = math.sqrt(float(quat @ quat))
        if abs(norm - 1.0) > cfg.max_quat_norm_error:
            raise SensorRejected(
                "imu_quat_xyzw", f"norm {norm:.4g} is not within {cfg.max_quat_norm_error} of 1"
            )
        accel_norm = math.sqrt(float(accel @ accel))
        if accel_norm > cfg.max_accel_m_s2:
            raise SensorRejected(
                "accel_body", f"|a| = {accel_norm:.4g} m/s² > {cfg.max_accel_m_s2} m/s²"
            )
        gyro_norm = math.sqrt(float(gyro @ gyro))
        if gyro_norm > cfg.max_gyro_rad_s:
            raise SensorRejected(
                "gyro_body", f"|ω| = {gyro_norm:.4g} rad/s > {cfg.max_gyro_rad_s} rad/s"
            )
        if dq is None:  # an IMU-only sample (propagate)
            return
        fastest = max(map(abs, dq.tolist()))
        if fastest > cfg.max_joint_velocity_rad_s:
            raise SensorRejected(
                "dq", f"|q̇| = {fastest:.4g} rad/s > {cfg.max_joint_velocity_rad_s} rad/s"
            )

    def _make_estimate(self, t, q, dq, orientation, status: EstimateStatus) -> Estimate:
        v_world = self._base.velocity
        return Estimate(
            t=t,
            position=self._base.position,
            quaternion_xyzw=orientation.quaternion_xyzw,
            linear_velocity_world=v_world,
            linear_velocity_body=orientation.rotation.T @ v_world,
            angular_velocity_body=orientation.angular_velocity_body,
            joint_positions=np.array(q, dtype=float),
            joint_velocities=np.array(dq, dtype=float),
            foot_positions_world=self._base.foot_positions,
            covariance_diag=self._base.variances,
            status=status,
        )


def contact_trust_from_schedule(
    in_stance: np.ndarray,
    stance_progress: np.ndarray,
    swing_progress: np.ndarray,
    window: float = DEFAULT_TRUST_WINDOW,
) -> np.ndarray:
    """Contact trust (4,) in [0, 1] per foot from the gait schedule.

    ``in_stance`` (4,) bool; ``stance_progress`` (4,) and ``swing_progress`` (4,) phase
    fraction in [0, 1] of the current stance / swing; ``window`` fraction of the stance over
    which trust ramps up after touchdown and down before lift-off (as the Cheetah filter does).
    A swing foot gets 0 whatever its progress (``swing_progress`` is validated only, so that the
    schedule can be passed as it is).
    """
    stance = np.asarray(in_stance)
    if stance.shape != (N_FEET,):
        raise ValueError(f"in_stance must have shape ({N_FEET},), got {stance.shape}")
    stance = stance.astype(bool)
    sp, wp = as_finite_arrays(
        (
            (stance_progress, "stance_progress", (N_FEET,)),
            (swing_progress, "swing_progress", (N_FEET,)),
        )
    )
    for name, value in (("stance_progress", sp), ("swing_progress", wp)):
        values = value.tolist()
        if min(values) < 0.0 or max(values) > 1.0:
            raise ValueError(f"{name} must lie in [0, 1], got {value}")
    window = as_finite_float(window, "window")
    if not 0.0 < window <= 0.5:
        raise ValueError(f"window must lie in (0, 0.5], got {window}")
    # Four feet in Python floats: np.where(stance, min(min(sp, 1 - sp) / window, 1), 0).
    return np.array(
        [
            min(min(s, 1.0 - s) / window, 1.0) if in_contact else 0.0
            for in_contact, s in zip(stance.tolist(), sp.tolist(), strict=True)
        ]
    )


__all__ = [
    "Estimate",
    "EstimateStatus",
    "SensorRejected",
    "StateEstimator",
    "StateEstimatorConfig",
    "contact_trust_from_schedule",
]
