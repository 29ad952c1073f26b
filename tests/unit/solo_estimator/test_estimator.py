import dataclasses

import numpy as np
import pytest
from estimator_synthetic import make_stream, run

from solo_estimator.base_kf import BaseKalmanFilterConfig
from solo_estimator.estimator import (
    Estimate,
    EstimateStatus,
    SensorRejected,
    StateEstimator,
    StateEstimatorConfig,
    contact_trust_from_schedule,
)
from solo_msgs_py.robot import STANDING_BASE_HEIGHT, STANDING_JOINT_POSITIONS

NO_GATE = BaseKalmanFilterConfig(velocity_gate=np.inf)  # the outlier gate off

NOISE = {"q": 1e-3, "dq": 0.05, "quat": 0.01, "gyro": 0.01, "accel": 0.1}  # per-sample std
VELOCITY = np.array([0.3, 0.0, 0.0])  # m/s
HALF = 500  # samples: the second half of a 1 s run, after convergence


def arrays(estimates, name):
    return np.array([getattr(e, name) for e in estimates])


@pytest.fixture(scope="module")
def noisy_walk():
    """1 s at 0.3 m/s, feet fixed, rolling ±0.1 rad at 2 Hz, all sensors noisy."""
    stream = make_stream(
        1.0,
        VELOCITY,
        feet_offset_x=0.15,
        roll_amplitude=0.1,
        roll_frequency_hz=2.0,
        noise=NOISE,
        seed=7,
    )
    return stream, run(StateEstimator(), stream)


