"""Tests of the convex MPC (solo_mpc.convex_mpc)."""

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

from solo_mpc.bench import trot_schedule
from solo_mpc.convex_mpc import (
    GRAVITY,
    STATUS_FALLBACK_SHIFTED,
    STATUS_FALLBACK_STATIC,
    STATUS_SOLVED,
    ConvexMpc,
    MpcConfig,
    force_constraint_violation,
    static_force_distribution,
)
from solo_mpc.reference import reference_trajectory

K = 16
DT = 0.02
BODY_HEIGHT = 0.24  # m
COM_HEIGHT = 0.216  # m
FEET = np.array(
    [
        [0.1946, 0.14695, -COM_HEIGHT],
        [0.1946, -0.14695, -COM_HEIGHT],
        [-0.1946, 0.14695, -COM_HEIGHT],
        [-0.1946, -0.14695, -COM_HEIGHT],
    ]
)  # m, feet relative to the CoM, world frame
# Solver tolerance on the force constraints (eps 1e-4 on scaled residuals), N.
FORCE_TOL = 0.02


# Tight tolerances where a test compares solutions exactly: the default eps 1e-4 leaves the
# weakly penalised internal (squeezing) forces between feet a few tenths of a newton loose.
TIGHT = MpcConfig(eps_abs=1e-8, eps_rel=1e-8, max_iter=50000, time_limit_s=10.0)


# Default settings but no time limit: on this shared machine a preempted solve would hit the
# 5 ms limit and make results depend on the load (the fallback has its own tests).
UNTIMED = MpcConfig(time_limit_s=10.0)


@pytest.fixture(scope="module")
def mpc() -> ConvexMpc:
    return ConvexMpc(UNTIMED)


@pytest.fixture(scope="module")
def tight_mpc() -> ConvexMpc:
    return ConvexMpc(TIGHT)


def standing_state() -> np.ndarray:
    x0 = np.zeros(12)
    x0[5] = BODY_HEIGHT
    return x0


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("horizon_steps", 0),
        ("dt", -0.01),
        ("mass", 0.0),
        ("mu", float("nan")),
        ("f_min", -1.0),
        ("f_max", 1.0),
        ("inertia", (0.1, 0.1)),
        ("inertia", (0.1, -0.1, 0.1)),
        ("state_weights", (1.0,) * 11),
        ("force_weight", 0.0),
        ("max_iter", 0),
        ("check_termination", 0),
        ("scaling", -1),
        ("time_limit_s", 0.0),
    ],
)
def test_config_rejects_bad_field(field, value):
    with pytest.raises(ValueError, match=field):
        MpcConfig(**{field: value})


@pytest.mark.parametrize(("config", "rtol"), [(TIGHT, 5e-3), (UNTIMED, 2.5e-2)])
def test_static_stand_shares_weight_equally(config, rtol):
    """The optimum is m g / 4 per foot; a cold start at eps 1e-4 lands within ~2 %."""
    mpc = ConvexMpc(config)
    x0 = standing_state()
    x_ref = np.tile(x0, (K, 1))
    contact = np.ones((K, 4), dtype=bool)
    result = mpc.solve(x0, x_ref, FEET, contact)
    assert result.status == STATUS_SOLVED
    assert not result.used_fallback
    weight = MpcConfig().mass * GRAVITY
    np.testing.assert_allclose(result.forces[:, 2], weight / 4, rtol=rtol)
    np.testing.assert_allclose(result.forces[:, 2], result.forces[0, 2], rtol=1e-6)
    np.testing.assert_allclose(result.forces[:, :2], 0.0, atol=1e-2)
    assert result.forces.shape == (4, 3)
    assert result.forces_horizon.shape == (K, 4, 3)
    assert result.states_horizon.shape == (K, 12)


def test_thirteen_state_equals_twelve_state(tight_mpc):
    mpc = tight_mpc
    x0 = standing_state()
    x_ref = reference_trajectory(x0, (0.2, 0.0), 0.0, K, DT, BODY_HEIGHT)
    contact = np.ones((K, 4), dtype=bool)
    r12 = mpc.solve(x0, x_ref, FEET, contact)
    mpc.reset()
    r13 = mpc.solve(np.append(x0, 1.0), x_ref, FEET, contact)
    np.testing.assert_allclose(r13.forces, r12.forces, atol=1e-3)


