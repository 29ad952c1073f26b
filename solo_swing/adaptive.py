"""Adaptive computed-torque control of one swing leg (paper §IV-C, eq. 28-40, derived).

Two laws share one parameter vector ``theta_hat`` (30,) (:mod:`solo_swing.dynamics`; the
adapted subset is the full set by default or the paper's three axis inertias):

**Slotine-Li (default, ``law="slotine_li"``)** - needs no joint acceleration:

    e = q - q_des,  s = de + Lambda e,  dq_r = dq_des - Lambda e,  ddq_r = ddq_des - Lambda de
    tau = M_hat ddq_r + C_hat(q, dq) dq_r + G_hat - K_D s = Y(q, dq, dq_r, ddq_r) theta_hat
          + armature * ddq_r - K_D s
    d theta_hat / dt = -Gamma^-1 Y^T s

Closed loop ``M ds + (C + K_D) s = Y theta_tilde`` with ``theta_tilde = theta_hat - theta``;
``V = 1/2 s^T M s + 1/2 theta_tilde^T Gamma theta_tilde`` gives ``dV = -s^T K_D s`` because
``dM - 2C`` is skew (Christoffel C).

**Paper's computed torque (``law="computed_torque"``)**, eq. 28-40 with the typos fixed
(eq. 28 adds G, it does not subtract it):

    tau = M_hat U + C_hat dq + G_hat,   U = ddq_des - Kp e - Kd de
    dde + Kd de + Kp e = M_hat^-1 Y(q, dq, ddq) theta_tilde = Phi theta_tilde
    x = [e; de],  dx = A x + B Phi theta_tilde,  A = [[0, I], [-Kp, -Kd]],  B = [0; I]
    A^T P + P A = -Q,   d theta_hat / dt = -Gamma^-1 Phi^T B^T P x

(from ``V = x^T P x + theta_tilde^T Gamma theta_tilde``). ``Y`` needs the measured joint
acceleration: pass ``ddq`` to :meth:`AdaptiveComputedTorque.step`, or the controller
differentiates ``dq`` and low-pass filters it (time constant ``acceleration_filter_tau``).

``Gamma`` is diagonal, ``Gamma^-1 = gamma * diag(scale^2)`` with a typical magnitude
``scale`` per parameter kind (mass, first moment, inertia), so one scalar ``gamma`` tunes
parameters of very different sizes. Robustness: (1) box projection after every step keeps
the estimates physical (masses and diagonal inertias positive and bounded, first moments and
products bounded) - with a diagonal Gamma the clip is the exact projection in the Gamma
metric, so V still does not increase; (2) a dead zone: no adaptation while the tracking
error norm (``|s|`` for Slotine-Li, ``|x|`` for computed torque) is below ``dead_zone``,
so sensor noise alone cannot make the estimates drift; (3) an update that would make
``M_hat(q)`` at the current q nearly singular (smallest eigenvalue below half the
armature) is refused; optionally (``physical_consistency=True``) a link whose updated
parameters are not a physical body (mass > 0, positive-definite inertia about its centre of
mass, :func:`solo_swing.dynamics.link_is_physical`) keeps its previous estimate, which makes
``M_hat(q) >= armature`` at every q. It is off by default: with a fixed base several
parameters do not affect the dynamics at all (e.g. the shoulder mass), stay at their wrong
initial values, and then block the identifiable ones (bench leg after 30 cycles: rms
error 0.029 rad with it, 0.003 rad without); (4) optional sigma-modification
``- sigma (theta_hat - theta_0)`` (default off). The rotor armature is known and not adapted.
Torques are not clipped here (the facade clips them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.linalg

from solo_swing import dynamics as dyn
from solo_swing.kinematics import check_vector

LAW_SLOTINE_LI = "slotine_li"
LAW_COMPUTED_TORQUE = "computed_torque"
LAWS = (LAW_SLOTINE_LI, LAW_COMPUTED_TORQUE)
ADAPT_FULL = "full"  # all 30 standard parameters
ADAPT_AXIS_INERTIAS = "axis_inertias"  # the paper's alpha = (I1, I2, I3)
ADAPTED_SETS = (ADAPT_FULL, ADAPT_AXIS_INERTIAS)

STATUS_ADAPTED = "adapted"
STATUS_DEAD_ZONE = "dead_zone"  # error inside the dead zone: estimates kept
STATUS_FROZEN = "frozen"  # adaptation not requested this step
STATUS_SATURATED = "saturated"  # torque beyond the given limit: the plant did not get it
STATUS_REJECTED = "rejected"  # update (or a link's part of it) refused, see module doc

# An update is refused when the smallest eigenvalue of M_hat(q) at the current q would
# drop below this fraction of the smallest rotor armature (keeps M_hat(q) invertible).
MIN_MASS_EIGENVALUE_FRACTION = 0.5  # dimensionless

# Typical magnitudes per parameter kind, for the adaptation-gain scaling.
MASS_SCALE = 0.1  # kg
FIRST_MOMENT_SCALE = 0.01  # kg m
INERTIA_SCALE = 1e-3  # kg m^2
# Default physical bounds of a Solo-12 leg link (generous: the whole robot is 2.5 kg).
MASS_BOUNDS = (1e-3, 1.0)  # kg
FIRST_MOMENT_BOUND = 0.2  # kg m, |m c| (1 kg at 0.2 m)
DIAGONAL_INERTIA_BOUNDS = (1e-7, 0.02)  # kg m^2, about the joint origin
PRODUCT_INERTIA_BOUND = 0.02  # kg m^2


def default_bounds() -> tuple[np.ndarray, np.ndarray]:
    """(lower (30,), upper (30,)) default parameter bounds, units of theta."""
    lower = np.empty(dyn.N_PARAMS)
    upper = np.empty(dyn.N_PARAMS)
    lower[dyn.MASS_INDICES], upper[dyn.MASS_INDICES] = MASS_BOUNDS
    lower[dyn.FIRST_MOMENT_INDICES] = -FIRST_MOMENT_BOUND
    upper[dyn.FIRST_MOMENT_INDICES] = FIRST_MOMENT_BOUND
    lower[dyn.DIAGONAL_INERTIA_INDICES] = DIAGONAL_INERTIA_BOUNDS[0]
    upper[dyn.DIAGONAL_INERTIA_INDICES] = DIAGONAL_INERTIA_BOUNDS[1]
    lower[dyn.PRODUCT_INERTIA_INDICES] = -PRODUCT_INERTIA_BOUND
    upper[dyn.PRODUCT_INERTIA_INDICES] = PRODUCT_INERTIA_BOUND
    return lower, upper


def change_bounds(theta0: np.ndarray, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower (30,), upper (30,)): the estimates allowed within ``ratio`` of ``theta0``.

    Masses and diagonal inertias (positive) stay in ``[theta0 / ratio, theta0 * ratio]``; the
    signed first moments and products of inertia within ``(ratio - 1) * max(|theta0|, scale /
    10)`` of theta0 (scale: :func:`parameter_scales`), so a nominal zero may still move. The
    CAD values of a leg are good to far better than a factor of 2, and without this box the
    estimates drifted when the torques reached the motors late: with 4-6 ms of command delay
    the lower-leg mass went to 7x and the axis inertias to 10x their URDF values within 1.5 s,
    the swing loop's gains (M_hat Lambda) grew with them and the trot tipped over.
    """
    theta0 = np.asarray(theta0, dtype=float)
    if not np.isfinite(ratio):
        return np.full(theta0.shape, -np.inf), np.full(theta0.shape, np.inf)
    positive = np.zeros(theta0.shape, dtype=bool)
    positive[dyn.MASS_INDICES] = True
    positive[dyn.DIAGONAL_INERTIA_INDICES] = True
    half_width = (ratio - 1.0) * np.maximum(np.abs(theta0), 0.1 * parameter_scales())
    lower = np.where(positive, theta0 / ratio, theta0 - half_width)
    upper = np.where(positive, theta0 * ratio, theta0 + half_width)
    return lower, upper


