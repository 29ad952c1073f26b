"""Pushes: the stance MPC keeps Solo-12 up standing and trotting (whole graph, lockstep)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.parameter import Parameter

CHEAT = (Parameter("ground_truth_passthrough", value=True),)


def _scenario(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


@pytest.mark.parametrize("estimator", ["ground_truth", "kalman_filter"])
def test_standing_mpc_survives_a_2_ns_side_push(run_walk_graph, tmp_path, estimator):
    """Issue acceptance: standing under the MPC (cheat mode: ground-truth state), 20 N x 0.1 s.
    The same with the estimator in the loop."""
    scenario = _scenario(
        tmp_path / "push.yaml",
        "duration: 2.5\ngait: stand\n"
        "pushes:\n  - {t: 0.5, force: [0.0, 20.0, 0.0], duration: 0.1}\n",
    )
    overrides = CHEAT if estimator == "ground_truth" else ()
    bridge = run_walk_graph(scenario, tmp_path / "push.mcap", estimator_overrides=overrides)
    assert bridge.stats["pushes_applied"] == 1
    assert not bridge.fell
    lo, hi = bridge.summary()["base_height_min_m"], bridge.summary()["base_height_max_m"]
    assert lo > 0.2 and hi < 0.3


def test_trot_survives_side_and_backward_pushes(run_walk_graph, tmp_path):
    """Trotting at 0.3 m/s: 2.5 N s to the side, then 2 N s backwards."""
    scenario = _scenario(
        tmp_path / "push.yaml",
        "duration: 4.0\ngait: trot\ncommands:\n  - {t: 0.0, vx: 0.0}\n  - {t: 0.3, vx: 0.3}\n"
        "pushes:\n  - {t: 1.5, force: [0.0, 25.0, 0.0], duration: 0.1}\n"
        "  - {t: 2.8, force: [-20.0, 0.0, 0.0], duration: 0.1}\n",
    )
    bridge = run_walk_graph(scenario, tmp_path / "push.mcap")
    assert bridge.stats["pushes_applied"] == 2
    assert not bridge.fell
