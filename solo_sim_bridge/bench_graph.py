"""Real-time factor of the whole walking graph while trotting, lockstep:
``python -m solo_sim_bridge.bench_graph [--sim-seconds 4] [--repetitions 2]
[--control-period 0.002] [--json]``.

Runs ``solo-launch --graph walk`` on a trot at 0.3 m/s, once per layout and repetition:
``--single-process`` (every node in one EventsExecutor) and one process per node. It prints the
real-time factor (sim time / wall time, from the bridge's summary) and the wall time of each
control tick (median, p99, from the recorder's receive times of ``/clock``). Targets: >= 1.0
single process, >= 0.5 multi process (at the default 2 ms control period). The last stdout
line is one JSON object. ``python -m solo_sim_bridge.bench_floor`` measures what rclpy alone
costs per tick with the same topics; ``--floor`` runs it (raw recorder, like the single-process
graph's) once per repetition, interleaved with the graph's runs, and prints each layout's tick
as a multiple of that floor (for both layouts the single-process floor), and the ceiling that
floor and the estimator, swing and gait cores leave a single process (:func:`tick_ceiling`).
The real-time factor depends on the machine (this project's VM ran 1.5-2.3x slower in one
session than in the one before, and changed speed within it); the multiple of rclpy's own
floor on the same machine, in the same minutes, less so (the floor's own runs still vary by a
third).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from solo_msgs_py.local_dds import pick_domain_id
from solo_sim_bridge.bench import P99, run_launch, tick_wall_times_ms
from solo_sim_bridge.realtime_period import core_costs_us

LAYOUTS = ("single_process", "multi_process")
TARGET_RTF = {"single_process": 1.0, "multi_process": 0.5}  # issue targets, lockstep trot
WALL_BUDGET_PER_SIM_S = 30.0  # s wall allowed per s of sim before a run counts as hung
WALL_BUDGET_BASE_S = 60.0  # s wall for start-up and shutdown
DEFAULT_CONTROL_PERIOD = 0.002  # s, the bridge's default
FLOOR_TICKS = 1500  # bench_floor's own default run length


def _scenario(directory: Path, sim_seconds: float) -> Path:
    path = directory / "bench_trot.yaml"
    path.write_text(
        f"duration: {sim_seconds}\ngait: trot\ncommands:\n"
        "  - {t: 0.0, vx: 0.0}\n  - {t: 0.3, vx: 0.3}\n"
    )
    return path


def run(
    layout: str, sim_seconds: float, workdir: Path, domain_id: int, control_period: float
) -> dict:
    """One ``solo-launch`` run; returns rtf, ticks and the per-tick wall times [ms]."""
    bag, summary = workdir / f"{layout}.mcap", workdir / f"{layout}.json"
    launch_args = [
        "--scenario", str(_scenario(workdir, sim_seconds)),
        "--graph", "walk", "--record", str(bag), "--summary-json", str(summary),
        "--domain-id", str(domain_id), "--log-dir", str(workdir / f"logs-{layout}"),
    ]  # fmt: skip
    if layout == "single_process":
        launch_args.append("--single-process")
    if control_period != DEFAULT_CONTROL_PERIOD:
        params = workdir / "params.yaml"
        params.write_text(
            f"sim_bridge: {{ros__parameters: {{control_period: {control_period}}}}}\n"
        )
        launch_args += ["--params", str(params)]
    run_launch(launch_args, sim_seconds, expect=summary, wall_per_sim_s=WALL_BUDGET_PER_SIM_S)
    bridge = json.loads(summary.read_text())["bridge"]
    return {
        "rtf": float(bridge["real_time_factor"]),
        "fell": bool(bridge["fell"]),
        "tick_ms": tick_wall_times_ms(bag),
    }


def floor_tick_ms(ticks: int = FLOOR_TICKS) -> float:
    """ms per tick of ``bench_floor``'s bare graph with the raw recorder (one run of ``ticks``,
    in its own process, which picks its own domain id and keeps DDS local)."""
    cmd = [
        sys.executable, "-m", "solo_sim_bridge.bench_floor", "--recorder", "raw",
        "--repetitions", "1", "--ticks", str(ticks), "--json",
    ]  # fmt: skip
    proc = subprocess.run(
        cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL,
        timeout=WALL_BUDGET_BASE_S * 3,
    )  # fmt: skip
    if proc.returncode != 0:
        raise RuntimeError(f"bench_floor failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return float(json.loads(proc.stdout.strip().splitlines()[-1])["recorder_raw"]["tick_ms_median"])


def times_floor(tick_ms_median: float, floor_ms: list[float]) -> float:
    """A layout's median tick as a multiple of the median rclpy floor tick (``floor_ms``, ms)."""
    if not floor_ms or any(not np.isfinite(f) or f <= 0.0 for f in floor_ms):
        raise ValueError(f"floor_ms must be positive tick times, got {floor_ms!r}")
    return tick_ms_median / statistics.median(floor_ms)


