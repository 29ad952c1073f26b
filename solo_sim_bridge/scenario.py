"""Scenario files: what happens in a run (CONTRACT.md).

.. code-block:: yaml

    duration: 12.0              # s of sim time
    gait: trot                  # initial gait template
    commands:                   # cmd_vel set points, held until the next entry
      - {t: 0.0, vx: 0.0, vy: 0.0, wz: 0.0}
      - {t: 1.0, vx: 0.5}
    gait_changes:               # gait parameter changes at sim time t
      - {t: 6.0, duty_factor: 0.7}
    pushes:                     # external force on the base, world frame
      - {t: 8.0, force: [0.0, 20.0, 0.0], duration: 0.1}

Keys left out mean "none" or "unchanged". An unknown key or a malformed value raises
:class:`ScenarioError` naming the key (``commands[1].vz``) before anything starts. Besides the
contract keys, this project reads ``seed`` (int, sensor-noise seed), ``sensor_noise`` (bool) and
``friction`` (floor friction coefficient).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from solo_gait.generator import GAIT_TEMPLATES
from solo_gait.scheduler import MAX_CRAB_ANGLE, MAX_STEP_PERIOD, MAX_SWING_HEIGHT, MIN_STEP_PERIOD

GAIT_PARAMETERS = ("gait", "duty_factor", "crab_angle", "step_period", "swing_height")
MAX_DURATION = 3600.0  # s of sim time
MAX_PUSH_FORCE = 500.0  # N: beyond this a push is a typo, not an experiment
COMMAND_LIMITS = {"vx": 2.0, "vy": 1.0, "wz": 3.0}  # m/s, m/s, rad/s


class ScenarioError(ValueError):
    """A scenario file that cannot be played; the message names the key."""


@dataclass(frozen=True)
class CommandSetPoint:
    """``cmd_vel`` from sim time ``t`` [s] on: vx, vy [m/s] heading frame, wz [rad/s]."""

    t: float
    vx: float
    vy: float
    wz: float


@dataclass(frozen=True)
class GaitChange:
    """Gait parameters set at sim time ``t`` [s]; only the given ones change."""

    t: float
    parameters: dict[str, Any]


@dataclass(frozen=True)
class Push:
    """External force ``force`` (3,) [N, world frame] on the base from ``t`` for ``duration`` s."""

    t: float
    force: tuple[float, float, float]
    duration: float


@dataclass(frozen=True)
class Scenario:
    duration: float
    gait: str = "stand"
    commands: tuple[CommandSetPoint, ...] = ()
    gait_changes: tuple[GaitChange, ...] = ()
    pushes: tuple[Push, ...] = ()
    seed: int = 0
    sensor_noise: bool = False
    friction: float = 1.0
    source: str = field(default="<memory>", compare=False)

    def command_at(self, t: float) -> CommandSetPoint:
        """The set point in force at sim time ``t`` (zero before the first entry)."""
        current = CommandSetPoint(0.0, 0.0, 0.0, 0.0)
        for c in self.commands:
            if c.t <= t + 1e-12:
                current = c
        return current


def _number(value: Any, key: str, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{key}: expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:  # a YAML integer written out in more digits than a float holds
        raise ScenarioError(f"{key}: integer too large for a float") from None
    if not math.isfinite(value):
        raise ScenarioError(f"{key}: must be finite, got {value}")
    if not lo <= value <= hi:
        raise ScenarioError(f"{key}: {value} is outside [{lo}, {hi}]")
    return value


def _mapping(value: Any, key: str, allowed: tuple[str, ...], required: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise ScenarioError(f"{key}: expected a mapping, got {type(value).__name__}")
    for k in value:
        if k not in allowed:
            raise ScenarioError(f"{key}.{k}: unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in value:
            raise ScenarioError(f"{key}.{k}: missing")
    return value


def _list(value: Any, key: str) -> list:
    if value is None:
        return []
    if not isinstance(value, list):
        raise ScenarioError(f"{key}: expected a list, got {type(value).__name__}")
    return value


def _sorted_times(items: list, key: str) -> None:
    times = [item.t for item in items]
    for i in range(1, len(times)):
        if times[i] < times[i - 1]:
            raise ScenarioError(
                f"{key}[{i}].t: {times[i]} comes before the previous {times[i - 1]}"
            )


def validate_gait_parameter(name: str, value: Any, key: str) -> Any:
    """Check one gait parameter's type and range (the gait node checks again, fully)."""
    if name == "gait":
        if value not in GAIT_TEMPLATES:
            raise ScenarioError(
                f"{key}: unknown gait {value!r} (known: {', '.join(GAIT_TEMPLATES)})"
            )
        return value
    # The gait node's own ranges (solo_gait.scheduler.GaitConfig), so that a scenario refuses
    # nothing the node would take: crab angles to +-pi (walking backward), and a crab angle of
    # 1.5708 for pi/2, which a +-pi/2 bound refused.
    if name == "duty_factor":  # (0, 1], as the node's: a half-open range _number cannot say
        beta = _number(value, key, 0.0, 1.0)
        if beta <= 0.0:
            raise ScenarioError(f"{key}: {beta} is outside (0, 1]")
        return beta
    limits = {
        "crab_angle": (-MAX_CRAB_ANGLE, MAX_CRAB_ANGLE),
        "step_period": (MIN_STEP_PERIOD, MAX_STEP_PERIOD),
        "swing_height": (0.0, MAX_SWING_HEIGHT),
    }
    lo, hi = limits[name]
    return _number(value, key, lo, hi)


