"""Analytic leg kinematics against pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solo_msgs_py.robot import FOOT_NAMES, JOINT_POSITION_LIMITS, LEGS, STANDING_JOINT_POSITIONS
from solo_swing import kinematics as kin

LIMITS = np.array([JOINT_POSITION_LIMITS[k] for k in ("HAA", "HFE", "KFE")])


def _random_q12(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-np.tile(LIMITS, 4), np.tile(LIMITS, 4))


def test_foot_positions_and_jacobians_match_pinocchio(pin_model, pin_data, floating_q):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q12 = _random_q12(rng)
        q = floating_q(q12)
        pin.forwardKinematics(pin_model, pin_data, q)
        pin.updateFramePlacements(pin_model, pin_data)
        pin.computeJointJacobians(pin_model, pin_data, q)
        p4 = kin.all_foot_positions(q12)
        j4 = kin.all_foot_jacobians(q12)
        for i, name in enumerate(FOOT_NAMES):
            fid = pin_model.getFrameId(name)
            np.testing.assert_allclose(p4[i], pin_data.oMf[fid].translation, atol=1e-12)
            jac = pin.getFrameJacobian(pin_model, pin_data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(j4[i], jac[:3, 6 + 3 * i : 9 + 3 * i], atol=1e-12)
            # No other joint moves this foot.
            others = np.delete(jac[:3, 6:], np.s_[3 * i : 3 * i + 3], axis=1)
            np.testing.assert_allclose(others, 0.0, atol=1e-15)


@pytest.mark.parametrize("leg", LEGS)
def test_jacobian_dot_matches_finite_differences(leg):
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(20):
        q = rng.uniform(-LIMITS, LIMITS)
        dq = rng.uniform(-10.0, 10.0, 3)
        fd = (kin.foot_jacobian(leg, q + h * dq) - kin.foot_jacobian(leg, q - h * dq)) / (2 * h)
        np.testing.assert_allclose(kin.foot_jacobian_dot(leg, q, dq), fd, atol=1e-8)


@pytest.mark.parametrize("leg", range(4))
@pytest.mark.parametrize("knee", ["negative", "positive"])
def test_ik_inverts_fk_on_each_branch(leg, knee):
    rng = np.random.default_rng(2 + leg)
    sign = -1.0 if knee == "negative" else 1.0
    n_checked = 0
    while n_checked < 100:
        q = rng.uniform(-LIMITS, LIMITS)
        q[2] = sign * abs(q[2])
        # The IK keeps the foot below the HFE axis (u_z < 0); skip the other half-space
        # and near-straight knees where the branch is ill-defined.
        u_z = -0.16 * np.cos(q[1]) - 0.16 * np.cos(q[1] + q[2])
        if u_z > -0.01 or abs(q[2]) < 1e-3:
            continue
        res = kin.inverse_kinematics(leg, kin.foot_position(leg, q), knee=knee)
        assert res.status == kin.IK_OK
        np.testing.assert_allclose(res.q, q, atol=1e-9)
        assert res.residual < 1e-12
        n_checked += 1


def test_default_knee_matches_standing_pose():
    for i in range(4):
        q_stand = STANDING_JOINT_POSITIONS[3 * i : 3 * i + 3]
        res = kin.inverse_kinematics(i, kin.foot_position(i, q_stand))
        np.testing.assert_allclose(res.q, q_stand, atol=1e-12)


@pytest.mark.parametrize(
    "target",
    [
        [0.1946 + 1.0, 0.0875, -0.5],  # far out of reach
        [0.1946, 0.0875, 0.0],  # on the HAA axis: inside the lateral-offset cylinder
        [0.1946, 0.0875 + 0.0594, 0.0],  # exactly at the offset: foot level with the hip
        [0.1946, 0.0875 + 0.05945, -1e-12],
    ],
)
def test_unreachable_target_is_clamped_never_nan(target):
    res = kin.inverse_kinematics("FL", np.array(target))
    assert np.all(np.isfinite(res.q))
    assert np.isfinite(res.residual)
    if np.linalg.norm(np.array(target) - kin.hip_position("FL")) > 0.33:
        assert res.status == kin.IK_CLAMPED
        assert res.residual > 0.5


def test_clamped_reach_points_towards_target():
    target = kin.hip_position("HR") + np.array([0.3, -0.2, -0.4])
    res = kin.inverse_kinematics("HR", target)
    assert res.status == kin.IK_CLAMPED
    reached = kin.foot_position("HR", res.q)
    # Fully stretched leg, sagittal reach = l2 + l3.
    assert abs(res.q[2]) < 1e-3
    assert np.linalg.norm(reached - target) < np.linalg.norm(target - kin.hip_position("HR"))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: kin.foot_position("XX", np.zeros(3)), "leg"),
        (lambda: kin.foot_position(4, np.zeros(3)), "leg"),
        (lambda: kin.foot_position(0, np.zeros(2)), "q_leg"),
        (lambda: kin.foot_jacobian(0, np.array([0.0, np.nan, 0.0])), "q_leg"),
        (lambda: kin.foot_jacobian_dot(0, np.zeros(3), np.full(3, np.inf)), "dq_leg"),
        (lambda: kin.inverse_kinematics(0, np.zeros(3), knee="up"), "knee"),
        (lambda: kin.inverse_kinematics(0, np.zeros(4)), "p_base"),
        (lambda: kin.all_foot_positions(np.zeros(11)), "q12"),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_all_foot_positions_equal_the_per_leg_positions_bit_for_bit():
    rng = np.random.default_rng(12)
    for q in [STANDING_JOINT_POSITIONS, *STANDING_JOINT_POSITIONS + rng.uniform(-1, 1, (500, 12))]:
        per_leg = np.stack([kin.foot_position(i, q[3 * i : 3 * i + 3]) for i in range(4)])
        np.testing.assert_array_equal(kin.all_foot_positions(q), per_leg)


@pytest.mark.parametrize("q", [np.zeros(11), np.full(12, np.nan)])
def test_all_foot_positions_reject_bad_joints_like_check_vector(q):
    with pytest.raises(ValueError, match="q12") as expected:
        kin.check_vector("q12", q, 12)
    with pytest.raises(ValueError, match="q12") as got:
        kin.all_foot_positions(q)
    assert str(got.value) == str(expected.value)
