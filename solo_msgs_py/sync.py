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


class StampSync:
    """Collects samples ``(key, stamp_ns, value)``; :meth:`add` returns the complete set.

    ``required`` keys must all be present with the same stamp for a tick to fire; every tick fires
    at most once, and never for a stamp older than the last one fired (late data are dropped).
    """

    def __init__(self, required: Iterable[str], keep: int = DEFAULT_KEEP) -> None:
        self.required = tuple(required)
        if not self.required:
            raise ValueError("required: give at least one input key")
        if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
            raise ValueError(f"keep: must be an integer >= 1, got {keep!r}")
        self._keep = keep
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
        while len(samples) > self._keep:
            del samples[min(samples)]  # the oldest stamp, even when samples came out of order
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
