"""Benchmark of one MPC update (in-place OSQP update + solve) on realistic trot problems.

``python -m solo_mpc.bench [--json] [--n-solves N] [--horizon K] [--seed S]``

A trot (period 0.3 s, duty factor 0.5, diagonal pairs FL+HR / FR+HL) is sampled every 20 ms
for the contact schedule; the command changes every second (random vx, vy, wz); the state is
the model's own one-step prediction plus small perturbations (a closed loop on the rigid
body model). Each ``ConvexMpc.solve`` call (input checks, matrix assembly, in-place OSQP
update, solve) is timed with ``time.perf_counter`` (wall) and ``time.thread_time`` (CPU; on a
shared machine the wall p99 is dominated by preemption). Human-readable
lines go first; the last stdout line is one JSON object with horizon, solve_ms_median,
solve_ms_p99, n_solves, n_fallbacks, iterations_median (and more).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from solo_mpc.convex_mpc import ConvexMpc, MpcConfig
from solo_mpc.reference import predict_foot_positions, reference_trajectory

TROT_PERIOD = 0.3  # s
DUTY_FACTOR = 0.5  # stance fraction of the period
PAIR_A = np.array([True, False, False, True])  # FL, HR
BODY_HEIGHT = 0.24  # m, base above the floor
COM_BELOW_BASE = 0.024  # m, CoM offset below the base origin (pinocchio, standing)
HIPS_BASE = np.array([[0.1946, 0.147, 0.0], [0.1946, -0.147, 0.0],
                      [-0.1946, 0.147, 0.0], [-0.1946, -0.147, 0.0]])  # fmt: skip  # m
COMMAND_PERIOD = 1.0  # s, a new random command every second
CMD_LIMITS = np.array([0.5, 0.3, 1.0])  # m/s, m/s, rad/s: |vx|, |vy|, |wz| bounds
STATE_NOISE = np.array([0.01, 0.01, 0.01, 0.003, 0.003, 0.003,
                        0.05, 0.05, 0.05, 0.02, 0.02, 0.02])  # fmt: skip  # SI, 1 sigma
DEFAULT_SOLVES = 600
WARMUP_SOLVES = 5
P99 = 99.0  # percentile
MAX_TILT = 0.2  # rad, roll/pitch of the perturbed states are kept within this


def trot_schedule(t: float, horizon: int, dt: float) -> np.ndarray:
    """(K, 4) bool stance schedule of a trot starting at time t (s)."""
    phase = np.mod((t + dt * np.arange(horizon)) / TROT_PERIOD, 1.0)
    first_half = phase < DUTY_FACTOR
    return np.where(first_half[:, None], PAIR_A[None, :], ~PAIR_A[None, :])


def run(n_solves: int, horizon: int, seed: int, config: MpcConfig | None = None) -> dict:
    """Run the benchmark; returns the summary dict. ``config`` overrides ``horizon``."""
    rng = np.random.default_rng(seed)
    cfg = config if config is not None else MpcConfig(horizon_steps=horizon)
    horizon = cfg.horizon_steps
    mpc = ConvexMpc(cfg)
    x = np.zeros(12)
    x[5] = BODY_HEIGHT
    feet = HIPS_BASE.copy()
    cmd = np.zeros(3)
    times, cpu_times, iters, statuses = [], [], [], []
    for i in range(n_solves + WARMUP_SOLVES):
        t = i * cfg.dt
        if i % round(COMMAND_PERIOD / cfg.dt) == 0:
            cmd = rng.uniform(-CMD_LIMITS, CMD_LIMITS)
        contact = trot_schedule(t, horizon, cfg.dt)
        x_ref = reference_trajectory(x, cmd[:2], cmd[2], horizon, cfg.dt, BODY_HEIGHT)
        yaw = x[2]
        c, s = np.cos(yaw), np.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        v_world = x_ref[0, 9:12]
        # Raibert-style footholds: under the hip, half a stance length ahead, on the floor.
        stance_time = DUTY_FACTOR * TROT_PERIOD
        footholds = x[3:6] + HIPS_BASE @ rot.T + 0.5 * stance_time * v_world
        footholds[:, 2] = 0.0
        feet = np.where(contact[0][:, None], feet, footholds)
        com = np.vstack([x[3:6], x_ref[:-1, 3:6]]) - np.array([0.0, 0.0, COM_BELOW_BASE])
        r_feet = predict_foot_positions(feet, footholds, contact, com)

        start = time.perf_counter()
        cpu_start = time.thread_time()
        result = mpc.solve(x, x_ref, r_feet, contact)
        cpu = time.thread_time() - cpu_start
        elapsed = time.perf_counter() - start
        if i >= WARMUP_SOLVES:
            times.append(elapsed)
            cpu_times.append(cpu)
            iters.append(result.iterations)
            statuses.append(result.status)
        if result.used_fallback:
            x_next = x_ref[0]
        else:
            x_next = result.states_horizon[0]
        x = x_next + rng.normal(0.0, STATE_NOISE)
        x[0:2] = np.clip(x[0:2], -MAX_TILT, MAX_TILT)

    ms = 1e3 * np.asarray(times)
    summary = {
        "horizon": horizon,
        "solve_ms_median": float(np.median(ms)),
        "solve_ms_p99": float(np.percentile(ms, P99)),
        "solve_ms_max": float(ms.max()),
        "solve_cpu_ms_median": float(1e3 * np.median(cpu_times)),
        "solve_cpu_ms_p99": float(1e3 * np.percentile(cpu_times, P99)),
        "n_solves": len(times),
        "n_fallbacks": int(sum(s.startswith("fallback") for s in statuses)),
        "n_inaccurate": int(sum(s == "solved_inaccurate" for s in statuses)),
        "iterations_median": float(np.median(iters)),
        "iterations_max": int(max(iters)),
    }
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the JSON summary line")
    parser.add_argument("--n-solves", type=int, default=DEFAULT_SOLVES)
    parser.add_argument("--horizon", type=int, default=MpcConfig().horizon_steps)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.n_solves < 1:
        parser.error("--n-solves must be >= 1")
    summary = run(args.n_solves, args.horizon, args.seed)
    print(f"convex MPC, horizon {summary['horizon']}, {summary['n_solves']} trot solves")
    print(
        f"solve time median {summary['solve_ms_median']:.3f} ms, "
        f"p99 {summary['solve_ms_p99']:.3f} ms, max {summary['solve_ms_max']:.3f} ms"
    )
    print(
        f"thread CPU time median {summary['solve_cpu_ms_median']:.3f} ms, "
        f"p99 {summary['solve_cpu_ms_p99']:.3f} ms (wall minus preemption by other processes)"
    )
    print(
        f"iterations median {summary['iterations_median']:.0f}, max "
        f"{summary['iterations_max']}; fallbacks {summary['n_fallbacks']}, "
        f"inaccurate {summary['n_inaccurate']}"
    )
    if args.json:
        print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
