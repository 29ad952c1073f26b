"""Resident memory (RSS) of the graph's processes over a run, for the summary and the soak.

A process that leaks shows as RSS that keeps growing after start-up. Start-up itself (imports,
the first OSQP set-up, DDS discovery, the first MCAP chunks) takes memory for a while, so growth
is measured from the first sample after ``settle_s`` (30 s, the soak's criterion) to the end.
Read from ``/proc/PID/statm`` (Linux): cheap enough to sample every second. A restarted node is
a new process, so each (name, pid) gets its own series.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

PAGE_BYTES = os.sysconf("SC_PAGE_SIZE")
SETTLE_S = 30.0  # s wall after which RSS should be flat
SAMPLE_PERIOD_S = 1.0  # s wall between samples


def rss_bytes(pid: int) -> int | None:
    """Resident set size of ``pid`` in bytes, or None when the process is gone.

    A process that has exited but is not reaped yet (a zombie, as a child is for a moment while
    the launcher stops it) still has its ``/proc`` entry, with 0 resident pages: that counts as
    gone too, or a run's summary ends with that process at 0 MB (seen once in a realtime
    run's test on a slow machine)."""
    try:
        with open(f"/proc/{pid}/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, IndexError, ValueError):
        return None
    return pages * PAGE_BYTES if pages > 0 else None


@dataclass
class _Series:
    first_s: float  # s wall since the monitor started, of the first sample
    first_bytes: int
    settled_bytes: int | None = None
    last_bytes: int = 0
    max_bytes: int = 0
    samples: int = 0


class ResourceMonitor:
    """Call :meth:`poll` often (it samples every ``period_s``); :meth:`summary` at the end."""

    def __init__(
        self,
        settle_s: float = SETTLE_S,
        period_s: float = SAMPLE_PERIOD_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._clock = clock
        self._start = self._clock()
        self._next = self._start
        self.settle_s = settle_s
        self.period_s = period_s
        self._series: dict[tuple[str, int], _Series] = {}

    def poll(self, processes: dict[str, int]) -> None:
        """Sample ``{name: pid}`` if a sample is due."""
        now = self._clock()
        if now < self._next:
            return
        self._next = now + self.period_s
        elapsed = now - self._start
        for name, pid in processes.items():
            rss = rss_bytes(pid)
            if rss is not None:
                self.record(name, pid, elapsed, rss)

    def record(self, name: str, pid: int, elapsed_s: float, rss: int) -> None:
        series = self._series.get((name, pid))
        if series is None:
            series = self._series[(name, pid)] = _Series(first_s=elapsed_s, first_bytes=rss)
        if series.settled_bytes is None and elapsed_s - series.first_s >= self.settle_s:
            series.settled_bytes = rss
        series.last_bytes = rss
        series.max_bytes = max(series.max_bytes, rss)
        series.samples += 1

    def summary(self) -> dict[str, dict]:
        """Per process: RSS [MB] at the first sample, after ``settle_s``, at the end, the
        maximum, and the growth from the settled value to the end [%] (None for a process that
        lived shorter than ``settle_s``)."""
        out: dict[str, dict] = {}
        for (name, pid), s in self._series.items():
            key = name if name not in out else f"{name} (pid {pid})"
            growth = (
                round(100.0 * (s.last_bytes - s.settled_bytes) / s.settled_bytes, 2)
                if s.settled_bytes
                else None
            )
            out[key] = {
                "pid": pid,
                "samples": s.samples,
                "rss_mb_first": round(s.first_bytes / 1e6, 1),
                "rss_mb_settled": round(s.settled_bytes / 1e6, 1) if s.settled_bytes else None,
                "rss_mb_end": round(s.last_bytes / 1e6, 1),
                "rss_mb_max": round(s.max_bytes / 1e6, 1),
                "growth_after_settle_pct": growth,
            }
        return out
