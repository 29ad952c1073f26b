"""Regression: the optimised solo_swing cores reproduce the pre-optimisation outputs.

``data/swing_regression.npz`` holds seeded random inputs and the outputs that the solo_swing
implementation BEFORE the per-tick speed-up (commit 52bec2d: per-call validation, the
per-parameter dynamics basis, numpy per link) gave for them. It was generated from a frozen
copy of that code, which this file replaced. Cases: leg kinematics, the analytic IK on every
knee branch, the damped 3x3 solve, the whole-body leg references of both IK methods, the
dynamics regressor and mass matrix, 60-tick ``SwingController`` sequences for every (adaptive
configuration, IK method) pair (random swing masks, tilts, far targets and fast joints, so new
swings, damped/clamped references and saturation all occur and the adaptation state is
compared), the realistic trot tick of ``bench_step`` over a whole swing, and the public
``AdaptiveComputedTorque`` API on one leg. The inputs are stored too, so a change to
``bench_step`` or to numpy's random streams does not move the oracle.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solo_msgs_py.robot import STANDING_JOINT_POSITIONS, TORQUE_LIMIT_NM
from solo_swing import adaptive as ad
from solo_swing import bench_step
from solo_swing import controller as ctl
from solo_swing import dynamics as dyn
from solo_swing import kinematics as kin
from solo_swing import whole_body_ik as wbik

DATA = Path(__file__).parent / "data" / "swing_regression.npz"
ATOL = 1e-12  # rad, rad/s, Nm, m and theta units: rounding on well-conditioned inputs
RTOL = 1e-12
NEAR_SINGULAR_RTOL = 1e-10  # damped (near-singular) solves amplify rounding
REGRESSOR_ATOL = 1e-11  # Nm per unit parameter: entries up to ~50
TORQUE_ATOL = 1e-11  # Nm, controller torques
DT = bench_step.CONTROL_DT  # s
N_KIN_PER_LEG = 25  # random joint states per leg
N_IK = 200  # random foot targets (legs in turn)
N_SOLVE = 150  # random (J, rhs) pairs, a third with J near singular
N_LEG_REFERENCES = 180  # random base states and foot references (legs and knees in turn)
N_REGRESSOR_PER_LEG = 15  # random joint states per leg
N_CONTROLLER_TICKS = 60
PARAMS_EVERY = 10  # ticks between stored controller estimates (errors persist in the state)
N_ADAPTIVE = 40  # AdaptiveComputedTorque steps per law
ADAPTIVE_LEG = 1  # the leg of the AdaptiveComputedTorque case
CONTROLLER_INIT_SCALE = 1.5  # initial estimates = scale * URDF parameters
ADAPTIVE_INIT_SCALE = 2.0
SEED = 7
# The oracle predates AdaptiveConfig.max_change_ratio: every case runs without the change box.
# Adaptive configurations of the controller sequences (the stored data lists them as JSON).
CONTROLLER_CONFIGS = {
    "default": {},
    "computed_torque": {"law": ad.LAW_COMPUTED_TORQUE},
    "axis_inertias_sigma": {"adapted": ad.ADAPT_AXIS_INERTIAS, "sigma": 0.5},
    "consistency_dead_zone": {"physical_consistency": True, "dead_zone": 0.05},
    "computed_torque_axis_inertias": {
        "law": ad.LAW_COMPUTED_TORQUE,
        "adapted": ad.ADAPT_AXIS_INERTIAS,
        "gamma_ct": 3.0,
    },
}
TICK_FIELDS = (
    "dt",
    "q",
    "dq",
    "base_pos",
    "base_R",
    "base_lin_vel_world",
    "base_ang_vel_world",
    "swing_mask",
    "foot_pos_ref",
    "foot_vel_ref",
    "foot_acc_ref",
)
# Tolerances (rtol, atol) per output field of each case.
KINEMATICS_TOL = {"position": (0.0, ATOL), "jacobian": (0.0, ATOL), "jdot_dq": (RTOL, ATOL)}
IK_TOL = {"q": (0.0, ATOL)}
SOLVE_TOL = {"x": (NEAR_SINGULAR_RTOL, ATOL)}
LEG_REFERENCE_TOL = dict.fromkeys(("q", "dq", "ddq"), (NEAR_SINGULAR_RTOL, ATOL))
REGRESSOR_TOL = {"y": (0.0, REGRESSOR_ATOL), "mass": (0.0, ATOL)}
CONTROLLER_TOL = {
    "q_des": (RTOL, ATOL),
    "dq_des": (NEAR_SINGULAR_RTOL, ATOL),
    "torques": (NEAR_SINGULAR_RTOL, TORQUE_ATOL),
    "params": (NEAR_SINGULAR_RTOL, ATOL),
}
TROT_TOL = dict.fromkeys(("q_des", "dq_des", "torques", "params"), (0.0, ATOL))
ADAPTIVE_TOL = dict.fromkeys(("torque", "step_torque", "params"), (0.0, ATOL))


# ---------------------------------------------------------------- random inputs (generator)


def _random_leg_state(rng: np.random.Generator, leg: int) -> np.ndarray:
    return STANDING_JOINT_POSITIONS[3 * leg : 3 * leg + 3] + rng.normal(scale=0.5, size=3)


def _rotation(rng: np.random.Generator, scale: float) -> np.ndarray:
    """Random rotation matrix near the identity (rotation vector of std ``scale`` rad)."""
    return bench_step._rotation(rng.normal(scale=scale, size=3) + 1e-9)


def _random_ticks(rng: np.random.Generator, n_ticks: int) -> list[dict]:
    """Trot ticks of bench_step with random masks, tilts, far targets and fast joints, so
    that new swings, damped/clamped references and saturation all occur."""
    ticks = []
    for k, tick in enumerate(bench_step.trot_ticks(n_ticks)):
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


def _stack_ticks(prefix: str, ticks: list[dict]) -> dict[str, np.ndarray]:
    return {f"{prefix}.{name}": np.array([t[name] for t in ticks]) for name in TICK_FIELDS}


def make_inputs() -> dict[str, np.ndarray]:
    """Seeded inputs of every case, keyed ``case.in.field``."""
    rng = np.random.default_rng(SEED)
    data: dict[str, np.ndarray] = {}

    legs = np.repeat(np.arange(4), N_KIN_PER_LEG)
    data["kin.in.leg"] = legs
    data["kin.in.q"] = np.array([_random_leg_state(rng, leg) for leg in legs])
    data["kin.in.dq"] = rng.normal(scale=5.0, size=(len(legs), 3))

    legs = np.arange(N_IK) % 4
    targets = [kin.foot_position(leg, _random_leg_state(rng, leg)) for leg in legs]
    scales = np.where(legs == 0, 0.2, 0.02)  # every fourth target far: the clamp is exercised
    data["ik.in.leg"] = legs
    data["ik.in.target"] = np.array(targets) + rng.normal(size=(N_IK, 3)) * scales[:, None]

    q = np.array([_random_leg_state(rng, n % 4) for n in range(N_SOLVE)])
    q[::3, 2] = rng.normal(scale=0.05, size=len(q[::3]))  # knee almost stretched: singular J
    data["solve.in.jac"] = np.array([kin.foot_jacobian(n % 4, q[n]) for n in range(N_SOLVE)])
    data["solve.in.rhs"] = rng.normal(size=(N_SOLVE, 3))

    legs = np.arange(N_LEG_REFERENCES) % 4
    q_cur = np.array([_random_leg_state(rng, leg) for leg in legs])
    q_cur[::7, 2] = rng.normal(scale=0.05, size=len(q_cur[::7]))  # near-singular J: damped
    rot = np.array([_rotation(rng, 0.3) for _ in legs])
    base_pos = rng.normal(size=(len(legs), 3))
    offset = (
        rng.normal(size=(len(legs), 3)) * np.where(np.arange(len(legs)) % 5, 0.03, 0.3)[:, None]
    )
    foot_base = np.array([kin.foot_position(leg, qc) for leg, qc in zip(legs, q_cur, strict=True)])
    data["wbik.in.leg"] = legs
    data["wbik.in.knee"] = np.array([kin.KNEE_BRANCHES[n % 3] for n in range(len(legs))])
    data["wbik.in.q_cur"] = q_cur
    data["wbik.in.base_R"] = rot
    data["wbik.in.base_pos"] = base_pos
    data["wbik.in.foot"] = base_pos + np.einsum("nij,nj->ni", rot, foot_base + offset)
    # base v, w, a, alpha and foot velocity, acceleration references
    data["wbik.in.motion"] = rng.normal(size=(len(legs), 6, 3))

    legs = np.repeat(np.arange(4), N_REGRESSOR_PER_LEG)
    data["reg.in.leg"] = legs
    data["reg.in.q"] = np.array([_random_leg_state(rng, leg) for leg in legs])
    data["reg.in.dq"] = rng.normal(scale=5.0, size=(len(legs), 2, 3))  # dq, dq_r
    data["reg.in.ddq_r"] = rng.normal(scale=50.0, size=(len(legs), 3))
    data["reg.in.has_gravity"] = np.arange(len(legs)) % 2 == 0  # else the default gravity
    data["reg.in.gravity"] = rng.normal(scale=5.0, size=(len(legs), 3))
    data["reg.in.theta"] = np.array(
        [dyn.urdf_parameters(leg) * rng.uniform(0.5, 2.0, dyn.N_PARAMS) for leg in legs]
    )

    truth = np.stack([dyn.urdf_parameters(i) for i in range(4)])
    data["ctl.in.initial_params"] = CONTROLLER_INIT_SCALE * truth
    data["ctl.in.adaptive_json"] = np.array(
        [json.dumps(kw, sort_keys=True) for kw in CONTROLLER_CONFIGS.values()]
    )
    data.update(_stack_ticks("ctl.in", _random_ticks(rng, N_CONTROLLER_TICKS)))
    data.update(_stack_ticks("trot.in", bench_step.trot_ticks()))

    data["adapt.in.initial_params"] = ADAPTIVE_INIT_SCALE * dyn.urdf_parameters(ADAPTIVE_LEG)
    for law in ad.LAWS:
        q = np.array([_random_leg_state(rng, ADAPTIVE_LEG) for _ in range(N_ADAPTIVE)])
        dq, q_off, dq_des, ddq_des = rng.normal(size=(4, N_ADAPTIVE, 3))
        data[f"adapt.{law}.in.joints"] = np.stack([q, dq, q + 0.05 * q_off, dq_des, ddq_des], 1)
        data[f"adapt.{law}.in.gravity"] = rng.normal(scale=5.0, size=(N_ADAPTIVE, 3))
        data[f"adapt.{law}.in.has_ddq"] = np.arange(N_ADAPTIVE) % 2 == 1  # else ddq=None
        data[f"adapt.{law}.in.ddq"] = rng.normal(size=(N_ADAPTIVE, 3))
    return data


# ---------------------------------------------------------------- outputs of the code under test


def kinematics_outputs(data: dict) -> dict[str, np.ndarray]:
    out: dict[str, list] = {"kin.position": [], "kin.jacobian": [], "kin.jdot_dq": []}
    for leg, q, dq in zip(data["kin.in.leg"], data["kin.in.q"], data["kin.in.dq"], strict=True):
        out["kin.position"].append(kin.foot_position(leg, q))
        out["kin.jacobian"].append(kin.foot_jacobian(leg, q))
        out["kin.jdot_dq"].append(kin.foot_jacobian_dot(leg, q, dq) @ dq)
    return {k: np.array(v) for k, v in out.items()}


def ik_outputs(data: dict) -> dict[str, np.ndarray]:
    out = {}
    for knee in kin.KNEE_BRANCHES:
        results = [
            kin.inverse_kinematics(leg, target, knee=knee)
            for leg, target in zip(data["ik.in.leg"], data["ik.in.target"], strict=True)
        ]
        out[f"ik.{knee}.q"] = np.array([r.q for r in results])
        out[f"ik.{knee}.status"] = np.array([r.status for r in results])
    return out


def solve_outputs(data: dict) -> dict[str, np.ndarray]:
    cfg = wbik.WholeBodyIkConfig()
    results = [
        wbik.damped_solve(jac, rhs, cfg)
        for jac, rhs in zip(data["solve.in.jac"], data["solve.in.rhs"], strict=True)
    ]
    return {
        "solve.x": np.array([x for x, _ in results]),
        "solve.damped": np.array([damped for _, damped in results]),
    }


def leg_reference_outputs(data: dict, method: str) -> dict[str, np.ndarray]:
    out: dict[str, list] = {f"wbik.{method}.{f}": [] for f in ("q", "dq", "ddq", "status")}
    for n, leg in enumerate(data["wbik.in.leg"]):
        v_b, w_b, a_b, alpha_b, dx, ddx = data["wbik.in.motion"][n]
        ref = wbik.leg_references(
            data["wbik.in.base_pos"][n], data["wbik.in.base_R"][n], v_b, w_b, a_b, alpha_b,
            data["wbik.in.foot"][n], dx, ddx, int(leg), data["wbik.in.q_cur"][n],
            wbik.WholeBodyIkConfig(method=method, knee=str(data["wbik.in.knee"][n])),
        )  # fmt: skip
        for field in ("q", "dq", "ddq", "status"):
            out[f"wbik.{method}.{field}"].append(getattr(ref, field))
    return {k: np.array(v) for k, v in out.items()}


def regressor_outputs(data: dict) -> dict[str, np.ndarray]:
    dynamics = [dyn.LegDynamics(leg) for leg in range(4)]
    y, mass = [], []
    for n, leg in enumerate(data["reg.in.leg"]):
        q, (dq, dq_r) = data["reg.in.q"][n], data["reg.in.dq"][n]
        gravity = data["reg.in.gravity"][n] if data["reg.in.has_gravity"][n] else None
        y.append(dynamics[leg].regressor(q, dq, dq_r, data["reg.in.ddq_r"][n], gravity))
        mass.append(dynamics[leg].mass_matrix(q, data["reg.in.theta"][n]))
    return {"reg.y": np.array(y), "reg.mass": np.array(mass)}


def _ticks(data: dict, prefix: str) -> list[dict]:
    n_ticks = len(data[f"{prefix}.dt"])
    return [{f: data[f"{prefix}.{f}"][k] for f in TICK_FIELDS} for k in range(n_ticks)]


def _run_controller(
    controller: ctl.SwingController, ticks: list[dict], prefix: str, params_every: int
) -> dict[str, np.ndarray]:
    """Commands of every tick; the estimates every ``params_every`` ticks (and the last)."""
    fields = ("torques", "q_des", "dq_des", "status", "leg_status")
    out: dict[str, list] = {f: [] for f in (*fields, "params")}
    for k, tick in enumerate(ticks):
        command = controller.step(**tick)
        for f in fields:
            out[f].append(getattr(command, f))
        if (k + 1) % params_every == 0 or k == len(ticks) - 1:
            out["params"].append(controller.params)
    return {f"{prefix}.{f}": np.array(v) for f, v in out.items()}


def controller_outputs(data: dict, config: str, method: str) -> dict[str, np.ndarray]:
    controller = ctl.SwingController(
        ctl.SwingControllerConfig(
            adaptive=ad.AdaptiveConfig(**CONTROLLER_CONFIGS[config], max_change_ratio=np.inf),
            ik=wbik.WholeBodyIkConfig(method=method),
        ),
        initial_params=data["ctl.in.initial_params"],
    )
    return _run_controller(
        controller, _ticks(data, "ctl.in"), f"ctl.{config}.{method}", PARAMS_EVERY
    )


def trot_outputs(data: dict) -> dict[str, np.ndarray]:
    ticks = _ticks(data, "trot.in")
    return _run_controller(ctl.SwingController(), ticks, "trot", params_every=len(ticks))


def adaptive_outputs(data: dict) -> dict[str, np.ndarray]:
    """The public (validated) AdaptiveComputedTorque.torque and .step on one leg alone."""
    out = {}
    for law in ad.LAWS:
        leg = ad.AdaptiveComputedTorque(
            ADAPTIVE_LEG,
            ad.AdaptiveConfig(law=law, max_change_ratio=np.inf),
            data["adapt.in.initial_params"],
        )
        rows: dict[str, list] = {"torque": [], "step_torque": [], "params": [], "status": []}
        for n, joints in enumerate(data[f"adapt.{law}.in.joints"]):
            gravity = data[f"adapt.{law}.in.gravity"][n]
            ddq = data[f"adapt.{law}.in.ddq"][n] if data[f"adapt.{law}.in.has_ddq"][n] else None
            rows["torque"].append(leg.torque(*joints, gravity_base=gravity))
            step = leg.step(
                *joints, DT, ddq=ddq, gravity_base=gravity, torque_limit=TORQUE_LIMIT_NM
            )
            rows["step_torque"].append(step.torque)
            rows["params"].append(step.params)
            rows["status"].append(step.status)
        out.update({f"adapt.{law}.{k}": np.array(v) for k, v in rows.items()})
    return out


def generate() -> dict[str, np.ndarray]:
    """Inputs and outputs of every case (what the data file holds)."""
    data = make_inputs()
    outputs = [kinematics_outputs(data), ik_outputs(data), solve_outputs(data)]
    outputs += [leg_reference_outputs(data, method) for method in wbik.METHODS]
    outputs.append(regressor_outputs(data))
    outputs += [controller_outputs(data, c, m) for c in CONTROLLER_CONFIGS for m in wbik.METHODS]
    outputs += [trot_outputs(data), adaptive_outputs(data)]
    for out in outputs:
        data.update(out)
    return data


def assert_matches(
    got: dict[str, np.ndarray],
    stored: dict[str, np.ndarray],
    tolerances: dict[str, tuple[float, float]],
) -> None:
    """Floats within (rtol, atol) of the output field (last part of the key); strings, bools
    and integers equal."""
    for key, value in got.items():
        want = stored[key]
        assert value.shape == want.shape, key
        if want.dtype.kind == "f":
            rtol, atol = tolerances[key.rsplit(".", 1)[-1]]
            np.testing.assert_allclose(value, want, rtol=rtol, atol=atol, err_msg=key)
        else:
            np.testing.assert_array_equal(value, want, err_msg=key)


# ---------------------------------------------------------------- tests


@pytest.fixture(scope="module")
def stored() -> dict[str, np.ndarray]:
    with np.load(DATA) as data:
        return dict(data)


def test_kinematics_match_reference(stored):
    assert_matches(kinematics_outputs(stored), stored, KINEMATICS_TOL)


def test_inverse_kinematics_matches_reference(stored):
    assert_matches(ik_outputs(stored), stored, IK_TOL)
    statuses = {s for knee in kin.KNEE_BRANCHES for s in stored[f"ik.{knee}.status"]}
    assert statuses == {kin.IK_OK, kin.IK_CLAMPED}  # the workspace clamp was exercised


def test_damped_solve_matches_reference(stored):
    assert_matches(solve_outputs(stored), stored, SOLVE_TOL)
    assert set(stored["solve.damped"]) == {True, False}


@pytest.mark.parametrize("method", wbik.METHODS)
def test_leg_references_match_reference(stored, method):
    assert_matches(leg_reference_outputs(stored, method), stored, LEG_REFERENCE_TOL)
    assert {wbik.STATUS_OK, wbik.STATUS_DAMPED} <= set(stored[f"wbik.{method}.status"])


def test_regressor_and_mass_match_reference(stored):
    assert_matches(regressor_outputs(stored), stored, REGRESSOR_TOL)


def test_controller_configs_are_the_stored_ones(stored):
    want = [json.dumps(kw, sort_keys=True) for kw in CONTROLLER_CONFIGS.values()]
    assert stored["ctl.in.adaptive_json"].tolist() == want


@pytest.mark.parametrize("config", CONTROLLER_CONFIGS)
@pytest.mark.parametrize("method", wbik.METHODS)
def test_controller_sequence_matches_reference(stored, config, method):
    assert_matches(controller_outputs(stored, config, method), stored, CONTROLLER_TOL)
    run = f"ctl.{config}.{method}"
    statuses = set(stored[f"{run}.leg_status"].ravel())
    assert "stance" in statuses and any(s.endswith("+saturated") for s in statuses)
    # adaptation happened and was compared
    assert not np.array_equal(stored[f"{run}.params"][-1], stored["ctl.in.initial_params"])


def test_trot_tick_matches_reference_tightly(stored):
    """The benchmark tick itself (well-conditioned): equal to 1e-12 over a full swing."""
    assert_matches(trot_outputs(stored), stored, TROT_TOL)


def test_adaptive_public_api_matches_reference(stored):
    assert_matches(adaptive_outputs(stored), stored, ADAPTIVE_TOL)


@pytest.mark.parametrize(
    ("key", "perturb"),
    [
        ("trot.torques", lambda a: a + 1e-11 * (np.arange(a.size) == 7).reshape(a.shape)),
        ("trot.params", lambda a: a * (1.0 + 1e-11)),
        ("wbik.analytic.status", lambda a: np.where(np.arange(a.size) == 3, "x", a)),
        ("ctl.default.newton.params", lambda a: a * (1.0 + 1e-9)),
    ],
)
def test_a_perturbed_output_fails_the_comparison(stored, key, perturb):
    compute, tol = {
        "trot": (trot_outputs, TROT_TOL),
        "wbik": (lambda d: leg_reference_outputs(d, wbik.METHOD_ANALYTIC), LEG_REFERENCE_TOL),
        "ctl": (lambda d: controller_outputs(d, "default", wbik.METHOD_NEWTON), CONTROLLER_TOL),
    }[key.split(".")[0]]
    got = compute(stored)
    assert_matches(got, stored, tol)  # unperturbed: passes
    with pytest.raises(AssertionError, match=key.replace(".", r"\.")):
        assert_matches(got, {**stored, key: perturb(stored[key])}, tol)


def _good_step_args() -> dict:
    base_pos = np.array([0.0, 0.0, 0.24])
    return {
        "dt": DT, "q": STANDING_JOINT_POSITIONS, "dq": np.zeros(12),
        "base_pos": base_pos, "base_R": np.eye(3),
        "base_lin_vel_world": np.zeros(3), "base_ang_vel_world": np.zeros(3),
        "swing_mask": np.ones(4, dtype=bool),
        "foot_pos_ref": ctl.foot_positions_world(STANDING_JOINT_POSITIONS, base_pos, np.eye(3)),
        "foot_vel_ref": np.zeros((4, 3)), "foot_acc_ref": np.zeros((4, 3)),
    }  # fmt: skip


# The reference implementation validated the arguments in signature order; the first bad one
# is named (these messages were checked against it).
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
def test_bad_inputs_report_the_first_bad_argument(change, match):
    args = _good_step_args()
    args.update(change)
    with pytest.raises(ValueError, match=match):
        ctl.SwingController().step(**args)


def test_rotation_is_only_checked_when_a_leg_swings():
    """As in the reference: a non-rotation base_R is accepted when every leg is in stance."""
    args = _good_step_args()
    args["swing_mask"] = np.zeros(4, dtype=bool)
    args["base_R"] = 2.0 * np.eye(3)
    got = ctl.SwingController().step(**args)
    assert got.leg_status == ("stance",) * 4
    np.testing.assert_array_equal(got.torques, np.zeros(12))


if __name__ == "__main__":
    # Regenerate only after an INTENDED behaviour change: the file pins the outputs.
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **generate())
    print(f"wrote {DATA}")
