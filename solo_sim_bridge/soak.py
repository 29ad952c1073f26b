"""Soak test: a long realtime trot with turns, judged on falls, memory, latency and deadlines.

``python -m solo_sim_bridge.soak [--duration 300] [--single-process | --layout L] [--record PATH]``

Runs ``solo-launch --mode realtime`` on a generated scenario that trots and turns for the whole
``--duration`` (a 20 s cycle: forward, left turn, forward, right turn, sideways, stop), then
checks the run's summary:

- **no fall**;
- **memory flat**: every process's RSS grows less than ``--max-rss-growth`` (10 %) from its
  sample after ``--settle`` (30 s) to the end;
- **no growing latency**: the median command latency of the last window is at most
  ``--max-latency-growth`` (1.5x) that of the first window after settling, plus 0.5 ms of
  scheduler noise;
- **deadline misses counted** and reported (their fraction is a figure, not a pass criterion:
  a 2-core machine shared with the recorder misses some).

Prints the figures and PASS/FAIL per criterion; the last stdout line is one JSON object; exit 0
when every criterion passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from solo_msgs_py.local_dds import pick_domain_id
from solo_sim_bridge.launch import LAYOUTS
from solo_sim_bridge.realtime_stats import WINDOW_S

CYCLE = (  # (duration s, vx m/s, vy m/s, wz rad/s): one 20 s cycle of the soak
    (4.0, 0.3, 0.0, 0.0),
    (3.0, 0.25, 0.0, 0.6),
    (4.0, 0.3, 0.0, 0.0),
    (3.0, 0.25, 0.0, -0.6),
    (3.0, 0.0, 0.2, 0.0),
    (3.0, 0.0, 0.0, 0.0),
)
LATENCY_NOISE_MS = 0.5  # ms allowed on top of the growth ratio (scheduler jitter)


def soak_scenario(duration: float) -> str:
    """Scenario YAML: stand 1 s, then the cycle repeated until ``duration``."""
    lines = [f"duration: {duration}", "gait: trot", "commands:", "  - {t: 0.0, vx: 0.0}"]
    t = 1.0
    while t < duration:
        for length, vx, vy, wz in CYCLE:
            if t >= duration:
                break
            lines.append(f"  - {{t: {t:.1f}, vx: {vx}, vy: {vy}, wz: {wz}}}")
            t += length
    return "\n".join(lines) + "\n"


def judge(summary: dict, settle_s: float, max_rss_growth: float, max_latency_growth: float):
    """Per-criterion verdicts ``{name: (passed, figure text)}`` of a realtime run summary."""
    bridge = summary.get("bridge") or {}
    realtime = bridge.get("realtime") or {}
    verdicts: dict[str, tuple[bool, str]] = {}
    verdicts["completed"] = (summary.get("status") == "completed", str(summary.get("status")))
    fell = bool(bridge.get("fell", True))
    verdicts["no_fall"] = (not fell, f"fell at {bridge.get('fall_time_s')} s" if fell else "none")

    growth = {
        name: r["growth_after_settle_pct"]
        for name, r in (summary.get("resources") or {}).items()
        if r.get("growth_after_settle_pct") is not None
    }
    worst = max(growth.items(), key=lambda kv: kv[1]) if growth else (None, None)
    verdicts["rss_flat"] = (
        bool(growth) and worst[1] < max_rss_growth,
        f"largest growth {worst[1]} % ({worst[0]})" if growth else "no process lived past settle",
    )

    latency = realtime.get("command_latency_ms") or {}
    windows = latency.get("median_per_window") or []
    # Compare the last window with the first that starts after settling (or with the first
    # window at all in a run too short for that).
    first = int(settle_s // WINDOW_S) if len(windows) > int(settle_s // WINDOW_S) + 1 else 0
    if windows:
        base, last = windows[first], windows[-1]
        verdicts["latency_flat"] = (
            last <= max_latency_growth * base + LATENCY_NOISE_MS,
            f"window medians {windows} ms (first {base}, last {last})",
        )
    else:
        verdicts["latency_flat"] = (False, "no command latency measured")
    misses, steps = realtime.get("deadline_misses"), realtime.get("steps")
    verdicts["deadlines_counted"] = (
        steps is not None and steps > 0,
        f"{misses} misses in {steps} ticks ({realtime.get('deadline_miss_fraction')}), "
        f"command age {realtime.get('command_age_ticks')}, "
        f"{realtime.get('skipped_ticks')} ticks skipped",
    )
    return verdicts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m solo_sim_bridge.soak",
        description="Long realtime trot with turns; checks falls, RSS, latency, deadlines.",
    )
    parser.add_argument("--duration", type=float, default=300.0, help="sim = wall seconds")
    parser.add_argument("--single-process", action="store_true", help="every node in one process")
    parser.add_argument(
        "--layout",
        choices=LAYOUTS,
        help="solo-launch --layout (default: solo-launch's realtime default, controllers)",
    )
    parser.add_argument("--record", type=Path, help="keep the recording here (default: none)")
    parser.add_argument(
        "--params", type=Path, help="ROS 2 params YAML for solo-launch (e.g. a control_period)"
    )
    parser.add_argument("--settle", type=float, default=30.0, help="s before RSS must be flat")
    parser.add_argument("--max-rss-growth", type=float, default=10.0, help="%% after settle")
    parser.add_argument("--max-latency-growth", type=float, default=1.5, help="last/first")
    parser.add_argument("--json", action="store_true", help="print only the JSON line")
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.settle < 0:
        parser.error("--duration must be > 0 and --settle >= 0")
    with tempfile.TemporaryDirectory(prefix="solo-soak-") as tmp:
        scenario = Path(tmp) / "soak.yaml"
        scenario.write_text(soak_scenario(args.duration))
        summary_path = Path(tmp) / "summary.json"
        cmd = [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--mode", "realtime", "--summary-json", str(summary_path),
            "--rss-settle", str(args.settle), "--log-dir", str(Path(tmp) / "logs"),
            "--domain-id", str(pick_domain_id(os.getpid())),
        ]  # fmt: skip
        if args.single_process:
            cmd.append("--single-process")
        if args.layout:
            cmd += ["--layout", args.layout]
        if args.record:
            cmd += ["--record", str(args.record)]
        if args.params:
            cmd += ["--params", str(args.params)]
        proc = subprocess.run(
            cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL,
            timeout=args.duration * 3 + 120,
        )  # fmt: skip
        if not summary_path.exists():
            print(proc.stdout[-3000:], proc.stderr[-3000:], sep="\n", file=sys.stderr)
            print(f"soak: solo-launch wrote no summary (exit {proc.returncode})", file=sys.stderr)
            return 1
        summary = json.loads(summary_path.read_text())
    verdicts = judge(summary, args.settle, args.max_rss_growth, args.max_latency_growth)
    if not args.json:
        print(proc.stdout.strip())
        for name, (ok, text) in verdicts.items():
            print(f"  {'PASS' if ok else 'FAIL'}  {name:18s} {text}")
    report = {
        "duration_s": args.duration,
        "single_process": args.single_process,
        "layout": summary.get("layout"),
        "passed": all(ok for ok, _ in verdicts.values()),
        "verdicts": {name: {"passed": ok, "figure": text} for name, (ok, text) in verdicts.items()},
        "realtime": (summary.get("bridge") or {}).get("realtime"),
        "resources": summary.get("resources"),
        "cpu_wakeup_latency": summary.get("cpu_wakeup_latency"),
        "realtime_priority": summary.get("realtime_priority"),
    }
    print(json.dumps(report))
    return 0 if report["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
