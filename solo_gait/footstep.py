"""Footstep planner: where a swinging foot should touch down (paper §IV-B, eq. 24-27).

For leg i the foothold (world frame) is

    r_i = p_shoulder,i(t_td) + (t_stance / 2) v + k (v - v_cmd) + 1/2 sqrt(h / g) (v x w_cmd)

- ``p_shoulder,i(t_td) = p_base(t_td) + R_z(psi(t_td)) l_i`` (eq. 25): the hip of leg i projected
  on the ground, ``l_i`` its horizontal position in the base frame (foot under the hip in the
  standing pose: x +-0.1946, y +-0.14695 m, pinocchio standing configuration). The base pose is
  PREDICTED at touchdown, ``t_td = now + time_to_touchdown``, by integrating the commanded twist
  (world-frame velocity ``v_cmd`` rotating with the commanded yaw rate ``w_cmd``, i.e. an arc):
  the paper's ``p_k`` is the base at the step's touchdown, not at the planning tick, and
  without the prediction the foothold would lag the body by the remaining swing time.
- symmetry term (eq. 26): half the stance-time displacement, so the foot is under the hip at
  mid-stance (Raibert), plus velocity feedback ``k (v - v_cmd)`` with ``v`` the measured base
  velocity: a robot running faster than commanded steps further ahead to brake.
- centrifugal term (eq. 27): ``v x w_cmd`` with ``w_cmd = (0, 0, wz)``, i.e. ``(vy wz, -vx wz)``,
  which puts the feet outward of a turn (forward + left turn -> -y).

Only the horizontal components of the velocities are used. The result is on the ground: its z is
``ground_height + FOOT_RADIUS``, the height of the foot-ball centre (which the foot frames of the
model describe) when the ball touches a flat floor at ``ground_height``.

The step is clipped to the leg's workspace: if the horizontal distance of ``r_i`` from the
predicted shoulder point exceeds ``max_step_radius`` it is scaled back onto that circle.

Lock: once the remaining swing time is below ``lock_time`` the target of that leg is frozen
(returned unchanged, status ``"locked"``) so the swing trajectory is not re-planned in its last
instants; a leg with no stored target yet is planned normally. The lock releases by itself as
soon as a call reports a remaining time >= ``lock_time`` (the next stance or swing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from solo_gait._checks import check_leg_index, finite_array, finite_scalar
from solo_msgs_py.robot import FOOT_RADIUS, GRAVITY

N_LEGS = 4
HIP_X = 0.1946  # m, HAA joint x in base_link
FOOT_Y = 0.14695  # m, standing foot y in base_link (HAA 0.0875 + 0.05945 lateral offsets)
# (4, 2) m, horizontal foot-under-hip positions in base_link, leg order FL FR HL HR.
DEFAULT_HIP_OFFSETS: tuple[tuple[float, float], ...] = (
    (HIP_X, FOOT_Y),
    (HIP_X, -FOOT_Y),
    (-HIP_X, FOOT_Y),
    (-HIP_X, -FOOT_Y),
)
SMALL_YAW_RATE = 1e-9  # rad/s, below this the arc prediction uses its straight-line limit
MAX_STEP_RADIUS_LIMIT = 0.5  # m, sanity bound on the configured workspace radius

STATUS_PLANNED = "planned"
STATUS_CLIPPED = "clipped"
STATUS_LOCKED = "locked"


@dataclass(frozen=True)
class FootstepConfig:
    """Footstep planner parameters.

    ``feedback_gain`` k [s] of eq. 26; ``max_step_radius`` [m], horizontal workspace radius around
    the shoulder point; ``lock_time`` [s], remaining swing time below which the target freezes;
    ``ground_height`` [m], floor z in the world frame; ``foot_radius`` [m], ball radius added to
    it; ``gravity`` [m/s^2]; ``hip_offsets`` (4, 2) [m], l_i in base_link.
    """

    feedback_gain: float = 0.03
    max_step_radius: float = 0.12
    lock_time: float = 0.03
    ground_height: float = 0.0
    foot_radius: float = FOOT_RADIUS
    gravity: float = GRAVITY
    hip_offsets: tuple[tuple[float, float], ...] = field(default=DEFAULT_HIP_OFFSETS)

    def __post_init__(self) -> None:
        if finite_scalar(self.feedback_gain, "feedback_gain") < 0.0:
            raise ValueError(f"feedback_gain must be >= 0, got {self.feedback_gain}")
        radius = finite_scalar(self.max_step_radius, "max_step_radius")
        if not 0.0 < radius <= MAX_STEP_RADIUS_LIMIT:
            raise ValueError(
                f"max_step_radius must be in (0, {MAX_STEP_RADIUS_LIMIT}] m, got {radius}"
            )
        if finite_scalar(self.lock_time, "lock_time") < 0.0:
            raise ValueError(f"lock_time must be >= 0, got {self.lock_time}")
        finite_scalar(self.ground_height, "ground_height")
        if finite_scalar(self.foot_radius, "foot_radius") < 0.0:
            raise ValueError(f"foot_radius must be >= 0, got {self.foot_radius}")
        if finite_scalar(self.gravity, "gravity") <= 0.0:
            raise ValueError(f"gravity must be > 0, got {self.gravity}")
        offsets = finite_array(self.hip_offsets, (N_LEGS, 2), "hip_offsets")
        object.__setattr__(self, "hip_offsets", tuple(tuple(map(float, r)) for r in offsets))


class Foothold(NamedTuple):
    """A planned foothold: ``position`` (3,) world [m] (ball centre), ``status``
    (``"planned"``, ``"clipped"`` to the workspace, or ``"locked"``)."""

    position: np.ndarray
    status: str


def rot_z(yaw: float) -> np.ndarray:
    """(2, 2) rotation of the plane by ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def predict_base_xy(
    position_xy: np.ndarray, yaw: float, velocity_xy: np.ndarray, yaw_rate: float, dt: float
) -> tuple[np.ndarray, float]:
    """Base (x, y) [m] and yaw [rad] after ``dt`` [s] of a constant twist.

    ``velocity_xy`` (2,) is the world-frame velocity now [m/s]; it turns with the yaw rate
    [rad/s] (constant velocity in the heading frame), so the path is a circular arc.
    """
    xy, yaws = _predict_base_xy_stacked(position_xy, yaw, velocity_xy, yaw_rate, [dt])
    return xy[0], yaws[0]


