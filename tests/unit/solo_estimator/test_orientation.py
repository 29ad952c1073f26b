import numpy as np
import pytest
from estimator_synthetic import DT, make_stream
from scipy.spatial.transform import Rotation

from solo_estimator.orientation import (
    OrientationFilter,
    OrientationFilterConfig,
    quat_exp,
    quat_log,
    quat_multiply,
    quat_to_matrix,
)


def tilt_error(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """Angle (rad) between the gravity directions seen in the two body frames (roll/pitch)."""
    z_a = quat_to_matrix(q_a).T @ [0.0, 0.0, 1.0]
    z_b = quat_to_matrix(q_b).T @ [0.0, 0.0, 1.0]
    return float(np.arccos(np.clip(z_a @ z_b, -1.0, 1.0)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_quaternion_helpers_match_scipy(seed):
    rng = np.random.default_rng(seed)
    a, b = Rotation.random(2, random_state=seed)
    np.testing.assert_allclose(quat_to_matrix(a.as_quat()), a.as_matrix(), atol=1e-12)
    prod = quat_multiply(a.as_quat(), b.as_quat())
    np.testing.assert_allclose(quat_to_matrix(prod), (a * b).as_matrix(), atol=1e-12)
    rotvec = rng.uniform(-1.5, 1.5, 3)
    np.testing.assert_allclose(quat_exp(rotvec), Rotation.from_rotvec(rotvec).as_quat(), atol=1e-12)
    np.testing.assert_allclose(quat_log(quat_exp(rotvec)), rotvec, atol=1e-12)
    np.testing.assert_allclose(quat_log(-quat_exp(rotvec)), rotvec, atol=1e-12)


def run_filter(stream, config=None, gyro_bias=None):
    gyro_bias = np.zeros(3) if gyro_bias is None else gyro_bias
    filt = OrientationFilter(config)
    filt.reset(stream.quat[0], stream.gyro[0])
    return [
        filt.update(DT, stream.quat[k], stream.gyro[k] + gyro_bias) for k in range(1, len(stream.t))
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tilt_error_under_noise_is_below_the_raw_quaternion(seed):
    stream = make_stream(
        1.0,
        roll_amplitude=0.2,
        roll_frequency_hz=2.0,
        noise={"quat": 0.01, "gyro": 0.01},
        seed=seed,
    )
    est = run_filter(stream)
    settle = 200  # samples
    raw = [
        tilt_error(stream.quat[k], stream.quat_true[k]) for k in range(1 + settle, len(stream.t))
    ]
    filt = [
        tilt_error(est[k - 1].quaternion_xyzw, stream.quat_true[k])
        for k in range(1 + settle, len(stream.t))
    ]
    rms_raw, rms_filt = np.sqrt(np.mean(np.square(raw))), np.sqrt(np.mean(np.square(filt)))
    print(f"tilt RMS raw {rms_raw:.5f} rad, filtered {rms_filt:.5f} rad")
    assert rms_filt < 0.25 * rms_raw


def test_noise_free_motion_is_tracked_exactly_by_the_gyro():
    stream = make_stream(0.5, roll_amplitude=0.3, roll_frequency_hz=2.0)
    est = run_filter(stream)
    errors = [
        tilt_error(e.quaternion_xyzw, qt) for e, qt in zip(est, stream.quat_true[1:], strict=True)
    ]
    assert max(errors) < 1e-5  # rad; trapezoidal gyro integration at 1 kHz


def test_constant_gyro_bias_is_estimated():
    stream = make_stream(0.2)
    stream.quat = np.tile(stream.quat[0], (40 * len(stream.t), 1))  # 8 s still
    stream.gyro = np.zeros((len(stream.quat), 3))
    stream.t = np.arange(len(stream.quat)) * DT
    bias = np.array([0.02, -0.01, 0.005])  # rad/s
    config = OrientationFilterConfig(gyro_bias_time_constant_s=1.0)
    est = run_filter(stream, config, gyro_bias=bias)
    np.testing.assert_allclose(est[-1].gyro_bias, bias, atol=1e-3)
    np.testing.assert_allclose(est[-1].angular_velocity_body, 0.0, atol=1e-3)


def test_lowpass_smooths_the_reported_rate():
    stream = make_stream(0.5, noise={"gyro": 0.05}, seed=4)
    raw = np.array([e.angular_velocity_body for e in run_filter(stream)])
    smooth_cfg = OrientationFilterConfig(gyro_lowpass_cutoff_hz=20.0)
    smooth = np.array([e.angular_velocity_body for e in run_filter(stream, smooth_cfg)])
    assert np.std(smooth[100:]) < 0.5 * np.std(raw[100:])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"correction_time_constant_s": 0.0}, "correction_time_constant_s"),
        ({"gyro_bias_time_constant_s": float("nan")}, "gyro_bias_time_constant_s"),
        ({"gyro_bias_time_constant_s": 0.05}, "gyro_bias_time_constant_s"),
        ({"max_gyro_bias_rad_s": -1.0}, "max_gyro_bias_rad_s"),
        ({"gyro_lowpass_cutoff_hz": -1.0}, "gyro_lowpass_cutoff_hz"),
    ],
)
def test_config_rejects_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        OrientationFilterConfig(**kwargs)
