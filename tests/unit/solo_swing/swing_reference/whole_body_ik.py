"""Leg joint references from base and foot references (paper §III-C, eq. 10-18, derived).

Foot ``i`` in the world frame, with base position ``p`` (world), base orientation ``R``
(base_link -> world) and ``T_i(q_i)`` the foot in base_link (:mod:`solo_swing.kinematics`):

    x_i   = p + R T_i
    dx_i  = v + w x (R T_i) + R J_i dq_i
    ddx_i = a + alpha x (R T_i) + w x (w x (R T_i)) + 2 w x (R J_i dq_i)
            + R (J_i ddq_i + dJ_i dq_i)

with ``v, a`` the base linear velocity/acceleration and ``w, alpha`` the angular
velocity/acceleration, all in the world frame. (The paper's eq. 12-15 write
``T x R dq_ang``, which mixes a position with a rotation matrix; the rigid-body term is
``w x (R T)``. Eq. 16-17 likewise miss the ``R^T`` back to the base frame.) Solving for
the joints:

    q_i   = IK(R^T (x_i - p))                                   (analytic, or eq. 16)
    dq_i  = J_i^-1 R^T (dx_i - v - w x (R T_i))                 (eq. 17)
    ddq_i = J_i^-1 [R^T (ddx_i - a - alpha x RT - w x (w x RT) - 2 w x (R J_i dq_i))
                    - dJ_i dq_i]                                (eq. 18 with the dJ dq term)

``q_i`` comes from the analytic IK by default (``method="analytic"``); ``method="newton"``
applies the paper's eq. 16, one Newton step from the current joint angles. ``J^-1`` is
the damped least-squares inverse near singularities (stretched knee). Stance feet are held
by passing their fixed world position with zero foot velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swing_reference import kinematics as kin

METHOD_ANALYTIC = "analytic"
METHOD_NEWTON = "newton"
METHODS = (METHOD_ANALYTIC, METHOD_NEWTON)

STATUS_OK = "ok"
STATUS_DAMPED = "damped"  # J near singular: damped least-squares inverse used
STATUS_CLAMPED = "clamped"  # foot target outside the workspace: nearest point used

_ROTATION_TOLERANCE = 1e-6  # max |R^T R - I| accepted for base_R


@dataclass(frozen=True)
class WholeBodyIkConfig:
    """Settings of :func:`leg_references`.

    ``method``: ``"analytic"`` IK or ``"newton"`` (paper eq. 16, one step from the current
    joint angles). ``knee``: IK branch, see :func:`solo_swing.kinematics.inverse_kinematics`.
    ``singular_value_threshold``: smallest singular value of J (m/rad) below which damping
    starts. ``max_damping``: damping factor lambda (m/rad) reached at a singular J.
    """

    method: str = METHOD_ANALYTIC
    knee: str = kin.KNEE_DEFAULT
    singular_value_threshold: float = 0.02  # m/rad
    max_damping: float = 0.01  # m/rad

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method: expected one of {METHODS}, got {self.method!r}")
        if self.knee not in kin.KNEE_BRANCHES:
            raise ValueError(f"knee: expected one of {kin.KNEE_BRANCHES}, got {self.knee!r}")
        if not (np.isfinite(self.singular_value_threshold) and self.singular_value_threshold > 0):
            raise ValueError("singular_value_threshold: must be finite and > 0")
        if not (np.isfinite(self.max_damping) and self.max_damping > 0):
            raise ValueError("max_damping: must be finite and > 0")


class LegReference(NamedTuple):
    """Joint references of one leg: ``q`` (3,) rad, ``dq`` (3,) rad/s, ``ddq`` (3,) rad/s^2,
    ``status`` ``"ok"``, ``"damped"`` or ``"clamped"``."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    status: str


def damped_solve(
    jac: np.ndarray, rhs: np.ndarray, config: WholeBodyIkConfig
) -> tuple[np.ndarray, bool]:
    """(x (3,), damped: bool) solving ``jac x = rhs`` by damped least squares near
    singularities (lambda^2 = max_damping^2 (1 - (sigma_min / threshold)^2))."""
    u, sigma, vt = np.linalg.svd(jac)
    sigma_min = sigma[-1]
    if sigma_min >= config.singular_value_threshold:
        return np.linalg.solve(jac, rhs), False
    lam2 = config.max_damping**2 * (1.0 - (sigma_min / config.singular_value_threshold) ** 2)
    return vt.T @ ((sigma / (sigma**2 + lam2)) * (u.T @ rhs)), True


