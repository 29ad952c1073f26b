"""BridgeConfig: typed defaults, derived values, and validation that names the field."""

from __future__ import annotations

import dataclasses
import math

import pytest

from solo_sim_bridge.config import BridgeConfig


def test_defaults() -> None:
    cfg = BridgeConfig()
    assert cfg.mode == "lockstep"
    assert cfg.substeps == 2
    assert cfg.control_period_ns == 2_000_000
    assert cfg.expected_node_names == ()


@pytest.mark.parametrize(
    ("control_period", "physics_dt", "substeps", "period_ns"),
    [(0.002, 0.001, 2, 2_000_000), (0.001, 0.001, 1, 1_000_000), (0.005, 0.0005, 10, 5_000_000)],
)
def test_substeps(control_period: float, physics_dt: float, substeps: int, period_ns: int) -> None:
    cfg = BridgeConfig(control_period=control_period, physics_dt=physics_dt)
    assert cfg.substeps == substeps
    assert cfg.control_period_ns == period_ns


@pytest.mark.parametrize(
    ("text", "names"),
    [
        ("stance_controller,recorder", ("stance_controller", "recorder")),
        (" a , ,b ,", ("a", "b")),
        ("", ()),
    ],
)
def test_expected_node_names(text: str, names: tuple[str, ...]) -> None:
    assert BridgeConfig(expected_nodes=text).expected_node_names == names


@pytest.mark.parametrize(
    "field",
    [
        "control_period",
        "physics_dt",
        "lockstep_timeout",
        "startup_timeout",
        "watchdog_timeout",
        "friction",
        "fall_tilt",
    ],
)
@pytest.mark.parametrize("value", [0.0, -0.1, math.nan, math.inf, "1"])
def test_positive_fields(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=f"^{field} must be a finite number > 0"):
        BridgeConfig(**{field: value})


@pytest.mark.parametrize("field", ["watchdog_damping", "duration", "fall_height"])
@pytest.mark.parametrize("value", [-1e-3, math.nan, math.inf, None])
def test_non_negative_fields(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=f"^{field} must be a finite number >= 0"):
        BridgeConfig(**{field: value})


@pytest.mark.parametrize("field", ["watchdog_damping", "duration", "fall_height"])
def test_non_negative_fields_accept_zero(field: str) -> None:
    assert getattr(BridgeConfig(**{field: 0.0}), field) == 0.0


@pytest.mark.parametrize("mode", ["", "LOCKSTEP", "sim", None])
def test_bad_mode(mode: object) -> None:
    with pytest.raises(ValueError, match="^mode must be one of"):
        BridgeConfig(mode=mode)


@pytest.mark.parametrize(("control_period", "physics_dt"), [(0.0025, 0.001), (0.0005, 0.001)])
def test_control_period_must_be_whole_multiple(control_period: float, physics_dt: float) -> None:
    with pytest.raises(ValueError, match="^control_period .* whole multiple of physics_dt"):
        BridgeConfig(control_period=control_period, physics_dt=physics_dt)


def test_negative_seed() -> None:
    with pytest.raises(ValueError, match="^seed must be >= 0"):
        BridgeConfig(seed=-1)


def test_frozen() -> None:
    cfg = BridgeConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.mode = "realtime"  # type: ignore[misc]


@pytest.mark.parametrize("delay", [-1, 51, 1.5, True, "2"])
def test_command_delay_ticks_must_be_a_small_integer(delay: object) -> None:
    with pytest.raises(ValueError, match="command_delay_ticks"):
        BridgeConfig(command_delay_ticks=delay)


@pytest.mark.parametrize("warmup", [-0.1, 11.0, True, "0.5", float("nan")])
def test_realtime_warmup_must_be_a_short_duration(warmup: object) -> None:
    with pytest.raises(ValueError, match="realtime_warmup"):
        BridgeConfig(realtime_warmup=warmup)


def test_realtime_warmup_may_be_off() -> None:
    assert BridgeConfig(realtime_warmup=0.0).realtime_warmup == 0.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("late_command_fraction", -0.1),
        ("late_command_fraction", 1.5),
        ("late_command_fraction", float("nan")),
        ("late_command_fraction", True),
        ("late_command_fraction", "0.2"),
        ("late_command_max_ticks", 0),
        ("late_command_max_ticks", 51),
        ("late_command_max_ticks", 2.0),
        ("late_command_max_ticks", False),
    ],
)
def test_late_command_options_are_validated_by_name(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        BridgeConfig(**{field: value})


def test_late_command_defaults_are_off() -> None:
    config = BridgeConfig(late_command_fraction=1.0, late_command_max_ticks=50)
    assert (config.late_command_fraction, config.late_command_max_ticks) == (1.0, 50)
    assert BridgeConfig().late_command_fraction == 0.0


@pytest.mark.parametrize("arrival", [-0.001, 0.002, 0.0015, True, "0.001", float("nan")])
def test_command_arrival_must_be_whole_physics_steps_inside_the_tick(arrival: object) -> None:
    with pytest.raises(ValueError, match="command_arrival_s"):
        BridgeConfig(command_arrival_s=arrival)


def test_command_arrival_in_physics_steps() -> None:
    assert BridgeConfig().arrival_steps == 0
    assert BridgeConfig(control_period=0.006, command_arrival_s=0.005).arrival_steps == 5
