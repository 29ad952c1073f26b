"""Carry an input of the tick before forward to this tick's time.

The gait, swing and stance nodes compute tick k from the state estimate (and the swing and stance
nodes from the gait plan) of tick k-1 (see :class:`solo_msgs_py.sync.StampSync`), so they work in
parallel with the estimator and the gait node instead of waiting for them. These helpers move
such an input over the gap ``g`` between its stamp and tick k (one control period, 2 ms):

- :func:`estimate_at`: the base position moves with the estimated velocity (0.6 mm at 0.3 m/s).
  The orientation and the velocities are kept: 2 ms of rotation at 1 rad/s is 2 mrad, and the
  velocities change by less than the estimator's noise in that time.
- :func:`plan_at`: a swing foot's reference moves along its own trajectory to second order
  (``p + v g + a g^2 / 2``, ``v + a g``); a leg whose ``time_to_switch`` falls inside the gap
  switches (lift-off: the swing starts at the stance point at rest; touchdown: the foot is at its
  foothold), and phase, progress and time to switch move on with the gait's nominal rates. The
  contact schedule's first row ("now") becomes the carried stance flags; the MPC solves with it,
  and a stale one at a lift-off or touchdown tick held wrong forces for the 20 ms until the next
  solve (measured: 4-8 % of ticks with a joint at the torque limit instead of none). Its later
  rows (20 ms apart) and everything else are kept.

Pure numpy, no rclpy.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from solo_msgs_py.convert import OdometryArrays
from solo_msgs_py.gait_plan import GaitPlanData
from solo_msgs_py.rotations import quat_xyzw_to_matrix

NS = 1e-9  # s per ns


def estimate_at(estimate: OdometryArrays, stamp_ns: int) -> OdometryArrays:
    """``estimate`` carried forward to ``stamp_ns`` (unchanged when it is not older)."""
    gap = (stamp_ns - estimate.stamp_ns) * NS
    if gap <= 0.0:
        return estimate
    v_world = quat_xyzw_to_matrix(estimate.orientation_xyzw) @ estimate.linear_velocity_body
    return estimate._replace(stamp_ns=stamp_ns, position=estimate.position + v_world * gap)


def plan_at(plan: GaitPlanData, stamp_ns: int) -> GaitPlanData:
    """``plan`` carried forward to ``stamp_ns`` (unchanged when it is not older)."""
    gap = (stamp_ns - plan.stamp_ns) * NS
    if gap <= 0.0:
        return plan
    period, beta = plan.step_period, plan.duty_factor
    stance_time, swing_time = beta * period, (1.0 - beta) * period
    tts = plan.time_to_switch  # -1: no switch ahead (held standing)
    switches = (tts >= 0.0) & (tts <= gap)
    was_stance = np.asarray(plan.in_stance, dtype=bool)
    in_stance = was_stance ^ switches
    lifts, lands = switches & was_stance, switches & ~was_stance
    after = gap - tts  # time spent in the new phase, for the legs that switch

    swinging = ~in_stance & ~lifts  # swing legs that stay in swing: along their trajectory
    position = plan.foot_position_ref.copy()
    velocity = plan.foot_velocity_ref.copy()
    acceleration = plan.foot_acceleration_ref
    position[swinging] += velocity[swinging] * gap + 0.5 * acceleration[swinging] * gap**2
    velocity[swinging] += acceleration[swinging] * gap
    position[lands] = plan.foothold[lands]
    velocity[lands | lifts] = 0.0
    acceleration = np.where((lands | lifts)[:, None], 0.0, acceleration)

    time_to_switch = np.where(tts >= 0.0, tts - gap, tts)
    time_to_switch[lifts] = swing_time - after[lifts]
    time_to_switch[lands] = stance_time - after[lands]
    walking = tts >= 0.0
    stays_walking_stance = in_stance & ~lands & (plan.stance_progress > 0.0)  # not held
    stance_progress = np.where(
        stays_walking_stance, plan.stance_progress + gap / max(stance_time, 1e-9), 0.0
    )
    stance_progress[lands] = after[lands] / max(stance_time, 1e-9)
    swing_progress = np.where(
        ~in_stance & ~lifts, plan.swing_progress + gap / max(swing_time, 1e-9), 0.0
    )
    swing_progress[lifts] = after[lifts] / max(swing_time, 1e-9)
    phase = np.where(walking, (plan.phase + gap / period) % 1.0, plan.phase)
    schedule = np.array(plan.contact_schedule, dtype=bool)
    schedule[0] = in_stance
    return dataclasses.replace(
        plan,
        stamp_ns=stamp_ns,
        contact_schedule=schedule,
        phase=phase,
        in_stance=in_stance,
        stance_progress=np.clip(stance_progress, 0.0, 1.0),
        swing_progress=np.clip(swing_progress, 0.0, 1.0),
        time_to_switch=time_to_switch,
        foot_position_ref=position,
        foot_velocity_ref=velocity,
        foot_acceleration_ref=acceleration,
    )