def _check_rotation(name: str, value: object) -> np.ndarray:
    rot = np.asarray(value, dtype=float)
    if rot.shape != (3, 3):
        raise ValueError(f"{name}: expected shape (3, 3), got {rot.shape}")
    if not np.all(np.isfinite(rot)):
        raise ValueError(f"{name}: must be finite")
    if np.max(np.abs(rot.T @ rot - np.eye(3))) > _ROTATION_TOLERANCE or np.linalg.det(rot) < 0:
        raise ValueError(f"{name}: not a rotation matrix")
    return rot


def leg_references(
    base_pos: np.ndarray,
    base_R: np.ndarray,
    base_lin_vel_world: np.ndarray,
    base_ang_vel_world: np.ndarray,
    base_lin_acc_world: np.ndarray,
    base_ang_acc_world: np.ndarray,
    foot_pos_world: np.ndarray,
    foot_vel_world: np.ndarray,
    foot_acc_world: np.ndarray,
    leg: int | str,
    q_leg_current: np.ndarray,
    config: WholeBodyIkConfig | None = None,
) -> LegReference:
    """Joint position/velocity/acceleration references of one leg.

    Base: ``base_pos`` (3,) m world, ``base_R`` (3, 3) base_link -> world,
    ``base_lin_vel_world`` (3,) m/s, ``base_ang_vel_world`` (3,) rad/s,
    ``base_lin_acc_world`` (3,) m/s^2, ``base_ang_acc_world`` (3,) rad/s^2, all in world.
    These are the base state the references are computed for (the estimated or the
    reference base motion of tasks 1-2). Foot: ``foot_pos_world``/``foot_vel_world``/
    ``foot_acc_world`` (3,) world, m, m/s, m/s^2 (foot ball centre). ``q_leg_current``:
    (3,) rad, the measured joints (start of the Newton step; unused by the analytic IK
    except for validation).
    """
    cfg = config if config is not None else WholeBodyIkConfig()
    p_b = kin.check_vector("base_pos", base_pos, 3)
    rot = _check_rotation("base_R", base_R)
    v_b = kin.check_vector("base_lin_vel_world", base_lin_vel_world, 3)
    w_b = kin.check_vector("base_ang_vel_world", base_ang_vel_world, 3)
    a_b = kin.check_vector("base_lin_acc_world", base_lin_acc_world, 3)
    alpha_b = kin.check_vector("base_ang_acc_world", base_ang_acc_world, 3)
    x_f = kin.check_vector("foot_pos_world", foot_pos_world, 3)
    dx_f = kin.check_vector("foot_vel_world", foot_vel_world, 3)
    ddx_f = kin.check_vector("foot_acc_world", foot_acc_world, 3)
    q_cur = kin.check_vector("q_leg_current", q_leg_current, 3)

    target_base = rot.T @ (x_f - p_b)
    clamped = False
    damped = False
    if cfg.method == METHOD_ANALYTIC:
        ik = kin.inverse_kinematics(leg, target_base, knee=cfg.knee)
        q = ik.q
        clamped = ik.status == kin.IK_CLAMPED
    else:
        step, damped = damped_solve(
            kin.foot_jacobian(leg, q_cur), target_base - kin.foot_position(leg, q_cur), cfg
        )
        q = q_cur + step

    jac = kin.foot_jacobian(leg, q)
    rt = rot @ kin.foot_position(leg, q)  # (3,) world-aligned vector base origin -> foot
    dq, damped_v = damped_solve(jac, rot.T @ (dx_f - v_b - kin.cross3(w_b, rt)), cfg)
    r_jdq = rot @ (jac @ dq)
    acc_world = (
        ddx_f
        - a_b
        - kin.cross3(alpha_b, rt)
        - kin.cross3(w_b, kin.cross3(w_b, rt))
        - 2.0 * kin.cross3(w_b, r_jdq)
    )
    rhs = rot.T @ acc_world - kin.foot_jacobian_dot(leg, q, dq) @ dq
    ddq, damped_a = damped_solve(jac, rhs, cfg)

    if clamped:
        status = STATUS_CLAMPED
    elif damped or damped_v or damped_a:
        status = STATUS_DAMPED
    else:
        status = STATUS_OK
    return LegReference(q=q, dq=dq, ddq=ddq, status=status)
