"""StampSync: a tick fires once, with the inputs of that stamp, whatever the arrival order."""

from __future__ import annotations

import itertools

import pytest

from solo_msgs_py.sync import StampSync

KEYS = ("joints", "imu", "plan")
TICK = 2_000_000  # ns


def test_fires_once_when_all_inputs_present() -> None:
    sync = StampSync(KEYS)
    assert sync.add("joints", TICK, "j1") is None
    assert sync.add("imu", TICK, "i1") is None
    assert sync.add("plan", TICK, "p1") == {"joints": "j1", "imu": "i1", "plan": "p1"}
    assert sync.last_fired_ns == TICK
    # A second sample for the fired stamp (a re-send) never fires again.
    assert sync.add("joints", TICK, "j1 again") is None
    assert sync.add("imu", TICK, "i1 again") is None
    assert sync.add("plan", TICK, "p1 again") is None


@pytest.mark.parametrize("order", list(itertools.permutations(KEYS)))
def test_arrival_order_does_not_matter(order: tuple[str, ...]) -> None:
    sync = StampSync(KEYS)
    results = [sync.add(k, TICK, f"{k}@1") for k in order]
    assert results[:-1] == [None, None]
    assert results[-1] == {k: f"{k}@1" for k in KEYS}


def test_interleaved_stamps_pair_by_stamp() -> None:
    sync = StampSync(("joints", "imu"))
    assert sync.add("joints", 1 * TICK, "j1") is None
    assert sync.add("joints", 2 * TICK, "j2") is None
    assert sync.add("imu", 2 * TICK, "i2") == {"joints": "j2", "imu": "i2"}
    # Tick 1 is now older than the last fired: its late IMU sample is dropped.
    assert sync.add("imu", 1 * TICK, "i1") is None
    assert sync.add("imu", 3 * TICK, "i3") is None
    assert sync.add("joints", 3 * TICK, "j3") == {"joints": "j3", "imu": "i3"}


def test_firing_discards_older_partial_sets() -> None:
    sync = StampSync(("joints", "imu"))
    sync.add("joints", 1 * TICK, "j1")
    sync.add("joints", 2 * TICK, "j2")
    sync.add("imu", 2 * TICK, "i2")
    assert sync.add("imu", 1 * TICK, "i1") is None  # would complete tick 1, but it is old


def test_late_samples_are_dropped() -> None:
    sync = StampSync(("joints", "imu"))
    sync.add("joints", 5 * TICK, "j5")
    assert sync.add("imu", 5 * TICK, "i5") is not None
    for stamp in (0, TICK, 5 * TICK):
        assert sync.add("joints", stamp, "late") is None
        assert sync.add("imu", stamp, "late") is None
    assert sync.last_fired_ns == 5 * TICK


def test_keep_bounds_the_stored_samples() -> None:
    sync = StampSync(("joints", "imu"), keep=2)
    for k in (1, 2, 3):
        sync.add("joints", k * TICK, f"j{k}")
    # Only the two newest joint samples are kept: tick 1 can no longer complete ...
    assert sync.add("imu", 1 * TICK, "i1") is None
    # ... but tick 2 and 3 can.
    assert sync.add("imu", 2 * TICK, "i2") == {"joints": "j2", "imu": "i2"}
    assert sync.add("imu", 3 * TICK, "i3") == {"joints": "j3", "imu": "i3"}


def test_a_long_stall_on_one_input_recovers() -> None:
    sync = StampSync(("joints", "imu"), keep=4)
    for k in range(1, 101):  # IMU silent for 100 ticks
        assert sync.add("joints", k * TICK, k) is None
    fired = [sync.add("imu", k * TICK, -k) for k in range(1, 101)]
    assert all(f is None for f in fired[:96])
    assert [f["joints"] for f in fired[96:]] == [97, 98, 99, 100]


def test_single_input_fires_every_sample() -> None:
    sync = StampSync(["joints"])
    assert sync.add("joints", TICK, "a") == {"joints": "a"}
    assert sync.add("joints", 2 * TICK, "b") == {"joints": "b"}


def test_reset_allows_old_stamps_again() -> None:
    sync = StampSync(("joints", "imu"))
    sync.add("joints", 9 * TICK, 1)
    sync.add("imu", 9 * TICK, 1)
    sync.add("joints", 10 * TICK, "partial")
    sync.reset()
    assert sync.last_fired_ns == -1
    assert sync.add("imu", 10 * TICK, "i") is None  # the partial sample was cleared
    sync.add("joints", TICK, "j")
    assert sync.add("imu", TICK, "i") == {"joints": "j", "imu": "i"}


def test_bad_construction_and_unknown_key() -> None:
    with pytest.raises(ValueError, match="required"):
        StampSync(())
    sync = StampSync(("joints",))
    with pytest.raises(KeyError, match="'odom' is not one of the required inputs"):
        sync.add("odom", 0, None)
