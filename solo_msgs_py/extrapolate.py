"""Carry an input of the tick before forward to this tick's time.

The gait, swing and stance nodes compute tick k from the state estimate (and the swing and stance
nodes from the gait plan) of tick k-1 (see :class:`solo_msgs_py.sync.StampSync`), so they work in
parallel with the estimator and the gait node instead of waiting for them. These helpers move
such an input over the gap ``g`` between its stamp and tick k (one control period, 2 ms):

- :func:`estimate_at`: the base position moves with the estimated velocity (0.6 mm at 0.3 m/s).
  The orientation and the velocities are kept: 2 ms of rotation at 1 rad/s is 2 mrad, and the
  velocities change by less than the estimator's noise in that time.
- :func:`joints_at`: the joint angles move with the measured joint velocities (the swing node's
  dead-time compensation, :mod:`solo_swing.preview`, carries the joints a command's latency
  ahead).
- :func:`plan_at`: a swing foot's reference moves along its own trajectory. Horizontally that
  trajectory is the gait node's quintic from the reference's position, velocity and acceleration
  to the foothold at rest at touchdown (:mod:`solo_gait.swing_trajectory`), so it is
  re-fitted here from the plan's own numbers and evaluated exactly. Vertically it is the swing's
  base curve (a bump, not a quintic) plus a quintic correction; the plan carries each swing's
  base curve (``swing_curve``, round 14), so that too is re-fitted and evaluated exactly. Within
  ``QUINTIC_MIN_REMAINING_S`` of touchdown, and vertically for a plan without the curve, the
  reference moves to second order (``p + v g + a g^2 / 2``, ``v + a g``). Second order alone
  was far off where the gap is long and the feet fast: over 12 ms (realtime's 6 ms ticks, the
  plan one tick old) at 1.5 m/s the swing feet's horizontal velocity references were 0.25 m/s
  off in the median (0.73 at p95) and their accelerations 42 m/s^2 (135), against 0.012 and 3.7
  for the quintic, what is left being the gait node's own re-targeting; vertically 0.134 m/s
  in the median. A leg whose ``time_to_switch`` falls inside the gap
  switches (lift-off: the swing starts at the stance point at rest; touchdown: the foot is at its
  foothold), and phase, progress and time to switch move on with the gait's nominal rates. The
  contact schedule's first row ("now") becomes the carried stance flags; the MPC solves with it,
  and a stale one at a lift-off or touchdown tick held wrong forces for the 20 ms until the next
  solve (measured: 4-8 % of ticks with a joint at the torque limit instead of none). Its later
  rows (20 ms apart) and everything else are kept; ``next_plan_in`` and the swing curves' time
  since lift-off count from the new stamp. A gait node with a ``plan_period`` (round 19: 6 ms
  in lockstep) leaves the ticks between its plans to this carry, so the gap is then up to that
  period plus a tick.

Pure numpy, no rclpy.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from solo_gait.swing_trajectory import VerticalCurve, quintic_state, vertical_state
from solo_msgs_py.convert import JointArrays, OdometryArrays, array_fields, read_only
from solo_msgs_py.gait_plan import GaitPlanData
from solo_msgs_py.rotations import quat_xyzw_to_matrix

NS = 1e-9  # s per ns
# A switch due within this much after the gap counts as inside it: the gait node's time to
# switch is a difference of floats, and one a few ns past a tick would otherwise switch a whole
# tick late.
SWITCH_TOLERANCE_S = 1e-6
# s: a swing foot closer than this to touchdown (at the plan's stamp) moves to second order, not
# along the re-fitted quintic. The gait node keeps a swing's target and touchdown time for its
# last min_replan_time (10 ms, SwingConfig), so there the plan's foothold and time to switch
# need not be the trajectory's own.
QUINTIC_MIN_REMAINING_S = 0.01


# Carries remembered per function (see _carried_once): the nodes of a process ask for one or
# two per tick (the swing node's latency compensation adds one ahead).
CARRY_MEMORY = 4
_Input = TypeVar("_Input", OdometryArrays, GaitPlanData)


def _carried_once(
    carry: Callable[[_Input, int], _Input],
) -> Callable[[_Input, int], _Input]:
    """``carry`` shared by the nodes of one process, for a shared input.

    A decoded estimate or plan is one read-only object for every node of the process that
    received it (:func:`solo_msgs_py.convert.decoded_once`), and the swing and stance nodes
    carry it to the same tick. The first call carries it; a later one for the same object and
    stamp returns that result, read-only as well. An input whose arrays can still be written
    (a caller's own) is carried each time: it could change after the first carry.
    """
    memory: list[tuple[object, int, object]] = []  # (input, stamp_ns, result), newest first

    @functools.wraps(carry)
    def shared(value: _Input, stamp_ns: int) -> _Input:
        if _writable(value):
            return carry(value, stamp_ns)
        for known, stamp, result in memory:
            if known is value and stamp == stamp_ns:
                return result
        result = carry(value, stamp_ns)
        if result is not value:
            read_only(result)
        memory.insert(0, (value, stamp_ns, result))
        del memory[CARRY_MEMORY:]
        return result

    shared.memory = memory  # type: ignore[attr-defined]
    return shared


def _writable(value: OdometryArrays | GaitPlanData) -> bool:
    """Whether any array of ``value`` can be written."""
    return any(a.flags.writeable for a in array_fields(value))


@_carried_once
def estimate_at(estimate: OdometryArrays, stamp_ns: int) -> OdometryArrays:
    """``estimate`` carried forward to ``stamp_ns`` (unchanged when it is not older)."""
    gap = (stamp_ns - estimate.stamp_ns) * NS
    if gap <= 0.0:
        return estimate
    v_world = quat_xyzw_to_matrix(estimate.orientation_xyzw) @ estimate.linear_velocity_body
    return estimate._replace(stamp_ns=stamp_ns, position=estimate.position + v_world * gap)


def joints_at(joints: JointArrays, stamp_ns: int) -> JointArrays:
    """``joints`` carried forward to ``stamp_ns`` at their velocities (unchanged when not older);
    velocities and efforts are kept."""
    gap = (stamp_ns - joints.stamp_ns) * NS
    if gap <= 0.0:
        return joints
    return joints._replace(stamp_ns=stamp_ns, position=joints.position + joints.velocity * gap)


@_carried_once
def plan_at(plan: GaitPlanData, stamp_ns: int) -> GaitPlanData:
    """``plan`` carried forward to ``stamp_ns`` (unchanged when it is not older).

    Two nodes call this every tick, so the per-leg scalars go through Python floats (four legs
    do not repay numpy's per-call cost) and the (4, 3) references through a few whole-array
    operations: about 3x faster than the same arithmetic as masked numpy, same values.
    """
    gap = (stamp_ns - plan.stamp_ns) * NS
    if gap <= 0.0:
        return plan
    period, beta = plan.step_period, plan.duty_factor
    stance_time, swing_time = beta * period, (1.0 - beta) * period
    per_stance, per_swing = 1.0 / max(stance_time, 1e-9), 1.0 / max(swing_time, 1e-9)
    advance = gap / period
    in_stance, time_to_switch, stance_progress, swing_progress, phase = [], [], [], [], []
    along, lands, rests = [], [], []  # per leg: moves along its swing / touched down / at rest
    for tts, stance, sp, wp, phi in zip(
        plan.time_to_switch.tolist(),
        plan.in_stance.tolist(),
        plan.stance_progress.tolist(),
        plan.swing_progress.tolist(),
        plan.phase.tolist(),
        strict=True,
    ):
        walking = tts >= 0.0  # -1: no switch ahead (held standing)
        if walking and tts <= gap + SWITCH_TOLERANCE_S:  # the leg switches inside the gap
            after = max(gap - tts, 0.0)  # time spent in the new phase
            if stance:  # lift-off: the swing starts at the stance point, at rest
                in_stance.append(False)
                time_to_switch.append(swing_time - after)
                stance_progress.append(0.0)
                swing_progress.append(min(after * per_swing, 1.0))
                along.append(False), lands.append(False), rests.append(True)
            else:  # touchdown: the foot is at its foothold
                in_stance.append(True)
                time_to_switch.append(stance_time - after)
                stance_progress.append(min(after * per_stance, 1.0))
                swing_progress.append(0.0)
                along.append(False), lands.append(True), rests.append(True)
        else:
            in_stance.append(stance)
            time_to_switch.append(tts - gap if walking else tts)
            if stance:  # progress moves on unless the leg is held standing (progress 0)
                stance_progress.append(min(sp + gap * per_stance, 1.0) if sp > 0.0 else 0.0)
                swing_progress.append(0.0)
            else:
                stance_progress.append(0.0)
                swing_progress.append(min(max(wp + gap * per_swing, 0.0), 1.0))
            along.append(not stance), lands.append(False), rests.append(False)
        phase.append((phi + advance) % 1.0 if walking else phi)

    position, velocity = plan.foot_position_ref, plan.foot_velocity_ref
    acceleration = plan.foot_acceleration_ref
    if any(along):
        moving = np.array(along, dtype=float)[:, None]
        # Second order for every moving foot; then the horizontal axes of those far enough
        # from touchdown along the re-fitted quintic.
        new_position = position + (velocity * gap + acceleration * (0.5 * gap * gap)) * moving
        new_velocity = velocity + acceleration * (gap * moving)
        before = plan.time_to_switch.tolist()  # s to touchdown at the plan's stamp
        refit = [
            (leg, before[leg])
            for leg in range(len(along))
            if along[leg] and before[leg] >= QUINTIC_MIN_REMAINING_S
        ]
        if refit:
            acceleration = acceleration.copy()
        curves = plan.swing_curve
        for leg, tts in refit:
            p, v, a, goal = position[leg], velocity[leg], acceleration[leg], plan.foothold[leg]
            for axis in (0, 1):
                new_position[leg, axis], new_velocity[leg, axis], a[axis] = quintic_state(
                    float(p[axis]), float(v[axis]), float(a[axis]), float(goal[axis]), tts, gap
                )
            if curves is None or curves[leg, 1] <= 0.0:  # a plan without the vertical curve
                continue
            elapsed, duration, z0, z1, bump = curves[leg].tolist()
            # Times from the plan's stamp: lift-off was ``elapsed`` ago, touchdown is in tts.
            new_position[leg, 2], new_velocity[leg, 2], a[2] = vertical_state(
                VerticalCurve(-elapsed, duration, z0, z1, bump),
                plan.touchdown_velocity,
                0.0,
                (float(p[2]), float(v[2]), float(a[2])),
                float(goal[2]),
                tts,
                gap,
            )
        position, velocity = new_position, new_velocity
    if any(rests):
        still = np.array(rests)
        position, velocity, acceleration = position.copy(), velocity.copy(), acceleration.copy()
        position[lands] = plan.foothold[lands]
        velocity[still] = 0.0
        acceleration[still] = 0.0
    stance_flags = np.array(in_stance)
    schedule = np.array(plan.contact_schedule, dtype=bool)
    schedule[0] = stance_flags
    curves = plan.swing_curve
    if curves is not None:  # elapsed is counted from the stamp; a switched leg has none
        curves = curves.copy()
        curves[curves[:, 1] > 0.0, 0] += gap
        curves[np.array(rests)] = 0.0
    return dataclasses.replace(
        plan,
        stamp_ns=stamp_ns,
        swing_curve=curves,
        next_plan_in=max(plan.next_plan_in - gap, 0.0),
        phase=np.array(phase),
        in_stance=stance_flags,
        stance_progress=np.array(stance_progress),
        swing_progress=np.array(swing_progress),
        time_to_switch=np.array(time_to_switch),
        contact_schedule=schedule,
        foot_position_ref=position,
        foot_velocity_ref=velocity,
        foot_acceleration_ref=acceleration,
    )
