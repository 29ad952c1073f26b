"""The vectorised / scalar fast paths of solo_gait agree exactly with the generic code."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from solo_gait.scheduler import GaitScheduler
from solo_gait.swing_trajectory import (
    _axis,
    _eval_axis,
    _horner,
    _quintic_axis,
    quintic_coefficients,
)

DT = 0.002  # s


def stepwise_schedule(scheduler: GaitScheduler, n_steps: int, dt: float) -> np.ndarray:
    """The contact schedule by step-by-step ``_advance`` integration (the generic path)."""
    core, rows = scheduler._core, []
    for k in range(n_steps):
        if k > 0:
            core = scheduler._advance(core, dt, scheduler.config, scheduler._shift)
        rows.append(scheduler._stance_flags(core))
    return np.array(rows)


@pytest.mark.parametrize(
    ("changes", "n_steps", "dt"),
    [
        ({}, 16, 0.02),
        ({"gait": "walk"}, 16, 0.02),
        ({"gait": "pace", "step_period": 0.37}, 50, 0.013),
        ({"gait": "stand"}, 30, 0.02),
        ({"gait": "bound", "crab_angle": 2.0}, 16, 0.02),
    ],
)
def test_fast_schedule_matches_stepwise_integration(changes, n_steps, dt):
    scheduler = GaitScheduler()
    checked = 0
    for k in range(900):
        if k == 300:
            scheduler.set_params(**changes)
        scheduler.update(k * DT)
        if k % 9 == 0:
            got = scheduler.contact_schedule(n_steps, dt)
            np.testing.assert_array_equal(got, stepwise_schedule(scheduler, n_steps, dt))
            checked += 1
    assert checked == 100


def test_fast_schedule_covers_held_legs():
    # At start every leg is held; the schedule must release them one by one (all held after
    # the first update, two of them after the second).
    scheduler = GaitScheduler()
    for t, n_held in ((0.0, 4), (DT, 2)):
        scheduler.update(t)
        assert int(np.sum(scheduler._core.held)) == n_held
        schedule = scheduler.contact_schedule(40, 0.02)
        np.testing.assert_array_equal(schedule, stepwise_schedule(scheduler, 40, 0.02))
        assert not np.all(schedule)


@pytest.mark.parametrize("n", [1, 2, 6, 7])
def test_horner_is_bit_identical_to_polyval(n):
    rng = np.random.default_rng(n)
    coeffs = rng.standard_normal(n)
    for x in rng.uniform(-2.0, 2.0, 20):
        assert _horner(tuple(coeffs.tolist()), float(x)) == npoly.polyval(x, coeffs)


def test_axis_derivatives_match_polyder():
    coeffs = np.array([0.3, -1.0, 2.0, 0.5, -0.25, 4.0, 1.5])
    value, first, second = _axis(coeffs)
    np.testing.assert_array_equal(first, npoly.polyder(coeffs))
    np.testing.assert_array_equal(second, npoly.polyder(coeffs, 2))
    x = 0.37
    got = _eval_axis((value, first, second), x)
    expected = [
        npoly.polyval(x, c) for c in (coeffs, npoly.polyder(coeffs), npoly.polyder(coeffs, 2))
    ]
    assert list(got) == expected


def test_quintic_axis_equals_quintic_coefficients():
    args = (0.1, -0.5, 3.0, 0.4, 0.2, -1.0)
    expected = quintic_coefficients(*(np.array([a]) for a in args), 0.3)[:, 0]
    assert _quintic_axis(*args, 0.3)[0] == tuple(expected.tolist())
