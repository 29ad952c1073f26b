"""Swing-foot reference trajectory from lift-off to a (moving) foothold, world frame.

Paper §III/§IV-B: the swing controller needs the foot position, velocity and acceleration.

Shape of one swing (lift-off at ``t0``, touchdown planned at ``t0 + T``, ``s = (t - t0)/T``):

- horizontal (x, y): a quintic from the current state to the target with zero velocity and
  acceleration at touchdown. At ``start`` the current state is the lift-off point at rest, so
  the first quintic is the minimum-jerk blend ``10 s^3 - 15 s^4 + 6 s^5``;
- vertical (z): ``z_b(s) = z0 + (z1 - z0) m(s) + H w(s) + v_td T b(s)`` with
  ``m = 10 s^3 - 15 s^4 + 6 s^5`` (min-jerk, m(1/2) = 1/2), ``w = 64 s^3 (1 - s)^3`` (the bump,
  w(1/2) = 1, zero value, slope and curvature at both ends) and
  ``b = 6 s^3 - 23 s^4 + 27 s^5 - 10 s^6`` (b = b' = b'' = 0 at 0, b(1) = b''(1) = 0, b'(1) = 1,
  b(1/2) = 0). So z starts at rest, passes ``apex = max(z0, z1) + swing_height`` at mid-swing
  (``H = apex - (z0 + z1)/2``), and touches down with vertical velocity ``v_td`` (0 by default,
  or slightly negative so the foot keeps seeking the ground) and zero acceleration.

Re-planning without jumps. ``update_target(target, t, touchdown_time)`` re-fits, at time ``t``:

- horizontally, a new quintic boundary-value problem from the CURRENT reference position,
  velocity and acceleration at ``t`` to ``(target, 0, 0)`` at the touchdown time;
- vertically, a quintic CORRECTION ``e(t)`` added to ``z_b``, fitted from the current value,
  slope and curvature of ``e`` at ``t`` to the end values that make ``z_b + e`` reach
  ``(target_z, v_td, 0)`` at the (possibly re-timed) touchdown; ``z_b`` is continued past its
  original end as ``z1 + v_td (t - t_end)`` (C2, since ``z_b''(1) = 0``).

Both new pieces start with exactly the position, velocity and acceleration the old reference had
at ``t``, so the reference is C2 (position, velocity and acceleration continuous) however often
and however far the target moves; only the jerk can change at a re-plan. Targets arriving less
than ``min_replan_time`` before touchdown are ignored (a quintic over a vanishing interval
would need unbounded acceleration; the footstep planner's lock keeps them rarer still).

After touchdown time the reference holds the target horizontally and continues vertically with
``v_td`` (status ``"done"``), which is again C2 at the end point.
"""

from __future__ import annotations

import functools
import itertools
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from solo_gait._checks import finite_array, finite_scalar

MAX_SWING_HEIGHT = 0.15  # m
MIN_DURATION = 1e-3  # s, shortest swing accepted by start()
TARGET_TOLERANCE = 1e-12  # m, target changes below this are not re-planned
TIME_TOLERANCE = 1e-9  # s, touchdown-time changes below this are not re-planned

# Polynomials in s in increasing powers (numpy.polynomial convention).
_MIN_JERK = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0, 0.0])
_BUMP = 64.0 * np.array([0.0, 0.0, 0.0, 1.0, -3.0, 3.0, -1.0])
_TOUCHDOWN_SLOPE = np.array([0.0, 0.0, 0.0, 6.0, -23.0, 27.0, -10.0])

STATUS_IDLE = "idle"  # start() not called yet
STATUS_SWINGING = "swinging"
STATUS_DONE = "done"  # past the touchdown time


@dataclass(frozen=True)
class SwingConfig:
    """``swing_height`` [m] default apex height above max(lift-off, target);
    ``touchdown_velocity`` [m/s] vertical foot velocity at touchdown (<= 0);
    ``min_replan_time`` [s] no re-planning closer than this to touchdown."""

    swing_height: float = 0.05
    touchdown_velocity: float = 0.0
    min_replan_time: float = 0.01

    def __post_init__(self) -> None:
        h = finite_scalar(self.swing_height, "swing_height")
        if not 0.0 <= h <= MAX_SWING_HEIGHT:
            raise ValueError(f"swing_height must be in [0, {MAX_SWING_HEIGHT}] m, got {h}")
        if finite_scalar(self.touchdown_velocity, "touchdown_velocity") > 0.0:
            raise ValueError(f"touchdown_velocity must be <= 0, got {self.touchdown_velocity}")
        if finite_scalar(self.min_replan_time, "min_replan_time") < 0.0:
            raise ValueError(f"min_replan_time must be >= 0, got {self.min_replan_time}")


