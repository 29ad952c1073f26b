"""The swing node's adaptation step: a gap in the ticks is not integrated as one long step."""

from __future__ import annotations

import pytest

from solo_swing.node import DEFAULT_DT, MAX_ADAPT_DT, adaptation_step


@pytest.mark.parametrize(
    ("last_t", "t", "expected"),
    [
        (None, 1.0, (DEFAULT_DT, False)),  # first tick
        (1.0, 1.002, (pytest.approx(0.002), False)),  # normal tick
        (1.0, 1.006, (pytest.approx(0.006), False)),  # two skipped ticks: still integrated
        (1.0, 1.0 + MAX_ADAPT_DT + 1e-6, (DEFAULT_DT, True)),  # a gap
        (1.0, 2.4, (DEFAULT_DT, True)),  # an estimator restart
        (1.0, 1.0, (DEFAULT_DT, False)),  # a repeat of the same stamp
    ],
)
def test_adaptation_step(last_t, t, expected) -> None:
    assert adaptation_step(last_t, t) == expected
