"""Tests of the gait scheduler: validation, duty factor, continuity, schedule prediction."""

import math

import numpy as np
import pytest

from solo_gait.scheduler import (
    DUTY_RATE_FRACTION,
    OFFSET_RATE_FRACTION,
    GaitConfig,
    GaitScheduler,
)

DT = 0.002  # s, control tick of the tests


def circ_step(new, old):
    """Signed circular difference new - old in cycles, in [-0.5, 0.5)."""
    return np.mod(np.asarray(new) - np.asarray(old) + 0.5, 1.0) - 0.5


def run(scheduler, t0, duration, dt=DT):
    states = []
    for k in range(int(round(duration / dt))):
        states.append(scheduler.update(t0 + k * dt))
    return states


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"gait": "gallop"}, "gait"),
        ({"duty_factor": 0.0}, "duty_factor"),
        ({"duty_factor": 1.01}, "duty_factor"),
        ({"gait": "stand", "duty_factor": 0.6}, "duty_factor"),
        ({"crab_angle": 4.0}, "crab_angle"),
        ({"crab_angle": float("nan")}, "crab_angle"),
        ({"step_period": 0.05}, "step_period"),
        ({"step_period": 2.5}, "step_period"),
        ({"swing_height": -0.01}, "swing_height"),
        ({"swing_height": 0.2}, "swing_height"),
        ({"blend_time": 0.0}, "blend_time"),
    ],
)
def test_config_validation_names_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        GaitConfig(**kwargs)
    scheduler = GaitScheduler()
    old = scheduler.config
    with pytest.raises(ValueError, match=field):
        scheduler.set_params(**kwargs)
    assert scheduler.config == old


def test_set_params_unknown_field():
    with pytest.raises(ValueError, match="speed"):
        GaitScheduler().set_params(speed=1.0)


@pytest.mark.parametrize(("gait", "beta"), [("stand", 1.0), ("walk", 0.75), ("trot", 0.5)])
def test_nominal_duty_factor(gait, beta):
    assert GaitConfig(gait=gait).duty_factor == beta
    scheduler = GaitScheduler(GaitConfig(gait="pace", duty_factor=0.4))
    assert scheduler.set_params(gait=gait).duty_factor == beta
    assert scheduler.set_params(gait="trot", duty_factor=0.6).duty_factor == 0.6


@pytest.mark.parametrize(
    ("gait", "beta", "period"),
    [
        ("trot", 0.5, 0.3),
        ("trot", 0.6, 0.3),
        ("trot", 0.35, 0.25),
        ("walk", 0.75, 0.5),
        ("walk", 0.9, 1.0),
        ("bound", 0.4, 0.2),
        ("pace", 0.55, 0.3),
        ("pronk", 0.7, 0.3),
    ],
)
def test_measured_duty_factor(gait, beta, period):
    scheduler = GaitScheduler(GaitConfig(gait=gait, duty_factor=beta, step_period=period))
    run(scheduler, 0.0, 2.0 * period)  # leave the initial hold
    states = run(scheduler, 2.0 * period, 10.0 * period)
    stance = np.array([s.in_stance for s in states])
    np.testing.assert_allclose(stance.mean(axis=0), beta, atol=0.01)
    assert all(s.status == "walking" for s in states)


def test_stand_always_in_stance():
    scheduler = GaitScheduler(GaitConfig(gait="stand"))
    states = run(scheduler, 0.0, 2.0)
    assert all(s.in_stance.all() and s.status == "standing" for s in states)
    assert all(np.all(np.isinf(s.time_to_switch)) for s in states)
    assert scheduler.contact_schedule(16, 0.02).all()


def check_continuity(states):
    """Phases advance monotonically at a bounded rate; contact switches only at events."""
    for prev, cur in zip(states[:-1], states[1:], strict=True):
        if prev.status == "standing" or cur.status == "standing":
            continue
        dt = cur.t - prev.t
        rate_max = (1.0 + OFFSET_RATE_FRACTION) / min(prev.step_period, cur.step_period)
        rate_min = (1.0 - OFFSET_RATE_FRACTION) / max(prev.step_period, cur.step_period)
        dphi = circ_step(cur.phase, prev.phase)
        assert np.all(dphi <= rate_max * dt + 1e-9), (cur.t, dphi)
        assert np.all(dphi >= rate_min * dt - 1e-9), (cur.t, dphi)
        lift = prev.in_stance & ~cur.in_stance
        touch = ~prev.in_stance & cur.in_stance
        # A lift-off starts the swing at its very beginning, a touchdown ends it at its end:
        # within one tick the progress can only move by the phase advance (plus the duty change).
        d_beta = DUTY_RATE_FRACTION * dt / min(prev.step_period, cur.step_period)
        assert abs(cur.duty_factor - prev.duty_factor) <= d_beta + 1e-12
        lift_bound = (dphi + d_beta) / (1.0 - cur.duty_factor) + 1e-9
        assert np.all(cur.swing_progress[lift] <= lift_bound[lift])
        touch_bound = 1.0 - dphi / (1.0 - prev.duty_factor) - 1e-9
        assert np.all(prev.swing_progress[touch] >= touch_bound[touch])
        both_swing = ~prev.in_stance & ~cur.in_stance
        assert np.all(cur.swing_progress[both_swing] >= prev.swing_progress[both_swing] - 1e-12)


