import numpy as np
import pytest
from estimator_synthetic import standing_feet_world

from solo_estimator.base_kf import BaseKalmanFilter, BaseKalmanFilterConfig
from solo_msgs_py.robot import STANDING_BASE_HEIGHT

DT = 1e-3  # s
BASE = np.array([0.0, 0.0, STANDING_BASE_HEIGHT])  # m
STILL = np.zeros(3)  # m/s² world acceleration of a base at rest (a = R f + g = 0)


def relative_feet(base=BASE, feet=None):
    feet = standing_feet_world() if feet is None else feet
    return feet - base  # R = I: base_link = world


def test_reset_sets_state_and_covariance():
    kf = BaseKalmanFilter()
    feet = standing_feet_world()
    kf.reset(BASE + [1.0, 2.0, 0.0], feet)
    np.testing.assert_allclose(kf.position, BASE + [1.0, 2.0, 0.0])
    np.testing.assert_allclose(kf.velocity, 0.0)
    np.testing.assert_allclose(kf.foot_positions, feet)
    assert kf.state.shape == (18,)
    assert kf.covariance.shape == (18, 18)


def test_height_is_pulled_to_the_kinematic_height():
    kf = BaseKalmanFilter()
    kf.reset(BASE + [0.0, 0.0, 0.02], standing_feet_world() + [0.0, 0.0, 0.02])  # 2 cm too high
    for _ in range(300):
        kf.predict(DT, STILL)
        kf.update(np.eye(3), relative_feet(), np.zeros((4, 3)), np.zeros(3), np.ones(4))
    np.testing.assert_allclose(kf.position, BASE, atol=1e-3)
    np.testing.assert_allclose(kf.velocity, 0.0, atol=1e-3)


def test_imu_acceleration_integrates_without_contact():
    kf = BaseKalmanFilter()
    kf.reset(BASE, standing_feet_world())
    accel = np.array([1.0, 0.0, 0.0])  # m/s²
    steps = 100
    for _ in range(steps):
        kf.predict(DT, accel)
        kf.update(np.eye(3), relative_feet(), np.zeros((4, 3)), np.zeros(3), np.zeros(4))
    t = steps * DT
    np.testing.assert_allclose(kf.velocity, accel * t, atol=1e-3)
    np.testing.assert_allclose(kf.position - BASE, 0.5 * accel * t**2, atol=1e-4)


def test_swing_foot_state_follows_kinematics_and_leaves_the_base_alone():
    kf = BaseKalmanFilter()
    kf.reset(BASE, standing_feet_world())
    feet = standing_feet_world()
    for k in range(300):
        feet[1] = standing_feet_world()[1] + [0.0, 0.0, 0.05 * np.sin(0.02 * k)]  # FR lifted
        foot_vel = np.zeros((4, 3))
        foot_vel[1, 2] = 0.05 * 0.02 / DT * np.cos(0.02 * k)
        kf.predict(DT, STILL)
        kf.update(np.eye(3), relative_feet(feet=feet), foot_vel, np.zeros(3), [1, 0, 1, 1])
    np.testing.assert_allclose(kf.position, BASE, atol=1e-5)
    np.testing.assert_allclose(kf.velocity, 0.0, atol=1e-5)
    np.testing.assert_allclose(kf.foot_positions[1], feet[1], atol=1e-4)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"accel_noise_density": 0.0}, "accel_noise_density"),
        ({"foot_velocity_noise": -1.0}, "foot_velocity_noise"),
        ({"untrusted_inflation": float("nan")}, "untrusted_inflation"),
        ({"foot_radius": -0.01}, "foot_radius"),
        ({"ground_height": float("inf")}, "ground_height"),
    ],
)
def test_config_rejects_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BaseKalmanFilterConfig(**kwargs)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((np.eye(2), np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(3), np.ones(4)), "rotation"),
        ((np.eye(3), np.zeros((3, 3)), np.zeros((4, 3)), np.zeros(3), np.ones(4)), "foot_pos_body"),
        (
            (np.eye(3), np.zeros((4, 3)), np.full((4, 3), np.nan), np.zeros(3), np.ones(4)),
            "foot_vel_body",
        ),
        ((np.eye(3), np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(2), np.ones(4)), "omega_body"),
        (
            (np.eye(3), np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(3), [1, 1, 1, 2]),
            "contact_trust",
        ),
    ],
)
def test_update_rejects_bad_input(args, name):
    kf = BaseKalmanFilter()
    with pytest.raises(ValueError, match=name):
        kf.update(*args)


