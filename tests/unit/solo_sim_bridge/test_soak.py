"""The soak runner's scenario and its verdicts on a run summary (pure: no run here)."""

from __future__ import annotations

import yaml

from solo_sim_bridge.scenario import load_scenario
from solo_sim_bridge.soak import judge, soak_scenario


def test_the_soak_scenario_is_valid_and_turns_both_ways(tmp_path):
    path = tmp_path / "soak.yaml"
    path.write_text(soak_scenario(300.0))
    scenario = load_scenario(path)
    assert scenario.duration == 300.0 and scenario.gait == "trot"
    wz = [c.get("wz", 0.0) for c in yaml.safe_load(path.read_text())["commands"]]
    assert max(wz) > 0.5 and min(wz) < -0.5
    assert yaml.safe_load(path.read_text())["commands"][-1]["t"] < 300.0


def _summary(fell=False, growth=2.0, windows=(1.0, 1.1, 1.2), misses=10):
    return {
        "status": "completed",
        "bridge": {
            "fell": fell,
            "fall_time_s": 3.0 if fell else None,
            "realtime": {
                "steps": 1000,
                "deadline_misses": misses,
                "deadline_miss_fraction": misses / 1000,
                "command_age_ticks": {},
                "skipped_ticks": 0,
                "command_latency_ms": {"median_per_window": list(windows)},
            },
        },
        "resources": {"stance_controller": {"growth_after_settle_pct": growth}},
    }


def test_a_clean_run_passes_every_criterion():
    verdicts = judge(_summary(), settle_s=30.0, max_rss_growth=10.0, max_latency_growth=1.5)
    assert all(ok for ok, _ in verdicts.values()), verdicts


def test_each_failure_is_named():
    assert not judge(_summary(fell=True), 30.0, 10.0, 1.5)["no_fall"][0]
    assert not judge(_summary(growth=12.0), 30.0, 10.0, 1.5)["rss_flat"][0]
    rising = judge(_summary(windows=(1.0, 1.0, 4.0)), 30.0, 10.0, 1.5)["latency_flat"]
    assert not rising[0] and "4.0" in rising[1]
    counted = judge(_summary(misses=400), 30.0, 10.0, 1.5)["deadlines_counted"]
    assert counted[0] and "400 misses" in counted[1]  # counted and reported, not a criterion
