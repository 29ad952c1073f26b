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

from solo_swing import kinematics as kin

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

    q, dq, ddq, status = _leg_references_unchecked(
        kin.leg_index(leg), tuple(rot.ravel().tolist()), tuple(p_b.tolist()),
        tuple(v_b.tolist()), tuple(w_b.tolist()), tuple(a_b.tolist()),
        tuple(alpha_b.tolist()), tuple(x_f.tolist()), tuple(dx_f.tolist()),
        tuple(ddx_f.tolist()), tuple(q_cur.tolist()), cfg,
    )  # fmt: skip
    return LegReference(q=np.array(q), dq=np.array(dq), ddq=np.array(ddq), status=status)


# ---------------------------------------------------------------------- unchecked fast path
# Plain-float helpers for the per-tick loop: the caller has validated every input. Vectors are
# 3-tuples, matrices row-major 9-tuples (see solo_swing.kinematics).
Vec3 = kin.Vec3
Mat3 = kin.Mat3


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _mat_vec(m: Mat3, v: Vec3) -> Vec3:
    return (
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    )


def _mat_t_vec(m: Mat3, v: Vec3) -> Vec3:
    """m^T v."""
    return (
        m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
        m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
        m[2] * v[0] + m[5] * v[1] + m[8] * v[2],
    )


def _is_rotation(rot: Mat3) -> bool:
    """The test of :func:`_check_rotation` (max |R^T R - I| within tolerance, det >= 0) on a
    row-major 9-tuple."""
    a, b, c, d, e, f, g, h, i = rot
    gram = (
        a * a + d * d + g * g - 1.0,
        a * b + d * e + g * h,
        a * c + d * f + g * i,
        b * b + e * e + h * h - 1.0,
        b * c + e * f + h * i,
        c * c + f * f + i * i - 1.0,
    )
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return max(abs(x) for x in gram) <= _ROTATION_TOLERANCE and det >= 0.0


def _damped_solve3(jac: Mat3, rhs: Vec3, config: WholeBodyIkConfig) -> tuple[Vec3, bool]:
    """:func:`damped_solve` on tuples. ``sigma_min >= 2 |det J| / |J|_F^2`` (because
    ``sigma_1 sigma_2 <= |J|_F^2 / 2``), so when that bound already clears the threshold the
    undamped solve is certain and Cramer's rule replaces the SVD; otherwise the SVD decides."""
    a, b, c, d, e, f, g, h, i = jac
    co_a, co_b, co_c = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co_a + b * co_b + c * co_c
    fro2 = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    if fro2 > 0.0 and 2.0 * abs(det) >= config.singular_value_threshold * fro2:
        r0, r1, r2 = rhs
        inv_det = 1.0 / det
        # x = adj(J) rhs / det, adj(J) = cofactor matrix transposed.
        x0 = (co_a * r0 + (c * h - b * i) * r1 + (b * f - c * e) * r2) * inv_det
        x1 = (co_b * r0 + (a * i - c * g) * r1 + (c * d - a * f) * r2) * inv_det
        x2 = (co_c * r0 + (b * g - a * h) * r1 + (a * e - b * d) * r2) * inv_det
        return (x0, x1, x2), False
    x, damped = damped_solve(np.array(jac).reshape(3, 3), np.array(rhs), config)
    return (float(x[0]), float(x[1]), float(x[2])), damped


def _leg_references_unchecked(
    leg: int,
    rot: Mat3,
    p_b: Vec3,
    v_b: Vec3,
    w_b: Vec3,
    a_b: Vec3,
    alpha_b: Vec3,
    x_f: Vec3,
    dx_f: Vec3,
    ddx_f: Vec3,
    q_cur: Vec3,
    cfg: WholeBodyIkConfig,
) -> tuple[Vec3, Vec3, Vec3, str]:
    """(q, dq, ddq, status) of :func:`leg_references` without validation, as 3-tuples;
    ``leg`` index 0..3, ``rot`` row-major base_link -> world, the rest as there (3-tuples or
    3-lists of floats)."""
    target_base = _mat_t_vec(rot, (x_f[0] - p_b[0], x_f[1] - p_b[1], x_f[2] - p_b[2]))
    clamped = False
    damped = False
    if cfg.method == METHOD_ANALYTIC:
        q, clamped = kin._inverse_kinematics_unchecked(leg, target_base, cfg.knee)
    else:
        p_cur, jac_cur, _ = kin._leg_geometry(leg, *q_cur)
        err = (target_base[0] - p_cur[0], target_base[1] - p_cur[1], target_base[2] - p_cur[2])
        step, damped = _damped_solve3(jac_cur, err, cfg)
        q = (q_cur[0] + step[0], q_cur[1] + step[1], q_cur[2] + step[2])

    p_foot, jac, geometry = kin._position_jacobian(leg, *q)
    rt = _mat_vec(rot, p_foot)  # world-aligned vector base origin -> foot
    w_rt = _cross(w_b, rt)
    rhs_v = _mat_t_vec(
        rot,
        (dx_f[0] - v_b[0] - w_rt[0], dx_f[1] - v_b[1] - w_rt[1], dx_f[2] - v_b[2] - w_rt[2]),
    )
    dq, damped_v = _damped_solve3(jac, rhs_v, cfg)
    r_jdq = _mat_vec(rot, _mat_vec(jac, dq))
    al_rt = _cross(alpha_b, rt)
    w_w_rt = _cross(w_b, w_rt)
    w_r_jdq = _cross(w_b, r_jdq)
    acc_world = (
        ddx_f[0] - a_b[0] - al_rt[0] - w_w_rt[0] - 2.0 * w_r_jdq[0],
        ddx_f[1] - a_b[1] - al_rt[1] - w_w_rt[1] - 2.0 * w_r_jdq[1],
        ddx_f[2] - a_b[2] - al_rt[2] - w_w_rt[2] - 2.0 * w_r_jdq[2],
    )
    jdot_dq = kin._jacobian_dot_dq(geometry, dq)
    acc_base = _mat_t_vec(rot, acc_world)
    rhs_a = (acc_base[0] - jdot_dq[0], acc_base[1] - jdot_dq[1], acc_base[2] - jdot_dq[2])
    ddq, damped_a = _damped_solve3(jac, rhs_a, cfg)

    if clamped:
        status = STATUS_CLAMPED
    elif damped or damped_v or damped_a:
        status = STATUS_DAMPED
    else:
        status = STATUS_OK
    return q, dq, ddq, status