def test_stationary_estimate_holds_still_at_the_standing_height():
    stream = make_stream(0.5)
    est = run(StateEstimator(), stream)
    assert est[0].status is EstimateStatus.INITIALISED
    assert all(e.status is EstimateStatus.OK for e in est[1:])
    np.testing.assert_allclose(arrays(est, "position")[:, 2], 0.2389, atol=0.002)
    np.testing.assert_allclose(arrays(est, "position")[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(arrays(est, "linear_velocity_world"), 0.0, atol=1e-9)
    np.testing.assert_allclose(arrays(est, "quaternion_xyzw"), [[0, 0, 0, 1]] * len(est), atol=1e-9)


def test_stationary_with_noise_stays_put():
    stream = make_stream(1.0, noise=NOISE, seed=3)
    est = run(StateEstimator(), stream)
    pos = arrays(est, "position")
    np.testing.assert_allclose(pos[:, 2], STANDING_BASE_HEIGHT, atol=0.002)
    # x, y: the reset takes one noisy quaternion (here 14 mrad off), so the feet start a few
    # mm off in the world; as the orientation settles the base absorbs most of it, once.
    np.testing.assert_allclose(pos[:, :2], 0.0, atol=0.006)
    np.testing.assert_allclose(
        pos[HALF:, :2], pos[HALF : HALF + 1, :2].repeat(HALF + 1, 0), atol=1e-3
    )
    assert np.sqrt(np.mean(arrays(est, "linear_velocity_world")[HALF:] ** 2)) < 0.005


def test_constant_velocity_converges_without_noise():
    stream = make_stream(1.0, VELOCITY, feet_offset_x=0.15)
    est = run(StateEstimator(), stream)
    vel = arrays(est, "linear_velocity_world")
    # reset() assumes rest, so the estimate starts at 0 and must catch up within 0.1 s.
    np.testing.assert_allclose(vel[100:], np.tile(VELOCITY, (len(vel) - 100, 1)), atol=0.01)
    np.testing.assert_allclose(vel[HALF:], np.tile(VELOCITY, (len(vel) - HALF, 1)), atol=1e-4)
    np.testing.assert_allclose(
        arrays(est, "position")[-1] - arrays(est, "position")[0],
        VELOCITY * stream.t[-1],
        atol=0.005,
    )


def test_constant_velocity_with_noise_and_rolling(noisy_walk):
    stream, est = noisy_walk
    vel = arrays(est, "linear_velocity_world")[HALF:]
    err = vel - stream.velocity[HALF:]
    rms = np.sqrt(np.mean(err**2, axis=0))
    print(f"noisy walk: velocity RMS error {rms} m/s, max {np.abs(err).max(axis=0)} m/s")
    np.testing.assert_allclose(np.mean(vel, axis=0), VELOCITY, atol=0.01)
    assert np.all(rms < 0.005)
    assert np.all(np.abs(err) < 0.02)
    np.testing.assert_allclose(
        arrays(est, "position")[HALF:, 2], stream.position[HALF:, 2], atol=0.002
    )


def test_body_velocity_is_the_world_velocity_in_base_link(noisy_walk):
    stream, est = noisy_walk
    for e in est[::97]:
        x, y, z, w = e.quaternion_xyzw
        # rotate v_body back to world with the estimate's own quaternion
        qv = np.array([x, y, z])
        vb = e.linear_velocity_body
        vw = vb + 2 * w * np.cross(qv, vb) + 2 * np.cross(qv, np.cross(qv, vb))
        np.testing.assert_allclose(vw, e.linear_velocity_world, atol=1e-12)


def test_swing_foot_with_zero_trust_does_not_disturb_the_estimate():
    stream = make_stream(1.0, swing_foot=1, swing_amplitude=0.04, noise=NOISE, seed=5)
    est = run(StateEstimator(), stream)
    pos = arrays(est, "position")
    np.testing.assert_allclose(pos[:, 2], STANDING_BASE_HEIGHT, atol=0.002)
    np.testing.assert_allclose(pos[:, :2], 0.0, atol=0.006)
    assert np.sqrt(np.mean(arrays(est, "linear_velocity_world")[HALF:] ** 2)) < 0.005
    # The swing foot's state follows it (it rises 8 cm); a stance foot's does not move.
    feet = arrays(est, "foot_positions_world")
    assert np.ptp(feet[:, 1, 2]) > 0.07
    assert np.ptp(feet[:, 0, 2]) < 0.002


def test_swing_foot_with_full_trust_would_disturb_it():
    """Counter-check that the previous test can fail: trusting the swinging foot hurts (with
    the lifted-foot check and the outlier gate off, which would otherwise catch it)."""
    stream = make_stream(1.0, swing_foot=1, swing_amplitude=0.04, seed=5)
    stream.trust = np.ones_like(stream.trust)
    config = StateEstimatorConfig(lifted_foot_height=10.0, base=NO_GATE)
    est = run(StateEstimator(config), stream)
    assert np.abs(arrays(est, "linear_velocity_world")).max() > 0.05


def test_a_lifted_foot_the_schedule_calls_stance_does_not_pull_the_base_down():
    """A foot said to be in stance but kinematically more than ``lifted_foot_height`` above the
    lowest one (a controller down, a late touchdown) gets no trust: its "on the floor" height
    measurement would pull the base estimate down by the foot's height. (The outlier gate
    catches this foot too; it is off here, so the check is tested on its own.)"""
    height_error = {}
    for lifted_foot_height in (10.0, 0.025):  # check off, default
        stream = make_stream(1.0, swing_foot=1, swing_amplitude=0.04, seed=5)
        stream.trust = np.ones_like(stream.trust)  # the schedule claims all four in stance
        config = StateEstimatorConfig(lifted_foot_height=lifted_foot_height, base=NO_GATE)
        est = run(StateEstimator(config), stream)
        z = arrays(est, "position")[:, 2]
        height_error[lifted_foot_height] = np.abs(z - STANDING_BASE_HEIGHT).max()
    assert height_error[10.0] > 0.015
    assert height_error[0.025] < 0.4 * height_error[10.0]


@pytest.mark.parametrize(("data_rolls", "model_rolls"), [(True, True), (False, False)])
def test_rolling_ball_model_matches_rolling_feet(data_rolls, model_rolls):
    stream = make_stream(1.0, VELOCITY, feet_offset_x=0.15, rolling=data_rolls)
    est = run(StateEstimator(StateEstimatorConfig(rolling_feet=model_rolls)), stream)
    np.testing.assert_allclose(arrays(est, "linear_velocity_world")[HALF:, 0], 0.3, atol=1e-4)


@pytest.mark.parametrize(("data_rolls", "model_rolls"), [(True, False), (False, True)])
def test_wrong_foot_model_biases_the_velocity(data_rolls, model_rolls):
    """Counter-check: the ball rolls ~radius × shank rate, 6 % of 0.3 m/s here."""
    stream = make_stream(1.0, VELOCITY, feet_offset_x=0.15, rolling=data_rolls)
    est = run(StateEstimator(StateEstimatorConfig(rolling_feet=model_rolls)), stream)
    assert abs(np.mean(arrays(est, "linear_velocity_world")[HALF:, 0]) - 0.3) > 0.01


def test_joint_filter_option_runs_and_reports_filtered_joints():
    stream = make_stream(0.3, noise=NOISE, seed=2)
    est = run(StateEstimator(StateEstimatorConfig(use_joint_filter=True)), stream)
    q_err = arrays(est, "joint_positions")[100:] - STANDING_JOINT_POSITIONS
    assert np.sqrt(np.mean(q_err**2)) < 0.6 * NOISE["q"]
    np.testing.assert_allclose(arrays(est, "position")[:, 2], STANDING_BASE_HEIGHT, atol=0.002)


def sample(stream, k):
    return dict(
        t=stream.t[k],
        q=stream.q[k],
        dq=stream.dq[k],
        imu_quat_xyzw=stream.quat[k],
        gyro_body=stream.gyro[k],
        accel_body=stream.accel[k],
        contact_trust=stream.trust[k],
    )


def assert_goes_on_as_if_it_never_came(est, stream):
    """After a rejected sample 10, the good sample 10 gives exactly what an estimator that only
    ever saw the good samples 0..10 gives."""
    reference = StateEstimator()
    for k in range(11):
        expected = reference.step(**sample(stream, k))
    got = est.step(**sample(stream, 10))
    for f in dataclasses.fields(Estimate):
        np.testing.assert_array_equal(getattr(got, f.name), getattr(expected, f.name))


@pytest.fixture
def primed():
    stream = make_stream(0.02)
    est = StateEstimator()
    for k in range(10):
        est.step(**sample(stream, k))
    return est, stream


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("q", np.zeros(11)),
        ("dq", np.full(12, np.nan)),
        ("imu_quat_xyzw", np.zeros(3)),
        ("gyro_body", [0.0, np.inf, 0.0]),
        ("accel_body", np.zeros((3, 1))),
        ("contact_trust", np.ones(3)),
        ("contact_trust", [1.0, 1.0, -0.1, 1.0]),
        ("t", float("nan")),
    ],
)
def test_bad_input_raises_value_error_naming_the_field(primed, field, value):
    est, stream = primed
    args = sample(stream, 10)
    args[field] = value
    with pytest.raises(ValueError, match=field) as info:
        est.step(**args)
    assert not isinstance(info.value, SensorRejected)


