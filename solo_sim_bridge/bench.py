"""Lockstep throughput of the foundation graph: sim bridge + standing controller (+ recorder).

``python -m solo_sim_bridge.bench [--sim-seconds 5] [--repetitions 3] [--json]``

Two layouts, each run ``--repetitions`` times on a stand scenario of ``--sim-seconds``:

- **single process**: the three nodes in this process, one ``EventsExecutor`` (like
  ``solo-launch --single-process``), a fresh ``rclpy`` context per repetition;
- **multi process**: ``solo-launch --graph stand`` as a subprocess (bridge and controller in their
  own processes, the recorder in the launcher).

Both record the run, because the per-tick wall time is read from the recording: the recorder
stamps every message with its wall-clock receive time (MCAP ``publish_time``), so the interval
between two consecutive ``/clock`` messages is the wall time of one lockstep tick, measured the
same way in both layouts. Steps per second are the bridge's own count: ticks / wall time from the
first command to the end (its summary).

The last line on stdout is one JSON object (keys ``single_process_steps_per_s``,
``multi_process_steps_per_s``, ``tick_ms_median``, ``tick_ms_p99``, ``n_ticks`` ...).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solo_msgs_py import topics
from solo_msgs_py.local_dds import configure_local_dds, pick_domain_id
from solo_sim_bridge.bag import absolute_topic, iter_raw_messages

DEFAULT_SIM_SECONDS = 5.0  # s of sim time per run
DEFAULT_REPETITIONS = 3  # runs per layout
CONTROL_PERIOD_S = 0.002  # s, the bridge's default control period
STARTUP_TICKS_SKIPPED = 1  # ticks: the first interval includes discovery and start-up
WALL_BUDGET_PER_SIM_S = 20.0  # s wall per s of sim: a run slower than this is a failure
WALL_BUDGET_BASE_S = 60.0  # s wall on top (process start, discovery)
DRAIN_S = 0.3  # s wall: spin after the run so the last messages reach the recorder
SPIN_STEP_S = 0.05  # s wall: longest single spin (solo_msgs_py.spinning.spin_some)
P99 = 99.0  # percentile of the per-tick wall time
MODES = ("single_process", "multi_process")
LOG_TAIL_CHARS = 2000  # characters of a failed launcher's output shown in the error


class BenchError(RuntimeError):
    """A benchmark run that did not complete."""


@dataclass(frozen=True)
class RunResult:
    """One run: ``steps_per_s`` [1/s wall], ``tick_ms`` (n,) wall time of each tick [ms]."""

    mode: str
    ticks: int
    wall_time_s: float
    steps_per_s: float
    tick_ms: np.ndarray


def _write_scenario(directory: Path, sim_seconds: float) -> Path:
    path = directory / "bench_stand.yaml"
    path.write_text(f"duration: {sim_seconds}\ngait: stand\n")
    return path


def tick_wall_times_ms(bag: Path) -> np.ndarray:
    """Wall time [ms] between consecutive ``/clock`` receptions in a recording, start-up dropped.

    Uses the receive time the recorder stores as MCAP ``publish_time`` [ns wall].
    """
    clock = absolute_topic(topics.CLOCK.name)
    with open(bag, "rb") as f:
        received = [m.publish_time_ns for m in iter_raw_messages(f) if m.topic == clock]
    if len(received) < STARTUP_TICKS_SKIPPED + 2:
        raise BenchError(f"{bag}: only {len(received)} /clock messages recorded")
    return np.diff(np.asarray(received, dtype=np.int64))[STARTUP_TICKS_SKIPPED:] / 1e6


def run_single_process(sim_seconds: float, domain_id: int, workdir: Path) -> RunResult:
    """Bridge, standing controller and recorder in this process, one EventsExecutor."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from solo_mpc.node import StanceNode
    from solo_msgs_py.spinning import make_executor, spin_some
    from solo_sim_bridge.node import SimBridgeNode
    from solo_sim_bridge.recorder import RecorderNode

    scenario = _write_scenario(workdir, sim_seconds)
    bag = workdir / "single.mcap"
    configure_local_dds(domain_id=domain_id)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes: list = []
    executor = None
    try:
        nodes.append(StanceNode(context=context))
        recorder = RecorderNode(path=str(bag), context=context)
        nodes.append(recorder)
        bridge = SimBridgeNode(
            context=context,
            parameter_overrides=[
                Parameter("scenario_path", value=str(scenario)),
                Parameter("expected_nodes", value="stance_controller,recorder"),
            ],
        )
        nodes.append(bridge)
        executor = make_executor(context=context)
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + WALL_BUDGET_BASE_S + WALL_BUDGET_PER_SIM_S * sim_seconds
        while not bridge.done and time.monotonic() < deadline:
            spin_some(executor, SPIN_STEP_S, until=bridge.finished)
        spin_some(executor, DRAIN_S)
        if not bridge.done:
            raise BenchError(f"single-process run did not finish: {bridge.summary()}")
        summary = bridge.summary()
        recorder.close()
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            if isinstance(node, RecorderNode):
                node.close()
            node.destroy_node()
        context.try_shutdown()
    return _result("single_process", summary, bag)


