"""Adaptive computed-torque controller: control law, Lyapunov design, adaptation."""

from __future__ import annotations

import numpy as np
import pytest

from solo_swing import adaptive as ad
from solo_swing import bench
from solo_swing import dynamics as dyn

LAWS = [ad.LAW_SLOTINE_LI, ad.LAW_COMPUTED_TORQUE]


@pytest.fixture(scope="module")
def sim_and_traj():
    return bench.build_sim(0), bench.swing_trajectory(0)


@pytest.mark.parametrize("law", LAWS)
def test_exact_model_on_trajectory_gives_inverse_dynamics(law):
    theta = dyn.urdf_parameters(0)
    ctrl = ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(law=law), theta)
    rng = np.random.default_rng(0)
    leg_dyn = dyn.LegDynamics(0)
    for _ in range(10):
        q, dq, ddq = rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3), rng.uniform(-50, 50, 3)
        np.testing.assert_allclose(
            ctrl.torque(q, dq, q, dq, ddq), leg_dyn.inverse_dynamics(q, dq, ddq, theta), atol=1e-12
        )


def test_feedback_terms_have_the_stabilising_sign():
    theta = dyn.urdf_parameters(0)
    q_des, zeros = np.array([0.0, 0.8, -1.6]), np.zeros(3)
    for law in LAWS:
        ctrl = ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(law=law), theta)
        base = ctrl.torque(q_des, zeros, q_des, zeros, zeros)
        # Leg ahead of the reference: the correction pushes it back.
        ahead = ctrl.torque(q_des + 0.01, zeros, q_des, zeros, zeros)
        gravity_change = dyn.LegDynamics(0).gravity(q_des + 0.01, theta) - dyn.LegDynamics(
            0
        ).gravity(q_des, theta)
        assert np.all((ahead - base - gravity_change) < 0.0)


def test_lyapunov_matrix_solves_the_equation():
    cfg = ad.AdaptiveConfig(kp=(5.0, 6.0, 7.0), kd=(3.0, 2.0, 4.0), q_lyapunov=(1, 2, 3, 4, 5, 6))
    p = cfg.lyapunov_matrix()
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.diag(cfg.kp), -np.diag(cfg.kd)]])
    np.testing.assert_allclose(a.T @ p + p @ a, -np.diag(cfg.q_lyapunov), atol=1e-12)
    np.testing.assert_allclose(p, p.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(p) > 0.0)


def _torque_prediction_error(theta: np.ndarray, traj: bench.Trajectory) -> float:
    """RMS (Nm) of Y theta - tau_true over the reference trajectory."""
    leg_dyn = dyn.LegDynamics(0)
    truth = dyn.urdf_parameters(0)
    errs = []
    for k in range(0, traj.q.shape[0], 5):
        y = leg_dyn.regressor(traj.q[k], traj.dq[k], traj.dq[k], traj.ddq[k])
        errs.append(y @ (theta - truth))
    return float(np.sqrt(np.mean(np.square(errs))))


@pytest.mark.parametrize(
    ("law", "cycles", "max_ratio"), [("slotine_li", 6, 0.2), ("computed_torque", 12, 0.8)]
)
def test_estimates_move_toward_true_values_in_simulation(sim_and_traj, law, cycles, max_ratio):
    sim, traj = sim_and_traj
    truth = dyn.urdf_parameters(0)
    # 3x off is beyond the default change box (2x): the law's own convergence is tested.
    cfg = ad.AdaptiveConfig(law=law, max_change_ratio=np.inf)
    ctrl = ad.AdaptiveComputedTorque(0, cfg, 3.0 * truth)
    before = _torque_prediction_error(ctrl.params, traj)
    assert bench.simulate(sim, traj, ctrl, cycles, True, 0).mujoco_warnings == 0
    after = _torque_prediction_error(ctrl.params, traj)
    assert after < max_ratio * before, (after, before)
    if law == ad.LAW_SLOTINE_LI:
        # Well-excited parameters individually approach the truth: the upper-leg mass
        # moment along z (HFE gravity torque) and the lower-leg mass.
        for idx in (13, 20):
            assert abs(ctrl.params[idx] - truth[idx]) < 0.8 * abs(3.0 * truth[idx] - truth[idx])


def test_axis_inertia_set_adapts_only_three_parameters():
    truth = dyn.urdf_parameters(0)
    ctrl = ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(adapted="axis_inertias"), 2 * truth)
    q_des, zeros = np.array([0.0, 0.8, -1.6]), np.zeros(3)
    for _ in range(50):
        out = ctrl.step(q_des + 0.1, np.ones(3), q_des, zeros, np.full(3, 10.0), 0.001)
        assert out.status == ad.STATUS_ADAPTED
    changed = np.flatnonzero(ctrl.params != 2 * truth)
    np.testing.assert_array_equal(np.sort(changed), np.sort(dyn.AXIS_INERTIA_INDICES))