def parse_scenario(data: Any, source: str = "<memory>") -> Scenario:
    """A :class:`Scenario` from the YAML's parsed content; :class:`ScenarioError` if malformed."""
    top = _mapping(
        data,
        "scenario",
        (
            "duration",
            "gait",
            "commands",
            "gait_changes",
            "pushes",
            "seed",
            "sensor_noise",
            "friction",
        ),
        ("duration",),
    )
    duration = _number(top["duration"], "duration", 0.0, MAX_DURATION)
    if duration <= 0:
        raise ScenarioError("duration: must be > 0")
    gait = validate_gait_parameter("gait", top.get("gait", "stand"), "gait")

    commands: list[CommandSetPoint] = []
    held = {"vx": 0.0, "vy": 0.0, "wz": 0.0}
    for i, raw in enumerate(_list(top.get("commands"), "commands")):
        key = f"commands[{i}]"
        entry = _mapping(raw, key, ("t", "vx", "vy", "wz"), ("t",))
        t = _number(entry["t"], f"{key}.t", 0.0, duration)
        for axis, limit in COMMAND_LIMITS.items():
            if axis in entry:
                held[axis] = _number(entry[axis], f"{key}.{axis}", -limit, limit)
        commands.append(CommandSetPoint(t, held["vx"], held["vy"], held["wz"]))
    _sorted_times(commands, "commands")

    changes: list[GaitChange] = []
    for i, raw in enumerate(_list(top.get("gait_changes"), "gait_changes")):
        key = f"gait_changes[{i}]"
        entry = _mapping(raw, key, ("t",) + GAIT_PARAMETERS, ("t",))
        t = _number(entry["t"], f"{key}.t", 0.0, duration)
        params = {
            name: validate_gait_parameter(name, entry[name], f"{key}.{name}")
            for name in GAIT_PARAMETERS
            if name in entry
        }
        if not params:
            raise ScenarioError(
                f"{key}: changes nothing (give one of {', '.join(GAIT_PARAMETERS)})"
            )
        changes.append(GaitChange(t, params))
    _sorted_times(changes, "gait_changes")

    pushes: list[Push] = []
    for i, raw in enumerate(_list(top.get("pushes"), "pushes")):
        key = f"pushes[{i}]"
        entry = _mapping(raw, key, ("t", "force", "duration"), ("t", "force", "duration"))
        t = _number(entry["t"], f"{key}.t", 0.0, duration)
        force = entry["force"]
        if not isinstance(force, list) or len(force) != 3:
            raise ScenarioError(f"{key}.force: expected a list of 3 numbers [N], got {force!r}")
        fvec = tuple(
            _number(f, f"{key}.force[{j}]", -MAX_PUSH_FORCE, MAX_PUSH_FORCE)
            for j, f in enumerate(force)
        )
        push_duration = _number(entry["duration"], f"{key}.duration", 0.0, duration)
        if push_duration <= 0:
            raise ScenarioError(f"{key}.duration: must be > 0")
        pushes.append(Push(t, fvec, push_duration))  # type: ignore[arg-type]
    _sorted_times(pushes, "pushes")

    seed = top.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"seed: expected a non-negative integer, got {seed!r}")
    noise = top.get("sensor_noise", False)
    if not isinstance(noise, bool):
        raise ScenarioError(f"sensor_noise: expected true or false, got {noise!r}")
    friction = _number(top.get("friction", 1.0), "friction", 0.05, 5.0)
    return Scenario(
        duration=duration,
        gait=gait,
        commands=tuple(commands),
        gait_changes=tuple(changes),
        pushes=tuple(pushes),
        seed=seed,
        sensor_noise=noise,
        friction=friction,
        source=source,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file; :class:`ScenarioError` names the problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc.strerror}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from exc
    return parse_scenario(data, source=str(path))
