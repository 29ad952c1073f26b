"""Pairing of stamped inputs, so a node computes tick t from the inputs *of tick t*.

In lockstep every tick's data arrive on several topics in an order DDS does not fix. A node that
used "whatever arrived last" would compute different results in two identical runs. Instead a
node keeps a few recent samples per input, keyed by stamp, and fires when all its required inputs
for one stamp are present. Pure Python (no rclpy), so it is unit-tested directly.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

DEFAULT_KEEP = 64  # samples per input: > the ~22 ms subscriber stalls at 500 Hz


def _checked_keep(keep: object) -> int:
    if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
        raise ValueError(f"keep: must be an integer >= 1, got {keep!r}")
    return keep


def _drop_oldest(samples: dict[int, Any], keep: int) -> None:
    """Trim ``samples`` (stamp -> value) to ``keep``, oldest stamp first, in whatever order
    they came."""
    while len(samples) > keep:
        del samples[min(samples)]


class StampSync:
    """Collects samples ``(key, stamp_ns, value)``; :meth:`add` returns the complete set.

    ``required`` keys must all be present with the same stamp for a tick to fire; every tick fires
    at most once, and never for a stamp older than the last one fired (late data are dropped).
    """

    def __init__(self, required: Iterable[str], keep: int = DEFAULT_KEEP) -> None:
        self.required = tuple(required)
        if not self.required:
            raise ValueError("required: give at least one input key")
        self._keep = _checked_keep(keep)
        self._samples: dict[str, dict[int, Any]] = {k: {} for k in self.required}
        self.last_fired_ns = -1

    def add(self, key: str, stamp_ns: int, value: Any) -> dict[str, Any] | None:
        """Store a sample; if it completes the set for ``stamp_ns``, return ``{key: value}``."""
        if key not in self._samples:
            raise KeyError(f"{key!r} is not one of the required inputs {self.required}")
        if stamp_ns <= self.last_fired_ns:
            return None
        samples = self._samples[key]
        samples[stamp_ns] = value
        _drop_oldest(samples, self._keep)
        if all(stamp_ns in self._samples[k] for k in self.required):
            result = {k: self._samples[k][stamp_ns] for k in self.required}
            self.last_fired_ns = stamp_ns
            for k in self.required:
                for old in [s for s in self._samples[k] if s <= stamp_ns]:
                    del self._samples[k][old]
            return result
        return None

    def missing(self, stamp_ns: int) -> list[str]:
        """The required inputs that have no sample for ``stamp_ns`` (yet)."""
        return [k for k in self.required if stamp_ns not in self._samples[k]]

    def is_repeat(self, key: str, stamp_ns: int) -> bool:
        """True for a second copy of the first required input of the tick that fired last.

        The bridge re-sends tick 0 while the graph is starting (a message sent before a reader
        matched is lost); a node that already computed that tick answers the copy by sending its
        last output again, so a node further down that missed it still gets it.
        """
        return key == self.required[0] and stamp_ns == self.last_fired_ns

    def reset(self) -> None:
        for samples in self._samples.values():
            samples.clear()
        self.last_fired_ns = -1


class PreviousTickPairing:
    """Pairs each tick's primary sample with the secondary sample of the tick BEFORE it.

    The gait node plans tick k from the joints of tick k and the state estimate of tick k-1, so
    it runs in parallel with the estimator (which is working on tick k) instead of after it:
    one process-to-process hop less on every tick's path through the graph. For a secondary
    sample to count as "the tick before", its stamp ``s`` must satisfy ``last <= s < k`` with
    ``last`` the primary stamp that fired before (the newest such ``s`` wins). When there is
    none (the first tick, or the estimator skipped a tick) the pairing waits and takes the
    secondary of tick k itself as soon as it comes. A writer's samples arrive in order, so in
    lockstep the choice never depends on arrival order between topics: runs are deterministic.

    :meth:`add_primary` and :meth:`add_secondary` return ``(stamp_ns, primary, secondary,
    secondary_stamp_ns)`` when a tick fires, else None. Pure Python (no rclpy).
    """

    def __init__(self, keep: int = DEFAULT_KEEP) -> None:
        self._keep = _checked_keep(keep)
        self._secondaries: dict[int, Any] = {}
        self._pending: tuple[int, Any] | None = None  # the newest primary not fired yet
        self.last_fired_ns = -1

    def add_primary(self, stamp_ns: int, value: Any) -> tuple[int, Any, Any, int] | None:
        if stamp_ns <= self.last_fired_ns:
            return None
        if self._pending is None or stamp_ns > self._pending[0]:
            self._pending = (stamp_ns, value)
        return self._try_fire()

    def add_secondary(self, stamp_ns: int, value: Any) -> tuple[int, Any, Any, int] | None:
        self._secondaries[stamp_ns] = value
        _drop_oldest(self._secondaries, self._keep)
        return self._try_fire()

    def is_repeat(self, stamp_ns: int) -> bool:
        """True for a second copy of the primary of the tick that fired last (see
        :meth:`StampSync.is_repeat`)."""
        return stamp_ns == self.last_fired_ns

    def _try_fire(self) -> tuple[int, Any, Any, int] | None:
        if self._pending is None:
            return None
        stamp_ns, primary = self._pending
        earlier = [s for s in self._secondaries if self.last_fired_ns <= s < stamp_ns]
        if earlier:
            chosen = max(earlier)
        elif stamp_ns in self._secondaries:
            chosen = stamp_ns
        else:
            return None
        secondary = self._secondaries[chosen]
        self._pending = None
        self.last_fired_ns = stamp_ns
        for old in [s for s in self._secondaries if s < chosen]:
            del self._secondaries[old]
        return stamp_ns, primary, secondary, chosen

    def reset(self) -> None:
        self._secondaries.clear()
        self._pending = None
        self.last_fired_ns = -1
