"""Scenario files (CONTRACT.md): the example parses; every unknown key or malformed value is a
ScenarioError that names the key, before anything starts."""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from solo_gait.scheduler import GaitConfig
from solo_sim_bridge.scenario import (
    CommandSetPoint,
    GaitChange,
    Push,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
)

CONTRACT_EXAMPLE = """\
duration: 12.0              # s of sim time
gait: trot                  # initial gait template
commands:                   # cmd_vel set points, held until the next entry
  - {t: 0.0, vx: 0.0, vy: 0.0, wz: 0.0}
  - {t: 1.0, vx: 0.5}
gait_changes:               # gait parameter changes at sim time t
  - {t: 6.0, duty_factor: 0.7}
pushes:                     # external force on the base, world frame
  - {t: 8.0, force: [0.0, 20.0, 0.0], duration: 0.1}
"""


def _example() -> dict[str, Any]:
    return yaml.safe_load(CONTRACT_EXAMPLE)


def test_contract_example_parses() -> None:
    sc = parse_scenario(_example())
    assert sc.duration == 12.0
    assert sc.gait == "trot"
    assert sc.commands == (CommandSetPoint(0.0, 0.0, 0.0, 0.0), CommandSetPoint(1.0, 0.5, 0.0, 0.0))
    assert sc.gait_changes == (GaitChange(6.0, {"duty_factor": 0.7}),)
    assert sc.pushes == (Push(8.0, (0.0, 20.0, 0.0), 0.1),)
    assert (sc.seed, sc.sensor_noise, sc.friction) == (0, False, 1.0)


def test_minimal_scenario_defaults() -> None:
    sc = parse_scenario({"duration": 2})
    assert sc == Scenario(duration=2.0)
    assert isinstance(sc.duration, float)
    assert (sc.gait, sc.commands, sc.gait_changes, sc.pushes) == ("stand", (), (), ())


def test_null_lists_mean_none() -> None:
    sc = parse_scenario({"duration": 1.0, "commands": None, "gait_changes": None, "pushes": None})
    assert sc.commands == sc.gait_changes == sc.pushes == ()


def test_project_extras() -> None:
    sc = parse_scenario({"duration": 1.0, "seed": 7, "sensor_noise": True, "friction": 0.6})
    assert (sc.seed, sc.sensor_noise, sc.friction) == (7, True, 0.6)


# --------------------------------------------------------------------------- unknown keys
def _with(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """The contract example with ``value`` set at ``path`` (keys and list indexes)."""
    data = copy.deepcopy(_example())
    target = data
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "key"),
    [
        (("durations",), "scenario.durations"),
        (("commands", 1, "vz"), "commands[1].vz"),
        (("commands", 0, "linear_x"), "commands[0].linear_x"),
        (("gait_changes", 0, "duty"), "gait_changes[0].duty"),
        (("pushes", 0, "torque"), "pushes[0].torque"),
    ],
)
def test_unknown_key_is_named(path: tuple[Any, ...], key: str) -> None:
    with pytest.raises(ScenarioError, match=f"^{re.escape(key)}: unknown key"):
        parse_scenario(_with(path, 1.0))


