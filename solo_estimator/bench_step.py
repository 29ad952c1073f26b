"""Micro-benchmark of ``StateEstimator.step`` on trot-like samples:
``python -m solo_estimator.bench_step``.

Feeds 2 ms sensor samples of a trotting-like motion (joint angles oscillating about the
standing pose, a slightly rocking IMU, diagonal pairs of feet trusted in turn with ramps),
then times ``N_CALLS`` calls and prints the median and 99th percentile in microseconds and the
median's speed-up over ``BASELINE_MEDIAN_US``.
"""

from __future__ import annotations

import numpy as np

from solo_estimator.estimator import StateEstimator, contact_trust_from_schedule
from solo_estimator.orientation import quat_exp
from solo_msgs_py.benchmarking import calls_argument, report, time_calls
from solo_msgs_py.robot import GRAVITY, STANDING_JOINT_POSITIONS

TICK_S = 0.002  # s, sensor period
N_WARMUP = 200  # untimed samples
N_CALLS = 4000  # timed samples
STEP_PERIOD = 0.3  # s, trot cycle
JOINT_AMPLITUDE = 0.15  # rad, joint oscillation about the standing pose
TILT_AMPLITUDE = 0.03  # rad, IMU roll/pitch rocking
TRUST_WINDOW = 0.2  # fraction of stance over which trust ramps
# Trot offsets in cycles (FL FR HL HR): diagonal pairs in phase.
LEG_OFFSETS = np.array([0.0, 0.5, 0.5, 0.0])
DUTY = 0.5
# µs, median of the pre-optimisation StateEstimator (F, B, Q, R rebuilt per tick,
# np.cross, numpy quaternion algebra, validation in every stage), measured
# with this script on the shared 2-core dev machine on 2026-12-14 before any change. The load
# of that machine changes timings by up to 2x: for a fair ratio run the old and the new code
# back to back and compare those medians rather than this constant.
BASELINE_MEDIAN_US = 316.8


def sample(t: float) -> tuple:
    """(t, q (12,), dq (12,), quat xyzw (4,), gyro (3,), accel (3,), trust (4,)) at ``t``."""
    w = 2.0 * np.pi / STEP_PERIOD
    phase_shift = np.repeat(2.0 * np.pi * LEG_OFFSETS, 3) + np.tile([0.0, 0.3, 0.6], 4)
    q = STANDING_JOINT_POSITIONS + JOINT_AMPLITUDE * np.sin(w * t + phase_shift)
    dq = JOINT_AMPLITUDE * w * np.cos(w * t + phase_shift)
    tilt = TILT_AMPLITUDE * np.array([np.sin(w * t), np.cos(w * t), 0.0])
    quat = quat_exp(tilt)
    gyro = TILT_AMPLITUDE * w * np.array([np.cos(w * t), -np.sin(w * t), 0.0])
    accel = np.array([0.2 * np.sin(w * t), 0.1 * np.cos(w * t), GRAVITY])
    phase = np.mod(t / STEP_PERIOD - LEG_OFFSETS, 1.0)
    stance = phase < DUTY
    stance_progress = np.where(stance, phase / DUTY, 0.0)
    swing_progress = np.where(stance, 0.0, (phase - DUTY) / (1.0 - DUTY))
    trust = contact_trust_from_schedule(stance, stance_progress, swing_progress, TRUST_WINDOW)
    return t, q, dq, quat, gyro, accel, trust


def run(n_calls: int = N_CALLS) -> np.ndarray:
    """Per-call times [µs] of ``n_calls`` ``StateEstimator.step`` calls."""
    estimator = StateEstimator()
    samples = [sample(k * TICK_S) for k in range(N_WARMUP + n_calls)]
    return time_calls(estimator.step, samples, N_WARMUP)


def main() -> None:
    n = calls_argument(__doc__.splitlines()[0], N_CALLS)
    report("StateEstimator.step (trot samples)", run(n), BASELINE_MEDIAN_US)


if __name__ == "__main__":
    main()
