"""Swing-leg controller facade: one call per control tick for all four legs.

For every leg in swing: joint references from the base state and the foot references
(:func:`solo_swing.whole_body_ik.leg_references`), then the adaptive computed torque
(:class:`solo_swing.adaptive.AdaptiveComputedTorque`), clipped to the motor limit. Legs not
in swing get zero torque (the stance controller owns them) and do not adapt; when a leg
enters swing its acceleration filter restarts (the estimates are kept across swings).

Model assumptions: each leg is treated as a fixed-base chain (paper §III-D); gravity is
expressed in base_link through the base orientation, base accelerations are neglected in
the leg dynamics (they enter only the kinematic references, as zero here: the swing node
has no base acceleration estimate). Adaptation is skipped on ticks whose torque saturates.

Cost: :meth:`SwingController.step` runs every 2 ms tick for the whole graph, so it validates
its inputs once and then calls unchecked float helpers (closed-form leg kinematics, the
direct Slotine-Li regressor :meth:`solo_swing.dynamics.LegDynamics._regressor_fast`); the
results equal the validated public functions to rounding (tests/unit/solo_swing/
test_swing_fast_path.py). ``python -m solo_swing.bench_step`` times one tick.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from solo_msgs_py.robot import GRAVITY, LEGS, N_JOINTS, TORQUE_LIMIT_NM
from solo_swing import adaptive as ad
from solo_swing import dynamics as dyn
from solo_swing import kinematics as kin
from solo_swing import whole_body_ik as wbik

LEG_STANCE = "stance"  # leg not in swing this tick
STATUS_OK = "ok"
_GRAVITY_WORLD = np.array([0.0, 0.0, -GRAVITY])  # m/s^2


@dataclass(frozen=True)
class SwingControllerConfig:
    """``adaptive``: law, gains and adaptation (per leg, same for all legs); ``ik``: reference
    IK settings; ``torque_limit``: Nm, symmetric clip of every joint torque;
    ``adapt_in_swing``: False freezes the estimates (fixed-model computed torque)."""

    adaptive: ad.AdaptiveConfig = field(default_factory=ad.AdaptiveConfig)
    ik: wbik.WholeBodyIkConfig = field(default_factory=wbik.WholeBodyIkConfig)
    torque_limit: float = TORQUE_LIMIT_NM  # Nm
    adapt_in_swing: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.adaptive, ad.AdaptiveConfig):
            raise ValueError("adaptive: expected an AdaptiveConfig")
        if not isinstance(self.ik, wbik.WholeBodyIkConfig):
            raise ValueError("ik: expected a WholeBodyIkConfig")
        if not (np.isfinite(self.torque_limit) and self.torque_limit > 0.0):
            raise ValueError(f"torque_limit: must be finite and > 0, got {self.torque_limit}")


class SwingCommand(NamedTuple):
    """Output of one tick, joint order (12,): ``torques`` Nm (zero for non-swing legs,
    clipped to the limit), ``q_des`` rad and ``dq_des`` rad/s (the measured q and zero
    for non-swing legs), ``status`` ``"ok"`` or ``"LEG:status,..."`` for the legs that
    are not, ``leg_status`` (4,) per leg: ``"stance"``, a reference status (``"ok"``,
    ``"damped"``, ``"clamped"``) with ``"+saturated"`` appended when a torque was clipped."""

    torques: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    status: str
    leg_status: tuple[str, ...]


def _check_array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite")
    return arr


def _check_step_inputs(
    q: object,
    dq: object,
    swing_mask: object,
    foot_pos_ref: object,
    foot_vel_ref: object,
    foot_acc_ref: object,
    base_pos: object,
    base_R: object,
    base_lin_vel_world: object,
    base_ang_vel_world: object,
) -> tuple[np.ndarray, ...]:
    """The array arguments of :meth:`SwingController.step`, validated: (q, dq, mask, p_ref,
    v_ref, a_ref, base_pos, rot, v_b, w_b). One combined shape and finiteness test on the
    common path; on any failure the arguments are checked one by one in signature order, so
    the error names the first bad argument."""
    legs = len(LEGS)
    try:
        floats = [
            np.asarray(value, dtype=float)
            for value in (q, dq, foot_pos_ref, foot_vel_ref, foot_acc_ref, base_pos,
                          base_R, base_lin_vel_world, base_ang_vel_world)
        ]  # fmt: skip
        mask = np.asarray(swing_mask)
        shapes_ok = (
            tuple(a.shape for a in floats) == _STEP_SHAPES
            and mask.shape == (legs,)
            and mask.dtype == bool
        )
        if shapes_ok and np.isfinite(np.concatenate([a.ravel() for a in floats])).all():
            q_a, dq_a, p_ref, v_ref, a_ref, base_p, rot, v_b, w_b = floats
            return q_a, dq_a, mask, p_ref, v_ref, a_ref, base_p, rot, v_b, w_b
    except (TypeError, ValueError):
        pass  # not numeric: the one-by-one checks below raise with the argument's name
    q_a = _check_array("q", q, (N_JOINTS,))
    dq_a = _check_array("dq", dq, (N_JOINTS,))
    mask = np.asarray(swing_mask)
    if mask.shape != (legs,) or mask.dtype != bool:
        raise ValueError(f"swing_mask: expected (4,) bool, got {mask.shape} {mask.dtype}")
    p_ref = _check_array("foot_pos_ref", foot_pos_ref, (legs, 3))
    v_ref = _check_array("foot_vel_ref", foot_vel_ref, (legs, 3))
    a_ref = _check_array("foot_acc_ref", foot_acc_ref, (legs, 3))
    base_p = _check_array("base_pos", base_pos, (3,))
    rot = _check_array("base_R", base_R, (3, 3))
    v_b = _check_array("base_lin_vel_world", base_lin_vel_world, (3,))
    w_b = _check_array("base_ang_vel_world", base_ang_vel_world, (3,))
    return q_a, dq_a, mask, p_ref, v_ref, a_ref, base_p, rot, v_b, w_b


# Shapes of the float arguments of SwingController.step in _check_step_inputs order.
_STEP_SHAPES = ((N_JOINTS,), (N_JOINTS,), (len(LEGS), 3), (len(LEGS), 3), (len(LEGS), 3),
                (3,), (3, 3), (3,), (3,))  # fmt: skip


class SwingController:
    """Adaptive swing control of the four legs.

    ``initial_params``: (4, 30) initial inertial estimates (units of theta, see
    :mod:`solo_swing.dynamics`), default the URDF values.
    """

    def __init__(
        self,
        config: SwingControllerConfig | None = None,
        initial_params: np.ndarray | None = None,
    ) -> None:
        self.config = config if config is not None else SwingControllerConfig()
        if initial_params is None:
            init = np.stack([dyn.urdf_parameters(i) for i in range(len(LEGS))])
        else:
            init = _check_array("initial_params", initial_params, (len(LEGS), dyn.N_PARAMS))
        self._legs = [
            ad.AdaptiveComputedTorque(i, self.config.adaptive, init[i]) for i in range(len(LEGS))
        ]
        self._was_swing = [False] * len(LEGS)  # per leg: in swing on the previous tick

    @property
    def params(self) -> np.ndarray:
        """(4, 30) current inertial estimates per leg."""
        return np.stack([leg.params for leg in self._legs])

    def restart_filters(self) -> None:
        """After a gap in the ticks (inputs stopped for a while): every leg's acceleration
        filter starts again on its next swing tick, as at a new swing; the inertia estimates
        are kept."""
        self._was_swing = [False] * len(LEGS)

    def reset(self) -> None:
        """Estimates back to their initial values; filters cleared."""
        for leg in self._legs:
            leg.reset()
        self._was_swing = [False] * len(LEGS)

    def step(
        self,
        dt: float,
        q: np.ndarray,
        dq: np.ndarray,
        base_pos: np.ndarray,
        base_R: np.ndarray,
        base_lin_vel_world: np.ndarray,
        base_ang_vel_world: np.ndarray,
        swing_mask: np.ndarray,
        foot_pos_ref: np.ndarray,
        foot_vel_ref: np.ndarray,
        foot_acc_ref: np.ndarray,
    ) -> SwingCommand:
        """One control tick.

        ``dt`` s since the last tick; ``q`` (12,) rad, ``dq`` (12,) rad/s measured joints;
        base ``base_pos`` (3,) m world, ``base_R`` (3, 3) base_link -> world,
        ``base_lin_vel_world`` (3,) m/s, ``base_ang_vel_world`` (3,) rad/s; ``swing_mask``
        (4,) bool, leg order; ``foot_pos_ref``/``foot_vel_ref``/``foot_acc_ref`` (4, 3) foot
        ball-centre references in world, m, m/s, m/s^2 (must be finite; rows of stance
        legs are otherwise ignored).
        """
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: must be finite and > 0, got {dt}")
        q, dq, mask, p_ref, v_ref, a_ref, base_pos, rot, v_b, w_b = _check_step_inputs(
            q, dq, swing_mask, foot_pos_ref, foot_vel_ref, foot_acc_ref,
            base_pos, base_R, base_lin_vel_world, base_ang_vel_world,
        )  # fmt: skip
        # Inputs are validated once here; the per-leg work below uses unchecked helpers on
        # plain floats (this call is the hot path of the whole lockstep graph).
        rot_t = tuple(rot.ravel().tolist())
        swing = mask.tolist()
        if any(swing) and not wbik._is_rotation(rot_t):
            raise ValueError("base_R: not a rotation matrix")
        gravity_base = (rot.T @ _GRAVITY_WORLD).tolist()
        step_dt = float(dt)
        base_t = tuple(base_pos.tolist())
        v_t, w_t = tuple(v_b.tolist()), tuple(w_b.tolist())
        q_list, dq_list = q.tolist(), dq.tolist()
        p_rows, v_rows, a_rows = p_ref.tolist(), v_ref.tolist(), a_ref.tolist()
        zeros = (0.0, 0.0, 0.0)

        # Outputs as lists of floats, one array each at the end.
        torques = [0.0] * N_JOINTS
        q_des = list(q_list)
        dq_des = [0.0] * N_JOINTS
        leg_status: list[str] = []
        limit = self.config.torque_limit
        adapt = self.config.adapt_in_swing
        for i in range(len(LEGS)):
            if not swing[i]:
                leg_status.append(LEG_STANCE)
                continue
            sl = slice(3 * i, 3 * i + 3)
            if not self._was_swing[i]:
                # New swing: restart the acceleration filter, keep the estimates.
                self._legs[i].reset(self._legs[i].params)
            ref_q, ref_dq, ref_ddq, status = wbik._leg_references_unchecked(
                i, rot_t, base_t, v_t, w_t, zeros, zeros,
                p_rows[i], v_rows[i], a_rows[i], q_list[sl], self.config.ik,
            )  # fmt: skip
            tau, _ = self._legs[i]._advance(
                q_list[sl], dq_list[sl], ref_q, ref_dq, ref_ddq, step_dt, adapt, None,
                gravity_base, limit,
            )  # fmt: skip
            if max(map(abs, tau)) > limit:
                status += "+saturated"
                tau = [min(max(t, -limit), limit) for t in tau]  # = np.clip
            torques[sl] = tau
            q_des[sl] = ref_q
            dq_des[sl] = ref_dq
            leg_status.append(status)
        self._was_swing = swing
        bad = [f"{LEGS[i]}:{s}" for i, s in enumerate(leg_status) if s not in (LEG_STANCE, "ok")]
        return SwingCommand(
            torques=np.array(torques),
            q_des=np.array(q_des),
            dq_des=np.array(dq_des),
            status=",".join(bad) if bad else STATUS_OK,
            leg_status=tuple(leg_status),
        )


def foot_positions_world(q12: np.ndarray, base_pos: np.ndarray, base_R: np.ndarray) -> np.ndarray:
    """(4, 3) foot ball centres in world, m, for joints ``q12`` (12,) rad and a base pose."""
    p = _check_array("base_pos", base_pos, (3,))
    rot = _check_array("base_R", base_R, (3, 3))
    return p + kin.all_foot_positions(q12) @ rot.T