def ticks_per_plan(control_period: float) -> int:
    """Control ticks between two plans of the gait node in lockstep (``solo-launch`` sets its
    ``plan_period``; the node plans on the first tick from the due stamp its last plan
    announced, :func:`solo_gait.node.next_plan_in_ns`): 3 at 2 ms, 2 at 4 ms."""
    from solo_gait.node import next_plan_in_ns
    from solo_sim_bridge.launch import LOCKSTEP_PLAN_PERIOD_S

    if not (math.isfinite(control_period) and control_period > 0.0):
        raise ValueError(f"control_period must be a positive time, got {control_period!r}")
    due_in_ns = next_plan_in_ns(round(LOCKSTEP_PLAN_PERIOD_S * 1e9))
    return max(1, math.ceil(due_in_ns / round(control_period * 1e9)))


def tick_ceiling(
    floor_ms: float, costs_us: dict[str, float], control_period: float
) -> dict[str, float]:
    """The fastest a single-process tick could be on this machine: rclpy's floor (``floor_ms``,
    the same topics with no work) plus the per-tick cost of the estimator, swing and gait cores
    (``costs_us``, µs per call, :func:`solo_sim_bridge.realtime_period.core_costs_us`; the gait
    node plans every :func:`ticks_per_plan` ticks), before the MPC, the physics, the recording
    and the nodes' own code. ``rtf_ceiling`` is the control period over that bound: a real-time
    factor no code of the nodes' own can pass without cutting the cores or the floor."""
    if not (math.isfinite(floor_ms) and floor_ms > 0.0):
        raise ValueError(f"floor_ms must be a positive tick time, got {floor_ms!r}")
    missing = {"estimator", "swing", "gait"} - set(costs_us)
    if missing:
        raise ValueError(f"costs_us: missing {sorted(missing)}")
    if any(not (math.isfinite(v) and v >= 0.0) for v in costs_us.values()):
        raise ValueError(f"costs_us must be non-negative times, got {costs_us!r}")
    gait_per_tick = costs_us["gait"] / ticks_per_plan(control_period)
    cores_ms = (costs_us["estimator"] + costs_us["swing"] + gait_per_tick) * 1e-3
    bound_ms = floor_ms + cores_ms
    return {
        "floor_ms": floor_ms,
        "cores_ms": cores_ms,
        "bound_ms": bound_ms,
        "rtf_ceiling": control_period * 1e3 / bound_ms,
    }


