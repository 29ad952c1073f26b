"""Joint-torque rows of the convex MPC (solo_mpc.convex_mpc.TorqueRows) and their use by the
stance controller (StanceControllerConfig.mpc_torque_limits)."""

import numpy as np
import pytest

from solo_mpc.bench import trot_schedule
from solo_mpc.controller import StanceController, StanceControllerConfig
from solo_mpc.convex_mpc import STATUS_SOLVED, ConvexMpc, MpcConfig, TorqueRows
from solo_mpc.reference import reference_trajectory
from solo_mpc.stance import StanceTorqueMapper
from solo_msgs_py.robot import standing_configuration

K = 16
DT = 0.02
HEIGHT = 0.2389  # m, standing base height of standing_configuration()
UNTIMED = MpcConfig(time_limit_s=10.0)  # results independent of the machine load
TIGHT = MpcConfig(eps_abs=1e-8, eps_rel=1e-8, max_iter=50000, time_limit_s=10.0)
TORQUE_TOL = 0.02  # Nm, solver tolerance on a torque row at eps 1e-4


@pytest.fixture(scope="module")
def mapper() -> StanceTorqueMapper:
    return StanceTorqueMapper()


def _problem(mapper, cmd=(0.0, 0.0, 0.0), vz=0.0):
    """A standing robot's MPC inputs: x0, x_ref, feet about the CoM, gain and offset."""
    q_pin = standing_configuration()
    feet = mapper.foot_positions(q_pin) - q_pin[:3]
    x0 = np.zeros(12)
    x0[3:6] = q_pin[:3]
    x0[9:12] = [cmd[0], cmd[1], vz]
    x_ref = reference_trajectory(x0, cmd[:2], cmd[2], K, DT, HEIGHT)
    gain, offset = mapper.force_to_torque(q_pin)
    return x0, x_ref, feet, gain, offset


def _torques(result, gain, offset):
    return offset + np.einsum("ijk,ik->ij", gain, result.forces)


def test_force_to_torque_is_the_mapping_of_the_stance_torques(mapper):
    """offset + gain f equals StanceTorqueMapper.torques (checked against pinocchio ABA in
    test_mpc_stance) for random forces, unclipped."""
    rng = np.random.default_rng(3)
    q_pin = standing_configuration()
    q_pin[7:] += rng.uniform(-0.2, 0.2, 12)
    gain, offset = mapper.force_to_torque(q_pin)
    for _ in range(5):
        forces = rng.uniform(-3.0, 3.0, (4, 3)) + [0.0, 0.0, 6.0]
        expected = mapper.torques(q_pin, forces, np.ones(4, bool)).tau_unclipped
        np.testing.assert_allclose(
            (offset + np.einsum("ijk,ik->ij", gain, forces)).ravel(), expected, atol=1e-12
        )


def test_force_to_torque_equals_a_finite_difference_of_the_torques(mapper):
    q_pin = standing_configuration()
    gain, offset = mapper.force_to_torque(q_pin)
    base = np.tile([0.0, 0.0, 6.0], (4, 1))
    tau0 = mapper.torques(q_pin, base, np.ones(4, bool)).tau_unclipped.reshape(4, 3)
    for axis in range(3):
        pushed = base.copy()
        pushed[:, axis] += 1e-3
        tau = mapper.torques(q_pin, pushed, np.ones(4, bool)).tau_unclipped.reshape(4, 3)
        np.testing.assert_allclose((tau - tau0) / 1e-3, gain[:, :, axis], atol=1e-9)
    np.testing.assert_allclose(tau0 - np.einsum("ijk,ik->ij", gain, base), offset, atol=1e-12)


@pytest.mark.parametrize("limit", [0.6, 0.45])
def test_rows_keep_step_0_torques_within_their_bounds(mapper, limit):
    """A sideways lunge asks for more knee and abduction torque than ``limit``; with the rows
    every stance joint stays within it, without them some joint does not."""
    mpc = ConvexMpc(UNTIMED)
    x0, x_ref, feet, gain, offset = _problem(mapper, cmd=(0.0, 0.4, 0.0), vz=-0.3)
    contact = np.ones((K, 4), dtype=bool)
    free = mpc.solve(x0, x_ref, feet, contact)
    assert np.abs(_torques(free, gain, offset)).max() > limit + 0.1
    rows = TorqueRows(gain, -limit - offset, limit - offset)
    mpc.reset()
    bounded = mpc.solve(x0, x_ref, feet, contact, rows)
    assert bounded.status == STATUS_SOLVED, bounded.solver_status
    assert np.abs(_torques(bounded, gain, offset)).max() <= limit + TORQUE_TOL
    # The rows bind step 0 only: later steps may plan beyond them.
    assert bounded.forces_horizon.shape == (K, 4, 3)


def test_inactive_rows_leave_the_solution_unchanged(mapper):
    """Bounds far from anything the solution needs: the same forces as without rows (tight
    tolerances, so that only the optimum is compared)."""
    x0, x_ref, feet, gain, offset = _problem(mapper, cmd=(0.2, 0.0, 0.0))
    contact = trot_schedule(0.05, K, DT)
    without = ConvexMpc(TIGHT).solve(x0, x_ref, feet, contact)
    rows = TorqueRows(gain, np.full((4, 3), -50.0), np.full((4, 3), 50.0))
    with_rows = ConvexMpc(TIGHT).solve(x0, x_ref, feet, contact, rows)
    np.testing.assert_allclose(with_rows.forces_horizon, without.forces_horizon, atol=1e-3)


