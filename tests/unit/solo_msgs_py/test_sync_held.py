"""StampSync ``serves_until``: a plan made every few ticks serves the ticks until the next is due.

The gait node with a ``plan_period`` publishes a plan on every 5th tick and says in it when the
next is due. Tick k takes the newest plan from before tick k-1 as long as the next plan is not
due by tick k-1; once it is, tick k waits for it, whatever else has arrived.
"""

from __future__ import annotations

from typing import NamedTuple

import pytest

from solo_msgs_py.sync import StampSync, held_stamp

TICK = 2_000_000  # ns
EVERY = 5  # ticks per plan


class Plan(NamedTuple):
    stamp_ns: int
    next_ns: int


def _plan(tick: int) -> Plan:
    return Plan(tick * TICK, (tick + EVERY) * TICK - 100_000)


def _sync() -> StampSync:
    return StampSync(
        ("joints",),
        previous=("plan",),
        serves_until={"plan": lambda plan: plan.next_ns},
    )


def _plan_ticks(n_ticks: int) -> list[int]:
    return [k for k in range(n_ticks) if k % EVERY == 0]


def _run(events: list[tuple[str, int]]) -> dict[int, int]:
    """Feed (key, tick) events in order; the plan tick each fired joints tick took."""
    sync = _sync()
    taken: dict[int, int] = {}
    for key, tick in events:
        value = _plan(tick) if key == "plan" else tick
        ready = sync.add(key, tick * TICK, value)
        if ready is not None:
            taken[ready["joints"]] = ready["plan"].stamp_ns // TICK
    return taken


def test_a_plan_serves_the_ticks_until_the_next_is_due() -> None:
    n = 16
    # plans first (as in one process, where the gait node answers before the swing node)
    events = []
    for k in range(n):
        if k in _plan_ticks(n):
            events.append(("plan", k))
        events.append(("joints", k))
    taken = _run(events)
    # tick 0 takes its own plan; tick k the newest plan made at or before tick k-1
    assert taken == {0: 0} | {k: ((k - 1) // EVERY) * EVERY for k in range(1, n)}


def test_a_due_plan_is_waited_for() -> None:
    sync = _sync()
    sync.add("plan", 0, _plan(0))
    for k in range(EVERY + 1):
        assert sync.add("joints", k * TICK, k) is not None  # ticks 0..5 take plan 0
    # tick 6 needs plan 5 (due at tick 5): it waits, though plan 0 is still held
    assert sync.add("joints", 6 * TICK, 6) is None
    assert sync.missing(6 * TICK) == ["plan"]
    ready = sync.add("plan", 5 * TICK, _plan(5))
    assert ready is not None and ready["joints"] == 6 and ready["plan"].stamp_ns == 5 * TICK


@pytest.mark.parametrize("seed", range(6))
def test_the_plan_a_tick_takes_does_not_depend_on_arrival_order(seed: int) -> None:
    """Each plan may come late, up to the tick that needs it: the result is the same."""
    import random

    rng = random.Random(seed)
    n = 21
    reference = None
    for _ in range(5):
        events = [("joints", k) for k in range(n)]
        for p in _plan_ticks(n):
            # a plan comes after joints p-1 at the earliest and before joints p+1 (which needs it)
            latest = events.index(("joints", p + 1)) if p + 1 < n else len(events)
            earliest = events.index(("joints", p - 1)) + 1 if p > 0 else 0
            events.insert(rng.randint(earliest, latest), ("plan", p))
        taken = _run(events)
        assert sorted(taken) == list(range(n))
        reference = reference or taken
        assert taken == reference


def test_a_plan_of_every_tick_is_not_held() -> None:
    """A plan whose next is due at the next tick (next_plan_in 0) serves only its own tick + 1."""
    sync = StampSync(
        ("joints",), previous=("plan",), serves_until={"plan": lambda plan: plan.stamp_ns}
    )
    sync.add("plan", 0, Plan(0, 0))
    assert sync.add("joints", 0, 0) is not None
    assert sync.add("joints", TICK, 1) is not None  # tick 1 takes plan 0, the tick before's
    assert sync.add("joints", 2 * TICK, 2) is None  # tick 2 waits for plan 1
    assert sync.add("plan", TICK, Plan(TICK, TICK))["plan"].stamp_ns == TICK


def test_serves_until_must_name_a_previous_input() -> None:
    with pytest.raises(ValueError, match="serves_until"):
        StampSync(("joints",), previous=("estimate",), serves_until={"plan": lambda p: 0})


def test_with_two_previous_inputs_each_follows_its_own_rule() -> None:
    """The estimate comes every tick, the plan every 5th: tick k takes estimate k-1 and the
    newest plan made at or before tick k-1."""
    sync = StampSync(
        ("joints",),
        previous=("estimate", "plan"),
        serves_until={"plan": lambda plan: plan.next_ns},
    )
    sync.add("plan", 0, _plan(0))
    sync.add("estimate", 0, "e0")
    assert sync.add("joints", 0, 0) == {"joints": 0, "estimate": "e0", "plan": _plan(0)}
    for k in range(1, 3 * EVERY):
        assert sync.add("joints", k * TICK, k) is None or k == 1  # tick 1 takes e0 at once
        if k > 1:
            plan_due = (k - 1) % EVERY == 0  # the plan of tick k-1 is due too
            assert sync.missing(k * TICK) == ["estimate"] + (["plan"] if plan_due else [])
            ready = sync.add("estimate", (k - 1) * TICK, f"e{k - 1}")
            if plan_due:  # still waiting, for the plan
                assert ready is None and sync.missing(k * TICK) == ["plan"]
                ready = sync.add("plan", (k - 1) * TICK, _plan(k - 1))
            assert ready == {
                "joints": k,
                "estimate": f"e{k - 1}",
                "plan": _plan(((k - 1) // EVERY) * EVERY),
            }


def test_held_stamp_is_the_newest_older_sample_while_it_serves() -> None:
    samples = {0: _plan(0), 5 * TICK: _plan(5)}
    until = lambda plan: plan.next_ns  # noqa: E731
    assert held_stamp(samples, 7 * TICK, until) == 5 * TICK
    assert held_stamp(samples, 9 * TICK, until) == 5 * TICK
    assert held_stamp(samples, 10 * TICK, until) is None  # plan 10 is due by then
    assert held_stamp(samples, 0, until) is None  # nothing older
    assert held_stamp({}, 7 * TICK, until) is None