@pytest.mark.parametrize(
    ("field", "change", "reason"),
    [
        ("accel_body", lambda a: a + [250.0, 0.0, 0.0], "m/s²"),
        ("imu_quat_xyzw", lambda qt: 1.5 * qt, "norm"),
        ("gyro_body", lambda g: g + [0.0, 0.0, 80.0], "rad/s"),
        ("dq", lambda d: d + 500.0, "rad/s"),
        ("t", lambda t: t - 0.005, "time step"),
        ("t", lambda t: t - 0.009, "time step"),  # dt = 0: the same stamp again
        ("t", lambda t: t + 0.5, "reset"),
    ],
)
def test_implausible_sample_is_rejected_and_changes_nothing(primed, field, change, reason):
    est, stream = primed
    before = est.last_estimate
    args = sample(stream, 10)
    args[field] = change(np.asarray(args[field], dtype=float))
    with pytest.raises(SensorRejected, match=reason) as info:
        est.step(**args)
    assert info.value.field == field
    assert est.last_estimate is before
    assert_goes_on_as_if_it_never_came(est, stream)


def test_reset_initialises_height_from_kinematics_under_tilt():
    stream = make_stream(0.02, roll_amplitude=0.1, roll_frequency_hz=25.0)  # rolled ~0.1 rad
    est = StateEstimator()
    k = 10
    e = est.reset(
        stream.t[k], stream.q[k], stream.dq[k], stream.quat[k], stream.gyro[k], (1.0, -2.0)
    )
    assert e.status is EstimateStatus.INITIALISED
    np.testing.assert_allclose(e.position, [1.0, -2.0, STANDING_BASE_HEIGHT], atol=1e-3)
    np.testing.assert_allclose(e.quaternion_xyzw, stream.quat_true[k], atol=1e-12)
    assert e.foot_positions_world.shape == (4, 3)
    np.testing.assert_allclose(e.foot_positions_world[:, 2], 0.016, atol=1e-3)
    # after reset, time restarts from the reset stamp
    e2 = est.step(**sample(stream, k + 1))
    assert e2.t == stream.t[k + 1]


