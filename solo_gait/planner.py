"""Gait planner facade: scheduler + footstep planner + swing trajectories, one call per tick.

The gait node calls ``GaitPlanner.step`` every control tick with the estimated base state, the
user command and the measured/estimated foot positions; the result carries everything the
stance (MPC) and swing controllers need. All arrays are in the world frame, leg order
FL FR HL HR, SI units.

Per leg:

- at lift-off (the first tick the scheduler reports swing) a ``SwingTrajectory`` starts from the
  foot's measured position at that tick, timed to the scheduler's predicted touchdown;
- while swinging, the footstep planner's foothold (predicted to touchdown) re-targets the
  trajectory every tick, re-timed to the current predicted touchdown (jump-free, see
  ``swing_trajectory``);
- at touchdown (first stance tick) the measured foot position is latched; the stance reference
  is that point with zero velocity and acceleration.

``footholds`` holds, for a swinging leg, its current touchdown target and, for a stance leg,
the foothold planned for its NEXT touchdown (time to touchdown = remaining stance + swing);
for a leg held by the ``stand`` gait it is the latched stance position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solo_gait._checks import finite_array, finite_arrays, finite_scalar
from solo_gait.footstep import FootstepConfig, FootstepPlanner, rot_z
from solo_gait.generator import STAND
from solo_gait.scheduler import GaitConfig, GaitScheduler, GaitState
from solo_gait.swing_trajectory import SwingConfig, SwingTrajectory

N_LEGS = 4
DEFAULT_HORIZON_STEPS = 16  # MPC horizon length, steps
DEFAULT_HORIZON_DT = 0.02  # s, MPC horizon step
_MIN_SWING = 1e-3  # s, shortest swing handed to SwingTrajectory.start
_ZERO3 = (0.0, 0.0, 0.0)
_NO_CURVE = (0.0,) * 5  # a stance leg's swing curve (zero duration: none)
# Stance width per template, as a factor on the lateral hip offsets (default 1). In a pace the
# two feet of one side carry the body for half a cycle. With the feet under the hips (0.147 m
# to the side, base 0.24 m high) holding the roll level against gravity takes a sideways force
# of 0.61 times the vertical one, which is the friction limit, and the roll oscillation grew
# until the robot sat down. With the feet 0.75 of that out, the ratio is 0.46. Pacing in place
# and at 0.25 m/s (lockstep), 0.6 settled into an uneven roll cycle that drifted sideways by
# 0.07-0.13 m/s, 0.75 and 0.85 by 0.01-0.05, and 0.85 tilted up to 9.9 deg when trot changed
# to pace (0.75: 8.6).
TEMPLATE_WIDTH_SCALE = {"pace": 0.75}


@dataclass(frozen=True)
class GaitPlan:
    """Output of one ``GaitPlanner.step``.

    ``state``: the gait state; ``contact_schedule``: (K, 4) bool predicted stance at t + k dt;
    ``foot_position_ref`` (4, 3) [m], ``foot_velocity_ref`` (4, 3) [m/s],
    ``foot_acceleration_ref`` (4, 3) [m/s^2]: world-frame foot references (stance legs: the
    latched stance point, zero velocity/acceleration); ``footholds`` (4, 3) [m] world (see the
    module docstring); ``base_velocity_cmd_world`` (3,) [m/s] the command rotated into the world
    frame (z = 0); ``yaw_rate_cmd`` [rad/s]; ``status``: the gait state's status;
    ``swing_curves`` (4, 5): per swinging leg the base vertical curve of its swing
    (``SwingTrajectory.vertical_curve``) with s since lift-off in place of the lift-off time
    (elapsed, duration, z0, z1, bump), zeros for a stance leg; ``touchdown_velocity`` [m/s] of
    every swing (``SwingConfig``). With these a consumer can carry a swing foot's reference
    along its own curve (``solo_msgs_py.extrapolate.plan_at``).
    """

    state: GaitState
    contact_schedule: np.ndarray
    foot_position_ref: np.ndarray
    foot_velocity_ref: np.ndarray
    foot_acceleration_ref: np.ndarray
    footholds: np.ndarray
    base_velocity_cmd_world: np.ndarray
    yaw_rate_cmd: float
    status: str
    swing_curves: np.ndarray
    touchdown_velocity: float


class GaitPlanner:
    """Scheduler + footstep planner + four swing trajectories behind one ``step`` call."""

    def __init__(
        self,
        config: GaitConfig | None = None,
        footstep_config: FootstepConfig | None = None,
        swing_config: SwingConfig | None = None,
    ) -> None:
        self._scheduler = GaitScheduler(config)
        self._footsteps = FootstepPlanner(footstep_config)
        self._swings = [SwingTrajectory(swing_config) for _ in range(N_LEGS)]
        self._t: float | None = None  # s, sim time of the last step
        self._was_stance: list[bool] | None = None  # per leg, stance at the previous step
        # m, per leg the latched stance (touchdown) position, world frame
        self._stance_pos: list[tuple[float, float, float]] = [_ZERO3] * N_LEGS

    @property
    def config(self) -> GaitConfig:
        return self._scheduler.config

    @property
    def scheduler(self) -> GaitScheduler:
        return self._scheduler

    def set_params(self, **changes: object) -> GaitConfig:
        """Change gait parameters at run time (see ``GaitScheduler.set_params``)."""
        return self._scheduler.set_params(**changes)

    def _blend_width(self, t: float, cfg: GaitConfig) -> None:
        """Move the footstep planner's stance width toward the template's
        (``TEMPLATE_WIDTH_SCALE``) at a bounded rate: from one width to another takes
        ``blend_time``, as a template change does, so targets never jump. ``stand`` keeps the
        width it has."""
        first, previous_t, self._t = self._t is None, self._t, t
        if cfg.gait == STAND:
            return
        target = TEMPLATE_WIDTH_SCALE.get(cfg.gait, 1.0)
        current = self._footsteps.width_scale
        if current == target:
            return
        if first:  # start at the template's width
            self._footsteps.set_width_scale(target)
            return
        step = (t - previous_t) * (1.0 - min(TEMPLATE_WIDTH_SCALE.values())) / cfg.blend_time
        if abs(target - current) > step:
            target = current + math.copysign(step, target - current)
        self._footsteps.set_width_scale(target)

    def step(
        self,
        t: float,
        base_position_world: np.ndarray,
        base_yaw: float,
        base_velocity_world: np.ndarray,
        cmd: np.ndarray,
        foot_positions_world: np.ndarray,
        horizon_steps: int = DEFAULT_HORIZON_STEPS,
        horizon_dt: float = DEFAULT_HORIZON_DT,
    ) -> GaitPlan:
        """Advance the gait to sim time ``t`` [s] and plan every foot.

        ``base_position_world`` (3,) [m]; ``base_yaw`` [rad]; ``base_velocity_world`` (3,) [m/s];
        ``cmd`` (3,) = (vx [m/s], vy [m/s], wz [rad/s]) in the heading frame;
        ``foot_positions_world`` (4, 3) [m] measured or estimated foot-ball centres.
        """
        t = finite_scalar(t, "t")
        try:
            yaw = finite_scalar(base_yaw, "base_yaw")
        except ValueError:
            finite_array(base_position_world, (3,), "base_position_world")  # checked first
            raise
        p_base, v_base, command, feet = finite_arrays(
            (
                (base_position_world, (3,), "base_position_world"),
                (base_velocity_world, (3,), "base_velocity_world"),
                (cmd, (3,), "cmd"),
                (foot_positions_world, (N_LEGS, 3), "foot_positions_world"),
            )
        )

        # The inputs are validated once above; the per-leg calls below use the modules'
        # unchecked entry points (same computations as the public, validating methods).
        state = self._scheduler.update(t)
        schedule = self._scheduler.contact_schedule(horizon_steps, horizon_dt)
        v_cmd = np.array([*(rot_z(yaw) @ command[:2]).tolist(), 0.0])
        wz = float(command[2])
        height = max(float(p_base[2]) - self._footsteps.config.ground_height, 0.0)
        cfg = self._scheduler.config
        self._blend_width(t, cfg)

        if self._was_stance is None:
            self._was_stance = [True] * N_LEGS
            self._stance_pos = [tuple(foot) for foot in feet.tolist()]

        # Footholds, planned for all legs in one call: a swinging leg's current touchdown, a
        # stance leg's next one (time to lift-off + swing; none while held by stand).
        in_stance = state.in_stance.tolist()
        time_to_switch = state.time_to_switch.tolist()
        time_to_touchdown = [
            tts + state.swing_duration if stance else tts
            for stance, tts in zip(in_stance, time_to_switch, strict=True)
        ]
        legs = [i for i in range(N_LEGS) if not in_stance[i] or math.isfinite(time_to_touchdown[i])]
        planned = self._footsteps._targets(
            legs,
            [time_to_touchdown[i] for i in legs],
            p_base,
            yaw,
            v_base,
            v_cmd,
            wz,
            state.stance_duration,
            height,
        )
        targets = {i: target for i, (target, _) in zip(legs, planned, strict=True)}

        # Rows of the four legs as float 3-tuples, stacked into (4, 3) arrays at the end.
        pos, vel, acc, footholds = [], [], [], []
        curves = [_NO_CURVE] * N_LEGS
        for i, (stance, was_stance) in enumerate(zip(in_stance, self._was_stance, strict=True)):
            if stance:
                if not was_stance:
                    self._stance_pos[i] = tuple(feet[i].tolist())  # touchdown: latch the foot
                pos.append(self._stance_pos[i])
                vel.append(_ZERO3)
                acc.append(_ZERO3)
                footholds.append(targets.get(i, self._stance_pos[i]))
                continue
            ttd = time_to_switch[i]
            target = targets[i]
            swing = self._swings[i]
            if was_stance:
                swing._start(feet[i], t, max(ttd, _MIN_SWING), target, cfg.swing_height)
            else:
                swing._update_target(target, t, t + ttd)
            position, velocity, acceleration, _ = swing._evaluate_values(t)
            pos.append(position)
            vel.append(velocity)
            acc.append(acceleration)
            footholds.append(swing._target)
            start, duration, z0, z1, bump = swing.vertical_curve
            curves[i] = (t - start, duration, z0, z1, bump)
        self._was_stance = in_stance
        return GaitPlan(
            state=state,
            contact_schedule=schedule,
            foot_position_ref=np.array(pos),
            foot_velocity_ref=np.array(vel),
            foot_acceleration_ref=np.array(acc),
            footholds=np.array(footholds),
            base_velocity_cmd_world=v_cmd,
            yaw_rate_cmd=wz,
            status=state.status,
            swing_curves=np.array(curves),
            touchdown_velocity=self._swings[0].config.touchdown_velocity,  # one config for all
        )