def run_launch(
    launch_args: list[str],
    sim_seconds: float,
    expect: Path,
    wall_per_sim_s: float = WALL_BUDGET_PER_SIM_S,
) -> subprocess.CompletedProcess:
    """``solo-launch`` with ``launch_args`` in a subprocess of this interpreter, allowed
    ``WALL_BUDGET_BASE_S + wall_per_sim_s * sim_seconds`` of wall time (then
    ``subprocess.TimeoutExpired``). Raises BenchError with the tails of its output when it exits
    non-zero or did not write ``expect`` (its summary or its recording)."""
    proc = subprocess.run(
        [sys.executable, "-m", "solo_sim_bridge.launch", *launch_args],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=WALL_BUDGET_BASE_S + wall_per_sim_s * sim_seconds,
    )
    if proc.returncode != 0 or not expect.exists():
        raise BenchError(
            f"solo-launch exited with {proc.returncode}:\n"
            f"{proc.stdout[-LOG_TAIL_CHARS:]}{proc.stderr[-LOG_TAIL_CHARS:]}"
        )
    return proc


def run_multi_process(sim_seconds: float, domain_id: int, workdir: Path) -> RunResult:
    """``solo-launch --graph stand`` as a subprocess: one process per node."""
    scenario = _write_scenario(workdir, sim_seconds)
    bag = workdir / "multi.mcap"
    summary_path = workdir / "multi_summary.json"
    launch_args = [
        "--scenario", str(scenario), "--graph", "stand", "--record", str(bag),
        "--summary-json", str(summary_path), "--domain-id", str(domain_id),
        "--log-dir", str(workdir / "logs"),
    ]  # fmt: skip
    run_launch(launch_args, sim_seconds, expect=summary_path)
    summary = json.loads(summary_path.read_text())["bridge"]
    return _result("multi_process", summary, bag)


def _result(mode: str, summary: dict, bag: Path) -> RunResult:
    if summary.get("lockstep_timeouts"):
        print(
            f"warning: {mode}: {summary['lockstep_timeouts']} lockstep timeouts "
            "(a stalled tick counts its timeout)",
            file=sys.stderr,
        )
    ticks = int(summary["ticks"])
    wall = float(summary["wall_time_s"])
    return RunResult(mode, ticks, wall, ticks / wall, tick_wall_times_ms(bag))


def _stats(runs: list[RunResult]) -> dict:
    ticks = np.concatenate([r.tick_ms for r in runs])
    return {
        "steps_per_s": statistics.median(r.steps_per_s for r in runs),
        "steps_per_s_runs": [round(r.steps_per_s, 1) for r in runs],
        "tick_ms_median": float(np.median(ticks)),
        "tick_ms_p99": float(np.percentile(ticks, P99)),
        "n_ticks": int(statistics.median(r.ticks for r in runs)),
    }


