"""One ROS parameter per field of a package's frozen config dataclass (house style).

Nodes call :func:`declare_config` with their config class; the YAML files in the standard
``/**: ros__parameters:`` form then set any field by name, and a bad value fails the dataclass'
own ``__post_init__`` validation with a message naming the field.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor

T = TypeVar("T")


def _to_ros(value: Any) -> Any:
    if isinstance(value, tuple):
        return [float(v) for v in value]
    return value


def declare_config(
    node: Any,
    config_cls: type[T],
    defaults: T | None = None,
    prefix: str = "",
    skip: tuple[str, ...] = (),
) -> T:
    """Declare ``prefix + field`` parameters for every field and build the config from them.

    ``skip``: fields that get no parameter and keep their value from ``defaults`` (fields that
    are not plain values, e.g. a nested config or an optional empty tuple)."""
    base = defaults if defaults is not None else config_cls()
    values: dict[str, Any] = {}
    for f in dataclasses.fields(config_cls):  # type: ignore[arg-type]
        if not f.init:
            continue
        if f.name in skip:
            values[f.name] = getattr(base, f.name)
            continue
        default = getattr(base, f.name)
        doc = f.metadata.get("doc", "") if f.metadata else ""
        name = prefix + f.name
        if not node.has_parameter(name):
            node.declare_parameter(name, _to_ros(default), ParameterDescriptor(description=doc))
        value = node.get_parameter(name).value
        if isinstance(default, tuple):
            value = tuple(float(v) for v in value)
        elif isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        values[f.name] = value
    return config_cls(**values)  # type: ignore[call-arg]
