"""Tests of the swing trajectory: boundary conditions, derivatives, jump-free re-planning."""

import numpy as np
import pytest

from solo_gait.swing_trajectory import SwingConfig, SwingTrajectory, quintic_coefficients

P0 = np.array([0.2, 0.15, 0.016])  # m, lift-off
TARGET = np.array([0.3, 0.12, 0.016])  # m
T0, T = 1.0, 0.15  # s


def make(touchdown_velocity=0.0, target=TARGET, p0=P0, height=0.05):
    traj = SwingTrajectory(SwingConfig(touchdown_velocity=touchdown_velocity))
    traj.start(p0, T0, T, target=target, swing_height=height)
    return traj


def finite_difference_check(traj, times, eps=1e-6):
    for t in times:
        ref = traj.evaluate(t)
        plus, minus = traj.evaluate(t + eps), traj.evaluate(t - eps)
        np.testing.assert_allclose(
            (plus.position - minus.position) / (2 * eps), ref.velocity, atol=1e-5
        )
        np.testing.assert_allclose(
            (plus.velocity - minus.velocity) / (2 * eps), ref.acceleration, atol=1e-3
        )


def test_quintic_boundary_values():
    x0, v0, a0, xf, vf, af = (np.array([v]) for v in (0.1, -0.5, 3.0, 0.4, 0.2, -1.0))
    c = quintic_coefficients(x0, v0, a0, xf, vf, af, 0.3)
    poly = np.polynomial.Polynomial(c[:, 0])
    got = [poly(0), poly.deriv()(0), poly.deriv(2)(0), poly(0.3), poly.deriv()(0.3),
           poly.deriv(2)(0.3)]  # fmt: skip
    np.testing.assert_allclose(got, [0.1, -0.5, 3.0, 0.4, 0.2, -1.0], atol=1e-9)


@pytest.mark.parametrize("v_td", [0.0, -0.2])
def test_boundary_conditions(v_td):
    traj = make(touchdown_velocity=v_td)
    start = traj.evaluate(T0)
    np.testing.assert_allclose(start.position, P0, atol=1e-12)
    np.testing.assert_allclose(start.velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(start.acceleration, 0.0, atol=1e-9)
    end = traj.evaluate(T0 + T - 1e-12)
    np.testing.assert_allclose(end.position, TARGET, atol=1e-9)
    np.testing.assert_allclose(end.velocity, [0.0, 0.0, v_td], atol=1e-7)
    np.testing.assert_allclose(end.acceleration, 0.0, atol=1e-4)
    assert end.status == "swinging"
    done = traj.evaluate(T0 + T + 0.01)
    assert done.status == "done"
    np.testing.assert_allclose(done.position, TARGET + [0, 0, v_td * 0.01], atol=1e-12)


@pytest.mark.parametrize(("z_target", "height"), [(0.016, 0.05), (0.05, 0.08), (0.0, 0.0)])
def test_apex_height(z_target, height):
    target = np.array([*TARGET[:2], z_target])
    traj = make(target=target, height=height)
    apex = max(P0[2], z_target) + height
    mid = traj.evaluate(T0 + 0.5 * T)
    assert mid.position[2] == pytest.approx(apex, abs=1e-12)
    if z_target == P0[2]:
        zs = [traj.evaluate(t).position[2] for t in np.linspace(T0, T0 + T, 301)]
        assert max(zs) == pytest.approx(apex, abs=1e-12)
        assert min(zs) >= P0[2] - 1e-12


def test_derivatives_match_finite_differences():
    traj = make(touchdown_velocity=-0.1)
    finite_difference_check(traj, np.linspace(T0 + 1e-3, T0 + T - 1e-3, 37))


def test_replanning_with_moving_target_is_jump_free():
    dt = 0.002
    traj = make(touchdown_velocity=-0.05)
    previous = traj.evaluate(T0)
    max_dv, max_da = 0.0, 0.0
    n = int(round(T / dt))
    for k in range(1, n):
        t = T0 + k * dt
        before = traj.evaluate(t)
        moving = TARGET + np.array([0.002 * k, -0.001 * k, 0.0002 * k])
        retime = T0 + T + 0.0004 * k  # touchdown drifts later
        traj.update_target(moving, t, retime)
        after = traj.evaluate(t)
        # exactly continuous at the re-plan instant (C2)
        for a, b in zip(before[:3], after[:3], strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
        max_dv = max(max_dv, np.max(np.abs(after.velocity - previous.velocity)))
        max_da = max(max_da, np.max(np.abs(after.acceleration - previous.acceleration)))
        previous = after
    finite_difference_check(traj, [T0 + 0.1, T0 + 0.13])
    end = traj.evaluate(traj.touchdown_time - 1e-12)
    np.testing.assert_allclose(end.position, traj.target, atol=1e-8)
    np.testing.assert_allclose(end.velocity, [0, 0, -0.05], atol=1e-6)
    # per-tick changes stay of the order of the un-replanned swing's (acceleration * dt and
    # jerk * dt): no jumps, only the smooth extra motion toward the moving target
    nominal = make(touchdown_velocity=-0.05)
    refs = [nominal.evaluate(T0 + k * dt) for k in range(n)]
    nominal_dv = max(
        np.max(np.abs(b.velocity - a.velocity)) for a, b in zip(refs[:-1], refs[1:], strict=True)
    )
    nominal_da = max(
        np.max(np.abs(b.acceleration - a.acceleration))
        for a, b in zip(refs[:-1], refs[1:], strict=True)
    )
    assert max_dv < 1.5 * nominal_dv
    assert max_da < 1.5 * nominal_da


def test_replan_check_detects_a_jump():
    """A target jump WITHOUT re-planning from the current state would be caught."""
    traj = make()
    before = traj.evaluate(T0 + 0.05)
    traj.start(P0, T0, T, target=TARGET + 0.05)  # restart = not jump-free
    after = traj.evaluate(T0 + 0.05)
    assert not np.allclose(before.position, after.position, atol=1e-9)


def test_late_targets_are_ignored():
    traj = SwingTrajectory(SwingConfig(min_replan_time=0.01))
    traj.start(P0, T0, T, target=TARGET)
    assert not traj.update_target(TARGET + 0.05, T0 + T - 0.005)
    np.testing.assert_allclose(traj.target, TARGET)
    assert traj.update_target(TARGET + 0.01, T0 + 0.05)
    assert not traj.update_target(TARGET + 0.01, T0 + 0.06)  # unchanged target


def test_update_target_default_time_is_last_evaluation():
    traj = make()
    before = traj.evaluate(T0 + 0.07)
    traj.update_target(TARGET + [0.03, 0.0, 0.0])
    after = traj.evaluate(T0 + 0.07)
    np.testing.assert_allclose(before.position, after.position, atol=1e-12)


def test_idle_and_errors():
    traj = SwingTrajectory()
    assert traj.evaluate(0.0).status == "idle"
    with pytest.raises(ValueError, match="start"):
        traj.update_target(TARGET)
    with pytest.raises(ValueError, match="duration"):
        traj.start(P0, 0.0, 0.0)
    with pytest.raises(ValueError, match="lift_off_pos"):
        traj.start([0.0, 0.0], 0.0, 0.1)
    with pytest.raises(ValueError, match="swing_height"):
        traj.start(P0, 0.0, 0.1, swing_height=0.3)
    with pytest.raises(ValueError, match="touchdown_velocity"):
        SwingConfig(touchdown_velocity=0.1)
