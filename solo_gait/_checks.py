"""Input checks shared by the ``solo_gait`` modules: each raises ValueError naming the argument."""

from __future__ import annotations

import math

import numpy as np

_REAL_SCALARS = (int, float, np.integer, np.floating)  # bool is excluded separately


def _preview(value: object) -> str:
    """repr for an error message; the repr of a huge int can itself raise."""
    try:
        return repr(value)[:80]
    except ValueError:
        return f"<{type(value).__name__}>"


def finite_scalar(value: float, name: str) -> float:
    """``value`` as a float; ValueError naming ``name`` when it is not a finite real number.

    Accepts Python/numpy ints and floats and 0-d real arrays. Rejects text (``"0.3"`` is a
    config typo, not a number), bools (``True`` is not an angle) and ints beyond float range.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]  # the numpy scalar inside
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, _REAL_SCALARS):
        raise ValueError(f"{name} must be a real number, got {_preview(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ValueError(f"{name} must be finite, got an int too large for a float") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def finite_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a float array of ``shape``; ValueError naming ``name`` otherwise."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array of shape {shape}") from exc
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def finite_arrays(specs: tuple[tuple[object, tuple[int, ...], str], ...]) -> list[np.ndarray]:
    """``finite_array`` of each ``(value, shape, name)`` in ``specs``, with ONE finiteness test
    over all of them (a control tick checks several small arrays). On any failure it falls back
    to the per-argument checks, so the error raised, and the argument it names first, are those
    of calling ``finite_array`` on each in order."""
    try:
        arrays = [np.array(value, dtype=float) for value, _, _ in specs]
        if all(a.shape == spec[1] for a, spec in zip(arrays, specs, strict=True)) and (
            np.isfinite(np.concatenate(arrays, axis=None)).all()
        ):
            return arrays
    except Exception:  # whatever it was, the per-argument checks below report it
        pass
    return [finite_array(value, shape, name) for value, shape, name in specs]


def check_leg_index(value: int, name: str = "leg_index") -> int:
    """``value`` as a leg index 0..3 (FL FR HL HR); ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an int in 0..3, got {value!r}")
    if not 0 <= int(value) < 4:
        raise ValueError(f"{name} must be in 0..3, got {value}")
    return int(value)
