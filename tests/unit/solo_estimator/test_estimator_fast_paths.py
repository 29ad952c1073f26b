"""The estimator's fast paths agree with the straightforward formulations."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from solo_estimator._validation import as_finite_array, as_finite_arrays
from solo_estimator.base_kf import DIM_U, DIM_X, N_FEET, BaseKalmanFilter, _lu_inverse
from solo_estimator.orientation import (
    _qexp,
    _qlog,
    _qmul,
    quat_exp,
    quat_log,
    quat_multiply,
)


def test_lu_inverse_matches_numpy():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((28, 28))
    s = a @ a.T + 0.1 * np.eye(28)
    np.testing.assert_allclose(_lu_inverse(s), np.linalg.inv(s), rtol=1e-12, atol=1e-12)


def test_lu_inverse_rejects_singular():
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        _lu_inverse(np.ones((3, 3)))


@pytest.mark.parametrize("rotvec", [[0.0, 0.0, 0.0], [1e-12, -2e-12, 0.0], [0.3, -0.2, 0.1],
                                    [2.0, 1.0, -0.5]])  # fmt: skip
def test_scalar_quaternion_helpers_match_public_functions(rotvec):
    rotvec = np.array(rotvec)
    q = quat_exp(rotvec)
    np.testing.assert_allclose(_qexp(*rotvec), q, atol=1e-15)
    other = quat_exp(np.array([0.1, 0.4, -0.3]))
    np.testing.assert_allclose(_qmul(tuple(q), tuple(other)), quat_multiply(q, other), atol=1e-15)
    np.testing.assert_allclose(_qlog(tuple(q)), quat_log(q), atol=1e-14)
    np.testing.assert_allclose(_qlog(tuple(-q)), quat_log(-q), atol=1e-14)


def reference_predict(kf: KalmanFilter, dt: float, accel: np.ndarray, cfg) -> None:
    """The pre-optimisation predict: F, B, Q built from scratch."""
    f = np.eye(DIM_X)
    f[0:3, 3:6] = dt * np.eye(3)
    b = np.zeros((DIM_X, DIM_U))
    b[0:3] = 0.5 * dt**2 * np.eye(3)
    b[3:6] = dt * np.eye(3)
    q = np.concatenate([np.full(3, cfg.position_noise_density**2 * dt),
                        np.full(3, cfg.accel_noise_density**2 * dt),
                        np.full(3 * N_FEET, cfg.foot_noise_density**2 * dt)])  # fmt: skip
    kf.predict(u=accel.reshape(3, 1), B=b, F=f, Q=np.diag(q))


def test_cached_process_model_follows_a_changing_dt():
    base = BaseKalmanFilter()
    reference = KalmanFilter(dim_x=DIM_X, dim_z=1, dim_u=DIM_U)
    reference.x, reference.P = base._kf.x.copy(), base._kf.P.copy()
    for k, dt in enumerate([0.002, 0.002, 0.001, 0.004, 0.002 + 1e-17, 0.003]):
        accel = np.array([0.1 * k, -0.2, 0.05])
        base.predict(dt, accel)
        reference_predict(reference, dt, accel, base.config)
        np.testing.assert_array_equal(base._kf.x, reference.x)
        np.testing.assert_array_equal(base._kf.P, reference.P)


GOOD = (
    (np.zeros(12), "q", (12,)),
    (np.zeros(12), "dq", (12,)),
    ([0.0, 0.0, 0.0, 1.0], "imu_quat_xyzw", (4,)),
)


def test_as_finite_arrays_returns_float_arrays():
    arrays = as_finite_arrays(GOOD)
    assert [a.shape for a in arrays] == [(12,), (12,), (4,)]
    assert all(a.dtype == np.float64 for a in arrays)


@pytest.mark.parametrize(
    ("replace", "match"),
    [
        # The first bad argument in order is named, whatever is wrong with later ones.
        ({0: np.full(12, np.nan), 1: np.zeros(5)}, "q contains NaN"),
        ({1: np.zeros(5), 2: [np.inf, 0.0, 0.0, 1.0]}, r"dq must have shape \(12,\)"),
        ({2: [np.inf, 0.0, 0.0, 1.0]}, "imu_quat_xyzw contains NaN or inf"),
        ({1: "abc"}, "dq must be numeric"),
        ({0: [[1.0, 2.0], [3.0]]}, "q must be numeric"),
    ],
)
def test_as_finite_arrays_raises_like_the_per_argument_checks(replace, match):
    specs = tuple((replace.get(k, v), name, shape) for k, (v, name, shape) in enumerate(GOOD))
    with pytest.raises(ValueError, match=match):
        as_finite_arrays(specs)
    with pytest.raises(ValueError, match=match):
        [as_finite_array(v, name, shape) for v, name, shape in specs]