def parameter_scales() -> np.ndarray:
    """(30,) typical magnitude of each parameter (units of theta)."""
    scale = np.full(dyn.N_PARAMS, INERTIA_SCALE)
    scale[dyn.MASS_INDICES] = MASS_SCALE
    scale[dyn.FIRST_MOMENT_INDICES] = FIRST_MOMENT_SCALE
    return scale


def _vec3(name: str, value: tuple[float, ...], positive: bool) -> None:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected 3 finite values, got {value}")
    if positive and np.any(arr <= 0.0):
        raise ValueError(f"{name}: must be > 0, got {value}")


@dataclass(frozen=True)
class AdaptiveConfig:
    """Gains and adaptation settings (per-joint tuples in HAA, HFE, KFE order).

    Computed-torque law: ``kp`` 1/s^2, ``kd`` 1/s (outer loop, eq. 29), ``q_lyapunov``
    (6,) diagonal of Q in eq. 39 (dimensionless, positive). Slotine-Li law: ``lambda_``
    1/s (sliding-surface slope), ``kd_slotine`` Nm s/rad (damping on s). ``gamma`` /
    ``gamma_ct``: scalar adaptation gain of the Slotine-Li / computed-torque law
    (Gamma^-1 = gamma * diag(scale^2); the computed-torque law goes unstable above ~10 in
    the bench because its regressor uses a filtered, lagging acceleration). ``lower_bounds`` /
    ``upper_bounds``: (30,) projection box in units of theta, empty = :func:`default_bounds`.
    ``dead_zone``: rad/s for |s| (Slotine-Li) or the norm of x = [e; de] (computed torque,
    mixed rad and rad/s); ``physical_consistency``: refuse per-link updates that are not
    a physical body (see the module docstring); ``sigma`` 1/s leakage toward the initial
    estimate; ``dt`` s, nominal control period; ``acceleration_filter_tau`` s, low-pass
    time constant of the differentiated joint velocity (computed-torque law only).
    ``max_change_ratio`` (>= 1, ``inf`` = off): the projection box also keeps every estimate
    near its initial value (:func:`change_bounds`), within that factor for the masses and
    diagonal inertias.
    """

    law: str = LAW_SLOTINE_LI  # slotine_li or computed_torque (eq. 28-40)
    adapted: str = ADAPT_FULL  # full (30 parameters) or axis_inertias (the paper's 3)
    kp: tuple[float, float, float] = (400.0, 400.0, 400.0)  # 1/s^2
    kd: tuple[float, float, float] = (40.0, 40.0, 40.0)  # 1/s
    q_lyapunov: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)  # dimensionless
    lambda_: tuple[float, float, float] = (20.0, 20.0, 20.0)  # 1/s
    kd_slotine: tuple[float, float, float] = (0.08, 0.08, 0.03)  # Nm s/rad
    gamma: float = 50.0  # Slotine-Li adaptation gain, after scaling
    gamma_ct: float = 3.0  # computed-torque adaptation gain, after scaling
    lower_bounds: tuple[float, ...] = field(default_factory=tuple)
    upper_bounds: tuple[float, ...] = field(default_factory=tuple)
    dead_zone: float = 0.05  # rad/s (Slotine-Li) or norm of [rad; rad/s]
    physical_consistency: bool = False  # refuse per-link updates that are not a real body
    sigma: float = 0.0  # 1/s
    dt: float = 0.001  # s
    acceleration_filter_tau: float = 0.005  # s
    max_change_ratio: float = 2.0  # -, how far an estimate may move from its initial value

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"law: expected one of {LAWS}, got {self.law!r}")
        if self.adapted not in ADAPTED_SETS:
            raise ValueError(f"adapted: expected one of {ADAPTED_SETS}, got {self.adapted!r}")
        for name in ("kp", "kd", "lambda_", "kd_slotine"):
            _vec3(name, getattr(self, name), positive=True)
        q_lyap = np.asarray(self.q_lyapunov, dtype=float)
        if q_lyap.shape != (6,) or not np.all(np.isfinite(q_lyap)) or np.any(q_lyap <= 0):
            raise ValueError(f"q_lyapunov: expected 6 finite values > 0, got {self.q_lyapunov}")
        for name in ("gamma", "gamma_ct", "dead_zone", "sigma"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {value}")
        for name in ("dt", "acceleration_filter_tau"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name}: must be finite and > 0, got {value}")
        if not self.max_change_ratio >= 1.0:  # also refuses NaN
            raise ValueError(f"max_change_ratio: must be >= 1, got {self.max_change_ratio}")
        for name in ("lower_bounds", "upper_bounds"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.size not in (0, dyn.N_PARAMS) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name}: expected () or {dyn.N_PARAMS} finite values")
        lower, upper = self.bounds()
        if np.any(lower > upper):
            raise ValueError("lower_bounds: must not exceed upper_bounds")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower (30,), upper (30,)) projection box, units of theta."""
        lower_d, upper_d = default_bounds()
        lower = np.asarray(self.lower_bounds, dtype=float) if self.lower_bounds else lower_d
        upper = np.asarray(self.upper_bounds, dtype=float) if self.upper_bounds else upper_d
        return lower, upper

    def lyapunov_matrix(self) -> np.ndarray:
        """P (6, 6) solving A^T P + P A = -Q for the computed-torque error dynamics."""
        kp, kd = np.diag(self.kp), np.diag(self.kd)
        a = np.block([[np.zeros((3, 3)), np.eye(3)], [-kp, -kd]])
        return scipy.linalg.solve_continuous_lyapunov(a.T, -np.diag(self.q_lyapunov))


class AdaptiveStep(NamedTuple):
    """One control step: ``torque`` (3,) Nm (unclipped), ``params`` (30,) estimates after
    the step, ``status`` ``"adapted"``, ``"dead_zone"``, ``"frozen"``, ``"saturated"`` or
    ``"rejected"``."""

    torque: np.ndarray
    params: np.ndarray
    status: str


class AdaptiveComputedTorque:
    """Adaptive computed-torque controller of one leg with the base treated as fixed.

    ``leg``: index 0..3 or name; ``config``: :class:`AdaptiveConfig`; ``initial_params``:
    (30,) initial estimate theta_0 (units of theta), must lie inside the bounds. Joint
    arrays are (3,) in rad, rad/s, rad/s^2; ``gravity_base`` (3,) m/s^2 in base_link
    (default: level base).
    """

    def __init__(
        self,
        leg: int | str,
        config: AdaptiveConfig | None = None,
        initial_params: np.ndarray | None = None,
    ) -> None:
        self.config = config if config is not None else AdaptiveConfig()
        self.dynamics = dyn.LegDynamics(leg)
        theta0 = (
            dyn.urdf_parameters(leg)
            if initial_params is None
            else check_vector("initial_params", initial_params, dyn.N_PARAMS)
        )
        self._lower, self._upper = self.config.bounds()
        for k in range(dyn.N_LINKS):
            if not dyn.link_is_physical(
                theta0[dyn.PARAMS_PER_LINK * k : dyn.PARAMS_PER_LINK * (k + 1)]
            ):
                raise ValueError(f"initial_params: link {dyn.LINK_NAMES[k]} is not physical")
        if np.any(theta0 < self._lower) or np.any(theta0 > self._upper):
            bad = [
                dyn.PARAM_NAMES[i]
                for i in np.flatnonzero((theta0 < self._lower) | (theta0 > self._upper))
            ]
            raise ValueError(f"initial_params: outside the bounds for {bad}")
        near_lower, near_upper = change_bounds(theta0, self.config.max_change_ratio)
        self._lower = np.maximum(self._lower, near_lower)
        self._upper = np.minimum(self._upper, near_upper)
        self._theta0 = theta0.copy()
        if self.config.adapted == ADAPT_FULL:
            self.adapted_indices = np.arange(dyn.N_PARAMS)
        else:
            self.adapted_indices = dyn.AXIS_INERTIA_INDICES.copy()
        gamma = self.config.gamma if self.config.law == LAW_SLOTINE_LI else self.config.gamma_ct
        # -Gamma^-1 of the adapted parameters (negated once here, not every tick).
        self._minus_gain = -(gamma * parameter_scales()[self.adapted_indices] ** 2)
        self._min_mass_eig = MIN_MASS_EIGENVALUE_FRACTION * float(np.min(self.dynamics.armature))
        # Per-joint gains as plain floats: the per-tick 3-vector arithmetic runs on Python
        # floats (a numpy call on a 3-vector costs more than the arithmetic); the results are
        # the same IEEE operations as the array expressions in the comments.
        self._kp = _floats(self.config.kp)
        self._kd = _floats(self.config.kd)
        self._lambda = _floats(self.config.lambda_)
        self._kd_sl = _floats(self.config.kd_slotine)
        self._armature = _floats(self.dynamics.armature)
        self._bt_p = self.config.lyapunov_matrix()[3:, :]  # B^T P, (3, 6)
        # All parameters adapted: plain vector updates instead of fancy indexing.
        self._adapt_all = self.config.adapted == ADAPT_FULL
        self.reset()

    @property
    def params(self) -> np.ndarray:
        """(30,) current parameter estimates (copy), units of theta."""
        return self._theta.copy()

    def reset(self, params: np.ndarray | None = None) -> None:
        """Back to the initial estimate (or ``params`` (30,)); clears the acceleration filter."""
        if params is None:
            self._theta = self._theta0.copy()
        else:
            theta = check_vector("params", params, dyn.N_PARAMS)
            self._theta = np.clip(theta, self._lower, self._upper)
        self._dq_prev: list[float] | None = None
        self._ddq_filtered = [0.0, 0.0, 0.0]

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        ddq_des: np.ndarray,
        gravity_base: np.ndarray | None = None,
    ) -> np.ndarray:
        """(3,) Nm control torque with the current estimates (no adaptation, no state change)."""
        joints = _check_joints(q, dq, q_des, dq_des, ddq_des)
        return np.array(self._evaluate(*joints, _gravity_list(gravity_base))[0])

    def adapt(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        ddq_des: np.ndarray,
        dt: float,
        ddq: np.ndarray | None = None,
        gravity_base: np.ndarray | None = None,
    ) -> str:
        """Advance the estimates by ``dt`` s; returns the status. ``ddq`` (3,) rad/s^2: measured
        acceleration for the computed-torque law (else estimated from ``dq``)."""
        return self.step(
            q, dq, q_des, dq_des, ddq_des, dt, ddq=ddq, gravity_base=gravity_base
        ).status

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_des: np.ndarray,
        dq_des: np.ndarray,
        ddq_des: np.ndarray,
        dt: float | None = None,
        adapt: bool = True,
        ddq: np.ndarray | None = None,
        gravity_base: np.ndarray | None = None,
        torque_limit: float | None = None,
    ) -> AdaptiveStep:
        """Torque with the current estimates, then one adaptation step of ``dt`` s
        (default ``config.dt``). ``adapt=False`` only computes the torque (and keeps the
        acceleration filter running). ``torque_limit`` (Nm): when any torque exceeds it
        the motors will saturate, so this step does not adapt (status ``"saturated"``)."""
        step_dt = self.config.dt if dt is None else float(dt)
        if not (np.isfinite(step_dt) and step_dt > 0.0):
            raise ValueError(f"dt: must be finite and > 0, got {dt}")
        joints = _check_joints(q, dq, q_des, dq_des, ddq_des)
        gravity = _gravity_list(gravity_base)
        ddq_list = None if ddq is None else check_vector("ddq", ddq, 3).tolist()
        tau, status = self._advance(*joints, step_dt, adapt, ddq_list, gravity, torque_limit)
        return AdaptiveStep(np.array(tau), self.params, status)

    # ------------------------------------------------------------------ internals
    def _advance(
        self,
        q: Sequence[float],
        dq: Sequence[float],
        q_des: Sequence[float],
        dq_des: Sequence[float],
        ddq_des: Sequence[float],
        dt: float,
        adapt: bool,
        ddq: Sequence[float] | None,
        gravity_base: Sequence[float] | None,
        torque_limit: float | None,
    ) -> tuple[list[float], str]:
        """(torque (3,) floats, status) of :meth:`step` on validated inputs (3-vectors as lists
        of floats, or arrays); the hot path of the swing controller, which passes lists."""
        tau, y, link_screws, error = self._evaluate(q, dq, q_des, dq_des, ddq_des, gravity_base)
        slotine_li = self.config.law == LAW_SLOTINE_LI
        # Only the computed-torque law uses the measured acceleration (filter state included).
        ddq_meas = None if slotine_li else self._acceleration(dq, dt, ddq)
        if not adapt:
            return tau, STATUS_FROZEN
        if torque_limit is not None and max(map(abs, tau)) > torque_limit:
            return tau, STATUS_SATURATED
        idx = self.adapted_indices
        err = np.array(error)  # s (Slotine-Li) or x = [e; de] (computed torque)
        if math.sqrt(float(err @ err)) < self.config.dead_zone:
            return tau, STATUS_DEAD_ZONE
        if slotine_li:
            drive = (y.T if self._adapt_all else y[:, idx].T) @ err
        else:
            y_meas, _ = self.dynamics._regressor_fast(q, dq, dq, ddq_meas, gravity_base)
            mass_hat = self.dynamics._mass_fast(link_screws, self._theta)
            if _min_eigenvalue_below(mass_hat, self._min_mass_eig):
                return tau, STATUS_REJECTED  # Phi undefined
            phi = np.linalg.solve(mass_hat, y_meas if self._adapt_all else y_meas[:, idx])
            drive = phi.T @ (self._bt_p @ err)
        if self._adapt_all:
            rate = self._minus_gain * drive
            if self.config.sigma != 0.0:
                rate = rate - self.config.sigma * (self._theta - self._theta0)
            theta = self._theta + dt * rate
        else:
            rate = self._minus_gain * drive - self.config.sigma * (
                self._theta[idx] - self._theta0[idx]
            )
            theta = self._theta.copy()
            theta[idx] += dt * rate
        # Same values as np.clip(theta, lower, upper), without np.clip's Python wrapper.
        theta = np.minimum(np.maximum(theta, self._lower), self._upper)
        status = STATUS_ADAPTED
        if self.config.physical_consistency:
            for k in range(dyn.N_LINKS):
                block = slice(dyn.PARAMS_PER_LINK * k, dyn.PARAMS_PER_LINK * (k + 1))
                if not dyn.link_is_physical(theta[block]):
                    theta[block] = self._theta[block]  # keep this link's previous estimate
                    status = STATUS_REJECTED
        mass_new = self.dynamics._mass_fast(link_screws, theta)
        if _min_eigenvalue_below(mass_new, self._min_mass_eig):
            return tau, STATUS_REJECTED
        self._theta = theta
        return tau, status

    def _acceleration(
        self, dq: Sequence[float], dt: float, ddq: Sequence[float] | None
    ) -> Sequence[float]:
        """Measured (validated ``ddq``) or filtered finite-difference joint acceleration."""
        if ddq is not None:
            return ddq
        if self._dq_prev is not None:
            # filtered += alpha * ((dq - dq_prev) / dt - filtered)
            alpha = dt / (self.config.acceleration_filter_tau + dt)
            f, prev = self._ddq_filtered, self._dq_prev
            self._ddq_filtered = [
                f[0] + alpha * ((dq[0] - prev[0]) / dt - f[0]),
                f[1] + alpha * ((dq[1] - prev[1]) / dt - f[1]),
                f[2] + alpha * ((dq[2] - prev[2]) / dt - f[2]),
            ]
        self._dq_prev = list(dq)
        return self._ddq_filtered

    def _evaluate(
        self,
        q: Sequence[float],
        dq: Sequence[float],
        q_des: Sequence[float],
        dq_des: Sequence[float],
        ddq_des: Sequence[float],
        gravity_base: Sequence[float] | None,
    ) -> tuple[list[float], np.ndarray, np.ndarray, list[float]]:
        """(tau (3,) floats, Y (3, 30), link screws, error) on validated inputs; Y is the
        regressor at the Slotine-Li references (dq and U for the computed-torque law), error
        the one the law adapts on: s (3,) for Slotine-Li, x = [e; de] (6,) otherwise."""
        # Written out per joint: a list comprehension or a numpy call costs more than the
        # arithmetic of a 3-vector. Same IEEE operations as the array expressions in comments.
        e = [q[0] - q_des[0], q[1] - q_des[1], q[2] - q_des[2]]  # q - q_des
        de = [dq[0] - dq_des[0], dq[1] - dq_des[1], dq[2] - dq_des[2]]  # dq - dq_des
        arm0, arm1, arm2 = self._armature
        if self.config.law == LAW_SLOTINE_LI:
            lam0, lam1, lam2 = self._lambda
            # dq_r = dq_des - Lambda e, ddq_r = ddq_des - Lambda de, s = de + Lambda e
            dq_r = [dq_des[0] - lam0 * e[0], dq_des[1] - lam1 * e[1], dq_des[2] - lam2 * e[2]]
            ddq_r = [
                ddq_des[0] - lam0 * de[0],
                ddq_des[1] - lam1 * de[1],
                ddq_des[2] - lam2 * de[2],
            ]
            s = [de[0] + lam0 * e[0], de[1] + lam1 * e[1], de[2] + lam2 * e[2]]
            y, link_screws = self.dynamics._regressor_fast(q, dq, dq_r, ddq_r, gravity_base)
            # tau = Y theta + armature * ddq_r - K_D s
            yt0, yt1, yt2 = (y @ self._theta).tolist()
            kd0, kd1, kd2 = self._kd_sl
            tau = [
                yt0 + arm0 * ddq_r[0] - kd0 * s[0],
                yt1 + arm1 * ddq_r[1] - kd1 * s[1],
                yt2 + arm2 * ddq_r[2] - kd2 * s[2],
            ]
            return tau, y, link_screws, s
        # U of eq. 29: ddq_des - Kp e - Kd de
        (kp0, kp1, kp2), (kd0, kd1, kd2) = self._kp, self._kd
        ddq_r = [
            ddq_des[0] - kp0 * e[0] - kd0 * de[0],
            ddq_des[1] - kp1 * e[1] - kd1 * de[1],
            ddq_des[2] - kp2 * e[2] - kd2 * de[2],
        ]
        # M_hat U + C_hat dq + G_hat = Y(q, dq, dq, U) theta_hat + armature U.
        y, link_screws = self.dynamics._regressor_fast(q, dq, dq, ddq_r, gravity_base)
        yt0, yt1, yt2 = (y @ self._theta).tolist()
        tau = [yt0 + arm0 * ddq_r[0], yt1 + arm1 * ddq_r[1], yt2 + arm2 * ddq_r[2]]
        return tau, y, link_screws, e + de


def _floats(values: Sequence[float]) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _check_joints(
    q: object, dq: object, q_des: object, dq_des: object, ddq_des: object
) -> tuple[list[float], list[float], list[float], list[float], list[float]]:
    """The five (3,) joint arguments of :meth:`AdaptiveComputedTorque.step` as lists of
    finite floats (what the internals compute on)."""
    return (
        check_vector("q", q, 3).tolist(),
        check_vector("dq", dq, 3).tolist(),
        check_vector("q_des", q_des, 3).tolist(),
        check_vector("dq_des", dq_des, 3).tolist(),
        check_vector("ddq_des", ddq_des, 3).tolist(),
    )


def _gravity_list(gravity_base: object) -> list[float] | None:
    gravity = dyn._gravity_arg(gravity_base)
    return None if gravity is None else gravity.tolist()


def _min_eigenvalue_below(mass: np.ndarray, bound: float) -> bool:
    """True when the smallest eigenvalue of the symmetric (3, 3) ``mass`` is below ``bound``,
    by Sylvester's criterion on ``mass - bound * I`` (the leading minors are all positive
    exactly when every eigenvalue exceeds ``bound``); no eigen-decomposition per tick."""
    (a, b, c), (_, d, e), (_, _, f) = mass.tolist()
    a, d, f = a - bound, d - bound, f - bound
    minor2 = a * d - b * b
    det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    return not (a > 0.0 and minor2 > 0.0 and det > 0.0)
