"""The realtime tick chosen for the machine (solo_sim_bridge.realtime_period) and how the
launcher resolves it (nothing of the graph is started)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from solo_msgs_py import topics
from solo_sim_bridge import launch
from solo_sim_bridge.launch import REALTIME_CONTROL_PERIOD_S, _parser, format_summary
from solo_sim_bridge.realtime_period import (
    CORE_US_PER_TICK_MS,
    PERIODS_S,
    SLOW_MACHINE_US,
    beyond_sizing,
    core_cost_us,
    parse_period,
    period_for,
)

SCENARIO = Path(__file__).parents[3] / "scenarios" / "trot_forward.yaml"


@pytest.mark.parametrize(
    ("cost_us", "period"),
    [
        (338.0, 0.006),  # round 12's machine: 6 ms held
        (CORE_US_PER_TICK_MS * 6.0, 0.006),  # at the edge: still 6 ms
        (CORE_US_PER_TICK_MS * 6.0 + 1.0, 0.008),
        (435.0, 0.008),  # round 14's machine: late at 6 ms, on time at 8 ms
        (740.0, 0.008),
        (875.0, 0.008),
        (5000.0, 0.008),  # slower still: the longest tick that still trots
    ],
)
def test_the_period_is_the_shortest_whose_ms_carry_the_cores(cost_us, period):
    assert period_for(cost_us) == period


def test_a_slower_machine_never_gets_a_shorter_tick():
    periods = [period_for(cost) for cost in range(50, 3000, 10)]
    assert periods == sorted(periods)
    assert set(periods) == set(PERIODS_S)
    assert REALTIME_CONTROL_PERIOD_S == PERIODS_S[0]  # a fast machine keeps the tuned default


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True, "500", None])
def test_a_cost_that_is_no_positive_number_is_refused(bad):
    with pytest.raises(ValueError, match="cost_us"):
        period_for(bad)


def test_a_machine_slower_than_the_longest_tick_is_sized_for_is_warned_about(monkeypatch, capsys):
    assert not beyond_sizing(SLOW_MACHINE_US) and beyond_sizing(SLOW_MACHINE_US + 1.0)
    assert not beyond_sizing(338.0) and not beyond_sizing(812.0)  # rounds 12 and 14: held
    assert beyond_sizing(1119.0)  # round 15: fell
    monkeypatch.setattr(launch, "core_cost_us", lambda: 1119.0)
    # The warning comes before anything starts: stop the run right after it.
    monkeypatch.setattr(launch, "configure_local_dds", _stop)
    with pytest.raises(_Stopped):
        launch.run(["--scenario", str(SCENARIO), "--mode", "realtime"])
    err = capsys.readouterr().err
    assert "warning: the controllers' cores take 1119 µs per tick on this machine" in err
    assert "sized for (850 µs)" in err and "--mode lockstep" in err
    summary = {
        "scenario": "s.yaml", "mode": "realtime", "layout": "controllers", "bridge": {},
        "topic_counts": {}, "status": "completed",
        "realtime_period": {"period_s": 0.008, "source": "auto", "core_cost_us": 1119.0},
    }  # fmt: skip
    assert "1119 µs per tick on this machine, more than this tick is sized for" in (
        format_summary(summary)
    )
    monkeypatch.setattr(launch, "core_cost_us", lambda: 338.0)  # a fast machine: no warning
    with pytest.raises(_Stopped):
        launch.run(["--scenario", str(SCENARIO), "--mode", "realtime"])
    assert "warning" not in capsys.readouterr().err


class _Stopped(Exception):
    pass


def _stop(*args, **kwargs):
    raise _Stopped


def test_the_cores_are_timed_on_this_machine():
    cost = core_cost_us(calls=5)
    assert math.isfinite(cost) and cost > 0.0


@pytest.mark.parametrize("bad", [0, -3, 1.5, True])
def test_a_call_count_that_is_no_positive_integer_is_refused(bad):
    with pytest.raises(ValueError, match="calls"):
        core_cost_us(calls=bad)


@pytest.mark.parametrize(("text", "value"), [("auto", None), (" AUTO ", None), ("0.008", 0.008)])
def test_the_option_reads_auto_or_seconds(text, value):
    assert parse_period(text) == value


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("fast", "seconds or 'auto'"),
        ("0.001", r"in \[0.002, 0.05\]"),  # one physics step: the bridge needs two
        ("0.2", r"in \[0.002, 0.05\]"),
        ("nan", r"in \[0.002, 0.05\]"),
        ("inf", r"in \[0.002, 0.05\]"),
        ("0.0065", "whole number of the sim's 1 ms physics steps"),
    ],
)
def test_a_bad_period_is_refused_naming_the_option(text, match):
    with pytest.raises(ValueError, match="--realtime-period") as info:
        parse_period(text)
    assert info.match(match)


def _args(*argv: str):
    return _parser().parse_args(["--scenario", "s.yaml", *argv])


def test_auto_times_the_walking_graph_and_the_others_keep_their_period(monkeypatch):
    monkeypatch.setattr(launch, "core_cost_us", lambda: 800.0)
    auto = launch.realtime_period(_args("--mode", "realtime"), {})
    assert auto == {"period_s": 0.008, "source": "auto", "core_cost_us": 800.0}
    given = launch.realtime_period(_args("--mode", "realtime", "--realtime-period", "0.004"), {})
    assert given == {"period_s": 0.004, "source": "--realtime-period", "core_cost_us": None}
    params = {topics.SIM_BRIDGE_NODE: {"control_period": 0.01}}  # --params wins over both
    chosen = launch.realtime_period(
        _args("--mode", "realtime", "--realtime-period", "0.004"), params
    )
    assert chosen == {"period_s": 0.01, "source": "--params", "core_cost_us": None}
    stand = launch.realtime_period(_args("--mode", "realtime", "--graph", "stand"), {})
    assert stand["period_s"] == REALTIME_CONTROL_PERIOD_S and stand["source"] == "default"


def test_a_bad_period_is_a_usage_error_naming_the_option_once(capsys):
    with pytest.raises(SystemExit) as info:
        _args("--mode", "realtime", "--realtime-period", "0.0065")
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --realtime-period: must be a whole number of the sim's 1 ms" in err
    assert "control_period" not in err  # the bridge's parameter: not what the user typed


def test_the_option_outside_realtime_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        launch.run(["--scenario", "s.yaml", "--realtime-period", "0.008"])
    assert info.value.code == 2
    assert "--realtime-period applies to --mode realtime" in capsys.readouterr().err


def test_the_summary_says_which_tick_and_why():
    summary = {
        "scenario": "s.yaml",
        "mode": "realtime",
        "layout": "controllers",
        "bridge": {},
        "topic_counts": {},
        "status": "completed",
        "realtime_period": {"period_s": 0.008, "source": "auto", "core_cost_us": 812.4},
    }
    text = format_summary(summary)
    assert "control period 8 ms (auto: the cores take 812 µs per tick on this machine)" in text
    summary["realtime_period"] = {"period_s": 0.006, "source": "--params", "core_cost_us": None}
    assert "control period 6 ms (--params)" in format_summary(summary)
