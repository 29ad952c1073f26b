"""The optimised per-tick path equals the straightforward reference implementation.

``swing_reference`` (next to this file) is a frozen copy of the solo_swing cores before the
speed-up. Every fast helper is compared with it, or with the public (still basis-based)
functions, on random inputs; the controller is compared over whole tick sequences so that
the adaptation state is compared too.
"""

from __future__ import annotations

import numpy as np
import pytest
from swing_reference import adaptive as ref_ad
from swing_reference import controller as ref_ctl
from swing_reference import whole_body_ik as ref_wbik

from solo_msgs_py.robot import STANDING_JOINT_POSITIONS, TORQUE_LIMIT_NM
from solo_swing import adaptive as ad
from solo_swing import bench_step
from solo_swing import controller as ctl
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


@pytest.mark.parametrize("method", wbik.METHODS)
def test_leg_references_match_reference(method):
    rng = np.random.default_rng(11)
    statuses = set()
    for n in range(300):
        leg = n % 4
        rot = _rotation(rng, 0.3)
        base_pos = rng.normal(size=3)
        q_cur = _random_leg_state(rng, leg)
        offset = rng.normal(scale=0.3 if n % 5 == 0 else 0.03, size=3)
        foot = base_pos + rot @ (kin.foot_position(leg, q_cur) + offset)
        v_b, w_b, a_b, alpha_b, dx, ddx = rng.normal(size=(6, 3))
        args = (base_pos, rot, v_b, w_b, a_b, alpha_b, foot, dx, ddx, leg, q_cur)
        knee = kin.KNEE_BRANCHES[n % 3]
        new = wbik.leg_references(*args, wbik.WholeBodyIkConfig(method=method, knee=knee))
        ref = ref_wbik.leg_references(*args, ref_wbik.WholeBodyIkConfig(method=method, knee=knee))
        assert new.status == ref.status
        statuses.add(new.status)
        for got, want in zip(new[:3], ref[:3], strict=True):
            # ddq of a damped (near-singular) solve is amplified; compare relative there.
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=ATOL)
    assert {wbik.STATUS_OK, wbik.STATUS_DAMPED} <= statuses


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


def _random_ticks(rng: np.random.Generator, n_ticks: int) -> list[dict]:
    """Trot ticks of bench_step with random masks, tilts, far targets and fast joints, so
    that new swings, damped/clamped references and saturation all occur."""
    ticks = []
    base = bench_step.trot_ticks(n_ticks)
    for k, tick in enumerate(base):
        tick = dict(tick)
        tick["swing_mask"] = rng.random(4) < 0.6
        tick["base_R"] = _rotation(rng, 0.2)
        tick["base_ang_vel_world"] = rng.normal(size=3)
        tick["dq"] = tick["dq"] + rng.normal(scale=1.0 if k % 7 else 30.0, size=12)
        tick["foot_pos_ref"] = tick["foot_pos_ref"] + rng.normal(
            scale=0.3 if k % 9 == 0 else 0.01, size=(4, 3)
        )
        tick["foot_acc_ref"] = rng.normal(scale=5.0, size=(4, 3))
        ticks.append(tick)
    return ticks


def _adaptive_configs() -> list[dict]:
    return [
        {},
        {"law": ad.LAW_COMPUTED_TORQUE},
        {"adapted": ad.ADAPT_AXIS_INERTIAS, "sigma": 0.5},
        {"physical_consistency": True, "dead_zone": 0.05},
        {"law": ad.LAW_COMPUTED_TORQUE, "adapted": ad.ADAPT_AXIS_INERTIAS, "gamma_ct": 3.0},
    ]


