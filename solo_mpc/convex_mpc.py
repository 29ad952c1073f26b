"""Convex MPC of the ground reaction forces of Solo-12 (paper §V, eq. 41).

The paper's eq. (41) only states the cost and the friction constraints. This module implements
the standard convex MPC of Di Carlo et al., "Dynamic Locomotion in the MIT Cheetah 3 Through
Convex Model-Predictive Control" (IROS 2018), with the problem layout of the Solo-12 reactive
walking controller (quadruped-reactive-walking: OSQP, 16 steps of 20 ms, solved at 50 Hz).

Model (Di Carlo eq. 16, single rigid body, yaw-linearised)
-----------------------------------------------------------
State ``x`` (12,) in the world frame::

    x = [roll, pitch, yaw,  p_x, p_y, p_z,  w_x, w_y, w_z,  v_x, v_y, v_z]
         rad (ZYX Euler)    m (position)    rad/s (ang. vel.) m/s (lin. vel.)

Gravity enters as an affine term instead of Di Carlo's 13th constant state; a 13-vector
``x0`` whose last entry is 1 is accepted as well. With roll and pitch small,

    d/dt [Θ, p, ω, v] = [Rz(ψ)ᵀ ω,  v,  I_w⁻¹ Σ r_i × f_i,  Σ f_i / m + g],

``I_w = Rz(ψ) I_body Rz(ψ)ᵀ`` (lumped inertia, ``MpcConfig.inertia``), ``r_i`` the foot
position relative to the CoM in the world frame and ``f_i`` the force the ground applies on
foot ``i`` (world frame, N). ψ is taken per horizon step from the reference (time-varying
yaw), ``r_i`` per step from the predicted footholds.

Discretisation: exact zero-order hold. The continuous state matrix is nilpotent (A² = 0: the
state derivative only depends on ω and v, whose derivatives depend on the inputs only), so
``exp(A dt) = I + A dt`` and ``B_d = (I dt + A dt²/2) B`` in closed form, with no matrix
exponential per step. The gravity term is discretised the same way (½ g dt² on p, g dt on v).

Formulation: sparse (states and forces are both variables, dynamics are equality rows), as in
quadruped-reactive-walking, not condensed (Di Carlo). Reason: OSQP factorises the KKT matrix
with a sparse LDLᵀ. The condensed problem has a dense 192 × 192 Hessian that changes with
every yaw / foothold update, so each solve would refactorise a dense matrix (O(n³), several
ms); the sparse problem keeps a constant diagonal Hessian and a block-banded constraint
matrix, whose refactorisation after an ``Ax`` update costs a fraction of a millisecond.

Decision vector ``z = [x_1 .. x_K, f_0 .. f_{K-1}]`` (24 K,). Constraint rows:

1. dynamics (12 K): ``A_k x_k + B_k f_k − x_{k+1} = −g_d`` (``A_0 x_0`` moves to the bound);
2. normal-force boxes (4 K): ``f_min ≤ f_z ≤ f_max`` in stance, ``f_z = 0`` in swing (the
   pyramid then forces ``f_x = f_y = 0`` too, so no rows are spent on tangential boxes);
3. friction pyramid (16 K): ``f_x − μ f_z ≤ 0``, ``f_x + μ f_z ≥ 0`` and the same for y;
4. joint torques of step 0 (12, optional, :class:`TorqueRows`): ``lower ≤ T_i f_0,i ≤ upper``
   per stance foot, ``T_i = ∂τ/∂f`` of its leg (−J_iᵀ), so that the forces about to be applied
   are ones the motors can give (rows left at ±inf when not given). Di Carlo bounds only the
   normal force; without these rows the stance torque mapping clips what the MPC planned, which
   changes the force's direction and the body's wrench, not only its size (at 1.5 m/s a
   quarter of the ticks had a joint at the limit, and the base ran 2 cm low).

The OSQP problem is built once with a fixed sparsity pattern covering every contact schedule
(all force variables always exist; swing feet get zero bounds) and updated in place each solve
(``q``, ``l``, ``u`` and the yaw/foothold dependent ``Ax`` entries through precomputed index
maps into the CSC data array), and warm-started with the previous primal/dual solution
shifted by one step (the schedule advances by one step between solves), which cuts the
median from ~50 to ~30 ADMM iterations on a trot. Settings (bench, horizon 16): eps 1e-4,
polishing off, rho 0.1 adaptive, termination checked every 10 iterations, 3 Ruiz scaling
passes (OSQP redoes the scaling on every ``Ax`` update: 10 passes cost ~0.13 ms more), the
cost multiplied by ``cost_scale`` so that the absolute dual tolerance does not leave the
forces loose, and a wall-time limit. An OSQP "solved inaccurate" answer is used only if its
force-constraint violation is within ``inaccurate_tolerance``.

Inputs beyond physical sense (``MAX_ABS_*``: states, lever arms) raise ``ValueError`` naming
the argument before anything reaches OSQP. An update OSQP still refuses is a failure like any
other (``solver_status`` starts with ``SOLVER_STATUS_UPDATE_FAILED``): the solver is not asked
for an answer, which would be the previous problem's, and it is rebuilt from the nominal data
before the next solve (a refused ``Ax`` update can leave its factorisation corrupt).

On failure (time limit, iteration limit, infeasibility, refused update) the result carries the
OSQP status and a fallback: the previous force horizon shifted by one step when the previous
schedule, shifted, equals the new one; otherwise the weight shared equally over the stance feet.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import osqp
import scipy.sparse as spa

N_FEET = 4
N_STATE = 12
N_FORCE = 3 * N_FEET  # 12
GRAVITY = 9.81  # m/s^2
SOLO12_MASS = 2.5  # kg, pinocchio total mass of Solo-12
SOLO12_LUMPED_INERTIA = (0.0309, 0.0511, 0.0694)  # kg m^2, diag, base frame (SOLO12_FACTS)

# Default state weights [roll pitch yaw, x y z, wx wy wz, vx vy vz] (cost per SI unit²). Start:
# MIT Cheetah-Software's convex MPC (Di Carlo 2018) with roll/pitch raised from 0.25 to 3 (at
# 0.25 the Solo-12 pitched ~0.15 rad nose-up trotting; 10 on roll/pitch/yaw with stiffer rates
# fell into a left/right force limit cycle at 50 Hz). Then, closed loop in the whole graph
# (trot 0.3 s, estimated state), Cheetah's x/y 2 and vx/vy 0.2 let the MPC buy roll with
# lateral force: a steady 0.1 m/s sideways drift and 80 % of the commanded speed. x/y 10 and
# vx/vy 1 track 0.3 m/s to within 1 % with no drift.
DEFAULT_STATE_WEIGHTS = (
    3.0, 3.0, 10.0,
    10.0, 10.0, 50.0,
    0.0, 0.0, 0.3,
    1.0, 1.0, 0.1,
)  # fmt: skip
# Weights while standing (every foot in stance over the horizon; see StanceController): roll and
# pitch 1, x/y 20, vx/vy 2. With these a 2 N s side push on the standing robot is stopped by
# the friction of all four feet (roll peaks near 0.45 rad and recovers); with the walking
# weights the MPC spends that friction on keeping roll level and the robot slides and falls.
# Walking with them fell after a 2 N s backward push, hence two sets.
STAND_STATE_WEIGHTS = (
    1.0, 1.0, 10.0,
    20.0, 20.0, 50.0,
    0.0, 0.0, 0.3,
    2.0, 2.0, 0.1,
)  # fmt: skip
DEFAULT_FORCE_WEIGHT = 1e-4  # 1/N^2
DEFAULT_COST_SCALE = 1e3  # unitless factor on the whole cost (conditioning of OSQP tolerances)

# Magnitude bounds of the inputs, far beyond anything physical: they keep absurd (but finite)
# numbers out of OSQP, whose data check rejects bounds beyond OSQP_INFTY (1e30) and whose KKT
# factorisation breaks on lever arms ~1e20 (a rejected update would otherwise leave the
# previous problem in place). Checked per component.
MAX_ABS_ANGLE = 1e4  # rad, roll/pitch/yaw entries (yaw may be unwrapped: ~1600 turns)
MAX_ABS_POSITION = 1e5  # m, base position in the world frame
MAX_ABS_ANGULAR_VELOCITY = 1e3  # rad/s
MAX_ABS_LINEAR_VELOCITY = 1e2  # m/s
MAX_ABS_FOOT_OFFSET = 10.0  # m, foot position relative to the CoM (a Solo-12 leg is ~0.35 m)

STATUS_SOLVED = "solved"
STATUS_SOLVED_INACCURATE = "solved_inaccurate"  # accepted: constraints hold within tolerance
STATUS_FALLBACK_SHIFTED = "fallback_shifted"  # previous horizon shifted by one step
STATUS_FALLBACK_STATIC = "fallback_static"  # weight shared equally over the stance feet
# solver_status of a solve whose OSQP data update was refused (the problem was not solved).
SOLVER_STATUS_UPDATE_FAILED = "update failed"

# Index offsets inside a 12-state.
_ROT = slice(0, 3)
_POS = slice(3, 6)
_XY = slice(3, 5)  # horizontal position: the problem is solved relative to x0's (see solve)
_OMEGA = slice(6, 9)
_VEL = slice(9, 12)
_YAW = 2
_GRAVITY_STATE_VALUE = 1.0  # value of Di Carlo's constant 13th state
# m, world frame, feet relative to the CoM in a stand; only used to give OSQP's setup
# representative numbers (its first scaling), the pattern does not depend on them.
_NOMINAL_FEET = (
    (0.19, 0.15, -0.22),
    (0.19, -0.15, -0.22),
    (-0.19, 0.15, -0.22),
    (-0.19, -0.15, -0.22),
)


@dataclasses.dataclass(frozen=True)
class MpcConfig:
    """Configuration of the convex MPC.

    horizon_steps: number of steps K (≥ 16 recommended: 16 × 20 ms covers one trot period).
    dt: step length, s. mass: kg. inertia: (3,) lumped body inertia diagonal, base frame, kg m².
    mu: friction coefficient of the pyramid. f_min / f_max: normal force bounds of a stance
    foot, N (f_min must stay clearly above a 1 N contact-detection threshold).
    state_weights: (12,) diagonal of Q, same order as the state. force_weight: R = r I.
    eps_abs / eps_rel / max_iter / time_limit_s / rho / adaptive_rho / check_termination /
    scaling: OSQP settings (time_limit_s in s, > 0; use a large value to disable it).
    inaccurate_tolerance: N, largest constraint violation with which an OSQP
    "solved inaccurate" answer is still used instead of the fallback.
    cost_scale: factor on the whole cost; same minimiser, tighter force accuracy at a given
    OSQP tolerance.
    """

    horizon_steps: int = 16  # K steps
    dt: float = 0.02  # s per step
    mass: float = SOLO12_MASS  # kg
    inertia: tuple[float, float, float] = SOLO12_LUMPED_INERTIA  # kg m^2, lumped
    mu: float = 0.7  # the pyramid corners (mu * sqrt 2 = 0.99) stay inside a floor cone of 1.0
    f_min: float = 2.0  # N, least normal force in stance
    f_max: float = 25.0  # N, largest normal force
    state_weights: tuple[float, ...] = DEFAULT_STATE_WEIGHTS  # Q diagonal
    force_weight: float = DEFAULT_FORCE_WEIGHT  # 1/N^2, R = r I
    eps_abs: float = 1e-4  # OSQP
    eps_rel: float = 1e-4  # OSQP
    max_iter: int = 1000  # OSQP
    time_limit_s: float = 0.005  # s, OSQP (large: off)
    rho: float = 0.1  # OSQP
    adaptive_rho: bool = True  # OSQP
    check_termination: int = 10  # OSQP
    scaling: int = 3  # Ruiz passes; each pass re-runs on every Ax update (~30 us)
    inaccurate_tolerance: float = 0.05  # N, violation up to which 'inaccurate' is used
    cost_scale: float = DEFAULT_COST_SCALE  # factor on the whole cost

    def __post_init__(self) -> None:
        if not isinstance(self.horizon_steps, int) or self.horizon_steps < 1:
            raise ValueError(f"horizon_steps must be a positive int, got {self.horizon_steps!r}")
        for name in ("dt", "mass", "mu", "force_weight", "eps_abs", "eps_rel", "rho", "cost_scale"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not np.isfinite(self.time_limit_s) or self.time_limit_s <= 0.0:
            raise ValueError(f"time_limit_s must be finite and > 0, got {self.time_limit_s!r}")
        for name in ("inaccurate_tolerance", "f_min"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if not np.isfinite(self.f_max) or self.f_max <= self.f_min:
            raise ValueError(f"f_max must be finite and > f_min, got {self.f_max!r}")
        inertia = np.asarray(self.inertia, dtype=float)
        if inertia.shape != (3,) or not np.all(np.isfinite(inertia)) or np.any(inertia <= 0):
            raise ValueError(f"inertia must be 3 finite positive values, got {self.inertia!r}")
        weights = np.asarray(self.state_weights, dtype=float)
        if weights.shape != (N_STATE,) or not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ValueError(f"state_weights must be 12 finite values >= 0, got {weights!r}")
        for name in ("max_iter", "check_termination"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        if not isinstance(self.scaling, int) or self.scaling < 0:
            raise ValueError(f"scaling must be an int >= 0, got {self.scaling!r}")


@dataclasses.dataclass(frozen=True)
class MpcResult:
    """Outcome of one MPC solve.

    forces: (4, 3) ground reaction forces on the feet for the first step, world frame, N
    (the force the ground applies on each foot, leg order FL FR HL HR).
    forces_horizon: (K, 4, 3) the same over the horizon.
    states_horizon: (K, 12) predicted states x_1 .. x_K (NaN when a fallback was used).
    status: one of STATUS_SOLVED, STATUS_SOLVED_INACCURATE, STATUS_FALLBACK_SHIFTED,
    STATUS_FALLBACK_STATIC. used_fallback: True for the two fallback statuses.
    solver_status: OSQP's own status string, or ``SOLVER_STATUS_UPDATE_FAILED: <reason>``
    when OSQP refused the problem data (not solved; status is then a fallback).
    solve_time_s: wall time of update + solve, s.
    iterations: ADMM iterations.
    """

    forces: np.ndarray
    forces_horizon: np.ndarray
    states_horizon: np.ndarray
    status: str
    used_fallback: bool
    solver_status: str
    solve_time_s: float
    iterations: int


@dataclasses.dataclass(frozen=True)
class TorqueRows:
    """Joint-torque bounds on the forces of step 0 (row group 4 of the module doc).

    force_to_torque: (4, 3, 3) per foot, the change of its leg's three joint torques per unit
    of the foot's world-frame force, Nm/N (``−J_legᵀ`` for the LOCAL_WORLD_ALIGNED foot
    Jacobian: the leg pushes the ground with ``−f``). lower / upper: (4, 3) Nm, bounds on
    ``force_to_torque[i] @ f_i`` (the torque limit less what the leg needs for itself). Rows of
    swing feet are ignored. A stance foot's bounds are widened where they would exclude its
    least normal force ``(0, 0, f_min)``, so the rows never make the problem infeasible.
    """

    force_to_torque: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        for name, shape in (("force_to_torque", (N_FEET, 3, 3)), ("lower", (N_FEET, 3)),
                            ("upper", (N_FEET, 3))):  # fmt: skip
            arr = _real_array(f"torque_rows.{name}", getattr(self, name))
            if arr.shape != shape:
                raise ValueError(f"torque_rows.{name} must have shape {shape}, got {arr.shape}")
            if name == "force_to_torque" and not np.all(np.isfinite(arr)):
                raise ValueError("torque_rows.force_to_torque must be finite")
            if name != "force_to_torque" and np.any(np.isnan(arr)):
                raise ValueError(f"torque_rows.{name} must not be NaN")
            object.__setattr__(self, name, arr)
        if np.any(self.lower > self.upper):
            raise ValueError("torque_rows.lower must be <= torque_rows.upper")
        if np.any(np.abs(self.force_to_torque) > MAX_ABS_FOOT_OFFSET):
            raise ValueError(
                f"torque_rows.force_to_torque must be within {MAX_ABS_FOOT_OFFSET:g} m "
                "(a lever arm) per entry"
            )


def _real_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float64 array of real numbers; ``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError) as exc:  # ragged lists, ...
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from exc
    # Not "O" (None, dicts, ints beyond float range), "U" (text) or "c" (complex: float()
    # would drop the imaginary part).
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be real numbers, got dtype {arr.dtype}")
    return arr.astype(float, copy=False)


def _as_finite(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    arr = _real_array(name, value)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


_FINITE = float(np.finfo(float).max)  # |x| <= _FINITE exactly for finite x


def _within(values: np.ndarray, bounds: np.ndarray | float) -> bool:
    """True when every ``|value| <= bound`` (broadcast); False for NaN, and for inf when the
    bounds are finite (cap them at ``_FINITE``). The fast-path input test of the per-tick
    calls: np.count_nonzero has no Python-level wrapper, unlike ``.all()`` (~1 us)."""
    return np.count_nonzero(np.abs(values) <= bounds) == values.size


def _state_bounds() -> np.ndarray:
    """(12,) largest accepted |entry| of a state, module doc order (SI units)."""
    return np.repeat(
        [MAX_ABS_ANGLE, MAX_ABS_POSITION, MAX_ABS_ANGULAR_VELOCITY, MAX_ABS_LINEAR_VELOCITY], 3
    )


def _check_magnitude(name: str, arr: np.ndarray, bound: np.ndarray | float) -> None:
    """``ValueError`` naming ``name`` if an entry of ``arr`` exceeds ``bound`` (broadcast)."""
    excess = np.abs(arr) > bound
    if excess.any():
        index = tuple(int(i) for i in np.argwhere(excess)[0])
        raise ValueError(
            f"{name}{list(index)} = {arr[index]:.3g} is beyond the MPC's bound "
            f"{np.broadcast_to(bound, arr.shape)[index]:.3g} (SI units)"
        )


def _skew(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) cross-product matrices [r]× of (..., 3) vectors."""
    out = np.zeros(r.shape[:-1] + (3, 3))
    out[..., 0, 1] = -r[..., 2]
    out[..., 0, 2] = r[..., 1]
    out[..., 1, 0] = r[..., 2]
    out[..., 1, 2] = -r[..., 0]
    out[..., 2, 0] = -r[..., 1]
    out[..., 2, 1] = r[..., 0]
    return out


