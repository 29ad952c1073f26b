"""Timing of the control loop in realtime mode: command latency, deadline misses, pacing lag.

In realtime mode the simulator, like a motor driver, does not wait: every control period it steps
with whatever command it holds. A control tick *meets its deadline* when the command computed from
the state the bridge published at tick ``T`` is in before the bridge steps on from tick ``T``;
otherwise the motors run one more period on an older command (a *deadline miss*, age >= 1 tick).

This module only counts; the bridge calls it. Pure Python, so it is unit-tested directly.
Memory stays flat however long the run (a 5-minute soak at 500 Hz is 150 000 ticks): latencies
go into a fixed histogram for the run's percentiles and into one window's buffer at a time, whose
median is kept when the window closes, so a latency that grows over a long run shows as a trend.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

WINDOW_S = 30.0  # s of sim time per summary window (the soak's "after the first 30 s")
PUBLISH_MEMORY = 2000  # ticks of publish times kept to match commands against (4 s at 500 Hz)
AGE_BINS = (0, 1, 2, 5)  # command age histogram edges [ticks]: 0, 1, 2-4, 5+
LATENCY_BIN_S = 5e-5  # s: resolution of the latency percentiles
LATENCY_MAX_S = 0.5  # s: the last bin holds everything slower


class RealtimeStats:
    """Counters of one realtime run. Times are ``time.monotonic()`` seconds."""

    def __init__(self, control_period: float) -> None:
        if not (math.isfinite(control_period) and control_period > 0):
            raise ValueError(f"control_period must be > 0, got {control_period!r}")
        self.period = float(control_period)
        self._published: dict[int, float] = {}
        self._published_order: deque[int] = deque()
        self._histogram = np.zeros(int(LATENCY_MAX_S / LATENCY_BIN_S) + 1, dtype=np.int64)
        self._window: list[float] = []  # latencies [s] of the current window
        self._window_index = 0
        self._window_medians: list[float] = []  # s, one per closed window
        self._max_latency = 0.0
        self.steps = 0
        self.deadline_misses = 0
        self.age_counts = [0] * len(AGE_BINS)
        self.max_lag_s = 0.0
        self.skipped_ticks = 0  # ticks the bridge could not step in time and dropped

    def on_publish(self, tick: int, wall: float) -> None:
        """The state of ``tick`` went out at ``wall``."""
        self._published[tick] = wall
        self._published_order.append(tick)
        while len(self._published_order) > PUBLISH_MEMORY:
            self._published.pop(self._published_order.popleft(), None)

    def on_command(self, tick: int, wall: float) -> float | None:
        """A command computed from the state of ``tick`` arrived; returns its latency [s]."""
        sent = self._published.get(tick)
        if sent is None:
            return None
        latency = max(wall - sent, 0.0)
        window = int(tick * self.period // WINDOW_S)
        if window != self._window_index:
            self._close_window()
            self._window_index = window
        self._window.append(latency)
        self._histogram[min(int(latency / LATENCY_BIN_S), self._histogram.size - 1)] += 1
        self._max_latency = max(self._max_latency, latency)
        return latency

    def _close_window(self) -> None:
        if self._window:
            self._window_medians.append(float(np.median(self._window)))
            self._window.clear()

    def _percentile(self, q: float) -> float:
        """``q``-th percentile [s] from the histogram (upper edge of its bin)."""
        cumulative = np.cumsum(self._histogram)
        index = int(np.searchsorted(cumulative, q / 100.0 * cumulative[-1]))
        return (index + 1) * LATENCY_BIN_S

    def on_step(self, tick: int, newest_command_tick: int | None, lag_s: float) -> None:
        """The bridge steps on from ``tick`` holding the command of ``newest_command_tick``;
        ``lag_s`` is how far the step is behind its wall-clock time."""
        self.steps += 1
        age = tick - newest_command_tick if newest_command_tick is not None else AGE_BINS[-1]
        if age >= 1:
            self.deadline_misses += 1
        bin_index = int(np.searchsorted(AGE_BINS, max(age, 0), side="right")) - 1
        self.age_counts[bin_index] += 1
        self.max_lag_s = max(self.max_lag_s, lag_s)

    def summary(self) -> dict:
        """Figures for the run summary (JSON-ready)."""
        out: dict = {
            "steps": self.steps,
            "deadline_misses": self.deadline_misses,
            "deadline_miss_fraction": round(self.deadline_misses / self.steps, 4)
            if self.steps
            else None,
            "command_age_ticks": {
                label: count
                for label, count in zip(("0", "1", "2-4", "5+"), self.age_counts, strict=True)
            },
            "max_pacing_lag_ms": round(self.max_lag_s * 1e3, 3),
            "skipped_ticks": self.skipped_ticks,
        }
        if not self._histogram.any():
            out["command_latency_ms"] = None
            return out
        medians = [*self._window_medians]
        if self._window:  # the window still open
            medians.append(float(np.median(self._window)))
        out["command_latency_ms"] = {
            "median": round(self._percentile(50) * 1e3, 3),
            "p99": round(self._percentile(99) * 1e3, 3),
            "max": round(self._max_latency * 1e3, 3),
            "median_per_window": [round(m * 1e3, 3) for m in medians],
            "window_s": WINDOW_S,
        }
        return out
