"""Gait scheduler: integrates the leg phases in time and says which legs are in stance.

Paper §IV-A. Conventions are those of ``solo_gait.generator``: leg order FL FR HL HR; leg phase
``phi_i = (theta - psi_i) mod 1`` in cycles; stance for ``phi_i in [0, beta)``, swing for
``phi_i in [beta, 1)``; ``phi_i = 0`` is touchdown, ``phi_i = beta`` lift-off.

Why nothing jumps when the parameters change while walking
-----------------------------------------------------------
The scheduler never computes a phase from the time; it integrates three continuous states:

- the global phase ``theta``, ``d theta/dt = 1/T`` (T the step period). Changing T changes the
  rate, never ``theta`` itself;
- the offsets ``psi_i``, which move toward their target ``Psi_i(alpha, beta)`` along the shorter
  way round the circle at a bounded rate ``|d psi_i/dt| <= r_psi = min(0.5/blend_time,
  OFFSET_RATE_FRACTION/T)`` (0.5 cycle is the largest possible offset change, so a full template
  change takes at most ``blend_time`` unless the phase-rate bound is tighter);
- the duty factor ``beta`` actually used, which moves toward the commanded one at
  ``|d beta/dt| <= r_beta = min(0.5/blend_time, DUTY_RATE_FRACTION/T)``.

Each leg's phase ``phi_i = theta - psi_i`` is therefore continuous, and its rate
``d phi_i/dt >= (1 - OFFSET_RATE_FRACTION)/T > 0``: a leg never runs backwards. The stance/swing
switch is ``g_i = phi_i - beta`` changing sign; ``d g_i/dt >= (1 - OFFSET_RATE_FRACTION -
DUTY_RATE_FRACTION)/T > 0``, so ``g_i`` only crosses zero upwards (a lift-off) and the only
other switch is the wrap of ``phi_i`` from 1 to 0 (a touchdown). So a change of beta, alpha, T or
template can make a swing or stance a little longer or shorter, but never puts a swinging foot
back into stance nor a stance foot into the air mid-phase, and swing progress
``(phi - beta)/(1 - beta)`` stays monotonic.

To avoid needless blending, a new target is shifted by a common offset ``c`` (only relative
phases matter) chosen to minimise the total circular distance to the current offsets; ``c`` is
fixed when the parameters change.

Stand
-----
``stand`` is not a phase pattern but a hold: when it is requested, each leg is *held* in stance
from the moment its phase is in its stance interval (a swinging leg first finishes its swing).
Once all four legs are held the robot stands (``status == "standing"``); the phases keep running
but are not used, and the offsets and beta snap to the next template's values (no leg moves, so
nothing observable jumps). When a moving template is requested, a held leg is released only
when its phase is inside its stance interval, so it keeps its contact and lifts off at its next
``phi = beta`` after a full stance: legs lift in the gait order, every first swing is full length.
The scheduler starts (first ``update``) with all four legs held, so starting in any template is
the same clean stand -> gait transition.

``contact_schedule`` runs a copy of the same integration forward, so it agrees with future
``update`` calls made at the same time step. When only the global phase moves (a settled gait,
or stand) it evaluates that integration vectorised over the horizon, with the same
floating-point operations, so the result is identical to stepping ``_advance``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from solo_gait._checks import finite_scalar
from solo_gait.generator import (
    GAIT_TEMPLATES,
    N_LEGS,
    NOMINAL_DUTY_FACTOR,
    STAND,
    phase_offsets,
)

MIN_STEP_PERIOD = 0.1  # s
MAX_STEP_PERIOD = 2.0  # s
MAX_SWING_HEIGHT = 0.15  # m
MAX_MIN_SWING_DURATION = 0.5  # s
MIN_BLEND_TIME = 0.05  # s, shorter blends would make the offsets all but jump
MAX_BLEND_TIME = 10.0  # s
MAX_CRAB_ANGLE = math.pi  # rad, |alpha| bound
MAX_OFFSET_CHANGE = 0.5  # cycles, largest circular distance between two offsets
MAX_DUTY_CHANGE = 0.5  # duty-factor change (fraction of a cycle) one blend_time covers
OFFSET_RATE_FRACTION = 0.25  # offset rate bound as a fraction of the phase rate 1/T
DUTY_RATE_FRACTION = 0.25  # duty-factor rate bound as a fraction of the phase rate 1/T
MAX_SCHEDULE_STEPS = 100_000  # longest contact_schedule horizon, steps
ANGLE_TOLERANCE = 1e-9  # cycles, offsets this close count as converged

TRANSITIONS = ("continuous", "discrete")  # how a parameter change reaches the legs
STATUS_STANDING = "standing"  # all legs held in stance
STATUS_WALKING = "walking"  # steady gait at its target parameters
STATUS_BLENDING = "blending"  # offsets, duty factor or stand hold still moving


AUTO_SLOW_SPEED = 0.1  # m/s, at or below this auto_duty_factor returns the walk duty factor
AUTO_FAST_SPEED = 0.5  # m/s, at or above this it returns the trot duty factor


def auto_duty_factor(
    speed: float,
    slow_speed: float = AUTO_SLOW_SPEED,
    fast_speed: float = AUTO_FAST_SPEED,
    slow_duty: float = NOMINAL_DUTY_FACTOR["walk"],
    fast_duty: float = NOMINAL_DUTY_FACTOR["trot"],
) -> float:
    """Duty factor for a commanded planar speed [m/s] (heuristic, for the wave family).

    Linear from ``slow_duty`` at ``slow_speed`` to ``fast_duty`` at ``fast_speed`` [m/s],
    constant outside: slow motion walks (more legs on the ground, larger support polygon),
    fast motion trots. Feed the result to ``set_params(duty_factor=...)``; the scheduler blends.
    """
    v = abs(finite_scalar(speed, "speed"))
    lo = finite_scalar(slow_speed, "slow_speed")
    hi = finite_scalar(fast_speed, "fast_speed")
    if not 0.0 <= lo < hi:
        raise ValueError(f"slow_speed must be in [0, fast_speed), got {lo} (fast {hi})")
    for name, duty in (("slow_duty", slow_duty), ("fast_duty", fast_duty)):
        if not 0.0 < finite_scalar(duty, name) <= 1.0:
            raise ValueError(f"{name} must be in (0, 1], got {duty}")
    w = min(max((v - lo) / (hi - lo), 0.0), 1.0)
    return float((1.0 - w) * slow_duty + w * fast_duty)


@dataclass(frozen=True)
class GaitConfig:
    """Gait parameters (ROS parameters of the gait node).

    ``gait``: template name (``generator.GAIT_TEMPLATES``);
    ``duty_factor``: beta in (0, 1], fraction of the cycle in stance; None picks the template's
    nominal value (stand 1, walk 0.75, others 0.5); ``stand`` requires 1;
    ``crab_angle``: alpha [rad] in [-pi, pi], see ``generator``;
    ``step_period``: T [s], one full gait cycle, in [0.1, 2.0];
    ``swing_height``: apex of the swing foot above lift-off/target [m], in [0, 0.15];
    ``blend_time``: time [s] a full template change takes (offsets and duty factor rate-limited);
    ``transition``: ``"continuous"`` (the paper's generator: offsets and duty factor move at a
    bounded rate, no phase jumps) or ``"discrete"`` (what hard-coded gait stacks do: a change of
    template or duty factor switches the offsets and the duty factor at once, so leg phases
    jump). The discrete mode exists to measure what the continuous one buys.
    """

    gait: str = "trot"  # template: stand, walk, trot, pace, bound, pronk
    duty_factor: float | None = None  # beta in (0, 1], fraction of the cycle in stance
    crab_angle: float = 0.0  # alpha, rad in [-pi, pi] (eq. 23)
    step_period: float = 0.3  # s, one gait cycle, in [0.1, 2.0]
    swing_height: float = 0.05  # m, swing apex above lift-off and target, in [0, 0.15]
    blend_time: float = 0.5  # s a full template change takes
    transition: str = "continuous"  # continuous (the paper's) or discrete (offsets jump)
    # s, shortest swing: the period in force is max(step_period, this / (1 - beta)) for the
    # blended beta, so it moves with beta (0: off, the period is step_period)
    min_swing_duration: float = 0.0

    def __post_init__(self) -> None:
        if self.transition not in TRANSITIONS:
            raise ValueError(f"transition must be one of {TRANSITIONS}, got {self.transition!r}")
        if self.gait not in GAIT_TEMPLATES:
            raise ValueError(f"gait must be one of {GAIT_TEMPLATES}, got {self.gait!r}")
        if self.duty_factor is None:
            object.__setattr__(self, "duty_factor", NOMINAL_DUTY_FACTOR[self.gait])
        beta = finite_scalar(self.duty_factor, "duty_factor")
        if not 0.0 < beta <= 1.0:
            raise ValueError(f"duty_factor must be in (0, 1], got {beta}")
        if self.gait == STAND and beta != 1.0:
            raise ValueError(f"duty_factor must be 1 for the stand gait, got {beta}")
        object.__setattr__(self, "duty_factor", beta)
        alpha = finite_scalar(self.crab_angle, "crab_angle")
        if abs(alpha) > MAX_CRAB_ANGLE:
            raise ValueError(f"crab_angle must be in [-pi, pi] rad, got {alpha}")
        period = finite_scalar(self.step_period, "step_period")
        if not MIN_STEP_PERIOD <= period <= MAX_STEP_PERIOD:
            raise ValueError(
                f"step_period must be in [{MIN_STEP_PERIOD}, {MAX_STEP_PERIOD}] s, got {period}"
            )
        height = finite_scalar(self.swing_height, "swing_height")
        if not 0.0 <= height <= MAX_SWING_HEIGHT:
            raise ValueError(f"swing_height must be in [0, {MAX_SWING_HEIGHT}] m, got {height}")
        min_swing = finite_scalar(self.min_swing_duration, "min_swing_duration")
        if not 0.0 <= min_swing <= MAX_MIN_SWING_DURATION:
            raise ValueError(
                f"min_swing_duration must be in [0, {MAX_MIN_SWING_DURATION}] s, got {min_swing}"
            )
        object.__setattr__(self, "min_swing_duration", min_swing)
        blend = finite_scalar(self.blend_time, "blend_time")
        if not MIN_BLEND_TIME <= blend <= MAX_BLEND_TIME:
            raise ValueError(
                f"blend_time must be in [{MIN_BLEND_TIME}, {MAX_BLEND_TIME}] s, got {blend}"
            )
        # Store the checked floats, not what was given (an int or numpy scalar would otherwise
        # leak into the scheduler's arithmetic and its cache keys).
        object.__setattr__(self, "crab_angle", alpha)
        object.__setattr__(self, "step_period", period)
        object.__setattr__(self, "swing_height", height)
        object.__setattr__(self, "blend_time", blend)


@dataclass(frozen=True)
class GaitState:
    """The gait at sim time ``t``; arrays are (4,) in leg order FL FR HL HR.

    ``duty_factor``: beta in use (blended; 1 when standing); ``step_period`` [s];
    ``phase``: leg phases [cycles, in [0, 1)], 0 = touchdown, ``duty_factor`` = lift-off;
    ``in_stance``: bool; ``swing_progress``: 0 at lift-off .. 1 at touchdown, 0 in stance;
    ``stance_progress``: 0 at touchdown .. 1 at lift-off, 0 in swing or while held standing;
    ``time_to_switch`` [s]: predicted time to this leg's next lift-off (stance) or touchdown
    (swing) if the current phase, offset and duty-factor rates persist (exact in a steady gait,
    first-order during a blend), ``inf`` while held for ``stand``;
    ``swing_duration``/``stance_duration`` [s]: (1 - beta) T and beta T;
    ``status``: ``"walking"``, ``"blending"`` or ``"standing"``.
    """

    t: float
    gait: str
    duty_factor: float
    step_period: float
    phase: np.ndarray
    in_stance: np.ndarray
    swing_progress: np.ndarray
    stance_progress: np.ndarray
    time_to_switch: np.ndarray
    swing_duration: float
    stance_duration: float
    status: str


@dataclass(frozen=True)
class _Core:
    """Integrated state: global phase [cycles], offsets (4,) [cycles], beta, held (4,) bool,
    and the offset (4,) and beta rates [1/s] of the last step (for time_to_switch)."""

    theta: float
    offsets: np.ndarray
    beta: float
    held: np.ndarray
    offset_velocity: np.ndarray = field(default_factory=lambda: np.zeros(N_LEGS))
    beta_velocity: float = 0.0


def _wrap_half(x: np.ndarray) -> np.ndarray:
    """Circular difference in cycles mapped to [-0.5, 0.5)."""
    return np.mod(np.asarray(x) + 0.5, 1.0) - 0.5


def _alignment_shift(current: np.ndarray, target: np.ndarray) -> float:
    """Common shift c [cycles] minimising sum |wrap(target + c - current)|.

    The L1 optimum of a circular median lies at one of the per-leg differences.
    """
    candidates = np.mod(current - target, 1.0)
    costs = [np.sum(np.abs(_wrap_half(target + c - current))) for c in candidates]
    return float(candidates[int(np.argmin(costs))])


@functools.lru_cache(maxsize=256)
def _target_offsets_cached(
    gait: str, beta: float, crab_angle: float, shift: float
) -> tuple[float, ...]:
    return tuple(np.mod(phase_offsets(gait, beta, crab_angle) + shift, 1.0).tolist())


def _target_offsets(gait: str, beta: float, crab_angle: float, shift: float) -> np.ndarray:
    """(4,) target offsets [cycles] shifted by the alignment ``shift``; cached because the
    horizon prediction asks for the same values many times per tick."""
    return np.array(_target_offsets_cached(gait, beta, crab_angle, shift))


def _offsets_at_target(offsets: np.ndarray, cfg: GaitConfig, beta: float, shift: float) -> bool:
    """True when ``offsets`` (4,) equal the targets of ``cfg`` at duty factor ``beta`` exactly
    (``np.array_equal``, compared as float tuples: this test runs every tick)."""
    return tuple(offsets.tolist()) == _target_offsets_cached(cfg.gait, beta, cfg.crab_angle, shift)


def period_in_force(cfg: GaitConfig, beta: float) -> float:
    """s, the gait cycle at duty factor ``beta``: ``step_period``, lengthened so a swing lasts
    at least ``min_swing_duration`` (at most ``MAX_STEP_PERIOD``). Evaluated on the *blended*
    beta, so the period moves with it: set for the target beta at once, going from a walk
    (0.75) back to a trot halved the period while beta still blended down, and the legs swung
    in 75 ms for a while; the other way it doubled while beta was still 0.5. While beta blends
    down a swing can still come out shorter (0.108 s for a 0.15 s floor in
    ``scenarios/duty_transition.yaml``): it lifted off at a higher beta, the period shortens
    under it, and a leg whose offset moves down runs faster still. Holding the floor through
    the blend was tried and not kept (README, Round 20)."""
    if cfg.min_swing_duration <= 0.0 or beta >= 1.0:
        return cfg.step_period
    return min(max(cfg.step_period, cfg.min_swing_duration / (1.0 - beta)), MAX_STEP_PERIOD)


def _leg_phases(core: _Core) -> np.ndarray:
    return np.mod(core.theta - core.offsets, 1.0)


class GaitScheduler:
    """Integrates the gait phases; see the module docstring for the continuity argument."""

    def __init__(self, config: GaitConfig | None = None) -> None:
        self._config = config if config is not None else GaitConfig()
        self._core: _Core | None = None
        self._t: float | None = None
        self._shift = 0.0  # cycles, common shift of the target offsets
        self._state: GaitState | None = None

    @property
    def config(self) -> GaitConfig:
        """The commanded parameters (targets of the blend)."""
        return self._config

    @property
    def state(self) -> GaitState | None:
        """The last state returned by ``update`` (None before the first call)."""
        return self._state

    def set_params(self, **changes: object) -> GaitConfig:
        """Change gait parameters (``GaitConfig`` field names) at run time; returns the new config.

        Changing ``gait`` without ``duty_factor`` adopts the new template's nominal duty factor.
        An invalid value raises ValueError naming the field and keeps the old config.
        """
        fields = {f.name for f in dataclasses.fields(GaitConfig)}
        unknown = sorted(set(changes) - fields)
        if unknown:
            raise ValueError(f"unknown gait parameter {unknown[0]!r}; known: {sorted(fields)}")
        if "gait" in changes and "duty_factor" not in changes:
            changes = {**changes, "duty_factor": None}
        new = dataclasses.replace(self._config, **changes)  # validates, raises ValueError
        self._config = new
        if self._core is not None:
            self._shift = self._choose_shift(self._core, new)
            if new.transition == "discrete" and new.gait != STAND:
                # Switch at once to the template's own offsets (no alignment, no blend).
                self._shift = 0.0
                beta = float(new.duty_factor)
                self._core = dataclasses.replace(
                    self._core,
                    beta=beta,
                    offsets=_target_offsets(new.gait, beta, new.crab_angle, 0.0),
                    offset_velocity=np.zeros(N_LEGS),
                    beta_velocity=0.0,
                )
        return new

    def update(self, t: float) -> GaitState:
        """Advance to absolute sim time ``t`` [s] (non-decreasing) and return the gait state.

        The first call initialises the gait with all legs held in stance.
        """
        t = finite_scalar(t, "t")
        if self._core is None or self._t is None:
            self._core = self._initial_core()
            self._shift = self._choose_shift(self._core, self._config)
        else:
            if t < self._t:
                raise ValueError(f"t must not decrease: got {t} after {self._t}")
            self._core = self._advance(self._core, t - self._t, self._config, self._shift)
        self._t = t
        self._state = self._make_state(self._core, t, self._config)
        return self._state

    def contact_schedule(self, n_steps: int, dt: float) -> np.ndarray:
        """(n_steps, 4) bool predicted stance flags at ``t + k dt``, k = 0..n_steps-1.

        Row 0 is the current state; rows ahead integrate a copy of the scheduler with the
        current parameters. Requires a prior ``update``.
        """
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)):
            raise ValueError(f"n_steps must be an int, got {n_steps!r}")
        if not 1 <= n_steps <= MAX_SCHEDULE_STEPS:
            raise ValueError(f"n_steps must be in [1, {MAX_SCHEDULE_STEPS}], got {n_steps}")
        dt = finite_scalar(dt, "dt")
        if dt <= 0.0:
            raise ValueError(f"dt must be positive, got {dt}")
        if self._core is None:
            raise ValueError("contact_schedule needs a prior update(t)")
        core, cfg = self._core, self._config
        if cfg.gait == STAND or self._is_settled(core, cfg, self._shift):
            return self._fixed_pattern_schedule(core, n_steps, dt, cfg)
        # Blending (offsets or duty factor still moving): integrate a copy step by step.
        schedule = np.zeros((n_steps, N_LEGS), dtype=bool)
        for k in range(n_steps):
            if k > 0:
                core = self._advance(core, dt, self._config, self._shift)
            schedule[k] = self._stance_flags(core)
        return schedule

    # ------------------------------------------------------------------ internals

    @staticmethod
    def _is_settled(core: _Core, cfg: GaitConfig, shift: float) -> bool:
        """True when ``_advance`` keeps the offsets and beta of ``core`` for good (the common
        steady-gait case): both already equal their targets exactly (a moving template)."""
        return core.beta == float(cfg.duty_factor) and _offsets_at_target(
            core.offsets, cfg, core.beta, shift
        )

    def _fixed_pattern_schedule(
        self, core: _Core, n_steps: int, dt: float, cfg: GaitConfig
    ) -> np.ndarray:
        """``contact_schedule`` when only the global phase and the holds evolve (stand, or a
        settled gait), vectorised over the horizon.

        It reproduces the step-by-step ``_advance`` integration exactly: the global phase is
        accumulated with the same floating-point additions and wraps, the leg phases and
        stance tests are the same elementwise operations, and the holds follow their
        recurrences (stand: a leg is held from its first stance tick on; gait: a held leg is
        released at its first stance tick) as cumulative or/and along the horizon.
        """
        rate = dt / period_in_force(cfg, core.beta)  # cycles per horizon step
        theta = core.theta
        thetas = [theta]
        for _ in range(1, n_steps):
            theta = (theta + rate) % 1.0  # == float(np.mod(theta + rate, 1.0)) for theta >= 0
            thetas.append(theta)
        stance = np.mod(np.array(thetas)[:, None] - core.offsets, 1.0) < core.beta  # (n_steps, 4)
        if cfg.gait != STAND and not any(core.held.tolist()):
            return stance  # a moving gait with no leg held: no hold to release (most ticks)
        held = np.empty((n_steps, N_LEGS), dtype=bool)
        held[0] = core.held
        if cfg.gait == STAND:
            held[1:] = core.held | np.logical_or.accumulate(stance[1:], axis=0)
        else:
            held[1:] = core.held & np.logical_and.accumulate(~stance[1:], axis=0)
        return held | stance

    def _initial_core(self) -> _Core:
        cfg = self._config
        beta = cfg.duty_factor if cfg.gait != STAND else 1.0
        offsets = phase_offsets(cfg.gait, cfg.duty_factor, cfg.crab_angle)
        return _Core(theta=0.0, offsets=offsets, beta=float(beta), held=np.ones(N_LEGS, bool))

    @staticmethod
    def _choose_shift(core: _Core, cfg: GaitConfig) -> float:
        if cfg.gait == STAND:
            return 0.0
        target = phase_offsets(cfg.gait, cfg.duty_factor, cfg.crab_angle)
        return _alignment_shift(core.offsets, target)

    @staticmethod
    def _stance_flags(core: _Core) -> np.ndarray:
        return core.held | (_leg_phases(core) < core.beta)

    @staticmethod
    def _advance(core: _Core, dt: float, cfg: GaitConfig, shift: float) -> _Core:
        """Pure integration step of length ``dt`` [s] toward the parameters ``cfg``."""
        period = period_in_force(cfg, core.beta)
        # Python float arithmetic: the value of float(np.mod(core.theta + dt / period, 1.0)).
        theta = (core.theta + dt / period) % 1.0
        if cfg.gait == STAND:
            # Hold each leg as soon as it is in stance; offsets and beta stay where they are.
            held = core.held | (np.mod(theta - core.offsets, 1.0) < core.beta)
            return _Core(theta=theta, offsets=core.offsets, beta=core.beta, held=held)
        beta_target = float(cfg.duty_factor)
        held_legs = core.held.tolist()
        if all(held_legs):
            # Standing: nothing depends on the offsets or beta, jump to the targets.
            beta = beta_target
            offsets = _target_offsets(cfg.gait, beta, cfg.crab_angle, shift)
        elif core.beta == beta_target and _offsets_at_target(core.offsets, cfg, beta_target, shift):
            # Settled (the common case): only the global phase moves.
            if not any(held_legs):
                # No leg held either (a steady gait): nothing to release, the arrays carry over
                # (no _Core array is ever modified in place).
                return _Core(theta=theta, offsets=core.offsets, beta=core.beta, held=core.held)
            beta, offsets = core.beta, core.offsets
        else:
            offset_rate = min(MAX_OFFSET_CHANGE / cfg.blend_time, OFFSET_RATE_FRACTION / period)
            duty_rate = min(MAX_DUTY_CHANGE / cfg.blend_time, DUTY_RATE_FRACTION / period)
            step = duty_rate * dt
            # Land exactly on the target once within reach, so "settled" is an exact test.
            beta = (
                beta_target
                if abs(beta_target - core.beta) <= step
                else (core.beta + math.copysign(step, beta_target - core.beta))
            )
            target = _target_offsets(cfg.gait, beta, cfg.crab_angle, shift)
            delta = _wrap_half(target - core.offsets)
            limit = offset_rate * dt
            reached = np.abs(delta) <= limit
            moved = np.mod(core.offsets + np.clip(delta, -limit, limit), 1.0)
            offsets = np.where(reached, target, moved)
            if dt > 0.0:
                offset_velocity = _wrap_half(offsets - core.offsets) / dt
                beta_velocity = (beta - core.beta) / dt
            else:
                offset_velocity, beta_velocity = core.offset_velocity, core.beta_velocity
            held = core.held & ~(np.mod(theta - offsets, 1.0) < beta)
            return _Core(theta, offsets, beta, held, offset_velocity, beta_velocity)
        # Release held legs only inside their stance interval.
        held = core.held & ~(np.mod(theta - offsets, 1.0) < beta)
        return _Core(theta=theta, offsets=offsets, beta=beta, held=held)

    def _make_state(self, core: _Core, t: float, cfg: GaitConfig) -> GaitState:
        period = period_in_force(cfg, core.beta)
        beta = core.beta
        held = core.held.tolist()
        standing = all(held)
        beta_report = 1.0 if standing else beta
        rate = 1.0 / period  # cycles/s, nominal phase rate
        swing_share = max(1.0 - beta, 1e-12)
        # Leg by leg in Python floats, with the elementwise operations of the (4,)-array
        # formulation (np.mod is %, np.where a conditional, np.clip min/max): four legs do not
        # repay numpy's per-call dispatch.
        phase, in_stance, swing_progress, stance_progress, time_to_switch = [], [], [], [], []
        for offset, is_held, offset_velocity in zip(
            core.offsets.tolist(), held, core.offset_velocity.tolist(), strict=True
        ):
            phi = (core.theta - offset) % 1.0
            walking_stance = phi < beta
            stance = is_held or walking_stance
            if is_held:
                if cfg.gait == STAND:
                    switch = math.inf
                else:
                    # A held leg is released at its next stance interval, then lifts at phi = beta.
                    switch = ((beta - phi) if walking_stance else (1.0 - phi + beta)) / rate
            else:
                # The leg's phase rate and its rate relative to beta at the current blend rates;
                # both stay >= 0.5/T (module docstring), so the divisions are safe.
                leg_rate = rate - offset_velocity
                if walking_stance:
                    switch = (beta - phi) / (leg_rate - core.beta_velocity)
                else:
                    switch = (1.0 - phi) / leg_rate
            phase.append(phi)
            in_stance.append(stance)
            swing_progress.append(0.0 if stance else min(max((phi - beta) / swing_share, 0.0), 1.0))
            walking = walking_stance and not is_held
            stance_progress.append(min(max(phi / beta, 0.0), 1.0) if walking else 0.0)
            time_to_switch.append(switch)
        if standing:
            status = STATUS_STANDING
        else:
            target = _target_offsets_cached(cfg.gait, beta, cfg.crab_angle, self._shift)
            settled = (
                not any(held)
                and abs(beta - cfg.duty_factor) < ANGLE_TOLERANCE
                and all(
                    abs((goal - offset + 0.5) % 1.0 - 0.5) < ANGLE_TOLERANCE  # _wrap_half
                    for goal, offset in zip(target, core.offsets.tolist(), strict=True)
                )
            )
            status = STATUS_WALKING if settled else STATUS_BLENDING
        return GaitState(
            t=t,
            gait=cfg.gait,
            duty_factor=float(beta_report),
            step_period=period,
            phase=np.array(phase),
            in_stance=np.array(in_stance),
            swing_progress=np.array(swing_progress),
            stance_progress=np.array(stance_progress),
            time_to_switch=np.array(time_to_switch),
            swing_duration=(1.0 - beta_report) * period,
            stance_duration=beta_report * period,
            status=status,
        )