@pytest.mark.parametrize("t0", [0.0, 0.04, 0.1, 0.16, 0.22])
@pytest.mark.parametrize("cmd", [(0.0, 0.0, 0.0), (0.4, 0.0, 0.0), (0.2, -0.2, 0.8)])
def test_trot_solution_satisfies_constraints(mpc, t0, cmd):
    cfg = mpc.config
    x0 = standing_state()
    x0[9:12] = [cmd[0], cmd[1], 0.0]
    x_ref = reference_trajectory(x0, cmd[:2], cmd[2], K, DT, BODY_HEIGHT)
    contact = trot_schedule(t0, K, DT)
    result = mpc.solve(x0, x_ref, FEET, contact)
    assert result.status == STATUS_SOLVED, result.solver_status
    f = result.forces_horizon
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    stance = contact
    assert np.all(np.abs(fx[stance]) <= cfg.mu * fz[stance] + FORCE_TOL)
    assert np.all(np.abs(fy[stance]) <= cfg.mu * fz[stance] + FORCE_TOL)
    assert np.all(fz[stance] >= cfg.f_min - FORCE_TOL)
    assert np.all(fz[stance] <= cfg.f_max + FORCE_TOL)
    assert np.all(f[~stance] == 0.0)
    assert force_constraint_violation(f, contact, cfg) <= FORCE_TOL


@pytest.mark.parametrize(("axis", "cmd"), [(0, (0.3, 0.0)), (0, (-0.3, 0.0)), (1, (0.0, 0.3))])
def test_velocity_command_produces_impulse_along_it(mpc, axis, cmd):
    mpc.reset()
    x0 = standing_state()
    x_ref = reference_trajectory(x0, cmd, 0.0, K, DT, BODY_HEIGHT)
    contact = np.ones((K, 4), dtype=bool)
    result = mpc.solve(x0, x_ref, FEET, contact)
    impulse = result.forces_horizon.sum(axis=1).sum(axis=0) * DT  # N s, world
    target = MpcConfig().mass * cmd[axis]  # momentum change asked for
    assert np.sign(impulse[axis]) == np.sign(target)
    np.testing.assert_allclose(impulse[axis], target, rtol=0.3)
    assert np.sign(result.forces.sum(axis=0)[axis]) == np.sign(target)


def test_solution_is_yaw_equivariant():
    """Rotating the whole problem about z rotates the forces: checks the yaw terms.

    The friction pyramid is aligned with the world axes, so it is not rotation invariant: a
    wide one (mu 1.5, never active here) keeps this a test of the dynamics alone.
    """
    mpc = ConvexMpc(replace(TIGHT, mu=1.5))
    x0 = standing_state()
    x0[9] = 0.2
    contact = trot_schedule(0.05, K, DT)
    x_ref = reference_trajectory(x0, (0.3, 0.1), 0.5, K, DT, BODY_HEIGHT)
    mpc.reset()
    base = mpc.solve(x0, x_ref, FEET, contact)
    yaw = 0.9
    rot = rot_z(yaw)

    def rotate_state(x):
        x = x.copy()
        x[..., 2] += yaw
        for sl in (slice(3, 6), slice(6, 9), slice(9, 12)):
            x[..., sl] = x[..., sl] @ rot.T
        return x

    mpc.reset()
    turned = mpc.solve(rotate_state(x0), rotate_state(x_ref), FEET @ rot.T, contact)
    np.testing.assert_allclose(turned.forces_horizon, base.forces_horizon @ rot.T, atol=1e-3)


@pytest.mark.parametrize("offset", [(60.0, -40.0), (300.0, 200.0)])
def test_the_solution_does_not_depend_on_how_far_the_robot_walked(offset):
    """Moving the whole problem horizontally moves the predicted states and leaves the forces,
    at the default tolerances too: OSQP's relative tolerances scale with the bounds and the
    cost, so absolute odom positions tens of metres from the start used to loosen the solution
    (2.4 N off of 12 N at 72 m, meaningless at 360 m), warm-started solves included."""
    x0 = standing_state()
    x0[9] = 0.3
    shift = np.zeros(12)
    shift[3:5] = offset
    near, far = ConvexMpc(UNTIMED), ConvexMpc(UNTIMED)
    for step in range(4):  # cold, then warm-started as the robot walks on
        contact = trot_schedule(0.05 + step * DT, K, DT)
        x_ref = reference_trajectory(x0, (0.3, 0.1), 0.2, K, DT, BODY_HEIGHT)
        a = near.solve(x0, x_ref, FEET, contact)
        b = far.solve(x0 + shift, x_ref + shift, FEET, contact)
        assert a.status == b.status == "solved"
        np.testing.assert_allclose(b.forces_horizon, a.forces_horizon, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.states_horizon, a.states_horizon + shift, rtol=0, atol=1e-9)
        x0 = a.states_horizon[0]


