"""Does the per-joint KF help at the sim's encoder noise? Measured here, numbers printed (-s).

Result (seeded, 1 kHz): during a trot-like motion (period 0.3 s, joint accelerations of a few
hundred rad/s²) the best constant-velocity tuning lowers the velocity RMSE by 2 % (0.0495 vs
0.0504 rad/s); a tighter tuning lags and is worse (0.066 rad/s at 3 (rad/s²)/√Hz): the model
must allow the accelerations, which leaves no room to average the noise. Standing still it
cuts the velocity noise 3x. Position noise falls from 1.0 to 0.2-0.4 mrad. Hence
``use_joint_filter`` is off by default.
"""

import numpy as np
import pytest

from solo_estimator.joint_filter import JointFilterConfig, JointKalmanFilter

DT = 1e-3  # s
POSITION_NOISE = 1e-3  # rad, sim encoder noise
VELOCITY_NOISE = 0.05  # rad/s, sim encoder velocity noise
TROT_OMEGA = 2 * np.pi / 0.3  # rad/s, trot step frequency
SETTLE = 300  # samples ignored at the start
MAX_LAG = 20  # samples searched for the lag


def joint_motion(duration: float, amplitude: float, seed: int):
    """True q, q̇ (N, 12) of a trot-like motion with three harmonics, and the noisy reading."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration / DT)) * DT
    phase = rng.uniform(0.0, 2 * np.pi, 12)
    arg = TROT_OMEGA * t[:, None] + phase
    q = amplitude * (np.sin(arg) + 0.25 * np.sin(2 * arg) + 0.12 * np.sin(3 * arg))
    dq = amplitude * TROT_OMEGA * (np.cos(arg) + 0.5 * np.cos(2 * arg) + 0.36 * np.cos(3 * arg))
    q_meas = q + rng.normal(0.0, POSITION_NOISE, q.shape)
    dq_meas = dq + rng.normal(0.0, VELOCITY_NOISE, q.shape)
    return q, dq, q_meas, dq_meas


def filtered(q_meas, dq_meas, accel_density):
    filt = JointKalmanFilter(JointFilterConfig(acceleration_noise_density=accel_density))
    filt.reset(q_meas[0], dq_meas[0])
    out = [filt.step(DT, q_meas[k], dq_meas[k]) for k in range(1, len(q_meas))]
    return np.array([o.positions for o in out]), np.array([o.velocities for o in out])


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def lag_samples(estimate, truth):
    """Shift (samples) of the truth that best matches the estimate."""
    n = len(estimate)
    return min(
        range(MAX_LAG),
        key=lambda s: np.mean((estimate[MAX_LAG:] - truth[MAX_LAG - s : n - s]) ** 2),
    )


@pytest.mark.parametrize(("amplitude", "label"), [(0.4, "trot"), (0.0, "standing")])
def test_measure_joint_filter_against_raw_encoders(amplitude, label):
    q, dq, q_meas, dq_meas = joint_motion(2.0, amplitude, seed=0)
    raw_v = rmse(dq_meas[1 + SETTLE :], dq[1 + SETTLE :])
    raw_q = rmse(q_meas[1 + SETTLE :], q[1 + SETTLE :])
    results = {}
    for density in (0.3, 1.0, 3.0, 10.0, 30.0, 100.0):
        fq, fv = filtered(q_meas, dq_meas, density)
        results[density] = (
            rmse(fv[SETTLE:], dq[1 + SETTLE :]),
            rmse(fq[SETTLE:], q[1 + SETTLE :]),
            lag_samples(fv, dq[1:]) * DT,
        )
        print(
            f"{label}: density {density:g} (rad/s²)/√Hz: q̇ RMSE {results[density][0]:.4f} "
            f"(raw {raw_v:.4f}) rad/s, q RMSE {results[density][1]:.5f} (raw {raw_q:.5f}) rad, "
            f"lag {results[density][2] * 1e3:.0f} ms"
        )
    best_v = min(r[0] for r in results.values())
    if label == "trot":
        # The filter buys at most a few per cent during a trot: not worth its lag and tuning.
        assert best_v > 0.9 * raw_v
        assert results[30.0][0] < 1.05 * raw_v  # and a loose tuning does no harm
    else:
        assert best_v < 0.35 * raw_v
    # Position noise falls 2-4x at every tuning >= 3 without lag; at 1 mrad (0.2 mm at the
    # foot) that does not matter downstream, so it does not justify the filter either.
    assert results[30.0][1] < 0.5 * raw_q


def test_default_tuning_tracks_the_trot_without_lag():
    q, dq, q_meas, dq_meas = joint_motion(1.0, 0.4, seed=1)
    filt = JointKalmanFilter()
    filt.reset(q_meas[0], dq_meas[0])
    fv = np.array([filt.step(DT, q_meas[k], dq_meas[k]).velocities for k in range(1, len(q))])
    assert lag_samples(fv, dq[1:]) <= 1
    assert rmse(fv[SETTLE:], dq[1 + SETTLE :]) < 1.05 * VELOCITY_NOISE


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"acceleration_noise_density": 0.0}, "acceleration_noise_density"),
        ({"position_noise": -1e-3}, "position_noise"),
        ({"velocity_noise": float("inf")}, "velocity_noise"),
    ],
)
def test_config_rejects_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        JointFilterConfig(**kwargs)


@pytest.mark.parametrize(
    ("q", "dq", "dt", "name"),
    [
        (np.zeros(11), np.zeros(12), DT, "q"),
        (np.zeros(12), np.full(12, np.nan), DT, "dq"),
        (np.zeros(12), np.zeros(12), 0.0, "dt"),
    ],
)
def test_step_rejects_bad_input(q, dq, dt, name):
    filt = JointKalmanFilter()
    with pytest.raises(ValueError, match=name):
        filt.step(dt, q, dq)