# --------------------------------------------------------------------------- malformed values
def _bad_cases() -> list[tuple[str, dict[str, Any], str]]:
    ex = _example
    cases: list[tuple[str, dict[str, Any], str]] = [
        ("string duration", _with(("duration",), "12 s"), r"^duration: expected a number"),
        ("bool duration", _with(("duration",), True), r"^duration: expected a number"),
        ("nan duration", _with(("duration",), math.nan), r"^duration: must be finite"),
        ("inf duration", _with(("duration",), math.inf), r"^duration: must be finite"),
        ("zero duration", _with(("duration",), 0.0), r"^duration: must be > 0"),
        ("negative duration", _with(("duration",), -1.0), r"^duration: -1.0 is outside"),
        ("huge duration", _with(("duration",), 1e9), r"^duration: .* is outside"),
        ("bad gait", _with(("gait",), "gallop"), r"^gait: unknown gait 'gallop'"),
        ("nan vx", _with(("commands", 1, "vx"), math.nan), r"^commands\[1\]\.vx: must be finite"),
        ("vx beyond limit", _with(("commands", 1, "vx"), 2.5), r"^commands\[1\]\.vx: 2.5 is out"),
        ("wz beyond limit", _with(("commands", 0, "wz"), -3.1), r"^commands\[0\]\.wz: "),
        ("string vy", _with(("commands", 0, "vy"), "fast"), r"^commands\[0\]\.vy: expected a num"),
        ("negative t", _with(("commands", 0, "t"), -0.5), r"^commands\[0\]\.t: -0.5 is outside"),
        ("t beyond duration", _with(("commands", 1, "t"), 13.0), r"^commands\[1\]\.t: 13.0 is out"),
        ("missing t", _with(("commands", 1), {"vx": 0.5}), r"^commands\[1\]\.t: missing"),
        ("command not a mapping", _with(("commands", 1), [1.0, 0.5]), r"^commands\[1\]: expected"),
        ("commands not a list", _with(("commands",), {"t": 0.0}), r"^commands: expected a list"),
        ("empty gait change", _with(("gait_changes", 0), {"t": 6.0}), r"^gait_changes\[0\]: chan"),
        (
            "bad gait name in change",
            _with(("gait_changes", 0, "gait"), "hop"),
            r"^gait_changes\[0\]\.gait: unknown gait 'hop'",
        ),
        (
            "duty factor out of range",
            _with(("gait_changes", 0, "duty_factor"), 1.5),
            r"^gait_changes\[0\]\.duty_factor: 1.5 is outside",
        ),
        (
            "gait change t beyond duration",
            _with(("gait_changes", 0, "t"), 20.0),
            r"^gait_changes\[0\]\.t: ",
        ),
        ("force of 2", _with(("pushes", 0, "force"), [1.0, 2.0]), r"^pushes\[0\]\.force: expected"),
        ("force scalar", _with(("pushes", 0, "force"), 20.0), r"^pushes\[0\]\.force: expected"),
        (
            "force not numbers",
            _with(("pushes", 0, "force"), [0.0, "x", 0.0]),
            r"^pushes\[0\]\.force\[1\]: expected a number",
        ),
        (
            "force nan",
            _with(("pushes", 0, "force"), [0.0, 0.0, math.nan]),
            r"^pushes\[0\]\.force\[2\]: must be finite",
        ),
        (
            "force too big",
            _with(("pushes", 0, "force"), [1e4, 0.0, 0.0]),
            r"^pushes\[0\]\.force\[0\]: .* is outside",
        ),
        ("zero push duration", _with(("pushes", 0, "duration"), 0.0), r"^pushes\[0\]\.duration: "),
        (
            "missing push duration",
            {**ex(), "pushes": [{"t": 8.0, "force": [0.0, 20.0, 0.0]}]},
            r"^pushes\[0\]\.duration: missing",
        ),
        ("negative seed", _with(("seed",), -1), r"^seed: expected a non-negative integer"),
        ("float seed", _with(("seed",), 1.5), r"^seed: expected a non-negative integer"),
        ("string noise", _with(("sensor_noise",), "yes"), r"^sensor_noise: expected true or"),
        ("zero friction", _with(("friction",), 0.0), r"^friction: 0.0 is outside"),
        ("missing duration", {"gait": "trot"}, r"^scenario\.duration: missing"),
        ("not a mapping", [1, 2], r"^scenario: expected a mapping, got list"),
        ("empty file", None, r"^scenario: expected a mapping, got NoneType"),
    ]
    return cases


@pytest.mark.parametrize(("case", "data", "match"), _bad_cases(), ids=[c[0] for c in _bad_cases()])
def test_malformed_value_is_named(case: str, data: Any, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(data)


@pytest.mark.parametrize(
    ("section", "entries", "key"),
    [
        ("commands", [{"t": 2.0, "vx": 0.1}, {"t": 1.0, "vx": 0.2}], r"commands\[1\]\.t"),
        (
            "gait_changes",
            [
                {"t": 3.0, "step_period": 0.3},
                {"t": 4.0, "gait": "walk"},
                {"t": 3.5, "gait": "trot"},
            ],
            r"gait_changes\[2\]\.t",
        ),
        (
            "pushes",
            [
                {"t": 5.0, "force": [1, 0, 0], "duration": 0.1},
                {"t": 4.0, "force": [0, 1, 0], "duration": 0.1},
            ],
            r"pushes\[1\]\.t",
        ),
    ],
)
def test_unsorted_times_rejected(section: str, entries: list, key: str) -> None:
    with pytest.raises(ScenarioError, match=rf"^{key}: .* comes before the previous"):
        parse_scenario({"duration": 10.0, section: entries})


def test_equal_times_are_allowed() -> None:
    sc = parse_scenario(
        {"duration": 2.0, "commands": [{"t": 1.0, "vx": 0.1}, {"t": 1.0, "vx": 0.2}]}
    )
    assert sc.command_at(1.0).vx == 0.2


# --------------------------------------------------------------------------- held values
def test_left_out_command_values_are_held() -> None:
    sc = parse_scenario(
        {
            "duration": 5.0,
            "commands": [
                {"t": 0.0, "vx": 0.3, "wz": 0.5},
                {"t": 1.0, "vy": -0.2},
                {"t": 2.0, "wz": 0.0},
                {"t": 3.0},
            ],
        }
    )
    assert sc.commands == (
        CommandSetPoint(0.0, 0.3, 0.0, 0.5),
        CommandSetPoint(1.0, 0.3, -0.2, 0.5),
        CommandSetPoint(2.0, 0.3, -0.2, 0.0),
        CommandSetPoint(3.0, 0.3, -0.2, 0.0),
    )


def test_gait_change_keeps_only_given_parameters() -> None:
    sc = parse_scenario(
        {
            "duration": 5.0,
            "gait_changes": [
                {"t": 1.0, "gait": "walk", "step_period": 0.4},
                {"t": 2.0, "swing_height": 0.05, "crab_angle": -0.2},
            ],
        }
    )
    assert sc.gait_changes[0].parameters == {"gait": "walk", "step_period": 0.4}
    assert sc.gait_changes[1].parameters == {"swing_height": 0.05, "crab_angle": -0.2}


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0.0, CommandSetPoint(0.0, 0.0, 0.0, 0.0)),
        (0.49, CommandSetPoint(0.0, 0.0, 0.0, 0.0)),
        (0.5, CommandSetPoint(0.5, 0.2, 0.0, 0.0)),
        (1.99, CommandSetPoint(0.5, 0.2, 0.0, 0.0)),
        (2.0, CommandSetPoint(2.0, 0.2, 0.1, 0.0)),
        (100.0, CommandSetPoint(2.0, 0.2, 0.1, 0.0)),
    ],
)
def test_command_at(t: float, expected: CommandSetPoint) -> None:
    sc = parse_scenario(
        {"duration": 3.0, "commands": [{"t": 0.5, "vx": 0.2}, {"t": 2.0, "vy": 0.1}]}
    )
    assert sc.command_at(t) == expected


