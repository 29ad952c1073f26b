"""A realtime run reports its deadline misses, command latency and each process's memory."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from solo_sim_bridge.config import BridgeConfig
from solo_sim_bridge.cpu_wakeup import PM_QOS_DEVICE
from solo_sim_bridge.launch import (
    REALTIME_CONTROL_PERIOD_S,
    REALTIME_FIFO_PRIORITY,
    REALTIME_WAKEUP_LATENCY_US,
)


def can_set_fifo() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], check=False).returncode == 0


def test_realtime_run_summary_counts_deadlines_and_memory(tmp_path, free_domain_id):
    scenario = tmp_path / "stand.yaml"
    scenario.write_text("duration: 4.0\ngait: stand\n")
    summary = tmp_path / "summary.json"
    proc = subprocess.run(
        [
            sys.executable, "-m", "solo_sim_bridge.launch", "--scenario", str(scenario),
            "--graph", "stand", "--mode", "realtime", "--summary-json", str(summary),
            "--domain-id", str(free_domain_id), "--log-dir", str(tmp_path / "logs"),
            "--rss-settle", "1",
        ],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = json.loads(summary.read_text())
    realtime = result["bridge"]["realtime"]
    # 4 s at the realtime default period, less the warm-up stepped in lockstep
    paced = 4.0 - BridgeConfig().realtime_warmup
    assert 0.95 * paced / REALTIME_CONTROL_PERIOD_S <= realtime["steps"]
    assert realtime["steps"] <= 1.01 * paced / REALTIME_CONTROL_PERIOD_S
    assert 0 <= realtime["deadline_misses"] <= realtime["steps"]
    assert sum(realtime["command_age_ticks"].values()) == realtime["steps"]
    # The paced part's own real-time factor: the wall clock set the pace, so about 1 (a tick
    # more than 50 ms late is given up, which only lowers it), from the end of the warm-up.
    paced_part = result["bridge"]["paced"]
    assert paced_part["from_sim_time_s"] == BridgeConfig().realtime_warmup
    assert abs(paced_part["sim_time_s"] - paced) < 0.01
    assert 0.5 < paced_part["real_time_factor"] <= 1.01
    assert f"paced by the wall clock from {BridgeConfig().realtime_warmup:.1f} s" in proc.stdout
    latency = realtime["command_latency_ms"]
    assert 0.0 < latency["median"] <= latency["p99"] <= latency["max"] + 0.05
    assert "deadline misses" in proc.stdout and "memory:" in proc.stdout
    # The standing graph keeps the default tick (only the walking graph's is measured).
    assert result["realtime_period"] == {
        "period_s": REALTIME_CONTROL_PERIOD_S,
        "source": "default",
        "core_cost_us": None,
    }
    assert f"control period {REALTIME_CONTROL_PERIOD_S * 1e3:g} ms (default)" in proc.stdout
    resources = result["resources"]
    assert {"launcher", "sim_bridge", "stance_controller"} <= set(resources)
    for figures in resources.values():
        assert figures["rss_mb_end"] > 10.0
    assert resources["sim_bridge"]["growth_after_settle_pct"] is not None
    wakeup = result["cpu_wakeup_latency"]  # realtime holds the PM QoS request by default
    assert wakeup["requested_us"] == REALTIME_WAKEUP_LATENCY_US
    assert wakeup["held"] == os.access(PM_QOS_DEVICE, os.W_OK), wakeup
    assert f"CPU wake-up latency <= {REALTIME_WAKEUP_LATENCY_US} µs" in proc.stdout
    priority = result["realtime_priority"]  # SCHED_FIFO for the bridge and the controller
    assert priority["requested"] == REALTIME_FIFO_PRIORITY
    assert priority["held"] == can_set_fifo(), priority
    if priority["held"]:
        assert set(priority["threads"]) == {"sim_bridge", "stance_controller"}
        assert min(priority["threads"].values()) >= 2  # the DDS threads too
        assert f"SCHED_FIFO {REALTIME_FIFO_PRIORITY}:" in proc.stdout


@pytest.mark.parametrize("plan_every", [None, 1])
def test_rclpy_floor_benchmark_runs(plan_every):
    """It finishes (a stage waiting for a plan that never comes would hang it) with a plan
    every 3rd tick by default, as the lockstep graph, or every tick."""
    extra = [] if plan_every is None else ["--plan-every", str(plan_every)]
    proc = subprocess.run(
        [sys.executable, "-m", "solo_sim_bridge.bench_floor", "--ticks", "30",
         "--repetitions", "1", "--json", *extra],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["plan_every_ticks"] == (plan_every or 3)
    for variant in ("typed", "raw", "none"):
        assert report[f"recorder_{variant}"]["tick_ms_median"] > 0.0


def test_rclpy_floor_benchmark_measures_one_recorder_variant_when_asked():
    """bench_graph --floor asks bench_floor for the raw recorder only."""
    from solo_sim_bridge.bench_graph import floor_tick_ms

    proc = subprocess.run(
        [sys.executable, "-m", "solo_sim_bridge.bench_floor", "--ticks", "30",
         "--repetitions", "1", "--recorder", "raw", "--json"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["recorder_raw"]["tick_ms_median"] > 0.0
    assert "recorder_typed" not in report and "recorder_none" not in report
    assert floor_tick_ms(ticks=30) > 0.0
