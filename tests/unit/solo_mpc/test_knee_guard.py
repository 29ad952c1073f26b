"""The knee branch guard: bent knees untouched, nearly straight or flipped ones pushed back."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solo_mpc.knee_guard import KNEE_SIDE, KNEES, KneeGuardConfig, guard_knee_branch
from solo_msgs_py.robot import N_JOINTS, STANDING_JOINT_POSITIONS, TORQUE_LIMIT_NM

CONFIG = KneeGuardConfig()  # 0.5 rad, 5 Nm/rad


def test_the_standing_branch_is_front_knees_negative_hind_positive():
    assert KNEES.tolist() == [2, 5, 8, 11]
    assert KNEE_SIDE.tolist() == [-1.0, -1.0, 1.0, 1.0]


def test_bent_knees_keep_their_torques_exactly():
    rng = np.random.default_rng(1)
    tau = rng.uniform(-TORQUE_LIMIT_NM, TORQUE_LIMIT_NM, N_JOINTS)
    q = STANDING_JOINT_POSITIONS.copy()
    q[KNEES] = KNEE_SIDE * rng.uniform(0.51, 2.5, 4)  # trots bend them by 1.2 rad or more
    assert np.array_equal(guard_knee_branch(tau, q, CONFIG), tau)


def test_a_straightening_knee_is_pushed_back_to_its_side():
    tau, q = np.zeros(N_JOINTS), STANDING_JOINT_POSITIONS.copy()
    q[8], tau[8] = 0.1, -2.0  # hind knee nearly straight, extended further by stance torque
    q[2], tau[2] = 0.3, 0.0  # front knee flipped to the wrong side (front bends negative)
    out = guard_knee_branch(tau, q, CONFIG)
    assert out[8] == pytest.approx(5.0 * (0.5 - 0.1))
    assert out[2] == pytest.approx(-5.0 * (0.5 + 0.3))
    np.testing.assert_array_equal(np.delete(out, [2, 8]), 0.0)


def test_a_stronger_push_of_the_controller_is_kept_and_zero_turns_it_off():
    tau, q = np.zeros(N_JOINTS), STANDING_JOINT_POSITIONS.copy()
    q[11], tau[11] = 0.4, 2.5  # already bending it back harder than 5 * 0.1
    assert guard_knee_branch(tau, q, CONFIG)[11] == 2.5
    q[5], tau[5] = 0.5, 1.0
    off = KneeGuardConfig(min_bend=0.0)
    np.testing.assert_array_equal(guard_knee_branch(tau, q, off), tau)


angle = st.floats(-3.0, 3.0, allow_nan=False)
torque = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(torque, min_size=N_JOINTS, max_size=N_JOINTS),
       st.lists(angle, min_size=N_JOINTS, max_size=N_JOINTS))  # fmt: skip
def test_only_knees_change_and_never_away_from_their_side(tau, q):
    tau, q = np.array(tau), np.array(q)
    out = guard_knee_branch(tau, q, CONFIG)
    others = np.setdiff1d(np.arange(N_JOINTS), KNEES)
    np.testing.assert_array_equal(out[others], tau[others])
    short = CONFIG.min_bend - q[KNEES] * KNEE_SIDE
    low = short > 0
    assert np.all(out[KNEES][low] * KNEE_SIDE[low] >= CONFIG.stiffness * short[low] - 1e-12)
    np.testing.assert_array_equal(out[KNEES][~low], tau[KNEES][~low])


@pytest.mark.parametrize(
    "tau, q",
    [
        (np.zeros(N_JOINTS), np.zeros(13)),
        (np.zeros((2, 6)), np.zeros(N_JOINTS)),
        (np.zeros(N_JOINTS), np.full(N_JOINTS, np.nan)),
        (np.full(N_JOINTS, -np.inf), np.zeros(N_JOINTS)),
    ],
)
def test_bad_arrays_are_named(tau, q):
    with pytest.raises(ValueError, match="joint_positions"):
        guard_knee_branch(tau, q, CONFIG)


@pytest.mark.parametrize(
    "field, value",
    [("min_bend", -0.1), ("min_bend", np.nan), ("min_bend", True), ("stiffness", np.inf),
     ("stiffness", -1.0), ("stiffness", "5")],
)  # fmt: skip
def test_config_is_validated(field, value):
    with pytest.raises(ValueError, match=field):
        KneeGuardConfig(**{field: value})
