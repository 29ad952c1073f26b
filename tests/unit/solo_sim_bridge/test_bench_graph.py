"""The arithmetic of bench_graph's floor multiple (the runs themselves are benchmarks)."""

import pytest

from solo_sim_bridge.bench_graph import main, times_floor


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