def _predict_base_xy_stacked(
    position_xy: np.ndarray, yaw: float, velocity_xy: np.ndarray, yaw_rate: float, dts: list
) -> tuple[np.ndarray, list[float]]:
    """``predict_base_xy`` after each of the times ``dts`` [s]: (n, 2) positions [m] and n
    yaws [rad]. The n arc integrals are stacked into one (n, 2, 2) product, which numpy
    evaluates as the n separate (2, 2) products (the same values, a fraction of the calls)."""
    angles = [yaw_rate * dt for dt in dts]
    if abs(yaw_rate) < SMALL_YAW_RATE:
        displacement = np.array(dts)[:, None] * velocity_xy
    else:
        # integral_0^dt R_z(w tau) v dtau, its entries divided by the rate one by one (the
        # values of the matrix divided by it); row-major 2 × 2 blocks in one flat list, which
        # numpy converts faster than nested ones
        integrals = []
        for angle in angles:
            s, c = math.sin(angle), math.cos(angle)
            integrals += (s / yaw_rate, (c - 1.0) / yaw_rate, (1.0 - c) / yaw_rate, s / yaw_rate)
        displacement = np.array(integrals).reshape(-1, 2, 2) @ velocity_xy
    return position_xy + displacement, [yaw + angle for angle in angles]


