"""Benchmark: fixed-model vs adaptive control of one Solo-12 leg in MuJoCo, base fixed.

    python -m solo_swing.bench --json [--inertia-error-factor 3] [--law slotine_li]

A small MJCF of the front-left leg is written from the URDF inertial parameters (foot
lumped into the lower leg, rotor armature on each joint, gravity on, 1 ms time step, no
contacts). The leg tracks a periodic swing-like foot path (through the analytic IK,
period 0.3 s). The controller's parameters are all 30 standard parameters scaled by
``--inertia-error-factor`` (a scaled body: masses, first moments and inertias together).
The same law and gains run twice: once never adapting (fixed wrong model) and once
adapting; the adaptive run is measured after its adaptation phase (adaptation continues).

Why the full parameter set: the link inertias about the joint axes (the paper's I1..I3)
are small next to the mass-times-lever terms, and a wrong model is mostly wrong gravity and
wrong mass-lever inertia. Adapting only I1..I3 (``--adapted axis_inertias``) measured
ratio adaptive/fixed 0.97 at factor 3; adapting all 30 standard parameters 0.012
(Slotine-Li) and 0.33 (the paper's computed-torque law, gamma_ct 3).

Human-readable lines go to stdout; with ``--json`` the last line is one JSON object with
``inertia_error_factor``, ``rms_error_fixed_rad``, ``rms_error_adaptive_rad`` and extras.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from solo_msgs_py.robot import LEGS, ROTOR_ARMATURE, STANDING_JOINT_POSITIONS, TORQUE_LIMIT_NM
from solo_swing import adaptive as ad
from solo_swing import dynamics as dyn
from solo_swing import kinematics as kin
from solo_swing import whole_body_ik as wbik

SIM_TIMESTEP = 0.001  # s
SWING_PERIOD = 0.3  # s, one foot-path cycle
STRIDE_HALF_LENGTH = 0.06  # m, fore-aft amplitude of the foot path
LATERAL_AMPLITUDE = 0.02  # m
LIFT_HEIGHT = 0.05  # m
DEFAULT_ADAPT_CYCLES = 150
DEFAULT_EVAL_CYCLES = 20
DEFAULT_ERROR_FACTOR = 3.0
BOUND_MARGIN = 1.5  # widen the default bounds to contain a scaled initial estimate
JOINT_SUFFIXES = ("HAA", "HFE", "KFE")
_AXES = ("1 0 0", "0 1 0", "0 1 0")


def _floats(values: Sequence[float] | np.ndarray) -> str:
    """Space-separated floats at full precision for MJCF attributes."""
    return " ".join(f"{float(v):.17g}" for v in values)


def leg_mjcf(leg: int | str = 0) -> str:
    """MJCF text of one leg with the base fixed at the world origin (base_link = world)."""
    import pinocchio as pin

    from solo_msgs_py.robot import load_pinocchio_model

    i = kin.leg_index(leg)
    name = LEGS[i]
    model = load_pinocchio_model()
    _, sy = kin.leg_signs(i)
    offsets = [
        kin.hip_position(i),
        np.array([0.0, sy * kin.HAA_TO_HFE_Y, 0.0]),
        np.array([0.0, sy * kin.HFE_TO_KFE_Y, -kin.THIGH_LENGTH]),
    ]
    body_open = []
    for k, suffix in enumerate(JOINT_SUFFIXES):
        inertia: pin.Inertia = model.inertias[model.getJointId(f"{name}_{suffix}")]
        c = inertia.inertia  # about the centre of mass, joint frame
        full = _floats([c[0, 0], c[1, 1], c[2, 2], c[0, 1], c[0, 2], c[1, 2]])
        pos = _floats(offsets[k])
        com = _floats(inertia.lever)
        body_open.append(
            f'<body name="{name}_{suffix}_link" pos="{pos}">'
            f'<joint name="{name}_{suffix}" type="hinge" axis="{_AXES[k]}" '
            f'armature="{ROTOR_ARMATURE!r}" damping="0"/>'
            f'<inertial pos="{com}" mass="{_floats([inertia.mass])}" fullinertia="{full}"/>'
        )
    actuators = "".join(
        f'<motor name="{name}_{s}_motor" joint="{name}_{s}" ctrlrange="-{TORQUE_LIMIT_NM} '
        f'{TORQUE_LIMIT_NM}" ctrllimited="true"/>'
        for s in JOINT_SUFFIXES
    )
    return (
        '<mujoco model="solo12_leg">'
        f'<option timestep="{SIM_TIMESTEP}" gravity="0 0 -9.81"><flag contact="disable"/></option>'
        f"<worldbody>{''.join(body_open)}{'</body>' * 3}</worldbody>"
        f"<actuator>{actuators}</actuator></mujoco>"
    )


@dataclass(frozen=True)
class Trajectory:
    """Joint references over one period sampled at the sim step: (n, 3) rad, rad/s, rad/s^2."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