def test_no_contact_status_when_no_foot_is_trusted(primed):
    est, stream = primed
    args = sample(stream, 10)
    args["contact_trust"] = np.zeros(4)
    assert est.step(**args).status is EstimateStatus.NO_CONTACT


def test_estimate_shapes(noisy_walk):
    _, est = noisy_walk
    e = est[-1]
    shapes = {
        "position": (3,),
        "quaternion_xyzw": (4,),
        "linear_velocity_world": (3,),
        "linear_velocity_body": (3,),
        "angular_velocity_body": (3,),
        "joint_positions": (12,),
        "joint_velocities": (12,),
        "foot_positions_world": (4, 3),
        "covariance_diag": (18,),
    }
    for name, shape in shapes.items():
        assert getattr(e, name).shape == shape, name
    assert np.all(e.covariance_diag > 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.t = 0.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("in_stance", "stance_progress", "expected"),
    [
        ([1, 1, 1, 1], [0.5, 0.0, 0.1, 0.95], [1.0, 0.0, 0.5, 0.25]),
        ([0, 1, 0, 1], [0.5, 0.3, 0.5, 1.0], [0.0, 1.0, 0.0, 0.0]),
    ],
)
def test_contact_trust_from_schedule(in_stance, stance_progress, expected):
    trust = contact_trust_from_schedule(
        np.array(in_stance, bool), np.array(stance_progress), np.full(4, 0.5)
    )
    np.testing.assert_allclose(trust, expected)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((np.ones(3, bool), np.zeros(4), np.zeros(4)), "in_stance"),
        ((np.ones(4, bool), np.full(4, 1.5), np.zeros(4)), "stance_progress"),
        ((np.ones(4, bool), np.zeros(4), np.full(4, np.nan)), "swing_progress"),
    ],
)
def test_contact_trust_rejects_bad_input(args, name):
    with pytest.raises(ValueError, match=name):
        contact_trust_from_schedule(*args)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_dt_s": 0.0}, "max_dt_s"),
        ({"max_accel_m_s2": float("nan")}, "max_accel_m_s2"),
        ({"max_quat_norm_error": 1.0}, "max_quat_norm_error"),
        ({"accel_hold_s": 0.0}, "accel_hold_s"),
        ({"accel_hold_s": float("inf")}, "accel_hold_s"),
        ({"use_joint_filter": 1}, "use_joint_filter"),
        ({"base": BaseKalmanFilterConfig().__dict__}, "base"),
    ],
)
def test_config_rejects_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        StateEstimatorConfig(**kwargs)


@pytest.mark.parametrize(("hold", "expect_off"), [(0.01, False), (0.1, True)])
def test_a_spiky_sample_after_skipped_ticks_is_not_held_over_the_whole_gap(hold, expect_off):
    """An estimator that fell behind sees one 2 ms mean of the accelerometer (here a foot
    impact, 10 m/s^2 up) for a 90 ms step. Integrated over the whole step it would put the
    vertical velocity 0.9 m/s off, too far for the outlier gate to let the standing legs
    correct it (the control, ``hold`` = 0.1 s); held for ``accel_hold_s`` only, the legs
    correct what the prediction missed."""
    stream = make_stream(0.3)
    est = StateEstimator(StateEstimatorConfig(accel_hold_s=hold))
    for k in range(50):
        est.step(**sample(stream, k))
    spike = sample(stream, 95)  # 90 ms after the last step
    spike["accel_body"] = spike["accel_body"] + [0.0, 0.0, 10.0]
    after = est.step(**spike)
    for k in range(96, 100):  # a few ordinary ticks
        after = est.step(**sample(stream, k))
    vz, z = after.linear_velocity_world[2], after.position[2]
    if expect_off:
        assert abs(vz) > 0.3 or abs(z - STANDING_BASE_HEIGHT) > 0.01
    else:
        assert abs(vz) < 0.05 and abs(z - STANDING_BASE_HEIGHT) < 0.003


