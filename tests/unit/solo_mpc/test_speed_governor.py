"""The joint speed governor: slow joints untouched, fast ones only braked, bad input named."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solo_mpc.speed_governor import SpeedGovernorConfig, govern_joint_speeds
from solo_msgs_py.robot import N_JOINTS, TORQUE_LIMIT_NM

CONFIG = SpeedGovernorConfig()  # 40 rad/s, 0.05 Nm s/rad


def test_joints_below_the_limit_keep_their_torques_exactly():
    rng = np.random.default_rng(0)
    tau = rng.uniform(-TORQUE_LIMIT_NM, TORQUE_LIMIT_NM, N_JOINTS)
    dq = rng.uniform(-39.9, 39.9, N_JOINTS)  # a 1.5 m/s trot peaks at 28 rad/s
    out = govern_joint_speeds(tau, dq, CONFIG)
    assert np.array_equal(out, tau)
    assert out is not tau


def test_a_fast_joint_is_braked_instead_of_pushed():
    tau, dq = np.zeros(N_JOINTS), np.zeros(N_JOINTS)
    tau[2], dq[2] = 2.7, 90.0  # a knee whipping forward under full torque forward
    tau[5], dq[5] = 0.5, -60.0  # backward, pushed back
    out = govern_joint_speeds(tau, dq, CONFIG)
    assert out[2] == pytest.approx(-0.05 * (90.0 - 40.0))
    assert out[5] == pytest.approx(+0.05 * (60.0 - 40.0))
    np.testing.assert_array_equal(np.delete(out, [2, 5]), 0.0)


def test_stronger_braking_of_the_controller_is_kept():
    tau, dq = np.zeros(N_JOINTS), np.zeros(N_JOINTS)
    tau[0], dq[0] = -2.0, 50.0  # already braking harder than 0.05 * 10 = 0.5 Nm
    assert govern_joint_speeds(tau, dq, CONFIG)[0] == -2.0


def test_an_infinite_limit_turns_it_off():
    tau, dq = np.ones(N_JOINTS), np.full(N_JOINTS, 500.0)
    off = SpeedGovernorConfig(speed_limit=np.inf)
    np.testing.assert_array_equal(govern_joint_speeds(tau, dq, off), tau)


finite = st.floats(-200.0, 200.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=N_JOINTS, max_size=N_JOINTS),
       st.lists(finite, min_size=N_JOINTS, max_size=N_JOINTS))  # fmt: skip
def test_no_fast_joint_is_ever_sped_up(tau, dq):
    tau, dq = np.array(tau), np.array(dq)
    out = govern_joint_speeds(tau, dq, CONFIG)
    fast = np.abs(dq) > CONFIG.speed_limit
    np.testing.assert_array_equal(out[~fast], tau[~fast])
    over = np.abs(dq[fast]) - CONFIG.speed_limit
    assert np.all(out[fast] * np.sign(dq[fast]) <= -CONFIG.damping * over + 1e-12)


@pytest.mark.parametrize(
    "tau, dq",
    [
        (np.zeros(11), np.zeros(N_JOINTS)),
        (np.zeros(N_JOINTS), np.zeros((3, 4))),
        (np.full(N_JOINTS, np.nan), np.zeros(N_JOINTS)),
        (np.zeros(N_JOINTS), np.full(N_JOINTS, np.inf)),
    ],
)
def test_bad_arrays_are_named(tau, dq):
    with pytest.raises(ValueError, match="joint_velocities"):
        govern_joint_speeds(tau, dq, CONFIG)


@pytest.mark.parametrize(
    "field, value",
    [("speed_limit", 0.0), ("speed_limit", -1.0), ("speed_limit", True), ("damping", 0.0),
     ("damping", np.inf), ("damping", "0.1"), ("speed_limit", np.nan)],
)  # fmt: skip
def test_config_is_validated(field, value):
    with pytest.raises(ValueError, match=field):
        SpeedGovernorConfig(**{field: value})
