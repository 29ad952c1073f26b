"""PreviousTickPairing: tick k pairs with the secondary of tick k-1, else waits for tick k's."""

from __future__ import annotations

import pytest

from solo_msgs_py.sync import PreviousTickPairing

MS = 1_000_000
T0, T1, T2, T3 = 0, 2 * MS, 4 * MS, 6 * MS


def test_first_tick_waits_for_its_own_secondary():
    pairing = PreviousTickPairing()
    assert pairing.add_primary(T0, "joints0") is None
    assert pairing.add_secondary(T0, "estimate0") == (T0, "joints0", "estimate0", T0)


def test_later_ticks_take_the_previous_ticks_secondary_whatever_arrives_first():
    pairing = PreviousTickPairing()
    pairing.add_primary(T0, "j0")
    pairing.add_secondary(T0, "e0")
    # secondary of the previous tick already there: fires on the primary at once
    assert pairing.add_primary(T1, "j1") == (T1, "j1", "e0", T0)
    # primary first, then the previous tick's secondary: fires on it, not waiting for e2
    assert pairing.add_primary(T2, "j2") is None
    assert pairing.add_secondary(T1, "e1") == (T2, "j2", "e1", T1)
    assert pairing.add_secondary(T2, "e2") is None  # kept for tick 3
    assert pairing.add_primary(T3, "j3") == (T3, "j3", "e2", T2)


def test_a_skipped_secondary_falls_back_to_the_ticks_own():
    pairing = PreviousTickPairing()
    pairing.add_primary(T0, "j0")
    pairing.add_secondary(T0, "e0")
    assert pairing.add_primary(T1, "j1") == (T1, "j1", "e0", T0)
    assert pairing.add_secondary(T1, "e1") is None
    assert pairing.add_primary(T2, "j2") == (T2, "j2", "e1", T1)
    # the estimator skipped tick 2: tick 3 waits, then takes tick 3's own estimate
    assert pairing.add_primary(T3, "j3") is None
    assert pairing.add_secondary(T3, "e3") == (T3, "j3", "e3", T3)


def test_secondaries_older_than_the_previous_tick_are_not_used():
    pairing = PreviousTickPairing()
    pairing.add_primary(T1, "j1")
    pairing.add_secondary(T1, "e1")
    pairing.add_primary(T3, "j3")  # fires with e1 (stamp >= the last fired primary, T1)
    assert pairing.last_fired_ns == T3
    assert pairing.add_secondary(T2, "e2") is None  # nothing pending
    # a repeat copy of the last primary and any older primary are not fired again
    assert pairing.is_repeat(T3)
    assert pairing.add_primary(T3, "again") is None
    assert pairing.add_primary(T2, "late") is None


def test_reset_starts_over_and_keep_is_validated():
    pairing = PreviousTickPairing(keep=2)
    for k in range(5):
        pairing.add_secondary(k * MS, k)
    assert pairing.add_primary(10 * MS, "j") == (10 * MS, "j", 4, 4 * MS)
    pairing.reset()
    assert pairing.last_fired_ns == -1 and pairing.add_primary(0, "j") is None
    with pytest.raises(ValueError, match="keep"):
        PreviousTickPairing(keep=0)