def test_predict_and_reset_reject_bad_input():
    kf = BaseKalmanFilter()
    with pytest.raises(ValueError, match="dt"):
        kf.predict(0.0, STILL)
    with pytest.raises(ValueError, match="accel_world"):
        kf.predict(DT, [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="foot_positions_world"):
        kf.reset(BASE, np.zeros((4, 2)))


# ---------------------------------------------------------------- outlier gate
TROT_PAIR = np.array([1.0, 0.0, 0.0, 1.0])  # FL and HR in stance


def _stand_still(kf, ticks, foot_vel=None, trust=TROT_PAIR, accel=STILL):
    """``ticks`` updates of a base at rest, the stance feet measuring ``foot_vel`` (4, 3)."""
    for _ in range(ticks):
        kf.predict(DT, accel)
        kf.update(
            np.eye(3),
            relative_feet(),
            np.zeros((4, 3)) if foot_vel is None else foot_vel,
            np.zeros(3),
            trust,
        )


def test_gate_keeps_a_touchdown_slam_out_of_the_velocity():
    """Both stance feet of a trot pair measure 2-3 m/s for 5 ms (feet the schedule calls
    stance, still swinging in): the gated filter keeps the base at rest, the ungated one jumps."""
    slam = np.zeros((4, 3))
    slam[0], slam[3] = [2.0, 1.0, 2.0], [-2.5, 0.5, 1.0]  # foot velocity relative to the base
    peaks = {}
    for gate in (np.inf, BaseKalmanFilterConfig().velocity_gate):
        kf = BaseKalmanFilter(BaseKalmanFilterConfig(velocity_gate=gate))
        kf.reset(BASE, standing_feet_world())
        _stand_still(kf, 200)
        _stand_still(kf, 5, slam)
        peaks[gate] = np.abs(kf.velocity).max()
        if gate < np.inf:
            assert kf.gated_velocity_measurements == 10  # 2 feet x 5 updates
    assert peaks[np.inf] > 0.5
    assert peaks[BaseKalmanFilterConfig().velocity_gate] < 0.01


def test_gate_gives_way_when_the_legs_keep_disagreeing():
    """The estimate is off (a push the IMU model missed): after ``gate_blackout_s`` the legs
    are believed again and the velocity converges to what they say."""
    config = BaseKalmanFilterConfig()
    kf = BaseKalmanFilter(config)
    kf.reset(BASE, standing_feet_world())
    _stand_still(kf, 200)
    moving = np.tile([-0.5, 0.0, 0.0], (4, 1))  # feet sliding back: the base moves at +0.5
    blackout_ticks = int(round(config.gate_blackout_s / DT))
    _stand_still(kf, blackout_ticks - 2, moving)
    assert np.abs(kf.velocity).max() < 0.01  # still rejected
    _stand_still(kf, 100, moving)
    np.testing.assert_allclose(kf.velocity, [0.5, 0.0, 0.0], atol=0.02)


@pytest.mark.parametrize("agreement_gate", [1e12, BaseKalmanFilterConfig().agreement_gate])
def test_gate_holds_the_prediction_when_the_legs_disagree_among_themselves(agreement_gate):
    """Both feet of the trot pair are off for 3 blackouts, 4 m/s apart (a bouncing robot's
    "stance" feet, still in the air): they are no evidence against the prediction, which
    holds the base at rest. The control (every pair "agrees") gives way and is thrown off."""
    config = BaseKalmanFilterConfig(agreement_gate=agreement_gate)
    kf = BaseKalmanFilter(config)
    kf.reset(BASE, standing_feet_world())
    _stand_still(kf, 200)
    apart = np.zeros((4, 3))
    apart[0], apart[3] = [-3.0, 0.0, 0.0], [-1.0, -2.0, 0.0]  # base at (3, 0, 0) / (1, 2, 0)
    _stand_still(kf, 3 * int(round(config.gate_blackout_s / DT)), apart)
    if agreement_gate < 1e12:
        assert np.abs(kf.velocity).max() < 0.01
    else:
        assert np.abs(kf.velocity).max() > 0.3


def test_gate_does_not_give_way_to_a_lone_foot():
    """One trusted foot (its partner found lifted) says the base moves at 2 m/s: with nothing
    to check it against, the prediction holds past the blackout. (A small enough error does
    pass in time: the gate's S grows with the prediction's own variance.)"""
    config = BaseKalmanFilterConfig()
    kf = BaseKalmanFilter(config)
    kf.reset(BASE, standing_feet_world())
    _stand_still(kf, 200)
    one_foot = np.array([1.0, 0.0, 0.0, 0.0])
    moving = np.tile([-2.0, 0.0, 0.0], (4, 1))
    _stand_still(kf, 3 * int(round(config.gate_blackout_s / DT)), moving, trust=one_foot)
    assert np.abs(kf.velocity).max() < 0.01
    # Two feet that agree are believed again (the case the blackout is for).
    _stand_still(kf, 200, moving)
    # (Not quite 2: the synthetic feet slide along with the base, against their own model.)
    np.testing.assert_allclose(kf.velocity, [2.0, 0.0, 0.0], atol=0.05)


def test_gate_leaves_agreeing_measurements_alone():
    kf = BaseKalmanFilter()
    kf.reset(BASE, standing_feet_world())
    _stand_still(kf, 300, trust=np.ones(4))
    assert kf.gated_velocity_measurements == 0


@pytest.mark.parametrize("gate", [0.0, -1.0, float("nan"), True, "16"])
def test_gate_config_is_validated(gate):
    with pytest.raises(ValueError, match="velocity_gate"):
        BaseKalmanFilterConfig(velocity_gate=gate)


def test_gate_can_be_turned_off_and_its_blackout_must_be_positive():
    assert BaseKalmanFilterConfig(velocity_gate=np.inf).velocity_gate == np.inf
    with pytest.raises(ValueError, match="gate_blackout_s"):
        BaseKalmanFilterConfig(gate_blackout_s=0.0)
    with pytest.raises(ValueError, match="agreement_gate"):
        BaseKalmanFilterConfig(agreement_gate=-1.0)
