"""The launcher's wiring of node parameters (pure: nothing is started)."""

from __future__ import annotations

from pathlib import Path

import pytest

from solo_msgs_py import topics
from solo_msgs_py.qos import LATEST_INPUTS_PARAMETER
from solo_sim_bridge.launch import node_parameters

SCENARIO, SUMMARY = Path("/tmp/s.yaml"), Path("/tmp/summary.json")


def test_realtime_sets_latest_inputs_only_on_every_node_and_lockstep_does_not():
    realtime = node_parameters("walk", SCENARIO, "realtime", SUMMARY, {}, "trot")
    assert all(values[LATEST_INPUTS_PARAMETER] is True for values in realtime.values())
    lockstep = node_parameters("walk", SCENARIO, "lockstep", SUMMARY, {}, "trot")
    assert not any(LATEST_INPUTS_PARAMETER in values for values in lockstep.values())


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
