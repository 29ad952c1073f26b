"""StampSync ``previous`` inputs: tick k takes the sample of tick k-1, else waits for tick k's."""

from __future__ import annotations

import itertools

import pytest

from solo_msgs_py.sync import StampSync

MS = 1_000_000
T0, T1, T2, T3 = 0, 2 * MS, 4 * MS, 6 * MS


def _gait_sync(**kw) -> StampSync:
    return StampSync(("joints",), previous=("estimate",), **kw)


def test_first_tick_waits_for_its_own_sample():
    sync = _gait_sync()
    assert sync.add("joints", T0, "joints0") is None
    assert sync.missing(T0) == ["estimate"]
    assert sync.add("estimate", T0, "estimate0") == {"joints": "joints0", "estimate": "estimate0"}


def test_later_ticks_take_the_previous_ticks_sample_whatever_arrives_first():
    sync = _gait_sync()
    sync.add("joints", T0, "j0")
    sync.add("estimate", T0, "e0")
    # the previous tick's estimate is already there: fires on the joints at once
    assert sync.add("joints", T1, "j1") == {"joints": "j1", "estimate": "e0"}
    # joints first, then the previous tick's estimate: fires on it, not waiting for e2
    assert sync.add("joints", T2, "j2") is None
    assert sync.add("estimate", T1, "e1") == {"joints": "j2", "estimate": "e1"}
    assert sync.add("estimate", T2, "e2") is None  # kept for tick 3
    assert sync.add("joints", T3, "j3") == {"joints": "j3", "estimate": "e2"}


def test_a_skipped_sample_falls_back_to_the_ticks_own():
    sync = _gait_sync()
    sync.add("joints", T0, "j0")
    sync.add("estimate", T0, "e0")
    assert sync.add("joints", T1, "j1") == {"joints": "j1", "estimate": "e0"}
    assert sync.add("estimate", T1, "e1") is None
    assert sync.add("joints", T2, "j2") == {"joints": "j2", "estimate": "e1"}
    # the estimator skipped tick 2: tick 3 waits, then takes tick 3's own estimate
    assert sync.add("joints", T3, "j3") is None
    assert sync.add("estimate", T3, "e3") == {"joints": "j3", "estimate": "e3"}


def test_samples_older_than_the_previous_tick_are_not_used():
    sync = _gait_sync()
    sync.add("joints", T1, "j1")
    sync.add("estimate", T1, "e1")
    sync.add("joints", T3, "j3")  # fires with e1 (stamp >= the last fired tick, T1)
    assert sync.last_fired_ns == T3
    assert sync.add("estimate", T2, "e2") is None  # older than the last fired tick: dropped
    assert sync.add("joints", 8 * MS, "j4") is None  # e2 is not its previous tick's
    assert sync.add("estimate", T3, "e3") == {"joints": "j4", "estimate": "e3"}
    # a repeat copy of the last primary and any older primary are not fired again
    assert sync.is_repeat("joints", 8 * MS)
    assert sync.add("joints", 8 * MS, "again") is None
    assert sync.add("joints", T2, "late") is None


def test_mixed_same_tick_and_previous_tick_inputs_in_every_arrival_order():
    """The stance node: joints and swing torques of tick k, estimate and plan of tick k-1."""
    arrivals = [
        ("joints", T1, "j1"),
        ("swing", T1, "s1"),
        ("estimate", T0, "e0"),
        ("plan", T0, "p0"),
    ]
    want = {"joints": "j1", "swing": "s1", "estimate": "e0", "plan": "p0"}
    for order in itertools.permutations(arrivals):
        sync = StampSync(("joints", "swing"), previous=("estimate", "plan"))
        sync.last_fired_ns = T0  # tick 0 has fired
        results = [sync.add(*sample) for sample in order]
        assert results[:-1] == [None] * 3, order
        assert results[-1] == want, order


def test_without_previous_inputs_it_is_the_plain_same_stamp_sync():
    sync = StampSync(("joints", "imu"))
    assert sync.add("imu", T0, "i0") is None
    assert sync.add("joints", T0, "j0") == {"joints": "j0", "imu": "i0"}


def test_reset_starts_over_and_arguments_are_validated():
    sync = _gait_sync(keep=2)
    for k in range(5):
        sync.add("estimate", k * MS, k)
    assert sync.add("joints", 10 * MS, "j") == {"joints": "j", "estimate": 4}
    sync.reset()
    assert sync.last_fired_ns == -1 and sync.add("joints", 0, "j") is None
    with pytest.raises(ValueError, match="keep"):
        _gait_sync(keep=0)
    with pytest.raises(ValueError, match="overlaps"):
        StampSync(("joints",), previous=("joints",))
    with pytest.raises(KeyError, match="plan"):
        _gait_sync().add("plan", T0, "p")