class FootstepPlanner:
    """Eq. 24-27 footholds with touchdown prediction, workspace clipping and a late-swing lock."""

    def __init__(self, config: FootstepConfig | None = None) -> None:
        self._config = config if config is not None else FootstepConfig()
        self._width_scale = 1.0
        self._hips = np.array(self._config.hip_offsets)
        self._hip_offsets = self._config.hip_offsets  # the same as float tuples
        self._last: list[tuple[float, float, float] | None] = [None] * N_LEGS

    @property
    def config(self) -> FootstepConfig:
        return self._config

    @property
    def width_scale(self) -> float:
        """Factor on the lateral (y) hip offsets l_i in use (1: the configured stance width)."""
        return self._width_scale

    def set_width_scale(self, scale: float) -> None:
        """Plan with the lateral hip offsets scaled by ``scale`` in (0, 1]: footholds closer to
        the body's midline (a pace puts its feet under the body, see ``GaitPlanner``)."""
        scale = finite_scalar(scale, "width_scale")
        if not 0.0 < scale <= 1.0:
            raise ValueError(f"width_scale must be in (0, 1], got {scale}")
        if scale == self._width_scale:
            return
        self._width_scale = scale
        self._hip_offsets = tuple((x, y * scale) for x, y in self._config.hip_offsets)
        self._hips = np.array(self._hip_offsets)

    def reset(self) -> None:
        """Forget every stored (possibly locked) target."""
        self._last = [None] * N_LEGS

    def shoulder_point(
        self, leg_index: int, base_position_world: np.ndarray, base_yaw: float
    ) -> np.ndarray:
        """(2,) world (x, y) [m] of leg ``leg_index``'s hip projected on the ground (eq. 25)."""
        i = check_leg_index(leg_index)
        p = finite_array(base_position_world, (3,), "base_position_world")
        yaw = finite_scalar(base_yaw, "base_yaw")
        return p[:2] + rot_z(yaw) @ self._hips[i]

    def plan(
        self,
        leg_index: int,
        base_position_world: np.ndarray,
        base_yaw: float,
        base_velocity_world: np.ndarray,
        cmd_velocity_world: np.ndarray,
        cmd_yaw_rate: float,
        stance_duration: float,
        time_to_touchdown: float,
        base_height: float,
    ) -> Foothold:
        """Foothold of leg ``leg_index`` (0..3, FL FR HL HR) in the world frame.

        ``base_position_world`` (3,) [m]; ``base_yaw`` [rad]; ``base_velocity_world`` (3,)
        measured [m/s]; ``cmd_velocity_world`` (3,) commanded [m/s] (z ignored);
        ``cmd_yaw_rate`` [rad/s]; ``stance_duration`` [s] of the coming stance;
        ``time_to_touchdown`` [s] until this leg lands; ``base_height`` h [m] above the ground.
        """
        i = check_leg_index(leg_index)
        p = finite_array(base_position_world, (3,), "base_position_world")
        yaw = finite_scalar(base_yaw, "base_yaw")
        v = finite_array(base_velocity_world, (3,), "base_velocity_world")[:2]
        v_cmd = finite_array(cmd_velocity_world, (3,), "cmd_velocity_world")[:2]
        wz = finite_scalar(cmd_yaw_rate, "cmd_yaw_rate")
        t_stance = finite_scalar(stance_duration, "stance_duration")
        if t_stance < 0.0:
            raise ValueError(f"stance_duration must be >= 0, got {t_stance}")
        t_td = finite_scalar(time_to_touchdown, "time_to_touchdown")
        if t_td < 0.0:
            raise ValueError(f"time_to_touchdown must be >= 0, got {t_td}")
        h = finite_scalar(base_height, "base_height")
        if h < 0.0:
            raise ValueError(f"base_height must be >= 0, got {h}")

        return self._plan(i, p, yaw, v, v_cmd, wz, t_stance, t_td, h)

    def _plan(
        self,
        i: int,
        p: np.ndarray,
        yaw: float,
        v: np.ndarray,
        v_cmd: np.ndarray,
        wz: float,
        t_stance: float,
        t_td: float,
        h: float,
    ) -> Foothold:
        """``plan`` on validated inputs: ``p`` (>= 2,) [m], ``v`` and ``v_cmd`` (>= 2,) [m/s]
        (only x, y used), the rest as in ``plan``."""
        [(target, status)] = self._targets([i], [t_td], p, yaw, v, v_cmd, wz, t_stance, h)
        return Foothold(np.array(target), status)

    def _targets(
        self,
        legs: list[int],
        times_to_touchdown: list[float],
        p: np.ndarray,
        yaw: float,
        v: np.ndarray,
        v_cmd: np.ndarray,
        wz: float,
        t_stance: float,
        h: float,
    ) -> list[tuple[tuple[float, float, float], str]]:
        """``_plan`` for several legs at once (the planner's per-tick path): per leg of
        ``legs``, touching down after the matching ``times_to_touchdown`` [s], the foothold as
        a float 3-tuple [m] and its status; the other inputs as in ``_plan``."""
        cfg = self._config
        results: list = [None] * len(legs)
        planned = []  # (position in legs, leg, time to touchdown) of the legs not locked
        for n, (i, t_td) in enumerate(zip(legs, times_to_touchdown, strict=True)):
            last = self._last[i]
            if t_td < cfg.lock_time and last is not None:
                results[n] = (last, STATUS_LOCKED)
            else:
                planned.append((n, i, t_td))
        if not planned:
            return results

        # Shoulder points at touchdown: the predicted base plus the hip offset rotated by the
        # predicted yaw, for all the planned legs in stacked (n, 2, 2) products (the values of
        # the per-leg products, see _predict_base_xy_stacked).
        base_xy, yaws = _predict_base_xy_stacked(
            p[:2], yaw, v_cmd[:2], wz, [t_td for _, _, t_td in planned]
        )
        rotations, hips = [], []  # rot_z of each predicted yaw, and each leg's hip offset
        for (_, i, _), yaw_td in zip(planned, yaws, strict=True):
            c, s = math.cos(yaw_td), math.sin(yaw_td)
            rotations += (c, -s, s, c)
            hips += self._hip_offsets[i]
        hip_offsets = np.array(rotations).reshape(-1, 2, 2) @ np.array(hips).reshape(-1, 2, 1)
        shoulders = (base_xy + hip_offsets[:, :, 0]).tolist()

        vx, vy = v[:2].tolist()
        cx, cy = v_cmd[:2].tolist()
        # Scalar arithmetic, the same operations as the former (2,)-array expressions.
        k, half_stance = cfg.feedback_gain, 0.5 * t_stance
        centrifugal = 0.5 * math.sqrt(h / cfg.gravity)
        step_x = half_stance * vx + k * (vx - cx) + centrifugal * (vy * wz)
        step_y = half_stance * vy + k * (vy - cy) + centrifugal * (-vx * wz)
        status = STATUS_PLANNED
        length = math.sqrt(step_x * step_x + step_y * step_y)
        if length > cfg.max_step_radius:
            scale = cfg.max_step_radius / length
            step_x, step_y = step_x * scale, step_y * scale
            status = STATUS_CLIPPED
        z = cfg.ground_height + cfg.foot_radius
        for (n, i, _), (shoulder_x, shoulder_y) in zip(planned, shoulders, strict=True):
            target = (shoulder_x + step_x, shoulder_y + step_y, z)
            self._last[i] = target
            results[n] = (target, status)
        return results
