"""Micro-benchmark of one :meth:`solo_swing.controller.SwingController.step` call.

    python -m solo_swing.bench_step [--calls 3000] [--json]

A realistic trot tick: diagonal pair FL + HR in swing, FR + HL in stance, the base moving
forward at ``BASE_SPEED`` with a small constant tilt and yaw rate. The swing feet follow a
lift-and-step path (foot references with position, velocity and acceleration); the measured
joints are the exact joint references plus Gaussian noise, so every call sees a new state.
The inputs of ``N_DISTINCT_TICKS`` ticks are precomputed and cycled; only ``step`` is timed
(``time.perf_counter_ns`` around each call). Prints the median and p99 in microseconds and
the ratio of the median to :data:`BASELINE_MEDIAN_US`. The machine is shared: compare
medians measured back to back.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence

import numpy as np

from solo_msgs_py.robot import LEGS, STANDING_BASE_HEIGHT, STANDING_JOINT_POSITIONS
from solo_swing import controller as ctl
from solo_swing import kinematics as kin
from solo_swing import whole_body_ik as wbik

# Median of SwingController.step on these ticks for the implementation before the speed-up
# (commit 52bec2d; its outputs are pinned in tests/unit/solo_swing/data), timed back to back
# with the optimised one on the shared 2-core dev machine on 2026-12-14: medians of 600-call
# runs were 883-1065 us when the machine was quiet, up to 1760 us under load.
BASELINE_MEDIAN_US = 930.0  # us
CONTROL_DT = 0.002  # s, control tick
SWING_DURATION = 0.16  # s, one swing phase
N_DISTINCT_TICKS = round(SWING_DURATION / CONTROL_DT)  # 80 ticks of precomputed inputs
DEFAULT_CALLS = 3000
WARMUP_CALLS = 100
STEP_HALF_LENGTH = 0.04  # m, fore-aft half step of a swing foot relative to the base
LIFT_HEIGHT = 0.05  # m
BASE_SPEED = 0.3  # m/s, forward base velocity in world
BASE_YAW_RATE = 0.2  # rad/s
BASE_TILT = (0.03, -0.02, 0.1)  # rad, rotation vector of the base orientation
Q_NOISE_STD = 0.005  # rad, measured-joint noise around the reference
DQ_NOISE_STD = 0.05  # rad/s
SWING_MASK = (True, False, False, True)  # FL and HR swing, leg order LEGS
SEED = 0


def _rotation(rotvec: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation matrix of a rotation vector (rad), Rodrigues formula."""
    v = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(v))
    k = v / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * kx @ kx


def trot_ticks(n_ticks: int = N_DISTINCT_TICKS, seed: int = SEED) -> list[dict]:
    """Keyword arguments of ``n_ticks`` consecutive :meth:`SwingController.step` calls of one
    swing phase (see the module docstring)."""
    rng = np.random.default_rng(seed)
    rot = _rotation(BASE_TILT)
    w_b = np.array([0.0, 0.0, BASE_YAW_RATE])
    v_b = np.array([BASE_SPEED, 0.0, 0.0])
    mask = np.array(SWING_MASK, dtype=bool)
    standing_feet = kin.all_foot_positions(STANDING_JOINT_POSITIONS)  # (4, 3) base_link
    zeros = np.zeros(3)
    ticks = []
    for k in range(n_ticks):
        t = k * CONTROL_DT
        base_pos = np.array([BASE_SPEED * t, 0.0, STANDING_BASE_HEIGHT])
        # Swing phase s in [0, 1]: x from -L to +L (cosine), z a sine bump.
        om = np.pi / SWING_DURATION
        s_x = -np.cos(om * t)
        foot_base = standing_feet.copy()
        foot_vel_base = np.zeros((4, 3))
        foot_acc_base = np.zeros((4, 3))
        for i in np.flatnonzero(mask):
            foot_base[i] += [STEP_HALF_LENGTH * s_x, 0.0, LIFT_HEIGHT * np.sin(om * t)]
            foot_vel_base[i] = [STEP_HALF_LENGTH * om * np.sin(om * t), 0.0,
                                LIFT_HEIGHT * om * np.cos(om * t)]  # fmt: skip
            foot_acc_base[i] = [STEP_HALF_LENGTH * om**2 * np.cos(om * t), 0.0,
                                -LIFT_HEIGHT * om**2 * np.sin(om * t)]  # fmt: skip
        # World references: the foot moves with the base plus its own motion in base_link.
        p_ref = base_pos + foot_base @ rot.T
        rt = foot_base @ rot.T
        v_ref = v_b + np.cross(w_b, rt) + foot_vel_base @ rot.T
        a_ref = foot_acc_base @ rot.T  # base terms are small; any finite value is realistic
        q = STANDING_JOINT_POSITIONS.copy()
        dq = np.zeros(12)
        for i in np.flatnonzero(mask):
            sl = slice(3 * i, 3 * i + 3)
            ref = wbik.leg_references(
                base_pos, rot, v_b, w_b, zeros, zeros, p_ref[i], v_ref[i], a_ref[i], i, q[sl]
            )
            q[sl] = ref.q + rng.normal(scale=Q_NOISE_STD, size=3)
            dq[sl] = ref.dq + rng.normal(scale=DQ_NOISE_STD, size=3)
        ticks.append(
            {
                "dt": CONTROL_DT,
                "q": q,
                "dq": dq,
                "base_pos": base_pos,
                "base_R": rot,
                "base_lin_vel_world": v_b,
                "base_ang_vel_world": w_b,
                "swing_mask": mask,
                "foot_pos_ref": p_ref,
                "foot_vel_ref": v_ref,
                "foot_acc_ref": a_ref,
            }
        )
    return ticks


def time_step(n_calls: int = DEFAULT_CALLS) -> np.ndarray:
    """(n_calls,) wall time of each ``step`` call, microseconds."""
    if n_calls < 1:
        raise ValueError(f"n_calls: must be >= 1, got {n_calls}")
    ticks = trot_ticks()
    controller = ctl.SwingController()
    for k in range(WARMUP_CALLS):
        controller.step(**ticks[k % len(ticks)])
    times = np.empty(n_calls)
    clock = time.perf_counter_ns
    for k in range(n_calls):
        kwargs = ticks[k % len(ticks)]
        t0 = clock()
        controller.step(**kwargs)
        times[k] = (clock() - t0) * 1e-3
    return times


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=DEFAULT_CALLS)
    parser.add_argument("--json", action="store_true", help="print a JSON line last")
    args = parser.parse_args(argv)
    times = time_step(args.calls)
    median = float(np.median(times))
    p99 = float(np.percentile(times, 99))
    ratio = BASELINE_MEDIAN_US / median if BASELINE_MEDIAN_US > 0.0 else float("nan")
    swing = ",".join(LEGS[i] for i, m in enumerate(SWING_MASK) if m)
    print(f"SwingController.step, trot tick ({swing} in swing), {args.calls} calls")
    print(f"median {median:8.1f} us")
    print(f"p99    {p99:8.1f} us")
    print(f"speed-up vs baseline median {BASELINE_MEDIAN_US:.1f} us: {ratio:.2f}x")
    if args.json:
        result = {"calls": args.calls, "median_us": median, "p99_us": p99,
                  "baseline_median_us": BASELINE_MEDIAN_US, "speedup": ratio}  # fmt: skip
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