@pytest.mark.parametrize(
    "changes",
    [
        {"duty_factor": 0.7},
        {"duty_factor": 0.35},
        {"step_period": 0.6},
        {"step_period": 0.15},
        {"crab_angle": 0.5 * math.pi},
        {"crab_angle": math.pi},
        {"gait": "walk"},
        {"gait": "bound"},
        {"gait": "pace", "duty_factor": 0.6},
        {"gait": "pronk", "step_period": 0.5},
    ],
)
def test_no_jump_under_live_changes(changes):
    scheduler = GaitScheduler(GaitConfig(gait="trot"))
    states = run(scheduler, 0.0, 1.0)
    scheduler.set_params(**changes)
    states += run(scheduler, 1.0, 2.0)
    check_continuity(states)
    # the new parameters are reached
    final = states[-1]
    assert final.status == "walking"
    assert final.duty_factor == pytest.approx(scheduler.config.duty_factor)


def test_no_jump_under_random_changes():
    rng = np.random.default_rng(3)
    scheduler = GaitScheduler()
    states = run(scheduler, 0.0, 0.5)
    t = 0.5
    for _ in range(12):
        gait = str(rng.choice(["walk", "trot", "pace", "bound", "pronk"]))
        scheduler.set_params(
            gait=gait,
            duty_factor=float(rng.uniform(0.3, 0.9)),
            step_period=float(rng.uniform(0.15, 1.0)),
            crab_angle=float(rng.uniform(-math.pi, math.pi)),
        )
        span = float(rng.uniform(0.05, 0.4))
        states += run(scheduler, t, span)
        t += span
    check_continuity(states)


def test_phase_jump_check_can_fail():
    """The continuity check rejects a scheduler whose phase jumps."""
    scheduler = GaitScheduler()
    states = run(scheduler, 0.0, 0.6)
    broken = states[-1].__class__(**{**states[-1].__dict__, "phase": states[-1].phase + 0.2})
    with pytest.raises(AssertionError):
        check_continuity([*states[:-1], broken])


@pytest.mark.parametrize("change", [None, {"gait": "walk"}, {"step_period": 0.5}, "stand"])
def test_contact_schedule_agrees_with_updates(change):
    scheduler = GaitScheduler()
    run(scheduler, 0.0, 0.7, dt=0.02)
    if change == "stand":
        scheduler.set_params(gait="stand")
    elif change is not None:
        scheduler.set_params(**change)
    predicted = scheduler.contact_schedule(40, 0.02)
    actual = np.array([scheduler.update(0.68 + k * 0.02).in_stance for k in range(40)])
    np.testing.assert_array_equal(predicted, actual)


def test_stand_to_trot_starts_cleanly():
    scheduler = GaitScheduler(GaitConfig(gait="stand"))
    run(scheduler, 0.0, 0.37)
    scheduler.set_params(gait="trot")
    states = run(scheduler, 0.37, 1.5)
    stance = np.array([s.in_stance for s in states])
    first_lift = [int(np.argmax(~stance[:, i])) for i in range(4)]
    # diagonal pairs lift together, half a period apart, and all legs start in stance
    assert first_lift[0] == first_lift[3] and first_lift[1] == first_lift[2]
    assert abs(first_lift[0] - first_lift[1]) * DT == pytest.approx(0.15, abs=2 * DT)
    assert stance[0].all()
    # every swing is a full swing (0.5 * 0.3 s)
    for i in range(4):
        edges = np.flatnonzero(np.diff(stance[:, i].astype(int)))
        swings = np.diff(edges)[::2] * DT if not stance[edges[0] + 1, i] else []
        for duration in swings:
            assert duration == pytest.approx(0.15, abs=2 * DT)
    check_continuity(states)


