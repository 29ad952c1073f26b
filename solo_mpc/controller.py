"""Stance controller facade: state → MPC forces (50 Hz, held) → stance torques (control rate).

The stance node calls ``update`` every control tick (or at least at the MPC rate); the MPC
is solved only when ``solve_every_ticks × control_dt`` has elapsed since the last solve, and
the first-step forces are held in between. ``torques`` maps the held forces to joint torques
at the control rate with the current configuration and stance mask.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from solo_mpc.convex_mpc import (
    _FINITE,
    GRAVITY,
    MAX_ABS_ANGULAR_VELOCITY,
    MAX_ABS_LINEAR_VELOCITY,
    MAX_ABS_POSITION,
    N_FEET,
    ConvexMpc,
    MpcConfig,
    MpcResult,
    TorqueRows,
    _within,
)
from solo_mpc.reference import (
    DEFAULT_MAX_XY_ERROR,
    DEFAULT_MAX_YAW_ERROR,
    DEFAULT_MAX_Z_ERROR,
    _clamp_reference_start,
    _predict_foot_positions,
    _reference_trajectory,
    add_flight_arcs,
)
from solo_mpc.stance import (
    StanceKinematics,
    StanceTorqueMapper,
    StanceTorques,
    check_stance_mask,
)
from solo_msgs_py.robot import FOOT_RADIUS, N_JOINTS, TORQUE_LIMIT_NM, load_pinocchio_model

SOLVE_TIME_SLACK = 0.5  # fraction of a control tick tolerated early when deciding to solve
MAX_ABS_PITCH = 1.5  # rad, pitch beyond which ZYX Euler angles are near their singularity
# Input bounds far beyond the contract's command limits (2 m/s, 3 rad/s) and a leg's reach
# (~0.35 m): they keep the MPC's reference and lever arms within its own bounds
# (convex_mpc.MAX_ABS_*), so an absurd input is rejected here, by its own name.
MAX_COMMAND_SPEED = 5.0  # m/s, |vx| and |vy| of cmd
MAX_COMMAND_YAW_RATE = 10.0  # rad/s, |wz| of cmd
MAX_FOOTHOLD_DISTANCE = 2.0  # m, per axis, of a foothold from base_pos


@dataclasses.dataclass(frozen=True)
class StanceControllerConfig:
    """Flat (one ROS parameter per field); the MPC has its own ``MpcConfig``.

    control_dt: s, period of the control loop (2 ms). solve_every_ticks: MPC solved every
    this many control ticks (10 → 50 Hz). max_xy_error / max_z_error (m), max_yaw_error
    (rad): clamp of the desired pose around the estimate. torque_limit: Nm.
    gravity_compensation: add the legs' own gravity torques to the stance torques.
    latency_s: s from the state a solve starts from to the moment its forces reach the feet
    (transport and scheduling in a realtime graph). The MPC then starts from the base state
    predicted that far ahead under the forces held until then (rigid body, the MPC's own mass
    and inertia): a Smith predictor, the standard remedy for a known dead time. 0 (the default,
    right for lockstep, where a command acts on the tick it was computed for) solves from the
    estimate as it is. Measured in lockstep with the bridge's command_delay_ticks: a standing
    robot pushed with 10 ms of delay had a joint at the torque limit on 9.4 % of ticks with 0
    and on none with latency_s = 0.01; a 4 ms trot with one tick of delay on 30 % and none.
    late_touchdown_height: m above resting on the floor beyond which a foot the schedule calls
    stance has not touched down (:meth:`StanceController.airborne_feet`; ``inf``: never).
    Lockstep trots never reach the default 15 mm (the demo's, the pushes', the turns' and the
    1.5 m/s run's commands are unchanged by it); before realtime falls, scheduled stance feet
    were 1-15 cm up for 100 ms and more while the MPC pushed them down.
    mpc_torque_limits: give the MPC joint-torque rows on the forces it is about to apply
    (:class:`solo_mpc.convex_mpc.TorqueRows`, ``|τ| <= torque_limit − mpc_torque_margin`` with
    the Jacobians of the solve's configuration), so that it plans forces the motors can give
    instead of forces the mapping then clips. mpc_torque_margin: Nm, room for the legs moving
    under held forces until the next solve. Measured at 1.5 m/s (lockstep, top_speed): a joint
    at the limit on 25 % of the ticks without the rows, 3.7 % with them, and 1.47 m/s instead
    of 1.45; the demo has none (5 ticks before) and its figures unchanged.
    """

    control_dt: float = 0.002  # s, control tick
    solve_every_ticks: int = 10  # MPC solved every this many ticks
    max_xy_error: float = DEFAULT_MAX_XY_ERROR  # m, clamp of the desired pose about the estimate
    max_z_error: float = DEFAULT_MAX_Z_ERROR  # m, likewise
    max_yaw_error: float = DEFAULT_MAX_YAW_ERROR  # rad, likewise
    torque_limit: float = TORQUE_LIMIT_NM  # Nm
    gravity_compensation: bool = True  # add the legs' own gravity torques
    latency_s: float = 0.0  # s of dead time the MPC predicts over
    late_touchdown_height: float = 0.015  # m up at which a stance foot counts as airborne
    mpc_torque_limits: bool = True  # the MPC keeps step 0's joint torques within the limit
    mpc_torque_margin: float = 0.3  # Nm below torque_limit the MPC plans to (held 20 ms)

    def __post_init__(self) -> None:
        if not np.isfinite(self.control_dt) or self.control_dt <= 0.0:
            raise ValueError(f"control_dt must be finite and > 0, got {self.control_dt!r}")
        if not isinstance(self.solve_every_ticks, int) or self.solve_every_ticks < 1:
            raise ValueError(
                f"solve_every_ticks must be a positive int, got {self.solve_every_ticks!r}"
            )
        for name in ("max_xy_error", "max_z_error", "max_yaw_error", "torque_limit", "latency_s"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if self.torque_limit == 0.0:
            raise ValueError("torque_limit must be > 0")
        if not isinstance(self.mpc_torque_limits, bool):
            raise ValueError(f"mpc_torque_limits must be a bool, got {self.mpc_torque_limits!r}")
        margin = self.mpc_torque_margin
        if not (np.isfinite(margin) and 0.0 <= margin < self.torque_limit):
            raise ValueError(
                f"mpc_torque_margin must be in [0, torque_limit = {self.torque_limit:g}) Nm, "
                f"got {margin!r}"
            )
        late = self.late_touchdown_height
        if isinstance(late, bool) or not (isinstance(late, (int, float)) and late > 0.0):
            raise ValueError(f"late_touchdown_height must be > 0 m (inf: off), got {late!r}")

    @property
    def solve_period_s(self) -> float:
        """s, time between two MPC solves."""
        return self.solve_every_ticks * self.control_dt


@dataclasses.dataclass(frozen=True)
class StanceUpdate:
    """forces: (4, 3) held ground reaction forces on the feet, world frame, N.
    mpc: the latest MpcResult. solved: True if the MPC was solved during this call.
    x_ref: (K, 12) reference used by the latest solve.
    """

    forces: np.ndarray
    mpc: MpcResult
    solved: bool
    x_ref: np.ndarray


def quat_xyzw_to_rpy(quat_xyzw: np.ndarray) -> np.ndarray:
    """(3,) ZYX Euler angles [roll, pitch, yaw], rad, of a unit quaternion (x, y, z, w)."""
    rot = pin.Quaternion(np.asarray(quat_xyzw, dtype=float)).normalized().toRotationMatrix()
    roll = np.arctan2(rot[2, 1], rot[2, 2])
    pitch = np.arcsin(min(max(-rot[2, 0], -1.0), 1.0))  # = np.clip, cheaper on one number
    yaw = np.arctan2(rot[1, 0], rot[0, 0])
    return np.array([roll, pitch, yaw])


def _real_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float64 array of real numbers; ``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError) as exc:  # ragged lists, ...
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from exc
    if arr.dtype.kind not in "biuf":  # None, text, complex, ints beyond float range, ...
        raise ValueError(f"{name} must be real numbers, got dtype {arr.dtype}")
    return arr.astype(float, copy=False)


def _vec(name: str, value: object, size: int, bound: float = np.inf) -> np.ndarray:
    """(size,) finite float vector with |entries| <= ``bound``; ``ValueError`` naming ``name``."""
    arr = _real_array(name, value)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite with shape ({size},), got {arr.shape}")
    if np.any(np.abs(arr) > bound):
        raise ValueError(f"{name} must stay within ±{bound:g} (SI units), got {arr}")
    return arr


def _scalar(name: str, value: object) -> float:
    """A real, finite number (int, float, numpy scalar or 0-d array) as a float."""
    arr = _real_array(name, value)
    if arr.shape != () or isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a number, got {value!r:.80}")
    result = float(arr)
    if not np.isfinite(result):
        raise ValueError(f"{name} must be finite, got {result}")
    return result


# Fast input checks. update() and torques() run every 2 ms tick, and the named checks above
# cost a few microseconds per argument, so the common case (float64 arrays of the right shapes,
# all in bounds) is tested in one go; anything else takes the named checks, which raise on the
# first bad argument in signature order (or accept what the fast test was too strict for).
# |x| <= _FINITE holds exactly for finite x (never for NaN or inf): one comparison against a
# vector of bounds checks finiteness and magnitude together (convex_mpc._within).
_POSE_SHAPES = ((3,), (4,), (N_JOINTS,))  # base_pos, base_quat_xyzw, q
_POSE_BOUNDS = np.array([MAX_ABS_POSITION] * 3 + [_FINITE] * (4 + N_JOINTS))
# base_lin_vel_world, base_ang_vel_world, cmd, footholds_world (4, 3)
_MOTION_SHAPES = ((3,), (3,), (3,), (N_FEET, 3))
# bounds of base_lin_vel_world, base_ang_vel_world, cmd, footholds_world - base_pos
_MOTION_BOUNDS = np.array(
    [MAX_ABS_LINEAR_VELOCITY] * 3
    + [MAX_ABS_ANGULAR_VELOCITY] * 3
    + [MAX_COMMAND_SPEED, MAX_COMMAND_SPEED, MAX_COMMAND_YAW_RATE]
    + [MAX_FOOTHOLD_DISTANCE] * (3 * N_FEET)
)


def _float_arrays(
    values: tuple[object, ...], shapes: tuple[tuple[int, ...], ...]
) -> list[np.ndarray] | None:
    """``values`` as arrays when each already is a float64 array of its shape, else None."""
    try:
        arrays = [np.asarray(value) for value in values]
    except (TypeError, ValueError, OverflowError):
        return None
    for arr, shape in zip(arrays, shapes, strict=True):
        if arr.dtype != np.float64 or arr.shape != shape:
            return None
    return arrays


def _pin_configuration_fast(
    base_pos: object, base_quat_xyzw: object, q: object
) -> np.ndarray | None:
    """:meth:`StanceController.pin_configuration` of valid float64 arrays, else None."""
    arrays = _float_arrays((base_pos, base_quat_xyzw, q), _POSE_SHAPES)
    if arrays is None:
        return None
    q_pin = np.concatenate(arrays)
    if not _within(q_pin, _POSE_BOUNDS):
        return None
    quat = arrays[1]
    norm = math.sqrt(quat.dot(quat))  # = np.linalg.norm(quat), bit for bit
    if norm < 0.5:
        return None
    q_pin[3:7] /= norm
    return q_pin


class StanceController:
    """Convex MPC (Di Carlo 2018) at a sub-rate plus stance torque mapping at the control rate."""

    def __init__(
        self,
        config: StanceControllerConfig | None = None,
        mpc_config: MpcConfig | None = None,
        stand_mpc_config: MpcConfig | None = None,
    ) -> None:
        """config: rates, clamps and torque limit. mpc_config: the MPC (default MpcConfig()).

        stand_mpc_config: an MPC used instead while every foot stays in stance over the whole
        horizon (standing). Standing cannot step out of a push, so it wants other weights than
        walking: a lower roll/pitch weight and higher position/velocity weights let the body
        tilt while the friction of all four feet stops it (a 2 N s side push survives), where
        the walking weights spend the friction on keeping the body level and slide away.
        None: the walking MPC serves standing too. Same horizon and dt are required.
        """
        self.config = config if config is not None else StanceControllerConfig()
        self.mpc_config = mpc_config if mpc_config is not None else MpcConfig()
        self.mpc = ConvexMpc(self.mpc_config)
        self.stand_mpc: ConvexMpc | None = None
        if stand_mpc_config is not None:
            if (stand_mpc_config.horizon_steps, stand_mpc_config.dt) != (
                self.mpc_config.horizon_steps,
                self.mpc_config.dt,
            ):
                raise ValueError("stand_mpc_config: horizon_steps and dt must equal mpc_config's")
            self.stand_mpc = ConvexMpc(stand_mpc_config)
        self.model = load_pinocchio_model()
        self.mapper = StanceTorqueMapper(
            torque_limit=self.config.torque_limit,
            gravity_compensation=self.config.gravity_compensation,
            model=self.model,
        )
        self._data = self.model.createData()
        self.reset()

    def reset(self) -> None:
        """Forget the held forces, the desired pose and the MPC's previous solution."""
        self.mpc.reset()
        if self.stand_mpc is not None:
            self.stand_mpc.reset()
        self._last_solve_t: float | None = None
        self._last_update: StanceUpdate | None = None
        self._held_update: StanceUpdate | None = None
        self._solved_contact: list[bool] | None = None  # schedule row 0 of the last solve
        self._desired_pos: np.ndarray | None = None  # (3,) world, m
        self._desired_yaw = 0.0  # rad

    @property
    def forces(self) -> np.ndarray:
        """(4, 3) held forces, world frame, N (zeros before the first solve)."""
        if self._last_update is None:
            return np.zeros((N_FEET, 3))
        return self._last_update.forces

    @staticmethod
    def pin_configuration(
        base_pos: np.ndarray, base_quat_xyzw: np.ndarray, q: np.ndarray
    ) -> np.ndarray:
        """pinocchio q (19,) from base position (3,) world m, quaternion (x y z w), joints (12,)."""
        q_pin = _pin_configuration_fast(base_pos, base_quat_xyzw, q)
        if q_pin is not None:
            return q_pin
        base_pos = _vec("base_pos", base_pos, 3, MAX_ABS_POSITION)
        quat = _vec("base_quat_xyzw", base_quat_xyzw, 4)
        norm = np.linalg.norm(quat)
        if norm < 0.5:
            raise ValueError(f"base_quat_xyzw must be a unit quaternion, norm is {norm:.3f}")
        q = _vec("q", q, N_JOINTS)
        return np.concatenate([base_pos, quat / norm, q])

    def update(
        self,
        t: float,
        base_pos: np.ndarray,
        base_quat_xyzw: np.ndarray,
        base_lin_vel_world: np.ndarray,
        base_ang_vel_world: np.ndarray,
        q: np.ndarray,
        contact_schedule: np.ndarray,
        footholds_world: np.ndarray,
        cmd: tuple[float, float, float] | np.ndarray,
        body_height: float,
    ) -> StanceUpdate:
        """Solve the MPC if due, else return the held forces.

        t: s (sim time). base_pos: (3,) world m. base_quat_xyzw: (4,) base → world.
        base_lin_vel_world / base_ang_vel_world: (3,) world frame, m/s and rad/s. q: (12,)
        joint positions rad. contact_schedule: (K, 4) bool, stance per MPC step from now.
        footholds_world: (4, 3) next planned foothold of each foot, world m (foot centre).
        cmd: (vx, vy, wz) heading-frame m/s, m/s, rad/s. body_height: m.
        """
        args = (
            t, base_pos, base_quat_xyzw, base_lin_vel_world, base_ang_vel_world, q,
            contact_schedule, footholds_world, cmd, body_height,
        )  # fmt: skip
        checked = self._update_inputs_fast(*args)
        if checked is None:
            checked = self._update_inputs(*args)
        t, q_pin, lin_vel, ang_vel, contact, footholds, cmd, body_height = checked

        last = self._last_update
        if last is not None and self._last_solve_t is not None:
            elapsed = t - self._last_solve_t
            period = self.config.solve_period_s
            due = elapsed >= period - SOLVE_TIME_SLACK * self.config.control_dt
            # Held forces belong to the contact set they were solved for: a foot that touched
            # down since then would carry nothing until the next solve (up to 20 ms with the
            # body short of support), so a change of the stance flags solves at once.
            if 0.0 <= elapsed and not due and contact[0].tolist() == self._solved_contact:
                return self._held_update
            if elapsed < 0.0:  # time went backwards (sim reset): start over
                self.reset()
        return self._solve(t, q_pin, lin_vel, ang_vel, contact, footholds, cmd, body_height)

    def _update_inputs_fast(
        self,
        t: object,
        base_pos: object,
        base_quat_xyzw: object,
        base_lin_vel_world: object,
        base_ang_vel_world: object,
        q: object,
        contact_schedule: object,
        footholds_world: object,
        cmd: object,
        body_height: object,
    ) -> tuple | None:
        """The result of :meth:`_update_inputs` when every input is valid and plain (floats,
        float64 arrays), in one combined test; else None."""
        if not (isinstance(t, float) and isinstance(body_height, float)):
            return None
        if not (math.isfinite(t) and 0.0 < body_height <= MAX_ABS_POSITION):
            return None
        q_pin = _pin_configuration_fast(base_pos, base_quat_xyzw, q)
        motion = _float_arrays(
            (base_lin_vel_world, base_ang_vel_world, cmd, footholds_world), _MOTION_SHAPES
        )
        if q_pin is None or motion is None:
            return None
        lin_vel, ang_vel, cmd_arr, footholds = motion
        # Footholds become lever arms about the CoM: bounded relative to base_pos.
        lever = (footholds - q_pin[:3]).ravel()
        if not _within(np.concatenate([lin_vel, ang_vel, cmd_arr, lever]), _MOTION_BOUNDS):
            return None
        try:
            contact = np.asarray(contact_schedule)
        except (TypeError, ValueError):
            return None
        if contact.shape != (self.mpc_config.horizon_steps, N_FEET):
            return None
        return float(t), q_pin, lin_vel, ang_vel, contact, footholds, cmd_arr, float(body_height)

    def _update_inputs(
        self,
        t: object,
        base_pos: object,
        base_quat_xyzw: object,
        base_lin_vel_world: object,
        base_ang_vel_world: object,
        q: object,
        contact_schedule: object,
        footholds_world: object,
        cmd: object,
        body_height: object,
    ) -> tuple:
        """The inputs of :meth:`update` checked one by one; ``ValueError`` naming the first bad
        one. (t, q_pin, lin_vel, ang_vel, contact, footholds, cmd, body_height)."""
        t = _scalar("t", t)
        q_pin = self.pin_configuration(base_pos, base_quat_xyzw, q)
        lin_vel = _vec("base_lin_vel_world", base_lin_vel_world, 3, MAX_ABS_LINEAR_VELOCITY)
        ang_vel = _vec("base_ang_vel_world", base_ang_vel_world, 3, MAX_ABS_ANGULAR_VELOCITY)
        cmd = _vec("cmd", cmd, 3)
        # The command becomes reference velocities (vx, vy) and a yaw rate (wz).
        if np.any(np.abs(cmd[:2]) > MAX_COMMAND_SPEED) or abs(cmd[2]) > MAX_COMMAND_YAW_RATE:
            raise ValueError(
                f"cmd must stay within ±{MAX_COMMAND_SPEED:g} m/s and "
                f"±{MAX_COMMAND_YAW_RATE:g} rad/s, got {cmd}"
            )
        body_height = _scalar("body_height", body_height)
        if not 0.0 < body_height <= MAX_ABS_POSITION:
            raise ValueError(
                f"body_height must be in (0, {MAX_ABS_POSITION:g}] m, got {body_height}"
            )
        k = self.mpc_config.horizon_steps
        try:
            contact = np.asarray(contact_schedule)
        except (TypeError, ValueError) as exc:  # ragged lists
            raise ValueError(f"contact_schedule must be a ({k}, {N_FEET}) bool array") from exc
        if contact.shape != (k, N_FEET):
            raise ValueError(f"contact_schedule must have shape {(k, N_FEET)}, got {contact.shape}")
        footholds = _real_array("footholds_world", footholds_world)
        if footholds.shape != (N_FEET, 3) or not np.all(np.isfinite(footholds)):
            raise ValueError(f"footholds_world must be finite (4, 3), got {footholds.shape}")
        # Footholds become lever arms about the CoM: keep them within the MPC's bound.
        if np.any(np.abs(footholds - q_pin[:3]) > MAX_FOOTHOLD_DISTANCE):
            raise ValueError(
                f"footholds_world must be within {MAX_FOOTHOLD_DISTANCE:g} m of base_pos per axis"
            )
        return t, q_pin, lin_vel, ang_vel, contact, footholds, cmd, body_height

    def _solve(
        self,
        t: float,
        q_pin: np.ndarray,
        lin_vel: np.ndarray,
        ang_vel: np.ndarray,
        contact: np.ndarray,
        footholds: np.ndarray,
        cmd: np.ndarray,
        body_height: float,
    ) -> StanceUpdate:
        cfg = self.config
        mpc_cfg = self.mpc_config
        com_offset = pin.centerOfMass(self.model, self._data, q_pin) - q_pin[:3]
        feet_now = self.mapper._foot_positions_unchecked(q_pin)
        if cfg.latency_s > 0.0 and self._last_update is not None:
            q_pin, ang_vel, lin_vel = self._predict(
                q_pin, ang_vel, lin_vel, feet_now - (q_pin[:3] + com_offset), cfg.latency_s
            )
        rpy = quat_xyzw_to_rpy(q_pin[3:7])
        if abs(rpy[1]) > MAX_ABS_PITCH:
            raise ValueError(f"base pitch {rpy[1]:.2f} rad is beyond the MPC model's range")
        x0 = np.concatenate([rpy, q_pin[:3], ang_vel, lin_vel])

        # Desired pose: integrate the command since the last solve, clamp around the estimate.
        if self._desired_pos is None or self._last_solve_t is None:
            self._desired_pos = np.array([q_pin[0], q_pin[1], body_height])
            self._desired_yaw = float(rpy[2])
        else:
            dt = t - self._last_solve_t
            yaw_mid = self._desired_yaw + 0.5 * cmd[2] * dt
            c, s = np.cos(yaw_mid), np.sin(yaw_mid)
            self._desired_pos[0] += dt * (c * cmd[0] - s * cmd[1])
            self._desired_pos[1] += dt * (s * cmd[0] + c * cmd[1])
            self._desired_yaw += cmd[2] * dt
        self._desired_pos[2] = body_height
        # The inputs are validated (update), so the reference helpers run unchecked.
        limits = (cfg.max_xy_error, cfg.max_z_error, cfg.max_yaw_error)
        p_start, yaw_start = _clamp_reference_start(
            x0, self._desired_pos, float(self._desired_yaw), body_height, *limits
        )
        self._desired_pos, self._desired_yaw = p_start.copy(), yaw_start
        self._desired_pos[2] = body_height
        # = reference_trajectory(x0, cmd[:2], cmd[2], ..., start_position=p_start,
        # start_yaw=yaw_start), which clamps its start once more (a no-op up to rounding).
        ref_start, ref_yaw = _clamp_reference_start(x0, p_start, yaw_start, body_height, *limits)
        x_ref = _reference_trajectory(
            ref_start, ref_yaw, cmd[:2], float(cmd[2]), mpc_cfg.horizon_steps, float(mpc_cfg.dt)
        )
        x_ref = add_flight_arcs(x_ref, contact, float(mpc_cfg.dt), GRAVITY)

        # Lever arms about the CoM: the CoM offset from the base origin is held constant
        # over the horizon, so the base position's dynamics equal the CoM's.
        base_path = np.vstack([q_pin[:3], x_ref[:-1, 3:6]])  # (K,3) base position at step k
        r_feet = _predict_foot_positions(
            feet_now, footholds, contact.astype(bool, copy=False), base_path + com_offset
        )
        mpc = self.stand_mpc if self.stand_mpc is not None and contact.all() else self.mpc
        result = mpc.solve(x0, x_ref, r_feet, contact, self._torque_rows(q_pin))
        self._last_solve_t = t
        self._solved_contact = contact[0].tolist()
        self._last_update = StanceUpdate(result.forces, result, True, x_ref)
        # What update() returns until the next solve (immutable: built once, not per tick).
        self._held_update = StanceUpdate(result.forces, result, False, x_ref)
        return self._last_update

    def _torque_rows(self, q_pin: np.ndarray) -> TorqueRows | None:
        """Step 0's joint-torque bounds for the MPC at ``q_pin``: ``|offset + gain f| <=
        torque_limit - mpc_torque_margin`` per joint (:meth:`StanceTorqueMapper.force_to_torque`).

        The forces are held for ``solve_every_ticks`` ticks while the legs move under the body,
        and the mapping clips at the full limit, hence the margin.
        """
        cfg = self.config
        if not cfg.mpc_torque_limits:
            return None
        gain, offset = self.mapper._force_to_torque_unchecked(q_pin)
        limit = cfg.torque_limit - cfg.mpc_torque_margin
        return TorqueRows(gain, -limit - offset, limit - offset)

    def _predict(
        self,
        q_pin: np.ndarray,
        ang_vel: np.ndarray,
        lin_vel: np.ndarray,
        levers: np.ndarray,
        horizon: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Base configuration (q_pin with the base pose moved), angular and linear velocity
        (world) ``horizon`` s ahead under the held forces: constant forces on a rigid body with
        the MPC's mass and base-frame inertia, levers (4, 3) from the CoM to the feet, world m.
        Second order in ``horizon`` (the gyroscopic term, second order in the rates, left out
        as in the MPC's own model)."""
        forces = self.forces
        mass = self.mpc_config.mass
        accel = forces.sum(axis=0) / mass + np.array([0.0, 0.0, -GRAVITY])
        rot = pin.Quaternion(q_pin[6], q_pin[3], q_pin[4], q_pin[5]).toRotationMatrix()
        inertia_world = rot @ np.diag(self.mpc_config.inertia) @ rot.T
        moment = np.cross(levers, forces).sum(axis=0)
        ang_accel = np.linalg.solve(inertia_world, moment)
        turn = pin.exp3(ang_vel * horizon + 0.5 * ang_accel * horizon**2) @ rot
        q_new = q_pin.copy()
        q_new[:3] += lin_vel * horizon + 0.5 * accel * horizon**2
        q_new[3:7] = pin.Quaternion(turn).coeffs()
        return q_new, ang_vel + ang_accel * horizon, lin_vel + accel * horizon

    def airborne_feet(
        self,
        q: np.ndarray,
        base_pos: np.ndarray,
        base_quat_xyzw: np.ndarray,
        stance_mask: np.ndarray,
    ) -> np.ndarray:
        """(4,) bool: the ``stance_mask`` legs whose foot ball centre is more than
        ``late_touchdown_height`` above resting on the floor (base_pos z is the height above
        it), i.e. stance feet that have not touched down yet. Arguments as for :meth:`torques`."""
        mask = check_stance_mask(stance_mask)
        if not mask.any() or self.config.late_touchdown_height == np.inf:
            return np.zeros(N_FEET, dtype=bool)
        return self.airborne_feet_at(self.kinematics(q, base_pos, base_quat_xyzw), mask)

    def kinematics(
        self, q: np.ndarray, base_pos: np.ndarray, base_quat_xyzw: np.ndarray
    ) -> StanceKinematics:
        """The stance legs' kinematics at this configuration, computed once for a tick's
        :meth:`airborne_feet_at` and :meth:`torques_at`. Arguments as for :meth:`torques`."""
        q_pin = self.pin_configuration(base_pos, base_quat_xyzw, q)
        return self.mapper._kinematics_at_unchecked(q_pin)

    def airborne_feet_at(self, kinematics: StanceKinematics, stance_mask: np.ndarray) -> np.ndarray:
        """:meth:`airborne_feet` at :meth:`kinematics`."""
        mask = check_stance_mask(stance_mask)
        feet_z = kinematics.feet[:, 2]
        return mask & (feet_z > FOOT_RADIUS + self.config.late_touchdown_height)

    def torques(
        self,
        q: np.ndarray,
        base_pos: np.ndarray,
        base_quat_xyzw: np.ndarray,
        stance_mask: np.ndarray,
    ) -> StanceTorques:
        """Stance-leg torques (12,) Nm for the held forces; zeros for non-stance legs.

        q: (12,) rad. base_pos: (3,) world m. base_quat_xyzw: (4,). stance_mask: (4,) bool.
        """
        return self.torques_at(self.kinematics(q, base_pos, base_quat_xyzw), stance_mask)

    def torques_at(self, kinematics: StanceKinematics, stance_mask: np.ndarray) -> StanceTorques:
        """:meth:`torques` at :meth:`kinematics` (of this tick: the held forces may have
        changed since, the configuration not)."""
        mask = check_stance_mask(stance_mask)
        # The held forces are the MPC's own (4, 3) finite output: no re-check per tick.
        return self.mapper._torques_from(kinematics, self.forces, mask)