def swing_trajectory(leg: int | str = 0) -> Trajectory:
    """Periodic foot path around the standing foot position, converted by the leg IK."""
    i = kin.leg_index(leg)
    center = kin.foot_position(i, STANDING_JOINT_POSITIONS[3 * i : 3 * i + 3])
    n = round(SWING_PERIOD / SIM_TIMESTEP)
    om = 2.0 * np.pi / SWING_PERIOD
    zeros = np.zeros(3)
    qs, dqs, ddqs = [], [], []
    q_cur = STANDING_JOINT_POSITIONS[3 * i : 3 * i + 3]
    for t in np.arange(n) * SIM_TIMESTEP:
        sin, cos = np.sin(om * t), np.cos(om * t)
        sin2, cos2 = np.sin(2 * om * t), np.cos(2 * om * t)
        amp = np.array([STRIDE_HALF_LENGTH, LATERAL_AMPLITUDE, LIFT_HEIGHT / 2])
        # x: sin, y: sin(2 w t), z: lift (1 - cos) / 2 scaled.
        pos = center + amp * np.array([sin, sin2, 1.0 - cos])
        vel = amp * np.array([om * cos, 2 * om * cos2, om * sin])
        acc = amp * np.array([-(om**2) * sin, -4 * om**2 * sin2, om**2 * cos])
        ref = wbik.leg_references(
            zeros, np.eye(3), zeros, zeros, zeros, zeros, pos, vel, acc, i, q_cur
        )
        q_cur = ref.q
        qs.append(ref.q)
        dqs.append(ref.dq)
        ddqs.append(ref.ddq)
    return Trajectory(np.array(qs), np.array(dqs), np.array(ddqs))


class SimResult(NamedTuple):
    """``rms_error_rad``: RMS joint tracking error over the measured cycles (true state, not
    the noisy measurement), rad; ``mujoco_warnings``: count of MuJoCo warnings raised."""

    rms_error_rad: float
    mujoco_warnings: int


def simulate(
    sim: tuple[mujoco.MjModel, list[int], list[int]],
    traj: Trajectory,
    controller: ad.AdaptiveComputedTorque,
    n_cycles: int,
    adapt: bool,
    measure_from_cycle: int,
    q_noise_std: float = 0.0,
    dq_noise_std: float = 0.0,
    seed: int = 0,
) -> SimResult:
    """Simulate ``n_cycles`` periods with control every sim step; the controller sees q, dq
    plus Gaussian noise (``q_noise_std`` rad, ``dq_noise_std`` rad/s). RMS error over the
    cycles ``>= measure_from_cycle``."""
    model, qadr, dofadr = sim
    data = mujoco.MjData(model)
    data.qpos[qadr] = traj.q[0]
    data.qvel[dofadr] = traj.dq[0]
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(seed)
    n = traj.q.shape[0]
    sq_sum, count = 0.0, 0
    for cycle in range(n_cycles):
        for k in range(n):
            q, dq = data.qpos[qadr].copy(), data.qvel[dofadr].copy()
            err = q - traj.q[k]
            if cycle >= measure_from_cycle:
                sq_sum += float(err @ err)
                count += 3
            if q_noise_std > 0.0 or dq_noise_std > 0.0:
                q = q + rng.normal(scale=q_noise_std, size=3)
                dq = dq + rng.normal(scale=dq_noise_std, size=3)
            step = controller.step(
                q, dq, traj.q[k], traj.dq[k], traj.ddq[k], SIM_TIMESTEP,
                adapt=adapt, torque_limit=TORQUE_LIMIT_NM,
            )  # fmt: skip
            data.ctrl[:] = np.clip(step.torque, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM)
            mujoco.mj_step(model, data)
    warnings = int(sum(w.number for w in data.warning))
    return SimResult(float(np.sqrt(sq_sum / max(count, 1))), warnings)


