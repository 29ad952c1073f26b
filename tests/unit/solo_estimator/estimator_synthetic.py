"""Synthetic sensor streams for the estimator tests: a known base motion with feet fixed on
the floor, turned into joint angles by inverse kinematics and into IMU readings exactly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from solo_estimator.orientation import quat_exp, quat_multiply, quat_to_matrix
from solo_msgs_py.robot import (
    FOOT_NAMES,
    FOOT_RADIUS,
    GRAVITY,
    STANDING_BASE_HEIGHT,
    STANDING_JOINT_POSITIONS,
    leg_slice,
    load_pinocchio_model,
)

DT = 1e-3  # s, sample period of the synthetic sensors
IK_TOLERANCE = 1e-10  # m
IK_ITERATIONS = 20
ROLL_ITERATIONS = 6


@dataclass
class SensorStream:
    """Per-sample arrays, N samples: t (N,), q (N,12), dq (N,12), quat (N,4) xyzw,
    gyro (N,3), accel (N,3), trust (N,4); truth: position (N,3), velocity (N,3) world,
    quat_true (N,4)."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    quat: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    trust: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    quat_true: np.ndarray


class LegIk:
    """Joint angles that put each foot ball centre at a given point of base_link."""

    def __init__(self) -> None:
        self.model = load_pinocchio_model()
        self.data = self.model.createData()
        self.fids = [self.model.getFrameId(n) for n in FOOT_NAMES]
        self.q = pin.neutral(self.model)
        self.q[7:] = STANDING_JOINT_POSITIONS

    def solve(self, r_body: np.ndarray) -> np.ndarray:
        """(12,) rad for foot targets (4, 3) m in base_link, warm-started from the last."""
        for _ in range(IK_ITERATIONS):
            pin.forwardKinematics(self.model, self.data, self.q)
            pin.updateFramePlacements(self.model, self.data)
            worst = 0.0
            for i, fid in enumerate(self.fids):
                err = r_body[i] - self.data.oMf[fid].translation
                worst = max(worst, float(np.max(np.abs(err))))
                jac = pin.computeFrameJacobian(
                    self.model, self.data, self.q, fid, pin.LOCAL_WORLD_ALIGNED
                )[:3, 6:][:, leg_slice(i)]
                self.q[7:][leg_slice(i)] += np.linalg.solve(jac, err)
            if worst < IK_TOLERANCE:
                break
        return self.q[7:].copy()

    def jacobians(self, q: np.ndarray) -> list[np.ndarray]:
        """Per leg (6, 3) Jacobian of the foot twist relative to the base (base_link)."""
        qf = self.q.copy()
        qf[7:] = q
        return [
            pin.computeFrameJacobian(self.model, self.data, qf, fid, pin.LOCAL_WORLD_ALIGNED)[
                :, 6:
            ][:, leg_slice(i)]
            for i, fid in enumerate(self.fids)
        ]


def standing_feet_world() -> np.ndarray:
    """(4, 3) m foot ball centres of the standing pose, balls resting on the floor z = 0."""
    model = load_pinocchio_model()
    data = model.createData()
    q = pin.neutral(model)
    q[7:] = STANDING_JOINT_POSITIONS
    pin.framesForwardKinematics(model, data, q)
    feet = np.array([data.oMf[model.getFrameId(n)].translation for n in FOOT_NAMES])
    feet[:, 2] = FOOT_RADIUS  # ball centres exactly one radius above the floor
    return feet


