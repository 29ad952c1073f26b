"""transition_stats: the moved scenarios and the statistic over runs (the runs themselves are
tested in tests/integration/test_transition_stats_runs.py)."""

from __future__ import annotations

import pytest

from solo_sim_bridge.transition_stats import shifted_scenario, summarize, summary_lines

SCENARIO = {
    "duration": 12.0,
    "gait": "trot",
    "commands": [{"t": 0.0, "vx": 0.2}],
    "gait_changes": [{"t": 4.0, "duty_factor": 0.75}, {"t": 8.0, "duty_factor": 0.5}],
}


def test_shifted_scenario_moves_every_change_and_sets_the_noise_seed() -> None:
    moved = shifted_scenario(SCENARIO, 0.15, seed=3)
    assert [c["t"] for c in moved["gait_changes"]] == [4.15, 8.15]
    assert [c["duty_factor"] for c in moved["gait_changes"]] == [0.75, 0.5]
    assert moved["seed"] == 3 and moved["sensor_noise"] is True
    assert moved["commands"] == SCENARIO["commands"]
    assert [c["t"] for c in SCENARIO["gait_changes"]] == [4.0, 8.0]  # the input is unchanged
    assert "seed" not in shifted_scenario(SCENARIO, 0.0, seed=None)


def test_shifted_scenario_refuses_a_change_past_the_end() -> None:
    with pytest.raises(ValueError, match=r"gait_changes: .* past the duration 12.0 s"):
        shifted_scenario(SCENARIO, 4.0, seed=None)


def _side(peak: float, rms: float, jump: float | None) -> dict:
    return {
        "duty_before": 0.5,
        "duty_after": 0.75,
        "peak_angular_acceleration": peak,
        "rms_angular_acceleration": rms,
        "peak_torque_jump_nm": jump,
    }


def test_summarize_gives_median_range_and_wins_per_change() -> None:
    runs = [
        {"rows": [{"this": _side(60.0, 20.0, 1.6), "other": _side(70.0, 19.0, 2.0)}]},
        {"rows": [{"this": _side(80.0, 22.0, 1.7), "other": _side(65.0, 21.0, 1.5)}]},
        {"rows": [{"this": _side(70.0, 21.0, None), "other": _side(90.0, 25.0, 2.5)}]},
        {"rows": []},  # a run whose change did not pair up
    ]
    (change,) = summarize(runs)
    assert change["change"] == 1 and change["runs"] == 3
    peak = change["peak_angular_acceleration"]
    assert peak["continuous"] == {"median": 70.0, "min": 60.0, "max": 80.0}
    assert peak["discrete"] == {"median": 70.0, "min": 65.0, "max": 90.0}
    assert (peak["continuous_lower"], peak["pairs"]) == (2, 3)
    jump = change["peak_torque_jump_nm"]  # the run without a torque figure is left out
    assert jump["pairs"] == 2 and jump["continuous_lower"] == 1
    lines = summary_lines([change])
    assert lines[0].startswith("change 1 (beta 0.50 -> 0.75), 3 runs")
    assert "70.0 (60.0-80.0) | 70.0 (65.0-90.0)   2/3" in lines[1]
