"""Continuous against discrete gait transitions as a statistic:
``python -m solo_sim_bridge.transition_stats [SCENARIO] [--runs 6] [--shift 0.05]
[--sensor-noise] [--jobs 2] [--keep DIR] [--json]``.

One run of a gait change says little: a discrete switch is mild or harsh depending on the phase
of the cycle it hits, and a blend's peak depends on where its intermediate gaits put the feet.
This plays the scenario (default ``scenarios/duty_transition.yaml``) ``--runs`` times with every
``gait_changes`` time moved by ``k * --shift`` s in run k, so the changes fall at other phases,
each run once with the gait node's ``transition: continuous`` (the paper's generator) and once
with ``discrete`` (offsets and duty factor switch at once), lockstep, in one process each. Each
change is measured in both runs over one shared window (``solo_sim_bridge.report.
transition_comparison``: peak and RMS base angular acceleration, peak per-tick torque jump),
and the figures are printed per change as median (min-max) over the runs, with how many runs
the continuous generator had the lower value. ``--sensor-noise`` turns the scenario's sensor
noise on with seed k + 1 in run k. The last stdout line is one JSON object.

Lockstep runs are deterministic, so ``--jobs`` (runs at the same time) changes only the wall
time. Each run takes the scenario's duration over the graph's real-time factor (0.25-0.8 on a
2-core machine) plus a few seconds of start-up.
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import yaml

from solo_msgs_py.local_dds import DOMAIN_ID_RANGE, pick_domain_id
from solo_sim_bridge.bench import BenchError, run_launch
from solo_sim_bridge.report import (
    ReportConfig,
    compare_recordings,
    detect_fall,
    jsonable,
    read_recording,
)
from solo_sim_bridge.scenario import ScenarioError, load_scenario

DEFAULT_SCENARIO = Path(__file__).parents[1] / "scenarios" / "duty_transition.yaml"
TRANSITIONS = ("continuous", "discrete")
FIGURES = ("peak_angular_acceleration", "rms_angular_acceleration", "peak_torque_jump_nm")
WALL_BUDGET_PER_SIM_S = 30.0  # s wall allowed per s of sim before a run counts as hung


def shifted_scenario(data: dict[str, Any], shift_s: float, seed: int | None) -> dict[str, Any]:
    """A copy of the scenario mapping ``data`` with every gait change ``shift_s`` s later and,
    if ``seed`` is given, sensor noise on with that seed. Raises ValueError when a change would
    move past the scenario's end."""
    out = dict(data)
    changes = [dict(change) for change in data.get("gait_changes") or []]
    for change in changes:
        change["t"] = float(change["t"]) + shift_s
        if change["t"] >= float(data["duration"]):
            raise ValueError(
                f"gait_changes: a change moved by {shift_s:g} s to {change['t']:g} s is past "
                f"the duration {data['duration']} s; use fewer --runs or a smaller --shift"
            )
    out["gait_changes"] = changes
    if seed is not None:
        out["seed"] = seed
        out["sensor_noise"] = True
    return out


def _launch(
    scenario: Path, transition: str, workdir: Path, duration: float, domain_id: int
) -> Path:
    """One lockstep single-process run of ``scenario`` with the gait node's ``transition``, on
    its own ``domain_id``; returns its recording."""
    stem = f"{scenario.stem}-{transition}"
    params = workdir / f"{stem}.params.yaml"
    params.write_text(f"gait_scheduler: {{ros__parameters: {{transition: {transition}}}}}\n")
    bag = workdir / f"{stem}.mcap"
    launch_args = [
        "--scenario", str(scenario), "--single-process", "--params", str(params),
        "--record", str(bag), "--domain-id", str(domain_id),
        "--log-dir", str(workdir / f"logs-{stem}"),
    ]  # fmt: skip
    try:
        run_launch(launch_args, duration, expect=bag, wall_per_sim_s=WALL_BUDGET_PER_SIM_S)
    except BenchError as exc:
        raise BenchError(f"{stem}: {exc}") from exc
    return bag