def make_stream(
    duration: float,
    base_velocity: np.ndarray | None = None,
    feet_offset_x: float = 0.0,
    roll_amplitude: float = 0.0,
    roll_frequency_hz: float = 1.0,
    swing_foot: int | None = None,
    swing_amplitude: float = 0.03,
    noise: dict[str, float] | None = None,
    seed: int = 0,
    rolling: bool = True,
) -> SensorStream:
    """Base at (0, 0, standing height) + ``base_velocity`` (3,) m/s · t, optional roll
    oscillation (rad, Hz); feet fixed on the floor at the standing footprint shifted by
    ``feet_offset_x`` m, their balls rolling without slip (``rolling``) or with fixed centres;
    optionally foot ``swing_foot`` moves on a circle (trust 0).
    ``noise`` keys: q rad, dq rad/s, quat rad, gyro rad/s, accel m/s² (per-sample std)."""
    noise = noise or {}
    rng = np.random.default_rng(seed)
    n = round(duration / DT) + 1
    t = np.arange(n) * DT
    ik = LegIk()
    feet_w = standing_feet_world()
    feet_w[:, 0] += feet_offset_x
    base_velocity = np.zeros(3) if base_velocity is None else np.asarray(base_velocity, float)
    out = {k: [] for k in ("q", "dq", "quat", "gyro", "accel", "trust", "pos", "vel", "qt")}
    w_roll = 2 * np.pi * roll_frequency_hz
    for tk in t:
        p = np.array([0.0, 0.0, STANDING_BASE_HEIGHT]) + base_velocity * tk
        v = base_velocity.copy()
        a = np.zeros(3)
        roll = roll_amplitude * np.sin(w_roll * tk)
        roll_rate = roll_amplitude * w_roll * np.cos(w_roll * tk)
        quat = quat_exp(np.array([roll, 0.0, 0.0]))
        rot = quat_to_matrix(quat)
        omega = np.array([roll_rate, 0.0, 0.0])  # body = world for a pure roll about x
        feet_now = feet_w.copy()
        dfeet = np.zeros((4, 3))  # m/s foot ball-centre velocities, world
        trust = np.ones(4)
        if swing_foot is not None:
            ph = 2 * np.pi * 3.0 * tk
            feet_now[swing_foot] += swing_amplitude * np.array([np.sin(ph), 0.0, 1 - np.cos(ph)])
            dfeet[swing_foot] = (
                swing_amplitude * 2 * np.pi * 3.0 * np.array([np.cos(ph), 0.0, np.sin(ph)])
            )
            trust[swing_foot] = 0.0
        r = (feet_now - p) @ rot  # R^T (p_f - p), rows
        q = ik.solve(r)
        jacs = ik.jacobians(q)
        stance = trust > 0.0
        dq = np.zeros(12)
        # A stance ball rolls: its centre moves at (R (ω + ω_leg)) × (radius ẑ), and ω_leg
        # depends on dq. Fixed-point iteration; contraction ≈ radius / leg length.
        for _ in range(ROLL_ITERATIONS):
            if rolling:
                w_leg = np.array([jacs[i][3:] @ dq[leg_slice(i)] for i in range(4)])
                v_roll = np.cross((w_leg + omega) @ rot.T, [0.0, 0.0, FOOT_RADIUS])
                dfeet[stance] = v_roll[stance]
            dr = (dfeet - v) @ rot - np.cross(omega, r)
            for i in range(4):
                dq[leg_slice(i)] = np.linalg.solve(jacs[i][:3], dr[i])
        feet_w[stance] += dfeet[stance] * DT  # the ball centres roll along
        f_imu = rot.T @ (a + np.array([0.0, 0.0, GRAVITY]))
        quat_meas = quat_multiply(quat, quat_exp(rng.normal(0.0, noise.get("quat", 0.0), 3)))
        out["q"].append(q + rng.normal(0.0, noise.get("q", 0.0), 12))
        out["dq"].append(dq + rng.normal(0.0, noise.get("dq", 0.0), 12))
        out["quat"].append(quat_meas)
        out["gyro"].append(omega + rng.normal(0.0, noise.get("gyro", 0.0), 3))
        out["accel"].append(f_imu + rng.normal(0.0, noise.get("accel", 0.0), 3))
        out["trust"].append(trust)
        out["pos"].append(p)
        out["vel"].append(v)
        out["qt"].append(quat)
    arr = {k: np.array(val) for k, val in out.items()}
    return SensorStream(
        t,
        arr["q"],
        arr["dq"],
        arr["quat"],
        arr["gyro"],
        arr["accel"],
        arr["trust"],
        arr["pos"],
        arr["vel"],
        arr["qt"],
    )


def run(estimator, stream: SensorStream):
    """Feed the whole stream; returns the list of estimates."""
    return [
        estimator.step(
            stream.t[k],
            stream.q[k],
            stream.dq[k],
            stream.quat[k],
            stream.gyro[k],
            stream.accel[k],
            stream.trust[k],
        )
        for k in range(len(stream.t))
    ]