def test_swing_feet_rows_are_ignored_and_impossible_bounds_are_widened(mapper):
    """Bounds that exclude even a stance foot's least normal force (0, 0, f_min) are widened
    to admit it, so the problem stays feasible; a swing foot's rows constrain nothing."""
    mpc = ConvexMpc(UNTIMED)
    x0, x_ref, feet, gain, offset = _problem(mapper)
    contact = trot_schedule(0.05, K, DT)
    stance = contact[0]
    assert stance.any() and not stance.all()
    impossible = TorqueRows(gain, np.full((4, 3), 5.0), np.full((4, 3), 5.0))
    result = mpc.solve(x0, x_ref, feet, contact, impossible)
    assert result.status == STATUS_SOLVED, result.solver_status
    least = gain[:, :, 2] * mpc.config.f_min  # T_i @ (0, 0, f_min)
    torque = np.einsum("ijk,ik->ij", gain, result.forces)
    low, high = np.minimum(least, 5.0), np.maximum(least, 5.0)
    assert np.all(torque[stance] >= low[stance] - TORQUE_TOL)
    assert np.all(torque[stance] <= high[stance] + TORQUE_TOL)
    assert np.all(result.forces[~stance] == 0.0)
    assert np.all(result.forces[stance, 2] >= mpc.config.f_min - 0.02)


@pytest.mark.parametrize(
    ("field", "bad", "message"),
    [
        ("force_to_torque", np.zeros((4, 3)), "torque_rows.force_to_torque must have shape"),
        ("force_to_torque", np.full((4, 3, 3), np.nan), "force_to_torque must be finite"),
        ("force_to_torque", np.full((4, 3, 3), 1e3), "within"),
        ("lower", np.zeros(12), "torque_rows.lower must have shape"),
        ("upper", np.full((4, 3), np.nan), "torque_rows.upper must not be NaN"),
        ("upper", np.full((4, 3), -2.0), "lower must be <= torque_rows.upper"),
        ("lower", [["a"] * 3] * 4, "torque_rows.lower must be real numbers"),
    ],
)
def test_torque_rows_reject_bad_input_naming_the_field(field, bad, message):
    good = {
        "force_to_torque": np.zeros((4, 3, 3)),
        "lower": np.full((4, 3), -1.0),
        "upper": np.full((4, 3), 1.0),
    }
    good[field] = bad
    with pytest.raises(ValueError, match=message):
        TorqueRows(**good)


def test_solve_rejects_torque_rows_of_the_wrong_type(mapper):
    x0, x_ref, feet, _, _ = _problem(mapper)
    with pytest.raises(ValueError, match="torque_rows must be a TorqueRows"):
        ConvexMpc(UNTIMED).solve(x0, x_ref, feet, np.ones((K, 4), bool), np.zeros((4, 3, 3)))


def test_infinite_bounds_are_accepted():
    rows = TorqueRows(np.zeros((4, 3, 3)), np.full((4, 3), -np.inf), np.full((4, 3), np.inf))
    assert np.all(np.isinf(rows.upper))


def _standing_update(controller, cmd=(0.0, 0.0, 0.0), lin_vel=(0.0, 0.0, 0.0)):
    q = standing_configuration()
    return controller.update(
        t=0.0,
        base_pos=q[:3],
        base_quat_xyzw=q[3:7],
        base_lin_vel_world=np.asarray(lin_vel, dtype=float),
        base_ang_vel_world=np.zeros(3),
        q=q[7:],
        contact_schedule=np.ones((K, 4), dtype=bool),
        footholds_world=controller.mapper.foot_positions(q),
        cmd=np.asarray(cmd, dtype=float),
        body_height=HEIGHT,
    )


def test_the_controller_plans_within_the_limit_less_the_margin():
    """A hard sideways lunge on a robot with 1 Nm motors: the MPC's step-0 forces map to
    torques within 1 - margin, where the same controller without the rows plans beyond 1."""
    config = StanceControllerConfig(torque_limit=1.0, mpc_torque_margin=0.2)
    lunge = {"cmd": (0.0, 0.5, 0.0), "lin_vel": (0.0, -0.4, -0.3)}
    q_pin = standing_configuration()
    limited = StanceController(config, UNTIMED)
    gain, offset = limited.mapper.force_to_torque(q_pin)
    out = _standing_update(limited, **lunge)
    assert out.mpc.status == STATUS_SOLVED
    assert np.abs(offset + np.einsum("ijk,ik->ij", gain, out.forces)).max() <= 0.8 + TORQUE_TOL
    free = StanceController(
        StanceControllerConfig(torque_limit=1.0, mpc_torque_limits=False), UNTIMED
    )
    out = _standing_update(free, **lunge)
    assert np.abs(offset + np.einsum("ijk,ik->ij", gain, out.forces)).max() > 1.0


def test_without_torque_limits_the_controller_solves_the_plain_mpc():
    """mpc_torque_limits False: the MPC is asked without rows."""
    config = StanceControllerConfig(mpc_torque_limits=False)
    controller = StanceController(config, UNTIMED)
    rows_seen = []
    original = controller.mpc.solve

    def spy(*args):
        rows_seen.append(args[4])
        return original(*args)

    controller.mpc.solve = spy
    out = _standing_update(controller, cmd=(0.2, 0.0, 0.0))
    assert rows_seen == [None]
    plain = _standing_update(StanceController(config, UNTIMED), cmd=(0.2, 0.0, 0.0))
    np.testing.assert_array_equal(out.forces, plain.forces)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mpc_torque_margin", -0.1),
        ("mpc_torque_margin", 2.7),
        ("mpc_torque_margin", float("nan")),
        ("mpc_torque_limits", 1),
    ],
)
def test_config_rejects_bad_torque_limit_settings(field, value):
    with pytest.raises(ValueError, match=field):
        StanceControllerConfig(**{field: value})