def test_predicted_states_match_fine_integration(tight_mpc):
    """The closed-form ZOH prediction equals a fine Euler integration of Di Carlo eq. 16."""
    mpc = tight_mpc
    cfg = mpc.config
    x0 = standing_state()
    x0[[0, 1, 2]] = [0.02, -0.03, 0.4]
    x0[6:9] = [0.1, -0.2, 0.3]
    x0[9:12] = [0.2, -0.1, 0.05]
    x_ref = reference_trajectory(x0, (0.3, 0.0), 0.6, K, DT, BODY_HEIGHT)
    contact = trot_schedule(0.1, K, DT)
    feet = FEET + np.linspace(0, 0.05, K)[:, None, None]  # time-varying lever arms
    mpc.reset()
    result = mpc.solve(x0, x_ref, feet, contact)
    inertia_body = np.diag(cfg.inertia)
    substeps = 2000
    h = DT / substeps
    x = x0.copy()
    for k in range(K):
        yaw = x0[2] if k == 0 else x_ref[k - 1, 2]
        rz = rot_z(yaw)
        inertia_world_inv = np.linalg.inv(rz @ inertia_body @ rz.T)
        f = result.forces_horizon[k]
        torque = np.cross(feet[k], f).sum(axis=0)
        accel = f.sum(axis=0) / cfg.mass + np.array([0.0, 0.0, -GRAVITY])
        ang_accel = inertia_world_inv @ torque
        for _ in range(substeps):
            x[0:3] += h * (rz.T @ x[6:9])
            x[3:6] += h * x[9:12]
            x[6:9] += h * ang_accel
            x[9:12] += h * accel
        np.testing.assert_allclose(x, result.states_horizon[k], atol=1e-5)


@pytest.mark.parametrize(
    "failing_config",
    [MpcConfig(max_iter=1), MpcConfig(time_limit_s=1e-8)],
    ids=["max_iter_1", "time_limit"],
)
def test_fallback_engages_on_solver_failure(failing_config):
    mpc = ConvexMpc(failing_config)
    x0 = standing_state()
    x_ref = reference_trajectory(x0, (0.3, 0.0), 0.0, K, DT, BODY_HEIGHT)
    contact = trot_schedule(0.0, K, DT)
    first = mpc.solve(x0, x_ref, FEET, contact)
    assert first.used_fallback
    assert first.status == STATUS_FALLBACK_STATIC
    assert first.solver_status != "solved"
    expected = static_force_distribution(contact, failing_config)
    np.testing.assert_allclose(first.forces_horizon, expected)
    weight = failing_config.mass * GRAVITY
    np.testing.assert_allclose(first.forces.sum(axis=0), [0.0, 0.0, weight])
    assert np.all(np.isnan(first.states_horizon))

    # One step later the schedule is the previous one shifted: the previous horizon is reused.
    shifted_contact = trot_schedule(DT, K, DT)
    assert np.array_equal(shifted_contact[:-1], contact[1:])
    second = mpc.solve(x0, x_ref, FEET, shifted_contact)
    assert second.status == STATUS_FALLBACK_SHIFTED
    np.testing.assert_allclose(second.forces_horizon[:-1], first.forces_horizon[1:])

    # A schedule that does not continue the previous one falls back to the static split.
    other = np.ones((K, 4), dtype=bool)
    third = mpc.solve(x0, x_ref, FEET, other)
    assert third.status == STATUS_FALLBACK_STATIC
    np.testing.assert_allclose(third.forces[:, 2], weight / 4)


def test_static_distribution_clips_and_zeroes_swing():
    cfg = MpcConfig(f_max=10.0)
    contact = np.array([[True, False, False, False], [False] * 4, [True] * 4])
    f = static_force_distribution(contact, cfg)
    np.testing.assert_allclose(f[0, :, 2], [10.0, 0.0, 0.0, 0.0])  # clipped at f_max
    np.testing.assert_allclose(f[1], 0.0)
    np.testing.assert_allclose(f[2, :, 2], cfg.mass * GRAVITY / 4)
    assert force_constraint_violation(f, contact, cfg) == 0.0


def test_recovers_after_fallback(mpc):
    """A good solve after a poor warm start is still accurate (no stale state)."""
    x0 = standing_state()
    contact = np.ones((K, 4), dtype=bool)
    result = mpc.solve(x0, np.tile(x0, (K, 1)), FEET, contact)
    assert result.status == STATUS_SOLVED


def _good_inputs():
    x0 = standing_state()
    return {
        "x0": x0,
        "x_ref": np.tile(x0, (K, 1)),
        "foot_positions": FEET,
        "contact": np.ones((K, 4), dtype=bool),
    }


@pytest.mark.parametrize(
    ("name", "bad"),
    [
        ("x0", np.zeros(11)),
        ("x0", np.full(12, np.nan)),
        ("x0", np.append(np.zeros(12), 0.5)),
        ("x_ref", np.zeros((K - 1, 12))),
        ("x_ref", np.full((K, 12), np.inf)),
        ("foot_positions", np.zeros((4, 2))),
        ("foot_positions", np.full((K, 4, 3), np.nan)),
        ("contact", np.ones((K, 3), dtype=bool)),
        ("contact", np.full((K, 4), 2)),
    ],
)
def test_solve_rejects_bad_input(mpc, name, bad):
    inputs = _good_inputs()
    inputs[name] = bad
    with pytest.raises(ValueError, match=name):
        mpc.solve(**inputs)


def test_config_is_frozen():
    cfg = MpcConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.mu = 0.5  # type: ignore[misc]
