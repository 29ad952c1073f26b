"""The launcher's wiring of node parameters and observer priority (nothing of the graph is
started)."""

from __future__ import annotations

from pathlib import Path

import pytest

from solo_msgs_py import topics
from solo_msgs_py.qos import LATEST_INPUTS_PARAMETER
from solo_sim_bridge.launch import (
    CONTROLLERS,
    LOCKSTEP_OBSERVER_NICENESS,
    REALTIME_CONTROL_PERIOD_S,
    REALTIME_MPC_HORIZON,
    REALTIME_SOLVE_EVERY_TICKS,
    _parser,
    graph_nodes,
    node_parameters,
    observer_niceness,
    process_specs,
    resolve_layout,
)

SCENARIO, SUMMARY = Path("/tmp/s.yaml"), Path("/tmp/summary.json")


def test_realtime_sets_latest_inputs_only_on_every_node_and_lockstep_does_not():
    realtime = node_parameters("walk", SCENARIO, "realtime", SUMMARY, {}, "trot")
    assert all(values[LATEST_INPUTS_PARAMETER] is True for values in realtime.values())
    lockstep = node_parameters("walk", SCENARIO, "lockstep", SUMMARY, {}, "trot")
    assert not any(LATEST_INPUTS_PARAMETER in values for values in lockstep.values())


def test_realtime_defaults_to_its_own_period_and_latency_unless_the_user_sets_them():
    params = node_parameters("walk", SCENARIO, "realtime", SUMMARY, {}, "trot")
    assert params[topics.SIM_BRIDGE_NODE]["control_period"] == REALTIME_CONTROL_PERIOD_S
    assert params[topics.ESTIMATOR_NODE]["control_period"] == REALTIME_CONTROL_PERIOD_S
    # One tick of latency compensation: a command acts one tick after its state.
    assert params[topics.STANCE_NODE]["stance.latency_s"] == REALTIME_CONTROL_PERIOD_S
    assert params[topics.SWING_NODE]["latency_s"] == REALTIME_CONTROL_PERIOD_S
    assert params[topics.SWING_NODE]["adapt"] is False
    assert params[topics.STANCE_NODE]["stance.solve_every_ticks"] == REALTIME_SOLVE_EVERY_TICKS
    assert params[topics.STANCE_NODE]["stance.control_dt"] == REALTIME_CONTROL_PERIOD_S
    user = {
        topics.SIM_BRIDGE_NODE: {"control_period": 0.002},
        topics.STANCE_NODE: {"stance.latency_s": 0.0},
        topics.SWING_NODE: {"latency_s": 0.0},
    }
    params = node_parameters("walk", SCENARIO, "realtime", SUMMARY, user, "trot")
    assert params[topics.SIM_BRIDGE_NODE]["control_period"] == 0.002
    assert params[topics.ESTIMATOR_NODE]["control_period"] == 0.002
    assert params[topics.STANCE_NODE]["stance.latency_s"] == 0.0
    assert params[topics.SWING_NODE]["latency_s"] == 0.0
    assert params[topics.STANCE_NODE]["stance.control_dt"] == 0.002  # follows the user's period
    # A period of the user's: the compensation follows it unless set too.
    slower = {topics.SIM_BRIDGE_NODE: {"control_period": 0.008}}
    params = node_parameters("walk", SCENARIO, "realtime", SUMMARY, slower, "trot")
    assert params[topics.STANCE_NODE]["stance.latency_s"] == 0.008
    assert params[topics.SWING_NODE]["latency_s"] == 0.008
    stand = node_parameters("stand", SCENARIO, "realtime", SUMMARY, {}, "stand")
    assert "stance.latency_s" not in stand[topics.STANCE_NODE]  # no MPC in that graph
    lockstep = node_parameters("walk", SCENARIO, "lockstep", SUMMARY, {}, "trot")
    assert "control_period" not in lockstep[topics.SIM_BRIDGE_NODE]
    assert "stance.latency_s" not in lockstep[topics.STANCE_NODE]
    assert "adapt" not in lockstep[topics.SWING_NODE]
    assert "latency_s" not in lockstep[topics.SWING_NODE]
    assert "stance.solve_every_ticks" not in lockstep[topics.STANCE_NODE]
    assert "stance.control_dt" not in lockstep[topics.STANCE_NODE]


