"""The swing-time guard on the blended duty factor (``scheduler.period_in_force``): the period
in force is max(step_period, min_swing_duration / (1 - beta(t))), so it moves with beta while a
duty-factor change blends, and no swing is shorter than min_swing_duration at any tick."""

from __future__ import annotations

import pytest

from solo_gait.scheduler import MAX_STEP_PERIOD, GaitConfig, GaitScheduler, period_in_force

DT = 0.002  # s, control tick
MIN_SWING = 0.15  # s


def test_period_in_force_lengthens_only_what_is_too_short():
    cfg = GaitConfig(gait="trot", step_period=0.3, min_swing_duration=MIN_SWING)
    assert period_in_force(cfg, 0.5) == 0.3  # a 0.15 s swing: as asked
    assert period_in_force(cfg, 0.75) == pytest.approx(0.6)
    assert period_in_force(cfg, 0.4) == 0.3
    assert period_in_force(cfg, 1.0) == 0.3  # standing: no swing
    assert period_in_force(cfg, 0.99) == MAX_STEP_PERIOD
    assert period_in_force(GaitConfig(gait="trot", step_period=0.3), 0.75) == 0.3  # off


@pytest.mark.parametrize("bad", [-0.1, 0.6, float("nan"), float("inf")])
def test_min_swing_duration_is_validated(bad):
    with pytest.raises(ValueError, match="min_swing_duration"):
        GaitConfig(gait="trot", min_swing_duration=bad)


def _run(scheduler: GaitScheduler, t0: float, seconds: float) -> list:
    return [scheduler.update(t0 + k * DT) for k in range(round(seconds / DT))]


def test_the_period_follows_the_blended_duty_factor_both_ways():
    scheduler = GaitScheduler(GaitConfig(gait="trot", min_swing_duration=MIN_SWING))
    _run(scheduler, 0.0, 1.0)
    scheduler.set_params(duty_factor=0.75)
    up = _run(scheduler, 1.0, 2.0)
    scheduler.set_params(duty_factor=0.5)
    down = _run(scheduler, 3.0, 2.0)
    for states in (up, down):
        periods = [s.step_period for s in states]
        steps = [abs(b - a) for a, b in zip(periods[:-1], periods[1:], strict=True)]
        assert max(steps) < 0.01  # no jump: at most a few ms per 2 ms tick
        for s in states:  # every swing lasts at least min_swing_duration
            assert s.swing_duration >= MIN_SWING - 1e-9
    assert up[0].step_period == pytest.approx(0.3, abs=0.01)
    assert up[-1].step_period == pytest.approx(0.6)
    assert down[-1].step_period == pytest.approx(0.3)


def test_at_duty_factor_one_half_a_trot_is_unchanged():
    plain = GaitScheduler(GaitConfig(gait="trot"))
    guarded = GaitScheduler(GaitConfig(gait="trot", min_swing_duration=MIN_SWING))
    for k in range(500):
        a, b = plain.update(k * DT), guarded.update(k * DT)
        assert a.phase.tolist() == b.phase.tolist()
        assert a.step_period == b.step_period
