"""A pure MuJoCo wrapper around the Solo-12 scene: reset, torque steps, pushes, sensor readings.

No ROS here: the bridge node turns :class:`SimReading` into messages and torque commands into
:meth:`SoloSim.step` calls. Every MuJoCo element is looked up by name once in ``__init__``;
arrays returned to callers are in the project joint order (``JOINT_NAMES``) and leg order
(``LEGS``), never in MuJoCo's internal order.

Conventions: MuJoCo ``qpos = [x y z qw qx qy qz, joints]``; its free-joint velocity is
``[v_world (3), w_body (3)]``. Quaternions handed out are ``(x, y, z, w)`` as in ROS and
pinocchio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from solo_msgs_py.robot import (
    FOOT_NAMES,
    FOOT_RADIUS,
    JOINT_NAMES,
    LEGS,
    N_JOINTS,
    STANDING_JOINT_POSITIONS,
    TORQUE_LIMIT_NM,
    joint_position_bounds,
)
from solo_sim_bridge.mjcf import (
    BASE_BODY,
    FLOOR_GEOM,
    SENSOR_IMU_ACCEL,
    SENSOR_IMU_GYRO,
    SENSOR_IMU_QUAT,
    SimConfig,
    build_mjcf,
    foot_geom_name,
)

QUATERNION_NORM_TOLERANCE = 1e-6  # -, accepted deviation of |q| from 1
PUSH_STEP_TOLERANCE = 1e-6  # -, fraction of a timestep ignored when counting push steps
JOINT_LIMIT_TOLERANCE = 1e-9  # rad, slack when checking reset poses against the joint limits
# m, how far reset() sinks the lowest foot ball into the floor: the static sink under the
# robot's weight with the stiff contact (solref 0.005). A ball exactly at z = 0 makes no active
# contact (MuJoCo needs dist < margin), so the first step would be a free fall.
RESET_FOOT_PENETRATION = 0.0003


@dataclass(frozen=True, eq=False)
class SimReading:
    """One snapshot of the simulation at sim time ``time``; arrays are read-only.

    Measured channels (with the configured noise): ``joint_positions``, ``joint_velocities``,
    ``imu_*``. Ground truth (never noisy): ``joint_torques``, ``base_*``,
    ``foot_contact_forces``.
    """

    time: float  # s, sim time of the physics state described
    joint_positions: np.ndarray  # (12,) rad, joint order
    joint_velocities: np.ndarray  # (12,) rad/s, joint order
    joint_torques: np.ndarray  # (12,) Nm, torque applied by each motor (after clamping)
    imu_quaternion_xyzw: np.ndarray  # (4,) base orientation in world (x, y, z, w)
    imu_angular_velocity: np.ndarray  # (3,) rad/s, base_link frame
    # (3,) m/s^2, specific force in base_link (+g z at rest); the mean since the last reading
    # unless SimConfig.accel_tick_mean is off
    imu_linear_acceleration: np.ndarray
    base_position: np.ndarray  # (3,) m, base_link origin in world
    base_quaternion_xyzw: np.ndarray  # (4,) base_link orientation in world (x, y, z, w)
    base_linear_velocity_world: np.ndarray  # (3,) m/s, base origin velocity in world
    base_linear_velocity_body: np.ndarray  # (3,) m/s, same velocity in base_link (REP-105)
    base_angular_velocity_body: np.ndarray  # (3,) rad/s, base_link frame
    foot_contact_forces: np.ndarray  # (4,) N, normal floor force per foot, leg order


def _wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return np.array([q[1], q[2], q[3], q[0]])


def _rotvec_to_quat_wxyz(r: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(r))
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    half = 0.5 * angle
    return np.concatenate([[math.cos(half)], math.sin(half) * r / angle])


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _name_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ValueError(f"MuJoCo model has no {obj.name[6:].lower()} named {name!r}")
    return i


class SoloSim:
    """The Solo-12 in MuJoCo, driven by joint torques.

    ``model`` / ``data`` are the raw MuJoCo objects (read them, do not restructure them).
    After construction the robot stands in the standing pose with its feet on the floor.
    """

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = SimConfig() if config is None else config
        if not isinstance(self.config, SimConfig):
            raise ValueError(f"config must be a SimConfig, got {type(self.config).__name__}")
        self._model = mujoco.MjModel.from_xml_string(build_mjcf(self.config))
        self._data = mujoco.MjData(self._model)
        m = self._model

        base_joint = _name_id(m, mujoco.mjtObj.mjOBJ_JOINT, BASE_BODY)
        if m.jnt_type[base_joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"joint {BASE_BODY!r} is not a free joint")
        self._base_qpos = int(m.jnt_qposadr[base_joint])  # 7 entries: pos, quat wxyz
        self._base_dof = int(m.jnt_dofadr[base_joint])  # 6 entries: v_world, w_body
        self._base_body = _name_id(m, mujoco.mjtObj.mjOBJ_BODY, BASE_BODY)

        joints = [_name_id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self._joint_qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self._joint_dof = np.array([m.jnt_dofadr[j] for j in joints])
        self._actuators = np.array(
            [_name_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in JOINT_NAMES]
        )
        self._foot_sites = np.array([_name_id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in FOOT_NAMES])
        self._foot_geoms = np.array(
            [_name_id(m, mujoco.mjtObj.mjOBJ_GEOM, foot_geom_name(leg)) for leg in LEGS]
        )
        self._floor_geom = _name_id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        self._leg_of_geom = {int(g): i for i, g in enumerate(self._foot_geoms)}  # foot geom -> leg
        self._sensor = {}
        for name in (SENSOR_IMU_QUAT, SENSOR_IMU_GYRO, SENSOR_IMU_ACCEL):
            s = _name_id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            adr = int(m.sensor_adr[s])
            self._sensor[name] = slice(adr, adr + int(m.sensor_dim[s]))

        self._joint_lower, self._joint_upper = joint_position_bounds()
        # Std devs of one noise draw per read: joints q, dq (12 each), gyro, accel, rotation (3).
        c = self.config
        blocks = [
            np.full(N_JOINTS, c.joint_position_noise),
            np.full(N_JOINTS, c.joint_velocity_noise),
            np.full(3, c.gyro_noise),
            np.full(3, c.accel_noise),
            np.full(3, c.orientation_noise),
        ]
        self._noise_std = np.concatenate(blocks)
        ends = np.cumsum([len(x) for x in blocks])
        self._noise_slices = [slice(a, e) for a, e in zip(np.r_[0, ends[:-1]], ends, strict=True)]
        # Views into MjData's fixed buffers (each pybind attribute access allocates a view).
        self._qpos, self._qvel = self._data.qpos, self._data.qvel
        self._sensordata, self._actuator_force = self._data.sensordata, self._data.actuator_force
        self._push_until = -math.inf  # s, sim time at which the base force is cleared
        self._rng = np.random.default_rng(self.config.seed)
        self.reset()

    @property
    def model(self) -> mujoco.MjModel:
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        return self._data

    @property
    def time(self) -> float:
        """Sim time in s."""
        return float(self._data.time)

    @property
    def timestep(self) -> float:
        """Physics timestep in s."""
        return float(self._model.opt.timestep)

    # ------------------------------------------------------------------ state setting

    def reset(
        self,
        joint_positions: np.ndarray = STANDING_JOINT_POSITIONS,
        base_height: float | None = None,
    ) -> None:
        """Put the robot at rest at time 0, base at x = y = 0 with identity orientation.

        ``joint_positions``: (12,) rad, joint order, inside the real joint limits.
        ``base_height``: m, base origin above the floor; ``None`` places the base so that the
        lowest foot ball touches the floor (z = 0), sunk by the static contact deflection
        RESET_FOOT_PENETRATION (0.3 mm) so that the feet carry the weight from the first
        step. Also re-seeds the sensor noise, clears any push and zeroes the motor commands.
        """
        q = np.asarray(joint_positions, dtype=float)
        if q.shape != (N_JOINTS,):
            raise ValueError(f"joint_positions must have shape ({N_JOINTS},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("joint_positions must be finite")
        outside = (q < self._joint_lower - JOINT_LIMIT_TOLERANCE) | (
            q > self._joint_upper + JOINT_LIMIT_TOLERANCE
        )
        if np.any(outside):
            names = [JOINT_NAMES[i] for i in np.flatnonzero(outside)]
            raise ValueError(f"joint_positions outside the joint limits for {names}")
        if base_height is not None and not (
            isinstance(base_height, (int, float)) and math.isfinite(base_height)
        ):
            raise ValueError(f"base_height must be a finite number or None, got {base_height!r}")

        m, d = self._model, self._data
        mujoco.mj_resetData(m, d)
        b = self._base_qpos
        d.qpos[b : b + 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
        d.qpos[self._joint_qpos] = q
        if base_height is None:
            mujoco.mj_kinematics(m, d)
            lowest_foot = float(np.min(d.site_xpos[self._foot_sites, 2]))
            base_height = FOOT_RADIUS - RESET_FOOT_PENETRATION - lowest_foot
        d.qpos[b + 2] = base_height
        self._push_until = -math.inf
        self._rng = np.random.default_rng(self.config.seed)
        self._clear_accel_mean()
        self._warnings = self._warning_counts()
        mujoco.mj_forward(m, d)
        self._check_warnings()

    def set_pinocchio_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Set the true state from pinocchio coordinates (for tests and cheat modes).

        ``q``: (19,) [x y z (m, world) qx qy qz qw, 12 joints rad]; ``v``: (18,) [v_base m/s,
        w_base rad/s, both base_link; 12 joints rad/s], ``None`` for rest. Time is unchanged;
        derived quantities are recomputed (mj_forward).
        """
        q = np.asarray(q, dtype=float)
        v = np.zeros(6 + N_JOINTS) if v is None else np.asarray(v, dtype=float)
        if q.shape != (7 + N_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be a finite ({7 + N_JOINTS},) array, got shape {q.shape}")
        if v.shape != (6 + N_JOINTS,) or not np.all(np.isfinite(v)):
            raise ValueError(f"v must be a finite ({6 + N_JOINTS},) array, got shape {v.shape}")
        norm = float(np.linalg.norm(q[3:7]))
        if not abs(norm - 1.0) < QUATERNION_NORM_TOLERANCE:
            raise ValueError(f"q[3:7] must be a unit quaternion, norm {norm}")
        m, d, b, dof = self._model, self._data, self._base_qpos, self._base_dof
        d.qpos[b : b + 3] = q[:3]
        d.qpos[b + 3 : b + 7] = [q[6], q[3], q[4], q[5]]
        d.qpos[self._joint_qpos] = q[7:]
        d.qvel[dof : dof + 3] = self._base_rotation() @ v[:3]
        d.qvel[dof + 3 : dof + 6] = v[3:6]
        d.qvel[self._joint_dof] = v[6:]
        mujoco.mj_forward(m, d)
        self._clear_accel_mean()
        self._check_warnings()

    def apply_base_force(self, force_world: np.ndarray, until_time: float) -> None:
        """Push the base: ``force_world`` (3,) N at the base origin, world frame, applied in
        every physics step that starts before ``until_time`` (s, sim time), then cleared."""
        f = np.asarray(force_world, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError(f"force_world must be a finite (3,) array, got {force_world!r}")
        if not (isinstance(until_time, (int, float)) and math.isfinite(until_time)):
            raise ValueError(f"until_time must be a finite number, got {until_time!r}")
        self._data.xfrc_applied[self._base_body, :] = 0.0
        self._data.xfrc_applied[self._base_body, :3] = f
        self._push_until = float(until_time)

    # ------------------------------------------------------------------ stepping

    def step(self, torques: np.ndarray, n_steps: int = 1) -> None:
        """Hold ``torques`` (12,) Nm, joint order, for ``n_steps`` physics steps.

        Torques are clamped to +-TORQUE_LIMIT_NM. Raises ValueError on a wrong shape or a
        non-finite value, RuntimeError if MuJoCo reports a warning (the state is then suspect).
        """
        try:
            tau = np.asarray(torques, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"torques must be a numeric array, got {torques!r}") from exc
        if tau.shape != (N_JOINTS,):
            raise ValueError(f"torques must have shape ({N_JOINTS},), got {tau.shape}")
        if not np.all(np.isfinite(tau)):
            raise ValueError("torques must be finite")
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise ValueError(f"n_steps must be an int >= 1, got {n_steps!r}")
        m, d = self._model, self._data
        d.ctrl[self._actuators] = np.clip(tau, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM)

        remaining = int(n_steps)
        while remaining > 0:
            pushed = self._pushed_steps_left()
            chunk = min(remaining, pushed) if pushed > 0 else remaining
            if self.config.accel_tick_mean:
                # One step at a time: after mj_step the sensors hold the values of that
                # step's start state under these torques, the acceleration it integrated.
                accel = self._sensordata[self._sensor[SENSOR_IMU_ACCEL]]
                for _ in range(chunk):
                    mujoco.mj_step(m, d)
                    self._accel_sum += accel
                self._accel_steps += chunk
            else:
                mujoco.mj_step(m, d, chunk)
            remaining -= chunk
            self._check_warnings()
        self._pushed_steps_left()  # clears a push that ended with this call

    def _clear_accel_mean(self) -> None:
        """Start a new accelerometer mean (at a reading, or when the state was set)."""
        self._accel_sum = np.zeros(3)
        self._accel_steps = 0

    def _pushed_steps_left(self) -> int:
        """Steps that still start before the push ends; clears the force once there are none."""
        if self._push_until == -math.inf:
            return 0
        left = (self._push_until - self._data.time) / self._model.opt.timestep
        steps = max(0, math.ceil(left - PUSH_STEP_TOLERANCE))
        if steps == 0:
            self._data.xfrc_applied[self._base_body, :] = 0.0
            self._push_until = -math.inf
        return steps

    def _warning_counts(self) -> np.ndarray:
        return np.array(self._data.warning.number, dtype=int)

    def _check_warnings(self) -> None:
        counts = self._warning_counts()
        new = np.flatnonzero(counts > self._warnings)
        self._warnings = counts
        if new.size:
            names = [mujoco.mjtWarning(int(i)).name for i in new]
            raise RuntimeError(f"MuJoCo warning(s) {names} at sim time {self.time:.4f} s")

    # ------------------------------------------------------------------ reading

    def _base_rotation(self) -> np.ndarray:
        """(3, 3) rotation base_link -> world from qpos (valid right after a step)."""
        mat = np.zeros(9)
        b = self._base_qpos
        mujoco.mju_quat2Mat(mat, self._qpos[b + 3 : b + 7])
        return mat.reshape(3, 3)

    def foot_contact_forces(self) -> np.ndarray:
        """(4,) N, normal floor force per foot ball, leg order, summed over its contacts.

        Uses the contacts of the last forward pass (``read()`` refreshes them).
        """
        m, d = self._model, self._data
        forces = np.zeros(len(LEGS))
        wrench = np.zeros(6)
        floor, leg_of_geom = self._floor_geom, self._leg_of_geom
        # Plain Python over a handful of contacts is faster than vectorised numpy here.
        for i, (g1, g2) in enumerate(d.contact.geom[: d.ncon].tolist()):
            other = g2 if g1 == floor else g1 if g2 == floor else None
            leg = leg_of_geom.get(other)
            if leg is not None:
                mujoco.mj_contactForce(m, d, i, wrench)
                forces[leg] += wrench[0]  # contact frame x is the normal
        return forces

    def read(self) -> SimReading:
        """A snapshot of the current state; noise on the measured channels (seeded)."""
        m, d = self._model, self._data
        # mj_step leaves derived quantities (sensors, contacts, forces) at the state before the
        # last integration; a forward pass makes them describe the current state. It changes
        # neither the state nor the warm start, so it does not alter the trajectory.
        mujoco.mj_forward(m, d)
        self._check_warnings()
        qpos, qvel, sensordata = self._qpos, self._qvel, self._sensordata
        b, v = self._base_qpos, self._base_dof
        rot = self._base_rotation()
        v_world = qvel[v : v + 3].copy()
        quat_wxyz = qpos[b + 3 : b + 7].copy()

        noise = self._rng.standard_normal(self._noise_std.size) * self._noise_std
        n_q, n_dq, n_gyro, n_accel, n_rot = (noise[i] for i in self._noise_slices)
        noisy_quat = np.zeros(4)
        mujoco.mju_mulQuat(
            noisy_quat, sensordata[self._sensor[SENSOR_IMU_QUAT]], _rotvec_to_quat_wxyz(n_rot)
        )
        gyro = sensordata[self._sensor[SENSOR_IMU_GYRO]] + n_gyro
        if self._accel_steps:
            accel = self._accel_sum / self._accel_steps + n_accel
        else:  # no step since the last reading (or the mean is off): the value now
            accel = sensordata[self._sensor[SENSOR_IMU_ACCEL]] + n_accel
        self._clear_accel_mean()
        q = qpos[self._joint_qpos] + n_q
        dq = qvel[self._joint_dof] + n_dq

        return SimReading(
            time=float(d.time),
            joint_positions=_frozen(q),
            joint_velocities=_frozen(dq),
            joint_torques=_frozen(self._actuator_force[self._actuators]),
            imu_quaternion_xyzw=_frozen(_wxyz_to_xyzw(noisy_quat)),
            imu_angular_velocity=_frozen(gyro),
            imu_linear_acceleration=_frozen(accel),
            base_position=_frozen(qpos[b : b + 3]),
            base_quaternion_xyzw=_frozen(_wxyz_to_xyzw(quat_wxyz)),
            base_linear_velocity_world=_frozen(v_world),
            base_linear_velocity_body=_frozen(rot.T @ v_world),
            base_angular_velocity_body=_frozen(qvel[v + 3 : v + 6]),
            foot_contact_forces=_frozen(self.foot_contact_forces()),
        )

    def pinocchio_configuration(self) -> np.ndarray:
        """(19,) true pinocchio q = [x y z qx qy qz qw (world), 12 joints rad, joint order]."""
        d, b = self._data, self._base_qpos
        return np.concatenate(
            [d.qpos[b : b + 3], _wxyz_to_xyzw(d.qpos[b + 3 : b + 7]), d.qpos[self._joint_qpos]]
        )

    def pinocchio_velocity(self) -> np.ndarray:
        """(18,) true pinocchio v = [v_base (3) m/s, w_base (3) rad/s, both in base_link;
        12 joint velocities rad/s, joint order]."""
        d, v = self._data, self._base_dof
        v_body = self._base_rotation().T @ d.qvel[v : v + 3]
        return np.concatenate([v_body, d.qvel[v + 3 : v + 6], d.qvel[self._joint_dof]])

    def mujoco_velocity_indices(self) -> np.ndarray:
        """(18,) int, MuJoCo dof index of each pinocchio velocity coordinate (base dofs are
        [v_world, w_body] in MuJoCo, so the first three need a rotation, see
        ``pinocchio_velocity``)."""
        return np.concatenate([np.arange(self._base_dof, self._base_dof + 6), self._joint_dof])