def build_sim(leg: int | str = 0) -> tuple[mujoco.MjModel, list[int], list[int]]:
    """MuJoCo model of one leg, with qpos/qvel addresses looked up by joint name."""
    model = mujoco.MjModel.from_xml_string(leg_mjcf(leg))
    name = LEGS[kin.leg_index(leg)]
    qadr, dofadr, act = [], [], []
    for s in JOINT_SUFFIXES:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{name}_{s}")
        qadr.append(int(model.jnt_qposadr[jid]))
        dofadr.append(int(model.jnt_dofadr[jid]))
        act.append(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{name}_{s}_motor"))
    if act != [0, 1, 2]:
        raise RuntimeError("bench MJCF: actuators are not in joint order")
    return model, qadr, dofadr


def run_bench(
    error_factor: float = DEFAULT_ERROR_FACTOR,
    law: str = ad.LAW_SLOTINE_LI,
    adapted: str = ad.ADAPT_FULL,
    adapt_cycles: int = DEFAULT_ADAPT_CYCLES,
    eval_cycles: int = DEFAULT_EVAL_CYCLES,
    leg: int | str = 0,
    q_noise_std: float = 0.0,
    dq_noise_std: float = 0.0,
) -> dict:
    """Run both controllers; returns the result dictionary printed as JSON."""
    if not (np.isfinite(error_factor) and error_factor > 0):
        raise ValueError(f"error_factor: must be finite and > 0, got {error_factor}")
    if adapt_cycles < 0 or eval_cycles < 1:
        raise ValueError("adapt_cycles: must be >= 0 and eval_cycles >= 1")
    if not (q_noise_std >= 0.0 and dq_noise_std >= 0.0):
        raise ValueError("q_noise_std: noise standard deviations must be >= 0")
    sim = build_sim(leg)
    traj = swing_trajectory(leg)
    theta_true = dyn.urdf_parameters(leg)
    theta_init = error_factor * theta_true
    lower, upper = ad.default_bounds()
    # Large factors: widen the box so that it contains the initial estimate (signed
    # parameters symmetrically; masses and diagonal inertias keep their positive floor).
    upper = np.maximum(upper, BOUND_MARGIN * np.abs(theta_init))
    signed = np.concatenate([dyn.FIRST_MOMENT_INDICES, dyn.PRODUCT_INERTIA_INDICES])
    lower[signed] = np.minimum(lower[signed], -upper[signed])
    config = ad.AdaptiveConfig(
        law=law, adapted=adapted, lower_bounds=tuple(lower), upper_bounds=tuple(upper)
    )
    fixed = ad.AdaptiveComputedTorque(leg, config, theta_init)
    t0 = time.perf_counter()
    noise = {"q_noise_std": q_noise_std, "dq_noise_std": dq_noise_std}
    res_fixed = simulate(sim, traj, fixed, eval_cycles + 1, False, 1, **noise)
    adaptive = ad.AdaptiveComputedTorque(leg, config, theta_init)
    n_total = adapt_cycles + eval_cycles
    res_adaptive = simulate(sim, traj, adaptive, n_total, True, adapt_cycles, **noise)
    truth = ad.AdaptiveComputedTorque(leg, config, theta_true)
    res_true = simulate(sim, traj, truth, eval_cycles + 1, False, 1, **noise)
    elapsed = time.perf_counter() - t0
    rms_fixed = res_fixed.rms_error_rad
    rms_adaptive = res_adaptive.rms_error_rad
    return {
        "inertia_error_factor": float(error_factor),
        "rms_error_fixed_rad": rms_fixed,
        "rms_error_adaptive_rad": rms_adaptive,
        "rms_error_true_model_rad": res_true.rms_error_rad,
        "ratio_adaptive_over_fixed": rms_adaptive / rms_fixed,
        "law": law,
        "adapted": adapted,
        "leg": LEGS[kin.leg_index(leg)],
        "n_cycles": n_total,
        "adapt_cycles": adapt_cycles,
        "eval_cycles": eval_cycles,
        "period_s": SWING_PERIOD,
        "param_names": list(dyn.PARAM_NAMES),
        "params_true": theta_true.tolist(),
        "params_initial": theta_init.tolist(),
        "params_final": adaptive.params.tolist(),
        "q_noise_std_rad": q_noise_std,
        "dq_noise_std_rad_s": dq_noise_std,
        "mujoco_warnings": res_fixed.mujoco_warnings
        + res_adaptive.mujoco_warnings
        + res_true.mujoco_warnings,
        "wall_time_s": elapsed,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the JSON result last")
    parser.add_argument("--inertia-error-factor", type=float, default=DEFAULT_ERROR_FACTOR)
    parser.add_argument("--law", choices=ad.LAWS, default=ad.LAW_SLOTINE_LI)
    parser.add_argument("--adapted", choices=ad.ADAPTED_SETS, default=ad.ADAPT_FULL)
    parser.add_argument("--adapt-cycles", type=int, default=DEFAULT_ADAPT_CYCLES)
    parser.add_argument("--eval-cycles", type=int, default=DEFAULT_EVAL_CYCLES)
    parser.add_argument("--q-noise", type=float, default=0.0, help="rad, std of q noise")
    parser.add_argument("--dq-noise", type=float, default=0.0, help="rad/s, std of dq noise")
    args = parser.parse_args(argv)
    result = run_bench(
        args.inertia_error_factor,
        args.law,
        args.adapted,
        args.adapt_cycles,
        args.eval_cycles,
        q_noise_std=args.q_noise,
        dq_noise_std=args.dq_noise,
    )
    print(f"leg {result['leg']}, law {result['law']}, adapted set {result['adapted']}")
    print(f"parameter error factor      {result['inertia_error_factor']:.2f}")
    print(f"rms error, true model       {result['rms_error_true_model_rad']:.6f} rad")
    print(f"rms error, fixed wrong model {result['rms_error_fixed_rad']:.6f} rad")
    print(
        f"rms error, adaptive after {result['adapt_cycles']} cycles "
        f"{result['rms_error_adaptive_rad']:.6f} rad"
    )
    print(f"ratio adaptive / fixed      {result['ratio_adaptive_over_fixed']:.3f}")
    print(f"MuJoCo warnings             {result['mujoco_warnings']}")
    print(f"wall time                   {result['wall_time_s']:.1f} s")
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
