"""The single-leg MuJoCo bench: model fidelity, short adaptive run, CLI output."""

from __future__ import annotations

import json

import mujoco
import numpy as np

from solo_swing import bench
from solo_swing import dynamics as dyn


def test_mjcf_leg_matches_the_analytic_dynamics():
    model, qadr, dofadr = bench.build_sim(0)
    data = mujoco.MjData(model)
    leg_dyn = dyn.LegDynamics(0)
    theta = dyn.urdf_parameters(0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, dq = rng.uniform(-2, 2, 3), rng.uniform(-10, 10, 3)
        data.qpos[qadr], data.qvel[dofadr] = q, dq
        mujoco.mj_forward(model, data)
        mass = np.zeros((3, 3))
        mujoco.mj_fullM(model, data, mass)
        np.testing.assert_allclose(
            mass[np.ix_(dofadr, dofadr)], leg_dyn.mass_matrix(q, theta), atol=1e-12
        )
        bias = leg_dyn.inverse_dynamics(q, dq, np.zeros(3), theta)
        np.testing.assert_allclose(data.qfrc_bias[dofadr], bias, atol=1e-12)
    assert model.opt.timestep == bench.SIM_TIMESTEP


def test_short_bench_adaptive_beats_fixed_model():
    result = bench.run_bench(error_factor=3.0, adapt_cycles=12, eval_cycles=2)
    assert result["rms_error_adaptive_rad"] <= 0.7 * result["rms_error_fixed_rad"]
    # Fixed wrong model is clearly worse than the true model (the test has teeth).
    assert result["rms_error_fixed_rad"] > 3.0 * result["rms_error_true_model_rad"]
    assert len(result["params_final"]) == dyn.N_PARAMS
    assert result["mujoco_warnings"] == 0


def test_adaptation_still_wins_with_sensor_noise():
    """Encoder-level q noise and noisy velocity: the estimates do not drift away."""
    result = bench.run_bench(
        error_factor=3.0, adapt_cycles=12, eval_cycles=2, q_noise_std=1e-4, dq_noise_std=0.02
    )
    assert result["rms_error_adaptive_rad"] <= 0.7 * result["rms_error_fixed_rad"]
    assert np.all(np.isfinite(result["params_final"]))


def test_cli_last_line_is_json(capsys):
    assert (
        bench.main(
            ["--json", "--adapt-cycles", "1", "--eval-cycles", "1", "--inertia-error-factor", "2"]
        )
        == 0
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) > 1
    result = json.loads(lines[-1])
    for key in ("inertia_error_factor", "rms_error_fixed_rad", "rms_error_adaptive_rad", "n_cycles",
                "params_true", "params_initial", "params_final"):  # fmt: skip
        assert key in result
    assert result["inertia_error_factor"] == 2.0
