"""Micro-benchmark of ``GaitPlanner.step`` on trot ticks: ``python -m solo_gait.bench_step``.

Drives the planner with a base trotting forward at a constant command (2 ms ticks, the control
rate), lets the stand -> trot transition settle, then times ``N_CALLS`` calls and prints the
median and 99th percentile in microseconds and the median's speed-up over ``BASELINE_MEDIAN_US``.
"""

from __future__ import annotations

import numpy as np

from solo_gait.planner import GaitPlanner
from solo_msgs_py.benchmarking import calls_argument, report, time_calls

TICK_S = 0.002  # s, control period
WARMUP_S = 1.0  # s, past the stand -> trot transition (blend_time 0.5 s)
N_CALLS = 4000  # timed calls (8 s of trot)
BASE_HEIGHT = 0.24  # m
CMD = np.array([0.3, 0.05, 0.2])  # (vx m/s, vy m/s, wz rad/s), heading frame
# (4, 2) m, nominal foot positions relative to the base, leg order FL FR HL HR.
FOOT_OFFSETS = np.array([[0.1946, 0.147], [0.1946, -0.147], [-0.1946, 0.147], [-0.1946, -0.147]])
FOOT_Z = 0.016  # m, foot-ball centre height on the floor
# µs, median of the pre-optimisation GaitPlanner (numpy.polynomial, 15 _Core integrations per
# contact schedule, validation in every stage), measured
# with this script on the shared 2-core dev machine on 2026-12-14 before any change. The load
# of that machine changes timings by up to 2x: for a fair ratio run the old and the new code
# back to back and compare those medians rather than this constant.
BASELINE_MEDIAN_US = 656.8


def tick_inputs(t: float) -> tuple:
    """(t, base_position (3,), yaw, base_velocity (3,), cmd (3,), feet (4, 3)) at time ``t``."""
    yaw = CMD[2] * t
    v_world = np.array(
        [
            np.cos(yaw) * CMD[0] - np.sin(yaw) * CMD[1],
            np.sin(yaw) * CMD[0] + np.cos(yaw) * CMD[1],
            0.0,
        ]
    )
    p = np.array([CMD[0] * t, CMD[1] * t, BASE_HEIGHT + 0.005 * np.sin(20.0 * t)])
    c, s = np.cos(yaw), np.sin(yaw)
    feet = np.empty((4, 3))
    feet[:, 0] = p[0] + c * FOOT_OFFSETS[:, 0] - s * FOOT_OFFSETS[:, 1]
    feet[:, 1] = p[1] + s * FOOT_OFFSETS[:, 0] + c * FOOT_OFFSETS[:, 1]
    feet[:, 2] = FOOT_Z + 0.01 * np.abs(np.sin(np.pi * t / 0.15 + np.arange(4)))
    return t, p, yaw, v_world, CMD, feet


def run(n_calls: int = N_CALLS) -> np.ndarray:
    """Per-call times [µs] of ``n_calls`` steady-trot ``GaitPlanner.step`` calls."""
    planner = GaitPlanner()
    n_warm = int(round(WARMUP_S / TICK_S))
    inputs = [tick_inputs(k * TICK_S) for k in range(n_warm + n_calls)]
    return time_calls(planner.step, inputs, n_warm)


def main() -> None:
    n = calls_argument(__doc__.splitlines()[0], N_CALLS)
    report("GaitPlanner.step (trot ticks)", run(n), BASELINE_MEDIAN_US)


if __name__ == "__main__":
    main()