@pytest.mark.parametrize("law", LAWS)
def test_dead_zone_stops_drift_under_noise(law):
    truth = dyn.urdf_parameters(0)
    cfg = ad.AdaptiveConfig(law=law, dead_zone=0.05)
    ctrl = ad.AdaptiveComputedTorque(0, cfg, truth)
    rng = np.random.default_rng(3)
    q_des, zeros = np.array([0.0, 0.8, -1.6]), np.zeros(3)
    for _ in range(2000):
        noise_q = rng.normal(scale=1e-4, size=3)
        noise_dq = rng.normal(scale=5e-3, size=3)
        out = ctrl.step(q_des + noise_q, noise_dq, q_des, zeros, zeros, 0.001, ddq=zeros)
        assert out.status == ad.STATUS_DEAD_ZONE
    np.testing.assert_array_equal(ctrl.params, truth)
    # Without a dead zone the same noise moves the estimates (the test can fail).
    free = ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(law=law, dead_zone=0.0), truth)
    for _ in range(200):
        free.step(q_des + rng.normal(scale=1e-4, size=3), rng.normal(scale=5e-3, size=3),
                  q_des, zeros, zeros, 0.001, ddq=zeros)  # fmt: skip
    assert np.any(free.params != truth)


@pytest.mark.parametrize("physical", [False, True])
def test_projection_keeps_estimates_inside_bounds(physical):
    truth = dyn.urdf_parameters(0)
    # No change box: the absolute bounds and the M_hat guard are what is tested here.
    cfg = ad.AdaptiveConfig(
        gamma=1e6, dead_zone=0.0, physical_consistency=physical, max_change_ratio=np.inf
    )
    ctrl = ad.AdaptiveComputedTorque(0, cfg, truth)
    leg_dyn = dyn.LegDynamics(0)
    lower, upper = cfg.bounds()
    rng = np.random.default_rng(4)
    statuses = set()
    for _ in range(200):
        q = rng.uniform(-1, 1, 3)
        out = ctrl.step(q, rng.uniform(-10, 10, 3), q + rng.normal(scale=0.3, size=3),
                        rng.uniform(-10, 10, 3), rng.uniform(-100, 100, 3), 0.001)  # fmt: skip
        statuses.add(out.status)
        p = ctrl.params
        assert np.all(p >= lower) and np.all(p <= upper)
        assert np.all(p[dyn.MASS_INDICES] > 0) and np.all(p[dyn.DIAGONAL_INERTIA_INDICES] > 0)
        if out.status == ad.STATUS_ADAPTED:
            # M_hat stays invertible where the update was made.
            assert np.linalg.eigvalsh(leg_dyn.mass_matrix(q, p))[0] >= 0.5 * 3.645e-4
        if physical:
            for k in range(3):
                assert dyn.link_is_physical(p[10 * k : 10 * k + 10])
    assert ad.STATUS_REJECTED in statuses  # the guards were exercised
    if physical:
        # Physical links: M_hat >= armature at every pose.
        for _ in range(50):
            m_hat = leg_dyn.mass_matrix(rng.uniform(-np.pi, np.pi, 3), ctrl.params)
            assert np.linalg.eigvalsh(m_hat)[0] >= 3.645e-4 * (1 - 1e-9)


def test_change_bounds_are_a_factor_for_positive_and_a_width_for_signed_parameters():
    theta0 = dyn.urdf_parameters(2)
    lower, upper = ad.change_bounds(theta0, 2.0)
    positive = np.concatenate([dyn.MASS_INDICES, dyn.DIAGONAL_INERTIA_INDICES])
    np.testing.assert_allclose(lower[positive], theta0[positive] / 2.0)
    np.testing.assert_allclose(upper[positive], theta0[positive] * 2.0)
    signed = np.setdiff1d(np.arange(dyn.N_PARAMS), positive)
    width = np.maximum(np.abs(theta0[signed]), 0.1 * ad.parameter_scales()[signed])
    np.testing.assert_allclose(upper[signed] - theta0[signed], width)
    np.testing.assert_allclose(theta0[signed] - lower[signed], width)
    assert np.all(upper[signed] > lower[signed])  # a nominal zero may still move
    off_lower, off_upper = ad.change_bounds(theta0, np.inf)
    assert np.all(off_lower == -np.inf) and np.all(off_upper == np.inf)


@pytest.mark.parametrize("ratio", [1.0, 0.5, np.nan])
def test_change_ratio_below_one_is_refused_by_name(ratio):
    if ratio >= 1.0:
        ad.AdaptiveConfig(max_change_ratio=ratio)  # 1.0: estimates frozen, valid
        return
    with pytest.raises(ValueError, match="max_change_ratio"):
        ad.AdaptiveConfig(max_change_ratio=ratio)


