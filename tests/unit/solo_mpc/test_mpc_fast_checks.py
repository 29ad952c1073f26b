"""The per-tick fast paths of solo_mpc equal the named checks and scipy.

- ``quat_xyzw_to_matrix`` is scipy's ``Rotation.from_quat(q).as_matrix()`` bit for bit;
- the combined input tests of ``StanceController.update`` and ``ConvexMpc.solve`` accept only
  what the one-by-one checks accept, with identical arrays.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solo_mpc.controller import StanceController
from solo_mpc.convex_mpc import ConvexMpc, MpcConfig
from solo_msgs_py.robot import STANDING_BASE_HEIGHT, STANDING_JOINT_POSITIONS
from solo_msgs_py.rotations import quat_xyzw_to_matrix

K = MpcConfig().horizon_steps
# Entries that probe the bounds: zeros, non-finite, on and just beyond the MPC's bounds.
SPECIAL = (0.0, -0.0, math.nan, math.inf, -math.inf, 1e5, 1e5 * (1 + 1e-15), 100.0, 5.0, 2.0,
           1.7976931348623157e308)  # fmt: skip


def test_quaternion_matrix_is_scipys_bit_for_bit():
    rng = np.random.default_rng(0)
    for n in range(2000):
        quat = rng.normal(size=4) * rng.uniform(0.01, 3.0)
        if n % 2:
            quat /= np.linalg.norm(quat)
        np.testing.assert_array_equal(
            quat_xyzw_to_matrix(quat), Rotation.from_quat(quat).as_matrix()
        )


def _maybe_special(rng: np.random.Generator, values: np.ndarray) -> np.ndarray:
    values = values.copy()
    if rng.random() < 0.3:
        values.flat[rng.integers(values.size)] = SPECIAL[rng.integers(len(SPECIAL))]
    return values


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    return a == b


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # overflow in the probes' own sums
def test_update_fast_check_agrees_with_the_named_checks():
    controller = StanceController()
    rng = np.random.default_rng(1)
    accepted = 0
    for n in range(3000):
        base = np.array([0.0, 0.0, STANDING_BASE_HEIGHT])
        base = base + _maybe_special(rng, rng.normal(scale=0.1, size=3))
        args = (
            0.002 * n if n % 13 else float(rng.choice([math.nan, math.inf, 0.1])),
            base,
            _maybe_special(rng, rng.normal(size=4)),
            _maybe_special(rng, rng.normal(scale=0.5, size=3)),
            _maybe_special(rng, rng.normal(scale=0.5, size=3)),
            _maybe_special(rng, STANDING_JOINT_POSITIONS + rng.normal(scale=0.1, size=12)),
            rng.random((K, 4)) < 0.5,
            base + _maybe_special(rng, rng.normal(scale=0.3, size=(4, 3))),
            _maybe_special(rng, rng.normal(scale=0.5, size=3)),
            0.24 if n % 17 else float(rng.choice([0.0, math.nan, 2e5])),
        )
        fast = controller._update_inputs_fast(*args)
        try:
            slow = controller._update_inputs(*args)
        except ValueError:
            slow = None
        if fast is not None:
            accepted += 1
            assert slow is not None
            assert all(_same(a, b) for a, b in zip(fast, slow, strict=True))
    assert accepted > 300  # the common case was exercised


def test_solve_fast_check_agrees_with_the_named_checks():
    mpc = ConvexMpc()
    rng = np.random.default_rng(2)
    accepted = 0
    for _ in range(3000):
        args = (
            _maybe_special(rng, rng.normal(size=12)),
            _maybe_special(rng, rng.normal(size=(K, 12))),
            _maybe_special(rng, rng.normal(scale=3.0, size=(K, 4, 3))),
            rng.random((K, 4)) < 0.5,
        )
        fast = mpc._solve_inputs_fast(*args)
        try:
            slow = mpc._solve_inputs(*args)
        except ValueError:
            slow = None
        if fast is not None:
            accepted += 1
            assert slow is not None
            assert all(_same(a, b) for a, b in zip(fast, slow, strict=True))
    assert accepted > 300
