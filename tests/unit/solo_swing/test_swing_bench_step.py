"""Micro-benchmark of SwingController.step: runs, reports, and times a realistic tick."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solo_swing import bench_step
from solo_swing import controller as ctl


def test_trot_ticks_are_a_realistic_two_leg_swing():
    ticks = bench_step.trot_ticks(10)
    controller = ctl.SwingController()
    for tick in ticks:
        cmd = controller.step(**tick)
        assert cmd.leg_status == ("ok", "stance", "stance", "ok")
        assert np.any(cmd.torques[:3] != 0.0) and np.all(cmd.torques[3:9] == 0.0)
    # Consecutive ticks move the swing feet, so no call sees a repeated state.
    assert not np.allclose(ticks[0]["foot_pos_ref"][0], ticks[-1]["foot_pos_ref"][0])


def test_main_prints_median_p99_and_json(capsys):
    assert bench_step.main(["--calls", "20", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    result = json.loads(lines[-1])
    assert result["calls"] == 20
    assert 0.0 < result["median_us"] <= result["p99_us"]
    assert result["speedup"] == pytest.approx(bench_step.BASELINE_MEDIAN_US / result["median_us"])


def test_bad_call_count_raises():
    with pytest.raises(ValueError, match="n_calls"):
        bench_step.time_step(0)