def benchmark(
    sim_seconds: float,
    repetitions: int,
    modes: tuple[str, ...] = MODES,
    domain_seed: int | None = None,
) -> dict:
    """Run every layout ``repetitions`` times; returns the report dictionary (see module doc)."""
    seed = os.getpid() if domain_seed is None else domain_seed
    runners = {"single_process": run_single_process, "multi_process": run_multi_process}
    results: dict[str, list[RunResult]] = {m: [] for m in modes}
    with tempfile.TemporaryDirectory(prefix="solo-bench-") as tmp:
        for rep in range(repetitions):
            for i, mode in enumerate(modes):  # interleaved, so load drifts hit both layouts
                workdir = Path(tmp) / f"{mode}_{rep}"
                workdir.mkdir()
                domain_id = pick_domain_id(seed + len(modes) * rep + i)
                results[mode].append(runners[mode](sim_seconds, domain_id, workdir))
    per_mode = {m: _stats(r) for m, r in results.items()}
    report: dict = {
        "sim_seconds": sim_seconds,
        "repetitions": repetitions,
        "n_ticks": int(round(sim_seconds / CONTROL_PERIOD_S)),
        "tick_ms_median": {m: round(s["tick_ms_median"], 4) for m, s in per_mode.items()},
        "tick_ms_p99": {m: round(s["tick_ms_p99"], 4) for m, s in per_mode.items()},
        "steps_per_s_runs": {m: s["steps_per_s_runs"] for m, s in per_mode.items()},
    }
    for mode, s in per_mode.items():
        report[f"{mode}_steps_per_s"] = round(s["steps_per_s"], 1)
    if set(MODES) <= set(modes):
        report["ratio_multi_over_single"] = round(
            report["multi_process_steps_per_s"] / report["single_process_steps_per_s"], 3
        )
    return report


def format_report(report: dict) -> str:
    lines = [
        f"lockstep bench: {report['sim_seconds']} s of sim ({report['n_ticks']} ticks) x "
        f"{report['repetitions']} runs per layout",
        f"  {'layout':16s} {'steps/s':>9s} {'tick median [ms]':>17s} {'tick p99 [ms]':>14s}"
        "   runs [steps/s]",
    ]
    for mode in MODES:
        if f"{mode}_steps_per_s" not in report:
            continue
        lines.append(
            f"  {mode:16s} {report[f'{mode}_steps_per_s']:9.1f} "
            f"{report['tick_ms_median'][mode]:17.3f} {report['tick_ms_p99'][mode]:14.3f}"
            f"   {report['steps_per_s_runs'][mode]}"
        )
    if "ratio_multi_over_single" in report:
        lines.append(f"  ratio multi/single: {report['ratio_multi_over_single']:.3f}")
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m solo_sim_bridge.bench",
        description="Lockstep steps/s of the sim bridge + standing controller, single- and "
        "multi-process. The last stdout line is a JSON report.",
    )
    parser.add_argument(
        "--sim-seconds", type=float, default=DEFAULT_SIM_SECONDS, help="s of sim time per run"
    )
    parser.add_argument(
        "--repetitions", type=int, default=DEFAULT_REPETITIONS, help="runs per layout"
    )
    parser.add_argument(
        "--modes",
        default=",".join(MODES),
        help="comma-separated layouts to run (default: %(default)s)",
    )
    parser.add_argument("--json", action="store_true", help="print only the JSON report")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    modes = tuple(m.strip() for m in args.modes.split(",") if m.strip())
    if not modes or any(m not in MODES for m in modes):
        print(f"bench: --modes must be a subset of {','.join(MODES)}", file=sys.stderr)
        return 2
    if not (args.sim_seconds > CONTROL_PERIOD_S * (STARTUP_TICKS_SKIPPED + 2)) or not np.isfinite(
        args.sim_seconds
    ):
        print(
            f"bench: --sim-seconds must be a finite number > {CONTROL_PERIOD_S * 3}",
            file=sys.stderr,
        )
        return 2
    if args.repetitions < 1:
        print("bench: --repetitions must be >= 1", file=sys.stderr)
        return 2
    try:
        report = benchmark(args.sim_seconds, args.repetitions, modes)
    except (BenchError, subprocess.TimeoutExpired) as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 1
    if not args.json:
        print(format_report(report))
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
