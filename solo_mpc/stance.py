"""Joint torques of the stance legs that realise the MPC ground reaction forces.

Derivation. The floating-base equations of motion with contact forces are

    M(q) v̇ + h(q, v) = Sᵀ τ + Σ_i J_i(q)ᵀ λ_i,

with ``λ_i`` (3,) the force the ground applies on foot ``i`` (world frame) and ``J_i`` (3, 18)
the linear Jacobian of the foot centre in the LOCAL_WORLD_ALIGNED frame (world orientation).
The joint rows of a leg at rest (v = 0, v̇ = 0) give ``0 = τ_leg − g_leg(q) + J_leg,iᵀ λ_i``, so

    τ_leg = g_leg(q) − J_leg,iᵀ λ_i = g_leg(q) − J_b,iᵀ Rᵀ λ_i,

where ``J_leg,i = R J_b,i`` (J_b the 3 × 3 foot Jacobian in the base frame, R base → world).
The minus sign is Newton's third law: to be pushed by ``λ_i`` the leg pushes the ground with
``−λ_i``. ``g_leg`` (generalized gravity of the full floating model, joint rows) holds the
leg's own links up; the MPC forces already carry the whole robot mass. When the forces also
balance the base rows (Σ λ_i = m g and zero moment about the CoM), the whole robot is in static
equilibrium (checked against pinocchio ABA in the tests).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from solo_msgs_py.robot import FOOT_NAMES, JOINTS_PER_LEG, TORQUE_LIMIT_NM, load_pinocchio_model

N_FEET = len(FOOT_NAMES)
NQ = 19  # pinocchio configuration size (floating base)
BASE_DOF = 6  # free-flyer velocity dimension
QUAT_NORM_TOLERANCE = 1e-3  # unitless, accepted deviation of |quaternion| from 1


@dataclasses.dataclass(frozen=True)
class StanceTorques:
    """tau: (12,) joint torques, Nm, joint order (zeros for non-stance legs), clipped.
    tau_unclipped: (12,) the same before clipping. clipped: True if any joint hit the limit.
    status: "ok" or "clipped".
    """

    tau: np.ndarray
    tau_unclipped: np.ndarray
    clipped: bool
    status: str


@dataclasses.dataclass(frozen=True)
class StanceKinematics:
    """What the stance torques need at one configuration, copied out of pinocchio's data (a
    later computation at another configuration leaves it as it is), so that one tick computes
    it once (:meth:`StanceTorqueMapper.kinematics_at`).

    feet: (4, 3) foot ball centres, world m. jacobians: (4, 3, 3) ``J_leg,i``, each foot's
    linear Jacobian (LOCAL_WORLD_ALIGNED) in its own leg's joints. gravity: (12,) the legs'
    generalized gravity, Nm (zeros without gravity compensation).
    """

    feet: np.ndarray
    jacobians: np.ndarray
    gravity: np.ndarray


class StanceTorqueMapper:
    """Map world-frame foot forces to stance-leg joint torques with pinocchio Jacobians."""

    def __init__(
        self,
        torque_limit: float = TORQUE_LIMIT_NM,
        gravity_compensation: bool = True,
        model: pin.Model | None = None,
    ) -> None:
        """torque_limit: Nm, symmetric clip. gravity_compensation: add the legs' own
        generalized gravity (joint rows of the floating model). model: pinocchio floating-base
        Solo-12 model (default ``load_pinocchio_model()``)."""
        if not np.isfinite(torque_limit) or torque_limit <= 0.0:
            raise ValueError(f"torque_limit must be finite and > 0, got {torque_limit!r}")
        self.model = model if model is not None else load_pinocchio_model()
        self.data = self.model.createData()
        self.torque_limit = float(torque_limit)
        self.gravity_compensation = bool(gravity_compensation)
        self._foot_ids = [self.model.getFrameId(name) for name in FOOT_NAMES]
        # Per leg: its Jacobian columns in the floating model and its joints in (12,).
        self._leg_columns = [
            slice(BASE_DOF + JOINTS_PER_LEG * leg, BASE_DOF + JOINTS_PER_LEG * (leg + 1))
            for leg in range(N_FEET)
        ]
        self._leg_joints = [
            slice(JOINTS_PER_LEG * leg, JOINTS_PER_LEG * (leg + 1)) for leg in range(N_FEET)
        ]

    def foot_positions(self, q_pin: np.ndarray) -> np.ndarray:
        """(4, 3) foot ball centres in the world frame, m, for pinocchio q (19,)."""
        return self._foot_positions_unchecked(self._check_q(q_pin))

    def _foot_positions_unchecked(self, q_pin: np.ndarray) -> np.ndarray:
        """:meth:`foot_positions` of a validated ``q_pin``."""
        pin.framesForwardKinematics(self.model, self.data, q_pin)
        return np.array([self.data.oMf[fid].translation for fid in self._foot_ids])

    def force_to_torque(self, q_pin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The stance torques as an affine map of the foot forces at ``q_pin`` (19,):
        ``τ_leg,i = offset[i] + gain[i] @ f_i`` (the module doc's formula, before clipping).

        gain: (4, 3, 3) Nm/N, ``−J_leg,iᵀ`` (world-frame forces). offset: (4, 3) Nm, the legs'
        own gravity torques (zeros without gravity compensation).
        """
        return self._force_to_torque_unchecked(self._check_q(q_pin))

    def _force_to_torque_unchecked(self, q_pin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`force_to_torque` of a validated ``q_pin``."""
        gravity = self._kinematics(q_pin)
        gain = np.stack([-self._leg_jacobian(leg).T for leg in range(N_FEET)])
        return gain, gravity.reshape(N_FEET, JOINTS_PER_LEG)

    def _kinematics(self, q_pin: np.ndarray) -> np.ndarray:
        """Joint Jacobians and frame placements at ``q_pin`` into ``self.data``; returns the
        legs' generalized gravity (12,) Nm (zeros without gravity compensation)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q_pin)
        pin.updateFramePlacements(model, data)
        if self.gravity_compensation:
            return pin.computeGeneralizedGravity(model, data, q_pin)[BASE_DOF:]
        return np.zeros(model.nv - BASE_DOF)

    def _leg_jacobian(self, leg: int) -> np.ndarray:
        """(3, 3) linear Jacobian of foot ``leg`` in the LOCAL_WORLD_ALIGNED frame, its leg's
        joint columns, after :meth:`_kinematics`."""
        jac = pin.getFrameJacobian(
            self.model, self.data, self._foot_ids[leg], pin.LOCAL_WORLD_ALIGNED
        )
        return jac[:3, self._leg_columns[leg]]

    def torques(
        self, q_pin: np.ndarray, forces_world: np.ndarray, stance_mask: np.ndarray
    ) -> StanceTorques:
        """Stance-leg torques for ground forces ``forces_world`` (4, 3), world frame, N.

        q_pin: (19,) pinocchio configuration [x y z qx qy qz qw, 12 joints] (m, rad).
        stance_mask: (4,) bool, legs FL FR HL HR in stance; the others get zero torque.
        """
        q_pin = self._check_q(q_pin)
        forces = np.asarray(forces_world, dtype=float)
        if forces.shape != (N_FEET, 3) or not np.isfinite(forces).all():
            raise ValueError(f"forces_world must be finite with shape (4, 3), got {forces.shape}")
        return self._torques_unchecked(q_pin, forces, check_stance_mask(stance_mask))

    def kinematics_at(self, q_pin: np.ndarray) -> StanceKinematics:
        """:class:`StanceKinematics` at pinocchio q (19,)."""
        return self._kinematics_at_unchecked(self._check_q(q_pin))

    def _kinematics_at_unchecked(self, q_pin: np.ndarray) -> StanceKinematics:
        """:meth:`kinematics_at` of a validated ``q_pin``."""
        gravity = self._kinematics(q_pin)  # (pinocchio returns its results as copies)
        return StanceKinematics(
            feet=np.array([self.data.oMf[fid].translation for fid in self._foot_ids]),
            jacobians=np.stack([self._leg_jacobian(leg) for leg in range(N_FEET)]),
            gravity=gravity,
        )

    def _torques_unchecked(
        self, q_pin: np.ndarray, forces: np.ndarray, mask: np.ndarray
    ) -> StanceTorques:
        """:meth:`torques` on validated inputs (``mask`` a (4,) bool array)."""
        return self._torques_from(self._kinematics_at_unchecked(q_pin), forces, mask)

    def _torques_from(
        self, kinematics: StanceKinematics, forces: np.ndarray, mask: np.ndarray
    ) -> StanceTorques:
        """:meth:`torques` at ``kinematics`` (validated forces, ``mask`` a (4,) bool array)."""
        gravity, jacobians = kinematics.gravity, kinematics.jacobians
        tau = np.zeros(self.model.nv - BASE_DOF)
        for leg, in_stance in enumerate(mask.tolist()):
            if in_stance:
                joints = self._leg_joints[leg]
                tau[joints] = gravity[joints] - jacobians[leg].T @ forces[leg]
        # np.minimum/np.maximum: np.clip's Python wrapper costs more than the clip itself.
        clipped_tau = np.minimum(np.maximum(tau, -self.torque_limit), self.torque_limit)
        clipped = np.count_nonzero(clipped_tau != tau) > 0
        return StanceTorques(
            tau=clipped_tau,
            tau_unclipped=tau,
            clipped=clipped,
            status="clipped" if clipped else "ok",
        )

    @staticmethod
    def _check_q(q_pin: np.ndarray) -> np.ndarray:
        q_pin = np.asarray(q_pin, dtype=float)
        if q_pin.shape != (NQ,) or not np.isfinite(q_pin).all():
            raise ValueError(f"q_pin must be finite with shape (19,), got {q_pin.shape}")
        quat = q_pin[3:7]
        quat_norm = math.sqrt(quat.dot(quat))  # = np.linalg.norm(quat), bit for bit
        if abs(quat_norm - 1.0) > QUAT_NORM_TOLERANCE:
            raise ValueError(f"q_pin quaternion must be unit, norm is {quat_norm:.6f}")
        return q_pin


def check_stance_mask(stance_mask: object) -> np.ndarray:
    """``stance_mask`` as a (4,) bool array; ``ValueError`` if it is not (4,)."""
    mask = np.asarray(stance_mask)
    if mask.shape != (N_FEET,):
        raise ValueError(f"stance_mask must have shape (4,), got {mask.shape}")
    return mask.astype(bool)
