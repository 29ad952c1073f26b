"""Fixtures shared across packages: gait plans of an ideal trotting robot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solo_gait.footstep import DEFAULT_HIP_OFFSETS
from solo_gait.planner import GaitPlanner
from solo_msgs_py.gait_plan import GaitPlanData, gait_plan_data
from solo_msgs_py.robot import FOOT_RADIUS

TROT_DT = 0.002  # s, one control tick of the fixture's plans
TROT_DT_NS = 2_000_000
TROT_HEIGHT = 0.24  # m


def trot_plans(seconds: float, cmd=(0.3, 0.0, 0.0)) -> list[GaitPlanData]:
    """Plans every 2 ms of an ideal robot: the base moves at the command, swing feet follow
    their references."""
    planner = GaitPlanner()
    feet = np.array([[x, y, FOOT_RADIUS] for x, y in DEFAULT_HIP_OFFSETS])
    p, yaw, plans = np.array([0.0, 0.0, TROT_HEIGHT]), 0.0, []
    for k in range(int(round(seconds / TROT_DT))):
        v = np.array(
            [math.cos(yaw) * cmd[0] - math.sin(yaw) * cmd[1],
             math.sin(yaw) * cmd[0] + math.cos(yaw) * cmd[1], 0.0]
        )  # fmt: skip
        plan = planner.step(k * TROT_DT, p, yaw, v, np.array(cmd), feet)
        feet = np.where(plan.state.in_stance[:, None], feet, plan.foot_position_ref)
        plans.append(
            gait_plan_data(
                plan,
                k * TROT_DT_NS,
                horizon_dt=0.02,
                command=np.zeros(3),
                body_height=TROT_HEIGHT,
                swing_height=0.06,
            )
        )
        p, yaw = p + v * TROT_DT, yaw + cmd[2] * TROT_DT
    return plans


@pytest.fixture(scope="session")
def trot() -> list[GaitPlanData]:
    """1.5 s of a 0.3 m/s trot (the gait has started by tick 250)."""
    return trot_plans(1.5)


@pytest.fixture(scope="session")
def make_trot():
    """:func:`trot_plans` itself, for tests that need other lengths or commands."""
    return trot_plans
