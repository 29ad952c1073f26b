"""The realtime control period for this machine: measured, not assumed.

Why. In realtime the walking graph must finish each tick's chain (sim bridge -> swing -> stance
-> sim bridge) within the tick, on a 2-core machine that also runs the estimator, the gait node
and the recorder. How long that takes scales with how fast the machine runs Python, and those
machines differ by more than 2x (so does one VM from hour to hour):

- round 12's machine: the three per-tick cores (``bench_step`` of the estimator, gait planner and
  swing controller) took 338 µs together (141 + 88 + 109), and 6 ms ticks held with 0.2-0.6 %
  of the commands late in 5-minute soaks;
- round 14's machine, whose speed changed from minute to minute: 407-919 µs. At 6 ms, with
  407 µs measured before the run, 6 % of the ticks stepped before their command came in and a
  1.5 m/s run held; with 435 µs, 21 % and a 31 s acceptance scenario fell at 12.8 s; with
  740-875 µs, 37 % and 78 % (command latency median 4.3 and 7.1 ms) and a 0.4 m/s trot with
  turns fell in one of those two runs. At 8 ms, with 700-919 µs, at most 10 of 1500 ticks were
  late (median 2.5-3.4 ms) and nothing fell. At 10 ms only 1 of 1200 was late, but the trot
  fell at 1.9 s: a 0.15 s swing gets too few ticks. So there is no longer tick to fall back to
  than 8 ms; a machine too slow even for that gets it, and its summary counts the late ticks;
- round 15's machine, slower again in some minutes (a fifth of its CPU time taken by the host):
  at 858 and 1119 µs the demo fell at 8 ms at 3.8-3.9 s with half of the commands late, so
  beyond :data:`SLOW_MACHINE_US` the launcher warns before the run and the summary says so.

A late command is not a small error: the swing and stance nodes compensate exactly one tick of
latency (``latency_s``), so a command two ticks late acts on a state it was not computed for.
So ``solo-launch --mode realtime`` times the three cores here for a moment before the run
(:func:`core_cost_us`, about 0.7 s) and takes the shortest period in :data:`PERIODS_S` that
gives each ms of the tick at most :data:`CORE_US_PER_TICK_MS` of that cost
(:func:`period_for`): 338 µs -> 6 ms, 400 µs -> 8 ms. The figure sits just above round 12's
6 ms tick (56 µs per ms: on time) and below round 14's 435 µs at 6 ms (73 µs per ms: a fall);
8 ms carries far more (115 µs per ms was on time). The measurement is a snapshot of a machine
whose speed can change within the run, so the threshold leans to the safe side: a machine near
it gets 8 ms, whose cost is coarser swing tracking (19-24 mm RMS against 11 mm at 6 ms, in
realtime), not a fall. A user's ``--realtime-period`` or ``sim_bridge.control_period`` wins.
Lockstep never needs this: the sim waits for each command.

Pure Python (the cores' own micro-benchmarks), no rclpy.
"""

from __future__ import annotations

import math

import numpy as np

PERIODS_S = (0.006, 0.008)  # s, the realtime ticks to choose from, shortest first
CORE_US_PER_TICK_MS = 63.0  # µs of the cores' per-tick cost one ms of the tick can carry
# µs of the cores' per-tick cost beyond which even the longest tick may not hold: round 14's
# machine held 8 ms ticks at 700-919 µs (at most 10 of 1500 ticks late); round 15's, at 858
# and 1119 µs with a fifth of its CPU time taken by the host, fell in the demo at 3.8-3.9 s
# with half of the commands late, on round 14's code and on its own.
SLOW_MACHINE_US = 850.0
CALLS = 150  # timed calls per core: a median steady to ~10 % in about 0.7 s on a slow machine


def core_costs_us(calls: int = CALLS) -> dict[str, float]:
    """Median µs per call of the ``estimator``, ``gait`` planner and ``swing`` controller on
    this machine (each core's ``bench_step`` inputs: trot ticks)."""
    if isinstance(calls, bool) or not isinstance(calls, int) or calls < 1:
        raise ValueError(f"calls: must be an integer >= 1, got {calls!r}")
    from solo_estimator import bench_step as estimator_bench
    from solo_gait import bench_step as gait_bench
    from solo_swing import bench_step as swing_bench

    return {
        "estimator": float(np.median(estimator_bench.run(calls))),
        "gait": float(np.median(gait_bench.run(calls))),
        "swing": float(np.median(swing_bench.time_step(calls))),
    }


def core_cost_us(calls: int = CALLS) -> float:
    """Median µs per tick of the estimator, gait planner and swing controller on this machine,
    summed (:func:`core_costs_us`; realtime plans every tick)."""
    return float(sum(core_costs_us(calls).values()))


def period_for(cost_us: float) -> float:
    """The shortest period in :data:`PERIODS_S` whose ms each carry at most
    :data:`CORE_US_PER_TICK_MS` of ``cost_us``; the longest when none does (a machine that slow
    cannot keep even that, and a longer tick loses the trot)."""
    if isinstance(cost_us, bool) or not isinstance(cost_us, (int, float)):
        raise ValueError(f"cost_us: must be a number, got {cost_us!r}")
    if not math.isfinite(cost_us) or cost_us <= 0.0:
        raise ValueError(f"cost_us: must be finite and > 0, got {cost_us!r}")
    for period in PERIODS_S:
        if cost_us <= CORE_US_PER_TICK_MS * period * 1e3:
            return period
    return PERIODS_S[-1]


def beyond_sizing(cost_us: float) -> bool:
    """Whether ``cost_us`` is more than the longest period in :data:`PERIODS_S` was seen to
    carry (:data:`SLOW_MACHINE_US`). Such a machine still gets that period (see
    :func:`period_for`), with a warning."""
    return cost_us > SLOW_MACHINE_US


def slow_machine_warning(cost_us: float) -> str:
    """What ``solo-launch`` tells the user when :func:`beyond_sizing` holds."""
    return (
        f"the controllers' cores take {cost_us:.0f} µs per tick on this machine, more than the "
        f"{PERIODS_S[-1] * 1e3:g} ms realtime tick is sized for ({SLOW_MACHINE_US:.0f} µs): "
        "expect late commands, and a robot that may fall; --mode lockstep runs at the "
        "machine's own pace"
    )


AUTO = "auto"  # --realtime-period's default: measure (core_cost_us, period_for)
MAX_PERIOD_S = 0.05  # s: a longer tick cannot balance a trot (a swing lasts 0.15 s)


def parse_period(text: str) -> float | None:
    """``--realtime-period`` value: ``auto`` (None), or seconds, a whole number of the sim's
    physics steps in [2 steps, :data:`MAX_PERIOD_S`]. ``ValueError`` naming the option else."""
    from solo_sim_bridge.config import BridgeConfig

    value = text.strip().lower()
    if value == AUTO:
        return None
    try:
        period = float(value)
    except ValueError:
        raise ValueError(f"--realtime-period must be seconds or 'auto', got {text!r}") from None
    physics_dt = BridgeConfig().physics_dt
    if not 2 * physics_dt - 1e-12 <= period <= MAX_PERIOD_S:
        raise ValueError(
            f"--realtime-period must be in [{2 * physics_dt:g}, {MAX_PERIOD_S:g}] s, got {text!r}"
        )
    try:
        BridgeConfig(control_period=period)
    except ValueError:  # its message names the bridge's parameter, not this option
        raise ValueError(
            f"--realtime-period must be a whole number of the sim's {physics_dt * 1e3:g} ms "
            f"physics steps, got {text!r}"
        ) from None
    return period
