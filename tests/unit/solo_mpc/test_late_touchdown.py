"""StanceController.airborne_feet: a foot the plan calls stance but still in the air (from the
estimate and the joints) is found; the threshold is validated."""

from __future__ import annotations

import numpy as np
import pytest

from solo_mpc.controller import StanceController, StanceControllerConfig
from solo_msgs_py.robot import STANDING_BASE_HEIGHT, STANDING_JOINT_POSITIONS

ALL_STANCE = np.ones(4, dtype=bool)
LATE = StanceControllerConfig().late_touchdown_height
UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def stance() -> StanceController:
    return StanceController()


def _airborne(stance, base_height, stance_mask=ALL_STANCE, joints=STANDING_JOINT_POSITIONS):
    base = np.array([0.0, 0.0, base_height])
    return stance.airborne_feet(joints, base, UPRIGHT, stance_mask)


def test_standing_feet_are_on_the_floor(stance):
    assert not _airborne(stance, STANDING_BASE_HEIGHT).any()


def test_feet_above_the_threshold_are_in_the_air(stance):
    assert _airborne(stance, STANDING_BASE_HEIGHT + LATE + 0.005).all()
    assert not _airborne(stance, STANDING_BASE_HEIGHT + LATE - 0.005).any()
    # Only legs the plan calls stance are judged: a swing foot is meant to be in the air.
    pair = np.array([True, False, False, True])
    lifted = _airborne(stance, STANDING_BASE_HEIGHT + LATE + 0.005, pair)
    assert lifted.tolist() == pair.tolist()


def test_one_leg_still_swinging_in(stance):
    q = STANDING_JOINT_POSITIONS.copy()
    q[7:9] = [-1.2, 2.2]  # HL folded up: its foot several cm above the floor
    assert _airborne(stance, STANDING_BASE_HEIGHT, joints=q).tolist() == [
        False, False, True, False,
    ]  # fmt: skip


def test_an_infinite_threshold_turns_it_off():
    off = StanceController(StanceControllerConfig(late_touchdown_height=np.inf))
    assert not _airborne(off, STANDING_BASE_HEIGHT + 0.1).any()


@pytest.mark.parametrize("value", [0.0, -0.01, True, "0.015"])
def test_bad_threshold_is_named(value):
    with pytest.raises(ValueError, match="late_touchdown_height"):
        StanceControllerConfig(late_touchdown_height=value)