def _rot_z(yaw: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about z by ``yaw`` (...,) rad."""
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros(np.shape(yaw) + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def static_force_distribution(contact: np.ndarray, config: MpcConfig) -> np.ndarray:
    """(K, 4, 3) world-frame forces, N: the weight shared equally over the stance feet.

    ``contact`` (K, 4) bool. Vertical forces only (friction-feasible for any μ), clipped to
    [f_min, f_max]; zero for swing feet and for steps with no stance foot.
    """
    contact = np.asarray(contact, dtype=bool)
    n_stance = contact.sum(axis=1, keepdims=True)
    fz = np.where(
        contact,
        np.clip(config.mass * GRAVITY / np.maximum(n_stance, 1), config.f_min, config.f_max),
        0.0,
    )
    forces = np.zeros(contact.shape + (3,))
    forces[..., 2] = fz
    return forces


def force_constraint_violation(forces: np.ndarray, contact: np.ndarray, config: MpcConfig) -> float:
    """Largest violation, N, of the pyramid, the normal bounds and the zero swing forces.

    ``forces`` (K, 4, 3) world frame N, ``contact`` (K, 4) bool.
    """
    contact = np.asarray(contact, dtype=bool)
    fx, fy, fz = forces[..., 0], forces[..., 1], forces[..., 2]
    friction = np.maximum(np.abs(fx) - config.mu * fz, np.abs(fy) - config.mu * fz)
    bounds = np.maximum(config.f_min - fz, fz - config.f_max)
    stance_violation = np.where(contact, np.maximum(friction, bounds), 0.0)
    swing_violation = np.where(contact, 0.0, np.abs(forces).max(axis=-1))
    return float(max(stance_violation.max(initial=0.0), swing_violation.max(initial=0.0)))


class ConvexMpc:
    """Convex MPC of Di Carlo et al. 2018 on a fixed-pattern OSQP problem (see module doc)."""

    def __init__(self, config: MpcConfig | None = None) -> None:
        self.config = config if config is not None else MpcConfig()
        cfg = self.config
        self._k = cfg.horizon_steps
        self._n_x = N_STATE * self._k  # state variables
        self._n = 2 * self._n_x  # states + forces
        self._inertia_body_inv = np.diag(1.0 / np.asarray(cfg.inertia, dtype=float))
        self._build_constant_terms()
        self._build_constraint_pattern()
        self._setup_solver()
        self.reset()

    # ------------------------------------------------------------------ construction
    def _build_constant_terms(self) -> None:
        cfg, k = self.config, self._k
        dt = cfg.dt
        weights = np.asarray(cfg.state_weights, dtype=float)
        # Cost ½ zᵀPz + qᵀz equals cost_scale (Σ‖x − x_ref‖²_Q + ‖f‖²_R) up to a constant.
        # The scale does not change the minimiser; it lifts the cost gradients well above
        # OSQP's absolute dual tolerance, which otherwise leaves forces ~2 % off.
        scale = 2.0 * cfg.cost_scale
        self._p_diag = np.concatenate(
            [np.tile(scale * weights, k), np.full(self._n_x, scale * cfg.force_weight)]
        )
        self._q_weights = -scale * np.tile(weights, k)
        # Discrete gravity term g_d (12,): ½ g dt² on p_z, g dt on v_z.
        self._g_d = np.zeros(N_STATE)
        self._g_d[5] = -0.5 * GRAVITY * dt**2
        self._g_d[11] = -GRAVITY * dt

    def _build_constraint_pattern(self) -> None:
        """Assemble A's pattern once as COO groups, then map each group into CSC data."""
        cfg, k, n_x = self.config, self._k, self._n_x
        dt = cfg.dt
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []
        groups: dict[str, slice] = {}
        count = 0

        def add(name: str, r: np.ndarray, c: np.ndarray, v: np.ndarray) -> None:
            nonlocal count
            r, c, v = np.broadcast_arrays(r, c, v)
            r, c, v = r.ravel(), c.ravel(), v.ravel().astype(float)
            rows.append(r)
            cols.append(c)
            vals.append(v)
            groups[name] = slice(count, count + r.size)
            count += r.size

        steps = np.arange(k)
        dyn_row0 = N_STATE * steps  # first dynamics row of step k

        def x_col(j: np.ndarray) -> np.ndarray:
            return N_STATE * (j - 1)  # first column of x_j (j ≥ 1)

        f_col0 = n_x + N_FORCE * steps  # first column of f_k

        # −x_{k+1}
        i12 = np.arange(N_STATE)
        add("minus_I", dyn_row0[:, None] + i12, x_col(steps + 1)[:, None] + i12, -np.ones((k, 12)))
        # A_k x_k for k ≥ 1: identity, dt on p ← v, dt Rz(ψ_k)ᵀ on Θ ← ω (updated each solve).
        ks = steps[1:]
        add("A_I", dyn_row0[ks, None] + i12, x_col(ks)[:, None] + i12, np.ones((k - 1, 12)))
        i3 = np.arange(3)
        add(
            "A_pv",
            dyn_row0[ks, None] + _POS.start + i3,
            x_col(ks)[:, None] + _VEL.start + i3,
            np.full((k - 1, 3), dt),
        )
        rr, cc = np.meshgrid(i3, i3, indexing="ij")  # (3,3) row / col offsets
        add(
            "A_rot",
            dyn_row0[ks, None, None] + _ROT.start + rr,
            x_col(ks)[:, None, None] + _OMEGA.start + cc,
            np.ones((k - 1, 3, 3)),
        )
        # B_k f_k: p and v rows are constant diagonal blocks, Θ and ω rows change per step.
        feet = np.arange(N_FEET)
        foot_col = f_col0[:, None] + 3 * feet  # (k, 4)
        add(
            "B_p",
            dyn_row0[:, None, None] + _POS.start + i3[None, None, :],
            foot_col[:, :, None] + i3[None, None, :],
            np.full((k, N_FEET, 3), 0.5 * dt**2 / cfg.mass),
        )
        add(
            "B_v",
            dyn_row0[:, None, None] + _VEL.start + i3[None, None, :],
            foot_col[:, :, None] + i3[None, None, :],
            np.full((k, N_FEET, 3), dt / cfg.mass),
        )
        block_rows = dyn_row0[:, None, None, None] + rr[None, None]  # (k,1,3,3)
        block_cols = foot_col[:, :, None, None] + cc[None, None]  # (k,4,3,3)
        block_rows = np.broadcast_to(block_rows, block_cols.shape)
        add("B_rot", block_rows + _ROT.start, block_cols, np.ones(block_cols.shape))
        add("B_omega", block_rows + _OMEGA.start, block_cols, np.ones(block_cols.shape))
        n_dyn = N_STATE * k
        # Normal-force boxes: one row per foot per step on f_z.
        n_box = N_FEET * k
        add("box", n_dyn + np.arange(n_box), (foot_col + 2).ravel(), np.ones(n_box))
        # Friction pyramid: 4 rows per foot per step.
        fr_row0 = n_dyn + n_box + 4 * (N_FEET * steps[:, None] + feet)  # (k,4)
        fc = foot_col
        mu = cfg.mu
        fr_rows = np.stack(
            [fr_row0, fr_row0, fr_row0 + 1, fr_row0 + 1, fr_row0 + 2, fr_row0 + 2,
             fr_row0 + 3, fr_row0 + 3], axis=-1,
        )  # fmt: skip
        fr_cols = np.stack([fc, fc + 2, fc, fc + 2, fc + 1, fc + 2, fc + 1, fc + 2], axis=-1)
        fr_vals = np.broadcast_to(np.array([1.0, -mu, 1.0, mu, 1.0, -mu, 1.0, mu]), fr_rows.shape)
        add("friction", fr_rows, fr_cols, fr_vals)
        # Joint torques of step 0: 3 rows per foot, a dense 3 x 3 block on f_0,i (values and
        # bounds set per solve; the identity and +-inf bounds until TorqueRows are given).
        n_fr = 4 * N_FEET * k
        tq_row0 = n_dyn + n_box + n_fr
        tq_rows = tq_row0 + 3 * feet[:, None, None] + rr[None]  # (4,3,3): foot, joint, axis
        tq_cols = foot_col[0][:, None, None] + cc[None]
        add("torque", tq_rows, tq_cols, np.broadcast_to(np.eye(3), tq_rows.shape))
        self._m = tq_row0 + N_FORCE
        self._n_dyn = n_dyn
        self._n_box = n_box
        self._torque_rows = slice(tq_row0, self._m)

        row = np.concatenate(rows)
        col = np.concatenate(cols)
        coo_val = np.concatenate(vals)
        # CSC positions of each COO entry: convert a matrix holding the COO ordinal.
        ordinal = spa.csc_matrix(
            (np.arange(1, count + 1, dtype=float), (row, col)), shape=(self._m, self._n)
        )
        ordinal.sort_indices()
        if ordinal.nnz != count:
            raise RuntimeError("constraint pattern has duplicate entries")  # programming error
        csc_to_coo = ordinal.data.astype(np.int64) - 1
        coo_to_csc = np.empty(count, dtype=np.int64)
        coo_to_csc[csc_to_coo] = np.arange(count)
        self._a_indices = ordinal.indices.copy()
        self._a_indptr = ordinal.indptr.copy()
        self._ax = coo_val[csc_to_coo]  # CSC data, constant entries already in place
        self._idx = {name: coo_to_csc[s] for name, s in groups.items()}
        # Constant bounds: friction rows and dynamics rows (k ≥ 1).
        self._l = np.zeros(self._m)
        self._u = np.zeros(self._m)
        fr = slice(n_dyn + n_box, tq_row0)
        self._l[fr] = np.tile([-np.inf, 0.0, -np.inf, 0.0], N_FEET * k)
        self._u[fr] = np.tile([0.0, np.inf, 0.0, np.inf], N_FEET * k)
        self._l[self._torque_rows] = -np.inf
        self._u[self._torque_rows] = np.inf
        self._l[:n_dyn] = np.tile(-self._g_d, k)
        self._u[:n_dyn] = self._l[:n_dyn]
        # Warm start shifted by one step: block j of every per-step group takes block j + 1.
        next_step = np.minimum(steps + 1, k - 1)

        def shifted(offset: int, block: int) -> np.ndarray:
            return (offset + block * next_step[:, None] + np.arange(block)).ravel()

        self._shift_primal = np.concatenate([shifted(0, N_STATE), shifted(n_x, N_FORCE)])
        self._shift_dual = np.concatenate(
            [
                shifted(0, N_STATE),
                shifted(n_dyn, N_FEET),
                shifted(n_dyn + n_box, 4 * N_FEET),
                np.arange(tq_row0, self._m),  # step 0's rows again
            ]
        )

    def _setup_solver(self) -> None:
        cfg = self.config
        # Nominal numbers for setup: a stand with all feet on the ground, so that the
        # initial scaling is representative; the pattern does not depend on the values.
        k = self._k
        yaw = np.zeros(k)
        feet = np.asarray(_NOMINAL_FEET)
        self._fill_ax(yaw, np.broadcast_to(feet, (k, N_FEET, 3)))
        p_mat = spa.diags(self._p_diag, format="csc")
        a_mat = spa.csc_matrix((self._ax.copy(), self._a_indices, self._a_indptr),
                               shape=(self._m, self._n))  # fmt: skip
        contact = np.ones((k, N_FEET), dtype=bool)
        self._fill_box_bounds(contact)
        self._fill_torque_rows(None, contact[0])
        # Step 0 dynamics rows as built (x0 = 0); a rebuild must not inherit a refused x0.
        self._l[:N_STATE] = -self._g_d
        self._u[:N_STATE] = -self._g_d
        self._solver = osqp.OSQP()
        self._solver.setup(
            p_mat,
            np.zeros(self._n),
            a_mat,
            self._l.copy(),
            self._u.copy(),
            eps_abs=cfg.eps_abs,
            eps_rel=cfg.eps_rel,
            max_iter=cfg.max_iter,
            time_limit=cfg.time_limit_s,
            rho=cfg.rho,
            adaptive_rho=cfg.adaptive_rho,
            check_termination=cfg.check_termination,
            scaling=cfg.scaling,
            polishing=False,
            warm_starting=True,
            verbose=False,
        )
        self._solver_broken = False  # set when OSQP refused an update: rebuild before use

    def _update_solver(self, q: np.ndarray) -> str | None:
        """Send ``q``, ``l``, ``u`` and ``Ax`` to OSQP; None on success, else the reason.

        ``osqp.OSQP.update`` (osqp 1.1) drops the exit flags of the C update functions, so an
        update OSQP refuses (data validation, a KKT matrix that is no longer quasi-definite)
        would go unnoticed and the next solve would answer the previous problem, or a
        half-updated one. This calls the same two extension methods and checks their flags;
        the bounds are clipped to ±OSQP_INFTY as ``OSQP.update`` does.
        """
        solver = self._solver
        infinity = solver.constant("OSQP_INFTY")
        try:
            flag = solver._solver.update_data_vec(
                q=q, l=np.maximum(self._l, -infinity), u=np.minimum(self._u, infinity)
            )
            if flag:
                return f"{SOLVER_STATUS_UPDATE_FAILED}: q/l/u refused (OSQP exit flag {flag})"
            flag = solver._solver.update_data_mat(P_x=None, P_i=None, A_x=self._ax, A_i=None)
            if flag:
                return f"{SOLVER_STATUS_UPDATE_FAILED}: Ax refused (OSQP exit flag {flag})"
        except (ValueError, osqp.OSQPException) as exc:
            return f"{SOLVER_STATUS_UPDATE_FAILED}: {exc!r}"
        return None

    # ------------------------------------------------------------------ per-solve updates
    def _fill_ax(self, yaw: np.ndarray, r_feet: np.ndarray) -> None:
        """Write the yaw / foothold dependent entries of A into the CSC data array.

        yaw: (K,) rad, yaw at the start of each step. r_feet: (K, 4, 3) world-frame foot
        positions relative to the CoM, m.
        """
        dt = self.config.dt
        rz = _rot_z(yaw)  # (K,3,3)
        rz_t = np.swapaxes(rz, -1, -2)
        self._ax[self._idx["A_rot"]] = (dt * rz_t[1:]).ravel()
        inertia_world_inv = rz @ self._inertia_body_inv @ rz_t  # (K,3,3)
        b_omega = inertia_world_inv[:, None] @ _skew(r_feet)  # (K,4,3,3)
        self._ax[self._idx["B_omega"]] = (dt * b_omega).ravel()
        self._ax[self._idx["B_rot"]] = ((0.5 * dt**2) * (rz_t[:, None] @ b_omega)).ravel()

    def _fill_torque_rows(self, rows: TorqueRows | None, stance: np.ndarray) -> None:
        """Write the step-0 joint-torque rows: ``rows`` for the stance feet (``stance`` (4,)
        bool), widened to admit each foot's least normal force; identity and +-inf otherwise
        (a row with infinite bounds constrains nothing)."""
        lower = np.full((N_FEET, 3), -np.inf)
        upper = np.full((N_FEET, 3), np.inf)
        if rows is None:
            self._ax[self._idx["torque"]] = np.broadcast_to(np.eye(3), (N_FEET, 3, 3)).ravel()
        else:
            gain = rows.force_to_torque
            self._ax[self._idx["torque"]] = gain.ravel()
            least = gain[:, :, 2] * self.config.f_min  # (4, 3): T_i @ (0, 0, f_min)
            lower = np.where(stance[:, None], np.minimum(rows.lower, least), -np.inf)
            upper = np.where(stance[:, None], np.maximum(rows.upper, least), np.inf)
        self._l[self._torque_rows] = lower.ravel()
        self._u[self._torque_rows] = upper.ravel()

    def _fill_box_bounds(self, contact: np.ndarray) -> None:
        box = slice(self._n_dyn, self._n_dyn + self._n_box)
        self._l[box] = np.where(contact, self.config.f_min, 0.0).ravel()
        self._u[box] = np.where(contact, self.config.f_max, 0.0).ravel()

    # ------------------------------------------------------------------ public API
    def reset(self) -> None:
        """Forget the previous solution (shifted fallback and warm start).

        A solver left broken by a refused update is rebuilt from the nominal data.
        """
        if self._solver_broken:
            self._setup_solver()
        self._prev_forces = None
        self._prev_contact = None
        self._warm_x: np.ndarray | None = None  # (n,) shifted primal warm start
        self._warm_origin = np.zeros(2)  # m, the horizontal origin the warm start is in
        self._warm_y: np.ndarray | None = None  # (m,) shifted dual warm start

    def solve(
        self,
        x0: np.ndarray,
        x_ref: np.ndarray,
        foot_positions: np.ndarray,
        contact: np.ndarray,
        torque_rows: TorqueRows | None = None,
    ) -> MpcResult:
        """Solve the MPC for the forces over the horizon.

        x0: (12,) or (13,) current state (module doc order, world frame, SI; the 13th entry,
        if given, must be 1). x_ref: (K, 12) reference states x_1 .. x_K. foot_positions:
        (K, 4, 3) or (4, 3) foot positions relative to the CoM, world frame, m, at each step.
        contact: (K, 4) bool, True where a foot is in stance during step k.
        Yaw of step 0 is x0's, of step k ≥ 1 the reference yaw x_ref[k-1].
        torque_rows: joint-torque bounds on step 0's forces (:class:`TorqueRows`), or None.
        """
        cfg, k = self.config, self._k
        if torque_rows is not None and not isinstance(torque_rows, TorqueRows):
            raise ValueError(
                f"torque_rows must be a TorqueRows or None, got {type(torque_rows).__name__}"
            )
        checked = self._solve_inputs_fast(x0, x_ref, foot_positions, contact)
        if checked is None:
            checked = self._solve_inputs(x0, x_ref, foot_positions, contact)
        x0, x_ref, feet, contact_arr = checked
        # Solved with the horizontal position relative to x0's: the dynamics do not depend on
        # it, but OSQP's relative tolerances scale with the size of the bounds and the cost's
        # linear term, so absolute odom positions far from the start loosened the solution
        # (forces 2.4 N off of 12 N at 72 m, meaningless at 360 m; a 5-minute realtime soak
        # walked ever slower: 0.29 -> 0.25 m/s forward, 0.17 -> 0.08 m/s sideways).
        origin = x0[_XY].copy()
        x0 = x0.copy()
        x0[_XY] = 0.0
        x_ref = x_ref.copy()
        x_ref[:, _XY] -= origin

        start = time.perf_counter()
        if self._solver_broken:  # a refused update earlier: start from a fresh problem
            self._setup_solver()  # (overwrites the A / bounds arrays with nominal data)
            self._warm_x = self._warm_y = None
        yaw = np.empty(k)
        yaw[0] = x0[_YAW]
        yaw[1:] = x_ref[:-1, _YAW]
        self._fill_ax(yaw, feet)
        # Step 0 dynamics: B_0 f_0 − x_1 = −A_0 x0 − g_d.
        a0x0 = x0.copy()
        a0x0[_ROT] += cfg.dt * (_rot_z(yaw[0]).T @ x0[_OMEGA])
        a0x0[_POS] += cfg.dt * x0[_VEL]
        self._l[:N_STATE] = -a0x0 - self._g_d
        self._u[:N_STATE] = self._l[:N_STATE]
        self._fill_box_bounds(contact_arr)
        self._fill_torque_rows(torque_rows, contact_arr[0])
        q = np.zeros(self._n)
        q[: self._n_x] = self._q_weights * x_ref.ravel()
        update_error = self._update_solver(q)
        forces_h = None
        if update_error is not None:
            # Not solved: the solver holds the previous (or a half-updated) problem, so its
            # answer must not be used, and its factorisation may be corrupt.
            self._solver_broken = True
            solver_status, iterations = update_error, 0
        else:
            if self._warm_x is not None:
                warm_states = self._warm_x[: self._n_x].reshape(k, N_STATE)
                warm_states[:, _XY] += self._warm_origin - origin  # into this solve's frame
                self._warm_origin = origin
                self._solver.warm_start(x=self._warm_x, y=self._warm_y)
            res = self._solver.solve(raise_error=False)
            info = res.info
            status_val = info.status_val
            solver_status, iterations = str(info.status), int(info.iter)
        if update_error is None and status_val in (
            osqp.SolverStatus.OSQP_SOLVED,
            osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
        ):
            forces_h = res.x[self._n_x :].reshape(k, N_FEET, 3)
            states_h = res.x[: self._n_x].reshape(k, N_STATE).copy()  # own the memory
            states_h[:, _XY] += origin
            if status_val == osqp.SolverStatus.OSQP_SOLVED:
                status = STATUS_SOLVED
            elif force_constraint_violation(forces_h, contact_arr, cfg) <= cfg.inaccurate_tolerance:
                status = STATUS_SOLVED_INACCURATE
            else:
                forces_h = None
        if forces_h is None:
            forces_h, status = self._fallback(contact_arr)
            states_h = np.full((k, N_STATE), np.nan)
            self._warm_x = self._warm_y = None  # OSQP keeps its last iterate instead
        else:
            self._warm_x = res.x[self._shift_primal]
            self._warm_origin = origin
            self._warm_y = res.y[self._shift_dual]
            # Clean the solver tolerance off the swing feet (exact zero, as the bounds say).
            forces_h = np.where(contact_arr[:, :, None], forces_h, 0.0)
        elapsed = time.perf_counter() - start
        self._prev_forces = forces_h
        self._prev_contact = contact_arr.copy()
        return MpcResult(
            forces=forces_h[0].copy(),
            forces_horizon=forces_h,
            states_horizon=states_h,
            status=status,
            used_fallback=status in (STATUS_FALLBACK_SHIFTED, STATUS_FALLBACK_STATIC),
            solver_status=solver_status,
            solve_time_s=elapsed,
            iterations=iterations,
        )

    def _solve_inputs_fast(
        self, x0: object, x_ref: object, foot_positions: object, contact: object
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The result of :meth:`_solve_inputs` when x0 (12,), x_ref (K, 12) and
        foot_positions (K, 4, 3) already are float64 arrays within the bounds and contact is
        a (K, 4) bool array (the stance controller's case), in one test per array; else None."""
        k = self._k
        shapes = ((N_STATE,), (k, N_STATE), (k, N_FEET, 3), (k, N_FEET))
        for arr, shape, dtype in zip(
            (x0, x_ref, foot_positions, contact), shapes, (float, float, float, bool), strict=True
        ):
            if not (isinstance(arr, np.ndarray) and arr.dtype == dtype and arr.shape == shape):
                return None
        # |entry| <= bound, the bound capped at the largest float: False for NaN and inf too.
        state_bounds = np.minimum(_state_bounds(), _FINITE)
        if not (
            _within(x0, state_bounds)
            and _within(x_ref, state_bounds)
            and _within(foot_positions, min(MAX_ABS_FOOT_OFFSET, _FINITE))
        ):
            return None
        return x0, x_ref, foot_positions, contact

    def _solve_inputs(
        self, x0: object, x_ref: object, foot_positions: object, contact: object
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x0 (12,), x_ref, foot positions (K, 4, 3), contact (K, 4) bool) of :meth:`solve`,
        checked one by one; ``ValueError`` naming the first bad argument."""
        k = self._k
        x0 = _real_array("x0", x0)
        if x0.shape == (N_STATE + 1,):
            if not np.isclose(x0[-1], _GRAVITY_STATE_VALUE):
                raise ValueError(f"x0[12] (gravity state) must be 1, got {x0[-1]!r}")
            x0 = x0[:N_STATE]
        x0 = _as_finite("x0", x0, (N_STATE,))
        x_ref = _as_finite("x_ref", x_ref, (k, N_STATE))
        feet = _real_array("foot_positions", foot_positions)
        if feet.shape == (N_FEET, 3):
            feet = np.broadcast_to(feet, (k, N_FEET, 3))
        feet = _as_finite("foot_positions", feet, (k, N_FEET, 3))
        state_bounds = _state_bounds()
        _check_magnitude("x0", x0, state_bounds)
        _check_magnitude("x_ref", x_ref, state_bounds)
        _check_magnitude("foot_positions", feet, MAX_ABS_FOOT_OFFSET)
        try:
            contact_arr = np.asarray(contact)
        except (TypeError, ValueError) as exc:  # ragged lists
            raise ValueError(f"contact must be a ({k}, {N_FEET}) bool array") from exc
        if contact_arr.shape != (k, N_FEET):
            raise ValueError(f"contact must have shape {(k, N_FEET)}, got {contact_arr.shape}")
        if contact_arr.dtype != bool:
            if contact_arr.dtype.kind not in "iuf" or not np.all(np.isin(contact_arr, (0, 1))):
                raise ValueError("contact must be boolean (or 0/1)")
            contact_arr = contact_arr.astype(bool)
        return x0, x_ref, feet, contact_arr

    def _fallback(self, contact: np.ndarray) -> tuple[np.ndarray, str]:
        """Previous horizon shifted by one step if it matches the schedule, else static."""
        static = static_force_distribution(contact, self.config)
        prev, prev_contact = self._prev_forces, self._prev_contact
        if prev is not None and np.array_equal(prev_contact[1:], contact[:-1]):
            shifted = np.concatenate([prev[1:], static[-1:]], axis=0)
            return shifted, STATUS_FALLBACK_SHIFTED
        return static, STATUS_FALLBACK_STATIC