def test_a_sample_from_before_an_outage_is_not_carried_across_it():
    """The estimator was down for ticks 2..9 (so the gait node, which needs it, stopped after
    its plan of tick 2): tick 10 must not take that 8 ticks old plan."""
    sync = StampSync(("joints",), previous=("estimate", "plan"))
    for key, value in (("joints", "j0"), ("estimate", "e0"), ("plan", "p0")):
        sync.add(key, 0, value)
    assert sync.add("joints", 1 * MS, "j1") == {"joints": "j1", "estimate": "e0", "plan": "p0"}
    sync.add("estimate", 1 * MS, "e1")
    sync.add("plan", 1 * MS, "p1")
    assert sync.add("joints", 2 * MS, "j2") == {"joints": "j2", "estimate": "e1", "plan": "p1"}
    sync.add("plan", 2 * MS, "p2")  # planned from e1; no estimate of tick 2 ever comes
    for k in range(3, 10):
        assert sync.add("joints", k * MS, f"j{k}") is None
    assert sync.add("joints", 10 * MS, "j10") is None
    assert sync.add("estimate", 10 * MS, "e10") is None  # the estimator is back
    assert sync.missing(10 * MS) == ["plan"]  # p2 is older than the tick before (9)
    assert sync.add("plan", 10 * MS, "p10") == {"joints": "j10", "estimate": "e10", "plan": "p10"}


def test_with_a_window_the_newest_recent_sample_serves_any_tick():
    """Realtime: nodes skip ticks, so a previous input is the newest within the window."""
    sync = StampSync(("joints",), previous=("estimate",), previous_window_ns=10 * MS)
    sync.add("estimate", 1 * MS, "e1")
    assert sync.add("joints", 4 * MS, "j4") == {"joints": "j4", "estimate": "e1"}
    assert sync.add("joints", 6 * MS, "j6") == {"joints": "j6", "estimate": "e1"}  # reused
    sync.add("estimate", 5 * MS, "e5")  # older than the last fired tick: still of use
    assert sync.add("joints", 8 * MS, "j8") == {"joints": "j8", "estimate": "e5"}
    assert sync.add("joints", 20 * MS, "j20") is None  # e5 is 15 ms old: wait
    assert sync.add("estimate", 20 * MS, "e20") == {"joints": "j20", "estimate": "e20"}


def test_a_tick_overtaken_by_the_next_ticks_joints_still_fires_in_order():
    """Lockstep, a node off the path to the motors (the gait node): tick 2's joints come before
    tick 1's estimate. Both ticks wait, and fire in order as their estimates come; before, tick
    2 took tick 1's place and tick 1 never fired."""
    sync = _gait_sync()
    sync.add("joints", T0, "j0")
    assert sync.add("estimate", T0, "e0") == {"joints": "j0", "estimate": "e0"}
    assert sync.add("joints", T1, "j1") == {"joints": "j1", "estimate": "e0"}
    assert sync.add("joints", T2, "j2") is None  # waits for e1
    assert sync.add("joints", T3, "j3") is None  # overtaken: waits for e2
    assert sync.add("estimate", T1, "e1") == {"joints": "j2", "estimate": "e1"}
    assert sync.add("estimate", T2, "e2") == {"joints": "j3", "estimate": "e2"}


def test_with_a_window_only_the_newest_waiting_tick_waits():
    sync = _gait_sync(previous_window_ns=3 * MS)
    sync.add("joints", T0, "j0")
    sync.add("joints", T3, "j3")  # T0 is overtaken: realtime goes on from the newest
    assert sync.add("estimate", T0, "e0") is None  # outside T3's window
    assert sync.add("estimate", T3, "e3") == {"joints": "j3", "estimate": "e3"}


def test_waiting_ticks_are_bounded_by_keep():
    sync = _gait_sync(keep=4)
    sync.add("joints", T0, "j0")
    sync.add("estimate", T0, "e0")
    for k in range(1, 20):  # the estimator is down: every tick waits
        sync.add("joints", k * 2 * MS, f"j{k}")
    assert len(sync._waiting) <= 4
    # the estimator is back with tick 19's estimate: tick 19 fires with its own
    assert sync.add("estimate", 19 * 2 * MS, "e19") == {"joints": "j19", "estimate": "e19"}