def compare_run(continuous_bag: Path, discrete_bag: Path) -> dict[str, Any]:
    """``transition_comparison`` of one run pair (continuous as "this"), with both falls."""
    config = ReportConfig()
    recordings = [read_recording(bag) for bag in (continuous_bag, discrete_bag)]
    comparison = compare_recordings(*recordings, config)
    comparison["fell"] = {
        name: detect_fall(
            rec.truth_t, rec.truth_position, rec.truth_quaternion,
            config.fall_height_m, config.fall_tilt_rad,
        ).fell
        for name, rec in zip(TRANSITIONS, recordings, strict=True)
    }  # fmt: skip
    return comparison


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def summarize(comparisons: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per gait change (the k-th row of every run), each figure's median, min and max over the
    runs for both transitions, and in how many runs the continuous one was lower. A run whose
    rows do not pair up (a change missing in one of its bags) leaves that change out."""
    n_changes = max((len(c["rows"]) for c in comparisons), default=0)
    out = []
    for k in range(n_changes):
        rows = [c["rows"][k] for c in comparisons if len(c["rows"]) > k]
        first = rows[0]["this"]
        entry: dict[str, Any] = {
            "change": k + 1,
            "duty_before": first["duty_before"],
            "duty_after": first["duty_after"],
            "runs": len(rows),
        }
        for figure in FIGURES:
            pairs = [
                (r["this"][figure], r["other"][figure])
                for r in rows
                if r["this"][figure] is not None and r["other"][figure] is not None
            ]
            entry[figure] = {
                "continuous": _spread([a for a, _ in pairs]),
                "discrete": _spread([b for _, b in pairs]),
                "continuous_lower": sum(a < b for a, b in pairs),
                "pairs": len(pairs),
            }
        out.append(entry)
    return out


def _fmt_spread(spread: dict[str, float] | None, spec: str) -> str:
    if spread is None:
        return "-"
    return (
        f"{format(spread['median'], spec)} ({format(spread['min'], spec)}-"
        f"{format(spread['max'], spec)})"
    )


def summary_lines(table: list[dict[str, Any]]) -> list[str]:
    lines = []
    for entry in table:
        lines.append(
            f"change {entry['change']} (beta {entry['duty_before']:.2f} -> "
            f"{entry['duty_after']:.2f}), {entry['runs']} runs: continuous | discrete, "
            "median (min-max), runs with continuous lower"
        )
        for figure, label, spec in (
            ("peak_angular_acceleration", "peak |alpha| rad/s^2", ".1f"),
            ("rms_angular_acceleration", "rms |alpha| rad/s^2 ", ".1f"),
            ("peak_torque_jump_nm", "peak |dtau| Nm      ", ".2f"),
        ):
            f = entry[figure]
            lines.append(
                f"  {label}  {_fmt_spread(f['continuous'], spec)} | "
                f"{_fmt_spread(f['discrete'], spec)}   {f['continuous_lower']}/{f['pairs']}"
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m solo_sim_bridge.transition_stats",
        description=(
            "Play a scenario with gait changes several times, the changes moved in time, once "
            "with the continuous gait generator and once with the discrete switch; print each "
            "change's peak and RMS base angular acceleration and peak torque jump over the runs."
        ),
    )
    parser.add_argument(
        "scenario", nargs="?", type=Path, default=DEFAULT_SCENARIO,
        help="scenario YAML with gait_changes (default: scenarios/duty_transition.yaml)",
    )  # fmt: skip
    parser.add_argument("--runs", type=int, default=6, help="runs per transition (default 6)")
    parser.add_argument(
        "--shift", type=float, default=0.05,
        help="s every gait change moves per run (default 0.05)",
    )  # fmt: skip
    parser.add_argument(
        "--sensor-noise", action="store_true",
        help="sensor noise on, seed k + 1 in run k (default: the scenario's own setting)",
    )  # fmt: skip
    parser.add_argument("--jobs", type=int, default=2, help="runs at the same time (default 2)")
    parser.add_argument("--keep", type=Path, help="keep the scenarios and recordings here")
    parser.add_argument("--json", action="store_true", help="print only the JSON line")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.jobs < 1:
        parser.error("--runs and --jobs must be >= 1")
    if not 0.0 <= args.shift <= 10.0:
        parser.error("--shift must be in [0, 10] s")
    try:
        scenario = load_scenario(args.scenario)  # validates, names a bad key
    except (OSError, ScenarioError) as exc:
        parser.error(f"{args.scenario}: {exc}")
    if not scenario.gait_changes:
        parser.error(f"{args.scenario}: the scenario has no gait_changes to compare")
    data = yaml.safe_load(args.scenario.read_text())
    try:
        variants = [
            shifted_scenario(data, k * args.shift, k + 1 if args.sensor_noise else None)
            for k in range(args.runs)
        ]
    except ValueError as exc:
        parser.error(str(exc))

    with tempfile.TemporaryDirectory(prefix="transition-stats-") as tmp:
        workdir = args.keep if args.keep is not None else Path(tmp)
        workdir.mkdir(parents=True, exist_ok=True)
        paths = []
        for k, variant in enumerate(variants):
            path = workdir / f"run{k}.yaml"
            path.write_text(yaml.safe_dump(variant, sort_keys=False))
            paths.append(path)
        jobs = [(path, transition) for path in paths for transition in TRANSITIONS]
        # One domain per run at the same time, consecutive from this process's own.
        lo, hi = DOMAIN_ID_RANGE
        first = pick_domain_id() - lo
        done = itertools.count(1)
        started = time.monotonic()

        def launch(i: int) -> Path:
            path, transition = jobs[i]
            bag = _launch(
                path, transition, workdir, scenario.duration, lo + (first + i) % (hi - lo + 1)
            )
            # Minutes of work: say how far it is (stderr, so that --json's stdout stays JSON).
            print(
                f"transition_stats: {next(done)} of {len(jobs)} runs done ({path.stem} "
                f"{transition}, {time.monotonic() - started:.0f} s)",
                file=sys.stderr,
                flush=True,
            )
            return bag

        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            bags = list(pool.map(launch, range(len(jobs))))
        comparisons = [compare_run(bags[2 * k], bags[2 * k + 1]) for k in range(args.runs)]
    table = summarize(comparisons)
    report = {
        "scenario": str(args.scenario),
        "runs": args.runs,
        "shift_s": args.shift,
        "sensor_noise": args.sensor_noise,
        "falls": {name: sum(bool(c["fell"][name]) for c in comparisons) for name in TRANSITIONS},
        "changes": table,
        "per_run": [
            {
                "shift_s": k * args.shift,
                "rows": c["rows"],
                "unpaired": [c["unpaired_this"], c["unpaired_other"]],
                "fell": c["fell"],
            }
            for k, c in enumerate(comparisons)
        ],
    }
    if not args.json:
        for line in summary_lines(table):
            print(line)
        print(
            f"falls: continuous {report['falls']['continuous']}, "
            f"discrete {report['falls']['discrete']} of {args.runs} runs each"
        )
    print(json.dumps(jsonable(report)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
