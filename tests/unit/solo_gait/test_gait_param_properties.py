"""Property tests of the gait parameter validation (GaitConfig, GaitScheduler.set_params).

Any value for any field (floats incl. NaN/inf, ints, bools, strings, None, lists) gives either a
ValueError whose message starts with the field's name, or a valid config: every numeric field a
real finite float in its documented range, and a scheduler that runs with it. A rejected
``set_params`` leaves the config (and the running scheduler) unchanged.

Regression tests of the bugs these properties found (huge ints, numeric text and bools stored
unconverted) are at the end.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solo_gait.generator import GAIT_TEMPLATES, STAND
from solo_gait.scheduler import (
    MAX_BLEND_TIME,
    MAX_CRAB_ANGLE,
    MAX_STEP_PERIOD,
    MAX_SWING_HEIGHT,
    MIN_BLEND_TIME,
    MIN_STEP_PERIOD,
    TRANSITIONS,
    GaitConfig,
    GaitScheduler,
)

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FIELDS = tuple(f.name for f in dataclasses.fields(GaitConfig))
NUMERIC_FIELDS = ("duty_factor", "crab_angle", "step_period", "swing_height", "blend_time")
RANGES = {  # field: (lo, hi), closed, except duty_factor's open lower end
    "duty_factor": (0.0, 1.0),
    "crab_angle": (-MAX_CRAB_ANGLE, MAX_CRAB_ANGLE),
    "step_period": (MIN_STEP_PERIOD, MAX_STEP_PERIOD),
    "swing_height": (0.0, MAX_SWING_HEIGHT),
    "blend_time": (MIN_BLEND_TIME, MAX_BLEND_TIME),
}
UPDATE_DT = 0.01  # s, scheduler tick of the usability check
UPDATE_TICKS = 30  # ticks run with an accepted config

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-3.5, 3.5),
    st.integers(-(2**64), 2**64),
    st.integers(-(10**400), 10**400),  # beyond float range
    st.booleans(),
    st.none(),
    st.text(max_size=5),
    st.sampled_from(GAIT_TEMPLATES + TRANSITIONS + ("0.5", "nan", "1e400", "")),
    st.lists(st.floats(0.1, 1.0), max_size=2),
    st.just(np.float64(0.5)),
    st.just(np.array(0.5)),
    st.complex_numbers(max_magnitude=2),
)


def _check_valid(config: GaitConfig) -> None:
    assert config.gait in GAIT_TEMPLATES
    assert config.transition in TRANSITIONS
    for name in NUMERIC_FIELDS:
        value = getattr(config, name)
        assert isinstance(value, float), f"{name} stored as {type(value).__name__}: {value!r}"
        lo, hi = RANGES[name]
        assert lo <= value <= hi and math.isfinite(value)
    assert config.duty_factor > 0.0
    if config.gait == STAND:
        assert config.duty_factor == 1.0


def _runs(config: GaitConfig) -> None:
    """A scheduler with ``config`` ticks and predicts without raising."""
    scheduler = GaitScheduler(config)
    for i in range(UPDATE_TICKS):
        state = scheduler.update(i * UPDATE_DT)
    assert np.all(np.isfinite(state.phase))
    assert scheduler.contact_schedule(8, 0.02).shape == (8, 4)


def _named_error_or_valid(make) -> GaitConfig | None:
    try:
        config = make()
    except ValueError as exc:
        return exc  # type: ignore[return-value]
    _check_valid(config)
    return config


@SETTINGS
@given(field=st.sampled_from(FIELDS), value=values)
def test_any_value_of_one_field_is_named_or_valid(field, value):
    result = _named_error_or_valid(lambda: GaitConfig(**{field: value}))
    if isinstance(result, ValueError):
        assert str(result).startswith(field), str(result)
    else:
        _runs(result)


@SETTINGS
@given(st.dictionaries(st.sampled_from(FIELDS), values, max_size=len(FIELDS)))
def test_any_combination_is_named_or_valid(changes):
    result = _named_error_or_valid(lambda: GaitConfig(**changes))
    if isinstance(result, ValueError):
        assert str(result).split(" ")[0] in changes, str(result)  # a field that was given


@st.composite
def valid_configs(draw) -> GaitConfig:
    gait = draw(st.sampled_from(GAIT_TEMPLATES))
    duty = 1.0 if gait == STAND else draw(st.none() | st.floats(0.05, 1.0))
    return GaitConfig(
        gait=gait,
        duty_factor=duty,
        crab_angle=draw(st.floats(-MAX_CRAB_ANGLE, MAX_CRAB_ANGLE)),
        step_period=draw(st.floats(MIN_STEP_PERIOD, MAX_STEP_PERIOD)),
        swing_height=draw(st.floats(0.0, MAX_SWING_HEIGHT)),
        blend_time=draw(st.floats(MIN_BLEND_TIME, MAX_BLEND_TIME)),
        transition=draw(st.sampled_from(TRANSITIONS)),
    )


@SETTINGS
@given(
    start=valid_configs(),
    ticks=st.integers(0, 20),
    changes=st.dictionaries(
        st.sampled_from(FIELDS) | st.sampled_from(["speed", "gait_name", ""]), values, max_size=3
    ),
)
def test_set_params_is_named_or_valid_and_a_rejection_changes_nothing(start, ticks, changes):
    scheduler = GaitScheduler(start)
    for i in range(ticks):
        scheduler.update(i * UPDATE_DT)
    before = scheduler.config
    before_schedule = scheduler.contact_schedule(6, 0.02) if ticks else None
    try:
        new = scheduler.set_params(**changes)
    except ValueError as exc:
        message = str(exc)
        assert message.split(" ")[0] in changes or message.startswith("unknown gait parameter")
        assert scheduler.config == before
        if before_schedule is not None:
            np.testing.assert_array_equal(scheduler.contact_schedule(6, 0.02), before_schedule)
        return
    _check_valid(new)
    assert scheduler.config == new
    for name, value in changes.items():
        if name == "duty_factor" and value is None:
            continue  # the template's nominal value
        assert getattr(new, name) == value
    for i in range(ticks, ticks + UPDATE_TICKS):
        scheduler.update(i * UPDATE_DT)


# --------------------------------------------------------------------------- regressions
@pytest.mark.parametrize("field", NUMERIC_FIELDS)
def test_huge_integer_is_a_named_value_error(field):
    with pytest.raises(ValueError, match=rf"^{field}"):
        GaitConfig(**{field: 10**400})


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("step_period", "0.3"),
        ("blend_time", "0.5"),
        ("crab_angle", "0.1"),
        ("crab_angle", True),
        ("swing_height", np.False_),
        ("duty_factor", "0.5"),
    ],
)
def test_numeric_text_and_bools_are_rejected(field, value):
    with pytest.raises(ValueError, match=rf"^{field} must be a real number"):
        GaitConfig(**{field: value})


@pytest.mark.parametrize(
    ("field", "value"),
    [("step_period", 1), ("crab_angle", np.float32(0.25)), ("blend_time", np.array(0.5))],
)
def test_numeric_values_are_stored_as_floats(field, value):
    config = GaitConfig(**{field: value})
    stored = getattr(config, field)
    assert type(stored) is float
    assert stored == float(value)
    _runs(config)