@pytest.mark.parametrize("adaptive_kwargs", _adaptive_configs())
@pytest.mark.parametrize("method", wbik.METHODS)
def test_controller_sequence_matches_reference(adaptive_kwargs, method):
    rng = np.random.default_rng(len(adaptive_kwargs) + 10 * len(method))
    truth = np.stack([dyn.urdf_parameters(i) for i in range(4)])
    init = 1.5 * truth
    new = ctl.SwingController(
        ctl.SwingControllerConfig(
            adaptive=ad.AdaptiveConfig(**adaptive_kwargs),
            ik=wbik.WholeBodyIkConfig(method=method),
        ),
        initial_params=init,
    )
    ref = ref_ctl.SwingController(
        ref_ctl.SwingControllerConfig(
            adaptive=ref_ad.AdaptiveConfig(**adaptive_kwargs),
            ik=ref_wbik.WholeBodyIkConfig(method=method),
        ),
        initial_params=init,
    )
    statuses: set[str] = set()
    for tick in _random_ticks(rng, 60):
        got, want = new.step(**tick), ref.step(**tick)
        assert got.leg_status == want.leg_status
        assert got.status == want.status
        statuses.update(got.leg_status)
        np.testing.assert_allclose(got.q_des, want.q_des, rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(got.dq_des, want.dq_des, rtol=1e-10, atol=ATOL)
        np.testing.assert_allclose(got.torques, want.torques, rtol=1e-10, atol=1e-11)
        np.testing.assert_allclose(new.params, ref.params, rtol=1e-10, atol=ATOL)
    assert "stance" in statuses and any(s.endswith("+saturated") for s in statuses)
    assert new.params.tolist() != init.tolist()  # adaptation happened and was compared


def test_trot_tick_matches_reference_tightly():
    """The benchmark tick itself (well-conditioned): equal to 1e-12 over a full swing."""
    new, ref = ctl.SwingController(), ref_ctl.SwingController()
    for tick in bench_step.trot_ticks():
        got, want = new.step(**tick), ref.step(**tick)
        assert got.leg_status == want.leg_status
        for a, b in zip(got[:3], want[:3], strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=ATOL)
    np.testing.assert_allclose(new.params, ref.params, rtol=0, atol=ATOL)


def _good_step_args() -> dict:
    base_pos = np.array([0.0, 0.0, 0.24])
    return {
        "dt": 0.002, "q": STANDING_JOINT_POSITIONS, "dq": np.zeros(12),
        "base_pos": base_pos, "base_R": np.eye(3),
        "base_lin_vel_world": np.zeros(3), "base_ang_vel_world": np.zeros(3),
        "swing_mask": np.ones(4, dtype=bool),
        "foot_pos_ref": ctl.foot_positions_world(STANDING_JOINT_POSITIONS, base_pos, np.eye(3)),
        "foot_vel_ref": np.zeros((4, 3)), "foot_acc_ref": np.zeros((4, 3)),
    }  # fmt: skip


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"q": np.full(12, np.nan), "dq": np.zeros(5)}, "^q:"),
        ({"dq": np.zeros(5), "base_R": np.zeros((3, 3))}, "^dq:"),
        ({"foot_vel_ref": np.full((4, 3), np.inf), "base_pos": np.zeros(2)}, "^foot_vel_ref:"),
        ({"base_ang_vel_world": ["a", "b", "c"]}, "base_ang_vel_world|could not convert"),
        ({"base_R": np.diag([1.0, 1.0, -1.0])}, "^base_R: not a rotation"),
    ],
)
def test_bad_inputs_report_the_first_bad_argument_like_the_reference(change, match):
    args = _good_step_args()
    args.update(change)
    with pytest.raises(ValueError, match=match):
        ctl.SwingController().step(**args)
    with pytest.raises(ValueError, match=match):
        ref_ctl.SwingController().step(**args)


def test_rotation_is_only_checked_when_a_leg_swings_like_the_reference():
    args = _good_step_args()
    args["swing_mask"] = np.zeros(4, dtype=bool)
    args["base_R"] = 2.0 * np.eye(3)
    got = ctl.SwingController().step(**args)
    want = ref_ctl.SwingController().step(**args)
    assert got.leg_status == want.leg_status == ("stance",) * 4
    np.testing.assert_array_equal(got.torques, want.torques)


def test_adaptive_step_public_api_matches_reference():
    """The public AdaptiveComputedTorque.step/torque (validated wrappers) on a leg alone."""
    rng = np.random.default_rng(4)
    for law in ad.LAWS:
        cfg, ref_cfg = ad.AdaptiveConfig(law=law), ref_ad.AdaptiveConfig(law=law)
        init = 2.0 * dyn.urdf_parameters(1)
        new = ad.AdaptiveComputedTorque(1, cfg, init)
        ref = ref_ad.AdaptiveComputedTorque(1, ref_cfg, init)
        for n in range(40):
            q = _random_leg_state(rng, 1)
            dq, q_off, dq_des, ddq_des = rng.normal(size=(4, 3))
            gravity = rng.normal(scale=5.0, size=3)
            ddq = rng.normal(size=3) if n % 2 else None
            args = (q, dq, q + 0.05 * q_off, dq_des, ddq_des)
            np.testing.assert_allclose(
                new.torque(*args, gravity_base=gravity),
                ref.torque(*args, gravity_base=gravity),
                rtol=0,
                atol=ATOL,
            )
            got = new.step(
                *args, 0.002, ddq=ddq, gravity_base=gravity, torque_limit=TORQUE_LIMIT_NM
            )
            want = ref.step(
                *args, 0.002, ddq=ddq, gravity_base=gravity, torque_limit=TORQUE_LIMIT_NM
            )
            assert got.status == want.status
            np.testing.assert_allclose(got.torque, want.torque, rtol=0, atol=ATOL)
            np.testing.assert_allclose(got.params, want.params, rtol=0, atol=ATOL)
