"""Property tests of the MPC inputs (ConvexMpc.solve, StanceController.update / torques).

- x0 / x_ref / foot positions / contact of wrong shapes, with NaN/inf or of non-numeric data
  raise ValueError naming the argument;
- valid random inputs (random contact schedules, states near standing) give a result with a
  documented status whose forces satisfy the friction pyramid and the normal-force bounds
  within tolerance and are exactly zero for swing feet; never an exception.

Regression tests of the bugs these properties found (unguarded conversions, OSQP update errors
ignored) are at the end.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from solo_mpc import convex_mpc
from solo_mpc.controller import StanceController
from solo_mpc.convex_mpc import (
    SOLVER_STATUS_UPDATE_FAILED,
    STATUS_FALLBACK_SHIFTED,
    STATUS_FALLBACK_STATIC,
    STATUS_SOLVED,
    STATUS_SOLVED_INACCURATE,
    ConvexMpc,
    MpcConfig,
)
from solo_msgs_py.robot import STANDING_BASE_HEIGHT, STANDING_JOINT_POSITIONS

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
K = MpcConfig().horizon_steps
STATUSES = (
    STATUS_SOLVED,
    STATUS_SOLVED_INACCURATE,
    STATUS_FALLBACK_SHIFTED,
    STATUS_FALLBACK_STATIC,
)
FORCE_TOLERANCE = 0.05  # N, = MpcConfig.inaccurate_tolerance: accepted constraint violation
# Largest magnitude of the drawn finite values: far beyond the MPC's input bounds
# (convex_mpc.MAX_ABS_*), which reject them by name; states near standing stay far below.
BIG = 1e300
NOMINAL_FEET = np.array(
    [[0.19, 0.15, -0.24], [0.19, -0.15, -0.24], [-0.19, 0.15, -0.24], [-0.19, -0.15, -0.24]]
)  # m, world frame, relative to the CoM


@pytest.fixture(scope="module")
def mpc() -> ConvexMpc:
    return ConvexMpc()


@pytest.fixture(scope="module")
def controller() -> StanceController:
    return StanceController()


def _standing_x0() -> np.ndarray:
    x0 = np.zeros(12)
    x0[5] = STANDING_BASE_HEIGHT
    return x0


def _valid_args() -> dict[str, Any]:
    x0 = _standing_x0()
    return {
        "x0": x0,
        "x_ref": np.tile(x0, (K, 1)),
        "foot_positions": NOMINAL_FEET,
        "contact": np.ones((K, 4), dtype=bool),
    }


# --------------------------------------------------------------------------- bad inputs
finite_big = st.floats(-BIG, BIG)
junk = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**60), 2**60) | st.text(max_size=3)
    | st.integers(-(10**400), 10**400) | st.complex_numbers(max_magnitude=2)
    | st.floats(allow_nan=True, allow_infinity=True),
    lambda c: st.lists(c, max_size=5) | st.dictionaries(st.text(max_size=2), c, max_size=2),
    max_leaves=20,
)  # fmt: skip
wrong_shapes = hnp.arrays(
    np.float64,
    hnp.array_shapes(min_dims=0, max_dims=3, max_side=17),
    elements=st.floats(allow_nan=True, allow_infinity=True) | finite_big,
)
odd_dtypes = hnp.arrays(
    st.sampled_from([np.int64, np.bool_, np.dtype("U2"), np.float32, np.complex128]),
    hnp.array_shapes(min_dims=1, max_dims=3, max_side=17),
)
bad_values = junk | wrong_shapes | odd_dtypes


def _with_non_finite(shape: tuple[int, ...]) -> st.SearchStrategy:
    """Right shape, one entry NaN or ±inf."""

    @st.composite
    def draw(d) -> np.ndarray:
        arr = np.zeros(shape) + d(hnp.arrays(np.float64, shape, elements=st.floats(-1.0, 1.0)))
        index = tuple(d(st.integers(0, n - 1)) for n in shape)
        arr[index] = d(st.sampled_from([math.nan, math.inf, -math.inf]))
        return arr

    return draw()


@SETTINGS
@given(argument=st.sampled_from(["x0", "x_ref", "foot_positions", "contact"]), value=bad_values)
def test_bad_argument_is_a_value_error_naming_it(mpc, argument, value):
    args = {**_valid_args(), argument: value}
    try:
        result = mpc.solve(**args)
    except ValueError as exc:
        assert str(exc).startswith(argument), str(exc)
        return
    # Accepted: only data that is a valid input (e.g. a 0/1 contact array, ints, a 13-state).
    assert result.status in STATUSES


@SETTINGS
@given(st.data())
def test_non_finite_entry_is_a_value_error_naming_it(mpc, data):
    shapes = {"x0": (12,), "x_ref": (K, 12), "foot_positions": (K, 4, 3)}
    argument = data.draw(st.sampled_from(sorted(shapes)))
    value = data.draw(_with_non_finite(shapes[argument]))
    with pytest.raises(ValueError, match=rf"^{argument}"):
        mpc.solve(**{**_valid_args(), argument: value})


# --------------------------------------------------------------------------- valid inputs
@st.composite
def near_standing(draw) -> dict[str, np.ndarray]:
    """A state within a few cm / degrees of standing, a reference near it, feet near their
    nominal positions and an arbitrary contact schedule."""
    small = st.floats(-1.0, 1.0)
    noise = draw(hnp.arrays(np.float64, 12, elements=small))
    scale = np.array([0.2, 0.2, math.pi, 0.05, 0.05, 0.03, 1.0, 1.0, 1.0, 0.5, 0.5, 0.3])
    x0 = _standing_x0() + scale * noise
    ref_noise = draw(hnp.arrays(np.float64, (K, 12), elements=small))
    x_ref = x0 + 0.2 * scale * ref_noise
    feet = NOMINAL_FEET + 0.03 * draw(hnp.arrays(np.float64, (K, 4, 3), elements=small))
    contact = draw(hnp.arrays(np.bool_, (K, 4)))
    if draw(st.booleans()):  # 13-state form
        x0 = np.append(x0, 1.0)
    return {"x0": x0, "x_ref": x_ref, "foot_positions": feet, "contact": contact}


def _check_forces(forces: np.ndarray, contact: np.ndarray, config: MpcConfig) -> None:
    """(..., 4, 3) forces: pyramid and normal bounds on stance feet, exact zeros on swing."""
    fx, fy, fz = forces[..., 0], forces[..., 1], forces[..., 2]
    stance = contact.astype(bool)
    tol = FORCE_TOLERANCE
    assert np.all(np.isfinite(forces))
    assert np.all(np.where(stance, np.abs(fx) - config.mu * fz, 0.0) <= tol)
    assert np.all(np.where(stance, np.abs(fy) - config.mu * fz, 0.0) <= tol)
    assert np.all(np.where(stance, config.f_min - fz, 0.0) <= tol)
    assert np.all(np.where(stance, fz - config.f_max, 0.0) <= tol)
    assert np.all(forces[~stance] == 0.0)


@SETTINGS
@given(inputs=st.lists(near_standing(), min_size=1, max_size=3))
def test_valid_inputs_give_feasible_forces(mpc, inputs):
    for args in inputs:  # several in a row: warm start and shifted fallback are exercised
        result = mpc.solve(**args)
        assert result.status in STATUSES
        assert result.used_fallback == (
            result.status in (STATUS_FALLBACK_SHIFTED, STATUS_FALLBACK_STATIC)
        )
        assert result.forces_horizon.shape == (K, 4, 3)
        _check_forces(result.forces_horizon, args["contact"], mpc.config)
        np.testing.assert_array_equal(result.forces, result.forces_horizon[0])


# --------------------------------------------------------------------------- StanceController
def _controller_args() -> dict[str, Any]:
    return {
        "t": 0.0,
        "base_pos": np.array([0.0, 0.0, STANDING_BASE_HEIGHT]),
        "base_quat_xyzw": np.array([0.0, 0.0, 0.0, 1.0]),
        "base_lin_vel_world": np.zeros(3),
        "base_ang_vel_world": np.zeros(3),
        "q": np.array(STANDING_JOINT_POSITIONS),
        "contact_schedule": np.ones((K, 4), dtype=bool),
        "footholds_world": NOMINAL_FEET + [0.0, 0.0, STANDING_BASE_HEIGHT],
        "cmd": np.zeros(3),
        "body_height": STANDING_BASE_HEIGHT,
    }


CONTROLLER_ARRAYS = {
    "base_pos": 3,
    "base_quat_xyzw": 4,
    "base_lin_vel_world": 3,
    "base_ang_vel_world": 3,
    "q": 12,
    "cmd": 3,
    "footholds_world": (4, 3),
    "contact_schedule": (K, 4),
}


@SETTINGS
@given(argument=st.sampled_from(sorted(CONTROLLER_ARRAYS)), value=bad_values, t=st.floats(0, 10))
def test_controller_bad_argument_is_a_value_error_naming_it(controller, argument, value, t):
    controller.reset()
    args = {**_controller_args(), argument: value, "t": t}
    try:
        update = controller.update(**args)
    except ValueError as exc:
        # The MPC reports a bad schedule as "contact"; a tilted quaternion as "base pitch".
        names = {argument, "contact" if argument == "contact_schedule" else argument}
        if argument == "base_quat_xyzw":
            names.add("base pitch")
        assert any(str(exc).startswith(n) for n in names), str(exc)
        return
    assert update.mpc.status in STATUSES


@st.composite
def controller_inputs(draw) -> dict[str, Any]:
    small = st.floats(-1.0, 1.0)
    args = _controller_args()
    args["base_pos"] = args["base_pos"] + 0.03 * draw(hnp.arrays(np.float64, 3, elements=small))
    axis_angle = 0.2 * draw(hnp.arrays(np.float64, 3, elements=small))
    angle = float(np.linalg.norm(axis_angle))
    axis = axis_angle / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
    args["base_quat_xyzw"] = np.append(axis * math.sin(angle / 2), math.cos(angle / 2))
    args["base_lin_vel_world"] = 0.3 * draw(hnp.arrays(np.float64, 3, elements=small))
    args["base_ang_vel_world"] = 0.5 * draw(hnp.arrays(np.float64, 3, elements=small))
    args["q"] = args["q"] + 0.1 * draw(hnp.arrays(np.float64, 12, elements=small))
    args["contact_schedule"] = draw(hnp.arrays(np.bool_, (K, 4)))
    args["cmd"] = np.array([0.5, 0.3, 1.0]) * draw(hnp.arrays(np.float64, 3, elements=small))
    args["body_height"] = draw(st.floats(0.15, 0.3))
    return args


@SETTINGS
@given(inputs=st.lists(controller_inputs(), min_size=1, max_size=3), dt=st.floats(0.0, 0.05))
def test_controller_valid_inputs_give_feasible_forces(controller, inputs, dt):
    controller.reset()
    for i, args in enumerate(inputs):
        update = controller.update(**{**args, "t": i * dt})
        assert update.mpc.status in STATUSES
        if update.solved:
            _check_forces(update.forces, args["contact_schedule"][0], controller.mpc_config)
        mask = args["contact_schedule"][0]
        torques = controller.torques(args["q"], args["base_pos"], args["base_quat_xyzw"], mask)
        assert np.all(np.isfinite(torques.tau))
        assert np.all(np.abs(torques.tau) <= controller.config.torque_limit)
        assert np.all(torques.tau.reshape(4, 3)[~mask] == 0.0)


# --------------------------------------------------------------------------- regressions
@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("x0", ["a"] * 12),
        ("x0", {"roll": 0.0}),
        ("x_ref", [[0.0] * 12, [0.0]]),
        ("foot_positions", [[10**400, 0, 0]] * 4),
        ("contact", [[True] * 4, [True]]),
        ("x0", np.full(12, 1 + 2j)),
        ("foot_positions", [[None, 0, 0]] * 4),
    ],
)
def test_non_numeric_input_is_a_named_value_error(mpc, argument, value):
    with pytest.raises(ValueError, match=rf"^{argument}"):
        mpc.solve(**{**_valid_args(), argument: value})


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("t", None),
        ("t", "x"),
        ("t", 10**400),
        ("body_height", None),
        ("body_height", [0.2]),
        ("body_height", True),
        ("contact_schedule", [[True] * 4, [True]]),
        ("footholds_world", NOMINAL_FEET + 1e20),
        ("cmd", [1e3, 0.0, 0.0]),
        ("base_lin_vel_world", [0.0, 0.0, 1e100]),
    ],
)
def test_controller_bad_inputs_are_named_value_errors(controller, argument, value):
    controller.reset()
    with pytest.raises(ValueError, match=rf"^{argument}"):
        controller.update(**{**_controller_args(), argument: value})


def _fresh_solution(args: dict[str, Any], solves: int = 1) -> np.ndarray:
    """(4, 3) forces of a new MPC's ``solves``-th solve of ``args`` in a row: the reference.

    The answer depends on the warm start at OSQP's tolerance (~0.02 N), hence the count.
    """
    mpc = ConvexMpc(MpcConfig(time_limit_s=1.0))
    for _ in range(solves):
        result = mpc.solve(**args)
    assert result.status == STATUS_SOLVED
    return result.forces


FORCE_MATCH_TOL = 1e-9  # N: the same problem from the same warm start gives the same answer


@pytest.mark.parametrize(
    ("argument", "index", "value"),
    [
        ("x0", 9, 1e100),  # m/s
        ("x0", 3, 1e35),  # m, beyond OSQP_INFTY
        ("x_ref", (5, 0), 1e50),  # rad
        ("foot_positions", (0, 2), -1e20),  # m
        ("foot_positions", (3, 0), 11.0),  # m, just beyond MAX_ABS_FOOT_OFFSET
    ],
)
def test_huge_finite_inputs_are_rejected_and_do_not_poison_the_solver(argument, index, value):
    mpc = ConvexMpc(MpcConfig(time_limit_s=1.0))  # s: no time-limit fallback on a busy machine
    good = _valid_args()
    good["foot_positions"] = np.broadcast_to(NOMINAL_FEET, (K, 4, 3))
    assert mpc.solve(**good).status == STATUS_SOLVED
    bad = {**good, argument: good[argument].copy()}
    bad[argument][index] = value
    with pytest.raises(ValueError, match=rf"^{argument}\[.*beyond the MPC's bound"):
        mpc.solve(**bad)
    # The rejected call changed nothing: this is the second solve of a fresh MPC.
    result = mpc.solve(**good)
    assert result.status == STATUS_SOLVED
    np.testing.assert_allclose(result.forces, _fresh_solution(good, 2), atol=FORCE_MATCH_TOL)


@pytest.mark.parametrize("reset", [False, True])
@pytest.mark.parametrize(
    ("argument", "scale", "refused"), [("x0", 1e100, "q/l/u"), ("foot_positions", 1e20, "Ax")]
)
def test_a_refused_osqp_update_is_a_fallback_and_the_solver_recovers(
    monkeypatch, argument, scale, refused, reset
):
    """With the input bounds lifted, OSQP itself refuses the data: the solve must say so and
    fall back (never return the previous problem's answer as solved), and the next valid
    solve, with or without reset(), must be solved with the right forces."""
    monkeypatch.setattr(convex_mpc, "MAX_ABS_LINEAR_VELOCITY", math.inf)
    monkeypatch.setattr(convex_mpc, "MAX_ABS_FOOT_OFFSET", math.inf)
    mpc = ConvexMpc(MpcConfig(time_limit_s=1.0))
    good = _valid_args()
    expected = _fresh_solution(good)
    assert mpc.solve(**good).status == STATUS_SOLVED
    bad = dict(good)
    if argument == "x0":
        bad["x0"] = good["x0"].copy()
        bad["x0"][9] = scale  # m/s
    else:
        bad["foot_positions"] = NOMINAL_FEET * scale
    for _ in range(2):  # also from an already broken solver
        result = mpc.solve(**bad)
        assert result.used_fallback
        assert result.status in (STATUS_FALLBACK_SHIFTED, STATUS_FALLBACK_STATIC)
        assert result.solver_status.startswith(f"{SOLVER_STATUS_UPDATE_FAILED}: {refused}")
        assert np.all(np.isnan(result.states_horizon))
        _check_forces(result.forces_horizon, good["contact"], mpc.config)
    if reset:
        mpc.reset()
    # The solver is rebuilt and starts cold: this is the first solve of a fresh MPC.
    result = mpc.solve(**good)
    assert result.status == STATUS_SOLVED
    np.testing.assert_allclose(result.forces, expected, atol=FORCE_MATCH_TOL)
    # The standing robot's weight is carried: Σ f_z = m g within the solver tolerance.
    assert abs(result.forces[:, 2].sum() - mpc.config.mass * 9.81) < 0.5
