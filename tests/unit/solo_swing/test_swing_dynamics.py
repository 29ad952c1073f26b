"""Leg dynamics against pinocchio on a fixed-base single-leg model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solo_swing import dynamics as dyn


def _sample(rng: np.random.Generator):
    q = rng.uniform(-np.pi, np.pi, 3)
    dq = rng.uniform(-20.0, 20.0, 3)
    ddq = rng.uniform(-200.0, 200.0, 3)
    return q, dq, ddq


def test_urdf_parameters_match_pinocchio_link_inertias(pin_model):
    for leg in range(4):
        theta = dyn.urdf_parameters(leg)
        assert theta.shape == (30,)
        for k, suffix in enumerate(("HAA", "HFE", "KFE")):
            jid = pin_model.getJointId(f"{('FL', 'FR', 'HL', 'HR')[leg]}_{suffix}")
            np.testing.assert_array_equal(
                theta[10 * k : 10 * k + 10], pin_model.inertias[jid].toDynamicParameters()
            )
    # Lower leg includes the foot mass (0.03070 + 0.00694 kg).
    np.testing.assert_allclose(dyn.urdf_parameters("FL")[20], 0.03070001 + 0.00693606)


@pytest.mark.parametrize("leg", range(4))
def test_m_c_g_match_pinocchio(leg, fixed_leg_models):
    model = fixed_leg_models[leg]
    data = model.createData()
    leg_dyn = dyn.LegDynamics(leg)
    theta = dyn.urdf_parameters(leg)
    rng = np.random.default_rng(leg)
    for _ in range(20):
        q, dq, ddq = _sample(rng)
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        np.testing.assert_allclose(leg_dyn.mass_matrix(q, theta), mass, atol=1e-9, rtol=0)
        grav = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(leg_dyn.gravity(q, theta), grav, atol=1e-9, rtol=0)
        c_dq = pin.nonLinearEffects(model, data, q, dq) - grav
        np.testing.assert_allclose(
            leg_dyn.coriolis_matrix(q, dq, theta) @ dq, c_dq, atol=1e-9, rtol=0
        )
        tau = pin.rnea(model, data, q, dq, ddq)
        np.testing.assert_allclose(leg_dyn.inverse_dynamics(q, dq, ddq, theta), tau, atol=1e-9)
        m_, c_, g_ = leg_dyn.terms(q, dq, theta)
        np.testing.assert_allclose(m_ @ ddq + c_ @ dq + g_, tau, atol=1e-9)


def test_gravity_for_tilted_base_matches_pinocchio(pin_model, floating_q):
    data = pin_model.createData()
    rng = np.random.default_rng(5)
    leg_dyn = dyn.LegDynamics("HL")
    theta = dyn.urdf_parameters("HL")
    for _ in range(10):
        rot = pin.exp3(rng.normal(size=3))
        q12 = rng.uniform(-1.0, 1.0, 12)
        qf = floating_q(q12)
        qf[3:7] = pin.Quaternion(rot).coeffs()
        grav = pin.computeGeneralizedGravity(pin_model, data, qf)[6 + 6 : 6 + 9]
        g_base = rot.T @ np.array([0.0, 0.0, -9.81])
        np.testing.assert_allclose(
            leg_dyn.gravity(q12[6:9], theta, gravity_base=g_base), grav, atol=1e-9
        )


@pytest.mark.parametrize("leg", range(4))
def test_mass_matrix_dot_and_skew_symmetry(leg):
    leg_dyn = dyn.LegDynamics(leg)
    theta = dyn.urdf_parameters(leg)
    rng = np.random.default_rng(10 + leg)
    h = 1e-6
    for _ in range(20):
        q, dq, _ = _sample(rng)
        m_dot = leg_dyn.mass_matrix_dot(q, dq, theta)
        fd = (leg_dyn.mass_matrix(q + h * dq, theta) - leg_dyn.mass_matrix(q - h * dq, theta)) / (
            2 * h
        )
        np.testing.assert_allclose(m_dot, fd, atol=1e-9)
        skew = m_dot - 2.0 * leg_dyn.coriolis_matrix(q, dq, theta)
        np.testing.assert_allclose(skew, -skew.T, atol=1e-14)


@pytest.mark.parametrize("leg", range(4))
def test_regressor_reproduces_dynamics(leg, fixed_leg_models):
    model = fixed_leg_models[leg]
    data = model.createData()
    leg_dyn = dyn.LegDynamics(leg)
    theta = dyn.urdf_parameters(leg)
    rng = np.random.default_rng(20 + leg)
    for _ in range(20):
        q, dq, ddq = _sample(rng)
        dq_r = rng.uniform(-20.0, 20.0, 3)
        # Inverse-dynamics regressor.
        y = leg_dyn.regressor(q, dq, dq, ddq)
        tau = pin.rnea(model, data, q, dq, ddq)
        np.testing.assert_allclose(y @ theta + leg_dyn.armature * ddq, tau, atol=1e-9)
        # Slotine-Li form with an independent reference velocity.
        m_, c_, g_ = leg_dyn.terms(q, dq, theta)
        y_sl = leg_dyn.regressor(q, dq, dq_r, ddq)
        np.testing.assert_allclose(
            y_sl @ theta + leg_dyn.armature * ddq, m_ @ ddq + c_ @ dq_r + g_, atol=1e-12
        )
        # Independent path: pinocchio's joint-torque regressor (armature is not in it).
        y_pin = pin.computeJointTorqueRegressor(model, data, q, dq, ddq)
        np.testing.assert_allclose(y, y_pin, atol=1e-9)


def test_axis_inertia_indices_name_the_axis_inertias():
    names = [dyn.PARAM_NAMES[i] for i in dyn.AXIS_INERTIA_INDICES]
    assert names == ["shoulder.Ixx", "upper_leg.Iyy", "lower_leg.Iyy"]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda d: d.mass_matrix(np.zeros(2), np.zeros(30)), "q"),
        (lambda d: d.mass_matrix(np.zeros(3), np.zeros(29)), "theta"),
        (lambda d: d.coriolis_matrix(np.zeros(3), np.array([0, np.nan, 0]), np.zeros(30)), "dq"),
        (lambda d: d.regressor(np.zeros(3), np.zeros(3), np.zeros(4), np.zeros(3)), "dq_r"),
        (lambda d: d.gravity(np.zeros(3), np.zeros(30), gravity_base=np.zeros(2)), "gravity"),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(ValueError, match=match):
        call(dyn.LegDynamics(0))


def test_bad_armature_raises():
    with pytest.raises(ValueError, match="armature"):
        dyn.LegDynamics(0, armature=-1.0)
