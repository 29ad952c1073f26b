"""Timing helpers shared by the per-package micro-benchmarks (``python -m <pkg>.bench_step``).

Speed is measured in benchmarks, not in tests: these print median and p99 and the ratio to a
recorded baseline; they assert nothing.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

P99 = 99.0  # percentile reported next to the median


def time_calls(call: Callable[..., Any], inputs: Sequence[tuple], n_warmup: int) -> np.ndarray:
    """Per-call wall times [µs] of ``call(*args)`` over ``inputs[n_warmup:]`` (warm-up untimed)."""
    for args in inputs[:n_warmup]:
        call(*args)
    timed = inputs[n_warmup:]
    times = np.empty(len(timed))
    clock = time.perf_counter
    for k, args in enumerate(timed):
        start = clock()
        call(*args)
        times[k] = clock() - start
    return times * 1e6


def report(label: str, us: np.ndarray, baseline_median_us: float) -> None:
    """Print median and p99 [µs] of ``us`` and the speed-up against ``baseline_median_us``."""
    median = float(np.median(us))
    print(f"{label}, {us.size} calls: median {median:.1f} us, p99 {np.percentile(us, P99):.1f} us")
    print(
        f"baseline median {baseline_median_us:.1f} us -> speed-up "
        f"{baseline_median_us / median:.2f}x"
    )


def calls_argument(description: str, default: int) -> int:
    """The ``--calls N`` option of a micro-benchmark's command line."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--calls", type=int, default=default, help="timed calls")
    calls = parser.parse_args().calls
    if calls < 1:
        parser.error("--calls must be >= 1")
    return calls
