"""``solo-launch --list-params``: every node parameter with its default and meaning, as a
``--params`` file. What the launcher wires itself, and a default with no single value, are left
commented out, so the whole listing as ``--params`` is a run at the defaults, bit for bit."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from solo_msgs_py.params import field_comments

LAUNCH = [sys.executable, "-m", "solo_sim_bridge.launch"]
RUN_TIMEOUT_S = 120.0  # s wall per subprocess


def _listing(*args: str) -> str:
    proc = subprocess.run(
        [*LAUNCH, "--list-params", *args],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.fixture(scope="module")
def walk_listing() -> str:
    return _listing()


def test_every_node_of_the_walk_graph_is_listed_as_a_params_file(walk_listing):
    params = yaml.safe_load(walk_listing)
    assert set(params) == {
        "state_estimator", "gait_scheduler", "swing_controller", "stance_controller", "sim_bridge",
    }  # fmt: skip
    assert params["swing_controller"]["ros__parameters"]["adaptive.kp"] == [400.0, 400.0, 400.0]
    assert params["sim_bridge"]["ros__parameters"]["physics_dt"] == 0.001
    lines = walk_listing.splitlines()
    # The meaning comes from the config field's comment; the launcher's wiring is commented out.
    assert any(line.startswith("    adaptive.kp: [400.0, 400.0, 400.0]") and "# 1/s^2" in line
               for line in lines)  # fmt: skip
    for wired in ("use_sim_time", "gait", "scenario_path", "mode", "latest_inputs_only"):
        assert any(line.startswith(f"    # {wired}: ") for line in lines), wired
    assert "duty_factor" not in params["gait_scheduler"]["ros__parameters"]  # the template's
    assert "start_type_description_service" not in walk_listing


def test_the_stand_graph_lists_its_controller_and_the_bridge():
    assert set(yaml.safe_load(_listing("--graph", "stand"))) == {"stance_controller", "sim_bridge"}


def _joint_commands(tmp_path: Path, name: str, extra: list[str]) -> list[bytes]:
    scenario = tmp_path / "trot.yaml"
    scenario.write_text("duration: 1.0\ngait: trot\ncommands:\n  - {t: 0.0, vx: 0.2}\n")
    bag = tmp_path / f"{name}.mcap"
    proc = subprocess.run(
        [
            *LAUNCH,
            "--scenario",
            str(scenario),
            "--single-process",
            "--record",
            str(bag),
            "--log-dir",
            str(tmp_path / f"logs-{name}"),
            *extra,
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with open(bag, "rb") as f:
        return [m.data for _, _, m in make_reader(f).iter_messages(topics=["/joint_commands"])]


def test_the_whole_listing_as_params_is_a_run_at_the_defaults(tmp_path, walk_listing):
    params = tmp_path / "all.yaml"
    params.write_text(walk_listing)
    plain = _joint_commands(tmp_path, "plain", [])
    listed = _joint_commands(tmp_path, "listed", ["--params", str(params)])
    assert len(plain) == 501
    assert listed == plain


@dataclass(frozen=True)
class _Example:
    gain: float = 2.0  # Nm/rad, stiffness
    # s, the comment lines right above a field
    # are its comment when it has none of its own. Only
    # their first sentence.
    period: float = 0.002
    name: str = "a"  # label, with a '#' inside
    plain: int = 1


def test_field_comments_are_the_trailing_comments_of_the_fields():
    assert field_comments(_Example) == {
        "gain": "Nm/rad, stiffness",
        "period": "s, the comment lines right above a field are its comment when it has none of "
        "its own.",
        "name": "label, with a '#' inside",
    }
