"""Pairing of stamped inputs, so a node computes tick t from the inputs *of tick t*.

In lockstep every tick's data arrive on several topics in an order DDS does not fix. A node that
used "whatever arrived last" would compute different results in two identical runs. Instead a
node keeps a few recent samples per input, keyed by stamp, and fires when all its required inputs
for one stamp are present (and, for inputs taken from the tick before, the sample of that tick).
Pure Python (no rclpy), so it is unit-tested directly.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

DEFAULT_KEEP = 64  # samples per input: > the ~22 ms subscriber stalls at 500 Hz
REALTIME_PREVIOUS_WINDOW_NS = 20_000_000  # ns: realtime previous inputs up to 10 ticks old
PRIMARY_MEMORY = 8  # stamps of the first required input remembered, to find "the tick before"


def _checked_keep(keep: object) -> int:
    if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
        raise ValueError(f"keep: must be an integer >= 1, got {keep!r}")
    return keep


def held_stamp(
    samples: Mapping[int, Any], before_ns: int, serves_until: Callable[[Any], int]
) -> int | None:
    """The stamp of the newest of ``samples`` (stamp -> value) older than tick ``before_ns``
    if it still serves that tick, its writer's next sample not due by then
    (``serves_until(value)`` > ``before_ns``); else None. A writer that sends every tick serves
    only its own tick."""
    older = [s for s in samples if s < before_ns]
    if not older:
        return None
    newest = max(older)
    return newest if serves_until(samples[newest]) > before_ns else None


def drop_oldest(samples: dict[int, Any], keep: int) -> None:
    """Trim ``samples`` (stamp -> value) to ``keep``, oldest stamp first, in whatever order
    they came (also for a node's own per-tick buffers)."""
    while len(samples) > keep:
        del samples[min(samples)]


def previous_window(latest_inputs_only: bool) -> int | None:
    """``previous_window_ns`` for a node's :class:`StampSync`: the realtime window when the node
    reads only the newest inputs (``latest_inputs_only``), else None (exactly the tick before)."""
    return REALTIME_PREVIOUS_WINDOW_NS if latest_inputs_only else None


class StampSync:
    """Collects samples ``(key, stamp_ns, value)``; :meth:`add` returns the complete set.

    ``required`` keys must all be present with the same stamp for a tick to fire; every tick fires
    at most once, and never for a stamp older than the last one fired (late data are dropped).

    ``previous`` keys come from the tick BEFORE: for tick k a ``previous`` input is the newest
    sample with a stamp ``s``, ``before <= s < k``, where ``before`` is the tick before k (the
    newest stamp of the first required input seen below k, whether that tick fired or not); when
    there is none (the first tick, or its writer skipped a tick or was down) the tick waits and
    takes the sample of tick k itself as soon as it comes. So a sample from before an outage is
    never carried across it. The swing and stance nodes take the state estimate and the
    gait plan of tick k-1 this way, and the gait node the estimate: they then compute tick k in
    parallel with the estimator and the gait node (which work on tick k), instead of one after
    the other, which takes two process-to-process hops off every tick's path through the graph.
    A writer's samples arrive in order, so in lockstep the choice never depends on the arrival
    order between topics: runs stay deterministic. Every tick that waits keeps waiting until its
    sample comes, oldest first: a node off the path to the motors (the gait node plans tick k for
    the stance node's tick k+1) can see tick k+1's joints before tick k-1's estimate, and if the
    newer tick took the place of the older one, the older would never fire (seen under load: a
    plan missing from one run of two, and the runs differed from there).

    ``serves_until``: for a ``previous`` input whose writer does not send every tick (the gait
    node with a ``plan_period``), a function of a sample giving the stamp of the writer's next
    sample (:func:`solo_msgs_py.gait_plan.plan_serves_until`). When no sample has a stamp from
    the tick before on, the newest older one serves tick k if the next is not due by the tick
    before; else the tick waits for that next one, as for any input. Which sample serves a tick
    still depends only on stamps, so lockstep runs stay deterministic.

    With ``previous_window_ns`` (realtime, where every node reads only the newest samples and
    skips ticks when it falls behind, each node different ones) a ``previous`` input is instead
    the newest sample no older than that window, tick k's own included: waiting for exactly the
    tick before would leave most ticks unanswered.
    """

    def __init__(
        self,
        required: Iterable[str],
        keep: int = DEFAULT_KEEP,
        previous: Iterable[str] = (),
        previous_window_ns: int | None = None,
        serves_until: Mapping[str, Callable[[Any], int]] | None = None,
    ) -> None:
        self.required = tuple(required)
        self.previous = tuple(previous)
        self.previous_window_ns = previous_window_ns
        self.serves_until = dict(serves_until or {})
        if not set(self.serves_until) <= set(self.previous):
            raise ValueError(
                f"serves_until: {sorted(self.serves_until)} must be among previous {self.previous}"
            )
        if not self.required:
            raise ValueError("required: give at least one input key")
        if set(self.required) & set(self.previous):
            raise ValueError(f"previous: {self.previous} overlaps required {self.required}")
        self._keep = _checked_keep(keep)
        self._samples: dict[str, dict[int, Any]] = {k: {} for k in self.required + self.previous}
        # Ticks complete but for a previous input, oldest first. In lockstep every one of them
        # waits (see the class docstring); with a window only the newest.
        self._waiting: list[int] = []
        self._primary_seen: list[int] = []  # recent stamps of required[0], for "the tick before"
        self.last_fired_ns = -1

    def add(self, key: str, stamp_ns: int, value: Any) -> dict[str, Any] | None:
        """Store a sample; if it completes a tick, return that tick's ``{key: value}``."""
        samples = self._samples.get(key)
        if samples is None:
            inputs = self.required + self.previous
            raise KeyError(f"{key!r} is not one of the required inputs {inputs}")
        if key in self.previous:
            if stamp_ns < self.last_fired_ns and self.previous_window_ns is None:
                return None  # older than any tick still to come can use
            samples[stamp_ns] = value
            drop_oldest(samples, self._keep)
            return self._fire_waiting()
        if stamp_ns <= self.last_fired_ns:
            return None
        samples[stamp_ns] = value
        drop_oldest(samples, self._keep)
        if self.previous and key == self.required[0]:
            self._primary_seen.append(stamp_ns)
            del self._primary_seen[:-PRIMARY_MEMORY]
        if all(stamp_ns in self._samples[k] for k in self.required):
            return self._try_fire(stamp_ns)
        return None

    def _previous_for(self, key: str, stamp_ns: int) -> int | None:
        """The stamp of ``key``'s sample for tick ``stamp_ns`` (see the class docstring)."""
        samples = self._samples[key]
        if self.previous_window_ns is not None:  # realtime: the newest sample in the window
            recent = [s for s in samples if stamp_ns - self.previous_window_ns <= s <= stamp_ns]
            return max(recent) if recent else None
        before = max((s for s in self._primary_seen if s < stamp_ns), default=self.last_fired_ns)
        earlier = [s for s in samples if before <= s < stamp_ns]
        if earlier:
            return max(earlier)
        until = self.serves_until.get(key)
        held = None if until is None else held_stamp(samples, before, until)
        if held is not None:
            return held  # the writer's next sample is not due by the tick before
        return stamp_ns if stamp_ns in samples else None

    def _fire_waiting(self) -> dict[str, Any] | None:
        """Fire the oldest waiting tick that a new previous sample completed, if any."""
        for stamp_ns in list(self._waiting):
            result = self._try_fire(stamp_ns)
            if result is not None:
                return result
        return None

    def _try_fire(self, stamp_ns: int) -> dict[str, Any] | None:
        if not all(stamp_ns in self._samples[k] for k in self.required):
            # trimmed away meanwhile (``keep`` newer ticks came)
            self._waiting = [s for s in self._waiting if s != stamp_ns]
            return None
        chosen = {k: self._previous_for(k, stamp_ns) for k in self.previous}
        if any(s is None for s in chosen.values()):
            if stamp_ns not in self._waiting:
                if self.previous_window_ns is not None:
                    self._waiting = [max([stamp_ns, *self._waiting])]  # the newest only
                else:
                    self._waiting = sorted([*self._waiting, stamp_ns])[-self._keep :]
            return None
        result = {k: self._samples[k][stamp_ns] for k in self.required}
        result.update((k, self._samples[k][s]) for k, s in chosen.items())
        self.last_fired_ns = stamp_ns
        # Older waiting ticks can never fire now (a tick never fires after a newer one).
        self._waiting = [s for s in self._waiting if s > stamp_ns]
        for k in self.required:
            for old in [s for s in self._samples[k] if s <= stamp_ns]:
                del self._samples[k][old]
        for k, used in chosen.items():  # what may serve the next tick stays
            held = self.previous_window_ns is not None or k in self.serves_until
            keep_from = used if held else stamp_ns
            for old in [s for s in self._samples[k] if s < keep_from]:
                del self._samples[k][old]
        return result

    def missing(self, stamp_ns: int) -> list[str]:
        """The inputs that have no sample for ``stamp_ns`` (yet)."""
        return [k for k in self.required if stamp_ns not in self._samples[k]] + [
            k for k in self.previous if self._previous_for(k, stamp_ns) is None
        ]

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
        self._waiting.clear()
        self._primary_seen.clear()
        self.last_fired_ns = -1