class SwingReference(NamedTuple):
    """Foot reference in the world frame: ``position`` (3,) [m], ``velocity`` (3,) [m/s],
    ``acceleration`` (3,) [m/s^2]; ``status`` ``"swinging"``, ``"done"`` or ``"idle"``."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    status: str


def quintic_coefficients(
    x0: np.ndarray,
    v0: np.ndarray,
    a0: np.ndarray,
    xf: np.ndarray,
    vf: np.ndarray,
    af: np.ndarray,
    duration: float,
) -> np.ndarray:
    """(6, n) coefficients c_k (increasing powers of tau = t - t_start) of the quintic with
    position/velocity/acceleration (x0, v0, a0) at tau = 0 and (xf, vf, af) at tau = duration.

    Inputs are (n,) arrays in consistent units; ``duration`` [s] > 0.
    """
    d = float(duration)
    dx = xf - x0
    c3 = (20.0 * dx - (8.0 * vf + 12.0 * v0) * d - (3.0 * a0 - af) * d**2) / (2.0 * d**3)
    c4 = (-30.0 * dx + (14.0 * vf + 16.0 * v0) * d + (3.0 * a0 - 2.0 * af) * d**2) / (2.0 * d**4)
    c5 = (12.0 * dx - 6.0 * (vf + v0) * d - (a0 - af) * d**2) / (2.0 * d**5)
    return np.array([x0, v0, 0.5 * a0, c3, c4, c5])


# One axis of a polynomial in increasing powers, with the coefficients of its first and second
# derivative: plain float tuples, evaluated by Horner's rule in Python floats. Per tick only a
# handful of scalars are needed, and numpy.polynomial.polyval costs microseconds of dispatch per
# call; the Horner loop below performs exactly polyval's operations in the same order, so the
# results are bit-identical to the former polyval evaluation.
_Axis = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]


def _axis(coeffs: Sequence[float]) -> _Axis:
    """A polynomial (increasing powers) and its first two derivatives, fitted once per plan."""
    value = tuple(map(float, coeffs))
    # (c_1 * 1.0, c_2 * 2.0, ...) with map rather than a generator: three fits per swinging
    # leg and tick.
    first = tuple(map(operator.mul, value[1:], itertools.count(1.0)))
    second = tuple(map(operator.mul, first[1:], itertools.count(1.0)))
    return value, first, second


def _horner(coeffs: tuple[float, ...], x: float) -> float:
    """Value at ``x`` of the polynomial ``coeffs`` (increasing powers), polyval's recurrence."""
    acc = coeffs[-1]
    for c in coeffs[-2::-1]:
        acc = c + acc * x
    return acc


def _eval_axis(axis: _Axis, x: float) -> tuple[float, float, float]:
    """Value, first and second derivative at ``x`` of an ``_axis``."""
    value, first, second = axis
    if len(value) == 6:
        # A quintic (every axis but the base vertical curve, several times per tick): the
        # recurrences of _horner written out, the same operations in the same order.
        c0, c1, c2, c3, c4, c5 = value
        d0, d1, d2, d3, d4 = first
        e0, e1, e2, e3 = second
        return (
            c0 + (c1 + (c2 + (c3 + (c4 + c5 * x) * x) * x) * x) * x,
            d0 + (d1 + (d2 + (d3 + d4 * x) * x) * x) * x,
            e0 + (e1 + (e2 + e3 * x) * x) * x,
        )
    return _horner(value, x), _horner(first, x), _horner(second, x)


def _quintic_axis(
    x0: float, v0: float, a0: float, xf: float, vf: float, af: float, d: float
) -> _Axis:
    """``_axis`` of the quintic of ``quintic_coefficients`` for one scalar axis (same formula,
    same operation order, in Python floats)."""
    dx = xf - x0
    c3 = (20.0 * dx - (8.0 * vf + 12.0 * v0) * d - (3.0 * a0 - af) * d**2) / (2.0 * d**3)
    c4 = (-30.0 * dx + (14.0 * vf + 16.0 * v0) * d + (3.0 * a0 - 2.0 * af) * d**2) / (2.0 * d**4)
    c5 = (12.0 * dx - 6.0 * (vf + v0) * d - (a0 - af) * d**2) / (2.0 * d**5)
    return _axis((x0, v0, 0.5 * a0, c3, c4, c5))


