"""The arithmetic of bench_graph's floor multiple (the runs themselves are benchmarks)."""

import pytest

from solo_sim_bridge.bench_graph import main, tick_ceiling, ticks_per_plan, times_floor
from solo_sim_bridge.realtime_period import core_costs_us


def test_a_tick_as_a_multiple_of_the_median_floor():
    assert times_floor(5.0, [1.0, 2.5, 1.25]) == pytest.approx(4.0)


@pytest.mark.parametrize("floor", [[], [0.0], [1.0, float("nan")], [-1.0]])
def test_a_floor_that_is_not_a_positive_time_is_refused(floor):
    with pytest.raises(ValueError, match="floor_ms"):
        times_floor(5.0, floor)


def test_help_names_the_floor_option(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "--floor" in capsys.readouterr().out


def test_the_gait_node_plans_every_third_2_ms_tick_and_every_second_4_ms_tick():
    assert ticks_per_plan(0.002) == 3
    assert ticks_per_plan(0.004) == 2
    assert ticks_per_plan(0.02) == 1


def test_the_ceiling_adds_the_cores_per_tick_to_the_floor():
    costs = {"estimator": 300.0, "swing": 200.0, "gait": 150.0}  # µs per call
    c = tick_ceiling(1.2, costs, 0.002)
    assert c["cores_ms"] == pytest.approx(0.3 + 0.2 + 0.05)  # the gait every 3rd tick
    assert c["bound_ms"] == pytest.approx(1.75)
    assert c["rtf_ceiling"] == pytest.approx(2.0 / 1.75)


@pytest.mark.parametrize(
    ("floor", "costs", "field"),
    [
        (0.0, {"estimator": 1.0, "swing": 1.0, "gait": 1.0}, "floor_ms"),
        (float("nan"), {"estimator": 1.0, "swing": 1.0, "gait": 1.0}, "floor_ms"),
        (1.0, {"estimator": 1.0, "swing": 1.0}, "missing"),
        (1.0, {"estimator": -1.0, "swing": 1.0, "gait": 1.0}, "costs_us"),
        (1.0, {"estimator": float("inf"), "swing": 1.0, "gait": 1.0}, "costs_us"),
    ],
)
def test_a_ceiling_from_bad_figures_is_refused(floor, costs, field):
    with pytest.raises(ValueError, match=field):
        tick_ceiling(floor, costs, 0.002)


def test_the_cores_are_timed_one_by_one():
    costs = core_costs_us(calls=3)
    assert set(costs) == {"estimator", "swing", "gait"}
    assert all(v > 0.0 for v in costs.values())
