"""python -m solo_sim_bridge.transition_stats end to end: a short scenario played with the
continuous generator and with the discrete switch (real solo-launch runs, lockstep), each change
measured in both over one window."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from solo_sim_bridge.transition_stats import main

SHORT = """\
duration: 2.2
gait: trot
commands:
  - {t: 0.0, vx: 0.0}
  - {t: 0.3, vx: 0.2}
gait_changes:
  - {t: 1.2, duty_factor: 0.65}
"""


def test_both_transitions_of_one_change(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SHORT)
    keep = tmp_path / "runs"
    assert main([str(scenario), "--runs", "1", "--jobs", "2", "--keep", str(keep), "--json"]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out.strip().splitlines()[-1])
    # Progress on stderr, one line per finished run.
    progress = [line for line in captured.err.splitlines() if "runs done" in line]
    assert len(progress) == 2 and progress[-1].startswith("transition_stats: 2 of 2 runs done")
    assert report["falls"] == {"continuous": 0, "discrete": 0}
    (run,) = report["per_run"]
    assert run["unpaired"] == [0, 0]
    (row,) = run["rows"]
    continuous, discrete = row["this"], row["other"]
    assert continuous["kind"] == "blend" and discrete["kind"] == "switch"
    # a switch is done from one plan to the next: 6 ms apart (the gait node's plan_period)
    assert continuous["duration_s"] > 0.05 and discrete["duration_s"] <= 0.0101
    for side in (continuous, discrete):
        assert side["duty_before"] == 0.5 and side["duty_after"] == 0.65
        assert side["peak_angular_acceleration"] > side["rms_angular_acceleration"] > 0.0
        assert side["peak_torque_jump_nm"] > 0.0
    # Both runs are measured over the same window, from the first start to the last end.
    assert row["window"][0] <= min(continuous["t_start"], discrete["t_start"]) - 0.5 + 1e-9
    assert row["window"][1] >= continuous["t_end"] + 0.5 - 1e-9
    (change,) = report["changes"]
    assert change["runs"] == 1
    peak = change["peak_angular_acceleration"]
    assert peak["continuous"]["median"] == continuous["peak_angular_acceleration"]
    assert peak["discrete"]["median"] == discrete["peak_angular_acceleration"]
    # --keep holds the moved scenario, both recordings and their params.
    assert (keep / "run0.yaml").is_file()
    assert sorted(p.name for p in keep.glob("*.mcap")) == [
        "run0-continuous.mcap",
        "run0-discrete.mcap",
    ]
    assert "transition: discrete" in (keep / "run0-discrete.params.yaml").read_text()


def test_a_scenario_without_gait_changes_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    scenario = tmp_path / "flat.yaml"
    scenario.write_text("duration: 2.0\ngait: trot\n")
    with pytest.raises(SystemExit) as exit_info:
        main([str(scenario)])
    assert exit_info.value.code == 2
    assert "has no gait_changes" in capsys.readouterr().err


def test_changes_moved_past_the_end_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SHORT)
    with pytest.raises(SystemExit):
        main([str(scenario), "--runs", "3", "--shift", "0.6"])
    assert "past the duration 2.2 s" in capsys.readouterr().err
