"""Property tests of the scenario parser: any YAML-like data either parses into a Scenario or
raises ScenarioError whose message starts with the key path of the offending value
(``duration``, ``commands[2].vx``, ``scenario.foo`` for an unknown top-level key); a valid
scenario keeps its values, also through a YAML dump and ``load_scenario``.

Integers are drawn up to ±10**400, beyond what a float holds (YAML integers have no size
limit); ``test_integer_too_large_for_a_float_is_a_scenario_error`` pins such values by key.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solo_sim_bridge.scenario import (
    COMMAND_LIMITS,
    GAIT_TEMPLATES,
    MAX_DURATION,
    MAX_PUSH_FORCE,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
)

TOP_KEYS = (
    "duration",
    "gait",
    "commands",
    "gait_changes",
    "pushes",
    "seed",
    "sensor_noise",
    "friction",
)
SUB_KEYS = (
    "t",
    "vx",
    "vy",
    "wz",
    "force",
    "duty_factor",
    "crab_angle",
    "step_period",
    "swing_height",
)
INT64_BOUND = 2**63  # what most YAML-writing tools produce
MAX_YAML_INT = 10**400  # bound of the drawn integers (see module docstring)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# A key path starts with a top-level name (or "scenario" for the mapping itself) followed by a
# list index, a sub-key (an unknown key is quoted as written, any text) or the ": ".
KEY_PATH = re.compile(r"^(scenario|" + "|".join(TOP_KEYS) + r")(\[\d+\]|\.|:)")

scalars = (
    st.none()
    | st.booleans()
    | st.integers(-INT64_BOUND, INT64_BOUND)
    | st.integers(-MAX_YAML_INT, MAX_YAML_INT)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6)
    | st.sampled_from(GAIT_TEMPLATES)
)
keys = st.sampled_from(TOP_KEYS + SUB_KEYS) | st.text(max_size=6)
yaml_like = st.recursive(
    scalars,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(keys, children, max_size=5),
    max_leaves=25,
)


def _entries(entry_keys: tuple[str, ...]) -> st.SearchStrategy[list]:
    """Lists of mappings with mostly the right keys and arbitrary values."""
    return st.lists(
        st.dictionaries(st.sampled_from(entry_keys) | st.text(max_size=3), yaml_like, max_size=4),
        max_size=3,
    )


# Top-level mappings with the right keys, so the parser gets past the first checks.
near_scenarios = st.fixed_dictionaries(
    {"duration": st.floats(0.1, 20.0) | yaml_like},
    optional={
        "gait": st.sampled_from(GAIT_TEMPLATES) | yaml_like,
        "commands": _entries(("t", "vx", "vy", "wz")) | yaml_like,
        "gait_changes": _entries(
            ("t", "gait", "duty_factor", "crab_angle", "step_period", "swing_height")
        )
        | yaml_like,
        "pushes": _entries(("t", "force", "duration")) | yaml_like,
        "seed": st.integers(-5, 2**40) | yaml_like,
        "sensor_noise": st.booleans() | yaml_like,
        "friction": st.floats(0.0, 6.0) | yaml_like,
    },
)


def _parse_or_named_error(data: Any) -> Scenario | None:
    """parse_scenario(data), or None after checking its ScenarioError names a key path."""
    try:
        scenario = parse_scenario(data)
    except ScenarioError as exc:
        assert KEY_PATH.match(str(exc)), f"message does not start with a key path: {exc}"
        return None
    assert isinstance(scenario, Scenario)
    return scenario


def _check_valid(scenario: Scenario) -> None:
    """Invariants of a parsed scenario."""
    assert 0.0 < scenario.duration <= MAX_DURATION
    assert scenario.gait in GAIT_TEMPLATES
    for items in (scenario.commands, scenario.gait_changes, scenario.pushes):
        times = [item.t for item in items]
        assert times == sorted(times)
        assert all(0.0 <= t <= scenario.duration for t in times)
    for c in scenario.commands:
        for axis, limit in COMMAND_LIMITS.items():
            value = getattr(c, axis)
            assert isinstance(value, float) and abs(value) <= limit
    for p in scenario.pushes:
        assert all(isinstance(f, float) and abs(f) <= MAX_PUSH_FORCE for f in p.force)
        assert 0.0 < p.duration <= scenario.duration
    assert isinstance(scenario.seed, int) and scenario.seed >= 0
    assert isinstance(scenario.sensor_noise, bool)
    assert math.isfinite(scenario.friction)


@SETTINGS
@given(yaml_like)
def test_arbitrary_data_parses_or_names_the_key(data):
    scenario = _parse_or_named_error(data)
    if scenario is not None:
        _check_valid(scenario)


@SETTINGS
@given(near_scenarios)
def test_near_valid_scenarios_parse_or_name_the_key(data):
    scenario = _parse_or_named_error(data)
    if scenario is not None:
        _check_valid(scenario)


# --------------------------------------------------------------------------- valid scenarios
def _times(draw, n: int, duration: float) -> list[float]:
    return sorted(draw(st.lists(st.floats(0.0, duration), min_size=n, max_size=n)))


@st.composite
def valid_scenarios(draw) -> dict:
    duration = draw(st.floats(0.01, MAX_DURATION))
    data: dict[str, Any] = {"duration": duration}
    if draw(st.booleans()):
        data["gait"] = draw(st.sampled_from(GAIT_TEMPLATES))
    n = draw(st.integers(0, 4))
    commands = []
    for t in _times(draw, n, duration):
        entry: dict[str, Any] = {"t": t}
        for axis, limit in COMMAND_LIMITS.items():
            if draw(st.booleans()):
                entry[axis] = draw(st.floats(-limit, limit) | st.integers(-int(limit), int(limit)))
        commands.append(entry)
    data["commands"] = commands
    changes = []
    for t in _times(draw, draw(st.integers(0, 3)), duration):
        params = draw(
            st.fixed_dictionaries(
                {},
                optional={
                    "gait": st.sampled_from(GAIT_TEMPLATES),
                    "duty_factor": st.floats(0.0, 1.0, exclude_min=True),
                    "crab_angle": st.floats(-math.pi / 2, math.pi / 2),
                    "step_period": st.floats(0.1, 2.0),
                    "swing_height": st.floats(0.0, 0.15),
                },
            ).filter(bool)
        )
        changes.append({"t": t, **params})
    data["gait_changes"] = changes
    pushes = []
    for t in _times(draw, draw(st.integers(0, 3)), duration):
        force = draw(st.lists(st.floats(-MAX_PUSH_FORCE, MAX_PUSH_FORCE), min_size=3, max_size=3))
        push_duration = draw(st.floats(1e-6, duration))
        pushes.append({"t": t, "force": force, "duration": push_duration})
    data["pushes"] = pushes
    if draw(st.booleans()):
        data["seed"] = draw(st.integers(0, 2**32))
    if draw(st.booleans()):
        data["sensor_noise"] = draw(st.booleans())
    if draw(st.booleans()):
        data["friction"] = draw(st.floats(0.05, 5.0))
    return data


def _check_round_trip(data: dict, scenario: Scenario) -> None:
    assert scenario.duration == data["duration"]
    assert scenario.gait == data.get("gait", "stand")
    held = {"vx": 0.0, "vy": 0.0, "wz": 0.0}  # a left-out axis keeps the previous value
    assert len(scenario.commands) == len(data["commands"])
    for parsed, raw in zip(scenario.commands, data["commands"], strict=True):
        held.update({axis: float(raw[axis]) for axis in held if axis in raw})
        assert (parsed.t, parsed.vx, parsed.vy, parsed.wz) == (
            raw["t"],
            held["vx"],
            held["vy"],
            held["wz"],
        )
    assert [(c.t, c.parameters) for c in scenario.gait_changes] == [
        (raw["t"], {k: v for k, v in raw.items() if k != "t"}) for raw in data["gait_changes"]
    ]
    assert [(p.t, p.force, p.duration) for p in scenario.pushes] == [
        (raw["t"], tuple(raw["force"]), raw["duration"]) for raw in data["pushes"]
    ]
    assert scenario.seed == data.get("seed", 0)
    assert scenario.sensor_noise == data.get("sensor_noise", False)
    assert scenario.friction == data.get("friction", 1.0)


@SETTINGS
@given(valid_scenarios())
def test_valid_scenarios_keep_their_values(data):
    scenario = parse_scenario(data)
    _check_round_trip(data, scenario)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_scenarios())
def test_valid_scenarios_survive_a_yaml_file(tmp_path_factory, data):
    path = Path(tmp_path_factory.mktemp("scenario")) / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    scenario = load_scenario(path)
    _check_round_trip(data, scenario)
    assert scenario == parse_scenario(data)


# --------------------------------------------------------------------------- one bad value
BAD_NUMBERS = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    st.lists(st.floats(), max_size=3),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.integers(10**309, MAX_YAML_INT).map(lambda n: n * (-1) ** (n % 2)),
)


@st.composite
def scenario_with_one_bad_value(draw) -> tuple[dict, str]:
    """A valid scenario with one numeric value replaced by a non-number or non-finite one;
    returns it and the key path the error must start with."""
    data = draw(valid_scenarios())
    targets = ["duration", "friction"]
    for name, fields in (
        ("commands", ("t", "vx", "vy", "wz")),
        ("gait_changes", ("t",)),
        ("pushes", ("t", "duration")),
    ):
        for i, entry in enumerate(data[name]):
            targets += [f"{name}[{i}].{f}" for f in fields if f in entry or f in ("vx", "wz")]
    for i in range(len(data["pushes"])):
        targets += [f"pushes[{i}].force[{j}]" for j in range(3)]
    target = draw(st.sampled_from(targets))
    bad = draw(BAD_NUMBERS)
    match = re.fullmatch(r"(\w+)\[(\d+)\]\.(\w+)(?:\[(\d)\])?", target)
    if match is None:
        data[target] = bad
    else:
        name, i, f, j = match.groups()
        if j is None:
            data[name][int(i)][f] = bad
        else:
            data[name][int(i)][f][int(j)] = bad
    return data, target


@SETTINGS
@given(scenario_with_one_bad_value())
def test_one_bad_value_is_named_by_its_key_path(case):
    data, target = case
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    assert str(info.value).startswith(f"{target}:"), str(info.value)


# --------------------------------------------------------------------------- huge integers
@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"duration": 10**400}, "duration"),
        ({"duration": 1.0, "commands": [{"t": 0.0, "vx": -(10**400)}]}, "commands[0].vx"),
        ({"duration": 1.0, "friction": 10**309}, "friction"),
    ],
)
def test_integer_too_large_for_a_float_is_a_scenario_error(data, key):
    with pytest.raises(ScenarioError, match=rf"^{re.escape(key)}:"):
        parse_scenario(data)