def test_command_at_without_commands_is_zero() -> None:
    assert parse_scenario({"duration": 1.0}).command_at(0.5) == CommandSetPoint(0.0, 0.0, 0.0, 0.0)


# --------------------------------------------------------------------------- files
def test_load_scenario_reads_a_file(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(CONTRACT_EXAMPLE)
    sc = load_scenario(path)
    assert sc == parse_scenario(_example())
    assert sc.source == str(path)


def test_load_scenario_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read scenario .*nope.yaml"):
        load_scenario(tmp_path / "nope.yaml")


def test_load_scenario_invalid_yaml(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("duration: [1.0\ncommands: {t: 0\n")
    with pytest.raises(ScenarioError, match="broken.yaml: not valid YAML"):
        load_scenario(path)


def test_load_scenario_names_the_key_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text("duration: 2.0\ncommands:\n  - {t: 0.0, vx: 0.1}\n  - {t: 1.0, vz: 0.1}\n")
    with pytest.raises(ScenarioError, match=r"commands\[1\]\.vz: unknown key"):
        load_scenario(path)


def test_repository_scenarios_parse() -> None:
    root = Path(__file__).resolve().parents[3] / "scenarios"
    files = sorted(root.glob("*.yaml"))
    assert files, f"no scenarios under {root}"
    for path in files:
        assert load_scenario(path).duration > 0


@pytest.mark.parametrize("alpha", [1.5708, -1.5708, 3.0, -math.pi])
def test_crab_angle_takes_what_the_gait_node_takes(alpha: float) -> None:
    # 1.5708 is how a user writes pi/2; the scenario's bound was +-pi/2 (1.570796...) and
    # refused it, while the gait node takes +-pi.
    sc = parse_scenario({"duration": 2.0, "gait_changes": [{"t": 1.0, "crab_angle": alpha}]})
    assert sc.gait_changes[0].parameters == {"crab_angle": alpha}


@pytest.mark.parametrize("beta", [0.01, 0.049, 1.0])
def test_duty_factor_takes_what_the_gait_node_takes(beta: float) -> None:
    # The scenario's bound was [0.05, 1] and refused small duty factors the node takes.
    GaitConfig(gait="trot", duty_factor=beta)  # the node's own check
    sc = parse_scenario({"duration": 2.0, "gait_changes": [{"t": 1.0, "duty_factor": beta}]})
    assert sc.gait_changes[0].parameters == {"duty_factor": beta}


@pytest.mark.parametrize("beta", [0.0, -0.1, 1.01])
def test_duty_factor_outside_the_node_range_names_the_key(beta: float) -> None:
    with pytest.raises(ValueError, match="duty_factor"):
        GaitConfig(gait="trot", duty_factor=beta)
    with pytest.raises(ScenarioError, match=r"gait_changes\[0\]\.duty_factor: .* is outside"):
        parse_scenario({"duration": 2.0, "gait_changes": [{"t": 1.0, "duty_factor": beta}]})


def test_crab_angle_past_pi_names_the_key() -> None:
    with pytest.raises(ScenarioError, match=r"gait_changes\[0\]\.crab_angle: 3\.2 is outside"):
        parse_scenario({"duration": 2.0, "gait_changes": [{"t": 1.0, "crab_angle": 3.2}]})
