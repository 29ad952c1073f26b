"""One ROS parameter per field of a package's frozen config dataclass (house style).

Nodes call :func:`declare_config` with their config class; the YAML files in the standard
``/**: ros__parameters:`` form then set any field by name, and a bad value fails the dataclass'
own ``__post_init__`` validation with a message naming the field.

Under ``solo-launch`` a name the node does not declare (a typo) fails too:
:func:`reject_undeclared_parameters`, since rclpy itself keeps an undeclared override without a
word. The launcher writes a section per node, so every override it passes is meant for that
node; it sets :data:`STRICT_PARAMETERS_VARIABLE` for its node processes, which then check once
their nodes are built. A node started on its own keeps ROS semantics, where one params file with
a ``/**`` section may carry parameters for several nodes and each ignores the others'.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import os
import re
from collections.abc import Mapping
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException

T = TypeVar("T")

# The exit code (sysexits' EX_CONFIG) of a node process whose parameters were rejected at
# start-up: the launcher's supervisor does not restart it, since it would fail the same way.
CONFIG_ERROR_EXIT = 78
# How a node process logs a parameter value its node refused while being built (a range check,
# a wrong type): the launcher quotes what follows in its status line.
CONFIG_ERROR_MARK = "refused its parameters:"
# What a node's constructor raises for a parameter value it refuses: its own range checks
# (ValueError) and rclpy's (a value of the wrong type, ...).
REFUSED_PARAMETER_ERRORS: tuple[type[Exception], ...] = (ValueError, ParameterException)
# Set to 1 by solo-launch for its node processes: reject parameters a node does not declare.
STRICT_PARAMETERS_VARIABLE = "SOLO_STRICT_PARAMETERS"


def strict_parameters(env: Mapping[str, str] | None = None) -> bool:
    """True when this process must reject undeclared parameters (see the module docstring)."""
    env = os.environ if env is None else env
    return env.get(STRICT_PARAMETERS_VARIABLE, "").strip().lower() in ("1", "true", "yes")


# A dataclass field line, with its trailing comment if it has one: ``name: type = default  # c``.
_FIELD_LINE = re.compile(r"^\s+(\w+)\s*:[^=#]*=[^#]*(?:#\s*(.*?))?\s*$")
_COMMENT_LINE = re.compile(r"^\s+#\s?(.*?)\s*$")
_FIRST_SENTENCE = re.compile(r"(?<=\.)\s+(?=[A-Z])")


@functools.cache
def field_comments(config_cls: type) -> dict[str, str]:
    """The comment of each field of a config dataclass, by field name (units and meaning, as
    the house style writes them): its trailing comment, else the first sentence of the
    comment lines right above it, read from the class source; {} if there is none."""
    try:
        lines = inspect.getsource(config_cls).splitlines()
    except (OSError, TypeError):
        return {}
    names = {f.name for f in dataclasses.fields(config_cls)}
    comments: dict[str, str] = {}
    above: list[str] = []
    for line in lines:
        if (comment := _COMMENT_LINE.match(line)) is not None:
            above.append(comment.group(1))
            continue
        field = _FIELD_LINE.match(line)
        if field is not None and field.group(1) in names and field.group(1) not in comments:
            # A comment block above says more than a line; its first sentence names the field.
            text = field.group(2) or _FIRST_SENTENCE.split(" ".join(above), maxsplit=1)[0]
            if text:
                comments[field.group(1)] = text
        above = []
    return comments


def described(text: str) -> ParameterDescriptor:
    """A descriptor with just a description, for a parameter declared by hand."""
    return ParameterDescriptor(description=text)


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
    comments = field_comments(config_cls)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(config_cls):  # type: ignore[arg-type]
        if not f.init:
            continue
        if f.name in skip:
            values[f.name] = getattr(base, f.name)
            continue
        default = getattr(base, f.name)
        doc = (f.metadata.get("doc", "") if f.metadata else "") or comments.get(f.name, "")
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


def undeclared_parameters(node: Any) -> list[str]:
    """The names of the parameter overrides ``node`` was given (``parameter_overrides``,
    ``--ros-args -p`` or a params file) but never declared, sorted."""
    # rclpy has no public accessor for the overrides; Node keeps them in this attribute.
    overrides = getattr(node, "_parameter_overrides", {})
    return sorted(name for name in overrides if not node.has_parameter(name))


def reject_undeclared_parameters(node: Any) -> None:
    """``ValueError`` naming every parameter ``node`` was given but does not have, with the
    closest declared names: a misspelt ``--params`` entry would otherwise change nothing and
    say nothing."""
    unknown = undeclared_parameters(node)
    if not unknown:
        return
    declared = sorted(node.get_parameters_by_prefix(""))
    hints, unmatched = [], False
    for name in unknown:
        close = difflib.get_close_matches(name, declared, n=3)
        unmatched |= not close
        hints.append(f"{name!r}" + (f" (did you mean {', '.join(close)}?)" if close else ""))
    message = (
        f"node {node.get_name()}: unknown parameter{'s' if len(unknown) > 1 else ''} "
        + ", ".join(hints)
    )
    if unmatched:
        message += f"; it has: {', '.join(declared)}"
    raise ValueError(message)
