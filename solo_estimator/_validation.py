"""Shared boundary checks: shape and finiteness of input arrays, with the argument named."""

from __future__ import annotations

import math

import numpy as np


def as_finite_array(value: object, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of exactly ``shape``; ValueError naming ``name`` otherwise."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric with shape {shape}: {exc}") from exc
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or inf: {array}")
    return array


def as_finite_arrays(
    specs: tuple[tuple[object, str, tuple[int, ...]], ...],
) -> list[np.ndarray]:
    """``as_finite_array`` of each ``(value, name, shape)`` in ``specs``, with ONE finiteness
    test over all of them (the per-sample hot path checks seven arrays). On any failure it
    falls back to the per-argument checks, so the error raised, and which argument it names
    first, are those of calling ``as_finite_array`` in order."""
    try:
        arrays = [np.asarray(value, dtype=float) for value, _, _ in specs]
    except (TypeError, ValueError):
        arrays = None
    if (
        arrays is not None
        and all(a.shape == spec[2] for a, spec in zip(arrays, specs, strict=True))
        and np.isfinite(np.concatenate(arrays, axis=None)).all()
    ):
        return arrays
    return [as_finite_array(value, name, shape) for value, name, shape in specs]


def as_finite_float(value: object, name: str) -> float:
    """``value`` as a finite float; ValueError naming ``name`` otherwise."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number: {exc}") from exc
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number}")
    return number


def check_config_fields(config: object, positive: tuple[str, ...], nonneg: tuple[str, ...]) -> None:
    """Config validation: the named fields must be finite and > 0 (``positive``) or >= 0."""
    for name in positive:
        value = getattr(config, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    for name in nonneg:
        value = getattr(config, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
