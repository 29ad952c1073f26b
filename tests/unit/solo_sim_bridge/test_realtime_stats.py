"""Realtime loop counters: deadline misses, command age, latency windows, bounded memory."""

from __future__ import annotations

import pytest

from solo_sim_bridge.realtime_stats import PUBLISH_MEMORY, WINDOW_S, RealtimeStats

PERIOD = 0.002


def test_on_time_commands_meet_every_deadline():
    stats = RealtimeStats(PERIOD)
    for tick in range(100):
        wall = tick * PERIOD
        stats.on_publish(tick, wall)
        assert stats.on_command(tick, wall + 0.0005) == pytest.approx(0.0005)
        stats.on_step(tick, tick, lag_s=0.0)
    s = stats.summary()
    assert s["steps"] == 100 and s["deadline_misses"] == 0
    assert s["command_age_ticks"] == {"0": 100, "1": 0, "2-4": 0, "5+": 0}
    assert s["command_latency_ms"]["median"] == pytest.approx(0.5, abs=0.051)


def test_late_commands_count_as_misses_with_their_age():
    stats = RealtimeStats(PERIOD)
    stats.on_step(0, None, 0.0)  # nothing received yet: the oldest bin
    stats.on_step(10, 9, 0.0)
    stats.on_step(11, 8, 0.0)
    stats.on_step(12, 12, 0.0)
    s = stats.summary()
    assert s["deadline_misses"] == 3
    assert s["command_age_ticks"] == {"0": 1, "1": 1, "2-4": 1, "5+": 1}
    assert s["deadline_miss_fraction"] == pytest.approx(0.75)
    assert s["command_latency_ms"] is None  # no command was matched to a publish


def test_latency_trend_is_reported_per_window():
    stats = RealtimeStats(PERIOD)
    ticks_per_window = int(WINDOW_S / PERIOD)
    for tick in range(0, 3 * ticks_per_window, 50):
        latency = 0.001 * (1 + tick // ticks_per_window)  # 1, 2, 3 ms in windows 0, 1, 2
        stats.on_publish(tick, 0.0)
        stats.on_command(tick, latency)
    medians = stats.summary()["command_latency_ms"]["median_per_window"]
    assert medians == pytest.approx([1.0, 2.0, 3.0])


def test_memory_stays_bounded_and_unknown_ticks_are_ignored():
    stats = RealtimeStats(PERIOD)
    for tick in range(PUBLISH_MEMORY + 500):
        stats.on_publish(tick, float(tick))
    assert len(stats._published) == PUBLISH_MEMORY
    assert stats.on_command(0, 1.0) is None  # forgotten: too old to match
    assert stats.on_command(10**9, 1.0) is None


def test_rejects_a_bad_period():
    with pytest.raises(ValueError, match="control_period"):
        RealtimeStats(0.0)