def quintic_state(
    x0: float, v0: float, a0: float, target: float, duration: float, t: float
) -> tuple[float, float, float]:
    """Position, velocity and acceleration at ``t`` of the horizontal swing curve: the quintic
    from ``(x0, v0, a0)`` at 0 to ``(target, 0, 0)`` at ``duration`` [s] > 0, for one axis, as
    the trajectory itself fits and evaluates it (:func:`solo_msgs_py.extrapolate.plan_at`
    re-fits a plan's curve with it)."""
    return _eval_axis(_quintic_axis(x0, v0, a0, target, 0.0, 0.0, duration), t)


_ZERO_AXIS = _axis((0.0,) * 6)
Vec3 = tuple[float, float, float]
_ZERO3: Vec3 = (0.0, 0.0, 0.0)


class VerticalCurve(NamedTuple):
    """The base vertical curve ``z_b`` of one swing, as ``start`` built it: lift-off at sim time
    ``start_time`` [s] from height ``z0`` [m] toward ``z1`` [m] (the target's height then) over
    ``duration`` [s], with the bump's height ``bump`` [m] (``H`` of the module docstring)."""

    start_time: float
    duration: float
    z0: float
    z1: float
    bump: float


@functools.lru_cache(maxsize=16)
def _base_vertical_axis(z0: float, z1: float, bump: float, v_td: float, duration: float) -> _Axis:
    """``_axis`` of ``z_b(s)`` (module docstring) for one swing. Cached: :func:`vertical_state`
    sees the same curve on every tick of a swing (an ``_axis`` is immutable, so sharing is
    safe)."""
    base = np.zeros(7)
    base[0] = z0
    base += (z1 - z0) * _MIN_JERK + bump * _BUMP + v_td * duration * _TOUCHDOWN_SLOPE
    return _axis(base.tolist())


def _base_vertical_state(
    axis: _Axis, z1: float, v_td: float, duration: float, tau: float
) -> tuple[float, float, float]:
    """z_b, dz_b/dt, d2z_b/dt2 [m, m/s, m/s^2] at ``tau`` s after lift-off; past the curve's end
    it goes on as ``z1 + v_td (tau - duration)`` (C2 there, since z_b''(1) = 0)."""
    s = tau / duration
    if s >= 1.0:
        return z1 + v_td * (s - 1.0) * duration, v_td, 0.0
    z, dz, ddz = _eval_axis(axis, s)
    return z, dz / duration, ddz / duration**2


def vertical_state(
    curve: VerticalCurve,
    touchdown_velocity: float,
    t: float,
    state: tuple[float, float, float],
    target_z: float,
    touchdown_time: float,
    t_eval: float,
) -> tuple[float, float, float]:
    """Height, vertical velocity and acceleration at ``t_eval`` of the vertical swing curve
    whose reference at ``t`` was ``state`` (z, dz, ddz), re-fitted there, as ``update_target``
    does, to reach ``target_z`` with ``touchdown_velocity`` and no acceleration at
    ``touchdown_time`` (all times sim time, s; ``t <= t_eval``, ``t < touchdown_time``).

    ``z_b`` comes from ``curve``; the correction is the quintic from the reference's own offset
    from ``z_b`` at ``t``. A correction fitted earlier toward the same end values is the same
    quintic, so between re-targets this is the trajectory itself
    (:func:`solo_msgs_py.extrapolate.plan_at` carries a plan's swing feet with it)."""
    axis = _base_vertical_axis(curve.z0, curve.z1, curve.bump, touchdown_velocity, curve.duration)
    z1, duration = curve.z1, curve.duration
    zb, dzb, ddzb = _base_vertical_state(
        axis, z1, touchdown_velocity, duration, t - curve.start_time
    )
    zb_end, dzb_end, ddzb_end = _base_vertical_state(
        axis, z1, touchdown_velocity, duration, touchdown_time - curve.start_time
    )
    z, dz, ddz = state
    correction = _quintic_axis(
        z - zb,
        dz - dzb,
        ddz - ddzb,
        target_z - zb_end,
        touchdown_velocity - dzb_end,
        -ddzb_end,
        touchdown_time - t,
    )
    e, de, dde = _eval_axis(correction, t_eval - t)
    zb, dzb, ddzb = _base_vertical_state(
        axis, z1, touchdown_velocity, duration, t_eval - curve.start_time
    )
    return zb + e, dzb + de, ddzb + dde


