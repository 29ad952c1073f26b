"""Full ``ros2msg`` message definitions, built from the installed ``.msg`` files.

A rosbag2 MCAP stores, per schema, the message's own definition followed by every type it uses,
each behind a separator line and ``MSG: pkg/Name`` (the format ``mcap-ros2-support`` and
``rosbags`` parse). The ``.msg`` files ship in the venv under ``share/<pkg>/msg/`` (SOLO12_FACTS).
"""

from __future__ import annotations

import functools
import importlib
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)
_FIELD_RE = re.compile(r"^\s*([A-Za-z0-9_/]+)(\[[^\]]*\])?\s+[A-Za-z0-9_]+")


def share_dirs() -> list[Path]:
    """Folders that may hold ``<pkg>/msg/*.msg``: sys.prefix, then AMENT_PREFIX_PATH."""

    dirs = [Path(sys.prefix) / "share"]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share")
    return dirs


def _split_type(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Name`` or ``pkg/Name`` -> (pkg, Name)."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a message type name: {type_name!r}")


@functools.cache
def msg_text(type_name: str) -> str:
    """Text of the ``.msg`` file of ``type_name``; ``FileNotFoundError`` naming it."""
    pkg, name = _split_type(type_name)
    for share in share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise FileNotFoundError(f"no .msg file for {pkg}/msg/{name} under {share_dirs()}")


def _dependencies(pkg: str, text: str) -> list[str]:
    deps: list[str] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line:  # blank, or a constant (``uint8 FOO=1``) of a primitive type
            continue
        m = _FIELD_RE.match(line)
        if not m:
            continue
        ftype = m.group(1)
        base = ftype.split("<=")[0]
        if base in PRIMITIVES:
            continue
        if base == "Header":
            deps.append("std_msgs/Header")
        elif "/" in base:
            deps.append(base)
        else:
            deps.append(f"{pkg}/{base}")
    return deps


@functools.cache
def full_definition(type_name: str) -> str:
    """The definition of ``type_name`` with all its nested types, rosbag2 style."""
    pkg, name = _split_type(type_name)
    root = msg_text(type_name)
    seen: list[str] = []
    stack = list(reversed(_dependencies(pkg, root)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.append(dep)
        dep_pkg, _ = _split_type(dep)
        stack.extend(reversed(_dependencies(dep_pkg, msg_text(dep))))
    parts = [root.rstrip("\n")]
    for dep in seen:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{msg_text(dep).rstrip()}")
    return "\n".join(parts) + "\n"


def message_class(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Name`` (``rosidl_runtime_py`` has no wheel)."""
    pkg, name = _split_type(type_name)
    module = importlib.import_module(f"{pkg}.msg")
    try:
        return getattr(module, name)
    except AttributeError as exc:
        raise ValueError(f"unknown message type {type_name!r}") from exc


def type_name_of(msg_class: type) -> str:
    """``pkg/msg/Name`` of a message class."""
    module = msg_class.__module__.split(".")[0]
    return f"{module}/msg/{msg_class.__name__}"