def test_a_step_of_one_tick_is_unchanged_by_the_hold():
    stream = make_stream(0.2, VELOCITY, noise=NOISE, seed=5)
    a = run(StateEstimator(), stream)
    b = run(StateEstimator(StateEstimatorConfig(accel_hold_s=0.05)), stream)
    np.testing.assert_array_equal(arrays(a, "position"), arrays(b, "position"))


# --------------------------------------------------------------------------- propagate
def imu_sample(stream, k):
    return dict(
        t=stream.t[k],
        imu_quat_xyzw=stream.quat[k],
        gyro_body=stream.gyro[k],
        accel_body=stream.accel[k],
    )


def test_propagate_before_any_estimate_is_rejected():
    stream = make_stream(0.01)
    with pytest.raises(SensorRejected, match="step") as info:
        StateEstimator().propagate(**imu_sample(stream, 0))
    assert info.value.field == "t"


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("imu_quat_xyzw", np.zeros(5)),
        ("gyro_body", [0.0, np.nan, 0.0]),
        ("accel_body", [0.0, 0.0, np.inf]),
        ("t", float("inf")),
    ],
)
def test_propagate_bad_input_raises_value_error_naming_the_field(primed, field, value):
    est, stream = primed
    args = imu_sample(stream, 10)
    args[field] = value
    with pytest.raises(ValueError, match=field) as info:
        est.propagate(**args)
    assert not isinstance(info.value, SensorRejected)


@pytest.mark.parametrize(
    ("field", "change", "reason"),
    [
        ("accel_body", lambda a: a + [250.0, 0.0, 0.0], "m/s²"),
        ("gyro_body", lambda g: g + [0.0, 0.0, 80.0], "rad/s"),
        ("t", lambda t: t - 0.009, "time step"),
        ("t", lambda t: t + 0.5, "reset"),
    ],
)
def test_propagate_rejects_an_implausible_sample_and_changes_nothing(primed, field, change, reason):
    est, stream = primed
    args = imu_sample(stream, 10)
    args[field] = change(np.asarray(args[field], dtype=float))
    with pytest.raises(SensorRejected, match=reason) as info:
        est.propagate(**args)
    assert info.value.field == field
    assert_goes_on_as_if_it_never_came(est, stream)


def test_a_step_after_propagating_uses_each_clock_for_its_own_filter():
    """The base filter steps from the last IMU sample, the joint filter from the last joint
    sample; a gap in the joint samples longer than ``max_dt_s`` asks for a reset even when
    the IMU samples kept coming."""
    stream = make_stream(0.2)
    est = StateEstimator(StateEstimatorConfig(use_joint_filter=True, max_dt_s=0.02))
    est.step(**sample(stream, 0))
    for k in range(1, 10):
        est.propagate(**imu_sample(stream, k))
    est.step(**sample(stream, 10))  # 10 ms since the last joint sample: fine
    for k in range(11, 40):
        est.propagate(**imu_sample(stream, k))
    before = est.last_estimate
    with pytest.raises(SensorRejected, match="joint sample") as info:
        est.step(**sample(stream, 40))  # 30 ms since the last joint sample
    assert info.value.field == "t"
    assert est.last_estimate is before


def test_propagating_skipped_ticks_keeps_the_roll_the_every_tick_estimate_has():
    """A fast roll (0.1 rad at 10 Hz) with nine ticks in ten skipped: integrating the gyro of
    every skipped tick keeps the orientation where the every-tick estimator has it; one gyro
    sample held over the whole gap does not."""
    stream = make_stream(0.3, roll_amplitude=0.1, roll_frequency_hz=10.0)
    every_tick = run(StateEstimator(), stream)
    propagated, skipped = StateEstimator(), StateEstimator()
    error = {"propagated": [], "skipped": []}
    for k in range(len(stream.t)):
        if k % 10:
            propagated.propagate(**imu_sample(stream, k))
            continue
        for name, est in (("propagated", propagated), ("skipped", skipped)):
            got = est.step(**sample(stream, k))
            error[name].append(np.abs(got.quaternion_xyzw - every_tick[k].quaternion_xyzw).max())
    assert max(error["propagated"]) < 1e-9
    assert max(error["skipped"]) > 1e-3