def test_trot_to_stand_finishes_swings():
    scheduler = GaitScheduler()
    states = run(scheduler, 0.0, 0.8)
    swinging = ~states[-1].in_stance
    scheduler.set_params(gait="stand")
    states += run(scheduler, 0.8, 0.6)
    assert states[-1].status == "standing"
    # legs that were swinging touched down only at the end of their swing
    for prev, cur in zip(states[:-1], states[1:], strict=True):
        touch = ~prev.in_stance & cur.in_stance
        assert np.all(prev.swing_progress[touch] > 0.95)
    assert swinging.any()


def test_time_to_switch_predicts_events():
    scheduler = GaitScheduler()
    states = run(scheduler, 0.0, 1.5)
    stance = np.array([s.in_stance for s in states])
    k = 400
    for i in range(4):
        future = np.flatnonzero(stance[k + 1 :, i] != stance[k, i])[0] + 1
        assert future * DT == pytest.approx(states[k].time_to_switch[i], abs=DT)


def test_state_fields():
    scheduler = GaitScheduler(GaitConfig(gait="walk", step_period=0.8))
    s = run(scheduler, 0.0, 2.0)[-1]
    assert s.swing_duration == pytest.approx(0.2)
    assert s.stance_duration == pytest.approx(0.6)
    assert s.phase.shape == (4,) and s.in_stance.dtype == bool
    assert np.all((s.swing_progress == 0) | ~s.in_stance)
    assert np.all((s.stance_progress == 0) | s.in_stance)
    assert np.all(s.swing_progress[~s.in_stance] > 0)


@pytest.mark.parametrize("t", [float("nan"), -0.1])
def test_update_bad_time(t):
    scheduler = GaitScheduler()
    scheduler.update(0.0)
    with pytest.raises(ValueError, match="t must"):
        scheduler.update(t)


@pytest.mark.parametrize(("n", "dt", "match"), [(0, 0.02, "n_steps"), (16, 0.0, "dt")])
def test_contact_schedule_bad_args(n, dt, match):
    scheduler = GaitScheduler()
    scheduler.update(0.0)
    with pytest.raises(ValueError, match=match):
        scheduler.contact_schedule(n, dt)


def test_duty_rate_leaves_phase_ahead():
    # the continuity proof needs the duty factor to move slower than the phases
    assert OFFSET_RATE_FRACTION + DUTY_RATE_FRACTION < 1.0


def test_auto_duty_factor():
    from solo_gait.scheduler import auto_duty_factor

    assert auto_duty_factor(0.0) == pytest.approx(0.75)
    assert auto_duty_factor(0.3) == pytest.approx(0.625)
    assert auto_duty_factor(-1.0) == pytest.approx(0.5)
    speeds = np.linspace(0.0, 1.0, 50)
    assert np.all(np.diff([auto_duty_factor(v) for v in speeds]) <= 0.0)
    with pytest.raises(ValueError, match="speed"):
        auto_duty_factor(float("nan"))
    with pytest.raises(ValueError, match="slow_speed"):
        auto_duty_factor(0.2, slow_speed=0.6, fast_speed=0.5)


@pytest.mark.parametrize("alpha", [0.5 * math.pi, -0.5 * math.pi, math.pi])
def test_crab_change_while_walking(alpha):
    # the trot is invariant under the crab relabelling, the walk is not
    scheduler = GaitScheduler(GaitConfig(gait="walk", step_period=0.5))
    states = run(scheduler, 0.0, 1.5)
    scheduler.set_params(crab_angle=alpha)
    states += run(scheduler, 1.5, 2.0)
    check_continuity(states)
    rel_before = circ_step(states[700].phase, states[700].phase[0])
    rel_after = circ_step(states[-1].phase, states[-1].phase[0])
    assert not np.allclose(rel_before, rel_after, atol=1e-3)
    assert states[-1].status == "walking"


@pytest.mark.parametrize("transition", ["continuous", "discrete"])
def test_discrete_transition_jumps_the_phases_and_continuous_does_not(transition):
    """The comparison mode: a discrete change switches the offsets at once (leg phases jump by
    up to a quarter cycle for trot -> walk), the continuous generator never jumps."""
    period, dt = 0.4, 0.002
    sched = GaitScheduler(GaitConfig(gait="trot", step_period=period, transition=transition))
    t = 0.0
    for _ in range(600):
        t += dt
        before = sched.update(t).phase
    sched.set_params(duty_factor=0.75)
    t += dt
    after = sched.update(t)
    jump = np.abs((after.phase - before - dt / period + 0.5) % 1.0 - 0.5)
    if transition == "discrete":
        assert after.duty_factor == 0.75
        assert jump.max() > 0.1
    else:
        assert after.duty_factor < 0.75
        assert jump.max() < 0.01


def test_transition_must_be_known():
    with pytest.raises(ValueError, match="transition"):
        GaitConfig(transition="instant")