def benchmark(
    sim_seconds: float,
    repetitions: int,
    control_period: float = DEFAULT_CONTROL_PERIOD,
    with_floor: bool = False,
) -> dict:
    report: dict = {
        "sim_seconds": sim_seconds,
        "repetitions": repetitions,
        "control_period_s": control_period,
    }
    with tempfile.TemporaryDirectory(prefix="solo-bench-graph-") as tmp:
        runs: dict[str, list[dict]] = {layout: [] for layout in LAYOUTS}
        floor: list[float] = []
        costs: list[dict[str, float]] = []
        for k in range(repetitions):
            if with_floor:  # interleaved too: the floor and the cores of the same minutes
                floor.append(floor_tick_ms())
                costs.append(core_costs_us())
            for layout in LAYOUTS:  # alternate, so machine load hits both alike
                workdir = Path(tmp) / f"{layout}-{k}"
                workdir.mkdir()
                runs[layout].append(
                    run(
                        layout,
                        sim_seconds,
                        workdir,
                        pick_domain_id(os.getpid() + k),
                        control_period,
                    )
                )
        for layout, results in runs.items():
            ticks = np.concatenate([r["tick_ms"] for r in results])
            rtf = statistics.median(r["rtf"] for r in results)
            report[layout] = {
                "rtf_median": rtf,
                "rtf_runs": [r["rtf"] for r in results],
                "tick_ms_median": float(np.median(ticks)),
                "tick_ms_p99": float(np.percentile(ticks, P99)),
                "target_rtf": TARGET_RTF[layout],
                "ratio_to_target": rtf / TARGET_RTF[layout],
                "fell": any(r["fell"] for r in results),
            }
            if with_floor:
                report[layout]["tick_times_floor"] = times_floor(
                    report[layout]["tick_ms_median"], floor
                )
        if with_floor:
            report["floor_tick_ms_runs"] = floor
            report["floor_tick_ms_median"] = statistics.median(floor)
            report["core_us_median"] = {
                core: statistics.median(c[core] for c in costs) for core in costs[0]
            }
            report["single_process_ceiling"] = tick_ceiling(
                report["floor_tick_ms_median"], report["core_us_median"], control_period
            )
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m solo_sim_bridge.bench_graph",
        description="Lockstep real-time factor of the whole walking graph (single vs multi).",
    )
    parser.add_argument("--sim-seconds", type=float, default=4.0, help="sim time per run [s]")
    parser.add_argument("--repetitions", type=int, default=2, help="runs per layout")
    parser.add_argument(
        "--control-period",
        type=float,
        default=DEFAULT_CONTROL_PERIOD,
        help="s per control tick (default %(default)s; the targets are for 2 ms)",
    )
    parser.add_argument(
        "--floor",
        action="store_true",
        help="also measure rclpy's floor (bench_floor, raw recorder) and the estimator, swing "
        "and gait cores once per repetition; print each layout's tick as a multiple of the "
        "floor, and the single-process ceiling the two leave (floor + cores per tick)",
    )
    parser.add_argument("--json", action="store_true", help="print only the JSON line")
    args = parser.parse_args(argv)
    if args.sim_seconds <= 0 or args.repetitions < 1:
        parser.error("--sim-seconds must be > 0 and --repetitions >= 1")
    if not 0.001 <= args.control_period <= 0.02:
        parser.error("--control-period must be in [0.001, 0.02] s (a multiple of 1 ms)")
    report = benchmark(args.sim_seconds, args.repetitions, args.control_period, args.floor)
    if not args.json:
        for layout in LAYOUTS:
            r = report[layout]
            floor = (
                f" = {r['tick_times_floor']:.2f}x rclpy's floor" if "tick_times_floor" in r else ""
            )
            print(
                f"{layout:15s} real-time factor {r['rtf_median']:.2f} (runs {r['rtf_runs']}, "
                f"target {r['target_rtf']}, ratio {r['ratio_to_target']:.2f}); tick median "
                f"{r['tick_ms_median']:.2f} ms{floor}, p99 {r['tick_ms_p99']:.2f} ms"
            )
        if args.floor:
            print(
                f"rclpy floor     {report['floor_tick_ms_median']:.3f} ms per tick (bench_floor, "
                f"raw recorder, runs {report['floor_tick_ms_runs']})"
            )
            c = report["single_process_ceiling"]
            print(
                f"ceiling         real-time factor {c['rtf_ceiling']:.2f} at most in one process "
                f"here: the floor {c['floor_ms']:.3f} ms + the estimator, swing and gait cores "
                f"{c['cores_ms']:.3f} ms per tick, before the MPC, the physics and the recording"
            )
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
