"""Leg references from base + foot motion, checked by finite differences in time."""

from __future__ import annotations

import numpy as np
import pytest

from solo_msgs_py.robot import STANDING_JOINT_POSITIONS
from solo_swing import kinematics as kin
from solo_swing import whole_body_ik as wbik


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _base(t: float):
    """Base pose/twist/accel: R = Rz(psi) Rx(phi), analytic derivatives (world frame)."""
    p = np.array([0.3 * t, 0.05 * np.sin(3 * t), 0.24 + 0.01 * np.sin(5 * t)])
    v = np.array([0.3, 0.15 * np.cos(3 * t), 0.05 * np.cos(5 * t)])
    a = np.array([0.0, -0.45 * np.sin(3 * t), -0.25 * np.sin(5 * t)])
    psi, dpsi, ddpsi = 0.4 * t + 0.1 * t**2, 0.4 + 0.2 * t, 0.2
    phi, dphi, ddphi = 0.1 * np.sin(4 * t), 0.4 * np.cos(4 * t), -1.6 * np.sin(4 * t)
    rz = _rz(psi)
    ez, ex = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    w = dpsi * ez + dphi * (rz @ ex)
    alpha = ddpsi * ez + ddphi * (rz @ ex) + dphi * np.cross(dpsi * ez, rz @ ex)
    return p, rz @ _rx(phi), v, w, a, alpha


def _foot(t: float, leg: int):
    """Foot world trajectory near the standing foot position of the leg."""
    p0, rot0 = _base(0.0)[:2]
    x0 = p0 + rot0 @ kin.foot_position(leg, STANDING_JOINT_POSITIONS[3 * leg : 3 * leg + 3])
    om = 2 * np.pi / 0.3
    x = x0 + np.array(
        [0.3 * t + 0.04 * np.sin(om * t), 0.01 * np.cos(om * t), 0.03 * np.sin(om * t) ** 2]
    )
    dx = np.array(
        [
            0.3 + 0.04 * om * np.cos(om * t),
            -0.01 * om * np.sin(om * t),
            0.03 * om * np.sin(2 * om * t),
        ]
    )
    ddx = np.array(
        [
            -0.04 * om**2 * np.sin(om * t),
            -0.01 * om**2 * np.cos(om * t),
            0.06 * om**2 * np.cos(2 * om * t),
        ]
    )
    return x, dx, ddx


def _refs(t: float, leg: int, method: str = "analytic", q_cur=None) -> wbik.LegReference:
    p, rot, v, w, a, alpha = _base(t)
    x, dx, ddx = _foot(t, leg)
    if q_cur is None:
        q_cur = STANDING_JOINT_POSITIONS[3 * leg : 3 * leg + 3]
    cfg = wbik.WholeBodyIkConfig(method=method)
    return wbik.leg_references(p, rot, v, w, a, alpha, x, dx, ddx, leg, q_cur, cfg)


@pytest.mark.parametrize("leg", range(4))
@pytest.mark.parametrize("t", [0.0, 0.07, 0.19])
def test_references_are_consistent_time_derivatives(leg, t):
    h = 1e-5
    ref = _refs(t, leg)
    assert ref.status == wbik.STATUS_OK
    # Position: the foot reaches the world target.
    p, rot = _base(t)[:2]
    np.testing.assert_allclose(
        p + rot @ kin.foot_position(leg, ref.q), _foot(t, leg)[0], atol=1e-12
    )
    plus, minus = _refs(t + h, leg), _refs(t - h, leg)
    np.testing.assert_allclose(ref.dq, (plus.q - minus.q) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(ref.ddq, (plus.dq - minus.dq) / (2 * h), atol=1e-4)


def test_stance_foot_held_fixed_gives_zero_world_velocity():
    leg = 2
    t = 0.1
    p, rot, v, w, a, alpha = _base(t)
    x = _foot(t, leg)[0]
    ref = wbik.leg_references(p, rot, v, w, a, alpha, x, np.zeros(3), np.zeros(3), leg, np.zeros(3))
    jac = kin.foot_jacobian(leg, ref.q)
    foot_vel = v + np.cross(w, rot @ kin.foot_position(leg, ref.q)) + rot @ jac @ ref.dq
    np.testing.assert_allclose(foot_vel, 0.0, atol=1e-12)


def test_newton_step_converges_to_analytic_solution():
    leg, t = 1, 0.05
    exact = _refs(t, leg)
    q = exact.q + np.array([0.02, -0.03, 0.04])
    errors = []
    for _ in range(4):
        q = _refs(t, leg, method="newton", q_cur=q).q
        errors.append(np.max(np.abs(q - exact.q)))
    assert errors[-1] < 1e-10
    assert errors[1] < errors[0]


def test_singular_leg_is_damped_and_finite():
    leg = 0
    # Foot target straight below the hip at full reach: knee stretched, J singular.
    target = kin.foot_position(leg, np.zeros(3))
    ref = wbik.leg_references(
        np.zeros(3),
        np.eye(3),
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        target,
        np.array([0.0, 0.0, -1.0]),
        np.zeros(3),
        leg,
        np.zeros(3),
    )
    assert ref.status in (wbik.STATUS_DAMPED, wbik.STATUS_CLAMPED)
    assert np.all(np.isfinite(ref.dq)) and np.all(np.isfinite(ref.ddq))
    assert np.max(np.abs(ref.dq)) < 200.0


def test_far_target_reports_clamped():
    ref = wbik.leg_references(
        np.zeros(3),
        np.eye(3),
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        np.array([1.0, 1.0, -1.0]),
        np.zeros(3),
        np.zeros(3),
        "FL",
        np.zeros(3),
    )
    assert ref.status == wbik.STATUS_CLAMPED
    assert np.all(np.isfinite(ref.q))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"base_R": np.diag([1.0, 1.0, -1.0])}, "base_R"),
        ({"base_R": np.eye(3) * 2}, "base_R"),
        ({"foot_vel_world": np.array([0.0, np.nan, 0.0])}, "foot_vel_world"),
        ({"base_pos": np.zeros(2)}, "base_pos"),
        ({"q_leg_current": np.zeros(4)}, "q_leg_current"),
    ],
)
def test_bad_input_raises(kwargs, match):
    args = {
        "base_pos": np.zeros(3),
        "base_R": np.eye(3),
        "base_lin_vel_world": np.zeros(3),
        "base_ang_vel_world": np.zeros(3),
        "base_lin_acc_world": np.zeros(3),
        "base_ang_acc_world": np.zeros(3),
        "foot_pos_world": np.array([0.2, 0.15, -0.2]),
        "foot_vel_world": np.zeros(3),
        "foot_acc_world": np.zeros(3),
        "leg": 0,
        "q_leg_current": np.zeros(3),
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        wbik.leg_references(**args)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "gauss"}, "method"),
        ({"knee": "sideways"}, "knee"),
        ({"singular_value_threshold": 0.0}, "singular_value_threshold"),
        ({"max_damping": float("nan")}, "max_damping"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        wbik.WholeBodyIkConfig(**kwargs)