def test_default_box_holds_the_estimates_near_their_initial_values():
    """A huge adaptation gain on random tracking errors (what delayed torques look like to the
    law) moves the estimates to the edge of the box, never past it."""
    theta0 = dyn.urdf_parameters(0)
    cfg = ad.AdaptiveConfig(gamma=1e6, dead_zone=0.0)
    ctrl = ad.AdaptiveComputedTorque(0, cfg, theta0)
    lower, upper = ad.change_bounds(theta0, cfg.max_change_ratio)
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = rng.uniform(-1, 1, 3)
        ctrl.step(q, rng.uniform(-10, 10, 3), q + rng.normal(scale=0.3, size=3),
                  rng.uniform(-10, 10, 3), rng.uniform(-100, 100, 3), 0.001)  # fmt: skip
        p = ctrl.params
        assert np.all(p >= lower - 1e-15) and np.all(p <= upper + 1e-15)
    moved = np.abs(ctrl.params - theta0) > 1e-9
    assert moved.sum() > 10  # it did adapt
    at_edge = np.isclose(ctrl.params, lower) | np.isclose(ctrl.params, upper)
    assert at_edge.any()  # and the box is what stopped it


def test_link_is_physical():
    truth = dyn.urdf_parameters(0)
    for k in range(3):
        assert dyn.link_is_physical(truth[10 * k : 10 * k + 10])
    bad = truth[:10].copy()
    bad[4] = 0.0  # Ixx about the origin zero while the com is off the x axis
    assert not dyn.link_is_physical(bad)
    bad = truth[:10].copy()
    bad[0] = -0.1
    assert not dyn.link_is_physical(bad)


def test_sigma_modification_pulls_back_to_initial_estimate():
    truth = dyn.urdf_parameters(0)
    ctrl = ad.AdaptiveComputedTorque(
        0, ad.AdaptiveConfig(gamma=0.0, sigma=10.0, dead_zone=0.0), truth
    )
    ctrl.reset(1.2 * truth)
    q, zeros = np.array([0.0, 0.8, -1.6]), np.zeros(3)
    for _ in range(100):
        ctrl.step(q + 0.1, zeros, q, zeros, zeros, 0.001)
    moved = np.abs(ctrl.params - truth)
    assert np.all(moved <= np.abs(0.2 * truth) * np.exp(-0.9) + 1e-15)


def test_saturated_and_frozen_steps_do_not_adapt_and_reset_restores():
    truth = dyn.urdf_parameters(0)
    ctrl = ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(dead_zone=0.0), 2 * truth)
    q, zeros = np.array([0.0, 0.8, -1.6]), np.zeros(3)
    out = ctrl.step(q + 0.5, zeros, q, zeros, zeros, 0.001, torque_limit=1e-6)
    assert out.status == ad.STATUS_SATURATED
    assert ctrl.step(q + 0.5, zeros, q, zeros, zeros, 0.001, adapt=False).status == ad.STATUS_FROZEN
    np.testing.assert_array_equal(ctrl.params, 2 * truth)
    assert ctrl.step(q + 0.5, zeros, q, zeros, zeros, 0.001).status == ad.STATUS_ADAPTED
    assert np.any(ctrl.params != 2 * truth)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.params, 2 * truth)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"law": "mrac"}, "law"),
        ({"adapted": "some"}, "adapted"),
        ({"kp": (1.0, 2.0)}, "kp"),
        ({"kd": (1.0, -2.0, 1.0)}, "kd"),
        ({"lambda_": (1.0, float("nan"), 1.0)}, "lambda_"),
        ({"kd_slotine": (0.0, 1.0, 1.0)}, "kd_slotine"),
        ({"q_lyapunov": (1.0,) * 5}, "q_lyapunov"),
        ({"gamma": -1.0}, "gamma"),
        ({"gamma_ct": float("inf")}, "gamma_ct"),
        ({"dead_zone": -0.1}, "dead_zone"),
        ({"sigma": float("nan")}, "sigma"),
        ({"dt": 0.0}, "dt"),
        ({"acceleration_filter_tau": -1.0}, "acceleration_filter_tau"),
        ({"lower_bounds": (0.0,) * 3}, "lower_bounds"),
        ({"lower_bounds": (1.0,) * 30, "upper_bounds": (0.0,) * 30}, "lower_bounds"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ad.AdaptiveConfig(**kwargs)


def test_bad_inputs_raise():
    truth = dyn.urdf_parameters(0)
    with pytest.raises(ValueError, match="initial_params"):
        ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(), -truth)
    with pytest.raises(ValueError, match="initial_params"):
        ad.AdaptiveComputedTorque(0, ad.AdaptiveConfig(), truth[:3])
    ctrl = ad.AdaptiveComputedTorque(0)
    z = np.zeros(3)
    with pytest.raises(ValueError, match="q_des"):
        ctrl.torque(z, z, np.full(3, np.nan), z, z)
    with pytest.raises(ValueError, match="dt"):
        ctrl.step(z, z, z, z, z, dt=-1.0)
    with pytest.raises(ValueError, match="ddq"):
        ctrl.step(z, z, z, z, z, 0.001, ddq=np.zeros(2))