class SwingTrajectory:
    """One leg's swing reference; ``start`` at lift-off, ``update_target`` as the foothold moves,
    ``evaluate`` every tick."""

    def __init__(self, config: SwingConfig | None = None) -> None:
        self._config = config if config is not None else SwingConfig()
        self._started = False
        self._t0 = 0.0
        self._base_duration = 1.0  # s, T of the base vertical curve
        self._base_z = _axis((0.0,) * 7)  # z_b in s and its derivatives
        self._base_z0 = 0.0  # m, z_b at s = 0 (the lift-off height)
        self._base_z1 = 0.0  # m, z_b at s = 1
        self._base_bump = 0.0  # m, H of the module docstring
        self._t_end = 1.0  # s, current touchdown time
        self._target = (0.0, 0.0, 0.0)  # m, (x, y, z)
        self._t_xy = 0.0  # s, start of the current horizontal quintic
        self._xy = (_ZERO_AXIS, _ZERO_AXIS)  # x and y quintics in t - t_xy
        self._t_e = 0.0  # s, start of the current vertical correction quintic
        self._e = _ZERO_AXIS  # vertical correction quintic in t - t_e
        self._t_last = 0.0  # s, last evaluate() time

    @property
    def config(self) -> SwingConfig:
        return self._config

    @property
    def touchdown_time(self) -> float:
        """Current planned touchdown time [s]."""
        return self._t_end

    @property
    def target(self) -> np.ndarray:
        """(3,) current target [m], world frame."""
        return np.array(self._target)

    @property
    def vertical_curve(self) -> VerticalCurve:
        """The base vertical curve of the current swing (zeros before ``start``)."""
        if not self._started:
            return VerticalCurve(0.0, 0.0, 0.0, 0.0, 0.0)
        return VerticalCurve(
            self._t0, self._base_duration, self._base_z0, self._base_z1, self._base_bump
        )

    def start(
        self,
        lift_off_pos: np.ndarray,
        t0: float,
        duration: float,
        target: np.ndarray | None = None,
        swing_height: float | None = None,
    ) -> None:
        """Begin a swing at ``lift_off_pos`` (3,) world [m], time ``t0`` [s], lasting
        ``duration`` [s], toward ``target`` (3,) world [m] (default: the lift-off point) with
        apex ``swing_height`` [m] (default from the config)."""
        p0 = finite_array(lift_off_pos, (3,), "lift_off_pos")
        t0 = finite_scalar(t0, "t0")
        duration = finite_scalar(duration, "duration")
        if duration < MIN_DURATION:
            raise ValueError(f"duration must be >= {MIN_DURATION} s, got {duration}")
        goal = p0 if target is None else finite_array(target, (3,), "target")
        h = self._config.swing_height if swing_height is None else swing_height
        h = finite_scalar(h, "swing_height")
        if not 0.0 <= h <= MAX_SWING_HEIGHT:
            raise ValueError(f"swing_height must be in [0, {MAX_SWING_HEIGHT}] m, got {h}")
        self._start(p0, t0, duration, goal, h)

    def _start(
        self, p0: np.ndarray, t0: float, duration: float, goal: np.ndarray, h: float
    ) -> None:
        """``start`` on already validated inputs (the planner's per-tick path)."""
        z0, z1 = float(p0[2]), float(goal[2])
        bump = max(z0, z1) + h - 0.5 * (z0 + z1)
        v_td = self._config.touchdown_velocity
        self._started = True
        self._t0 = t0
        self._base_duration = duration
        self._base_z = _base_vertical_axis(z0, z1, bump, v_td, duration)
        self._base_z0 = z0
        self._base_z1 = z1
        self._base_bump = bump
        self._t_end = t0 + duration
        x0, y0, _ = p0.tolist()
        gx, gy, gz = np.asarray(goal, dtype=float).tolist()
        self._target = (gx, gy, gz)
        self._t_xy = t0
        self._xy = (
            _quintic_axis(x0, 0.0, 0.0, gx, 0.0, 0.0, duration),
            _quintic_axis(y0, 0.0, 0.0, gy, 0.0, 0.0, duration),
        )
        self._t_e = t0
        self._e = _ZERO_AXIS
        self._t_last = t0

    def update_target(
        self,
        target: np.ndarray,
        t: float | None = None,
        touchdown_time: float | None = None,
    ) -> bool:
        """Move the target to ``target`` (3,) world [m], re-planning at time ``t`` [s] (default:
        the last ``evaluate`` time) and optionally re-timing touchdown to ``touchdown_time`` [s].

        Returns True when the trajectory was re-planned, False when the change was negligible
        or came within ``min_replan_time`` of touchdown (then the old plan is kept).
        """
        if not self._started:
            raise ValueError("update_target needs a prior start()")
        goal = finite_array(target, (3,), "target")
        t_now = self._t_last if t is None else finite_scalar(t, "t")
        new_end = (
            self._t_end
            if touchdown_time is None
            else finite_scalar(touchdown_time, "touchdown_time")
        )
        return self._update_target(tuple(goal.tolist()), t_now, new_end)

    def _update_target(self, goal: Vec3, t_now: float, new_end: float) -> bool:
        """``update_target`` on validated inputs, after ``start``: ``goal`` (x, y, z) floats
        [m], re-plan time ``t_now`` [s], requested touchdown time ``new_end`` [s]."""
        t_now = max(t_now, self._t0)
        min_gap = self._config.min_replan_time
        if self._t_end - t_now < min_gap:
            return False
        new_end = max(new_end, t_now + max(min_gap, MIN_DURATION))
        gx, gy, gz = goal
        ox, oy, oz = self._target
        moved = max(abs(gx - ox), abs(gy - oy), abs(gz - oz)) > TARGET_TOLERANCE
        retimed = abs(new_end - self._t_end) > TIME_TOLERANCE
        if not (moved or retimed):
            return False
        remaining = new_end - t_now
        tau = t_now - self._t_xy
        px, vx, ax = _eval_axis(self._xy[0], tau)
        py, vy, ay = _eval_axis(self._xy[1], tau)
        self._xy = (
            _quintic_axis(px, vx, ax, gx, 0.0, 0.0, remaining),
            _quintic_axis(py, vy, ay, gy, 0.0, 0.0, remaining),
        )
        self._t_xy = t_now
        e, de, dde = _eval_axis(self._e, t_now - self._t_e)
        zb, dzb, ddzb = self._base_vertical(new_end)
        v_td = self._config.touchdown_velocity
        self._e = _quintic_axis(e, de, dde, gz - zb, v_td - dzb, -ddzb, remaining)
        self._t_e = t_now
        self._t_end = new_end
        self._target = (gx, gy, gz)
        return True

    def evaluate(self, t: float) -> SwingReference:
        """Reference at time ``t`` [s]: position (3,) [m], velocity (3,) [m/s], acceleration
        (3,) [m/s^2], world frame. Before ``t0`` it is the lift-off point at rest."""
        return self._evaluate(finite_scalar(t, "t"))

    def _evaluate(self, t: float) -> SwingReference:
        """``evaluate`` at a validated time ``t`` [s]."""
        position, velocity, acceleration, status = self._evaluate_values(t)
        return SwingReference(
            np.array(position), np.array(velocity), np.array(acceleration), status
        )

    def _evaluate_values(self, t: float) -> tuple[Vec3, Vec3, Vec3, str]:
        """``_evaluate`` as float 3-tuples (position, velocity, acceleration) and the status;
        the planner's per-tick path, which assembles the four legs into arrays itself."""
        if not self._started:
            return _ZERO3, _ZERO3, _ZERO3, STATUS_IDLE
        t = max(t, self._t0)
        self._t_last = t
        if t >= self._t_end:
            v_td = self._config.touchdown_velocity
            x, y, z = self._target
            return (x, y, z + v_td * (t - self._t_end)), (0.0, 0.0, v_td), _ZERO3, STATUS_DONE
        tau = t - self._t_xy
        px, vx, ax = _eval_axis(self._xy[0], tau)
        py, vy, ay = _eval_axis(self._xy[1], tau)
        zb, dzb, ddzb = self._base_vertical(t)
        e, de, dde = _eval_axis(self._e, t - self._t_e)
        return (px, py, zb + e), (vx, vy, dzb + de), (ax, ay, ddzb + dde), STATUS_SWINGING

    def _base_vertical(self, t: float) -> tuple[float, float, float]:
        """z_b, dz_b/dt, d2z_b/dt2 [m, m/s, m/s^2] of the base vertical curve at time ``t``."""
        return _base_vertical_state(
            self._base_z,
            self._base_z1,
            self._config.touchdown_velocity,
            self._base_duration,
            t - self._t0,
        )