def test_the_measured_realtime_period_reaches_every_node_that_follows_the_tick():
    params = node_parameters(
        "walk", SCENARIO, "realtime", SUMMARY, {}, "trot", realtime_period_s=0.008
    )
    assert params[topics.SIM_BRIDGE_NODE]["control_period"] == 0.008
    assert params[topics.ESTIMATOR_NODE]["control_period"] == 0.008
    assert params[topics.STANCE_NODE]["stance.control_dt"] == 0.008
    assert params[topics.STANCE_NODE]["stance.latency_s"] == 0.008
    assert params[topics.SWING_NODE]["latency_s"] == 0.008
    user = {topics.SIM_BRIDGE_NODE: {"control_period": 0.006}}  # --params wins
    params = node_parameters(
        "walk", SCENARIO, "realtime", SUMMARY, user, "trot", realtime_period_s=0.008
    )
    assert params[topics.SIM_BRIDGE_NODE]["control_period"] == 0.006
    assert params[topics.SWING_NODE]["latency_s"] == 0.006


def test_realtime_gives_the_gait_schedule_and_both_mpcs_one_shorter_horizon():
    steps, step_dt = REALTIME_MPC_HORIZON
    assert abs(steps * step_dt - 16 * 0.02) <= step_dt  # lockstep's 0.32 s, within one step
    params = node_parameters("walk", SCENARIO, "realtime", SUMMARY, {}, "trot")
    gait, stance = params[topics.GAIT_NODE], params[topics.STANCE_NODE]
    assert (gait["horizon_steps"], gait["horizon_dt"]) == (steps, step_dt)
    for mpc in ("mpc", "mpc_stand"):
        assert (stance[f"{mpc}.horizon_steps"], stance[f"{mpc}.dt"]) == (steps, step_dt)
    lockstep = node_parameters("walk", SCENARIO, "lockstep", SUMMARY, {}, "trot")
    assert "horizon_steps" not in lockstep[topics.GAIT_NODE]
    assert "mpc.horizon_steps" not in lockstep[topics.STANCE_NODE]


def test_the_bridge_control_period_reaches_the_estimator_unless_set_there():
    user = {topics.SIM_BRIDGE_NODE: {"control_period": 0.004}}
    params = node_parameters("walk", SCENARIO, "lockstep", SUMMARY, user, "trot")
    assert params[topics.ESTIMATOR_NODE]["control_period"] == 0.004
    user[topics.ESTIMATOR_NODE] = {"control_period": 0.002}
    params = node_parameters("walk", SCENARIO, "lockstep", SUMMARY, user, "trot")
    assert params[topics.ESTIMATOR_NODE]["control_period"] == 0.002
    assert (
        "control_period"
        not in node_parameters("walk", SCENARIO, "lockstep", SUMMARY, {}, "trot")[
            topics.ESTIMATOR_NODE
        ]
    )


def test_an_unknown_node_in_params_is_an_error_naming_it():
    with pytest.raises(ValueError, match="no node named 'nobody'"):
        node_parameters("walk", SCENARIO, "lockstep", SUMMARY, {"nobody": {}}, "trot")


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([], LOCKSTEP_OBSERVER_NICENESS),
        (["--mode", "realtime"], 0),
        (["--observer-nice", "5"], 5),
        (["--mode", "realtime", "--observer-nice", "3"], 3),
    ],
)
def test_observers_are_niced_in_lockstep_only_unless_told(argv, expected):
    args = _parser().parse_args(["--scenario", "s.yaml", *argv])
    assert observer_niceness(args) == expected


def test_observer_nice_outside_0_19_is_refused(capsys):
    with pytest.raises(SystemExit):
        _parser().parse_args(["--scenario", "s.yaml", "--observer-nice", "20"])
    assert "--observer-nice" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "layout"),
    [
        ([], "nodes"),
        (["--mode", "realtime"], "controllers"),
        (["--mode", "realtime", "--graph", "stand"], "nodes"),
        (["--mode", "realtime", "--single-process"], "single"),
        (["--single-process"], "single"),
        (["--single-process", "--layout", "single"], "single"),
        (["--layout", "controllers"], "controllers"),
        (["--mode", "realtime", "--layout", "nodes"], "nodes"),
    ],
)
def test_the_layout_defaults_to_controllers_in_realtime_walking_only(argv, layout):
    args = _parser().parse_args(["--scenario", "s.yaml", *argv])
    assert resolve_layout(args) == layout


def test_single_process_contradicting_the_layout_is_an_error():
    args = _parser().parse_args(["--scenario", "s.yaml", "--single-process", "--layout", "nodes"])
    with pytest.raises(ValueError, match="--single-process contradicts --layout nodes"):
        resolve_layout(args)


def test_the_controllers_layout_runs_the_walking_controllers_as_one_process():
    assert process_specs("walk", "nodes") == graph_nodes("walk")
    (group,) = process_specs("walk", "controllers")
    assert group is CONTROLLERS and group.output == topics.JOINT_COMMANDS
    assert process_specs("stand", "controllers") == graph_nodes("stand")  # one node anyway
