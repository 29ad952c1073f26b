"""Standing controller: joint PD around a pose plus gravity feed-forward (pinocchio).

It holds the robot up before the stance MPC takes over and stays as the safe fallback whenever a
controller input is missing. The feed-forward is the joint torque that statically balances the
whole robot on its stance feet:

    τ_ff = g(q)[6:] − Σ_i (J_iᵀ f_i)[6:]

with g the generalized gravity of the floating model and f_i the ground force on foot i (world
frame). The vertical forces f_i,z are the least-norm split of the weight m·g whose moments about
the centre of mass vanish (the base is then in static equilibrium too); tangential forces are 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from solo_msgs_py.convert import as_vector
from solo_msgs_py.robot import (
    FOOT_NAMES,
    GRAVITY,
    N_JOINTS,
    STANDING_JOINT_POSITIONS,
    TORQUE_LIMIT_NM,
    load_pinocchio_model,
)

N_LEGS = len(FOOT_NAMES)


@dataclass(frozen=True)
class StandingConfig:
    """Gains and pose of the standing controller.

    ``kp`` [Nm/rad], ``kd`` [Nm s/rad], ``joint_positions`` (12,) rad, ``torque_limit`` [Nm].
    """

    kp: float = 3.0  # Nm/rad
    kd: float = 0.2  # Nm s/rad
    # rad, the standing pose, joint order
    joint_positions: tuple[float, ...] = field(
        default_factory=lambda: tuple(float(x) for x in STANDING_JOINT_POSITIONS)
    )
    torque_limit: float = TORQUE_LIMIT_NM  # Nm
    gravity_feedforward: bool = True  # add the legs' gravity torques

    def __post_init__(self) -> None:
        if not (np.isfinite(self.kp) and self.kp >= 0):
            raise ValueError(f"kp must be finite and >= 0, got {self.kp}")
        if not (np.isfinite(self.kd) and self.kd >= 0):
            raise ValueError(f"kd must be finite and >= 0, got {self.kd}")
        if len(self.joint_positions) != N_JOINTS or not np.all(np.isfinite(self.joint_positions)):
            raise ValueError("joint_positions must be 12 finite angles")
        if not 0 < self.torque_limit <= TORQUE_LIMIT_NM:
            raise ValueError(
                f"torque_limit must be in (0, {TORQUE_LIMIT_NM}], got {self.torque_limit}"
            )


def weight_distribution(
    foot_positions_world: np.ndarray, com_world: np.ndarray, stance: np.ndarray, weight: float
) -> np.ndarray:
    """Vertical ground forces (4,) [N] of stance feet that carry ``weight`` with no moment.

    Least-norm solution of Σ f_i = weight, Σ f_i (x_i − x_c) = 0, Σ f_i (y_i − y_c) = 0 over the
    stance feet; negative values (CoM outside the support) are clipped to 0 and renormalised.
    """
    forces = np.zeros(N_LEGS)
    idx = np.flatnonzero(stance)
    if idx.size == 0:
        return forces
    rel = foot_positions_world[idx, :2] - com_world[:2]
    a = np.vstack([np.ones(idx.size), rel[:, 0], rel[:, 1]])
    b = np.array([weight, 0.0, 0.0])
    f = np.linalg.lstsq(a, b, rcond=None)[0]
    f = np.clip(f, 0.0, None)
    total = f.sum()
    forces[idx] = f * (weight / total) if total > 0 else weight / idx.size
    return forces


class StandingController:
    """Joint PD + gravity feed-forward around a standing pose."""

    def __init__(self, config: StandingConfig | None = None) -> None:
        self.config = config or StandingConfig()
        self._model = load_pinocchio_model()
        self._data = self._model.createData()
        self._foot_ids = [self._model.getFrameId(n) for n in FOOT_NAMES]
        self._weight = pin.computeTotalMass(self._model) * GRAVITY
        self._q_des = np.asarray(self.config.joint_positions, dtype=float)

    def feedforward(
        self, joint_positions: np.ndarray, base_quaternion_xyzw: np.ndarray, stance: np.ndarray
    ) -> np.ndarray:
        """τ_ff (12,) Nm that statically balances the robot on its ``stance`` (4,) bool feet."""
        model, data = self._model, self._data
        q = np.zeros(model.nq)
        q[3:7] = base_quaternion_xyzw
        q[7:] = joint_positions
        tau = pin.computeGeneralizedGravity(model, data, q)[6:].copy()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q, False)
        feet = np.array([data.oMf[i].translation for i in self._foot_ids])
        fz = weight_distribution(feet, com, np.asarray(stance, dtype=bool), self._weight)
        for i, fid in enumerate(self._foot_ids):
            if fz[i] == 0.0:
                continue
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, 6:]
            tau -= jac.T @ np.array([0.0, 0.0, fz[i]])
        return tau

    def torques(
        self,
        joint_positions: np.ndarray,
        joint_velocities: np.ndarray,
        base_quaternion_xyzw: np.ndarray | None = None,
        stance: np.ndarray | None = None,
    ) -> np.ndarray:
        """Torques (12,) Nm, clamped to the limit.

        ``joint_positions`` (12,) rad, ``joint_velocities`` (12,) rad/s, joint order;
        ``base_quaternion_xyzw`` (4,) base orientation in world (level if ``None``);
        ``stance`` (4,) bool feet on the ground (all if ``None``).
        """
        cfg = self.config
        q = as_vector(joint_positions, N_JOINTS, "joint_positions")
        dq = as_vector(joint_velocities, N_JOINTS, "joint_velocities")
        tau = cfg.kp * (self._q_des - q) - cfg.kd * dq
        if cfg.gravity_feedforward:
            quat = (
                np.array([0.0, 0.0, 0.0, 1.0])
                if base_quaternion_xyzw is None
                else as_vector(base_quaternion_xyzw, 4, "base_quaternion_xyzw")
            )
            if not 0.9 < float(np.linalg.norm(quat)) < 1.1:
                raise ValueError("base_quaternion_xyzw: not a unit quaternion")
            mask = np.ones(N_LEGS, dtype=bool) if stance is None else np.asarray(stance, bool)
            if mask.shape != (N_LEGS,):
                raise ValueError(f"stance: expected 4 flags, got shape {mask.shape}")
            joint_positions = q
            tau = tau + self.feedforward(joint_positions, quat, mask)
        return np.clip(tau, -cfg.torque_limit, cfg.torque_limit)
