"""Dead-time compensation for the swing legs: control the state the torque will meet.

In a realtime graph a swing torque computed for tick t reaches the motors some milliseconds
later (transport and scheduling: command latency medians of 3.4-5.5 ms at 6 ms ticks on a
2-core machine). A computed-torque controller that compares the joints of tick t with the
references of tick t then lags its trajectory by that dead time, and the foot lands late: in
the realtime falls examined the plan had made a foot a stance foot while it was still in the
air. The standard remedy, the same Smith predictor the stance MPC uses
(``StanceControllerConfig.latency_s``), is to compute the torque for the moment it acts: the
joints and the base carried ``latency_s`` ahead at their measured velocities, and the foot
references of that moment (a foot that lands within the latency gets its foothold at rest).

The legs controlled stay those in swing at tick t (the stance node decides the others on the
plan of tick t). ``latency_s = 0`` (lockstep, where a command acts on its own tick) returns the
tick's inputs unchanged, so lockstep runs are bit-identical with or without this module.

Pure numpy, no rclpy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from solo_msgs_py.convert import JointArrays, OdometryArrays, seconds_to_ns
from solo_msgs_py.extrapolate import estimate_at, joints_at, plan_at
from solo_msgs_py.gait_plan import GaitPlanData

MAX_LATENCY_S = 0.05  # s: more dead time than this is no longer a latency to predict over


class SwingInputs(NamedTuple):
    """What the swing controller computes tick t's torques from."""

    joints: JointArrays  # carried to the moment the torque acts
    estimate: OdometryArrays  # likewise
    in_swing: np.ndarray  # (4,) bool: the legs in swing at tick t
    swing_progress: np.ndarray  # (4,) at the moment the torque acts (1 once landed)
    foot_position_ref: np.ndarray  # (4, 3) world, m, at that moment
    foot_velocity_ref: np.ndarray  # (4, 3) m/s
    foot_acceleration_ref: np.ndarray  # (4, 3) m/s^2
    foothold: np.ndarray  # (4, 3) planned landing points, m


def check_latency(latency_s: object) -> float:
    """``latency_s`` as a float in [0, MAX_LATENCY_S] s, or a ValueError naming it."""
    if isinstance(latency_s, bool) or not isinstance(latency_s, (int, float)):
        raise ValueError(f"latency_s: must be a number of seconds, got {latency_s!r}")
    if not (np.isfinite(latency_s) and 0.0 <= latency_s <= MAX_LATENCY_S):
        raise ValueError(f"latency_s: must be in [0, {MAX_LATENCY_S}] s, got {latency_s!r}")
    return float(latency_s)


def swing_inputs(
    joints: JointArrays,
    estimate: OdometryArrays,
    plan: GaitPlanData,
    stamp_ns: int,
    latency_s: float = 0.0,
) -> SwingInputs:
    """The swing controller's inputs for tick ``stamp_ns``, ``latency_s`` ahead.

    ``joints`` are tick ``stamp_ns``'s; ``estimate`` and ``plan`` may be older (they are
    carried forward, :mod:`solo_msgs_py.extrapolate`).
    """
    latency_s = check_latency(latency_s)
    now = plan_at(plan, stamp_ns)
    in_swing = ~np.asarray(now.in_stance, dtype=bool)
    if latency_s == 0.0:
        return SwingInputs(
            joints, estimate_at(estimate, stamp_ns), in_swing, now.swing_progress,
            now.foot_position_ref, now.foot_velocity_ref, now.foot_acceleration_ref, now.foothold,
        )  # fmt: skip
    acts_ns = stamp_ns + seconds_to_ns(latency_s)
    ahead = plan_at(plan, acts_ns)
    # A leg swinging now whose touchdown falls inside the latency: plan_at put its reference on
    # the foothold at rest; its progress counts as complete.
    landed = in_swing & np.asarray(ahead.in_stance, dtype=bool)
    progress = np.where(landed, 1.0, ahead.swing_progress)
    return SwingInputs(
        joints_at(joints, acts_ns), estimate_at(estimate, acts_ns), in_swing, progress,
        ahead.foot_position_ref, ahead.foot_velocity_ref, ahead.foot_acceleration_ref,
        ahead.foothold,
    )  # fmt: skip
