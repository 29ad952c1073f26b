"""The optimised per-tick helpers equal the public (validated, basis-based) functions.

Every fast helper is compared with its public counterpart on random inputs. The public
functions and whole controller tick sequences are pinned to the outputs of the code before
the speed-up in ``test_swing_regression.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from solo_msgs_py.robot import STANDING_JOINT_POSITIONS
from solo_swing import adaptive as ad
from solo_swing import bench_step
from solo_swing import dynamics as dyn
from solo_swing import kinematics as kin
from solo_swing import whole_body_ik as wbik

ATOL = 1e-12  # absolute tolerance on rad, rad/s, Nm and theta for well-conditioned inputs
RTOL = 1e-12


def _rotation(rng: np.random.Generator, scale: float) -> np.ndarray:
    """Random rotation matrix near the identity (rotation vector of std ``scale`` rad)."""
    return bench_step._rotation(rng.normal(scale=scale, size=3) + 1e-9)


def _random_leg_state(rng: np.random.Generator, leg: int) -> np.ndarray:
    return STANDING_JOINT_POSITIONS[3 * leg : 3 * leg + 3] + rng.normal(scale=0.5, size=3)


@pytest.mark.parametrize("leg", range(4))
def test_leg_geometry_matches_public_kinematics(leg):
    rng = np.random.default_rng(leg)
    for _ in range(50):
        q = _random_leg_state(rng, leg)
        dq = rng.normal(scale=5.0, size=3)
        p, jac, jdot_dq = kin._leg_geometry(leg, *q.tolist(), dq=tuple(dq.tolist()))
        np.testing.assert_allclose(p, kin.foot_position(leg, q), rtol=0, atol=ATOL)
        np.testing.assert_allclose(
            np.reshape(jac, (3, 3)), kin.foot_jacobian(leg, q), rtol=0, atol=ATOL
        )
        np.testing.assert_allclose(
            jdot_dq, kin.foot_jacobian_dot(leg, q, dq) @ dq, rtol=RTOL, atol=ATOL
        )


@pytest.mark.parametrize("knee", kin.KNEE_BRANCHES)
def test_unchecked_ik_matches_public_ik(knee):
    rng = np.random.default_rng(7)
    clamped_seen = 0
    for n in range(200):
        leg = n % 4
        target = kin.foot_position(leg, _random_leg_state(rng, leg))
        target = target + rng.normal(scale=0.2 if n % 4 == 0 else 0.02, size=3)
        q, clamped = kin._inverse_kinematics_unchecked(leg, tuple(target.tolist()), knee)
        ref = kin.inverse_kinematics(leg, target, knee=knee)
        np.testing.assert_allclose(q, ref.q, rtol=0, atol=ATOL)
        assert clamped == (ref.status == kin.IK_CLAMPED)
        clamped_seen += clamped
    assert clamped_seen > 0  # the workspace clamp was exercised


def test_damped_solve3_matches_svd_solve():
    rng = np.random.default_rng(3)
    cfg = wbik.WholeBodyIkConfig()
    n_damped = 0
    for n in range(300):
        leg = n % 4
        q = _random_leg_state(rng, leg)
        if n % 3 == 0:
            q[2] = rng.normal(scale=0.05)  # knee almost stretched: singular J
        jac = kin.foot_jacobian(leg, q)
        rhs = rng.normal(size=3)
        x, damped = wbik._damped_solve3(tuple(jac.ravel().tolist()), tuple(rhs.tolist()), cfg)
        x_ref, damped_ref = wbik.damped_solve(jac, rhs, cfg)
        assert damped == damped_ref
        np.testing.assert_allclose(x, x_ref, rtol=1e-10, atol=ATOL)
        n_damped += damped
    assert n_damped > 0


def test_is_rotation_matches_check_rotation():
    rng = np.random.default_rng(5)
    for n in range(100):
        rot = _rotation(rng, 1.0)
        if n % 3 == 1:
            rot = rot + rng.normal(scale=1e-6, size=(3, 3))  # around the tolerance
        elif n % 3 == 2:
            rot = rot @ np.diag([1.0, 1.0, -1.0])  # reflection
        try:
            wbik._check_rotation("base_R", rot)
            expected = True
        except ValueError:
            expected = False
        assert wbik._is_rotation(tuple(rot.ravel().tolist())) == expected


@pytest.mark.parametrize("leg", range(4))
def test_fast_regressor_and_mass_match_basis(leg):
    rng = np.random.default_rng(20 + leg)
    dynamics = dyn.LegDynamics(leg)
    for n in range(60):
        q = _random_leg_state(rng, leg)
        dq, dq_r = rng.normal(scale=5.0, size=(2, 3))
        ddq_r = rng.normal(scale=50.0, size=3)
        gravity = None if n % 2 else rng.normal(scale=5.0, size=3)
        y, link_screws = dynamics._regressor_fast(q, dq, dq_r, ddq_r, gravity)
        # Magnitudes up to ~50 Nm per unit parameter: rounding ~1e-14.
        np.testing.assert_allclose(
            y, dynamics.regressor(q, dq, dq_r, ddq_r, gravity), rtol=0, atol=1e-11
        )
        theta = dyn.urdf_parameters(leg) * rng.uniform(0.5, 2.0, dyn.N_PARAMS)
        np.testing.assert_allclose(
            dynamics._mass_fast(link_screws, theta),
            dynamics.mass_matrix(q, theta),
            rtol=0,
            atol=ATOL,
        )


def test_min_eigenvalue_below_matches_eigvalsh():
    rng = np.random.default_rng(9)
    for _ in range(300):
        a = rng.normal(size=(3, 3))
        mass = a @ a.T + rng.uniform(-1.0, 1.0) * np.eye(3)
        bound = rng.uniform(0.0, 1.0)
        expected = bool(np.linalg.eigvalsh(mass)[0] < bound)
        assert ad._min_eigenvalue_below(mass, bound) == expected
